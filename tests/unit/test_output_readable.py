"""Output a person reads at a glance: one name for serving time, gains printed once, volumes
rounded, and a rigid-body run that did not converge says what duration it needs."""

from __future__ import annotations

from dq_taskspace.cli import build_parser, main
from dq_taskspace.studies.compare import tables


def test_view_serves_for_linger_seconds_as_track_and_run_do() -> None:
    p = build_parser()
    assert p.parse_args(["view", "--linger", "2"]).duration == 2.0
    assert p.parse_args(["view", "--duration", "2"]).duration == 2.0  # the former name
    assert p.parse_args(["track", "--view", "--linger", "2"]).linger == 2.0


def test_compare_prints_equal_gains_once_and_volumes_to_whole_cm3() -> None:
    assert tables._gains((100.0,) * 6) == "100"
    assert tables._gains((1.0, 1.0, 1.0, 8.0, 8.0, 8.0)) == "[1, 1, 1, 8, 8, 8]"
    assert tables._volume(5.667375e-3, 1e6) == "5,667"
    assert tables._volume(None) == "n/a"


def test_rigid_says_when_the_paper_start_needs_a_longer_run(capsys) -> None:
    x0 = "-0.6628,0.0885,0.2654,0.6946,0.2079,1.9701,0.2111,-0.5300"
    assert main(["rigid", "--x0", x0, "--duration", "2", "--dt", "0.01"]) == 0
    err = capsys.readouterr().err
    assert "not converged in 2 s" in err and "--duration 40" in err


def test_a_scenario_names_its_segments_and_prints_real_digits(tmp_path, capsys) -> None:
    import json

    out = tmp_path / "pp"
    argv = ["run", "pick_and_place", "--out", str(out), "--no-plots", "--no-scene"]
    assert main([*argv, "--json", "-"]) == 0
    captured = capsys.readouterr()
    segments = json.loads(captured.out)["segments"]
    assert [s["name"] for s in segments][:3] == ["above the part", "down to the part", "grasp"]
    table = captured.err
    assert "above the part" in table and "route to the target" not in table
    row = next(ln for ln in table.splitlines() if "above the part" in ln)
    assert "e-0" in row.split()[-2]  # the final rotation error in digits, not 0.0000


def test_a_static_scene_carries_its_meshes_to_01_mm_and_screenshots_hide_the_controls() -> None:
    """scene.html's Collada meshes with 4 decimals (0.1 mm; the Panda's 5 s page 16.2 -> 13.4
    MB) and a ``#screenshot`` URL without Meshcat's control panel (the README's pictures)."""
    import re

    import numpy as np
    import umsgpack

    from dq_taskspace.robot.model import load_robot
    from dq_taskspace.viz import scene

    assert scene._short("0.004431009") == "0.0044" and scene._short("-0.00001") == "0"
    robot = load_robot("panda")
    vis = scene.recording_visualizer()
    t = np.array([0.0, 0.1])
    scene.build_scene(vis, robot, [{"name": "dq", "t": t, "q": np.tile(robot.q_home, (2, 1))}])
    meshes = [umsgpack.unpackb(c) for c in vis.window.commands()]
    objects = [d["object"]["object"] for d in meshes if d["type"] == "set_object"]
    dae = [o["data"] for o in objects if isinstance(o, dict) and o.get("format") == "dae"]
    assert len(dae) >= 8
    arrays = " ".join(m for text in dae for m in re.findall(r"<float_array[^>]*>([^<]*)<", text))
    assert re.search(r"\.\d{5}", arrays) is None and re.search(r"\.\d{4}", arrays)
    html = vis.window.static_html()
    assert 'location.hash === "#screenshot"' in html and ".dg { display: none" in html


def test_path_png_draws_the_obstacles(tmp_path) -> None:
    """A scenario's path.png shows its obstacles (sphere, box, plane) with the paths."""
    from types import SimpleNamespace

    import numpy as np
    from PIL import Image

    from dq_taskspace.geometry.dualquat import dq_from_pose7
    from dq_taskspace.viz.plots import plot_path

    x = dq_from_pose7(np.array([[0.4, 0.0, 0.3, 1, 0, 0, 0], [0.5, 0.1, 0.4, 1, 0, 0, 0]]))
    obstacles = [
        SimpleNamespace(kind="sphere", params={"center": [0.45, 0.05, 0.3], "radius": 0.05}),
        SimpleNamespace(kind="box", params={"center": [0.5, 0.0, 0.35], "size": [0.05] * 3}),
        SimpleNamespace(kind="plane", params={"point": [0, 0, 0.28], "normal": [0, 0, 1]}),
    ]
    bare = np.asarray(Image.open(plot_path(tmp_path / "a.png", x, x)).convert("RGB"), int)
    drawn = plot_path(tmp_path / "b.png", x, x, obstacles=obstacles)
    with_obstacles = np.asarray(Image.open(drawn).convert("RGB"), int)
    orange = (with_obstacles[..., 0] > 200) & (with_obstacles[..., 2] < 120)
    assert orange.sum() > 10 * max(((bare[..., 0] > 200) & (bare[..., 2] < 120)).sum(), 10)


def test_bench_table_names_its_targets_prints_each_row_once_and_the_qp_in_the_step() -> None:
    from dq_taskspace.jobs.bench import TARGETS, bench_table

    timings = [
        "state_us", "qp_us", "osqp_update_solve_us", "python_step_us", "native_step_us",
        "native_step_osqp_every_step_us", "native_osqp_update_solve_us", "pinocchio_floor_us",
        "naive_qpsolvers_osqp_us", "pinocchio_floor_fk_crba_nle_us", "native_step_in_module_us",
        "pinocchio_floor_compute_all_terms_us", "step_unconstrained_first_us",
    ]  # fmt: skip
    out: dict = {k: {"median": float(i + 1), "p99": 2.0 * (i + 1)} for i, k in enumerate(timings)}
    out["step_us"] = out["native_step_us"]  # the backend's step: one of the rows already
    out.update(law_us={"dq": {"median": 0.5, "p99": 0.7}}, backend="native",
               speedup_native_over_python=3.0, pinocchio_floor_in_module=True,
               ratio_naive_over_step_divides="native", ratio_naive_over_step=30.0,
               speedup_native_qp_vs_qpsolvers=5.0, ratio_step_over_floor=1.4,
               perturbed_step_us=None, state_sets=None, sim_realtime_factor=None,
               ratio_step_unconstrained_first_over_floor=1.2, unconstrained_first_skipped=0.9,
               targets={k: {"target": f"{op} {v:g}", "met": k != "ratio_step_over_floor"}
                        for k, (op, v) in TARGETS.items()})  # fmt: skip
    table = bench_table(out)
    assert "MISSED" not in table and "step / floor <= 1.3: not met" in table
    assert "ratio_" not in table.splitlines()[-1]
    native = f"{out['native_step_us']['median']:9.1f} µs median"
    assert sum(native in line for line in table.splitlines()) == 1
    lines = table.splitlines()
    step = next(i for i, ln in enumerate(lines) if ln.startswith("whole control step, python"))
    assert lines[step + 1].startswith("  of which State") and "torque QP" in lines[step + 3]
