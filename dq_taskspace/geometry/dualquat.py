"""Quaternion and dual-quaternion algebra, batched over leading dimensions.

Conventions (DESIGN.md §3, stated once here for every module that relies on them):

* A quaternion is ``[w, x, y, z]`` (scalar first). Pinocchio stores ``[x, y, z, w]``
  (``pin.Quaternion.coeffs()``, XYZQUAT configuration vectors); the order is changed only in
  :func:`dq_from_se3`, :func:`dq_to_se3`, :func:`dq_from_xyzquat` and :func:`dq_to_xyzquat`.
* A unit dual quaternion ``x = q + ε q°`` is the 8-vector ``[q_w, q_x, q_y, q_z, q°_w, q°_x,
  q°_y, q°_z]`` with ``q° = ½ q ∘ p``, **p the translation in the body frame** (paper eq. 9);
  equivalently ``q° = ½ t ∘ q`` with ``t = q p q*`` the translation in the base frame. ``x`` maps
  body-frame coordinates to base-frame coordinates, like ``T_base_body``.
* Dual vectors (twists, logarithms) are 6-vectors ``[real part, dual part]`` =
  ``[angular, linear]``, the paper's order. Pinocchio's ``Motion.vector`` is
  ``[linear, angular]``.
* ``log x = ½(φ n + ε p)`` (paper eq. 14) as ``[½φn, ½p]`` with φ ∈ [0, 2π]; this is *not* the
  SE(3) logarithm (:func:`dq_log_screw`, ``pin.log6``). ``log(±Ô) = 0``; ``log(−x) ≠ log(x)``
  although ``x`` and ``−x`` are the same pose.
* Body twist ``ω̂ = 2 x* ẋ = ω + ε(ṗ + ω × p)`` (paper eq. 11), Pinocchio's LOCAL velocity.
* ``Ad_x v = x v x*`` (eq. 16); dual cross ``(l1 + εm1) × (l2 + εm2) = l1×l2 + ε(l1×m2 + m1×l2)``.

Every function takes numpy arrays whose last axis is 4, 6 or 8 and broadcasts over the leading
axes; each returns a new array. The functions do not validate (they are the hot path); the
:class:`DualQuaternion` class validates at construction.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from dq_taskspace._checks import integer, is_complex
from dq_taskspace.errors import InvalidInput, InvalidPose

__all__ = [
    "DualQuaternion",
    "cross",
    "derivative_from_twist",
    "dq_ad",
    "dq_conj",
    "dq_error",
    "dq_exp",
    "dq_exp_screw",
    "dq_from_pose7",
    "dq_from_rt",
    "dq_from_se3",
    "dq_from_xyzquat",
    "dq_from_xyzquat_list",
    "dq_inverse",
    "dq_log",
    "dq_log_screw",
    "dq_mul",
    "dq_norm",
    "dq_normalize",
    "dq_rotation",
    "dq_to_matrix",
    "dq_to_se3",
    "dq_to_xyzquat",
    "dq_transform_points",
    "dq_translation",
    "dq_translation_body",
    "dual_cross",
    "quat_conj",
    "quat_exp",
    "quat_from_matrix",
    "quat_log",
    "quat_mul",
    "quat_rotate",
    "quat_to_matrix",
    "rotation_angle",
    "sclerp",
    "special_dot",
    "twist_from_derivative",
]

Array = NDArray[np.float64]

# Below this norm of a rotation vector (or of a quaternion's vector part) the closed forms are
# replaced by their Taylor series, so that nothing divides 0 by 0.
_SMALL = 1e-6


def _frozen(a: Array) -> Array:
    a.setflags(write=False)
    return a


def _quat_tensor() -> Array:
    """T with ``(a ∘ b)_i = Σ_jk T_ijk a_j b_k`` for scalar-first quaternions."""
    t = np.zeros((4, 4, 4))
    # w
    t[0, 0, 0], t[0, 1, 1], t[0, 2, 2], t[0, 3, 3] = 1, -1, -1, -1
    # x
    t[1, 0, 1], t[1, 1, 0], t[1, 2, 3], t[1, 3, 2] = 1, 1, 1, -1
    # y
    t[2, 0, 2], t[2, 2, 0], t[2, 3, 1], t[2, 1, 3] = 1, 1, 1, -1
    # z
    t[3, 0, 3], t[3, 3, 0], t[3, 1, 2], t[3, 2, 1] = 1, 1, 1, -1
    return t


def _dq_tensor() -> Array:
    """T with ``(a ∘ b)_i = Σ_jk T_ijk a_j b_k`` for dual quaternions (ε² = 0)."""
    q = _quat_tensor()
    t = np.zeros((8, 8, 8))
    t[:4, :4, :4] = q  # real = ar br
    t[4:, :4, 4:] = q  # dual = ar bd
    t[4:, 4:, :4] = q  #      + ad br
    return t


def _cross_tensor() -> Array:
    """E with ``(a × b)_i = Σ_jk E_ijk a_j b_k`` (Levi-Civita)."""
    e = np.zeros((3, 3, 3))
    e[0, 1, 2], e[1, 2, 0], e[2, 0, 1] = 1, 1, 1
    e[0, 2, 1], e[1, 0, 2], e[2, 1, 0] = -1, -1, -1
    return e


# Read-only constants: products as two small matrix products (fast for one pose, fine batched).
_QT = _frozen(_quat_tensor().transpose(1, 0, 2).reshape(4, 16).copy())
_DT = _frozen(_dq_tensor().transpose(1, 0, 2).reshape(8, 64).copy())
_CT = _frozen(_cross_tensor().transpose(1, 0, 2).reshape(3, 9).copy())
_QCONJ = _frozen(np.array([1.0, -1.0, -1.0, -1.0]))
_DCONJ = _frozen(np.array([1.0, -1.0, -1.0, -1.0, 1.0, -1.0, -1.0, -1.0]))


# --------------------------------------------------------------------------------------------
# Quaternions
# --------------------------------------------------------------------------------------------


def _cross(a: Array, b: Array) -> Array:
    """``a × b`` over the last axis (3) as two small matrix products; np.cross is ~10× slower
    on small arrays."""
    m = (a @ _CT).reshape(*a.shape[:-1], 3, 3)
    return (m @ b[..., None])[..., 0]


def cross(a: ArrayLike, b: ArrayLike) -> Array:
    """``a × b`` of 3-vectors, shape (..., 3), broadcast (np.cross is ~10× slower on small
    arrays)."""
    return _cross(np.asarray(a, dtype=float), np.asarray(b, dtype=float))


def quat_mul(a: ArrayLike, b: ArrayLike) -> Array:
    """Hamilton product ``a ∘ b`` of scalar-first quaternions, shape (..., 4)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    m = (a @ _QT).reshape(*a.shape[:-1], 4, 4)
    return (m @ b[..., None])[..., 0]


def quat_conj(q: ArrayLike) -> Array:
    """Conjugate ``q* = (q_s, −q_v)`` (paper eq. 1), shape (..., 4)."""
    return np.asarray(q, dtype=float) * _QCONJ


def _half_angle_times_axis(s: Array, w: Array, v: Array) -> Array:
    """``atan2(s, w) · v/s`` with the series near s = 0 (no 0/0); 0 at exactly −O.

    Near −O (w < 0, tiny s) the factor ``atan2(s, w)/s ≈ π/s`` overflows, so there the axis
    ``v/s`` is formed first and scaled by the angle.
    """
    safe = np.where(s > 0.0, s, 1.0)
    exact = (np.arctan2(s, w) / np.where(s >= _SMALL, s, 1.0))[..., None] * v
    w_safe = np.where(w != 0.0, w, 1.0)
    series = ((1.0 - s * s / (3.0 * w_safe * w_safe)) / w_safe)[..., None] * v
    axis_first = np.arctan2(s, w)[..., None] * (v / safe[..., None])
    near_zero = np.where((w > 0.0)[..., None], series, axis_first)
    return np.where((s < _SMALL)[..., None], near_zero, exact)


def quat_log(q: ArrayLike) -> Array:
    """Logarithm ``log q = ½ φ n`` of a unit quaternion (paper eq. 12), shape (..., 3).

    ``q = (cos φ/2, sin φ/2 n)`` with φ ∈ [0, 2π], so ``|log q| = φ/2 ∈ [0, π]``. The paper's
    special values hold: ``log O = log(−O) = 0``. Near φ = 0 a series replaces ``atan2(s,w)/s``.
    """
    q = np.asarray(q, dtype=float)
    v = q[..., 1:]
    if q.ndim == 1:  # one quaternion: plain floats are several times faster
        w, x, y, z = q.tolist()
        s = math.hypot(x, y, z)  # no underflow of x² for |v| ~ 1e-160 (near ±O)
        if s >= _SMALL:
            return (math.atan2(s, w) / s) * v
        if w > 0.0:
            return ((1.0 - s * s / (3.0 * w * w)) / w) * v
        # near −O: atan2(s, w)/s ≈ π/s overflows for s ~ 1e-308, so form the axis first
        return math.atan2(s, w) * (v / s) if s > 0.0 else 0.0 * v
    s = np.hypot(np.hypot(v[..., 0], v[..., 1]), v[..., 2])  # no underflow near ±O
    return _half_angle_times_axis(s, q[..., 0], v)


def _sinc(a: Array) -> Array:
    """``sin a / a`` with its series near 0."""
    safe = np.where(a > _SMALL, a, 1.0)
    return np.where(a > _SMALL, np.sin(safe) / safe, 1.0 - a * a / 6.0)


def quat_exp(r: ArrayLike) -> Array:
    """Inverse of :func:`quat_log`: ``exp(r) = (cos|r|, sin|r| r/|r|)``, shape (..., 4)."""
    r = np.asarray(r, dtype=float)
    a = np.sqrt(np.einsum("...i,...i->...", r, r))
    return np.concatenate([np.cos(a)[..., None], _sinc(a)[..., None] * r], axis=-1)


def quat_rotate(q: ArrayLike, v: ArrayLike) -> Array:
    """``q v q*`` for a unit quaternion q and 3-vectors v, shape (..., 3)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    u = q[..., 1:]
    uv = _cross(u, v)
    return v + 2.0 * (q[..., :1] * uv + _cross(u, uv))


def quat_to_matrix(q: ArrayLike) -> Array:
    """Rotation matrix of a unit quaternion, shape (..., 3, 3)."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = np.empty((*q.shape[:-1], 3, 3))
    r[..., 0, 0] = 1 - 2 * (y * y + z * z)
    r[..., 0, 1] = 2 * (x * y - w * z)
    r[..., 0, 2] = 2 * (x * z + w * y)
    r[..., 1, 0] = 2 * (x * y + w * z)
    r[..., 1, 1] = 1 - 2 * (x * x + z * z)
    r[..., 1, 2] = 2 * (y * z - w * x)
    r[..., 2, 0] = 2 * (x * z - w * y)
    r[..., 2, 1] = 2 * (y * z + w * x)
    r[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return r


def quat_from_matrix(rot: ArrayLike) -> Array:
    """Unit quaternion (w ≥ 0) of a rotation matrix (Shepperd's method), shape (..., 4)."""
    m = np.asarray(rot, dtype=float)
    tr = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    cand = np.stack(
        [
            np.stack(
                [1 + tr, m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                 m[..., 1, 0] - m[..., 0, 1]], axis=-1),
            np.stack(
                [m[..., 2, 1] - m[..., 1, 2], 1 + 2 * m[..., 0, 0] - tr,
                 m[..., 0, 1] + m[..., 1, 0], m[..., 0, 2] + m[..., 2, 0]], axis=-1),
            np.stack(
                [m[..., 0, 2] - m[..., 2, 0], m[..., 0, 1] + m[..., 1, 0],
                 1 + 2 * m[..., 1, 1] - tr, m[..., 1, 2] + m[..., 2, 1]], axis=-1),
            np.stack(
                [m[..., 1, 0] - m[..., 0, 1], m[..., 0, 2] + m[..., 2, 0],
                 m[..., 1, 2] + m[..., 2, 1], 1 + 2 * m[..., 2, 2] - tr], axis=-1),
        ],
        axis=-2,
    )  # fmt: skip
    diag = np.stack([tr, m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]], axis=-1)
    best = np.argmax(diag, axis=-1)
    q = np.take_along_axis(cand, best[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0.0, -q, q)


def rotation_angle(q: ArrayLike) -> Array:
    """Angle in [0, π] of the rotation of a unit quaternion (q and −q give the same angle)."""
    q = np.asarray(q, dtype=float)
    s = np.linalg.norm(q[..., 1:], axis=-1)
    return 2.0 * np.arctan2(s, np.abs(q[..., 0]))


# --------------------------------------------------------------------------------------------
# Dual quaternions
# --------------------------------------------------------------------------------------------


def dq_mul(a: ArrayLike, b: ArrayLike) -> Array:
    """Dual-quaternion product ``a ∘ b = a_r b_r + ε(a_r b_d + a_d b_r)``, shape (..., 8).

    For poses, ``dq_mul(T_a_b, T_b_c) = T_a_c`` (composition, like SE(3) products).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    m = (a @ _DT).reshape(*a.shape[:-1], 8, 8)
    return (m @ b[..., None])[..., 0]


def dq_conj(x: ArrayLike) -> Array:
    """Conjugate ``x* = (x̂_s, −x̂_v)`` (paper eq. 7): both parts conjugated. For a unit dual
    quaternion it is the inverse (``T_b_a`` from ``T_a_b``)."""
    return np.asarray(x, dtype=float) * _DCONJ


def dq_norm(x: ArrayLike) -> Array:
    """Dual-number norm ``‖x‖ = √(x x*) = |q| + ε (q·q°)/|q|`` as (..., 2) ``[real, dual]``.

    A unit dual quaternion has norm ``[1, 0]``."""
    x = np.asarray(x, dtype=float)
    r = np.linalg.norm(x[..., :4], axis=-1)
    d = np.einsum("...i,...i->...", x[..., :4], x[..., 4:]) / np.where(r > 0, r, 1.0)
    return np.stack([r, d], axis=-1)


def dq_inverse(x: ArrayLike) -> Array:
    """Inverse ``x⁻¹ = x* / ‖x‖²`` of a dual quaternion with non-zero real part."""
    x = np.asarray(x, dtype=float)
    r2 = np.einsum("...i,...i->...", x[..., :4], x[..., :4])
    rd = np.einsum("...i,...i->...", x[..., :4], x[..., 4:])
    c = dq_conj(x)
    # 1 / (r2 + 2ε rd) = 1/r2 − ε 2 rd / r2²
    inv_r = 1.0 / r2
    inv_d = -2.0 * rd * inv_r * inv_r
    out = np.empty_like(c)
    out[..., :4] = c[..., :4] * inv_r[..., None]
    out[..., 4:] = c[..., 4:] * inv_r[..., None] + c[..., :4] * inv_d[..., None]
    return out


def dq_normalize(x: ArrayLike) -> Array:
    """Projection onto unit dual quaternions: ``x / ‖x‖`` with the dual norm of :func:`dq_norm`.

    ``q ← q/|q|`` and ``q° ← q°/|q| − (q̄·q°/|q|) q̄`` with ``q̄ = q/|q|``: the real part becomes
    unit and the dual part loses its component along the real part (real ⟂ dual), which keeps
    the rotation and the part of the translation the dual part encodes. Unit inputs are returned
    unchanged (to rounding).
    """
    x = np.asarray(x, dtype=float)
    r = np.linalg.norm(x[..., :4], axis=-1, keepdims=True)
    qr = x[..., :4] / r
    qd = x[..., 4:] / r
    qd = qd - np.einsum("...i,...i->...", qr, qd)[..., None] * qr
    return np.concatenate([qr, qd], axis=-1)


def dq_from_rt(quat_wxyz: ArrayLike, t_base: ArrayLike) -> Array:
    """``x = q + ε ½ t ∘ q`` from a unit quaternion and the base-frame translation t."""
    q = np.asarray(quat_wxyz, dtype=float)
    t = np.asarray(t_base, dtype=float)
    tq = np.concatenate([np.zeros((*t.shape[:-1], 1)), t], axis=-1)
    d = 0.5 * quat_mul(tq, q)
    q = np.broadcast_to(q, d.shape)
    return np.concatenate([q, d], axis=-1)


def dq_rotation(x: ArrayLike) -> Array:
    """Real part q (..., 4): the rotation, scalar first."""
    return np.array(np.asarray(x, dtype=float)[..., :4])


def dq_translation(x: ArrayLike) -> Array:
    """Base-frame translation ``t = 2 q° ∘ q*`` (vector part), shape (..., 3)."""
    x = np.asarray(x, dtype=float)
    return 2.0 * quat_mul(x[..., 4:], quat_conj(x[..., :4]))[..., 1:]


def dq_translation_body(x: ArrayLike) -> Array:
    """Body-frame translation ``p = 2 q* ∘ q°`` (vector part; paper eq. 9), shape (..., 3)."""
    x = np.asarray(x, dtype=float)
    return 2.0 * quat_mul(quat_conj(x[..., :4]), x[..., 4:])[..., 1:]


def dq_to_matrix(x: ArrayLike) -> Array:
    """Homogeneous 4×4 matrix ``T_base_body`` of a unit dual quaternion, shape (..., 4, 4)."""
    x = np.asarray(x, dtype=float)
    m = np.zeros((*x.shape[:-1], 4, 4))
    m[..., :3, :3] = quat_to_matrix(x[..., :4])
    m[..., :3, 3] = dq_translation(x)
    m[..., 3, 3] = 1.0
    return m


def dq_transform_points(x: ArrayLike, points: ArrayLike) -> Array:
    """``R p + t``: body-frame points to the base frame; x (..., 8) and points (..., 3)
    broadcast against each other (e.g. x (N, 1, 8) with points (M, 3) gives (N, M, 3))."""
    x = np.asarray(x, dtype=float)
    p = np.asarray(points, dtype=float)
    return quat_rotate(x[..., :4], p) + dq_translation(x)


def dq_log(x: ArrayLike) -> Array:
    """Logarithm of a unit dual quaternion, paper eq. (14): ``[½ φ n, ½ p]``, shape (..., 6).

    φ ∈ [0, 2π] (so ``log(−x) ≠ log(x)``), p the body-frame translation; ``log(±Ô) = 0``.
    """
    x = np.asarray(x, dtype=float)
    half_p = quat_mul(quat_conj(x[..., :4]), x[..., 4:])[..., 1:]
    return np.concatenate([quat_log(x[..., :4]), half_p], axis=-1)


def dq_exp(v: ArrayLike) -> Array:
    """Inverse of :func:`dq_log`: ``q = exp(v_a)``, ``q° = q ∘ v_b`` (so ``p = 2 v_b``).

    This is the paper's exponential (rotation and body-frame translation decoupled), not the
    group exponential of a twist (:func:`dq_exp_screw`). ``dq_log(dq_exp(v)) = v`` for
    ``|v_a| ≤ π``.
    """
    v = np.asarray(v, dtype=float)
    q = quat_exp(v[..., :3])
    b = np.concatenate([np.zeros((*v.shape[:-1], 1)), v[..., 3:]], axis=-1)
    return np.concatenate([q, quat_mul(q, b)], axis=-1)


def _skew_terms(w: Array) -> tuple[Array, Array, Array]:
    """θ = |w|, A = (1 − cos θ)/θ², B = (θ − sin θ)/θ³ with series near 0."""
    th = np.sqrt(np.einsum("...i,...i->...", w, w))
    small = th < 1e-4
    ts = np.where(small, 1.0, th)
    a = np.where(small, 0.5 - th * th / 24.0, (1.0 - np.cos(ts)) / (ts * ts))
    b = np.where(small, 1.0 / 6.0 - th * th / 120.0, (ts - np.sin(ts)) / (ts**3))
    return th, a, b


def dq_exp_screw(xi: ArrayLike) -> Array:
    """Group exponential ``exp(½ ξ̂)`` of a twist ``ξ = [ω, v]`` (body twist × time).

    The screw motion: rotation ``exp(½ω)`` (angle |ω|), base translation
    ``t = (I + A W + B W²) v`` with ``W = [ω]×``. Equals ``pin.exp6(pin.Motion(v, ω))``; for a
    constant body twist ``x(t + h) = x(t) ∘ dq_exp_screw(h ω̂)``.
    """
    xi = np.asarray(xi, dtype=float)
    if xi.ndim == 1 and float(xi @ xi) < 1e300:  # one twist: plain floats (faster)
        return np.array(_exp_screw_1(*xi.tolist()))
    w = xi[..., :3]
    v = xi[..., 3:]
    _, a, b = _skew_terms(w)
    wv = _cross(w, v)
    t = v + a[..., None] * wv + b[..., None] * _cross(w, wv)
    return dq_from_rt(quat_exp(0.5 * w), t)


def _exp_screw_1(
    wx: float, wy: float, wz: float, vx: float, vy: float, vz: float
) -> tuple[float, ...]:
    """:func:`dq_exp_screw` of one twist in plain floats (same formulas and series)."""
    th2 = wx * wx + wy * wy + wz * wz
    th = math.sqrt(th2)
    if th < 1e-4:
        a, b = 0.5 - th2 / 24.0, 1.0 / 6.0 - th2 / 120.0
    else:
        a, b = (1.0 - math.cos(th)) / th2, (th - math.sin(th)) / (th2 * th)
    cx, cy, cz = wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx  # ω × v
    dx, dy, dz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx  # ω × (ω × v)
    tx, ty, tz = vx + a * cx + b * dx, vy + a * cy + b * dy, vz + a * cz + b * dz
    h = 0.5 * th
    qw = math.cos(h)
    s = 0.5 * (math.sin(h) / h if h > _SMALL else 1.0 - h * h / 6.0)
    qx, qy, qz = s * wx, s * wy, s * wz
    # q° = ½ t ∘ q  (t pure)
    return (
        qw, qx, qy, qz,
        0.5 * (-tx * qx - ty * qy - tz * qz),
        0.5 * (tx * qw + ty * qz - tz * qy),
        0.5 * (ty * qw + tz * qx - tx * qz),
        0.5 * (tz * qw + tx * qy - ty * qx),
    )  # fmt: skip


def dq_log_screw(x: ArrayLike) -> Array:
    """SE(3) logarithm in the paper's order ``[ω, v]``: the inverse of :func:`dq_exp_screw`.

    Equals ``pin.log6`` with its halves swapped; the rotation angle is in [0, π] (x and −x give
    the same result). Its linear part couples rotation and translation, unlike :func:`dq_log`.
    """
    x = np.asarray(x, dtype=float)
    x = np.where(x[..., :1] < 0.0, -x, x)
    w = 2.0 * quat_log(x[..., :4])
    t = dq_translation(x)
    th, _, _ = _skew_terms(w)
    small = th < 1e-4
    ts = np.where(small, 1.0, th)
    # V⁻¹ = I − ½W + c W²,  c = (1 − (θ/2) cot(θ/2)) / θ²
    half = 0.5 * ts
    c = np.where(small, 1.0 / 12.0 + th * th / 720.0, (1.0 - half / np.tan(half)) / (ts * ts))
    wt = _cross(w, t)
    v = t - 0.5 * wt + c[..., None] * _cross(w, wt)
    return np.concatenate([w, v], axis=-1)


def dq_ad(x: ArrayLike, v: ArrayLike) -> Array:
    """``Ad_x v = x v x*`` (paper eq. 16) for a dual vector ``v = [l, m]``, shape (..., 6).

    For a pose ``x = T_a_b`` and a twist in frame b: ``[R l, R m + t × R l]`` in frame a
    (``T.act(Motion)`` in Pinocchio, after the order swap).
    """
    x = np.asarray(x, dtype=float)
    v = np.asarray(v, dtype=float)
    v8 = np.zeros((*v.shape[:-1], 8))
    v8[..., 1:4] = v[..., :3]
    v8[..., 5:8] = v[..., 3:]
    w = dq_mul(dq_mul(x, v8), dq_conj(x))
    return np.concatenate([w[..., 1:4], w[..., 5:8]], axis=-1)


def dual_cross(a: ArrayLike, b: ArrayLike) -> Array:
    """Dual-vector cross product (paper §2.2): ``[l1 × l2, l1 × m2 + m1 × l2]``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    l1, m1, l2, m2 = a[..., :3], a[..., 3:], b[..., :3], b[..., 3:]
    return np.concatenate([_cross(l1, l2), _cross(l1, m2) + _cross(m1, l2)], axis=-1)


def special_dot(k: ArrayLike, v: ArrayLike) -> Array:
    """The paper's special dot product (eq. 6): ``K·V̂ = K_a·l + ε K_b·m`` as (..., 2).

    The laws apply vector gains component-wise (``K ∘ v = [K_a ⊙ l, K_b ⊙ m]``), whose sum over
    each half is this dot product.
    """
    k = np.asarray(k, dtype=float)
    v = np.asarray(v, dtype=float)
    kv = k * v
    return np.stack([kv[..., :3].sum(-1), kv[..., 3:].sum(-1)], axis=-1)


def twist_from_derivative(x: ArrayLike, xdot: ArrayLike) -> Array:
    """Body twist ``ω̂ = 2 x* ẋ = ω + ε(ṗ + ω × p)`` (paper eq. 11) as ``[ω, v]``."""
    w = 2.0 * dq_mul(dq_conj(x), xdot)
    return np.concatenate([w[..., 1:4], w[..., 5:8]], axis=-1)


def derivative_from_twist(x: ArrayLike, twist: ArrayLike) -> Array:
    """Pose derivative ``ẋ = ½ x ∘ ω̂`` (paper eq. 10) for a body twist ``[ω, v]``."""
    twist = np.asarray(twist, dtype=float)
    z = np.zeros((*twist.shape[:-1], 1))
    tw = np.concatenate([z, twist[..., :3], z, twist[..., 3:]], axis=-1)
    return 0.5 * dq_mul(x, tw)


def dq_error(x_d: ArrayLike, x: ArrayLike) -> Array:
    """Pose error ``ê = x_d* ∘ x`` (paper eq. 17/36): the pose of x seen from x_d."""
    return dq_mul(dq_conj(x_d), x)


def sclerp(x0: ArrayLike, x1: ArrayLike, s: ArrayLike) -> Array:
    """Screw linear interpolation ``x0 ∘ (x0* ∘ x1)^s`` along the shortest screw.

    s ∈ [0, 1] (broadcast over leading axes: x0, x1 (..., 8), s (...)); s = 0 gives x0, s = 1
    gives x1 or −x1 (the same pose). The path is a constant-twist motion in x0's frame.
    """
    x0 = np.asarray(x0, dtype=float)
    s = np.asarray(s, dtype=float)
    xi = dq_log_screw(dq_mul(dq_conj(x0), x1))
    return dq_mul(x0, dq_exp_screw(s[..., None] * xi))


# --------------------------------------------------------------------------------------------
# Pinocchio boundary: the only places where [x, y, z, w] and [linear, angular] appear.
# --------------------------------------------------------------------------------------------


def dq_from_se3(T: Any) -> Array:
    """8-vector of a ``pin.SE3`` (``T_a_b``: rotation T.rotation, translation T.translation)."""
    return dq_from_rt(quat_from_matrix(np.asarray(T.rotation)), np.asarray(T.translation))


def dq_to_se3(x: ArrayLike) -> Any:
    """``pin.SE3`` of a unit dual quaternion (8,)."""
    import pinocchio as pin

    x = np.asarray(x, dtype=float)
    return pin.SE3(quat_to_matrix(x[:4]), dq_translation(x))


def dq_from_xyzquat(v: ArrayLike) -> Array:
    """From Pinocchio's XYZQUAT ``[x, y, z, qx, qy, qz, qw]`` (quaternion scalar LAST)."""
    v = np.asarray(v, dtype=float)
    return dq_from_rt(v[..., [6, 3, 4, 5]], v[..., :3])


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


def dq_to_xyzquat(x: ArrayLike) -> Array:
    """To Pinocchio's XYZQUAT ``[x, y, z, qx, qy, qz, qw]`` (quaternion scalar LAST)."""
    x = np.asarray(x, dtype=float)
    return np.concatenate([dq_translation(x), x[..., [1, 2, 3, 0]]], axis=-1)


def dq_from_pose7(v: ArrayLike) -> Array:
    """From the command line's pose ``[x, y, z, qw, qx, qy, qz]`` (base frame, scalar FIRST)."""
    v = np.asarray(v, dtype=float)
    return dq_from_rt(v[..., 3:], v[..., :3])


# --------------------------------------------------------------------------------------------
# The class
# --------------------------------------------------------------------------------------------


def _as_array(value: Any, n: int, what: str) -> Array:
    """``value`` as a finite float array of shape (..., n), else :class:`InvalidPose`."""
    if is_complex(value):
        raise InvalidPose(f"{what}: {value!r} is complex, expected real numbers", value=value)
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise InvalidPose(f"{what}: {value!r} is not numeric ({exc})", value=value) from None
    if a.ndim == 0 or a.shape[-1] != n:
        raise InvalidPose(f"{what}: expected shape (..., {n}), got {a.shape} from {value!r}",
                          value=value)  # fmt: skip
    if not np.all(np.isfinite(a)):
        raise InvalidPose(f"{what}: contains NaN or inf: {a.tolist()}", value=value)
    return a


def _validate(coeffs: ArrayLike, what: str = "dual quaternion") -> Array:
    if is_complex(coeffs):
        raise InvalidPose(f"{what}: {coeffs!r} is complex, expected real numbers", value=coeffs)
    try:
        a = np.array(coeffs, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidPose(f"{what}: {coeffs!r} is not numeric ({exc})", value=coeffs) from None
    if a.ndim == 0 or a.shape[-1] != 8:
        raise InvalidPose(
            f"{what}: expected shape (..., 8), got {a.shape} from {coeffs!r}", value=coeffs
        )
    if not np.all(np.isfinite(a)):
        raise InvalidPose(f"{what}: contains NaN or inf: {a.tolist()}", value=coeffs)
    rn = np.linalg.norm(a[..., :4], axis=-1)
    if np.any(rn < 1e-12):
        raise InvalidPose(f"{what}: real part is zero in {a.tolist()}", value=coeffs)
    return a


class DualQuaternion:
    """An immutable (batch of) dual quaternion(s) ``x = q + ε q°`` (conventions: module doc).

    ``coeffs`` has shape (..., 8): ``[q_w, q_x, q_y, q_z, q°_w, q°_x, q°_y, q°_z]``. It is a
    read-only array, so it can be handed out without copying. Construction validates (finite,
    last axis 8, non-zero real part) and raises :class:`~dq_taskspace.errors.InvalidPose`;
    the pose operations (log, to_se3, ...) also require unit norm to 1e-6.
    """

    __slots__ = ("_c",)
    _c: Array

    def __init__(self, coeffs: ArrayLike) -> None:
        self._c = _frozen(_validate(coeffs))

    @classmethod
    def _trusted(cls, coeffs: Array) -> DualQuaternion:
        """Wrap an array this module computed (no validation, no copy)."""
        obj = object.__new__(cls)
        obj._c = _frozen(np.asarray(coeffs, dtype=float))
        return obj

    @classmethod
    def _finite(cls, coeffs: Array, op: str, given: Any) -> DualQuaternion:
        """Wrap a computed result, refusing one that overflowed."""
        if not np.all(np.isfinite(coeffs)):
            raise InvalidPose(f"{op}: {given!r} is too large (the result overflows)", value=given)
        return cls._trusted(coeffs)

    # --- construction -------------------------------------------------------------------
    @classmethod
    def identity(cls, shape: int | tuple[int, ...] = ()) -> DualQuaternion:
        """``Ô = (1, 0, 0, 0) + ε 0``, or a batch of them of ``shape`` (integers >= 0; one
        integer n means (n,)). Another shape, or one too large to allocate, raises
        :class:`~dq_taskspace.errors.InvalidInput` naming it."""
        try:
            dims = tuple(shape) if not isinstance(shape, int | np.integer) else (shape,)
        except TypeError:
            dims = None
        if dims is None or len(dims) > 32:  # numpy's limit on the number of dimensions
            raise InvalidInput(f"identity: shape must be a tuple of integers >= 0, got {shape!r}",
                               name="shape", value=shape)  # fmt: skip
        dims = tuple(integer(d, "identity: shape") for d in dims)
        try:
            c = np.zeros((*dims, 8))
        except (ValueError, MemoryError):
            raise InvalidInput(f"identity: shape {dims} is too large", name="shape",
                               value=shape) from None  # fmt: skip
        c[..., 0] = 1.0
        return cls._trusted(c)

    @classmethod
    def from_rt(cls, quat_wxyz: ArrayLike, t_base: ArrayLike) -> DualQuaternion:
        """From a scalar-first quaternion (normalised here; zero/NaN raises) and a base-frame
        translation (m)."""
        q = _as_array(quat_wxyz, 4, "quaternion")
        t = _as_array(t_base, 3, "translation")
        try:
            np.broadcast_shapes(q.shape[:-1], t.shape[:-1])
        except ValueError:
            raise InvalidPose(
                f"from_rt: batch shapes {q.shape[:-1]} and {t.shape[:-1]} do not broadcast"
            ) from None
        n = np.linalg.norm(q, axis=-1, keepdims=True)
        if np.any(n < 1e-12):
            raise InvalidPose(f"quaternion: zero quaternion {q.tolist()}", value=quat_wxyz)
        return cls._trusted(dq_from_rt(q / n, t))

    @classmethod
    def from_se3(cls, T: Any) -> DualQuaternion:
        """From a ``pin.SE3`` (anything else: InvalidPose)."""
        import pinocchio as pin

        if not isinstance(T, pin.SE3):
            raise InvalidPose(f"from_se3: expected a pinocchio.SE3, got {type(T).__name__}",
                              value=T)  # fmt: skip
        return cls(dq_from_se3(T))

    @classmethod
    def from_xyzquat(cls, v: ArrayLike) -> DualQuaternion:
        """From Pinocchio's XYZQUAT ``[x, y, z, qx, qy, qz, qw]``."""
        a = _as_array(v, 7, "xyzquat")
        return cls.from_rt(a[..., [6, 3, 4, 5]], a[..., :3])

    @classmethod
    def exp(cls, v: ArrayLike) -> DualQuaternion:
        """Inverse of :meth:`log` (paper eq. 14): ``v = [½φn, ½p]`` (6,) or (..., 6)."""
        a = _as_array(v, 6, "exp")
        with np.errstate(over="ignore", invalid="ignore"):  # _finite refuses an overflow
            c = dq_exp(a)
        return cls._finite(c, "exp", v)

    @classmethod
    def exp_screw(cls, xi: ArrayLike) -> DualQuaternion:
        """Group exponential of a twist × time ``[ω, v]`` (see :func:`dq_exp_screw`)."""
        a = _as_array(xi, 6, "exp_screw")
        with np.errstate(over="ignore", invalid="ignore"):  # _finite refuses an overflow
            c = dq_exp_screw(a)
        return cls._finite(c, "exp_screw", xi)

    # --- access -------------------------------------------------------------------------
    @property
    def coeffs(self) -> Array:
        """The 8 coefficients (..., 8), read-only."""
        return self._c

    @property
    def real(self) -> Array:
        """Real part q (..., 4), read-only."""
        return self._c[..., :4]

    @property
    def dual(self) -> Array:
        """Dual part q° (..., 4), read-only."""
        return self._c[..., 4:]

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape (``()`` for one dual quaternion)."""
        return self._c.shape[:-1]

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError("a single DualQuaternion has no len()")
        return self.shape[0]

    def __getitem__(self, idx: Any) -> DualQuaternion:
        if not self.shape:
            raise TypeError("a single DualQuaternion cannot be indexed")
        return DualQuaternion._trusted(self._c[idx])

    def __iter__(self) -> Iterator[DualQuaternion]:
        for i in range(len(self)):
            yield self[i]

    def __array__(self, dtype: Any = None, copy: Any = None) -> Array:
        return np.array(self._c, dtype=dtype)

    def __repr__(self) -> str:
        if self.shape:
            return f"DualQuaternion(batch of shape {self.shape})"
        c = ", ".join(f"{v:.6g}" for v in self._c)
        return f"DualQuaternion([{c}])"

    # --- algebra ------------------------------------------------------------------------
    def __mul__(self, other: DualQuaternion) -> DualQuaternion:
        if not isinstance(other, DualQuaternion):
            return NotImplemented
        return DualQuaternion._trusted(dq_mul(self._c, other._c))

    def __neg__(self) -> DualQuaternion:
        return DualQuaternion._trusted(-self._c)

    def conj(self) -> DualQuaternion:
        """``x*`` (paper eq. 7); the inverse of a unit dual quaternion."""
        return DualQuaternion._trusted(dq_conj(self._c))

    def inverse(self) -> DualQuaternion:
        """``x⁻¹ = x*/‖x‖²`` (any non-zero real part)."""
        return DualQuaternion._trusted(dq_inverse(self._c))

    def norm(self) -> Array:
        """Dual-number norm (..., 2) ``[|q|, q·q°/|q|]``."""
        return dq_norm(self._c)

    def normalized(self) -> DualQuaternion:
        """Projection onto unit dual quaternions (see :func:`dq_normalize`)."""
        out = dq_normalize(self._c)
        if not np.all(np.isfinite(out)):
            raise InvalidPose(
                f"normalized: {self._c.tolist()} is too close to degenerate to normalise",
                value=self._c,
            )
        return DualQuaternion._trusted(out)

    def is_unit(self, tol: float = 1e-6) -> bool:
        """Whether ``|q| = 1`` and ``q·q° = 0`` to ``tol`` (for every member of a batch)."""
        n = dq_norm(self._c)
        return bool(np.all(np.abs(n[..., 0] - 1.0) <= tol) and np.all(np.abs(n[..., 1]) <= tol))

    def _require_unit(self, op: str) -> None:
        if not self.is_unit(1e-6):
            n = dq_norm(self._c)
            raise InvalidPose(
                f"{op}: not a unit dual quaternion (norm {n.tolist()}, want [1, 0]); "
                "use .normalized() first",
                value=self._c,
            )

    def log(self) -> Array:
        """``[½φn, ½p]`` (paper eq. 14), shape (..., 6)."""
        self._require_unit("log")
        return dq_log(self._c)

    def log_screw(self) -> Array:
        """SE(3) logarithm ``[ω, v]`` (``pin.log6`` reordered), shape (..., 6)."""
        self._require_unit("log_screw")
        return dq_log_screw(self._c)

    def ad(self, v: ArrayLike) -> Array:
        """``Ad_x v = x v x*`` (paper eq. 16) for a dual vector (..., 6)."""
        return dq_ad(self._c, _as_array(v, 6, "ad"))

    def sclerp(self, other: DualQuaternion, s: ArrayLike) -> DualQuaternion:
        """Screw linear interpolation from self (s = 0) to other (s = 1)."""
        if not isinstance(other, DualQuaternion):
            raise InvalidPose(f"sclerp: expected a DualQuaternion, got {other!r}", value=other)
        try:
            s_arr = np.array(s, dtype=float)
        except (TypeError, ValueError):
            raise InvalidPose(f"sclerp: s = {s!r} is not numeric", value=s) from None
        if not np.all(np.isfinite(s_arr)):
            raise InvalidPose(f"sclerp: s = {s!r} is not finite", value=s)
        return DualQuaternion._trusted(sclerp(self._c, other._c, s_arr))

    def equivalent(self, other: DualQuaternion | ArrayLike, tol: float = 1e-9) -> bool:
        """Same pose up to the double cover: ``min(|x − y|, |x + y|) ≤ tol``."""
        o = other.coeffs if isinstance(other, DualQuaternion) else _as_array(other, 8, "other")
        d = np.minimum(np.linalg.norm(self._c - o, axis=-1), np.linalg.norm(self._c + o, axis=-1))
        return bool(np.all(d <= tol))

    # --- pose views ---------------------------------------------------------------------
    def rotation(self) -> Array:
        """The rotation quaternion q (..., 4), scalar first."""
        return np.array(self._c[..., :4])

    def translation(self) -> Array:
        """Base-frame translation t (..., 3), m."""
        return dq_translation(self._c)

    def translation_body(self) -> Array:
        """Body-frame translation p of paper eq. 9 (..., 3), m."""
        return dq_translation_body(self._c)

    def rotation_matrix(self) -> Array:
        """Rotation matrix (..., 3, 3)."""
        return quat_to_matrix(self._c[..., :4])

    def matrix(self) -> Array:
        """Homogeneous matrix (..., 4, 4) (unit dual quaternions only)."""
        self._require_unit("matrix")
        return dq_to_matrix(self._c)

    def transform_points(self, points: ArrayLike) -> Array:
        """Body-frame points (..., 3) to the base frame."""
        return dq_transform_points(self._c, _as_array(points, 3, "points"))

    def to_se3(self) -> Any:
        """``pin.SE3`` of a single unit dual quaternion."""
        if self.shape:
            raise InvalidPose(f"to_se3: expected one dual quaternion, got a batch {self.shape}")
        self._require_unit("to_se3")
        return dq_to_se3(self._c)

    def to_xyzquat(self) -> Array:
        """Pinocchio's XYZQUAT ``[x, y, z, qx, qy, qz, qw]`` (unit dual quaternions only)."""
        self._require_unit("to_xyzquat")
        return dq_to_xyzquat(self._c)

    @staticmethod
    def stack(items: Sequence[DualQuaternion]) -> DualQuaternion:
        """A batch from a sequence of dual quaternions (InvalidPose for anything else)."""
        try:
            seq = list(items)
        except TypeError:
            seq = []
        if not seq or not all(isinstance(it, DualQuaternion) for it in seq):
            raise InvalidPose(
                f"stack: expected a non-empty sequence of DualQuaternion, got {items!r}",
                value=items,
            )
        try:
            return DualQuaternion._trusted(np.stack([it.coeffs for it in seq]))
        except ValueError as exc:
            raise InvalidPose(f"stack: batch shapes differ ({exc})") from None
