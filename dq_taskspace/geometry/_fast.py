"""Plain-float single-pose kernels (the hot path), one copy for the whole package.

A numpy call on a 3- to 8-vector costs about a microsecond, more than the arithmetic it does;
these functions take and return tuples of Python floats (unpack a numpy input once with
:func:`as_floats`). Each is checked against the batched :mod:`dq_taskspace.geometry.dualquat`
in the tests. Conventions: DESIGN.md §3 (quaternions ``[w, x, y, z]``, dual part
``q° = ½ q ∘ p`` with p in the body frame, dual vectors ``[angular, linear]``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = [
    "as_floats",
    "cross",
    "dq_from_xyzquat_list",
    "dq_mul",
    "exp_screw",
    "pose8",
    "qmul",
    "rot_t",
    "rotation_log",
]


def as_floats(a: Any) -> list[float]:
    """A numpy array (or any sequence of numbers) as a list of Python floats."""
    try:
        return a.tolist()
    except AttributeError:
        return [float(v) for v in a]


def qmul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    a0, a1, a2, a3 = a
    b0, b1, b2, b3 = b
    return (
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    )


def pose8(q: tuple[float, ...], t: tuple[float, ...]) -> tuple[float, ...]:
    """``q + ε ½ t ∘ q`` as 8 floats."""
    q0, q1, q2, q3 = q
    t0, t1, t2 = t
    return (
        q0, q1, q2, q3,
        -0.5 * (t0 * q1 + t1 * q2 + t2 * q3),
        0.5 * (t0 * q0 + t1 * q3 - t2 * q2),
        0.5 * (t1 * q0 + t2 * q1 - t0 * q3),
        0.5 * (t2 * q0 + t0 * q2 - t1 * q1),
    )  # fmt: skip


def rot_t(q: tuple[float, ...], u: tuple[float, ...]) -> tuple[float, float, float]:
    """``Rᵀ u`` for the rotation R of unit quaternion q (= q* u q)."""
    w, x, y, z = q
    u0, u1, u2 = u
    # q* u q = u + 2 w (u × v) + 2 v × (v × u)... written as u − 2w(v × u) + 2 v × (v × u)
    c0 = y * u2 - z * u1
    c1 = z * u0 - x * u2
    c2 = x * u1 - y * u0
    return (
        u0 - 2.0 * (w * c0 - (y * c2 - z * c1)),
        u1 - 2.0 * (w * c1 - (z * c0 - x * c2)),
        u2 - 2.0 * (w * c2 - (x * c1 - y * c0)),
    )


def cross(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def exp_screw(xi: tuple[float, ...]) -> tuple[float, ...]:
    """Plain-float :func:`dualquat.dq_exp_screw`: ``exp(½ ξ̂)`` for ξ = [ω, v].

    Dual angle θ̂ = θ + ε ω·v/θ: real part ``(cos θ/2, s ω)``, dual part
    ``(−½ k s, s v + k (c/2 − s)/θ² ω)`` with ``s = sin(θ/2)/θ``, ``c = cos(θ/2)``, ``k = ω·v``.
    """
    w0, w1, w2, v0, v1, v2 = xi
    th2 = w0 * w0 + w1 * w1 + w2 * w2
    k = w0 * v0 + w1 * v1 + w2 * v2
    if th2 < 1e-8:
        c = 1.0 - th2 / 8.0
        s = 0.5 - th2 / 48.0
        f = -1.0 / 24.0 + th2 / 960.0
    else:
        th = math.sqrt(th2)
        c = math.cos(0.5 * th)
        s = math.sin(0.5 * th) / th
        f = (0.5 * c - s) / th2
    return (
        c, s * w0, s * w1, s * w2,
        -0.5 * k * s, s * v0 + k * f * w0, s * v1 + k * f * w1, s * v2 + k * f * w2,
    )  # fmt: skip


def dq_mul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, ...]:
    ra, da = a[:4], a[4:]
    rb, db = b[:4], b[4:]
    r = qmul(ra, rb)
    d1 = qmul(ra, db)
    d2 = qmul(da, rb)
    return (*r, d1[0] + d2[0], d1[1] + d2[1], d1[2] + d2[2], d1[3] + d2[3])


def rotation_log(qw: float, qx: float, qy: float, qz: float) -> tuple[float, float, float]:
    """``φ n`` = 2 log q with φ = 2 atan2(|q_v|, q_w) ∈ [0, 2π) (no sign flip: the caller
    chooses the sheet by the sign it gives q).  Finite for ``q_w > −1``."""
    s = math.sqrt(qx * qx + qy * qy + qz * qz)
    if s < 1e-9:
        # atan2(s, w)/s -> 1/w for s -> 0 (w ≈ ±1 there)
        f = 2.0 / qw if qw > 0.0 else 0.0  # log(−O) = 0 (paper §2.4)
    else:
        f = 2.0 * math.atan2(s, qw) / s
    return f * qx, f * qy, f * qz


def dq_from_xyzquat_list(xq: list[float]) -> np.ndarray:
    """(8,) unit dual quaternion from Pinocchio's ``[tx, ty, tz, qx, qy, qz, qw]`` (a list of
    floats, base-frame translation), with ``q_w >= 0``: ``q° = ½ t ∘ q`` (plain-float, hot
    path)."""
    tx, ty, tz, qx, qy, qz, qw = xq
    if qw < 0.0:
        qx, qy, qz, qw = -qx, -qy, -qz, -qw
    # t ∘ q with t = (0, t):  [−t·v, w t + t × v]
    return np.array(
        [
            qw,
            qx,
            qy,
            qz,
            -0.5 * (tx * qx + ty * qy + tz * qz),
            0.5 * (qw * tx + ty * qz - tz * qy),
            0.5 * (qw * ty + tz * qx - tx * qz),
            0.5 * (qw * tz + tx * qy - ty * qx),
        ]
    )
