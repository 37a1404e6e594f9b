"""Whole-arm obstacle and self-collision avoidance in the torque QP, from the robot's own
collision geometry (:mod:`dq_taskspace.robot.geometry`: one convex hull per body).

Pairs. Every movable body (not on joint 0) with every obstacle (margin: the obstacle's), and,
when ``self_collision``, every self pair of :class:`~dq_taskspace.robot.geometry.ArmGeometry`
(margin ``self_margin``), ``P`` pairs: the obstacle pairs first (obstacle-major, body-minor),
then the self pairs. Each pair has two rows: row ``k`` on its witness points, row ``P + k`` on
its look-ahead point (below; a zero row with lower bound ``−inf`` when there is none).

Row. coal's distance of the two convex shapes (a body hull at its joint placement; an obstacle
as a coal Halfspace, Sphere, Box, Capsule or the convex hull of a mesh) gives the signed
distance ``d`` [m], the witness points ``p_a`` (body a), ``p_b`` (body b or the obstacle) and the
unit normal ``n`` from a to b. With ``p̈ = J_p q̈ + b_p`` for a point fixed to a body (``J_p``
its point Jacobian, ``b_p`` its classical acceleration at q̈ = 0, base frame; an obstacle's are
zero)::

    ḋ = nᵀ (J_b − J_a) v                      (exact: the witness points slide ⊥ n)
    d̈ = nᵀ (J_b − J_a) q̈ + nᵀ (b_b − b_a) + c

and the second-order vector-field inequality ``d̈ + k_d ḋ + k_p (d − margin) ≥ 0`` becomes

    nᵀ (J_b − J_a) q̈ ≥ −nᵀ (b_b − b_a) − c − k_d ḋ − k_p (d − margin)

The curvature term ``c`` depends on the surfaces at the contact. ``c = 0`` when the witness on
the moving body is a sharp vertex against a static plane or face (exact), and ``c ≥ 0`` for
such a vertex against a curved static obstacle. When the moving surface is flat (a face) the
separating plane turns with it: ``c_F = 2 (ω_F × n)ᵀ (V_b(P) − V_a(P)) + d |ω_F × n|²`` (F the
face's body, P the other witness, V the bodies' velocity fields; exact). A tessellated curved
surface (the arm's rounded links) lies between the two: for a ball of radius ρ turning in place
on a plane the vertex form over-estimates d̈ by ``ρ |ω × n|²`` and the face form under-estimates
it by ``(ρ + d) |ω × n|²``. The row therefore takes ``c = min(0, c_a, c_b)`` (``c_b`` for self
pairs only): never above the smallest of the forms, conservative by at most a few
``|ω| |ṗ_b − ṗ_a|``. The post-run measurement on the raw meshes
(:mod:`dq_taskspace.jobs.clearance`) is what certifies the clearance.

Look-ahead. The closest point of a hull jumps from vertex to vertex as a body turns, and ḋ
with it (a plane against a turning box: the next corner arrives faster than the current one
recedes). So each row's point on a hull is the vertex whose separating-plane distance
``s_v = nᵀ (p_b − v)`` (``nᵀ (w − p_a)`` for a vertex of body b) is smallest ``τ`` ahead at its
current rate, ``s_v + τ ṡ_v`` (``n`` and the other witness held fixed); this is linear in the
vertex, so it is the hull's support point in the direction ``n + τ n × ω`` (``ω`` the body's
angular velocity). ``s_v ≥ d`` with equality at the witness; the witness itself is kept when
no vertex predicts less. That vertex gets the pair's second row, the vector-field inequality
on its ``s``, ``ṡ``, beside the witness row: both must hold. With one row per pair the choice
flips between the two points from step to step when they tie (two faces or an edge in contact:
a link against a finger), each step's row satisfied while the other point is driven in; the
soak's link 5 went 10 mm into the right finger that way, its row active and met at every step
(``tests/unit/test_whole_arm.py``). Two nearly parallel rows (cosine ≥ 0.99: the points close
together, or a body moved by one joint) are one constraint stated twice, degenerate for the
QP (OSQP's answers turned inaccurate on a finger pressed onto a box): then the look-ahead row
alone, as one row per pair did. Only
against flat surfaces (planes, boxes, a mesh's hull, the other body's hull): against a ball or
a capsule a vertex's separating-plane distance is not its distance (the surface curves away;
a hull face tangent to a ball would hand the row to a corner while its middle slides in), so
there the witness stays.

Broad phase: a pair whose bounding spheres are farther apart than its activation distance
(``activation`` for obstacles, ``self_activation`` for self pairs) beyond its margin, or whose
exact distance is, gets a zero row with lower bound ``−inf`` (the QP's pattern stays fixed).

The compiled core has the same rows (``native/src/qp/constraints/whole_arm.cpp``, the kinematics
and coal calls in ``native/src/robot/geometry.cpp``); this class is their Python reference.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, NamedTuple

import coal
import numpy as np
import pinocchio as pin

from dq_taskspace._checks import nonnegative, positive
from dq_taskspace.errors import InvalidInput, NativeUnsupported, require_own_maths
from dq_taskspace.geometry.shapes import Ball, Box, Capsule, Mesh, Plane, Shape
from dq_taskspace.qp.constraints.base import Constraint, ConstraintRows
from dq_taskspace.qp.constraints.obstacles import Obstacle
from dq_taskspace.robot.geometry import ArmGeometry

if TYPE_CHECKING:  # pragma: no cover
    from dq_taskspace.robot.model import Robot, State

__all__ = ["DEFAULT_SELF_MARGIN", "WholeArmAvoidance", "coal_obstacle", "obstacle_config"]

#: Default clearance kept between two bodies of the arm [m].
DEFAULT_SELF_MARGIN = 0.01

#: Ties of the look-ahead vertex choice [m] go to the first candidate (the core does the same).
_TIE = 1e-12

#: Two rows of a pair whose cosine is at least this are one constraint: the look-ahead row is
#: kept alone (the core does the same).
PARALLEL = 0.99

_KIND = {Plane: 0, Ball: 1, Box: 2, Capsule: 3, Mesh: 4}


def _kind(shape: Shape) -> int:
    k = _KIND.get(type(shape))
    if k is None:
        raise InvalidInput(f"obstacle shape {type(shape).__name__} has no coal form",
                           name="obstacles", value=shape)  # fmt: skip
    return k


def obstacle_config(shape: Shape) -> dict[str, Any]:
    """The core's GeomObstacle of ``shape`` (``native/src/robot/geometry.hpp``): ``kind`` 0
    plane (point ``a``, unit normal ``b``), 1 sphere (centre ``a``, ``radius``), 2 box (centre
    ``a``, full size ``b``), 3 capsule (ends ``a``, ``b``, ``radius``), 4 convex (hull
    ``points`` flat, ``triangles`` flat; base frame) [m]."""
    k = _kind(shape)
    z = [0.0, 0.0, 0.0]
    out: dict[str, Any] = {"kind": k, "a": z, "b": z, "radius": 0.0, "points": [],
                           "triangles": []}  # fmt: skip
    if isinstance(shape, Plane):
        out.update(a=list(map(float, shape.point)), b=list(map(float, shape.normal)))
    elif isinstance(shape, Ball):
        out.update(a=list(map(float, shape.center)), radius=float(shape.radius))
    elif isinstance(shape, Box):
        out.update(a=list(map(float, shape.center)), b=list(map(float, shape.size)))
    elif isinstance(shape, Capsule):
        out.update(a=list(map(float, shape.a)), b=list(map(float, shape.b)),
                   radius=float(shape.radius))  # fmt: skip
    else:
        assert isinstance(shape, Mesh)
        out.update(points=shape.points.reshape(-1).tolist(),
                   triangles=shape.triangles.reshape(-1).astype(int).tolist())  # fmt: skip
    return out


def _convex(points: np.ndarray, triangles: np.ndarray) -> coal.Convex:
    """A coal Convex built from vertices and faces, as the core builds it."""
    v = coal.StdVec_Vec3s()
    for p in points:
        v.append(np.asarray(p, float))
    t = coal.StdVec_Triangle()
    for a, b, c in triangles:
        t.append(coal.Triangle(int(a), int(b), int(c)))
    return coal.Convex(v, t)


def coal_obstacle(shape: Shape) -> tuple[coal.CollisionGeometry, coal.Transform3s]:
    """``shape`` as a coal geometry and its placement (base frame), as the core builds it."""
    cfg = obstacle_config(shape)
    a, b = np.array(cfg["a"]), np.array(cfg["b"])
    tf = coal.Transform3s()
    k = cfg["kind"]
    if k == 0:
        return coal.Halfspace(b, float(b @ a)), tf
    if k == 1:
        tf.setTranslation(a)
        return coal.Sphere(cfg["radius"]), tf
    if k == 2:
        tf.setTranslation(a)
        return coal.Box(*b), tf
    if k == 3:
        ab = b - a
        tf.setTranslation(0.5 * (a + b))
        tf.setRotation(pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), ab).matrix())
        return coal.Capsule(cfg["radius"], float(np.linalg.norm(ab))), tf
    assert isinstance(shape, Mesh)
    return _convex(shape.points, shape.triangles), tf


class PairRow(NamedTuple):
    """One row of a pair: ``row · q̈ ≥ −drift − k_d sdot − k_p (s − margin)``."""

    row: np.ndarray
    """(nv,) ``n·(J_b − J_a)`` at the row's points."""
    s: float
    """The row's distance [m] (coal's d at the witness points)."""
    sdot: float
    """Its rate [m/s]."""
    drift: float
    """``n·(b_b − b_a) + c`` [m/s²] (c: the turn term)."""


def _skew(a: np.ndarray) -> np.ndarray:
    """``[a]×`` (3, 3): ``[a]× b = a × b``."""
    x, y, z = float(a[0]), float(a[1]), float(a[2])
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _lower_bound(
    shape: Shape, c: np.ndarray, r: float, ob_sphere: tuple[np.ndarray, float]
) -> float:
    """A lower bound of a body's distance to ``shape`` from its bounding sphere (c, r)."""
    if isinstance(shape, Plane | Ball | Box | Capsule):
        return shape.distance(c, r).d
    oc, orad = ob_sphere
    return float(np.linalg.norm(c - oc)) - orad - r


class WholeArmAvoidance(Constraint):
    """Keeps every movable body of the arm ``margin`` away from every obstacle and, with
    ``self_collision``, ``self_margin`` away from the other bodies (module docstring).

    Args:
        obstacles: :class:`~dq_taskspace.qp.constraints.obstacles.Obstacle` s.
        self_collision: add the self pairs (default True).
        self_margin: clearance between two bodies [m] (default 0.01).
        kp: stiffness of the inequality [1/s²] (default 100). kd: damping [1/s] (default 2 √kp).
        activation: obstacle pairs farther than this beyond their margin are inactive [m].
        self_activation: the same for self pairs [m] (default 0.1).
        lookahead: τ [s] of the row's point choice (module docstring; default 0.1 = 2/k_d at
            the default gains; 0: the witness points).

    Attributes (after :meth:`bind`): ``arm`` (the robot's ArmGeometry), ``pairs`` ((a, b,
    self, margin) per pair; rows ``k`` and ``P + k`` are pair ``k``'s), ``last_distances`` (the
    pairs' distances at the last
    :meth:`compute`; ``inf`` where the broad phase skipped the pair).
    """

    name = "whole_arm"

    def __init__(
        self,
        obstacles: Sequence[Obstacle] = (),
        *,
        self_collision: bool = True,
        self_margin: float = DEFAULT_SELF_MARGIN,
        kp: float = 100.0,
        kd: float | None = None,
        activation: float = 0.3,
        self_activation: float = 0.1,
        lookahead: float = 0.1,
    ) -> None:
        obstacles = tuple(obstacles)
        for i, ob in enumerate(obstacles):
            if not isinstance(ob, Obstacle) or not isinstance(ob.shape, Shape):
                raise InvalidInput(f"obstacles[{i}]: expected an Obstacle, got {ob!r}",
                                   name="obstacles", value=ob)  # fmt: skip
            nonnegative(ob.margin, f"obstacles[{i}].margin")
            _kind(ob.shape)
        if not obstacles and not self_collision:
            raise InvalidInput("obstacles: give at least one, or self_collision=True",
                               name="obstacles", value=obstacles)  # fmt: skip
        self.obstacles = obstacles
        self.self_collision = bool(self_collision)
        self.self_margin = nonnegative(self_margin, "self_margin")
        self.kp = positive(kp, "kp")
        self.kd = 2.0 * math.sqrt(self.kp) if kd is None else nonnegative(kd, "kd")
        self.activation = positive(activation, "activation")
        self.self_activation = positive(self_activation, "self_activation")
        self.lookahead = nonnegative(lookahead, "lookahead")

    def setup(self, robot: Robot, dt: float) -> int:
        arm = ArmGeometry(robot)
        self.arm = arm
        self.model = robot.model.copy()
        self.data = self.model.createData()
        self._zero = np.zeros(self.model.nv)
        pairs: list[tuple[int, int, bool, float]] = [
            (i, j, False, float(ob.margin))
            for j, ob in enumerate(self.obstacles)
            for i in arm.movable
        ]
        if self.self_collision:
            pairs += [(i, j, True, self.self_margin) for i, j in arm.self_pairs]
        if not pairs:
            raise InvalidInput("whole-arm rows: no pair to check", name="obstacles",
                               value=self.obstacles)  # fmt: skip
        self.pairs = tuple(pairs)
        self._hulls = [_convex(b.points, b.triangles) for b in arm.bodies]
        self._obs = [coal_obstacle(ob.shape) for ob in self.obstacles]
        self._ob_sphere = []
        for ob in self.obstacles:
            if isinstance(ob.shape, Mesh):
                c = ob.shape.points.sum(axis=0) / len(ob.shape.points)
                r = float(np.max(np.linalg.norm(ob.shape.points - c, axis=1)))
                self._ob_sphere.append((c, r))
            else:
                self._ob_sphere.append((np.zeros(3), math.inf))
        self.last_distances = np.full(len(pairs), np.inf)
        return 2 * len(pairs)

    def label(self, k: int) -> str:
        """Row ``k``'s pair in words (``panda_link3 / wall`` or ``panda_link1 / panda_hand``;
        rows ``k`` and ``P + k`` are pair ``k``'s)."""
        a, b, is_self, _ = self.pairs[k % len(self.pairs)]
        other = self.arm.bodies[b].name if is_self else (self.obstacles[b].name or f"obstacle {b}")
        return f"{self.arm.bodies[a].name} / {other}"

    def _kinematics(self, q: np.ndarray, v: np.ndarray) -> None:
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        pin.forwardKinematics(m, d, q, v, self._zero)
        self._J = [np.zeros((6, m.nv))] + [
            pin.getJointJacobian(m, d, j, pin.LOCAL_WORLD_ALIGNED) for j in range(1, m.njoints)
        ]
        self._centres = [self._centre(i) for i in range(len(self.arm.bodies))]

    def _tf(self, body: int) -> coal.Transform3s:
        T = self.data.oMi[self.arm.bodies[body].joint]
        return coal.Transform3s(T.rotation, T.translation)

    def _centre(self, body: int) -> np.ndarray:
        b = self.arm.bodies[body]
        T = self.data.oMi[b.joint]
        return T.rotation @ b.center + T.translation

    def _point(self, j: int, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(velocity, classical acceleration, Jacobian (3, nv)) of the point ``p`` fixed to
        joint ``j`` (base frame)."""
        nv = self.model.nv
        if j == 0:
            return np.zeros(3), np.zeros(3), np.zeros((3, nv))
        d = self.data
        T = d.oMi[j]
        R = T.rotation
        rw = p - T.translation
        r = R.T @ rw
        w, vl = d.v[j].angular, d.v[j].linear
        al, alpha = d.a[j].linear, d.a[j].angular
        vp = vl + _skew(w) @ r
        J = self._J[j]
        Jp = J[:3] - _skew(rw) @ J[3:]  # v_p = v_o + ω × r_w
        return R @ vp, R @ (al + _skew(alpha) @ r + _skew(w) @ vp), Jp

    def _support(self, body: int, n: np.ndarray, sign: float) -> np.ndarray:
        """The hull vertex of ``body`` (base frame) maximising ``sign (n + τ n × ω)·w``: the
        one whose ``s_v + τ ṡ_v`` is smallest (module docstring, look-ahead)."""
        j = self.arm.bodies[body].joint
        T = self.data.oMi[j]
        w = np.zeros(3) if j == 0 else T.rotation @ self.data.v[j].angular
        g = T.rotation.T @ (sign * (n + self.lookahead * (_skew(n) @ w)))
        P = self.arm.bodies[body].points
        gp = P @ g
        k = int(np.argmax(gp >= gp.max() - _TIE))  # the first within _TIE (a parallel face)
        return T.rotation @ P[k] + T.translation

    def pair_rows(self, k: int) -> tuple[float, PairRow, PairRow | None]:
        """Pair ``k`` after the kinematics: coal's d [m], the witness row (coal's witness points)
        and the look-ahead row (a hull vertex predicted closer than the witness ``τ`` ahead;
        None when the witness is kept, ``τ = 0``, or against a ball or a capsule). When the two
        rows are nearly parallel (cosine ≥ :data:`PARALLEL`) the look-ahead row comes first
        and alone."""
        a, b, is_self, _ = self.pairs[k]
        g2, tf2 = (self._hulls[b], self._tf(b)) if is_self else self._obs[b]
        res = coal.DistanceResult()
        d = float(coal.distance(self._hulls[a], self._tf(a), g2, tf2, coal.DistanceRequest(), res))
        pa, pb = np.array(res.getNearestPoint1()), np.array(res.getNearestPoint2())
        n = np.array(res.normal)
        nn = float(np.linalg.norm(n))
        if nn > 0:
            n = n / nn
        ja = self.arm.bodies[a].joint
        jb = self.arm.bodies[b].joint if is_self else 0
        va, aa, Ja = self._point(ja, pa)
        vb, ab, Jb = self._point(jb, pb)
        sdot = float(n @ (vb - va))
        witness = PairRow(n @ (Jb - Ja), d, sdot,
                          float(n @ (ab - aa)) + self._turn(k, pa, pb, n, d))  # fmt: skip
        curved = not is_self and isinstance(self.obstacles[b].shape, Ball | Capsule)
        tau = 0.0 if curved else self.lookahead
        if tau <= 0:
            return d, witness, None
        best, side, vbest = d + tau * sdot, 0, pa
        v = self._support(a, n, 1.0)
        pv = self._point(ja, v)[0]
        pred = float(n @ (pb - v)) + tau * float(n @ (vb - pv))
        if pred < best - _TIE:
            best, side, vbest = pred, 1, v
        if is_self:
            v = self._support(b, n, -1.0)
            pv = self._point(jb, v)[0]
            pred = float(n @ (v - pa)) + tau * float(n @ (pv - va))
            if pred < best - _TIE:
                best, side, vbest = pred, 2, v
        if not side:
            return d, witness, None
        pa, pb = (vbest, pb) if side == 1 else (pa, vbest)
        va, aa, Ja = self._point(ja, pa)
        vb, ab, Jb = self._point(jb, pb)
        s = float(n @ (pb - pa))
        look = PairRow(n @ (Jb - Ja), s, float(n @ (vb - va)),
                       float(n @ (ab - aa)) + self._turn(k, pa, pb, n, s))  # fmt: skip
        # nearly parallel rows (the two points close, or a body with one joint) are one
        # constraint twice, degenerate for the QP: the look-ahead row alone
        nw, nl = float(np.linalg.norm(witness.row)), float(np.linalg.norm(look.row))
        if not float(witness.row @ look.row) < PARALLEL * nw * nl:
            return d, look, None
        return d, witness, look

    def pair_row(self, k: int) -> tuple[np.ndarray, float, float, float, float]:
        """Pair ``k``'s look-ahead row, or its witness row when there is none (after the
        kinematics): (row n·(J_b − J_a) (nv,), coal's d [m], the row's distance s [m] and its
        rate [m/s], its drift n·(b_b − b_a) + c [m/s²])."""
        d, w, look = self.pair_rows(k)
        r = w if look is None else look
        return r.row, d, r.s, r.sdot, r.drift

    def _turn(self, k: int, pa: np.ndarray, pb: np.ndarray, n: np.ndarray, s: float) -> float:
        """Pair ``k``'s turn term ``min(0, c_a, c_b)``: ``c_F = 2 (ω_F × n)·(V_b(P) − V_a(P)) +
        s |ω_F × n|²`` with the separating plane turning with body F (F = a: P = p_b; F = b,
        a self pair: P = p_a); the module docstring says why the smallest."""
        a, b, is_self, _ = self.pairs[k]
        ja = self.arm.bodies[a].joint
        jb = self.arm.bodies[b].joint if is_self else 0
        out = 0.0
        for jf, P in ((ja, pb), (jb, pa)) if is_self else ((ja, pb),):
            if jf == 0:
                continue
            w = self.data.oMi[jf].rotation @ self.data.v[jf].angular
            dv = self._point(jb, P)[0] - self._point(ja, P)[0]
            wn = _skew(w) @ n
            out = min(out, 2.0 * float(wn @ dv) + s * float(wn @ wn))
        return out

    def lower_bound(self, k: int) -> float:
        """Pair ``k``'s bounding-sphere lower bound of its distance [m] (after the kinematics)."""
        a, b, is_self, _ = self.pairs[k]
        ca, ra = self._centres[a], self.arm.bodies[a].radius
        if is_self:
            return float(np.linalg.norm(ca - self._centres[b])) - ra - self.arm.bodies[b].radius
        return _lower_bound(self.obstacles[b].shape, ca, ra, self._ob_sphere[b])

    def compute(self, state: State, out: ConstraintRows) -> ConstraintRows:
        self._kinematics(state.q, state.v)
        A, lower, upper = out
        A[:] = 0.0
        lower[:] = -np.inf
        upper[:] = np.inf
        self.last_distances[:] = np.inf
        P = len(self.pairs)
        for k, (_, _, is_self, margin) in enumerate(self.pairs):
            act = self.self_activation if is_self else self.activation
            if self.lower_bound(k) - margin > act:
                continue
            d, witness, look = self.pair_rows(k)
            self.last_distances[k] = d
            for r, row in ((k, witness), (P + k, look)):
                if row is None or row.s - margin > act:
                    continue
                A[r] = row.row
                lower[r] = -row.drift - self.kd * row.sdot - self.kp * (row.s - margin)
        return out

    def native_config(self) -> dict[str, Any]:
        """The compiled core's keys of these rows (after :meth:`bind`;
        ``native/src/robot/geometry.hpp`` WholeArmConfig): the reduced model
        (``saveToString()``), one dict per body (``joint``, hull ``points``/``triangles`` flat,
        bounding ``center``, ``radius``), one per obstacle (:func:`obstacle_config`), the pairs
        ``[a, b, self, margin]`` and ``kp`` [1/s²], ``kd`` [1/s], the activation distances [m]."""
        require_own_maths(self, WholeArmAvoidance, "setup", "compute")
        if self.robot is None:
            raise NativeUnsupported(f"constraint {self.name!r} is not bound to a robot")
        bodies = [
            {"joint": int(b.joint), "points": b.points.reshape(-1).tolist(),
             "triangles": b.triangles.reshape(-1).astype(int).tolist(),
             "center": list(map(float, b.center)), "radius": float(b.radius)}
            for b in self.arm.bodies
        ]  # fmt: skip
        return {
            "whole_arm_model": self.model.saveToString().encode(),
            "whole_arm_bodies": bodies,
            "whole_arm_obstacles": [obstacle_config(ob.shape) for ob in self.obstacles],
            "whole_arm_pairs": [
                [float(a), float(b), float(s), float(m)] for a, b, s, m in self.pairs
            ],
            "whole_arm_kp": float(self.kp),
            "whole_arm_kd": float(self.kd),
            "whole_arm_activation": float(self.activation),
            "whole_arm_self_activation": float(self.self_activation),
            "whole_arm_lookahead": float(self.lookahead),
        }
