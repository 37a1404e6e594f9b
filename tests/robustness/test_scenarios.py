"""``dq-taskspace run FILE`` reviewed for the defect classes of issue 16 (each test a defect
found in that review, now fixed):

* the scenario file was read without a limit (``run /dev/zero`` read forever; a FIFO blocked):
  a regular file of at most 1 MiB, else exit 2 and one line before reading;
* only the output folder was probed before the run: an output that is a directory
  (``D/scene.html``) failed after the simulation;
* absurd values (``kp = 1e300``, ``settle = 1e300``, coordinates of 1e300, ...) were accepted or
  failed late without the key: refused with the key and the range;
* the scenario ``name`` (the default folder ``results/<name>``) could be a path
  (``../../x``) or carry escape codes;
* a run whose controller mostly fell back exited 0 without a word: a warning and exit 1, as
  ``track``;
* the reported figures: a duration that is not a whole number of steps had no note, the JSON's
  ``backend`` was always ``python``.

The SIGTERM case (``run --view``: no process, no listening port left) is in test_signals.py.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

LINE = '[[segment]]\nkind = "line"\noffset = [0.0, 0.05, 0.0]\nduration = 1.0\n'
QUIET = ["--quiet", "--no-plots", "--no-scene"]


def _one_error(cli, argv: list[str]) -> str:
    code, stdout, err = cli(argv)
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert stdout == ""
    return lines[0]


def test_special_or_huge_scenario_files_are_refused_before_reading(tmp_path, cli) -> None:
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    huge = tmp_path / "huge.toml"
    huge.write_text("# " + "x" * (1 << 20) + "\n" + LINE)
    cases = {
        "/dev/zero": "'/dev/zero': not a regular file",
        str(fifo): f"'{fifo}': not a regular file",  # a read would block
        str(tmp_path): f"'{tmp_path}': not a regular file",
        str(huge): f"'{huge}': larger than 1024 KiB, not a scenario file",
        str(tmp_path / "none.toml"): f"{tmp_path / 'none.toml'}: no such scenario file",
    }
    for path, msg in cases.items():
        line = _one_error(cli, ["run", path, "--out", str(tmp_path / "o"), *QUIET])
        assert line == f"dq-taskspace run: error: {msg}"
    assert not (tmp_path / "o").exists()


def test_an_output_that_is_a_directory_is_refused_before_the_run(tmp_path, cli) -> None:
    path = tmp_path / "s.toml"
    path.write_text(LINE)
    out = tmp_path / "o"
    (out / "scene.html").mkdir(parents=True)
    line = _one_error(cli, ["run", str(path), "--out", str(out), "--quiet"])
    assert line == f"dq-taskspace run: error: --out: '{out}/scene.html' is a directory"
    assert [p.name for p in out.iterdir()] == ["scene.html"]


SPHERE = '[[obstacle]]\nkind = "sphere"\ncenter = [0.5, 0.0, 0.2]\nradius = 0.05\n'
ABSURD = [
    ("kp = 1e300\n" + LINE, "key 'kp': must be in (0, 1e+06], got 1e+300"),
    ("kd = [1, 1, 1, 1, 1, 1e7]\n" + LINE, "key 'kd': must be in (0, 1e+06], got 10000000.0"),
    ("settle = 1e300\n" + LINE, "key 'settle': must be in [0, 3600], got 1e+300"),
    ("avoidance_kp = 1e300\n" + LINE, "key 'avoidance_kp': must be in (0, 1e+06], got 1e+300"),
    ("position_tolerance = 1e300\n" + LINE,
     "key 'position_tolerance': must be in (0, 1], got 1e+300"),
    (LINE.replace("duration = 1.0", "duration = 1e300"),
     "key 'segment[1].duration': must be in (0, 3600], got 1e+300"),
    (LINE.replace("0.05, 0.0]", "1e300, 0.0]"),
     "key 'segment[1].offset': coordinates must be in [-10, 10], got 1e+300"),
    ('[[segment]]\nkind = "move"\ntarget = [1e300, 0, 0.3, 0, 1, 0, 0]\nduration = 1\n',
     "key 'segment[1].target': coordinates must be in [-10, 10], got 1e+300"),
    ('[[segment]]\nkind = "circle"\nradius = 1e300\n',
     "key 'segment[1].radius': must be in (0, 10], got 1e+300"),
    ('[[segment]]\nkind = "circle"\ncycles = 1e300\n',
     "key 'segment[1].cycles': must be in (0, 1000], got 1e+300"),
    ('[[segment]]\nkind = "circle"\ncycles = 1000\nperiod = 60\n',
     "key 'segment[1].cycles': cycles × period + ramp = 60001 s is longer than 3600 s"),
    (SPHERE.replace("0.5, 0.0, 0.2", "1e300, 0.0, 0.2") + LINE,
     "key 'obstacle[1].center': coordinates must be in [-100, 100], got 1e+300"),
    (SPHERE.replace("radius = 0.05", "radius = 1e300") + LINE,
     "key 'obstacle[1].radius': must be in (0, 100], got 1e+300"),
    (SPHERE + "margin = 1e300\n" + LINE,
     "key 'obstacle[1].margin': must be in [0, 1], got 1e+300"),
    ("settle = 3000\n" + LINE.replace("1.0", "3000"),
     "key 'segment': the segments and settle last 6000 s, longer than 3600 s"),
    ('name = "../../x"\n' + LINE,
     "key 'name': must be a plain folder name (no '/' or '\\', not '.' or '..'), got '../../x'"),
    ('name = "\\u001b]0;PWNED\\u0007"\n' + LINE,
     "key 'name': expected at most 64 printable characters, got '\\x1b]0;PWNED\\x07'"),
    ("q0 = [9, 0, 0, -1, 0, 1, 0]\n" + LINE,
     "key 'q0': joint 1 = 9 rad is outside its limits [-2.8973, 2.8973]"),
]  # fmt: skip


@pytest.mark.parametrize("text, msg", ABSURD, ids=[f"absurd{i}" for i in range(len(ABSURD))])
def test_absurd_values_are_refused_with_the_key_and_the_range(tmp_path, cli, text, msg) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    out = tmp_path / "o"
    line = _one_error(cli, ["run", str(path), "--out", str(out), *QUIET])
    assert line == f"dq-taskspace run: error: {path}: {msg}"
    assert not out.exists()  # q0 needs the robot: refused after the probe, no folder left


def test_a_start_inside_an_obstacle_is_refused_with_one_line(tmp_path, cli) -> None:
    """The arm starts inside an obstacle (every point below z = 1.5 m): refused before the
    run, exit 2, one line naming the link and the obstacle; no output folder."""
    path = tmp_path / "inside.toml"
    path.write_text('[[obstacle]]\nname = "slab"\nkind = "plane"\npoint = [0.0, 0.0, 1.5]\n'
                    'normal = [0.0, 0.0, 1.0]\n'
                    '[[segment]]\nkind = "hold"\nduration = 0.2\n')  # fmt: skip
    line = _one_error(cli, ["run", str(path), "--out", str(tmp_path / "o"), *QUIET])
    assert line == (f"dq-taskspace run: error: {path}: key 'q0': panda_link1 is inside "
                    "obstacle 'slab', within its margin 10 mm (the start: the robot's home "
                    "posture)")  # fmt: skip
    assert not (tmp_path / "o").exists()


def test_a_run_that_penetrates_warns_and_exits_1(tmp_path, cli) -> None:
    """An undamped avoidance inequality (k_p = 1e4 /s², k_d = 0) lets the hand sent 7 cm into a
    box under it overshoot: the raw-mesh measurement finds it inside, warns, exit 1."""
    path = tmp_path / "soft.toml"
    path.write_text('avoidance_kp = 1e4\navoidance_kd = 0.0\nsettle = 0.1\n[[obstacle]]\n'
                    'name = "table"\n'
                    'kind = "box"\ncenter = [0.31, 0.0, 0.2]\nsize = [0.2, 0.3, 0.1]\n'
                    '[[segment]]\nkind = "line"\noffset = [0.0, 0.0, -0.3]\n'
                    'duration = 1.0\n')  # fmt: skip
    js = tmp_path / "m.json"
    code, _, err = cli(["run", str(path), "--out", str(tmp_path / "o"), "--json", str(js),
                        *QUIET])  # fmt: skip
    assert code == 1, err
    lines = [ln for ln in err.splitlines() if "inside obstacle 'table'" in ln]
    assert len(lines) == 1 and lines[0].startswith("dq-taskspace run: warning: the arm went"), err
    d = json.loads(js.read_text())
    assert d["min_obstacle_distance_m"] < 0 and d["collision_model"] == "whole_arm"
    assert d["closest_obstacle"]["obstacle"] == "table"
    assert any("inside obstacle 'table'" in w for w in d["warnings"])


def test_the_figures_are_those_of_the_simulation(tmp_path, cli) -> None:
    """A scenario of 1.5004 s at dt = 1 ms simulates 1500 steps: ``duration_s`` is the
    simulated 1.5 s, with the requested time and a note; ``backend`` is the loop's."""
    from dq_taskspace.jobs.loop import LoopSpec, build_loop
    from dq_taskspace.jobs.run import load_scenario
    from dq_taskspace.robot.model import load_robot
    from dq_taskspace.trajectories.segments import build_segments

    path = tmp_path / "s.toml"
    path.write_text(LINE.replace("duration = 1.0", "duration = 1.0004"))
    code, stdout, err = cli(["run", str(path), "--out", str(tmp_path / "o"), "--json", "-",
                             *QUIET])  # fmt: skip
    assert code == 0, err
    d = json.loads(stdout)
    assert d["duration_s"] == pytest.approx(1.5, abs=1e-12)
    assert d["duration_requested_s"] == pytest.approx(1.5004, abs=1e-12)
    assert d["steps"] == 1500 and d["logged_rows"] == 1501
    assert d["notes"] == ["simulated 1.5 s: the duration 1.5004 s is not a whole number of steps "
                          "of 0.001 s (1500 steps)"]  # fmt: skip
    assert err.splitlines() == [f"dq-taskspace run: note: {d['notes'][0]}"]
    robot = load_robot("panda")
    spec = load_scenario(path)
    traj = build_segments(robot.ee_pose(robot.q_home), spec.segments)
    assert d["backend"] == build_loop(LoopSpec(reference=traj), robot=robot).backend


def test_parse_scenario_refuses_an_absurd_value_naming_the_file() -> None:
    """The API (``parse_scenario`` on text, ``path`` only names it) checks the same ranges."""
    from dq_taskspace.errors import ConfigError
    from dq_taskspace.jobs.run import parse_scenario

    with pytest.raises(ConfigError, match=r"^x\.toml: key 'settle': must be in \[0, 3600\]"):
        parse_scenario("settle = 4000\n" + LINE, Path("x.toml"))
