"""Obstacle avoidance in the torque QP: a second-order vector-field inequality per sphere pair.

For every collision sphere ``i`` of the robot (:class:`~dq_taskspace.robot.collision.SphereSet`,
centre ``p_i``, radius ``r_i``) and every obstacle ``j`` (a
:class:`~dq_taskspace.geometry.shapes.Shape` with a ``margin`` [m]) the signed distance
``d = d_j(p_i, r_i)`` (surface to surface, base frame) must obey

    d̈ + k_d ḋ + k_p (d − margin) ≥ 0

so that ``d − margin`` behaves at worst like a critically damped (default ``k_d = 2 √k_p``)
second-order system that never crosses zero from above: the sphere may approach the obstacle
but slows down and stops at ``margin``. With ``n = ∂d/∂p`` and ``H = ∂²d/∂p²`` of the shape,
``ḋ = nᵀ ṗ`` and ``d̈ = nᵀ p̈ + ṗᵀ H ṗ``; the robot's point kinematics ``p̈ = J_i q̈ + b_i``
(``b_i`` the classical acceleration at ``q̈ = 0``) make it one linear row in the QP's variable
``q̈``::

    (nᵀ J_i) q̈ ≥ −nᵀ b_i − ṗᵀ H ṗ − k_d ḋ − k_p (d − margin)

This is the DQ Robotics vector-field inequality (Marinho, Adorno et al., "Dynamic active
constraints for surgical robots using vector-field inequalities", T-RO 2019) lifted to the
acceleration level, as a torque controller needs it. A pair farther than ``activation``
[m] beyond its margin gets the row's lower bound ``−inf`` (the row stays, so the QP's sparsity
pattern is fixed). When the inequality cannot be met with the torques available the QP is
infeasible and the torque QP falls back to its safe torque, counted like every QP failure.

Use: ``TorqueQP(robot, constraints=[*default_constraints(), ObstacleAvoidance(obstacles)])``
(the loop builder does it for ``LoopSpec(obstacles=...)``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from dq_taskspace._checks import nonnegative, positive
from dq_taskspace.errors import InvalidInput, NativeUnsupported, require_own_maths
from dq_taskspace.geometry.shapes import Ball, Box, Plane, Shape
from dq_taskspace.qp.constraints.base import Constraint, ConstraintRows
from dq_taskspace.robot.collision import SphereSet

if TYPE_CHECKING:  # pragma: no cover
    from dq_taskspace.robot.model import Robot, State

__all__ = ["DEFAULT_MARGIN", "Obstacle", "ObstacleAvoidance"]

#: Default clearance kept between the robot's spheres and an obstacle [m].
DEFAULT_MARGIN = 0.01


class Obstacle(NamedTuple):
    """An obstacle of a scenario: its shape, the clearance to keep [m] and a label."""

    shape: Shape
    margin: float = DEFAULT_MARGIN
    name: str = ""


def _shape_config(ob: Obstacle) -> dict[str, Any]:
    """An obstacle as the compiled core's Shape: plane (point ``a``, unit normal ``b``), sphere
    (centre ``a``, ``radius``), box (centre ``a``, full size ``b``); [m]."""
    s = ob.shape
    z = [0.0, 0.0, 0.0]
    if isinstance(s, Plane) and type(s).distance is Plane.distance:
        cfg = {"kind": 0, "a": list(map(float, s.point)), "b": list(map(float, s.normal)),
               "radius": 0.0}  # fmt: skip
    elif isinstance(s, Ball) and type(s).distance is Ball.distance:
        cfg = {"kind": 1, "a": list(map(float, s.center)), "b": z, "radius": float(s.radius)}
    elif isinstance(s, Box) and type(s).distance is Box.distance:
        cfg = {"kind": 2, "a": list(map(float, s.center)), "b": list(map(float, s.size)),
               "radius": 0.0}  # fmt: skip
    else:
        raise NativeUnsupported(f"the native step has no obstacle shape {type(s).__name__}")
    return {**cfg, "margin": float(ob.margin)}


class ObstacleAvoidance(Constraint):
    """Keeps every collision sphere of the robot ``margin`` away from every obstacle: one row
    per (sphere, obstacle) pair, ``lower ≤ A q̈ ≤ +inf`` [m/s²] (module docstring).

    Args:
        obstacles: :class:`Obstacle` s (shape, margin).
        kp: stiffness of the inequality [1/s²] (default 100).
        kd: damping [1/s] (default ``2 √kp``, critical).
        activation: pairs more than this far beyond their margin [m] are inactive (default
            0.3 m: a sphere moving at 1 m/s toward the obstacle is caught ~0.3 s ahead).

    Attributes (after :meth:`bind`, which the QP calls):
        spheres: the robot's :class:`~dq_taskspace.robot.collision.SphereSet` (its TOML's
            ``[[collision_sphere]]`` tables; none is a ConfigError).
        n_rows: ``k · len(obstacles)``, pair ``(sphere i, obstacle j)`` at row ``j k + i``.
        last_distances: (len(obstacles), k) signed distances [m] at the last :meth:`compute`.
    """

    name = "obstacles"

    def __init__(
        self,
        obstacles: Sequence[Obstacle],
        *,
        kp: float = 100.0,
        kd: float | None = None,
        activation: float = 0.3,
    ) -> None:
        obstacles = tuple(obstacles)
        if not obstacles:
            raise InvalidInput("obstacles: give at least one", name="obstacles", value=obstacles)
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, Obstacle) or not isinstance(ob.shape, Shape):
                raise InvalidInput(f"obstacles[{i}]: expected an Obstacle, got {ob!r}",
                                   name="obstacles", value=ob)  # fmt: skip
            nonnegative(ob.margin, f"obstacles[{i}].margin")
        self.obstacles = obstacles
        self.kp = positive(kp, "kp")
        self.kd = 2.0 * math.sqrt(self.kp) if kd is None else nonnegative(kd, "kd")
        self.activation = positive(activation, "activation")

    def setup(self, robot: Robot, dt: float) -> int:
        self.spheres = SphereSet(robot)
        self.last_distances = np.full((len(self.obstacles), len(self.spheres)), np.inf)
        return len(self.spheres) * len(self.obstacles)

    def compute(self, state: State, out: ConstraintRows) -> ConstraintRows:
        kin = self.spheres.kinematics(state.q, state.v)
        k = len(self.spheres)
        A, lower, upper = out
        A[:] = 0.0
        lower[:] = -np.inf
        upper[:] = np.inf
        radius = self.spheres.radius
        kp, kd = self.kp, self.kd
        for j, ob in enumerate(self.obstacles):
            for i in range(k):
                dist = ob.shape.distance(kin.p[i], radius[i])
                self.last_distances[j, i] = dist.d
                gap = dist.d - ob.margin
                if gap > self.activation:
                    continue
                pd = kin.pdot[i]
                n = dist.n
                r = j * k + i
                A[r] = n @ kin.J[i]
                ddot = float(n @ pd)
                lower[r] = -float(n @ kin.b[i]) - float(pd @ dist.H @ pd) - kd * ddot - kp * gap
        return out

    def native_config(self) -> dict[str, Any]:
        """The compiled core's keys of these rows (``native/src/qp/constraints/obstacles.hpp``,
        after :meth:`bind`): the sphere model copy (``model.saveToString()``), its sphere
        frame ids and radii [m], one dict per obstacle (``kind`` 0 plane, 1 sphere, 2 box;
        ``a``, ``b``, ``radius``, ``margin`` as the core's Shape) and ``kp`` [1/s²], ``kd``
        [1/s], ``activation`` [m]."""
        require_own_maths(self, ObstacleAvoidance, "setup", "compute")
        if self.robot is None:
            raise NativeUnsupported(f"constraint {self.name!r} is not bound to a robot")
        return {
            "obstacle_model": self.spheres.model.saveToString().encode(),
            "obstacle_frames": [int(f) for f in self.spheres.frame_ids],
            "obstacle_radius": [float(r) for r in self.spheres.radius],
            "obstacle_shapes": [_shape_config(ob) for ob in self.obstacles],
            "obstacle_kp": float(self.kp),
            "obstacle_kd": float(self.kd),
            "obstacle_activation": float(self.activation),
        }

    def distances(self, q: np.ndarray) -> np.ndarray:
        """(len(obstacles), k) signed sphere–obstacle distances [m] at ``q`` (kinematics only)."""
        p = self.spheres.centres(q)
        r = self.spheres.radius
        return np.array([[ob.shape.distance(p[i], r[i]).d for i in range(len(r))]
                         for ob in self.obstacles])  # fmt: skip
