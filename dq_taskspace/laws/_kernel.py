"""Plain-float single-pose kernels shared by the laws (the hot path).

A numpy call on a 3- to 8-vector costs about a microsecond, more than the arithmetic it does;
these functions unpack the inputs once (``ndarray.tolist``) and do the dual-quaternion algebra
on Python floats. They are checked against the batched :mod:`dq_taskspace.geometry.dualquat` in
``tests/unit/test_laws.py``. Conventions: DESIGN.md §3 (quaternions ``[w, x, y, z]``, dual part
``q° = ½ q ∘ p`` with p in the body frame, dual vectors ``[angular, linear]``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from dq_taskspace.geometry._fast import as_floats
from dq_taskspace.laws.base import LawOutput

__all__ = ["error_terms", "law_output"]


def error_terms(x: Any, tw: Any, xd: Any, twd: Any, dtwd: Any) -> tuple[float, ...]:
    """Error kinematics of the tracking problem (paper eq. 36–39) for one pose.

    With ``ê = x_d* ∘ x = q_e + ε ½ q_e ∘ p_e`` (eq. 36, 18), ``W = Ad_{ê*} ω̂_d`` (the reference
    twist seen in the EE frame), ``ω̂_e = ω̂ − W`` (eq. 38) and
    ``U_tr = Ad_{ê*} Ω̂_d + W × ω̂_e`` (eq. 39), returns the flat tuple::

        (qw, qx, qy, qz,          q_e
         pe0, pe1, pe2,           p_e = Rᵀ(t − t_d), body-frame translation of ê
         we0, we1, we2,           ω_e
         ve0, ve1, ve2,           v_e
         u0, ..., u5,             U_tr
         Ww0, Ww1, Ww2,           angular part of W (= R_eᵀ ω_d)
         r00, r01, ..., r22)      R_e (row-major), rotation matrix of q_e

    ``Ad_{ê*} [l, m] = [R_eᵀ l, R_eᵀ m + (R_eᵀ l) × p_e]``.
    """
    b0, b1, b2, b3, c0, c1, c2, c3 = as_floats(x)
    a0, a1, a2, a3, d0, d1, d2, d3 = as_floats(xd)
    w0, w1, w2, v0, v1, v2 = as_floats(tw)
    o0, o1, o2, l0, l1, l2 = as_floats(twd)
    O0, O1, O2, L0, L1, L2 = as_floats(dtwd)

    # q_e = a* b
    qw = a0 * b0 + a1 * b1 + a2 * b2 + a3 * b3
    qx = a0 * b1 - b0 * a1 - (a2 * b3 - a3 * b2)
    qy = a0 * b2 - b0 * a2 - (a3 * b1 - a1 * b3)
    qz = a0 * b3 - b0 * a3 - (a1 * b2 - a2 * b1)
    # body-frame translations p = 2 b* c (of x), p_d = 2 a* d (of x_d)
    px = 2.0 * (b0 * c1 - c0 * b1 - (b2 * c3 - b3 * c2))
    py = 2.0 * (b0 * c2 - c0 * b2 - (b3 * c1 - b1 * c3))
    pz = 2.0 * (b0 * c3 - c0 * b3 - (b1 * c2 - b2 * c1))
    dx = 2.0 * (a0 * d1 - d0 * a1 - (a2 * d3 - a3 * d2))
    dy = 2.0 * (a0 * d2 - d0 * a2 - (a3 * d1 - a1 * d3))
    dz = 2.0 * (a0 * d3 - d0 * a3 - (a1 * d2 - a2 * d1))
    # R_e
    xx, yy, zz = qx * qx, qy * qy, qz * qz
    xy, xz, yz = qx * qy, qx * qz, qy * qz
    wx, wy, wz = qw * qx, qw * qy, qw * qz
    r00 = 1.0 - 2.0 * (yy + zz)
    r01 = 2.0 * (xy - wz)
    r02 = 2.0 * (xz + wy)
    r10 = 2.0 * (xy + wz)
    r11 = 1.0 - 2.0 * (xx + zz)
    r12 = 2.0 * (yz - wx)
    r20 = 2.0 * (xz - wy)
    r21 = 2.0 * (yz + wx)
    r22 = 1.0 - 2.0 * (xx + yy)
    # p_e = p − R_eᵀ p_d   (eq. 18)
    pe0 = px - (r00 * dx + r10 * dy + r20 * dz)
    pe1 = py - (r01 * dx + r11 * dy + r21 * dz)
    pe2 = pz - (r02 * dx + r12 * dy + r22 * dz)
    # W = Ad_{ê*} ω̂_d
    Ww0 = r00 * o0 + r10 * o1 + r20 * o2
    Ww1 = r01 * o0 + r11 * o1 + r21 * o2
    Ww2 = r02 * o0 + r12 * o1 + r22 * o2
    Wv0 = r00 * l0 + r10 * l1 + r20 * l2 + (Ww1 * pe2 - Ww2 * pe1)
    Wv1 = r01 * l0 + r11 * l1 + r21 * l2 + (Ww2 * pe0 - Ww0 * pe2)
    Wv2 = r02 * l0 + r12 * l1 + r22 * l2 + (Ww0 * pe1 - Ww1 * pe0)
    # Ad_{ê*} Ω̂_d
    Aw0 = r00 * O0 + r10 * O1 + r20 * O2
    Aw1 = r01 * O0 + r11 * O1 + r21 * O2
    Aw2 = r02 * O0 + r12 * O1 + r22 * O2
    Av0 = r00 * L0 + r10 * L1 + r20 * L2 + (Aw1 * pe2 - Aw2 * pe1)
    Av1 = r01 * L0 + r11 * L1 + r21 * L2 + (Aw2 * pe0 - Aw0 * pe2)
    Av2 = r02 * L0 + r12 * L1 + r22 * L2 + (Aw0 * pe1 - Aw1 * pe0)
    # ω̂_e
    we0, we1, we2 = w0 - Ww0, w1 - Ww1, w2 - Ww2
    ve0, ve1, ve2 = v0 - Wv0, v1 - Wv1, v2 - Wv2
    # U_tr = Ad Ω̂_d + W × ω̂_e  (dual cross: [Ww × we, Ww × ve + Wv × we])
    u0 = Aw0 + (Ww1 * we2 - Ww2 * we1)
    u1 = Aw1 + (Ww2 * we0 - Ww0 * we2)
    u2 = Aw2 + (Ww0 * we1 - Ww1 * we0)
    u3 = Av0 + (Ww1 * ve2 - Ww2 * ve1) + (Wv1 * we2 - Wv2 * we1)
    u4 = Av1 + (Ww2 * ve0 - Ww0 * ve2) + (Wv2 * we0 - Wv0 * we2)
    u5 = Av2 + (Ww0 * ve1 - Ww1 * ve0) + (Wv0 * we1 - Wv1 * we0)
    return (
        qw, qx, qy, qz,
        pe0, pe1, pe2,
        we0, we1, we2,
        ve0, ve1, ve2,
        u0, u1, u2, u3, u4, u5,
        Ww0, Ww1, Ww2,
        r00, r01, r02, r10, r11, r12, r20, r21, r22,
    )  # fmt: skip


def law_output(
    accel: tuple[float, ...],
    p0: float,
    p1: float,
    p2: float,
    qw: float,
    qx: float,
    qy: float,
    qz: float,
) -> LawOutput:
    """The :class:`LawOutput` of every law: ``accel`` (6 floats) with the error report of
    ``ê = q_e + ε ½ q_e ∘ p_e``: ``|p_e| = |t − t_d|`` (m) and the angle of ``q_e`` (rad)."""
    return LawOutput(
        np.array(accel),
        math.sqrt(p0 * p0 + p1 * p1 + p2 * p2),
        2.0 * math.atan2(math.sqrt(qx * qx + qy * qy + qz * qz), abs(qw)),
    )
