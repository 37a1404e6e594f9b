"""The free rigid body's loop (:func:`dq_taskspace.sim.rigid_body.simulate`, scheme cg2)
compiled: :func:`rigid_simulate` -> :class:`RigidLog` (the twin of
``native/src/sim/rigid_body.cpp``)."""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ..errors import InvalidInput, NativeUnsupported
from .loader import TRAJ_KINDS as _TRAJ_KINDS
from .loader import config_of as _config_of
from .loader import floats as _floats
from .loader import load_core as _load

__all__ = ["RIGID_MAX_STEPS", "RigidLog", "rigid_simulate"]

#: Most steps of one :func:`rigid_simulate` run (its rows take 232 bytes each: 4.6 GB).
RIGID_MAX_STEPS = 20_000_000


class RigidLog(NamedTuple):
    """The rows of :func:`rigid_simulate` (N = ``n_steps + 1``; fresh arrays).

    Fields:
        t: (N,) time [s].
        x: (N, 8) pose, a unit dual quaternion (base ← body).
        twist: (N, 6) body twist ``[ω, v]`` [rad/s, m/s].
        accel: (N, 6) the law's output applied at each row [rad/s², m/s²].
        x_ref: (N, 8) the reference pose at each row.
        lambda_switches: the law's λ flips over the run.
    """

    t: np.ndarray
    x: np.ndarray
    twist: np.ndarray
    accel: np.ndarray
    x_ref: np.ndarray
    lambda_switches: int


def rigid_simulate(
    law: Any, x0: Any, twist0: Any, n_steps: int, dt: float, reference: Any
) -> RigidLog:
    """:func:`dq_taskspace.sim.rigid_body.simulate`'s loop compiled (scheme ``cg2``, no planar
    mask, every step recorded): the same Crouch–Grossman step, the same law (``core.cpp``
    ``Law``, one of the four of :mod:`dq_taskspace.laws`) and reference (a
    :class:`~dq_taskspace.trajectories.trajectory.PoseTarget`, ``Line``, ``Circle`` or ``Figure8``,
    or an (8,) unit dual quaternion held at rest), so the same run to round-off.

    ``x0`` (8,) a unit dual quaternion, ``twist0`` (6,) within ±``MAX_TWIST`` of
    :mod:`~dq_taskspace.sim.rigid_inputs`, ``n_steps`` in [0, :data:`RIGID_MAX_STEPS`] steps of
    ``dt`` > 0 [s]; checked here (:class:`~dq_taskspace.errors.InvalidInput` /
    ``InvalidPose`` naming the value; the gains' stiffness check is ``simulate``'s). Raises
    :class:`NativeUnsupported` for another law or reference,
    :class:`~dq_taskspace.errors.SimulationError` when the state leaves the finite numbers.
    """
    from .._checks import integer
    from ..errors import InvalidPose, SimulationError
    from ..sim.rigid_inputs import MAX_TWIST, project_unit

    core, why = _load()
    if core is None:
        raise NativeUnsupported(f"the native module is unavailable: {why}")

    def unit(x: Any, name: str) -> np.ndarray:
        _, dist = project_unit(x, name=name)
        if dist > 1e-9:
            raise InvalidPose(f"{name}: {np.asarray(x).tolist()} is not a unit dual quaternion "
                              f"(off by {dist:.3g})", name=name, value=x)  # fmt: skip
        return np.array(x, dtype=float)

    x0 = unit(x0, "x0")
    w0 = np.array(twist0, dtype=float)
    if w0.shape != (6,) or not (np.all(np.isfinite(w0)) and np.abs(w0).max() <= MAX_TWIST):
        raise InvalidInput(f"twist0: expected 6 finite numbers within ±{MAX_TWIST:g}, got "
                           f"{twist0!r}", name="twist0", value=twist0)  # fmt: skip
    n_steps = integer(n_steps, "n_steps", 0)
    if n_steps > RIGID_MAX_STEPS:  # refused before allocating ~232 bytes a row
        raise InvalidInput(f"n_steps: at most {RIGID_MAX_STEPS:,} steps, got {n_steps:,}",
                           name="n_steps", value=n_steps)  # fmt: skip
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise InvalidInput(f"dt: must be a positive number, got {dt!r}", name="dt", value=dt)
    if isinstance(reference, np.ndarray):
        traj = {"traj_kind": _TRAJ_KINDS["constant"], "ramp": 0.0,
                "xs": _floats(unit(reference, "target"))}  # fmt: skip
    else:
        traj = _config_of(reference, "trajectory")
        if traj["traj_kind"] == _TRAJ_KINDS["joint"]:
            raise NativeUnsupported("the native rigid body has no joint route")
    rows = n_steps + 1
    logs = {
        "t": np.empty(rows),
        "x": np.empty((rows, 8)),
        "twist": np.empty((rows, 6)),
        "accel": np.empty((rows, 6)),
        "x_ref": np.empty((rows, 8)),
    }
    cfg = {**_config_of(law, "law"), **traj}
    r, switches = core.rigid_simulate(cfg, x0, w0, n_steps, float(dt), logs)
    if r < 0:
        raise SimulationError(f"rigid body state became non-finite at t = {(-r) * dt:.6g} s")
    return RigidLog(logs["t"], logs["x"], logs["twist"], logs["accel"], logs["x_ref"],
                    int(switches))  # fmt: skip
