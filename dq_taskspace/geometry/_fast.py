"""Plain-float single-pose kernels of the trajectories' per-step reference (the Python path's
hot path: the batched :mod:`dq_taskspace.geometry.dualquat` form of a circle's reference takes
about 40 times as long for one time, measured in issue 19's rebuild).

A numpy call on a 3- to 8-vector costs about a microsecond, more than the arithmetic it does;
these functions take and return tuples of Python floats. Each is checked against the batched
:mod:`dq_taskspace.geometry.dualquat`
in the tests. Conventions: DESIGN.md §3 (quaternions ``[w, x, y, z]``, dual part
``q° = ½ q ∘ p`` with p in the body frame, dual vectors ``[angular, linear]``).
"""

from __future__ import annotations

import math

__all__ = [
    "cross",
    "dq_mul",
    "exp_screw",
    "pose8",
    "qmul",
    "rot_t",
]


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
