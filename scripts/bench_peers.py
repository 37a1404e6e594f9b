"""Our control step beside the peers users would pick for the same job, measured in one run.

    .venv/bin/python scripts/bench_peers.py [--steps 3000] [--warmup 300] [--json FILE]

- **PlaCo** (Rhoban, ``pip install placo``): ``DynamicsSolver``, a C++ task-space inverse
  dynamics QP on Pinocchio with torque, joint and velocity limits; step =
  ``update_kinematics`` + ``solve``.
- **Pink** (``pip install pin-pink``): differential inverse kinematics with DAQP; step =
  ``solve_ik`` + ``integrate_inplace``.

PlaCo pins an older Pinocchio than ours, so both peers run in a side venv of their own,
``.venv-peers`` (created here on first use with ``pip install placo pin-pink daqp``; nothing
else is downloaded), through ``scripts/_peer_steps.py``. The task is the same for all: the
Panda (fingers fixed open: the URDF's finger joints made fixed at 0.04 m, as our
``robots/panda.toml`` locks them), a frame task on the reference of ``dq-taskspace bench`` (the
0.1 m circle from the home pose, the orientation turning), a posture task toward home, torque
and joint limits, 1 kHz. Ours is timed on the states of its own closed loop, before and after
the peers, and the slower of the two medians is reported (the machine is shared).

BLAS and OpenMP run single-threaded (set here for the child processes; run this script with
``OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1`` for our side too).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PEERS_VENV = REPO / ".venv-peers"
PEER_PACKAGES = ("placo", "pin-pink", "daqp")


def _peer_python() -> Path:
    py = PEERS_VENV / "bin" / "python"
    if not py.exists():
        print(f"creating {PEERS_VENV} with {' '.join(PEER_PACKAGES)} ...", file=sys.stderr)
        subprocess.run([sys.executable, "-m", "venv", str(PEERS_VENV)], check=True)
        subprocess.run([str(py), "-m", "pip", "install", "-q", "--upgrade", "pip"], check=True)
    probe = subprocess.run([str(py), "-c", "import placo, pink, daqp"], capture_output=True)
    if probe.returncode != 0:
        subprocess.run([str(py), "-m", "pip", "install", "-q", *PEER_PACKAGES], check=True)
    return py


def _fixed_finger_urdf(robot, out: Path) -> Path:
    """The robot's URDF with the locked joints made fixed at their lock positions (prismatic
    joints: the origin moved by the position along the axis), without visual and collision
    geometry."""
    from example_robot_data.robots_loader import PandaLoader

    if robot.config.loader != "panda":
        raise SystemExit("bench_peers.py: only the Panda is set up for the peers")
    text = Path(PandaLoader().df_path).read_text(encoding="utf-8")
    for name, pos in zip(robot.config.lock_joints, robot.config.lock_positions, strict=True):
        m = re.search(rf'<joint name="{name}" type="prismatic">(.*?)</joint>', text, re.S)
        if m is None:
            raise SystemExit(f"bench_peers.py: no prismatic joint {name} in the URDF")
        body = m.group(1)
        ox, oy, oz = map(float, re.search(r'<origin[^>]*xyz="([^"]+)"', body).group(1).split())
        ax = list(map(float, re.search(r'<axis xyz="([^"]+)"', body).group(1).split()))
        rpy = re.search(r'<origin[^>]*rpy="([^"]+)"', body)
        parent = re.search(r'<parent link="([^"]+)"', body).group(1)
        child = re.search(r'<child link="([^"]+)"', body).group(1)
        xyz = f"{ox + pos * ax[0]} {oy + pos * ax[1]} {oz + pos * ax[2]}"
        fixed = (
            f'<joint name="{name}" type="fixed"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin rpy="{rpy.group(1) if rpy else "0 0 0"}" '
            f'xyz="{xyz}"/></joint>'
        )
        text = text.replace(m.group(0), fixed)
    # geometry is not needed for the dynamics and its package:// meshes would not resolve
    text = re.sub(r"<(visual|collision)>.*?</\1>", "", text, flags=re.S)
    out.write_text(text, encoding="utf-8")
    return out


def _ours(robot, traj, states, warmup: int) -> dict:
    """Median/p99 of our native step (default and unconstrained_first) on the states."""
    import numpy as np

    from dq_taskspace.control.controller import TaskSpaceController
    from dq_taskspace.laws import make_law
    from dq_taskspace.native import native_controller
    from dq_taskspace.qp.torque_qp import TorqueQP

    def timed(unconstrained_first: bool) -> dict:
        nat = native_controller(
            TaskSpaceController(
                robot,
                make_law("dq", robot.config.kp, robot.config.kd),
                traj,
                TorqueQP(robot, unconstrained_first=unconstrained_first),
            )
        )
        step = nat.step_raw
        ts, qs, vs = states
        ns = np.empty(len(ts), dtype=np.int64)
        perf = time.perf_counter_ns
        for i in range(len(ts)):
            t, q, v = float(ts[i]), qs[i], vs[i]
            a = perf()
            step(t, q, v)
            ns[i] = perf() - a
        us = ns[warmup:] / 1e3
        return {"median": float(np.median(us)), "p99": float(np.percentile(us, 99))}

    return {"native_step_us": timed(False), "native_unconstrained_first_step_us": timed(True)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--warmup", type=int, default=300)
    ap.add_argument("--json", default=None, help="write the figures here")
    args = ap.parse_args()
    for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
        os.environ.setdefault(k, "1")

    import numpy as np

    from dq_taskspace.geometry.dualquat import dq_to_se3
    from dq_taskspace.jobs.track import TrackSpec, run_track
    from dq_taskspace.native import native_available, unavailable_reason
    from dq_taskspace.reference.trajectory import make_trajectory
    from dq_taskspace.robot.model import load_robot

    if not native_available():
        raise SystemExit(f"bench_peers.py: no native module: {unavailable_reason()}")
    peer_py = _peer_python()
    robot = load_robot("panda")
    x0 = robot.state(robot.q_home, np.zeros(robot.nv)).x
    traj = make_trajectory("circle", x0)
    total = args.warmup + args.steps
    dt = 1e-3
    # our closed loop gives the states our step is timed on
    res = run_track(TrackSpec(duration=total * dt, backend="native"), robot=robot, swept=False)
    states = (res.log.t[:total], res.log.q[:total], res.log.v[:total])
    targets = [dq_to_se3(traj(i * dt).x_d).homogeneous.tolist() for i in range(total)]
    before = _ours(robot, traj, states, args.warmup)
    with tempfile.TemporaryDirectory() as tmp:
        urdf = _fixed_finger_urdf(robot, Path(tmp) / "panda_fixed_fingers.urdf")
        a = {
            "urdf": str(urdf),
            "frame": robot.config.ee_frame,
            "q0": robot.q_home.tolist(),
            "dt": dt,
            "warmup": args.warmup,
            "steps": args.steps,
            "targets": targets,
        }
        (Path(tmp) / "args.json").write_text(json.dumps(a), encoding="utf-8")
        proc = subprocess.run(
            [str(peer_py), str(REPO / "scripts" / "_peer_steps.py"),
             str(Path(tmp) / "args.json"), str(Path(tmp) / "out.json")],
            env=dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1"),
            capture_output=True, text=True, check=False,
        )  # fmt: skip
        if proc.returncode != 0:
            sys.stderr.write(proc.stderr)
            raise SystemExit("bench_peers.py: the peer measurement failed")
        peers = json.loads((Path(tmp) / "out.json").read_text(encoding="utf-8"))
    after = _ours(robot, traj, states, args.warmup)
    ours = {
        k: max(before[k], after[k], key=lambda s: s["median"]) for k in before
    }  # the slower run
    placo_us = peers["placo"]["step_us"]["median"]
    pink_us = peers["pink"]["step_us"]["median"]
    nat_us = ours["native_step_us"]["median"]
    first_us = ours["native_unconstrained_first_step_us"]["median"]
    out = {
        "ours": ours,
        "ours_before_peers": before,
        "ours_after_peers": after,
        "placo": peers["placo"],
        "pink": peers["pink"],
        "ratio_native_over_placo": nat_us / placo_us,
        "ratio_native_over_pink": nat_us / pink_us,
        "ratio_unconstrained_first_over_placo": first_us / placo_us,
        "ratio_unconstrained_first_over_pink": first_us / pink_us,
        "steps": args.steps,
        "warmup": args.warmup,
    }
    rows = [
        ("dq-taskspace native step (OSQP every step)", ours["native_step_us"]),
        ("dq-taskspace native step (the default: OSQP when a limit is active)",
         ours["native_unconstrained_first_step_us"]),
        (f"PlaCo {peers['placo']['version']} DynamicsSolver step", peers["placo"]["step_us"]),
        (f"Pink {peers['pink']['version']} solve_ik (DAQP) step", peers["pink"]["step_us"]),
    ]  # fmt: skip
    w = max(len(r[0]) for r in rows)
    for name, s in rows:
        print(f"{name:<{w}}  {s['median']:7.1f} µs median  {s['p99']:8.1f} µs p99")
    print(f"native / PlaCo {out['ratio_native_over_placo']:.2f}   native / Pink "
          f"{out['ratio_native_over_pink']:.2f}   unconstrained_first / PlaCo "
          f"{out['ratio_unconstrained_first_over_placo']:.2f}   / Pink "
          f"{out['ratio_unconstrained_first_over_pink']:.2f}")  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
