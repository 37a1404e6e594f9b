"""``dq-taskspace demo``: the main job with good defaults.

The Panda tracks a figure-eight with turning orientation under the ``dq`` law for 10 s; prints
the table and writes ``results/demo/`` (``metrics.json``, PNG plots, ``run.npz``, Meshcat
``scene.html``) under the current directory, or ``--out DIR``. Every ``track`` flag applies.
"""

from __future__ import annotations

import argparse
from typing import Any

from dq_taskspace.cli.track import add_track_flags, execute

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "demo",
        help="the main job: the Panda tracks a figure-eight under the dq law",
        description="The Panda tracks a figure-eight with turning orientation under the dq law "
        "for 10 s and writes results/demo/ (metrics.json, plots, run.npz, scene.html).",
    )
    add_track_flags(p, trajectory="figure8", out="results/demo")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    return execute(args)
