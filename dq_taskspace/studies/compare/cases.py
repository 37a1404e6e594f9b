"""The tasks of the comparison study: regulation (a start at rest and a reachable target) and
tracking (a closed curve from the start).

:func:`sample_tasks` draws regulation tasks, :func:`tracking_tasks` builds tracking ones;
:mod:`dq_taskspace.studies.compare` runs every law on them.

Start: the robot's home posture ``q_home`` at rest, EE pose ``x_0 = FK(q_home)``; with
``SamplingBounds.start_spread_rad = s > 0`` a start posture ``q_home + U(−s, s)`` per joint,
drawn first from the task's generator and accepted when inside the joint limits (shrunk by the
margin), its TCP at z ≥ ``z_min`` and σ_min(J) ≥ ``sigma_min`` (so several start postures are
exercised; with s = 0 nothing is drawn for the start and the tasks are those of s = 0 before).
Target: ``x_d = FK(q)`` of a uniform random ``q`` inside the joint limits (shrunk by 0.05 rad,
:meth:`Robot.random_configuration`), accepted when

* the rotation angle of ``q_0* q_d`` lies in [30°, 170°],
* ``|t_d − t_0|`` (base frame) lies in [0.05, 0.4] m,
* the target's TCP is at least 0.05 m above the base plane (z ≥ 0.05 m: the arm stands on a
  table), and
* the target is away from singularities: the smallest singular value of the LOCAL Jacobian
  ``J(q)`` (6 × nv, rows [ω; v], units rad/rad and m/rad mixed) is ≥ 0.05.

Task ``i`` draws from ``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,)))``, so it
depends only on the study seed and its index (not on the number of tasks, the worker count or
the order of completion).

Tracking (:class:`TrackingDesign`): for each of ``starts`` start postures (start ``s`` drawn
as above from the generator of index ``s``; start 0 is the home posture), each shape
(``circle``, ``figure8``: :mod:`dq_taskspace.trajectories.trajectory`, in the base-frame xy
plane through the start, with the orientation oscillating by ``tilt``) and each period, one
task that follows the curve once after a min-jerk ramp-in from rest (run for ``ramp +
period``). These exercise the laws' feed-forward terms (ω̂_d, Ω̂_d ≠ 0), which regulation
never does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from dq_taskspace.errors import InvalidInput
from dq_taskspace.geometry.dualquat import (
    dq_rotation,
    dq_translation,
    quat_conj,
    quat_mul,
    rotation_angle,
)

__all__ = [
    "SamplingBounds",
    "Task",
    "TrackingDesign",
    "sample_task",
    "sample_tasks",
    "task_rng",
    "tracking_tasks",
]

#: Shapes of the tracking tasks.
SHAPES: tuple[str, ...] = ("circle", "figure8")


@dataclass(frozen=True)
class SamplingBounds:
    """Acceptance bounds of the sampled regulation tasks (module docstring)."""

    rotation_deg: tuple[float, float] = (30.0, 170.0)
    """Rotation angle of ``q_0* q_d`` [deg], inclusive."""
    translation_m: tuple[float, float] = (0.05, 0.4)
    """``|t_d − t_0|`` [m], inclusive."""
    sigma_min: float = 0.05
    """Smallest singular value of J at the target configuration must be ≥ this."""
    z_min: float = 0.05
    """Target TCP height above the base plane [m]."""
    margin: float = 0.05
    """Joint-limit margin of the random configurations [rad]."""
    max_attempts: int = 100_000
    """Draws per task before giving up (InvalidInput)."""
    start_spread_rad: float = 0.0
    """Start posture ``q_home + U(−s, s)`` per joint [rad]; 0 = the home posture."""

    def __post_init__(self) -> None:
        s = self.start_spread_rad
        if isinstance(s, bool) or not isinstance(s, int | float) or not (0.0 <= s <= math.pi):
            raise InvalidInput(f"start_spread_rad: must be in [0, π] rad, got {s!r}",
                               name="start_spread_rad", value=s)  # fmt: skip


@dataclass(frozen=True)
class TrackingDesign:
    """The tracking tasks of a study (module docstring); validated when built."""

    shapes: tuple[str, ...] = SHAPES
    """Curves, from :data:`SHAPES`."""
    periods_s: tuple[float, ...] = (8.0, 4.0, 2.0)
    """Periods [s]: the speeds (0.1 m radius: peak TCP speed 2π r / period)."""
    starts: int = 4
    """Start postures (0: home; the others drawn with ``start_spread_rad``)."""
    start_spread_rad: float = 0.4
    """Spread of the drawn start postures [rad]."""
    radius_m: float = 0.1
    tilt_rad: float = 0.3
    ramp_s: float = 1.0
    """Min-jerk ramp-in from rest [s]."""

    def __post_init__(self) -> None:
        if not self.shapes or any(sh not in SHAPES for sh in self.shapes):
            raise InvalidInput(f"tracking shapes: expected some of {', '.join(SHAPES)}, got "
                               f"{self.shapes!r}", name="shapes", value=self.shapes)  # fmt: skip
        for name in ("periods_s",):
            v = getattr(self, name)
            if not v or any(not (isinstance(x, int | float) and math.isfinite(x) and x > 0)
                            for x in v):  # fmt: skip
                raise InvalidInput(f"{name}: expected positive numbers, got {v!r}", name=name)
        if isinstance(self.starts, bool) or not isinstance(self.starts, int) or self.starts < 1:
            raise InvalidInput(f"starts: must be an integer >= 1, got {self.starts!r}",
                               name="starts", value=self.starts)  # fmt: skip
        for name in ("radius_m", "ramp_s", "start_spread_rad"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v >= 0):
                raise InvalidInput(f"{name}: must be a number >= 0, got {v!r}", name=name)
        if not (isinstance(self.tilt_rad, int | float) and abs(self.tilt_rad) <= math.pi):
            raise InvalidInput(f"tilt_rad: must be in [-π, π], got {self.tilt_rad!r}",
                               name="tilt_rad")  # fmt: skip


class Task(NamedTuple):
    """One task: from ``x_start`` at rest to ``x_target`` (regulation, ``reference ==
    "step"``) or along a closed curve from ``x_start`` (tracking; ``x_target = x_start``).
    Arrays read-only."""

    index: int
    """Task index in the study (its seed is derived from the study seed and this)."""
    q_target: np.ndarray
    """(nq,) joint configuration whose FK is the target [rad]."""
    x_start: np.ndarray
    """(8,) start pose (FK of the home posture), unit dual quaternion."""
    x_target: np.ndarray
    """(8,) target pose, unit dual quaternion."""
    rotation_rad: float
    """Rotation angle from start to target [rad], in [0, π]."""
    translation_m: float
    """|t_target − t_start| [m], base frame."""
    sigma_min: float
    """Smallest singular value of J(q_target)."""
    attempts: int
    """Configurations drawn until this one was accepted."""
    q_start: np.ndarray | None = None
    """(nq,) start posture [rad] (at rest)."""
    reference: str = "step"
    """``step`` (regulation) or a tracking shape (``circle``, ``figure8``)."""
    period_s: float | None = None
    """Tracking: the curve's period [s]."""
    radius_m: float | None = None
    """Tracking: the curve's radius [m]."""
    tilt_rad: float | None = None
    """Tracking: the orientation oscillation amplitude [rad]."""
    ramp_s: float | None = None
    """Tracking: the ramp-in time [s]."""
    start: int = 0
    """Tracking: the start posture's index (regulation: 0)."""

    @property
    def tracking(self) -> bool:
        """A tracking task (not a step)."""
        return self.reference != "step"

    @property
    def duration_s(self) -> float | None:
        """Tracking: ramp + one period [s]; regulation: None (the study's duration)."""
        if not self.tracking:
            return None
        assert self.ramp_s is not None and self.period_s is not None
        return self.ramp_s + self.period_s

    def trajectory(self):
        """The reference of the task (:mod:`dq_taskspace.trajectories.trajectory`): a step
        (``PoseTarget`` with ramp 0) or the ramped curve."""
        from dq_taskspace.trajectories.trajectory import make_trajectory

        if not self.tracking:
            return make_trajectory("pose", self.x_start, target=self.x_target, ramp=0.0)
        return make_trajectory(
            self.reference, self.x_start, radius=self.radius_m, period=self.period_s,
            tilt=self.tilt_rad, ramp=self.ramp_s,
        )  # fmt: skip

    def target_pose7(self) -> list[float]:
        """``[x, y, z, qw, qx, qy, qz]`` of the target (the command line's form)."""
        return [*dq_translation(self.x_target).tolist(), *dq_rotation(self.x_target).tolist()]


def readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def task_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of task ``index`` of a study seeded ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(index),)))


def _sigma_min(robot, q: np.ndarray) -> float:
    return float(np.linalg.svd(robot.state(q, np.zeros(robot.nv)).J, compute_uv=False)[-1])


def _start_posture(robot, rng: np.random.Generator, spread: float, b: SamplingBounds,
                   what: str) -> np.ndarray:  # fmt: skip
    """``q_home`` (spread 0) or ``q_home + U(−spread, spread)`` accepted as in the module
    docstring."""
    home = np.array(robot.q_home, dtype=float)
    if spread == 0.0:
        return home
    lo = np.maximum(robot.q_lower, -np.pi) + b.margin
    hi = np.minimum(robot.q_upper, np.pi) - b.margin
    for _ in range(b.max_attempts):
        q = home + rng.uniform(-spread, spread, size=home.shape)
        if np.any(q < lo) or np.any(q > hi):
            continue
        if dq_translation(np.asarray(robot.ee_pose(q), dtype=float))[2] < b.z_min:
            continue
        if _sigma_min(robot, q) >= b.sigma_min:
            return q
    raise InvalidInput(f"tasks: no start posture of {robot.name!r} within {spread} rad of home "
                       f"met the bounds {b} in {b.max_attempts} draws ({what})",
                       name="start_spread_rad")  # fmt: skip


def sample_task(robot, seed: int, index: int, bounds: SamplingBounds | None = None) -> Task:
    """Task ``index`` of the study seeded ``seed`` on ``robot`` (module docstring)."""
    b = bounds or SamplingBounds()
    rng = task_rng(seed, index)
    qs = _start_posture(robot, rng, float(b.start_spread_rad), b, f"task {index}, seed {seed}")
    x0 = np.asarray(robot.ee_pose(qs), dtype=float)
    t0, r0 = dq_translation(x0), x0[:4]
    rot_lo, rot_hi = (math.radians(v) for v in b.rotation_deg)
    tr_lo, tr_hi = b.translation_m
    for attempt in range(1, b.max_attempts + 1):
        q = robot.random_configuration(rng, margin=b.margin)
        x = np.asarray(robot.ee_pose(q), dtype=float)
        t = dq_translation(x)
        d = float(np.linalg.norm(t - t0))
        if not (tr_lo <= d <= tr_hi) or t[2] < b.z_min:
            continue
        a = float(rotation_angle(quat_mul(quat_conj(r0), x[:4])))
        if not (rot_lo <= a <= rot_hi):
            continue
        smin = _sigma_min(robot, q)
        if smin < b.sigma_min:
            continue
        return Task(index, readonly(q), readonly(x0), readonly(x), a, d, smin, attempt,
                    readonly(qs))  # fmt: skip
    raise InvalidInput(
        f"tasks: no configuration of {robot.name!r} met the sampling bounds {b} in "
        f"{b.max_attempts} draws (task {index}, seed {seed})",
        name="bounds",
    )


def sample_tasks(
    robot, n: int, seed: int = 0, bounds: SamplingBounds | None = None
) -> tuple[Task, ...]:
    """Tasks 0 … n−1 of the study seeded ``seed`` (``robot``: a Robot or a robot name)."""
    if isinstance(robot, str):
        from dq_taskspace.robot.model import load_robot

        robot = load_robot(robot)
    return tuple(sample_task(robot, seed, i, bounds) for i in range(int(n)))


def tracking_tasks(
    robot, design: TrackingDesign, seed: int = 0, bounds: SamplingBounds | None = None
) -> tuple[Task, ...]:
    """The tracking tasks of ``design`` (module docstring): index ``(s · shapes + k) · periods
    + j`` for start ``s``, shape ``k``, period ``j``."""
    b = bounds or SamplingBounds()
    out = []
    for s in range(design.starts):
        spread = 0.0 if s == 0 else float(design.start_spread_rad)
        qs = _start_posture(robot, task_rng(seed, s), spread, b, f"tracking start {s}")
        x0 = readonly(np.asarray(robot.ee_pose(qs), dtype=float))
        smin = _sigma_min(robot, qs)
        for shape in design.shapes:
            for period in design.periods_s:
                out.append(Task(len(out), readonly(qs), x0, x0, 0.0, 0.0, smin, 1,
                                readonly(qs), shape, float(period), float(design.radius_m),
                                float(design.tilt_rad), float(design.ramp_s), s))  # fmt: skip
    return tuple(out)
