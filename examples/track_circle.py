"""Track a circle with the Panda from Python and plot the tracking error.

    python track_circle.py [--duration 6] [--out results/track_circle]

Runs the closed loop (Pinocchio model, the paper's dq law, the OSQP torque QP, the simulator)
through :func:`dq_taskspace.run_track`, prints the figures and writes ``errors.png`` (position
error [mm] and orientation error [rad] against time, log scale) and ``path.png``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dq_taskspace import TrackSpec, run_track
from dq_taskspace.analysis.metrics import pose_errors
from dq_taskspace.viz.plots import plot_errors, plot_path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=6.0, help="simulated time [s]")
    parser.add_argument("--out", default="results/track_circle", help="folder for the figures")
    args = parser.parse_args(argv)

    spec = TrackSpec(robot="panda", law="dq", trajectory="circle", radius=0.1, period=5.0,
                     duration=args.duration)  # fmt: skip
    res = run_track(spec, swept=False)
    log = res.log
    pos_err, rot_err = pose_errors(log.x, log.x_ref)  # (N,) [m], (N,) [rad]

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    title = f"{res.robot.name}: dq law, circle r = {spec.radius} m"
    plot_errors(out / "errors.png", log.t, pos_err, rot_err, title=title)
    plot_path(out / "path.png", log.x, log.x_ref, title=title)

    m = res.metrics
    print(f"{len(log.t)} samples over {log.t[-1]:.2f} s")
    print(f"position error max {m.position_error_m.max * 1e3:.4f} mm, "
          f"orientation error max {m.orientation_error_rad.max:.2e} rad")  # fmt: skip
    print(f"QP failures {m.qp_failures}, max |tau|/limit {m.torque_ratio_max:.3f}")
    print(f"wrote {out / 'errors.png'} and {out / 'path.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
