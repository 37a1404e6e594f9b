"""Volume swept by the end-effector geometry along a pose trajectory (voxel occupancy).

The paper's case for the dual-quaternion law on manipulators is a smaller swept volume (its §4,
after Abrams & Allen 1995). This module measures it.

Frames and conventions: every geometry is given in the **end-effector (EE) frame**; a pose
``x`` (unit dual quaternion, DESIGN.md §3) maps EE-frame points to base-frame points,
``p_base = R p_ee + t``. Lengths in metres, volumes in m³.

Method (issue 6):

1. *Samples.* The solid is sampled in the EE frame, interior and surface, on a grid of spacing
   ``h = voxel / 2``. The samples come from the solid **eroded** by ``e`` (an inward offset of
   its surface; see below).
2. *Gap rule.* Between consecutive poses ``x_i, x_{i+1}`` the motion is taken as the ScLERP
   screw ``x_i ∘ exp(s ξ_i)``, ``ξ_i = log_screw(x_i* x_{i+1}) = [ω, v]``. A body point ``p``
   then travels the arc length ``|ω × p + v| ≤ |ω| r + |v|`` (r = largest |p| of the samples).
   Where that bound exceeds ``voxel / 2``, ScLERP poses are inserted so that no sample moves more
   than half a voxel between two poses. Conversely, runs of poses whose accumulated bound stays
   under half a voxel are thinned to their end points (every sample stays within half a voxel
   of a kept position), so the result does not depend on the sampling rate once the gap rule
   holds and a 1 kHz log costs no more than a 100 Hz one.
3. *Occupancy.* Every sample is transformed by every kept pose (batched); a voxel is occupied
   when a transformed sample lies within ``ρ = voxel / 2`` of its **centre** (so each sample marks
   at most one voxel). The volume is the number of occupied voxels × voxel³. The marking runs
   in double precision, compiled (``native/src/analysis/sweep.cpp``,
   ``dq_taskspace.native._sweep``) when built, else in numpy (:func:`_mark_python`, the
   reference): the same IEEE operations in the same order, so the same voxels either way.

Why the erosion: marking "the voxel that contains a sample" dilates the solid by about half a
voxel per face (+15 % for a 10 cm box at 5 mm voxels). Marking voxel centres within ρ of a
sample of the solid eroded by ``e`` instead gives (nearly) the morphological opening of the
solid, which is isotropic: no first-order bias whatever the orientation of the faces. ``e`` is
a little less than ρ (``_EROSION`` = 0.45 voxel) to make up for the finite sample spacing. The
opening would round the convex edges by ρ, and in a sweep the edges trace the outer boundary
(a box turning about its axis sweeps a cylinder through its edges), so the convex edges get
extra samples ``_FEATURE`` = 0.25 voxel inside both faces, spaced voxel/8 along the edge, with a
marking radius that never pokes more than ρ − e out of a face (per-sample radius
``min(ρ, depth + ρ − e)``). The constants were calibrated on the closed-form volumes of
tests/unit/test_swept_volume.py (box along lines, box turned 90°/360°, sphere, torus; random
orientations): errors within ±1 % at 5 mm for generic orientations. Parts thinner than ``2e``
keep their mid-surface.

Voxel (i, j, k) is the cube ``[lo + i v, lo + (i+1) v)``, faces on multiples of the voxel in
the base frame (so runs share one grid). Faces parallel to the grid keep the layer
quantisation of any voxel count (± half a layer per pair of faces), worst when a face lies
exactly on a plane of voxel centres.

Cost: a sample deeper than ``e + ρ + v/2 + h√3/2`` only matters at the first pose (a voxel it
marks later was already marked by a neighbour at the previous pose), so only the shallow
samples are transformed by every kept pose. The samples of a geometry are computed once per
voxel size and cached on the geometry object.

Limits: the occupancy grid is dense (``InvalidInput`` beyond ``max_cells``); meshes must be
closed and consistently oriented (inside tests by ray parity and by the normal of the
nearest surface sample).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from dq_taskspace._checks import positive, real_array, vector3
from dq_taskspace.errors import InvalidInput
from dq_taskspace.geometry.dualquat import (
    DualQuaternion,
    dq_conj,
    dq_from_rt,
    dq_log_screw,
    dq_mul,
    dq_normalize,
    dq_to_matrix,
    dq_transform_points,
    quat_from_matrix,
    sclerp,
)

__all__ = [
    "KERNELS",
    "Box",
    "Compound",
    "Mesh",
    "Sphere",
    "SweptVolume",
    "as_pose_array",
    "benchmark",
    "benchmark_poses",
    "body_samples",
    "geometry_from_model",
    "geometry_from_robot",
    "swept_volume",
    "with_samples",
]

Array = NDArray[np.float64]

#: grid spacing of the body samples, as a fraction of the voxel (issue 6: at most one half)
_SPACING = 0.5
#: a voxel is occupied when a sample lies within this radius of its centre (fraction of voxel)
_RADIUS = 0.5
#: inward offset of the sampled solid (fraction of the voxel); < _RADIUS to make up for the
#: finite sample spacing (calibrated on the closed-form volumes of tests/unit/test_swept_volume.py)
_EROSION = 0.45
#: edge samples of boxes lie this far (fraction of the voxel) inside both adjacent faces
_FEATURE = 0.25
#: most poses x samples handled in one numpy batch
_BATCH = 1 << 18


def _identity8() -> Array:
    return np.array([1.0, 0, 0, 0, 0, 0, 0, 0])


def _placement(placement: Any) -> Array:
    """A placement given as None, DualQuaternion, (8,) coeffs, 4x4 matrix or pin.SE3 -> (8,)
    unit dual quaternion; anything else (NaN, a batch, another shape or type) raises
    InvalidInput naming it."""
    if placement is None:
        return _identity8()
    if isinstance(placement, DualQuaternion):
        a = np.array(placement.coeffs, dtype=float)
    elif hasattr(placement, "rotation") and hasattr(placement, "translation"):  # pin.SE3
        a = _rt_placement(placement.rotation, placement.translation)
    else:
        a = real_array(placement, "placement", finite=False)
        if a.shape == (4, 4):
            a = _rt_placement(a[:3, :3], a[:3, 3])
        elif a.shape == (8,):
            a = np.array(DualQuaternion(a).normalized().coeffs)
    if a.shape != (8,):
        raise InvalidInput(
            f"placement: expected a DualQuaternion, 8 coefficients, a 4x4 matrix or a pin.SE3, "
            f"got shape {a.shape}",
            name="placement",
            value=placement,
        )
    return a


def _rt_placement(rotation: Any, translation: Any) -> Array:
    """(8,) from a rotation matrix (3, 3) and a translation (3,) [m], both finite."""
    R = real_array(rotation, "placement rotation", (3, 3))
    t = np.array(vector3(translation, "placement translation"))
    return dq_from_rt(quat_from_matrix(R), t)


def _grid(lo: Array, hi: Array, h: float) -> Array:
    """Points of a grid covering [lo, hi] (both ends included) with spacing <= h, (M, 3)."""
    axes = []
    for a, b in zip(lo, hi, strict=True):
        n = max(math.ceil((b - a) / h - 1e-9), 0) + 1
        axes.append(np.linspace(a, b, n) if n > 1 else np.array([(a + b) / 2]))
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([c.ravel() for c in g], axis=-1)


def _fibonacci_sphere(radius: float, spacing: float) -> Array:
    n = max(math.ceil(4.0 * math.pi * radius**2 / spacing**2), 1)
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (1.0 + math.sqrt(5.0)) * i
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, 1.0))
    return radius * np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=-1)


# --------------------------------------------------------------------------------------------
# Geometry parts (each in its own frame, placed in the EE frame by `placement`)
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Box:
    """A solid box of edge lengths ``size = (a, b, c)`` [m], centred on the EE frame origin and
    aligned with its axes, or placed by ``placement`` (T_ee_box: DualQuaternion, 8 coeffs,
    4x4 matrix or pin.SE3)."""

    size: tuple[float, float, float]
    placement: Any = None
    _x: Array = field(init=False, repr=False)
    _cache: dict = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        s = np.array(vector3(self.size, "Box size"))
        if np.any(s <= 0):
            raise InvalidInput(f"Box size: must be positive, got {self.size!r}", name="size")
        object.__setattr__(self, "size", tuple(float(v) for v in s))
        object.__setattr__(self, "_x", _placement(self.placement))

    @property
    def volume(self) -> float:
        """a·b·c [m³]."""
        return float(np.prod(self.size))

    def _reach(self) -> float:
        v = dq_transform_points(self._x, self._local_vertices())
        return float(np.linalg.norm(v, axis=1).max())

    def _box_volume(self) -> float:
        return self.volume

    def _local_samples(self, h: float, e: float) -> tuple[Array, Array]:
        half = np.maximum(np.asarray(self.size) / 2 - e, 0.0)
        g = _grid(-half, half, h)
        return g, np.min(np.asarray(self.size) / 2 - np.abs(g), axis=1)

    def _feature_samples(self, h: float, rho: float) -> Array:
        """Points at distance d = _FEATURE * voxel from the faces along the 12 edges."""
        half = np.asarray(self.size) / 2
        d = _FEATURE / _RADIUS * rho
        out = []
        for axis in range(3):
            o1, o2 = [a for a in range(3) if a != axis]
            n = max(math.ceil(2 * half[axis] / h), 1) + 1
            line = np.linspace(-half[axis], half[axis], n)
            for s1 in (-1.0, 1.0):
                for s2 in (-1.0, 1.0):
                    p = np.zeros((n, 3))
                    p[:, axis] = line
                    p[:, o1] = s1 * max(half[o1] - d, 0.0)
                    p[:, o2] = s2 * max(half[o2] - d, 0.0)
                    p[0, axis] = -max(half[axis] - d, 0.0)
                    p[-1, axis] = max(half[axis] - d, 0.0)
                    if n > 2:
                        p[1:-1, axis] = np.clip(line[1:-1], p[0, axis], p[-1, axis])
                    p[0, [o1, o2]] = [s1 * max(half[o1] - d, 0.0), s2 * max(half[o2] - d, 0.0)]
                    p[-1, [o1, o2]] = p[0, [o1, o2]]
                    out.append(p)
        return np.concatenate(out)

    def _local_vertices(self) -> Array:
        half = np.asarray(self.size) / 2
        corners = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1], indexing="ij")).reshape(3, -1)
        return corners.T * half


@dataclass(frozen=True, eq=False)
class Sphere:
    """A solid ball of radius ``radius`` [m] centred at ``center`` (EE frame, default origin)."""

    radius: float
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    _x: Array = field(init=False, repr=False)
    _cache: dict = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        r = positive(self.radius, "Sphere radius")
        c = np.array(vector3(self.center, "Sphere center"))
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "center", tuple(float(v) for v in c))
        object.__setattr__(self, "_x", dq_from_rt([1.0, 0, 0, 0], c))

    @property
    def volume(self) -> float:
        """4/3 π r³ [m³]."""
        return 4.0 / 3.0 * math.pi * self.radius**3

    def _local_samples(self, h: float, e: float) -> tuple[Array, Array]:
        r = self.radius - e
        if r <= 0:
            return np.zeros((1, 3)), np.array([self.radius])
        g = _grid(np.full(3, -r), np.full(3, r), h)
        g = np.concatenate([g[np.einsum("ij,ij->i", g, g) <= r * r], _fibonacci_sphere(r, h)])
        return g, self.radius - np.linalg.norm(g, axis=1)

    def _feature_samples(self, h: float, rho: float) -> Array:
        return np.zeros((0, 3))

    def _local_vertices(self) -> Array:
        return _fibonacci_sphere(self.radius, self.radius / 4)

    def _reach(self) -> float:
        return float(np.linalg.norm(self.center)) + self.radius

    def _box_volume(self) -> float:
        return (2.0 * self.radius) ** 3


@dataclass(frozen=True, eq=False)
class Mesh:
    """A closed triangle mesh (vertices (V,3) [m] in its own frame, faces (F,3) indices),
    placed in the EE frame by ``placement`` (T_ee_mesh). The solid is its inside (ray
    parity), e.g. a collision mesh of an EE link."""

    vertices: Any
    faces: Any
    placement: Any = None
    name: str = "mesh"
    _x: Array = field(init=False, repr=False)
    _cache: dict = field(init=False, repr=False, default_factory=dict)

    def __post_init__(self) -> None:
        v = np.array(self.vertices, dtype=float)
        f = np.array(self.faces, dtype=np.int64)
        if v.ndim != 2 or v.shape[1] != 3 or len(v) < 4 or not np.all(np.isfinite(v)):
            raise InvalidInput(
                f"Mesh {self.name!r}: vertices must be (V>=4, 3) finite, got shape {v.shape}",
                name="vertices",
            )
        if f.ndim != 2 or f.shape[1] != 3 or len(f) < 4 or f.min() < 0 or f.max() >= len(v):
            raise InvalidInput(
                f"Mesh {self.name!r}: faces must be (F>=4, 3) vertex indices, got shape {f.shape}",
                name="faces",
            )
        v.setflags(write=False)
        f.setflags(write=False)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "faces", f)
        object.__setattr__(self, "_x", _placement(self.placement))

    @property
    def volume(self) -> float:
        """Enclosed volume by the divergence theorem [m³] (absolute value)."""
        t = self.vertices[self.faces]
        return float(abs(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum()) / 6)

    def _normals(self) -> Array:
        """Outward unit normals of the faces, (F, 3)."""
        t = self.vertices[self.faces]
        n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        n /= np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
        return n if self._signed_volume() > 0 else -n

    def _surface(self, spacing: float) -> tuple[Array, Array]:
        """About one point per spacing² of area on each face (low-discrepancy barycentric
        points, at least one per face) and the outward normal there."""
        t = self.vertices[self.faces]
        area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
        count = np.maximum(np.ceil(area / spacing**2).astype(np.int64), 1)
        face = np.repeat(np.arange(len(t)), count)
        j = np.arange(len(face)) - np.repeat(np.cumsum(count) - count, count) + 0.5
        g = 1.32471795724474602596  # plastic number: the R2 sequence
        u, w = (j / g) % 1.0, (j / g**2) % 1.0
        fold = u + w > 1.0
        u, w = np.where(fold, 1.0 - u, u), np.where(fold, 1.0 - w, w)
        tf = t[face]
        pts = tf[:, 0] + u[:, None] * (tf[:, 1] - tf[:, 0]) + w[:, None] * (tf[:, 2] - tf[:, 0])
        return pts, self._normals()[face]

    def _inside_grid(self, lo: Array, hi: Array, h: float) -> tuple[Array, Array]:
        """Grid points (spacing <= h over [lo, hi]) inside the mesh, by ray parity along z,
        and a lower bound of their depth [m] (from the grid's distance transform)."""
        axes = [
            np.linspace(a, b, max(math.ceil((b - a) / h - 1e-9), 0) + 1)
            for a, b in zip(lo, hi, strict=True)
        ]
        X, Y = np.meshgrid(axes[0], axes[1], indexing="ij")
        cx, cy = X.ravel(), Y.ravel()
        z = axes[2]
        t = self.vertices[self.faces]
        hits_c, hits_z = [], []
        for tri in t:
            x0, y0 = tri[:, 0], tri[:, 1]
            m = (cx >= x0.min()) & (cx <= x0.max()) & (cy >= y0.min()) & (cy <= y0.max())
            if not np.any(m):
                continue
            idx = np.flatnonzero(m)
            d = (y0[1] - y0[2]) * (x0[0] - x0[2]) + (x0[2] - x0[1]) * (y0[0] - y0[2])
            if abs(d) < 1e-18:
                continue
            l1 = ((y0[1] - y0[2]) * (cx[idx] - x0[2]) + (x0[2] - x0[1]) * (cy[idx] - y0[2])) / d
            l2 = ((y0[2] - y0[0]) * (cx[idx] - x0[2]) + (x0[0] - x0[2]) * (cy[idx] - y0[2])) / d
            l3 = 1.0 - l1 - l2
            ok = (l1 >= 0) & (l2 >= 0) & (l3 > 0)
            hits_c.append(idx[ok])
            hits_z.append(l1[ok] * tri[0, 2] + l2[ok] * tri[1, 2] + l3[ok] * tri[2, 2])
        ncol, nz = len(cx), len(z)
        if not hits_c:
            return np.zeros((0, 3)), np.zeros(0)
        c = np.concatenate(hits_c)
        k = np.searchsorted(z, np.concatenate(hits_z))  # crossings below z[k'] for k' >= k
        below = np.bincount(c * (nz + 1) + k, minlength=ncol * (nz + 1)).reshape(ncol, nz + 1)
        inside = (np.cumsum(below, axis=1)[:, :nz] % 2) == 1
        from scipy.ndimage import distance_transform_edt

        # depth lower bound in grid steps (distance to the nearest outside grid point, minus 1)
        edt = distance_transform_edt(np.pad(inside.reshape(len(axes[0]), len(axes[1]), nz), 1))
        ic, iz = np.nonzero(inside)
        coarse = (edt[1:-1, 1:-1, 1:-1].reshape(ncol, nz)[ic, iz] - 1.0) * h
        return np.stack([cx[ic], cy[ic], z[iz]], axis=-1), coarse

    def _signed_depth(self, points: Array, spacing: float, bound: float) -> Array:
        """Depth of points below the surface (negative outside), from the nearest of dense
        surface samples (spacing `spacing`) and its normal; |depth| capped at `bound`."""
        from scipy.spatial import cKDTree

        key = ("surface-tree", spacing)
        if key not in self._cache:
            dense, nrm = self._surface(spacing)
            self._cache[key] = (dense, nrm, cKDTree(dense))
        dense, nrm, tree = self._cache[key]
        dist, idx = tree.query(points, distance_upper_bound=bound)
        far = ~np.isfinite(dist)
        idx = np.where(far, 0, idx)
        side = np.einsum("ij,ij->i", points - dense[idx], nrm[idx])
        depth = np.where(side <= 0.0, dist, -dist)
        # far points: inside iff ray parity says so (only grid points can be far)
        return np.where(far, bound, depth)

    def _local_samples(self, h: float, e: float) -> tuple[Array, Array]:
        surf, nrm = self._surface(h)
        lo, hi = self.vertices.min(0), self.vertices.max(0)
        if np.all(hi - lo > 2 * e):
            g, coarse = self._inside_grid(lo + e, hi - e, h)
        else:
            g, coarse = np.zeros((0, 3)), np.zeros(0)
        # exact depth (error ~ (h/3)² / e) only where it matters: beyond 4.5h (2.25 voxels) it is
        # only compared with the deep-sample threshold
        far = coarse >= 4.5 * h
        cand = np.concatenate([g[~far], surf - e * nrm])
        depth = np.concatenate([self._signed_depth(cand, h / 3, 4.5 * h), coarse[far]])
        cand = np.concatenate([cand, g[far]])
        keep = depth >= 0.98 * e
        if not np.any(keep):  # thinner than 2e: keep the surface itself
            return surf, np.zeros(len(surf))
        return cand[keep], depth[keep]

    def _feature_samples(self, h: float, rho: float) -> Array:
        """Points along the convex sharp edges (normals > 20° apart), moved inward along the
        bisector until _FEATURE * voxel from both faces (as for the box edges)."""
        d = _FEATURE / _RADIUS * rho
        f = self.faces
        n = self._normals()
        e = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        face_of = np.tile(np.arange(len(f)), 3)
        key = np.sort(e, axis=1)
        order = np.lexsort((key[:, 1], key[:, 0]))
        key, face_of = key[order], face_of[order]
        same = np.all(key[1:] == key[:-1], axis=1)
        i = np.flatnonzero(same)  # pairs (i, i+1) share an edge
        if len(i) == 0:
            return np.zeros((0, 3))
        a, b = key[i, 0], key[i, 1]
        n1, n2 = n[face_of[i]], n[face_of[i + 1]]
        cosang = np.einsum("ij,ij->i", n1, n2)
        # convex when the second face's centroid lies behind the first face's plane
        c2 = self.vertices[f[face_of[i + 1]]].mean(axis=1)
        convex = np.einsum("ij,ij->i", c2 - self.vertices[a], n1) < -1e-12
        sel = convex & (cosang < math.cos(math.radians(20.0)))
        if not np.any(sel):
            return np.zeros((0, 3))
        a, b, n1, n2 = a[sel], b[sel], n1[sel], n2[sel]
        bis = n1 + n2
        half_cos = np.linalg.norm(bis, axis=1) / 2  # cos of half the normals' angle
        bis /= np.maximum(2 * half_cos, 1e-300)[:, None]
        shift = -(d / np.maximum(half_cos, 0.2))[:, None] * bis
        pa, pb = self.vertices[a] + shift, self.vertices[b] + shift
        k = np.maximum(np.ceil(np.linalg.norm(pb - pa, axis=1) / h).astype(int), 1)
        rep = np.repeat(np.arange(len(k)), k + 1)
        s = (np.arange(len(rep)) - np.repeat(np.cumsum(k + 1) - (k + 1), k + 1)) / k[rep]
        pts = pa[rep] + s[:, None] * (pb - pa)[rep]
        return pts[self._signed_depth(pts, rho / 3, 4 * rho) > 0.5 * d]

    def _signed_volume(self) -> float:
        t = self.vertices[self.faces]
        return float(np.einsum("ij,ij->i", t[:, 0], np.cross(t[:, 1], t[:, 2])).sum() / 6)

    def _local_vertices(self) -> Array:
        return self.vertices

    def _reach(self) -> float:
        return float(np.linalg.norm(dq_transform_points(self._x, self.vertices), axis=1).max())

    def _box_volume(self) -> float:
        return float(np.prod(self.vertices.max(0) - self.vertices.min(0)))


Part = Box | Sphere | Mesh


@dataclass(frozen=True, eq=False)
class Compound:
    """The union of several parts (Box, Sphere, Mesh), all in the EE frame."""

    parts: tuple[Part, ...]
    name: str = "compound"

    def __post_init__(self) -> None:
        parts = tuple(self.parts)
        if not parts or not all(isinstance(p, Box | Sphere | Mesh) for p in parts):
            raise InvalidInput(
                f"Compound {self.name!r}: needs one or more Box/Sphere/Mesh "
                f"parts, got {self.parts!r}",
                name="parts",
            )
        object.__setattr__(self, "parts", parts)


def _parts(geometry: Any) -> tuple[Part, ...]:
    if isinstance(geometry, Compound):
        return geometry.parts
    if isinstance(geometry, Box | Sphere | Mesh):
        return (geometry,)
    if (
        isinstance(geometry, Sequence)
        and geometry
        and all(isinstance(p, Box | Sphere | Mesh) for p in geometry)
    ):
        return tuple(geometry)
    raise InvalidInput(
        f"geometry: expected a Box, Sphere, Mesh, Compound or a list of them, got "
        f"{type(geometry).__name__}",
        name="geometry",
        value=geometry,
    )


def body_samples(geometry: Any, voxel: float) -> tuple[Array, Array]:
    """EE-frame samples of the (eroded) solid used for a voxel size, (M, 3) [m], and each
    one's depth below the surface of its part (M,) [m]."""
    h, e, rho = _SPACING * voxel, _EROSION * voxel, _RADIUS * voxel
    pts, depth = [], []
    for p in _parts(geometry):
        key = (voxel, _SPACING, _EROSION, _RADIUS, _FEATURE)
        if key not in p._cache:  # sampling a mesh takes ~0.5 s: once per part and voxel
            g, d = p._local_samples(h, e)
            f = p._feature_samples(voxel / 8, rho)  # fine along the edges: they set the reach
            pp = dq_transform_points(p._x, np.concatenate([g, f]))
            dd = np.concatenate([d, np.full(len(f), _FEATURE * voxel)])
            pp.setflags(write=False)
            dd.setflags(write=False)
            p._cache[key] = (pp, dd)
        pts.append(p._cache[key][0])
        depth.append(p._cache[key][1])
    return np.concatenate(pts), np.concatenate(depth)


def with_samples(geometry: Any, voxel: float) -> Compound:
    """``geometry`` as a Compound of copies of its parts that hold their body samples for
    ``voxel`` (computed here once, :func:`body_samples`) and nothing else of their caches: what
    a worker process needs for :func:`swept_volume` at that voxel, small to pickle (the
    samples, not the meshes' search trees). The same samples, so the same volumes."""
    body_samples(geometry, voxel)
    key = (float(voxel), _SPACING, _EROSION, _RADIUS, _FEATURE)
    parts = []
    for p in _parts(geometry):
        c = copy.copy(p)
        object.__setattr__(c, "_cache", {key: p._cache[key]})
        parts.append(c)
    name = geometry.name if isinstance(geometry, Compound) else "compound"
    return Compound(tuple(parts), name=name)


def geometry_from_model(
    model: Any, collision_model: Any, frame_id: int, geometry_names: Sequence[str]
) -> Compound:
    """The EE geometry from Pinocchio objects: the named collision geometries (coal Box,
    Sphere, or BVH/convex meshes), expressed in the frame ``frame_id`` of ``model``.

    The geometries must hang from the frame's parent joint (they move rigidly with the EE).
    """
    import coal

    frame = model.frames[int(frame_id)]
    parts: list[Part] = []
    for name in geometry_names:
        if not collision_model.existGeometryName(name):
            raise InvalidInput(f"geometry_names: no collision geometry {name!r}", name=name)
        g = collision_model.geometryObjects[collision_model.getGeometryId(name)]
        if g.parentJoint != frame.parentJoint:
            raise InvalidInput(
                f"geometry_names: {name!r} does not move with frame {frame.name!r}", name=name
            )
        T = frame.placement.inverse() * g.placement  # T_ee_geom
        geo = g.geometry
        scale = np.asarray(g.meshScale, dtype=float)
        if isinstance(geo, coal.Box):
            parts.append(Box(tuple(2.0 * np.asarray(geo.halfSide)), T))
        elif isinstance(geo, coal.Sphere):
            parts.append(Sphere(geo.radius, tuple(T.translation)))
        elif hasattr(geo, "num_vertices") and hasattr(geo, "tri_indices"):
            V = np.asarray(geo.vertices(), dtype=float).reshape(-1, 3) * scale
            tri = [geo.tri_indices(i) for i in range(geo.num_tris)]
            F = np.array([[t[0], t[1], t[2]] for t in tri], dtype=np.int64)
            parts.append(Mesh(V, F, T, name=name))
        elif isinstance(geo, coal.ConvexBase):
            V = np.array([np.asarray(geo.points(i)) for i in range(geo.num_points)]) * scale
            from scipy.spatial import ConvexHull

            parts.append(Mesh(V, ConvexHull(V).simplices, T, name=name))
        else:
            raise InvalidInput(
                f"geometry_names: {name!r} has unsupported geometry type {type(geo).__name__}",
                name=name,
            )
    return Compound(tuple(parts), name="+".join(geometry_names))


def geometry_from_robot(robot: Any) -> Compound:
    """The EE geometry a robot's TOML describes (``[ee_geometry]``: collision names and/or a
    box of ``box`` size centred at ``box_offset`` in the EE frame)."""
    spec = robot.config.ee_geometry
    parts: list[Part] = []
    if spec.collision:
        parts.extend(
            geometry_from_model(
                robot.model, robot.collision_model, robot.frame_id, spec.collision
            ).parts
        )
    if spec.box is not None:
        parts.append(Box(tuple(spec.box), dq_from_rt([1.0, 0, 0, 0], spec.box_offset)))
    return Compound(tuple(parts), name=f"{robot.config.name} end effector")


# --------------------------------------------------------------------------------------------
# Poses and the gap rule
# --------------------------------------------------------------------------------------------


def as_pose_array(poses: Any) -> Array:
    """Poses (sequence of DualQuaternion, DualQuaternion batch, or (N, 8) array) -> (N, 8)
    unit dual quaternions (normalised). Raises InvalidInput naming the problem."""
    if isinstance(poses, DualQuaternion):
        a = np.array(poses.coeffs, dtype=float).reshape(-1, 8)
    elif isinstance(poses, Sequence) and poses and isinstance(poses[0], DualQuaternion):
        a = np.stack([np.asarray(p.coeffs, dtype=float) for p in poses])
    else:
        try:
            a = np.array(poses, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInput(
                f"poses: not numeric: {type(poses).__name__}", name="poses"
            ) from None
    if a.ndim == 1 and a.shape == (8,):
        a = a[None]
    if a.ndim != 2 or a.shape[1] != 8 or len(a) == 0:
        raise InvalidInput(f"poses: expected shape (N>=1, 8), got {a.shape}", name="poses")
    if not np.all(np.isfinite(a)):
        raise InvalidInput("poses: contain NaN or inf", name="poses")
    if np.any(np.linalg.norm(a[:, :4], axis=1) < 1e-9):
        raise InvalidInput("poses: a real part is zero", name="poses")
    return dq_normalize(a)


#: most ScLERP poses :func:`swept_volume` inserts (each a few hundred bytes of temporaries)
MAX_KEYFRAMES = 2_000_000


def _keyframes(x: Array, radius: float, step: float) -> Array:
    """Poses such that between consecutive ones no body point within `radius` of the EE origin
    moves more than `step` along the ScLERP screw: ScLERP poses inserted in long steps, runs
    of short steps thinned to their ends. x (N, 8) -> (K, 8). InvalidInput (before any
    allocation beyond the input's size) when more than :data:`MAX_KEYFRAMES` would be
    inserted."""
    if len(x) == 1:
        return x
    xi = dq_log_screw(dq_mul(dq_conj(x[:-1]), x[1:]))  # (N-1, 6) body twist x time
    arc = np.linalg.norm(xi[:, :3], axis=1) * radius + np.linalg.norm(xi[:, 3:], axis=1)
    n_float = np.maximum(np.ceil(arc / step - 1e-9), 1.0)
    if float(n_float.sum()) > MAX_KEYFRAMES:
        raise InvalidInput(
            f"poses: the path is {float(arc.sum()):.4g} m of body-point motion long, about "
            f"{float(n_float.sum()):.3g} poses at {step:g} m apart (more than {MAX_KEYFRAMES}); "
            "use a larger voxel or fewer, closer poses",
            name="poses",
        )
    n = n_float.astype(np.int64)
    if np.any(n > 1):  # insert ScLERP poses: step i becomes n_i sub-steps
        rep = np.repeat(np.arange(len(n)), n)
        s = (np.arange(len(rep)) - np.repeat(np.cumsum(n) - n, n)) / n[rep]
        x = np.concatenate([sclerp(x[:-1][rep], x[1:][rep], s), x[-1:]])
        arc = np.repeat(arc / n, n)
    cum = np.concatenate([[0.0], np.cumsum(arc)])
    keep = [0]
    i, last = 0, len(cum) - 1
    while i < last:
        j = int(np.searchsorted(cum, cum[i] + step * (1 + 1e-9), side="right")) - 1
        i = max(j, i + 1)
        keep.append(i)
    return x[np.asarray(keep)]


# --------------------------------------------------------------------------------------------
# The swept volume
# --------------------------------------------------------------------------------------------


class SweptVolume(NamedTuple):
    """Result of :func:`swept_volume`.

    Fields:
        volume_m3: occupied voxels × voxel³ [m³].
        occupancy: (nx, ny, nz) bool, read-only; voxel (i, j, k) has its centre at
            ``origin + voxel * (i, j, k)`` in the base frame.
        origin: (3,) base-frame centre of voxel (0, 0, 0) [m].
        voxel: voxel edge [m].
        n_poses: poses given.  n_keyframes: poses used after the gap rule.
        n_samples: body samples of the solid.
    """

    volume_m3: float
    occupancy: NDArray[np.bool_]
    origin: Array
    voxel: float
    n_poses: int
    n_keyframes: int
    n_samples: int

    @property
    def n_voxels(self) -> int:
        """Number of occupied voxels."""
        return int(np.count_nonzero(self.occupancy))

    def mesh(self) -> tuple[Array, NDArray[np.int64]]:
        """The surface of the occupied voxels by marching cubes (scikit-image), for display:
        vertices (V, 3) in the base frame [m] and triangle faces (F, 3) (outward normals)."""
        from skimage.measure import marching_cubes

        if self.n_voxels == 0:
            return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
        grid = np.pad(self.occupancy, 1).astype(np.float32)
        verts, faces, _, _ = marching_cubes(grid, level=0.5, spacing=(self.voxel,) * 3)
        verts = verts - self.voxel + self.origin
        # skimage orients faces for "descending" gradients; flip to outward for the solid
        return verts.astype(float), faces[:, ::-1].astype(np.int64)


#: the kernels of the voxel marking (:func:`swept_volume`'s ``kernel``)
KERNELS: tuple[str, ...] = ("native", "python")


def _mark_python(
    occ: NDArray[np.bool_],
    R: Array,
    t: Array,
    S: Array,
    r2: Array,
    strides: NDArray[np.int64],
) -> int:
    """occ[flat index of the voxel centre nearest u = R_k S_m + t_k] = True where that centre
    is within sqrt(r2_m) (voxel units) of u; batched over poses k and samples m. The reference
    of the native kernel (``native/src/analysis/sweep.cpp``): IEEE double operations in a fixed
    order, ``u_i = ((R_i0 s_0 + R_i1 s_1) + R_i2 s_2) + t_i``, ``c = rint(u)``, ``f = u − c``,
    ``|f|² = (f_0² + f_1²) + f_2²``, flat index ``(c_0 st_0 + c_1 st_1) + c_2``: both mark the
    same voxels bit for bit. Returns the number of marking (pose, sample) pairs."""
    st = strides.astype(np.float64)
    chunk = max(1, _BATCH // len(S))
    s0, s1, s2 = (np.ascontiguousarray(S[:, i]) for i in range(3))
    hits = 0
    for k in range(0, len(R), chunk):
        Rk, tk = R[k : k + chunk], t[k : k + chunk]
        d2 = None
        flat = None
        for i in range(3):
            u = Rk[:, i, 0, None] * s0  # (K, M)
            u += Rk[:, i, 1, None] * s1
            u += Rk[:, i, 2, None] * s2
            u += tk[:, i, None]
            c = np.rint(u)
            u -= c
            u *= u
            if d2 is None:
                d2, flat = u, c * st[0]
            else:
                d2 += u
                if i == 1:
                    flat += c * st[1]
                else:
                    flat += c
        m = d2 <= r2  # (K, M) against (M,)
        hits += int(np.count_nonzero(m))
        occ[flat[m].astype(np.int64)] = True
    return hits


def _mark(kernel: str, occ: NDArray[np.bool_], *args: Any) -> int:
    """:func:`_mark_python` ``(occ, R, t, S, r2, strides)``, or the same marking compiled
    (``kernel == "native"``)."""
    if kernel == "native":
        return int(_native_sweep().mark(occ.view(np.uint8), *args))
    return _mark_python(occ, *args)


def _native_sweep() -> Any:
    """The compiled marking kernel ``dq_taskspace.native._sweep``, or None when not built."""
    import importlib

    try:
        return importlib.import_module("dq_taskspace.native._sweep")
    except ImportError:
        return None


def _kernel(kernel: str | None) -> str:
    """The marking kernel to use: ``native`` by default when built, else ``python``."""
    if kernel is None:
        return "native" if _native_sweep() is not None else "python"
    if kernel not in KERNELS:
        raise InvalidInput(f"kernel: expected one of {', '.join(KERNELS)} or None, got "
                           f"{kernel!r}", name="kernel", value=kernel)  # fmt: skip
    if kernel == "native" and _native_sweep() is None:
        raise InvalidInput("kernel: the native marking kernel (dq_taskspace.native._sweep) is "
                           "not built", name="kernel", value=kernel)  # fmt: skip
    return kernel


def swept_volume(
    geometry: Any,
    poses: Any,
    voxel: float = 0.005,
    *,
    max_cells: int = 200_000_000,
    kernel: str | None = None,
) -> SweptVolume:
    """Volume swept by ``geometry`` (EE frame) along ``poses`` (base frame), by voxel occupancy.

    Args:
        geometry: Box, Sphere, Mesh, Compound (or list of parts), in the EE frame.
        poses: sequence of DualQuaternion, a DualQuaternion batch, or (N, 8) coefficients
            (T_base_ee). Consecutive poses are joined by ScLERP (module doc: gap rule).
        voxel: voxel edge [m] (default 5 mm).
        max_cells: largest dense grid allowed (InvalidInput beyond).
        kernel: the voxel marking: ``native`` (compiled, ``native/src/analysis/sweep.cpp``),
            ``python`` (numpy, the reference) or None (native when built); the same voxels
            either way.
    """
    voxel = positive(voxel, "voxel")  # [m]
    x = as_pose_array(poses)
    parts = _parts(geometry)
    kernel = _kernel(kernel)
    n_est = sum(p._box_volume() for p in parts) / (_SPACING * voxel) ** 3
    if n_est > max_cells / 10:
        raise InvalidInput(
            f"voxel: {voxel!r} m is too small for this geometry (about {n_est:.3g} samples)",
            name="voxel",
            value=voxel,
        )
    reach = max(p._reach() for p in parts)  # bounds |p| over the solid, EE frame
    # the grid spans at least the poses' translations: refused here, in floating point,
    # before the gap rule inserts poses along a path kilometres long (or 1e15 m: the integer
    # cell count below would overflow)
    t_poses = dq_to_matrix(x)[:, :3, 3]
    span = t_poses.max(0) - t_poses.min(0) + 2 * (reach + voxel)
    if not np.all(np.isfinite(span)) or float(np.prod(span / voxel)) > max_cells:
        raise InvalidInput(
            f"poses: they span {np.array2string(span, precision=4)} m with the geometry, at "
            f"least {float(np.prod(span / voxel)):.3g} cells of {voxel!r} m "
            f"(max_cells={max_cells}); use a larger voxel or poses closer together",
            name="poses",
        )
    keys = _keyframes(x, reach, 0.5 * voxel)

    # grid bounds from the kept translations and the samples' reach
    M = dq_to_matrix(keys)
    R, t = M[:, :3, :3], M[:, :3, 3]
    # voxel (i, j, k) is the cube [lo + i v, lo + (i+1) v) (faces on multiples of v in the base
    # frame, so runs share one grid); its centre is lo + (i + ½) v
    lo = np.floor((t.min(0) - reach - voxel) / voxel) * voxel
    hi = np.ceil((t.max(0) + reach + voxel) / voxel) * voxel
    shape = tuple(int(v) for v in np.round((hi - lo) / voxel).astype(np.int64))
    ncell = int(np.prod(shape, dtype=np.int64))
    if ncell > max_cells:
        raise InvalidInput(
            f"voxel: {voxel!r} m gives a grid of {ncell} cells over {np.round(hi - lo, 3)} m "
            f"(max_cells={max_cells}); use a larger voxel",
            name="voxel",
            value=voxel,
        )
    samples, depth = body_samples(geometry, voxel)
    occ = np.zeros(ncell, dtype=bool)
    strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)

    # scaled, shifted coordinates: u = (R p + t - lo) / voxel; voxel centres at integers
    # Deep samples only at the first pose: a voxel centre c that a sample s at depth >
    # e + ρ + δ + σ marks at pose k (|c - x_k s| <= ρ, |x_k s - x_{k-1} s| <= δ = v/2) lies
    # deeper than σ (the samples' covering radius) in the eroded solid at pose k-1, so some
    # sample marks it there too; by induction it is marked at pose 0 or by a shallow sample.
    deep = depth > (_EROSION + _RADIUS + 0.5 + _SPACING * math.sqrt(3) / 2) * voxel * 1.05
    S_all = samples / voxel  # (M, 3) in voxel units
    S_shallow = np.ascontiguousarray(S_all[~deep])
    # marking radius: ρ, or less for samples shallower than e (edges), so that no sample's
    # ball pokes more than ρ - e out of the solid
    rad = np.minimum(_RADIUS, depth / voxel + (_RADIUS - _EROSION))
    r2_all = rad * rad
    r2_shallow = np.ascontiguousarray(r2_all[~deep])
    Rs = np.ascontiguousarray(R)
    ts = (t - lo) / voxel - 0.5  # voxel centres at integer coordinates
    _mark(kernel, occ, Rs[:1], ts[:1], S_all, r2_all, strides)
    if len(keys) > 1 and len(S_shallow):
        _mark(kernel, occ, Rs[1:], ts[1:], S_shallow, r2_shallow, strides)
    grid = occ.reshape(shape)
    grid.setflags(write=False)
    origin = lo + 0.5 * voxel
    origin.setflags(write=False)
    return SweptVolume(
        volume_m3=float(np.count_nonzero(occ)) * voxel**3,
        occupancy=grid,
        origin=origin,
        voxel=voxel,
        n_poses=len(x),
        n_keyframes=len(keys),
        n_samples=len(samples),
    )


# --------------------------------------------------------------------------------------------
# Benchmark (a figure for `dq-taskspace bench`, never asserted in tests)
# --------------------------------------------------------------------------------------------


def benchmark_poses(duration: float = 10.0, rate_hz: float = 1000.0) -> Array:
    """A tracking-like EE trajectory: a 0.1 m circle with period 5 s at 0.5 m height, the
    tool tilting ±0.3 rad; (round(duration·rate)+1, 8) poses."""
    t = np.arange(round(duration * rate_hz) + 1) / rate_hz
    w = 2.0 * math.pi / 5.0
    pos = np.stack([0.4 + 0.1 * np.cos(w * t), 0.1 * np.sin(w * t), 0.5 + 0 * t], axis=-1)
    ang = 0.3 * np.sin(w * t)
    # tool pointing down (180° about x), tilted about the base y axis
    q_down = np.array([0.0, 1.0, 0.0, 0.0])
    q_tilt = np.stack([np.cos(ang / 2), 0 * t, np.sin(ang / 2), 0 * t], axis=-1)
    from dq_taskspace.geometry.dualquat import quat_mul

    return dq_from_rt(quat_mul(q_tilt, q_down), pos)


def benchmark(
    geometry: Any = None,
    *,
    duration: float = 10.0,
    rate_hz: float = 1000.0,
    voxel: float = 0.005,
    repeats: int = 3,
) -> dict[str, float]:
    """Time :func:`swept_volume` on :func:`benchmark_poses` (default geometry: the Panda
    hand and fingers if the robot loads, else a 0.2 x 0.06 x 0.1 m box). Returns seconds (best
    and median of ``repeats``, with the geometry's samples cached; the one-off sampling time
    separately), the volume and the counts."""
    if geometry is None:
        try:
            from dq_taskspace.robot.model import load_robot

            geometry = geometry_from_robot(load_robot("panda"))
        except Exception:  # the robot module is optional for this figure
            geometry = Box((0.06, 0.2, 0.1))
    poses = benchmark_poses(duration, rate_hz)
    t0 = time.perf_counter()
    body_samples(geometry, voxel)  # sampled once per geometry and voxel (cached)
    t_samples = time.perf_counter() - t0
    swept_volume(geometry, poses[:10], voxel)  # warm-up
    times = []
    res = None
    for _ in range(max(1, int(repeats))):
        t0 = time.perf_counter()
        res = swept_volume(geometry, poses, voxel)
        times.append(time.perf_counter() - t0)
    assert res is not None
    return {
        "seconds_sampling_once": float(t_samples),
        "seconds_best": float(min(times)),
        "seconds_median": float(np.median(times)),
        "volume_m3": res.volume_m3,
        "n_poses": res.n_poses,
        "n_keyframes": res.n_keyframes,
        "n_samples": res.n_samples,
        "voxel_m": voxel,
    }
