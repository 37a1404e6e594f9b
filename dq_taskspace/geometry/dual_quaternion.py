"""The :class:`DualQuaternion` class: an immutable, validated (batch of) dual quaternion(s) over
the functions of :mod:`dq_taskspace.geometry.algebra` (conventions:
:mod:`dq_taskspace.geometry.dualquat`, which re-exports it)."""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from dq_taskspace._checks import integer, is_complex
from dq_taskspace.errors import InvalidInput, InvalidPose
from dq_taskspace.geometry.algebra import (
    Array,
    dq_ad,
    dq_conj,
    dq_exp,
    dq_exp_screw,
    dq_from_rt,
    dq_from_se3,
    dq_inverse,
    dq_log,
    dq_log_screw,
    dq_mul,
    dq_norm,
    dq_normalize,
    dq_to_matrix,
    dq_to_se3,
    dq_to_xyzquat,
    dq_transform_points,
    dq_translation,
    dq_translation_body,
    quat_to_matrix,
    sclerp,
)
from dq_taskspace.geometry.algebra import frozen as _frozen

__all__ = ["DualQuaternion"]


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
