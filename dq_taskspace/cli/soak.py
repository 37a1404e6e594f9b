"""``dq-taskspace soak``: random reachable targets one after another for M simulated minutes.

Checks after every target: finite state, torque, joint position and velocity limits, steady
memory (RSS); see :mod:`dq_taskspace.jobs.soak`. Prints the counts (on stderr when ``--json -``
takes stdout); exit status 0 when every check passed, 1 on any failure or when the QP failed in
more than 10 % of the control steps (a warning on stderr and in the JSON, as ``track``'s), 2 on
bad input.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from dq_taskspace._checks import printable
from dq_taskspace.cli._common import (
    add_backend_flag,
    add_json_flag,
    add_self_collision_flag,
    check_writable,
    integer,
    positive,
    write_json,
)
from dq_taskspace.cli._plant import add_plant_flags, plant_spec_from_args

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> argparse.ArgumentParser:
    from dq_taskspace.laws import ARM_LAWS

    p = sub.add_parser(
        "soak",
        help="long run: random reachable targets, checked after each",
        description="Drive the arm through random reachable pose targets (FK of random joint "
        "configurations, each held --hold seconds) for --minutes of simulated time; after each "
        "target check for NaN, torque / joint position / joint velocity limit violations and "
        "memory growth. Exit status 1 on any failure.",
    )
    p.add_argument("--minutes", type=positive("--minutes"), default=10.0,
                   help="simulated time, minutes (fractions allowed; default 10)")  # fmt: skip
    p.add_argument("--robot", default="panda", help="robot name in robots/ or a TOML path")
    p.add_argument("--law", default="dq", choices=ARM_LAWS, help="task-space law (default dq)")
    p.add_argument("--seed", type=integer(0), default=0, help="seed of the target sequence")
    p.add_argument("--hold", type=positive("--hold"), default=3.0,
                   help="time per target, s (default 3)")  # fmt: skip
    p.add_argument("--ramp", type=positive("--ramp", allow_zero=True), default=1.5,
                   help="approach time of each target, s, < --hold (default 1.5)")  # fmt: skip
    p.add_argument("--memory-limit-mb", type=positive("--memory-limit-mb"), default=64.0,
                   help="largest RSS growth after the warm-up, MB (default 64)")  # fmt: skip
    p.add_argument("--route", default="auto", choices=("auto", "screw", "joint"),
                   help="route to each target (default auto: the screw when it is clear of the "
                   "joint limits, else a joint-space route)")  # fmt: skip
    p.add_argument("--no-observer", action="store_true",
                   help="no disturbance observer (default on; gain in the robot TOML)")  # fmt: skip
    add_backend_flag(p)
    add_self_collision_flag(p)
    add_plant_flags(p)
    p.add_argument("--verbose", action="store_true", help="one line per target")
    p.add_argument("--quiet", action="store_true", help="no summary")
    add_json_flag(p)
    p.set_defaults(func=run)
    return p


def _summary(res: Any) -> str:
    from dq_taskspace.jobs.track import backend_row

    rows = [
        ("robot / law", f"{printable(res.robot)} / {res.spec.law_name}"),
        ("disturbance observer", "on" if res.spec.observer else "off"),
        backend_row(res.backend, res.backend_note),
        ("plant", res.spec.plant.kind + (", friction compensated"
                                         if res.spec.friction_compensation else "")),
        ("routes (screw / joint)", f"{res.routes['screw']} / {res.routes['joint']}"),
        ("simulated", f"{res.simulated_s:g} s ({res.steps} steps), {res.targets} targets"),
        ("targets reached (5 mm, 0.05 rad)", f"{res.reached} / {res.targets}"),
        ("NaN / non-finite", f"{res.nan_count}"),
        ("torque-limit violations", f"{res.torque_limit_violations}"),
        ("joint position / velocity violations",
         f"{res.position_limit_violations} / {res.velocity_limit_violations}"),
        ("QP fallbacks", f"{res.qp_fallbacks}"),
        ("max |dτ/dt|, rate violations" + ("" if res.spec.torque_rate else " (rows off)"),
         f"{res.torque_rate_max_nm_s:.0f} N·m/s, {res.torque_rate_violations}"),
        ("min self distance (raw meshes), contacts",
         "n/a" if res.min_self_distance_m is None
         else f"{res.min_self_distance_m * 1e3:.1f} mm, {res.self_collisions}"),
        ("targets redrawn (route ends in self-contact)", f"{res.redrawn_self_contact}"),
        ("QP steps inaccurate (refinement unverified)", f"{res.qp_inaccurate}"),
        ("max |v|/v_max, max |τ|/τ_max", f"{res.max_speed_ratio:.3f}, {res.max_torque_ratio:.3f}"),
        ("largest |v| at the end of a hold", f"{res.max_final_speed:.4f} rad/s"),
        ("reached targets at rest (≤ 0.05 rad/s)",
         f"{sum(r.reached and r.final_speed <= 0.05 for r in res.records)} / {res.reached}"),
        ("RSS baseline / final / max growth",
         f"{res.rss_baseline_mb:.1f} / {res.rss_final_mb:.1f} / {res.rss_max_growth_mb:.1f} MB"),
        ("result", _verdict(res)),
    ]  # fmt: skip
    w = max(len(k) for k, _ in rows)
    lines = [f"{k:<{w}}  {v}" for k, v in rows]
    lines += [f"  {f}" for f in res.failures[:20]]
    return "\n".join(lines)


def _verdict(res: Any) -> str:
    if res.passed:
        return "PASSED"
    why = [f"{len(res.failures)} failures"] if res.failures else []
    if res.fell_back:
        why.append(f"the QP failed in {res.fallback_share:.0%} of the control steps")
    return f"FAILED ({'; '.join(why)})"


def run(args: argparse.Namespace) -> int:
    import warnings

    from dq_taskspace.cli._outputs import print_warnings
    from dq_taskspace.jobs.soak import SoakSpec, run_soak, soak_json
    from dq_taskspace.jobs.track import FallbackWarning

    spec = SoakSpec(
        minutes=args.minutes,
        robot=args.robot,
        law=args.law,
        seed=args.seed,
        hold=args.hold,
        ramp=args.ramp,
        memory_limit_mb=args.memory_limit_mb,
        observer=not args.no_observer,
        self_collision=not args.no_self_collision,
        route=args.route,
        backend=args.backend,
        plant=plant_spec_from_args(args),
        torque_rate=args.torque_rate is not False,
        friction_compensation=args.friction_compensation,
    )
    check_writable(json_path=args.json)
    text_out = sys.stderr if args.json == "-" else sys.stdout

    def progress(rec: Any) -> None:
        if args.verbose:
            flag = "ok" if not rec.failures else "FAIL"
            text_out.write(
                f"target {rec.index:4d}: final error {rec.final_position_error_m * 1e3:8.3f} mm "
                f"{rec.final_orientation_error_rad:7.4f} rad, max |v|/v_max "
                f"{rec.max_speed_ratio:.3f}, final |v| {rec.final_speed:.3f} rad/s, "
                f"fallbacks {rec.qp_fallbacks}, inaccurate {rec.qp_inaccurate}, {rec.route}, "
                f"RSS {rec.rss_mb:.1f} MB  {flag}\n"
            )
            text_out.flush()

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FallbackWarning)
        result = run_soak(spec, progress=progress)
    print_warnings("soak", caught, () if result.backend_note is None else (result.backend_note,))
    if not args.quiet:
        text_out.write(_summary(result) + "\n")
    write_json(soak_json(result, targets=args.verbose), args.json)
    return 0 if result.passed else 1
