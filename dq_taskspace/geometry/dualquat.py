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

# The face re-exports both modules' public names: their own ``__all__`` lists are the one place
# those names are listed (``+=`` of a module's ``__all__`` is the form type checkers follow).
from dq_taskspace.geometry import algebra as _algebra
from dq_taskspace.geometry import dual_quaternion as _dual_quaternion
from dq_taskspace.geometry.algebra import *  # noqa: F403 (the names of algebra.__all__)
from dq_taskspace.geometry.algebra import Array  # noqa: F401 (the arrays' type, kept importable)
from dq_taskspace.geometry.dual_quaternion import *  # noqa: F403 (DualQuaternion)

__all__: list[str] = []
__all__ += _dual_quaternion.__all__
__all__ += _algebra.__all__
# algebra's read-only-array helper is there for the class module, not part of this face
__all__.remove("frozen")
