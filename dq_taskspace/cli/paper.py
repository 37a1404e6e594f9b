"""``dq-taskspace paper --out DIR``: reproduce the paper's §4 (Fig. 1–3) and test its claims.

Writes ``fig1_regulation.png``, ``fig1_printed_sign.png``, ``fig2_tracking.png``,
``fig3_se2_paths.png``, ``fig3_swept.png``, ``paper.json`` (the numbers behind them) into DIR and
the report ``--md`` (default ``DIR/paper.md``) with the figures embedded, every claim of the
paper beside what this reproduction finds. All simulations use :mod:`dq_taskspace.sim.rigid_body`
(geometric Crouch–Grossman integrator) and the laws of :mod:`dq_taskspace.laws` (the code the
arm uses). ``--quick`` shortens runs and coarsens the raster (for tests; numbers differ).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from dq_taskspace.cli._common import add_json_flag, check_writable, write_json

__all__ = ["add_parser", "reproduce", "run"]

#: Gains of the paper's §4 (Fig. 1; also used for Fig. 2, for which the paper gives none).
KP_FIG1, KD_FIG1 = 1.5, 0.8
#: Gains of Fig. 3.
KP_FIG3 = (1.0, 1.0, 1.0, 8.0, 8.0, 8.0)
KD_FIG3 = (0.5, 0.5, 0.5, 4.0, 4.0, 4.0)
#: Starts of Fig. 3 (base-frame position; heading π/2).
STARTS_FIG3 = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
#: Footprint of the planar robot [m] (length along the heading, width).
FOOTPRINT = (0.2, 0.1)
#: Radii [m] outside which the position's winding about the goal is counted: 10 % of the start
#: distance (the scale of the motion) and 1 cm (includes the final hook around the goal).
WIND_RADII = (0.1, 0.01)


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "paper",
        help="reproduce the paper's simulations (Fig. 1-3) and check its claims",
        description=__doc__.split("\n\n")[0].replace("``", ""),
    )
    p.add_argument("--out", required=True, help="directory for the PNGs and paper.json")
    p.add_argument("--md", default=None, help="markdown report to write (default DIR/paper.md)")
    p.add_argument("--quick", action="store_true", help="short runs, coarse raster (for tests)")
    add_json_flag(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    md = Path(args.md) if args.md else out / "paper.md"
    check_writable(out_dir=str(out), json_path=args.json, md=str(md))
    data = reproduce(out, md_path=md, quick=bool(args.quick), log=sys.stderr)
    write_json(data, args.json)
    if args.json != "-":
        sys.stdout.write(f"wrote {out / 'paper.json'}, {md} and {len(data['figures'])} figures\n")
    return 0


# --------------------------------------------------------------------------------------------
# Settings
# --------------------------------------------------------------------------------------------


def _settings(quick: bool) -> dict[str, Any]:
    if quick:
        return {
            "fig1_T": 40.0, "fig1_dt": 5e-3, "printed_T": 8.0, "fig2_T": 40.0, "fig2_dt": 1e-2,
            "fig3_T": 10.0, "fig3_dt": 5e-3, "cell": 0.005, "extra_laws": ("geodesic",),
            "lam_T": 15.0, "lam_dt": 5e-3, "kp_list": (0.5,), "kp_dt": 2e-2, "random_n": 2,
            "random_T": 40.0, "random_dt": 1e-2,
        }  # fmt: skip
    return {
        "fig1_T": 40.0, "fig1_dt": 1e-3, "printed_T": 10.0, "fig2_T": 60.0, "fig2_dt": 1e-3,
        "fig3_T": 40.0, "fig3_dt": 2e-3, "cell": 0.002, "extra_laws": ("geodesic", "se3"),
        "lam_T": 30.0, "lam_dt": 2e-3, "kp_list": (0.02, 0.1, 0.5), "kp_dt": 1e-2,
        "random_n": 20, "random_T": 60.0, "random_dt": 5e-3,
    }  # fmt: skip


# --------------------------------------------------------------------------------------------
# Studies (each returns plain numbers plus arrays kept for the figures under "_" keys)
# --------------------------------------------------------------------------------------------


def _local_extrema(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    inner = slice(1, -1)
    maxima = np.nonzero((y[inner] > y[:-2]) & (y[inner] >= y[2:]))[0] + 1
    minima = np.nonzero((y[inner] < y[:-2]) & (y[inner] <= y[2:]))[0] + 1
    return maxima, minima


def study_fig1(s: dict[str, Any]) -> dict[str, Any]:
    """Regulation (35) from the paper's (projected) start: corrected sign and printed sign."""
    from dq_taskspace.geometry import dualquat as dq
    from dq_taskspace.laws import make_law
    from dq_taskspace.sim import rigid_body as rb

    printed, x0, qdot = rb.paper_fig1_start()
    p_printed = np.asarray(dq.quat_mul(dq.quat_conj(printed[:4]), printed[4:]), dtype=float) * 2
    res = rb.simulate(make_law("dq", KP_FIG1, KD_FIG1), x0, duration=s["fig1_T"], dt=s["fig1_dt"])
    qs = res.x[:, 0]
    maxima, minima = _local_extrema(qs)
    first_min = int(minima[0]) if minima.size else int(np.argmin(qs))
    rebound = int(maxima[maxima > first_min][0]) if np.any(maxima > first_min) else None
    zeta = KD_FIG1 / (2 * math.sqrt(KP_FIG1))
    out: dict[str, Any] = {
        "kp": KP_FIG1,
        "kd": KD_FIG1,
        "x0_printed": printed,
        "x0_printed_q_dot_qo": qdot,
        "x0_printed_q_norm": float(np.linalg.norm(printed[:4])),
        "x0_printed_p_quaternion": p_printed,
        "x0_projected": x0,
        "x0_projection_distance": float(np.linalg.norm(printed - x0)),
        "x0_p_body_m": dq.dq_translation_body(x0),
        "x0_t_base_m": dq.dq_translation(x0),
        "final_dq": res.x[-1],
        "final_log_norm": float(res.log_error_norm[-1]),
        "final_qs": float(qs[-1]),
        "equilibrium": "-" if res.x[-1, 0] < 0 else "+",
        "qs_monotone": bool(np.all(np.diff(qs) <= 1e-12)),
        "qs_first_min_t_s": float(res.t[first_min]),
        "qs_first_min": float(qs[first_min]),
        "qs_rebound_t_s": float(res.t[rebound]) if rebound is not None else None,
        "qs_rebound_max": float(qs[rebound]) if rebound is not None else None,
        "qs_local_maxima": len(maxima),
        "damping_ratio_rotation": zeta,
        "predicted_overshoot_ratio": math.exp(-zeta * math.pi / math.sqrt(1 - zeta * zeta)),
        "lambda_switches": res.lambda_switches,
        "path_length_m": rb.path_length(res.x),
        "duration_s": s["fig1_T"],
        "dt_s": s["fig1_dt"],
        "_res": res,
    }
    # The printed sign of eq. (35), λ fixed once (eq. 28): no switch can rescue it.
    bad = rb.simulate(
        make_law("dq", KP_FIG1, KD_FIG1, sign="paper", delta=1.0),
        x0,
        duration=s["printed_T"],
        dt=s["fig1_dt"],
    )
    t_bad = np.linalg.norm(np.asarray(dq.dq_translation(bad.x), dtype=float), axis=1)
    out["printed_sign"] = {
        "delta": 1.0,
        "final_qs": float(bad.x[-1, 0]),
        "final_log_norm": float(bad.log_error_norm[-1]),
        "final_distance_m": float(t_bad[-1]),
        "initial_distance_m": float(t_bad[0]),
        "lambda_switches": bad.lambda_switches,
        "duration_s": s["printed_T"],
        "_res": bad,
    }
    # The printed sign with the hysteresis switch of laws/dq (δ = 0.2).
    resc = rb.simulate(
        make_law("dq", KP_FIG1, KD_FIG1, sign="paper"), x0, duration=s["fig1_T"], dt=s["fig1_dt"]
    )
    t_resc = np.linalg.norm(np.asarray(dq.dq_translation(resc.x), dtype=float), axis=1)
    out["printed_sign_hysteresis"] = {
        "delta": 0.2,
        "final_qs": float(resc.x[-1, 0]),
        "final_log_norm": float(resc.log_error_norm[-1]),
        "max_distance_m": float(t_resc.max()),
        "lambda_switches": resc.lambda_switches,
        "rotation_turned_rad": rb.rotation_turned(resc.x),
        "rotation_turned_corrected_rad": rb.rotation_turned(res.x),
        "_res": resc,
    }
    return out


def study_fig2(s: dict[str, Any]) -> dict[str, Any]:
    """Tracking (41) of the line q̂_dl(t) from (1,0,0,0) + ε(0,−2,0,0) at rest."""
    from dq_taskspace.geometry import dualquat as dq
    from dq_taskspace.laws import make_law
    from dq_taskspace.sim import rigid_body as rb

    ref = rb.paper_line_reference()
    x0 = np.array([1.0, 0, 0, 0, 0, -2.0, 0, 0])
    res = rb.simulate(
        make_law("dq", KP_FIG1, KD_FIG1), x0, duration=s["fig2_T"], dt=s["fig2_dt"], reference=ref
    )
    printed_dual_rate = np.array([-0.1089, 0.0777, 0.0777, 0.0777])
    x_d0, x_d1 = ref(0.0).x_d, ref(1.0).x_d
    pos_err = np.linalg.norm(
        np.asarray(dq.dq_translation(res.x) - dq.dq_translation(res.x_ref), dtype=float), axis=1
    )
    return {
        "kp": KP_FIG1,
        "kd": KD_FIG1,
        "x0": x0,
        "x0_p_body_m": dq.dq_translation_body(x0),
        "reference_q": x_d0[:4],
        "reference_q_printed": [0.7775, 0.3631, 0.3631, 0.3631],
        "reference_dual_rate": x_d1[4:] - x_d0[4:],
        "reference_dual_rate_printed": printed_dual_rate,
        "reference_max_coeff_mismatch": float(
            max(
                np.abs(x_d0[:4] - [0.7775, 0.3631, 0.3631, 0.3631]).max(),
                np.abs(x_d1[4:] - x_d0[4:] - printed_dual_rate).max(),
            )
        ),
        "reference_rotation_vector": 2 * np.asarray(dq.quat_log(x_d0[:4]), dtype=float),
        "reference_speed_m_s": float(np.linalg.norm(ref(0.0).twist_d[3:])),
        "final_error_dq": res.error[-1],
        "final_log_norm": float(res.log_error_norm[-1]),
        "final_position_error_m": float(pos_err[-1]),
        "equilibrium": "+" if res.error[-1, 0] >= 0 else "-",
        "converged": bool(res.log_error_norm[-1] < 1e-6),
        "time_to_1cm_s": _settle_time(res.t, pos_err, 0.01),
        "lambda_switches": res.lambda_switches,
        "duration_s": s["fig2_T"],
        "dt_s": s["fig2_dt"],
        "_res": res,
    }


def _settle_time(t: np.ndarray, err: np.ndarray, tol: float) -> float | None:
    above = np.nonzero(err > tol)[0]
    if above.size == 0:
        return 0.0
    if above[-1] == len(t) - 1:
        return None
    return float(t[above[-1] + 1])


def _winding(c: np.ndarray, radius: float) -> float:
    """Total |angle| [rad] swept by the position vector about the goal while ‖t‖ > radius."""
    r = np.hypot(c[:, 0], c[:, 1])
    ang = np.unwrap(np.arctan2(c[:, 1], c[:, 0]))
    d = np.abs(np.diff(ang))
    keep = (r[:-1] > radius) & (r[1:] > radius)
    return float(d[keep].sum())


def _max_deviation(c: np.ndarray) -> float:
    """Largest distance [m] of the planar path from the straight segment start → goal (0, 0)."""
    a = c[0, :2]
    n = float(np.linalg.norm(a))
    u = a / n
    pts = c[:, :2]
    along = np.clip(pts @ u, 0.0, n)
    return float(np.linalg.norm(pts - along[:, None] * u, axis=1).max())


def study_fig3(s: dict[str, Any]) -> dict[str, Any]:
    """SE(2) regulation from (±1, 0), (0, ±1) at heading π/2: dq vs decoupled (and others)."""
    from dq_taskspace.laws import make_law
    from dq_taskspace.sim import rigid_body as rb

    laws = ("dq", "decoupled", *s["extra_laws"])
    runs: dict[str, list[dict[str, Any]]] = {}
    for name in laws:
        runs[name] = []
        for x, y in STARTS_FIG3:
            res = rb.simulate(
                make_law(name, KP_FIG3, KD_FIG3),
                rb.se2_pose(x, y, math.pi / 2),
                duration=s["fig3_T"],
                dt=s["fig3_dt"],
                planar=True,
            )
            c = rb.se2_coords(res.x)
            area, mask, origin = rb.swept_area_2d(
                res.x, length=FOOTPRINT[0], width=FOOTPRINT[1], cell=s["cell"]
            )
            runs[name].append(
                {
                    "start": [x, y, math.pi / 2],
                    "final_log_norm": float(res.log_error_norm[-1]),
                    "final_xy_theta": c[-1],
                    "path_length_m": rb.path_length(res.x),
                    "rotation_turned_rad": rb.rotation_turned(res.x),
                    "swept_area_m2": area,
                    "winding_rad": _winding(c, WIND_RADII[0]),
                    "winding_1cm_rad": _winding(c, WIND_RADII[1]),
                    "max_deviation_m": _max_deviation(c),
                    "_c": c,
                    "_mask": mask,
                    "_origin": origin,
                }
            )
    summary = {}
    for name in laws:
        rs = runs[name]
        summary[name] = {
            "swept_area_m2_total": float(sum(r["swept_area_m2"] for r in rs)),
            "path_length_m_total": float(sum(r["path_length_m"] for r in rs)),
            "winding_rad_total": float(sum(r["winding_rad"] for r in rs)),
            "winding_1cm_rad_total": float(sum(r["winding_1cm_rad"] for r in rs)),
            "max_deviation_m": float(max(r["max_deviation_m"] for r in rs)),
        }
    return {
        "kp": KP_FIG3,
        "kd": KD_FIG3,
        "footprint_m": FOOTPRINT,
        "cell_m": s["cell"],
        "wind_radii_m": WIND_RADII,
        "duration_s": s["fig3_T"],
        "dt_s": s["fig3_dt"],
        "laws": list(laws),
        "runs": runs,
        "summary": summary,
        "dq_less_area_every_start": bool(
            all(
                a["swept_area_m2"] < b["swept_area_m2"]
                for a, b in zip(runs["dq"], runs["decoupled"], strict=True)
            )
        ),
        "dq_less_winding_every_start": bool(
            all(
                a["winding_rad"] < b["winding_rad"]
                for a, b in zip(runs["dq"], runs["decoupled"], strict=True)
            )
        ),
        "dq_less_deviation_every_start": bool(
            all(
                a["max_deviation_m"] < b["max_deviation_m"]
                for a, b in zip(runs["dq"], runs["decoupled"], strict=True)
            )
        ),
    }


def _spin_reference(wz: float):
    """Reference spinning about z at wz rad/s, at the origin (a Reference per time)."""
    from dq_taskspace.laws import Reference

    twist = np.array([0.0, 0.0, wz, 0.0, 0.0, 0.0])
    zero = np.zeros(6)

    def ref(t: float):
        h = 0.5 * wz * t
        return Reference(np.array([math.cos(h), 0, 0, math.sin(h), 0, 0, 0, 0]), twist, zero)

    return ref


def study_lambda(s: dict[str, Any]) -> dict[str, Any]:
    """Tracking a fast spin from rest: λ fixed once (eq. 28) vs the hysteresis switch."""
    from dq_taskspace.geometry import dualquat as dq
    from dq_taskspace.laws import make_law
    from dq_taskspace.sim import rigid_body as rb

    wz = 8.0
    out: dict[str, Any] = {"omega_d_rad_s": wz, "kp": KP_FIG1, "kd": KD_FIG1}
    for key, delta in (("fixed", 1.0), ("hysteresis", 0.2)):
        res = rb.simulate(
            make_law("dq", KP_FIG1, KD_FIG1, delta=delta),
            rb.IDENTITY,
            duration=s["lam_T"],
            dt=s["lam_dt"],
            reference=_spin_reference(wz),
        )
        ang = np.asarray(dq.rotation_angle(res.error[:, :4]), dtype=float)
        out[key] = {
            "delta": delta,
            "final_log_norm": float(res.log_error_norm[-1]),
            "equilibrium": "+" if res.error[-1, 0] >= 0 else "-",
            "lambda_switches": res.lambda_switches,
            "min_error_qs": float(res.error[:, 0].min()),
            "error_angle_integral_rad_s": float(np.sum(0.5 * (ang[1:] + ang[:-1])) * res.dt),
            "time_to_0p05rad_s": _settle_time(res.t, ang, 0.05),
            "error_turned_rad": rb.rotation_turned(res.error),
        }
    return out


def study_small_kp(s: dict[str, Any]) -> dict[str, Any]:
    """No lower bound on k_p? Small k_p, start 170° away with a twist pushing past 180°."""
    from dq_taskspace.geometry import dualquat as dq
    from dq_taskspace.laws import make_law
    from dq_taskspace.sim import rigid_body as rb

    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    ang0 = math.radians(170.0)
    q0 = np.concatenate([[math.cos(ang0 / 2)], math.sin(ang0 / 2) * axis])
    x0 = np.asarray(dq.dq_from_rt(q0, np.array([0.5, -0.3, 0.2])), dtype=float)
    twist0 = np.concatenate([1.0 * axis, np.zeros(3)])
    rows = []
    for kp in s["kp_list"]:
        kd = 2.0 * math.sqrt(kp)  # critically damped rotation, so the test is about k_p alone
        T = min(40.0 / math.sqrt(kp), 300.0)
        for name, opts in (("dq", {}), ("dq_fixed_lambda", {"delta": 1.0}), ("se3", {})):
            law = make_law("dq" if name.startswith("dq") else name, kp, kd, **opts)
            res = rb.simulate(law, x0, twist0, duration=T, dt=s["kp_dt"])
            ang = np.asarray(dq.rotation_angle(res.x[:, :4]), dtype=float)
            rows.append(
                {
                    "law": name,
                    "kp": kp,
                    "kd": kd,
                    "duration_s": T,
                    "final_log_norm": float(res.log_error_norm[-1]),
                    "converged": bool(res.log_error_norm[-1] < 1e-6),
                    "equilibrium": "+" if res.x[-1, 0] >= 0 else "-",
                    "crossed_pi": bool(np.any(res.x[:, 0] * x0[0] < 0)),
                    "max_angle_deg": float(np.degrees(ang.max())),
                    "rotation_turned_rad": rb.rotation_turned(res.x),
                    "lambda_switches": res.lambda_switches,
                }
            )
    return {
        "x0": x0,
        "twist0": twist0,
        "start_angle_deg": 170.0,
        "dt_s": s["kp_dt"],
        "runs": rows,
    }


def study_random(s: dict[str, Any]) -> dict[str, Any]:
    """Regulation by dq (35, corrected sign) from random poses and twists (seeded)."""
    from dq_taskspace.geometry import dualquat as dq
    from dq_taskspace.laws import make_law
    from dq_taskspace.sim import rigid_body as rb

    rng = np.random.default_rng(2008)
    finals, eqs, signs0 = [], [], []
    for _ in range(s["random_n"]):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        x0 = np.asarray(dq.dq_from_rt(q, rng.uniform(-2, 2, size=3)), dtype=float)
        twist0 = rng.normal(size=6)
        res = rb.simulate(
            make_law("dq", KP_FIG1, KD_FIG1), x0, twist0, duration=s["random_T"], dt=s["random_dt"]
        )
        finals.append(float(res.log_error_norm[-1]))
        eqs.append("+" if res.x[-1, 0] >= 0 else "-")
        signs0.append("+" if x0[0] >= 0 else "-")
    return {
        "n": s["random_n"],
        "kp": KP_FIG1,
        "kd": KD_FIG1,
        "duration_s": s["random_T"],
        "max_final_log_norm": float(max(finals)),
        "all_converged": bool(max(finals) < 1e-6),
        "equilibria": eqs,
        "start_signs": signs0,
    }


def study_kinematic() -> dict[str, Any]:
    """W of eq. (27) under the kinematic law (26): measured decay rate vs the printed one."""
    from dq_taskspace.sim import rigid_body as rb

    kp = 1.5
    x0 = rb.paper_fig1_start()[1]
    res = rb.simulate_kinematic(x0, kp, duration=4.0, dt=1e-3, lam=None)
    w = res.w
    fit = np.polyfit(res.t[w > 1e-12], np.log(w[w > 1e-12]), 1)[0]
    return {
        "kp": kp,
        "measured_rate_1_s": float(-fit),
        "printed_rate_1_s": kp,
        "derived_rate_1_s": 2 * kp,
        "w0": float(w[0]),
        "w_at_2s": float(w[2000]),
    }


# --------------------------------------------------------------------------------------------
# Figures
# --------------------------------------------------------------------------------------------


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig1(d: dict[str, Any], path: Path) -> None:
    from dq_taskspace.geometry import dualquat as dq

    plt = _plt()
    res = d["_res"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for i, lab in enumerate(("$q_s$", "$q_x$", "$q_y$", "$q_z$")):
        ax[0].plot(res.t, res.x[:, i], label=lab)
    ax[0].axhline(-1, color="k", lw=0.5, ls=":")
    if d["qs_rebound_t_s"] is not None:
        ax[0].annotate(
            f"$q_s$ rebounds to {d['qs_rebound_max']:.3f}",
            (d["qs_rebound_t_s"], d["qs_rebound_max"]),
            xytext=(8, -0.6),
            arrowprops={"arrowstyle": "->"},
        )
    ax[0].set(title="(a) quaternion part q(t)", xlabel="t [s]", xlim=(0, 15))
    ax[0].legend(loc="right")
    p = np.asarray(dq.dq_translation_body(res.x), dtype=float)
    tb = np.asarray(dq.dq_translation(res.x), dtype=float)
    for i, lab in enumerate("xyz"):
        (line,) = ax[1].plot(res.t, p[:, i], label=f"$p_{lab}$ (body, eq. 9)")
        ax[1].plot(res.t, tb[:, i], ls="--", color=line.get_color(), lw=0.8,
                   label=f"$t_{lab}=2q^o q^*$ (base, caption)")  # fmt: skip
    ax[1].set(title="(b) translation part [m]", xlabel="t [s]", xlim=(0, 15))
    ax[1].legend(fontsize=7, ncol=2)
    fig.suptitle(
        f"Fig. 1: regulation by (35) with the corrected sign, $k_p$={d['kp']}, $k_d$={d['kd']}, "
        "from the projected $\\hat q(0)$"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig1_printed(d: dict[str, Any], path: Path) -> None:
    from dq_taskspace.geometry import dualquat as dq

    plt = _plt()
    good, bad, resc = d["_res"], d["printed_sign"]["_res"], d["printed_sign_hysteresis"]["_res"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for r, lab, st in ((good, "corrected $-2k_p\\log(\\lambda\\hat q)$", "-"),
                       (bad, "printed, $\\lambda$ fixed (eq. 28)", "--"),
                       (resc, "printed + hysteresis $\\delta$=0.2", ":")):  # fmt: skip
        ax[0].plot(r.t, r.x[:, 0], st, label=lab)
        dist = np.linalg.norm(np.asarray(dq.dq_translation(r.x), dtype=float), axis=1)
        ax[1].semilogy(r.t, np.maximum(dist, 1e-9), st, label=lab)
    ax[0].set(title="$q_s(t)$", xlabel="t [s]", xlim=(0, 20))
    ax[1].set(title="distance to the goal $\\|t\\|$ [m]", xlabel="t [s]", xlim=(0, 20))
    ax[0].legend(fontsize=8)
    fig.suptitle("The sign of eq. (35): only the corrected law reaches $-\\hat O$")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def fig2(d: dict[str, Any], path: Path) -> None:
    from dq_taskspace.geometry import dualquat as dq

    plt = _plt()
    res = d["_res"]
    e = res.error
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    for i, lab in enumerate(("$q_s$", "$q_x$", "$q_y$", "$q_z$")):
        ax[0].plot(res.t, e[:, i], label=lab)
        ax[1].plot(res.t, e[:, 4 + i], label=lab.replace("q", "q^o"))
    ax[0].set(title="error, quaternion part", xlabel="t [s]")
    ax[1].set(title="error, dual part $q^o$", xlabel="t [s]")
    ax[0].legend()
    ax[1].legend()
    ax[2].semilogy(res.t, np.maximum(res.log_error_norm, 1e-16))
    ax[2].set(title="$\\|\\log \\hat q_e\\|$", xlabel="t [s]")
    fig.suptitle(
        f"Fig. 2: tracking error of (41) for the line $\\hat q_{{dl}}(t)$, "
        f"$k_p$={d['kp']}, $k_d$={d['kd']}, from (1,0,0,0)+ε(0,−2,0,0)"
    )
    _ = dq
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _draw_frames(ax, c: np.ndarray, spacing: float, size: float) -> None:
    """Two perpendicular bars (body x red, body y green) every ``spacing`` of motion, where
    motion = path length + 0.1 m per radian turned, so frames appear both along the path and
    while the body turns in place; frames closer than 2 cm to the goal are skipped."""
    move = np.hypot(np.diff(c[:, 0]), np.diff(c[:, 1])) + 0.1 * np.abs(np.diff(c[:, 2]))
    s = np.concatenate([[0.0], np.cumsum(move)])
    idx = np.searchsorted(s, np.arange(0.0, s[-1], spacing))
    for x, y, th in c[np.unique(idx)]:
        if math.hypot(x, y) < 0.02:
            continue
        ax.plot([x, x + size * math.cos(th)], [y, y + size * math.sin(th)], "r-", lw=0.8)
        ax.plot([x, x - size * math.sin(th)], [y, y + size * math.cos(th)], "g-", lw=0.8)


_FIG3_TITLES = {
    "dq": "(a) dual-quaternion law (35)",
    "decoupled": "(b) conventional: drops ω × p",
    "geodesic": "(c) double geodesic (base-frame t)",
    "se3": "(d) Bullo–Murray SE(3) log6",
}


def _panels(plt, n: int):
    """n square panels, in one row up to 3, else 2 × 2."""
    rows, cols = (1, n) if n <= 3 else (2, math.ceil(n / 2))
    fig, ax = plt.subplots(rows, cols, figsize=(5.2 * cols, 5.4 * rows), squeeze=False)
    return fig, list(ax.ravel())[:n]


def fig3(d: dict[str, Any], path: Path) -> None:
    plt = _plt()
    names = [n for n in _FIG3_TITLES if n in d["runs"]]
    fig, ax = _panels(plt, len(names))
    for a, name in zip(ax, names, strict=True):
        for r in d["runs"][name]:
            c = r["_c"]
            a.plot(c[:, 0], c[:, 1], "k-", lw=1)
            _draw_frames(a, c, 0.12, 0.07)
            a.plot(*c[0, :2], "bo", ms=4)
        a.set(title=_FIG3_TITLES[name], xlabel="x [m]", ylabel="y [m]", aspect="equal")
        a.set(xlim=(-1.2, 1.2), ylim=(-1.2, 1.2))
        a.plot(0, 0, "k+", ms=10)
        a.grid(alpha=0.3)
    fig.suptitle(
        "Fig. 3: SE(2) regulation from (±1,0), (0,±1), heading π/2 "
        "(frames: red = body x, green = body y)"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def fig3_swept(d: dict[str, Any], path: Path) -> None:
    plt = _plt()
    names = [n for n in _FIG3_TITLES if n in d["runs"]]
    fig, ax = _panels(plt, len(names))
    cell = d["cell_m"]
    for a, name in zip(ax, names, strict=True):
        for k, r in enumerate(d["runs"][name]):
            m = r["_mask"]
            x0, y0 = r["_origin"]
            ext = (x0, x0 + m.shape[1] * cell, y0, y0 + m.shape[0] * cell)
            rgba = np.zeros((*m.shape, 4))
            rgba[m] = (*plt.cm.tab10(k)[:3], 0.45)
            a.imshow(rgba, origin="lower", extent=ext, interpolation="nearest")
            a.plot(r["_c"][:, 0], r["_c"][:, 1], "k-", lw=0.5)
        total = d["summary"][name]["swept_area_m2_total"]
        a.set(title=f"{name}: {total:.4f} m² (4 starts)", xlabel="x [m]", ylabel="y [m]")
        a.set(xlim=(-1.35, 1.35), ylim=(-1.35, 1.35), aspect="equal")
    fig.suptitle(
        f"Area swept by a {FOOTPRINT[0]} m × {FOOTPRINT[1]} m footprint "
        f"({cell * 1e3:g} mm raster, ScLERP between samples)"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


# --------------------------------------------------------------------------------------------
# Driver and report
# --------------------------------------------------------------------------------------------


def _strip(obj: Any) -> Any:
    """Drop the "_..." keys (arrays kept for the figures) before writing JSON."""
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    return obj


def reproduce(
    out_dir: str | os.PathLike, *, md_path: str | os.PathLike | None = None, quick: bool = False,
    log=None,
) -> dict[str, Any]:  # fmt: skip
    """Run every study, write the figures, ``paper.json`` and the markdown report.

    Returns the JSON data (without the arrays). ``log`` (a text stream) gets progress lines.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = Path(md_path) if md_path is not None else out / "paper.md"
    s = _settings(quick)

    def say(msg: str) -> None:
        if log is not None:
            log.write(f"paper: {msg}\n")
            log.flush()

    say("Fig. 1 (regulation, corrected and printed sign)")
    d1 = study_fig1(s)
    say("Fig. 2 (line tracking)")
    d2 = study_fig2(s)
    say("Fig. 3 (SE(2), 4 starts per law)")
    d3 = study_fig3(s)
    say("λ switch, small k_p, random starts, kinematic W")
    dl = study_lambda(s)
    dk = study_small_kp(s)
    dr = study_random(s)
    dw = study_kinematic()
    figures = {
        "fig1": "fig1_regulation.png",
        "fig1_printed_sign": "fig1_printed_sign.png",
        "fig2": "fig2_tracking.png",
        "fig3": "fig3_se2_paths.png",
        "fig3_swept": "fig3_swept.png",
    }
    say("figures")
    fig1(d1, out / figures["fig1"])
    fig1_printed(d1, out / figures["fig1_printed_sign"])
    fig2(d2, out / figures["fig2"])
    fig3(d3, out / figures["fig3"])
    fig3_swept(d3, out / figures["fig3_swept"])
    data = _strip(
        {
            "quick": quick,
            "figures": figures,
            "fig1": d1,
            "fig2": d2,
            "fig3": d3,
            "lambda_tracking": dl,
            "small_kp": dk,
            "random_starts": dr,
            "kinematic_w": dw,
        }
    )
    write_json(data, str(out / "paper.json"))
    md.parent.mkdir(parents=True, exist_ok=True)
    rel = os.path.relpath(out, md.parent)
    md.write_text(_report(data, rel))
    say(f"wrote {md}")
    return data


def _f(v: Any, fmt: str = ".3g") -> str:
    return "—" if v is None else format(v, fmt)


def _eq(sign: str) -> str:
    return "Ô" if sign == "+" else "−Ô"


def _report(d: dict[str, Any], rel: str) -> str:
    """The markdown report: each claim of the paper beside what this run found."""
    f1, f2, f3 = d["fig1"], d["fig2"], d["fig3"]
    dl, dk, dr, dw = d["lambda_tracking"], d["small_kp"], d["random_starts"], d["kinematic_w"]
    fig = {k: (v if rel == "." else f"{rel}/{v}") for k, v in d["figures"].items()}
    ps, ph = f1["printed_sign"], f1["printed_sign_hysteresis"]
    sm = f3["summary"]
    out: list[str] = []

    def para(*parts: str) -> None:
        out.append("".join(parts))
        out.append("")

    a_dq, a_dc = sm["dq"]["swept_area_m2_total"], sm["decoupled"]["swept_area_m2_total"]
    w_dq, w_dc = sm["dq"]["winding_rad_total"], sm["decoupled"]["winding_rad_total"]
    h_dq, h_dc = sm["dq"]["winding_1cm_rad_total"], sm["decoupled"]["winding_1cm_rad_total"]
    dev_dq, dev_dc = sm["dq"]["max_deviation_m"], sm["decoupled"]["max_deviation_m"]
    geo = sm.get("geodesic")
    se3 = sm.get("se3")
    r_far, r_near = f3["wind_radii_m"]
    kp_min = min(r["kp"] for r in dk["runs"])
    dq_ok = all(r["converged"] for r in dk["runs"] if r["law"].startswith("dq"))
    se3_ok = all(r["converged"] for r in dk["runs"] if r["law"] == "se3")

    para("# Reproducing Han, Wei & Li (2008), §4: what holds and what does not")
    para(
        "*Written by `dq-taskspace paper --out docs/paper --md docs/paper.md`",
        " (**QUICK mode**: short runs, coarse raster; not the reference numbers)" if d["quick"]
        else "",
        ". Every number below comes from that run; the raw figures are in `paper.json` next to",
        " the PNGs.*",
    )  # fmt: skip
    para(
        "Model: the free rigid body of eq. (22) with the body-twist derivative as input (the ",
        "arm's convention; f of eq. 24 cancels), integrated on the group by an order-2 ",
        "Crouch–Grossman scheme (products of `x ∘ exp(½hω̂)` only, no renormalisation; ‖x‖ = 1 ",
        "and q·q° = 0 hold to 1e-12 over 10⁵ steps, `tests/unit/test_rigid_body.py`). Laws from ",
        "`dq_taskspace.laws`, the code the arm uses: `dq` = eq. (41)/(35) with the corrected ",
        "sign and a λ hysteresis δ = 0.2; `decoupled` = the paper's Fig. 3 conventional law ",
        "(drops ω × p, PD on the body-frame p); `geodesic` = double geodesic (SO(3) rotation, ",
        "base-frame translation); `se3` = Bullo–Murray log6. Gains are 6-vectors in the paper's ",
        "order (rotation, translation).",
    )
    # ---------------------------------------------------------------- summary table
    out.append("## Summary")
    out.append("")
    out.append("| claim of the paper | verdict | evidence |")
    out.append("|---|---|---|")

    def row(claim: str, verdict: str, evidence: str) -> None:
        out.append(f"| {claim} | {verdict} | {evidence} |")

    row(
        "(35) drives the body to ±Ô from any start but −Ô",
        "**holds with the corrected sign; fails as printed**",
        f"corrected: {dr['n']} random starts (pose and twist) all reach ‖log‖ ≤ "
        f"{_f(dr['max_final_log_norm'])}; printed, λ fixed: distance to the goal "
        f"{_f(ps['initial_distance_m'])} → {_f(ps['final_distance_m'])} m in "
        f"{ps['duration_s']:g} s",
    )
    row(
        "Fig. 1: q_s → −1 monotonically",
        "holds" if f1["qs_monotone"] else "**does not reproduce**",
        f"q_s reaches {_f(f1['qs_first_min'], '.6f')} at {_f(f1['qs_first_min_t_s'])} s, then "
        f"rebounds to {_f(f1['qs_rebound_max'], '.4f')} at {_f(f1['qs_rebound_t_s'])} s "
        f"(ζ = {f1['damping_ratio_rotation']:.2f}); it does converge to −1",
    )
    row(
        "Fig. 2: (41) tracks the line",
        "**holds**" if f2["converged"] else "not converged in the run",
        f"‖log ê‖ = {_f(f2['final_log_norm'])} at {f2['duration_s']:g} s, ê → "
        f"{_eq(f2['equilibrium'])}; position error < 1 cm after {_f(f2['time_to_1cm_s'])} s",
    )
    area_v = "holds, by a small margin" if f3["dq_less_area_every_start"] else "**mixed**"
    row(
        "Fig. 3: less swept area than the conventional law",
        area_v,
        f"4 starts: {a_dq:.4f} vs {a_dc:.4f} m² ({100 * (a_dq / a_dc - 1):+.1f} %)"
        + (f"; double geodesic {geo['swept_area_m2_total']:.4f} m²" if geo else ""),
    )
    spiral_ok = f3["dq_less_winding_every_start"] and f3["dq_less_deviation_every_start"]
    row(
        "Fig. 3: the conventional law spirals, dq does not",
        "holds" if spiral_ok else "**does not reproduce as stated**",
        f"neither spirals: winding about the goal (r > {r_far:g} m) {w_dq:.2f} (dq) vs "
        f"{w_dc:.2f} rad (conventional), 4 starts; dq deviates less from the straight line "
        f"({dev_dq:.3f} vs {dev_dc:.3f} m) but hooks round the goal (r > {r_near:g} m: "
        f"{h_dq:.2f} vs {h_dc:.2f} rad)"
        + (f"; the true double geodesic winds {geo['winding_rad_total']:.2f} rad" if geo else "")
        + (
            f"; the one that does spiral is se3 (log6): {se3['winding_rad_total']:.2f} rad, "
            f"deviation {se3['max_deviation_m']:.3f} m"
            if se3 and se3["winding_rad_total"] > 2 * max(w_dq, w_dc)
            else ""
        ),
    )
    row(
        "no lower bound on k_p (Bullo–Murray need one)",
        ("dq: holds; **but se3 needs none either here**" if dq_ok and se3_ok
         else "see the table below"),
        f"k_p down to {kp_min:g}, start 170° away with a twist across 180°: every run converges"
        if dq_ok and se3_ok else "some runs did not converge",
    )  # fmt: skip
    row(
        "Ẇ = −k_p W under (26)",
        "**rate is 2k_p** (exponential: holds)",
        f"fitted rate {dw['measured_rate_1_s']:.4f} 1/s for k_p = {dw['kp']}; "
        "W = ½(φ² + ‖p‖²), φ and ‖p‖ ∝ e^(−k_p t)",
    )
    out.append("")
    # ---------------------------------------------------------------- pitfalls
    out.append("## Errors in the paper's text, verified")
    out.append("")
    pq = f1["x0_printed_p_quaternion"]
    fx, hy = dl["fixed"], dl["hysteresis"]
    items = [
        (
            "**Sign of eq. (29)/(35).** λx obeys the same kinematics as x, 2(λx)˙ = (λx)ω̂, so ",
            "the law that drives λx to Ô is ω̂̇ = −2K_p log(λx) − K_d ω̂, without the extra λ. ",
            "The printed −2k_p λ log(λx) with λ = −1 is a positive feedback on log(−x): the ",
            "rotation goes the long way and the translation obeys p̈ = +k_p p − …, which ",
            "diverges. From the paper's start (q_s0 < 0, so λ = −1): corrected → q_s = ",
            f"{f1['final_qs']:.6f} ({_eq(f1['equilibrium'])}), ‖log‖ = ",
            f"{_f(f1['final_log_norm'])} at {f1['duration_s']:g} s; printed with λ fixed ",
            f"(eq. 28) → q_s = {ps['final_qs']:.4f} and a distance of ",
            f"{_f(ps['final_distance_m'])} m at {ps['duration_s']:g} s. The printed sign with the ",
            f"hysteresis switch is rescued after {ph['lambda_switches']} flip and reaches q_s = ",
            f"{ph['final_qs']:.4f} (Ô, the long way: turns {ph['rotation_turned_rad']:.2f} rad ",
            f"instead of {ph['rotation_turned_corrected_rad']:.2f}, with an excursion to ",
            f"{ph['max_distance_m']:.2f} m). The paper's own Fig. 1 (q_s → −1) is consistent ",
            f"only with the corrected sign. ![printed sign]({fig['fig1_printed_sign']})",
        ),
        (
            "**The initial pose of §4 is not a unit dual quaternion**: ‖q‖ = ",
            f"{f1['x0_printed_q_norm']:.5f} but q·q° = {f1['x0_printed_q_dot_qo']:.4f} ",
            f"(0 for a pose), i.e. p = 2q*q° = ({pq[0]:.4f}; {pq[1]:.4f}, {pq[2]:.4f}, ",
            f"{pq[3]:.4f}) has a scalar part. It is projected with `dualquat.dq_normalize`: ",
            "q ← q/‖q‖, q° ← (q° − (q·q°)q)/‖q‖, which keeps the rotation and the vector part ",
            "of p and drops its scalar part (distance moved ",
            f"{f1['x0_projection_distance']:.4f}). Projected start: p (body) = ",
            f"{np.round(f1['x0_p_body_m'], 4).tolist()} m, t (base) = ",
            f"{np.round(f1['x0_t_base_m'], 4).tolist()} m.",
        ),
        (
            "**Fig. 1 caption** writes p = 2q°q*, which is the base-frame translation t; eq. (9) ",
            "(q° = ½ q∘p) makes p body-frame, p = 2q*q°. Fig. 1(b) shows both (solid p, ",
            "dashed t); this project keeps eq. (9).",
        ),
        (
            "**λ chosen once (eq. 28) is not enough for tracking.** (41) has no λ at all and ",
            "(28) fixes it from the initial error. Tracking a spin about z at ",
            f"{dl['omega_d_rad_s']:g} rad/s from rest (k_p = {dl['kp']}, k_d = {dl['kd']}) ",
            f"carries the error past the half turn (min ê_s = {fx['min_error_qs']:.3f}). With λ ",
            "fixed the law pulls it back the long way: ∫angle dt = ",
            f"{fx['error_angle_integral_rad_s']:.2f} rad·s, error below 0.05 rad after ",
            f"{_f(fx['time_to_0p05rad_s'])} s. With the hysteresis switch (Kussaba, Figueredo, ",
            "Ishihara, Adorno, J. Franklin Inst. 2017; flip λ when λê_s < −δ, ",
            f"δ = {hy['delta']}): {hy['lambda_switches']} flip, ∫angle dt = ",
            f"{hy['error_angle_integral_rad_s']:.2f} rad·s, below 0.05 rad after ",
            f"{_f(hy['time_to_0p05rad_s'])} s, ê → {_eq(hy['equilibrium'])}. δ > 0 prevents ",
            "chattering where ê_s hovers at 0; δ = 0.2 keeps λ up to 203° on the current sheet.",
        ),
        (
            "**The tracking reference** (0.7775, 0.3631, 0.3631, 0.3631) + ε(−0.1089, 0.0777, ",
            "0.0777, 0.0777)t is the line x = y = z = 0.2t in the base frame (speed ",
            f"{f2['reference_speed_m_s']:.3f} m/s along (1,1,1)) at the constant rotation ",
            f"2 log q = {np.round(f2['reference_rotation_vector'], 4).tolist()} (π/4 each, as ",
            "printed). Built as `trajectory.Line`, it matches the printed coefficients to ",
            f"{f2['reference_max_coeff_mismatch']:.1e}; as t ∥ the rotation axis, body p = base t.",
        ),
        (
            "**The decay rate of W (eq. 27).** Lemma 1's constants do not match its own inner ",
            "product. Directly, under (26) φ̇ = −k_p φ and d‖p‖/dt = −k_p‖p‖, so W = ½R² decays ",
            "as e^(−2k_p t), not e^(−k_p t) (fitted ",
            f"{dw['measured_rate_1_s']:.4f} 1/s for k_p = {dw['kp']}; asserted in ",
            "`test_kinematic_law_26_w_decays_exponentially`). Exponential stability holds.",
        ),
    ]
    for i, parts in enumerate(items, 1):
        out.append(f"{i}. " + "".join(parts))
    out.append("")
    # ---------------------------------------------------------------- Fig. 1
    out.append("## Fig. 1: regulation by (35)")
    out.append("")
    out.append(f"![Fig. 1]({fig['fig1']})")
    out.append("")
    para(
        f"k_p = {f1['kp']}, k_d = {f1['kd']}, zero initial twist, {f1['duration_s']:g} s at ",
        f"dt = {f1['dt_s']:g} s. Final q_s = {f1['final_qs']:.8f}, ‖log(λx)‖ = ",
        f"{_f(f1['final_log_norm'])}, λ switches {f1['lambda_switches']}, path length ",
        f"{f1['path_length_m']:.3f} m.",
    )
    para(
        "**q_s is not monotone.** With ω̂(0) = 0 the rotation stays about its initial axis and ",
        "its angle obeys φ̈ = −k_p φ − k_d φ̇: damping ratio ζ = k_d/(2√k_p) = ",
        f"{f1['damping_ratio_rotation']:.3f}, so φ overshoots through 0 by ",
        f"{100 * f1['predicted_overshoot_ratio']:.0f} % and q_s = −cos(φ/2) comes back up: ",
        f"{f1['qs_first_min']:.6f} at {f1['qs_first_min_t_s']:.2f} s, then ",
        f"{_f(f1['qs_rebound_max'], '.4f')} at {_f(f1['qs_rebound_t_s'])} s ",
        f"({f1['qs_local_maxima']} local maxima in the run). Monotone q_s needs an overdamped ",
        "rotation loop, k_d ≥ 2√k_p ≈ 2.45 for k_p = 1.5, so the claim cannot hold with the ",
        "printed gains.",
    )
    # ---------------------------------------------------------------- Fig. 2
    out.append("## Fig. 2: tracking the line by (41)")
    out.append("")
    out.append(f"![Fig. 2]({fig['fig2']})")
    out.append("")
    para(
        f"Start (1,0,0,0) + ε(0,−2,0,0), i.e. p = {np.round(f2['x0_p_body_m'], 3).tolist()} m, ",
        "at rest. The paper gives no gains for Fig. 2; the §4 ones are used ",
        f"(k_p = {f2['kp']}, k_d = {f2['kd']}). Final ‖log ê‖ = {_f(f2['final_log_norm'])}, ",
        f"position error {_f(f2['final_position_error_m'])} m, ê → {_eq(f2['equilibrium'])}, ",
        f"λ switches {f2['lambda_switches']}.",
    )
    # ---------------------------------------------------------------- Fig. 3
    out.append("## Fig. 3: SE(2), dq vs the conventional law")
    out.append("")
    out.append(f"![Fig. 3]({fig['fig3']})")
    out.append("")
    out.append(f"![swept area]({fig['fig3_swept']})")
    out.append("")
    para(
        f"k_p = {list(f3['kp'])}, k_d = {list(f3['kd'])}, heading π/2, {f3['duration_s']:g} s ",
        f"at dt = {f3['dt_s']:g} s, motion kept in SE(2). Swept area: a ",
        f"{f3['footprint_m'][0]} m × {f3['footprint_m'][1]} m footprint (long side along the ",
        f"heading) rasterised at {f3['cell_m'] * 1e3:g} mm, with ScLERP poses between samples ",
        "so that no point moves more than half a cell (the footprint alone is 0.02 m²). ",
        "Winding: angle swept by the position vector about the goal while farther than ",
        f"{r_far:g} m (or {r_near:g} m). Deviation: largest distance from the straight ",
        "start–goal segment.",
    )
    out.append(
        "| law | start | swept area [m²] | path [m] | winding [rad] | winding r>1cm [rad] "
        "| max deviation [m] | final ‖log‖ |"
    )
    out.append("|---|---|---|---|---|---|---|---|")
    for name in f3["laws"]:
        for r in f3["runs"][name]:
            out.append(
                f"| {name} | ({r['start'][0]:g}, {r['start'][1]:g}) | {r['swept_area_m2']:.4f} "
                f"| {r['path_length_m']:.3f} | {r['winding_rad']:.2f} | "
                f"{r['winding_1cm_rad']:.2f} | {r['max_deviation_m']:.3f} | "
                f"{_f(r['final_log_norm'])} |"
            )
    out.append("")
    out.append("| law | swept area, 4 starts [m²] | path [m] | winding [rad] | max deviation [m] |")
    out.append("|---|---|---|---|---|")
    for name in f3["laws"]:
        v = sm[name]
        out.append(
            f"| {name} | {v['swept_area_m2_total']:.4f} | {v['path_length_m_total']:.3f} | "
            f"{v['winding_rad_total']:.2f} | {v['max_deviation_m']:.3f} |"
        )
    out.append("")
    para(
        "Reading. The rotation loops are the same in every law (the heading goes from 90° to 0 ",
        "with the same underdamped response, ζ = 0.25), so the laws differ only in how the ",
        "translation reacts to the turning frame. The conventional law closes a PD on the ",
        "body-frame p, which goes straight to 0 in body coordinates while the body turns by ",
        "90°: the base-frame path bows sideways. The dq law's dual part damps the true body ",
        "velocity v = ṗ + ω × p: it bows less but circles the goal at the end, while the ",
        "heading still oscillates. Neither makes a spiral at the scale of the motion. The ",
        f"differences in swept area ({100 * (a_dq / a_dc - 1):+.1f} %) are small. The real ",
        "double-geodesic law of Bullo & Murray (base-frame translation error) goes straight to ",
        "the goal from rest, so the paper's description of the double geodesic as spiralling ",
        "does not fit it; the body-frame reading (`decoupled`, the paper's 'drops ω × p') bows ",
        "sideways but does not spiral either. The (±1, 0) and (0, ±1) ",
        "runs are mirror pairs. With heading π/2 the set of starts {(±1, 0), (0, ±1)} is the ",
        "same whether (x, y) is read in the body frame (the paper's p of eq. 9) or the base ",
        "frame (used here).",
        (
            f" The geometric SE(3) law (`se3`, log6) sweeps {se3['swept_area_m2_total']:.4f} m² "
            f"and winds {se3['winding_rad_total'] / 4:.2f} rad per start (r > {r_far:g} m), "
            f"largest deviation {se3['max_deviation_m']:.3f} m: its translation error follows "
            "the screw motion, an arc about the goal"
            + (
                ", so of the laws run here it is the one that spirals."
                if se3["winding_rad_total"] >= max(v["winding_rad_total"] for v in sm.values())
                else "."
            )
        )
        if se3
        else "",
    )
    # ---------------------------------------------------------------- small k_p
    out.append("## No lower bound on k_p")
    out.append("")
    para(
        "Bullo & Murray's SE(3) PD needs k_p large enough that the motion never reaches a ",
        "rotation of π, where log6 is discontinuous. Test: rotation 170° about (1,2,2)/3, ",
        "translation (0.5, −0.3, 0.2) m, body twist 1 rad/s about the same axis (towards ",
        "180°), k_d = 2√k_p (critically damped), so only k_p changes.",
    )
    out.append(
        "| law | k_p | duration [s] | crossed 180° | turned [rad] | λ switches | final ‖log‖ "
        "| converged | equilibrium |"
    )
    out.append("|---|---|---|---|---|---|---|---|---|")
    for r in dk["runs"]:
        out.append(
            f"| {r['law']} | {r['kp']:g} | {r['duration_s']:.0f} | {r['crossed_pi']} | "
            f"{r['rotation_turned_rad']:.2f} | {r['lambda_switches']} | "
            f"{_f(r['final_log_norm'])} | {r['converged']} | {_eq(r['equilibrium'])} |"
        )
    out.append("")
    para(
        "The dq law needs no bound on k_p. But in simulation se3 does not need one either: at ",
        "the cut locus (180°) log6 jumps to the other side and the feedback keeps pointing to ",
        "the nearer identity, so the motion crosses the cut instead of sticking to it (it ",
        "ends at −Ô, like dq once its λ switch flips). The bound is a condition of Bullo & ",
        "Murray's proof; this experiment shows no practical advantage of dq. Where dq crosses ",
        "180° by less than the hysteresis (203°), or with λ fixed (δ = 1, eq. 28), its ",
        "feedback is continuous across 180° and it turns back: it unwinds the way it came.",
    )
    # ---------------------------------------------------------------- random starts
    out.append("## Random starts")
    out.append("")
    para(
        f"{dr['n']} seeded random poses (uniform rotation, translation in [−2, 2]³ m) with ",
        f"random twists, k_p = {dr['kp']}, k_d = {dr['kd']}, {dr['duration_s']:g} s: largest ",
        f"final ‖log‖ = {_f(dr['max_final_log_norm'])}; reached Ô ",
        f"{dr['equilibria'].count('+')} times and −Ô {dr['equilibria'].count('-')} times.",
    )
    para(
        "The exception the paper names, −Ô, is an equilibrium of (26)/(30) only because ",
        "log(−Ô) is defined as 0: every neighbour of −Ô has φ ≈ 2π, ‖log q‖ ≈ π, and is ",
        "driven to Ô the long way, turning by φ0 > π instead of 2π − φ0 ",
        "(`test_kinematic_law_26_from_negative_scalar_takes_the_long_way`). The feedback of ",
        "(26)/(30) is discontinuous there. λ chosen once (eq. 28) keeps that point (now at ",
        "λx = −Ô); a memoryless λ = sign(q_s) would move the discontinuity to q_s = 0, where it ",
        "chatters; the hysteresis switches at λq_s = −δ instead.",
    )
    return "\n".join(out)
