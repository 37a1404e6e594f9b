"""The closed loop of :class:`~dq_taskspace.sim.arm.Simulator` run natively: :func:`simulate`
(the twin of ``native/src/sim/closed_loop.cpp``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidInput, NativeUnsupported
from .loader import floats as _floats
from .loader import seal_model

if TYPE_CHECKING:  # pragma: no cover
    from ..sim.arm import SimLog, Simulator

from .controller import NativeController, status_string

__all__ = ["simulate"]


def simulate(sim: Simulator, ctrl: NativeController, q0: Any, v0: Any, duration: float) -> SimLog:
    """:meth:`Simulator.run <dq_taskspace.sim.arm.Simulator.run>` with the whole loop native.

    The same loop (control every ``control_every`` steps, zero-order hold, the plant's torque
    saturation, ``q̈ = ABA(q, v, τ)``, ``v⁺ = v + dt q̈``, ``q⁺ = integrate(q, dt v⁺)``, a row
    every ``log_every`` steps plus the final state) and the same :class:`SimLog`. The
    measurement noise (``sim.noise_q`` [rad], ``sim.noise_v`` [rad/s], seeded by ``sim.seed``)
    is drawn here, before the run, in the Python loop's order (one ``standard_normal`` per
    control step of nq then nv numbers from ``default_rng(seed)``), so both loops see the same
    noise; a measurement delay is not implemented natively: :class:`NativeUnsupported`.
    Model errors are: the plant is ``sim.robot``, the controller's model ``ctrl.robot``.
    """
    from ..errors import SimulationError
    from ..sim import motion
    from ..sim.arm import SimLog, continuous_sign, log_errors, same_kinematics

    if sim.delay:
        raise NativeUnsupported("the native simulation has no measurement delay")
    if sim.on_control_step is not None:
        raise NativeUnsupported("the native simulation calls no on_control_step hook")
    robot = sim.robot
    if ctrl.robot.nv != robot.nv:
        raise InvalidInput(f"controller robot {ctrl.robot!r} does not match plant {robot!r}")
    q, v, n, rows = sim.plan(q0, v0, duration)
    dt = sim.dt
    every = sim.log_every
    nv = robot.nv
    logs = {
        "t": np.zeros(rows),
        "q": np.zeros((rows, robot.nq)),
        "v": np.zeros((rows, nv)),
        "tau": np.zeros((rows, nv)),
        "x": np.zeros((rows, 8)),
        "x_ref": np.zeros((rows, 8)),
        "fb": np.zeros(rows, dtype=np.uint8),
        "status": np.zeros(rows, dtype=np.int32),
        "iterations": np.zeros(rows, dtype=np.int64),
        "control_step": np.zeros(rows, dtype=np.uint8),
        "control_us": np.full(rows, np.nan),
        "qp_solve_us": np.full(rows, np.nan),
        "lambda_switches": np.zeros(rows, dtype=np.int64),
        "saturated": np.zeros(rows, dtype=np.uint8),
        "noref": np.zeros(rows, dtype=np.uint8),
        "osqp_status": np.zeros(rows, dtype=np.int64),
    }
    noisy = bool(sim.noise_q or sim.noise_v)
    if noisy:
        logs["noise"] = _noise(sim, -(-n // sim.control_every), robot.nq)
    reuse = same_kinematics(ctrl.robot, robot) and not noisy
    fb0, cs0, ia0 = ctrl.fallback_count, ctrl.steps, ctrl.inaccurate_count
    with ctrl.using() as core:  # the GIL is released in the loop: no other call meanwhile
        core.set_plant(seal_model(robot.model), _floats(robot.tau_limit))
        # the MuJoCo plant moves the arm when the simulator has one (sim/plant.py)
        core.set_dynamics(None if sim.dynamics is None else sim.dynamics.core)
        core.set_motion_steps(motion.STEP_M, motion.STEP_RAD)
        try:
            r = core.simulate(q, v, n, dt, sim.control_every, every, reuse, logs)
        finally:
            ctrl.sync_observer_from(core)
        path_m, keys = core.motion()  # every step's motion (sim/motion.py's rule)
    if r < 0:
        raise SimulationError(f"simulation left the finite numbers at t={(-r) * dt:.6f} s")
    L = {k: a[:r] for k, a in logs.items()}
    continuous_sign(L["x"])
    continuous_sign(keys)
    pos_err, rot_err = log_errors(L["x"], L["x_ref"])
    pairs = list(zip(L["status"].tolist(), L["osqp_status"].tolist(), strict=True))
    names = {p: status_string(*p) for p in set(pairs)}
    st = np.array([names[p] for p in pairs], dtype="<U40")
    return SimLog(
        L["t"],
        L["q"],
        L["v"],
        L["tau"],
        L["x"],
        L["x_ref"],
        pos_err,
        rot_err,
        L["fb"].astype(bool),
        st,
        L["iterations"],
        L["control_step"].astype(bool),
        L["control_us"],
        L["qp_solve_us"],
        L["lambda_switches"],
        L["saturated"].astype(bool),
        ctrl.fallback_count - fb0,
        ctrl.steps - cs0,
        qp_inaccurate_count=ctrl.inaccurate_count - ia0,
        sim_steps=n,  # control_us_all: the native core times only the logged rows
        path_length_m=float(path_m),
        x_sweep=keys,
    )


def _noise(sim: Simulator, steps: int, n: int) -> np.ndarray:
    """(steps, 2 n) the measurement noise ``[δq, δv]`` of each control step [rad, rad/s],
    drawn as :meth:`Simulator.run <dq_taskspace.sim.arm.Simulator.run>` draws it."""
    rng = np.random.default_rng(sim.seed)
    out = np.zeros((steps, 2 * n))
    if sim.noise_q and sim.noise_v:
        out[:] = rng.standard_normal((steps, 2 * n))
        out[:, :n] *= sim.noise_q
        out[:, n:] *= sim.noise_v
    elif sim.noise_q:
        out[:, :n] = sim.noise_q * rng.standard_normal((steps, n))
    else:
        out[:, n:] = sim.noise_v * rng.standard_normal((steps, n))
    return out
