"""``dq-taskspace bench``: timings of the control step and its parts (see
:mod:`dq_taskspace.jobs.bench`).

BLAS and OpenMP are made single-threaded *before numpy is imported*: when
``OPENBLAS_NUM_THREADS`` or ``OMP_NUM_THREADS`` is not ``1`` the command runs itself again in
a child process with both set to ``1`` (numpy is already imported in this one).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from typing import Any

from dq_taskspace.cli._common import add_backend_flag, add_json_flag, positive

__all__ = ["add_parser", "run"]

_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "bench",
        help="time the control step, its parts, the naive qpsolvers path and the simulation",
        description="Median and p99 of the State, each law, the QP and the whole control step "
        "along a closed-loop run; the same QP through qpsolvers per call; the Pinocchio floor; "
        "the simulation's real-time factor and the swept-volume time.",
    )
    p.add_argument("--robot", default="panda", help="robot name (default panda)")
    p.add_argument("--steps", type=int, default=5000, help="timed control steps (default 5000)")
    p.add_argument("--warmup", type=int, default=500, help="warm-up steps (default 500)")
    p.add_argument("--naive-steps", type=int, default=1000,
                   help="qpsolvers per-call solves timed (default 1000)")  # fmt: skip
    p.add_argument("--sim-duration", type=positive("--sim-duration"), default=10.0,
                   help="simulated seconds for the real-time factor (default 10)")  # fmt: skip
    add_backend_flag(p)
    add_json_flag(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from dq_taskspace.cli._common import check_writable
    from dq_taskspace.errors import InvalidInput

    check_writable(json_path=args.json)  # before minutes of timing

    for name in ("steps", "warmup", "naive_steps"):
        v = getattr(args, name)
        if v < (1 if name != "warmup" else 0):
            raise InvalidInput(f"--{name.replace('_', '-')}: must be a positive count, got {v}",
                               name=name, value=v)  # fmt: skip
    if any(os.environ.get(k) != "1" for k in _THREAD_VARS):
        env = dict(os.environ, **{k: "1" for k in _THREAD_VARS})
        proc = subprocess.run(
            [sys.executable, "-m", "dq_taskspace.cli", *args.argv], env=env,
            capture_output=True, text=True, check=False,
        )  # fmt: skip
        sys.stdout.write(proc.stdout)
        sys.stderr.write(proc.stderr)
        return proc.returncode

    from dq_taskspace.cli._common import write_json
    from dq_taskspace.jobs.bench import bench_table, run_bench

    out = run_bench(
        args.robot,
        steps=args.steps,
        warmup=args.warmup,
        naive_steps=args.naive_steps,
        sim_duration=args.sim_duration,
        backend=args.backend,
    )
    text = sys.stderr if args.json == "-" else sys.stdout
    text.write(bench_table(out) + "\n")
    write_json(out, args.json)
    return 0
