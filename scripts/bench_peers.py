"""Our control step beside PlaCo's on the same states, and Pink's, measured in one run.

    .venv/bin/python scripts/bench_peers.py [--steps 3000] [--warmup 300] [--json FILE]

- **PlaCo** (Rhoban, ``pip install placo``): ``DynamicsSolver``, a C++ task-space inverse
  dynamics QP on Pinocchio with torque, joint and velocity limits, configured like ours as far
  as its API allows (``scripts/_peer_steps.py``): the same frame, kp 100 / kd 20 on its
  position and orientation parts with the reference's velocity and acceleration fed forward,
  task weight 1, a joints task toward home with our posture weight (1e-5) and posture kp/kd
  (100 / 20), ``torque_cost`` our torque weight (1e-7), 1 kHz. What cannot be matched: its
  frame task's error is the world-frame position error and orientation log, not our
  dual-quaternion body-frame law; it has no joint-acceleration (braking) rows like our
  JointLimits (its joint limits are its own formulation); its QP solver is its own (eiquadprog).
  A step is ``update_kinematics`` + ``solve(False)`` after its state is set to the set's row.
- **Pink** (``pip install pin-pink``): differential inverse kinematics with DAQP, on its own
  closed loop (a kinematic controller: no state set applies), for scale.

The three state sets are ``dq-taskspace bench``'s (``jobs.bench.state_sets``): the default
circle's closed loop (ours), the same states perturbed, and random states inside the limits
with bounds active; the share of steps with a bound active (our QP's closed form infeasible)
is printed for each. Ours is the jobs' native step (the closed form, else the dense active set,
else OSQP) on each set from a reset, timed before and after the peers (the slower median of the
two is reported: the machine is shared); the 1-minute load average is printed.

PlaCo pins an older Pinocchio than ours, so the peers run in a side venv of their own,
``.venv-peers`` (created here on first use with ``pip install placo pin-pink daqp``; nothing
else is downloaded). The Panda's fingers are fixed open in the peers' URDF (the finger joints
made fixed at 0.04 m, as our ``robots/panda.toml`` locks them).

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
from pathlib import Path

import numpy as np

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


def _ours(robot, sets: dict, warmup: int) -> dict:
    """Median/p99 [µs] of the jobs' native step on each state set, with its bound-active share."""
    from dq_taskspace.jobs.bench import timed_native_steps
    from dq_taskspace.jobs.loop import LoopSpec, build_loop
    from dq_taskspace.native import native_controller

    out = {}
    for name, st in sets.items():
        # the torque-rate rows (the default) only where the rows form a trajectory: their bound
        # is the previous step's torque (PlaCo has no such rows)
        rate = name == "closed_loop"
        spec = LoopSpec(robot="panda", law="dq", backend="python", torque_rate=rate)
        loop = build_loop(spec, robot=robot)
        r = timed_native_steps(native_controller(loop.controller, unconstrained_first=True), st)
        us = r["ns"][warmup:] / 1e3
        out[name] = {
            "median": float(np.median(us)),
            "p99": float(np.percentile(us, 99)),
            "bound_active_share": float(np.mean(r["bound_active"][warmup:])),
            "osqp_share": float(np.mean(r["iterations"][warmup:] > 0)),
        }
    return out


def _reference(traj, ts) -> dict:
    """The reference per step as PlaCo takes it: the base-frame pose T (4 × 4) and the world-frame
    velocity v and acceleration a of the frame's origin, angular velocity w and acceleration dw
    (from the body twist [ω; v] and its derivative: R v, R (v̇ + ω × v), R ω, R ω̇)."""
    from dq_taskspace.geometry.dualquat import dq_to_se3

    out: dict[str, list] = {"T": [], "v": [], "a": [], "w": [], "dw": []}
    for t in ts:
        ref = traj(float(t))
        T = dq_to_se3(ref.x_d)
        R = T.rotation
        w, v = ref.twist_d[:3], ref.twist_d[3:]
        dw, dv = ref.dtwist_d[:3], ref.dtwist_d[3:]
        out["T"].append(T.homogeneous.tolist())
        out["v"].append((R @ v).tolist())
        out["a"].append((R @ (dv + np.cross(w, v))).tolist())
        out["w"].append((R @ w).tolist())
        out["dw"].append((R @ dw).tolist())
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--warmup", type=int, default=300)
    ap.add_argument("--json", default=None, help="write the figures here")
    args = ap.parse_args()
    for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
        os.environ.setdefault(k, "1")

    from dq_taskspace.jobs.bench import state_sets
    from dq_taskspace.jobs.loop import LoopSpec, build_loop
    from dq_taskspace.native import native_available, unavailable_reason
    from dq_taskspace.robot.model import load_robot

    if not native_available():
        raise SystemExit(f"bench_peers.py: no native module: {unavailable_reason()}")
    peer_py = _peer_python()
    robot = load_robot("panda")
    total = args.warmup + args.steps
    # our closed loop on bench's circle gives the states (as dq-taskspace bench)
    loop = build_loop(LoopSpec(robot="panda", law="dq", backend="native"), robot=robot)
    log = loop.run(total * loop.simulator.dt)
    ts = log.t[:total]
    sets = state_sets(robot, ts, log.q[:total], log.v[:total])
    before = _ours(robot, sets, args.warmup)
    c, qp = robot.config, loop.qp
    with tempfile.TemporaryDirectory() as tmp:
        urdf = _fixed_finger_urdf(robot, Path(tmp) / "panda_fixed_fingers.urdf")
        a = {
            "urdf": str(urdf),
            "frame": c.ee_frame,
            "joints": list(robot.model.names[1:]),
            "q0": robot.q_home.tolist(),
            "dt": loop.simulator.dt,
            "warmup": args.warmup,
            "gains": {
                "kp": list(c.kp),
                "kd": list(c.kd),
                "task_weight": [float(w) for w in qp.task_weight],
                "posture_weight": qp.w_posture,
                "posture_kp": qp.posture_kp,
                "posture_kd": qp.posture_kd,
                "torque_weight": qp.w_tau,
            },
            "reference": _reference(loop.trajectory, ts),
            "sets": {k: {"q": st[1].tolist(), "v": st[2].tolist()} for k, st in sets.items()},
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
    after = _ours(robot, sets, args.warmup)
    ours = {k: max(before[k], after[k], key=lambda s: s["median"]) for k in before}
    placo = peers["placo"]
    out = {
        "ours": ours,
        "ours_before_peers": before,
        "ours_after_peers": after,
        "placo": placo,
        "pink": peers["pink"],
        "ratio_ours_over_placo_median": {
            k: ours[k]["median"] / placo["sets"][k]["median"] for k in ours
        },
        "ratio_ours_over_placo_p99": {k: ours[k]["p99"] / placo["sets"][k]["p99"] for k in ours},
        "steps": args.steps,
        "warmup": args.warmup,
        "load_average_1min": os.getloadavg()[0],
    }
    _print(out)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return 0


def _print(out: dict) -> None:
    placo, ours = out["placo"], out["ours"]
    print(f"state set              bound active  ours median / p99 [µs]   PlaCo {placo['version']}"
          f" median / p99 [µs]   ours/PlaCo median  p99")  # fmt: skip
    for k, o in ours.items():
        p = placo["sets"][k]
        print(f"{k:<22} {100 * o['bound_active_share']:10.0f} %  {o['median']:9.1f} / "
              f"{o['p99']:7.1f}            {p['median']:9.1f} / {p['p99']:7.1f}"
              f"               {out['ratio_ours_over_placo_median'][k]:5.2f}  "
              f"{out['ratio_ours_over_placo_p99'][k]:5.2f}")  # fmt: skip
    pk = out["pink"]
    print(f"Pink {pk['version']} solve_ik (DAQP), its own closed loop: "
          f"{pk['step_us']['median']:.1f} / {pk['step_us']['p99']:.1f} µs; "
          f"PlaCo's own closed loop ends "
          f"{1e3 * placo['final_position_error_m']:.2f} mm from the reference, Pink's "
          f"{1e3 * pk['final_position_error_m']:.2f} mm")  # fmt: skip
    print(f"load average (1 min) {out['load_average_1min']:.2f}, {out['steps']} steps after "
          f"{out['warmup']} warm-up steps per set")  # fmt: skip


if __name__ == "__main__":
    raise SystemExit(main())
