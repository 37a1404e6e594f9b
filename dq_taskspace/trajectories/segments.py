"""Scripted references: segments (move, hold, line, circle, figure8) joined end to end.

A :class:`SegmentedTrajectory` is a :class:`~dq_taskspace.trajectories.trajectory.Trajectory`
made of pieces, each a trajectory of its own local time ``t − start``, each starting at the
pose where the previous one ended and every one starting and ending at rest, so the joined
reference is continuous in pose and in body twist (``Ω̂_d`` may jump at a joint: from a
minimum-jerk deceleration to the next piece's acceleration, both of bounded size). Kinds
(:data:`SEGMENT_KINDS`):

* ``move`` — to ``target`` (or the previous end pose translated by ``offset``, base frame)
  along the shortest screw (:class:`~dq_taskspace.trajectories.trajectory.PoseTarget`), minimum
  jerk over ``duration``;
* ``line`` — to the target with the position on the straight segment and the orientation
  slerped (:class:`StraightLine`), minimum jerk over ``duration``: unlike ``move`` the path
  of the tool point is straight even when the orientation turns;
* ``hold`` — stay at the previous end pose for ``duration``;
* ``circle`` / ``figure8`` — :class:`~dq_taskspace.trajectories.trajectory.Circle` /
  :class:`~dq_taskspace.trajectories.trajectory.Figure8` through the previous end pose in a
  base-frame ``plane``, ``cycles`` periods of ``period`` seconds, speed ramped in and out over
  ``ramp`` seconds (``duration = cycles · period + ramp``), orientation turning by ``tilt``.

Before ``t = 0`` the reference is the start pose at rest; after the last segment it holds the
last end pose at rest.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from dq_taskspace._checks import positive
from dq_taskspace.errors import InvalidInput, NativeUnsupported
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.laws.base import Reference
from dq_taskspace.trajectories.trajectory import (
    Array,
    PoseTarget,
    Trajectory,
    make_trajectory,
    min_jerk,
    unit_pose,
)

__all__ = [
    "ROUTES",
    "SEGMENT_KINDS",
    "Piece",
    "SegmentSpec",
    "SegmentedTrajectory",
    "StraightLine",
    "build_segments",
    "segment_goal",
]

#: Segment kinds of a scenario.
SEGMENT_KINDS: tuple[str, ...] = ("move", "hold", "line", "circle", "figure8")
#: Routes of a ``move``: ``auto`` and ``screw`` are the screw; ``joint`` is the joint route
#: (:mod:`dq_taskspace.trajectories.joint_route`), planned when the move starts from the joint
#: positions the arm has then, so it is not placed here: the scenario runner
#: (:func:`dq_taskspace.jobs.run.run_scenario`) plans it during the run and places the
#: segments after it when it ends.
ROUTES: tuple[str, ...] = ("auto", "screw", "joint")


class StraightLine(Trajectory):
    """Rest to rest from ``x_start`` to ``x_target``: the position on the straight segment,
    the orientation on the shortest slerp, both with one minimum-jerk timing over ``duration``.

    ``t(s) = t₀ + s Δ``, ``q(s) = q₀ ∘ exp(½ s φ)`` (φ the body rotation vector of ``q₀* q_T``,
    ``|φ| ≤ π``), ``s = s(t/duration)``: body twist ``ω = ṡ φ``, ``v = R(s)ᵀ Δ ṡ``; derivative
    ``ω̇ = s̈ φ``, ``v̇ = R(s)ᵀ Δ s̈ − ω × v``.
    """

    kind: ClassVar[str] = "line"

    def __init__(self, x_start: ArrayLike, x_target: ArrayLike, duration: float) -> None:
        self._xs = unit_pose(x_start, "x_start")
        xt = unit_pose(x_target, "target")
        self._T = positive(duration, "duration")
        self._q0 = self._xs[:4].copy()
        qt = xt[:4] if float(self._q0 @ xt[:4]) >= 0.0 else -xt[:4]
        self._phi = 2.0 * dq.quat_log(dq.quat_mul(dq.quat_conj(self._q0), qt))
        self._t0 = dq.dq_translation(self._xs)
        self._delta = dq.dq_translation(xt) - self._t0

    @property
    def x0(self) -> Array:
        return self._xs

    def native_config(self) -> dict[str, Any]:
        """The compiled core's keys of this piece (``native/src/trajectories/segments.hpp``
        StraightLine): duration ``T`` [s], start rotation ``q0``, body rotation vector ``phi``
        [rad], start ``t0`` and displacement ``delta`` [m] (base frame)."""
        self._native_own_maths(StraightLine)
        return {
            "straight": 1,
            "T": self._T,
            "q0": [float(c) for c in self._q0],
            "phi": [float(c) for c in self._phi],
            "t0": [float(c) for c in self._t0],
            "delta": [float(c) for c in self._delta],
        }

    def _at(self, t: float) -> Reference:
        x, tw, dtw = self._sample(np.array([t]))
        return Reference(x[0], tw[0], dtw[0])

    def _sample(self, ts: Array) -> tuple[Array, Array, Array]:
        T = self._T
        s, ds, dds = min_jerk(ts / T)
        ds = ds / T
        dds = dds / (T * T)
        q = dq.quat_mul(self._q0, dq.quat_exp(0.5 * s[:, None] * self._phi))
        pos = self._t0 + s[:, None] * self._delta
        qc = dq.quat_conj(q)
        om = ds[:, None] * self._phi
        v = dq.quat_rotate(qc, ds[:, None] * self._delta)
        dom = dds[:, None] * self._phi
        dv = dq.quat_rotate(qc, dds[:, None] * self._delta) - np.cross(om, v)
        x = dq.dq_from_rt(q, pos)
        return x, np.concatenate([om, v], axis=1), np.concatenate([dom, dv], axis=1)


@dataclass(frozen=True)
class SegmentSpec:
    """One segment of a scenario (the keys of a ``[[segment]]`` table).

    ``target`` is ``[x, y, z, qw, qx, qy, qz]`` (base frame) and ``offset`` ``[dx, dy, dz]``
    (base-frame translation from the previous segment's end pose, orientation kept); a
    ``move`` or ``line`` takes one of the two.
    """

    kind: str
    duration: float | None = None
    """[s]; move, hold, line (circle and figure8 derive it)."""
    target: tuple[float, ...] | None = None
    offset: tuple[float, float, float] | None = None
    route: str = "auto"
    """move: ``auto`` | ``screw`` (both the screw) | ``joint`` (the joint route, planned by the
    scenario runner when the move starts; :data:`ROUTES`)."""
    radius: float = 0.05
    """circle / figure8 [m]."""
    period: float = 4.0
    """circle / figure8 [s]."""
    cycles: float = 1.0
    """circle / figure8: number of periods."""
    plane: str = "xy"
    tilt: float = 0.0
    """circle / figure8 orientation oscillation amplitude [rad]."""
    ramp: float | None = None
    """circle / figure8 speed ramp in and out [s] (default ``min(1, cycles · period / 2)``)."""
    name: str = ""

    @property
    def ramp_s(self) -> float:
        """The ramp actually used [s]."""
        return min(1.0, 0.5 * self.cycles * self.period) if self.ramp is None else self.ramp

    @property
    def duration_s(self) -> float:
        """The segment's length [s]."""
        if self.kind in ("circle", "figure8"):
            return self.cycles * self.period + self.ramp_s
        assert self.duration is not None
        return self.duration


class Piece:
    """One placed segment: its reference of local time, start/end times and end pose."""

    def __init__(self, spec: SegmentSpec, start: float, traj: Trajectory) -> None:
        self.spec = spec
        self.start = start
        self.end = start + spec.duration_s
        self.trajectory = traj
        x_end = traj(self.end - start).x_d
        self.x_end = np.array(x_end)
        self.x_end.setflags(write=False)

    @property
    def target(self) -> np.ndarray:
        """(8,) the pose this piece ends at (its goal)."""
        return self.x_end


def segment_goal(spec: SegmentSpec, x: ArrayLike) -> np.ndarray:
    """(8,) the pose a ``move`` or ``line`` from the pose ``x`` (8,) goes to: its ``target``
    (quaternion normalised) or ``x`` translated by its ``offset`` (base frame, orientation
    kept), on the start's hemisphere (``goal[:4] · x[:4] >= 0``)."""
    x = np.asarray(x, dtype=float)
    if spec.target is not None:
        t7 = np.asarray(spec.target, dtype=float).copy()
        t7[3:] /= np.linalg.norm(t7[3:])
        goal = dq.dq_from_pose7(t7)
    else:
        assert spec.offset is not None
        goal = dq.dq_from_rt(x[:4], dq.dq_translation(x) + np.asarray(spec.offset))
    if float(goal[:4] @ x[:4]) < 0.0:  # the representative on the start's hemisphere
        goal = -goal
    return goal


def _piece_trajectory(spec: SegmentSpec, x: np.ndarray) -> Trajectory:
    kind = spec.kind
    if kind == "hold":
        return PoseTarget(x, x, 0.0)
    if kind in ("move", "line"):
        goal = segment_goal(spec, x)
        if kind == "line":
            return StraightLine(x, goal, spec.duration_s)
        if spec.route == "joint":
            raise InvalidInput("route: a 'joint' move is planned when it starts, from the "
                               "arm's joint positions then (run_scenario does); "
                               "build_segments places screw moves only", name="route",
                               value=spec.route)  # fmt: skip
        return PoseTarget(x, goal, spec.duration_s)
    if kind in ("circle", "figure8"):
        return make_trajectory(
            kind,
            x,
            radius=spec.radius,
            period=spec.period,
            tilt=spec.tilt,
            ramp=spec.ramp_s,
            plane=spec.plane,
            cycles=spec.cycles,
        )
    raise InvalidInput(
        f"kind: unknown segment kind {kind!r}; expected one of {', '.join(SEGMENT_KINDS)}",
        name="kind",
        value=kind,
    )


#: The compiled core's trajectory code of a segmented reference.
SEGMENTS_KIND = 6


def _piece_config(p: Piece) -> dict[str, Any]:
    """One piece's keys for the compiled core: start, end and its trajectory's own keys."""
    traj = p.trajectory
    own = getattr(traj, "native_config", None)
    if own is None:
        raise NativeUnsupported(f"segment {p.spec.name!r}: the trajectory {type(traj).__name__} "
                                "has no native_config (a Python trajectory)")  # fmt: skip
    cfg = dict(own())
    if cfg.get("traj_kind") not in (0, 2, 3) and "straight" not in cfg:
        raise NativeUnsupported(f"segment {p.spec.name!r}: the native segmented reference has "
                                f"no piece {type(traj).__name__}")  # fmt: skip
    return {**cfg, "start": float(p.start), "end": float(p.end)}


class SegmentedTrajectory(Trajectory):
    """Pieces joined end to end (module docstring); ``pieces[i]`` covers
    ``[pieces[i].start, pieces[i].end]``."""

    kind: ClassVar[str] = "scenario"

    def __init__(self, x0: ArrayLike, pieces: Sequence[Piece]) -> None:
        self._x0 = unit_pose(x0, "x0")
        if not pieces:
            raise InvalidInput("segments: a scenario needs at least one segment",
                               name="segments")  # fmt: skip
        self.pieces = tuple(pieces)
        self._starts = [p.start for p in self.pieces]
        self._last = self.pieces[-1]
        z = np.zeros(6)
        self._before = Reference(np.array(self._x0), z, z.copy())
        self._after = Reference(np.array(self._last.x_end), z.copy(), z.copy())

    @property
    def x0(self) -> Array:
        return self._x0

    @property
    def duration(self) -> float:
        """End of the last segment [s]."""
        return self._last.end

    def native_config(self) -> dict[str, Any]:
        """The compiled core's reference keys (kind 6, ``native/src/trajectories/segments.hpp``):
        the start pose ``seg_x0``, the last end pose ``seg_xend`` and ``seg_pieces``, one dict
        per piece: its ``start`` and ``end`` [s] and its own trajectory's keys (a curve's
        ``stop`` [s] too: it ramps out and stops). Raises
        :class:`~dq_taskspace.errors.NativeUnsupported` when a piece cannot run natively."""
        self._native_own_maths(SegmentedTrajectory)
        return {
            "traj_kind": SEGMENTS_KIND,
            "ramp": 0.0,
            "seg_x0": [float(c) for c in self._x0],
            "seg_xend": [float(c) for c in self._last.x_end],
            "seg_pieces": [_piece_config(p) for p in self.pieces],
        }

    def index(self, t: float) -> int:
        """The segment active at ``t`` (the first at ``t <= 0``, the last after the end)."""
        return max(0, bisect.bisect_right(self._starts, t) - 1)

    def _at(self, t: float) -> Reference:
        if t <= 0.0:
            return self._before
        if t >= self._last.end:
            return self._after
        p = self.pieces[self.index(t)]
        return p.trajectory.at(t - p.start)

    def _sample(self, ts: Array) -> tuple[Array, Array, Array]:
        n = ts.size
        x, tw, dtw = np.empty((n, 8)), np.zeros((n, 6)), np.zeros((n, 6))
        x[:] = self._x0
        idx = np.array([self.index(t) for t in ts], dtype=int)
        for i in np.unique(idx):  # the pieces ts falls in, not every piece
            p = self.pieces[i]
            sel = (idx == i) & (ts > 0.0)
            if np.any(sel):
                local = np.minimum(ts[sel] - p.start, p.end - p.start)
                x[sel], tw[sel], dtw[sel] = p.trajectory.sample(local)
        after = ts >= self._last.end
        x[after], tw[after], dtw[after] = self._last.x_end, 0.0, 0.0
        return x, tw, dtw


def build_segments(x0: ArrayLike, specs: Sequence[SegmentSpec]) -> SegmentedTrajectory:
    """Place ``specs`` one after the other from the pose ``x0`` (8,) at ``t = 0``."""
    x = unit_pose(x0, "x0")
    t = 0.0
    pieces = []
    for i, spec in enumerate(specs):
        try:
            traj = _piece_trajectory(spec, np.asarray(x))
        except InvalidInput as e:
            raise InvalidInput(f"segment {i + 1} ({spec.kind}): {e}", name=e.name,
                               value=e.value) from None  # fmt: skip
        piece = Piece(spec, t, traj)
        if not math.isfinite(piece.end):
            raise InvalidInput(f"segment {i + 1}: not a finite duration", name="duration")
        pieces.append(piece)
        t = piece.end
        x = piece.x_end
    return SegmentedTrajectory(x0, pieces)
