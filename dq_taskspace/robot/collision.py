"""The robot's collision spheres: centres, point Jacobians and drift accelerations (base frame).

The spheres of the robot TOML (``[[collision_sphere]]``: a frame, a centre in that frame, a
radius) are added as operational frames ``dq_sphere_<i>`` to a private copy of the reduced
model (placement ``T_parent_frame · (I, c)``), so each centre is the origin of a frame and
Pinocchio's frame algorithms give its motion directly. At ``(q, v)``, in the base frame
(``LOCAL_WORLD_ALIGNED``: the centre's velocity, base-frame axes)::

    p_i      = oMf_i.translation                         (3,)  [m]
    ṗ_i      = J_i v,     J_i = J_frame_i[:3]  (linear rows of the LWA frame Jacobian) (3, nv)
    p̈_i      = J_i q̈ + b_i,   b_i = classical acceleration of the centre at q̈ = 0  [m/s²]

``b_i`` is ``getFrameClassicalAcceleration`` (LOCAL_WORLD_ALIGNED) after
``forwardKinematics(q, v, 0)``: the *classical* acceleration (the second derivative of the
point's coordinates, ``a_spatial + ω × v``), not the spatial one; using the spatial
acceleration would drop the centripetal term ``ω × v`` (``tests/unit/test_collision.py``
checks ``b`` against a finite difference of ``ṗ`` along ``q̈ = 0``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from dq_taskspace.errors import ConfigError
from dq_taskspace.robot.model import Robot, frame_id

__all__ = ["SphereKinematics", "SphereSet"]


class SphereKinematics(NamedTuple):
    """The collision spheres at one ``(q, v)`` (base frame; arrays owned by the result)."""

    p: np.ndarray
    """(k, 3) centres [m]."""
    pdot: np.ndarray
    """(k, 3) centre velocities [m/s]."""
    J: np.ndarray
    """(k, 3, nv) point Jacobians: ``ṗ_i = J_i v`` [m/rad]."""
    b: np.ndarray
    """(k, 3) centre accelerations at ``q̈ = 0`` [m/s²]: ``p̈_i = J_i q̈ + b_i``."""


class SphereSet:
    """The collision spheres of ``robot`` (its TOML's ``[[collision_sphere]]`` tables).

    Attributes:
        robot: the robot whose kinematics is used.
        names: sphere labels. radius: (k,) radii [m]. frames: the parent frame names.
        model, data: the private model copy with one frame per sphere, and its data.
    """

    def __init__(self, robot: Robot) -> None:
        spheres = robot.config.collision_spheres
        if not spheres:
            raise ConfigError(
                f"{robot.config.path or robot.name}: no [[collision_sphere]] in the robot's "
                "TOML: obstacles need the robot's collision spheres",
                path=robot.config.path,
                key="collision_sphere",
            )
        self.robot = robot
        model = robot.model.copy()
        ids = []
        for i, cs in enumerate(spheres):
            f = model.frames[frame_id(model, cs.frame)]
            placement = f.placement * pin.SE3(np.eye(3), np.asarray(cs.center, dtype=float))
            frame = pin.Frame(f"dq_sphere_{i}", f.parentJoint, placement, pin.OP_FRAME)
            ids.append(model.addFrame(frame, False))
        self.model = model
        self.data = model.createData()
        self.frame_ids = tuple(ids)
        self.names = tuple(cs.name for cs in spheres)
        self.frames = tuple(cs.frame for cs in spheres)
        self.radius = np.array([cs.radius for cs in spheres])
        self.radius.setflags(write=False)
        self._zero = np.zeros(model.nv)

    def __len__(self) -> int:
        return len(self.frame_ids)

    def centres(self, q: np.ndarray) -> np.ndarray:
        """(k, 3) sphere centres [m] at ``q`` (kinematics only)."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q)
        return np.array([pin.updateFramePlacement(m, d, f).translation for f in self.frame_ids])

    def kinematics(self, q: np.ndarray, v: np.ndarray) -> SphereKinematics:
        """Centres, velocities, point Jacobians and drift accelerations at ``(q, v)``."""
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        pin.forwardKinematics(m, d, q, v, self._zero)
        k, nv = len(self.frame_ids), m.nv
        p = np.empty((k, 3))
        pdot = np.empty((k, 3))
        J = np.empty((k, 3, nv))
        b = np.empty((k, 3))
        lwa = pin.LOCAL_WORLD_ALIGNED
        for i, f in enumerate(self.frame_ids):
            p[i] = pin.updateFramePlacement(m, d, f).translation
            J[i] = pin.getFrameJacobian(m, d, f, lwa)[:3]
            pdot[i] = pin.getFrameVelocity(m, d, f, lwa).linear
            b[i] = pin.getFrameClassicalAcceleration(m, d, f, lwa).linear
        return SphereKinematics(p, pdot, J, b)
