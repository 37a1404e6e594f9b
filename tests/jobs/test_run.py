"""Scenario files: parsing (every malformed file is exit 2 with one line naming the segment or
obstacle and the key), the shipped examples (every non-hold segment reached, no torque-limit
violation, the obstacles' margins kept) and the two unsafe requests (through the table, through
a ball), checked from the joint log with an independent forward kinematics."""

from __future__ import annotations

import itertools
import json
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from dq_taskspace.cli import main
from dq_taskspace.jobs.run import (
    ScenarioWarning,
    load_scenario,
    parse_scenario,
    run_scenario,
    scenario_json,
)

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "oracle"))
from clearance_oracle import link_obstacle_distances  # noqa: E402

EXAMPLES = sorted((ROOT / "examples" / "scenarios").glob("*.toml"))
HERE = Path(__file__).parent / "scenarios"

GOOD = """
[[obstacle]]
kind = "plane"
point = [0.0, 0.0, 0.1]
normal = [0.0, 0.0, 1.0]
[[segment]]
kind = "move"
target = [0.45, -0.15, 0.25, 0.0, 1.0, 0.0, 0.0]
duration = 2.5
[[segment]]
kind = "circle"
radius = 0.05
period = 3.0
"""

BAD = [
    ("speed = 1\n" + GOOD, "'speed'"),
    (GOOD.replace("duration = 2.5", "durration = 2.5"), "segment[1].durration"),
    (GOOD.replace("duration = 2.5", 'duration = "2.5"'), "segment[1].duration"),
    (GOOD.replace("duration = 2.5", "duration = nan"), "segment[1].duration"),
    (GOOD.replace("duration = 2.5", "duration = 0"), "segment[1].duration"),
    (GOOD.replace("duration = 2.5", "duration = -1.0"), "segment[1].duration"),
    (GOOD.replace('kind = "move"', 'kind = "jump"'), "segment[1].kind"),
    (
        GOOD.replace("[0.45, -0.15, 0.25, 0.0, 1.0, 0.0, 0.0]", "[0.45, -0.15, 0.25]"),
        "segment[1].target",
    ),
    (GOOD.replace("0.25, 0.0, 1.0, 0.0, 0.0]", "0.25, 0.0, 0.0, 0.0, 0.0]"), "segment[1].target"),
    (GOOD.replace('kind = "plane"', 'kind = "cone"'), "obstacle[1].kind"),
    (GOOD.replace("normal = [0.0, 0.0, 1.0]", "normal = [0.0, 0.0, 0.0]"), "obstacle[1].normal"),
    (GOOD.replace("normal = [0.0, 0.0, 1.0]", "radius = 0.1"), "obstacle[1].radius"),
    (GOOD.replace("period = 3.0", "period = 3.0\nduration = 4.0"), "segment[2].duration"),
    (GOOD.replace("radius = 0.05", "radius = inf"), "segment[2].radius"),
    (GOOD.replace("duration = 2.5", "duration = 2.5\noffset = [0, 0, 0.1]"), "segment[1].target"),
    ('law = "pid"\n' + GOOD, "'law'"),
    ("observer = 1\n" + GOOD, "'observer'"),
    ('observer = "yes"\n' + GOOD, "'observer'"),
    ("mass_error = 0.05\n" + GOOD, "'mass_error'"),
    ("payload = -1.0\n" + GOOD, "'payload'"),
    ("payload = 1e300\n" + GOOD, "'payload'"),
    (GOOD.split("[[segment]]")[0], "'segment'"),
    ("[[segment]\nkind = 1", "malformed TOML"),
]


@pytest.mark.parametrize("text, key", BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_bad_scenario_file_is_exit_2_with_one_line(tmp_path, capsys, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    rc = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert key in lines[0] and str(path) in lines[0], lines[0]
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_good_file_parses():
    spec = parse_scenario(GOOD, "good.toml")
    assert [s.kind for s in spec.segments] == ["move", "circle"]
    assert spec.segments[1].duration_s == pytest.approx(3.0 + 1.0)
    assert spec.obstacles[0].margin == 0.01
    assert spec.duration == pytest.approx(2.5 + 4.0 + 0.5)


# ---------------------------------------------------------------- independent distances


def clearance_gap(result, every: int = 4) -> float:
    """The smallest (distance − margin) [m] of every moving link to every obstacle over the
    run, on the raw collision meshes (tests/oracle/clearance_oracle.py, every 4th row)."""
    d = link_obstacle_distances(result.track.robot, result.spec.obstacles, result.track.log.q,
                                every=every)  # fmt: skip
    margin = {o.name: o.margin for o in result.spec.obstacles}
    return min(v[0] - margin[ob] for (_, ob), v in d.items())


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_scenario_reaches_every_segment_safely(path):
    spec = load_scenario(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", ScenarioWarning)  # the examples are all safe
        result = run_scenario(spec, swept=False)
    m = result.track.metrics
    assert m.torque_limit_violations == 0
    assert m.qp_failures == 0
    for s in result.segments:
        if s.kind != "hold":
            assert s.reached, s
    assert result.warnings == ()
    if spec.obstacles:
        margin = min(o.margin for o in spec.obstacles)
        assert result.min_obstacle_distance_m >= margin - 1e-3
        gap = clearance_gap(result)
        assert gap >= -1e-3, gap
        if len(spec.obstacles) == 1:  # the run's exact minimum is at most the sampled oracle's
            assert result.min_obstacle_distance_m <= gap + margin + 1e-9
        assert result.clearance.min_self_distance_m > 0.0


@pytest.mark.parametrize("name", ["elbow_wall", "elbow_ball"])
def test_only_the_elbow_could_touch_and_it_keeps_its_margin(name):
    """A wall and a ball behind the arm that only the upper arm and elbow (links 3, 4) can
    reach: every link keeps its margin (raw meshes, the oracle), each segment is reached or
    warned about and reported not reached, the start was not refused, no contact."""
    spec = load_scenario(HERE / f"{name}.toml")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScenarioWarning)
        result = run_scenario(spec, swept=False)
    msgs = [str(w.message) for w in caught]
    d = link_obstacle_distances(result.track.robot, spec.obstacles, result.track.log.q)
    closest = min(d, key=lambda k: d[k][0])
    assert closest[0] in ("panda_link3", "panda_link4"), closest
    assert d[closest][0] >= 0.01 - 1e-3, d[closest]
    for link in ("panda_hand", "panda_link7", "panda_link6"):  # the spheres' links: far
        assert d[(link, spec.obstacles[0].name)][0] > 0.1
    assert result.clearance.closest_obstacle["link"] in ("panda_link3", "panda_link4")
    assert result.min_obstacle_distance_m <= d[closest][0] + 1e-9
    for s in result.segments:
        if s.kind != "hold" and not s.reached:
            assert any(f"segment {s.index} " in m and "not reached" in m for m in msgs), msgs
    assert result.clearance.min_self_distance_m > 0 and not result.track.touched
    assert result.track.metrics.torque_limit_violations == 0


def test_examples_exist():
    assert {p.stem for p in EXAMPLES} >= {"pick_and_place", "draw_on_table", "reach_around_ball"}


@pytest.fixture(scope="module")
def through_table():
    spec = load_scenario(HERE / "through_table.toml")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScenarioWarning)
        result = run_scenario(spec, swept=False)
    return result, [str(w.message) for w in caught if issubclass(w.category, ScenarioWarning)]


def test_through_the_table_warns_and_stops_above_it(through_table):
    result, msgs = through_table
    assert any("segment 2" in m and "'table'" in m for m in msgs), msgs
    assert any("segment 2" in m for m in result.warnings)
    d = link_obstacle_distances(result.track.robot, result.spec.obstacles, result.track.log.q)
    gap = min(v[0] for v in d.values()) - 0.01
    assert gap >= -1e-3, gap
    # it stopped at the table: the tool point ends about 10 cm + margin + fingertip above
    # z = 0 of the table's plane, not at the requested 0 m, and the segment is not reached
    from dq_taskspace.geometry.dualquat import dq_translation

    z = dq_translation(result.track.log.x)[:, 2]
    assert z.min() > 0.10
    last = link_obstacle_distances(result.track.robot, result.spec.obstacles,
                                   result.track.log.q[-1:])  # fmt: skip
    assert abs(min(v[0] for v in last.values()) - 0.01) < 3e-3  # resting on the margin
    seg = result.segments[1]
    assert not seg.reached and seg.position_error_final_m > 0.1
    assert result.track.metrics.torque_limit_violations == 0
    assert np.all(np.isfinite(result.track.log.tau))


def test_through_a_ball_leaves_it_untouched():
    spec = load_scenario(HERE / "through_ball.toml")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ScenarioWarning)
        result = run_scenario(spec, swept=False)
    assert any("'ball'" in str(w.message) for w in caught)
    gap = clearance_gap(result)
    assert gap >= -1e-3, gap
    assert result.min_obstacle_distance_m >= 0.02 - 1e-3
    # and the straight line really does cross the ball: the reference goes through it
    from dq_taskspace.geometry.dualquat import dq_translation

    ref = dq_translation(result.track.log.x_ref)
    assert np.linalg.norm(ref - [0.5, 0.0, 0.3], axis=1).min() < 0.06
    assert result.track.metrics.torque_limit_violations == 0


def test_json_has_every_track_field_and_the_segments(through_table, tmp_path):
    from dq_taskspace.jobs.run import write_outputs
    from dq_taskspace.jobs.track import track_json

    result, _ = through_table
    js = scenario_json(result)
    assert set(track_json(result.track)) <= set(js)
    assert js["trajectory"] == "scenario"
    assert js["min_obstacle_distance_m"] == pytest.approx(result.min_obstacle_distance_m)
    assert [s["index"] for s in js["segments"]] == [1, 2, 3]
    s = js["segments"][1]
    assert set(s) == {"index", "name", "kind", "start_s", "end_s", "position_error_m",
                      "orientation_error_rad", "reached", "route"}  # fmt: skip
    assert set(s["position_error_m"]) == {"max", "final"}
    assert s["reached"] is False
    paths = write_outputs(result, tmp_path, plots=True, scene=True)
    names = {p.name for p in paths}
    assert {"metrics.json", "errors.png", "torques.png", "scene.html"} <= names
    assert json.loads((tmp_path / "metrics.json").read_text())["segments"][0]["reached"] is True


def test_json_without_obstacles_has_null_distance(tmp_path, capsys):
    path = tmp_path / "free.toml"
    path.write_text('[[segment]]\nkind = "line"\noffset = [0.0, 0.05, 0.0]\nduration = 1.0\n')
    rc = main(["run", str(path), "--out", str(tmp_path / "o"), "--json", "-", "--no-plots",
               "--no-scene"])  # fmt: skip
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    js = json.loads(cap.out)
    assert js["min_obstacle_distance_m"] is None
    assert js["segments"][0]["reached"] is True


PAYLOAD = """
payload = 2.0
observer = {observer}
[[segment]]
kind = "move"
offset = [0.0, 0.1, -0.05]
duration = 1.0
[[segment]]
kind = "circle"
radius = 0.05
period = 2.0
ramp = 0.5
"""


def test_observer_with_an_unknown_payload_tracks_at_least_as_well_as_without(tmp_path):
    """``observer = true`` (the default, as ``track``'s) against ``false``, the plant carrying
    2 kg the controller does not know: without the observer the payload is a steady gravity
    error the PD cannot remove (tens of mm, no segment reached); with it the error stays about
    1 mm and every segment is reached. Tolerance: the observer's maximum position error is at
    most the plain model's (no margin needed: measured 1.3 mm against 50.7 mm). The segmented
    run is native (the segmented reference in the core; tests/unit/test_native_scenario.py
    compares it with the Python path)."""
    runs = {}
    for observer in ("true", "false"):
        path = tmp_path / f"observer_{observer}.toml"
        path.write_text(PAYLOAD.format(observer=observer))
        spec = load_scenario(path)
        assert spec.observer is (observer == "true") and spec.payload == 2.0
        runs[observer] = run_scenario(spec, swept=False)
    on, off = runs["true"], runs["false"]
    pe_on, pe_off = on.track.metrics.position_error_m, off.track.metrics.position_error_m
    assert pe_on.max <= pe_off.max
    assert pe_on.steady_max < 1e-3 < 1e-2 < pe_off.steady_max  # 0.35 mm against 50.7 mm
    assert all(s.reached for s in on.segments)
    assert not any(s.reached for s in off.segments)
    js_on, js_off = scenario_json(on), scenario_json(off)
    assert js_on["observer"] is True and js_off["observer"] is False
    assert js_on["observer_estimate"]["max_ratio"] > 0.05  # it did estimate the payload
    assert js_on["faults"]["payload"] == 2.0
    for r in (on, off):
        assert r.track.metrics.torque_limit_violations == 0 and r.track.metrics.qp_failures == 0


def test_observer_defaults_to_on_as_in_track():
    from dq_taskspace.jobs.track import TrackSpec

    assert parse_scenario(GOOD).observer is TrackSpec().observer is True
    assert parse_scenario("observer = false\n" + GOOD).observer is False


#: a start posture and a goal whose straight screw drives joint 7 into its limit (found with
#: reference.joint_route.screw_is_clear, the ``auto`` route's check, over random pairs)
JOINT_Q0 = [0.986, 1.0, -0.385, -0.898, 2.042, 0.527, 1.887]
JOINT_QGOAL = [-0.572, -0.063, -1.908, -1.054, -1.122, 3.118, -1.212]


def test_joint_route_is_planned_when_the_move_starts(tmp_path, capsys):
    """``route = "joint"`` on a move whose straight screw leaves the joint limits: the route is
    planned from the arm's joint positions when the move starts, it lasts as long as the
    limits need (more than the file's 1 s), the later segments start when it ends, every
    segment is reached and the segment's JSON says ``route``; native and Python the same run
    (q to 1e-9 rad)."""
    from dq_taskspace.geometry.dualquat import dq_to_xyzquat
    from dq_taskspace.robot.model import load_robot
    from dq_taskspace.trajectories.joint_route import screw_is_clear
    from dq_taskspace.trajectories.trajectory import PoseTarget

    panda = load_robot("panda")
    qa, qb = np.array(JOINT_Q0), np.array(JOINT_QGOAL)
    xa, xb = panda.ee_pose(qa), panda.ee_pose(qb)
    chk = screw_is_clear(panda, qa, PoseTarget(xa, xb, 3.0))
    assert not chk.clear and "limit" in chk.reason, chk.reason
    xq = dq_to_xyzquat(xb)
    target = [float(v) for v in (*xq[:3], xq[6], *xq[3:6])]
    path = tmp_path / "joint.toml"
    path.write_text(f'robot = "panda"\nq0 = {JOINT_Q0}\nsettle = 0.5\n'
                    f'[[segment]]\nkind = "move"\ntarget = {target}\nduration = 1.0\n'
                    'route = "joint"\n[[segment]]\nkind = "line"\noffset = [0.0, 0.0, 0.05]\n'
                    'duration = 1.0\n[[segment]]\nkind = "hold"\nduration = 0.5\n')  # fmt: skip
    rc = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-plots",
               "--no-scene", "--json", "-"])  # fmt: skip
    out = capsys.readouterr()
    assert rc == 0, out.err
    js = json.loads(out.out)
    assert js["backend"] == "native"
    segs = js["segments"]
    assert [s["route"] for s in segs] == ["joint", None, None]
    assert all(s["reached"] for s in segs)
    assert segs[0]["start_s"] == 0.0 and segs[0]["end_s"] > 1.5  # the limits need ~2.3 s
    for a, b in itertools.pairwise(segs):
        assert b["start_s"] == a["end_s"]
    assert segs[1]["end_s"] == pytest.approx(segs[1]["start_s"] + 1.0)
    assert js["duration_s"] == pytest.approx(segs[-1]["end_s"] + 0.5)
    assert js["qp_failures"] == 0 and js["torque_limit_violations"] == 0
    spec = load_scenario(path)
    nat, py = (run_scenario(spec, swept=False, backend=b) for b in ("native", "python"))
    np.testing.assert_allclose(nat.track.log.q, py.track.log.q, rtol=0, atol=1e-9)
    assert [s.end_s for s in nat.segments] == [s.end_s for s in py.segments]
    log = nat.track.log
    assert np.all(np.diff(log.t) > 0) and log.t[-1] == pytest.approx(js["duration_s"])
    assert np.all(log.q >= panda.q_lower - 1e-6) and np.all(log.q <= panda.q_upper + 1e-6)


def test_a_relative_robot_path_is_relative_to_the_scenario_file(tmp_path, monkeypatch, capsys):
    """``robot = "arms/arm.toml"`` names the file beside the scenario, whatever the working
    directory: run from another folder that has its own ``arms/arm.toml`` (another robot
    name), the scenario's robot is the one loaded; an absolute path and a name are kept."""
    panda = (ROOT / "robots" / "panda.toml").read_text()
    scen, other = tmp_path / "scen", tmp_path / "other"
    for folder, name in ((scen, "scenario_arm"), (other, "cwd_arm")):
        (folder / "arms").mkdir(parents=True)
        (folder / "arms" / "arm.toml").write_text(
            panda.replace('name = "panda"', f'name = "{name}"'))  # fmt: skip
    path = scen / "s.toml"
    path.write_text('robot = "arms/arm.toml"\n[[segment]]\nkind = "hold"\nduration = 0.05\n')
    monkeypatch.chdir(other)
    rc = main(["run", "../scen/s.toml", "--out", "o", "--json", "-", "--quiet", "--no-plots",
               "--no-scene"])  # fmt: skip
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    assert json.loads(cap.out)["robot"] == "scenario_arm"
    assert load_scenario("../scen/s.toml").robot == str(Path("../scen/arms/arm.toml"))
    absolute = str(scen / "arms" / "arm.toml")
    assert parse_scenario(f'robot = "{absolute}"\n' + GOOD, path).robot == absolute
    assert parse_scenario('robot = "ur5"\n' + GOOD, path).robot == "ur5"


def _cells(line: str) -> list[tuple[int, int]]:
    """(start, end) of the cells of a table line: runs of text separated by 2+ spaces."""
    import re

    return [m.span() for m in re.finditer(r"\S+(?: \S+)*", line)]


def test_the_summary_table_is_aligned(through_table):
    """Every label row, ``min obstacle distance`` included, has its value in one column (two
    spaces after the longest label); in the segment table every header and row has the same
    cells, text left-aligned (same start) and numbers right-aligned (same end) under their
    headers."""
    from dq_taskspace.jobs.run import summary_table

    result, _ = through_table
    lines = summary_table(result).splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("segment"))
    top, segs = lines[:k], lines[k:]
    from dq_taskspace.jobs.track import summary_rows

    n = len(summary_rows(result.track))
    assert top[n].startswith("min obstacle distance") and top[n].endswith(" mm")
    assert top[n - 2].startswith("min self distance") and top[n - 2].endswith(" mm")
    labels = [k for k, _ in summary_rows(result.track)] + [
        "min obstacle distance", "closest to an obstacle"
    ]  # fmt: skip
    w = max(len(k) for k in labels)
    assert len(top) == len(labels)
    for ln, label in zip(top, labels, strict=True):  # every value starts in column w + 2
        assert ln[:w].rstrip() == label and ln[w : w + 2] == "  " and ln[w + 2] != " ", ln
    assert len(segs) == 1 + len(result.segments)
    head = _cells(segs[0])
    assert len(head) == 9
    for ln in segs[1:]:
        cells = _cells(ln)
        assert len(cells) == len(head), ln
        for (hs, he), (cs, ce), text in zip(head, cells, (0, 1, 1, 0, 0, 0, 0, 0, 1),
                                            strict=True):  # fmt: skip
            assert (cs == hs) if text else (ce == he), (segs[0], ln)


def test_a_target_behind_a_box_is_contact_without_avoidance_and_none_with_it():
    """On the MuJoCo plant the wall is a geom: with the obstacle rows left out (the test flag
    ``avoidance=False``) the hand hits it and the JSON's ``contacts`` says so; with them, 0
    contact steps."""
    pytest.importorskip("mujoco")
    from dq_taskspace.jobs.run import scenario_json
    from dq_taskspace.sim.plant import PlantSpec

    spec = load_scenario(HERE / "behind_box.toml")
    got = {}
    for avoid in (False, True):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = run_scenario(spec, plant=PlantSpec("mujoco"), avoidance=avoid, swept=False)
        got[avoid] = scenario_json(res)["contacts"]
    assert got[False]["steps"] > 10 and got[False]["max_force_n"] > 1.0 and got[False]["bodies"]
    assert got[True]["steps"] == 0 and got[True]["bodies"] == []


def test_a_routed_scenario_counts_the_contacts_of_every_piece():
    """behind_box with a joint-route move after the contact (the run in two pieces, the last
    one clear of the wall): the JSON's contacts are those of the whole run (was: the last
    piece's, 0 steps)."""
    pytest.importorskip("mujoco")
    from dq_taskspace.jobs.run import scenario_json
    from dq_taskspace.sim.plant import PlantSpec

    spec = load_scenario(HERE / "behind_box_routed.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_scenario(spec, plant=PlantSpec("mujoco"), avoidance=False, swept=False)
    c = scenario_json(res)["contacts"]
    assert c["steps"] > 10 and c["max_force_n"] > 1.0 and c["bodies"] == ["panda_joint7"]
