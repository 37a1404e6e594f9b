"""A scripted task-space tracking run on an arm: the job behind ``track``, ``demo`` and ``compare``.

``run_track(TrackSpec(...))`` assembles the closed loop with
:func:`~dq_taskspace.jobs.loop.build_loop` (robot ``robots/<name>.toml``, the reference of
:mod:`dq_taskspace.trajectories.trajectory` starting at the arm's initial end-effector pose, the
law, the torque QP, the controller and the simulator with the faults), warns about references
beyond the arm's reach, runs the loop and returns the logs and the figures. ``write_outputs``
writes ``metrics.json``, the PNG plots, ``run.npz`` and the Meshcat ``scene.html`` into a
directory (:mod:`dq_taskspace.jobs.track_outputs`); the spec and the result are
:mod:`dq_taskspace.jobs.track_spec`.

Frames: poses are unit dual quaternions ``T_base_ee`` (DESIGN.md §3); ``TrackSpec.target`` is
``[x, y, z, qw, qx, qy, qz]`` in the base frame (the command line's form).
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from dq_taskspace.analysis.metrics import (
    TrackMetrics,
    summarize_log,
)
from dq_taskspace.errors import InvalidInput
from dq_taskspace.geometry.dualquat import dq_translation
from dq_taskspace.jobs.loop import build_loop, collision_model
from dq_taskspace.jobs.track_outputs import (  # noqa: F401 (kept importable from here)
    OUTPUT_NAMES,
    backend_row,
    contacts_json,
    format_rows,
    plant_json,
    plant_physics,
    plant_row,
    run_for_viz,
    summary_rows,
    summary_table,
    torque_rate_json,
    torque_rate_row,
    track_json,
    write_outputs,
    write_run_files,
    write_track_scene,
)
from dq_taskspace.jobs.track_spec import FALLBACK_LIMIT, TrackResult, TrackSpec
from dq_taskspace.laws import ARM_LAWS  # noqa: F401 (kept importable from here)
from dq_taskspace.robot.model import Robot, load_robot
from dq_taskspace.sim.arm import SimLog
from dq_taskspace.trajectories.trajectory import Trajectory

__all__ = [
    "FALLBACK_LIMIT",
    "FallbackWarning",
    "TrackResult",
    "TrackSpec",
    "WorkspaceWarning",
    "fallback_message",
    "fallback_warning",
    "figure_notes",
    "format_rows",
    "run_track",
    "simulate_and_measure",
    "summary_rows",
    "track_json",
    "write_outputs",
    "write_run_files",
]


class FallbackWarning(UserWarning):
    """The torque QP failed in more than :data:`FALLBACK_LIMIT` of the control steps: those
    steps applied the safe torque, so the run did not track the reference."""


class WorkspaceWarning(UserWarning):
    """A target lies outside the arm's reach; the controller stays stable but cannot get there."""


class CollisionWarning(WorkspaceWarning):
    """A body of the arm came inside an obstacle or touched another body during the run
    (measured on the raw meshes, :mod:`dq_taskspace.jobs.clearance`)."""


def check_holdable(plant: Robot, q0: np.ndarray, spec: TrackSpec) -> None:
    """Refuse a run whose torque limits cannot even hold the arm against gravity at q0: no
    controller (and no safe torque) could keep it from falling."""
    g = np.abs(plant.gravity(q0))
    bad = g > plant.tau_limit
    if np.any(bad):
        j = int(np.flatnonzero(bad)[0])
        need = (
            f"joint {j + 1} needs {g[j]:.3g} N·m against gravity at q0 but its limit is "
            f"{plant.tau_limit[j]:.3g} N·m: the arm cannot be held"
        )
        if spec.torque_scale < 1.0 or spec.payload > 0.0:
            name = "torque_scale" if spec.torque_scale < 1.0 else "payload"
            raise InvalidInput(
                f"{name}: with the torque limits scaled by {spec.torque_scale:g} and a payload of "
                f"{spec.payload:g} kg, {need}",
                name=name,
                value=getattr(spec, name),
            )
        from dq_taskspace.errors import ConfigError

        cfg = plant.config  # neither flag: the robot file's own limits
        raise ConfigError(f"{cfg.path or cfg.name}: key 'torque_limit_scale': "
                          f"{cfg.torque_limit_scale:g}: {need}", path=cfg.path,
                          key="torque_limit_scale", value=cfg.torque_limit_scale)  # fmt: skip


def _check_reference(robot: Robot, traj: Trajectory, spec: TrackSpec) -> str | None:
    """Sample the reference over the run: a non-finite sample is an error (a parameter too
    large or too small for floating point); positions beyond the arm's reach give a warning."""
    ts = np.linspace(0.0, spec.duration, 201)
    with np.errstate(all="ignore"):
        x, tw, dtw = traj.sample(ts)
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(tw)) and np.all(np.isfinite(dtw))):
        raise InvalidInput(
            f"trajectory: the {spec.trajectory!r} reference is not finite over the run "
            f"(radius {spec.radius!r}, period {spec.period!r}, velocity {spec.velocity!r}, "
            f"ramp {spec.ramp!r})",
            name="trajectory",
            value=spec.trajectory,
        )
    if spec.trajectory == "pose":
        return None  # the target itself is checked by _check_workspace
    origin = np.asarray(robot.model.jointPlacements[1].translation)
    with np.errstate(all="ignore"):
        d = np.linalg.norm(dq_translation(x) - origin, axis=1)
    if not np.all(np.isfinite(d)):
        raise InvalidInput(
            f"trajectory: the {spec.trajectory!r} reference leaves the floating-point range "
            f"(radius {spec.radius!r}, velocity {spec.velocity!r})",
            name="trajectory",
            value=spec.trajectory,
        )
    r = reach_radius(robot)
    k = int(np.argmax(d))
    if d[k] > r:
        return (
            f"the {spec.trajectory} reference goes {d[k]:.3f} m from the arm's base at "
            f"t = {ts[k]:.2f} s, beyond its reach of {r:.3f} m: it cannot be tracked there; "
            "the controller stays stable and lags"
        )
    return None


def reach_radius(robot: Robot) -> float:
    """An upper bound of the end-effector's distance from the first joint axis origin [m]:
    the sum of the lengths of the kinematic chain's links (joint placements) plus the
    end-effector frame offset."""
    model = robot.model
    total = 0.0
    for j in range(2, model.njoints):
        total += float(np.linalg.norm(model.jointPlacements[j].translation))
    total += float(np.linalg.norm(model.frames[robot.frame_id].placement.translation))
    return total


def _check_workspace(robot: Robot, target7: np.ndarray) -> str | None:
    origin = np.asarray(robot.model.jointPlacements[1].translation)
    d = float(np.linalg.norm(target7[:3] - origin))
    r = reach_radius(robot)
    if d > r:
        return (
            f"target {target7[:3].tolist()} is {d:.3f} m from the arm's base, beyond its reach "
            f"of {r:.3f} m: it cannot be reached; the controller stays stable and stops short"
        )
    return None


def run_track(
    spec: TrackSpec,
    *,
    robot: Robot | None = None,
    swept: bool = True,
    viewer: Any = None,
    clearance: bool = True,
) -> TrackResult:
    """Run ``spec`` in closed loop and compute its figures.

    Args:
        spec: the run.
        robot: a robot to reuse (must be the one ``spec.robot`` names); loaded when None.
        swept: compute the end effector's swept volume (5 mm voxels).
        clearance: measure the self distances on the raw meshes after the run (with the
            whole-arm rows; :mod:`dq_taskspace.jobs.clearance`).
        viewer: an object with ``callback(t, q)`` (a live Meshcat stream,
            :class:`dq_taskspace.viz.meshcat.LiveView`), or None.
    """
    if not isinstance(spec, TrackSpec):
        raise InvalidInput(f"spec: expected a TrackSpec, got {spec!r}", name="spec", value=spec)
    if robot is not None and not isinstance(robot, Robot):
        raise InvalidInput(f"robot: expected a Robot (load_robot(name)) or None, got "
                           f"{type(robot).__name__}; a robot name goes in TrackSpec(robot=...)",
                           name="robot", value=robot)  # fmt: skip
    if robot is not None:
        _check_same_robot(spec, robot)
    base = robot if robot is not None else load_robot(spec.robot)
    notes: list[str] = []
    t7 = spec.target7()
    if t7 is not None:
        msg = _check_workspace(base, t7)
        if msg:
            warnings.warn(msg, WorkspaceWarning, stacklevel=2)
            notes.append(msg)
    loop = build_loop(
        spec.loop_spec(),
        robot=base,
        on_control_step=None if viewer is None else viewer.callback,
    )
    traj, plant = loop.trajectory, loop.plant
    check_holdable(plant, loop.q0, spec)
    route = route_reason = None
    if loop.route is not None:
        route, route_reason = loop.route.route, loop.route.reason
        if loop.route.fallback:
            warnings.warn(route_reason, WorkspaceWarning, stacklevel=2)
            notes.append(route_reason)
        T = getattr(traj, "duration", 0.0)
        if route == "joint" and T > spec.duration:
            msg = (
                f"the joint route takes {T:.2f} s (joint velocity and acceleration limits), "
                f"longer than the run's {spec.duration:g} s: the target is not reached"
            )
            warnings.warn(msg, WorkspaceWarning, stacklevel=2)
            notes.append(msg)
    msg = _check_reference(base, traj, spec)
    if msg:
        warnings.warn(msg, WorkspaceWarning, stacklevel=2)
        notes.append(msg)
    log, metrics, sv = simulate_and_measure(loop, base, spec.duration, notes, swept=swept)
    clear = None
    if clearance and collision_model(loop.spec, loop.robot) == "whole_arm":
        from dq_taskspace.jobs.clearance import measure_clearance

        clear = measure_clearance(base, (), log.t, log.q, self_collision=spec.self_collision)
        for msg in clear.messages:
            warnings.warn(msg, CollisionWarning, stacklevel=2)
            notes.append(msg)
    observer = loop.observer
    stats = None if observer is None else observer.stats()
    return TrackResult(spec, plant, traj, log, metrics, sv, tuple(notes), loop.backend, stats,
                       route, route_reason, notes=run_notes(loop, spec, log),
                       backend_note=loop.backend_note, contacts=loop.contacts(),
                       clearance=clear)  # fmt: skip


def run_notes(loop: Any, spec: Any, log: SimLog) -> tuple[str, ...]:
    """The ``notes`` of a run: why the Python backend ran (``loop.backend_note``), then how
    to read the figures (:func:`figure_notes`)."""
    first = () if loop.backend_note is None else (loop.backend_note,)
    return (*first, *figure_notes(spec, log))


def simulate_and_measure(
    loop: Any, robot: Robot, duration: float, notes: list[str], *, swept: bool = True,
    log: SimLog | None = None,
) -> tuple[SimLog, TrackMetrics, Any]:  # fmt: skip
    """Run ``loop`` (a :class:`~dq_taskspace.jobs.loop.Loop`) for ``duration`` s and measure
    it: (log, metrics, swept volume of ``robot``'s end-effector geometry at 5 mm voxels, None
    unless ``swept``). The swept volume follows the keyframes taken at every simulation step
    (:attr:`SimLog.x_sweep <dq_taskspace.sim.arm.SimLog.x_sweep>`), so it does not depend on
    ``log_every``; the path length likewise (:func:`summarize_log`). A run that mostly fell
    back (:func:`fallback_warning`) warns a :class:`FallbackWarning` and appends the message to
    ``notes``. Shared by ``track`` and the scenario runner (``log``: a run already made, to
    measure instead of running ``loop``)."""
    log = loop.run(duration) if log is None else log
    metrics = summarize_log(log, loop.plant.tau_limit)
    msg = fallback_warning(log)
    if msg:
        warnings.warn(msg, FallbackWarning, stacklevel=3)
        notes.append(msg)
    msg = contact_warning(loop.contacts())
    if msg:
        warnings.warn(msg, ContactWarning, stacklevel=3)
        notes.append(msg)
    sv = None
    if swept:
        from dq_taskspace.analysis.body_geometry import geometry_from_robot
        from dq_taskspace.analysis.swept_volume import swept_volume

        sv = swept_volume(geometry_from_robot(robot), log.x if log.x_sweep is None else log.x_sweep)
    return log, metrics, sv


class ContactWarning(UserWarning):
    """The arm touched an obstacle (the MuJoCo plant simulates contact)."""


def contact_warning(contacts: Any) -> str | None:
    """The warning of a run whose arm touched an obstacle (a
    :class:`~dq_taskspace.sim.plant.ContactReport` with contact steps), None otherwise."""
    if contacts is None or contacts.steps == 0:
        return None
    return (
        f"the arm touched an obstacle in {contacts.steps} plant steps (largest contact force "
        f"{contacts.max_force_n:.3g} N; bodies: {', '.join(contacts.bodies)})"
    )


def fallback_warning(log: SimLog) -> str | None:
    """The warning of a run whose torque QP failed in more than :data:`FALLBACK_LIMIT` of its
    control steps (None otherwise): those steps applied the safe torque, not the task."""
    return fallback_message(log.fallback_count, log.control_steps)


def fallback_message(fallbacks: int, control_steps: int) -> str | None:
    """:func:`fallback_warning` from the counts: ``fallbacks`` of ``control_steps`` control
    steps applied the safe torque (``soak`` sums them over its targets)."""
    share = fallbacks / max(control_steps, 1)
    if share <= FALLBACK_LIMIT:
        return None
    return (f"the torque QP failed in {fallbacks} of {control_steps} control "
            f"steps ({share:.0%}): those steps applied the safe torque (gravity and "
            "damping), not the task; the run did not track")  # fmt: skip


def _check_same_robot(spec: TrackSpec, robot: Robot) -> None:
    """``robot`` is the one ``spec.robot`` names: same packaged name, or same TOML file."""
    name = str(spec.robot)
    if name.endswith(".toml") or "/" in name or "\\" in name:
        path = robot.config.path
        same = path is not None and Path(path).resolve() == Path(name).resolve()
    else:
        same = robot.name == name
    if not same:
        raise InvalidInput(f"robot: the given robot is {robot.name!r} "
                           f"({robot.config.path or 'no file'}) but spec.robot is {name!r}",
                           name="robot", value=robot.name)  # fmt: skip


def figure_notes(spec: Any, log: SimLog) -> tuple[str, ...]:
    """How to read the figures of a run that logged every K-th step or whose duration is not a
    whole number of steps (``spec``: a TrackSpec or a scenario's RunSpec: ``duration``,
    ``dt``, ``log_every``)."""
    out = []
    simulated = float(log.t[-1])
    if abs(simulated - spec.duration) > 1e-9 * max(1.0, spec.duration):
        out.append(f"simulated {simulated:g} s: the duration {spec.duration:g} s is not a whole "
                   f"number of steps of {spec.dt:g} s ({log.sim_steps} steps)")  # fmt: skip
    if spec.log_every > 1:
        timed = "control_step_us, " if log.control_us_all is not None else ""
        out.append(f"logged one row every {spec.log_every} steps ({len(log.t)} rows: the plots, "
                   f"run.npz and the scene); steps, qp_failures, {timed}path_length_m and "
                   "swept_volume_m3 cover every simulation step")  # fmt: skip
        if log.control_us_all is None:
            out.append(
                "control_step_us comes from the logged rows only (this backend times "
                "no other control step)"
            )
    return tuple(out)
