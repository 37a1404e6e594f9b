"""The regulation tasks of the comparison study: a start pose at rest and a reachable target.

:func:`sample_tasks` draws them; :mod:`dq_taskspace.jobs.compare` runs every law on them.

Start: the robot's home posture ``q_home`` at rest, EE pose ``x_0 = FK(q_home)``.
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

__all__ = ["SamplingBounds", "Task", "sample_task", "sample_tasks", "task_rng"]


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


class Task(NamedTuple):
    """One regulation task: from ``x_start`` at rest to ``x_target`` (arrays read-only)."""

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

    def target_pose7(self) -> list[float]:
        """``[x, y, z, qw, qx, qy, qz]`` of the target (the command line's form)."""
        return [*dq_translation(self.x_target).tolist(), *dq_rotation(self.x_target).tolist()]


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def task_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of task ``index`` of a study seeded ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(index),)))


def sample_task(robot, seed: int, index: int, bounds: SamplingBounds | None = None) -> Task:
    """Task ``index`` of the study seeded ``seed`` on ``robot`` (module docstring)."""
    b = bounds or SamplingBounds()
    rng = task_rng(seed, index)
    x0 = np.asarray(robot.ee_pose(robot.q_home), dtype=float)
    t0, r0 = dq_translation(x0), x0[:4]
    rot_lo, rot_hi = (math.radians(v) for v in b.rotation_deg)
    tr_lo, tr_hi = b.translation_m
    zeros = np.zeros(robot.nv)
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
        smin = float(np.linalg.svd(robot.state(q, zeros).J, compute_uv=False)[-1])
        if smin < b.sigma_min:
            continue
        return Task(index, _readonly(q), _readonly(x0), _readonly(x), a, d, smin, attempt)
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
