"""Obstacle shapes and the signed distance of a sphere to them (base frame, metres).

Each shape answers, for a sphere of centre ``p`` (3,) and radius ``r`` [m], the signed
distance ``d(p) = dist(p, shape) − r`` (positive outside, negative inside: penetration depth),
its gradient ``n = ∂d/∂p`` (a unit vector pointing away from the shape, the direction in which
the sphere gets free fastest) and its Hessian ``H = ∂²d/∂p²`` (3, 3), so that along a motion
``p(t)``::

    ḋ = nᵀ ṗ,        d̈ = nᵀ p̈ + ṗᵀ H ṗ

which is what the obstacle constraint of the torque QP needs
(:mod:`dq_taskspace.qp.constraints.obstacles`).

Shapes (all fixed in the base frame):

* :class:`Plane` — a point on it and the normal toward the free side: ``d = n·(p − p₀) − r``,
  ``H = 0``; the whole half-space behind the plane is the obstacle (a table top).
* :class:`Ball` — centre ``c``, radius ``R``: ``d = ‖p − c‖ − R − r``, ``n = (p − c)/‖p − c‖``,
  ``H = (I − n nᵀ)/‖p − c‖``.
* :class:`Box` — axis-aligned (base frame), centre and full size: the exact Euclidean signed
  distance of a box. Outside, ``d = ‖e‖ − r`` with ``e`` the vector from the nearest point of
  the box (on a face, an edge or a corner) and ``H = (I − n nᵀ)/‖e‖`` restricted to the axes in
  which the point is beyond the box (0 on a face region); inside, ``d = −(distance to the
  nearest face) − r``, ``n`` that face's outward normal and ``H = 0``.

Gradients are one-sided where the distance is not differentiable (a sphere centre exactly at a
ball's centre: ``n = +z`` by convention; inside a box equidistant from two faces: the first).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from dq_taskspace._checks import positive, vector3
from dq_taskspace.errors import InvalidInput

__all__ = ["SHAPES", "Ball", "Box", "Distance", "Plane", "Shape", "make_shape"]


class Distance(NamedTuple):
    """Signed distance of a sphere to a shape, with its first and second derivatives."""

    d: float
    """Signed distance [m] (surface to surface; < 0: penetration)."""
    n: np.ndarray
    """(3,) ``∂d/∂p``, unit, base frame, pointing away from the shape."""
    H: np.ndarray
    """(3, 3) ``∂²d/∂p²`` [1/m], symmetric positive semidefinite outside the shape."""


def _vec3(value: Any, name: str) -> np.ndarray:
    a = np.array(vector3(value, name))
    a.setflags(write=False)
    return a


_ZERO33 = np.zeros((3, 3))
_ZERO33.setflags(write=False)


class Shape:
    """Base of the obstacle shapes: :meth:`distance` of a sphere, :meth:`contains` a point."""

    kind: str = ""

    def distance(self, p: np.ndarray, r: float = 0.0) -> Distance:  # pragma: no cover
        """Signed distance of the sphere (centre ``p`` (3,) [m], radius ``r`` [m])."""
        raise NotImplementedError

    def contains(self, p: np.ndarray) -> bool:
        """Whether the point ``p`` (3,) lies inside the shape (signed distance < 0)."""
        return self.distance(np.asarray(p, dtype=float), 0.0).d < 0.0


@dataclass(frozen=True, eq=False)
class Plane(Shape):
    """The half-space behind a plane: ``point`` on it, ``normal`` (normalised here) toward the
    free side."""

    point: np.ndarray
    normal: np.ndarray
    kind = "plane"

    def __init__(self, point: Any, normal: Any) -> None:
        p = _vec3(point, "point")
        n = np.array(_vec3(normal, "normal"))
        nn = float(np.linalg.norm(n))
        if nn < 1e-9:
            raise InvalidInput(f"normal: must not be zero, got {normal!r}", name="normal",
                               value=normal)  # fmt: skip
        n /= nn
        n.setflags(write=False)
        object.__setattr__(self, "point", p)
        object.__setattr__(self, "normal", n)

    def distance(self, p: np.ndarray, r: float = 0.0) -> Distance:
        n = self.normal
        return Distance(float(n @ (p - self.point)) - r, n, _ZERO33)


@dataclass(frozen=True, eq=False)
class Ball(Shape):
    """A solid ball of ``center`` (3,) [m] and ``radius`` [m]."""

    center: np.ndarray
    radius: float
    kind = "sphere"

    def __init__(self, center: Any, radius: Any) -> None:
        object.__setattr__(self, "center", _vec3(center, "center"))
        object.__setattr__(self, "radius", positive(radius, "radius"))

    def distance(self, p: np.ndarray, r: float = 0.0) -> Distance:
        e = p - self.center
        L = math.sqrt(float(e @ e))
        if L < 1e-12:
            return Distance(-self.radius - r, np.array([0.0, 0.0, 1.0]), _ZERO33)
        n = e / L
        return Distance(L - self.radius - r, n, (np.eye(3) - np.outer(n, n)) / L)


@dataclass(frozen=True, eq=False)
class Box(Shape):
    """A solid axis-aligned box (base frame): ``center`` (3,) [m], full ``size`` (3,) [m]."""

    center: np.ndarray
    size: np.ndarray
    kind = "box"

    def __init__(self, center: Any, size: Any) -> None:
        object.__setattr__(self, "center", _vec3(center, "center"))
        s = _vec3(size, "size")
        if np.any(s <= 0):
            raise InvalidInput(f"size: every side must be > 0, got {size!r}", name="size",
                               value=size)  # fmt: skip
        object.__setattr__(self, "size", s)

    def distance(self, p: np.ndarray, r: float = 0.0) -> Distance:
        half = 0.5 * self.size
        rel = p - self.center
        a = np.abs(rel)
        sgn = np.where(rel >= 0.0, 1.0, -1.0)
        out = a - half  # > 0 on the axes where p is beyond the box
        beyond = out > 0.0
        if np.any(beyond):
            e = np.where(beyond, out, 0.0) * sgn
            L = float(np.linalg.norm(e))
            n = e / L
            P = np.diag(beyond.astype(float))  # d depends only on the beyond axes
            H = (P - np.outer(n, n)) / L
            return Distance(L - r, n, H)
        k = int(np.argmax(out))  # nearest face (largest, i.e. least negative, out)
        n = np.zeros(3)
        n[k] = sgn[k]
        return Distance(float(out[k]) - r, n, _ZERO33)


#: Obstacle kinds of the scenario files.
SHAPES: tuple[str, ...] = ("box", "plane", "sphere")


def make_shape(kind: str, **params: Any) -> Shape:
    """A shape of ``kind`` (one of :data:`SHAPES`): ``plane(point, normal)``,
    ``sphere(center, radius)``, ``box(center, size)``."""
    cls = {"plane": Plane, "sphere": Ball, "box": Box}.get(kind)
    if cls is None:
        raise InvalidInput(f"kind: unknown obstacle kind {kind!r}; expected one of "
                           f"{', '.join(SHAPES)}", name="kind", value=kind)  # fmt: skip
    return cls(**params)
