"""The one place where the closed loop is assembled: ``build_loop(LoopSpec(...)) -> Loop``.

Every job that simulates the arm (``track``/``demo``, ``compare``, ``soak``, ``bench``, and
the scenario runner) describes its loop as a :class:`LoopSpec` and lets :func:`build_loop`
wire it up::

    robot      load_robot(spec.robot)                  (or the Robot given)
    faults     plant, controller model = fault_models(robot, mass_error, payload, torque_scale)
    reference  spec.reference.build(x0), x0 = FK(q0)   (or the Trajectory given); a pose
               target goes by spec.route (choose_route: the screw, or the joint route whose
               joint path is also the QP's posture reference)
    law        make_law(spec.law, kp, kd, **law_options)   (gains: the robot's TOML by default)
    qp         TorqueQP(controller model, dt=control period, solver): the default
               constraints, TorqueRate (spec.torque_rate, on by default) and, with
               obstacles, ObstacleAvoidance(obstacles)
    observer   MomentumObserver(controller model) when spec.observer (one per loop: its
               estimate carries over when the loop is retargeted)
    controller TaskSpaceController(controller model, law, reference, qp, governor on/off,
               observer, posture)
               backend "native": its compiled twin (dq_taskspace.native), OSQP only on the
               steps where a constraint is active (the same torques to round-off), with the
               observer and the joint route's reference and posture reference compiled too
               (the observer's memory goes back to the Python observer after each run)
    simulator  Simulator(plant, controller, dt, control period, noise, delay, seed, log_every)
               backend "native", no measurement delay, no hook: the whole loop compiled

A spec validates itself when it is built (:class:`~dq_taskspace.errors.InvalidInput` naming
the field); :func:`build_loop` adds the check that needs the robot (``q0``: nq numbers within
the joint limits) and then trusts its inputs. Without model faults the plant and the
controller share one Robot.

Frames and units: poses are unit dual quaternions ``T_base_ee`` (DESIGN.md §3); times [s],
joint positions [rad], velocities [rad/s], torques [N·m], masses [kg].
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from dq_taskspace._checks import MIN_DT, integer, number_in, real_array
from dq_taskspace.control.base import Controller
from dq_taskspace.control.controller import TaskSpaceController
from dq_taskspace.control.friction import FrictionCompensation
from dq_taskspace.control.observer import MomentumObserver
from dq_taskspace.errors import Busy, InvalidInput
from dq_taskspace.laws import Law, make_law, validate_gain
from dq_taskspace.laws.registry import law_class
from dq_taskspace.qp.constraints import (
    Constraint,
    Obstacle,
    ObstacleAvoidance,
    TorqueRate,
    WholeArmAvoidance,
    default_constraints,
)
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.robot.model import Robot, load_robot
from dq_taskspace.sim.arm import SimLog, Simulator, fault_models
from dq_taskspace.sim.plant import ContactReport, PlantSpec
from dq_taskspace.trajectories.joint_route import ROUTES, RouteChoice, choose_route
from dq_taskspace.trajectories.trajectory import KINDS, Trajectory, make_trajectory

__all__ = ["Faults", "Loop", "LoopSpec", "ReferenceSpec", "build_loop", "run_loop"]

#: The identity pose: the reference parameters are checked by building the reference there.
_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def _set(obj: Any, name: str, value: Any) -> None:
    """Store a normalised field value on a frozen dataclass (in ``__post_init__`` only)."""
    object.__setattr__(obj, name, value)


def _floats(value: Any, name: str) -> tuple[float, ...]:
    """A flat tuple of finite real floats (the form the specs keep vectors in);
    :func:`~dq_taskspace._checks.real_array` checks them."""
    return tuple(float(v) for v in real_array(value, name).reshape(-1))


@dataclass(frozen=True)
class Faults:
    """The injected faults of a run (issue 8; :mod:`dq_taskspace.sim.arm`), all off by default."""

    noise_q: float = 0.0
    """Gaussian measurement noise std on q [rad], >= 0."""
    noise_v: float = 0.0
    """Gaussian measurement noise std on v [rad/s], >= 0."""
    delay: int = 0
    """Measurement delay [control steps], integer >= 0."""
    seed: int = 0
    """Seed of the measurement noise, integer >= 0."""
    mass_error: float = 1.0
    """Controller-side scale of the link masses and inertias, in [0.1, 10] (1 = exact model; a
    model ten times off is no longer a model error but a different arm)."""
    payload: float = 0.0
    """Point mass at the end effector that only the plant has [kg], >= 0."""
    torque_scale: float = 1.0
    """Scale of the torque limits of plant and controller, in (0, 1]."""

    def __post_init__(self) -> None:
        _set(self, "noise_q", number_in(self.noise_q, "noise_q", 0.0))
        _set(self, "noise_v", number_in(self.noise_v, "noise_v", 0.0))
        _set(self, "mass_error", number_in(self.mass_error, "mass_error", 0.1, 10.0))
        _set(self, "payload", number_in(self.payload, "payload", 0.0))
        _set(self, "torque_scale",
             number_in(self.torque_scale, "torque_scale", 0.0, 1.0, lo_open=True))  # fmt: skip
        _set(self, "delay", integer(self.delay, "delay", 0))
        _set(self, "seed", integer(self.seed, "seed", 0))

    @property
    def model_errors(self) -> bool:
        """Do the plant and the controller's model differ (mass error, payload, torque scale)?"""
        return self.mass_error != 1.0 or self.payload != 0.0 or self.torque_scale != 1.0


@dataclass(frozen=True)
class ReferenceSpec:
    """A reference by kind and parameters, built from the arm's initial pose ``x0`` by
    :func:`~dq_taskspace.trajectories.trajectory.make_trajectory` (defaults: a 0.1 m circle)."""

    kind: str = "circle"
    """One of :data:`~dq_taskspace.trajectories.trajectory.KINDS`."""
    target: tuple[float, ...] | None = None
    """``pose``'s target: (8,) unit dual quaternion or (7,) ``[x, y, z, qw, qx, qy, qz]``,
    base frame [m, -]."""
    radius: float = 0.1
    """Circle / figure-eight radius [m]."""
    period: float = 5.0
    """Circle / figure-eight period [s]."""
    tilt: float = 0.3
    """Orientation oscillation amplitude along circle / figure-eight [rad]."""
    ramp: float = 1.0
    """Ramp-in time [s] (0 = step)."""
    velocity: tuple[float, float, float] = (0.02, 0.0, 0.0)
    """``line``'s base-frame velocity [m/s]."""
    plane: str = "xy"
    """Circle / figure-eight plane (base-frame axes)."""

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in KINDS:
            raise InvalidInput(
                f"trajectory: unknown kind {self.kind!r}; expected one of {', '.join(KINDS)}",
                name="trajectory",
                value=self.kind,
            )
        if self.target is not None:
            _set(self, "target", _floats(self.target, "target"))
        # the trajectory classes check their parameters: build one at the identity pose
        self.build(_IDENTITY)

    def build(self, x0: np.ndarray) -> Trajectory:
        """The reference starting at pose ``x0`` (8,)."""
        return make_trajectory(
            self.kind,
            x0,
            target=self.target,
            radius=self.radius,
            period=self.period,
            tilt=self.tilt,
            ramp=self.ramp,
            velocity=self.velocity,
            plane=self.plane,
        )


@dataclass(frozen=True)
class LoopSpec:
    """Everything that defines a closed loop: robot, law, reference, QP, controller, simulator
    and faults. Validated when built; vectors are kept as tuples of floats."""

    robot: str = "panda"
    """Robot name (``robots/<name>.toml``) or TOML path (ignored when :func:`build_loop` is
    given a Robot)."""
    law: str | type[Law] = "dq"
    """A registered law name or a :class:`~dq_taskspace.laws.base.Law` subclass."""
    kp: tuple[float, ...] | None = None
    """(6,) proportional gains, paper order [rot, trans] (one number: six equal); None = the
    robot's TOML gains."""
    kd: tuple[float, ...] | None = None
    """(6,) derivative gains; None = the robot's TOML gains."""
    law_options: Mapping[str, Any] = field(default_factory=dict)
    """Keyword arguments of the law's constructor (e.g. ``delta`` of the dq law)."""
    reference: ReferenceSpec | Trajectory = field(default_factory=ReferenceSpec)
    """The reference: a :class:`ReferenceSpec` (built from the initial pose) or a ready
    :class:`~dq_taskspace.trajectories.trajectory.Trajectory`."""
    q0: tuple[float, ...] | None = None
    """(nq,) initial joint positions [rad]; None = the robot's home posture. The arm starts
    at rest."""
    dt: float = 1e-3
    """Simulation step [s], at least :data:`~dq_taskspace._checks.MIN_DT` (10 µs)."""
    control_period: float | None = None
    """Controller period [s], an integer multiple of ``dt``; None = ``dt``."""
    solver: str = "osqp"
    """QP solver (``osqp`` native, or a qpsolvers backend)."""
    governor: bool = True
    """Keep the controller's reference governor (0.1 m / 0.5 rad); off: the law sees the raw
    error."""
    faults: Faults = field(default_factory=Faults)
    """Injected faults."""
    log_every: int = 1
    """Log one row every this many simulation steps, integer >= 1."""
    backend: str | None = None
    """``native`` (the compiled control step and closed loop, :mod:`dq_taskspace.native`),
    ``python`` (the reference implementation) or None (native when it can run the loop, else
    the Python path, with the reason in :attr:`Loop.backend_note`: the module is missing, or
    the loop uses something the native step does not implement — a user's own law or
    constraint, a qpsolvers backend). An explicit ``native`` that cannot be honoured is an
    :class:`~dq_taskspace.errors.InvalidInput` naming why."""
    obstacles: tuple[Obstacle, ...] = ()
    """Obstacles the robot's collision spheres keep their margin from (the QP then has the
    rows of :class:`~dq_taskspace.qp.constraints.ObstacleAvoidance` after the default ones)."""
    avoidance: bool = True
    """Keep the obstacles out of reach in the QP (their rows); False leaves them out of the QP
    (a test of what the plant does without avoidance: the MuJoCo plant still has them)."""
    torque_rate: bool = True
    """Bound the commanded torque's rate in the QP (:class:`~dq_taskspace.qp.constraints.
    TorqueRate`: ``|τ − τ_prev| ≤ τ̇_max Δt``, the robot TOML's ``[qp] torque_rate_limit``;
    no rows for a robot without one). On by default; the joint-limit rows then plan their
    braking for the bounded rate (:mod:`dq_taskspace.qp.constraints.joint_limits`). Off:
    ``--no-torque-rate`` (the torque may change at once)."""
    avoidance_kp: float = 100.0
    """Stiffness of the obstacle inequality [1/s²], > 0."""
    avoidance_kd: float | None = None
    """Its damping [1/s], >= 0; None = 2 √avoidance_kp (critical)."""
    self_collision: bool = False
    """Keep the arm's bodies ``self_margin`` apart (the self pairs of
    :class:`~dq_taskspace.qp.constraints.WholeArmAvoidance`); ``track``, ``demo``, ``run`` and
    ``soak`` turn it on. With collision geometry in the robot's URDF the obstacles and self
    pairs are the whole-arm rows; without, the obstacles fall back to the TOML's spheres."""
    self_margin: float = 0.01
    """Clearance between two bodies of the arm [m], >= 0."""

    route: str = "screw"
    """Route to a ``pose`` :class:`ReferenceSpec` target
    (:func:`~dq_taskspace.trajectories.joint_route.choose_route`): ``screw`` (the straight screw,
    as the comparison study runs), ``joint`` or ``auto`` (``track``, ``soak``: the screw when it
    is clear of the joint limits, else the joint route). Other references: ``screw`` or
    ``auto`` (no route choice)."""
    friction_compensation: bool = False
    """Compensate the joint friction the controller knows (the robot TOML's ``[friction]``,
    :class:`~dq_taskspace.control.friction.FrictionCompensation`): off by default, the
    controller's model has no friction."""
    plant: PlantSpec = field(default_factory=PlantSpec)
    """The simulated arm: ``PlantSpec("pinocchio")`` (the controller's own model, the default)
    or ``PlantSpec("mujoco", ...)`` (MuJoCo with the robot TOML's ``[plant]`` friction,
    damping and armature, and the obstacles as geoms; :mod:`dq_taskspace.sim.plant`)."""
    observer: bool = False
    """Feed the disturbance observer's estimate into the QP's dynamics
    (:class:`~dq_taskspace.control.observer.MomentumObserver`, the robot TOML's ``[observer]``);
    ``track``, ``demo`` and ``soak`` turn it on, the comparison study keeps the plain model."""

    def __post_init__(self) -> None:
        law_class(self.law)
        if self.backend is not None and self.backend not in ("native", "python"):
            raise InvalidInput(f"backend: expected native or python, got {self.backend!r}",
                               name="backend", value=self.backend)  # fmt: skip
        if not isinstance(self.route, str) or self.route not in ROUTES:
            raise InvalidInput(f"route: expected one of {', '.join(ROUTES)}, got {self.route!r}",
                               name="route", value=self.route)  # fmt: skip
        if self.route == "joint" and not (
            isinstance(self.reference, ReferenceSpec) and self.reference.kind == "pose"
        ):
            raise InvalidInput("route: the joint route is for pose targets (--trajectory pose)",
                               name="route", value=self.route)  # fmt: skip
        if not isinstance(self.observer, bool):
            raise InvalidInput(f"observer: expected True or False, got {self.observer!r}",
                               name="observer", value=self.observer)  # fmt: skip
        if not isinstance(self.friction_compensation, bool):
            raise InvalidInput(f"friction_compensation: expected True or False, got "
                               f"{self.friction_compensation!r}", name="friction_compensation",
                               value=self.friction_compensation)  # fmt: skip
        if not isinstance(self.torque_rate, bool):
            raise InvalidInput(f"torque_rate: expected True or False, got {self.torque_rate!r}",
                               name="torque_rate", value=self.torque_rate)  # fmt: skip
        if not isinstance(self.avoidance, bool):
            raise InvalidInput(f"avoidance: expected True or False, got {self.avoidance!r}",
                               name="avoidance", value=self.avoidance)  # fmt: skip
        if isinstance(self.plant, str):  # a plant by name, the TOML's physics
            _set(self, "plant", PlantSpec(self.plant))
        if not isinstance(self.plant, PlantSpec):
            raise InvalidInput(f"plant: expected a PlantSpec or a plant name, got {self.plant!r}",
                               name="plant", value=self.plant)  # fmt: skip
        if self.kp is not None:
            _set(self, "kp", validate_gain(self.kp, "kp"))
        if self.kd is not None:
            _set(self, "kd", validate_gain(self.kd, "kd"))
        if not isinstance(self.law_options, Mapping):
            raise InvalidInput(f"law_options: expected a mapping, got {self.law_options!r}",
                               name="law_options", value=self.law_options)  # fmt: skip
        if not isinstance(self.reference, ReferenceSpec | Trajectory):
            raise InvalidInput(
                f"reference: expected a ReferenceSpec or a Trajectory, got {self.reference!r}",
                name="reference",
                value=self.reference,
            )
        if self.q0 is not None:
            _set(self, "q0", _floats(self.q0, "q0"))
        _set(self, "dt", number_in(self.dt, "dt", MIN_DT))  # MIN_DT: _checks.py
        if self.control_period is not None:
            _set(self, "control_period",
                 number_in(self.control_period, "control_period", 0.0, lo_open=True))  # fmt: skip
        if not isinstance(self.faults, Faults):
            raise InvalidInput(f"faults: expected a Faults, got {self.faults!r}",
                               name="faults", value=self.faults)  # fmt: skip
        _set(self, "log_every", integer(self.log_every, "log_every", 1))
        _set(self, "obstacles", tuple(self.obstacles))
        for i, ob in enumerate(self.obstacles):
            if not isinstance(ob, Obstacle):
                raise InvalidInput(f"obstacles[{i}]: expected an Obstacle, got {ob!r}",
                                   name="obstacles", value=ob)  # fmt: skip
        _set(self, "avoidance_kp", number_in(self.avoidance_kp, "avoidance_kp", 0.0,
                                             lo_open=True))  # fmt: skip
        if self.avoidance_kd is not None:
            _set(self, "avoidance_kd", number_in(self.avoidance_kd, "avoidance_kd", 0.0))
        if not isinstance(self.self_collision, bool):
            raise InvalidInput(f"self_collision: expected True or False, got "
                               f"{self.self_collision!r}", name="self_collision",
                               value=self.self_collision)  # fmt: skip
        _set(self, "self_margin", number_in(self.self_margin, "self_margin", 0.0))

    @property
    def period(self) -> float:
        """The controller period [s] (``control_period``, or ``dt`` when None)."""
        return self.dt if self.control_period is None else self.control_period


@dataclass(frozen=True)
class Loop:
    """An assembled closed loop (:func:`build_loop`); :meth:`run` simulates it."""

    spec: LoopSpec
    plant: Robot
    """The simulated arm (true model: payload, torque limits)."""
    robot: Robot
    """The controller's model (mass error, torque limits); ``plant`` itself without faults."""
    law: Law
    trajectory: Trajectory
    qp: TorqueQP
    controller: Any
    """The :class:`~dq_taskspace.control.controller.TaskSpaceController`, or its native twin
    (:class:`~dq_taskspace.native.NativeController`) when ``backend`` is ``native``."""
    simulator: Simulator
    q0: np.ndarray
    """(nq,) initial joint positions [rad] (read-only)."""
    v0: np.ndarray
    """(nv,) initial joint velocities [rad/s] (zero, read-only)."""
    backend: str = "python"
    """The backend the loop runs: ``native`` or ``python``."""
    wrap: Callable[[TaskSpaceController], Controller] | None = None
    """The ``wrap`` given to :func:`build_loop` (kept by :meth:`retarget`)."""
    observer: MomentumObserver | None = None
    """The disturbance observer (None: off); shared by the controllers of retargeted loops."""
    posture: Any = None
    """``posture(t) -> (q, q̇, q̈)``, the QP's posture reference (the joint route), or None."""
    route: RouteChoice | None = None
    """The route taken to a pose target (None: not routed, e.g. a circle or a given
    Trajectory)."""
    backend_note: str | None = None
    """Why the loop runs on the Python backend although the default (native) was asked for
    (one line, e.g. ``"python backend: the law MyLaw has no native_config (a Python law)"``);
    None when it runs the backend asked for. The jobs put it in their ``notes``."""
    _running: threading.Lock = field(default_factory=threading.Lock, init=False, repr=False,
                                     compare=False)  # fmt: skip

    def run(self, duration: float, q0: Any = None, v0: Any = None, *, tau0: Any = None) -> SimLog:
        """Simulate ``duration`` seconds from ``(q0, v0)`` (default: the loop's initial state).
        ``tau0`` (nv) [N·m]: the torque the arm holds at the start, the torque-rate rows' first
        ``τ_prev`` (a run continued from another's end: that log's last torque); None: as the
        rows have it (the gravity torque of the start posture on a fresh or retargeted loop).

        The controller is not reset: a freshly built or :meth:`retarget` ed loop starts clean.
        With the native backend the whole loop is compiled (measurement noise included) unless
        the simulator has a measurement delay or a hook (then the Python loop calls the native
        step).

        One run at a time: a call while another thread runs this loop raises
        :class:`~dq_taskspace.errors.Busy` at once (build one loop per thread;
        :meth:`retarget` gives a new one).
        """
        if not self._running.acquire(blocking=False):
            raise Busy(
                f"Loop at 0x{id(self):x} ({self.plant.name}, law {self.law.name}) is busy: "
                f"another thread is running it (one run at a time; build one loop per thread)"
            )
        try:
            if tau0 is not None:
                self._hold(tau0)
            return self._run(duration, q0, v0)
        finally:
            self._running.release()

    def _hold(self, tau0: Any) -> None:
        """``tau0`` as the torque-rate rows' ``τ_prev`` on both backends."""
        tau = np.array(tau0, dtype=float).reshape(-1)
        if tau.shape != (self.robot.nv,) or not np.all(np.isfinite(tau)):
            raise InvalidInput(f"tau0: expected {self.robot.nv} finite torques [N·m], got "
                               f"{tau0!r}", name="tau0", value=tau0)  # fmt: skip
        for c in self.qp.constraints:
            if isinstance(c, TorqueRate):
                c.commanded(tau)
        if self.backend == "native":
            self.controller.hold_torque(tau)

    def _run(self, duration: float, q0: Any, v0: Any) -> SimLog:
        q0 = self.q0 if q0 is None else q0
        v0 = self.v0 if v0 is None else v0
        sim = self.simulator
        if sim.dynamics is not None:  # contacts are counted per run
            sim.dynamics.clear_contacts()
        if self.backend == "native" and not (sim.delay or sim.on_control_step is not None):
            from dq_taskspace.native import simulate

            return simulate(sim, self.controller, q0, v0, duration)
        try:
            return sim.run(q0, v0, duration)
        finally:  # the native step's observer memory back to the Python observer
            if self.backend == "native":
                self.controller.sync_observer()

    def contacts(self) -> ContactReport | None:
        """The arm's contacts with obstacles in the last :meth:`run` (the MuJoCo plant), or
        None when the plant simulates no contact (the Pinocchio plant)."""
        dyn = self.simulator.dynamics
        return None if dyn is None else dyn.contacts()

    def retarget(self, trajectory: Trajectory, posture: Any = None) -> Loop:
        """The same loop (robots, law, QP, observer, simulator settings) tracking
        ``trajectory`` (with the QP's posture reference ``posture``, or toward home), with a
        new controller: the law's memory, the QP's warm start and its torque-rate ``τ_prev``
        are reset (the first step starts from the gravity torque), the observer's estimate is
        kept (the arm's state carries over)."""
        if not isinstance(trajectory, Trajectory):
            raise InvalidInput(f"trajectory: expected a Trajectory, got {trajectory!r}",
                               name="trajectory", value=trajectory)  # fmt: skip
        for c in self.qp.constraints:  # a new controller's first step: from the gravity
            if isinstance(c, TorqueRate):  # torque (the native step's new core does the same)
                c.reset()
        controller, simulator, backend, note = _control(
            self.spec, self.plant, self.robot, self.law, trajectory, self.qp,
            self.simulator.on_control_step, self.wrap, self.observer, posture,
            self.simulator.dynamics,
        )  # fmt: skip
        return replace(self, trajectory=trajectory, controller=controller, simulator=simulator,
                       backend=backend, posture=posture, route=None,
                       backend_note=note)  # fmt: skip

    def route_to(self, q: Any, target: Any, *, ramp: float, route: str | None = None) -> Loop:
        """:meth:`retarget` to the pose ``target`` (8, or 7 ``[x, y, z, qw, qx, qy, qz]``) from
        the posture ``q`` along ``route`` (default: the spec's; see
        :func:`~dq_taskspace.trajectories.joint_route.choose_route`, ``ramp`` [s])."""
        q = np.asarray(q, dtype=float)
        choice = choose_route(self.robot, q, self.robot.ee_pose(q), target,
                              route=self.spec.route if route is None else route,
                              ramp=ramp)  # fmt: skip
        return replace(self.retarget(choice.trajectory, choice.posture), route=choice)


def check_q0(robot: Robot, q: tuple[float, ...]) -> np.ndarray:
    a = np.array(q, dtype=float)
    if a.shape != (robot.nq,):
        raise InvalidInput(
            f"q0: expected {robot.nq} finite joint positions for {robot.name}, got {list(q)!r}",
            name="q0",
            value=q,
        )
    out = (a < robot.q_lower) | (a > robot.q_upper)
    if np.any(out):
        j = int(np.flatnonzero(out)[0])
        raise InvalidInput(
            f"q0: joint {j + 1} = {a[j]:g} rad is outside its limits "
            f"[{robot.q_lower[j]:g}, {robot.q_upper[j]:g}]",
            name="q0",
            value=q,
        )
    return a


def _control(
    spec: LoopSpec,
    plant: Robot,
    robot: Robot,
    law: Law,
    trajectory: Trajectory,
    qp: TorqueQP,
    on_control_step: Callable[[float, np.ndarray], None] | None,
    wrap: Callable[[TaskSpaceController], Controller] | None = None,
    observer: MomentumObserver | None = None,
    posture: Any = None,
    dynamics: Any = None,
) -> tuple[Any, Simulator, str, str | None]:
    off = {} if spec.governor else {"max_position_error": None, "max_rotation_error": None}
    friction = FrictionCompensation(robot) if spec.friction_compensation else None
    controller, backend, note = _backend(
        TaskSpaceController(
            robot, law, trajectory, qp, observer=observer, posture=posture, friction=friction, **off
        ),
        spec.backend,
    )
    if wrap is not None and backend != "python":
        raise InvalidInput("wrap: a wrapped controller runs on the python backend only "
                           "(the native loop never calls it)", name="wrap")  # fmt: skip
    f = spec.faults
    # the plant's sensor noise (PlantSpec.noise), or the injected fault's
    nq, nv = spec.plant.noise_of(plant)
    simulator = Simulator(
        plant,
        controller if wrap is None else wrap(controller),
        dynamics=dynamics,
        dt=spec.dt,
        control_period=spec.period,
        noise_q=f.noise_q or nq,
        noise_v=f.noise_v or nv,
        delay=f.delay,
        seed=f.seed,
        log_every=spec.log_every,
        on_control_step=on_control_step,
    )
    return controller, simulator, backend, note


def _backend(controller: TaskSpaceController, backend: str | None) -> tuple[Any, str, str | None]:
    """The controller of the backend, its name and the note saying why the native backend
    was not taken (None when the backend asked for runs; see :attr:`LoopSpec.backend`)."""
    from dq_taskspace.native import (
        NativeUnsupported,
        native_controller,
        resolve_backend,
        unavailable_reason,
    )

    if backend == "python":
        return controller, "python", None
    if resolve_backend(backend) == "python":  # the module is missing (warned)
        return controller, "python", f"python backend: {unavailable_reason()}"
    try:  # OSQP only on the steps with an active constraint (the same τ, DESIGN.md §5)
        return native_controller(controller, unconstrained_first=True), "native", None
    except NativeUnsupported as e:
        if backend is not None:  # asked for explicitly: refused, naming why
            raise InvalidInput(f"backend: native cannot run this loop: {e}", name="backend",
                               value=backend) from None  # fmt: skip
        return controller, "python", f"python backend: {e}"


def build_loop(
    spec: LoopSpec,
    *,
    robot: Robot | None = None,
    on_control_step: Callable[[float, np.ndarray], None] | None = None,
    wrap: Callable[[TaskSpaceController], Controller] | None = None,
) -> Loop:
    """Assemble the closed loop of ``spec`` (module docstring).

    Args:
        spec: the loop.
        robot: a loaded Robot to use instead of loading ``spec.robot`` (the nominal model;
            the faults are applied to it).
        on_control_step: ``f(t, q)`` called before each control step (a live viewer), or None.
        wrap: ``wrap(controller) -> Controller``: the simulator drives what it returns (a
            recorder around the loop's controller, e.g. the comparison study's probe of the
            QP bounds; python backend only); :attr:`Loop.controller` stays the inner
            controller. None: no wrapper.
    """
    if not isinstance(spec, LoopSpec):
        raise InvalidInput(f"spec: expected a LoopSpec, got {spec!r}", name="spec", value=spec)
    base = robot if robot is not None else load_robot(spec.robot)
    f = spec.faults
    if f.model_errors:
        plant, ctrl_robot = fault_models(
            base, mass_error=f.mass_error, payload=f.payload, torque_scale=f.torque_scale
        )
    else:
        plant = ctrl_robot = base
    q0 = base.q_home.copy() if spec.q0 is None else check_q0(base, spec.q0)
    v0 = np.zeros(base.nv)
    ref = spec.reference
    x0 = base.state(q0, v0).x
    posture = choice = None
    if isinstance(ref, ReferenceSpec) and ref.kind == "pose" and ref.target is not None:
        choice = choose_route(base, q0, x0, ref.target, route=spec.route, ramp=ref.ramp)
        trajectory, posture = choice.trajectory, choice.posture
    else:
        trajectory = ref.build(x0) if isinstance(ref, ReferenceSpec) else ref
    kp = base.config.kp if spec.kp is None else spec.kp
    kd = base.config.kd if spec.kd is None else spec.kd
    law = make_law(spec.law, kp, kd, **spec.law_options)
    # the default constraints, the torque rate (the robot's limit; no rows without one), then
    # the obstacle / whole-arm rows
    constraints = default_constraints() + ((TorqueRate(),) if spec.torque_rate else ())
    avoid = avoidance_constraint(spec, ctrl_robot)
    if avoid is not None:
        constraints = (*constraints, avoid)
    qp = TorqueQP(ctrl_robot, dt=spec.period, solver=spec.solver, constraints=constraints)
    observer = MomentumObserver(ctrl_robot, dt=spec.period) if spec.observer else None
    dynamics = None  # the MuJoCo plant, one per loop (its retargeted loops drive it too)
    if spec.plant.kind == "mujoco":
        from dq_taskspace.sim.plant import MujocoPlant

        dynamics = MujocoPlant(plant, spec.obstacles, **spec.plant.overrides)
    controller, simulator, backend, note = _control(spec, plant, ctrl_robot, law, trajectory, qp,
                                                    on_control_step, wrap, observer,
                                                    posture, dynamics)  # fmt: skip
    q0.setflags(write=False)
    v0.setflags(write=False)
    return Loop(spec, plant, ctrl_robot, law, trajectory, qp, controller, simulator, q0, v0,
                backend, wrap, observer, posture, choice, note)  # fmt: skip


def collision_model(spec: LoopSpec, robot: Robot) -> str:
    """Which avoidance rows the loop of ``spec`` has: ``whole_arm`` (the robot's collision
    meshes, hulled), ``spheres`` (the TOML's ``[[collision_sphere]]`` fallback) or ``none``."""
    if not spec.avoidance or not (spec.obstacles or spec.self_collision):
        return "none"
    if robot.collision_model.ngeoms > 0:
        return "whole_arm"
    return "spheres" if spec.obstacles else "none"


def avoidance_constraint(spec: LoopSpec, robot: Robot) -> Constraint | None:
    """The avoidance rows of :func:`collision_model` (None: none)."""
    which = collision_model(spec, robot)
    if which == "whole_arm":
        return WholeArmAvoidance(spec.obstacles, self_collision=spec.self_collision,
                                 self_margin=spec.self_margin, kp=spec.avoidance_kp,
                                 kd=spec.avoidance_kd)  # fmt: skip
    if which == "spheres":
        return ObstacleAvoidance(spec.obstacles, kp=spec.avoidance_kp, kd=spec.avoidance_kd)
    return None


def run_loop(spec: LoopSpec, duration: float, *, robot: Robot | None = None) -> SimLog:
    """``build_loop(spec, robot=robot).run(duration)``: simulate ``duration`` seconds."""
    return build_loop(spec, robot=robot).run(duration)
