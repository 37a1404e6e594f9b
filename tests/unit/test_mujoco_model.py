"""The MuJoCo plant's model (sim/mujoco_model.py) against Pinocchio's, on the shipped arms."""

from __future__ import annotations

import numpy as np
import pytest

from dq_taskspace.errors import DQTaskspaceError
from dq_taskspace.geometry.shapes import Ball, Box, Plane
from dq_taskspace.qp.constraints.obstacles import Obstacle
from dq_taskspace.robot.model import load_robot
from dq_taskspace.sim.mujoco_model import mjcf, plant_joint_values

mujoco = pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")

ROBOTS = ["panda", "ur5", "z1", "xarm7"]


def _model(robot, **kw):
    m = mujoco.MjModel.from_xml_string(mjcf(robot, **kw))
    return m, mujoco.MjData(m)


@pytest.mark.parametrize("name", ROBOTS)
def test_mass_matrix_and_bias_match_pinocchio(name: str) -> None:
    """With no friction, damping or armature: M(q), h(q, v) and g(q) equal Pinocchio's at 100
    random states to 1e-10 relative (the same inertias, placements and gravity)."""
    robot = load_robot(name)
    m, d = _model(robot, damping=0.0, frictionloss=0.0, armature=0.0)
    pm = robot.model
    pd = pm.createData()
    rng = np.random.default_rng(3)
    n = pm.nv
    assert m.nv == n and m.nu == n
    for _ in range(100):
        q = pin.randomConfiguration(pm)
        v = rng.normal(size=n)
        d.qpos[:] = q
        d.qvel[:] = v
        mujoco.mj_forward(m, d)
        M = np.zeros((n, n))
        mujoco.mj_fullM(m, d, M)
        h = d.qfrc_bias.copy()
        Mp = pin.crba(pm, pd, q)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        hp = pin.nonLinearEffects(pm, pd, q, v)
        gp = pin.computeGeneralizedGravity(pm, pd, q)
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        assert np.abs(M - Mp).max() <= 1e-10 * np.abs(Mp).max()
        assert np.abs(h - hp).max() <= 1e-10 * max(np.abs(hp).max(), 1.0)
        assert np.abs(d.qfrc_bias - gp).max() <= 1e-10 * max(np.abs(gp).max(), 1.0)


def test_the_panda_plant_has_its_identified_friction() -> None:
    """[plant] of robots/panda.toml: Gaz et al. 2019's Coulomb level (φ1/2) per joint."""
    robot = load_robot("panda")
    m, _ = _model(robot)
    phi1 = np.array([0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489])
    np.testing.assert_allclose(m.dof_frictionloss, phi1 / 2, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(m.dof_damping, 0.0)
    np.testing.assert_allclose(m.opt.timestep, 1e-3)


def test_overrides_and_per_joint_values() -> None:
    robot = load_robot("panda")
    m, _ = _model(robot, damping=1.5, armature=[0.1] * 7)
    np.testing.assert_array_equal(m.dof_damping, 1.5)
    np.testing.assert_array_equal(m.dof_armature, 0.1)
    with pytest.raises(DQTaskspaceError, match=r"plant\.damping: expected 1 or 7 numbers"):
        plant_joint_values([1.0, 2.0], 7, "damping")


def test_the_arm_collides_with_obstacles_only() -> None:
    """The collision geometry is there (the Panda's 9 meshes and 8 finger boxes); arm geoms
    never collide with each other, obstacles collide with the arm: a ball placed on the hand
    gives contacts, the same posture without it none."""
    robot = load_robot("panda")
    m, d = _model(robot)
    arm = [i for i in range(m.ngeom) if m.geom_contype[i] == 1]
    assert len(arm) == 17
    d.qpos[:] = robot.q_home
    mujoco.mj_forward(m, d)
    assert d.ncon == 0
    x = robot.state(robot.q_home, np.zeros(7)).x
    from dq_taskspace.geometry import dualquat as dq

    hand = dq.dq_translation(x)
    for shape in (Ball(hand, 0.05), Box(hand, (0.1, 0.1, 0.1)), Plane(hand, (0, 0, 1))):
        m2, d2 = _model(robot, obstacles=[Obstacle(shape, name="o")])
        d2.qpos[:] = robot.q_home
        mujoco.mj_forward(m2, d2)
        assert d2.ncon > 0, type(shape).__name__
        g = {int(d2.contact.geom[k][j]) for k in range(d2.ncon) for j in range(2)}
        names = {m2.geom(i).name for i in g}
        assert "obstacle:o" in names


def test_capsule_and_mesh_obstacles_are_geoms_where_the_controller_has_them(tmp_path) -> None:
    """Every obstacle kind the controller knows is a MuJoCo geom: a capsule (its segment and
    radius) and a mesh (its hull's vertices, which MuJoCo collides as their convex hull). A
    geom's distance to probe points (mj_geomDistance against a tiny sphere) equals the
    controller's shape distance to 1e-6 m, and the hand touching each one gives a contact."""
    from dq_taskspace.geometry import dualquat as dq
    from dq_taskspace.geometry.shapes import Capsule, Mesh

    obj = tmp_path / "tetra.obj"
    obj.write_text("v 0 0 0\nv 0.2 0 0\nv 0 0.2 0\nv 0 0 0.2\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    robot = load_robot("panda")
    hand = dq.dq_translation(robot.state(robot.q_home, np.zeros(7)).x)
    dy = np.array([0.0, 0.1, 0.0])
    shapes = {"capsule": Capsule(hand - dy, hand + dy, 0.03),
              "mesh": Mesh(obj, position=hand - 0.05)}  # fmt: skip
    rng = np.random.default_rng(3)
    for kind, shape in shapes.items():
        xml = mjcf(robot, obstacles=[Obstacle(shape, name=kind)])
        probe = ('<body name="probe" mocap="true">'
                 '<geom name="probe" type="sphere" size="1e-4"/></body>')  # fmt: skip
        m = mujoco.MjModel.from_xml_string(xml.replace("<worldbody>", "<worldbody>" + probe, 1))
        d = mujoco.MjData(m)
        d.qpos[:] = robot.q_home
        g_obs, g_probe = m.geom(f"obstacle:{kind}").id, m.geom("probe").id
        for _ in range(5):
            p = hand + rng.uniform(-0.3, 0.3, 3)
            d.mocap_pos[0] = p
            mujoco.mj_forward(m, d)
            want = shape.distance(p).d - 1e-4
            if want > 0:  # MuJoCo's distance is for separated geoms
                got = mujoco.mj_geomDistance(m, d, g_obs, g_probe, 1.0, None)
                assert got == pytest.approx(want, abs=1e-6), (kind, p)
        m2 = mujoco.MjModel.from_xml_string(xml)
        d2 = mujoco.MjData(m2)
        d2.qpos[:] = robot.q_home
        mujoco.mj_forward(m2, d2)
        names = {m2.geom(int(d2.contact.geom[k][j])).name for k in range(d2.ncon) for j in (0, 1)}
        assert f"obstacle:{kind}" in names, kind
