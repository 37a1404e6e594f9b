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

from numpy.typing import ArrayLike

from dq_taskspace.errors import require_own_maths
from dq_taskspace.geometry._fast import as_floats, rotation_log
from dq_taskspace.laws._kernel import error_terms, law_output
from dq_taskspace.laws.base import Array, Law, LawOutput, Reference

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
        (qw, qx, qy, qz, p0, p1, p2, e0, e1, e2, _, _, _,
         u0, u1, u2, _, _, _, _, _, _,
         r00, r01, r02, r10, r11, r12, r20, r21, r22) = error_terms(
            x, twist, ref.x_d, ref.twist_d, ref.dtwist_d)  # fmt: skip
        w0, w1, w2, v0, v1, v2 = as_floats(twist)
        o0, o1, o2, l0, l1, l2 = as_floats(ref.twist_d)
        _, _, _, L0, L1, L2 = as_floats(ref.dtwist_d)
        if qw < 0.0:
            th0, th1, th2 = rotation_log(-qw, -qx, -qy, -qz)
        else:
            th0, th1, th2 = rotation_log(qw, qx, qy, qz)
        # R_eᵀ (Ω_v + ω_d × v_d) = Rᵀ ẗ_d
        m0 = L0 + (o1 * l2 - o2 * l1)
        m1 = L1 + (o2 * l0 - o0 * l2)
        m2 = L2 + (o0 * l1 - o1 * l0)
        a0 = r00 * m0 + r10 * m1 + r20 * m2
        a1 = r01 * m0 + r11 * m1 + r21 * m2
        a2 = r02 * m0 + r12 * m1 + r22 * m2
        # Rᵀ(ṫ − ṫ_d) = v − R_eᵀ v_d
        g0 = v0 - (r00 * l0 + r10 * l1 + r20 * l2)
        g1 = v1 - (r01 * l0 + r11 * l1 + r21 * l2)
        g2 = v2 - (r02 * l0 + r12 * l1 + r22 * l2)
        k0, k1, k2, k3, k4, k5 = self._kp
        d0, d1, d2, d3, d4, d5 = self._kd
        if self._iso:
            b0 = k3 * p0 + d3 * g0
            b1 = k3 * p1 + d3 * g1
            b2 = k3 * p2 + d3 * g2
        else:
            # Rᵀ (K_p ∘ (R p_e) + K_d ∘ (R g)), R the rotation of x
            c0, c1, c2, c3 = as_floats(x)[:4]
            xx, yy, zz = c1 * c1, c2 * c2, c3 * c3
            xy, xz, yz = c1 * c2, c1 * c3, c2 * c3
            wx, wy, wz = c0 * c1, c0 * c2, c0 * c3
            s00, s01, s02 = 1.0 - 2.0 * (yy + zz), 2.0 * (xy - wz), 2.0 * (xz + wy)
            s10, s11, s12 = 2.0 * (xy + wz), 1.0 - 2.0 * (xx + zz), 2.0 * (yz - wx)
            s20, s21, s22 = 2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (xx + yy)
            n0 = k3 * (s00 * p0 + s01 * p1 + s02 * p2) + d3 * (s00 * g0 + s01 * g1 + s02 * g2)
            n1 = k4 * (s10 * p0 + s11 * p1 + s12 * p2) + d4 * (s10 * g0 + s11 * g1 + s12 * g2)
            n2 = k5 * (s20 * p0 + s21 * p1 + s22 * p2) + d5 * (s20 * g0 + s21 * g1 + s22 * g2)
            b0 = s00 * n0 + s10 * n1 + s20 * n2
            b1 = s01 * n0 + s11 * n1 + s21 * n2
            b2 = s02 * n0 + s12 * n1 + s22 * n2
        return law_output(
            (
                u0 - k0 * th0 - d0 * e0,
                u1 - k1 * th1 - d1 * e1,
                u2 - k2 * th2 - d2 * e2,
                a0 - b0 - (w1 * v2 - w2 * v1),
                a1 - b1 - (w2 * v0 - w0 * v2),
                a2 - b2 - (w0 * v1 - w1 * v0),
            ),
            p0, p1, p2, qw, qx, qy, qz,
        )  # fmt: skip
