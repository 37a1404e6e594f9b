"""The torque QP: joint torques τ from a desired body-twist derivative, M q̈ + h = τ, constraints.

- :mod:`~dq_taskspace.qp.torque_qp`: :class:`~dq_taskspace.qp.torque_qp.TorqueQP` (cost, OSQP
  set up once and updated per step, exact refinement, safe fallback) and its results.
- :mod:`~dq_taskspace.qp.constraints`: one class per constraint, on one interface.

The constraint interface (:mod:`~dq_taskspace.qp.constraints.base`). The decision variable is
``q̈`` (nv) [rad/s²]; a constraint contributes ``m`` rows ``lower ≤ A q̈ ≤ upper``:

- ``name``: its name in statuses and reports, unique within one QP.
- ``setup(robot, dt) -> m``: called once when the QP is built (through ``bind``, which works
  on a copy): validate against the :class:`~dq_taskspace.robot.model.Robot` (model, limits,
  frames; keep your own ``robot.model.createData()`` for other frames than the end
  effector), precompute, and return the fixed row count, so that OSQP's sparsity pattern
  stays fixed (set up once, update per step, warm start).
- ``compute(state, out) -> ConstraintRows(A, lower, upper)``: the rows at the
  :class:`~dq_taskspace.robot.model.State` (q, v, EE pose, EE Jacobian, J̇q̇, M, h). ``out``
  holds views of the QP's stacked problem, shapes ``(m, nv)``, ``(m,)``, ``(m,)``, and keeps
  what this constraint wrote at its previous call: fill it and return it (no copy), or return
  arrays of your own (copied in). ``±inf`` marks a row without that side.

``TorqueQP(robot, constraints=[...])`` stacks the rows of the list in order (default
:func:`~dq_taskspace.qp.constraints.default_constraints`: torque limits, then the joint
position/velocity/acceleration bounds) and knows nothing else about them; the result names the
constraints with an active row (``QPResult.active_constraints``) and the QP counts them
(``TorqueQP.active_counts``). A row that is not finite, or ``lower > upper``, at set-up is an
:class:`~dq_taskspace.errors.InvalidInput` naming the constraint; at run time it gives the safe
torque (status ``"fallback:bad_constraint_rows"``). A new constraint is one subclass and a
test (``tests/unit/test_qp_constraints.py`` adds a one-joint acceleration bound and a bound on
another frame's acceleration).
"""
