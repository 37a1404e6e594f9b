"""Collision spheres and obstacle distances: values, gradients and second derivatives against
finite differences (configurations perturbed on the manifold with ``pin.integrate``)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dq_taskspace.errors import ConfigError, InvalidInput
from dq_taskspace.geometry.shapes import Ball, Box, Plane, make_shape
from dq_taskspace.robot.collision import SphereSet
from dq_taskspace.robot.model import available_robots, load_robot

SHAPES = [
    Plane([0.0, 0.0, 0.1], [0.2, -0.1, 1.0]),
    Ball([0.45, 0.15, 0.25], 0.05),
    Box([0.5, 0.0, 0.05], [0.3, 0.4, 0.1]),
]


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def test_shapes_values():
    pl = Plane([0, 0, 0.1], [0, 0, 2.0])
    assert pl.distance(np.array([1.0, 2.0, 0.3]), 0.05).d == pytest.approx(0.15, abs=1e-15)
    b = Ball([0, 0, 0], 0.1)
    assert b.distance(np.array([0.3, 0.4, 0.0]), 0.1).d == pytest.approx(0.3, abs=1e-15)
    assert b.contains(np.array([0.05, 0, 0])) and not b.contains(np.array([0.2, 0, 0]))
    bx = Box([0, 0, 0], [0.2, 0.4, 0.6])
    # face, edge, corner and inside
    assert bx.distance(np.array([0.3, 0.0, 0.0])).d == pytest.approx(0.2)
    assert bx.distance(np.array([0.4, 0.5, 0.0])).d == pytest.approx(np.hypot(0.3, 0.3))
    assert bx.distance(np.array([0.2, 0.3, 0.4])).d == pytest.approx(np.sqrt(3) * 0.1)
    inside = bx.distance(np.array([0.05, 0.0, 0.0]))
    assert inside.d == pytest.approx(-0.05) and inside.n.tolist() == [1.0, 0.0, 0.0]


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.kind)
def test_shape_gradient_and_hessian_match_finite_differences(shape):
    rng = np.random.default_rng(3)
    h = 1e-6
    for _ in range(50):
        p = shape_point(shape, rng)
        r = 0.03
        dist = shape.distance(p, r)
        g = np.array([(shape.distance(p + h * e, r).d - shape.distance(p - h * e, r).d) / (2 * h)
                      for e in np.eye(3)])  # fmt: skip
        np.testing.assert_allclose(dist.n, g, atol=1e-7)
        assert np.linalg.norm(dist.n) == pytest.approx(1.0)
        Hn = np.array([(shape.distance(p + h * e, r).n - shape.distance(p - h * e, r).n) / (2 * h)
                       for e in np.eye(3)])  # fmt: skip
        np.testing.assert_allclose(dist.H, Hn, atol=1e-5 * max(1.0, np.abs(dist.H).max()))


def shape_point(shape, rng):
    """A random point away from the shape's non-differentiable sets."""
    while True:
        p = rng.uniform([0.1, -0.4, -0.2], [0.9, 0.4, 0.6])
        if isinstance(shape, Box):
            rel = np.abs(p - shape.center) - 0.5 * shape.size
            if np.min(np.abs(rel)) < 1e-3:
                continue
            if np.all(rel < 0):  # inside: avoid the medial surfaces (equidistant faces)
                s = np.sort(rel)
                if s[-1] - s[-2] < 1e-3:
                    continue
        if isinstance(shape, Ball) and np.linalg.norm(p - shape.center) < 1e-2:
            continue
        return p


def test_shape_bad_input():
    with pytest.raises(InvalidInput, match="normal"):
        Plane([0, 0, 0], [0, 0, 0])
    with pytest.raises(InvalidInput, match="radius"):
        Ball([0, 0, 0], -1.0)
    with pytest.raises(InvalidInput, match="center"):
        Ball([0, 0, float("nan")], 1.0)
    with pytest.raises(InvalidInput, match="size"):
        Box([0, 0, 0], [1, 0, 1])
    with pytest.raises(InvalidInput, match="cone"):
        make_shape("cone")


@pytest.mark.parametrize("name", available_robots())
def test_every_robot_has_collision_spheres_on_the_hand(name):
    robot = load_robot(name)
    spheres = SphereSet(robot)
    assert len(spheres) >= 1
    # at least one sphere sits within 0.15 m of the end-effector frame at home
    pin.framesForwardKinematics(robot.model, robot.model.createData(), robot.q_home)
    ee = robot.ee_pose(robot.q_home)
    from dq_taskspace.geometry.dualquat import dq_translation

    d = np.linalg.norm(spheres.centres(robot.q_home) - dq_translation(ee), axis=1)
    assert d.min() < 0.15


def test_panda_spheres_cover_hand_fingers_wrist_forearm(panda):
    frames = set(SphereSet(panda).frames)
    assert {"panda_hand", "panda_leftfinger", "panda_rightfinger", "panda_link7",
            "panda_link6", "panda_link5"} <= frames  # fmt: skip


def test_sphere_kinematics_match_finite_differences_on_the_manifold(panda):
    """p, J (∂p/∂q along pin.integrate) and b (the drift: d/dt of ṗ along q̈ = 0)."""
    spheres = SphereSet(panda)
    rng = np.random.default_rng(7)
    m = panda.model
    h = 1e-6
    for _ in range(5):
        q = panda.random_configuration(rng)
        v = rng.normal(size=m.nv)
        kin = spheres.kinematics(q, v)

        # the point Jacobian, column by column
        def at(dq, q=q):
            return spheres.centres(pin.integrate(m, q, dq))

        for j in range(m.nv):
            e = np.zeros(m.nv)
            e[j] = h
            np.testing.assert_allclose(kin.J[:, :, j], (at(e) - at(-e)) / (2 * h), atol=1e-7)
        # ṗ = J v
        np.testing.assert_allclose(kin.pdot, kin.J @ v, atol=1e-12)
        np.testing.assert_allclose(kin.pdot, (at(h * v) - at(-h * v)) / (2 * h), atol=1e-7)
        # p̈ at q̈ = 0: the motion q(t) = integrate(q, t v) has q̈ = 0 (a joint-space line)
        fd2 = (at(1e-4 * v) - 2 * kin.p + at(-1e-4 * v)) / 1e-8
        np.testing.assert_allclose(kin.b, fd2, atol=1e-4 * max(1.0, np.abs(kin.b).max()))
        # and with q̈: p̈ = J q̈ + b
        a = rng.normal(size=m.nv)
        dt = 1e-4
        fd2 = (at(dt * v + 0.5 * dt * dt * a) - 2 * kin.p + at(-dt * v + 0.5 * dt * dt * a)) / dt**2
        np.testing.assert_allclose(kin.J @ a + kin.b, fd2, atol=1e-4 * max(1.0, np.abs(fd2).max()))


def test_spherical_drift_is_the_classical_acceleration(panda):
    """The spatial acceleration misses ω × v: with a fast base joint the two differ, and only
    the classical one matches the finite difference (guards the frame choice)."""
    spheres = SphereSet(panda)
    q = panda.q_home.copy()
    v = np.zeros(panda.nv)
    v[0] = 2.0  # spin about the base axis: centripetal acceleration −ω² r toward the axis
    kin = spheres.kinematics(q, v)
    radial = kin.p[:, :2]
    expected = -4.0 * radial
    np.testing.assert_allclose(kin.b[:, :2], expected, atol=1e-9)
    np.testing.assert_allclose(kin.b[:, 2], 0.0, atol=1e-9)


def test_robot_without_spheres_is_a_clear_error(tmp_path):
    from dq_taskspace.robot.model import ROBOTS_DIR

    text = (ROBOTS_DIR / "ur5.toml").read_text()
    text = text[: text.index("# Collision spheres")]
    p = tmp_path / "ur5_bare.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match="collision_sphere"):
        SphereSet(load_robot(p))


@pytest.mark.parametrize(
    "entry, key",
    [
        ('frame = "wrist_3_link"\ncenter = [0, 0]\nradius = 0.1', "center"),
        ('frame = "wrist_3_link"\ncenter = [0, 0, 0]\nradius = -0.1', "radius"),
        ('frame = "wrist_3_link"\ncenter = [0, 0, 0]', "radius"),
        ('frame = "wrist_3_link"\ncenter = [0, 0, 0]\nradius = 0.1\ncolour = 1', "colour"),
    ],
)
def test_bad_sphere_entries_name_the_key(tmp_path, entry, key):
    from dq_taskspace.robot.model import ROBOTS_DIR, load_config

    text = (ROBOTS_DIR / "ur5.toml").read_text()
    text = text[: text.index("# Collision spheres")] + "[[collision_sphere]]\n" + entry + "\n"
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=rf"collision_sphere\[0\]\.{key}"):
        load_config(p)


def test_sphere_on_a_missing_frame(tmp_path):
    from dq_taskspace.robot.model import ROBOTS_DIR

    text = (ROBOTS_DIR / "ur5.toml").read_text()
    text += '[[collision_sphere]]\nframe = "no_such_link"\ncenter = [0, 0, 0]\nradius = 0.1\n'
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match="no_such_link"):
        load_robot(p)


def test_a_robot_without_collision_geometry_runs_on_its_spheres(tmp_path):
    """A URDF without <collision> tags: the obstacle rows are the TOML's spheres, no self pairs,
    and the scenario's JSON says ``collision_model = "spheres"``."""
    import re
    import warnings
    from pathlib import Path

    from example_robot_data.robots_loader import ROBOTS
    from example_robot_data.utils import getModelPath

    from dq_taskspace.jobs.loop import LoopSpec, collision_model
    from dq_taskspace.jobs.run import parse_scenario, run_scenario, scenario_json
    from dq_taskspace.qp.constraints.obstacles import Obstacle
    from dq_taskspace.robot.geometry import ArmGeometry

    L = ROBOTS["panda"]
    rel = Path(L.path) / L.urdf_subpath / L.urdf_filename
    urdf = (Path(getModelPath(str(rel))) / rel).read_text()
    bare = re.sub(r"<(collision|visual)>.*?</\1>", "", urdf, flags=re.S)
    assert "<collision" not in bare
    (tmp_path / "bare.urdf").write_text(bare)
    text = (Path(__file__).resolve().parents[2] / "robots" / "panda.toml").read_text()
    text = text.replace('loader = "panda"', 'urdf = "bare.urdf"')
    # the hand's collision geometries are gone: a box for the swept volume instead
    text = re.sub(r"collision = \[.*?\]\n", "box = [0.1, 0.25, 0.1]\n", text, count=1, flags=re.S)
    (tmp_path / "bare.toml").write_text(text)
    robot = load_robot(tmp_path / "bare.toml")
    assert robot.collision_model.ngeoms == 0 and len(robot.config.collision_spheres) == 13
    with pytest.raises(ConfigError, match="no collision geometry"):
        ArmGeometry(robot)
    ball = Obstacle(Ball([0.55, 0.0, 0.28], 0.08), 0.02, "ball")
    assert collision_model(LoopSpec(robot=str(tmp_path / "bare.toml"), obstacles=(ball,)),
                           robot) == "spheres"  # fmt: skip
    assert collision_model(LoopSpec(robot=str(tmp_path / "bare.toml")), robot) == "none"
    spec = parse_scenario(
        f'robot = "{tmp_path / "bare.toml"}"\nsettle = 0.2\n'
        '[[obstacle]]\nkind = "sphere"\ncenter = [0.55, 0.0, 0.28]\nradius = 0.08\n'
        'margin = 0.02\n[[segment]]\nkind = "move"\n'
        "target = [0.55, 0.0, 0.30, 0.0, 1.0, 0.0, 0.0]\nduration = 1.0\n"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the target inside the ball's margin
        res = run_scenario(spec, swept=False)
    js = scenario_json(res)
    assert js["collision_model"] == "spheres"
    assert js["min_self_distance_m"] is None  # no self pairs without collision geometry
    assert res.min_obstacle_distance_m >= 0.02 - 1e-3  # the spheres' distance, kept
