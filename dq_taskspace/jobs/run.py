"""Scenario runs: a parsed scenario (:mod:`dq_taskspace.jobs.scenario`) run in closed loop.

``run_scenario(spec)`` runs a :class:`~dq_taskspace.jobs.scenario.ScenarioSpec` (from
``load_scenario(path)``, importable from here too) and returns a
:class:`ScenarioResult`; ``scenario_json`` is the JSON of ``dq-taskspace run`` (every field of
``track``'s JSON plus ``segments`` and ``min_obstacle_distance_m``); ``write_outputs`` writes
``metrics.json``, the plots (segment boundaries marked), ``run.npz`` and ``scene.html``
(waypoints and obstacles drawn).

Safety: a target (or a sampled point of a circle's path) where the robot's hand spheres would
be closer than the margin to an obstacle, or beyond the arm's reach, gives a
:class:`ScenarioWarning`; the obstacle constraints of the torque QP
(:mod:`dq_taskspace.qp.constraints.obstacles`) then stop the arm at the obstacle's margin and
the segment is reported as not reached.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from dq_taskspace.errors import ConfigError, InvalidInput
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.jobs.clearance import Clearance, check_start, measure_clearance
from dq_taskspace.jobs.loop import Faults

# the schema's bounds (jobs/scenario.py), kept importable from here
from dq_taskspace.jobs.scenario import (  # noqa: F401
    MAX_CYCLES,
    MAX_MARGIN,
    MAX_OBSTACLES,
    MAX_PAYLOAD,
    MAX_RADIUS,
    MAX_REACH,
    MAX_SCENARIO_STEPS,
    MAX_SEGMENTS,
    MAX_TIME,
    MAX_WORLD,
    ObstacleSpec,
    ScenarioSpec,
    load_scenario,
    parse_scenario,
)
from dq_taskspace.jobs.track import (
    CollisionWarning,
    TrackResult,
    WorkspaceWarning,
    run_notes,
    simulate_and_measure,
)
from dq_taskspace.qp.constraints.obstacles import Obstacle, ObstacleAvoidance
from dq_taskspace.robot.model import config_error as _err
from dq_taskspace.sim.plant import PlantSpec
from dq_taskspace.trajectories.segments import (
    Piece,
    SegmentedTrajectory,
    SegmentSpec,
    build_segments,
    segment_goal,
)

__all__ = [
    "ObstacleSpec",
    "RunSpec",
    "ScenarioResult",
    "ScenarioSpec",
    "ScenarioWarning",
    "SegmentResult",
    "load_scenario",
    "parse_scenario",
    "run_scenario",
    "scenario_json",
    "summary_table",
    "write_outputs",
]


class ScenarioWarning(WorkspaceWarning):
    """A segment asks for a pose the arm cannot reach safely (inside an obstacle's margin or
    beyond its reach): the arm stops at the boundary instead."""


@dataclass(frozen=True)
class RunSpec:
    """A scenario run seen as a ``track`` run: the fields of
    :class:`~dq_taskspace.jobs.track.TrackSpec` that ``track``'s JSON, table, notes and output
    files read (the scenario's faults are its model errors ``mass_error`` and ``payload``, no
    measurement faults; it keeps the reference governor and logs every step)."""

    robot: str
    law: str
    duration: float
    dt: float
    trajectory: str = "scenario"
    faults: Faults = field(default_factory=Faults)
    """The model errors (the shared record of :mod:`dq_taskspace.jobs.loop`)."""
    governor: bool = True
    log_every: int = 1
    plant: PlantSpec = field(default_factory=PlantSpec)
    """The simulated arm (``run --plant``; ``track``'s JSON reads it)."""
    friction_compensation: bool = False
    """The controller compensates the TOML's friction (``run --friction-compensation``)."""
    torque_rate: bool = True
    """The QP bounds the torque rate (``run --no-torque-rate``: off)."""
    self_collision: bool = True
    """The scenario's ``self_collision`` (``track``'s JSON reads it)."""

    @property
    def law_name(self) -> str:
        return self.law

    @property
    def payload(self) -> float:
        return self.faults.payload

    @property
    def torque_scale(self) -> float:
        return self.faults.torque_scale


class SegmentResult(NamedTuple):
    """How one segment went (errors of the executed pose against the reference)."""

    index: int
    kind: str
    start_s: float
    end_s: float
    position_error_max_m: float
    position_error_final_m: float
    orientation_error_max_rad: float
    orientation_error_final_rad: float
    reached: bool
    route: str | None = None
    """move: the route taken, ``"screw"`` or ``"joint"``; None for the other kinds."""
    name: str = ""
    """The segment's ``name`` in the scenario file (its kind when it has none)."""

    def as_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "name": self.name,
            "kind": self.kind,
            "start_s": self.start_s,
            "end_s": self.end_s,
            "position_error_m": {"max": self.position_error_max_m,
                                 "final": self.position_error_final_m},
            "orientation_error_rad": {"max": self.orientation_error_max_rad,
                                      "final": self.orientation_error_final_rad},
            "reached": self.reached,
            "route": self.route,
        }  # fmt: skip


@dataclass(frozen=True)
class ScenarioResult:
    """The outcome of :func:`run_scenario`."""

    spec: ScenarioSpec
    track: TrackResult
    """The run as a tracking result (log, metrics, swept volume, warnings)."""
    segments: tuple[SegmentResult, ...]
    min_obstacle_distance_m: float | None
    """Smallest signed distance between the arm and an obstacle over the logged run [m]: the
    whole arm's raw collision meshes (:func:`~dq_taskspace.robot.geometry.min_distances`) or,
    with the sphere fallback, the spheres (None without obstacles)."""
    obstacle_distances: np.ndarray | None = field(default=None, repr=False)
    """Sphere fallback: (N,) smallest distance at each log row [m] (else None)."""
    clearance: Clearance | None = None
    """The whole-arm figures (None with the sphere fallback)."""

    @property
    def warnings(self) -> tuple[str, ...]:
        return self.track.warnings

    @property
    def trajectory(self) -> SegmentedTrajectory:
        return self.track.trajectory  # type: ignore[return-value]


# --------------------------------------------------------------------------------------------
# running
# --------------------------------------------------------------------------------------------


def _hand_spheres(robot: Any, spheres: Any) -> tuple[np.ndarray, np.ndarray]:
    """Centres (k, 3) in the EE frame and radii (k,) of the spheres rigid with the EE frame
    (same parent joint): where they are follows from an EE pose alone."""
    m = spheres.model
    ee = m.frames[robot.frame_id]
    c, r = [], []
    for fid, rad in zip(spheres.frame_ids, spheres.radius, strict=True):
        f = m.frames[fid]
        if f.parentJoint == ee.parentJoint:
            c.append((ee.placement.inverse() * f.placement).translation)
            r.append(rad)
    return np.array(c).reshape(-1, 3), np.array(r)


def _safety_notes(robot: Any, spec: ScenarioSpec, traj: SegmentedTrajectory,
                  obstacles: list[Obstacle]) -> list[str]:  # fmt: skip
    """Warnings for segments whose reference puts a hand sphere inside an obstacle's margin or
    goes beyond the arm's reach (sampled every 10 ms; not a joint move, planned when it
    starts, whose targets the route's inverse kinematics checks)."""
    from dq_taskspace.jobs.track import reach_radius

    notes = []
    origin = np.asarray(robot.model.jointPlacements[1].translation)
    reach = reach_radius(robot)
    hand_c = hand_r = None
    if obstacles:
        from dq_taskspace.robot.collision import SphereSet

        hand_c, hand_r = _hand_spheres(robot, SphereSet(robot))
    for i, p in enumerate(traj.pieces):
        if p.spec.kind == "hold" or spec.segments[i].route == "joint":  # joint: planned later
            continue
        ts = np.linspace(p.start, p.end, max(2, int((p.end - p.start) / 0.01) + 1))
        x, _, _ = p.trajectory.sample(ts - p.start)  # the piece alone: linear in the pieces
        pos = dq.dq_translation(x)
        far = np.linalg.norm(pos - origin, axis=1)
        k = int(np.argmax(far))
        label = f"segment {i + 1} ({p.spec.kind})"
        if far[k] > reach:
            notes.append(f"{label}: the reference goes {far[k]:.3f} m from the arm's base at "
                         f"t = {ts[k]:.2f} s, beyond its reach of {reach:.3f} m; the arm stops "
                         "short")  # fmt: skip
        if hand_c is None or not len(hand_c):
            continue
        worst = (math.inf, "", 0.0)
        for j in range(0, len(ts), 5):
            cs = dq.dq_transform_points(x[j], hand_c)
            for ob in obstacles:
                for c, r in zip(cs, hand_r, strict=True):
                    gap = ob.shape.distance(c, float(r)).d - ob.margin
                    if gap < worst[0]:
                        worst = (gap, ob.name, ts[j])
        if worst[0] < -1e-3:
            notes.append(f"{label}: the reference brings the hand {-worst[0] * 1e3:.0f} mm "
                         f"inside the margin of obstacle {worst[1]!r} at t = {worst[2]:.2f} s; "
                         "the arm stops at the margin")  # fmt: skip
    return notes


def run_scenario(spec: ScenarioSpec, *, robot: Any = None, swept: bool = True,
                 viewer: Any = None, backend: str | None = None,
                 plant: PlantSpec | None = None, friction_compensation: bool = False,
                 avoidance: bool = True,
                 torque_rate: bool | None = None) -> ScenarioResult:  # fmt: skip
    """Run ``spec`` in closed loop (the same loop as ``track``: law, torque QP with the
    obstacle rows when there are obstacles, disturbance observer unless ``observer = false``,
    controller with its reference governor, simulator; the model errors ``mass_error`` and
    ``payload`` as ``track``'s) and compute its figures. ``backend``: ``native`` (the
    compiled step and loop, with the segmented reference and the obstacle rows in the core),
    ``python`` (the reference implementation) or None (native when built). ``plant``: the
    simulated arm (default the Pinocchio plant; the MuJoCo plant has the obstacles as geoms
    and counts contacts), ``friction_compensation`` as ``track``'s; ``avoidance`` False
    leaves the obstacle rows out of the QP (a test of contact: the obstacles stay in the
    plant and in the figures); ``torque_rate`` bounds the commanded torque's rate
    (``LoopSpec.torque_rate``; None: the scenario's ``torque_rate``)."""
    from dq_taskspace.jobs.loop import LoopSpec, build_loop, check_q0, collision_model
    from dq_taskspace.jobs.track import check_holdable
    from dq_taskspace.robot.model import load_robot

    base = robot if robot is not None else load_robot(spec.robot)
    try:
        q0 = base.q_home.copy() if spec.q0 is None else check_q0(base, spec.q0)
    except InvalidInput as e:  # the file and key, not the Python argument
        raise _err(spec.path or Path("<scenario>"), "q0", str(e).removeprefix("q0: "),
                   spec.q0) from None  # fmt: skip
    routed = any(s.kind == "move" and s.route == "joint" for s in spec.segments)
    # with joint moves: the screw in their place, for the loop's set-up and the safety notes
    traj = build_segments(base.ee_pose(q0), [replace(s, route="screw") if s.kind == "move"
                                             else s for s in spec.segments])  # fmt: skip
    obstacles = [o.obstacle() for o in spec.obstacles]
    faults = Faults(mass_error=spec.mass_error, payload=spec.payload)
    plant = PlantSpec() if plant is None else plant
    torque_rate = spec.torque_rate if torque_rate is None else torque_rate
    tspec = RunSpec(robot=spec.robot, law=spec.law, duration=spec.duration, dt=spec.dt,
                    faults=faults, plant=plant,
                    friction_compensation=friction_compensation,
                    torque_rate=torque_rate, self_collision=spec.self_collision)  # fmt: skip
    loop = build_loop(
        LoopSpec(robot=spec.robot, law=spec.law, kp=spec.kp, kd=spec.kd, reference=traj,
                 q0=None if spec.q0 is None else spec.q0, dt=spec.dt,
                 obstacles=tuple(obstacles), avoidance_kp=spec.avoidance_kp,
                 avoidance_kd=spec.avoidance_kd, observer=spec.observer, faults=faults,
                 backend=backend, plant=plant, friction_compensation=friction_compensation,
                 avoidance=avoidance, torque_rate=torque_rate,
                 self_collision=spec.self_collision, self_margin=spec.self_margin),
        robot=base,
        on_control_step=None if viewer is None else viewer.callback,
    )  # fmt: skip
    try:
        check_holdable(loop.plant, loop.q0, tspec)  # type: ignore[arg-type]
    except ConfigError:  # the robot file's own torque limits: named by that file
        raise
    except InvalidInput as e:  # the payload: the scenario file and key, not the Python name
        raise _err(spec.path or Path("<scenario>"), "payload", str(e).removeprefix("payload: "),
                   spec.payload) from None  # fmt: skip
    model = collision_model(loop.spec, loop.robot)
    if model == "whole_arm":
        try:
            check_start(base, obstacles, q0, self_collision=spec.self_collision)
        except InvalidInput as e:
            home = "" if spec.q0 is not None else " (the start: the robot's home posture)"
            raise _err(spec.path or Path("<scenario>"), "q0", str(e).split(": ", 1)[1] + home,
                       spec.q0) from None  # fmt: skip
    notes = _safety_notes(base, spec, traj, obstacles)
    for msg in notes:
        warnings.warn(msg, ScenarioWarning, stacklevel=2)
    log = contacts = None
    if routed:
        log, traj, loop, contacts = _run_routed(loop, spec)
        tspec = replace(tspec, duration=traj.duration + spec.settle)
    log, metrics, sv = simulate_and_measure(loop, base, tspec.duration, notes, swept=swept,
                                            log=log)  # fmt: skip
    segs = _segment_results(spec, traj, log)
    for sr in segs:
        if not sr.reached and sr.kind != "hold":
            msg = (f"segment {sr.index} ({sr.kind}) not reached: final position error "
                   f"{sr.position_error_final_m * 1e3:.1f} mm, orientation "
                   f"{sr.orientation_error_final_rad:.3f} rad")  # fmt: skip
            warnings.warn(msg, ScenarioWarning, stacklevel=2)
            notes.append(msg)
    clear = None
    if model == "whole_arm":
        clear = measure_clearance(base, obstacles, log.t, log.q,
                                  self_collision=spec.self_collision)  # fmt: skip
        for msg in clear.messages:
            warnings.warn(msg, CollisionWarning, stacklevel=2)
            notes.append(msg)
    stats = None if loop.observer is None else loop.observer.stats()
    track = TrackResult(tspec, loop.plant, traj, log, metrics, sv, tuple(notes), loop.backend,
                        stats, notes=run_notes(loop, tspec, log),
                        backend_note=loop.backend_note,
                        contacts=loop.contacts() if contacts is None else contacts,
                        clearance=clear)  # fmt: skip
    dists = None
    dmin = None if clear is None else clear.min_obstacle_distance_m
    if obstacles and model == "spheres":
        constraint = next((c for c in loop.qp.constraints if isinstance(c, ObstacleAvoidance)),
                          None)  # fmt: skip
        if constraint is None:  # avoidance off: the same distances, from rows not in the QP
            constraint = ObstacleAvoidance(obstacles).bind(loop.robot, spec.dt)
        dists = np.array([constraint.distances(q).min() for q in log.q])
        dmin = float(dists.min())
    return ScenarioResult(spec, track, segs, dmin, dists, clear)


def _groups(specs: tuple[SegmentSpec, ...]) -> list[list[int]]:
    """Segment indices in run order: each joint move alone, the runs of other segments
    between them together."""
    out: list[list[int]] = []
    after_joint = True
    for i, s in enumerate(specs):
        joint = s.kind == "move" and s.route == "joint"
        if joint or after_joint:
            out.append([i])
        else:
            out[-1].append(i)
        after_joint = joint
    return out


def _run_routed(loop: Any, spec: ScenarioSpec) -> tuple[Any, SegmentedTrajectory, Any, Any]:
    """The run of a scenario with joint moves, group by group (:func:`_groups`): up to a joint
    move the segments before it run as one segmented reference; at its start the joint route
    is planned from the arm's joint positions then (:meth:`Loop.route_to
    <dq_taskspace.jobs.loop.Loop.route_to>`, route ``joint``, at least the segment's
    ``duration``), and the segment lasts the route's duration (rounded up to the control
    period) when that is longer; the next group starts where and when it ends. Every group
    continues from the last state (q, v), the last torque (the torque-rate rows' τ_prev) and
    the observer's estimate (the loop's observer is
    shared by its retargeted loops); the logs are joined into one (:func:`_join_logs`).
    Returns (the log, the placed segments with their real start and end times, the last
    loop, the MuJoCo plant's contacts over every group or None)."""
    from dq_taskspace.trajectories.joint_route import JointPath

    path = spec.path or Path("<scenario>")
    dt = loop.simulator.dt * loop.simulator.control_every
    x0 = np.array(loop.trajectory.x0)
    x, q, v, t0, tau, contacts = x0, loop.q0, loop.v0, 0.0, None, None
    pieces: list[Piece] = []
    parts: list[tuple[float, Any]] = []
    groups = _groups(spec.segments)
    for gi, idx in enumerate(groups):
        first = spec.segments[idx[0]]
        if first.kind == "move" and first.route == "joint":
            try:
                lp = loop.route_to(q, segment_goal(first, x), ramp=first.duration_s,
                                   route="joint")  # fmt: skip
            except InvalidInput as e:
                raise _err(path, f"segment[{idx[0] + 1}].route", str(e).removeprefix("route: "),
                           "joint") from None  # fmt: skip
            route: JointPath = lp.trajectory
            T = math.ceil(max(first.duration_s, route.duration) / dt - 1e-9) * dt
            new = [Piece(replace(first, duration=T), t0, route)]
        else:
            seg = build_segments(x, [spec.segments[i] for i in idx])
            lp = loop.retarget(seg)
            new = [Piece(p.spec, t0 + p.start, p.trajectory) for p in seg.pieces]
        end = new[-1].end
        log = lp.run(end - t0 + (spec.settle if gi == len(groups) - 1 else 0.0), q, v,
                     tau0=tau)  # fmt: skip
        parts.append((t0, log))
        pieces += new
        q, v, x, t0, tau = log.q[-1], log.v[-1], new[-1].x_end, end, log.tau[-1]
        c = lp.contacts()  # each run counts its own: summed over the groups
        contacts = c if contacts is None or c is None else contacts + c
    return _join_logs(parts), SegmentedTrajectory(x0, pieces), lp, contacts


def _join_logs(parts: list[tuple[float, Any]]) -> Any:
    """One SimLog of consecutive runs ``(start time [s], log)``: each run's final row (its end
    state, the next run's first row) dropped but the last's, times shifted by the start, the
    λ-switch counts accumulated, the counters, path lengths and sweep keyframes summed up."""
    from dq_taskspace.sim.arm import SimLog

    cols = ("t", "q", "v", "tau", "x", "x_ref", "pos_err", "rot_err", "qp_fallback",
            "qp_status", "qp_iterations", "control_step", "control_us", "qp_solve_us",
            "lambda_switches", "saturated")  # fmt: skip
    chunks: dict[str, list[np.ndarray]] = {c: [] for c in cols}
    switches = 0
    for k, (t0, log) in enumerate(parts):
        keep = slice(None) if k == len(parts) - 1 else slice(0, -1)
        for c in cols:
            a = getattr(log, c)[keep]
            if c == "t":
                a = a + t0
            elif c == "lambda_switches":
                a = a + switches
            chunks[c].append(a)
        switches += int(log.lambda_switches[-1])
    logs = [lg for _, lg in parts]

    def total(name: str) -> Any:
        vals = [getattr(lg, name) for lg in logs]
        return None if any(v is None for v in vals) else sum(vals)

    def joined(name: str) -> Any:
        vals = [getattr(lg, name) for lg in logs]
        return None if any(v is None for v in vals) else np.concatenate(vals)

    return SimLog(
        *(np.concatenate(chunks[c]) for c in cols),
        sum(lg.fallback_count for lg in logs), sum(lg.control_steps for lg in logs),
        qp_inaccurate_count=sum(lg.qp_inaccurate_count for lg in logs),
        control_us_all=joined("control_us_all"), sim_steps=total("sim_steps"),
        path_length_m=total("path_length_m"), x_sweep=joined("x_sweep"),
    )  # fmt: skip


def _segment_results(spec: ScenarioSpec, traj: SegmentedTrajectory, log: Any
                     ) -> tuple[SegmentResult, ...]:  # fmt: skip
    out = []
    t = log.t
    for i, p in enumerate(traj.pieces):
        sel = (t >= p.start - 1e-9) & (t <= p.end + 1e-9)
        k = int(np.argmin(np.abs(t - p.end)))
        pe, re = log.pos_err[sel], log.rot_err[sel]
        pf, rf = float(log.pos_err[k]), float(log.rot_err[k])
        reached = pf <= spec.position_tolerance and rf <= spec.orientation_tolerance
        route = None if p.spec.kind != "move" else "joint" if p.spec.route == "joint" else "screw"
        out.append(SegmentResult(i + 1, p.spec.kind, p.start, p.end, float(pe.max()), pf,
                                 float(re.max()), rf, bool(reached), route,
                                 p.spec.name or p.spec.kind))  # fmt: skip
    return tuple(out)


def scenario_json(result: ScenarioResult) -> dict[str, Any]:
    """The JSON of ``dq-taskspace run``: every field of ``track``'s JSON (``trajectory`` is
    ``"scenario"``) plus ``scenario``, ``segments``, ``obstacles`` and
    ``min_obstacle_distance_m`` (null without obstacles)."""
    from dq_taskspace.jobs.track import track_json

    out = track_json(result.track)
    out["scenario"] = result.spec.name
    out["segments"] = [s.as_dict() for s in result.segments]
    out["obstacles"] = [{"name": o.name, "kind": o.kind, "margin_m": o.margin,
                         **{k: list(v) if isinstance(v, tuple) else v
                            for k, v in o.params.items()}}
                        for o in result.spec.obstacles]  # fmt: skip
    out["min_obstacle_distance_m"] = result.min_obstacle_distance_m
    if result.clearance is not None:
        out.update(result.clearance.as_json())
    else:
        out["collision_model"] = "spheres" if result.spec.obstacles else "none"
    return out


def summary_table(result: ScenarioResult) -> str:
    """The track table with a ``min obstacle distance`` row in its columns, then a table of
    one line per segment (:func:`_columns`)."""
    from dq_taskspace.jobs.track import format_rows, summary_rows

    d = result.min_obstacle_distance_m
    rows = [*summary_rows(result.track),
            ("min obstacle distance", "n/a" if d is None else f"{d * 1e3:.1f} mm")]  # fmt: skip
    c = result.clearance
    if c is not None and c.closest_obstacle is not None:
        o = c.closest_obstacle
        rows.append(("closest to an obstacle", f"{o['link']} / {o['obstacle']} at "
                     f"{o['t_s']:.2f} s"))  # fmt: skip
    head = ("segment", "name", "kind", "start [s]", "end [s]", "pos err max [mm]",
            "final [mm]", "rot final [rad]", "reached")  # fmt: skip
    segs = [(str(s.index), s.name, s.kind, f"{s.start_s:.2f}", f"{s.end_s:.2f}",
             f"{s.position_error_max_m * 1e3:.2f}", f"{s.position_error_final_m * 1e3:.2f}",
             f"{s.orientation_error_final_rad:.2e}", "yes" if s.reached else "NO")
            for s in result.segments]  # fmt: skip
    left = (False, True, True, False, False, False, False, False, True)
    return format_rows(rows) + "\n" + _columns(head, segs, left)


def _columns(head: tuple[str, ...], rows: list[tuple[str, ...]], left: tuple[bool, ...]) -> str:
    """A plain-text table: each column as wide as its widest cell, two spaces apart, text
    (``left``) left-aligned and numbers right-aligned under their headers."""
    widths = [max(len(c) for c in col) for col in zip(head, *rows, strict=True)]
    return "\n".join(
        "  ".join(c.ljust(w) if lf else c.rjust(w)
                  for c, w, lf in zip(r, widths, left, strict=True)).rstrip()
        for r in (head, *rows)
    )  # fmt: skip


def write_outputs(result: ScenarioResult, out: str | Path, *, plots: bool = True,
                  scene: bool = True, force: bool = False) -> list[Path]:  # fmt: skip
    """``metrics.json`` (:func:`scenario_json`), ``run.npz``, the plots (segment boundaries
    dotted) and ``scene.html`` (obstacles and waypoints drawn) into ``out``, all together or
    none (as ``track``'s outputs; written as :func:`output_source`'s, ``force`` as
    :class:`~dq_taskspace.report.outputs.OutputDir`'s)."""
    from dq_taskspace.jobs.track import run_for_viz, write_run_files

    def write_scene(track: TrackResult, path: Path) -> Path:
        from dq_taskspace.viz import meshcat as viz

        run = run_for_viz(track, name=result.spec.law)
        run["target"] = result.trajectory.pieces[-1].x_end
        return viz.write_scene_html(
            path, track.robot, [run],
            obstacles=[o.obstacle() for o in result.spec.obstacles],
            waypoints=[p.x_end for p in result.trajectory.pieces if p.spec.kind != "hold"],
        )  # fmt: skip

    title = f"{result.track.robot.name}: {result.spec.law} law, scenario {result.spec.name}"
    return write_run_files(
        result.track, out, scenario_json(result), plots=plots,
        scene=write_scene if scene else None, title=title,
        marks=tuple(p.end for p in result.trajectory.pieces[:-1]),
        source=output_source(result.spec), force=force, obstacles=result.spec.obstacles,
    )  # fmt: skip


def output_source(spec: ScenarioSpec) -> str:
    """Who writes a scenario's outputs, for the output folder's manifest: ``run <the
    scenario file's absolute path>``; another scenario (one with the same ``name``, say) or
    another command may not replace them without ``--force``."""
    return f"run {Path(spec.path).resolve()}" if spec.path is not None else "run"
