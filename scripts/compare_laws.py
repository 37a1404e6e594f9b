"""Write docs/comparison.md: the dq, se3 and geodesic laws on the same sampled tasks, on the
Panda (torque QP, limits) and on the paper's free rigid body (the laws alone).

    .venv/bin/python scripts/compare_laws.py [--tasks 50] [--duration 3] [--seed 0] [--workers N]

A command line over :func:`dq_taskspace.jobs.compare_docs.write_comparison_docs` (the studies,
the figures in ``docs/comparison/`` and the generated report).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from dq_taskspace.jobs.compare_docs import DocsSpec, write_comparison_docs

    d = DocsSpec()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=d.tasks)
    ap.add_argument("--duration", type=float, default=d.duration)
    ap.add_argument("--seed", type=int, default=d.seed)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--soft-tasks", type=int, default=d.soft_tasks,
                    help="tasks of the low-gain arm study")  # fmt: skip
    ap.add_argument("--soft-kp", type=float, default=d.soft_kp)
    ap.add_argument("--soft-kd", type=float, default=d.soft_kd)
    ap.add_argument("--soft-duration", type=float, default=d.soft_duration)
    ap.add_argument("--docs", default=str(REPO / "docs"), help="docs directory")
    args = ap.parse_args(argv)
    spec = DocsSpec(**vars(args))
    path = write_comparison_docs(spec)
    sys.stdout.write(f"wrote {path}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
