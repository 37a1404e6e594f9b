"""Control-step benchmark: State, law, torque QP, whole step; native OSQP vs qpsolvers per call.

Runs the closed loop (circle tracking on the chosen robot, the plant integrated with ABA
outside the timed region) and times, for every control step, with ``time.perf_counter_ns``:

* ``state``      ``Robot.state(q, v)`` (one computeAllTerms + updateFramePlacements + frames);
* ``law``        reference ``trajectory(t)`` + ``law.compute`` (the dq law by default);
* ``qp``         ``TorqueQP.solve``: problem data, OSQP ``update`` + warm-started ``solve``,
                 exact active-set refinement, checks;
* ``osqp``       the OSQP ``update`` + ``solve`` part alone (``QPResult.solve_time_s``);
* ``step``       the whole control step, State + law + QP;
* ``qpsolvers``  the same QP of every recorded step solved by
                 ``qpsolvers.solve_qp(..., solver="osqp")``, one call each (set-up every call).

Reports median and p99 in µs and the speed-up of the native path. Thread pools are pinned to
one thread (``OPENBLAS_NUM_THREADS=1``, ``OMP_NUM_THREADS=1``) before numpy is imported when
this file runs as a script; callers importing :func:`run_bench` should do the same at start-up.

    .venv/bin/python scripts/bench_step.py --robot panda --steps 5000 [--json out.json]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import argparse
import json
import platform
import sys
import time
import warnings
from typing import Any

import numpy as np
import pinocchio as pin

from dq_taskspace.errors import InvalidInput
from dq_taskspace.qp import OSQP_SETTINGS, TorqueQP
from dq_taskspace.robot import load_robot

__all__ = ["main", "run_bench"]


class _PDLaw:
    """Stand-in law used only if dq_taskspace.laws cannot be imported (reported as such)."""

    name = "pd-fallback"

    def __init__(self, kp, kd) -> None:
        self.kp = np.asarray(kp, float)
        self.kd = np.asarray(kd, float)

    def compute(self, x, twist, ref):
        from dq_taskspace import dualquat as dq

        e = dq.dq_log(dq.dq_error(ref.x_d, x))

        class Out:
            accel = -2.0 * self.kp * e - self.kd * (twist - ref.twist_d)

        return Out()


def _stats(ns: np.ndarray) -> dict[str, float]:
    us = ns / 1e3
    return {
        "median_us": float(np.median(us)),
        "p99_us": float(np.percentile(us, 99)),
        "mean_us": float(np.mean(us)),
        "max_us": float(np.max(us)),
    }


def run_bench(
    robot: str = "panda",
    *,
    steps: int = 5000,
    law: str = "dq",
    warmup: int = 500,
    qpsolvers_steps: int | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """Run the benchmark and return the figures (µs) as a JSON-ready dict.

    Args:
        robot: robot name or TOML path.
        steps: timed control steps (>= 1; use >= 5000 for stable p99).
        law: law name for ``dq_taskspace.laws.make_law``.
        warmup: untimed steps first (caches, OSQP warm start).
        qpsolvers_steps: how many of the recorded steps to re-solve through qpsolvers
            (default: all ``steps``).
        seed: seed of the small initial velocity perturbation.
    """
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
        raise InvalidInput(
            f"steps must be an integer >= 1, got {steps!r}", name="steps", value=steps
        )
    if isinstance(warmup, bool) or not isinstance(warmup, int) or warmup < 0:
        raise InvalidInput(
            f"warmup must be an integer >= 0, got {warmup!r}", name="warmup", value=warmup
        )
    n_qps = steps if qpsolvers_steps is None else int(qpsolvers_steps)
    if n_qps < 0 or n_qps > steps:
        raise InvalidInput(
            f"qpsolvers_steps must be in [0, steps], got {qpsolvers_steps!r}",
            name="qpsolvers_steps",
            value=qpsolvers_steps,
        )
    import qpsolvers

    from dq_taskspace.trajectory import make_trajectory

    r = load_robot(robot)
    law_note = law
    try:
        from dq_taskspace.laws import make_law

        ctrl_law = make_law(law, r.config.kp, r.config.kd)
    except ImportError as e:  # the laws package not there yet
        ctrl_law = _PDLaw(r.config.kp, r.config.kd)
        law_note = f"pd-fallback (dq_taskspace.laws unavailable: {e})"
    dt = 1e-3
    qp = TorqueQP(r, dt=dt)
    x0 = r.ee_pose(r.q_home)
    traj = make_trajectory("circle", x0, radius=0.1, period=4.0, tilt=0.3)
    model = r.model
    data = model.createData()
    rng = np.random.default_rng(seed)
    q = r.q_home.copy()
    v = 0.01 * rng.standard_normal(r.nv)
    total = warmup + steps
    t_state = np.zeros(steps, dtype=np.int64)
    t_law = np.zeros(steps, dtype=np.int64)
    t_qp = np.zeros(steps, dtype=np.int64)
    t_osqp = np.zeros(steps)
    iters = np.zeros(steps, dtype=np.int64)
    fallbacks = 0
    recorded: list[tuple[Any, np.ndarray]] = []
    perf = time.perf_counter_ns
    x_prev = None
    for k in range(total):
        t = k * dt
        a0 = perf()
        s = r.state(q, v)
        a1 = perf()
        x = s.x
        if x_prev is not None and float(x[:4] @ x_prev[:4]) < 0.0:
            x = -x
        x_prev = x
        out = ctrl_law.compute(x, s.twist, traj(t))
        a2 = perf()
        res = qp.solve(s, out.accel)
        a3 = perf()
        if k >= warmup:
            i = k - warmup
            t_state[i] = a1 - a0
            t_law[i] = a2 - a1
            t_qp[i] = a3 - a2
            t_osqp[i] = res.solve_time_s * 1e9
            iters[i] = res.iterations
            fallbacks += int(res.fallback)
            if i < n_qps:
                recorded.append((s, np.array(out.accel, dtype=float)))
        # the plant (not timed)
        a = pin.aba(model, data, q, v, res.tau)
        v = v + dt * a
        q = pin.integrate(model, q, dt * v)

    # the same QPs through qpsolvers, one set-up per call
    t_qps = np.zeros(len(recorded), dtype=np.int64)
    agree = agree_task = 0.0
    opts = {k: OSQP_SETTINGS[k] for k in ("eps_abs", "eps_rel", "max_iter", "polishing")}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i, (s, acc) in enumerate(recorded):
            pr = qp.problem(s, acc)
            G = np.vstack((pr.M, -pr.M))
            h = np.concatenate((pr.tau_hi, -pr.tau_lo))
            b0 = perf()
            xq = qpsolvers.solve_qp(
                pr.P, pr.p, G, h, lb=pr.qdd_lo, ub=pr.qdd_hi, solver="osqp", **opts
            )
            t_qps[i] = perf() - b0
            if xq is not None and i % 50 == 0:
                ref = qp.solve(s, acc).qdd  # solution check only (re-solve, untimed)
                agree = max(agree, float(np.abs(xq - ref).max() / (1 + np.abs(ref).max())))
                ja, jb = s.J @ xq, s.J @ ref  # task-space accelerations
                agree_task = max(agree_task, float(np.abs(ja - jb).max() / (1 + np.abs(jb).max())))

    step = t_state + t_law + t_qp
    result: dict[str, Any] = {
        "robot": r.name,
        "nv": r.nv,
        "law": law_note,
        "steps": steps,
        "warmup": warmup,
        "control_period_s": dt,
        "state": _stats(t_state),
        "law_and_reference": _stats(t_law),
        "qp": _stats(t_qp),
        "osqp_update_solve": _stats(t_osqp),
        "step": _stats(step),
        "qpsolvers_osqp_per_call": _stats(t_qps) if len(t_qps) else None,
        "qp_iterations_median": float(np.median(iters)),
        "qp_fallbacks": fallbacks,
        "qpsolvers_steps": len(t_qps),
        "qpsolvers_max_rel_diff_qdd": agree,
        "qpsolvers_max_rel_diff_task_accel": agree_task,
        "environment": {
            "python": platform.python_version(),
            "machine": platform.machine(),
            "cpu_count": os.cpu_count(),
            "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS"),
            "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS"),
        },
    }
    if len(t_qps):
        med_qps = result["qpsolvers_osqp_per_call"]["median_us"]
        result["speedup_native_qp_vs_qpsolvers"] = med_qps / result["qp"]["median_us"]
        result["speedup_osqp_update_solve_vs_qpsolvers"] = (
            med_qps / result["osqp_update_solve"]["median_us"]
        )
    result["targets"] = {
        "step_median_le_100us": result["step"]["median_us"] <= 100.0,
        "native_ge_10x_qpsolvers": bool(
            len(t_qps) and result["speedup_native_qp_vs_qpsolvers"] >= 10.0
        ),
    }
    return result


def _print(res: dict[str, Any]) -> None:
    print(
        f"robot {res['robot']} (nv={res['nv']}), law {res['law']}, {res['steps']} steps "
        f"after {res['warmup']} warm-up, QP fallbacks {res['qp_fallbacks']}, "
        f"median OSQP iterations {res['qp_iterations_median']:.0f}"
    )
    print(f"{'':28s}{'median µs':>12s}{'p99 µs':>12s}")
    rows = [
        ("State", "state"),
        ("reference + law", "law_and_reference"),
        ("TorqueQP.solve", "qp"),
        ("  of which OSQP update+solve", "osqp_update_solve"),
        ("whole control step", "step"),
        ("qpsolvers.solve_qp osqp", "qpsolvers_osqp_per_call"),
    ]
    for label, key in rows:
        s = res.get(key)
        if s:
            print(f"{label:28s}{s['median_us']:12.1f}{s['p99_us']:12.1f}")
    if "speedup_native_qp_vs_qpsolvers" in res:
        print(
            f"native TorqueQP.solve vs qpsolvers per call: "
            f"{res['speedup_native_qp_vs_qpsolvers']:.1f}x "
            f"(OSQP update+solve alone: {res['speedup_osqp_update_solve_vs_qpsolvers']:.1f}x); "
            f"max rel. difference of solutions: q̈ {res['qpsolvers_max_rel_diff_qdd']:.1e}, "
            f"J q̈ {res['qpsolvers_max_rel_diff_task_accel']:.1e} (per-call OSQP stops at its "
            f"eps without the exact refinement)"
        )
    print("targets:", ", ".join(f"{k}={v}" for k, v in res["targets"].items()))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--robot", default="panda")
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--warmup", type=int, default=500)
    p.add_argument("--law", default="dq")
    p.add_argument("--qpsolvers-steps", type=int, default=None)
    p.add_argument("--json", default=None, help="write the figures as JSON ('-' = stdout)")
    a = p.parse_args(argv)
    try:
        res = run_bench(
            a.robot, steps=a.steps, law=a.law, warmup=a.warmup, qpsolvers_steps=a.qpsolvers_steps
        )
    except InvalidInput as e:
        print(f"bench_step: {e}", file=sys.stderr)
        return 2
    if a.json == "-":
        json.dump(res, sys.stdout, indent=2)
        print()
    else:
        _print(res)
        if a.json:
            with open(a.json, "w", encoding="utf-8") as f:
                json.dump(res, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
