"""A scenario's static picture: the arm where it matters, the obstacles and the path, in one PNG
(``dq-taskspace run FILE --picture PATH`` and the README's pictures, ``docs/scenarios/``).

Rendered off screen with matplotlib (Agg: no display, no browser), base frame, metres:

* the obstacles, translucent red (a plane as a square patch of the view's size around the point
  nearest the arm, a sphere, a box, a capsule, a mesh obstacle as its hull's triangles);
* the end effector's executed path (blue) and the segments' end points (black dots);
* the arm **ghosted at each segment's end** (light grey), and **at its closest approach to each
  obstacle** (dark, the closest link's hull red-edged) at the log row where the raw-mesh distance
  of its bodies to that obstacle is smallest (:func:`~dq_taskspace.jobs.clearance.measure_clearance`
  per obstacle), labelled with the link, the distance and the time;
* the arm as its joint origins' polyline, the closest link's collision hull (orange) at each
  closest approach and, with ``hulls``, every body's hull (one convex hull per body,
  :class:`~dq_taskspace.robot.geometry.ArmGeometry`: what the QP keeps apart) at the nearest.

The camera looks along the surface of the nearest approach to a side obstacle (azimuth 75° off
the horizontal part of coal's normal there, so the gap shows); from azimuth −60° otherwise.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from dq_taskspace.errors import InvalidInput

__all__ = ["Approach", "closest_approaches", "write_picture"]


class Approach(NamedTuple):
    """The arm's closest approach to one obstacle (raw meshes)."""

    obstacle: str
    link: str
    distance_m: float
    row: int
    """The joint log's row."""
    t_s: float
    normal: tuple[float, float, float]
    """Unit normal from the link's hull to the obstacle there (coal; base frame)."""


def closest_approaches(robot: Any, obstacles: Sequence[Any], t: np.ndarray,
                       q: np.ndarray) -> list[Approach]:  # fmt: skip
    """Per obstacle (:class:`~dq_taskspace.qp.constraints.obstacles.Obstacle`), where the arm's
    movable bodies come closest to it over the joint log ``q`` at times ``t`` [s]."""
    import coal
    import pinocchio as pin

    from dq_taskspace.jobs.clearance import measure_clearance
    from dq_taskspace.qp.constraints.whole_arm import coal_obstacle
    from dq_taskspace.robot.geometry import ArmGeometry, RawMeshes

    arm = ArmGeometry(robot)
    raw = RawMeshes(arm)
    data = robot.model.createData()
    out = []
    for i, ob in enumerate(obstacles):
        c = measure_clearance(robot, [ob], t, q, self_collision=False, raw=raw)
        if c.closest_obstacle is None or c.min_obstacle_distance_m is None:
            continue
        row = int(np.argmin(np.abs(np.asarray(t) - c.closest_obstacle["t_s"])))
        body = next(b for b in arm.bodies if b.name == c.closest_obstacle["link"])
        pin.forwardKinematics(robot.model, data, q[row])
        geom, tf = coal_obstacle(ob.shape)
        res = coal.DistanceResult()
        coal.distance(body.convex, data.oMi[body.joint], geom, tf, coal.DistanceRequest(), res)
        n = np.asarray(res.normal, float)
        n = n / max(float(np.linalg.norm(n)), 1e-12)
        out.append(Approach(ob.name or f"obstacle {i + 1}", body.name,
                            c.min_obstacle_distance_m, row, float(t[row]),
                            (float(n[0]), float(n[1]), float(n[2]))))  # fmt: skip
    return out


def _sphere_mesh(c: np.ndarray, r: float, n: int = 18) -> tuple[np.ndarray, ...]:
    u, v = np.meshgrid(np.linspace(0, 2 * math.pi, n), np.linspace(0, math.pi, n // 2 + 1))
    return (c[0] + r * np.cos(u) * np.sin(v), c[1] + r * np.sin(u) * np.sin(v),
            c[2] + r * np.cos(v))  # fmt: skip


def _obstacle_faces(shape: Any, near: np.ndarray, half: float) -> list[np.ndarray]:
    """Triangles or quads (k, 3) that show ``shape`` (plane: a square of side ``2 half``)."""
    from dq_taskspace.geometry.shapes import Ball, Box, Capsule, Mesh, Plane

    if isinstance(shape, Plane):
        n = np.asarray(shape.normal, float) / np.linalg.norm(shape.normal)
        p0 = np.asarray(shape.point, float)
        c = near - n * float(n @ (near - p0))
        a = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
        a /= np.linalg.norm(a)
        b = np.cross(n, a)
        return [np.array([c + half * (sa * a + sb * b)
                          for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))])]  # fmt: skip
    if isinstance(shape, Box):
        c, h = np.asarray(shape.center, float), 0.5 * np.asarray(shape.size, float)
        quads = []
        for ax in range(3):
            for s in (-1, 1):
                o = [(i, j) for i in (-1, 1) for j in (-1, 1)]
                o = [o[0], o[1], o[3], o[2]]
                others = [k for k in range(3) if k != ax]
                quad = []
                for i, j in o:
                    p = np.empty(3)
                    p[ax], p[others[0]], p[others[1]] = (
                        s * h[ax],
                        i * h[others[0]],
                        j * h[others[1]],
                    )
                    quad.append(c + p)
                quads.append(np.array(quad))
        return quads
    if isinstance(shape, Mesh):
        return [shape.points[tri] for tri in shape.triangles]
    if isinstance(shape, Ball | Capsule):
        return []  # surfaces (below)
    raise InvalidInput(f"picture: cannot draw obstacle {type(shape).__name__}")  # pragma: no cover


def _draw_obstacle(ax: Any, shape: Any, near: np.ndarray, half: float) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from dq_taskspace.geometry.shapes import Ball, Capsule

    red = (0.85, 0.25, 0.2)
    if isinstance(shape, Ball):
        ax.plot_surface(*_sphere_mesh(np.asarray(shape.center, float), shape.radius),
                        color=red, alpha=0.35, linewidth=0)  # fmt: skip
        return
    if isinstance(shape, Capsule):
        a, b = np.asarray(shape.a, float), np.asarray(shape.b, float)
        for p in (a, b):
            ax.plot_surface(*_sphere_mesh(p, shape.radius), color=red, alpha=0.35, linewidth=0)
        ax.plot(*np.array([a, b]).T, color=red, lw=max(2.0, 400 * shape.radius), alpha=0.35)
        return
    faces = _obstacle_faces(shape, near, half)
    ax.add_collection3d(Poly3DCollection(faces, facecolor=red, alpha=0.22,
                                         edgecolor=(0.6, 0.1, 0.1), linewidth=0.5))  # fmt: skip


def _hull_faces(arm: Any, data: Any) -> list[list[np.ndarray]]:
    """Per body, its hull's triangles in the base frame (after forward kinematics)."""
    out = []
    for b in arm.bodies:
        T = data.oMi[b.joint]
        P = b.points @ T.rotation.T + T.translation
        out.append([P[tri] for tri in b.triangles])
    return out


def write_picture(robot: Any, t: Any, q: Any, path: str | os.PathLike[str], *,
                  obstacles: Sequence[Any] = (), segment_ends: Sequence[float] = (),
                  hulls: bool = False, title: str = "") -> list[Approach]:  # fmt: skip
    """Write the static picture of a run (log times ``t`` [s], joint positions ``q`` (N, nq)
    [rad]) to ``path`` (``.png``; module docstring); returns the closest approaches drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import pinocchio as pin
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from dq_taskspace.robot.geometry import ArmGeometry
    from dq_taskspace.viz.video import arm_axes, arm_points

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise InvalidInput(f"--picture: {str(path)!r} must end in .png", name="--picture",
                           value=str(path))  # fmt: skip
    t, q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
    meshes = robot.collision_model.ngeoms > 0  # else the sphere fallback: no hulls to draw
    approaches = closest_approaches(robot, obstacles, t, q) if obstacles and meshes else []
    ends = sorted({int(np.clip(np.searchsorted(t, s - 1e-9), 0, len(t) - 1)) for s in segment_ends})
    ends = [r for r in ends if r not in {a.row for a in approaches}]
    ee = arm_points(robot, q[:: max(1, len(q) // 1500)])[:, -1]
    poses = arm_points(robot, q[[*ends, *(a.row for a in approaches), 0]])
    azim = -60.0
    side = [a for a in approaches if math.hypot(a.normal[0], a.normal[1]) > 0.5]
    if side:  # look along the surface of the closest side approach, so its gap shows
        n = min(side, key=lambda a: a.distance_m).normal
        azim = math.degrees(math.atan2(n[1], n[0])) - 75.0
    fig = Figure(figsize=(6.4, 5.2), dpi=110)
    ax, centre, half = arm_axes(fig, [poses, ee], min_half=0.15, pad=1.05, elev=18, azim=azim)
    for ob in obstacles:
        _draw_obstacle(ax, ob.shape, centre, half)
    ax.plot(*ee.T, color="tab:blue", lw=2, label="end-effector path")
    arm = ArmGeometry(robot) if meshes and (hulls or approaches) else None
    model, data = robot.model, robot.model.createData()

    def draw(row: int, color: Any, alpha: float, lw: float, hot: str | None = None,
             whole: bool = False) -> None:  # fmt: skip
        """The arm at log row ``row``: its polyline, the closest link ``hot``'s hull (orange,
        edged red) and, when ``whole``, every other body's hull (blue)."""
        pts = arm_points(robot, q[[row]])[0]
        ax.plot(*pts.T, "-o", color=color, lw=lw, ms=lw + 1, alpha=alpha)
        if arm is None or hot is None:
            return
        pin.forwardKinematics(model, data, q[row])
        for b, faces in zip(arm.bodies, _hull_faces(arm, data), strict=True):
            if not whole and b.name != hot:
                continue
            edge = (0.8, 0.1, 0.1) if b.name == hot else "none"
            face = (0.95, 0.55, 0.1) if b.name == hot else (0.35, 0.5, 0.75)
            ax.add_collection3d(Poly3DCollection(faces, facecolor=face, alpha=0.35,
                                                 edgecolor=edge, linewidth=0.2))  # fmt: skip

    for r in ends:
        draw(r, "0.6", 0.5, 1.5)
    if ends:
        tips = arm_points(robot, q[ends])[:, -1]
        ax.scatter(*tips.T, color="k", s=14, label="segment ends (arm ghosted)")
    lines = []
    nearest = min(approaches, key=lambda a: a.distance_m, default=None)
    for a in approaches:
        draw(a.row, "0.1", 1.0, 2.5, hot=a.link, whole=hulls and a is nearest)
        lines.append(f"closest to {a.obstacle}: {a.link}, {a.distance_m * 1e3:.1f} mm, "
                     f"t = {a.t_s:.2f} s")  # fmt: skip
    if lines:
        fig.text(0.02, 0.02, "\n".join(lines), fontsize=7, va="bottom")
    ax.legend(loc="upper left", fontsize=7, frameon=False)
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    tmp = path.with_name(f".{path.stem}.partial-{os.getpid()}{path.suffix}")
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return approaches
