"""Closed-loop arm simulation: controller at its period, Pinocchio ABA, integration on the manifold.

Per simulation step of length ``dt`` (semi-implicit / symplectic Euler on the configuration
manifold)::

    q̈     = ABA(q, v, τ)                  (the plant model: pin.aba)
    v⁺    = v + dt q̈
    q⁺    = integrate(q, dt v⁺)           (pin.integrate)

The controller runs every ``control_period`` (an integer multiple of ``dt``); its torque is
held (zero-order hold) between control steps and saturated at the plant's torque limits.

Faults (issue 8), all off by default:

* measurement noise: Gaussian ``noise_q`` [rad], ``noise_v`` [rad/s] standard deviations added
  to the (q, v) the controller sees (seeded by ``seed``);
* measurement delay: the controller sees the measurement of ``delay`` control steps earlier;
* model errors live in the two Robot objects: the plant is the ``robot`` given to the
  Simulator, the controller uses its own ``controller.robot``. :func:`fault_models` builds the
  pair for a controller-side mass error (``mass_error``), an unknown payload at the end
  effector (plant only) and reduced torque limits (``torque_scale``, both sides: the QP plans
  with the reduced limits and the plant saturates at them).

Logs go to preallocated arrays (:class:`SimLog`), one row every ``log_every`` simulation steps
plus the final state; the end effector's path length and the swept volume's keyframes are taken
at every step whatever ``log_every`` (:mod:`dq_taskspace.sim.motion`). The wall time of each
control step (State + controller) is measured with ``time.perf_counter_ns``; the QP's own solve
time, status and iterations come from the controller's
:attr:`~dq_taskspace.control.base.Controller.last_qp`. The simulator asks nothing of the
controller beyond the :class:`~dq_taskspace.control.base.Controller` protocol.

Per-step cost outside the controller is kept small (it bounds the real-time factor): the
pose of a control step is the controller's State pose when the measurement is exact (no noise,
no delay) and the controller's robot has the plant's kinematics (a
:meth:`~dq_taskspace.robot.model.Robot.variant`; bit-identical to a forward-kinematics pass),
other steps run forward kinematics (every step needs its pose: the path length and keyframes);
the pose's sign is made continuous in one batched pass after the
run; q and v are rebound each step, never modified in place, so the State and the delay buffer
hold them without copies; one reduction checks the torque for NaN and saturation.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from dq_taskspace._checks import integer, nonnegative, positive
from dq_taskspace.control.base import Controller
from dq_taskspace.errors import InvalidInput, SimulationError
from dq_taskspace.geometry.dualquat import dq_from_xyzquat_list
from dq_taskspace.qp.torque_qp import INACCURATE
from dq_taskspace.robot.model import Robot
from dq_taskspace.sim.motion import MotionTrack

__all__ = ["SimLog", "Simulator", "fault_models"]


class SimLog(NamedTuple):
    """Logged run; row i is the state at ``t[i]`` and the torque applied from ``t[i]`` on."""

    t: np.ndarray
    """(N,) time [s]."""
    q: np.ndarray
    """(N, nq) true joint positions [rad]."""
    v: np.ndarray
    """(N, nv) true joint velocities [rad/s]."""
    tau: np.ndarray
    """(N, nv) applied torque (after the plant's saturation) [N·m]."""
    x: np.ndarray
    """(N, 8) true EE pose (unit dual quaternion, sign kept continuous)."""
    x_ref: np.ndarray
    """(N, 8) reference pose at ``t[i]``: the control step's reference on rows where one ran;
    on the other rows (the final row at ``t_n``, rows between control steps) the controller's
    ``reference(t[i])`` when it gives one, else the last control step's reference (the initial
    pose before the first)."""
    pos_err: np.ndarray
    """(N,) ``|t − t_ref|`` [m], true pose vs reference."""
    rot_err: np.ndarray
    """(N,) angle of ``q_ref* q`` in [0, π] [rad]."""
    qp_fallback: np.ndarray
    """(N,) bool, the last control step used the QP's safe torque."""
    qp_status: np.ndarray
    """(N,) str, the last control step's QP status ("" without a QP)."""
    qp_iterations: np.ndarray
    """(N,) int, the last control step's solver iterations."""
    control_step: np.ndarray
    """(N,) bool, a control step ran at this row's time step (with ``log_every`` > 1 a
    control step between two logged rows is not marked)."""
    control_us: np.ndarray
    """(N,) wall time of the control step at this row [µs] (State + controller), NaN where no
    control step ran."""
    qp_solve_us: np.ndarray
    """(N,) wall time of the QP solver's update + solve in the control step at this row [µs]
    (:attr:`QPResult.solve_time_s <dq_taskspace.qp.torque_qp.QPResult.solve_time_s>`), NaN
    where no control step ran or the step solved no QP."""
    lambda_switches: np.ndarray
    """(N,) int, cumulative λ switches of the law (0 for laws without λ)."""
    saturated: np.ndarray
    """(N,) bool, the plant clipped the commanded torque (should not happen with the QP)."""
    fallback_count: int
    """QP fallbacks over the run."""
    control_steps: int
    """Control steps over the run."""
    qp_inaccurate_count: int = 0
    """Control steps whose QP answer was used unverified (status ``"inaccurate"``: OSQP's
    answer, its refinement did not verify) over the run."""
    control_us_all: np.ndarray | None = None
    """(control_steps,) float32, wall time of every control step [µs] (State + controller),
    logged rows or not: the timing statistics cover the whole run with any ``log_every``."""
    sim_steps: int | None = None
    """Simulation steps over the run (the simulated time is ``sim_steps * dt``)."""
    path_length_m: float | None = None
    """Length of the end effector's base-frame path over every simulation step [m] (logged rows
    or not; :class:`~dq_taskspace.sim.motion.MotionTrack`)."""
    x_sweep: np.ndarray | None = None
    """(K, 8) end-effector poses for the swept volume, from every simulation step: a keyframe
    whenever the pose has moved 1 mm or turned 0.01 rad from the last one, plus the first and
    final poses (sign kept continuous; :class:`~dq_taskspace.sim.motion.MotionTrack`)."""


def fault_models(
    robot: Robot, *, mass_error: float = 1.0, payload: float = 0.0, torque_scale: float = 1.0
) -> tuple[Robot, Robot]:
    """(plant, controller_robot) for the model-error faults.

    ``mass_error`` scales the controller's link masses and inertias (0.8 = the controller
    believes the arm 20 % lighter); ``payload`` [kg] is a point mass at the EE frame that only
    the plant has; ``torque_scale`` in (0, 1] reduces the torque limits of both."""
    plant = robot.variant(payload=payload, torque_scale=torque_scale)
    ctrl = robot.variant(mass_scale=mass_error, torque_scale=torque_scale)
    return plant, ctrl


class Simulator:
    """Closed-loop simulation of ``robot`` (the plant) under ``controller``.

    Args:
        robot: the plant (true model: ABA, torque saturation).
        controller: a :class:`~dq_taskspace.control.base.Controller`; its ``robot`` computes
            the State from the measurement (same nq, nv as the plant).
        dt: simulation step [s].
        control_period: controller period [s], an integer multiple of ``dt``.
        noise_q, noise_v: measurement noise standard deviations [rad, rad/s].
        delay: measurement delay in control steps (int >= 0).
        seed: noise seed.
        log_every: log one row every this many simulation steps.
        max_steps: refuse runs whose log would hold more than this many rows (memory guard:
            a row takes about 0.5 kB, so the default 10⁷ rows, 10⁴ s at 1 kHz, is ~5 GB;
            ``log_every`` > 1 allows longer runs).
        on_control_step: ``f(t, q)`` called before each control step with its time [s] and
            the measured joint positions [rad] (a live viewer's hook; outside the step's
            timing), or None.
        dynamics: a :class:`~dq_taskspace.sim.plant.Plant` that moves the arm instead of
            ``robot``'s ABA (the MuJoCo plant); ``robot`` still gives the poses and torque
            limits. None: ``robot``'s ABA and semi-implicit Euler.
    """

    def __init__(
        self,
        robot: Robot,
        controller: Controller,
        *,
        dt: float = 1e-3,
        control_period: float = 1e-3,
        noise_q: float = 0.0,
        noise_v: float = 0.0,
        delay: int = 0,
        seed: int = 0,
        log_every: int = 1,
        max_steps: int = 10_000_000,
        on_control_step: Callable[[float, np.ndarray], None] | None = None,
        dynamics: Any = None,
    ) -> None:
        #: the plant that moves the arm (None: ``robot``'s ABA)
        self.dynamics = dynamics
        if not isinstance(controller, Controller):
            raise InvalidInput(
                f"controller must implement the Controller protocol (robot, last_qp, last_ref, "
                f"lambda_switches, reference, reset, __call__), got {controller!r}",
                name="controller",
            )
        self.robot = robot
        self.controller = controller
        self.dt = positive(dt, "dt")
        self.control_period = positive(control_period, "control_period")
        ratio = self.control_period / self.dt
        k = round(ratio) if math.isfinite(ratio) and ratio < 1e9 else 0
        if k < 1 or abs(ratio - k) > 1e-9 * max(1.0, ratio):
            raise InvalidInput(
                f"control_period ({control_period!r}) must be an integer multiple of dt ({dt!r})",
                name="control_period",
                value=control_period,
            )
        self.control_every = k
        self.noise_q = nonnegative(noise_q, "noise_q")
        self.noise_v = nonnegative(noise_v, "noise_v")
        self.delay = integer(delay, "delay", 0)
        self.log_every = integer(log_every, "log_every", 1)
        self.max_steps = integer(max_steps, "max_steps", 1)
        self.seed = integer(seed, "seed", 0)
        if on_control_step is not None and not callable(on_control_step):
            raise InvalidInput(
                f"on_control_step must be callable f(t, q) or None, got {on_control_step!r}",
                name="on_control_step",
            )
        self.on_control_step = on_control_step
        self.ctrl_robot: Robot = controller.robot
        if self.ctrl_robot.nq != robot.nq or self.ctrl_robot.nv != robot.nv:
            raise InvalidInput(
                f"controller robot {self.ctrl_robot!r} does not match plant {robot!r}",
                name="controller",
            )

    def plan(self, q0: Any, v0: Any, duration: float) -> tuple[np.ndarray, np.ndarray, int, int]:
        """Checked ``(q0, v0)`` (copies; v0 None is zero), the number of steps and of log rows
        of a run of ``duration`` seconds (the memory guard of ``max_steps`` applied)."""
        robot = self.robot
        if v0 is None:
            v0 = np.zeros(robot.nv)
        q, v = robot.check_qv(q0, v0)
        duration = positive(duration, "duration")
        dt = self.dt
        n = round(duration / dt)
        if n < 1:
            raise InvalidInput(
                f"duration {duration!r} is shorter than dt {dt!r}", name="duration", value=duration
            )
        every = self.log_every
        rows = n // every + 1 + (1 if n % every else 0)
        if rows > self.max_steps:
            raise InvalidInput(
                f"duration {duration!r} needs {rows} log rows > max_steps {self.max_steps} "
                f"(memory guard; log every k-th step, log_every / --log-every, to run longer)",
                name="duration",
                value=duration,
            )
        return q.copy(), v.copy(), n, rows

    def run(self, q0: Any, v0: Any = None, duration: float = 1.0) -> SimLog:
        """Simulate from ``(q0, v0)`` (v0 defaults to zero) for ``duration`` seconds."""
        robot = self.robot
        q, v, n, rows = self.plan(q0, v0, duration)
        dt = self.dt
        every = self.log_every
        nq, nv = robot.nq, robot.nv
        logs = _LogArrays(rows, nq, nv, n // self.control_every + 1)
        (L_t, L_q, L_v, L_tau, L_x, L_xr, L_fb, L_st, L_it, L_cs, L_us, L_qpus, L_ls, L_sat,
         L_noref, A_us) = logs.arrays  # fmt: skip

        model = robot.model
        data = model.createData()
        fid = robot.frame_id
        lim = robot.tau_limit.copy()
        nlim = -lim
        ctrl = self.controller
        crobot = self.ctrl_robot
        hook = self.on_control_step
        rng = np.random.default_rng(self.seed)
        nqs, nvs = self.noise_q, self.noise_v
        delay = self.delay
        buf: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=delay + 1)
        dyn = self.dynamics
        if dyn is not None:
            dyn.reset(q, v)
        # the controller's State is the plant's pose when it sees the true, current (q, v)
        # through the same kinematics (a variant of the plant: only inertias differ)
        reuse_pose = not (nqs or nvs or delay) and same_kinematics(crobot, robot)
        control_every = self.control_every
        tau = np.zeros(nv)
        sat = False
        row = 0
        ref = None
        res = None
        lsw = 0
        fallback_count = inaccurate_count = 0
        control_steps = 0
        motion = MotionTrack()
        perf = time.perf_counter_ns
        _sum = np.add.reduce
        _max = np.maximum.reduce

        def pose(qc: np.ndarray) -> np.ndarray:
            pin.forwardKinematics(model, data, qc)
            return dq_from_xyzquat_list(
                pin.SE3ToXYZQUAT(pin.updateFramePlacement(model, data, fid)).tolist()
            )

        # q and v are rebound, never modified in place: a State (or a delayed measurement)
        # keeps the arrays it was given without a copy
        for k in range(n + 1):
            now = k < n and k % control_every == 0
            if now:
                t = k * dt
                if nqs:
                    qm = q + nqs * rng.standard_normal(nq)
                else:
                    qm = q
                if nvs:
                    vm = v + nvs * rng.standard_normal(nv)
                else:
                    vm = v
                if delay:
                    buf.append((qm, vm))
                    qm, vm = buf[0]
                if hook is not None:
                    hook(t, qm)
                t0 = perf()
                state = crobot.state(qm, vm)
                cmd = ctrl(t, state)
                ctrl_us = (perf() - t0) * 1e-3
                A_us[control_steps] = ctrl_us
                control_steps += 1
                cmd = np.asarray(cmd, dtype=float)
                if cmd.shape != (nv,):
                    raise _bad_torque(t, cmd)
                # one reduction: NaN/±inf anywhere makes it non-finite, finite > 0 = clipped
                worst = _max(np.abs(cmd) - lim)
                if worst <= 0.0:
                    tau = cmd
                    sat = False
                elif math.isfinite(worst):
                    tau = np.minimum(np.maximum(cmd, nlim), lim)
                    sat = True
                else:
                    raise _bad_torque(t, cmd)
                res = ctrl.last_qp
                if res is not None:
                    if res.fallback:
                        fallback_count += 1
                    elif res.status == INACCURATE:
                        inaccurate_count += 1
                ref = ctrl.last_ref
                lsw = ctrl.lambda_switches
                if k % every == 0:
                    L_cs[row] = True
                    L_us[row] = ctrl_us
                    if res is not None:
                        L_qpus[row] = res.solve_time_s * 1e6
            xk = state.x if now and reuse_pose else pose(q)  # the pose at step k
            motion.add(xk)
            if k % every == 0 or k == n:
                t = k * dt
                L_x[row] = xk
                r_row = ref if now else None
                if r_row is None:
                    r_row = ctrl.reference(t)
                if r_row is None:
                    r_row = ref
                if r_row is not None:
                    L_xr[row] = r_row.x_d
                else:
                    L_noref[row] = True  # the initial pose, filled in after the loop
                L_t[row] = t
                L_q[row] = q
                L_v[row] = v
                L_tau[row] = tau
                if res is not None:
                    L_fb[row] = res.fallback
                    L_st[row] = res.status
                    L_it[row] = res.iterations
                L_sat[row] = sat
                L_ls[row] = lsw
                row += 1
                if k == n:
                    break
            if dyn is None:
                a = pin.aba(model, data, q, v, tau)
                v = v + dt * a
                q = pin.integrate(model, q, dt * v)
            else:  # the plant's own physics over the step (MuJoCo: its own integrator)
                dyn.apply(tau, dt)
                q, v = dyn.q, dyn.v
            if not math.isfinite(_sum(v)):  # then q = q + dt v stays finite too
                raise SimulationError(
                    f"simulation left the finite numbers at t={(k + 1) * dt:.6f} s"
                )

        return logs.finish(row, n, motion, fallback_count, control_steps, inaccurate_count)


class _LogArrays:
    """The log rows of one :meth:`Simulator.run` (``rows`` logged rows, ``control_rows`` control
    steps), filled in place by its loop, and the :class:`SimLog` they make."""

    def __init__(self, rows: int, nq: int, nv: int, control_rows: int) -> None:
        L_t = np.zeros(rows)
        L_q = np.zeros((rows, nq))
        L_v = np.zeros((rows, nv))
        L_tau = np.zeros((rows, nv))
        L_x = np.zeros((rows, 8))
        L_xr = np.zeros((rows, 8))
        L_fb = np.zeros(rows, dtype=bool)
        L_st = np.full(rows, "", dtype="<U40")
        L_it = np.zeros(rows, dtype=np.int64)
        L_cs = np.zeros(rows, dtype=bool)
        L_us = np.full(rows, np.nan)
        L_qpus = np.full(rows, np.nan)
        L_ls = np.zeros(rows, dtype=np.int64)
        L_sat = np.zeros(rows, dtype=bool)
        L_noref = np.zeros(rows, dtype=bool)
        A_us = np.empty(control_rows, dtype=np.float32)  # every control step
        self.arrays = (L_t, L_q, L_v, L_tau, L_x, L_xr, L_fb, L_st, L_it, L_cs, L_us, L_qpus,
                       L_ls, L_sat, L_noref, A_us)  # fmt: skip

    def finish(self, row: int, n: int, motion: MotionTrack, fallback_count: int,
               control_steps: int, inaccurate_count: int) -> SimLog:  # fmt: skip
        """The :class:`SimLog` of the first ``row`` rows of a run of ``n`` steps."""
        (L_t, L_q, L_v, L_tau, L_x, L_xr, L_fb, L_st, L_it, L_cs, L_us, L_qpus, L_ls, L_sat,
         L_noref, A_us) = self.arrays  # fmt: skip
        L_x = L_x[:row]
        continuous_sign(L_x)
        keys = motion.keyframes()
        continuous_sign(keys)
        L_xr = L_xr[:row]
        L_xr[L_noref[:row]] = L_x[0]  # rows logged before any reference: the initial pose
        pos_err, rot_err = log_errors(L_x, L_xr)
        return SimLog(
            L_t[:row],
            L_q[:row],
            L_v[:row],
            L_tau[:row],
            L_x,
            L_xr,
            pos_err,
            rot_err,
            L_fb[:row],
            L_st[:row],
            L_it[:row],
            L_cs[:row],
            L_us[:row],
            L_qpus[:row],
            L_ls[:row],
            L_sat[:row],
            fallback_count,
            control_steps,
            inaccurate_count,
            A_us[:control_steps],
            n,
            motion.path_m,
            keys,
        )


def same_kinematics(a: Robot, b: Robot) -> bool:
    """Do two Robots have the same kinematics (one a :meth:`Robot.variant` of the other)?"""
    return a is b or (
        getattr(a, "source", None) is getattr(b, "source", None) and a.config == b.config
    )


def _bad_torque(t: float, cmd: np.ndarray) -> SimulationError:
    return SimulationError(
        f"controller returned a non-finite or mis-shaped torque at t={t:.6f} s: {cmd!r}"
    )


def continuous_sign(x: np.ndarray) -> None:
    """Flip rows of the (N, 8) pose log in place so consecutive real parts never point
    against each other (``x`` and ``−x`` are the same pose): row i is flipped when
    ``q_i · q'_{i−1} < 0`` with ``q'_{i−1}`` the already-corrected previous row."""
    if len(x) < 2:
        return
    d = np.einsum("ij,ij->i", x[1:, :4], x[:-1, :4])
    s = np.cumprod(np.where(d < 0.0, -1.0, 1.0))
    x[1:] *= s[:, None]


def log_errors(x: np.ndarray, xr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched position error |t − t_r| [m] and rotation angle of q_r* q [rad]."""

    def trans(d: np.ndarray) -> np.ndarray:  # t = 2 q° q*
        w, v = d[:, 0:1], d[:, 1:4]
        dw, dv = d[:, 4:5], d[:, 5:8]
        # (q° ∘ q*) vector part = -dw v + w dv - dv × v ... with q* = (w, -v)
        return 2.0 * (-dw * v + w * dv - np.cross(dv, v))

    pe = np.linalg.norm(trans(x) - trans(xr), axis=1)
    # q_r* q: scalar w = q_r·q, vector = w_r v − w v_r − v_r × v; angle = 2 atan2(|vec|, |w|)
    qr, qq = xr[:, :4], x[:, :4]
    w = np.sum(qr * qq, axis=1)
    vec = qr[:, 0:1] * qq[:, 1:4] - qq[:, 0:1] * qr[:, 1:4] - np.cross(qr[:, 1:4], qq[:, 1:4])
    re = 2.0 * np.arctan2(np.linalg.norm(vec, axis=1), np.abs(w))
    return pe, re
