"""QP constraints as objects (issue 11 item 3): the default set is today's set, a new constraint
is one class, the QP stacks whatever it is given, and bad constraints are named."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from test_qp import robot, states  # the QP tests' robots (cached) and random states

from dq_taskspace import InvalidInput
from dq_taskspace.qp.constraints import (
    Constraint,
    ConstraintRows,
    JointLimits,
    TorqueLimits,
    default_constraints,
)
from dq_taskspace.qp.torque_qp import INACCURATE, OSQP_SETTINGS, TorqueQP
from dq_taskspace.robot.model import Robot, State


class JointAccelBound(Constraint):
    """One row ``lo ≤ q̈_j ≤ hi`` [rad/s²], returned as new arrays (the QP copies them)."""

    name = "joint_accel_bound"

    def __init__(self, joint: int, lo: float, hi: float) -> None:
        self.joint, self.lo, self.hi = joint, lo, hi

    def setup(self, robot: Robot, dt: float) -> int:
        self._row = np.zeros((1, robot.nv))
        self._row[0, self.joint] = 1.0
        return 1

    def compute(self, state: State, out: ConstraintRows) -> ConstraintRows:
        return ConstraintRows(self._row, np.array([self.lo]), np.array([self.hi]))


class FrameVerticalAcceleration(Constraint):
    """One row: the classical vertical acceleration of a frame's origin (base frame)
    ``z̈ = J_z q̈ + c_z(q, v) ≤ zdd_max`` [m/s²], from the frame's own Pinocchio terms: how an
    obstacle constraint reaches other frames than the end effector (the Robot at bind time,
    its own data, the State's q and v)."""

    name = "frame_vertical_acceleration"

    def __init__(self, frame: str, zdd_max: float) -> None:
        self.frame, self.zdd_max = frame, zdd_max

    def setup(self, robot: Robot, dt: float) -> int:
        self._model = robot.model
        self._data = robot.model.createData()
        self._fid = robot.model.getFrameId(self.frame)
        return 1

    def compute(self, state: State, out: ConstraintRows) -> ConstraintRows:
        m, d, f = self._model, self._data, self._fid
        pin.forwardKinematics(m, d, state.q, state.v, np.zeros(m.nv))
        pin.computeJointJacobians(m, d, state.q)
        pin.updateFramePlacement(m, d, f)
        waligned = pin.LOCAL_WORLD_ALIGNED
        out.A[0] = pin.getFrameJacobian(m, d, f, waligned)[2]
        c = pin.getFrameClassicalAcceleration(m, d, f, waligned).linear[2]
        out.lower[0] = -np.inf
        out.upper[0] = self.zdd_max - c
        return out


def frame_zdd(r: Robot, frame: str, s: State, qdd: np.ndarray) -> float:
    d = r.model.createData()
    f = r.model.getFrameId(frame)
    pin.forwardKinematics(r.model, d, s.q, s.v, qdd)
    pin.updateFramePlacement(r.model, d, f)
    acc = pin.getFrameClassicalAcceleration(r.model, d, f, pin.LOCAL_WORLD_ALIGNED)
    return float(acc.linear[2])


@pytest.mark.parametrize("solver", ["osqp", "daqp"])
def test_the_default_set_is_torque_and_joint_limits(solver: str) -> None:
    r = robot("panda")
    qp = TorqueQP(r, solver=solver)
    explicit = TorqueQP(r, solver=solver, constraints=[TorqueLimits(), JointLimits()])
    assert [c.name for c in qp.constraints] == ["torque_limits", "joint_limits"]
    assert qp.n_rows == 2 * r.nv
    for s, rng in states(r, 1, 20, vscale=1.0):
        a = rng.normal(size=6) * 300.0
        x, y = qp.solve(s, a), explicit.solve(s, a)
        np.testing.assert_array_equal(x.tau, y.tau)
        assert x.status == y.status
    pr = qp.problem(s, a)
    np.testing.assert_array_equal(pr.rows["torque_limits"].A, s.M)
    np.testing.assert_allclose(pr.rows["torque_limits"].upper, r.tau_limit - s.h)
    np.testing.assert_array_equal(pr.rows["joint_limits"].A, np.eye(r.nv))


@pytest.mark.parametrize("solver", ["osqp", "daqp"])
def test_an_added_joint_acceleration_bound_is_respected(solver: str) -> None:
    """Bound q̈_4 to [−0.5, 0.5] rad/s² on top of the defaults: every solve respects it, it is
    active where the default QP's q̈_4 is outside, and the optimum is daqp's (exact) on the
    same stacked problem."""
    r = robot("panda")
    j, lo, hi = 3, -0.5, 0.5
    extra = JointAccelBound(j, lo, hi)
    qp = TorqueQP(r, solver=solver, constraints=[*default_constraints(), extra])
    ref = TorqueQP(r, solver="daqp", constraints=[*default_constraints(), extra])
    plain = TorqueQP(r)
    assert qp.n_rows == 2 * r.nv + 1
    outside = 0
    for s, rng in states(r, 2, 30, vscale=0.3):
        a = rng.normal(size=6) * 5.0
        res, other, free = qp.solve(s, a), ref.solve(s, a), plain.solve(s, a)
        assert not res.fallback, res.status
        assert lo - 1e-9 <= res.qdd[j] <= hi + 1e-9
        np.testing.assert_allclose(res.tau, s.M @ res.qdd + s.h, rtol=1e-10, atol=1e-8)
        np.testing.assert_allclose(res.qdd, other.qdd, atol=1e-6 * (1 + np.abs(other.qdd).max()))
        if not lo <= free.qdd[j] <= hi:
            outside += 1
            assert "joint_accel_bound" in res.active_constraints
    assert outside >= 10
    assert qp.active_counts["joint_accel_bound"] >= outside
    assert extra.robot is None  # the QP bound a copy; the given object is unchanged


def test_a_constraint_on_another_frame_is_respected() -> None:
    """A constraint built from another frame's Jacobian and classical acceleration (the
    pattern of an obstacle row, one-sided with lower = −inf): the elbow frame may not
    accelerate upward by more than −0.3 m/s², and the resulting q̈ does exactly that (checked
    through Pinocchio); where daqp finds the stacked problem infeasible the step falls back.
    OSQP converges (an infinite bound passed to OSQP's update as ±inf stalls ADMM at
    max_iter on every step)."""
    r = robot("panda")
    frame, zmax = "panda_link4", -0.3
    cs = [*default_constraints(), FrameVerticalAcceleration(frame, zmax)]
    qp, ref = TorqueQP(r, constraints=cs), TorqueQP(r, constraints=cs, solver="daqp")
    active = solved = 0
    for s, rng in states(r, 3, 20, vscale=0.3):
        a = rng.normal(size=6)
        res, other = qp.solve(s, a), ref.solve(s, a)
        assert res.fallback == other.fallback, (res.status, other.status)
        if res.fallback:
            assert "infeasible" in res.status
            continue
        solved += 1
        assert res.status == "solved" and res.iterations < OSQP_SETTINGS["max_iter"]
        zdd = frame_zdd(r, frame, s, res.qdd)
        assert zdd <= zmax + 1e-7
        np.testing.assert_allclose(res.qdd, other.qdd, atol=1e-6 * (1 + np.abs(other.qdd).max()))
        if "frame_vertical_acceleration" in res.active_constraints:
            active += 1
            assert zdd == pytest.approx(zmax, abs=1e-7)
    assert solved >= 15 and active >= 10


@pytest.mark.parametrize("solver", ["osqp", "daqp"])
def test_without_constraints_the_qp_is_the_closed_form(solver: str) -> None:
    r = robot("ur5")
    qp = TorqueQP(r, solver=solver, constraints=[])
    assert qp.n_rows == 0
    for s, rng in states(r, 4, 5):
        a = rng.normal(size=6)
        pr = qp.problem(s, a)
        res = qp.solve(s, a)
        x = -np.linalg.solve(pr.P, pr.p)
        if np.all(np.abs(s.M @ x + s.h) <= r.tau_limit):
            assert res.status == "solved"
            np.testing.assert_allclose(res.qdd, x, atol=1e-6 * (1 + np.abs(x).max()))


def test_one_constraint_object_configures_several_qps() -> None:
    cs = default_constraints(position_margin=0.05)
    a = TorqueQP(robot("panda"), constraints=cs)
    b = TorqueQP(robot("ur5"), constraints=cs, dt=4e-3)
    assert a.constraint("joint_limits").robot is robot("panda")
    assert b.constraint("joint_limits").robot is robot("ur5")
    assert b.constraint("joint_limits").dt == 4e-3
    assert a.constraint("joint_limits").position_margin == 0.05
    for qp, r in ((a, robot("panda")), (b, robot("ur5"))):
        res = qp.solve(r.state(r.q_home, np.zeros(r.nv)), np.zeros(6))
        assert res.status == "solved"


class _Wrong(Constraint):
    name = "wrong"

    def setup(self, robot: Robot, dt: float) -> int:
        return 2

    def compute(self, state: State, out: ConstraintRows) -> ConstraintRows:
        return ConstraintRows(np.zeros((3, state.v.size)), np.zeros(3), np.ones(3))


class _Crossed(JointAccelBound):
    name = "crossed"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"constraints": [_Wrong()]}, "'wrong': A has shape"),
        ({"constraints": [_Crossed(0, 1.0, -1.0)]}, "'crossed'.*lower > upper"),
        ({"constraints": [TorqueLimits(), TorqueLimits()]}, "unique"),
        ({"constraints": [TorqueLimits(), "joint"]}, "Constraint objects"),
        ({"constraints": 3}, "sequence of Constraint"),
        ({"constraints": [JointLimits()], "position_margin": 0.02}, "position_margin"),
        ({"constraints": [JointLimits(position_margin=5.0)]}, "no joint range"),
    ],
)
def test_bad_constraints_are_named(kwargs: dict, match: str) -> None:
    with pytest.raises(InvalidInput, match=match):
        TorqueQP(robot("panda"), **kwargs)


def test_constraint_settings_are_checked() -> None:
    with pytest.raises(InvalidInput, match="max_braking"):
        JointLimits(max_braking=0.5)
    with pytest.raises(InvalidInput, match="position_margin"):
        JointLimits(position_margin=-1.0)
    with pytest.raises(InvalidInput, match="no constraint 'nope'"):
        TorqueQP(robot("z1")).constraint("nope")
    with pytest.raises(InvalidInput, match="not bound"):
        TorqueLimits().buffers()


class _Switch(JointAccelBound):
    """A bound whose rows turn bad at run time (NaN, then crossed)."""

    name = "switch"
    bad = 0.0

    def compute(self, state: State, out: ConstraintRows) -> ConstraintRows:
        out.A[0, self.joint] = 1.0
        out.lower[0], out.upper[0] = self.lo, self.hi + self.bad
        return out


@pytest.mark.parametrize("solver", ["osqp", "daqp"])
@pytest.mark.parametrize("bad", [np.nan, -10.0])
def test_bad_rows_at_run_time_give_the_safe_torque(solver: str, bad: float) -> None:
    r = robot("panda")
    qp = TorqueQP(r, solver=solver, constraints=[*default_constraints(), _Switch(0, -1.0, 1.0)])
    s, _ = next(states(r, 5, 1))
    assert not qp.solve(s, np.zeros(6)).fallback
    qp.constraint("switch").bad = bad
    res = qp.solve(s, np.zeros(6))
    assert res.fallback and res.status == "fallback:bad_constraint_rows"
    assert np.all(np.isfinite(res.tau)) and np.all(np.abs(res.tau) <= r.tau_limit)
    qp.constraint("switch").bad = 0.0
    assert not qp.solve(s, np.zeros(6)).fallback
    assert qp.fallback_count == 1


def test_rows_at_gives_a_constraints_rows_alone() -> None:
    r = robot("panda")
    jl = JointLimits().bind(r, 1e-3)
    s = r.state(r.q_home, np.zeros(r.nv))
    rows = jl.rows_at(s)
    assert rows.A.shape == (r.nv, r.nv) and np.all(rows.lower <= 0) and np.all(rows.upper >= 0)
    np.testing.assert_array_equal(rows.upper, TorqueQP(r).problem(s, np.zeros(6)).upper[r.nv :])


# --------------------------------------------------------------------------------------------
# an honest status (issue 12 item 4): a refinement that does not verify is never "solved"
# --------------------------------------------------------------------------------------------


class TaskAccelCap(Constraint):
    """``copies`` identical rows: the EE's body-frame x acceleration (paper order index 3)
    ``J₃ q̈ + (J̇q̇)₃ ≤ cap`` [m/s²]. More copies than joints make the active set degenerate
    (more active rows than variables, ADMM spreads the multiplier over all of them): OSQP
    solves it, its refinement cannot verify. (Two copies it still resolves: the near-singular
    KKT solve gives opposite multipliers and the wrongly signed one is dropped.)"""

    name = "task_accel_cap"

    def __init__(self, cap: float, copies: int) -> None:
        self.cap, self.copies = cap, copies

    def setup(self, robot: Robot, dt: float) -> int:
        return self.copies

    def compute(self, state: State, out: ConstraintRows) -> ConstraintRows:
        out.A[...] = state.J[3]
        out.lower[...] = -np.inf
        out.upper[...] = self.cap - state.Jdot_qdot[3]
        return out


def test_an_unverified_refinement_is_reported_inaccurate_and_counted() -> None:
    r = robot("panda")
    s = r.state(r.q_home, np.zeros(r.nv))
    a = np.array([0.0, 0.0, 0.0, 5.0, 0.0, 0.0])  # the cap (1 m/s²) binds
    one = TorqueQP(r, constraints=[*default_constraints(), TaskAccelCap(1.0, 1)])
    two = TorqueQP(r, constraints=[*default_constraints(), TaskAccelCap(1.0, r.nv + 1)])
    exact = one.solve(s, a)
    assert exact.status == "solved"
    assert (s.J @ exact.qdd + s.Jdot_qdot)[3] == pytest.approx(1.0, abs=1e-9)
    for k in range(1, 4):
        res = two.solve(s, a)
        assert res.status == INACCURATE and not res.fallback
        assert two.inaccurate_count == k and two.fallback_count == 0
        assert "task_accel_cap" in res.active_constraints
        # OSQP's own answer: within its tolerances of the exact one, not equal to it
        np.testing.assert_allclose(res.qdd, exact.qdd, atol=1e-2 * np.abs(exact.qdd).max())
        assert (s.J @ res.qdd + s.Jdot_qdot)[3] == pytest.approx(1.0, abs=1e-3)
        assert np.all(np.abs(res.tau) <= r.tau_limit)
        np.testing.assert_allclose(res.tau, s.M @ res.qdd + s.h, rtol=1e-10, atol=1e-8)
    assert one.inaccurate_count == 0
    two.reset()
    assert two.inaccurate_count == 0


def test_inaccurate_steps_are_counted_in_the_log_and_the_metrics() -> None:
    from dq_taskspace.analysis.metrics import summarize_log
    from dq_taskspace.control.controller import TaskSpaceController
    from dq_taskspace.laws import make_law
    from dq_taskspace.sim.arm import Simulator
    from dq_taskspace.trajectories.trajectory import make_trajectory

    r = robot("panda")
    traj = make_trajectory("circle", r.ee_pose(r.q_home), radius=0.05, period=1.0)
    runs = {}
    for copies in (1, r.nv + 1):
        qp = TorqueQP(r, constraints=[*default_constraints(), TaskAccelCap(-0.5, copies)])
        c = TaskSpaceController(r, make_law("dq", r.config.kp, r.config.kd), traj, qp)
        log = Simulator(r, c).run(r.q_home, None, 0.3)
        runs[copies] = (log, qp)
    log, qp = runs[r.nv + 1]
    assert log.qp_inaccurate_count == qp.inaccurate_count > 200
    inaccurate_rows = (log.qp_status == INACCURATE) & log.control_step
    assert np.count_nonzero(inaccurate_rows) == log.qp_inaccurate_count
    assert summarize_log(log, r.tau_limit).qp_inaccurate == log.qp_inaccurate_count
    assert log.fallback_count == 0
    single, qp1 = runs[1]  # the same cap as one row: every step verifies
    assert single.qp_inaccurate_count == 0 and qp1.active_counts["task_accel_cap"] > 200
