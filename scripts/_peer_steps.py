"""Time PlaCo's DynamicsSolver step and Pink's differential-IK step (run by bench_peers.py in
the side venv ``.venv-peers``, which has placo, pin-pink and daqp with their own Pinocchio).

    .venv-peers/bin/python scripts/_peer_steps.py ARGS.json OUT.json

ARGS.json: ``urdf`` (the Panda with its fingers fixed, written by bench_peers.py), ``frame``,
``q0`` (7), ``dt``, ``warmup``, ``steps`` and ``targets`` (N × 4 × 4 base-frame poses of the
reference, one per step). The task is ours: a frame task on the reference (position and
orientation, weight 1), a posture task toward q0 (weight 1e-3), torque and joint limits, 1 kHz.

- PlaCo: ``DynamicsSolver`` (task-space inverse dynamics QP on Pinocchio, fixed base, torque,
  joint and velocity limits on); a step is ``robot.update_kinematics()`` + ``solver.solve(True)``
  (the solve integrates the state, so the loop is closed on PlaCo's own model).
- Pink: ``solve_ik`` with DAQP (configuration and velocity limits of the model) and
  ``Configuration.integrate_inplace``; a step is both.

Wall-clock ``time.perf_counter_ns`` medians and 99th percentiles after the warm-up.
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np


def _stats(ns: list[int]) -> dict[str, float]:
    us = np.asarray(ns, dtype=float) / 1e3
    return {"median": float(np.median(us)), "p99": float(np.percentile(us, 99))}


def placo_steps(a: dict) -> dict:
    import placo

    robot = placo.RobotWrapper(a["urdf"], placo.Flags.ignore_collisions)
    names = list(robot.joint_names())
    for name, q in zip(names, a["q0"], strict=True):
        robot.set_joint(name, q)
    robot.update_kinematics()
    solver = placo.DynamicsSolver(robot)
    solver.dt = a["dt"]
    solver.mask_fbase(True)
    solver.enable_torque_limits(True)
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(True)
    targets = np.asarray(a["targets"])
    task = solver.add_frame_task(a["frame"], targets[0])
    task.configure("ee", "soft", 1.0, 1.0)
    posture = solver.add_joints_task()
    posture.set_joints(dict(zip(names, a["q0"], strict=True)))
    posture.configure("posture", "soft", 1e-3)
    perf = time.perf_counter_ns
    ns = []
    ok = 0
    for i in range(a["warmup"] + a["steps"]):
        task.T_world_frame = targets[i]
        t0 = perf()
        robot.update_kinematics()
        res = solver.solve(True)
        t1 = perf()
        if i >= a["warmup"]:
            ns.append(t1 - t0)
            ok += int(res.success)
    err = float(np.linalg.norm(robot.get_T_world_frame(a["frame"])[:3, 3] - targets[-1][:3, 3]))
    return {
        "step_us": _stats(ns),
        "success_share": ok / a["steps"],
        "final_position_error_m": err,
        "version": __import__("importlib.metadata").metadata.version("placo"),
    }


def pink_steps(a: dict) -> dict:
    import pinocchio as pin
    from pink import Configuration, solve_ik
    from pink.tasks import FrameTask, PostureTask

    model = pin.buildModelFromUrdf(a["urdf"])
    data = model.createData()
    q = np.asarray(a["q0"], dtype=float)
    conf = Configuration(model, data, q)
    ee = FrameTask(a["frame"], position_cost=1.0, orientation_cost=1.0)
    posture = PostureTask(cost=1e-3)
    posture.set_target(q.copy())
    tasks = [ee, posture]
    targets = np.asarray(a["targets"])
    dt = a["dt"]
    perf = time.perf_counter_ns
    ns = []
    for i in range(a["warmup"] + a["steps"]):
        ee.set_target(pin.SE3(targets[i][:3, :3], targets[i][:3, 3]))
        t0 = perf()
        vel = solve_ik(conf, tasks, dt, solver="daqp")
        conf.integrate_inplace(vel, dt)
        t1 = perf()
        if i >= a["warmup"]:
            ns.append(t1 - t0)
    T = conf.get_transform_frame_to_world(a["frame"])
    err = float(np.linalg.norm(T.translation - targets[-1][:3, 3]))
    import importlib.metadata as md

    return {
        "step_us": _stats(ns),
        "final_position_error_m": err,
        "version": md.version("pin-pink"),
        "pinocchio": pin.__version__,
    }


def main() -> int:
    with open(sys.argv[1], encoding="utf-8") as f:
        a = json.load(f)
    out = {"placo": placo_steps(a), "pink": pink_steps(a)}
    with open(sys.argv[2], "w", encoding="utf-8") as f:
        json.dump(out, f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
