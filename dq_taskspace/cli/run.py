"""``dq-taskspace run FILE``: run a scenario file (segments, obstacles) in closed loop.

Prints the summary table with one line per segment (on stderr when ``--json -`` takes stdout),
warnings for targets the arm cannot reach safely, writes the JSON of
:func:`dq_taskspace.jobs.run.scenario_json` with ``--json`` and the outputs into ``--out``
(default ``results/<scenario name>``), all together or none (as ``track``'s; checked before
the run). Exit status 1 when the controller mostly fell back or the arm came inside an
obstacle or touched itself (raw meshes, :mod:`dq_taskspace.jobs.clearance`); with ``--view``
the stream plays at real time and the server keeps serving until Ctrl-C or ``--linger``.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import warnings
from typing import Any

from dq_taskspace.cli._common import (
    add_backend_flag,
    add_force_flag,
    add_json_flag,
    add_self_collision_flag,
    check_writable,
)
from dq_taskspace.cli._outputs import add_view_flags
from dq_taskspace.cli._plant import add_plant_flags, plant_spec_from_args
from dq_taskspace.errors import InvalidInput

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "run",
        help="run a scenario file (segments, obstacles)",
        description="Run a scenario file: segments (move, hold, line, circle, figure8) joined "
        "in pose and velocity, obstacles kept at their margin by the torque QP; print the "
        "figures per segment and write metrics.json, plots, run.npz and scene.html.",
    )
    p.add_argument("file", metavar="FILE", nargs="?", default=None,
                   help="a scenario TOML path, or the name of a shipped scenario "
                   "(pick_and_place, ...: see --list)")  # fmt: skip
    p.add_argument("--list", action="store_true",
                   help="list the shipped scenarios (name, description) and exit")  # fmt: skip
    p.add_argument("--out", default=None, metavar="DIR",
                   help="output directory (default results/<scenario name>)")  # fmt: skip
    add_force_flag(p)
    p.add_argument("--no-plots", action="store_true", help="do not write PNG plots")
    p.add_argument("--no-scene", action="store_true", help="do not write scene.html")
    p.add_argument("--quiet", action="store_true", help="no summary table")
    p.add_argument("--picture", default=None, metavar="PATH.png",
                   help="write a static picture: the obstacles, the end-effector path, the arm "
                   "at its closest approach to each obstacle (raw meshes) and ghosted at each "
                   "segment's end (matplotlib, headless)")  # fmt: skip
    p.add_argument("--hulls", action="store_true",
                   help="with --picture: draw every body's collision hull (what the QP keeps "
                   "apart) at the nearest approach")  # fmt: skip
    add_view_flags(p)
    add_backend_flag(p)
    add_plant_flags(p)
    add_self_collision_flag(p)
    add_json_flag(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Exit status 0, or 1 when the controller mostly fell back (the QP failed in more than
    10 % of the control steps: a warning says so, as ``track``'s) or the arm came inside an
    obstacle or touched itself (measured on the raw meshes; a warning says so)."""
    if args.list:
        return list_scenarios(args)
    if args.file is None:
        raise InvalidInput("FILE: a scenario file or name is needed (dq-taskspace run --list)",
                           name="FILE")  # fmt: skip
    from dq_taskspace.cli._outputs import live_view, print_warnings, report
    from dq_taskspace.jobs.run import (
        ScenarioWarning,
        load_scenario,
        output_source,
        run_scenario,
        scenario_json,
        summary_table,
        write_outputs,
    )
    from dq_taskspace.jobs.scenario_library import resolve_scenario
    from dq_taskspace.jobs.track import OUTPUT_NAMES, CollisionWarning, FallbackWarning

    if args.picture is not None and not args.picture.lower().endswith(".png"):
        raise InvalidInput(f"--picture: {args.picture!r} must end in .png", name="--picture",
                           value=args.picture)  # fmt: skip
    if args.hulls and args.picture is None:
        raise InvalidInput("--hulls: only with --picture", name="--hulls")
    spec = load_scenario(resolve_scenario(args.file))
    if args.no_self_collision:
        spec = dataclasses.replace(spec, self_collision=False)
    plant = plant_spec_from_args(args)
    out = args.out if args.out is not None else f"results/{spec.name}"
    check_writable(out_dir=out, json_path=args.json, names=OUTPUT_NAMES,
                   source=output_source(spec), force=args.force, video=args.video)  # fmt: skip
    from dq_taskspace.robot.model import load_robot

    robot = load_robot(spec.robot)
    with live_view(robot, args.view) as viewer:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", ScenarioWarning)
            warnings.simplefilter("always", FallbackWarning)
            warnings.simplefilter("always", CollisionWarning)
            result = run_scenario(
                spec,
                robot=robot,
                viewer=viewer,
                backend=args.backend,
                plant=plant,
                friction_compensation=args.friction_compensation,
                torque_rate=args.torque_rate,
            )
        print_warnings("run", caught, result.track.notes)
        report(
            args,
            summary_table(result),
            lambda: write_outputs(
                result, out, plots=not args.no_plots, scene=not args.no_scene, force=args.force
            ),
            scenario_json(result),
            viewer,
            video=(robot, result.track.log),
        )
    if args.picture is not None:
        from dq_taskspace.viz.picture import write_picture

        log = result.track.log
        write_picture(robot, log.t, log.q, args.picture, hulls=args.hulls, title=spec.name,
                      obstacles=[o.obstacle() for o in spec.obstacles],
                      segment_ends=[s.end_s for s in result.segments])  # fmt: skip
        print(f"wrote {args.picture}", file=sys.stderr if args.json == "-" else sys.stdout)
    return 1 if result.track.fell_back or result.track.touched else 0


def list_scenarios(args: argparse.Namespace) -> int:
    """``run --list``: one line per shipped scenario (``--json``: their names, files and
    descriptions)."""
    from dq_taskspace.jobs.scenario_library import describe, shipped_scenarios
    from dq_taskspace.report.jsonio import write_json

    rows = [{"name": n, "file": str(p), "description": describe(p)}
            for n, p in shipped_scenarios().items()]  # fmt: skip
    if args.json is not None:
        write_json({"scenarios": rows}, args.json)
    if args.json != "-":
        width = max((len(r["name"]) for r in rows), default=0)
        for r in rows:
            print(f"{r['name']:<{width}}  {r['description']}")
    return 0
