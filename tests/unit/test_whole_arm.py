"""Whole-arm rows: the hulls, the pairs, ḋ and the drift against finite differences along the
motion (``pin.integrate``), the compiled rows against the Python ones, the new shapes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dq_taskspace.errors import InvalidInput
from dq_taskspace.geometry.shapes import Ball, Box, Capsule, Mesh, Plane
from dq_taskspace.native import native_available
from dq_taskspace.qp.constraints.obstacles import Obstacle
from dq_taskspace.qp.constraints.whole_arm import PARALLEL, WholeArmAvoidance
from dq_taskspace.robot.geometry import ArmGeometry
from dq_taskspace.robot.model import load_robot

OBSTACLES = (
    Obstacle(Plane([0.0, 0.0, 0.1], [0.0, 0.0, 1.0]), 0.01, "table"),
    Obstacle(Ball([0.4, 0.3, 0.5], 0.1), 0.01, "ball"),
    Obstacle(Box([0.3, -0.3, 0.4], [0.1, 0.2, 0.3]), 0.01, "box"),
    Obstacle(Capsule([0.2, 0.4, 0.2], [0.5, 0.2, 0.6], 0.05), 0.01, "capsule"),
)


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


@pytest.fixture(scope="module")
def rows(panda):
    return WholeArmAvoidance(OBSTACLES).bind(panda, 1e-3)


@pytest.fixture(scope="module")
def witness_rows(panda):
    """The rows on the witness points themselves (no look-ahead)."""
    return WholeArmAvoidance(OBSTACLES, lookahead=0.0).bind(panda, 1e-3)


def test_the_panda_bodies_pairs_and_exemption(panda) -> None:
    arm = ArmGeometry(panda)
    names = [b.name for b in arm.bodies]
    assert names[:9] == [f"panda_link{i}" for i in range(8)] + ["panda_hand"]
    assert set(names[9:]) == {"panda_leftfinger", "panda_rightfinger"}
    assert arm.exempt == ("panda_link0",)  # the only body on joint 0
    assert arm.srdf is not None and arm.srdf.name == "panda.srdf"
    pairs = {frozenset((names[i], names[j])) for i, j in arm.self_pairs}
    assert frozenset(("panda_link1", "panda_hand")) in pairs
    assert frozenset(("panda_link6", "panda_link7")) not in pairs  # disabled in the SRDF
    assert all(arm.bodies[i].joint != arm.bodies[j].joint for i, j in arm.self_pairs)
    # the hull contains the raw mesh: every mesh vertex is inside (or on) its body's hull
    gm = panda.collision_model
    for b in arm.bodies:
        for gi in b.geometries:
            g = gm.geometryObjects[gi]
            if hasattr(g.geometry, "vertices"):
                v = (
                    np.array(g.geometry.vertices()) @ g.placement.rotation.T
                    + g.placement.translation
                )
                c = b.points.mean(axis=0)
                # each face's plane: the vertices lie on the inner side (tolerance 1e-9 m)
                for tri in b.triangles[::7]:
                    p0, p1, p2 = b.points[tri]
                    n = np.cross(p1 - p0, p2 - p0)
                    n *= np.sign(n @ (p0 - c))
                    assert np.max((v - p0) @ n) <= 1e-9 * np.linalg.norm(n)


def test_ddot_and_drift_match_finite_differences(panda, witness_rows, monkeypatch) -> None:
    """ḋ = row · v exactly; for a plane (a hull vertex against it) the drift less the turn
    term is d̈ at q̈ = 0 exactly, and the turn term only lowers it (conservative)."""
    rows = witness_rows
    rng = np.random.default_rng(4)
    model = panda.model
    checked = 0
    for _ in range(3):
        q = panda.q_home + 0.3 * rng.standard_normal(7)
        v = rng.standard_normal(7)
        for k, (_, b, is_self, _) in enumerate(rows.pairs):

            def dist(qq, k=k, v=v):
                rows._kinematics(qq, v)
                return rows.pair_row(k)[1]  # coal's distance

            d0 = dist(q)
            row, _, _, ddot, drift = rows.pair_row(k)
            h = 1e-5
            up, down = pin.integrate(model, q, h * v), pin.integrate(model, q, -h * v)
            fd1 = (dist(up) - dist(down)) / (2 * h)
            assert ddot == pytest.approx(fd1, abs=1e-6)
            rows._kinematics(q, v)
            assert float(row @ v) == pytest.approx(ddot, abs=1e-12)
            if not is_self and b == 0:  # the table plane
                h = 1e-3
                fd2 = (dist(pin.integrate(model, q, h * v)) - 2 * d0
                       + dist(pin.integrate(model, q, -h * v))) / h**2  # fmt: skip
                tol = 2e-3 * max(1.0, abs(fd2))
                assert drift <= fd2 + tol
                with monkeypatch.context() as m:
                    m.setattr(rows, "_turn", lambda *a: 0.0)
                    rows._kinematics(q, v)
                    assert rows.pair_row(k)[4] == pytest.approx(fd2, abs=tol)
                checked += 1
    assert checked >= 20


@pytest.mark.skipif(not native_available(), reason="native module not built")
def test_compiled_rows_are_the_python_rows(panda, rows) -> None:
    """Both rows of every pair (k: witness, P + k: look-ahead or none) equal to 1e-12."""
    from dq_taskspace.native import _core

    cfg = rows.native_config()
    P = len(rows.pairs)
    rng = np.random.default_rng(5)
    looks = 0
    for _ in range(4):
        q = panda.q_home + 0.4 * rng.standard_normal(7)
        v = rng.standard_normal(7)
        A, out = _core.whole_arm_rows(cfg, list(q), list(v))
        assert A.shape == (2 * P, 7)
        rows._kinematics(q, v)
        for k in range(P):
            d, witness, look = rows.pair_rows(k)
            lb = rows.lower_bound(k)
            np.testing.assert_allclose(A[k], witness.row, rtol=0, atol=1e-12)
            np.testing.assert_allclose(out[k], [d, witness.sdot, witness.drift, lb, witness.s],
                                       rtol=0, atol=1e-12)  # fmt: skip
            assert out[k, 3] <= d + 1e-9  # the broad phase is a lower bound
            # (coal's tolerance) a vertex's separating-plane distance: at least d
            assert witness.s >= d - 1e-5
            if look is None:
                assert not A[P + k].any() and np.isnan(out[P + k, 4])
                continue
            looks += 1
            np.testing.assert_allclose(A[P + k], look.row, rtol=0, atol=1e-12)
            np.testing.assert_allclose(out[P + k], [d, look.sdot, look.drift, lb, look.s],
                                       rtol=0, atol=1e-12)  # fmt: skip
            assert look.s >= d - 1e-5
            c = look.row @ witness.row
            assert c < PARALLEL * np.linalg.norm(look.row) * np.linalg.norm(witness.row)
    assert looks >= 4  # the look-ahead rows were compared too


# Found by the soak (seed 1, target 20): a joint route from rest at Q0 to an inverse-kinematics
# solution Q1 in which panda_link5 touches panda_rightfinger (1.0 mm deep on the raw meshes).
# With one row per pair the row flipped between coal's witness and a tied look-ahead vertex from
# step to step (each met, the other point driven in): 10.2 mm deep at the end, the row active
# and satisfied at every step.
Q0 = (1.1614, -1.4828, 1.1251, -1.5488, 0.7258, 1.4873, 1.3201)
Q1 = (2.8447, -0.6713, 2.8268, -1.7968, 1.5216, 0.1326, -1.2017)


@pytest.mark.skipif(not native_available(), reason="native module not built")
def test_a_route_into_self_contact_stops_at_the_self_margin(panda) -> None:
    from dq_taskspace.jobs.clearance import measure_clearance
    from dq_taskspace.jobs.loop import LoopSpec, build_loop
    from dq_taskspace.trajectories.joint_route import JointPath

    path = JointPath(panda, Q0, Q1, min_duration=1.5)
    spec = LoopSpec(robot="panda", reference=path, self_collision=True, backend="native")
    loop = build_loop(spec, robot=panda).retarget(path, path.posture)
    log = loop.run(3.0, np.array(Q0), np.zeros(7))
    c = measure_clearance(panda, (), log.t, log.q)
    assert c.closest_self["links"] == ["panda_link5", "panda_rightfinger"]
    assert c.min_self_distance_m >= spec.self_margin - 1e-3  # was -10.2 mm
    # the soak does not pick such a target: its joint route ends in self-contact
    from dataclasses import replace

    from dq_taskspace.jobs.soak import _SelfContacts
    from dq_taskspace.trajectories.joint_route import RouteChoice

    check = _SelfContacts(panda, True)
    for goal, clear in ((Q1, False), (panda.q_home, True)):
        p = JointPath(panda, Q0, goal, min_duration=1.5)
        choice = RouteChoice("joint", p, p.posture, "test", False)
        assert check.route_clear(replace(loop, route=choice)) is clear


def test_rows_are_inactive_far_and_active_near(panda) -> None:
    c = WholeArmAvoidance([Obstacle(Plane([0, 0, 0.1], [0, 0, 1]), 0.01, "t")],
                          self_collision=False).bind(panda, 1e-3)  # fmt: skip
    A, lower, upper = c.rows_at(panda.state(panda.q_home, np.zeros(7)))
    assert np.all(np.isinf(upper))
    label = [c.label(k) for k in range(len(c.pairs))]
    assert "panda_link0 / t" not in label  # exempt: fixed to the base
    # activation 0.3 m beyond the margin: link 1 (4 cm above) is active, the hand (42 cm) not
    assert np.isfinite(lower[label.index("panda_link1 / t")])
    assert lower[label.index("panda_hand / t")] == -np.inf
    far = WholeArmAvoidance([Obstacle(Plane([0, 0, -2.0], [0, 0, 1]), 0.01, "t")],
                            self_collision=False).bind(panda, 1e-3)  # fmt: skip
    A, lower, _ = far.rows_at(panda.state(panda.q_home, np.zeros(7)))
    assert np.all(lower == -np.inf) and not A.any()


def test_capsule_and_mesh_shapes(tmp_path) -> None:
    cap = Capsule([0, 0, 0], [0, 0, 1], 0.1)
    assert cap.distance(np.array([0.5, 0, 0.5])).d == pytest.approx(0.4)
    assert cap.distance(np.array([0, 0, 1.5]), 0.1).d == pytest.approx(0.3)
    with pytest.raises(InvalidInput, match="b: must differ"):
        Capsule([0, 0, 0], [0, 0, 0], 0.1)
    stl = tmp_path / "tetra.obj"
    stl.write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 0.1 0.1 0.1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
    )
    m = Mesh(stl, position=[1.0, 0, 0])
    assert len(m.points) == 4  # the inner vertex is not on the hull
    assert m.distance(np.array([1.1, 0.1, 0.1])).d == pytest.approx(-0.1, abs=1e-6)
    assert m.distance(np.array([0.5, 0.2, 0.2])).d == pytest.approx(0.5, abs=1e-6)
    with pytest.raises(InvalidInput, match="cannot load the mesh"):
        Mesh(tmp_path / "missing.stl")


def test_a_robot_toml_may_name_its_own_srdf(tmp_path) -> None:
    from dq_taskspace.errors import ConfigError

    text = (Path(__file__).resolve().parents[2] / "robots" / "panda.toml").read_text()
    (tmp_path / "mine.srdf").write_text(
        '<robot name="panda"><disable_collisions link1="panda_link1" link2="panda_hand" '
        'reason="test"/></robot>'
    )
    (tmp_path / "panda.toml").write_text('srdf = "mine.srdf"\n' + text)
    arm = ArmGeometry(load_robot(tmp_path / "panda.toml"))
    names = {frozenset((arm.bodies[i].name, arm.bodies[j].name)) for i, j in arm.self_pairs}
    assert arm.srdf == tmp_path / "mine.srdf"
    assert frozenset(("panda_link1", "panda_hand")) not in names
    assert frozenset(("panda_link1", "panda_leftfinger")) in names  # not disabled there
    (tmp_path / "bad.toml").write_text('srdf = "none.srdf"\n' + text)
    with pytest.raises(ConfigError, match="srdf"):
        load_robot(tmp_path / "bad.toml")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_short_soak_never_touches_itself(seed) -> None:
    """Random targets with the self-collision rows on (the default): every target's log is
    measured on the raw meshes; no contact, the figures are in the result."""
    from dq_taskspace.jobs.soak import SoakSpec, run_soak, soak_json

    res = run_soak(SoakSpec(minutes=0.1, hold=1.5, ramp=0.8, seed=seed))
    assert res.self_collisions == 0
    assert res.min_self_distance_m is not None and res.min_self_distance_m > 0.0
    js = soak_json(res)
    assert js["self_collision"] is True and js["self_collisions"] == 0
    assert set(js["closest_self"]) == {"target", "links", "t_s"}
