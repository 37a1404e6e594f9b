"""Time ``run``'s safety notes over N one-millisecond line segments and one sphere obstacle
(issue 23 item 6: they must grow linearly with N). Prints ``N seconds`` per line.

    PYTHONPATH=. python scripts/safety_notes_scaling.py
"""

from __future__ import annotations

import time
from pathlib import Path

from dq_taskspace.jobs import run as scenario
from dq_taskspace.robot.model import load_robot
from dq_taskspace.trajectories.segments import build_segments

SPHERE = '[[obstacle]]\nkind = "sphere"\ncenter = [0.9, 0.0, 0.9]\nradius = 0.05\n'


def segments(n: int) -> str:
    """``n`` line segments of 1 ms, 10 µm back and forth."""
    return "".join(f'[[segment]]\nkind = "line"\noffset = [0.0, {1e-5 * (-1) ** i}, 0.0]\n'
                   "duration = 0.001\n" for i in range(n))  # fmt: skip


def main() -> None:
    robot = load_robot("panda")
    for n in (500, 1000, 2000):
        spec = scenario.parse_scenario(SPHERE + segments(n), Path(f"n{n}.toml"))
        traj = build_segments(robot.ee_pose(robot.q_home), spec.segments)
        obstacles = [o.obstacle() for o in spec.obstacles]
        t = time.perf_counter()
        scenario._safety_notes(robot, spec, traj, obstacles)
        print(n, f"{time.perf_counter() - t:.2f}", flush=True)


if __name__ == "__main__":
    main()
