"""Torque limits as QP rows: ``τ = M q̈ + h`` within the robot's limits."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from dq_taskspace.errors import require_own_maths
from dq_taskspace.qp.constraints.base import Constraint, ConstraintRows

if TYPE_CHECKING:  # pragma: no cover
    from dq_taskspace.robot.model import Robot, State

__all__ = ["TorqueLimits"]


class TorqueLimits(Constraint):
    """Hard torque limits, nv rows::

        −τ_max − h(q, v) ≤ M(q) q̈ ≤ τ_max − h(q, v)        [N·m]

    ``τ_max`` is the robot's ``tau_limit`` (the model's effort limits times the TOML's and the
    variant's torque scales); ``A = M`` (symmetric, so the QP's column-major copy needs no
    transpose). Finite and ordered for every finite state (``trusted_rows``).
    """

    name = "torque_limits"
    trusted_rows = True

    def setup(self, robot: Robot, dt: float) -> int:
        self._lim = robot.tau_limit.copy()
        self._nlim = -self._lim
        return robot.nv

    def compute(self, state: State, out: ConstraintRows) -> ConstraintRows:
        out.A[...] = state.M
        np.subtract(self._nlim, state.h, out=out.lower)
        np.subtract(self._lim, state.h, out=out.upper)
        return out

    def native_config(self) -> dict[str, Any]:
        """The compiled core's torque-row keys (the protocol of
        :mod:`dq_taskspace.qp.constraints.base`): ``tau_limit`` τ_max [N·m]."""
        require_own_maths(self, TorqueLimits, "setup", "compute")
        return {"tau_limit": self._lim.astype(float).tolist()}
