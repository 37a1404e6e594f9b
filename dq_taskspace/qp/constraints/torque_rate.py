"""The torque rate as QP rows: each step's torque within ``τ̇_max Δt`` of the last one."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from dq_taskspace.errors import InvalidInput, require_own_maths
from dq_taskspace.qp.constraints.base import Constraint, ConstraintRows

if TYPE_CHECKING:  # pragma: no cover
    from dq_taskspace.robot.model import Robot, State

__all__ = ["TorqueRate"]


class TorqueRate(Constraint):
    """The commanded torque's rate, nv rows (none when the robot has no rate limit)::

        τ_prev − τ̇_max Δt − h(q, v) ≤ M(q) q̈ ≤ τ_prev + τ̇_max Δt − h(q, v)      [N·m]

    i.e. ``|τ − τ_prev| ≤ τ̇_max Δt`` per joint with ``τ = M q̈ + h``. ``τ̇_max`` [N·m/s] is
    the robot's ``torque_rate_limit`` (the TOML's ``[qp] torque_rate_limit``; the Panda's
    1,000 N·m/s, which libfranka enforces on every command), ``Δt`` the control period [s].
    ``τ_prev`` is the torque the QP returned at its previous step (:meth:`commanded`, called
    by the QP after every solve, the safe torque included); at the first step after
    construction or :meth:`reset` it is the gravity torque ``g(q)`` of that step's posture
    (clipped to the torque limits): the torque an arm at rest already holds, so a loop that
    starts at rest starts without a jump.

    The box ``[max(−τ_max, τ_prev − τ̇_max Δt), min(τ_max, τ_prev + τ̇_max Δt)]`` is never
    empty (``|τ_prev| ≤ τ_max``); the QP clips its safe torque into it (:meth:`box`), so no
    torque beyond the torque or torque-rate limits is returned. Finite and ordered for every
    finite state and finite ``τ_prev`` (``trusted_rows``).

    Args:
        rate: τ̇_max [N·m/s], one number or one per joint, > 0; None: the robot's.
    """

    name = "torque_rate"
    trusted_rows = True

    def __init__(self, rate: Any = None) -> None:
        self.rate = rate
        self.tau_prev: np.ndarray | None = None

    def setup(self, robot: Robot, dt: float) -> int:
        n = robot.nv
        if self.rate is None:
            rate = np.asarray(robot.torque_rate_limit, dtype=float)
        else:
            rate = np.asarray(self.rate, dtype=float).reshape(-1)
            if rate.size == 1:
                rate = np.full(n, float(rate[0]))
            if rate.shape != (n,) or not np.all(np.isfinite(rate)) or np.any(rate <= 0):
                raise InvalidInput(
                    f"torque_rate: expected one rate > 0 [N·m/s] or {n}, got {self.rate!r}",
                    name="torque_rate",
                    value=self.rate,
                )
        self._rate = rate.copy()
        self._step = rate * dt
        self._lim = robot.tau_limit.copy()
        self.tau_prev = None
        return int(rate.size)

    @property
    def rate_per_joint(self) -> np.ndarray:
        """τ̇_max [N·m/s] per joint (nv; bound constraints only)."""
        return self._rate.copy()

    def _prev(self, state: State) -> np.ndarray:
        if self.tau_prev is not None:
            return self.tau_prev
        g = self.robot.gravity_unchecked(state.q)
        return np.clip(g, -self._lim, self._lim)

    def compute(self, state: State, out: ConstraintRows) -> ConstraintRows:
        tp = self._prev(state)
        out.A[...] = state.M
        np.subtract(tp - self._step, state.h, out=out.lower)
        np.subtract(tp + self._step, state.h, out=out.upper)
        return out

    def box(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` [N·m]: the torques this step's rows and the torque limits allow."""
        tp = self._prev(state)
        return (np.maximum(-self._lim, tp - self._step), np.minimum(self._lim, tp + self._step))

    def commanded(self, tau: np.ndarray) -> None:
        """The QP returned ``tau`` [N·m]: the next step's ``τ_prev``."""
        self.tau_prev = np.array(tau, dtype=float)

    def reset(self) -> None:
        """Forget ``τ_prev`` (the next step starts from the gravity torque)."""
        self.tau_prev = None

    def native_config(self) -> dict[str, Any]:
        """The compiled core's torque-rate key (the protocol of
        :mod:`dq_taskspace.qp.constraints.base`): ``torque_rate_max`` τ̇_max [N·m/s]."""
        require_own_maths(self, TorqueRate, "setup", "compute")
        return {"torque_rate_max": self._rate.astype(float).tolist()}
