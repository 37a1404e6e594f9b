"""Torque QP (issue 3, DESIGN.md §5): closed form without active limits, hard torque limits and
cross-checks against other solvers with them, ABA consistency, limit-keeping acceleration
bounds and the safe fallback."""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest

from dq_taskspace import InvalidInput
from dq_taskspace.qp.torque_qp import OSQP_SETTINGS, TorqueQP
from dq_taskspace.robot.model import Robot, State, available_robots, load_robot

ROBOTS = available_robots()
OTHER_SOLVERS = ["daqp", "quadprog", "proxqp", "qpsolvers-osqp"]
# torque-limit scales at which random large task demands hit the torque limits (not only the
# acceleration bounds) yet stay feasible
# relative agreement of the optimal cost: exact active-set solvers to round-off; proxqp and
# per-call OSQP stop at their own (default) tolerances
COST_RTOL = {"daqp": 1e-8, "quadprog": 1e-8, "proxqp": 1e-5, "qpsolvers-osqp": 1e-3}
LIMIT_SCALE = {"panda": 0.4, "xarm7": 0.4, "ur5": 0.2, "z1": 0.2}


@functools.cache
def robot(name: str) -> Robot:
    return load_robot(name)


def states(r: Robot, seed: int, count: int, vscale: float = 0.3):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = r.random_configuration(rng, margin=0.3)
        yield r.state(q, vscale * rng.normal(size=r.nv)), rng


def closed_form(qp: TorqueQP, s: State, a: np.ndarray) -> np.ndarray:
    pr = qp.problem(s, a)
    return -np.linalg.solve(pr.P, pr.p)


def unconstrained_feasible(qp: TorqueQP, s: State, a: np.ndarray, margin: float = 1e-3) -> bool:
    pr = qp.problem(s, a)
    Ax = pr.A @ closed_form(qp, s, a)
    return bool(np.all(Ax > pr.lower + margin) and np.all(Ax < pr.upper - margin))


def joint_bounds(qp: TorqueQP, s: State) -> tuple[np.ndarray, np.ndarray]:
    """(q̈_lo, q̈_hi) of the joint-limit rows at ``s``."""
    rows = qp.problem(s, np.zeros(6)).rows["joint_limits"]
    np.testing.assert_array_equal(rows.A, np.eye(qp.n))
    return rows.lower, rows.upper


def task_cost(qp: TorqueQP, s: State, a: np.ndarray, qdd: np.ndarray) -> float:
    pr = qp.problem(s, a)
    return float(0.5 * qdd @ pr.P @ qdd + pr.p @ qdd)


@pytest.mark.parametrize("name", ROBOTS)
def test_without_active_limits_the_qp_is_the_weighted_least_squares_solution(name: str) -> None:
    r = robot(name)
    # softer posture PD than the default so that random states far from home leave the
    # acceleration bounds inactive (the closed form is what is tested, not the gains)
    qp = TorqueQP(r, posture_kp=10.0, posture_kd=6.0)
    checked = 0
    for s, rng in states(r, 1, 80):
        a = rng.normal(size=6)
        if not unconstrained_feasible(qp, s, a):
            continue
        res = qp.solve(s, a)
        x = closed_form(qp, s, a)
        assert not res.fallback and res.status == "solved"
        np.testing.assert_allclose(res.qdd, x, rtol=0, atol=1e-6 * np.linalg.norm(x))
        np.testing.assert_allclose(res.tau, s.M @ res.qdd + s.h, rtol=1e-12, atol=1e-9)
        assert not res.active_torque_limits.any()
        checked += 1
    assert checked >= 20


def test_closed_form_is_what_the_cost_says() -> None:
    """The QP's P, p are the expansion of the documented cost (independent rebuild)."""
    r = robot("panda")
    qp = TorqueQP(r, task_weight=[1, 2, 3, 4, 5, 6], w_posture=1e-3, w_tau=1e-5)
    s, rng = next(states(r, 4, 1))
    a = rng.normal(size=6)
    W = np.diag([1.0, 2, 3, 4, 5, 6])
    post = qp.posture_kp * (r.q_home - s.q) - qp.posture_kd * s.v

    def cost(x):
        e = s.J @ x + s.Jdot_qdot - a
        tau = s.M @ x + s.h
        return 0.5 * e @ W @ e + 0.5e-3 * (x - post) @ (x - post) + 0.5e-5 * tau @ tau

    x = closed_form(qp, s, a)
    g = np.array([(cost(x + 1e-6 * e) - cost(x - 1e-6 * e)) / 2e-6 for e in np.eye(r.nv)])
    assert np.abs(g).max() < 1e-6


@pytest.mark.parametrize("name", ROBOTS)
@pytest.mark.parametrize("solver", OTHER_SOLVERS)
def test_with_active_limits_torques_hold_and_match_another_solver(name: str, solver: str) -> None:
    # reduced torque limits so that they, not the acceleration bounds, are what binds
    r = robot(name).variant(torque_scale=LIMIT_SCALE.get(name, 0.2))
    qp = TorqueQP(r)
    ref = TorqueQP(r, solver=solver)
    active_seen = compared = 0
    for s, rng in states(r, 2, 12, vscale=0.3):
        a = rng.normal(size=6) * 300.0  # far beyond what the torques allow
        res = qp.solve(s, a)
        other = ref.solve(s, a)
        assert not res.fallback, res.status
        lim = r.tau_limit
        assert np.all(np.abs(res.tau) <= lim * (1 + 1e-9))
        np.testing.assert_allclose(res.tau, s.M @ res.qdd + s.h, rtol=1e-10, atol=1e-8)
        lo, hi = joint_bounds(qp, s)
        assert np.all(res.qdd >= lo - 1e-9) and np.all(res.qdd <= hi + 1e-9)
        if other.fallback:  # quadprog occasionally reports a feasible problem infeasible
            continue
        compared += 1
        active_seen += int(res.active_torque_limits.any())
        c1, c2 = task_cost(qp, s, a, res.qdd), task_cost(qp, s, a, other.qdd)
        scale = abs(c2) + 1.0
        tol = COST_RTOL[solver]
        assert c1 <= c2 + tol * scale, (c1, c2)
        assert abs(c1 - c2) <= tol * scale, (c1, c2)
        if solver in ("daqp", "quadprog"):  # exact active-set solvers: same point
            np.testing.assert_allclose(
                res.qdd, other.qdd, atol=1e-5 * (1 + np.abs(other.qdd).max())
            )
    assert active_seen >= 4 and compared >= 9


@pytest.mark.parametrize("name", ROBOTS)
def test_aba_reproduces_the_qp_acceleration(name: str) -> None:
    r = robot(name)
    qp = TorqueQP(r)
    d = r.model.createData()
    for k, (s, rng) in enumerate(states(r, 3, 10, vscale=1.0)):
        a = rng.normal(size=6) * (1.0 if k % 2 else 300.0)
        res = qp.solve(s, a)
        ddq = pin.aba(r.model, d, s.q, s.v, res.tau)
        np.testing.assert_allclose(ddq, res.qdd, atol=1e-8 * (1 + np.abs(ddq).max()))


# --------------------------------------------------------------------------------------------
# joint-limit keeping bounds
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ROBOTS)
def test_acceleration_bounds_are_ordered_even_outside_the_limits(name: str) -> None:
    r = robot(name)
    qp = TorqueQP(r)
    rng = np.random.default_rng(5)
    span = r.q_upper - r.q_lower
    for _ in range(200):
        q = rng.uniform(r.q_lower - 0.1 * span, r.q_upper + 0.1 * span)
        v = rng.normal(size=r.nv) * r.v_limit
        lo, hi = joint_bounds(qp, r.state(q, v))
        amax = r.accel_limit + 1e-12
        assert np.all(lo <= hi)
        # accel_limit caps accelerating; only a braking demand may exceed it
        assert np.all((hi <= amax) | (lo >= r.accel_limit))
        assert np.all((lo >= -amax) | (hi <= -r.accel_limit))
    # at rest inside the limits both bounds are within ±accel_limit and contain 0
    for _ in range(50):
        lo, hi = joint_bounds(qp, r.state(r.random_configuration(rng), np.zeros(r.nv)))
        assert np.all(lo >= -amax) and np.all(hi <= amax)
        assert np.all(lo <= 0.0) and np.all(hi >= 0.0)


@pytest.mark.parametrize("dt", [1e-3, 4e-3])
def test_following_the_upper_bound_stops_short_of_the_limit(dt: float) -> None:
    """The worst case the bounds allow: accelerate toward the limit at q̈_hi every step
    (semi-implicit Euler at the control period): position and velocity limits hold."""
    r = robot("panda")
    qp = TorqueQP(r, dt=dt)
    margin = qp.constraint("joint_limits").position_margin
    q = r.q_home.copy()
    v = np.zeros(r.nv)
    hit = np.zeros(r.nv, dtype=bool)
    for _ in range(int(3.0 / dt)):
        hi = joint_bounds(qp, r.state(q, v))[1]
        v = v + dt * hi
        q = q + dt * v
        assert np.all(q <= r.q_upper - margin + 1e-12)
        assert np.all(np.abs(v) <= r.v_limit + 1e-12)
        hit |= q > r.q_upper - margin - 1e-3
    assert hit.all()  # every joint got within 1 mrad of its margin: the bound is not too timid


# --------------------------------------------------------------------------------------------
# fallback, validation
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_gives_the_safe_torque(bad: float) -> None:
    r = robot("panda")
    qp = TorqueQP(r)
    s, _ = next(states(r, 6, 1))
    a = np.zeros(6)
    a[2] = bad
    res = qp.solve(s, a)
    assert res.fallback and res.status.startswith("fallback:")
    assert np.all(np.isfinite(res.tau)) and np.all(np.abs(res.tau) <= r.tau_limit)
    expected = np.clip(s.h - 10.0 * (s.M @ s.v), -r.tau_limit, r.tau_limit)
    np.testing.assert_allclose(res.tau, expected)
    assert qp.fallback_count == 1
    # the next good step solves normally again
    assert not qp.solve(s, np.zeros(6)).fallback
    assert qp.fallback_count == 1


def test_nan_state_never_reaches_the_robot_as_nan() -> None:
    r = robot("panda")
    qp = TorqueQP(r)
    s, _ = next(states(r, 7, 1))
    bad = s._replace(q=np.full(r.nv, np.nan), M=np.full((r.nv, r.nv), np.nan))
    res = qp.solve(bad, np.zeros(6))
    assert res.fallback and np.all(np.isfinite(res.tau))


def test_safe_torque_when_the_dynamics_are_not_finite() -> None:
    """h not finite: the safe torque is clip(g(q)) at a finite q, and zero at a NaN q (never
    handed to Pinocchio: the QP uses Robot.gravity_unchecked, which does not check its q)."""
    r = robot("panda")
    qp = TorqueQP(r)
    s, _ = next(states(r, 8, 1))
    nan_h = np.full(r.nv, np.nan)
    res = qp.solve(s._replace(h=nan_h), np.zeros(6))
    assert res.fallback
    np.testing.assert_allclose(
        res.tau, np.clip(r.gravity(s.q), -r.tau_limit, r.tau_limit), rtol=0, atol=1e-12
    )
    res = qp.solve(s._replace(q=np.full(r.nv, np.nan), h=nan_h), np.zeros(6))
    assert res.fallback and np.array_equal(res.tau, np.zeros(r.nv))


def test_infeasible_limits_fall_back_and_are_counted() -> None:
    """Past the position limit at full speed, the acceleration bound demands more braking than
    the torque limits give: the QP is infeasible; the safe torque is returned."""
    r = robot("panda").variant(torque_scale=0.05)
    qp = TorqueQP(r)
    q = r.q_home.copy()
    q[0] = r.q_upper[0] + 0.05
    v = np.zeros(r.nv)
    v[0] = r.v_limit[0]
    res = qp.solve(r.state(q, v), np.zeros(6))
    assert res.fallback, res.status
    assert "infeasible" in res.status
    assert np.all(np.isfinite(res.tau)) and np.all(np.abs(res.tau) <= r.tau_limit * (1 + 1e-12))
    assert qp.fallback_count == 1


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"solver": "cvxopt-nope"}, "solver"),
        ({"task_weight": [1, 2, 3]}, "task_weight"),
        ({"task_weight": -1.0}, "task_weight"),
        ({"w_posture": 0.0}, "w_posture"),
        ({"w_tau": -1.0}, "w_tau"),
        ({"dt": 0.0}, "dt"),
        ({"posture_kp": float("nan")}, "posture_kp"),
    ],
)
def test_bad_settings_are_named(kwargs: dict, name: str) -> None:
    with pytest.raises(InvalidInput) as ei:
        TorqueQP(robot("panda"), **kwargs)
    assert ei.value.name == name


def test_native_osqp_keeps_a_dense_fixed_pattern() -> None:
    r = robot("panda")
    qp = TorqueQP(r)
    n = r.nv
    assert qp._Ax.size == 2 * n * n and qp._triu_flat.size == n * (n + 1) // 2
    # a step whose M has exact zeros still updates in place (explicit zeros kept)
    s, _ = next(states(r, 8, 1))
    M = s.M.copy()
    M[0, 1:] = M[1:, 0] = 0.0
    res = qp.solve(s._replace(M=M), np.zeros(6))
    assert res.status == "solved"
    assert OSQP_SETTINGS["warm_starting"] and not OSQP_SETTINGS["polishing"]


def test_a_braking_demand_beyond_accel_limit_is_not_clipped() -> None:
    """Faster toward the limit than the braking ceiling allows: the upper bound demands more
    deceleration than accel_limit (only the torque limits bound it), the lower bound stays
    below it, and the solve brakes at that demand."""
    r = robot("panda")
    qp = TorqueQP(r)
    q = r.q_home.copy()
    v = np.zeros(r.nv)
    q[3] = r.q_upper[3] - 0.05  # elbow 5 cm from its upper limit (margin 0.01)
    v[3] = 1.5  # braking distance at 0.5·12.5 rad/s² is 0.18 rad
    s = r.state(q, v)
    lo, hi = joint_bounds(qp, s)
    assert hi[3] < -r.accel_limit[3]
    assert lo[3] <= hi[3]
    res = qp.solve(s, np.zeros(6))
    assert not res.fallback
    assert res.qdd[3] <= hi[3] + 1e-9
    assert "joint_limits" in res.active_constraints


@pytest.mark.parametrize(
    "kwargs",
    [
        {"task_weight": "abc"},
        {"task_weight": {"a": 1}},
        {"task_weight": [[], [0.0]]},
        {"osqp_settings": {"no_such_setting": 1}},
        {"osqp_settings": {"max_iter": "abc"}},
        {"osqp_settings": [1]},
        {"max_braking": 0.5},
        {"position_margin": 10.0},
    ],
)
def test_malformed_settings_are_invalid_input(kwargs: dict) -> None:
    with pytest.raises(InvalidInput):
        TorqueQP(robot("panda"), **kwargs)


@pytest.mark.parametrize("angle", [0.0, 3.0])
def test_unconstrained_first_gives_the_same_torques(angle: float) -> None:
    """Skipping OSQP when −P⁻¹p is feasible changes nothing but the work done: a circle
    (no limit active) and a task that drives joint 7 into its limit (bounds active for a
    while, OSQP re-entered warm-started) give the same torques as the default path."""
    from dq_taskspace.control.controller import TaskSpaceController
    from dq_taskspace.geometry.dualquat import dq_from_rt, dq_mul
    from dq_taskspace.laws import make_law
    from dq_taskspace.sim.arm import Simulator
    from dq_taskspace.trajectories.trajectory import make_trajectory

    r = robot("panda")
    x0 = r.ee_pose(r.q_home)
    if angle:
        rz = np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])
        traj = make_trajectory("pose", x0, target=dq_mul(x0, dq_from_rt(rz, np.zeros(3))))
    else:
        traj = make_trajectory("circle", x0, radius=0.05, period=1.0)
    logs, qps = [], []
    for first in (False, True):
        qp = TorqueQP(r, unconstrained_first=first)
        c = TaskSpaceController(r, make_law("dq", r.config.kp, r.config.kd), traj, qp)
        logs.append(Simulator(r, c).run(r.q_home, None, 1.5))
        qps.append(qp)
    a, b = logs
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-6 * np.abs(a.tau).max())
    np.testing.assert_array_equal(b.qp_fallback, a.qp_fallback)
    assert qps[0].skipped_count == 0 and qps[1].skipped_count > 0
    skipped = b.qp_iterations == 0
    if angle:  # the limit was active: OSQP ran on those steps
        assert qps[1].skipped_count < qps[1].solve_count
        assert (~skipped).sum() > 10
    else:
        assert qps[1].skipped_count == qps[1].solve_count


def test_unconstrained_first_must_be_a_bool() -> None:
    with pytest.raises(InvalidInput, match="unconstrained_first"):
        TorqueQP(robot("z1"), unconstrained_first="yes")


# --------------------------------------------------------------------------------------------
# QPFailure: raised where a caller asked for it
# --------------------------------------------------------------------------------------------


def test_raise_on_failure_raises_qpfailure_with_the_safe_step() -> None:
    from dq_taskspace import DQTaskspaceError, QPFailure

    r = robot("panda")
    s, _ = next(states(r, 6, 1))
    bad = np.array([0.0, 0.0, np.nan, 0.0, 0.0, 0.0])
    qp = TorqueQP(r, raise_on_failure=True)
    assert not qp.solve(s, np.zeros(6)).fallback  # a good step returns as usual
    with pytest.raises(QPFailure, match="nonfinite_input") as ei:
        qp.solve(s, bad)
    err = ei.value
    assert isinstance(err, DQTaskspaceError) and isinstance(err, RuntimeError)
    assert err.status == "fallback:nonfinite_input" and err.result.fallback
    np.testing.assert_array_equal(err.result.tau, TorqueQP(r).solve(s, bad).tau)
    assert qp.fallback_count == 1
    # an infeasible step (see test_infeasible_limits_fall_back_and_are_counted) too
    weak = r.variant(torque_scale=0.05)
    q = weak.q_home.copy()
    q[0] = weak.q_upper[0] + 0.05
    v = np.zeros(weak.nv)
    v[0] = weak.v_limit[0]
    with pytest.raises(QPFailure, match="infeasible") as ei:
        TorqueQP(weak, raise_on_failure=True).solve(weak.state(q, v), np.zeros(6))
    assert np.all(np.abs(ei.value.result.tau) <= weak.tau_limit * (1 + 1e-12))
    with pytest.raises(InvalidInput, match="raise_on_failure"):
        TorqueQP(r, raise_on_failure="yes")
