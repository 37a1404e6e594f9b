"""The torque rate as a QP constraint (qp/constraints/torque_rate.py and its core twin):
|τ − τ_prev| ≤ τ̇_max Δt per joint, the safe torque inside the same box, the first step from the
gravity torque, the compiled step equal to the Python one."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dq_taskspace import InvalidInput
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.jobs.loop import LoopSpec, ReferenceSpec, build_loop
from dq_taskspace.qp.constraints import TorqueRate, default_constraints
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.robot.model import load_robot

RATE = 1000.0  # robots/panda.toml [qp] torque_rate_limit [N·m/s]


def test_the_panda_has_franka_s_rate_limit_and_the_rows_say_it() -> None:
    """The TOML's 1,000 N·m/s on every joint; the rows are τ_prev ± τ̇_max Δt − h over M q̈,
    τ_prev the gravity torque before the first solve and the returned torque after it."""
    robot = load_robot("panda")
    assert robot.torque_rate_limit.tolist() == [RATE] * 7
    qp = TorqueQP(robot, dt=1e-3, constraints=(*default_constraints(), TorqueRate()))
    rng = np.random.default_rng(0)
    s = robot.state(robot.q_home + 0.1 * rng.standard_normal(7), 0.2 * rng.standard_normal(7))
    rows = qp.problem(s, np.zeros(6)).rows["torque_rate"]
    g = robot.gravity(s.q)
    np.testing.assert_allclose(rows.A, s.M)
    np.testing.assert_allclose(rows.lower, g - 1.0 - s.h, atol=1e-12)
    np.testing.assert_allclose(rows.upper, g + 1.0 - s.h, atol=1e-12)
    res = qp.solve(s, np.array([5.0, -5.0, 5.0, 3.0, 3.0, -3.0]))
    assert np.abs(res.tau - g).max() <= 1.0 + 1e-8
    rows = qp.problem(s, np.zeros(6)).rows["torque_rate"]
    np.testing.assert_allclose(rows.lower, res.tau - 1.0 - s.h, atol=1e-12)
    qp.reset()  # back to the gravity torque
    rows = qp.problem(s, np.zeros(6)).rows["torque_rate"]
    np.testing.assert_allclose(rows.lower, g - 1.0 - s.h, atol=1e-12)
    # a robot without a rate limit: no rows; a bad rate: named
    ur5 = TorqueQP(load_robot("ur5"), dt=1e-3, constraints=(*default_constraints(), TorqueRate()))
    assert ur5.constraint("torque_rate").n_rows == 0
    with pytest.raises(InvalidInput, match="torque_rate"):
        TorqueQP(robot, constraints=(TorqueRate(-1.0),))


def test_the_safe_torque_stays_inside_the_rate_box() -> None:
    """A step whose data is not finite falls back; its safe torque (here clip(g(q))) is moved
    into the torque-rate box around the last command instead of jumping to it."""
    robot = load_robot("panda")
    qp = TorqueQP(robot, dt=1e-3, constraints=(*default_constraints(), TorqueRate()))
    s = robot.state(robot.q_home, np.zeros(7))
    first = qp.solve(s, np.zeros(6))
    jumped = qp.solve(s, np.full(6, 400.0))  # wants far more than 1 N·m of change
    assert np.abs(jumped.tau - first.tau).max() == pytest.approx(1.0, abs=1e-8)
    bad = s._replace(h=np.full(7, np.nan))
    res = qp.solve(bad, np.zeros(6))
    assert res.fallback
    assert np.abs(res.tau - jumped.tau).max() <= 1.0 + 1e-12
    assert np.all(np.abs(res.tau) <= robot.tau_limit)


def _step_loop(backend: str):
    """A pose target 10 cm away with no ramp: the law asks for a torque jump at once."""
    robot = load_robot("panda")
    x0 = robot.state(robot.q_home, np.zeros(7)).x
    target = dq.dq_from_pose7(np.r_[dq.dq_translation(x0) + np.array([0.1, 0.0, 0.0]), x0[:4]])
    spec = LoopSpec(robot="panda", backend=backend, torque_rate=True,
                    reference=ReferenceSpec("pose", target=tuple(target), ramp=0.0))  # fmt: skip
    return build_loop(spec, robot=robot)


def test_core_and_numpy_rate_rows_give_the_same_torques() -> None:
    """The compiled step against the Python one on a step target (the rate rows active from
    the first step): the same torques to 1e-7 N·m, and every step within 1,000 N·m/s of the
    last, the first within it of the gravity torque."""
    logs = {b: _step_loop(b).run(0.15) for b in ("python", "native")}
    tp, tn = logs["python"].tau, logs["native"].tau
    np.testing.assert_allclose(tn, tp, atol=1e-7)
    robot = load_robot("panda")
    prev = np.vstack([robot.gravity(robot.q_home)[None, :], tn[:-1]])
    d = np.abs(tn - prev)[:-1]  # the last row holds the last command
    assert d.max() <= 1.0 + 1e-8
    assert (d.max(axis=1) > 1.0 - 1e-6).sum() > 10  # the rows were binding


def test_core_makes_the_torque_type_rows_only_for_a_solve() -> None:
    """The core's closed form tests its torque against the torque-type rows' bounds on τ
    without making the rows; a step that needs a solve makes them. On the step target (solves
    while the rate binds, then closed forms): after a solve the rows are the formulas',
    −τ_max − h ≤ M q̈ ≤ τ_max − h and τ_prev ∓ τ̇_max Δt − h (to 1e-9 N·m), after a closed form
    they read NaN (``last_bounds``); both kinds of step are met."""
    loop = _step_loop("native")
    nat, robot = loop.controller, load_robot("panda")
    n, dt = robot.nv, loop.simulator.dt
    q, v = robot.q_home.copy(), np.zeros(n)
    tau_prev = robot.gravity(q)
    data = robot.model.createData()
    solved = closed = 0
    for k in range(600):
        skipped = nat.skipped_count
        tau = nat.step(k * dt, q, v)
        h = nat.state_terms(q, v)[5]
        lower, upper = nat.last_bounds()
        tl, tr = slice(0, n), slice(lower.size - n, lower.size)  # first and last constraints
        if nat.skipped_count > skipped:
            assert np.isnan(lower[tl]).all() and np.isnan(upper[tr]).all()
            closed += 1
        else:
            np.testing.assert_allclose(lower[tl], -robot.tau_limit - h, atol=1e-9)
            np.testing.assert_allclose(upper[tl], robot.tau_limit - h, atol=1e-9)
            np.testing.assert_allclose(lower[tr], tau_prev - RATE * dt - h, atol=1e-9)
            np.testing.assert_allclose(upper[tr], tau_prev + RATE * dt - h, atol=1e-9)
            solved += 1
        tau_prev = tau
        v = v + dt * pin.aba(robot.model, data, q, v, tau)  # semi-implicit Euler
        q = pin.integrate(robot.model, q, dt * v)
    assert solved > 10 and closed > 10, (solved, closed)


def test_a_loop_bounds_the_rate_by_default() -> None:
    """The default LoopSpec gives the QP the rate rows; torque_rate=False does not."""
    names = [c.name for c in build_loop(LoopSpec(robot="panda")).qp.constraints]
    assert names == ["torque_limits", "joint_limits", "torque_rate"]
    off = build_loop(LoopSpec(robot="panda", torque_rate=False)).qp.constraints
    assert [c.name for c in off] == ["torque_limits", "joint_limits"]
    with pytest.raises(InvalidInput, match="torque_rate: expected True or False"):
        LoopSpec(torque_rate=1)
