"""The joint-limit rows under a bounded torque rate (qp/constraints/joint_limits.py, the rated
bounds, and their core twin): a joint driven as hard as the rows and the rate allow, from rest
towards its limit, keeps its velocity and position limits and never meets a step on which the
rows ask for more change of q̈ than the rate gives; the instant rows do (the can-fail check);
the compiled step equals the Python one on that run's states."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from dq_taskspace.native import native_available
from dq_taskspace.qp.constraints import JointLimits, TorqueRate, default_constraints
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.robot.model import load_robot as _load

DT = 1e-3
load_robot = functools.cache(_load)  # one Panda for the module


def _bound(robot, rated: bool) -> JointLimits:
    jl = JointLimits().bind(robot, DT)
    jl.rate_aware(robot.torque_rate_limit if rated else None)
    return jl


def _drive(robot, jl: JointLimits, j: int, sign: float, steps: int = 2500) -> dict:
    """Joint ``j`` alone from home at rest, q̈_j as far towards ``sign`` as the rows and the
    change the full torque rate allows in one step (``τ̇_max Δt / Σ_k |M_jk|``: the torque of
    every joint within τ̇_max Δt of the last one) let it; semi-implicit Euler."""
    q, v = robot.q_home.copy(), np.zeros(robot.nv)
    a = 0.0
    worst_gap, qs, vs = -np.inf, [], []
    for _ in range(steps):
        s = robot.state(q, v)
        rows = jl.rows_at(s)
        lo, hi = rows.lower[j], rows.upper[j]
        step = robot.torque_rate_limit[j] * DT / np.abs(s.M[j]).sum()
        worst_gap = max(worst_gap, lo - (a + step), (a - step) - hi)  # > 0: no feasible q̈_j
        a = float(np.clip(sign * 1e3, max(lo, a - step), min(hi, a + step)))
        v[j] += DT * a
        q[j] += DT * v[j]
        qs.append(q.copy())
        vs.append(v.copy())
    return {"gap": worst_gap, "q": np.array(qs), "v": np.array(vs)}


@pytest.mark.parametrize(("j", "sign"), [(0, 1.0), (3, -1.0), (5, 1.0)])
def test_a_joint_driven_at_the_rated_rows_stops_inside_its_limits(j: int, sign: float) -> None:
    """Joints 1 (velocity ceiling, then braking), 4 (towards its lower limit) and 6: the rows
    never ask for more than the rate gives, the velocity stays below v_max and the joint stops
    inside its limits less the position margin."""
    robot = load_robot("panda")
    jl = _bound(robot, rated=True)
    run = _drive(robot, jl, j, sign)
    assert run["gap"] <= 1e-9
    assert np.abs(run["v"][:, j]).max() <= robot.v_limit[j]
    m = jl.position_margin
    assert run["q"][:, j].max() <= robot.q_upper[j] - m + 1e-6
    assert run["q"][:, j].min() >= robot.q_lower[j] + m - 1e-6
    assert abs(run["v"][-1, j]) < 1e-3  # at rest at the limit


def test_the_instant_rows_ask_for_a_jump_the_rate_cannot_give() -> None:
    """The same drive against the rows without the rate: at the velocity ceiling they ask q̈
    to drop from the acceleration limit to 0 in one step (by far more than the rate allows)."""
    robot = load_robot("panda")
    assert _drive(robot, _bound(robot, rated=False), 0, 1.0, steps=600)["gap"] > 1.0


def test_a_qp_with_rate_rows_makes_its_joint_rows_rate_aware() -> None:
    """TorqueQP hands its TorqueRate's rate to its JointLimits; without rate rows they stay
    instant; a bad rate_fraction is named."""
    from dq_taskspace import InvalidInput

    robot = load_robot("panda")
    qp = TorqueQP(robot, constraints=(*default_constraints(), TorqueRate()))
    assert qp.constraint("joint_limits")._jrate is not None
    assert TorqueQP(robot).constraint("joint_limits")._jrate is None
    with pytest.raises(InvalidInput, match="rate_fraction"):
        JointLimits(rate_fraction=1.5)


@pytest.mark.skipif(not native_available(), reason="native module unavailable")
def test_core_and_python_rated_rows_agree_on_the_drive() -> None:
    """The drive's states (joint 1 on its velocity ceiling, then braking to its limit) through
    a Python controller with rate rows and its native twin: the same joint rows, so the same
    torques (1e-9 N·m) and statuses, the joint rows active on some steps."""
    from dq_taskspace.control.controller import TaskSpaceController
    from dq_taskspace.laws import make_law
    from dq_taskspace.native import native_controller
    from dq_taskspace.trajectories.trajectory import make_trajectory

    robot = load_robot("panda")
    run = _drive(robot, _bound(robot, rated=True), 0, 1.0, steps=1800)

    def build() -> TaskSpaceController:
        law = make_law("dq", robot.config.kp, robot.config.kd)
        traj = make_trajectory("circle", robot.ee_pose(robot.q_home))
        qp = TorqueQP(robot, constraints=(*default_constraints(), TorqueRate()))
        return TaskSpaceController(robot, law, traj, qp)

    py_ctrl = build()
    nat = native_controller(build())
    worst = 0.0
    for k, (q, v) in enumerate(zip(run["q"][::6], run["v"][::6], strict=True)):
        tp = py_ctrl(k * DT, robot.state(q, v))
        tn = nat.step(k * DT, q, v)
        assert nat.last_qp.status == py_ctrl.last_qp.status, k
        worst = max(worst, float(np.abs(tn - tp).max()))
    assert worst <= 1e-9
    assert py_ctrl.qp.active_counts["joint_limits"] > 0


@pytest.mark.skipif(not native_available(), reason="native module unavailable")
def test_core_rated_rows_equal_the_python_formula_near_and_far_from_the_limits() -> None:
    """The core's joint rows under the rate (its test that skips the formula on joints far
    from their limits, joint_limits.cpp rated()) against the Python formula on 600 states:
    each joint's position drawn near its limits (within 0.1 rad, past them included) or
    anywhere between, its velocity up to 1.2 v_max either way; the bounds equal to 1e-9
    (relative), and both kinds of joint are met (rows below a_max and rows at it)."""
    from dq_taskspace.control.controller import TaskSpaceController
    from dq_taskspace.laws import make_law
    from dq_taskspace.native import native_controller
    from dq_taskspace.trajectories.trajectory import make_trajectory

    robot = load_robot("panda")
    law = make_law("dq", robot.config.kp, robot.config.kd)
    traj = make_trajectory("circle", robot.ee_pose(robot.q_home))
    qp = TorqueQP(robot, constraints=(*default_constraints(), TorqueRate()))
    py_ctrl = TaskSpaceController(robot, law, traj, qp)
    nat = native_controller(py_ctrl)
    jl = qp.constraint("joint_limits")
    r0 = 0
    for c in qp.constraints:
        if c is jl:
            break
        r0 += c.n_rows
    n = robot.nv
    rng = np.random.default_rng(7)
    lo, hi = robot.q_lower, robot.q_upper
    at_cap = below = 0
    for k in range(600):
        near = rng.random(n) < 0.5
        edge = np.where(rng.random(n) < 0.5, lo, hi)
        q = np.where(near, edge + rng.uniform(-0.1, 0.1, n), rng.uniform(lo, hi))
        v = rng.uniform(-1.2, 1.2, n) * robot.v_limit
        rows = jl.rows_at(robot.state(q, v))
        nat.step(k * DT, q, v)
        lower, upper = nat.last_bounds()
        for mine, theirs in ((lower[r0 : r0 + n], rows.lower), (upper[r0 : r0 + n], rows.upper)):
            np.testing.assert_allclose(mine, theirs, rtol=1e-9, atol=1e-9)
        at_cap += int(np.sum(np.isclose(rows.upper, robot.accel_limit, rtol=0, atol=0)))
        below += int(np.sum(rows.upper < robot.accel_limit))
    assert at_cap > 500 and below > 500, (at_cap, below)
