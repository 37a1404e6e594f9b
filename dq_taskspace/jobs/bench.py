"""Performance benchmark of the control step on one robot (the job of ``dq-taskspace bench``).

Measured in one run, along a real closed-loop trajectory (the default circle), so every piece
sees the states it sees in use, with the QP's default rows (``qp_constraints``: torque limits,
joint limits and torque rate; on the perturbed and random state sets, which are not
trajectories, without the torque-rate rows, whose bound is the previous step's torque):

* ``state_us``: :meth:`Robot.state` (computeAllTerms, frame placement, Jacobian, J̇q̇);
* ``law_us``: each law's ``compute`` on those states;
* ``qp_us``: :meth:`TorqueQP.solve` (problem data, update + warm-started OSQP solve,
  refinement, checks), on its own TorqueQP so that its warm start follows the run and is not
  the solution of the same problem the whole step has just solved;
* ``osqp_update_solve_us``: the OSQP ``update`` + ``solve`` part of those solves alone
  (``QPResult.solve_time_s``), with ``qp_iterations_median`` and ``qp_fallbacks``;
* ``step_us``: the whole control step (State + reference + law + QP) of the ``backend`` as
  the jobs run it, timed as one block: ``native`` (the default when built,
  :mod:`dq_taskspace.native`: one call, OSQP only on the steps where the closed-form optimum
  violates a constraint, the dense active set before it, DESIGN.md §5) or ``python``
  (the reference path, OSQP every step);
  measured in the same run on the same states: ``python_step_us``,
  ``python_step_unconstrained_first_us``, ``native_step_us`` and
  ``native_step_osqp_every_step_us`` (the Python path's QP configuration), with
  ``speedup_native_over_python`` the ratio of the two OSQP-every-step steps;
  ``native_osqp_update_solve_us`` and ``native_qp_iterations_median`` are the OSQP part of the
  latter;
* ``naive_qpsolvers_osqp_us``: the same QP by ``qpsolvers.solve_qp(..., solver="osqp")`` per
  call (sparse conversion and OSQP set-up every call), with ``speedup_native_qp_vs_qpsolvers``
  (qpsolvers per call / ``qp_us``), ``qpsolvers_max_rel_diff_task_accel`` (how far the
  per-call solution's task acceleration ``J q̈`` is from the native one, every 50th call) and
  ``ratio_naive_over_step``: one such call over our whole step *on steps that solve the QP
  with OSQP* (``ratio_naive_over_step_divides`` names which: the native step with OSQP every
  step, or the Python path's step), not over a step that skipped OSQP;
* ``step_unconstrained_first_us``: the whole step with ``TorqueQP(unconstrained_first=True)``
  (OSQP skipped when the closed form is feasible) of the backend, with its ratio to the floor
  and the share of steps it skipped OSQP on;
* ``pinocchio_floor_us``: what Pinocchio itself costs in the step. On the native backend it is
  measured inside the compiled module (``NativeController.bench_step``): the very Pinocchio
  calls the step makes (``crba`` + ``nonLinearEffects`` + frame placement, Jacobian, velocity,
  acceleration: the fewest calls that give M, h, J and J̇q̇), on the step's own Pinocchio data,
  interleaved with the step (same model, same cache; the two in alternating order), timed in
  C++ like ``native_step_in_module_us`` (the jobs' step timed in C++ in the same calls), which
  ``ratio_step_over_floor`` divides by it. Beside it, measured the same way:
  ``pinocchio_floor_fk_crba_nle_us`` (``forwardKinematics(q, v, 0)`` + ``crba`` +
  ``nonLinearEffects`` + the same frame calls: one kinematic pass more) and
  ``pinocchio_floor_compute_all_terms_us`` (``computeAllTerms`` + the same frame calls, what
  :meth:`Robot.state` calls). On the Python backend it is ``computeAllTerms`` +
  ``updateFramePlacements`` + frame Jacobian + frame acceleration called from Python (binding
  overhead included), with ``pinocchio_floor_in_module`` False;
* ``state_sets`` (native backend): the jobs' native step (the closed form, else the dense
  active set, else OSQP) on each of :func:`state_sets`' three sets: ``closed_loop``,
  ``perturbed`` and ``random_bounds_active``, each ``{median, p99}`` [µs] with
  ``bound_active_share`` (steps whose closed form violated a row), ``osqp_share`` (steps on
  which OSQP ran: the active set did not converge) and ``fallbacks``;
  ``active_set_step_us {median, p99}`` is the random set's (bounds active: the active-set path);
* ``step_latency_histogram`` (native backend): per-step wall-time histograms of the native step
  as the jobs run it on the three sets (``closed_loop`` from the interleaved loop above, counts
  over :data:`HIST_EDGES_US`), ``perturbed_cpu`` the thread CPU time of the perturbed steps (a
  wall-time tail absent from it is preemption by other processes, not the step);
  ``perturbed_step_us {median, p99}``, ``perturbed_p99_over_median``, ``perturbed_step_cpu_us``,
  the share of perturbed steps on which OSQP ran and, to attribute the tail, the median OSQP
  iterations, the OSQP share and the bound-active share of the slowest 1 % of perturbed steps
  against the rest (``perturbed_tail``);
* ``sim_realtime_factor``: simulated seconds per wall second of a 10 s run at 1 kHz
  (``run_track`` of the backend: with ``native`` the whole closed loop is compiled), the median
  of :data:`SIM_REPEATS` runs (a native run takes about 0.1 s, short enough for a scheduler
  hiccup to halve a single sample; ``sim_realtime_factor_runs`` lists them all), and
  ``python_sim_realtime_factor`` the same run on the Python path (once after the native runs;
  with ``--backend python`` it is ``sim_realtime_factor`` itself);
  ``sim_realtime_factor_cpu`` is the median per second of process CPU time (what the run costs
  when other processes share the cores; ``load_average_1min`` says how loaded the machine was);
* ``swept_volume_s``: the swept volume of the end effector along that run (5 mm voxels).
* ``whole_arm_step_us``: the same scenario with its whole-arm rows (the table against every
  movable body's hull) and the self-collision rows, ``ratio_whole_arm_over_track`` its median
  over the track run's (target ≤ 4).
* ``scenario_step_us``: the control step of ``examples/scenarios/pick_and_place.toml`` run by
  ``run_scenario`` on the backend (its segmented reference, its table's obstacle rows on), as
  the closed loop times it (``SimLog.control_us``), and ``ratio_scenario_over_track`` its
  median over that of the last ``sim_realtime_factor`` run's control steps (the same timer, in
  the same process, right before it); None with ``sim_duration = 0``.

Timings are wall-clock ``time.perf_counter_ns`` medians and 99th percentiles after a warm-up.
BLAS and OpenMP must be single-threaded before numpy is imported: ``dq-taskspace bench``
re-executes itself with ``OPENBLAS_NUM_THREADS=1`` and ``OMP_NUM_THREADS=1`` when they are not
set (see :mod:`dq_taskspace.cli.bench`).
"""

from __future__ import annotations

import os
import time
import warnings
from typing import Any

import numpy as np

from dq_taskspace._checks import integer, number_in
from dq_taskspace.jobs.bench_report import TARGET_LABELS, bench_table  # noqa: F401 (kept importable)

__all__ = [
    "HIST_EDGES_US",
    "PERTURB_Q",
    "PERTURB_V",
    "RANDOM_MARGIN",
    "RANDOM_V",
    "SIM_REPEATS",
    "TARGETS",
    "run_bench",
    "state_sets",
    "timed_native_steps",
]

#: Runs of the closed-loop simulation behind ``sim_realtime_factor`` (the median is reported).
SIM_REPEATS = 5

#: Bin edges [µs] of the per-step latency histograms (5 a decade from 1 µs to 10 ms).
HIST_EDGES_US = [round(10 ** (k / 5), 3) for k in range(21)]
#: The perturbation of the closed loop's states for the latency tail [rad, rad/s].
PERTURB_Q, PERTURB_V = 0.01, 0.1
#: The random states with bounds active: margin inside the joint limits [rad], v's scale [rad/s].
RANDOM_MARGIN, RANDOM_V = 0.1, 0.5

#: Targets on the 2-core development machine (issue 7).
TARGETS = {
    "step_us.median": ("<=", 100.0),
    "ratio_naive_over_step": (">=", 20.0),
    "ratio_step_over_floor": ("<=", 1.3),  # issue 22: against the in-module floor
    "ratio_scenario_over_track": ("<=", 3.0),
    "ratio_whole_arm_over_track": ("<=", 4.0),
    "sim_realtime_factor": (">=", 100.0),
    "mujoco_realtime_factor": (">=", 20.0),
    "swept_volume_s": ("<=", 1.0),
}


def _stats(ns: np.ndarray) -> dict[str, float]:
    us = np.asarray(ns, dtype=float) / 1e3
    return {"median": float(np.median(us)), "p99": float(np.percentile(us, 99))}


def _us_stats(us: np.ndarray) -> dict[str, float]:
    """Median and 99th percentile of timings already in µs (NaN rows dropped)."""
    us = us[np.isfinite(us)]
    return {"median": float(np.median(us)), "p99": float(np.percentile(us, 99))}


def _scenario_step(robot: Any, backend: str) -> dict[str, float] | None:
    """The control step of the pick-and-place example scenario on ``backend`` [µs] (None when
    the source tree's ``examples/`` is not there, e.g. an installed wheel, or ``robot`` is not
    the scenario's Panda)."""
    from pathlib import Path

    from dq_taskspace.jobs.run import load_scenario, run_scenario

    path = Path(__file__).resolve().parents[2] / "examples" / "scenarios" / "pick_and_place.toml"
    if not path.is_file():
        return None
    spec = load_scenario(path)
    if robot.name != spec.robot:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_scenario(spec, robot=robot, swept=False, backend=backend)
    return _us_stats(res.track.log.control_us)


def mujoco_realtime_factor(robot: Any, duration: float, repeats: int = 5) -> float | None:
    """Simulated over wall time of ``track --plant mujoco`` (the native step driving the MuJoCo
    plant, friction compensated, ``duration`` s of the default circle, no post-run clearance:
    as ``sim_realtime_factor``), median of ``repeats`` runs; None without MuJoCo or native."""
    from dq_taskspace.jobs.track import TrackSpec, run_track
    from dq_taskspace.native import native_available
    from dq_taskspace.sim.plant import PlantSpec, PlantUnavailable

    if not native_available():
        return None
    spec = TrackSpec(robot=robot.name, duration=duration, backend="native",
                     plant=PlantSpec("mujoco"), friction_compensation=True)  # fmt: skip
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        try:
            run_track(spec, robot=robot, swept=False, clearance=False)
        except PlantUnavailable:
            return None
        runs.append(duration / (time.perf_counter() - t0))
    return float(np.median(runs))


def _whole_arm_step(robot: Any, backend: str, track_us: Any) -> dict[str, Any] | None:
    """``whole_arm_step_us``: the control step of pick_and_place with the whole-arm rows (its
    table against every movable body) and the self-collision rows [µs], and
    ``ratio_whole_arm_over_track`` its median over the track run's (None as
    :func:`_scenario_step`, or when the robot has no collision meshes)."""
    from dataclasses import replace
    from pathlib import Path

    from dq_taskspace.jobs.run import load_scenario, run_scenario

    path = Path(__file__).resolve().parents[2] / "examples" / "scenarios" / "pick_and_place.toml"
    if not path.is_file() or track_us is None:
        return None
    spec = replace(load_scenario(path), self_collision=True)
    if robot.name != spec.robot or robot.collision_model.ngeoms == 0:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_scenario(spec, robot=robot, swept=False, backend=backend)
    us = _us_stats(res.track.log.control_us)
    return {
        "whole_arm_step_us": us,
        "ratio_whole_arm_over_track": us["median"] / track_us["median"],
    }


def state_sets(robot: Any, ts: np.ndarray, qs: np.ndarray, vs: np.ndarray,
               seed: int = 0) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:  # fmt: skip
    """The three state sets the step is timed on, each ``(t [s], q [rad], v [rad/s])`` with one
    row per step, from the closed loop's rows ``ts, qs, vs``: ``closed_loop`` (those rows),
    ``perturbed`` (q + N(0, PERTURB_Q²), v + N(0, PERTURB_V²), ``seed``) and
    ``random_bounds_active`` (``robot.random_configuration(margin=RANDOM_MARGIN)``, v ~
    N(0, RANDOM_V²), ``seed`` + 1, at the same times: far from the reference, the torque and
    joint-limit rows bind on most of them). ``scripts/bench_peers.py`` times its peers on the
    same sets."""
    rng = np.random.default_rng(seed)
    pq = qs + rng.normal(scale=PERTURB_Q, size=qs.shape)
    pv = vs + rng.normal(scale=PERTURB_V, size=vs.shape)
    rng = np.random.default_rng(seed + 1)
    rq = np.array([robot.random_configuration(rng, margin=RANDOM_MARGIN) for _ in ts])
    rv = rng.normal(scale=RANDOM_V, size=vs.shape)
    return {"closed_loop": (ts, qs, vs), "perturbed": (ts, pq, pv),
            "random_bounds_active": (ts, rq, rv)}  # fmt: skip


def timed_native_steps(nat: Any, states: tuple[np.ndarray, np.ndarray, np.ndarray]
                       ) -> dict[str, np.ndarray]:  # fmt: skip
    """The native controller ``nat`` stepped over ``states`` (from its reset): per step the wall
    time and the thread's CPU time [ns] of ``step_raw``, OSQP's iterations, whether a bound was
    active (the closed form not feasible: not skipped) and whether it fell back."""
    ts, qs, vs = states
    perf, cpu = time.perf_counter_ns, time.thread_time_ns
    total = len(ts)
    out = {k: np.empty(total, dtype=np.int64) for k in ("ns", "cpu_ns", "iterations")}
    bound = np.empty(total, dtype=bool)
    fb = np.empty(total, dtype=bool)
    nat.reset()
    step = nat.step_raw
    skipped = nat.skipped_count
    for i in range(total):
        t, q, v = float(ts[i]), qs[i], vs[i]
        c0 = cpu()
        a = perf()
        step(t, q, v)
        out["ns"][i] = perf() - a
        out["cpu_ns"][i] = cpu() - c0
        out["iterations"][i] = nat.iterations
        now = nat.skipped_count
        bound[i], skipped = now == skipped, now
        fb[i] = nat.last_fallback
    return {**out, "bound_active": bound, "fallback": fb}


def run_bench(
    robot_name: str = "panda",
    *,
    steps: int = 5000,
    warmup: int = 500,
    naive_steps: int = 1000,
    sim_duration: float = 10.0,
    backend: str | None = None,
) -> dict[str, Any]:
    """Run the benchmark on ``robot_name`` (any robot of ``robots/`` or a TOML path) and return
    its figures (the JSON of ``dq-taskspace bench``). ``sim_duration = 0`` skips the real-time
    factor and swept-volume runs (their fields are then None). ``backend``: ``native`` (None:
    the default, the Python path with a warning when the module is missing) or ``python``."""
    steps = integer(steps, "steps", 1)
    warmup = integer(warmup, "warmup", 0)
    naive_steps = integer(naive_steps, "naive_steps", 1)
    sim_duration = number_in(sim_duration, "sim_duration", 0.0)
    from dq_taskspace.jobs.loop import LoopSpec, build_loop
    from dq_taskspace.native import native_controller, resolve_backend
    from dq_taskspace.robot.model import load_robot

    backend = resolve_backend(backend)
    robot = load_robot(robot_name)
    # the closed loop of the dq law on the default circle: its run gives the (q, v) samples
    # every piece is timed on, its reference and QP are the timed step's
    loop = build_loop(LoopSpec(robot=str(robot_name), law="dq", backend=backend), robot=robot)
    total = warmup + steps
    log = loop.run(total * loop.simulator.dt)
    states = (log.t[:total], log.q[:total], log.v[:total])
    sl = slice(warmup, total)
    py = _python_pieces(robot, loop, states, warmup)
    # the timed step's constraint rows (the torque-rate rows are on by default)
    cons = [type(c).__name__ for c in loop.controller.qp.constraints if c.n_rows]
    out: dict[str, Any] = {"robot": robot.name, "backend": backend, "qp_constraints": cons,
                           "steps": steps, "warmup": warmup, **py.pop("figures")}  # fmt: skip
    nat_out: dict[str, Any] = {}
    if backend == "native":

        def twin(first: bool, rate: bool = True):  # each on its own QP: its own warm start
            spec = LoopSpec(robot=str(robot_name), law="dq", backend="python", torque_rate=rate)
            py_loop = build_loop(spec, robot=robot)
            return native_controller(py_loop.controller, unconstrained_first=first)

        nat_out = _native_figures(twin, robot, states, warmup, py["python_step_median"])
    step = nat_out.get("native_step_us", out["python_step_us"])
    naive, agree = _naive(robot, loop, states, warmup, naive_steps)
    naive_s = _stats(naive)
    floor = nat_out.get("pinocchio_floor_us", py["floor"])
    step_in = nat_out.get("native_step_in_module_us", step)
    # the ratio of one qpsolvers call to our step on the steps it solves the same QP with
    # OSQP (the Python path's, or the native one with OSQP every step)
    solving = nat_out.get("native_step_osqp_every_step_us", out["python_step_us"])
    first = py["first"] if not nat_out else nat_out.pop("first_ns")
    out.update({
        **nat_out,
        "step_us": step,
        "naive_qpsolvers_osqp_us": naive_s,
        "naive_steps": int(naive.size),
        "speedup_native_qp_vs_qpsolvers": naive_s["median"] / out["qp_us"]["median"],
        "qpsolvers_max_rel_diff_task_accel": agree,
        "step_unconstrained_first_us": _stats(first[sl]),
        "unconstrained_first_skipped": nat_out.get("unconstrained_first_skipped",
                                                   py["first_skipped"]),
        "ratio_step_unconstrained_first_over_floor": float(np.median(first[sl]) / 1e3)
        / floor["median"],
        "pinocchio_floor_us": floor,
        "pinocchio_floor_in_module": bool(nat_out),
        "ratio_naive_over_step": naive_s["median"] / solving["median"],
        "ratio_naive_over_step_divides": "native_step_osqp_every_step_us" if nat_out
        else "python_step_us",
        "ratio_step_over_floor": step_in["median"] / floor["median"],
        **_sim_figures(robot, robot_name, backend, sim_duration),
        "load_average_1min": os.getloadavg()[0],
        "blas_threads": {k: os.environ.get(k) for k in ("OPENBLAS_NUM_THREADS",
                                                          "OMP_NUM_THREADS")},
    })  # fmt: skip
    for k in NATIVE_KEYS:
        out.setdefault(k, None)
    out["targets"] = {
        key: {"target": f"{op} {val:g}", "met": _met(out, key, op, val)}
        for key, (op, val) in TARGETS.items()
    }
    return out


#: The native backend's fields (None on the Python backend).
NATIVE_KEYS = (
    "native_step_us", "native_step_osqp_every_step_us", "speedup_native_over_python",
    "native_osqp_update_solve_us", "native_qp_iterations_median",
    "pinocchio_floor_compute_all_terms_us", "pinocchio_floor_fk_crba_nle_us",
    "native_step_in_module_us", "step_latency_histogram", "perturbed_step_us",
    "active_set_step_us", "state_sets",
)  # fmt: skip


def _python_pieces(robot: Any, loop: Any, states: tuple, warmup: int) -> dict[str, Any]:
    """The Python path's pieces and whole step on the closed loop's ``states`` (see the module
    doc), and the Pinocchio floor called from Python (the floor of the Python backend)."""
    import pinocchio as pin

    from dq_taskspace.laws import ARM_LAWS, make_law
    from dq_taskspace.qp.torque_qp import TorqueQP

    ts, qs, vs = states
    traj, qp = loop.trajectory, loop.qp
    laws = {name: make_law(name, robot.config.kp, robot.config.kd) for name in ARM_LAWS}
    qp_piece = TorqueQP(robot)  # the QP timed alone: its own warm-start sequence
    qp_first = TorqueQP(robot, unconstrained_first=True)  # the option that skips OSQP
    total = len(ts)
    perf = time.perf_counter_ns
    n = {k: np.empty(total, dtype=np.int64) for k in ("state", "qp", "step", "floor", "osqp",
                                                        "first", "iters")}  # fmt: skip
    n_law = {k: np.empty(total, dtype=np.int64) for k in laws}
    fallbacks = 0
    model, fid = robot.model, robot.frame_id
    fdata = model.createData()
    for x in (qp, qp_piece, qp_first, *laws.values()):
        x.reset()
    dq_law = laws["dq"]
    for i in range(total):
        q, v, t = qs[i], vs[i], float(ts[i])
        a = perf()
        pin.computeAllTerms(model, fdata, q, v)
        pin.updateFramePlacements(model, fdata)
        pin.getFrameJacobian(model, fdata, fid, pin.LOCAL)
        pin.getFrameAcceleration(model, fdata, fid, pin.LOCAL)
        n["floor"][i] = perf() - a
        a = perf()  # the whole step, as the controller runs it
        st = robot.state(q, v)
        ref = traj.at(t)
        out = dq_law.compute(st.x, st.twist, ref)
        qp.solve(st, out.accel)
        n["step"][i] = perf() - a
        a = perf()  # the pieces
        st = robot.state(q, v)
        n["state"][i] = perf() - a
        for name, law in laws.items():
            a = perf()
            law.compute(st.x, st.twist, ref)
            n_law[name][i] = perf() - a
        a = perf()
        res = qp_piece.solve(st, out.accel)
        n["qp"][i] = perf() - a
        n["osqp"][i] = round(res.solve_time_s * 1e9)
        n["iters"][i] = res.iterations
        fallbacks += int(i >= warmup and res.fallback)
        a = perf()  # the whole step with TorqueQP(unconstrained_first=True)
        st = robot.state(q, v)
        out = dq_law.compute(st.x, st.twist, traj.at(t))
        qp_first.solve(st, out.accel)
        n["first"][i] = perf() - a
    sl = slice(warmup, total)
    py_step = _stats(n["step"][sl])
    return {
        "figures": {
            "state_us": _stats(n["state"][sl]),
            "law_us": {k: _stats(v[sl]) for k, v in n_law.items()},
            "qp_us": _stats(n["qp"][sl]),
            "osqp_update_solve_us": _stats(n["osqp"][sl]),
            "qp_iterations_median": float(np.median(n["iters"][sl])),
            "qp_fallbacks": fallbacks,
            "python_step_us": py_step,
            "python_step_unconstrained_first_us": _stats(n["first"][sl]),
        },
        "floor": _stats(n["floor"][sl]),
        "first": n["first"],
        "first_skipped": qp_first.skipped_count / max(1, qp_first.solve_count),
        "python_step_median": py_step["median"],
    }


def _native_figures(twin: Any, robot: Any, states: tuple, warmup: int,
                    python_step_median: float) -> dict[str, Any]:  # fmt: skip
    """The native backend's figures (see the module doc): the jobs' step (``twin(True)``: the
    closed form, else the active set, else OSQP), the OSQP-every-step step (``twin(False)``),
    the in-module floor and step (``bench_step``), on the closed loop's ``states``; then the
    jobs' step on each of :func:`state_sets`, with the latency histograms and the active-set
    figures."""
    ts, qs, vs = states
    total = len(ts)
    nat, nat_first, nat_bench = twin(False), twin(True), twin(True)
    perf = time.perf_counter_ns
    n_every = np.zeros(total, dtype=np.int64)
    n_first = np.zeros(total, dtype=np.int64)
    n_in = np.zeros((total, 4), dtype=np.int64)  # floor, step, computeAllTerms, fk+crba+nle
    osqp_s = np.zeros(total)
    iters = np.zeros(total, dtype=np.int64)
    fallbacks = 0
    step_every, step_first = nat.step_raw, nat_first.step_raw
    for i in range(total):
        q, v, t = qs[i], vs[i], float(ts[i])
        a = perf()
        step_every(t, q, v)
        n_every[i] = perf() - a
        a = perf()
        step_first(t, q, v)
        n_first[i] = perf() - a
        n_in[i] = nat_bench.bench_step(t, q, v)
        osqp_s[i], iters[i] = nat.osqp_solve_time_s, nat.iterations
        fallbacks += int(i >= warmup and nat.last_fallback)
    sl = slice(warmup, total)
    every = _stats(n_every[sl])
    # the torque-rate rows bound τ against the previous step's: only the closed loop is a
    # trajectory; the perturbed and random sets' rows are unrelated states (rate rows off)
    sets = {name: timed_native_steps(twin(True, rate=name == "closed_loop"), st)
            for name, st in state_sets(robot, *states).items()}  # fmt: skip
    per_set = {name: _set_figures(r, warmup) for name, r in sets.items()}
    rnd = per_set["random_bounds_active"]
    return {
        "native_step_us": _stats(n_first[sl]),
        "native_step_osqp_every_step_us": every,
        "speedup_native_over_python": python_step_median / every["median"],
        "native_osqp_update_solve_us": _stats(osqp_s[sl] * 1e9),
        "native_qp_iterations_median": float(np.median(iters[sl])),
        "native_qp_fallbacks": fallbacks,
        "pinocchio_floor_us": _stats(n_in[sl, 0]),
        "pinocchio_floor_compute_all_terms_us": _stats(n_in[sl, 2]),
        "pinocchio_floor_fk_crba_nle_us": _stats(n_in[sl, 3]),
        "native_step_in_module_us": _stats(n_in[sl, 1]),
        "first_ns": n_first,
        "unconstrained_first_skipped": nat_first.skipped_count / max(1, nat_first.solve_count),
        "state_sets": per_set,
        # the jobs' step on the random states with bounds active: the active-set path
        "active_set_step_us": {"median": rnd["median"], "p99": rnd["p99"]},
        **_latency(sets, n_first, warmup),
    }


def _set_figures(r: dict[str, np.ndarray], warmup: int) -> dict[str, Any]:
    """Median/p99 [µs] of one state set's steps after ``warmup``, with the share of steps on
    which a bound was active, on which OSQP ran, and the fallbacks."""
    sl = slice(warmup, None)
    return {**_stats(r["ns"][sl]), "bound_active_share": float(np.mean(r["bound_active"][sl])),
            "osqp_share": float(np.mean(r["iterations"][sl] > 0)),
            "fallbacks": int(np.sum(r["fallback"][sl]))}  # fmt: skip


def _naive(robot: Any, loop: Any, states: tuple, warmup: int, naive_steps: int
           ) -> tuple[np.ndarray, float]:  # fmt: skip
    """The same QP through ``qpsolvers.solve_qp(..., solver="osqp")`` per call [ns] on the
    closed loop's states, and the largest relative difference of its task acceleration from
    the TorqueQP's (every 50th call)."""
    import qpsolvers

    from dq_taskspace.laws import make_law
    from dq_taskspace.qp.torque_qp import TorqueQP

    ts, qs, vs = states
    steps = len(ts) - warmup
    dq_law = make_law("dq", robot.config.kp, robot.config.kd)
    naive = np.empty(min(naive_steps, steps), dtype=np.int64)
    agree = 0.0
    check = TorqueQP(robot)  # reference solutions for the agreement check (untimed)
    perf = time.perf_counter_ns
    for k in range(naive.size):
        i = warmup + k * max(1, steps // naive.size)
        st = robot.state(qs[i], vs[i])
        out = dq_law.compute(st.x, st.twist, loop.trajectory(float(ts[i])))
        pr = loop.qp.problem(st, out.accel)
        G, h, lb, ub = pr.qpsolvers_form()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            a = perf()
            xq = qpsolvers.solve_qp(pr.P, pr.p, G, h, lb=lb, ub=ub, solver="osqp",
                                    eps_abs=1e-6, eps_rel=1e-6)  # fmt: skip
            naive[k] = perf() - a
        if xq is not None and k % 50 == 0:
            ja, jb = st.J @ xq, st.J @ check.solve(st, out.accel).qdd
            agree = max(agree, float(np.abs(ja - jb).max() / (1 + np.abs(jb).max())))
    return naive, agree


def _sim_figures(robot: Any, robot_name: str, backend: str, sim_duration: float
                 ) -> dict[str, Any]:  # fmt: skip
    """The real-time factor and swept volume of full runs, the scenario's step (None with
    ``sim_duration = 0``)."""
    from dq_taskspace.jobs.track import TrackSpec, run_track

    rtf = rtf_cpu = py_rtf = sv_s = sv_m3 = scen = track_us = whole_arm = None
    rtf_runs: list[float] | None = None
    if sim_duration > 0:
        rtf_runs, cpu_runs = [], []
        for _ in range(SIM_REPEATS):
            t0, c0 = time.perf_counter(), time.process_time()
            res = run_track(TrackSpec(robot=robot_name, duration=sim_duration, backend=backend),
                            robot=robot, swept=False, clearance=False)  # fmt: skip
            rtf_runs.append(sim_duration / (time.perf_counter() - t0))
            cpu_runs.append(sim_duration / max(time.process_time() - c0, 1e-9))
        rtf, rtf_cpu = float(np.median(rtf_runs)), float(np.median(cpu_runs))
        track_us = _us_stats(res.log.control_us)
        scen = _scenario_step(robot, backend)
        whole_arm = _whole_arm_step(robot, backend, track_us)
        if backend == "native":
            t0 = time.perf_counter()
            run_track(TrackSpec(robot=robot_name, duration=sim_duration, backend="python"),
                      robot=robot, swept=False, clearance=False)  # fmt: skip
            py_rtf = sim_duration / (time.perf_counter() - t0)
        else:
            py_rtf = rtf
        from dq_taskspace.analysis.body_geometry import geometry_from_robot
        from dq_taskspace.analysis.swept_volume import swept_volume

        geom = geometry_from_robot(robot)
        t0 = time.perf_counter()
        sv_m3 = swept_volume(geom, res.log.x).volume_m3
        sv_s = time.perf_counter() - t0
    return {
        "sim_realtime_factor": rtf,
        "sim_realtime_factor_cpu": rtf_cpu,
        "sim_realtime_factor_runs": rtf_runs,
        "python_sim_realtime_factor": py_rtf,
        "mujoco_realtime_factor": None if sim_duration <= 0
        else mujoco_realtime_factor(robot, sim_duration),
        "sim_duration_s": sim_duration,
        "swept_volume_s": sv_s,
        "swept_volume_m3": sv_m3,
        "track_step_us": track_us,
        "scenario_step_us": scen,
        "ratio_scenario_over_track": None if scen is None or track_us is None
        else scen["median"] / track_us["median"],
        **(whole_arm or {"whole_arm_step_us": None, "ratio_whole_arm_over_track": None}),
    }  # fmt: skip


def _hist(ns: np.ndarray) -> list[int]:
    """Counts of the timings ``ns`` [ns] in the bins of :data:`HIST_EDGES_US` (the last bin
    open above, the first below)."""
    edges = np.array(HIST_EDGES_US[1:-1]) * 1e3
    return np.bincount(np.searchsorted(edges, ns, side="right"), minlength=len(edges) + 1).tolist()


def _latency(sets: dict[str, dict[str, np.ndarray]], closed: np.ndarray, warmup: int
             ) -> dict[str, Any]:  # fmt: skip
    """The per-step latency figures (see the module doc): the jobs' native step on the
    perturbed states (``sets["perturbed"]``, its own controller) and the histogram of the closed
    loop's ``closed`` [ns]."""
    r = sets["perturbed"]
    n, c, iters = r["ns"][warmup:], r["cpu_ns"][warmup:], r["iterations"][warmup:]
    bound = r["bound_active"][warmup:]
    st = _stats(n)
    slow = n >= np.percentile(n, 99)
    rnd = sets["random_bounds_active"]["ns"][warmup:]
    hist = {"edges_us": HIST_EDGES_US, "closed_loop": _hist(closed[warmup:]), "perturbed": _hist(n),
            "perturbed_cpu": _hist(c), "random_bounds_active": _hist(rnd)}  # fmt: skip
    return {
        "step_latency_histogram": hist,
        "perturbed_step_us": st,
        "perturbed_p99_over_median": st["p99"] / st["median"],
        # the thread's CPU time of the same steps: a wall-time tail that is not here is the
        # scheduler's (other processes on the cores), not the step's
        "perturbed_step_cpu_us": _stats(c),
        "perturbed_cpu_p99_over_median": float(np.percentile(c, 99) / np.median(c)),
        "perturbed_osqp_share": float(np.mean(iters > 0)),
        "perturbed_tail": {
            "osqp_iterations_median_slowest_1pct": float(np.median(iters[slow])),
            "osqp_iterations_median_rest": float(np.median(iters[~slow])),
            "osqp_share_slowest_1pct": float(np.mean(iters[slow] > 0)),
            "osqp_share_rest": float(np.mean(iters[~slow] > 0)),
            "bound_active_share_slowest_1pct": float(np.mean(bound[slow])),
            "bound_active_share_rest": float(np.mean(bound[~slow])),
        },
    }


def _met(out: dict[str, Any], key: str, op: str, val: float) -> bool:
    v: Any = out
    for part in key.split("."):
        v = v[part]
    if v is None:  # not measured
        return False
    return bool(v <= val) if op == "<=" else bool(v >= val)
