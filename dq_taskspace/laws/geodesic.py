"""Double-geodesic tracking law: rotation on SO(3), translation in the base frame, separately.

Rotation (the geodesic of SO(3)): with ``R_e = R_dᵀ R`` and ``θ = log3(R_e)`` (angle in [0, π],
the short way; switches sheet at a half turn), ``ω_e = ω − R_eᵀ ω_d`` and the real part of
``U_tr`` (``R_eᵀ Ω_d,ω + (R_eᵀ ω_d) × ω_e``)::

    ω̇* = U_tr,ω − K_p,a ∘ θ − K_d,a ∘ ω_e                (EE frame)

Translation (the straight line of R³), in the BASE frame, with ``t_d``, ``ṫ_d = R_d v_d`` and
``ẗ_d = R_d (Ω_d,v + ω_d × v_d)`` from the reference::

    ẗ* = ẗ_d − K_p,b ∘ (t − t_d) − K_d,b ∘ (ṫ − ṫ_d)      (base frame, gains on base axes)
    v̇* = Rᵀ ẗ* − ω × v                                     (since ṫ = R v)

The rotation part equals that of the se3 law (and of the dq law on the short sheet, λ q_e,w ≥ 0);
the translation error does not see the rotation at all. In regulation from rest the origin of
the EE frame moves on a straight line. Near the reference it agrees with the other laws to
first order only while the reference frame does not rotate (ω_d = Ω_d,ω = 0); otherwise the
base-frame PD, seen in the body frame, adds the first-order rotating-frame terms
``−W×(W×p_e) − 2W×v_e − A×p_e − k_d W×p_e`` (``W = R_eᵀω_d``, ``A = R_eᵀΩ_d,ω``; isotropic
gains), with the same convergence rate (``|t − t_d| = |p_e|``).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from dq_taskspace.errors import require_own_maths
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.laws.base import (
    Array,
    Law,
    LawOutput,
    Reference,
    short_rotation_log,
    tracking_error,
)

__all__ = ["GeodesicLaw"]


class GeodesicLaw(Law):
    """Double-geodesic PD: SO(3) log for rotation, base-frame ``t − t_d`` for translation."""

    name: ClassVar[str] = "geodesic"

    def native_config(self) -> dict[str, Any]:
        """This law's keys of the compiled core's config (the protocol of
        :mod:`dq_taskspace.laws.base`); :class:`~dq_taskspace.errors.NativeUnsupported` when a
        subclass overrides its maths."""
        require_own_maths(self, GeodesicLaw, "compute")
        return self._native_keys(2, iso=self._iso)

    def __init__(self, kp: ArrayLike, kd: ArrayLike) -> None:
        super().__init__(kp, kd)
        # with isotropic translation gains Rᵀ K (R u) = K u: skip forming R
        self._iso = len(set(self._kp[3:])) == 1 and len(set(self._kd[3:])) == 1

    def compute(self, x: Array, twist: Array, ref: Reference) -> LawOutput:
        """Desired body-twist derivative (EE frame, [rad/s², m/s²])."""
        err = tracking_error(x, twist, ref)
        kp, kd = np.asarray(self._kp), np.asarray(self._kd)
        rot = err.u[:3] - kp[:3] * short_rotation_log(err.e) - kd[:3] * err.twist_e[:3]
        od, ld, Ld = ref.twist_d[:3], ref.twist_d[3:], ref.dtwist_d[3:]
        w, v = twist[:3], twist[3:]
        # R_eᵀ (R_e = R_dᵀ R) of Ω_v + ω_d × v_d (= Rᵀ ẗ_d) and of v_d
        a, r_ld = dq.quat_rotate(dq.quat_conj(err.e[:4]), np.stack((Ld + dq.cross(od, ld), ld)))
        g = v - r_ld  # Rᵀ(ṫ − ṫ_d)
        if self._iso:  # Rᵀ K R = K
            b = kp[3] * err.p_e + kd[3] * g
        else:  # Rᵀ (K_p ∘ (R p_e) + K_d ∘ (R g)), R the rotation of x
            rp, rg = dq.quat_rotate(x[:4], np.stack((err.p_e, g)))
            b = dq.quat_rotate(dq.quat_conj(x[:4]), kp[3:] * rp + kd[3:] * rg)
        return err.output(np.concatenate((rot, a - b - dq.cross(w, v))))
