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

from dq_taskspace.geometry.algebra import (
    Array,  # noqa: F401 (the arrays' type, kept importable)
    cross,
    derivative_from_twist,
    dq_ad,
    dq_conj,
    dq_error,
    dq_exp,
    dq_exp_screw,
    dq_from_pose7,
    dq_from_rt,
    dq_from_se3,
    dq_from_xyzquat,
    dq_from_xyzquat_list,
    dq_inverse,
    dq_log,
    dq_log_screw,
    dq_mul,
    dq_norm,
    dq_normalize,
    dq_rotation,
    dq_to_matrix,
    dq_to_se3,
    dq_to_xyzquat,
    dq_transform_points,
    dq_translation,
    dq_translation_body,
    dual_cross,
    quat_conj,
    quat_exp,
    quat_from_matrix,
    quat_log,
    quat_mul,
    quat_rotate,
    quat_to_matrix,
    rotation_angle,
    sclerp,
    special_dot,
    twist_from_derivative,
)
from dq_taskspace.geometry.dual_quaternion import DualQuaternion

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
