"""The shared interface of the task-space laws: reference in, desired body-twist derivative out.

Every law maps the end-effector pose ``x`` (unit dual quaternion, DESIGN.md §3), its body twist
``ω̂ = [ω, v]`` (EE frame, Pinocchio LOCAL, paper eq. 11) and a :class:`Setpoint` (pose ``x_d``,
its body twist ``ω̂_d`` and the derivative ``Ω̂_d`` of that twist) to the desired derivative
``ω̂̇*`` of the body twist, in the EE frame, paper order ``[angular, linear]``. The torque QP
realises ``J q̈ + J̇ q̇ = ω̂̇*`` (Pinocchio's LOCAL spatial acceleration, not the classical one).

Gains ``K_p``, ``K_d`` are 6-vectors in the paper's order ``(k1, k2, k3 | k4, k5, k6)`` =
``(rotation | translation)``; a scalar means all six equal. They act component-wise on the
6-vector of the error, whose half-sums are the paper's special dot product (eq. 6).

**The native protocol.** A built-in piece (the four laws here, the trajectories of
:mod:`dq_taskspace.trajectories.trajectory`, the joint route's
:class:`~dq_taskspace.trajectories.joint_route.JointPath`, the
:class:`~dq_taskspace.control.observer.MomentumObserver`, the
:class:`~dq_taskspace.qp.torque_qp.TorqueQP` and its default constraints) defines one public
method, ``native_config(self) -> dict[str, Any]``: the flat keys it contributes to the compiled
core's configuration dict (its parameters, handed over once when a native controller is
built), or :class:`~dq_taskspace.errors.NativeUnsupported` with a one-line reason when it
cannot run natively — in particular when a subclass overrides the piece's maths (decided in the
piece's own module, :func:`~dq_taskspace.errors.require_own_maths`). :mod:`dq_taskspace.native`
reads nothing else of these objects. A law of your own (a :class:`Law` subclass implementing
:meth:`Law.compute`, as ``examples/custom_law.py``) has no ``native_config`` and runs on the
Python path; the job's ``backend`` is then ``"python"`` and its ``notes`` say why.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dq_taskspace._checks import gain
from dq_taskspace.geometry import dualquat as dq

__all__ = [
    "Law",
    "LawOutput",
    "Reference",
    "Setpoint",
    "TrackingError",
    "tracking_error",
    "validate_gain",
]

Array = NDArray[np.float64]


class Setpoint(NamedTuple):
    """What the law tracks at one instant: the desired pose, body twist and its derivative
    (all frames as in DESIGN.md §3). A trajectory's ``sample(t)`` returns one."""

    x_d: Array
    """(8,) reference pose, unit dual quaternion ``q_d + ε ½ q_d ∘ p_d``."""
    twist_d: Array
    """(6,) reference body twist ``ω̂_d = 2 x_d* ẋ_d = [ω_d, v_d]`` in the reference frame
    (rad/s, m/s)."""
    dtwist_d: Array
    """(6,) its time derivative ``Ω̂_d = dω̂_d/dt`` in the same frame (rad/s², m/s²)."""


#: The former name of :class:`Setpoint` (deprecated: "reference" also names the trajectories'
#: package and the Python backend); the same class, kept for one release.
Reference = Setpoint


class LawOutput(NamedTuple):
    """What a law returns for one pose."""

    accel: Array
    """(6,) desired body-twist derivative ``ω̂̇* = [ω̇, v̇]`` in the EE frame (rad/s², m/s²);
    the LOCAL spatial acceleration ``J q̈ + J̇ q̇`` the QP should realise."""
    position_error_m: float
    """``|t − t_d|``, base-frame translation error (m)."""
    orientation_error_rad: float
    """Angle of ``q_d* ∘ q`` in [0, π] (rad), double-cover aware."""


class TrackingError(NamedTuple):
    """The error kinematics of the tracking problem at one pose (paper eq. 36–39), EE frame."""

    e: Array
    """(8,) ``ê = x_d* ∘ x`` (eq. 36): the pose seen from the reference."""
    twist_d: Array
    """(6,) ``W = Ad_{ê*} ω̂_d``: the reference twist seen in the EE frame."""
    twist_e: Array
    """(6,) ``ω̂_e = ω̂ − W`` (eq. 38)."""
    u: Array
    """(6,) ``U_tr = Ad_{ê*} Ω̂_d + W × ω̂_e`` (eq. 39, ``×`` the dual cross product)."""
    p_e: Array
    """(3,) body-frame translation of ê, ``p_e = Rᵀ(t − t_d)`` [m]."""

    def output(self, accel: Array) -> LawOutput:
        """The :class:`LawOutput` of every law: ``accel`` with the error report
        ``|p_e| = |t − t_d|`` [m] and the angle of ``q_e`` [rad]."""
        return LawOutput(
            accel, float(np.linalg.norm(self.p_e)), float(dq.rotation_angle(self.e[:4]))
        )


def tracking_error(x: Array, twist: Array, ref: Reference) -> TrackingError:
    """:class:`TrackingError` for the pose ``x`` (8,), body twist ``twist`` (6,) and ``ref``
    (with :mod:`dq_taskspace.geometry.dualquat`'s algebra)."""
    e = dq.dq_error(ref.x_d, x)
    p_e = dq.dq_translation_body(e)
    # Ad_{ê*} [l, m] = [R_eᵀ l, R_eᵀ m + (R_eᵀ l) × p_e] for ω̂_d and Ω̂_d at once
    r = dq.quat_rotate(dq.quat_conj(e[:4]), np.reshape((*ref.twist_d, *ref.dtwist_d), (4, 3)))
    ang = r[0::2]
    lin = r[1::2] + dq.cross(ang, p_e)
    w = np.concatenate((ang[0], lin[0]))  # Ad_{ê*} ω̂_d
    we = twist - w
    u = np.concatenate((ang[1], lin[1])) + dq.dual_cross(w, we)  # Ad_{ê*} Ω̂_d + W × ω̂_e
    return TrackingError(e, w, we, u, p_e)


def short_rotation_log(e: Array) -> Array:
    """θ = log3 of the rotation of the unit (dual) quaternion ``e`` (its first four numbers):
    the rotation vector with angle in [0, π] (``e`` and ``−e`` give the same θ) [rad]."""
    q = e[:4] if e[0] >= 0.0 else -e[:4]
    return 2.0 * dq.quat_log(q)


def validate_gain(value: ArrayLike, name: str) -> tuple[float, ...]:
    """A gain as six floats in the paper's order: a scalar means six equal values.

    Raises :class:`~dq_taskspace.errors.InvalidInput` naming ``name`` and the value unless the
    gain is one or six finite numbers, all in (0, :data:`~dq_taskspace._checks.MAX_GAIN`]
    (1e6: beyond it no sampled loop is stable and the numbers overflow). The one gain check
    (:func:`dq_taskspace._checks.gain`).
    """
    return gain(value, name)


class Law(ABC):
    """A task-space law ``(x, ω̂, reference) -> ω̂̇*`` with PD gains ``K_p``, ``K_d``.

    Subclasses implement :meth:`compute` (the hot path: no validation) and
    may keep state between calls (the λ switch of the dq law); :meth:`reset` forgets it.
    """

    name: ClassVar[str]

    def __init__(self, kp: ArrayLike, kd: ArrayLike) -> None:
        self._kp = validate_gain(kp, "kp")
        self._kd = validate_gain(kd, "kd")

    @property
    def kp(self) -> Array:
        """(6,) proportional gains, paper order (a copy)."""
        return np.array(self._kp)

    @property
    def kd(self) -> Array:
        """(6,) derivative gains, paper order (a copy)."""
        return np.array(self._kd)

    def reset(self) -> None:  # noqa: B027 - stateless laws need nothing
        """Forget any state kept between calls (start of a new run)."""

    @property
    def lambda_switches(self) -> int:
        """Number of λ flips since construction / :meth:`reset` (0 for laws without λ)."""
        return 0

    @abstractmethod
    def compute(self, x: Array, twist: Array, ref: Reference) -> LawOutput:
        """Desired body-twist derivative for pose ``x`` (8,), body twist ``twist`` (6,)."""

    def _native_keys(
        self, kind: int, *, delta: float = 0.2, paper_sign: bool = False, iso: bool = True
    ) -> dict[str, Any]:
        """The law keys of the compiled core's config (``kind``: the core's law code; dq 0,
        se3 1, geodesic 2, decoupled 3), for the built-in laws' ``native_config``."""
        return {
            "law_kind": kind,
            "kp": list(self._kp),
            "kd": list(self._kd),
            "delta": float(delta),
            "paper_sign": int(bool(paper_sign)),
            "iso": int(bool(iso)),
        }

    def __repr__(self) -> str:
        return f"{type(self).__name__}(kp={list(self._kp)}, kd={list(self._kd)})"
