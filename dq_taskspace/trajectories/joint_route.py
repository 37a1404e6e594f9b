"""A joint-space route to a pose target: inverse kinematics, a time-scaled joint path, its FK.

When the straight screw from the current pose to a target runs into the joint limits (its
differential-IK path leaves them, or it stalls), the arm is better sent along a path planned in
joint space (:func:`plan_joint_route`):

1. **Inverse kinematics** under the joint limits (:func:`solve_ik`), with Pink (``pin-pink``,
   differential IK on Pinocchio: each iteration solves the QP ``min ‖J Δq + e‖² + μ‖Δq‖²``
   subject to Pink's ``ConfigurationLimit``, ``e = log6(T_target⁻¹ T)`` the body-frame error,
   then ``q ← q ⊕ Δq``), on a copy of the model whose limits are shrunk by ``margin`` [rad], from
   several seeds: the current posture first, then the home posture, then seeded random
   configurations. Of the converged solutions (error ≤ 1e-6 m and 1e-6 rad) the one nearest the
   current posture is taken, nearness measured as the time the move takes at full speed,
   ``max_i |Δq_i| / v_max,i``.
2. **A joint path** (:class:`JointPath`): the straight line ``q(t) = q_0 + s(t) (q_1 − q_0)`` in
   joint space, all joints synchronised on one time scaling ``s(t)``: a velocity trapezoid whose
   acceleration phases are half sine waves, ``s̈ = A sin(π t / t_a)`` (acceleration continuous,
   jerk bounded), cruise at ``ṡ = V``, mirrored deceleration. ``V`` and ``A`` are the largest
   values with ``|Δq_i| V ≤ f_v v_max,i`` and ``|Δq_i| A ≤ f_a a_max,i`` for every joint
   (``velocity_fraction`` f_v, ``accel_fraction`` f_a of the robot's limits, leaving the
   feedback room); ``t_a = π V / (2A)``. A path shorter than ``min_duration`` is slowed down
   uniformly to it. The box of joint limits is convex, so the whole path stays inside it.
3. **Its forward kinematics** is the task-space reference: pose ``x_d = FK(q(t))``, body twist
   ``ω̂_d = J(q) q̇`` and its derivative ``Ω̂_d = J q̈ + J̇ q̇`` (Pinocchio's LOCAL frame velocity
   and spatial acceleration, exact, ``[angular, linear]`` order of DESIGN.md §3), and its joint
   positions, velocities and accelerations (:meth:`JointPath.posture`) are the posture reference
   of the QP, so the null space follows the plan instead of pulling toward home. The sign of
   ``x_d`` is kept continuous along the path (``x`` and ``−x`` are the same pose).

"Clear" (:func:`screw_is_clear`): the straight screw (the :class:`PoseTarget` path) is
followed by damped-least-squares differential IK from the current posture, with a null-space
pull toward home like the QP's posture task, in 200 steps of the path parameter, then 50
settling steps; it is clear when every step stays ``margin`` inside the joint limits, the
tracking error along the path stays below 5 mm and 0.05 rad, the end is within 1 mm and 0.01 rad
of the target, and (for a ramp > 0) the joint speeds of the minimum-jerk timing stay below the
velocity limits.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from dq_taskspace._checks import nonnegative, positive
from dq_taskspace.errors import InvalidInput, require_own_maths
from dq_taskspace.laws.base import Reference
from dq_taskspace.robot.model import Robot, dq_from_xyzquat_list
from dq_taskspace.trajectories.trajectory import PoseTarget, Trajectory

__all__ = [
    "ROUTES",
    "IKSolution",
    "JointPath",
    "JointRoute",
    "RouteChoice",
    "ScrewCheck",
    "choose_route",
    "plan_joint_route",
    "screw_is_clear",
    "solve_ik",
]

Array = NDArray[np.float64]

# Pinocchio's [linear, angular] -> the paper's [angular, linear]
_SWAP = np.array([3, 4, 5, 0, 1, 2])

#: Routes to a pose target: ``auto`` (the screw when it is clear, else the joint route),
#: ``screw`` (always the straight screw), ``joint`` (always the joint route).
ROUTES: tuple[str, ...] = ("auto", "screw", "joint")

#: IK convergence: position [m] and orientation [rad] error of a solution.
IK_TOL = 1e-6


class IKSolution(NamedTuple):
    """One converged inverse-kinematics solution."""

    q: Array
    """(nq,) joint positions [rad], within the joint limits less the margin."""
    position_error_m: float
    """``|t(q) − t_target|`` [m]."""
    orientation_error_rad: float
    """Rotation angle of ``R(q)ᵀ R_target`` [rad]."""
    seed: int
    """Index of the seed it came from (0: the current posture)."""
    iterations: int
    """IK iterations used."""


class JointRoute(NamedTuple):
    """The outcome of :func:`plan_joint_route`."""

    path: JointPath
    """The planned joint path (a :class:`~dq_taskspace.trajectories.trajectory.Trajectory`)."""
    solution: IKSolution
    """The IK solution it ends at."""
    solutions: int
    """Converged IK solutions found over all seeds."""
    seeds: int
    """Seeds tried."""


def _pose_error(T: pin.SE3, T_target: pin.SE3) -> tuple[float, float]:
    dp = float(np.linalg.norm(T.translation - T_target.translation))
    R = T_target.rotation.T @ T.rotation
    c = max(-1.0, min(1.0, 0.5 * (float(np.trace(R)) - 1.0)))
    return dp, math.acos(c)


def _ik_model(robot: Robot, margin: float) -> pin.Model:
    m = robot.model.copy()
    lo = np.asarray(robot.q_lower) + margin
    hi = np.asarray(robot.q_upper) - margin
    if np.any(hi <= lo):
        raise InvalidInput(f"margin {margin!r} rad leaves no joint range", name="margin",
                           value=margin)  # fmt: skip
    m.lowerPositionLimit = lo
    m.upperPositionLimit = hi
    return m


def _seeds(robot: Robot, q0: Array, count: int, margin: float, seed: int) -> list[Array]:
    lo = np.asarray(robot.q_lower) + margin
    hi = np.asarray(robot.q_upper) - margin
    out = [np.clip(q0, lo, hi), np.clip(np.asarray(robot.q_home), lo, hi)]
    rng = np.random.default_rng(seed)
    while len(out) < count:
        out.append(robot.random_configuration(rng, margin=max(margin, 0.2)))
    return out[:count]


def solve_ik(
    robot: Robot,
    target: pin.SE3,
    q0: ArrayLike,
    *,
    seeds: int = 16,
    enough: int = 4,
    margin: float = 0.05,
    max_iter: int = 150,
    seed: int = 0,
) -> list[IKSolution]:
    """Every converged IK solution for the EE pose ``target`` (``T_base_ee``), nearest first.

    Pink's differential IK (module docstring) from ``seeds`` starting configurations: ``q0``
    (the current posture, clipped into the shrunk limits), home, then random ones (``seed``);
    each within the joint limits shrunk by ``margin`` [rad]; it stops after ``enough``
    solutions. "Nearest" is the time of the move at full speed, ``max_i |q_i − q0_i| /
    v_max,i``. An empty list: no solution found.
    """
    import pink
    from pink.limits import ConfigurationLimit
    from pink.tasks import FrameTask

    q0 = np.asarray(q0, dtype=float)
    margin = nonnegative(margin, "margin")
    model = _ik_model(robot, margin)
    data = model.createData()
    frame = robot.config.ee_frame
    limit = ConfigurationLimit(model, config_limit_gain=0.6)
    vmax = np.asarray(robot.v_limit)
    found: list[IKSolution] = []
    for k, qs in enumerate(_seeds(robot, q0, max(1, int(seeds)), margin, seed)):
        task = FrameTask(frame, position_cost=1.0, orientation_cost=1.0, lm_damping=1e-4)
        task.set_target(target)
        cfg = pink.Configuration(model, data, qs)
        q = qs
        best = math.inf
        stall = 0
        for it in range(1, max_iter + 1):
            try:
                v = pink.solve_ik(cfg, [task], 1.0, solver="daqp", damping=1e-9,
                                  limits=[limit], safety_break=False)  # fmt: skip
            except Exception:  # pink.exceptions.NoSolutionFound and the QP backend's errors
                break
            q = pin.integrate(model, q, v)
            q = np.clip(q, model.lowerPositionLimit, model.upperPositionLimit)
            cfg.update(q)
            dp, dr = _pose_error(cfg.get_transform_frame_to_world(frame), target)
            if dp <= IK_TOL and dr <= IK_TOL:
                found.append(IKSolution(q.copy(), dp, dr, k, it))
                break
            err = dp + 0.1 * dr
            if err < 0.999 * best:
                best, stall = err, 0
            else:
                stall += 1
                if stall >= 15:  # stuck against a limit or at a singularity
                    break
        if len(found) >= enough:
            break
    found.sort(key=lambda s: float(np.max(np.abs(s.q - q0) / vmax)))
    return found


# --------------------------------------------------------------------------------------------
# time scaling
# --------------------------------------------------------------------------------------------


class _Scaling(NamedTuple):
    V: float  # cruise speed of s [1/s]
    A: float  # peak acceleration of s [1/s²]
    ta: float  # acceleration-phase time [s]
    tc: float  # cruise time [s]
    k: float  # time factor (< 1: slowed down to a minimum duration)

    @property
    def duration(self) -> float:
        return (2.0 * self.ta + self.tc) / self.k


def _scaling(V: float, A: float, min_duration: float) -> _Scaling:
    """The half-sine-acceleration trapezoid from s = 0 to 1 with speed ≤ V, acceleration ≤ A."""
    ta = 0.5 * math.pi * V / A
    if V * ta >= 1.0:  # no cruise: the speed peaks below V
        V = math.sqrt(2.0 * A / math.pi)
        ta = 0.5 * math.pi * V / A
        tc = 0.0
    else:
        tc = (1.0 - V * ta) / V
    T = 2.0 * ta + tc
    k = 1.0 if T >= min_duration else T / min_duration
    return _Scaling(V, A, ta, tc, k)


def _profile(sc: _Scaling, t: float) -> tuple[float, float, float]:
    """``(s, ṡ, s̈)`` at time t (s clipped to [0, 1] outside the motion)."""
    k = sc.k
    u = k * t
    ta, tc, V, A = sc.ta, sc.tc, sc.V, sc.A
    T = 2.0 * ta + tc
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= T:
        return 1.0, 0.0, 0.0
    c = A * ta / math.pi
    w = math.pi / ta
    if u < ta:
        s, sd, sdd = c * (u - math.sin(w * u) / w), c * (1.0 - math.cos(w * u)), A * math.sin(w * u)
    elif u <= ta + tc:
        s, sd, sdd = 0.5 * V * ta + V * (u - ta), V, 0.0
    else:
        r = T - u
        s = 1.0 - c * (r - math.sin(w * r) / w)
        sd = c * (1.0 - math.cos(w * r))
        sdd = -A * math.sin(w * r)
    return s, k * sd, k * k * sdd


class JointPath(Trajectory):
    """A straight, time-scaled joint path and its forward kinematics (module docstring).

    Args:
        robot: the arm (kinematics and limits; only its kinematics are used per call).
        q_start, q_goal: (nq,) joint positions [rad] within the limits.
        velocity_fraction, accel_fraction: share of ``v_limit`` / ``accel_limit`` the path may
            use, in (0, 1].
        min_duration: the path takes at least this long [s] (0: as fast as the limits allow).
    """

    kind: ClassVar[str] = "joint"

    def __init__(
        self,
        robot: Robot,
        q_start: ArrayLike,
        q_goal: ArrayLike,
        *,
        velocity_fraction: float = 0.7,
        accel_fraction: float = 0.5,
        min_duration: float = 0.0,
    ) -> None:
        q0 = np.array(q_start, dtype=float).reshape(-1)
        q1 = np.array(q_goal, dtype=float).reshape(-1)
        for name, q in (("q_start", q0), ("q_goal", q1)):
            if q.shape != (robot.nq,) or not np.all(np.isfinite(q)):
                raise InvalidInput(f"{name}: expected {robot.nq} finite numbers, got {q!r}",
                                   name=name, value=q)  # fmt: skip
        fv = positive(velocity_fraction, "velocity_fraction")
        fa = positive(accel_fraction, "accel_fraction")
        if fv > 1.0 or fa > 1.0:
            raise InvalidInput("velocity_fraction and accel_fraction must be in (0, 1]",
                               name="velocity_fraction", value=(fv, fa))  # fmt: skip
        self._min_T = nonnegative(min_duration, "min_duration")
        self._robot = robot
        self._model = robot.model
        self._data = robot.model.createData()
        self._fid = robot.frame_id
        self._q0, self._q1 = q0, q1
        self._dq = dq = q1 - q0
        big = np.abs(dq) > 1e-12
        if np.any(big):
            V = float(np.min(fv * np.asarray(robot.v_limit)[big] / np.abs(dq[big])))
            A = float(np.min(fa * np.asarray(robot.accel_limit)[big] / np.abs(dq[big])))
            self._sc = _scaling(V, A, self._min_T)
        else:  # no motion
            self._sc = _Scaling(1.0, 1.0, 0.0, 0.0, 1.0)
        # sign references of the pose along the path (keeps x_d continuous)
        n_ref = 256
        self._n_ref = n_ref
        T = self.duration
        qs = [self.posture(T * i / n_ref)[0] for i in range(n_ref + 1)]
        xr = np.array([self._fk_pose(q) for q in qs])
        for i in range(1, len(xr)):
            if xr[i, :4] @ xr[i - 1, :4] < 0.0:
                xr[i] = -xr[i]
        self._xref = xr[:, :4].copy()
        self._x0 = xr[0].copy()
        self._x0.setflags(write=False)
        self._x1 = xr[-1].copy()
        self._x1.setflags(write=False)

    def _fk_pose(self, q: Array) -> Array:
        pin.forwardKinematics(self._model, self._data, q)
        T = pin.updateFramePlacement(self._model, self._data, self._fid)
        return dq_from_xyzquat_list(pin.SE3ToXYZQUAT(T).tolist())

    @property
    def duration(self) -> float:
        """Time of the motion [s]; the reference stays at the goal afterwards."""
        sc = self._sc
        return 0.0 if sc.ta == 0.0 and sc.tc == 0.0 else sc.duration

    @property
    def q_start(self) -> Array:
        return self._q0.copy()

    @property
    def q_goal(self) -> Array:
        return self._q1.copy()

    @property
    def x0(self) -> Array:
        return self._x0

    @property
    def target(self) -> Array:
        """(8,) the pose at the goal, ``FK(q_goal)`` (read-only)."""
        return self._x1

    def peak_rates(self) -> tuple[Array, Array]:
        """(nv,) the largest ``|q̇_i|`` [rad/s] and ``|q̈_i|`` [rad/s²] along the path."""
        sc = self._sc
        if self.duration == 0.0:
            z = np.zeros_like(self._dq)
            return z, z.copy()
        return np.abs(self._dq) * sc.V * sc.k, np.abs(self._dq) * sc.A * sc.k**2

    def posture(self, t: float) -> tuple[Array, Array, Array]:
        """``(q, q̇, q̈)`` of the path at time t [rad, rad/s, rad/s²] (the posture reference)."""
        if self.duration == 0.0:
            z = np.zeros_like(self._dq)
            return self._q1.copy(), z, z.copy()
        s, sd, sdd = _profile(self._sc, t)
        dq = self._dq
        return self._q0 + s * dq, sd * dq, sdd * dq

    def native_config(self) -> dict[str, Any]:
        """The compiled core's reference keys (kind 4, the protocol of
        :mod:`dq_taskspace.laws.base`): the time scaling and end points (``joint_`` keys of
        :meth:`native_profile`), the model as Pinocchio's text, the frame and the 257 sign
        references of the pose along the path."""
        from dq_taskspace.native import seal_model

        self._native_own_maths(JointPath)
        require_own_maths(self, JointPath, "posture")
        return {
            "traj_kind": 4,
            "ramp": 0.0,
            **self.native_profile("joint_"),
            "joint_model": seal_model(self._model),
            "joint_frame": int(self._fid),
            "joint_nref": int(self._n_ref),
            "joint_xref": self._xref.astype(float).reshape(-1).tolist(),
        }

    def native_posture_config(self) -> dict[str, Any]:
        """The compiled core's posture-reference keys when the QP's posture reference is this
        path's :meth:`posture` (``posture_`` keys of :meth:`native_profile`)."""
        require_own_maths(self, JointPath, "posture")
        return {"posture": 1, **self.native_profile("posture_")}

    def native_profile(self, prefix: str) -> dict[str, Any]:
        """The time scaling and end points as the core's JointProfile reads them, each key
        prefixed with ``prefix``: q0, Δq, q1 [rad], the scaling ``[V, A, t_a, t_c, k]`` and
        whether the path stands still."""
        sc = self._sc

        def floats(a: Array) -> list[float]:
            return np.asarray(a, dtype=float).reshape(-1).tolist()

        return {
            f"{prefix}q0": floats(self._q0),
            f"{prefix}dq": floats(self._dq),
            f"{prefix}q1": floats(self._q1),
            f"{prefix}scaling": [float(sc.V), float(sc.A), float(sc.ta), float(sc.tc), float(sc.k)],
            f"{prefix}still": int(self.duration == 0.0),
        }

    def _at(self, t: float) -> Reference:
        q, v, a = self.posture(t)
        model, data, fid = self._model, self._data, self._fid
        pin.forwardKinematics(model, data, q, v, a)
        T = pin.updateFramePlacement(model, data, fid)
        x = dq_from_xyzquat_list(pin.SE3ToXYZQUAT(T).tolist())
        T_ = self.duration
        i = 0 if T_ == 0.0 else min(self._n_ref, max(0, round(t / T_ * self._n_ref)))
        if x[:4] @ self._xref[i] < 0.0:
            x = -x
        tw = pin.getFrameVelocity(model, data, fid, pin.LOCAL).vector[_SWAP]
        dtw = pin.getFrameAcceleration(model, data, fid, pin.LOCAL).vector[_SWAP]
        return Reference(x, tw, dtw)

    def _sample(self, ts: Array) -> tuple[Array, Array, Array]:
        refs = [self._at(float(t)) for t in ts]
        return (
            np.array([r.x_d for r in refs]).reshape(-1, 8),
            np.array([r.twist_d for r in refs]).reshape(-1, 6),
            np.array([r.dtwist_d for r in refs]).reshape(-1, 6),
        )


# --------------------------------------------------------------------------------------------
# the straight screw: clear of the joint limits?
# --------------------------------------------------------------------------------------------


class ScrewCheck(NamedTuple):
    """The outcome of :func:`screw_is_clear`."""

    clear: bool
    reason: str
    """Why not ("" when clear)."""


def screw_is_clear(
    robot: Robot,
    q0: ArrayLike,
    screw: PoseTarget,
    *,
    margin: float = 0.05,
    steps: int = 200,
    settle: int = 50,
) -> ScrewCheck:
    """Whether the straight screw ``screw`` from ``q0`` is clear (module docstring).

    Damped least squares toward the next point of the path, ``Δq = Jᵀ(JJᵀ + μ²I)⁻¹ e +
    N k_n (q_home − q)`` (body-frame error ``e = log6(T⁻¹ T_d(s_k))`` [m, rad], ``μ = 0.01``,
    null-space projector ``N = I − J⁺J``, ``k_n = 0.02`` per step), ``s_k = k / steps``.
    """
    model = robot.model
    data = model.createData()
    fid = robot.frame_id
    q = np.array(q0, dtype=float)
    lo = np.asarray(robot.q_lower) + margin
    hi = np.asarray(robot.q_upper) - margin
    home = np.asarray(robot.q_home)
    xs = screw.x0
    from dq_taskspace.geometry.dualquat import (
        dq_error,
        dq_exp_screw,
        dq_log_screw,
        dq_mul,
        dq_to_se3,
    )

    xi = dq_log_screw(dq_error(xs, screw.target))  # the screw's body twist × time, [ω, v]

    mu2 = 1e-4
    n = robot.nv
    eye = np.eye(n)
    qdot_s_max = np.zeros(n)  # max |dq/ds| [rad]
    for k in range(1, steps + settle + 1):
        s = min(1.0, k / steps)
        Td = dq_to_se3(dq_mul(xs, dq_exp_screw(s * xi)))
        q_step = q
        for newton in range(3):  # up to 3 Newton steps toward x_d(s): linearisation error
            pin.forwardKinematics(model, data, q)
            T = pin.updateFramePlacement(model, data, fid)
            e = pin.log6(T.inverse() * Td).vector  # [lin, ang], body frame
            if newton and float(np.linalg.norm(e[:3])) <= 1e-4 and float(
                np.linalg.norm(e[3:])) <= 1e-3:  # fmt: skip
                break
            J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
            Jp = J.T @ np.linalg.inv(J @ J.T + mu2 * np.eye(6))
            dq = Jp @ e
            if newton == 0:  # the null-space pull toward home, once per path step
                dq += (eye - Jp @ J) @ (0.02 * (home - q))
            q = q + dq
            if np.any(q < lo) or np.any(q > hi):
                j = int(np.flatnonzero((q < lo) | (q > hi))[0])
                return ScrewCheck(False, f"joint {j + 1} reaches its limit at s = {s:.2f}")
        if k <= steps:
            qdot_s_max = np.maximum(qdot_s_max, np.abs(q - q_step) * steps)
            pin.forwardKinematics(model, data, q)
            ep, er = _pose_error(pin.updateFramePlacement(model, data, fid), Td)
            if ep > 5e-3 or er > 0.05:
                return ScrewCheck(False, f"the screw is not followed (error {ep * 1e3:.1f} mm, "
                                  f"{er:.3f} rad at s = {s:.2f}: a singularity)")  # fmt: skip
    pin.forwardKinematics(model, data, q)
    ep, er = _pose_error(pin.updateFramePlacement(model, data, fid), dq_to_se3(screw.target))
    if ep > 1e-3 or er > 0.01:
        return ScrewCheck(False, f"the screw ends {ep * 1e3:.1f} mm, {er:.3f} rad from the target")
    if screw.ramp > 0.0:
        # minimum jerk: peak ds/dt = 1.875 / ramp
        vmax = qdot_s_max * 1.875 / screw.ramp
        over = vmax > np.asarray(robot.v_limit)
        if np.any(over):
            j = int(np.flatnonzero(over)[0])
            return ScrewCheck(False, f"joint {j + 1} would need {vmax[j]:.2f} rad/s "
                              f"(limit {robot.v_limit[j]:.2f})")  # fmt: skip
    return ScrewCheck(True, "")


def plan_joint_route(
    robot: Robot,
    q0: ArrayLike,
    target: ArrayLike,
    *,
    min_duration: float = 0.0,
    margin: float = 0.05,
    seeds: int = 16,
    **path_kwargs: Any,
) -> JointRoute | None:
    """Plan the joint route from ``q0`` to the EE pose ``target`` (8, unit dual quaternion;
    None when no IK solution within the limits was found)."""
    from dq_taskspace.geometry.dualquat import dq_to_se3

    T = dq_to_se3(np.asarray(target, dtype=float))
    sols = solve_ik(robot, T, q0, seeds=seeds, margin=margin)
    if not sols:
        return None
    best = sols[0]
    path = JointPath(robot, q0, best.q, min_duration=min_duration, **path_kwargs)
    return JointRoute(path, best, len(sols), seeds)


class RouteChoice(NamedTuple):
    """The route :func:`choose_route` picked."""

    route: str
    """``"screw"`` or ``"joint"``."""
    trajectory: Trajectory
    """The reference: the :class:`PoseTarget` screw or the :class:`JointPath`."""
    posture: Any
    """``posture(t) -> (q, q̇, q̈)`` for the QP's posture task (the joint route), or None."""
    reason: str
    """Why this route (the screw check's finding, or the IK's failure)."""
    fallback: bool
    """True when the joint route was wanted (auto: the screw is not clear) but no IK solution
    was found, so the screw is used."""


def choose_route(
    robot: Robot, q0: ArrayLike, x_start: ArrayLike, x_target: ArrayLike, *,
    route: str = "auto", ramp: float = 1.0,
) -> RouteChoice:  # fmt: skip
    """The reference from the current posture ``q0`` (pose ``x_start``) to ``x_target``.

    ``route``: ``"screw"`` (the :class:`PoseTarget` screw, minimum-jerk over ``ramp`` s),
    ``"joint"`` (the joint route, at least ``ramp`` s long; no IK solution within the joint
    limits raises :class:`~dq_taskspace.errors.InvalidInput`), ``"auto"`` (the screw when
    :func:`screw_is_clear`, else the joint route, else, without an IK solution, the screw)."""
    if not isinstance(route, str) or route not in ROUTES:
        raise InvalidInput(f"route: expected one of {', '.join(ROUTES)}, got {route!r}",
                           name="route", value=route)  # fmt: skip
    screw = PoseTarget(x_start, x_target, ramp)
    if route == "screw":
        return RouteChoice("screw", screw, None, "the screw route was asked for", False)
    why = "the joint route was asked for"
    if route == "auto":
        chk = screw_is_clear(robot, q0, screw)
        if chk.clear:
            return RouteChoice("screw", screw, None, "the screw is clear of the joint limits",
                               False)  # fmt: skip
        why = f"the screw is not clear: {chk.reason}"
    plan = plan_joint_route(robot, q0, screw.target, min_duration=ramp)
    if plan is None:
        msg = "no inverse-kinematics solution within the joint limits (less 0.05 rad)"
        if route == "joint":
            raise InvalidInput(f"route: joint: {msg} for the target", name="route",
                               value=route)  # fmt: skip
        return RouteChoice("screw", screw, None, f"{why}; {msg}: the screw is used", True)
    path = plan.path
    return RouteChoice("joint", path, path.posture,
                       f"{why}; joint route of {path.duration:.2f} s", False)  # fmt: skip
