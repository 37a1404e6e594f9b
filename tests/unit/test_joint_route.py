"""The joint route to a pose target (trajectories/joint_route.py, issue 12 items 1 and 2)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dq_taskspace.errors import InvalidInput
from dq_taskspace.geometry.dualquat import (
    dq_from_pose7,
    dq_mul,
    dq_to_se3,
    quat_conj,
)
from dq_taskspace.jobs.soak import reachable_configuration
from dq_taskspace.jobs.track import TrackSpec, run_track, track_json
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.robot.model import load_robot
from dq_taskspace.trajectories.joint_route import (
    IK_TOL,
    JointPath,
    choose_route,
    screw_is_clear,
    solve_ik,
)
from dq_taskspace.trajectories.trajectory import PoseTarget


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def _pairs(robot, count: int, seed: int):
    """The issue's sampler: FK of random q within the limits less 0.2 rad, TCP height ≥ 0.15 m,
    radius ≥ 0.25 m; (target configuration, start configuration)."""
    rng = np.random.default_rng(seed)
    return [(reachable_configuration(robot, rng), reachable_configuration(robot, rng))
            for _ in range(count)]  # fmt: skip


@pytest.fixture(scope="module")
def path(panda):
    q1 = panda.q_home + np.array([1.2, 0.3, -0.5, 0.4, 0.8, -0.3, 1.0])
    return JointPath(panda, panda.q_home, q1, min_duration=0.5)


def test_the_path_starts_and_ends_at_rest_within_its_limits(panda, path) -> None:
    T = path.duration
    assert T >= 0.5
    ts = np.linspace(0.0, T, 4001)
    post = [path.posture(t) for t in ts]
    q = np.array([p[0] for p in post])
    v = np.array([p[1] for p in post])
    a = np.array([p[2] for p in post])
    np.testing.assert_allclose(q[0], path.q_start, atol=1e-12)
    np.testing.assert_allclose(q[-1], path.q_goal, atol=1e-12)
    assert np.max(np.abs(v[0])) < 1e-12 and np.max(np.abs(v[-1])) < 1e-9
    assert np.max(np.abs(a[0])) < 1e-12 and np.max(np.abs(a[-1])) < 1e-6
    # velocity and acceleration within the fractions of the limits (0.7, 0.5), synchronised:
    # one joint at its bound
    vr = np.max(np.abs(v), axis=0) / panda.v_limit
    ar = np.max(np.abs(a), axis=0) / panda.accel_limit
    assert np.max(vr) <= 0.7 + 1e-9 and np.max(ar) <= 0.5 + 1e-9
    assert max(np.max(vr), np.max(ar)) > 0.69 * 0.5
    vp, ap = path.peak_rates()
    np.testing.assert_allclose(vp, np.max(np.abs(v), axis=0), rtol=1e-3, atol=1e-9)
    np.testing.assert_allclose(ap, np.max(np.abs(a), axis=0), rtol=1e-3, atol=1e-9)
    # every joint moves along the straight line q0 + s Δq (one s for all)
    dq = path.q_goal - path.q_start
    s = (q - path.q_start) @ dq / (dq @ dq)
    np.testing.assert_allclose(q, path.q_start + s[:, None] * dq, atol=1e-12)
    # the acceleration is continuous: no step between samples 0.25 ms apart
    assert np.max(np.abs(np.diff(a, axis=0))) < 0.05 * np.max(np.abs(a))


def test_the_reference_is_the_forward_kinematics_of_the_path(panda, path) -> None:
    """x_d = FK(q(t)); ω̂_d = J q̇ is 2 x_d* ẋ_d and Ω̂_d = J q̈ + J̇ q̇ is dω̂_d/dt (central
    differences, h = 1e-5 s); the sign of x_d is continuous."""
    h = 1e-5
    for t in np.linspace(0.05, path.duration - 0.05, 9):
        ref = path(t)
        q, _, _ = path.posture(t)
        np.testing.assert_allclose(np.abs(ref.x_d), np.abs(panda.ee_pose(q)), atol=1e-12)
        xp, xm = path(t + h).x_d, path(t - h).x_d
        xdot = (xp - xm) / (2 * h)
        tw = 2.0 * dq_mul(np.r_[quat_conj(ref.x_d[:4]), quat_conj(ref.x_d[4:])], xdot)
        # 2 x* ẋ = [0, ω] + ε [0, v] as quaternions: components 1:4 and 5:8
        np.testing.assert_allclose(np.r_[tw[1:4], tw[5:8]], ref.twist_d, atol=1e-6)
        dtw = (path(t + h).twist_d - path(t - h).twist_d) / (2 * h)
        np.testing.assert_allclose(dtw, ref.dtwist_d, atol=1e-4 * (1 + np.abs(dtw).max()))
    xs, _, _ = path.sample(np.linspace(0.0, path.duration, 500))
    assert np.min(np.sum(xs[1:, :4] * xs[:-1, :4], axis=1)) > 0.9


def test_ik_finds_the_configuration_of_a_reachable_pose(panda) -> None:
    for qt, q0 in _pairs(panda, 4, seed=5):
        T = dq_to_se3(panda.ee_pose(qt))
        sols = solve_ik(panda, T, q0)
        assert sols, "no IK solution for the FK of a configuration within the limits"
        for s in sols:
            assert s.position_error_m <= IK_TOL and s.orientation_error_rad <= IK_TOL
            assert np.all(s.q >= panda.q_lower + 0.05 - 1e-12)
            assert np.all(s.q <= panda.q_upper - 0.05 + 1e-12)
            data = panda.model.createData()
            pin.forwardKinematics(panda.model, data, s.q)
            Tq = pin.updateFramePlacement(panda.model, data, panda.frame_id)
            assert np.linalg.norm(Tq.translation - T.translation) <= 1e-6
        dist = [float(np.max(np.abs(s.q - q0) / panda.v_limit)) for s in sols]
        assert dist == sorted(dist)  # nearest (in move time) first


def test_ik_of_a_pose_out_of_reach_finds_nothing(panda) -> None:
    T = pin.SE3(np.eye(3), np.array([1.5, 0.0, 0.3]))
    assert solve_ik(panda, T, panda.q_home, seeds=3) == []


def test_a_short_screw_near_home_is_clear_a_screw_through_a_limit_is_not(panda) -> None:
    x0 = panda.ee_pose(panda.q_home)
    q1 = panda.q_home + np.array([0.1, 0.1, 0.0, 0.1, 0.0, -0.1, 0.0])
    near = screw_is_clear(panda, panda.q_home, PoseTarget(x0, panda.ee_pose(q1), 1.0))
    assert near.clear, near.reason
    # joint 1 from −2.6 to +2.6 rad: the screw turns the other way round through the base
    qa, qb = panda.q_home.copy(), panda.q_home.copy()
    qa[0], qb[0] = -2.6, 2.6
    chk = screw_is_clear(panda, qa, PoseTarget(panda.ee_pose(qa), panda.ee_pose(qb), 1.0))
    assert not chk.clear and chk.reason


def test_choose_route(panda) -> None:
    x0 = panda.ee_pose(panda.q_home)
    far = dq_from_pose7(np.array([1.5, 0.0, 0.3, 0.0, 1.0, 0.0, 0.0]))  # out of reach
    with pytest.raises(InvalidInput, match="route"):
        choose_route(panda, panda.q_home, x0, far, route="joint")
    auto = choose_route(panda, panda.q_home, x0, far, route="auto")
    assert auto.route == "screw" and auto.fallback and "no inverse-kinematics" in auto.reason
    with pytest.raises(InvalidInput, match="route"):
        choose_route(panda, panda.q_home, x0, far, route="straight")


def test_the_posture_reference_shifts_the_qp_posture_term(panda) -> None:
    qp = TorqueQP(panda)
    st = panda.state(panda.q_home + 0.1, np.full(panda.nv, 0.2))
    a = np.zeros(6)
    base = qp.problem(st, a)
    qp.set_posture_reference(panda.q_home, np.zeros(panda.nv), np.zeros(panda.nv))
    same = qp.problem(st, a)
    np.testing.assert_allclose(same.p, base.p, atol=1e-14)
    qr, vr, ar = panda.q_home + 0.3, np.full(panda.nv, 0.1), np.full(panda.nv, -0.5)
    qp.set_posture_reference(qr, vr, ar)
    shifted = qp.problem(st, a)
    delta = qp.posture_kp * (qr - panda.q_home) + qp.posture_kd * vr + ar
    np.testing.assert_allclose(shifted.p - base.p, -qp.w_posture * delta, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(shifted.P, base.P, atol=1e-14)
    qp.set_posture_reference(None)
    np.testing.assert_allclose(qp.problem(st, a).p, base.p, atol=1e-14)


def test_route_joint_needs_a_pose_target() -> None:
    with pytest.raises(InvalidInput, match="route"):
        run_track(TrackSpec(trajectory="circle", route="joint", duration=0.01))
    with pytest.raises(InvalidInput, match="route"):
        run_track(TrackSpec(trajectory="circle", route="zigzag", duration=0.01))


@pytest.mark.slow
@pytest.mark.parametrize(("law", "pair"), [("dq", 0), ("dq", 1), ("dq", 2), ("se3", 3),
                                           ("geodesic", 4)])  # fmt: skip
def test_random_reachable_pairs_are_reached_and_the_arm_comes_to_rest(panda, law, pair):
    """A few of the issue's random pairs (the 20 are measured by scripts/route_pairs.py): the
    target is reached within 1 mm and 0.01 rad, the joints at rest (≤ 0.05 rad/s), no limit
    violated."""
    qt, q0 = _pairs(panda, 5, seed=12)[pair]
    from dq_taskspace.geometry.dualquat import dq_to_xyzquat

    xq = dq_to_xyzquat(panda.ee_pose(qt))
    target = tuple(float(v) for v in (*xq[:3], xq[6], *xq[3:6]))
    res = run_track(TrackSpec(law=law, trajectory="pose", target=target,
                              q0=tuple(float(v) for v in q0), duration=5.0), robot=panda,
                    swept=False)  # fmt: skip
    d = track_json(res)
    assert d["position_error_m"]["final"] <= 1e-3
    assert d["orientation_error_rad"]["final"] <= 0.01
    assert d["final_joint_speed_max_rad_s"] <= 0.05
    assert d["torque_limit_violations"] == 0 and d["qp_failures"] == 0
    assert d["route"] in ("screw", "joint") and d["route_reason"]
    log = res.log
    assert np.all(log.q >= panda.q_lower - 1e-6) and np.all(log.q <= panda.q_upper + 1e-6)
    assert np.all(np.abs(log.v) <= panda.v_limit * (1 + 1e-6))
