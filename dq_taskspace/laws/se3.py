"""SE(3)-logarithm PD tracking law (Bullo & Murray 1995) in the same acceleration form.

The dq law of :mod:`.dq` with the SE(3) logarithm of the error in place of ``2 log(λê)``::

    ω̂̇* = U_tr − K_p ∘ log6(T_d⁻¹ T) − K_d ∘ ω̂_e

``log6(T_d⁻¹ T) = [θ, ρ]`` (paper order; ``pin.log6`` with its halves swapped,
:func:`dq_taskspace.geometry.dualquat.dq_log_screw`): θ the rotation vector of ``R_e = R_dᵀ R`` with
angle in [0, π] (so the law switches sheets at a half turn, no hysteresis), and
``ρ = V(θ)⁻¹ t_e`` the twist coordinates of the error, which couple rotation and translation
(``t_e = R_e p_e`` is the error's translation in the reference frame). ``U_tr`` and ``ω̂_e`` are
those of eq. 38–39, so ``ω̂̇_e = −K_p∘ξ − K_d∘ω̂_e`` with ξ the error twist.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

from dq_taskspace.errors import require_own_maths
from dq_taskspace.geometry._fast import rotation_log
from dq_taskspace.laws._kernel import error_terms, law_output
from dq_taskspace.laws.base import Array, Law, LawOutput, Reference

__all__ = ["SE3Law"]


def se3_log_terms(
    qw: float, qx: float, qy: float, qz: float, te0: float, te1: float, te2: float
) -> tuple[float, float, float, float, float, float]:
    """``log6`` in paper order ``[θ, ρ]`` of the pose (q, t) (unit q, t base frame).

    ``ρ = t − ½ θ × t + c θ × (θ × t)`` with ``c = (1 − (φ/2) cot(φ/2)) / φ²`` (series
    ``1/12 + φ²/720`` near 0); q and −q give the same result.
    """
    if qw < 0.0:
        qw, qx, qy, qz = -qw, -qx, -qy, -qz
    t0, t1, t2 = rotation_log(qw, qx, qy, qz)
    phi2 = t0 * t0 + t1 * t1 + t2 * t2
    if phi2 < 1e-8:
        c = 1.0 / 12.0 + phi2 / 720.0
    else:
        s = math.sqrt(qx * qx + qy * qy + qz * qz)
        half = math.atan2(s, qw)
        c = (1.0 - half * qw / s) / phi2
    a0 = t1 * te2 - t2 * te1
    a1 = t2 * te0 - t0 * te2
    a2 = t0 * te1 - t1 * te0
    return (
        t0,
        t1,
        t2,
        te0 - 0.5 * a0 + c * (t1 * a2 - t2 * a1),
        te1 - 0.5 * a1 + c * (t2 * a0 - t0 * a2),
        te2 - 0.5 * a2 + c * (t0 * a1 - t1 * a0),
    )


class SE3Law(Law):
    """``ω̂̇* = U_tr − K_p∘log6(T_d⁻¹T) − K_d∘ω̂_e`` (Bullo & Murray's SE(3) PD, body frame)."""

    name: ClassVar[str] = "se3"

    def native_config(self) -> dict[str, Any]:
        """This law's keys of the compiled core's config (the protocol of
        :mod:`dq_taskspace.laws.base`); :class:`~dq_taskspace.errors.NativeUnsupported` when a
        subclass overrides its maths."""
        require_own_maths(self, SE3Law, "compute")
        return self._native_keys(1)

    def compute(self, x: Array, twist: Array, ref: Reference) -> LawOutput:
        """Desired body-twist derivative (EE frame, [rad/s², m/s²])."""
        (qw, qx, qy, qz, p0, p1, p2, e0, e1, e2, f0, f1, f2,
         u0, u1, u2, u3, u4, u5, _, _, _,
         r00, r01, r02, r10, r11, r12, r20, r21, r22) = error_terms(
            x, twist, ref.x_d, ref.twist_d, ref.dtwist_d)  # fmt: skip
        # t_e = R_e p_e: translation of ê in the reference frame
        g0, g1, g2, h0, h1, h2 = se3_log_terms(
            qw, qx, qy, qz,
            r00 * p0 + r01 * p1 + r02 * p2,
            r10 * p0 + r11 * p1 + r12 * p2,
            r20 * p0 + r21 * p1 + r22 * p2,
        )  # fmt: skip
        k0, k1, k2, k3, k4, k5 = self._kp
        d0, d1, d2, d3, d4, d5 = self._kd
        return law_output(
            (
                u0 - k0 * g0 - d0 * e0,
                u1 - k1 * g1 - d1 * e1,
                u2 - k2 * g2 - d2 * e2,
                u3 - k3 * h0 - d3 * f0,
                u4 - k4 * h1 - d4 * f1,
                u5 - k5 * h2 - d5 * f2,
            ),
            p0, p1, p2, qw, qx, qy, qz,
        )  # fmt: skip
