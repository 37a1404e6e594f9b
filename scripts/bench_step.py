"""Control-step benchmark (issue 3): State, QP, OSQP update+solve, whole step, qpsolvers per call.

A thin wrapper over :func:`dq_taskspace.jobs.bench.run_bench` (the benchmark of ``dq-taskspace
bench``, issue 7): the same closed-loop circle run on the chosen robot, the same timings; this
script prints the issue-3 subset (median and p99 in µs of the ``State``, ``TorqueQP.solve``,
its OSQP ``update`` + ``solve`` part, the whole control step and
``qpsolvers.solve_qp(..., solver="osqp")`` per call, and the speed-up of the native path).
The simulation's real-time factor and the swept-volume time are skipped unless
``--sim-duration`` is given. ``--json`` writes every figure of ``run_bench``.

Thread pools are pinned to one thread (``OPENBLAS_NUM_THREADS=1``, ``OMP_NUM_THREADS=1``)
before numpy is imported.

    .venv/bin/python scripts/bench_step.py --robot panda --steps 5000 [--json out.json|-]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import sys
from typing import Any

from dq_taskspace.errors import DQTaskspaceError
from dq_taskspace.jobs.bench import run_bench

__all__ = ["main", "run_bench", "summary"]

#: (label, key of run_bench's figures) of the issue-3 table
ROWS = (
    ("State", "state_us"),
    ("TorqueQP.solve", "qp_us"),
    ("  of which OSQP update+solve", "osqp_update_solve_us"),
    ("whole control step", "step_us"),
    ("qpsolvers.solve_qp osqp/call", "naive_qpsolvers_osqp_us"),
)


def summary(res: dict[str, Any]) -> str:
    """The issue-3 subset of :func:`run_bench`'s figures as a table."""
    lines = [
        f"robot {res['robot']}, {res['steps']} steps after {res['warmup']} warm-up, "
        f"QP fallbacks {res['qp_fallbacks']}, median OSQP iterations "
        f"{res['qp_iterations_median']:.0f}",
        f"{'':30s}{'median µs':>12s}{'p99 µs':>12s}",
    ]
    for label, key in ROWS:
        s = res[key]
        lines.append(f"{label:30s}{s['median']:12.1f}{s['p99']:12.1f}")
    lines.append(
        f"native TorqueQP.solve vs qpsolvers per call: "
        f"{res['speedup_native_qp_vs_qpsolvers']:.1f}x; whole step vs qpsolvers per call: "
        f"{res['ratio_naive_over_step']:.1f}x; max rel. difference of the task accelerations "
        f"J q̈: {res['qpsolvers_max_rel_diff_task_accel']:.1e}"
    )
    step_ok = res["step_us"]["median"] <= 100.0
    lines.append(
        f"targets: step median <= 100 µs: {'met' if step_ok else 'MISSED'}, "
        f"native >= 10x qpsolvers: "
        f"{'met' if res['speedup_native_qp_vs_qpsolvers'] >= 10.0 else 'MISSED'}"
    )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", default="panda", help="robot name or TOML path (default panda)")
    p.add_argument("--steps", type=int, default=5000, help="timed control steps (default 5000)")
    p.add_argument("--warmup", type=int, default=500, help="warm-up steps (default 500)")
    p.add_argument(
        "--qpsolvers-steps", type=int, default=1000, help="qpsolvers per-call solves (default 1000)"
    )
    p.add_argument(
        "--sim-duration",
        type=float,
        default=0.0,
        help="also time a closed-loop run of this many seconds (default 0: skipped)",
    )
    p.add_argument("--json", default=None, help="write every figure as JSON ('-' = stdout)")
    a = p.parse_args(argv)
    try:
        res = run_bench(
            a.robot,
            steps=a.steps,
            warmup=a.warmup,
            naive_steps=a.qpsolvers_steps,
            sim_duration=a.sim_duration,
        )
    except DQTaskspaceError as e:
        print(f"bench_step: {e}", file=sys.stderr)
        return 2
    text = sys.stderr if a.json == "-" else sys.stdout
    print(summary(res), file=text)
    if a.json == "-":
        json.dump(res, sys.stdout, indent=2)
        print()
    elif a.json:
        with open(a.json, "w", encoding="utf-8") as f:
            json.dump(res, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
