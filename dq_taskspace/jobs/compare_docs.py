"""``docs/comparison.md``: the comparison studies behind the project's verdict on the laws.

:func:`write_comparison_docs` runs :func:`dq_taskspace.jobs.compare.run_study` several times
(:class:`DocsSpec`), writes every study's JSON, CSV and figures into ``docs/comparison/`` and
the Markdown report, whose judging sentences are generated from the numbers
(:func:`dq_taskspace.report.comparison.verdict_sentence`). ``scripts/compare_laws.py`` is its
command line.

The studies:

``arm``   the Panda at the robot's gains, step targets (the limits bind: the QP's study);
``rigid`` the same tasks on the paper's free rigid body (the laws' geometry alone);
``soft``  the Panda at lower gains on the same tasks (the limits bind less).
"""

from __future__ import annotations

import os
import platform
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dq_taskspace.errors import InvalidInput

__all__ = ["DocsSpec", "write_comparison_docs"]


@dataclass(frozen=True)
class DocsSpec:
    """What :func:`write_comparison_docs` runs (validated when built)."""

    tasks: int = 50
    """Tasks of the arm study (the rigid-body study runs the same ones)."""
    duration: float = 3.0
    """Simulated time per run at the robot's gains [s]."""
    seed: int = 0
    workers: int | None = None
    """Worker processes (None: all cores)."""
    soft_tasks: int = 50
    """Tasks of the low-gain arm study (the first of the arm study's)."""
    soft_kp: float = 25.0
    soft_kd: float = 10.0
    soft_duration: float = 4.0
    docs: str = "docs"
    """The docs folder: writes ``comparison.md`` and ``comparison/``."""

    def __post_init__(self) -> None:
        for name in ("tasks", "soft_tasks"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InvalidInput(f"{name}: must be an integer >= 1, got {v!r}", name=name)
        for name in ("duration", "soft_kp", "soft_kd", "soft_duration"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                raise InvalidInput(f"{name}: must be a positive number, got {v!r}", name=name)
        if self.workers is not None and (
            isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1
        ):
            raise InvalidInput(f"workers: must be an integer >= 1, got {self.workers!r}",
                               name="workers")  # fmt: skip

    def command(self, workers: int) -> str:
        """The command line that reproduces this run."""
        return (
            f".venv/bin/python scripts/compare_laws.py --tasks {self.tasks} --duration "
            f"{self.duration:g} --seed {self.seed} --workers {workers} --soft-tasks "
            f"{self.soft_tasks} --soft-kp {self.soft_kp:g} --soft-kd {self.soft_kd:g} "
            f"--soft-duration {self.soft_duration:g}"
        )


#: Box plots of the report, in page order (the paired swept-volume plot after the first).
_FIGURE_KEYS: tuple[str, ...] = (
    "swept_volume_m3",
    "path_length_m",
    "line_deviation_m",
    "screw_deviation_m",
    "time_to_converge_s",
    "rotation_path_rad",
    "torque_ratio_max",
    "qp_solve_us",
)


def _figures(study, prefix: str, outdir: Path) -> dict[str, str]:
    from dq_taskspace.report.comparison import representative_task
    from dq_taskspace.viz.compare_plots import box_plot, paired_plot, path_plot

    names = {}
    for key in _FIGURE_KEYS:
        if any(getattr(r, key) is not None for r in study.runs):
            f = outdir / f"{prefix}_box_{key}.png"
            box_plot(study, key, f)
            names[key] = f.name
    f = outdir / f"{prefix}_paired_swept_volume.png"
    paired_plot(study, f)
    names["paired"] = f.name
    task = representative_task(study)
    f = outdir / f"{prefix}_paths_task{task}.png"
    path_plot(study, task, f)
    names["paths"] = f.name
    names["task"] = str(task)
    return names


def _report(studies: dict[str, Any], figs: dict, cmd: str, wall: dict) -> str:
    import dq_taskspace.jobs.compare as C
    from dq_taskspace.report.comparison import (
        by_rotation,
        comparisons_count,
        fmt_pct,
        law_table,
        median_cells,
        overall_sentence,
        paired_table,
        verdict_sentence,
    )

    arm, rigid, soft = studies["arm"], studies["rigid"], studies["soft"]
    where = {
        "arm": f"the Panda at kp = {arm.kp[0]:g}",
        "rigid": "the free rigid body",
        "soft": f"the Panda at kp = {soft.kp[0]:g}",
    }
    which = "the same" if len(soft.tasks) == len(arm.tasks) else "the first"
    b = arm.bounds
    rej = len(arm.rejected)
    cand = len(arm.tasks) + rej
    rot = np.degrees([t.rotation_rad for t in arm.tasks])
    tr = np.array([t.translation_m for t in arm.tasks])

    def med(st, law: str, key: str = "line_deviation_m") -> str:
        v = st.summary()[law][key]["median"]
        return "n/a" if v is None else f"{v * 1e3:,.1f}"

    sv = {k: st.paired_stats["dq_vs_geodesic"]["swept_volume_m3"] for k, st in studies.items()}
    sv3 = {k: st.paired_stats["dq_vs_se3"]["swept_volume_m3"] for k, st in studies.items()}
    L: list[str] = [
        "# The dq, se3 and geodesic laws on the same tasks",
        "",
        "*Generated by `scripts/compare_laws.py` (`dq_taskspace.jobs.compare_docs`) from the run "
        "below; do not edit by hand.*",
        "",
        "The paper (Han, Wei, Li 2008, §4 and Fig. 3) argues that the dual-quaternion law moves",
        "a body along a tighter path than a law that treats rotation and translation apart, and so",
        "sweeps less volume, the figure of merit it borrows from Abrams & Allen for manipulators.",
        "This study measures that on the Franka Panda, against two alternatives under the same",
        "gains, QP and limits: the SE(3)-log law (`se3`, Bullo & Murray) and the double-geodesic",
        "law (`geodesic`: SO(3) log for the rotation, base-frame `t − t_d` for the translation).",
        "The paper's own comparison is against the planar `decoupled` law of its Fig. 3; that",
        "reproduction is in docs/paper.md.",
        "",
        "## What was run",
        "",
        f"    {cmd}",
        "",
        f"* Robot `{arm.robot}`, start = home posture at rest; **{len(arm.tasks)} tasks**, seed "
        f"{arm.seed} (task i draws from `SeedSequence({arm.seed}, spawn_key=(i,))`).",
        f"* Target = FK of a uniform random configuration within the joint limits (margin "
        f"{b.margin} rad), accepted if its rotation from the start is {b.rotation_deg[0]:g}°–"
        f"{b.rotation_deg[1]:g}°, its translation {b.translation_m[0]:g}–{b.translation_m[1]:g} m,"
        f" its TCP at z ≥ {b.z_min:g} m, and σ_min(J) ≥ {b.sigma_min:g} at the target "
        f"(smallest singular value of the 6×7 LOCAL Jacobian).",
        f"* Reachability: {rej} of the first {cand} candidates were set aside because **no** law "
        f"converged on them within {arm.duration_s:g} s (the arm runs into its joint limits on the "
        f"way from home); the {len(arm.tasks)} tasks are the first reachable candidates. Sampled "
        f"rotations {rot.min():.0f}°–{rot.max():.0f}° (median {np.median(rot):.0f}°), "
        f"translations {tr.min():.3f}–{tr.max():.3f} m (median {np.median(tr):.3f} m).",
        f"* Reference: a **step** to the target (ramp 0), so each law's own transient is "
        f"compared. Gains kp = {list(arm.kp)}, kd = {list(arm.kd)} (the robot's TOML) for "
        f"every law; the same torque QP (OSQP) with the torque, joint position, velocity and "
        f"acceleration limits; dt = control period = {arm.dt_s * 1e3:g} ms; "
        f"{arm.duration_s:g} s per run. The controller's reference governor (which would "
        f"replace a far target by a nearby pose on the screw path toward it, leading every law "
        f"along the same path) is {'on' if arm.governor else 'off'}.",
        f"* Success: position error < {C.POS_TOL * 1e3:g} mm and orientation error < "
        f"{C.ROT_TOL:g} rad from some time on until the end of the run. Swept volume of the "
        f"Panda hand and fingers (their collision meshes) in {C.VOXEL * 1e3:g} mm voxels.",
        f"* The free rigid body: the same start and target poses and gains, the laws' "
        f"accelerations applied exactly (paper eq. 22, Crouch–Grossman order 2, dt = "
        f"{rigid.dt_s * 1e3:g} ms), the same hand geometry swept along the body's path. No arm, "
        f"no QP, no limits: what differs there is the laws' geometry alone.",
        f"* The Panda at lower gains: {which} {len(soft.tasks)} tasks again, with kp = "
        f"{list(soft.kp)}, kd = {list(soft.kd)} and {soft.duration_s:g} s per run, where the "
        f"limits bind less, to see whether the arm then follows each law's own geometry.",
        f"* Wall time: arm {wall['arm']:.0f} s, rigid body {wall['rigid']:.0f} s, arm at "
        f"lower gains {wall['soft']:.0f} s on "
        f"{os.cpu_count()} cores ({platform.processor() or platform.machine()}), "
        f"load average at start {wall['load']:.1f}, {wall['workers']} worker processes.",
        "",
        "Every run is in `docs/comparison/compare_{arm,rigid,soft}.json` and",
        "`runs_{arm,rigid,soft}.csv`.",
        "",
        "## Statistics",
        "",
        "For every pair of laws and every paired metric, over the tasks where both laws converge:",
        "the two-sided Wilcoxon signed-rank test on the per-task differences (zeros dropped;",
        "exact up to 50 untied differences, else the tie-corrected normal approximation), the",
        "exact sign test beside it, and a paired bootstrap 95 % CI of the median relative",
        "difference (tasks resampled, 10,000 resamples, percentile interval). The Holm correction",
        "runs over all comparisons of one study (3 pairs × 6 metrics). A difference is called",
        "**measurable** only when the Holm-corrected p is below 0.05 and the CI excludes 0; its",
        "direction is the sign of the CI. Every sentence below is generated from these numbers.",
        "",
        "## Verdict on the swept-volume claim",
        "",
        *[f"* {verdict_sentence(sv[k], where[k], comparisons_count(studies[k]))}" for k in sv],
        *[f"* {verdict_sentence(sv3[k], where[k], comparisons_count(studies[k]))}" for k in sv3],
        "* " + overall_sentence([(where[k], s) for k, s in sv.items()]),
        *[f"* {by_rotation(st, where[k])}" for k, st in studies.items()],
        "* Medians over the tasks, dq / se3 / geodesic:",
        "",
        "  | study | straight-line deviation [mm] | screw-path deviation [mm] "
        "| swept volume [cm³] |",
        "  |---|---|---|---|",
        *[
            f"  | {where[k]} | {median_cells(st, 'line_deviation_m', 1e3)} | "
            f"{median_cells(st, 'screw_deviation_m', 1e3)} | "
            f"{median_cells(st, 'swept_volume_m3', 1e6)} |"
            for k, st in (("rigid", rigid), ("arm", arm), ("soft", soft))
        ],
        "",
    ]
    for key, title in (
        ("arm", "The Panda (torque QP, limits)"),
        ("rigid", "The free rigid body (the laws alone)"),
        ("soft", f"The Panda at kp = {soft.kp[0]:g}, kd = {soft.kd[0]:g} (limits bind less)"),
    ):
        st, fg = studies[key], figs[key]
        L += [f"## {title}", "", *law_table(st), ""]
        if key == "arm":
            L += [
                "(time to converge over the converged runs; QP and control-step times are "
                "wall-clock medians per run, measured while the study ran in parallel, and are "
                "not reproducible.)",
                "",
            ]
        keys = ("swept_volume_m3", "paired", *_FIGURE_KEYS[1:])
        L += [f"![{k}](comparison/{fg[k]})" for k in keys if k in fg]
        L += [
            "",
            f"TCP paths of a typical task (task {fg['task']}: the one whose dq-vs-geodesic "
            "swept-volume difference is nearest the median):",
            "",
            f"![paths](comparison/{fg['paths']})",
            "",
        ]
    L += [
        "## Paired per-task differences",
        "",
        'Over the tasks where both laws of a pair converge; "first less" counts the tasks where',
        "the first law's figure is smaller; the sign test drops ties; Holm over the study's rows.",
        "",
    ]
    for key in ("arm", "rigid", "soft"):
        L += [f"### {where[key][0].upper() + where[key][1:]}", "", *paired_table(studies[key]), ""]
    rels = [
        st.median_rel_diff
        for s in studies.values()
        for stats in s.paired_stats.values()
        for k2, st in stats.items()
        if k2 == "swept_volume_m3" and st.median_rel_diff is not None
    ]
    L += [
        "## Reading the numbers",
        "",
        "* All three laws have the same linearisation at the target, so with equal gains they",
        "  differ only through how they couple rotation and translation far from it: the",
        "  geodesic law drives the TCP along the straight line (base-frame error, critically",
        "  damped), the se3 law along the screw (ScLERP) path, and the dq law's translation",
        "  error `p` lives in the body frame of the error, so its path bends with the rotation.",
        "  The rigid-body rows show these shapes without anything else in the way.",
        "* On the arm, the torque QP trades the six task accelerations against each other",
        "  whenever joint acceleration or torque limits bind (a step at high gain asks for tens",
        "  of m/s² and rad/s² at the start), and each law then leaves its own path. How much:",
        f"  the geodesic law's median straight-line deviation is {med(rigid, 'geodesic')} mm on "
        f"the rigid body, {med(arm, 'geodesic')} mm on the Panda at kp = {arm.kp[0]:g} and "
        f"{med(soft, 'geodesic')} mm at kp = {soft.kp[0]:g}; the se3 law's median screw-path "
        f"deviation is {med(rigid, 'se3', 'screw_deviation_m')} / "
        f"{med(arm, 'se3', 'screw_deviation_m')} / {med(soft, 'se3', 'screw_deviation_m')} mm.",
        "* The swept volume is mostly the rotating hand: the three laws turn it by about the",
        "  same total angle (the 'rotation turned' rows), so the translation path is the lever;",
        f"  the median paired swept-volume differences of the pairs lie between "
        f"{fmt_pct(min(rels))} and {fmt_pct(max(rels))} across the studies above.",
        "",
    ]
    return "\n".join(L)


def write_comparison_docs(spec: DocsSpec, *, progress: bool = True) -> Path:
    """Run the studies of ``spec``, write their JSON/CSV/figures into ``<docs>/comparison/``
    and the report ``<docs>/comparison.md``; return the report's path. Prints each study's
    summary table on stdout."""
    from dq_taskspace.jobs.compare import run_study
    from dq_taskspace.report.comparison import summary_table, write_csv
    from dq_taskspace.report.jsonio import write_json, write_text_atomic

    docs = Path(spec.docs)
    figdir = docs / "comparison"
    figdir.mkdir(parents=True, exist_ok=True)
    workers = spec.workers or os.cpu_count() or 1
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    arm = run_study("panda", spec.tasks, seed=spec.seed, duration=spec.duration,
                    workers=workers, progress=progress)  # fmt: skip
    t1 = time.perf_counter()
    rigid = run_study("panda", seed=spec.seed, duration=spec.duration, rigid=True,
                      task_indices=[t.index for t in arm.tasks], workers=workers,
                      progress=progress)  # fmt: skip
    t2 = time.perf_counter()
    soft = run_study("panda", seed=spec.seed, duration=spec.soft_duration, kp=spec.soft_kp,
                     kd=spec.soft_kd, task_indices=[t.index for t in arm.tasks[: spec.soft_tasks]],
                     workers=workers, progress=progress)  # fmt: skip
    t3 = time.perf_counter()
    studies = {"arm": arm, "rigid": rigid, "soft": soft}
    figs = {}
    for name, st in studies.items():
        sys.stdout.write(summary_table(st) + "\n\n")
        write_json(st.to_json(), str(figdir / f"compare_{name}.json"))
        write_csv(st, figdir / f"runs_{name}.csv")
        figs[name] = _figures(st, name, figdir)
    wall = {"arm": t1 - t0, "rigid": t2 - t1, "soft": t3 - t2, "load": load, "workers": workers}
    path = docs / "comparison.md"
    write_text_atomic(path, _report(studies, figs, spec.command(workers), wall))
    return path
