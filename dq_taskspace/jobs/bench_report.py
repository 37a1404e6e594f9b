"""The table of ``dq-taskspace bench`` (:func:`bench_table`) from
:func:`dq_taskspace.jobs.bench.run_bench`'s figures; importable from :mod:`dq_taskspace.jobs.bench`
too."""

from __future__ import annotations

from typing import Any

__all__ = ["TARGET_LABELS", "bench_table"]

#: How the table names each of :data:`TARGETS` (the JSON keeps the keys).
TARGET_LABELS = {
    "step_us.median": "control step median [µs]",
    "ratio_naive_over_step": "naive / step",
    "ratio_step_over_floor": "step / floor",
    "ratio_scenario_over_track": "scenario step / run step",
    "ratio_whole_arm_over_track": "whole-arm step / run step",
    "sim_realtime_factor": "real-time factor",
    "mujoco_realtime_factor": "MuJoCo real-time factor",
    "swept_volume_s": "swept volume [s]",
}


def bench_table(out: dict[str, Any]) -> str:
    """A human-readable table of :func:`run_bench`'s figures."""

    def ms(d: dict[str, float]) -> str:
        return f"{d['median']:9.1f} µs median  {d['p99']:9.1f} µs p99"

    rows = [
        ("QP rows of the circle's timed steps", ", ".join(out.get("qp_constraints") or ())),
        ("whole control step, python", ms(out["python_step_us"])),
        ("  of which State (Pinocchio bridge)", ms(out["state_us"])),
        *[(f"  of which law {k}", ms(v)) for k, v in out["law_us"].items()],
        ("  of which the torque QP (OSQP's API)", ms(out["qp_us"])),
        ("    of which OSQP update+solve", ms(out["osqp_update_solve_us"])),
        *([("whole control step, native, OSQP every step",
            ms(out["native_step_osqp_every_step_us"])),
           ("  of which OSQP update+solve", ms(out["native_osqp_update_solve_us"])),
           ("native / python, OSQP every step", f"{out['speedup_native_over_python']:.1f}x "
                                                "faster"),
           ("whole control step, native (OSQP when a limit is active)",
            ms(out["native_step_us"]))]
          if out["native_step_us"] is not None else []),
        (f"whole control step ({out['backend']})", ms(out["step_us"])),
        ("qpsolvers.solve_qp osqp/call", ms(out["naive_qpsolvers_osqp_us"])),
        ("Pinocchio floor" + (" (in the module)" if out["pinocchio_floor_in_module"] else ""),
         ms(out["pinocchio_floor_us"])),
        *([("  forwardKinematics(q, v, 0) + crba + nonLinearEffects instead",
            ms(out["pinocchio_floor_fk_crba_nle_us"])),
           ("  computeAllTerms instead", ms(out["pinocchio_floor_compute_all_terms_us"])),
           ("whole control step, native, timed in the module",
            ms(out["native_step_in_module_us"]))]
          if out["pinocchio_floor_in_module"] else []),
        (f"naive / step ({out['ratio_naive_over_step_divides']})",
         f"{out['ratio_naive_over_step']:.1f}x"),
        ("naive / native QP", f"{out['speedup_native_qp_vs_qpsolvers']:.1f}x"),
        ("step / floor", f"{out['ratio_step_over_floor']:.2f}x"),
        *([("native step, perturbed states", ms(out["perturbed_step_us"])
            + f"  (p99 {out['perturbed_p99_over_median']:.1f}x median, OSQP on "
              f"{100 * out['perturbed_osqp_share']:.0f} %)")]
          if out["perturbed_step_us"] is not None else []),
        *[(f"native step, {name} states", ms(f) + f"  (a bound active on "
           f"{100 * f['bound_active_share']:.0f} %, OSQP on {100 * f['osqp_share']:.0f} %)")
          for name, f in (out["state_sets"] or {}).items()],
        ("step, unconstrained_first QP", ms(out["step_unconstrained_first_us"])
         + f"  ({out['ratio_step_unconstrained_first_over_floor']:.2f}x floor, OSQP skipped "
           f"on {100 * out['unconstrained_first_skipped']:.0f} % of steps)"),
    ]  # fmt: skip
    if out["sim_realtime_factor"] is not None:
        rows += [
            ("simulation real-time factor", f"{out['sim_realtime_factor']:.1f}x "
                                            f"({out['sim_duration_s']:g} s at 1 kHz, "
                                            f"{out['backend']}; python "
                                            f"{out['python_sim_realtime_factor']:.1f}x; per CPU "
                                            f"second {out['sim_realtime_factor_cpu']:.1f}x)"),
            ("swept volume of that run", f"{out['swept_volume_s']:.3f} s"),
            ("control step in that run", ms(out["track_step_us"])),
        ]  # fmt: skip
        if out["mujoco_realtime_factor"] is not None:
            rows.append(("real-time factor on the MuJoCo plant",
                         f"{out['mujoco_realtime_factor']:.1f}x (native step + MuJoCo, "
                         "median of 5)"))  # fmt: skip
        if out["scenario_step_us"] is not None:
            rows.append(("control step, pick_and_place scenario", ms(out["scenario_step_us"])
                         + f"  ({out['ratio_scenario_over_track']:.2f}x the run's)"))  # fmt: skip
        if out.get("whole_arm_step_us") is not None:
            rows.append(("control step, whole arm + self rows", ms(out["whole_arm_step_us"])
                         + f"  ({out['ratio_whole_arm_over_track']:.2f}x the run's)"))  # fmt: skip
    seen: set[str] = set()  # the backend's own step is one of the rows above: printed once
    rows = [(k, v) for k, v in rows if not (v in seen or seen.add(v))]
    w = max(len(k) for k, _ in rows)
    lines = [f"{k:<{w}}  {v}" for k, v in rows]
    lines.append("targets: " + "; ".join(
        f"{TARGET_LABELS.get(k, k)} {t['target']}: {'met' if t['met'] else 'not met'}"
        for k, t in out["targets"].items()
    ))  # fmt: skip
    return "\n".join(lines)
