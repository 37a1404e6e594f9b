"""Bounds on a scenario's size and cost, and error lines that name the file, the key and the
real cause (issue 23, items 6, 7 and 9).

Each case was reproduced on a3375f8: ``dt = 1e-7`` grew to 1.5 GB in 30 s; ``dt = 5e-324``
failed in the joint-limit rows; ``duration = 1e-300`` on a move blamed the ramp without the
file or key; ``settle = 0`` with a 0.5 ms hold said "duration 0.0005 is shorter than dt
0.001"; ``dt = 1e-8`` suggested ``--log-every``, which ``run`` does not have; a circle with
``period = 1e-6`` and ``cycles = 1000`` ran and was reported reached (a 1 MHz reference
sampled at 1 kHz); 10,000 segments or 2,000 obstacles ran past 120 s. Now each is one line,
exit 2, before the robot is loaded.
"""

from __future__ import annotations

import pytest

HOLD = '[[segment]]\nkind = "hold"\nduration = 0.1\n'
SPHERE = '[[obstacle]]\nkind = "sphere"\ncenter = [-1.5, 0.0, 1.5]\nradius = 0.05\n'
CASES = [
    ("dt = 5e-324\n" + HOLD, "key 'dt': must be in [1e-05, 0.01] s, got 5e-324"),
    ("dt = 1e-8\n" + HOLD, "key 'dt': must be in [1e-05, 0.01] s, got 1e-08"),
    ("dt = 1e-5\nsettle = 100\n" + HOLD,
     "key 'dt': 1e-05 s over the 100.1 s of the segments and settle is 1e+07 simulation steps, "
     "more than 3,600,000; use a larger dt or shorter segments"),
    ('settle = 0\n[[segment]]\nkind = "hold"\nduration = 0.0005\n',
     "key 'segment[1].duration': 0.0005 s is shorter than one control period (dt = 0.001 s)"),
    ('[[segment]]\nkind = "move"\noffset = [0, 0.05, 0]\nduration = 1e-300\n',
     "key 'segment[1].duration': 1e-300 s is shorter than one control period (dt = 0.001 s)"),
    ('[[segment]]\nkind = "circle"\nperiod = 1e-6\ncycles = 1000\n',
     "key 'segment[1].period': 1e-06 s is shorter than 20 control periods (20 × dt = 0.02 s): "
     "the reference would be aliased, not tracked"),
    ('dt = 0.002\n[[segment]]\nkind = "figure8"\nperiod = 0.03\n',
     "key 'segment[1].period': 0.03 s is shorter than 20 control periods (20 × dt = 0.04 s): "
     "the reference would be aliased, not tracked"),
    (HOLD * 2001, "key 'segment': 2001 [[segment]] tables, more than 2000"),
    (SPHERE * 51 + HOLD, "key 'obstacle': 51 [[obstacle]] tables, more than 50"),
]  # fmt: skip


@pytest.mark.parametrize("text, msg", CASES, ids=[f"case{i}" for i in range(len(CASES))])
def test_a_scenario_beyond_its_bounds_is_one_line_naming_file_and_key(tmp_path, cli, text,
                                                                      msg) -> None:  # fmt: skip
    path = tmp_path / "s.toml"
    path.write_text(text)
    out = tmp_path / "o"
    code, stdout, err = cli(["run", str(path), "--out", str(out), "--quiet"])
    assert code == 2, err
    assert err.splitlines() == [f"dq-taskspace run: error: {path}: {msg}"]
    assert "--log-every" not in err and stdout == "" and not out.exists()


@pytest.mark.parametrize(
    "argv, line",
    [
        (["--dt", "1e-7"], "--dt: expected a finite number >= 1e-05, got 1e-07"),
        (["--period", "0.01"], "--period: 0.01 s is shorter than 20 control periods (20 × dt = "
                               "0.02 s): the reference would be aliased, not tracked"),
        (["--trajectory", "figure8", "--period", "0.1", "--dt", "0.01"],
         "--period: 0.1 s is shorter than 20 control periods (20 × dt = 0.2 s): the reference "
         "would be aliased, not tracked"),
    ],
)  # fmt: skip
def test_track_dt_and_period_bounds_name_the_flag(cli, argv, line) -> None:
    code, stdout, err = cli(["track", "--duration", "0.5", "--quiet", *argv])
    assert stdout == ""
    assert code == 2, err
    assert err.splitlines() == [f"dq-taskspace track: error: {line}"]


def test_the_bounds_hold_at_their_limits(tmp_path, cli) -> None:
    """2,000 segments (the most) are accepted: parsed, safety notes and all (2,000 one-ms line
    segments take 0.7 s of safety notes here, 45 s before they were made linear; the figure
    is in docs/reliability.md, not asserted), a period of exactly 20 control periods too."""
    from pathlib import Path

    from dq_taskspace.jobs.run import parse_scenario

    line = '[[segment]]\nkind = "line"\noffset = [0.0, 0.00001, 0.0]\nduration = 0.001\n'
    spec = parse_scenario("settle = 0.01\n" + line * 2000, Path("many.toml"))
    assert len(spec.segments) == 2000
    spec = parse_scenario('[[segment]]\nkind = "circle"\nperiod = 0.02\ncycles = 1\n',
                          Path("c.toml"))  # fmt: skip
    assert spec.segments[0].period == 0.02
