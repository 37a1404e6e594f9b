"""The comparison study: the dq, se3 and geodesic laws on the same regulation tasks.

``run_study(...)`` samples ``n`` regulation tasks, runs every law on every task with the same
gains, the same torque QP and the same limits, and returns one :class:`RunRecord` per
(task, law), a per-law summary and paired per-task differences.

Tasks (:func:`sample_tasks`)
    Start: the robot's home posture ``q_home`` at rest, EE pose ``x_0 = FK(q_home)``.
    Target: ``x_d = FK(q)`` of a uniform random ``q`` inside the joint limits (shrunk by
    0.05 rad, :meth:`Robot.random_configuration`), accepted when

    * the rotation angle of ``q_0* q_d`` lies in [30°, 170°],
    * ``|t_d − t_0|`` (base frame) lies in [0.05, 0.4] m,
    * the target's TCP is at least 0.05 m above the base plane (z ≥ 0.05 m: the arm stands
      on a table), and
    * the target is away from singularities: the smallest singular value of the LOCAL
      Jacobian ``J(q)`` (6 × nv, rows [ω; v], units rad/rad and m/rad mixed) is ≥ 0.05.

    Task ``i`` draws from ``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,)))``,
    so it depends only on the study seed and its index (not on ``n``, the worker count or the
    order of completion).

Runs
    The reference is a **step** to the target (``PoseTarget`` with ramp 0): the law's own
    transient is what is compared, which is the fairest test of its geometry (a ramp would
    impose the ScLERP screw path on all three laws). Same ``kp``, ``kd`` (default: the robot's
    TOML), the same :class:`~dq_taskspace.TorqueQP` (the robot's QP settings, torque, joint
    position, velocity and acceleration limits), dt = control period = 1 ms, no faults. The
    controller's reference governor (which replaces a far target by a nearby pose on the screw
    path toward it) is **off** unless ``governor=True``: with it on, every law would be led
    along the same screw path and the comparison would measure the governor, not the laws.

    ``rigid=True`` runs the same tasks on the paper's free rigid body
    (:func:`dq_taskspace.sim.rigid_body.simulate`, eq. 22, Crouch–Grossman order 2, dt = 1 ms):
    the laws' accelerations are applied exactly, with no arm dynamics, QP or limits, so what
    differs there is the geometry of the laws alone. The swept volume uses the same EE geometry
    (the robot's ``[ee_geometry]``) along the rigid-body path.

Per run (:class:`RunRecord`)
    success: position error < 1 mm and orientation error < 0.01 rad from some time on, until
    the end of the run (:func:`metrics.time_to_converge`); time to converge; path length of the
    TCP; swept volume of the EE geometry (5 mm voxels, :mod:`swept_volume`); largest distance of
    the TCP from the straight segment start → target and from the ScLERP screw path start →
    target; total rotation turned; max ``|τ_i|/τ_limit_i``; time with a joint within 0.1 % of
    its torque limit; median QP solve time and control-step time (wall time: the only figures
    that are not reproducible, see :data:`TIMING_FIELDS`).

Parallelism
    One job per task (its laws run in sequence in one process, so the robot model is loaded
    once per task) on any :class:`concurrent.futures.Executor` (default a
    ``ProcessPoolExecutor(workers)``; ``workers=1`` without an executor runs in this process).
    Results are put back in task order, so they are identical whatever the executor.
"""

from __future__ import annotations

import itertools
import math
import os
import sys
from collections.abc import Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, fields
from typing import Any, NamedTuple

import numpy as np

from dq_taskspace._process import shutdown_pool, worker_init
from dq_taskspace.errors import InvalidInput
from dq_taskspace.geometry.dualquat import (
    dq_rotation,
    dq_translation,
    quat_conj,
    quat_mul,
    rotation_angle,
)
from dq_taskspace.laws.registry import ARM_LAWS as _ARM_LAWS

__all__ = [
    "LAWS",
    "METRICS",
    "TIMING_FIELDS",
    "RunRecord",
    "SamplingBounds",
    "StudyResult",
    "Task",
    "paired_differences",
    "run_study",
    "sample_tasks",
    "summarize_law",
]

#: The laws compared (the three arm laws).
LAWS: tuple[str, ...] = _ARM_LAWS

#: Success tolerances: position [m], orientation [rad].
POS_TOL = 1e-3
ROT_TOL = 1e-2

#: Swept-volume voxel [m].
VOXEL = 0.005

#: RunRecord fields that are wall-clock timings (differ between runs of the same study).
TIMING_FIELDS: tuple[str, ...] = ("qp_solve_us", "control_step_us")

#: Metrics summarised per law, with (label, unit, scale for display).
METRICS: dict[str, tuple[str, str, float]] = {
    "time_to_converge_s": ("time to converge", "s", 1.0),
    "path_length_m": ("TCP path length", "m", 1.0),
    "path_ratio": ("path length / straight distance", "-", 1.0),
    "rotation_path_rad": ("rotation turned", "rad", 1.0),
    "swept_volume_m3": ("EE swept volume", "cm³", 1e6),
    "line_deviation_m": ("max deviation from the straight line", "mm", 1e3),
    "screw_deviation_m": ("max deviation from the screw path", "mm", 1e3),
    "torque_ratio_max": ("max |τ|/τ_limit", "-", 1.0),
    "torque_saturated_s": ("time at a torque limit", "s", 1.0),
    "qp_solve_us": ("QP solve time (median per run)", "µs", 1.0),
    "control_step_us": ("control step time (median per run)", "µs", 1.0),
}


@dataclass(frozen=True)
class SamplingBounds:
    """Acceptance bounds of the sampled regulation tasks (module docstring)."""

    rotation_deg: tuple[float, float] = (30.0, 170.0)
    """Rotation angle of ``q_0* q_d`` [deg], inclusive."""
    translation_m: tuple[float, float] = (0.05, 0.4)
    """``|t_d − t_0|`` [m], inclusive."""
    sigma_min: float = 0.05
    """Smallest singular value of J at the target configuration must be ≥ this."""
    z_min: float = 0.05
    """Target TCP height above the base plane [m]."""
    margin: float = 0.05
    """Joint-limit margin of the random configurations [rad]."""
    max_attempts: int = 100_000
    """Draws per task before giving up (InvalidInput)."""


class Task(NamedTuple):
    """One regulation task: from ``x_start`` at rest to ``x_target`` (arrays read-only)."""

    index: int
    """Task index in the study (its seed is derived from the study seed and this)."""
    q_target: np.ndarray
    """(nq,) joint configuration whose FK is the target [rad]."""
    x_start: np.ndarray
    """(8,) start pose (FK of the home posture), unit dual quaternion."""
    x_target: np.ndarray
    """(8,) target pose, unit dual quaternion."""
    rotation_rad: float
    """Rotation angle from start to target [rad], in [0, π]."""
    translation_m: float
    """|t_target − t_start| [m], base frame."""
    sigma_min: float
    """Smallest singular value of J(q_target)."""
    attempts: int
    """Configurations drawn until this one was accepted."""

    def target_pose7(self) -> list[float]:
        """``[x, y, z, qw, qx, qy, qz]`` of the target (the command line's form)."""
        return [*dq_translation(self.x_target).tolist(), *dq_rotation(self.x_target).tolist()]


@dataclass(frozen=True)
class RunRecord:
    """The figures of one (task, law) run. ``None`` = not applicable or not reached."""

    task: int
    law: str
    success: bool
    """Errors below 1 mm and 0.01 rad from some time on until the end of the run."""
    time_to_converge_s: float | None
    """First time after which both errors stay below tolerance [s] (None: never)."""
    final_position_error_m: float
    final_orientation_error_rad: float
    path_length_m: float
    """Length of the TCP path [m]."""
    path_ratio: float
    """path_length_m / |t_target − t_start|."""
    rotation_path_rad: float
    """Total rotation turned: Σ angle(q_i* q_{i+1}) [rad] (the geodesic needs rotation_rad)."""
    swept_volume_m3: float
    """Volume swept by the EE geometry (5 mm voxels) [m³]."""
    line_deviation_m: float
    """Largest distance of the TCP from the segment start → target [m]."""
    screw_deviation_m: float
    """Largest distance of the TCP from the ScLERP screw path start → target [m]."""
    torque_ratio_max: float | None
    """max over time and joints of |τ_i|/τ_limit_i (None on the rigid body)."""
    torque_saturated_s: float | None
    """Time with at least one joint within 0.1 % of its torque limit [s]."""
    qp_solve_us: float | None
    """Median QP solve time over the run [µs] (wall time)."""
    control_step_us: float | None
    """Median control step (State + law + QP) over the run [µs] (wall time)."""
    qp_failures: int | None
    """QP fallbacks to the safe torque."""
    lambda_switches: int
    """λ flips of the dq law (0 for the others)."""

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


#: Column order of the CSV of runs.
RUN_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(RunRecord))


class Trace(NamedTuple):
    """A run's logs, decimated (for scenes and path plots; read-only arrays)."""

    t: np.ndarray
    """(K,) time [s]."""
    q: np.ndarray | None
    """(K, nq) joint positions [rad] (None on the rigid body)."""
    x: np.ndarray
    """(K, 8) EE pose."""
    x_ref: np.ndarray
    """(K, 8) reference pose."""


class StudyResult(NamedTuple):
    """The outcome of :func:`run_study`."""

    robot: str
    rigid: bool
    seed: int
    duration_s: float
    dt_s: float
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    bounds: SamplingBounds
    laws: tuple[str, ...]
    tasks: tuple[Task, ...]
    runs: tuple[RunRecord, ...]
    """Task-major, laws in ``laws`` order."""
    traces: dict[tuple[int, str], Trace]
    """(task index, law) -> decimated logs."""
    rejected: tuple[Task, ...] = ()
    """Candidates on which no law converged (replaced by later candidates)."""
    governor: bool = False
    """The controller's reference governor was on (arm only)."""

    def run(self, task: int, law: str) -> RunRecord:
        """The run of ``law`` on the task of index ``task``."""
        for r in self.runs:
            if r.task == task and r.law == law:
                return r
        raise KeyError((task, law))

    def summary(self) -> dict[str, dict[str, Any]]:
        """Per-law summary (:func:`summarize_law`)."""
        return {
            law: summarize_law([r for r in self.runs if r.law == law], len(self.tasks))
            for law in self.laws
        }

    def paired(self) -> dict[str, Any]:
        """Paired per-task differences (:func:`paired_differences`) of every pair of the
        study's laws, in the study's law order."""
        return {
            f"{a}_vs_{b}": paired_differences(self, a, b)
            for a, b in itertools.combinations(self.laws, 2)
        }

    def to_json(self) -> dict[str, Any]:
        """The JSON of ``dq-taskspace compare`` (issue 7 contract + extras)."""
        return {
            "robot": self.robot,
            "mode": "rigid_body" if self.rigid else "arm",
            "tasks": len(self.tasks),
            "seed": self.seed,
            "duration_s": self.duration_s,
            "dt_s": self.dt_s,
            "reference": "step (PoseTarget, ramp 0)",
            "reference_governor": self.governor,
            "kp": list(self.kp),
            "kd": list(self.kd),
            "success_tolerance": {"position_m": POS_TOL, "orientation_rad": ROT_TOL},
            "voxel_m": VOXEL,
            "sampling": asdict(self.bounds),
            "laws": self.summary(),
            "paired": self.paired(),
            "rejected_candidates": [
                {
                    "index": t.index,
                    "target": t.target_pose7(),
                    "rotation_deg": math.degrees(t.rotation_rad),
                    "translation_m": t.translation_m,
                }
                for t in self.rejected
            ],
            "task_list": [
                {
                    "index": t.index,
                    "q_target": t.q_target.tolist(),
                    "target": t.target_pose7(),
                    "rotation_deg": math.degrees(t.rotation_rad),
                    "translation_m": t.translation_m,
                    "sigma_min": t.sigma_min,
                    "attempts": t.attempts,
                }
                for t in self.tasks
            ],
            "runs": [r.as_dict() for r in self.runs],
        }


# --------------------------------------------------------------------------------------------
# Sampling
# --------------------------------------------------------------------------------------------


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def task_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of task ``index`` of a study seeded ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(index),)))


def sample_task(robot, seed: int, index: int, bounds: SamplingBounds | None = None) -> Task:
    """Task ``index`` of the study seeded ``seed`` on ``robot`` (module docstring)."""
    b = bounds or SamplingBounds()
    rng = task_rng(seed, index)
    x0 = np.asarray(robot.ee_pose(robot.q_home), dtype=float)
    t0, r0 = dq_translation(x0), x0[:4]
    rot_lo, rot_hi = (math.radians(v) for v in b.rotation_deg)
    tr_lo, tr_hi = b.translation_m
    zeros = np.zeros(robot.nv)
    for attempt in range(1, b.max_attempts + 1):
        q = robot.random_configuration(rng, margin=b.margin)
        x = np.asarray(robot.ee_pose(q), dtype=float)
        t = dq_translation(x)
        d = float(np.linalg.norm(t - t0))
        if not (tr_lo <= d <= tr_hi) or t[2] < b.z_min:
            continue
        a = float(rotation_angle(quat_mul(quat_conj(r0), x[:4])))
        if not (rot_lo <= a <= rot_hi):
            continue
        smin = float(np.linalg.svd(robot.state(q, zeros).J, compute_uv=False)[-1])
        if smin < b.sigma_min:
            continue
        return Task(index, _readonly(q), _readonly(x0), _readonly(x), a, d, smin, attempt)
    raise InvalidInput(
        f"tasks: no configuration of {robot.name!r} met the sampling bounds {b} in "
        f"{b.max_attempts} draws (task {index}, seed {seed})",
        name="bounds",
    )


def sample_tasks(
    robot, n: int, seed: int = 0, bounds: SamplingBounds | None = None
) -> tuple[Task, ...]:
    """Tasks 0 … n−1 of the study seeded ``seed`` (``robot``: a Robot or a robot name)."""
    if isinstance(robot, str):
        from dq_taskspace.robot.model import load_robot

        robot = load_robot(robot)
    return tuple(sample_task(robot, seed, i, bounds) for i in range(int(n)))


# --------------------------------------------------------------------------------------------
# One task (runs in a worker)
# --------------------------------------------------------------------------------------------


class _Job(NamedTuple):
    robot: str
    task: Task
    laws: tuple[str, ...]
    duration: float
    dt: float
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    rigid: bool
    trace_every: int
    governor: bool = False


def _rotation_path(x: np.ndarray) -> float:
    q = x[:, :4]
    return float(np.sum(rotation_angle(quat_mul(quat_conj(q[:-1]), q[1:]))))


def _geometry_figures(x: np.ndarray, task: Task, geometry) -> dict[str, float]:
    from dq_taskspace.analysis.metrics import path_length, screw_deviation, straight_line_deviation
    from dq_taskspace.analysis.sweep import swept_volume

    # the segment start -> target: append the target (it adds no deviation of its own)
    line = straight_line_deviation(np.vstack([x, task.x_target]))
    length = path_length(x)
    return {
        "path_length_m": length,
        "path_ratio": length / task.translation_m,
        "rotation_path_rad": _rotation_path(x),
        "swept_volume_m3": swept_volume(geometry, x, VOXEL).volume_m3,
        "line_deviation_m": line,
        "screw_deviation_m": screw_deviation(x, task.x_start, task.x_target),
    }


def _convergence(t, pos, rot) -> dict[str, Any]:
    from dq_taskspace.analysis.metrics import time_to_converge

    tc = time_to_converge(t, pos, rot, POS_TOL, ROT_TOL)
    return {
        "success": tc is not None,
        "time_to_converge_s": tc,
        "final_position_error_m": float(pos[-1]),
        "final_orientation_error_rad": float(rot[-1]),
    }


def _arm_run(robot, job: _Job, law_name: str, geometry) -> tuple[RunRecord, Trace]:
    from dq_taskspace.analysis.metrics import summarize_log
    from dq_taskspace.control.controller import TaskSpaceController
    from dq_taskspace.laws import make_law
    from dq_taskspace.qp.torque_qp import TorqueQP
    from dq_taskspace.reference.trajectory import make_trajectory
    from dq_taskspace.sim.arm import Simulator

    task = job.task
    traj = make_trajectory("pose", task.x_start, target=task.x_target, ramp=0.0)
    law = make_law(law_name, job.kp, job.kd)
    qp = TorqueQP(robot, dt=job.dt)
    gov = {} if job.governor else {"max_position_error": None, "max_rotation_error": None}
    ctrl = TaskSpaceController(robot, law, traj, qp, **gov)
    sim = Simulator(robot, ctrl, dt=job.dt, control_period=job.dt)
    q0 = np.array(robot.q_home, dtype=float)
    log = sim.run(q0, np.zeros(robot.nv), job.duration)
    m = summarize_log(log, robot.tau_limit)
    solve = log.qp_solve_us[np.isfinite(log.qp_solve_us)]
    rec = RunRecord(
        task=task.index,
        law=law_name,
        **_convergence(log.t, log.pos_err, log.rot_err),
        **_geometry_figures(log.x, task, geometry),
        torque_ratio_max=m.torque_ratio_max,
        torque_saturated_s=m.torque_saturated_s,
        qp_solve_us=float(np.median(solve)) if solve.size else None,
        control_step_us=m.control_step_us["median"],
        qp_failures=m.qp_failures,
        lambda_switches=m.lambda_switches,
    )
    e = job.trace_every
    trace = Trace(
        _readonly(log.t[::e]), _readonly(log.q[::e]), _readonly(log.x[::e]),
        _readonly(log.x_ref[::e]),
    )  # fmt: skip
    return rec, trace


def _rigid_run(job: _Job, law_name: str, geometry) -> tuple[RunRecord, Trace]:
    from dq_taskspace.analysis.metrics import pose_errors
    from dq_taskspace.laws import make_law
    from dq_taskspace.sim.rigid_body import simulate

    task = job.task
    law = make_law(law_name, job.kp, job.kd)
    res = simulate(law, task.x_start, duration=job.duration, dt=job.dt, target=task.x_target)
    pos, rot = pose_errors(res.x, res.x_ref)
    rec = RunRecord(
        task=task.index,
        law=law_name,
        **_convergence(res.t, pos, rot),
        **_geometry_figures(res.x, task, geometry),
        torque_ratio_max=None,
        torque_saturated_s=None,
        qp_solve_us=None,
        control_step_us=None,
        qp_failures=None,
        lambda_switches=int(res.lambda_switches),
    )
    e = job.trace_every
    trace = Trace(_readonly(res.t[::e]), None, _readonly(res.x[::e]), _readonly(res.x_ref[::e]))
    return rec, trace


def _memoized_geometry(geometry):
    """``geometry`` with each part's body samples computed once for all the runs of a job.

    :func:`swept_volume.swept_volume` samples the solid on every call (for the Panda's hand
    meshes that is most of its time); the parts here are copies whose sampling methods
    remember their result, so every run of a task uses the very same samples. Falls back to
    ``geometry`` itself if the parts do not have the expected sampling methods.
    """
    import copy
    import functools

    from dq_taskspace.analysis.sweep import Compound

    parts = []
    try:
        for p in geometry.parts:
            c = copy.copy(p)
            for name in ("_local_samples", "_feature_samples"):
                object.__setattr__(c, name, functools.lru_cache(maxsize=4)(getattr(p, name)))
            parts.append(c)
        return Compound(tuple(parts), name=geometry.name)
    except (AttributeError, TypeError):
        return geometry


def _run_chunk(jobs: tuple[_Job, ...]) -> list[tuple[int, list[RunRecord], list[Trace]]]:
    """Every law of each task of ``jobs`` (all for one robot), loading the robot and sampling
    the EE geometry once for the chunk. Module-level so that any executor can pickle it."""
    return list(_iter_chunk(jobs))


def _iter_chunk(jobs: Sequence[_Job]):
    """Generator behind :func:`_run_chunk`: yields (task index, records, traces) per task."""
    from dq_taskspace.analysis.sweep import geometry_from_robot
    from dq_taskspace.robot.model import load_robot

    robot = load_robot(jobs[0].robot)
    geometry = _memoized_geometry(geometry_from_robot(robot))
    for job in jobs:
        recs, traces = [], []
        for law in job.laws:
            rec, tr = (
                _rigid_run(job, law, geometry) if job.rigid else _arm_run(robot, job, law, geometry)
            )
            recs.append(rec)
            traces.append(tr)
        yield job.task.index, recs, traces


# --------------------------------------------------------------------------------------------
# The study
# --------------------------------------------------------------------------------------------


def _gains(value, default, name: str) -> tuple[float, ...]:
    v = np.asarray(default if value is None else value, dtype=float).reshape(-1)
    if v.size == 1:
        v = np.full(6, float(v[0]))
    if v.shape != (6,) or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise InvalidInput(f"{name}: expected one or six positive gains, got {value!r}",
                           name=name, value=value)  # fmt: skip
    return tuple(float(a) for a in v)


def _execute(
    jobs: list[_Job], pool: Executor | None, bar, n_workers: int
) -> dict[int, tuple[list, list]]:
    """Run ``jobs`` on ``pool`` (None: in this process), in chunks of consecutive tasks
    (about three chunks per worker; each chunk loads the robot and samples the geometry once);
    results keyed by task index. The chunking only groups work: every task's figures are the
    same in any chunk."""
    out: dict[int, tuple[list, list]] = {}
    n_chunks = 1 if pool is None else max(1, min(len(jobs), 3 * n_workers))
    size = -(-len(jobs) // n_chunks)
    chunks = [tuple(jobs[k : k + size]) for k in range(0, len(jobs), size)]
    if pool is None:
        for i, recs, trs in _iter_chunk(jobs):
            out[i] = (recs, trs)
            bar.update()
        return out
    futures = [pool.submit(_run_chunk, c) for c in chunks]
    for fut in as_completed(futures):
        res = fut.result()
        for i, recs, trs in res:
            out[i] = (recs, trs)
        bar.update(len(res))
    return out


def run_study(
    robot: str = "panda",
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
) -> StudyResult:
    """Run the comparison study (module docstring).

    Reachability: a sampled candidate on which no law converges within ``duration`` (on the
    arm: typically a target whose path from the home posture runs into the joint limits) is
    set aside (:attr:`StudyResult.rejected`) and the next candidate index is tried, until
    ``n_tasks`` tasks are reachable; the study's tasks are the first ``n_tasks`` reachable
    candidates by index, whatever the executor.

    Args:
        robot: robot name (``robots/<name>.toml``) or TOML path.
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
    """
    import importlib

    from tqdm import tqdm

    from dq_taskspace.laws import LAWS as ALL_LAWS
    from dq_taskspace.robot.model import load_robot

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
    cap = 4 * n_tasks + 8 if max_candidates is None else int(max_candidates)
    bounds = bounds or SamplingBounds()
    # import everything the workers use before they are forked, so that every worker runs
    # the same code as this process even if the files change while the study runs
    for mod in (
        "control.controller",
        "qp.torque_qp",
        "sim.rigid_body",
        "sim.arm",
        "analysis.sweep",
        "reference.trajectory",
    ):
        importlib.import_module(f"dq_taskspace.{mod}")
    rob = load_robot(robot)
    kp_t = _gains(kp, rob.config.kp, "kp")
    kd_t = _gains(kd, rob.config.kd, "kd")

    def job(i: int) -> _Job:
        task = sample_task(rob, seed, i, bounds)
        return _Job(str(robot), task, laws, float(duration), float(dt), kp_t, kd_t,
                    bool(rigid), int(trace_every), bool(governor))  # fmt: skip

    n_workers = (os.cpu_count() or 1) if workers is None else int(workers)
    own = executor is None and n_workers > 1
    # own workers die with this process (even SIGKILLed) and are terminated, not waited for,
    # when an exception or a signal (Ctrl-C, SIGTERM) unwinds the study
    pool = (ProcessPoolExecutor(max_workers=n_workers, initializer=worker_init,
                                initargs=(os.getpid(),)) if own else executor)  # fmt: skip
    bar = tqdm(total=n_tasks, desc="compare" + (" --rigid" if rigid else ""), unit="task",
               file=sys.stderr, disable=not progress)  # fmt: skip
    results: dict[int, tuple[list, list]] = {}
    jobs: dict[int, _Job] = {}
    finished = False
    try:
        if task_indices is not None:
            batch = [job(i) for i in task_indices]
            jobs.update((j.task.index, j) for j in batch)
            results.update(_execute(batch, pool, bar, n_workers))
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
                results.update(_execute(batch, pool, bar, n_workers))
        finished = True
    finally:
        bar.close()
        if own:
            shutdown_pool(pool, abort=not finished)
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
    )


# --------------------------------------------------------------------------------------------
# Summaries
# --------------------------------------------------------------------------------------------


def _stats(values: Sequence[float | None]) -> dict[str, Any]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"n": 0, "median": None, "mean": None, "min": None, "max": None, "p90": None}
    return {
        "n": int(v.size),
        "median": float(np.median(v)),
        "mean": float(v.mean()),
        "min": float(v.min()),
        "max": float(v.max()),
        "p90": float(np.percentile(v, 90)),
    }


def summarize_law(runs: Sequence[RunRecord], n_tasks: int) -> dict[str, Any]:
    """One law's summary: ``success_rate`` and ``{n, median, mean, min, max, p90}`` per metric
    of :data:`METRICS` (``time_to_converge_s`` over the successful runs only; every other
    metric over all runs)."""
    n_ok = sum(r.success for r in runs)
    out: dict[str, Any] = {
        "runs": len(runs),
        "successes": n_ok,
        "success_rate": n_ok / n_tasks if n_tasks else None,
    }
    for key in METRICS:
        out[key] = _stats([getattr(r, key) for r in runs])
    out["qp_failures"] = sum(r.qp_failures or 0 for r in runs)
    out["lambda_switches"] = sum(r.lambda_switches for r in runs)
    return out


def sign_test_p(n_less: int, n_greater: int) -> float | None:
    """Two-sided exact sign test p-value (ties dropped): P(|K − n/2| ≥ |k − n/2|), K ~ B(n, ½)."""
    n = n_less + n_greater
    if n == 0:
        return None
    k = min(n_less, n_greater)
    p = 2.0 * sum(math.comb(n, i) for i in range(k + 1)) / 2.0**n
    return min(1.0, p)


#: Metrics compared pair-wise per task.
PAIRED_METRICS = (
    "swept_volume_m3",
    "path_length_m",
    "line_deviation_m",
    "screw_deviation_m",
    "rotation_path_rad",
    "time_to_converge_s",
)


def paired_differences(study: StudyResult, a: str, b: str) -> dict[str, Any]:
    """Per-task differences ``a − b`` over the tasks where both laws succeed.

    For each metric of :data:`PAIRED_METRICS`: ``n`` tasks, ``a_less`` (tasks where a < b),
    ``b_less``, ``ties``, median difference, median relative difference ``(a − b)/b``, and the
    two-sided exact sign-test p-value. ``all_tasks`` repeats the swept-volume count over every
    task, converged or not.
    """
    both = [t.index for t in study.tasks if study.run(t.index, a).success
            and study.run(t.index, b).success]  # fmt: skip
    out: dict[str, Any] = {"tasks_both_succeed": len(both)}
    for key in PAIRED_METRICS:
        va = np.array([getattr(study.run(i, a), key) for i in both], dtype=float)
        vb = np.array([getattr(study.run(i, b), key) for i in both], dtype=float)
        d = va - vb
        less, more = int(np.sum(d < 0)), int(np.sum(d > 0))
        out[key] = {
            "n": len(both),
            f"{a}_less": less,
            f"{b}_less": more,
            "ties": len(both) - less - more,
            "median_diff": float(np.median(d)) if d.size else None,
            "median_rel_diff": float(np.median(d / vb)) if d.size and np.all(vb > 0) else None,
            "sign_test_p": sign_test_p(less, more),
        }
    sa = np.array([study.run(t.index, a).swept_volume_m3 for t in study.tasks])
    sb = np.array([study.run(t.index, b).swept_volume_m3 for t in study.tasks])
    out["all_tasks"] = {
        "n": len(study.tasks),
        f"{a}_sweeps_less": int(np.sum(sa < sb)),
        f"{b}_sweeps_less": int(np.sum(sb < sa)),
    }
    return out


# --------------------------------------------------------------------------------------------
# Table, files, plots, scene
# --------------------------------------------------------------------------------------------


def _fmt(v: float | None, scale: float = 1.0, digits: int = 3) -> str:
    if v is None or not math.isfinite(v):
        return "n/a"
    x = v * scale
    return f"{x:.{digits}g}" if abs(x) < 1e-3 or abs(x) >= 1e4 else f"{x:.{digits}f}"


def summary_table(study: StudyResult) -> str:
    """The human-readable summary: medians per law (max for the torque ratio) and the paired
    swept-volume counts."""
    summ = study.summary()
    mode = "free rigid body" if study.rigid else study.robot
    head = (
        f"{mode}: {len(study.tasks)} tasks (seed {study.seed}; {len(study.rejected)} "
        f"unreachable candidates replaced), step targets, {study.duration_s:g} s at "
        f"dt = {study.dt_s * 1e3:g} ms, kp = {list(study.kp)}, kd = {list(study.kd)}"
    )
    rows: list[tuple[str, list[str]]] = [
        ("success rate (1 mm, 0.01 rad)",
         [f"{summ[law]['success_rate'] * 100:.0f} %" for law in study.laws]),
    ]  # fmt: skip
    for key, (label, unit, scale) in METRICS.items():
        stat = "max" if key == "torque_ratio_max" else "median"
        vals = [summ[law][key][stat] for law in study.laws]
        if all(v is None for v in vals):
            continue
        digits = 2 if key in ("qp_solve_us", "control_step_us") else 3
        rows.append((f"{label}, {stat} [{unit}]", [_fmt(v, scale, digits) for v in vals]))
    rows.append(
        (
            "swept volume, mean [cm³]",
            [_fmt(summ[law]["swept_volume_m3"]["mean"], 1e6) for law in study.laws],
        )
    )
    w = max(len(k) for k, _ in rows)
    lines = [head, f"{'':<{w}}  " + "  ".join(f"{law:>10}" for law in study.laws)]
    lines += [f"{k:<{w}}  " + "  ".join(f"{v:>10}" for v in vals) for k, vals in rows]
    for name, pair in study.paired().items():
        a, b = name.split("_vs_")
        sv = pair["swept_volume_m3"]
        if sv["n"]:
            lines.append(
                f"paired swept volume {a} vs {b}: {a} less in {sv[f'{a}_less']}/{sv['n']} tasks "
                f"(both converged), median {a}−{b} = {_fmt(sv['median_diff'], 1e6)} cm³ "
                f"({_fmt(sv['median_rel_diff'], 100, 2)} %), sign test p = "
                f"{_fmt(sv['sign_test_p'], 1, 2)}"
            )  # fmt: skip
    # qp_solve_us / control_step_us are wall-clock figures (not reproducible)
    return "\n".join(lines)


def write_csv(study: StudyResult, path) -> None:
    """Every run, one row each (RUN_FIELDS + the task's rotation and translation)."""
    import csv
    from pathlib import Path

    tasks = {t.index: t for t in study.tasks}
    with Path(path).open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*RUN_FIELDS, "task_rotation_deg", "task_translation_m"])
        for r in study.runs:
            t = tasks[r.task]
            row = ["" if v is None else v for v in (getattr(r, f) for f in RUN_FIELDS)]
            w.writerow([*row, math.degrees(t.rotation_rad), t.translation_m])


def representative_task(study: StudyResult, a: str = "dq", b: str = "geodesic") -> int:
    """The task whose relative swept-volume difference ``(a − b)/b`` is nearest the median one
    (over the tasks where both laws converge, else all tasks): a typical task, not a picked
    one."""
    if a not in study.laws or b not in study.laws:
        return study.tasks[0].index
    both = [t.index for t in study.tasks
            if study.run(t.index, a).success and study.run(t.index, b).success]  # fmt: skip
    idx = both or [t.index for t in study.tasks]
    rel = np.array([
        (study.run(i, a).swept_volume_m3 - study.run(i, b).swept_volume_m3)
        / study.run(i, b).swept_volume_m3
        for i in idx
    ])  # fmt: skip
    return idx[int(np.argmin(np.abs(rel - np.median(rel))))]


def box_plot(study: StudyResult, key: str, path) -> Any:
    """A box plot of metric ``key`` per law (PNG, matplotlib's Agg Figure API)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    label, unit, scale = METRICS[key]
    data = []
    for law in study.laws:
        v = [getattr(r, key) for r in study.runs if r.law == law]
        data.append(np.array([x * scale for x in v if x is not None], dtype=float))
    fig = Figure(figsize=(5.0, 3.6), dpi=110)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.boxplot(data, showfliers=False)
    ax.set_xticks(range(1, len(study.laws) + 1), labels=list(study.laws))
    for i, d in enumerate(data, start=1):
        if d.size:
            ax.plot(i + np.linspace(-0.12, 0.12, d.size), d, ".", alpha=0.5, ms=4)
    ax.set_ylabel(f"{label} [{unit}]")
    what = "free rigid body" if study.rigid else study.robot
    sub = " (converged runs)" if key == "time_to_converge_s" else ""
    ax.set_title(f"{what}, {len(study.tasks)} tasks{sub}", fontsize=9)
    ax.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    return path


def paired_plot(study: StudyResult, path, a: str = "dq", b: str = "geodesic") -> Any:
    """Per-task swept volume of ``a`` against ``b`` (left) and the histogram of the relative
    difference (right), over the tasks where both converge."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    both = [t.index for t in study.tasks
            if study.run(t.index, a).success and study.run(t.index, b).success]  # fmt: skip
    va = np.array([study.run(i, a).swept_volume_m3 for i in both]) * 1e6
    vb = np.array([study.run(i, b).swept_volume_m3 for i in both]) * 1e6
    fig = Figure(figsize=(9.0, 3.8), dpi=110)
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.subplots(1, 2)
    if len(both):
        lo, hi = min(va.min(), vb.min()), max(va.max(), vb.max())
        ax1.plot([lo, hi], [lo, hi], "k--", lw=0.8, label="equal")
        ax1.plot(vb, va, "o", ms=4, alpha=0.7)
        rel = 100.0 * (va - vb) / vb
        ax2.hist(rel, bins=max(5, min(30, len(rel) // 2)))
        ax2.axvline(0.0, color="k", lw=0.8)
        ax2.axvline(float(np.median(rel)), color="C3", lw=1.2, label="median")
        ax2.legend(fontsize=8)
    ax1.set_xlabel(f"{b} swept volume [cm³]")
    ax1.set_ylabel(f"{a} swept volume [cm³]")
    ax1.set_title(f"per task ({len(both)} tasks, both converged)", fontsize=9)
    ax1.grid(True, alpha=0.3)
    ax2.set_xlabel(f"({a} − {b}) / {b} [%]")
    ax2.set_ylabel("tasks")
    ax2.set_title(f"{a} sweeps less where < 0", fontsize=9)
    ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    return path


def path_plot(study: StudyResult, task: int, path) -> Any:
    """The TCP paths of every law on one task (three projections), with the straight line
    and the ScLERP screw path."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from dq_taskspace.geometry.dualquat import sclerp

    t = next(tk for tk in study.tasks if tk.index == task)
    s = np.linspace(0.0, 1.0, 200)
    screw = dq_translation(sclerp(np.broadcast_to(t.x_start, (200, 8)),
                                  np.broadcast_to(t.x_target, (200, 8)), s))  # fmt: skip
    p0, p1 = dq_translation(t.x_start), dq_translation(t.x_target)
    fig = Figure(figsize=(10.0, 3.6), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 3)
    for ax, (i, j) in zip(axes, ((0, 1), (0, 2), (1, 2)), strict=True):
        ax.plot([p0[i], p1[i]], [p0[j], p1[j]], "k--", lw=0.8, label="straight line")
        ax.plot(screw[:, i], screw[:, j], "k:", lw=1.0, label="screw (ScLERP)")
        for law in study.laws:
            pts = dq_translation(study.traces[(task, law)].x)
            ax.plot(pts[:, i], pts[:, j], lw=1.2, label=law)
        ax.plot(*p0[[i, j]], "ko", ms=4)
        ax.plot(*p1[[i, j]], "k*", ms=8)
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"task {task}: rotation {math.degrees(t.rotation_rad):.0f}°, "
                 f"translation {t.translation_m:.3f} m", fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path)
    return path


def write_scene(study: StudyResult, task: int, path) -> Any:
    """The Meshcat scene of one task with every law side by side (viz.write_scene_html)."""
    from dq_taskspace.robot.model import load_robot
    from dq_taskspace.viz import meshcat as viz

    runs = []
    for law in study.laws:
        tr = study.traces[(task, law)]
        runs.append({"name": law, "t": tr.t, "q": tr.q, "x": tr.x, "x_ref": tr.x_ref})
    return viz.write_scene_html(path, load_robot(study.robot), runs)


def write_outputs(
    study: StudyResult, out, *, plots: bool = True, scene: bool = True,
    scene_task: int | None = None,
) -> tuple[list[Any], list[str]]:  # fmt: skip
    """Write ``compare.json``, ``runs.csv``, the box plots (``box_<metric>.png``), the paired
    swept-volume plot, the path plot and (arm only) ``scene.html`` of one task into ``out``.

    Returns (written paths, notes). The scene needs :mod:`dq_taskspace.viz.meshcat`; without
    it (or on the rigid body, which has no joint trajectory) it is skipped with a note.
    """
    from pathlib import Path

    from dq_taskspace.report.jsonio import json_text, write_text_atomic

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Any] = []
    notes: list[str] = []
    p = out / "compare.json"
    write_text_atomic(p, json_text(study.to_json()))
    written.append(p)
    p = out / "runs.csv"
    write_csv(study, p)
    written.append(p)
    task = representative_task(study) if scene_task is None else int(scene_task)
    if task not in {t.index for t in study.tasks}:
        raise InvalidInput(
            f"scene-task: {task} is not one of the study's task indices "
            f"{[t.index for t in study.tasks]}",
            name="scene_task",
            value=task,
        )
    if plots:
        for key in METRICS:
            if any(getattr(r, key) is not None for r in study.runs):
                written.append(box_plot(study, key, out / f"box_{key}.png"))
        if "dq" in study.laws and "geodesic" in study.laws:
            written.append(paired_plot(study, out / "paired_swept_volume.png"))
        written.append(path_plot(study, task, out / f"paths_task{task}.png"))
    if scene:
        if study.rigid:
            notes.append("scene.html: skipped on the free rigid body (no joint trajectory)")
        else:
            try:
                written.append(write_scene(study, task, out / "scene.html"))
                notes.append(f"scene.html: task {task}, laws {', '.join(study.laws)}")
            except (ImportError, AttributeError) as exc:
                notes.append(f"scene.html: skipped, dq_taskspace.viz.meshcat not usable ({exc})")
    return written, notes
