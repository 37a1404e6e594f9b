"""The end effector's motion at the full simulation rate, whatever the log keeps.

A run that logs one row every ``log_every`` steps still reports the figures of the simulation
(issue 16): :class:`MotionTrack` sees the end-effector pose of **every** simulation step and
keeps

* the path length ``L = Σ_k |t_k − t_{k−1}|`` [m] of the base-frame translation ``t`` (the
  polyline through every step: with ``log_every = 1`` the same sum as over the log rows);
* keyframes for the swept volume: the first pose, then each pose whose translation is at least
  :data:`STEP_M` from the last kept one or whose rotation is at least :data:`STEP_RAD` from
  it (``|q_key · q| < cos(STEP_RAD / 2)``), and the final pose. Between keyframes the
  end effector moves less than 1 mm and turns less than 0.01 rad, well inside the swept volume's
  gap rule (half a 5 mm voxel per body point, :mod:`dq_taskspace.analysis.sweep`), which joins
  the keyframes by ScLERP; their number grows with the motion, not with the run's length.

The native closed loop (:mod:`dq_taskspace.native`, ``native/src/sim/motion.hpp``) applies the
same rule with the same constants (passed to it), so both backends give the same figures to
round-off.
Poses are unit dual quaternions ``T_base_ee`` (DESIGN.md §3); ``x`` and ``−x`` are the same
pose (the keyframes' signs are made continuous by the caller).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["STEP_M", "STEP_RAD", "MotionTrack"]

#: Translation [m] from the last keyframe that makes a pose a keyframe.
STEP_M = 1e-3
#: Rotation [rad] from the last keyframe that makes a pose a keyframe.
STEP_RAD = 0.01


class MotionTrack:
    """Path length and swept-volume keyframes of a pose stream (module doc); :meth:`add` once
    per simulation step, in order."""

    __slots__ = ("_cos", "_key", "_keys", "_kq", "_kt", "_last", "_lt", "_step2", "path_m")

    def __init__(self, step_m: float = STEP_M, step_rad: float = STEP_RAD) -> None:
        self._step2 = step_m * step_m
        self._cos = math.cos(0.5 * step_rad)
        self._keys: list[Any] = []
        self._kt = self._lt = (0.0, 0.0, 0.0)
        self._kq = (1.0, 0.0, 0.0, 0.0)
        self._last: Any = None
        self._key = False
        self.path_m = 0.0
        """Path length so far [m]."""

    def add(self, x: Any) -> None:
        """The pose ``x`` (8,) of the next simulation step (its values are copied)."""
        x = x.tolist() if isinstance(x, np.ndarray) else list(x)
        w, a, b, c, dw, da, db, dc = x
        # t = 2 q° q* (vector part), q° = (dw, da, db, dc)
        tx = 2.0 * (-dw * a + w * da - (db * c - dc * b))
        ty = 2.0 * (-dw * b + w * db - (dc * a - da * c))
        tz = 2.0 * (-dw * c + w * dc - (da * b - db * a))
        self._last = x
        if not self._keys:
            self._keys.append(x)
            self._kt = self._lt = (tx, ty, tz)
            self._kq = (w, a, b, c)
            self._key = True
            return
        lx, ly, lz = self._lt
        self.path_m += math.sqrt((tx - lx) ** 2 + (ty - ly) ** 2 + (tz - lz) ** 2)
        self._lt = (tx, ty, tz)
        kx, ky, kz = self._kt
        kw, ka, kb, kc = self._kq
        if ((tx - kx) ** 2 + (ty - ky) ** 2 + (tz - kz) ** 2 >= self._step2
                or abs(kw * w + ka * a + kb * b + kc * c) < self._cos):  # fmt: skip
            self._keys.append(x)
            self._kt = (tx, ty, tz)
            self._kq = (w, a, b, c)
            self._key = True
        else:
            self._key = False

    def keyframes(self) -> np.ndarray:
        """(K, 8) keyframes, the final pose included (signs as given)."""
        keys = list(self._keys)
        if not self._key and self._last is not None:
            keys.append(self._last)
        return np.array(keys, dtype=float).reshape(-1, 8)
