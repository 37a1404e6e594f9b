"""Task-space controller: reference (trajectory) + law + torque QP -> joint torques.

One control step at time ``t`` from a measured :class:`~dq_taskspace.robot.State`::

    ref = trajectory(t)                       # x_d, ω̂_d, Ω̂_d
    law = law.compute(x, ω̂, ref)              # desired body-twist derivative ω̂̇* (EE frame)
    qp  = TorqueQP.solve(state, law.accel)    # τ, q̈ under torque and joint limits

The EE pose ``x`` of the State has ``q_w >= 0``; the controller keeps the sign continuous
along the run (``x`` and ``−x`` are the same pose) by flipping it whenever its real part turns
against the previous step's, so a law with memory (the dq law's λ hysteresis) never sees a
jump of the representation that the arm did not make.

:class:`GravityCompensation` is the trivial controller ``τ = g(q)`` (clipped), used to check
the simulator and as a reference for the safe torque.
"""

from __future__ import annotations

import numpy as np

from .errors import InvalidInput
from .qp import QPResult, TorqueQP
from .robot import Robot, State

__all__ = ["GravityCompensation", "TaskSpaceController"]


class TaskSpaceController:
    """``__call__(t, state) -> τ`` (nv,) [N·m], always finite and within the torque limits.

    Attributes:
        robot: the controller's model (the QP's robot).
        law: a :class:`~dq_taskspace.laws.base.Law`.
        trajectory: a :class:`~dq_taskspace.trajectory.Trajectory` (``trajectory(t)`` ->
            Reference).
        qp: the :class:`TorqueQP`.
        last_law: LawOutput of the last step (None before the first).
        last_qp: QPResult of the last step.
        last_ref: Reference of the last step.
        steps: number of control steps since construction / :meth:`reset`.
    """

    def __init__(self, robot: Robot, law, trajectory, qp: TorqueQP | None = None) -> None:
        if not callable(getattr(law, "compute", None)) or not callable(getattr(law, "reset", None)):
            raise InvalidInput(f"law must be a Law (compute, reset), got {law!r}", name="law")
        if not callable(trajectory):
            raise InvalidInput(
                f"trajectory must be callable t -> Reference, got {trajectory!r}",
                name="trajectory",
            )
        if qp is not None and not isinstance(qp, TorqueQP):
            raise InvalidInput(f"qp must be a TorqueQP, got {qp!r}", name="qp")
        self.robot = robot
        self.law = law
        self.trajectory = trajectory
        self.qp = qp if qp is not None else TorqueQP(robot)
        if self.qp.robot.nv != robot.nv or self.qp.robot.name != robot.name:
            raise InvalidInput(f"qp is for {self.qp.robot!r}, controller for {robot!r}", name="qp")
        self.reset()

    def reset(self) -> None:
        """Forget the sign memory, the law's state and the QP's warm start."""
        self.last_law = None
        self.last_qp: QPResult | None = None
        self.last_ref = None
        self.steps = 0
        self._x_prev: np.ndarray | None = None
        self.law.reset()
        self.qp.reset()

    def __call__(self, t: float, state: State) -> np.ndarray:
        x = state.x
        xp = self._x_prev
        if xp is not None and (x[0] * xp[0] + x[1] * xp[1] + x[2] * xp[2] + x[3] * xp[3] < 0.0):
            x = -x
        self._x_prev = x
        ref = self.trajectory(t)
        out = self.law.compute(x, state.twist, ref)
        res = self.qp.solve(state, out.accel)
        self.last_ref = ref
        self.last_law = out
        self.last_qp = res
        self.steps += 1
        return res.tau

    @property
    def fallback_count(self) -> int:
        """QP fallbacks (safe torque used) since the last reset."""
        return self.qp.fallback_count


class GravityCompensation:
    """``τ = clip(g(q))``: holds the arm still in a perfect-model simulation."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._lim = robot.tau_limit.copy()
        self.last_law = None
        self.last_qp = None
        self.last_ref = None

    def reset(self) -> None:
        """Nothing to forget."""

    def __call__(self, t: float, state: State) -> np.ndarray:
        return np.clip(self.robot.gravity(state.q), -self._lim, self._lim)
