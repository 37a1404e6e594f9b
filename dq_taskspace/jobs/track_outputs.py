"""A tracking run's outputs: the JSON of ``track`` (:func:`track_json`), its table
(:func:`summary_rows`), and the files of an output folder (:func:`write_outputs`:
``metrics.json``, the PNG plots, ``run.npz`` and the Meshcat ``scene.html``); shared with the
scenario runner (:mod:`dq_taskspace.jobs.run`). Importable from :mod:`dq_taskspace.jobs.track`
too.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dq_taskspace._checks import printable
from dq_taskspace.analysis.metrics import (
    TorqueRateStats,
)
from dq_taskspace.jobs.track_spec import TrackResult
from dq_taskspace.robot.model import Robot
from dq_taskspace.sim.plant import PlantSpec

__all__ = [
    "OUTPUT_NAMES",
    "backend_row",
    "contacts_json",
    "format_rows",
    "plant_json",
    "plant_physics",
    "plant_row",
    "run_for_viz",
    "summary_rows",
    "summary_table",
    "torque_rate_json",
    "torque_rate_row",
    "track_json",
    "write_outputs",
    "write_run_files",
    "write_track_scene",
]


def plant_physics(plant: PlantSpec, robot: Robot) -> dict[str, list[float]]:
    """The MuJoCo plant's per-joint damping, friction and armature of a run ([plant] of the
    robot TOML with the spec's overrides), as (nv,) lists; empty for the Pinocchio plant."""
    if plant.kind != "mujoco":
        return {}
    from dq_taskspace.sim.mujoco_model import plant_joint_values

    cfg = robot.config.plant
    over = plant.overrides
    return {
        key: plant_joint_values(over.get(key, getattr(cfg, key)), robot.nv, key).tolist()
        for key in ("damping", "frictionloss", "armature")
    }


def plant_json(plant: PlantSpec, robot: Robot, friction: bool = False) -> dict[str, Any]:
    """The JSON's ``plant``: the simulator, its joint physics, and what the controller knew
    of it (the controller's model is always Pinocchio's without friction or armature)."""
    physics = plant_physics(plant, robot)
    noise_q, noise_v = plant.noise_of(robot)
    return {
        "kind": plant.kind,
        "damping_nms_rad": physics.get("damping", []),
        "frictionloss_nm": physics.get("frictionloss", []),
        "armature_kgm2": physics.get("armature", []),
        "timestep_s": robot.config.plant.timestep if plant.kind == "mujoco" else None,
        "noise_q_rad": noise_q,
        "noise_v_rad_s": noise_v,
        "controller_knows": ["gravity", "inertias"] + (["friction"] if friction else []),
    }


def plant_row(plant: PlantSpec, robot: Robot) -> str:
    """The table's ``plant`` row."""
    nq, nv = plant.noise_of(robot)
    noise = f", noise σ_q {nq:.2g} rad, σ_v {nv:.2g} rad/s" if plant.noise else ""
    if plant.kind != "mujoco":
        return f"pinocchio (the controller's own model{noise})"
    p = plant_physics(plant, robot)
    return (
        f"mujoco (friction max {max(p['frictionloss']):.3g} N·m, damping max "
        f"{max(p['damping']):.3g} N·m·s/rad, armature max {max(p['armature']):.3g} kg·m²"
        f"{noise})"
    )


def backend_row(backend: str, note: str | None) -> tuple[str, str]:
    """The table's ``backend`` row: the backend that ran, with the reason when it is the
    Python one although the default asked for the native one."""
    return (
        "backend",
        backend if note is None else f"{backend} ({note.removeprefix('python backend: ')})",
    )


def contacts_json(contacts: Any) -> dict[str, Any] | None:
    """The JSON's ``contacts``: ``{steps, max_force_n, bodies}``, None for a plant without
    contact (the Pinocchio plant)."""
    if contacts is None:
        return None
    return {"steps": contacts.steps, "max_force_n": contacts.max_force_n,
            "bodies": list(contacts.bodies)}  # fmt: skip


def _clearance_json(result: TrackResult) -> dict[str, Any]:
    """``collision_model`` (``whole_arm`` or ``none``), ``self_collision`` and the raw-mesh
    ``min_self_distance_m`` / ``closest_self {links, t_s}`` (null when not measured)."""
    c = result.clearance
    return {
        "collision_model": "none" if c is None else "whole_arm",
        "self_collision": bool(getattr(result.spec, "self_collision", False)),
        "min_self_distance_m": None if c is None else c.min_self_distance_m,
        "closest_self": None if c is None else c.closest_self,
    }


def track_json(result: TrackResult) -> dict[str, Any]:
    """The JSON of ``dq-taskspace track`` (every field always present, SI units)."""
    s = result.spec
    f = s.faults
    m = result.metrics
    pe, oe = m.position_error_m, m.orientation_error_rad
    return {
        "robot": result.robot.name,
        "backend": result.backend,
        "plant": plant_json(s.plant, result.robot, s.friction_compensation),
        "contacts": contacts_json(result.contacts),
        "law": s.law_name,
        "trajectory": s.trajectory,
        "duration_s": result.simulated_s,
        "duration_requested_s": s.duration,
        "dt_s": s.dt,
        "steps": m.steps,
        "logged_rows": len(result.log.t),
        "log_every": s.log_every,
        "position_error_m": {"max": pe.max, "rms": pe.rms, "final": pe.final,
                             "steady_max": pe.steady_max},
        "orientation_error_rad": {"max": oe.max, "rms": oe.rms, "final": oe.final,
                                  "steady_max": oe.steady_max},
        "torque_ratio_max": m.torque_ratio_max,
        "torque_limit_violations": m.torque_limit_violations,
        "torque_saturated_s": m.torque_saturated_s,
        **torque_rate_json(result.torque_rate),
        "qp_failures": m.qp_failures,
        "qp_inaccurate": m.qp_inaccurate,
        "control_step_us": m.control_step_us,
        "path_length_m": m.path_length_m,
        "swept_volume_m3": result.swept_volume_m3,
        "lambda_switches": m.lambda_switches,
        "faults": {
            "noise_q": f.noise_q,
            "noise_v": f.noise_v,
            "mass_error": f.mass_error,
            "payload": f.payload,
            "delay": f.delay,
            "torque_scale": f.torque_scale,
        },
        "reference_governor": s.governor,
        "route": result.route,
        "route_reason": result.route_reason,
        "final_joint_speed_max_rad_s": float(np.max(np.abs(result.log.v[-1]))),
        "observer": result.observer is not None,
        "observer_estimate": _observer_json(result.observer),
        **_clearance_json(result),
        "warnings": list(result.warnings),
        "qp_fallback_share": result.fallback_share,
        "notes": list(result.notes),
    }  # fmt: skip


def torque_rate_json(r: TorqueRateStats) -> dict[str, Any]:
    """The JSON's torque-rate fields (:func:`~dq_taskspace.analysis.metrics.torque_rate`)."""
    return {"torque_rate_max_nm_s": r.max_nm_s, "torque_rate_violations": r.violations,
            "torque_rate_limit_nm_s": r.limit_nm_s}  # fmt: skip


def torque_rate_row(r: TorqueRateStats) -> tuple[str, str]:
    """The table's torque-rate row."""
    top = "n/a" if r.max_nm_s is None else f"{r.max_nm_s:,.1f} N·m/s"
    lim = "no limit" if r.limit_nm_s is None else f"limit {r.limit_nm_s:,.0f}"
    viol = "" if r.violations is None else f", {r.violations} violations"
    return ("max |dτ/dt|", f"{top} ({lim}{viol})")


def _observer_json(stats: Any) -> dict[str, Any] | None:
    """The observer's figures (None without an observer)."""
    if stats is None:
        return None
    return {
        "gain_1_s": stats.gain_1_s,
        "bound_ratio": stats.max_ratio,
        "max_ratio": stats.estimate_max_ratio,
        "bounded_steps": stats.bounded_steps,
        "final_nm": list(stats.final_estimate_nm),
    }


def _observer_row(stats: Any) -> str:
    if stats is None:
        return "off"
    return (f"on (K_o = {stats.gain_1_s:g}/s), max |τ̂_ext|/τ_max {stats.estimate_max_ratio:.3f}"
            f" (bound {stats.max_ratio:g})")  # fmt: skip


def summary_table(result: TrackResult) -> str:
    """A short human-readable table of a run's figures (:func:`summary_rows`, aligned by
    :func:`format_rows`)."""
    return format_rows(summary_rows(result))


def format_rows(rows: list[tuple[str, str]]) -> str:
    """``label  value`` lines, the values in one column two spaces after the longest label."""
    w = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{w}}  {v}" for k, v in rows)


def summary_rows(result: TrackResult) -> list[tuple[str, str]]:
    """The (label, value) rows of :func:`summary_table`."""
    m = result.metrics
    s = result.spec
    pe, oe = m.position_error_m, m.orientation_error_rad
    sv = "n/a" if result.swept_volume_m3 is None else f"{result.swept_volume_m3 * 1e6:,.0f} cm³"
    rows = [
        ("robot / law / trajectory",
         f"{printable(result.robot.name)} / {s.law_name} / {s.trajectory}"),
        backend_row(result.backend, result.backend_note),
        ("plant", plant_row(s.plant, result.robot)),
        ("simulated", f"{result.simulated_s:g} s at dt = {s.dt * 1e3:g} ms ({m.steps} steps)"),
        ("position error max / rms / final",
         f"{pe.max * 1e3:.4g} / {pe.rms * 1e3:.4g} / {pe.final * 1e3:.4g} mm"),
        ("  after the transient (last half), max", f"{pe.steady_max * 1e3:.4g} mm"),
        ("orientation error max / rms / final",
         f"{oe.max:.4g} / {oe.rms:.4g} / {oe.final:.4g} rad"),
        ("  after the transient (last half), max", f"{oe.steady_max:.4g} rad"),
        ("max |τ|/limit", f"{m.torque_ratio_max:.3f}"),
        ("torque-limit violations", f"{m.torque_limit_violations}"),
        torque_rate_row(result.torque_rate),
        ("QP failures (fallbacks)", f"{m.qp_failures}"),
        ("QP steps inaccurate (refinement unverified)", f"{m.qp_inaccurate}"),
        ("control step median / p99", f"{m.control_step_us['median']:.1f} / "
                                      f"{m.control_step_us['p99']:.1f} µs"),
        ("path length", f"{m.path_length_m:.3f} m"),
        ("swept volume (5 mm voxels)", sv),
        ("λ switches", f"{m.lambda_switches}"),
        *([("route to the target", result.route)] if result.route else []),
        ("final max |v_i|", f"{float(np.max(np.abs(result.log.v[-1]))):.4f} rad/s"),
        ("disturbance observer", _observer_row(result.observer)),
    ]  # fmt: skip
    c = result.clearance
    if c is not None and c.self_pairs:
        d, w = c.min_self_distance_m, c.closest_self
        pair = " / ".join(w["links"])
        rows += [("min self distance (raw meshes)", f"{d * 1e3:.1f} mm"),
                 ("closest self pair", f"{pair} at {w['t_s']:.2f} s")]  # fmt: skip
    return rows


#: every file ``write_outputs`` may write (an earlier run's that this one does not write are
#: removed when it commits; see :mod:`dq_taskspace.report.outputs`)
OUTPUT_NAMES = ("metrics.json", "run.npz", "errors.png", "torques.png", "path.png", "scene.html")


def write_outputs(result: TrackResult, out: str | Path, *, plots: bool = True,
                  scene: bool = True, source: str = "track",
                  force: bool = False) -> list[Path]:  # fmt: skip
    """Write ``metrics.json``, ``run.npz``, the PNG plots and ``scene.html`` into ``out``.

    Returns the written paths. Files are written only under ``out``, all together or none
    (:class:`~dq_taskspace.report.outputs.OutputDir`); the files of :data:`OUTPUT_NAMES` an
    earlier run of ``source`` wrote there and this one does not write (e.g. PNGs with
    ``plots=False``) are removed; a file with an output's name that the folder's manifest does
    not list as ``source``'s is overwritten only with ``force`` (InvalidInput otherwise).
    """

    return write_run_files(result, out, track_json(result), plots=plots,
                           scene=write_track_scene if scene else None, source=source,
                           force=force)  # fmt: skip


def write_run_files(
    result: TrackResult,
    out: str | Path,
    document: dict[str, Any],
    *,
    plots: bool = True,
    scene: Any = None,
    title: str | None = None,
    marks: tuple[float, ...] = (),
    source: str = "track",
    force: bool = False,
    obstacles: Sequence[Any] = (),
) -> list[Path]:
    """The files of :func:`write_outputs` with a given JSON ``document`` (``metrics.json``),
    plot ``title``, time ``marks`` [s] (dotted lines on the time plots), the ``obstacles`` drawn
    on ``path.png`` (a scenario's ObstacleSpec), and ``scene`` a
    function ``(result, path)`` writing ``scene.html`` (None: no scene); ``source`` and
    ``force`` as :class:`~dq_taskspace.report.outputs.OutputDir`'s; shared with the scenario
    runner."""
    from dq_taskspace.report.jsonio import json_text
    from dq_taskspace.report.outputs import OutputDir

    log = result.log
    with OutputDir(out, stale=OUTPUT_NAMES, source=source, force=force) as d:
        d.write_text("metrics.json", json_text(document))
        d.save_npz(
            "run.npz", t=log.t, q=log.q, v=log.v, tau=log.tau, x=log.x, x_ref=log.x_ref,
            pos_err=log.pos_err, rot_err=log.rot_err, robot=np.array(result.robot.name),
            robot_config=np.array(_config_path(result.robot)),
            law=np.array(result.spec.law_name),
        )  # fmt: skip
        if plots:
            from dq_taskspace.viz.plots import plot_errors, plot_path, plot_torques

            if title is None:
                title = f"{result.robot.name}: {result.spec.law_name} law, {result.spec.trajectory}"
            plot_errors(d.path("errors.png"), log.t, log.pos_err, log.rot_err, title, marks=marks)
            plot_torques(d.path("torques.png"), log.t, log.tau, result.robot.tau_limit, title,
                         marks=marks)  # fmt: skip
            plot_path(d.path("path.png"), log.x, log.x_ref, title, obstacles=obstacles)
        if scene is not None:
            scene(result, d.path("scene.html"))
    return d.written


def _config_path(robot: Robot) -> str:
    """The absolute path of the robot's TOML ("" when it was not loaded from a file)."""
    path = robot.config.path
    return "" if path is None else str(Path(path).resolve())


def write_track_scene(result: TrackResult, path: Path) -> Path:
    """The Meshcat scene of a run as a self-contained HTML file."""
    from dq_taskspace.viz import meshcat as viz

    return viz.write_scene_html(path, result.robot, [run_for_viz(result)])


def run_for_viz(result: TrackResult, name: str | None = None) -> dict[str, Any]:
    """A run as the dict :mod:`dq_taskspace.viz.meshcat` takes."""
    log = result.log
    run: dict[str, Any] = {
        "name": name or result.spec.law_name,
        "t": log.t,
        "q": log.q,
        "x": log.x,
        "x_ref": log.x_ref,
    }
    if result.swept is not None:
        run["swept_mesh"] = result.swept
    return run
