"""Task-space controller: reference (trajectory) + law + torque QP -> joint torques.

One control step at time ``t`` from a measured :class:`~dq_taskspace.robot.model.State`::

    ref = trajectory(t)                       # x_d, ω̂_d, Ω̂_d
    law = law.compute(x, ω̂, ref)              # desired body-twist derivative ω̂̇* (EE frame)
    qp  = TorqueQP.solve(state, law.accel)    # τ, q̈ under torque and joint limits

With a disturbance observer (:class:`~dq_taskspace.control.observer.MomentumObserver`) the QP
sees the State with ``h − τ̂_ext`` (its dynamics become ``M q̈ + h − τ̂_ext = τ``, the torque
limits still bound τ), and the observer is told the torque commanded at each step.

The EE pose ``x`` of the State has ``q_w >= 0``; the controller keeps the sign continuous
along the run (``x`` and ``−x`` are the same pose) by flipping it whenever its real part turns
against the previous step's, so a law with memory (the dq law's λ hysteresis) never sees a
jump of the representation that the arm did not make.

:class:`GravityCompensation` is the trivial controller ``τ = g(q)`` (clipped), used to check
the simulator and as a reference for the safe torque.
"""

from __future__ import annotations

import math

import numpy as np

from dq_taskspace._checks import number_in
from dq_taskspace.control.friction import FrictionCompensation
from dq_taskspace.control.observer import MomentumObserver
from dq_taskspace.errors import InvalidInput
from dq_taskspace.laws.base import Law
from dq_taskspace.qp.torque_qp import QPResult, TorqueQP
from dq_taskspace.robot.model import Robot, State
from dq_taskspace.trajectories.trajectory import Trajectory

__all__ = ["GravityCompensation", "TaskSpaceController"]


class TaskSpaceController:
    """``__call__(t, state) -> τ`` (nv,) [N·m], always finite and within the torque limits.

    Implements the :class:`~dq_taskspace.control.base.Controller` protocol.

    Attributes:
        robot: the controller's model (the QP's robot).
        law: a :class:`~dq_taskspace.laws.base.Law`.
        trajectory: a :class:`~dq_taskspace.trajectories.trajectory.Trajectory`
            (``trajectory(t)`` -> Reference).
        qp: the :class:`TorqueQP`.
        observer: the :class:`~dq_taskspace.control.observer.MomentumObserver` whose
            estimate enters the QP's dynamics, or None (default: no observer).
        friction: the :class:`~dq_taskspace.control.friction.FrictionCompensation` (the
            known joint friction added to the model's h before the observer), or None.
        posture: ``posture(t) -> (q_r, v_r, a_r)`` [rad, rad/s, rad/s²], the QP's posture
            reference at each step (a joint plan whose forward kinematics is the trajectory:
            the null space follows the plan), or None (the posture task pulls toward home).
        last_law: LawOutput of the last step (None before the first).
        last_qp: QPResult of the last step.
        last_ref: Reference of the last step.
        steps: number of control steps since construction / :meth:`reset`.
    """

    def __init__(
        self,
        robot: Robot,
        law,
        trajectory,
        qp: TorqueQP | None = None,
        *,
        max_position_error: float | None = 0.1,
        max_rotation_error: float | None = 0.5,
        governed_posture_scale: float = 100.0,
        governor_time_constant: float = 0.1,
        observer: MomentumObserver | None = None,
        posture=None,
        friction: FrictionCompensation | None = None,
    ) -> None:
        if not isinstance(law, Law):
            raise InvalidInput(f"law must be a Law, got {law!r}", name="law")
        if not callable(trajectory):
            raise InvalidInput(
                f"trajectory must be callable t -> Reference, got {trajectory!r}",
                name="trajectory",
            )
        if qp is not None and not isinstance(qp, TorqueQP):
            raise InvalidInput(f"qp must be a TorqueQP, got {qp!r}", name="qp")
        if observer is not None and not isinstance(observer, MomentumObserver):
            raise InvalidInput(
                f"observer must be a MomentumObserver or None, got {observer!r}", name="observer"
            )
        self.governed_posture_scale = number_in(
            governed_posture_scale, "governed_posture_scale", 1.0
        )
        self.governor_time_constant = number_in(
            governor_time_constant, "governor_time_constant", 0.0
        )
        self.max_position_error = (
            None
            if max_position_error is None
            else number_in(max_position_error, "max_position_error", 0.0, lo_open=True)
        )
        self.max_rotation_error = (
            None
            if max_rotation_error is None
            else number_in(max_rotation_error, "max_rotation_error", 0.0, lo_open=True)
        )
        self.robot = robot
        self.law = law
        self.trajectory = trajectory
        self.qp = qp if qp is not None else TorqueQP(robot)
        if self.qp.robot.nv != robot.nv or self.qp.robot.name != robot.name:
            raise InvalidInput(f"qp is for {self.qp.robot!r}, controller for {robot!r}", name="qp")
        if observer is not None and observer.robot.nv != robot.nv:
            raise InvalidInput(
                f"observer is for {observer.robot!r}, controller for {robot!r}", name="observer"
            )
        if posture is not None and not callable(posture):
            raise InvalidInput(f"posture must be callable t -> (q, v, a), got {posture!r}",
                               name="posture")  # fmt: skip
        if friction is not None and not isinstance(friction, FrictionCompensation):
            raise InvalidInput(f"friction must be a FrictionCompensation or None, got {friction!r}",
                               name="friction")  # fmt: skip
        self.observer = observer
        self.posture = posture
        #: the known joint friction added to the model's h (None: the controller knows none)
        self.friction = friction
        self._reset_own()  # a given observer keeps its estimate (a loop retargeted to a new
        # reference: the arm and its load are the same); reset() forgets it too

    def reset(self) -> None:
        """Forget the sign memory, the law's state, the QP's warm start and the observer's
        estimate."""
        self._reset_own()
        if self.observer is not None:
            self.observer.reset()

    def _reset_own(self) -> None:
        self.last_law = None
        self.last_qp: QPResult | None = None
        self.last_ref = None
        self.last_governed_ref = None
        self.steps = 0
        self.governed_steps = 0
        self._g = 0.0  # low-pass filtered "governor active" flag in [0, 1]
        self._x_prev: np.ndarray | None = None  # real part (4,) of the last step's pose
        self.law.reset()
        self.qp.reset()

    def __call__(self, t: float, state: State) -> np.ndarray:
        x = state.x
        xp = self._x_prev
        if xp is not None and x[:4] @ xp < 0.0:
            x = -x
        self._x_prev = x[:4]
        ref = self._ref_at(t)
        used = ref
        lo = self.last_law
        if lo is not None and (
            lo.position_error_m > self._trigger_p or lo.orientation_error_rad > self._trigger_r
        ):  # cheap trigger (see max_position_error)
            used = self._govern(x, ref)
        g = self._g
        flag = 1.0 if used is not ref else 0.0
        if g or flag:  # first-order filter: the posture weight changes smoothly
            tc = self.governor_time_constant
            g += (flag - g) * (1.0 if tc == 0.0 else min(1.0, self.qp.dt / tc))
            self._g = g = 0.0 if g < 1e-6 else g
        out = self.law.compute(x, state.twist, used)
        if self.friction is not None:
            state = self.friction.compensate(state)
        obs = self.observer
        if obs is not None:
            state = obs.compensate(state)
        if self.posture is not None:
            self.qp.set_posture_reference(*self.posture(t))
        if g:
            res = self.qp.solve(state, out.accel, 1.0 + (self.governed_posture_scale - 1.0) * g)
        else:
            res = self.qp.solve(state, out.accel)
        if obs is not None:
            obs.applied(res.tau)
        self.last_ref = ref
        self.last_governed_ref = used if used is not ref else None
        self.last_law = out
        self.last_qp = res
        self.steps += 1
        return res.tau

    def reference(self, t: float):
        """The (ungoverned) reference ``trajectory(t)`` at time ``t`` [s]."""
        return self.trajectory(t)

    @property
    def trajectory(self):
        """The reference ``t -> Reference`` (a Trajectory or any such callable)."""
        return self._trajectory

    @trajectory.setter
    def trajectory(self, value) -> None:
        self._trajectory = value
        # per step: a Trajectory's unchecked path (t is the simulator's finite float time)
        self._ref_at = value.at if isinstance(value, Trajectory) else value

    @property
    def lambda_switches(self) -> int:
        """Cumulative λ switches of the law since the last reset (0 for laws without λ)."""
        return self.law.lambda_switches

    # the governor's cheap trigger: the last step's error above 0.9 × a threshold (kept as
    # plain floats, inf when the threshold is None, for the hot path)
    @property
    def max_position_error(self) -> float | None:
        """Reference-governor position threshold [m] (None: off)."""
        return self._max_position_error

    @max_position_error.setter
    def max_position_error(self, value: float | None) -> None:
        self._max_position_error = value
        self._trigger_p = math.inf if value is None else 0.9 * value

    @property
    def max_rotation_error(self) -> float | None:
        """Reference-governor rotation threshold [rad] (None: off)."""
        return self._max_rotation_error

    @max_rotation_error.setter
    def max_rotation_error(self, value: float | None) -> None:
        self._max_rotation_error = value
        self._trigger_r = math.inf if value is None else 0.9 * value

    def _govern(self, x: np.ndarray, ref):
        """Reference governor: a reference no farther than the thresholds from the arm.

        ``x_g = sclerp(x, x_d, s)`` (the screw path from the current pose toward the
        reference) with ``s = min(1, e_max / |t − t_d|, r_max / angle(q_d* q))``, and zero
        feed-forward twist and derivative while saturated. Far or unreachable targets then ask
        for at most ``kp · e_max`` of task acceleration instead of pulling the arm through a
        singular configuration at full stiffness; the law sees ``x_g`` and the log keeps the
        true reference. While it saturates, the QP's posture weight is raised smoothly by
        ``governed_posture_scale`` (first-order filter, ``governor_time_constant``): near the
        reach boundary the arm is singular and the weak default regularisation would let it
        wander in self-motion; accuracy does not matter while the target is out of reach."""
        from dq_taskspace.geometry.dualquat import (
            dq_conj,
            dq_translation,
            quat_mul,
            rotation_angle,
            sclerp,
        )

        xd = ref.x_d
        et = float(np.linalg.norm(dq_translation(x) - dq_translation(xd)))
        er = float(rotation_angle(quat_mul(dq_conj(xd)[:4], x[:4])))
        s = 1.0
        if self.max_position_error is not None and et > self.max_position_error:
            s = min(s, self.max_position_error / et)
        if self.max_rotation_error is not None and er > self.max_rotation_error:
            s = min(s, self.max_rotation_error / er)
        if s >= 1.0:
            return ref
        self.governed_steps += 1
        # shortest way: interpolate toward the x_d representative on x's hemisphere
        if float(np.dot(x[:4], xd[:4])) < 0.0:
            xd = -xd
        xg = sclerp(x, xd, s)
        z = np.zeros(6)
        return type(ref)(np.asarray(xg, dtype=float), z, z.copy())

    @property
    def fallback_count(self) -> int:
        """QP fallbacks (safe torque used) since the last reset."""
        return self.qp.fallback_count


class GravityCompensation:
    """``τ = clip(g(q))``: holds the arm still in a perfect-model simulation.

    Implements the :class:`~dq_taskspace.control.base.Controller` protocol (no QP, no
    reference, no law: :attr:`last_qp` and :attr:`last_ref` stay None)."""

    lambda_switches = 0
    """No law, no λ."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._lim = robot.tau_limit.copy()
        self.last_law = None
        self.last_qp: QPResult | None = None
        self.last_ref = None

    def reset(self) -> None:
        """Nothing to forget."""

    def reference(self, t: float) -> None:
        """No reference."""
        return None

    def __call__(self, t: float, state: State) -> np.ndarray:
        # the measured q of the simulator, finite and of shape (nv,): the unchecked path
        return np.clip(self.robot.gravity_unchecked(state.q), -self._lim, self._lim)
