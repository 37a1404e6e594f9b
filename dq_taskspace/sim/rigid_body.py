"""The paper's free rigid body (eq. 22) and its planar SE(2) special case (Fig. 3).

Model (Han, Wei, Li 2008, eq. 10 and 22), with the convention the arm uses: the input is the
body-twist derivative itself (the paper's ``Û = ω̂̇ − f``, so ``f`` of eq. 24 cancels)::

    2 ẋ  = x ∘ ω̂          x = q + ε q°  unit dual quaternion, q° = ½ q ∘ p, p body frame
    ω̂̇   = a(t, x, ω̂)      ω̂ = ω + ε v   body twist [ω, v] (rad/s, m/s), paper order

``a`` is the output of a control law from :mod:`dq_taskspace.laws` (the same code the arm
uses), or any callable ``(t, x, twist) -> (6,)``.

Integration is geometric: for a constant body twist the exact flow is
``x(t + h) = x(t) ∘ exp(½ h ω̂)`` (:func:`dualquat.dq_exp_screw`), and the schemes below only
ever multiply ``x`` by such exponentials, so ``x`` stays a unit dual quaternion up to round-off
with **no renormalisation**:

* ``"euler"``: Lie–Euler, order 1.
* ``"cg2"``  : Crouch–Grossman with Heun's tableau (c = [0, 1], b = [½, ½]), order 2::

      K1 = a(t, x, w);              X2 = x ∘ exp(h w),   W2 = w + h K1
      K2 = a(t + h, X2, W2)
      x ← x ∘ exp(½h w) ∘ exp(½h W2);   w ← w + ½h (K1 + K2)

* ``"cg3"``  : the order-3 Crouch–Grossman (1993) method (c = [0, 3/4, 17/24],
  a21 = 3/4, a31 = 119/216, a32 = 17/108, b = [13/51, −2/3, 24/17]).

Products are taken on the right (body twists): stage ``i`` uses
``x ∘ exp(h a_i1 K1) ∘ exp(h a_i2 K2) ∘ …``, the mirror image of the left-acting CG methods.

The planar robot of Fig. 3 is the subgroup SE(2) ⊂ SE(3): rotation about z, translation in the
x–y plane. ``planar=True`` keeps the state in that subgroup by zeroing the out-of-plane input
components (ω_x, ω_y, v_z), as an omnidirectional planar robot can only actuate (ω_z, v_x, v_y).

The kinematic law of eq. (26), ``ω̂ = −2 k_p log x``, is here too (:func:`simulate_kinematic`):
it is a first-order law on the twist itself, which the acceleration-form laws of ``laws/`` do
not cover. Under it the rotation angle and ‖p‖ both decay as ``e^{−k_p t}`` exactly, so
``W = ½ R² = ½(φ² + ‖p‖²)`` of eq. (27) decays as ``e^{−2 k_p t}`` (the paper prints
``Ẇ = −k_p W``; see docs/paper.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from dq_taskspace.errors import InvalidInput, InvalidPose, SimulationError
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.sim.rigid_inputs import MAX_TWIST, project_unit, require_unit

__all__ = [
    "IDENTITY",
    "SCHEMES",
    "KinematicResult",
    "RigidBodyResult",
    "constant_reference",
    "double_cover_log_norm",
    "kinematic_twist",
    "lyapunov_w",
    "paper_fig1_start",
    "paper_line_reference",
    "path_length",
    "project_unit",
    "rotation_turned",
    "se2_coords",
    "se2_pose",
    "simulate",
    "simulate_kinematic",
    "swept_area_2d",
]

#: The identity pose Ô as an 8-vector (read-only).
IDENTITY = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
IDENTITY.setflags(write=False)

#: Crouch–Grossman tableaux (A strictly lower triangular, b, c).
_TABLEAUX: dict[str, tuple[tuple[tuple[float, ...], ...], tuple[float, ...], tuple[float, ...]]] = {
    "euler": ((), (1.0,), (0.0,)),
    "cg2": (((1.0,),), (0.5, 0.5), (0.0, 1.0)),
    "cg3": (
        ((0.75,), (119.0 / 216.0, 17.0 / 108.0)),
        (13.0 / 51.0, -2.0 / 3.0, 24.0 / 17.0),
        (0.0, 0.75, 17.0 / 24.0),
    ),
}
#: Available integration schemes.
SCHEMES: tuple[str, ...] = tuple(_TABLEAUX)

#: Mask of the SE(2) components of a 6-vector [ω, v]: ω_z, v_x, v_y.
_PLANAR = np.array([0.0, 0.0, 1.0, 1.0, 1.0, 0.0])

Accel = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


def _reference_type():
    from dq_taskspace.laws.base import Reference

    return Reference


class RigidBodyResult(NamedTuple):
    """A closed-loop run of the free rigid body (every array is a fresh copy)."""

    t: np.ndarray
    """(N,) time [s] of each recorded sample (the first is 0)."""
    x: np.ndarray
    """(N, 8) pose, unit dual quaternion [q, q°] (base ← body)."""
    twist: np.ndarray
    """(N, 6) body twist [ω (rad/s), v (m/s)]."""
    accel: np.ndarray
    """(N, 6) input ω̂̇ applied at each sample (the law's output) [rad/s², m/s²]."""
    x_ref: np.ndarray
    """(N, 8) reference pose x_d at each sample."""
    error: np.ndarray
    """(N, 8) pose error ê = x_d* ∘ x (paper eq. 17/36)."""
    log_error_norm: np.ndarray
    """(N,) double-cover-aware error size min(‖log ê‖, ‖log(−ê)‖), log as [½φn, ½p]."""
    lambda_switches: int
    """Number of λ flips of the law (0 for laws without λ)."""
    dt: float
    """Integration step [s]."""
    scheme: str
    """Integration scheme ("euler", "cg2" or "cg3")."""


class KinematicResult(NamedTuple):
    """A run of the kinematic law (26) / (29): the twist is the law's output."""

    t: np.ndarray
    """(N,) time [s]."""
    x: np.ndarray
    """(N, 8) pose, unit dual quaternion."""
    twist: np.ndarray
    """(N, 6) body twist [ω, v] commanded at each sample."""
    w: np.ndarray
    """(N,) Lyapunov function W of eq. (27) of λ x: ½(φ² + ‖p‖²)."""


# --------------------------------------------------------------------------------------------
# Input helpers
# --------------------------------------------------------------------------------------------


def _as_vec6(v: np.ndarray | None, name: str) -> np.ndarray:
    if v is None:
        return np.zeros(6)
    arr = np.array(v, dtype=float)
    if arr.shape != (6,) or not np.all(np.isfinite(arr)):
        raise InvalidInput(f"{name}: expected 6 finite numbers, got {v!r}", name=name, value=v)
    return arr


def paper_fig1_start() -> tuple[np.ndarray, np.ndarray, float]:
    """The initial pose of the paper's §4 / Fig. 1, as printed and projected.

    Returns ``(printed, projected, q_dot_qo)``: the printed 8 numbers, their projection onto
    the unit dual quaternions (:func:`dualquat.dq_normalize`: q/‖q‖, and q° minus its
    component along q, which drops the scalar part 2 q·q° of p = 2 q* q°), and q · q° of the
    printed numbers (≈ −0.276; 0 for a unit dual quaternion).
    """
    printed = np.array([-0.6628, 0.0885, 0.2654, 0.6946, 0.2079, 1.9701, 0.2111, -0.5300])
    projected, _ = project_unit(printed, name="paper q(0)")
    return printed, projected, float(printed[:4] @ printed[4:])


# --------------------------------------------------------------------------------------------
# References
# --------------------------------------------------------------------------------------------


def constant_reference(x_d: np.ndarray | None = None):
    """A callable ``t -> Reference`` holding the pose ``x_d`` (default Ô) at rest."""
    Reference = _reference_type()
    target = IDENTITY.copy() if x_d is None else require_unit(x_d, "target")
    ref = Reference(target, np.zeros(6), np.zeros(6))

    def reference(t: float):
        return ref

    return reference


def paper_line_reference(speed: float = 0.2):
    """The tracking reference q̂_dl(t) of the paper's §4, as a :class:`trajectory.Line`.

    ``x = y = z = speed·t`` in the base frame (a line along (1,1,1) at ‖v‖ = √3·speed,
    0.346 m/s for speed = 0.2) with the constant rotation 2 log q = (π/4)(1,1,1). Since the
    translation is along the rotation axis, p (body) = t (base) and the body twist is constant,
    ω̂_d = 0 + ε(speed, speed, speed), Ω̂_d = 0. With speed = 0.2 the coefficients are the
    printed (0.7775, 0.3631, 0.3631, 0.3631) + ε(−0.1089, 0.0777, 0.0777, 0.0777) t to 4 digits.
    """
    from dq_taskspace.trajectories.trajectory import Line

    q = np.asarray(dq.quat_exp(np.full(3, math.pi / 8.0)), dtype=float)  # log q = (π/8)(1,1,1)
    x0 = np.asarray(dq.dq_from_rt(q, np.zeros(3)), dtype=float)
    return Line(x0, np.full(3, float(speed)), ramp=0.0)


# --------------------------------------------------------------------------------------------
# Integrator
# --------------------------------------------------------------------------------------------


def _law_accel(law, reference) -> tuple[Accel, Callable]:
    """Wrap a laws/ Law and a reference into ``a(t, x, w)``; also returns the reference."""

    def accel(t: float, x: np.ndarray, w: np.ndarray) -> np.ndarray:
        return law.compute(x, w, reference(t)).accel

    return accel, reference


def _recent(reference: Callable) -> Callable:
    """``reference`` remembering its two latest evaluations: a step evaluates it at t and
    t + h and the log at t again (the same pure function at the same t: the same Reference)."""
    memo: list[tuple[float, Any]] = []

    def recent(t: float):
        for tm, r in memo:
            if tm == t:
                return r
        r = reference(t)
        memo.append((t, r))
        if len(memo) > 2:
            del memo[0]
        return r

    return recent


def _check_stiffness(law: Any, dt: float) -> None:
    """Refuse gains the step cannot resolve: ``max K_p · dt² ≤ 0.1`` and ``max K_d · dt ≤
    0.5`` (the explicit step of ẍ = −K_p x − K_d ẋ is unstable well before K_p dt² = 4; with
    these bounds the loop's time constants span several steps)."""
    kp = float(np.max(getattr(law, "kp", 0.0)))
    kd = float(np.max(getattr(law, "kd", 0.0)))
    if kp * dt * dt > 0.1 or kd * dt > 0.5:
        need = min(math.sqrt(0.1 / kp) if kp > 0 else math.inf, 0.5 / kd if kd > 0 else math.inf)
        raise InvalidInput(f"dt: {dt:g} s is too coarse for kp {kp:g}, kd {kd:g} (needs "
                           f"kp dt² <= 0.1 and kd dt <= 0.5: dt <= {need:.3g} s)", name="dt",
                           value=dt)  # fmt: skip


@np.errstate(over="ignore", invalid="ignore", divide="ignore")  # the caller checks finiteness
def _step(
    accel: Accel,
    t: float,
    x: np.ndarray,
    w: np.ndarray,
    h: float,
    tab,
    mask: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One Crouch–Grossman step; returns (x_next, w_next, K1 = accel at (t, x, w))."""
    A, b, c = tab
    if len(b) == 2 and A[0][0] == 1.0:  # cg2: both exponentials in one batched call
        k1 = np.asarray(accel(t, x, w), dtype=float)
        if mask is not None:
            k1 = k1 * mask
        w2 = w + h * k1
        # one twist per call: dq_exp_screw's plain-float path (the batched one costs more for
        # two twists than two scalar calls)
        e0, e1 = dq.dq_exp_screw((0.5 * h) * w), dq.dq_exp_screw((0.5 * h) * w2)
        xe = dq.dq_mul(x, e0)
        k2 = np.asarray(accel(t + h, dq.dq_mul(xe, e0), w2), dtype=float)
        if mask is not None:
            k2 = k2 * mask
        return np.asarray(dq.dq_mul(xe, e1), dtype=float), w + (0.5 * h) * (k1 + k2), k1
    ks: list[np.ndarray] = []
    ws: list[np.ndarray] = []
    for i in range(len(b)):
        if i == 0:
            xi, wi = x, w
        else:
            xi = x
            wi = w.copy()
            for j, aij in enumerate(A[i - 1]):
                if aij != 0.0:
                    xi = dq.dq_mul(xi, dq.dq_exp_screw((h * aij) * ws[j]))
                    wi = wi + (h * aij) * ks[j]
        k = np.asarray(accel(t + c[i] * h, xi, wi), dtype=float)
        if mask is not None:
            k = k * mask
        ws.append(wi)
        ks.append(k)
    x_next = x
    w_next = w.copy()
    for j, bj in enumerate(b):
        x_next = dq.dq_mul(x_next, dq.dq_exp_screw((h * bj) * ws[j]))
        w_next = w_next + (h * bj) * ks[j]
    return np.asarray(x_next, dtype=float), w_next, ks[0]


def _simulate_native(
    law: Any,
    x: np.ndarray,
    w: np.ndarray,
    duration: float,
    dt: float,
    target: np.ndarray | None,
    reference: Callable | None,
    accel: Accel | None,
    planar: bool,
    scheme: str,
    record_every: int,
) -> RigidBodyResult:
    """:func:`simulate` on the native backend (its arguments validated there)."""
    from dq_taskspace.native import NativeUnsupported, rigid_simulate

    if accel is not None or planar or scheme != "cg2" or record_every != 1:
        raise NativeUnsupported(
            "the native rigid body runs a law with scheme cg2, no accel callable, not planar, "
            "record_every 1"
        )
    _check_stiffness(law, dt)
    law.reset()
    ref = reference if reference is not None else constant_reference(target)(0.0).x_d
    log = rigid_simulate(law, x, w, round(duration / dt), dt, ref)
    return _result(log.t, log.x, log.twist, log.accel, log.x_ref, log.lambda_switches, dt, scheme)


def simulate(
    law,
    x0: np.ndarray,
    twist0: np.ndarray | None = None,
    *,
    duration: float,
    dt: float = 1e-3,
    target: np.ndarray | None = None,
    reference: Callable | None = None,
    accel: Accel | None = None,
    planar: bool = False,
    scheme: str = "cg2",
    record_every: int = 1,
    backend: str | None = "python",
) -> RigidBodyResult:
    """Integrate the free rigid body (22) in closed loop with ``law``.

    Args:
        law: a :class:`dq_taskspace.laws.base.Law` (reset here before the run), or ``None``
            when ``accel`` is given.
        x0: (8,) initial pose, a unit dual quaternion (project it first with
            :func:`project_unit`; a non-unit x0 raises :class:`InvalidPose`).
        twist0: (6,) initial body twist [ω, v] (default 0).
        duration: simulated time [s], > 0.
        dt: integration step [s], > 0.
        target: (8,) regulation target (default Ô); mutually exclusive with ``reference``.
        reference: a callable ``t -> Reference`` (a ``trajectory.Trajectory`` or
            :func:`paper_line_reference`) for tracking.
        accel: optional ``(t, x, twist) -> (6,)`` used instead of ``law.compute`` (e.g. an
            open-loop input); the reference still defines the recorded error.
        planar: keep the motion in SE(2) (zero the ω_x, ω_y, v_z input components).
        scheme: "euler", "cg2" (default) or "cg3".
        record_every: keep every n-th sample (the last step is always kept).
        backend: ``"python"`` (this loop, the reference), ``"native"`` or None (native when
            built, else this loop with a warning, as every job's ``--backend``): the same loop
            compiled (:func:`dq_taskspace.native.rigid_simulate`; the same run to round-off),
            for a law of :mod:`dq_taskspace.laws` with scheme ``cg2``, no ``accel``, not
            ``planar``, ``record_every`` 1 and a target or a Cartesian trajectory; other
            combinations raise :class:`~dq_taskspace.native.NativeUnsupported`. The law object
            is only read there (its λ state stays reset; the switches are in the result).

    Raises:
        InvalidInput / InvalidPose: bad arguments. SimulationError: the state became non-finite.
    """
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise InvalidInput(f"duration must be a positive number of seconds, got {duration!r}")
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and 0 < dt <= duration):
        raise InvalidInput(f"dt must be in (0, duration], got {dt!r}", name="dt", value=dt)
    if scheme not in _TABLEAUX:
        raise InvalidInput(f"scheme {scheme!r} unknown; choose from {SCHEMES}", name="scheme")
    if int(record_every) < 1:
        raise InvalidInput(f"record_every must be >= 1, got {record_every!r}")
    if target is not None and reference is not None:
        raise InvalidInput("give either target or reference, not both", name="target")
    x = require_unit(x0, "x0")
    w = _as_vec6(twist0, "twist0")
    if np.abs(w).max() > MAX_TWIST:
        raise InvalidInput(f"twist0: components must be within ±{MAX_TWIST:g} rad/s, m/s, got "
                           f"{w.tolist()}", name="twist0", value=twist0)  # fmt: skip
    mask = _PLANAR if planar else None
    if planar:
        off = np.abs(x[[1, 2, 4, 7]]).max()
        if off > 1e-12:
            raise InvalidPose(
                f"x0: {x.tolist()} is not in SE(2) (needs q_x = q_y = q°_w = q°_z = 0)", name="x0"
            )
        w = w * _PLANAR
    if reference is not None and not callable(reference):
        raise InvalidInput(f"reference: expected a callable t -> Reference (a Trajectory), got "
                           f"{type(reference).__name__}", name="reference")  # fmt: skip
    if law is None and accel is None:
        raise InvalidInput("simulate needs a law or an accel callable", name="law")
    if backend != "python":
        from dq_taskspace.native import resolve_backend

        backend = resolve_backend(backend)  # refuses an unknown name, warns when not built
    if backend == "native":
        return _simulate_native(law, x, w, duration, dt, target, reference, accel, planar,
                                scheme, int(record_every))  # fmt: skip
    ref = _recent(reference if reference is not None else constant_reference(target))
    if accel is None:
        _check_stiffness(law, dt)
        law.reset()
        fn, _ = _law_accel(law, ref)
    else:
        if law is not None:
            law.reset()
        fn = accel
    tab = _TABLEAUX[scheme]
    n_steps = round(duration / dt)
    every = int(record_every)
    idx = list(range(0, n_steps + 1, every))
    if idx[-1] != n_steps:
        idx.append(n_steps)
    n_rec = len(idx)
    ts = np.empty(n_rec)
    xs = np.empty((n_rec, 8))
    tw = np.empty((n_rec, 6))
    ac = np.empty((n_rec, 6))
    xr = np.empty((n_rec, 8))
    k = 0
    for step in range(n_steps + 1):
        t = step * dt
        if step == n_steps:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                a = np.asarray(fn(t, x, w), dtype=float)
            if mask is not None:
                a = a * mask
            x_next = w_next = None
        else:
            x_next, w_next, a = _step(fn, t, x, w, dt, tab, mask)
        if k < n_rec and idx[k] == step:
            ts[k] = t
            xs[k] = x
            tw[k] = w
            ac[k] = a
            xr[k] = ref(t).x_d
            k += 1
        if x_next is None:
            break
        if not (np.all(np.isfinite(x_next)) and np.all(np.isfinite(w_next))):
            raise SimulationError(f"rigid body state became non-finite at t = {t + dt:.6g} s")
        x, w = x_next, w_next
    switches = int(getattr(law, "lambda_switches", 0)) if law is not None else 0
    return _result(ts, xs, tw, ac, xr, switches, dt, scheme)


def _result(
    t: np.ndarray,
    x: np.ndarray,
    twist: np.ndarray,
    accel: np.ndarray,
    x_ref: np.ndarray,
    switches: int,
    dt: float,
    scheme: str,
) -> RigidBodyResult:
    """The :class:`RigidBodyResult` of recorded rows (both backends): the error ê = x_d* ∘ x
    and its double-cover-aware size are formed here."""
    err = np.asarray(dq.dq_error(x_ref, x), dtype=float)
    return RigidBodyResult(
        t=t,
        x=x,
        twist=twist,
        accel=accel,
        x_ref=x_ref,
        error=err,
        log_error_norm=double_cover_log_norm(err),
        lambda_switches=switches,
        dt=float(dt),
        scheme=scheme,
    )


# --------------------------------------------------------------------------------------------
# Kinematic law (26) and (29)
# --------------------------------------------------------------------------------------------


def kinematic_twist(
    x: np.ndarray, kp: float | np.ndarray, lam: float = 1.0, *, printed: bool = False
) -> np.ndarray:
    """The kinematic laws of §3.1: ω̂ = −2 K_p ∘ log(λ x) (corrected eq. 29; λ = 1 is eq. 26).

    With ``printed=True`` it is eq. (29) as printed, ω̂ = −2 K_p ∘ λ log(λ x). Since
    −x satisfies the same kinematics (2 (λx)˙ = (λx) ω̂), only the corrected form drives λx to
    Ô; the printed form with λ = −1 is a positive feedback on log(−x).
    """
    kp6 = np.broadcast_to(np.asarray(kp, dtype=float), (6,))
    r = np.asarray(dq.dq_log(lam * np.asarray(x, dtype=float)), dtype=float)
    return (-2.0 * (lam if printed else 1.0)) * kp6 * r


def lyapunov_w(x: np.ndarray) -> np.ndarray:
    """W of eq. (27) evaluated as a real number: ½ R² = 2 ‖log x‖² = ½(φ² + ‖p‖²).

    (The paper's inner product 4 log x · log x is a dual number; its real and dual parts
    are added here, i.e. the special dot product with K = 1.)
    """
    r = np.asarray(dq.dq_log(np.asarray(x, dtype=float)), dtype=float)
    return 2.0 * np.sum(r * r, axis=-1)


def simulate_kinematic(
    x0: np.ndarray,
    kp: float | np.ndarray,
    *,
    duration: float,
    dt: float = 1e-3,
    lam: float | None = 1.0,
    printed: bool = False,
    scheme: str = "cg2",
) -> KinematicResult:
    """Integrate 2ẋ = x ω̂ under the kinematic law ω̂ = −2 K_p ∘ log(λ x) (eq. 26 / 29).

    ``lam=None`` picks λ from x0 as eq. (28) does; ``printed=True`` uses the printed sign of
    eq. (29). The step is the Crouch–Grossman scheme of :func:`simulate` applied to the
    first-order system (the twist is re-evaluated at each stage).
    """
    if scheme not in _TABLEAUX:
        raise InvalidInput(f"scheme {scheme!r} unknown; choose from {SCHEMES}", name="scheme")
    if not (math.isfinite(duration) and duration > 0 and math.isfinite(dt) and 0 < dt <= duration):
        raise InvalidInput(f"need 0 < dt <= duration, got dt={dt!r}, duration={duration!r}")
    x = require_unit(x0, "x0")
    if lam is None:
        lam = 1.0 if x[0] >= 0 else -1.0
    A, b, _ = _TABLEAUX[scheme]
    n = round(duration / dt)
    xs = np.empty((n + 1, 8))
    tw = np.empty((n + 1, 6))
    for step in range(n + 1):
        k1 = kinematic_twist(x, kp, lam, printed=printed)
        xs[step] = x
        tw[step] = k1
        if step == n:
            break
        ks = [k1]
        for i in range(1, len(b)):
            xi = x
            for j, aij in enumerate(A[i - 1]):
                xi = dq.dq_mul(xi, dq.dq_exp_screw((dt * aij) * ks[j]))
            ks.append(kinematic_twist(xi, kp, lam, printed=printed))
        for j, bj in enumerate(b):
            x = dq.dq_mul(x, dq.dq_exp_screw((dt * bj) * ks[j]))
        x = np.asarray(x, dtype=float)
    return KinematicResult(t=np.arange(n + 1) * dt, x=xs, twist=tw, w=lyapunov_w(lam * xs))


# --------------------------------------------------------------------------------------------
# Measures of a trace
# --------------------------------------------------------------------------------------------


def double_cover_log_norm(e: np.ndarray) -> np.ndarray:
    """min(‖log e‖, ‖log(−e)‖) with log = [½φn, ½p] (eq. 14): 0 at both Ô and −Ô."""
    e = np.asarray(e, dtype=float)
    a = np.linalg.norm(np.asarray(dq.dq_log(e), dtype=float), axis=-1)
    b = np.linalg.norm(np.asarray(dq.dq_log(-e), dtype=float), axis=-1)
    return np.minimum(a, b)


def path_length(x: np.ndarray) -> float:
    """Length [m] of the base-frame path of the origin of the body along the trace (N, 8)."""
    t = np.asarray(dq.dq_translation(np.asarray(x, dtype=float)), dtype=float)
    return float(np.sum(np.linalg.norm(np.diff(t, axis=0), axis=-1)))


def rotation_turned(x: np.ndarray) -> float:
    """Total angle [rad] turned along the trace: Σ angle(q_k* q_{k+1})."""
    q = np.asarray(x, dtype=float)[:, :4]
    rel = np.asarray(dq.quat_mul(dq.quat_conj(q[:-1]), q[1:]), dtype=float)
    return float(np.sum(np.asarray(dq.rotation_angle(rel), dtype=float)))


# --------------------------------------------------------------------------------------------
# SE(2)
# --------------------------------------------------------------------------------------------


def se2_pose(x: float, y: float, theta: float) -> np.ndarray:
    """The unit dual quaternion of the planar pose: base-frame position (x, y, 0), heading θ
    about z. (The paper writes p = (x, y, 0) with its body-frame p; the starts of Fig. 3,
    (±1, 0), (0, ±1) at heading π/2, are the same set in either reading.)"""
    q = np.array([math.cos(theta / 2.0), 0.0, 0.0, math.sin(theta / 2.0)])
    return np.asarray(dq.dq_from_rt(q, np.array([x, y, 0.0])), dtype=float)


def se2_coords(x: np.ndarray) -> np.ndarray:
    """(N, 8) planar poses -> (N, 3) [x, y, θ] (base frame; θ unwrapped along the trace)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    t = np.asarray(dq.dq_translation(x), dtype=float)
    theta = np.unwrap(2.0 * np.arctan2(x[:, 3], x[:, 0]))
    return np.column_stack([t[:, 0], t[:, 1], theta])


def swept_area_2d(
    x: np.ndarray,
    *,
    length: float = 0.2,
    width: float = 0.1,
    cell: float = 0.002,
) -> tuple[float, np.ndarray, tuple[float, float]]:
    """Area [m²] swept by a ``length × width`` rectangle (long side along the body x axis,
    centred on the body origin) moving along the planar trace ``x`` (N, 8).

    The footprint is rasterised on a square grid of ``cell`` metres (a cell counts when its
    centre is inside the rectangle) at poses spaced so that no point of the footprint moves
    more than half a cell between two rasterised poses: samples of the trace that moved less
    are skipped, and screw-interpolated (ScLERP) poses are inserted where a step moved more,
    so the union has no gaps.

    Returns ``(area_m2, mask, (x_min, y_min))``: the occupancy raster (rows = y, columns = x,
    cell (r, c) covering [x_min + c·cell, +cell) × [y_min + r·cell, +cell)) and its origin.
    """
    if not (length > 0 and width > 0 and cell > 0):
        raise InvalidInput(f"length, width, cell must be > 0, got {(length, width, cell)}")
    xs = np.atleast_2d(np.asarray(x, dtype=float))
    c = se2_coords(xs)
    radius = 0.5 * math.hypot(length, width)
    step = 0.5 * cell
    move = np.linalg.norm(np.diff(c[:, :2], axis=0), axis=1) + np.abs(np.diff(c[:, 2])) * radius
    # keep a sample once the motion accumulated since the last kept one reaches `step`
    keep = [0]
    acc = 0.0
    for k, m in enumerate(move, start=1):
        acc += m
        if acc >= step or k == len(xs) - 1:
            keep.append(k)
            acc = 0.0
    kept = xs[keep]
    ck = c[keep]
    gap = np.linalg.norm(np.diff(ck[:, :2], axis=0), axis=1) + np.abs(np.diff(ck[:, 2])) * radius
    n_sub = np.maximum(1, np.ceil(gap / step).astype(int))
    pieces = [kept[:1]]
    if n_sub.size:
        pair = np.repeat(np.arange(len(kept) - 1), n_sub)
        starts = np.concatenate([[0], np.cumsum(n_sub)[:-1]])
        s = (np.arange(pair.size) - np.repeat(starts, n_sub) + 1) / np.repeat(n_sub, n_sub)
        pieces.append(np.asarray(dq.sclerp(kept[pair], kept[pair + 1], s), dtype=float))
    poses = se2_coords(np.concatenate(pieces))
    nb = math.ceil(radius / cell) + 1
    x_min = float(poses[:, 0].min()) - (nb + 1) * cell
    y_min = float(poses[:, 1].min()) - (nb + 1) * cell
    shape = (
        math.ceil((poses[:, 1].max() - y_min) / cell) + nb + 2,
        math.ceil((poses[:, 0].max() - x_min) / cell) + nb + 2,
    )
    mask = np.zeros(shape, dtype=bool)
    off = np.arange(-nb, nb + 1)
    hl, hw = 0.5 * length, 0.5 * width
    chunk = max(1, 2_000_000 // off.size**2)
    for i in range(0, len(poses), chunk):
        p = poses[i : i + chunk]
        ci = np.floor((p[:, 0] - x_min) / cell).astype(int)
        cj = np.floor((p[:, 1] - y_min) / cell).astype(int)
        cols = ci[:, None] + off  # (n, m)
        rows = cj[:, None] + off
        dx = (x_min + (cols + 0.5) * cell - p[:, :1])[:, None, :]  # (n, 1, m)
        dy = (y_min + (rows + 0.5) * cell - p[:, 1:2])[:, :, None]  # (n, m, 1)
        co = np.cos(p[:, 2])[:, None, None]
        si = np.sin(p[:, 2])[:, None, None]
        inside = (np.abs(co * dx + si * dy) <= hl) & (np.abs(co * dy - si * dx) <= hw)
        n_idx, r_idx, c_idx = np.nonzero(inside)
        mask[rows[n_idx, r_idx], cols[n_idx, c_idx]] = True
    return float(mask.sum()) * cell * cell, mask, (x_min, y_min)
