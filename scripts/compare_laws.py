"""Write docs/comparison.md: the dq, se3 and geodesic laws on the same sampled regulation tasks,
on the Panda (torque QP, limits) and on the paper's free rigid body (the laws alone).

    .venv/bin/python scripts/compare_laws.py [--tasks 50] [--duration 3] [--seed 0] [--workers N]

Runs :func:`dq_taskspace.jobs.compare.run_study` on the arm, then on the free rigid body with the
same task indices (the same start and target poses), and writes the Markdown report, the
figures (``docs/comparison/*.png``) and the JSON / CSV of every run (``docs/comparison/``).
Every sentence about the paper's swept-volume claim is generated from the numbers.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100.0 * x:+.2f} %"


def _num(x: float | None, scale: float = 1.0, digits: int = 3) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    v = x * scale
    return f"{v:.{digits}g}" if abs(v) < 1e-3 and v != 0 else f"{v:,.{digits}f}"


def _p(x: float | None) -> str:
    return "n/a" if x is None else (f"{x:.2g}" if x >= 1e-4 else "< 1e-4")


def _meds(study, key: str, scale: float = 1e3) -> str:
    s = study.summary()
    return " / ".join(_num(s[law][key]["median"], scale, 1) for law in study.laws)


def _med(study, law: str, key: str = "line_deviation_m") -> str:
    return _num(study.summary()[law][key]["median"], 1e3, 1)


def law_table(study) -> list[str]:
    """Markdown table: one row per metric, one column per law (median; max for τ ratio)."""
    from dq_taskspace.jobs.compare import METRICS

    s = study.summary()
    laws = study.laws
    out = ["| metric | " + " | ".join(laws) + " |", "|---" * (len(laws) + 1) + "|"]
    out.append(
        "| success rate (1 mm, 0.01 rad) | "
        + " | ".join(
            f"{100 * s[law]['success_rate']:.0f} % ({s[law]['successes']})" for law in laws
        )
        + " |"
    )
    for key, (label, unit, scale) in METRICS.items():
        stat = "max" if key == "torque_ratio_max" else "median"
        vals = [s[law][key][stat] for law in laws]
        if all(v is None for v in vals):
            continue
        d = 1 if key in ("qp_solve_us", "control_step_us", "swept_volume_m3") else 3
        label = label.replace("|", "\\|")
        out.append(
            f"| {label}, {stat} [{unit}] | " + " | ".join(_num(v, scale, d) for v in vals) + " |"
        )
    out.append(
        "| EE swept volume, mean [cm³] | "
        + " | ".join(_num(s[law]["swept_volume_m3"]["mean"], 1e6, 1) for law in laws)
        + " |"
    )
    return out


def paired_table(study) -> list[str]:
    """Markdown table of the paired per-task differences."""
    from dq_taskspace.jobs.compare import METRICS, PAIRED_METRICS

    out = [
        "| pair | metric | tasks | first less | second less | median diff | median rel. diff "
        "| sign test p |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, pair in study.paired().items():
        a, b = name.split("_vs_")
        for key in PAIRED_METRICS:
            r = pair[key]
            label, unit, scale = METRICS[key]
            if unit in ("m", "s"):  # differences are small: show them in mm / ms
                unit, scale = "m" + unit, scale * 1e3
            out.append(
                f"| {a} − {b} | {label} | {r['n']} | {r[f'{a}_less']} | {r[f'{b}_less']} | "
                f"{_num(r['median_diff'], scale, 2)} {unit} | {_pct(r['median_rel_diff'])} | "
                f"{_p(r['sign_test_p'])} |"
            )
    return out


#: Paired swept-volume comparisons reported on the page (3 studies x 3 pairs): the
#: Bonferroni level for a family-wise 5 % is 0.05 / N_TESTS.
N_TESTS = 9
ALPHA = 0.05


def verdict(study, where: str) -> tuple[str, str]:
    """A sentence on dq vs geodesic swept volume, generated from the numbers, and its class:
    ``dq_less`` / ``dq_less_nominal`` (p < 0.05 but not at the Bonferroni level) /
    ``geodesic_less`` / ``geodesic_less_nominal`` / ``no_difference``."""
    pair = study.paired()["dq_vs_geodesic"]
    sv = pair["swept_volume_m3"]
    s = study.summary()
    med_dq = s["dq"]["swept_volume_m3"]["median"] * 1e6
    med_geo = s["geodesic"]["swept_volume_m3"]["median"] * 1e6
    n, less, more = sv["n"], sv["dq_less"], sv["geodesic_less"]
    p = sv["sign_test_p"]
    rel = sv["median_rel_diff"]
    base = (
        f"On {where}, dq sweeps less than geodesic in **{less} of {n}** tasks (geodesic less in "
        f"{more}, {sv['ties']} ties; tasks where both converge); median swept volume "
        f"{med_dq:,.0f} cm³ (dq) vs {med_geo:,.0f} cm³ (geodesic), median paired difference "
        f"{_num(sv['median_diff'], 1e6, 1)} cm³ ({_pct(rel)}), two-sided sign test p = {_p(p)}."
    )
    strict = ALPHA / N_TESTS
    if p is not None and p < ALPHA and less != more:
        who = "dq_less" if less > more else "geodesic_less"
        text = (
            " **dq sweeps less than geodesic** here"
            if less > more
            else " **dq does not sweep less than geodesic: geodesic sweeps less** here"
        )
        if p < strict:
            return base + text + f" (significant also at the Bonferroni level {strict:.4f}).", who
        return (
            base + text + f", but only nominally: p is above the Bonferroni level {strict:.4f} "
            f"for the {N_TESTS} swept-volume comparisons of this page, and the margin is "
            f"{_pct(rel)}.",
            who + "_nominal",
        )
    return (
        base + " **dq does not sweep measurably less than geodesic** here: the per-task "
        "differences go both ways and are not distinguishable from chance at this sample size.",
        "no_difference",
    )


def by_rotation(study, where: str) -> str:
    """Mean paired relative swept-volume difference dq − geodesic, overall and by the task's
    rotation angle (the skew the median hides), generated from the numbers."""
    import numpy as np

    rows = []
    for t in study.tasks:
        a, b = study.run(t.index, "dq"), study.run(t.index, "geodesic")
        if a.success and b.success:
            rel = (a.swept_volume_m3 - b.swept_volume_m3) / b.swept_volume_m3
            rows.append((math.degrees(t.rotation_rad), rel))
    if len(rows) < 3:
        return f"On {where}: too few tasks to split by rotation."
    rot, rel = np.array(rows).T
    parts = []
    for lo, hi in ((30, 90), (90, 120), (120, 170)):
        m = (rot >= lo) & (rot < hi if hi < 170 else rot <= hi)
        if m.any():
            parts.append(f"{_pct(float(rel[m].mean()))} for {lo}°–{hi}° ({int(m.sum())} tasks)")
    corr = float(np.corrcoef(rot, rel)[0, 1])
    return (
        f"On {where}, the mean paired difference dq − geodesic is {_pct(float(rel.mean()))} "
        f"(largest {_pct(float(rel.max()))}, smallest {_pct(float(rel.min()))}); by the "
        f"task's rotation: " + ", ".join(parts) + f"; correlation with the rotation angle "
        f"{corr:.2f}."
    )


def overall(results: dict[str, str], rel: dict[str, float | None]) -> str:
    """One generated sentence over the studies' verdict classes."""
    strong = [k for k, v in results.items() if v == "dq_less"]
    nominal = [k for k, v in results.items() if v == "dq_less_nominal"]
    against = [k for k, v in results.items() if v.startswith("geodesic_less")]
    none = [k for k, v in results.items() if v == "no_difference"]
    parts = []
    if strong:
        parts.append(f"dq sweeps significantly less than geodesic on {', '.join(strong)}")
    if nominal:
        parts.append(f"nominally less (not after correction) on {', '.join(nominal)}")
    if none:
        parts.append(f"no measurable difference on {', '.join(none)}")
    if against:
        parts.append(f"geodesic sweeps less on {', '.join(against)}")
    verdict_word = (
        "supported"
        if strong and not against
        else "not supported"
        if not strong and not nominal
        else "at best weakly supported"
    )
    return (
        f"**Overall: the claim that the dual-quaternion law sweeps less volume is "
        f"{verdict_word} against the double-geodesic law** — " + "; ".join(parts) + ". "
        "Median paired differences dq − geodesic: "
        + ", ".join(f"{_pct(v)} ({k})" for k, v in rel.items())
        + "."
    )


def figures(study, prefix: str, outdir: Path) -> dict[str, str]:
    from dq_taskspace.jobs.compare import box_plot, paired_plot, path_plot, representative_task

    names = {}
    keys = (
        "swept_volume_m3",
        "path_length_m",
        "line_deviation_m",
        "screw_deviation_m",
        "time_to_converge_s",
        "rotation_path_rad",
        "torque_ratio_max",
        "qp_solve_us",
    )
    for key in keys:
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


def write_report(arm, rigid, soft, figs: dict, cmd: str, wall: dict, path: Path) -> None:
    import numpy as np

    import dq_taskspace.jobs.compare as C

    studies = [arm, rigid, soft]
    which = "the same" if len(soft.tasks) == len(arm.tasks) else "the first"
    rel_dq_geo = {
        name: st.paired()["dq_vs_geodesic"]["swept_volume_m3"]["median_rel_diff"]
        for name, st in zip(
            (f"Panda kp = {arm.kp[0]:g}", "rigid body", f"Panda kp = {soft.kp[0]:g}"),
            studies,
            strict=True,
        )
    }
    verdicts = {
        f"the Panda at kp = {arm.kp[0]:g}": verdict(arm, f"the Panda at kp = {arm.kp[0]:g}"),
        "the free rigid body": verdict(rigid, "the free rigid body"),
        f"the Panda at kp = {soft.kp[0]:g}": verdict(soft, f"the Panda at kp = {soft.kp[0]:g}"),
    }
    figs_arm, figs_rigid, figs_soft = figs["arm"], figs["rigid"], figs["soft"]
    b = arm.bounds
    rej = len(arm.rejected)
    cand = len(arm.tasks) + rej
    rot = np.degrees([t.rotation_rad for t in arm.tasks])
    tr = np.array([t.translation_m for t in arm.tasks])
    L: list[str] = []
    L += [
        "# The dq, se3 and geodesic laws on the same tasks",
        "",
        "*Generated by `scripts/compare_laws.py` from the run below; do not edit by hand.*",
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
        "## Verdict on the swept-volume claim",
        "",
        *[f"* {v[0]}" for v in verdicts.values()],
        "* " + overall({k: v[1] for k, v in verdicts.items()}, rel_dq_geo),
        *[f"* {by_rotation(st, name)}" for name, st in zip(verdicts, studies, strict=True)],
    ]
    rels = [
        st.paired()[pair]["swept_volume_m3"]["median_rel_diff"]
        for st in studies
        for pair in st.paired()
        if st.paired()[pair]["swept_volume_m3"]["median_rel_diff"] is not None
    ]
    pr = rigid.paired()["dq_vs_geodesic"]
    pa = arm.paired()["dq_vs_geodesic"]
    L += [
        f"* Path shape (rigid body, dq − geodesic, median over tasks): TCP path length "
        f"{_pct(pr['path_length_m']['median_rel_diff'])}, largest deviation from the straight "
        f"line {_num(pr['line_deviation_m']['median_diff'], 1e3, 1)} mm, from the screw path "
        f"{_num(pr['screw_deviation_m']['median_diff'], 1e3, 1)} mm. On the Panda at kp = "
        f"{arm.kp[0]:g}: path length "
        f"{_pct(pa['path_length_m']['median_rel_diff'])}, straight-line deviation "
        f"{_num(pa['line_deviation_m']['median_diff'], 1e3, 1)} mm, screw deviation "
        f"{_num(pa['screw_deviation_m']['median_diff'], 1e3, 1)} mm.",
        "* Medians over the tasks, dq / se3 / geodesic:",
        "",
        "  | study | straight-line deviation [mm] | screw-path deviation [mm] "
        "| swept volume [cm³] |",
        "  |---|---|---|---|",
        *[
            f"  | {name} | {_meds(st, 'line_deviation_m')} | {_meds(st, 'screw_deviation_m')} | "
            f"{_meds(st, 'swept_volume_m3', 1e6)} |"
            for name, st in (
                ("free rigid body", rigid),
                (f"Panda, kp = {arm.kp[0]:g}", arm),
                (f"Panda, kp = {soft.kp[0]:g}", soft),
            )
        ],
        "",
        "## The Panda (torque QP, limits)",
        "",
        *law_table(arm),
        "",
        "(time to converge over the converged runs; QP and control-step times are wall-clock "
        "medians per run, measured while the study ran in parallel, and are not reproducible.)",
        "",
        f"![swept volume](comparison/{figs_arm['swept_volume_m3']})",
        f"![paired swept volume](comparison/{figs_arm['paired']})",
        "",
        f"![path length](comparison/{figs_arm['path_length_m']})",
        f"![straight-line deviation](comparison/{figs_arm['line_deviation_m']})",
        f"![screw deviation](comparison/{figs_arm['screw_deviation_m']})",
        f"![time to converge](comparison/{figs_arm['time_to_converge_s']})",
        f"![torque ratio](comparison/{figs_arm['torque_ratio_max']})",
        f"![QP solve time](comparison/{figs_arm['qp_solve_us']})",
        "",
        f"TCP paths of a typical task (task {figs_arm['task']}: the one whose dq-vs-geodesic "
        "swept-volume difference is nearest the median):",
        "",
        f"![paths](comparison/{figs_arm['paths']})",
        "",
        "## The free rigid body (the laws alone)",
        "",
        *law_table(rigid),
        "",
        f"![swept volume](comparison/{figs_rigid['swept_volume_m3']})",
        f"![paired swept volume](comparison/{figs_rigid['paired']})",
        f"![straight-line deviation](comparison/{figs_rigid['line_deviation_m']})",
        f"![screw deviation](comparison/{figs_rigid['screw_deviation_m']})",
        "",
        f"![paths](comparison/{figs_rigid['paths']})",
        "",
        f"## The Panda at kp = {soft.kp[0]:g}, kd = {soft.kd[0]:g} (limits bind less)",
        "",
        *law_table(soft),
        "",
        f"![swept volume](comparison/{figs_soft['swept_volume_m3']})",
        f"![paired swept volume](comparison/{figs_soft['paired']})",
        f"![straight-line deviation](comparison/{figs_soft['line_deviation_m']})",
        f"![screw deviation](comparison/{figs_soft['screw_deviation_m']})",
        "",
        f"![paths](comparison/{figs_soft['paths']})",
        "",
        "## Paired per-task differences",
        "",
        'Over the tasks where both laws of a pair converge; "first less" counts the tasks where',
        "the first law's figure is smaller; the sign test drops ties.",
        "",
        "### Panda",
        "",
        *paired_table(arm),
        "",
        "### Free rigid body",
        "",
        *paired_table(rigid),
        "",
        f"### Panda at kp = {soft.kp[0]:g}",
        "",
        *paired_table(soft),
        "",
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
        f"  the geodesic law's median straight-line deviation is {_med(rigid, 'geodesic')} mm on "
        f"the rigid body, {_med(arm, 'geodesic')} mm on the Panda at kp = {arm.kp[0]:g} and "
        f"{_med(soft, 'geodesic')} mm at kp = {soft.kp[0]:g}; the se3 law's median screw-path "
        f"deviation is {_med(rigid, 'se3', 'screw_deviation_m')} / "
        f"{_med(arm, 'se3', 'screw_deviation_m')} / {_med(soft, 'se3', 'screw_deviation_m')} mm.",
        "* The swept volume is mostly the rotating hand: the three laws turn it by about the",
        "  same total angle (the 'rotation turned' rows), so the translation path is the lever;",
        f"  the median paired swept-volume differences of the pairs lie between "
        f"{_pct(min(rels))} and {_pct(max(rels))} across the studies above.",
        "",
    ]
    path.write_text("\n".join(L))


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=50)
    ap.add_argument("--duration", type=float, default=3.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--soft-tasks", type=int, default=50, help="tasks of the low-gain arm study")
    ap.add_argument("--soft-kp", type=float, default=25.0)
    ap.add_argument("--soft-kd", type=float, default=10.0)
    ap.add_argument("--soft-duration", type=float, default=4.0)
    ap.add_argument("--docs", default=str(REPO / "docs"), help="docs directory")
    args = ap.parse_args(argv)

    from dq_taskspace.cli._common import write_json
    from dq_taskspace.jobs.compare import run_study, summary_table, write_csv

    docs = Path(args.docs)
    figdir = docs / "comparison"
    figdir.mkdir(parents=True, exist_ok=True)
    workers = args.workers or os.cpu_count() or 1
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    arm = run_study("panda", args.tasks, seed=args.seed, duration=args.duration, workers=workers)
    t1 = time.perf_counter()
    rigid = run_study(
        "panda",
        seed=args.seed,
        duration=args.duration,
        rigid=True,
        task_indices=[t.index for t in arm.tasks],
        workers=workers,
    )
    t2 = time.perf_counter()
    soft = run_study(
        "panda",
        seed=args.seed,
        duration=args.soft_duration,
        kp=args.soft_kp,
        kd=args.soft_kd,
        task_indices=[t.index for t in arm.tasks[: args.soft_tasks]],
        workers=workers,
    )
    t3 = time.perf_counter()
    studies = {"arm": arm, "rigid": rigid, "soft": soft}
    for st in studies.values():
        sys.stdout.write(summary_table(st) + "\n\n")
    figs = {}
    for name, st in studies.items():
        write_json(st.to_json(), str(figdir / f"compare_{name}.json"))
        write_csv(st, figdir / f"runs_{name}.csv")
        figs[name] = figures(st, name, figdir)
    cmd = (
        f".venv/bin/python scripts/compare_laws.py --tasks {args.tasks} --duration "
        f"{args.duration:g} --seed {args.seed} --workers {workers} --soft-tasks "
        f"{args.soft_tasks} --soft-kp {args.soft_kp:g} --soft-kd {args.soft_kd:g} "
        f"--soft-duration {args.soft_duration:g}"
    )
    wall = {"arm": t1 - t0, "rigid": t2 - t1, "soft": t3 - t2, "load": load, "workers": workers}
    write_report(arm, rigid, soft, figs, cmd, wall, docs / "comparison.md")
    sys.stdout.write(f"wrote {docs / 'comparison.md'} ({t3 - t0:.0f} s)\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
