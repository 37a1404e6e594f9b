"""The constraint interface of the torque QP: a constraint yields its rows over q̈ at a state.

The decision variable of :class:`~dq_taskspace.qp.torque_qp.TorqueQP` is the joint
acceleration ``q̈`` (nv) [rad/s²]. A constraint contributes ``m`` rows

    lower(state) ≤ A(state) q̈ ≤ upper(state)

(in the manner of mink's ``Limit.compute_qp_inequalities(configuration, dt)``), with ``m``
fixed when the QP is set up, so that OSQP's sparsity pattern stays fixed (set up once, update
per step, warm start). One class per constraint:

- ``name``: used in statuses and reports (the QP counts the steps each constraint has an
  active row, :attr:`TorqueQP.active_counts`); unique within one QP.
- :meth:`Constraint.setup` ``(robot, dt) -> m``: validate against the robot, precompute what
  does not change, return the row count. ``robot`` is the controller's
  :class:`~dq_taskspace.robot.model.Robot` (model, limits, frame ids; a constraint that needs
  other frames than the end effector looks them up in ``robot.model`` here and keeps its own
  ``robot.model.createData()``), ``dt`` the control period [s].
- :meth:`Constraint.compute` ``(state, out) -> ConstraintRows``: the rows at ``state`` (a
  :class:`~dq_taskspace.robot.model.State`: q, v, EE pose, EE Jacobian, J̇q̇, M, h). ``out``
  holds views of the QP's stacked problem, shapes ``(m, nv)``, ``(m,)``, ``(m,)``, and keeps
  what this constraint wrote there at its previous call; fill it and return it (no copy), or
  return arrays of your own (the QP copies them in). A state-independent ``A`` need only be
  written when ``out`` is new.

:meth:`Constraint.bind` (called by the QP) returns a set-up copy, so one constraint object can
configure several QPs. Adding a constraint is one subclass plus a test; nothing in the QP
knows which constraints exist.

**The native protocol** (as for the laws, :mod:`dq_taskspace.laws.base`): a built-in
constraint the compiled core also implements defines ``native_config(self) -> dict[str, Any]``,
the flat keys of its rows' parameters in the core's config, or raises
:class:`~dq_taskspace.errors.NativeUnsupported` with a one-line reason (a subclass overriding
:meth:`Constraint.setup` or :meth:`Constraint.compute`). The QP's own ``native_config`` merges
them in the core's row order (:data:`~dq_taskspace.qp.torque_qp.NATIVE_ROWS`). A constraint of
your own has no ``native_config``: the controller then runs on the Python path, and the job's
``backend`` is ``"python"`` with the reason in its ``notes``.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from typing import TYPE_CHECKING, NamedTuple, TypeVar

import numpy as np

from dq_taskspace.errors import InvalidInput

if TYPE_CHECKING:  # pragma: no cover
    from dq_taskspace.robot.model import Robot, State

__all__ = ["Constraint", "ConstraintRows"]

_C = TypeVar("_C", bound="Constraint")


class ConstraintRows(NamedTuple):
    """The rows ``lower ≤ A q̈ ≤ upper`` of one constraint at one state."""

    A: np.ndarray
    """(m, nv) rows over the joint accelerations q̈ [rad/s²]; row i maps q̈ to the unit of
    ``lower[i]``, ``upper[i]`` (N·m for torque rows, rad/s² for joint rows, m/s² for the
    second derivative of a distance)."""
    lower: np.ndarray
    """(m,) lower bounds of ``A q̈``, in each row's unit (``-inf``: no lower side)."""
    upper: np.ndarray
    """(m,) upper bounds of ``A q̈``, in each row's unit (``+inf``: no upper side);
    ``lower ≤ upper`` row by row."""


class Constraint(ABC):
    """A QP constraint: a fixed number of rows over q̈, recomputed at every state.

    Attributes (after :meth:`bind`):
        name: the constraint's name in reports (a class default, overridable per instance).
        trusted_rows: True when :meth:`compute` returns a finite A and finite bounds with
            ``lower ≤ upper`` for every finite state (a class that sets it proves it in its
            docstring and tests); the QP then skips its per-step check of these rows. False
            (the default): the QP checks them each step (a NaN, an infinite A entry or
            ``lower > upper`` gives the safe torque) and maps ±inf bounds to OSQP's infinity.
        n_rows: the fixed row count m.
        robot: the Robot it was set up for.
        dt: the control period [s] it was set up for.
    """

    name: str = "constraint"
    trusted_rows: bool = False
    n_rows: int = -1
    robot: Robot | None = None
    dt: float = math.nan

    def bind(self: _C, robot: Robot, dt: float) -> _C:
        """A copy of this constraint set up for ``robot`` and control period ``dt`` [s] (the
        QP calls it once; ``self`` is left as it was)."""
        b = copy.copy(self)
        m = b.setup(robot, dt)
        if isinstance(m, bool) or not isinstance(m, int | np.integer) or m < 0:
            raise InvalidInput(
                f"constraint {b.name!r}: setup() must return a row count >= 0, got {m!r}",
                name="constraints",
                value=m,
            )
        b.n_rows, b.robot, b.dt = int(m), robot, float(dt)
        return b

    def buffers(self) -> ConstraintRows:
        """Zeroed rows of this (bound) constraint's shape, for use outside a QP."""
        if self.robot is None:
            raise InvalidInput(f"constraint {self.name!r} is not bound", name="constraints")
        m, n = self.n_rows, self.robot.nv
        return ConstraintRows(np.zeros((m, n)), np.zeros(m), np.zeros(m))

    def rows_at(self, state: State) -> ConstraintRows:
        """This (bound) constraint's rows at ``state``, as new arrays (not the hot path)."""
        r = self.compute(state, self.buffers())
        return ConstraintRows(*(np.array(a, dtype=float) for a in r))

    @abstractmethod
    def setup(self, robot: Robot, dt: float) -> int:
        """Validate against ``robot`` and ``dt`` [s], precompute; return the row count m."""

    @abstractmethod
    def compute(self, state: State, out: ConstraintRows) -> ConstraintRows:
        """The rows at ``state``: fill ``out`` and return it, or return new arrays of the same
        shapes (see the module docstring)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"
