"""One task of the comparison study, as it runs in a worker: the study's robot loaded once
(:class:`StudyRobot`), a :class:`Job`, and the runs of each law on the arm or on the free
rigid body (:func:`run_chunk`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from dq_taskspace.geometry.dualquat import quat_conj, quat_mul, rotation_angle
from dq_taskspace.studies.compare.cases import (
    Task,
    readonly,
)
from dq_taskspace.studies.compare.probe import StepProbe
from dq_taskspace.studies.compare.records import POS_TOL, ROT_TOL, VOXEL, RunRecord, Trace

__all__ = ["Job", "StudyRobot", "iter_chunk", "run_chunk"]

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
        from dq_taskspace.analysis.body_geometry import geometry_from_robot, with_samples

        full, _, collision = robot.source
        return cls(robot.config, full, collision, with_samples(geometry_from_robot(robot), VOXEL))

    def robot(self):
        """The study's :class:`~dq_taskspace.robot.model.Robot` (the same model and limits;
        no visual meshes)."""
        import pinocchio as pin

        from dq_taskspace.robot.model import Robot

        return Robot(self.config, _source=(self.model, pin.GeometryModel(), self.collision_model))


class Job(NamedTuple):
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
    plant: str = "pinocchio"


def _rotation_path(x: np.ndarray) -> float:
    q = x[:, :4]
    return float(np.sum(rotation_angle(quat_mul(quat_conj(q[:-1]), q[1:]))))


def _geometry_figures(x: np.ndarray, task: Task, geometry) -> dict[str, float | None]:
    from dq_taskspace.analysis.metrics import path_length, screw_deviation, straight_line_deviation
    from dq_taskspace.analysis.swept_volume import swept_volume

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


def _duration(job: Job) -> float:
    return job.task.duration_s if job.task.tracking else job.duration


def _arm_run(robot, job: Job, law_name: str, geometry) -> tuple[RunRecord, Trace]:
    from dq_taskspace.analysis.metrics import summarize_log
    from dq_taskspace.jobs.loop import LoopSpec, build_loop
    from dq_taskspace.sim.plant import PlantSpec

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
        plant=PlantSpec(job.plant),
        friction_compensation=job.plant == "mujoco",  # the plant has friction: compensate it
        torque_rate=False,  # the study's plain QP, as it was measured (docs/comparison.md)
    )
    # on the python backend the loop's controller (task-space route, no observer) runs inside
    # a probe that records the QP bounds and the realised task acceleration of every step; the
    # native closed loop calls no Python and records the same per step in its compiled loop
    probes: list[StepProbe] = []

    def probe(inner) -> StepProbe:
        probes.append(StepProbe(inner, round(duration / job.dt) + 1))
        return probes[-1]

    wrap = probe if job.backend == "python" else None
    loop = build_loop(spec, robot=robot, wrap=wrap)
    if wrap is None:
        loop.controller.record_probe()
    log = loop.run(duration)
    if not probes:
        probes.append(StepProbe.of_native(loop.controller, log.control_steps))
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


def _rigid_run(job: Job, law_name: str, geometry) -> tuple[RunRecord, Trace]:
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


def run_chunk(jobs: tuple[Job, ...]) -> list[tuple[int, list[RunRecord], list[Trace]]]:
    """Every law of each task of ``jobs`` (all for one robot), building the robot once for the
    chunk (the rigid body needs only the EE geometry). Module-level so that any executor can
    pickle it."""
    return list(iter_chunk(jobs))


def iter_chunk(jobs: Sequence[Job]):
    """Generator behind :func:`run_chunk`: yields (task index, records, traces) per task."""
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
