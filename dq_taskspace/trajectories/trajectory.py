"""Task-space references with a consistent pose, body twist and body-twist derivative.

A :class:`Trajectory` gives, at time t, a :class:`~dq_taskspace.laws.Reference`: the pose
``x_d`` (unit dual quaternion, DESIGN.md §3), its body twist ``ω̂_d = 2 x_d* ẋ_d = [ω_d, v_d]``
(in the reference frame, rad/s and m/s) and that twist's time derivative ``Ω̂_d`` (rad/s²,
m/s²). All three come from closed-form expressions of t and their exact derivatives; nothing is
differentiated numerically at run time. ``_at`` is the per-step hot path (plain floats, no
checks; the controller calls it); ``__call__`` is the same with its time checked, and ``sample``
an independent batched numpy version for plots and tests.

Kinds (:func:`make_trajectory`):

* ``pose``  — :class:`PoseTarget`: from ``x_start`` to ``x_target`` along the shortest screw
  (ScLERP, ``x_s ∘ exp(s ξ)`` with ``ξ = log6(x_s* x_t)``) with a minimum-jerk timing
  ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵``, ``τ = t/ramp``; ``ramp = 0`` is a step (the target from t = 0).
* ``line``  — :class:`Line`: the paper's §4 reference, constant base-frame velocity and constant
  rotation, ``x_d(t) = q_0 + ε ½ (t_0 + u t) ∘ q_0``.
* ``circle``, ``figure8`` — :class:`Circle`, :class:`Figure8`: the EE origin on a circle (or a
  lemniscate of Gerono) in a base-frame plane through the start, while the orientation turns:
  ``q_d = q_0 ∘ rot_x(α) ∘ rot_z(β)`` (body axes; z is the tool axis), a tilt
  ``α = A sin θ`` and a yaw ``β = A (1 − cos θ)`` of amplitude A = ``tilt``, θ the phase.

Every kind starts at its start pose ``x0`` (the robot's initial end-effector pose). The moving
kinds accept ``ramp`` ≥ 0: the phase (or the distance along the line) advances with a speed that
rises from 0 to its full value along the minimum-jerk profile over ``ramp`` seconds, so the
reference starts at rest and its acceleration is continuous; ``ramp = 0`` starts at full speed
(the paper's line). Before t = 0 a ramped reference stays at its start, at rest; with
``ramp = 0`` the moving kinds' formulas hold for every t (a line is extended backwards).
The minimum-jerk profile has a jerk step at both ends of the ramp, so ``Ω̂_d`` is continuous but
has a kink there.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dq_taskspace._checks import finite_number, nonnegative, positive, real_array, vector3
from dq_taskspace.errors import InvalidInput, InvalidPose, require_own_maths
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.geometry._fast import cross, dq_mul, exp_screw, pose8, qmul, rot_t
from dq_taskspace.laws.base import Reference

__all__ = [
    "KINDS",
    "Circle",
    "Figure8",
    "Line",
    "PoseTarget",
    "Trajectory",
    "make_trajectory",
    "min_jerk",
]

Array = NDArray[np.float64]

#: Trajectory kinds accepted by :func:`make_trajectory` (and the command line).
KINDS: tuple[str, ...] = ("pose", "line", "circle", "figure8")

#: Planes (base-frame axis pairs e1, e2) for :class:`Circle` and :class:`Figure8`.
PLANES: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "xy": ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
    "yz": ((0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
    "zx": ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0)),
    "xz": ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
}

# Tolerance for accepting a pose as a unit dual quaternion before projecting it exactly.
_UNIT_TOL = 1e-6


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------


#: Shortest admissible ramp or period [s]: below it the reference's derivatives are not
#: representable (a ramp of 1e-309 s divides by ramp² = 0).
MIN_TIME = 1e-6


def _ramp_time(value: Any) -> float:
    """A ramp time: 0 (a step) or at least :data:`MIN_TIME` seconds."""
    r = nonnegative(value, "ramp")
    if 0.0 < r < MIN_TIME:
        raise InvalidInput(
            f"ramp: {value!r} s is neither 0 (a step) nor at least {MIN_TIME:g} s",
            name="ramp",
            value=value,
        )
    return r


def unit_pose(value: Any, name: str) -> Array:
    """A unit dual quaternion (8,), read-only, projected exactly onto the unit set.

    Accepts an 8-vector or a DualQuaternion within 1e-6 of unit (|q| = 1, q·q° = 0), or the
    command line's 7-vector ``[x, y, z, qw, qx, qy, qz]`` (base frame; quaternion normalised).
    """
    coeffs = getattr(value, "coeffs", value)
    try:
        a = np.array(coeffs, dtype=float)
    except (TypeError, ValueError):
        raise InvalidPose(
            f"{name}: expected 8 numbers (a dual quaternion), got {value!r}",
            name=name,
            value=value,
        ) from None
    if a.shape == (7,) and np.all(np.isfinite(a)):
        nq = float(np.linalg.norm(a[3:]))
        if nq < 1e-9:
            raise InvalidPose(
                f"{name}: zero quaternion in pose {a.tolist()}", name=name, value=value
            )
        a = dq.dq_from_pose7(np.r_[a[:3], a[3:] / nq])
    if a.shape != (8,):
        raise InvalidPose(
            f"{name}: expected 8 numbers (a dual quaternion), got shape {a.shape}",
            name=name,
            value=value,
        )
    if not np.all(np.isfinite(a)):
        raise InvalidPose(f"{name}: contains NaN or inf: {a.tolist()}", name=name, value=value)
    nq = float(np.linalg.norm(a[:4]))
    dot = float(a[:4] @ a[4:])
    if abs(nq - 1.0) > _UNIT_TOL or abs(dot) > _UNIT_TOL:
        raise InvalidPose(
            f"{name}: not a unit dual quaternion (|q| = {nq:.6g}, q·q° = {dot:.3g}) in "
            f"{a.tolist()}; project it first (dualquat.dq_normalize)",
            name=name,
            value=value,
        )
    a = dq.dq_normalize(a)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------------------------
# timing
# --------------------------------------------------------------------------------------------


def min_jerk(tau: ArrayLike) -> tuple[Array, Array, Array]:
    """Minimum-jerk profile ``s = 10τ³ − 15τ⁴ + 6τ⁵`` and ``ds/dτ``, ``d²s/dτ²``, τ clipped
    to [0, 1] (batched)."""
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    t2 = tau * tau
    s = t2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
    ds = 30.0 * t2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 + tau * (-3.0 + 2.0 * tau))
    return s, ds, dds


def _warp(t: float, ramp: float) -> tuple[float, float, float]:
    """Time warp g(t) with speed ġ ramped 0 → 1 by the minimum-jerk profile over ``ramp``.

    ``g = ramp · S(t/ramp)``, ``S(τ) = ∫ s = 2.5τ⁴ − 3τ⁵ + τ⁶``, for 0 ≤ t ≤ ramp; ``g = t −
    ramp/2`` after; ``g = 0`` before 0. ``ramp = 0``: ``g = t``. Returns ``(g, ġ, g̈)``.
    """
    if ramp == 0.0:
        return t, 1.0, 0.0
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t >= ramp:
        return t - 0.5 * ramp, 1.0, 0.0
    u = t / ramp
    u2 = u * u
    g = ramp * u2 * u2 * (2.5 + u * (-3.0 + u))
    gd = u2 * u * (10.0 + u * (-15.0 + 6.0 * u))
    gdd = 30.0 * u2 * (1.0 - u) ** 2 / ramp
    return g, gd, gdd


def _warp_np(ts: Array, ramp: float) -> tuple[Array, Array, Array]:
    """Batched :func:`_warp`."""
    if ramp == 0.0:
        return ts.copy(), np.ones_like(ts), np.zeros_like(ts)
    u = np.clip(ts / ramp, 0.0, 1.0)
    s, ds, _ = min_jerk(u)
    g = ramp * u**4 * (2.5 - 3.0 * u + u * u) + np.maximum(ts - ramp, 0.0)
    return g, s, ds / ramp


def _ref(x8: tuple[float, ...], tw: tuple[float, ...], dtw: tuple[float, ...]) -> Reference:
    return Reference(np.array(x8), np.array(tw), np.array(dtw))


# --------------------------------------------------------------------------------------------
# trajectories
# --------------------------------------------------------------------------------------------


class Trajectory(ABC):
    """A reference ``t -> (x_d, ω̂_d, Ω̂_d)`` (see the module docstring for frames).

    The public :meth:`__call__` and :meth:`sample` check their times and raise
    :class:`~dq_taskspace.errors.InvalidInput` naming a bad one; the per-step callers (the
    controller, a segmented trajectory's pieces) call the unchecked :meth:`_at` with the
    simulator's finite float time (through :meth:`at`). A subclass implements :meth:`_at`,
    :meth:`_sample` and :attr:`x0`. The built-in kinds also define ``native_config`` (the
    protocol of :mod:`dq_taskspace.laws.base`); a trajectory of your own runs on the Python path.
    """

    kind: ClassVar[str]

    def at(self, t: float) -> Reference:
        """The reference at the finite float time ``t`` [s], unchecked (the per-step path)."""
        return self._at(t)

    def _native_own_maths(self, base: type) -> None:
        """NativeUnsupported when this object's class overrides ``base``'s evaluation."""
        require_own_maths(self, base, "__call__", "at", "sample", "_at", "_sample")

    def __call__(self, t: float) -> Reference:
        """The reference at time ``t`` [s], a finite real number."""
        return self._at(finite_number(t, "t"))

    def sample(self, ts: ArrayLike) -> tuple[Array, Array, Array]:
        """Batched: ``(x (N, 8), twist (N, 6), dtwist (N, 6))`` at the times ``ts`` [s] (N,),
        finite real numbers (a number counts as N = 1)."""
        return self._sample(real_array(ts, "ts").reshape(-1))

    @abstractmethod
    def _at(self, t: float) -> Reference:
        """The reference at the finite float time ``t`` [s]: the plain-float hot path, no
        checks."""

    @abstractmethod
    def _sample(self, ts: Array) -> tuple[Array, Array, Array]:
        """:meth:`sample` at the checked times ``ts`` (N,) float."""

    @property
    @abstractmethod
    def x0(self) -> Array:
        """(8,) the start pose (read-only)."""


class PoseTarget(Trajectory):
    """From ``x_start`` to ``x_target`` along the shortest screw, minimum-jerk timing.

    ``x_d(t) = x_s ∘ exp(s ξ)``, ``ξ = log6(x_s* ∘ x_t)`` (paper order, the body twist × time of
    the screw motion, angle ≤ π), ``s = s(t/ramp)`` minimum jerk; ``ω̂_d = ṡ ξ``,
    ``Ω̂_d = s̈ ξ`` (ξ is constant and commutes with ``exp(sξ)``). ``ramp = 0``: ``x_d = x_t``
    with zero twist for every t (a step).
    """

    kind: ClassVar[str] = "pose"

    def __init__(self, x_start: ArrayLike, x_target: ArrayLike, ramp: float = 1.0) -> None:
        self._xs = unit_pose(x_start, "x_start")
        self._xt = unit_pose(x_target, "target")
        self._ramp = _ramp_time(ramp)
        xi = dq.dq_log_screw(dq.dq_error(self._xs, self._xt))
        self._xi = tuple(xi.tolist())
        self._xs_t = tuple(self._xs.tolist())
        self._xt_t = tuple(self._xt.tolist())
        self._xend_t = dq_mul(self._xs_t, exp_screw(self._xi))  # ±x_t, the end of the screw

    @property
    def x0(self) -> Array:
        return self._xs

    @property
    def target(self) -> Array:
        """(8,) the target pose (read-only)."""
        return self._xt

    @property
    def ramp(self) -> float:
        return self._ramp

    def native_config(self) -> dict[str, Any]:
        """The compiled core's reference keys (kind 0): start, target, end of the screw, ξ and
        the ramp [s] (the protocol of :mod:`dq_taskspace.laws.base`)."""
        self._native_own_maths(PoseTarget)
        return {
            "traj_kind": 0,
            "ramp": self._ramp,
            "xs": list(self._xs_t),
            "xt": list(self._xt_t),
            "xend": list(self._xend_t),
            "xi": list(self._xi),
        }

    def _at(self, t: float) -> Reference:
        ramp = self._ramp
        if ramp == 0.0:
            return _ref(self._xt_t, (0.0,) * 6, (0.0,) * 6)
        u = t / ramp
        if u <= 0.0:
            return _ref(self._xs_t, (0.0,) * 6, (0.0,) * 6)
        if u >= 1.0:
            return _ref(self._xend_t, (0.0,) * 6, (0.0,) * 6)
        u2 = u * u
        s = u2 * u * (10.0 + u * (-15.0 + 6.0 * u))
        ds = 30.0 * u2 * (1.0 - u) ** 2 / ramp
        dds = 60.0 * u * (1.0 + u * (-3.0 + 2.0 * u)) / (ramp * ramp)
        xi = self._xi
        x8 = dq_mul(self._xs_t, exp_screw(tuple(s * c for c in xi)))
        return _ref(x8, tuple(ds * c for c in xi), tuple(dds * c for c in xi))

    def _sample(self, ts: Array) -> tuple[Array, Array, Array]:
        xi = np.asarray(self._xi)
        if self._ramp == 0.0:
            n = ts.size
            return np.tile(self._xt, (n, 1)), np.zeros((n, 6)), np.zeros((n, 6))
        s, ds, dds = min_jerk(ts / self._ramp)
        x = dq.dq_mul(self._xs, dq.dq_exp_screw(s[:, None] * xi))
        return x, (ds / self._ramp)[:, None] * xi, (dds / self._ramp**2)[:, None] * xi


class Line(Trajectory):
    """The paper's §4 line: constant rotation ``q_0``, base-frame velocity ``u`` (m/s).

    ``t_d(t) = t_0 + u g(t)`` with g the ramped time warp (``g = t`` for ``ramp = 0``, the
    paper's form ``x_d = q_0 + ε ½ (t_0 + u t) ∘ q_0``). ``ω̂_d = [0, R_0ᵀ u ġ]``,
    ``Ω̂_d = [0, R_0ᵀ u g̈]``.
    """

    kind: ClassVar[str] = "line"

    def __init__(self, x0: ArrayLike, velocity: ArrayLike, ramp: float = 0.0) -> None:
        self._x0 = unit_pose(x0, "x0")
        self._u = vector3(velocity, "velocity")
        self._ramp = _ramp_time(ramp)
        self._q = tuple(self._x0[:4].tolist())
        self._t0 = tuple(dq.dq_translation(self._x0).tolist())
        self._ub = rot_t(self._q, self._u)

    @property
    def x0(self) -> Array:
        return self._x0

    @property
    def velocity(self) -> Array:
        """(3,) base-frame velocity (m/s), a copy."""
        return np.array(self._u)

    def native_config(self) -> dict[str, Any]:
        """The compiled core's reference keys (kind 1): rotation, start, base and body
        velocity [m/s], ramp [s] (the protocol of :mod:`dq_taskspace.laws.base`)."""
        self._native_own_maths(Line)
        return {
            "traj_kind": 1,
            "ramp": self._ramp,
            "q0": list(self._q),
            "t0": list(self._t0),
            "u": list(self._u),
            "ub": list(self._ub),
        }

    def _at(self, t: float) -> Reference:
        g, gd, gdd = _warp(t, self._ramp)
        t0, u, ub = self._t0, self._u, self._ub
        x8 = pose8(self._q, (t0[0] + u[0] * g, t0[1] + u[1] * g, t0[2] + u[2] * g))
        return _ref(
            x8,
            (0.0, 0.0, 0.0, ub[0] * gd, ub[1] * gd, ub[2] * gd),
            (0.0, 0.0, 0.0, ub[0] * gdd, ub[1] * gdd, ub[2] * gdd),
        )

    def _sample(self, ts: Array) -> tuple[Array, Array, Array]:
        g, gd, gdd = _warp_np(ts, self._ramp)
        u = np.asarray(self._u)
        t = np.asarray(self._t0) + g[:, None] * u
        x = dq.dq_from_rt(self._x0[:4], t)
        ub = dq.quat_rotate(dq.quat_conj(self._x0[:4]), u)
        z = np.zeros((ts.size, 3))
        return (
            x,
            np.concatenate([z, gd[:, None] * ub], axis=1),
            np.concatenate([z, gdd[:, None] * ub], axis=1),
        )


class _Planar(Trajectory):
    """A closed curve ``t_0 + d(θ)`` in a base-frame plane with a turning orientation.

    ``θ = 2π g(t)/period`` (g the ramped time warp), ``d(0) = 0``.
    Orientation ``q_d = q_0 ∘ rot_x(α) ∘ rot_z(β)``, ``α = A sin θ``, ``β = A (1 − cos θ)``:
    body angular velocity ``ω_d = (α̇ cos β, −α̇ sin β, β̇)``; ``v_d = R_dᵀ ṫ_d``,
    ``v̇_d = R_dᵀ ẗ_d − ω_d × v_d``.
    """

    def __init__(
        self,
        x0: ArrayLike,
        radius: float = 0.1,
        period: float = 5.0,
        tilt: float = 0.3,
        *,
        plane: str = "xy",
        ramp: float = 0.0,
        cycles: float | None = None,
    ) -> None:
        self._x0 = unit_pose(x0, "x0")
        self._r = positive(radius, "radius")
        self._period = positive(period, "period")
        if self._period < MIN_TIME:
            raise InvalidInput(
                f"period: {period!r} s is below {MIN_TIME:g} s (not a physical period)",
                name="period",
                value=period,
            )
        self._tilt = finite_number(tilt, "tilt")
        if abs(self._tilt) > math.pi:
            raise InvalidInput(
                f"tilt: must be in [-π, π] rad, got {tilt!r}", name="tilt", value=tilt
            )
        if not isinstance(plane, str) or plane not in PLANES:
            raise InvalidInput(
                f"plane: expected one of {', '.join(PLANES)}, got {plane!r}",
                name="plane",
                value=plane,
            )
        self._plane = plane
        self._e1, self._e2 = PLANES[plane]
        self._ramp = _ramp_time(ramp)
        self._w0 = 2.0 * math.pi / self._period
        # cycles: ramp down symmetrically and stop after that many periods (segments)
        self._cycles = None if cycles is None else positive(cycles, "cycles")
        self._stop = math.inf
        if self._cycles is not None:
            span = self._cycles * self._period  # time warp at the stop
            if self._ramp > span:
                raise InvalidInput(
                    f"ramp: {ramp!r} s is longer than the {span:g} s of {cycles!r} cycles",
                    name="ramp",
                    value=ramp,
                )
            self._stop = span + self._ramp
        self._q = tuple(self._x0[:4].tolist())
        self._t0 = tuple(dq.dq_translation(self._x0).tolist())

    @property
    def x0(self) -> Array:
        return self._x0

    @property
    def radius(self) -> float:
        return self._r

    @property
    def period(self) -> float:
        return self._period

    @property
    def tilt(self) -> float:
        return self._tilt

    @property
    def plane(self) -> str:
        return self._plane

    @property
    def duration(self) -> float:
        """Time at which the curve stops (``cycles · period + ramp``) [s]; inf without
        ``cycles``."""
        return self._stop

    def native_config(self) -> dict[str, Any]:
        """The compiled core's reference keys (circle 2, figure8 3): rotation, start, plane,
        radius [m], ω₀ = 2π/period [rad/s], tilt [rad], ramp [s] (the protocol of
        :mod:`dq_taskspace.laws.base`); with ``cycles``, ``stop`` [s] too (:attr:`duration`:
        the core ramps it out over the last ``ramp`` and holds it at rest after)."""
        base = Circle if isinstance(self, Circle) else Figure8
        self._native_own_maths(base)
        require_own_maths(self, base, "_time", "_shape")
        stop = {} if self._cycles is None else {"stop": self._stop}
        return {
            **stop,
            "traj_kind": 2 if base is Circle else 3,
            "ramp": self._ramp,
            "q0": list(self._q),
            "t0": list(self._t0),
            "e1": list(self._e1),
            "e2": list(self._e2),
            "radius": self._r,
            "w0": self._w0,
            "tilt": self._tilt,
        }

    def _time(self, t: float) -> tuple[float, float, float]:
        """The time warp ``(g, ġ, g̈)``: ramped in; with ``cycles``, ramped out over the last
        ``ramp`` seconds (mirror image of the ramp-in) and constant after ``duration``."""
        stop = self._stop
        if t <= stop - self._ramp:
            return _warp(t, self._ramp)
        if t >= stop:
            return stop - self._ramp, 0.0, 0.0
        g, gd, gdd = _warp(stop - t, self._ramp)
        return stop - self._ramp - g, gd, -gdd

    def _time_np(self, ts: Array) -> tuple[Array, Array, Array]:
        g, gd, gdd = _warp_np(ts, self._ramp)
        stop = self._stop
        if math.isfinite(stop):
            tail = ts > stop - self._ramp
            if np.any(tail):
                u = np.minimum(stop - ts[tail], self._ramp)
                u = np.maximum(u, 0.0)
                g2, gd2, gdd2 = _warp_np(u, self._ramp)
                g[tail] = stop - self._ramp - g2
                gd[tail] = gd2
                gdd[tail] = -gdd2
        return g, gd, gdd

    @abstractmethod
    def _shape(self, th: float) -> tuple[float, float, float, float, float, float]:
        """In-plane offset ``(d1, d2)``, ``d'`` and ``d''`` w.r.t. θ (units of radius):
        ``(a, b, a', b', a'', b'')``."""

    @abstractmethod
    def _shape_np(self, th: Array) -> tuple[Array, ...]:
        """Batched :meth:`_shape`."""

    def _at(self, t: float) -> Reference:
        g, gd, gdd = self._time(t)
        w0 = self._w0
        th, thd, thdd = w0 * g, w0 * gd, w0 * gdd
        a, b, da, db, dda, ddb = self._shape(th)
        r = self._r
        e1, e2 = self._e1, self._e2
        # in-plane coordinates of position, velocity, acceleration (× r)
        va, vb = da * thd, db * thd
        aa = dda * thd * thd + da * thdd
        ab = ddb * thd * thd + db * thdd
        t0 = self._t0
        pos = (
            t0[0] + r * (a * e1[0] + b * e2[0]),
            t0[1] + r * (a * e1[1] + b * e2[1]),
            t0[2] + r * (a * e1[2] + b * e2[2]),
        )
        vel = tuple(r * (va * e1[i] + vb * e2[i]) for i in range(3))
        acc = tuple(r * (aa * e1[i] + ab * e2[i]) for i in range(3))
        # orientation
        A = self._tilt
        sn, cs = math.sin(th), math.cos(th)
        al, be = A * sn, A * (1.0 - cs)
        ald = A * cs * thd
        bed = A * sn * thd
        aldd = A * (cs * thdd - sn * thd * thd)
        bedd = A * (sn * thdd + cs * thd * thd)
        ca, sa = math.cos(0.5 * al), math.sin(0.5 * al)
        cb, sb = math.cos(0.5 * be), math.sin(0.5 * be)
        # rot_x(α) ∘ rot_z(β) = (ca cb, sa cb, −sa sb, ca sb)
        qd = qmul(self._q, (ca * cb, sa * cb, -sa * sb, ca * sb))
        cB, sB = math.cos(be), math.sin(be)
        om = (ald * cB, -ald * sB, bed)
        dom = (aldd * cB - ald * bed * sB, -aldd * sB - ald * bed * cB, bedd)
        v = rot_t(qd, vel)
        ra = rot_t(qd, acc)
        wv = cross(om, v)
        return _ref(
            pose8(qd, pos),
            (*om, *v),
            (*dom, ra[0] - wv[0], ra[1] - wv[1], ra[2] - wv[2]),
        )

    def _sample(self, ts: Array) -> tuple[Array, Array, Array]:
        g, gd, gdd = self._time_np(ts)
        th, thd, thdd = self._w0 * g, self._w0 * gd, self._w0 * gdd
        a, b, da, db, dda, ddb = self._shape_np(th)
        e1, e2 = np.asarray(self._e1), np.asarray(self._e2)
        r = self._r
        pos = np.asarray(self._t0) + r * (a[:, None] * e1 + b[:, None] * e2)
        vel = r * ((da * thd)[:, None] * e1 + (db * thd)[:, None] * e2)
        acc = r * (
            (dda * thd**2 + da * thdd)[:, None] * e1 + (ddb * thd**2 + db * thdd)[:, None] * e2
        )
        A = self._tilt
        al, be = A * np.sin(th), A * (1.0 - np.cos(th))
        ald, bed = A * np.cos(th) * thd, A * np.sin(th) * thd
        aldd = A * (np.cos(th) * thdd - np.sin(th) * thd**2)
        bedd = A * (np.sin(th) * thdd + np.cos(th) * thd**2)
        ex, ez = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
        qa = dq.quat_exp(0.5 * al[:, None] * ex)
        qb = dq.quat_exp(0.5 * be[:, None] * ez)
        qd = dq.quat_mul(dq.quat_mul(self._x0[:4], qa), qb)
        # ω = R_bᵀ(α̇ e_x) + β̇ e_z ;  ω̇ = R_bᵀ(α̈ e_x) − β̇ e_z × R_bᵀ(α̇ e_x) + β̈ e_z
        qbc = dq.quat_conj(qb)
        wa = dq.quat_rotate(qbc, ald[:, None] * ex)
        om = wa + bed[:, None] * ez
        dom = (
            dq.quat_rotate(qbc, aldd[:, None] * ex)
            - np.cross(bed[:, None] * ez, wa)
            + bedd[:, None] * ez
        )
        qdc = dq.quat_conj(qd)
        v = dq.quat_rotate(qdc, vel)
        dv = dq.quat_rotate(qdc, acc) - np.cross(om, v)
        return (
            dq.dq_from_rt(qd, pos),
            np.concatenate([om, v], axis=1),
            np.concatenate([dom, dv], axis=1),
        )


class Circle(_Planar):
    """A circle of ``radius`` through the start, centre ``t_0 − radius e1``, one turn per
    ``period``, in the base-frame ``plane`` (e1, e2), orientation turning (see :class:`_Planar`)."""

    kind: ClassVar[str] = "circle"

    def _shape(self, th: float) -> tuple[float, float, float, float, float, float]:
        c, s = math.cos(th), math.sin(th)
        return c - 1.0, s, -s, c, -c, -s

    def _shape_np(self, th: Array) -> tuple[Array, ...]:
        c, s = np.cos(th), np.sin(th)
        return c - 1.0, s, -s, c, -c, -s


class Figure8(_Planar):
    """A figure eight (lemniscate of Gerono) centred on the start: ``d = r (sin θ e1 +
    ½ sin 2θ e2)``, width 2r along e1, height r along e2, one loop pair per ``period``."""

    kind: ClassVar[str] = "figure8"

    def _shape(self, th: float) -> tuple[float, float, float, float, float, float]:
        s, c = math.sin(th), math.cos(th)
        s2, c2 = math.sin(2.0 * th), math.cos(2.0 * th)
        return s, 0.5 * s2, c, c2, -s, -2.0 * s2

    def _shape_np(self, th: Array) -> tuple[Array, ...]:
        s, c = np.sin(th), np.cos(th)
        s2, c2 = np.sin(2.0 * th), np.cos(2.0 * th)
        return s, 0.5 * s2, c, c2, -s, -2.0 * s2


def make_trajectory(
    kind: str,
    x0: ArrayLike,
    *,
    target: ArrayLike | None = None,
    radius: float = 0.1,
    period: float = 5.0,
    tilt: float = 0.3,
    ramp: float = 1.0,
    velocity: ArrayLike = (0.02, 0.0, 0.0),
    plane: str = "xy",
    cycles: float | None = None,
) -> Trajectory:
    """A trajectory of ``kind`` (one of :data:`KINDS`) starting at ``x0`` (8,).

    ``pose`` needs ``target`` (8, or the command line's 7: ``x, y, z, qw, qx, qy, qz``) and
    uses ``ramp`` (0 = step); ``line`` uses ``velocity``
    (base frame, m/s; default 2 cm/s along base x, so a 10 s run stays in reach) and ``ramp``;
    ``circle``/``figure8`` use ``radius`` (m), ``period`` (s), ``tilt`` (rad), ``plane``
    and ``ramp``, and stop at rest after ``cycles`` periods when it is given (ramped out over
    the last ``ramp`` seconds). Bad values raise :class:`~dq_taskspace.errors.InvalidInput`
    naming them.
    """
    if not isinstance(kind, str) or kind not in KINDS:
        raise InvalidInput(
            f"trajectory: unknown kind {kind!r}; expected one of {', '.join(KINDS)}",
            name="trajectory",
            value=kind,
        )
    if kind == "pose":
        if target is None:
            raise InvalidInput("target: required for trajectory 'pose'", name="target")
        return PoseTarget(x0, target, ramp)
    if kind == "line":
        return Line(x0, velocity, ramp)
    if kind == "circle":
        return Circle(x0, radius, period, tilt, plane=plane, ramp=ramp, cycles=cycles)
    return Figure8(x0, radius, period, tilt, plane=plane, ramp=ramp, cycles=cycles)
