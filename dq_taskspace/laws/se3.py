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

from typing import Any, ClassVar

import numpy as np

from dq_taskspace.errors import require_own_maths
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.laws.base import Array, Law, LawOutput, Reference, tracking_error

__all__ = ["SE3Law"]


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
        err = tracking_error(x, twist, ref)
        xi = dq.dq_log_screw(err.e)  # log6(T_d⁻¹ T) = [θ, ρ], paper order
        return err.output(err.u - np.asarray(self._kp) * xi - np.asarray(self._kd) * err.twist_e)
