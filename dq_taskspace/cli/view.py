"""``dq-taskspace view``: serve a Meshcat scene of saved runs (or of the robot at home).

Starts a Meshcat server bound to ``--host`` (default 127.0.0.1: only this machine can connect;
pass ``--host 0.0.0.0`` explicitly to listen on every interface), loads the scene and prints its
URL; ``--open`` opens it in the default browser. It serves until Ctrl-C or ``--duration``.
``--html PATH`` writes the same scene as a self-contained HTML file instead of serving it.

Input (``--run``, repeatable): a run directory holding ``run.npz`` (as ``track --out`` writes
it), a directory of ``*.npz`` runs (one per law), or an ``.npz`` file. Keys read from each
``.npz``: ``t`` (N,) [s], ``q`` (N, nq) [rad], ``x`` (N, 8) executed EE poses and ``x_ref`` (N, 8)
reference poses (dual quaternions, DESIGN.md §3), optional ``law`` (str: the run's name and
colour), ``robot`` (str: the robot name, else ``--robot``), ``swept_vertices`` (V, 3) [m] and
``swept_faces`` (F, 3) (a swept-volume surface to show). Without ``--run``: the robot at its
home posture. ``--swept`` computes and shows each run's swept volume (5 mm voxels).

JSON (``--json``): ``url`` (null with --html), ``host``, ``port``, ``runs`` (names), ``html``.
"""

from __future__ import annotations

import argparse
import sys
import time
import webbrowser
from pathlib import Path
from typing import Any

import numpy as np

from dq_taskspace._process import Terminated
from dq_taskspace.cli._common import add_json_flag, check_writable, positive, write_json
from dq_taskspace.errors import InvalidInput

__all__ = ["add_parser", "load_runs", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "view",
        help="serve a Meshcat scene of saved runs on 127.0.0.1",
        description=__doc__.split("\n\n")[0].replace("``", ""),
    )
    p.add_argument(
        "--run",
        action="append",
        default=[],
        metavar="PATH",
        help="run directory (run.npz or *.npz) or .npz file; repeat for several runs",
    )
    p.add_argument("--robot", default="panda", help="robot when a run does not name one")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="HTTP port (default: first free >= 7000)")
    p.add_argument("--open", action="store_true", help="open the URL in a browser")
    p.add_argument(
        "--duration",
        type=positive("--duration"),
        default=None,
        help="serve for this many seconds, then exit (default: until Ctrl-C)",
    )
    p.add_argument("--fps", type=positive("--fps"), default=30.0, help="playback frame rate")
    p.add_argument("--swept", action="store_true", help="compute and show swept volumes")
    p.add_argument("--html", metavar="PATH", default=None, help="write a static HTML instead")
    add_json_flag(p)
    p.set_defaults(func=run)
    return p


def _npz_files(path: str) -> list[Path]:
    p = Path(path)
    if p.is_dir():
        if (p / "run.npz").is_file():
            return [p / "run.npz"]
        files = sorted(p.glob("*.npz"))
        if files:
            return files
        raise InvalidInput(f"--run: no run.npz or *.npz in {path!r}", name="--run", value=path)
    if p.is_file() and p.suffix == ".npz":
        return [p]
    raise InvalidInput(f"--run: {path!r} is not a run directory or .npz file", name="--run",
                       value=path)  # fmt: skip


def load_runs(paths: list[str]) -> list[tuple[str | None, dict[str, Any]]]:
    """(robot name or None, viz run dict) for every .npz under ``paths``."""
    out = []
    for path in paths:
        for f in _npz_files(path):
            try:
                data = np.load(f, allow_pickle=False)
            except Exception as exc:
                raise InvalidInput(f"--run: cannot read {str(f)!r}: {exc}", name="--run") from None
            with data:
                missing = [k for k in ("q",) if k not in data.files]
                if missing:
                    raise InvalidInput(f"--run: {str(f)!r} has no {missing[0]!r} array",
                                       name="--run", value=str(f))  # fmt: skip
                name = str(data["law"]) if "law" in data.files else f.stem
                robot = str(data["robot"]) if "robot" in data.files else None
                run: dict[str, Any] = {"name": name, "q": np.array(data["q"])}
                for key in ("t", "x", "x_ref"):
                    if key in data.files:
                        run[key] = np.array(data[key])
                if "swept_vertices" in data.files and "swept_faces" in data.files:
                    run["swept_mesh"] = (np.array(data["swept_vertices"]),
                                         np.array(data["swept_faces"]))  # fmt: skip
            out.append((robot, run))
    return out


def run(args: argparse.Namespace) -> int:
    from dq_taskspace.robot.model import load_robot
    from dq_taskspace.viz import meshcat as viz

    if args.port is not None and not (0 < args.port < 65536):
        raise InvalidInput(f"--port: {args.port} is not a TCP port", name="--port")
    check_writable(json_path=args.json, html=args.html)
    loaded = load_runs(args.run)
    names = {r for r, _ in loaded if r}
    if len(names) > 1:
        raise InvalidInput(f"--run: runs of different robots {sorted(names)}", name="--run")
    robot = load_robot(names.pop() if names else args.robot)
    runs = [r for _, r in loaded]
    if args.swept:
        from dq_taskspace.analysis.sweep import geometry_from_robot, swept_volume

        geometry = geometry_from_robot(robot)
        for r in runs:
            if "x" in r and "swept_mesh" not in r:
                r["swept_mesh"] = swept_volume(geometry, r["x"]).mesh()
    report: dict[str, Any] = {"url": None, "host": args.host, "port": None,
                              "runs": [r["name"] for r in runs], "html": None}  # fmt: skip
    if args.html:
        path = viz.write_scene_html(args.html, robot, runs, fps=args.fps)
        report["html"] = str(path)
        print(f"wrote {path}", file=sys.stderr if args.json == "-" else sys.stdout)
        write_json(report, args.json)
        return 0
    with viz.MeshcatServer(args.host, args.port) as server:
        vis = server.visualizer()
        viz.build_scene(vis, robot, runs, fps=args.fps)
        report.update(url=server.web_url, port=server.port)
        print(f"Meshcat scene: {server.web_url}", flush=True,
              file=sys.stderr if args.json == "-" else sys.stdout)  # fmt: skip
        write_json(report, args.json)
        if args.open:
            webbrowser.open(server.web_url, new=2)
        try:
            deadline = None if args.duration is None else time.monotonic() + args.duration
            while deadline is None or time.monotonic() < deadline:
                time.sleep(
                    0.2 if deadline is None else min(0.2, max(deadline - time.monotonic(), 0))
                )
                if server.process.poll() is not None:
                    sys.stderr.write("dq-taskspace view: the Meshcat server exited\n")
                    return 1
        except Terminated:
            raise  # SIGTERM / SIGHUP: exit status 128 + N (the with block stops the server)
        except KeyboardInterrupt:
            pass  # Ctrl-C is the documented way to stop serving
    return 0
