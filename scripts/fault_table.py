"""The README's fault tables: each fault with and without the disturbance observer.

Two tables, both through :func:`dq_taskspace.jobs.track.run_track` (the job behind ``track``):

1. the short circle of ``tests/robustness/test_faults.py`` (radius 0.1 m, period 2 s, ramp
   0.5 s, 2 s simulated, dq law), every fault;
2. the model-error faults on the default circle (6 s simulated) under every arm law: the
   steady error (largest over the last half of the run), the acceptance of issue 12
   (``steady_max`` ≤ 1 mm and ≤ 0.01 rad, 0 violations, with the observer).

Usage: ``python scripts/fault_table.py [--json PATH] [--short-only | --long-only]``; prints
Markdown tables on stdout.
"""

from __future__ import annotations

import argparse
import json
import sys

from dq_taskspace.jobs.track import ARM_LAWS, TrackSpec, run_track
from dq_taskspace.robot.model import load_robot

SHORT = {"trajectory": "circle", "radius": 0.1, "period": 2.0, "ramp": 0.5, "duration": 2.0}
SHORT_FAULTS = [
    ("none", "–", {}),
    ("joint position noise", "`--noise-q 0.001`", {"noise_q": 1e-3}),
    ("joint velocity noise", "`--noise-v 0.01`", {"noise_v": 1e-2}),
    ("model 20 % too light", "`--mass-error 0.8`", {"mass_error": 0.8}),
    ("model 20 % too heavy", "`--mass-error 1.2`", {"mass_error": 1.2}),
    ("unknown 2 kg payload", "`--payload 2`", {"payload": 2.0}),
    ("5-step measurement delay", "`--delay 5`", {"delay": 5}),
    ("torque limits at 30 %", "`--torque-scale 0.3`", {"torque_scale": 0.3}),
]
LONG_FAULTS = [
    ("`--mass-error 0.75`", {"mass_error": 0.75}),
    ("`--mass-error 1.25`", {"mass_error": 1.25}),
    ("`--payload 1.5`", {"payload": 1.5}),
    ("`--payload 2.0`", {"payload": 2.0}),
    ("`--mass-error 0.75 --payload 2.0`", {"mass_error": 0.75, "payload": 2.0}),
    ("`--mass-error 1.25 --payload 1.5`", {"mass_error": 1.25, "payload": 1.5}),
]


def _figures(res) -> dict:
    m = res.metrics
    return {
        "pos_max_mm": m.position_error_m.max * 1e3,
        "pos_rms_mm": m.position_error_m.rms * 1e3,
        "pos_steady_mm": m.position_error_m.steady_max * 1e3,
        "rot_steady_rad": m.orientation_error_rad.steady_max,
        "torque_ratio_max": m.torque_ratio_max,
        "violations": m.torque_limit_violations,
        "fallbacks": m.qp_failures,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None, help="also write the figures here")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--short-only", action="store_true")
    g.add_argument("--long-only", action="store_true")
    args = ap.parse_args(argv)
    panda = load_robot("panda")
    out: dict = {"short": [], "long": []}
    if not args.long_only:
        print("| fault | flag | max / rms [mm], no observer | max / rms [mm], observer | "
              "max \\|τ\\|/τ_max (no obs. / obs.) |")  # fmt: skip
        print("|---|---|---|---|---|")
        for name, flag, fields in SHORT_FAULTS:
            row = {}
            for obs in (False, True):
                res = run_track(TrackSpec(**SHORT, **fields, observer=obs), robot=panda,
                                swept=False)  # fmt: skip
                row[obs] = _figures(res)
            out["short"].append({"fault": name, "fields": fields, "no_observer": row[False],
                                 "observer": row[True]})  # fmt: skip
            a, b = row[False], row[True]
            print(f"| {name} | {flag} | {a['pos_max_mm']:.2f} / {a['pos_rms_mm']:.2f} | "
                  f"{b['pos_max_mm']:.2f} / {b['pos_rms_mm']:.2f} | "
                  f"{a['torque_ratio_max']:.2f} / {b['torque_ratio_max']:.2f} |")  # fmt: skip
            sys.stdout.flush()
        print()
    if not args.short_only:
        laws = " | ".join(ARM_LAWS)
        print(f"| fault (default circle, 6 s) | observer | steady max [mm / mrad]: {laws} | "
              "violations |")  # fmt: skip
        print("|---|---|" + "---|" * 2)
        for flag, fields in LONG_FAULTS:
            for obs in (False, True):
                cells, viol = [], 0
                for law in ARM_LAWS:
                    res = run_track(TrackSpec(law=law, duration=6.0, **fields, observer=obs),
                                    robot=panda, swept=False)  # fmt: skip
                    f = _figures(res)
                    out["long"].append({"fault": fields, "law": law, "observer": obs, **f})
                    viol += f["violations"]
                    cells.append(f"{f['pos_steady_mm']:.3g} / {f['rot_steady_rad'] * 1e3:.3g}")
                print(f"| {flag} | {'on' if obs else 'off'} | {' · '.join(cells)} | {viol} |")
                sys.stdout.flush()
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
