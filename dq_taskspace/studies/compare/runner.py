"""The comparison study's runner: :func:`run_study` samples the tasks, runs them on this
process, local processes, any executor or a Dask cluster, and collects a
:class:`~dq_taskspace.studies.compare.records.StudyResult`."""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, CancelledError, Executor, ProcessPoolExecutor, wait
from typing import Any

import numpy as np

from dq_taskspace._process import shutdown_pool, worker_init
from dq_taskspace.errors import ClusterLost, InvalidInput
from dq_taskspace.laws.base import validate_gain
from dq_taskspace.studies.compare.cases import (
    SamplingBounds,
    TrackingDesign,
    sample_task,
    tracking_tasks,
)
from dq_taskspace.studies.compare.records import (
    LAWS,
    POS_TOL,
    ROT_TOL,
    RunRecord,
    StudyResult,
    Trace,
)
from dq_taskspace.studies.compare.runs import Job, StudyRobot, iter_chunk, run_chunk

__all__ = ["candidate_cap", "run_study"]

# --------------------------------------------------------------------------------------------
# The study
# --------------------------------------------------------------------------------------------


def _execute(
    jobs: list[Job], pool: Executor | None, bar, n_workers: int,
    into: dict[int, tuple[list, list]] | None = None, cluster: Any = None,
) -> dict[int, tuple[list, list]]:  # fmt: skip
    """Run ``jobs`` on ``pool`` (None: in this process), in chunks of consecutive tasks
    (about three chunks per worker; each chunk builds the robot once);
    results keyed by task index, added to ``into`` (returned) as they arrive. The chunking
    only groups work: every task's figures are the same in any chunk. With a Dask
    ``cluster`` (:class:`~dq_taskspace.jobs.cluster.Cluster`) its watchdog runs about once a
    second while waiting, so a cluster that went away ends the study
    (:class:`~dq_taskspace.errors.ClusterLost`) instead of waiting forever."""
    out: dict[int, tuple[list, list]] = {} if into is None else into
    n_chunks = 1 if pool is None else max(1, min(len(jobs), 3 * n_workers))
    size = -(-len(jobs) // n_chunks)
    chunks = [tuple(jobs[k : k + size]) for k in range(0, len(jobs), size)]
    if pool is None:
        for i, recs, trs in iter_chunk(jobs):
            out[i] = (recs, trs)
            bar.update()
        return out
    pending = {pool.submit(run_chunk, c) for c in chunks}
    while pending:
        done, pending = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
        for fut in done:
            try:
                res = fut.result()
            except CancelledError:
                if cluster is None:
                    raise
                raise cluster.lost() from None
            except Exception:
                if cluster is None or cluster.client.status == "running":
                    raise
                raise cluster.lost() from None  # the scheduler's comm closed under it
            for i, recs, trs in res:
                out[i] = (recs, trs)
            bar.update(len(res))
        if cluster is not None and pending:
            cluster.watch()
    return out


def candidate_cap(n_tasks: int) -> int:
    """How many candidates :func:`run_study` samples at most for ``n_tasks`` reachable tasks
    (its default ``max_candidates``): a task index is always below it."""
    return 4 * int(n_tasks) + 8


def run_study(
    robot: str | StudyRobot = "panda",
    n_tasks: int = 50,
    *,
    seed: int = 0,
    duration: float = 3.0,
    dt: float = 1e-3,
    kp: Any = None,
    kd: Any = None,
    rigid: bool = False,
    laws: Sequence[str] = LAWS,
    bounds: SamplingBounds | None = None,
    task_indices: Sequence[int] | None = None,
    max_candidates: int | None = None,
    executor: Executor | None = None,
    workers: int | None = None,
    progress: bool = True,
    trace_every: int = 10,
    governor: bool = False,
    backend: str | None = None,
    tracking: TrackingDesign | None = None,
    scheduler: str | None = None,
    tolerance: tuple[float, float] = (POS_TOL, ROT_TOL),
    plant: str = "pinocchio",
) -> StudyResult:
    """Run the comparison study (module docstring).

    Reachability: a sampled candidate on which no law converges within ``duration`` (on the
    arm: typically a target whose path from the home posture runs into the joint limits) is
    set aside (:attr:`StudyResult.rejected`) and the next candidate index is tried, until
    ``n_tasks`` tasks are reachable; the study's tasks are the first ``n_tasks`` reachable
    candidates by index, whatever the executor.

    Args:
        robot: robot name (``robots/<name>.toml``) or TOML path, or a :class:`StudyRobot`
            (loaded once for several studies).
        n_tasks: number of reachable tasks wanted (≥ 1).
        seed: study seed; candidate i uses ``SeedSequence(seed, spawn_key=(i,))``.
        duration: simulated time per run [s].
        dt: simulation step = control period (arm) / integration step (rigid body) [s].
        kp, kd: one or six gains (paper order); None = the robot's TOML gains.
        rigid: run on the free rigid body instead of the arm.
        laws: laws to compare (default dq, se3, geodesic).
        bounds: task sampling bounds.
        task_indices: run exactly these candidate indices (no replacement of unreachable
            ones; e.g. the arm study's tasks for the rigid body); ``n_tasks`` is then ignored.
        max_candidates: give up (InvalidInput) after this many candidates (default 4 n + 8).
        executor: any ``concurrent.futures.Executor``; when None, a
            ``ProcessPoolExecutor(workers)`` (``workers`` default ``os.cpu_count()``), or this
            process when ``workers == 1``.
        progress: a tqdm progress bar on stderr.
        trace_every: keep every n-th logged row in the traces.
        governor: keep the controller's reference governor (which replaces a far target by
            a pose on the screw path from the arm toward it); off by default, so that each
            law sees the step itself.
        backend: ``native`` (the arm's closed loop runs compiled, :mod:`dq_taskspace.native`,
            and so does the rigid body's integrator; None: the default, the Python path with a
            warning when the module is missing) or ``python``; the same runs to round-off
            (the native runs skip OSQP where no limit is active, so their ``qp_solve_us`` is
            mostly 0). The per-step probe of the QP
            bounds and of the realised task acceleration (``active_bound_fraction``,
            ``accel_miss*``) wraps the Python controller; on the native backend the
            compiled closed loop records it per control step (:meth:`StepProbe.of_native`).
        tracking: run the tracking tasks of this design instead of sampled regulation tasks
            (``n_tasks``, ``duration`` and the reachability replacement do not apply; each
            task runs for its ramp + period; ``task_indices`` selects among them).
        tolerance: success tolerances of a regulation run (position [m], orientation
            [rad]), both > 0; default 1 mm and 0.01 rad.
        plant: the simulated arm, ``pinocchio`` (the controller's own model) or ``mujoco``
            (the robot TOML's ``[plant]`` friction, compensated by the controller; arm only).
        scheduler: the address of a Dask distributed scheduler (``tcp://host:port``): the
            tasks run on its workers (``pip install 'dq-taskspace[cluster]'``), chunked by
            their total thread count; exclusive with ``executor`` and ``workers``.

    Whatever runs the tasks (this process, local processes, a caller's executor, a Dask
    cluster) every task's figures are the same: each depends only on its task and the
    settings, and results are put back in task order.
    """
    from tqdm import tqdm

    task_indices, n_tasks, laws, tol = _checked(
        task_indices, n_tasks, duration, dt, laws, workers, scheduler, executor, tolerance,
        tracking)  # fmt: skip
    _check_plant(plant, rigid)
    cap = candidate_cap(n_tasks) if max_candidates is None else int(max_candidates)
    bounds = bounds or SamplingBounds()
    backend = _prepare_backend(backend)
    shipped, rob = _study_robot(robot)
    kp_t = validate_gain(rob.config.kp if kp is None else kp, "kp")
    kd_t = validate_gain(rob.config.kd if kd is None else kd, "kd")

    design = tracking_tasks(rob, tracking, seed, bounds) if tracking is not None else None
    if design is not None:
        task_indices = _design_indices(design, task_indices)
        n_tasks = len(task_indices)

    def job(i: int) -> Job:
        task = design[i] if design is not None else sample_task(rob, seed, i, bounds)
        return Job(shipped, task, laws, float(duration), float(dt), kp_t, kd_t,
                    bool(rigid), int(trace_every), bool(governor), backend, tol,
                    plant)  # fmt: skip

    cluster, executor, n_workers, ran_on = _workers(scheduler, executor, workers)
    own = executor is None and n_workers > 1
    # own workers die with this process (even SIGKILLed) and are terminated, not waited for,
    # when an exception or a signal (Ctrl-C, SIGTERM) unwinds the study
    pool = (ProcessPoolExecutor(max_workers=n_workers, initializer=worker_init,
                                initargs=(os.getpid(),)) if own else executor)  # fmt: skip
    bar = tqdm(total=n_tasks, desc="compare" + (" --rigid" if rigid else ""), unit="task",
               file=sys.stderr, disable=not progress)  # fmt: skip
    results: dict[int, tuple[list, list]] = {}
    jobs: dict[int, Job] = {}
    finished = False
    try:
        chosen = _run_jobs(job, task_indices, n_tasks, cap, duration, pool, bar, n_workers,
                           cluster, results, jobs)  # fmt: skip
        finished = True
    except ClusterLost as exc:
        done = sum(len(recs) for recs, _ in results.values())
        raise ClusterLost(f"{exc}: {done} runs ({len(results)} tasks) had finished; no output "
                          "written") from None  # fmt: skip
    finally:
        bar.close()
        if own:
            shutdown_pool(pool, abort=not finished)
        if cluster is not None:
            cluster.close(finished)
    rejected, runs, traces = _collected(chosen, results, jobs, task_indices)
    return StudyResult(
        robot=rob.name,
        rigid=bool(rigid),
        seed=int(seed),
        duration_s=float(duration),
        dt_s=float(dt),
        kp=kp_t,
        kd=kd_t,
        bounds=bounds,
        laws=laws,
        tasks=tuple(jobs[i].task for i in chosen),
        runs=tuple(runs),
        traces=traces,
        rejected=rejected,
        governor=bool(governor) and not rigid,
        tolerance=tol,
        tracking=tracking,
        backend=backend,
        plant=plant,
        executor=ran_on,
    )


def _checked(task_indices, n_tasks, duration, dt, laws, workers, scheduler, executor,
             tolerance, tracking) -> tuple[list[int] | None, int, tuple[str, ...],
                                           tuple[float, float]]:  # fmt: skip
    """:func:`run_study`'s arguments checked (InvalidInput naming the bad one): the task
    indices, the task count, the laws and the tolerances it runs with."""
    from dq_taskspace.laws import LAWS as ALL_LAWS

    if task_indices is not None:
        task_indices = [int(i) for i in task_indices]
        if not task_indices or min(task_indices) < 0 or len(set(task_indices)) != len(task_indices):
            raise InvalidInput(f"task_indices: expected distinct indices >= 0, got "
                               f"{task_indices!r}", name="task_indices")  # fmt: skip
        n_tasks = len(task_indices)
    if isinstance(n_tasks, bool) or not isinstance(n_tasks, int | np.integer) or n_tasks < 1:
        raise InvalidInput(f"tasks: must be an integer >= 1, got {n_tasks!r}", name="tasks",
                           value=n_tasks)  # fmt: skip
    n_tasks = int(n_tasks)
    for name, v in (("duration", duration), ("dt", dt)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
            raise InvalidInput(f"{name}: must be a positive number of seconds, got {v!r}",
                               name=name, value=v)  # fmt: skip
    if dt > duration:
        raise InvalidInput(f"dt ({dt!r} s) is longer than duration ({duration!r} s)",
                           name="dt", value=dt)  # fmt: skip
    laws = tuple(laws)
    for law in laws:
        if law not in ALL_LAWS:
            raise InvalidInput(f"laws: unknown law {law!r}; expected some of "
                               f"{', '.join(ALL_LAWS)}", name="laws", value=law)  # fmt: skip
    if workers is not None and (isinstance(workers, bool) or int(workers) != workers
                                or workers < 1):  # fmt: skip
        raise InvalidInput(f"workers: must be an integer >= 1, got {workers!r}",
                           name="workers", value=workers)  # fmt: skip
    if scheduler is not None and (executor is not None or workers is not None):
        raise InvalidInput("scheduler: give a Dask scheduler or an executor / a worker count, "
                           "not both", name="scheduler", value=scheduler)  # fmt: skip
    try:
        tol = (float(tolerance[0]), float(tolerance[1]))
    except (TypeError, ValueError, IndexError):
        tol = (math.nan, math.nan)
    if len(tolerance) != 2 or not all(math.isfinite(v) and v > 0 for v in tol):
        raise InvalidInput(f"tolerance: expected (position m, orientation rad) > 0, got "
                           f"{tolerance!r}", name="tolerance", value=tolerance)  # fmt: skip
    if tracking is not None and not isinstance(tracking, TrackingDesign):
        raise InvalidInput(f"tracking: expected a TrackingDesign, got {tracking!r}",
                           name="tracking", value=tracking)  # fmt: skip
    return task_indices, n_tasks, laws, tol


def _run_jobs(job, task_indices, n_tasks, cap, duration, pool, bar, n_workers, cluster,
              results: dict[int, tuple[list, list]],
              jobs: dict[int, Job]) -> list[int]:  # fmt: skip
    """Run the given ``task_indices``, or candidates by index until ``n_tasks`` are reachable
    (at most ``cap``), filling ``results`` and ``jobs`` as they arrive; returns the chosen
    task indices."""
    if task_indices is not None:
        batch = [job(i) for i in task_indices]
        jobs.update((j.task.index, j) for j in batch)
        _execute(batch, pool, bar, n_workers, results, cluster)
        chosen = list(task_indices)
    else:
        nxt = 0
        while True:
            ok = sorted(i for i, (recs, _) in results.items() if any(r.success for r in recs))
            if len(ok) >= n_tasks:
                chosen = ok[:n_tasks]
                break
            if nxt >= cap:
                raise InvalidInput(
                    f"tasks: only {len(ok)} of {nxt} sampled candidates were reachable "
                    f"(some law converged within {duration} s); wanted {n_tasks} "
                    f"(max_candidates={cap}); try a longer --duration",
                    name="tasks",
                    value=n_tasks,
                )
            need = n_tasks - len(ok)
            size = need if nxt == 0 else max(need + need // 2 + 1, n_workers)
            batch = [job(i) for i in range(nxt, min(cap, nxt + size))]
            nxt += len(batch)
            if bar.total < nxt:
                bar.total = nxt
                bar.refresh()
            jobs.update((j.task.index, j) for j in batch)
            _execute(batch, pool, bar, n_workers, results, cluster)
    return chosen


def _prepare_backend(backend: str | None) -> str:
    """The backend resolved, with every module the workers use imported before they fork."""
    import importlib

    # import everything the workers use before they are forked, so that every worker runs
    # the same code as this process even if the files change while the study runs
    for mod in (
        "control.controller",
        "qp.torque_qp",
        "sim.rigid_body",
        "sim.arm",
        "analysis.swept_volume",
        "trajectories.trajectory",
    ):
        importlib.import_module(f"dq_taskspace.{mod}")
    from dq_taskspace.native import resolve_backend

    backend = resolve_backend(backend)
    if backend == "native":
        importlib.import_module("dq_taskspace.native")
    return backend


def _workers(scheduler: str | None, executor: Executor | None, workers: int | None):
    """``(cluster, executor, worker count, where the runs ran)``: a Dask cluster's, or local."""
    executor_in = executor
    cluster = None
    if scheduler is not None:
        from dq_taskspace.jobs.cluster import connect

        cluster = connect(scheduler, flag="scheduler")
        executor_in, n_workers = cluster.executor, cluster.threads
        ran_on = f"dask {scheduler}"
    else:
        n_workers = (os.cpu_count() or 1) if workers is None else int(workers)
        ran_on = "local" if executor_in is None else "executor"
    return cluster, executor_in, n_workers, ran_on


def _collected(chosen: list[int], results: dict[int, tuple[list, list]], jobs: dict[int, Job],
               task_indices: list[int] | None):  # fmt: skip
    """``(rejected tasks, runs, traces)`` of the chosen tasks, in task order."""
    last = max(chosen)
    rejected = tuple(
        jobs[i].task for i in sorted(results)
        if i < last and i not in chosen and task_indices is None
    )  # fmt: skip
    runs: list[RunRecord] = []
    traces: dict[tuple[int, str], Trace] = {}
    for i in chosen:
        recs, trs = results[i]
        runs.extend(recs)
        for r, tr in zip(recs, trs, strict=True):
            traces[(i, r.law)] = tr
    return rejected, runs, traces


def _design_indices(design: list, task_indices: list[int] | None) -> list[int]:
    """The tracking design's tasks to run: all, or the given indices (checked)."""
    if task_indices is None:
        return [t.index for t in design]
    if max(task_indices) >= len(design):
        raise InvalidInput(f"task_indices: the tracking design has tasks 0 … "
                           f"{len(design) - 1}, got {task_indices!r}",
                           name="task_indices")  # fmt: skip
    return task_indices


def _check_plant(plant: str, rigid: bool) -> None:
    if plant not in ("pinocchio", "mujoco") or (rigid and plant != "pinocchio"):
        raise InvalidInput(f"plant: expected pinocchio or mujoco (mujoco: the arm only), got "
                           f"{plant!r}", name="plant", value=plant)  # fmt: skip


def _study_robot(robot: str | StudyRobot) -> tuple[StudyRobot, Any]:
    """``(the StudyRobot the workers get, the Robot)`` of a name, a path or a StudyRobot."""
    from dq_taskspace.robot.model import load_robot

    if isinstance(robot, StudyRobot):
        return robot, robot.robot()
    rob = load_robot(robot)
    return StudyRobot.of(rob), rob
