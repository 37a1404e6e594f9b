"""Robot bridge (issue 3): TOML configs, State vs Pinocchio, derivatives by finite differences
on the configuration manifold (pin.integrate), and the LOCAL vs classical acceleration."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dq_taskspace import ConfigError, InvalidInput
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.robot.model import (
    ROBOTS_DIR,
    Robot,
    available_robots,
    load_config,
    load_robot,
)

ROBOTS = available_robots()
SWAP = [3, 4, 5, 0, 1, 2]  # Pinocchio [lin, ang] <-> paper [ang, lin]


def random_qv(r: Robot, seed: int, vscale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return r.random_configuration(rng), vscale * rng.normal(size=r.nv)


# --------------------------------------------------------------------------------------------
# configuration files
# --------------------------------------------------------------------------------------------


def test_available_robots_lists_the_shipped_arms() -> None:
    assert {"panda", "ur5", "xarm7", "z1"} <= set(ROBOTS)
    # the package data is the repository's robots/ folder (a copy of it in a wheel install)
    shipped = sorted((Path(__file__).resolve().parents[2] / "robots").glob("*.toml"))
    assert [p.stem for p in shipped] == ROBOTS
    for p in shipped:
        assert (ROBOTS_DIR / p.name).read_bytes() == p.read_bytes(), p.name


def test_robots_are_found_from_the_package_not_the_cwd(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert load_config(ROBOTS_DIR / "panda.toml").ee_frame == "panda_hand_tcp"
    assert load_robot("panda").config.path == ROBOTS_DIR / "panda.toml"
    assert "panda" in available_robots()


def test_every_robot_loads_with_consistent_sizes(robot: Robot) -> None:
    r = robot
    n = r.nv
    assert r.nq == n and r.model.nv == n
    for a in (r.q_home, r.q_lower, r.q_upper):
        assert a.shape == (n,)
    assert r.tau_limit.shape == (n,) and np.all(r.tau_limit > 0)
    assert np.all(r.v_limit > 0) and r.accel_limit.shape == (n,)
    assert np.all(r.q_home >= r.q_lower) and np.all(r.q_home <= r.q_upper)
    assert len(r.config.kp) == 6 and len(r.config.kd) == 6
    assert r.model.frames[r.frame_id].name == r.config.ee_frame
    # read-only arrays: callers cannot corrupt the robot
    with pytest.raises(ValueError):
        r.tau_limit[0] = 0.0
    # EE geometry: either named collision objects attached to the EE joint, or a box
    geoms = r.ee_geometry_objects()
    assert len(geoms) == len(r.ee_geometry.collision)
    assert geoms or r.ee_geometry.box is not None


def test_panda_locks_the_fingers(panda: Robot) -> None:
    r = panda
    assert r.nv == 7
    assert not r.model.existJointName("panda_finger_joint1")
    assert r.config.lock_joints == ("panda_finger_joint1", "panda_finger_joint2")


def test_unknown_robot_is_named() -> None:
    with pytest.raises(InvalidInput, match="nosuchbot"):
        load_robot("nosuchbot")


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bot.toml"
    p.write_text(text)
    return p


BASE = (ROBOTS_DIR / "ur5.toml").read_text()


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda s: "colour = 'red'\n" + s, "colour"),
        (lambda s: s.replace("[gains]", "[gains]\nki = [1.0]"), "gains.ki"),
        (lambda s: s.replace("[qp]", "[qp]\nw_foo = 1.0"), "qp.w_foo"),
        (lambda s: s.replace("[ee_geometry]", "[ee_geometry]\nsphere = 1.0"), "ee_geometry.sphere"),
        (lambda s: s.replace('ee_frame = "tool0"\n', ""), "ee_frame"),
        (lambda s: s.replace("kd = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]", ""), "gains.kd"),
        (
            lambda s: s.replace("kp = [100.0, 100.0, 100.0, 100.0, 100.0, 100.0]", "kp = [1.0]"),
            "gains.kp",
        ),
        (
            lambda s: s.replace(
                "kp = [100.0, 100.0, 100.0, 100.0, 100.0, 100.0]", "kp = [1, 1, 1, 1, 1, -1]"
            ),
            "gains.kp",
        ),
        (lambda s: s.replace("w_posture = 1e-5", "w_posture = 'big'"), "qp.w_posture"),
        (lambda s: s.replace('loader = "ur5"', "loader = 5"), "loader"),
        (lambda s: s.replace("home = [0.0, -1.57", "home = [nan, -1.57"), "home"),
    ],
)
def test_config_errors_name_the_file_and_the_key(tmp_path, edit, key) -> None:
    p = _write(tmp_path, edit(BASE))
    with pytest.raises(ConfigError) as ei:
        load_config(p)
    assert ei.value.key == key
    assert str(p) in str(ei.value) and repr(key) in str(ei.value)


def test_malformed_toml_and_missing_file(tmp_path) -> None:
    p = _write(tmp_path, "name = [unclosed\n")
    with pytest.raises(ConfigError, match="malformed TOML"):
        load_config(p)
    with pytest.raises(ConfigError, match="no such robot file"):
        load_config(tmp_path / "missing.toml")


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ('ee_frame = "tool0"', 'ee_frame = "nowhere"', "ee_frame"),
        ("home = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]", "home = [0.0, 1.0]", "home"),
        (
            'collision = ["wrist_3_link_0", "ee_link_0"]',
            'collision = ["nothing_0"]',
            "ee_geometry.collision",
        ),
        (
            'collision = ["wrist_3_link_0", "ee_link_0"]',
            'collision = ["forearm_link_0"]',
            "ee_geometry.collision",
        ),
        (
            "home = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]",
            "home = [0.0, -1.57, 9.0, -1.57, -1.57, 0.0]",
            "home",
        ),
    ],
)
def test_model_dependent_config_errors(tmp_path, old, new, key) -> None:
    assert old in BASE
    p = _write(tmp_path, BASE.replace(old, new))
    with pytest.raises(ConfigError) as ei:
        load_robot(p)
    assert ei.value.key == key and str(p) in str(ei.value)


def test_a_copied_toml_loads_by_path(tmp_path) -> None:
    p = tmp_path / "my_ur5.toml"
    shutil.copy(ROBOTS_DIR / "ur5.toml", p)
    r = load_robot(str(p))
    assert r.nv == 6


# --------------------------------------------------------------------------------------------
# State vs Pinocchio
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_state_pose_equals_oMf(robot: Robot, seed: int) -> None:
    r = robot
    q, v = random_qv(r, seed)
    s = r.state(q, v)
    d = r.model.createData()
    pin.framesForwardKinematics(r.model, d, q)
    T = d.oMf[r.frame_id]
    np.testing.assert_allclose(dq.dq_to_matrix(s.x), T.homogeneous, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(s.x[:4]), 1.0, atol=1e-12)
    assert abs(s.x[:4] @ s.x[4:]) < 1e-12  # unit dual quaternion
    assert s.x[0] >= 0.0
    assert s.pose.equivalent(dq.DualQuaternion(dq.dq_from_se3(T)), 1e-12)
    np.testing.assert_allclose(r.ee_pose(q), s.x, atol=1e-14)


def test_state_dynamics_and_jacobian_match_pinocchio(robot: Robot) -> None:
    r = robot
    q, v = random_qv(r, 11)
    s = r.state(q, v)
    m, d = r.model, r.model.createData()
    Mc = pin.crba(m, d, q)
    np.testing.assert_allclose(s.M, np.triu(Mc) + np.triu(Mc, 1).T, atol=1e-10)
    np.testing.assert_allclose(s.M, s.M.T, atol=0)
    np.testing.assert_allclose(s.h, pin.nonLinearEffects(m, d, q, v), atol=1e-10)
    J = pin.computeFrameJacobian(m, d, q, r.frame_id, pin.LOCAL)
    np.testing.assert_allclose(s.J, J[SWAP], atol=1e-12)
    np.testing.assert_allclose(s.twist, s.J @ v, atol=1e-12)
    pin.forwardKinematics(m, d, q, v, np.zeros(r.nv))  # the documented way to get J̇q̇
    a0 = pin.getFrameAcceleration(m, d, r.frame_id, pin.LOCAL).vector
    np.testing.assert_allclose(s.Jdot_qdot, a0[SWAP], atol=1e-12)


def test_state_arrays_are_not_shared_between_calls(panda: Robot) -> None:
    r = panda
    q1, v1 = random_qv(r, 1)
    q2, v2 = random_qv(r, 2)
    s1 = r.state(q1, v1)
    M1, h1, J1, x1 = s1.M.copy(), s1.h.copy(), s1.J.copy(), s1.x.copy()
    r.state(q2, v2)
    np.testing.assert_array_equal(s1.M, M1)
    np.testing.assert_array_equal(s1.h, h1)
    np.testing.assert_array_equal(s1.J, J1)
    np.testing.assert_array_equal(s1.x, x1)


# --------------------------------------------------------------------------------------------
# derivatives by finite differences on the manifold
# --------------------------------------------------------------------------------------------


def _T(r: Robot, q: np.ndarray) -> pin.SE3:
    d = r.model.createData()
    pin.framesForwardKinematics(r.model, d, q)
    return d.oMf[r.frame_id].copy()


def test_jacobian_by_finite_differences(robot: Robot) -> None:
    """J dq = log6(T(q)⁻¹ T(q ⊕ ε dq)) / ε (body frame), central on the manifold."""
    r = robot
    q, dqv = random_qv(r, 3)
    s = r.state(q, np.zeros(r.nv))
    eps = 1e-6
    Tp = _T(r, pin.integrate(r.model, q, eps * dqv))
    Tm = _T(r, pin.integrate(r.model, q, -eps * dqv))
    fd = pin.log6(Tm.inverse() * Tp).vector[SWAP] / (2 * eps)
    np.testing.assert_allclose(fd, s.J @ dqv, atol=1e-7 * (1 + np.abs(fd).max()))


@pytest.mark.parametrize("seed", range(3))
def test_local_acceleration_is_the_derivative_of_the_body_twist(robot: Robot, seed: int) -> None:
    """d/dt twist(q(t), v(t)) = J q̈ + J̇q̇ = LOCAL spatial acceleration; the classical
    acceleration differs by ω × v."""
    r = robot
    rng = np.random.default_rng(100 + seed)
    q, v = random_qv(r, seed)
    a = rng.normal(size=r.nv)
    s = r.state(q, v)
    eps = 1e-5

    def twist_at(t: float) -> np.ndarray:
        qt = pin.integrate(r.model, q, t * v + 0.5 * t * t * a)
        return r.state(qt, v + t * a).twist

    fd = (twist_at(eps) - twist_at(-eps)) / (2 * eps)
    pred = s.J @ a + s.Jdot_qdot
    tol = 1e-6 * (1 + np.abs(fd).max())
    np.testing.assert_allclose(pred, fd, atol=tol)
    # Pinocchio's own LOCAL frame acceleration at (q, v, a)
    m, d = r.model, r.model.createData()
    pin.forwardKinematics(m, d, q, v, a)
    loc = pin.getFrameAcceleration(m, d, r.frame_id, pin.LOCAL).vector[SWAP]
    np.testing.assert_allclose(pred, loc, atol=1e-10 * (1 + np.abs(loc).max()))
    cla = pin.getFrameClassicalAcceleration(m, d, r.frame_id, pin.LOCAL).vector[SWAP]
    w, lin = s.twist[:3], s.twist[3:]
    assert np.linalg.norm(np.cross(w, lin)) > 1e-2  # the test can tell them apart
    np.testing.assert_allclose(cla[3:] - loc[3:], np.cross(w, lin), atol=1e-9)
    assert np.abs(cla - fd).max() > 100 * tol


def test_pose_derivative_is_half_x_twist(robot: Robot) -> None:
    """ẋ = ½ x ω̂ (paper eq. 11) for the State's pose and body twist, by finite differences."""
    r = robot
    q, v = random_qv(r, 7)
    s = r.state(q, v)
    eps = 1e-6
    xp = r.state(pin.integrate(r.model, q, eps * v), v).x
    xm = r.state(pin.integrate(r.model, q, -eps * v), v).x
    fd = (xp - xm) / (2 * eps)
    np.testing.assert_allclose(fd, dq.derivative_from_twist(s.x, s.twist), atol=1e-7)


# --------------------------------------------------------------------------------------------
# model variants for fault injection
# --------------------------------------------------------------------------------------------


def test_variants_scale_mass_limits_and_add_payload(panda: Robot) -> None:
    r = panda
    q, v = random_qv(r, 5)
    heavy = r.variant(mass_scale=1.2)
    np.testing.assert_allclose(heavy.state(q, v).M, 1.2 * r.state(q, v).M, rtol=1e-12)
    weak = r.variant(torque_scale=0.5)
    np.testing.assert_allclose(weak.tau_limit, 0.5 * r.tau_limit)
    loaded = r.variant(payload=2.0)
    dg = loaded.gravity(q) - r.gravity(q)
    # a point mass m at the EE: extra gravity torque = J_lin(world)^T (m g)
    d = r.model.createData()
    Jw = pin.computeFrameJacobian(r.model, d, q, r.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
    np.testing.assert_allclose(dg, -Jw.T @ (2.0 * r.model.gravity.linear), atol=1e-9)
    for bad in (
        {"mass_scale": 0.0},
        {"torque_scale": 1.5},
        {"payload": -1.0},
        {"mass_scale": float("nan")},
    ):
        with pytest.raises(InvalidInput):
            r.variant(**bad)


def test_check_qv_rejects_bad_input(panda: Robot) -> None:
    r = panda
    with pytest.raises(InvalidInput, match="shape"):
        r.check_qv(np.zeros(6), np.zeros(7))
    with pytest.raises(InvalidInput, match="finite"):
        r.check_qv(np.full(7, np.nan), np.zeros(7))


def test_hostile_toml_is_a_config_error(tmp_path, panda: Robot) -> None:
    """Regressions found by the fuzz tests: huge integers, deep nesting, NUL in the path."""
    p = _write(
        tmp_path,
        BASE.replace('loader = "ur5"', 'loader = "ur5"\ntorque_limit_scale = ' + "9" * 400),
    )
    with pytest.raises(ConfigError, match="torque_limit_scale"):
        load_config(p)
    p = _write(tmp_path, "a = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ConfigError, match="malformed"):
        load_config(p)
    with pytest.raises(ConfigError, match="cannot read"):
        load_robot("/tmp/pan\x00da.toml")
    with pytest.raises(InvalidInput):
        panda.check_qv("abcdefg", np.zeros(7))
