"""The MuJoCo plant's model: an MJCF document generated from the robot's own Pinocchio model.

The MuJoCo plant (``--plant mujoco``) simulates the arm with a physics engine the controller
does not own, with the arm's own joint friction, damping and rotor inertia (the robot TOML's
``[plant]``, :class:`~dq_taskspace.robot.model.PlantConfig`). Its model is written at run time
from the same reduced Pinocchio model the controller is built from (itself loaded from the
robot's URDF): nothing is downloaded, locked joints are already fixed where the controller's
model fixes them, and the fixed links' inertias are already merged into their parent bodies.

What is written, body per joint of the reduced model (frames as Pinocchio's, §3 of DESIGN.md):

* ``<body pos quat>`` from ``model.jointPlacements[i]`` (the joint frame in its parent's joint
  frame; MuJoCo's quaternion is scalar first, ``[w, x, y, z]``, as this project's: the boundary
  is :func:`_quat_wxyz`), ``<inertial>`` from ``model.inertias[i]`` (mass [kg], centre of mass
  in the joint frame [m], the full inertia about the centre of mass [kg·m²]);
* ``<joint type="hinge">`` about the joint's axis (revolute joints ``RX``/``RY``/``RZ`` and
  unaligned) or ``"slide"`` (prismatic), its position limits, ``damping``, ``frictionloss`` and
  ``armature`` from ``[plant]``;
* a ``<motor>`` of gear 1 on every joint: the control is the joint torque [N·m], not clipped
  by MuJoCo (the controller's torque limits bound it; the closed loop checks them);
* the URDF's collision geometry as geoms (meshes from STL/OBJ files, boxes, spheres,
  cylinders, capsules), massless (the inertias are the model's), colliding only with
  obstacles: the arm's own geoms never collide with each other (``contype 1, conaffinity 0``
  on the arm, ``contype 0, conaffinity 1`` on obstacles; without obstacles MuJoCo's contact
  detection is off, ``<flag contact="disable"/>``: the same motion, 13 % less per step);
* obstacles (:class:`~dq_taskspace.qp.constraints.obstacles.Obstacle`) as static geoms in the
  world: a plane as a thick box behind it, a ball as a sphere, a box as a box, a capsule as a
  capsule (``fromto`` its segment), a mesh as a mesh geom of its hull's vertices (MuJoCo
  collides a mesh by its convex hull, the shape the controller's rows keep clear of).

With no friction, damping or armature, MuJoCo's ``M(q)`` and ``h(q, v)`` equal Pinocchio's to
round-off (``tests/unit/test_mujoco_model.py``: 100 random states, 1e-12 relative).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from dq_taskspace._checks import per_joint
from dq_taskspace.errors import InvalidInput
from dq_taskspace.geometry.shapes import Ball, Box, Capsule, Mesh, Plane

if TYPE_CHECKING:  # pragma: no cover
    from dq_taskspace.qp.constraints.obstacles import Obstacle
    from dq_taskspace.robot.model import Robot

__all__ = ["MESH_SUFFIXES", "mjcf", "plant_joint_values"]

#: Mesh files MuJoCo reads (a URDF's DAE visual meshes are not used: collision meshes only).
MESH_SUFFIXES = (".stl", ".obj")
_HINGE_AXES = {"JointModelRX": (1, 0, 0), "JointModelRY": (0, 1, 0), "JointModelRZ": (0, 0, 1)}
_SLIDE_AXES = {"JointModelPX": (1, 0, 0), "JointModelPY": (0, 1, 0), "JointModelPZ": (0, 0, 1)}
#: a plane obstacle is a box this thick [m] behind the plane (MuJoCo planes are infinite and
#: one-sided in the same way, but a box also collides with meshes from every side)
_PLANE_DEPTH = 1.0
_PLANE_HALF_EXTENT = 5.0


def _f(values: Any) -> str:
    return " ".join(repr(float(x)) for x in np.ravel(values))


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    """The unit quaternion ``[w, x, y, z]`` of a rotation matrix (Pinocchio's ``[x, y, z, w]``
    coefficients reordered at this boundary)."""
    import pinocchio as pin

    return np.asarray(pin.Quaternion(R).coeffs())[[3, 0, 1, 2]]


def plant_joint_values(values: Sequence[float], nv: int, key: str) -> np.ndarray:
    """A ``[plant]`` per-joint entry as (nv,) (:func:`~dq_taskspace._checks.per_joint`)."""
    return per_joint(values, nv, f"plant.{key}")


def _joint(body: ET.Element, model: Any, i: int, plant: dict[str, np.ndarray]) -> None:
    j = model.joints[i]
    kind = j.shortname()
    if kind in _HINGE_AXES or kind == "JointModelRevoluteUnaligned":
        jtype, axis = "hinge", _HINGE_AXES.get(kind)
    elif kind in _SLIDE_AXES or kind == "JointModelPrismaticUnaligned":
        jtype, axis = "slide", _SLIDE_AXES.get(kind)
    else:
        raise InvalidInput(
            f"the MuJoCo plant has no joint of kind {kind} (joint {model.names[i]!r}); "
            "revolute and prismatic joints only",
            name="joint",
            value=kind,
        )
    if axis is None:
        axis = np.asarray(j.axis)
    iq, iv = j.idx_q, j.idx_v
    lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
    attrs = {"name": model.names[i], "type": jtype, "axis": _f(axis)}
    if math.isfinite(lo) and math.isfinite(hi) and lo < hi and max(abs(lo), abs(hi)) < 1e3:
        attrs.update(range=_f([lo, hi]), limited="true")
    for key in ("damping", "frictionloss", "armature"):
        attrs[key] = repr(float(plant[key][iv]))
    ET.SubElement(body, "joint", attrs)


def _geom_attrs(geom_object: Any, meshes: dict[tuple, str], asset: ET.Element) -> dict | None:
    """The MJCF attributes of one collision geometry (None: a kind MuJoCo cannot read)."""
    g = geom_object.geometry
    kind = type(g).__name__
    path = geom_object.meshPath or ""
    if path and os.path.splitext(path)[1].lower() in MESH_SUFFIXES:
        key = (path, tuple(np.asarray(geom_object.meshScale, dtype=float)))
        if key not in meshes:
            meshes[key] = f"mesh{len(meshes)}"
            ET.SubElement(asset, "mesh", name=meshes[key], file=path, scale=_f(key[1]))
        return {"type": "mesh", "mesh": meshes[key]}
    if kind == "Box":
        return {"type": "box", "size": _f(g.halfSide)}
    if kind == "Sphere":
        return {"type": "sphere", "size": repr(float(g.radius))}
    if kind in ("Cylinder", "Capsule"):
        return {"type": kind.lower(), "size": _f([g.radius, g.halfLength])}
    return None


def _obstacle_geom(world: ET.Element, asset: ET.Element, k: int, obstacle: Obstacle) -> None:
    shape = obstacle.shape
    name = obstacle.name or f"obstacle{k}"
    attrs = {"name": f"obstacle:{name}", "contype": "0", "conaffinity": "1", "group": "1"}
    if isinstance(shape, Ball):
        attrs.update(type="sphere", pos=_f(shape.center), size=repr(float(shape.radius)))
    elif isinstance(shape, Capsule):
        attrs.update(type="capsule", fromto=_f(np.concatenate([shape.a, shape.b])),
                     size=repr(float(shape.radius)))  # fmt: skip
    elif isinstance(shape, Mesh):  # the hull's vertices in the world frame [m]
        mesh = f"obstacle_mesh{k}"
        ET.SubElement(asset, "mesh", name=mesh, vertex=_f(shape.points))
        attrs.update(type="mesh", mesh=mesh)
    elif isinstance(shape, Box):
        attrs.update(type="box", pos=_f(shape.center), size=_f(np.asarray(shape.size) / 2))
    elif isinstance(shape, Plane):
        n = np.asarray(shape.normal, dtype=float)
        z = np.array([0.0, 0.0, 1.0])
        # a box whose +z face is the plane, rotated from +z to the plane's normal
        axis = np.cross(z, n)
        s, c = float(np.linalg.norm(axis)), float(z @ n)
        if s < 1e-12:
            quat = np.array([1.0, 0.0, 0.0, 0.0]) if c > 0 else np.array([0.0, 1.0, 0.0, 0.0])
        else:
            half = math.atan2(s, c) / 2
            quat = np.concatenate([[math.cos(half)], math.sin(half) * axis / s])
        centre = np.asarray(shape.point, dtype=float) - n * _PLANE_DEPTH / 2
        attrs.update(
            type="box",
            pos=_f(centre),
            quat=_f(quat),
            size=_f([_PLANE_HALF_EXTENT, _PLANE_HALF_EXTENT, _PLANE_DEPTH / 2]),
        )
    else:
        raise InvalidInput(
            f"the MuJoCo plant has no obstacle shape {type(shape).__name__}",
            name="obstacle",
            value=name,
        )
    ET.SubElement(world, "geom", attrs)


def mjcf(robot: Robot, obstacles: Sequence[Obstacle] = (), **overrides: Any) -> str:
    """The MJCF document of ``robot`` (its reduced model, collision geometry and ``[plant]``
    physics) with ``obstacles`` as static world geoms (module docstring).

    ``overrides`` replace ``[plant]`` entries: ``damping``, ``frictionloss``, ``armature``
    (one number or one per joint), ``timestep`` [s], ``integrator``.
    """
    model, cm = robot.model, robot.collision_model
    cfg = robot.config.plant
    nv = model.nv
    plant = {
        key: plant_joint_values(overrides.get(key, getattr(cfg, key)), nv, key)
        for key in ("damping", "frictionloss", "armature")
    }
    root = ET.Element("mujoco", model=robot.config.name)
    ET.SubElement(
        root,
        "compiler",
        angle="radian",
        balanceinertia="false",
        boundmass="0",
        boundinertia="0",
        autolimits="true",
    )
    option = ET.SubElement(
        root,
        "option",
        timestep=repr(float(overrides.get("timestep", cfg.timestep))),
        integrator=str(overrides.get("integrator", cfg.integrator)),
        gravity=_f(model.gravity.linear),
    )
    if not obstacles:  # the arm's geoms collide only with obstacles: no collision detection
        ET.SubElement(option, "flag", contact="disable")
    asset = ET.SubElement(root, "asset")
    world = ET.SubElement(root, "worldbody")
    actuator = ET.SubElement(root, "actuator")
    bodies = {0: world}
    for i in range(1, model.njoints):
        placement = model.jointPlacements[i]
        body = ET.SubElement(
            bodies[model.parents[i]],
            "body",
            name=model.names[i],
            pos=_f(placement.translation),
            quat=_f(_quat_wxyz(placement.rotation)),
        )
        inertia = model.inertias[i]
        Ic = np.asarray(inertia.inertia)
        ET.SubElement(
            body,
            "inertial",
            pos=_f(inertia.lever),
            mass=repr(float(inertia.mass)),
            fullinertia=_f([Ic[0, 0], Ic[1, 1], Ic[2, 2], Ic[0, 1], Ic[0, 2], Ic[1, 2]]),
        )
        _joint(body, model, i, plant)
        ET.SubElement(
            actuator,
            "motor",
            name=model.names[i],
            joint=model.names[i],
            gear="1",
            ctrllimited="false",
        )
        bodies[i] = body
    meshes: dict[tuple, str] = {}
    for go in cm.geometryObjects:
        attrs = _geom_attrs(go, meshes, asset)
        if attrs is None:
            continue
        P = go.placement
        attrs.update(
            name=go.name,
            pos=_f(P.translation),
            quat=_f(_quat_wxyz(P.rotation)),
            contype="1",
            conaffinity="0",
            group="3",
            mass="0",
        )
        ET.SubElement(bodies[go.parentJoint], "geom", attrs)
    for k, obstacle in enumerate(obstacles):
        _obstacle_geom(world, asset, k, obstacle)
    return ET.tostring(root, encoding="unicode")
