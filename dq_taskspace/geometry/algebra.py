"""The batched quaternion and dual-quaternion functions (conventions: :mod:`.dualquat`).

Quaternions, dual quaternions, screws, twists, and the Pinocchio boundary (``SE3``, XYZQUAT),
each a function over numpy arrays whose last axis is 4, 6 or 8, broadcast over the leading
axes; each returns a new array. The functions do not validate (they are the hot path). All
are importable from :mod:`dq_taskspace.geometry.dualquat`, the public face of this algebra.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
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
    "frozen",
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


#: :func:`_frozen` for the class module (:mod:`dq_taskspace.geometry.dual_quaternion`)
frozen = _frozen
