"""``run FILE --picture PATH --hulls``: the static picture of a scenario, the arm drawn at its
closest approach to the obstacle (the raw-mesh figure of the run's JSON) and at the segment's
end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dq_taskspace.cli import main

#: the hand sent into a ball (a file shared with tests/unit/test_native_scenario.py)
SCENARIO = Path(__file__).resolve().parents[1] / "jobs" / "scenarios" / "near_ball.toml"


def test_run_picture_shows_the_closest_approach(tmp_path, capsys) -> None:
    from PIL import Image

    png, js = tmp_path / "scene.png", tmp_path / "run.json"
    argv = ["run", str(SCENARIO), "--out", str(tmp_path / "out"), "--no-plots", "--no-scene",
            "--quiet", "--json", str(js), "--picture", str(png), "--hulls"]  # fmt: skip
    assert main(argv) == 0
    out = json.loads(js.read_text())
    with Image.open(png) as im:
        a = np.asarray(im.convert("RGB"), dtype=float)
    assert a.shape[0] > 400 and a.shape[1] > 600
    # the ball (red) and the hulls (blue) are drawn: both colours cover part of the picture
    red = (a[..., 0] > a[..., 2] + 40) & (a[..., 0] > 150)
    blue = (a[..., 2] > a[..., 0] + 40) & (a[..., 2] > 120)
    assert red.mean() > 1e-3 and blue.mean() > 1e-3, (red.mean(), blue.mean())
    assert not list(tmp_path.glob(".*partial*"))
    # the approach drawn is the run's figure
    from dq_taskspace.jobs.run import load_scenario
    from dq_taskspace.robot.model import load_robot
    from dq_taskspace.viz.picture import closest_approaches

    log = np.load(tmp_path / "out" / "run.npz")
    spec = load_scenario(SCENARIO)
    (ap,) = closest_approaches(load_robot("panda"), [o.obstacle() for o in spec.obstacles],
                               log["t"], log["q"])  # fmt: skip
    assert ap.obstacle == "ball" and ap.link == out["closest_obstacle"]["link"]
    assert ap.distance_m == pytest.approx(out["min_obstacle_distance_m"], abs=1e-9)


def test_a_picture_path_must_be_a_png(capsys) -> None:
    assert main(["run", "pick_and_place", "--picture", "scene.jpg"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'scene.jpg' must end in .png" in err
