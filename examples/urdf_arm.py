"""Load an arm from a URDF file (your own robot, no change to the package) and track a circle.

    python urdf_arm.py [--urdf PATH --package-dir DIR --ee-frame FRAME] [--duration 2]

A robot is a TOML file; instead of an example-robot-data ``loader`` it may name a ``urdf``
(relative to the TOML, or absolute) and the folders in which its ``package://`` meshes are
found (``package_dirs``). Without ``--urdf`` this script uses the UR5's URDF file from
example-robot-data as "your" URDF. It writes ``my_arm.toml`` into ``--out``, loads it with
:func:`dq_taskspace.load_robot` and runs a short circle with :func:`dq_taskspace.run_track`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from dq_taskspace import TrackSpec, load_robot, run_track

TOML = """\
name = "my_arm"
description = "an arm from a URDF file"
urdf = "{urdf}"
package_dirs = ["{package_dir}"]
ee_frame = "{ee_frame}"
home = [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]     # one angle per joint [rad]

[ee_geometry]
box = [0.06, 0.06, 0.04]                         # a tool box at the flange [m] (EE frame)
box_offset = [0.0, 0.0, 0.02]

[gains]                                          # [rot x3, trans x3]
kp = [100.0, 100.0, 100.0, 100.0, 100.0, 100.0]
kd = [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]

[qp]
accel_limit = [10.0, 10.0, 10.0, 15.0, 15.0, 15.0]   # [rad/s²]
"""


def _ur5_urdf() -> tuple[Path, Path]:
    """The UR5's URDF of example-robot-data and the folder its ``package://`` paths start in."""
    from example_robot_data.robots_loader import ROBOTS

    loader = ROBOTS["ur5"]()
    return Path(loader.df_path).resolve(), (Path(loader.model_path) / ".." / "..").resolve()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--urdf", default=None, help="URDF file (default: example-robot-data's UR5)"
    )
    parser.add_argument("--package-dir", default=None, help="folder for package:// meshes")
    parser.add_argument("--ee-frame", default="tool0", help="end-effector frame of the URDF")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated time [s]")
    parser.add_argument("--out", default="results/urdf_arm", help="folder for my_arm.toml")
    args = parser.parse_args(argv)

    if args.urdf is None:
        urdf, package_dir = _ur5_urdf()
    else:
        urdf = Path(args.urdf).resolve()
        package_dir = Path(args.package_dir or urdf.parent).resolve()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    toml = out / "my_arm.toml"
    toml.write_text(TOML.format(urdf=urdf, package_dir=package_dir, ee_frame=args.ee_frame))

    robot = load_robot(toml)
    print(f"{robot!r} from {robot.config.urdf}")
    print(f"torque limits [N·m]: {robot.tau_limit.round(1).tolist()}")
    res = run_track(TrackSpec(robot=str(toml), trajectory="circle", radius=0.05,
                              duration=args.duration), swept=False)  # fmt: skip
    m = res.metrics
    print(f"circle: position error max {m.position_error_m.max * 1e3:.4f} mm, "
          f"QP failures {m.qp_failures}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
