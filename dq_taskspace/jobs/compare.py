"""The comparison study: the dq, se3 and geodesic laws on the same regulation tasks.

``run_study(...)`` samples ``n`` regulation tasks, runs every law on every task with the same
gains, the same torque QP and the same limits, and returns one :class:`RunRecord` per
(task, law), a per-law summary and paired per-task differences.

Tasks
    :mod:`dq_taskspace.reference.tasks` samples them (start at the home posture at rest, a
    reachable target 30°–170° and 0.05–0.4 m away, task ``i`` seeded by ``(seed, i)``).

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
    (:func:`dq_taskspace.sim.rigid_body.simulate`, eq. 22, Crouch–Grossman order 2, dt = 1 ms,
    compiled on the native backend):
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

Statistics and reports
    :mod:`dq_taskspace.analysis.statistics` compares the laws pair by pair
    (:meth:`StudyResult.paired`); :mod:`dq_taskspace.report.comparison` writes the tables,
    the CSV and the Markdown report, :mod:`dq_taskspace.viz.compare_plots` the figures.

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
from concurrent.futures import FIRST_COMPLETED, CancelledError, Executor, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, fields
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np

from dq_taskspace._process import shutdown_pool, worker_init
from dq_taskspace.analysis.statistics import (
    ALPHA,
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    EXACT_MAX_N,
    PairedStat,
    describe,
    paired_stat,
    with_holm,
)
from dq_taskspace.errors import ClusterLost, InvalidInput
from dq_taskspace.geometry.dualquat import quat_conj, quat_mul, rotation_angle
from dq_taskspace.laws.base import validate_gain
from dq_taskspace.laws.registry import ARM_LAWS as _ARM_LAWS
from dq_taskspace.reference.tasks import (
    SamplingBounds,
    Task,
    TrackingDesign,
    readonly,
    sample_task,
    tracking_tasks,
)

__all__ = [
    "LAWS",
    "METRICS",
    "PAIRED_METRICS",
    "POS_TOL",
    "ROT_TOL",
    "RUN_FIELDS",
    "TIMING_FIELDS",
    "TRACKING_PAIRED_METRICS",
    "VOXEL",
    "RunRecord",
    "StudyResult",
    "StudyRobot",
    "Trace",
    "paired_differences",
    "run_study",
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
    "rms_position_error_m": ("RMS position error", "mm", 1e3),
    "max_position_error_m": ("max position error", "mm", 1e3),
    "rms_orientation_error_rad": ("RMS orientation error", "mrad", 1e3),
    "active_bound_fraction": ("steps with an active QP bound", "%", 100.0),
    "accel_miss_50ms": ("task-acceleration miss, first 50 ms", "%", 100.0),
    "accel_miss": ("task-acceleration miss, whole run", "%", 100.0),
    "torque_ratio_max": ("max |τ|/τ_limit", "-", 1.0),
    "torque_saturated_s": ("time at a torque limit", "s", 1.0),
    "qp_solve_us": ("QP solve time (median per run)", "µs", 1.0),
    "control_step_us": ("control step time (median per run)", "µs", 1.0),
}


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
    path_ratio: float | None
    """path_length_m / |t_target − t_start| (None: tracking)."""
    rotation_path_rad: float
    """Total rotation turned: Σ angle(q_i* q_{i+1}) [rad] (the geodesic needs rotation_rad)."""
    swept_volume_m3: float
    """Volume swept by the EE geometry (5 mm voxels) [m³]."""
    line_deviation_m: float | None
    """Largest distance of the TCP from the segment start → target [m] (None: tracking)."""
    screw_deviation_m: float | None
    """Largest distance of the TCP from the ScLERP screw path start → target [m] (None:
    tracking)."""
    rms_position_error_m: float
    """RMS over the logged rows of ``|t − t_ref|`` [m] (tracking error; for a step it is
    dominated by the transient)."""
    max_position_error_m: float
    """Largest ``|t − t_ref|`` [m]."""
    rms_orientation_error_rad: float
    """RMS of the angle of ``q_ref* q`` [rad]."""
    active_bound_fraction: float | None
    """Arm: fraction of the control steps whose QP solution had an active constraint row
    (torque, joint position/velocity/acceleration bounds) or fell back to the safe torque;
    None on the rigid body."""
    accel_miss_50ms: float | None
    """Arm: ``Σ‖a − a*‖ / Σ‖a*‖`` over the control steps of the first 50 ms, ``a* = ω̂̇*``
    the law's demanded body-twist derivative and ``a = J q̈ + J̇ q̇`` the one the QP's
    q̈ realises (6-vectors [rad/s², m/s²], Euclidean norm); 0 = the arm does what the law
    asks. None on the rigid body (a = a* exactly)."""
    accel_miss: float | None
    """Arm: the same over the whole run."""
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
    qp_inaccurate: int | None
    """Control steps whose QP answer was used unverified (status ``"inaccurate"``; None on the
    rigid body)."""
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


@dataclass(frozen=True, eq=False)
class StudyResult:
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
    tolerance: tuple[float, float] = (POS_TOL, ROT_TOL)
    """Success tolerances (position [m], orientation [rad])."""
    tracking: TrackingDesign | None = None
    """The tracking design (None: regulation tasks)."""
    backend: str = "python"
    """The backend the runs took (``python`` or ``native``; on the rigid body the compiled
    integrator, :func:`dq_taskspace.native.rigid_simulate`)."""
    executor: str = "local"
    """What ran the tasks: ``local`` (this process or local worker processes), ``executor``
    (a caller's Executor) or ``dask <address>``."""

    @property
    def paired_metrics(self) -> tuple[str, ...]:
        """The metrics compared pair-wise (:data:`PAIRED_METRICS` or
        :data:`TRACKING_PAIRED_METRICS`)."""
        return TRACKING_PAIRED_METRICS if self.tracking is not None else PAIRED_METRICS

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

    @cached_property
    def paired_stats(self) -> dict[str, dict[str, PairedStat]]:
        """``{"<a>_vs_<b>": {metric: PairedStat}}`` for every pair of the study's laws (in the
        study's law order) and every metric of :data:`PAIRED_METRICS`, the Holm correction
        taken across all of them (:mod:`dq_taskspace.analysis.statistics`). Computed once."""
        flat = {
            (f"{a}_vs_{b}", key): st
            for a, b in itertools.combinations(self.laws, 2)
            for key, st in paired_differences(self, a, b).items()
        }
        out: dict[str, dict[str, PairedStat]] = {}
        for (pair, key), st in with_holm(flat).items():
            out.setdefault(pair, {})[key] = st
        return out

    def paired(self) -> dict[str, Any]:
        """The JSON form of :attr:`paired_stats`, plus per pair ``tasks_both_succeed`` and
        ``all_tasks`` (the swept-volume counts over every task, converged or not)."""
        out: dict[str, Any] = {}
        for pair, stats in self.paired_stats.items():
            a, b = pair.split("_vs_")
            entry: dict[str, Any] = {"tasks_both_succeed": next(iter(stats.values())).n}
            entry.update((key, st.as_dict()) for key, st in stats.items())
            sa = np.array([self.run(t.index, a).swept_volume_m3 for t in self.tasks])
            sb = np.array([self.run(t.index, b).swept_volume_m3 for t in self.tasks])
            entry["all_tasks"] = {
                "n": len(self.tasks),
                f"{a}_sweeps_less": int(np.sum(sa < sb)),
                f"{b}_sweeps_less": int(np.sum(sb < sa)),
            }
            out[pair] = entry
        return out

    def to_json(self) -> dict[str, Any]:
        """The JSON of ``dq-taskspace compare`` (issue 7 contract + extras)."""
        return {
            "robot": self.robot,
            "mode": "rigid_body" if self.rigid else "arm",
            "backend": self.backend,
            "tasks": len(self.tasks),
            "seed": self.seed,
            "duration_s": self.duration_s,
            "dt_s": self.dt_s,
            "reference": (
                "step (PoseTarget, ramp 0)"
                if self.tracking is None
                else "tracking (circle / figure8 after a min-jerk ramp)"
            ),
            "tracking": None if self.tracking is None else asdict(self.tracking),
            "reference_governor": self.governor,
            "controller": None
            if self.rigid
            else {
                "route": "screw: the law's task-space acceleration through the torque QP "
                "(no joint-space IK route)",
                "disturbance_observer": False,
                "reference_governor": self.governor,
                "backend": self.backend,
            },
            "executor": self.executor,
            "kp": list(self.kp),
            "kd": list(self.kd),
            "success_tolerance": {
                "position_m": self.tolerance[0],
                "orientation_rad": self.tolerance[1],
            },
            "voxel_m": VOXEL,
            "sampling": asdict(self.bounds),
            "laws": self.summary(),
            "paired": self.paired(),
            "statistics": {
                "paired_test": "Wilcoxon signed-rank on a − b, two-sided, zeros dropped "
                f"(exact for <= {EXACT_MAX_N} untied differences, else normal approximation "
                "with tie correction)",
                "sign_test": "exact binomial, two-sided, ties dropped",
                "ci95": f"paired bootstrap (tasks resampled), percentile, {BOOTSTRAP_RESAMPLES} "
                f"resamples, numpy default_rng({BOOTSTRAP_SEED}), median of (a − b)/b",
                "holm": "Holm step-down over every pair x metric of this study",
                "measurable": f"holm_p < {ALPHA} and ci95 excludes 0",
            },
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
                    "q_start": None if t.q_start is None else t.q_start.tolist(),
                    "reference": t.reference,
                    "period_s": t.period_s,
                    "start": t.start,
                }
                for t in self.tasks
            ],
            "runs": [r.as_dict() for r in self.runs],
        }


# --------------------------------------------------------------------------------------------
# One task (runs in a worker)
# --------------------------------------------------------------------------------------------


class StudyRobot(NamedTuple):
    """A study's robot, loaded once: its config, its full Pinocchio model and collision model
    (the URDF and its meshes are not parsed again in every worker; the visual meshes are left
    out), and the EE geometry with its body samples for :data:`VOXEL` already computed
    (:func:`sweep.with_samples`). What the workers get (pickled once per chunk of jobs); pass
    one as :func:`run_study`'s ``robot`` to share it between studies (``scripts/compare_laws``
    runs seven)."""

    config: Any
    model: Any
    collision_model: Any
    geometry: Any

    @classmethod
    def load(cls, name_or_path: Any) -> StudyRobot:
        """The StudyRobot of a robot name or TOML path (:func:`~dq_taskspace.load_robot`)."""
        from dq_taskspace.robot.model import load_robot

        return cls.of(load_robot(name_or_path))

    @classmethod
    def of(cls, robot) -> StudyRobot:
        """The StudyRobot of a loaded nominal :class:`~dq_taskspace.robot.model.Robot`."""
        from dq_taskspace.analysis.sweep import geometry_from_robot, with_samples

        full, _, collision = robot.source
        return cls(robot.config, full, collision, with_samples(geometry_from_robot(robot), VOXEL))

    def robot(self):
        """The study's :class:`~dq_taskspace.robot.model.Robot` (the same model and limits;
        no visual meshes)."""
        import pinocchio as pin

        from dq_taskspace.robot.model import Robot

        return Robot(self.config, _source=(self.model, pin.GeometryModel(), self.collision_model))


class _Job(NamedTuple):
    robot: StudyRobot
    task: Task
    laws: tuple[str, ...]
    duration: float
    dt: float
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    rigid: bool
    trace_every: int
    governor: bool = False
    backend: str = "python"
    tolerance: tuple[float, float] = (POS_TOL, ROT_TOL)


def _rotation_path(x: np.ndarray) -> float:
    q = x[:, :4]
    return float(np.sum(rotation_angle(quat_mul(quat_conj(q[:-1]), q[1:]))))


def _geometry_figures(x: np.ndarray, task: Task, geometry) -> dict[str, float | None]:
    from dq_taskspace.analysis.metrics import path_length, screw_deviation, straight_line_deviation
    from dq_taskspace.analysis.sweep import swept_volume

    length = path_length(x)
    out: dict[str, float | None] = {
        "path_length_m": length,
        "rotation_path_rad": _rotation_path(x),
        "swept_volume_m3": swept_volume(geometry, x, VOXEL).volume_m3,
    }
    if task.tracking:  # a closed curve: no straight line or screw path to deviate from
        out.update(path_ratio=None, line_deviation_m=None, screw_deviation_m=None)
    else:
        out.update(
            path_ratio=length / task.translation_m,
            # the segment start -> target: append the target (it adds no deviation of its own)
            line_deviation_m=straight_line_deviation(np.vstack([x, task.x_target])),
            screw_deviation_m=screw_deviation(x, task.x_start, task.x_target),
        )
    return out


def _convergence(task: Task, t, pos, rot, qp_failures: int | None,
                 tolerance: tuple[float, float]) -> dict[str, Any]:  # fmt: skip
    """Regulation: success = converged (within ``tolerance``, default :data:`POS_TOL`,
    :data:`ROT_TOL`); tracking: success = the run never fell back on the QP's safe torque
    (time to converge: None)."""
    from dq_taskspace.analysis.metrics import time_to_converge

    if task.tracking:
        tc, ok = None, not qp_failures
    else:
        tc = time_to_converge(t, pos, rot, *tolerance)
        ok = tc is not None
    return {
        "success": ok,
        "time_to_converge_s": tc,
        "final_position_error_m": float(pos[-1]),
        "final_orientation_error_rad": float(rot[-1]),
        "rms_position_error_m": float(np.sqrt(np.mean(np.square(pos)))),
        "max_position_error_m": float(np.max(pos)),
        "rms_orientation_error_rad": float(np.sqrt(np.mean(np.square(rot)))),
    }


class _StepProbe:
    """A :class:`~dq_taskspace.control.base.Controller` around the study's controller that
    records, per control step, whether the QP had an active constraint (or fell back) and the
    demanded and realised body-twist derivatives: ``a* = law.accel``, ``a = J q̈ + J̇ q̇``
    (LOCAL, [rad/s², m/s²]) with the QP's q̈ (the plant is the controller's model here, so
    this is the acceleration the arm gets). Composition, not a subclass: torques, references
    and logs are the inner controller's, bit for bit."""

    def __init__(self, inner, n: int) -> None:
        self._inner = inner
        self.t = np.full(n, np.nan)
        self.active = np.zeros(n, dtype=bool)
        self.demand = np.zeros(n)
        self.miss = np.zeros(n)
        self.k = 0

    @property
    def robot(self):
        return self._inner.robot

    @property
    def last_qp(self):
        return self._inner.last_qp

    @property
    def last_ref(self):
        return self._inner.last_ref

    @property
    def lambda_switches(self) -> int:
        return self._inner.lambda_switches

    def reference(self, t: float):
        return self._inner.reference(t)

    def reset(self) -> None:
        self._inner.reset()
        self.k = 0

    def __call__(self, t: float, state) -> np.ndarray:
        tau = self._inner(t, state)
        self.record(t, self._inner.last_qp, self._inner.last_law.accel, state.J, state.Jdot_qdot)
        return tau

    def record(self, t: float, res, demand: np.ndarray, J: np.ndarray, Jdot_qdot: np.ndarray):
        """Record one control step: its QPResult ``res``, the law's demand ``a*`` (6,), the
        LOCAL Jacobian ``J`` (6, nv) and ``J̇ q̇`` (6,) of its state."""
        k = self.k
        if k < self.t.size:
            self.t[k] = t
            self.active[k] = res.fallback or bool(res.active_constraints)
            self.demand[k] = math.sqrt(float(demand @ demand))
            d = J @ res.qdd + Jdot_qdot - demand
            self.miss[k] = math.sqrt(float(d @ d))
        self.k = k + 1

    @classmethod
    def of_native(cls, controller, steps: int) -> _StepProbe:
        """The probe of a native closed loop (which calls no Python): ``controller``'s
        :meth:`~dq_taskspace.native.NativeController.probe` of its last run (recorded with
        :meth:`~dq_taskspace.native.NativeController.record_probe` on), taken inside the
        compiled loop per control step with the same quantities as :meth:`record` (its native
        State's ``J`` and ``J̇ q̇``, the QP's q̈, the law's a*); ``steps``, the run's control
        steps, which it must hold."""
        log = controller.probe()
        n = log.t.size
        if n != steps:
            raise RuntimeError(f"the native probe holds {n} control steps, the run had {steps}")
        probe = cls(controller, n)
        probe.t[:] = log.t
        probe.active[:] = log.active
        probe.demand[:] = log.demand
        probe.miss[:] = log.miss
        probe.k = n
        return probe

    def figures(self, window: float = 0.05) -> dict[str, float | None]:
        """``active_bound_fraction``, ``accel_miss_50ms``, ``accel_miss`` (RunRecord)."""
        k = min(self.k, self.t.size)
        if k == 0:
            return {"active_bound_fraction": None, "accel_miss_50ms": None, "accel_miss": None}
        t, dem, miss = self.t[:k], self.demand[:k], self.miss[:k]
        early = t < t[0] + window - 1e-12

        def ratio(m: np.ndarray) -> float | None:
            den = float(dem[m].sum())
            return float(miss[m].sum()) / den if den > 0 else None

        return {
            "active_bound_fraction": float(self.active[:k].mean()),
            "accel_miss_50ms": ratio(early),
            "accel_miss": ratio(np.ones(k, dtype=bool)),
        }


def _duration(job: _Job) -> float:
    return job.task.duration_s if job.task.tracking else job.duration


def _arm_run(robot, job: _Job, law_name: str, geometry) -> tuple[RunRecord, Trace]:
    from dq_taskspace.analysis.metrics import summarize_log
    from dq_taskspace.jobs.loop import LoopSpec, build_loop

    task = job.task
    duration = _duration(job)
    spec = LoopSpec(
        law=law_name,
        kp=job.kp,
        kd=job.kd,
        reference=task.trajectory(),
        q0=None if task.q_start is None else tuple(task.q_start),
        dt=job.dt,
        governor=job.governor,
        backend=job.backend,
    )
    # on the python backend the loop's controller (task-space route, no observer) runs inside
    # a probe that records the QP bounds and the realised task acceleration of every step; the
    # native closed loop calls no Python and records the same per step in its compiled loop
    probes: list[_StepProbe] = []

    def probe(inner) -> _StepProbe:
        probes.append(_StepProbe(inner, round(duration / job.dt) + 1))
        return probes[-1]

    wrap = probe if job.backend == "python" else None
    loop = build_loop(spec, robot=robot, wrap=wrap)
    if wrap is None:
        loop.controller.record_probe()
    log = loop.run(duration)
    if not probes:
        probes.append(_StepProbe.of_native(loop.controller, log.control_steps))
    figures = probes[0].figures()
    m = summarize_log(log, robot.tau_limit)
    solve = log.qp_solve_us[np.isfinite(log.qp_solve_us)]
    rec = RunRecord(
        task=task.index,
        law=law_name,
        **_convergence(task, log.t, log.pos_err, log.rot_err, m.qp_failures, job.tolerance),
        **_geometry_figures(log.x, task, geometry),
        **figures,
        torque_ratio_max=m.torque_ratio_max,
        torque_saturated_s=m.torque_saturated_s,
        qp_solve_us=float(np.median(solve)) if solve.size else None,
        control_step_us=m.control_step_us["median"],
        qp_failures=m.qp_failures,
        qp_inaccurate=m.qp_inaccurate,
        lambda_switches=m.lambda_switches,
    )
    e = job.trace_every
    trace = Trace(
        readonly(log.t[::e]), readonly(log.q[::e]), readonly(log.x[::e]),
        readonly(log.x_ref[::e]),
    )  # fmt: skip
    return rec, trace


def _rigid_run(job: _Job, law_name: str, geometry) -> tuple[RunRecord, Trace]:
    from dq_taskspace.analysis.metrics import pose_errors
    from dq_taskspace.laws import make_law
    from dq_taskspace.sim.rigid_body import simulate

    task = job.task
    law = make_law(law_name, job.kp, job.kd)
    if task.tracking:
        res = simulate(law, task.x_start, duration=_duration(job), dt=job.dt,
                       reference=task.trajectory(), backend=job.backend)  # fmt: skip
    else:
        res = simulate(law, task.x_start, duration=job.duration, dt=job.dt, target=task.x_target,
                       backend=job.backend)  # fmt: skip
    pos, rot = pose_errors(res.x, res.x_ref)
    rec = RunRecord(
        task=task.index,
        law=law_name,
        **_convergence(task, res.t, pos, rot, None, job.tolerance),
        **_geometry_figures(res.x, task, geometry),
        active_bound_fraction=None,
        accel_miss_50ms=None,
        accel_miss=None,
        torque_ratio_max=None,
        torque_saturated_s=None,
        qp_solve_us=None,
        control_step_us=None,
        qp_failures=None,
        qp_inaccurate=None,
        lambda_switches=int(res.lambda_switches),
    )
    e = job.trace_every
    trace = Trace(readonly(res.t[::e]), None, readonly(res.x[::e]), readonly(res.x_ref[::e]))
    return rec, trace


def _run_chunk(jobs: tuple[_Job, ...]) -> list[tuple[int, list[RunRecord], list[Trace]]]:
    """Every law of each task of ``jobs`` (all for one robot), building the robot once for the
    chunk (the rigid body needs only the EE geometry). Module-level so that any executor can
    pickle it."""
    return list(_iter_chunk(jobs))


def _iter_chunk(jobs: Sequence[_Job]):
    """Generator behind :func:`_run_chunk`: yields (task index, records, traces) per task."""
    robot = None if all(j.rigid for j in jobs) else jobs[0].robot.robot()
    geometry = jobs[0].robot.geometry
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
# Summaries
# --------------------------------------------------------------------------------------------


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
        out[key] = describe([getattr(r, key) for r in runs])
    out["qp_failures"] = sum(r.qp_failures or 0 for r in runs)
    out["qp_inaccurate"] = sum(r.qp_inaccurate or 0 for r in runs)
    out["lambda_switches"] = sum(r.lambda_switches for r in runs)
    return out


#: Metrics compared pair-wise per task.
PAIRED_METRICS = (
    "swept_volume_m3",
    "path_length_m",
    "line_deviation_m",
    "screw_deviation_m",
    "rotation_path_rad",
    "time_to_converge_s",
)

#: Metrics compared pair-wise per tracking task (no straight line, screw path or convergence
#: time on a closed curve).
TRACKING_PAIRED_METRICS = (
    "swept_volume_m3",
    "path_length_m",
    "rms_position_error_m",
    "max_position_error_m",
    "rms_orientation_error_rad",
)


def paired_differences(study: StudyResult, a: str, b: str) -> dict[str, PairedStat]:
    """Per-task comparisons ``a`` against ``b`` over the tasks where both laws succeed, one
    :class:`~dq_taskspace.analysis.statistics.PairedStat` per metric of
    :data:`PAIRED_METRICS` (without the Holm correction, which needs the whole study:
    :meth:`StudyResult.paired_stats`)."""
    both = [t.index for t in study.tasks if study.run(t.index, a).success
            and study.run(t.index, b).success]  # fmt: skip
    out: dict[str, PairedStat] = {}
    for key in study.paired_metrics:
        va = [getattr(study.run(i, a), key) for i in both]
        vb = [getattr(study.run(i, b), key) for i in both]
        out[key] = paired_stat(a, b, key, va, vb)
    return out


# --------------------------------------------------------------------------------------------
# The study
# --------------------------------------------------------------------------------------------


def _execute(
    jobs: list[_Job], pool: Executor | None, bar, n_workers: int,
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
        for i, recs, trs in _iter_chunk(jobs):
            out[i] = (recs, trs)
            bar.update()
        return out
    pending = {pool.submit(_run_chunk, c) for c in chunks}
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
            compiled closed loop records it per control step (:meth:`_StepProbe.of_native`).
        tracking: run the tracking tasks of this design instead of sampled regulation tasks
            (``n_tasks``, ``duration`` and the reachability replacement do not apply; each
            task runs for its ramp + period; ``task_indices`` selects among them).
        tolerance: success tolerances of a regulation run (position [m], orientation
            [rad]), both > 0; default 1 mm and 0.01 rad.
        scheduler: the address of a Dask distributed scheduler (``tcp://host:port``): the
            tasks run on its workers (``pip install 'dq-taskspace[cluster]'``), chunked by
            their total thread count; exclusive with ``executor`` and ``workers``.

    Whatever runs the tasks (this process, local processes, a caller's executor, a Dask
    cluster) every task's figures are the same: each depends only on its task and the
    settings, and results are put back in task order.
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
    cap = candidate_cap(n_tasks) if max_candidates is None else int(max_candidates)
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
    from dq_taskspace.native import resolve_backend

    backend = resolve_backend(backend)
    if backend == "native":
        importlib.import_module("dq_taskspace.native")
    if isinstance(robot, StudyRobot):
        shipped, rob = robot, robot.robot()
    else:
        rob = load_robot(robot)
        shipped = StudyRobot.of(rob)
    kp_t = validate_gain(rob.config.kp if kp is None else kp, "kp")
    kd_t = validate_gain(rob.config.kd if kd is None else kd, "kd")

    design = tracking_tasks(rob, tracking, seed, bounds) if tracking is not None else None
    if design is not None:
        if task_indices is None:
            task_indices = [t.index for t in design]
        elif max(task_indices) >= len(design):
            raise InvalidInput(f"task_indices: the tracking design has tasks 0 … "
                               f"{len(design) - 1}, got {task_indices!r}",
                               name="task_indices")  # fmt: skip
        n_tasks = len(task_indices)

    def job(i: int) -> _Job:
        task = design[i] if design is not None else sample_task(rob, seed, i, bounds)
        return _Job(shipped, task, laws, float(duration), float(dt), kp_t, kd_t,
                    bool(rigid), int(trace_every), bool(governor), backend, tol)  # fmt: skip

    cluster = None
    if scheduler is not None:
        from dq_taskspace.jobs.cluster import connect

        cluster = connect(scheduler, flag="scheduler")
        executor, n_workers = cluster.executor, cluster.threads
        ran_on = f"dask {scheduler}"
    else:
        n_workers = (os.cpu_count() or 1) if workers is None else int(workers)
        ran_on = "local" if executor is None else "executor"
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
        tolerance=tol,
        tracking=tracking,
        backend=backend,
        executor=ran_on,
    )
