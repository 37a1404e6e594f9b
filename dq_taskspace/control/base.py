"""The :class:`Controller` protocol: what the simulator (and any closed loop) asks of a controller.

A controller maps the measured :class:`~dq_taskspace.robot.model.State` at time ``t`` [s] to
the joint torques ``τ`` (nv,) [N·m] held until its next step. The simulator computes that
State with the controller's own model (:attr:`Controller.robot`: the controller may believe a
different mass than the plant has) and, after each step, logs what the step did from
:attr:`Controller.last_qp` (the torque QP's :class:`~dq_taskspace.qp.torque_qp.QPResult`:
status, iterations, solve time, fallback), :attr:`Controller.last_ref` (the
:class:`~dq_taskspace.laws.base.Reference` the step tracked) and
:attr:`Controller.lambda_switches`. Between control steps it logs
:meth:`Controller.reference` ``(t)``.

:class:`~dq_taskspace.control.controller.TaskSpaceController` and
:class:`~dq_taskspace.control.controller.GravityCompensation` implement it; a new controller
needs nothing else (no subclassing: the protocol is structural).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:
    import numpy as np

    from dq_taskspace.laws.base import Reference
    from dq_taskspace.qp.torque_qp import QPResult
    from dq_taskspace.robot.model import Robot, State

__all__ = ["Controller"]


@runtime_checkable
class Controller(Protocol):
    """``controller(t, state) -> τ`` plus the read-outs the closed loop logs."""

    @property
    def robot(self) -> Robot:
        """The controller's model: the State it is given is computed with it."""
        ...

    @property
    def last_qp(self) -> QPResult | None:
        """The QP result of the last step (None: no step yet, or no QP)."""
        ...

    @property
    def last_ref(self) -> Reference | None:
        """The reference of the last step (None: no step yet, or no reference)."""
        ...

    @property
    def lambda_switches(self) -> int:
        """Cumulative λ switches of the controller's law (0 for laws without λ)."""
        ...

    def reference(self, t: float) -> Reference | None:
        """The reference at time ``t`` [s] (None: the controller tracks none)."""
        ...

    def reset(self) -> None:
        """Forget all state of previous steps (law memory, QP warm start, counters)."""
        ...

    def __call__(self, t: float, state: State) -> np.ndarray:
        """The torque (nv,) [N·m] for ``state`` at time ``t`` [s]; finite."""
        ...
