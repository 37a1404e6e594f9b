"""Random reachable pose targets through ``dq-taskspace track`` (issue 12 "What it must show").

For ``--pairs`` pairs (default 20; seed ``--seed``): the target is the end-effector pose of a
random configuration within the joint limits less 0.2 rad whose TCP is at least 0.15 m high and
0.25 m from the base z axis; the start is another such configuration. Each pair runs

    dq-taskspace track --trajectory pose --target T --q0 Q --duration 5 --law LAW [--route R]

(through ``spec_from_args`` and ``run_track``, the command's own path, without the swept volume,
which does not change the run) under every arm law, and counts a pair as reached when the
final position error is ≤ 1 mm, the final orientation error ≤ 0.01 rad and
``final_joint_speed_max_rad_s`` ≤ 0.05. Prints one line per run and a summary; ``--json PATH``
writes every run's figures.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from dq_taskspace.cli import build_parser
from dq_taskspace.cli.track import spec_from_args
from dq_taskspace.geometry.dualquat import dq_to_xyzquat
from dq_taskspace.jobs.soak import reachable_configuration
from dq_taskspace.jobs.track import ARM_LAWS, run_track, track_json
from dq_taskspace.robot.model import load_robot


def sample_pairs(robot, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` (target configuration, start configuration) pairs (module docstring)."""
    rng = np.random.default_rng(seed)
    return [(reachable_configuration(robot, rng), reachable_configuration(robot, rng))
            for _ in range(count)]  # fmt: skip


def pose_flag(robot, q: np.ndarray) -> str:
    """``x,y,z,qw,qx,qy,qz`` of the EE pose at q (the command line's form)."""
    xq = dq_to_xyzquat(robot.ee_pose(q))
    return ",".join(f"{v:.12g}" for v in (*xq[:3], xq[6], *xq[3:6]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=12)
    ap.add_argument("--laws", default=",".join(ARM_LAWS))
    ap.add_argument("--route", default="auto")
    ap.add_argument("--extra", default="", help="more track flags, space-separated")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    robot = load_robot("panda")
    pairs = sample_pairs(robot, args.pairs, args.seed)
    runs = []
    summary = {}
    parser = build_parser()
    for law in args.laws.split(","):
        ok = 0
        for i, (qt, q0) in enumerate(pairs):
            flags = ["track", "--trajectory", "pose", f"--target={pose_flag(robot, qt)}",
                     f"--q0={','.join(f'{v:.12g}' for v in q0)}", "--duration", "5",
                     "--law", law, "--route", args.route, *args.extra.split()]  # fmt: skip
            spec = spec_from_args(parser.parse_args(flags))
            d = track_json(run_track(spec, robot=robot, swept=False))
            pe, oe = d["position_error_m"]["final"], d["orientation_error_rad"]["final"]
            vf = d["final_joint_speed_max_rad_s"]
            reached = pe <= 1e-3 and oe <= 0.01 and vf <= 0.05
            ok += reached
            runs.append({"law": law, "pair": i, "reached": reached, "route": d["route"],
                         "final_position_error_m": pe, "final_orientation_error_rad": oe,
                         "final_joint_speed_max_rad_s": vf,
                         "torque_limit_violations": d["torque_limit_violations"],
                         "qp_failures": d["qp_failures"], "route_reason": d["route_reason"],
                         "argv": flags})  # fmt: skip
            print(f"{law:8s} pair {i:2d} {d['route']:5s} {pe * 1e3:9.4f} mm {oe:8.5f} rad "
                  f"|v| {vf:.4f} rad/s viol {d['torque_limit_violations']} "
                  f"fb {d['qp_failures']} {'ok' if reached else 'MISSED'}")  # fmt: skip
            sys.stdout.flush()
        summary[law] = ok
        print(f"{law}: {ok} / {len(pairs)} reached (1 mm, 0.01 rad, at rest 0.05 rad/s)")
    if args.json:
        Path(args.json).write_text(json.dumps({"summary": summary, "runs": runs}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
