"""A tracking run's definition and its result: :class:`TrackSpec` (the flags of ``track``) and
:class:`TrackResult` (logs, metrics, swept volume). The run itself is
:func:`dq_taskspace.jobs.track.run_track`; its JSON, table and files are
:mod:`dq_taskspace.jobs.track_outputs`. Both are importable from :mod:`dq_taskspace.jobs.track`.

Frames: poses are unit dual quaternions ``T_base_ee`` (DESIGN.md §3); ``TrackSpec.target`` is
``[x, y, z, qw, qx, qy, qz]`` in the base frame (the command line's form).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dq_taskspace._checks import MIN_DT, MIN_PERIOD_STEPS, integer, number_in
from dq_taskspace.analysis.metrics import (
    TorqueRateStats,
    TrackMetrics,
    torque_rate,
)
from dq_taskspace.errors import InvalidInput
from dq_taskspace.geometry.dualquat import dq_from_pose7
from dq_taskspace.jobs.loop import Faults, LoopSpec, ReferenceSpec
from dq_taskspace.laws import ARM_LAWS, Law, law_class
from dq_taskspace.robot.model import Robot
from dq_taskspace.sim.arm import SimLog
from dq_taskspace.sim.plant import PlantSpec
from dq_taskspace.trajectories.trajectory import Trajectory

__all__ = ["FALLBACK_LIMIT", "TrackResult", "TrackSpec"]


#: Share of control steps whose QP failed above which a run "mostly fell back": a warning, and
#: exit status 1 from ``track`` / ``demo`` / ``run`` / ``soak``.
FALLBACK_LIMIT = 0.1


@dataclass(frozen=True)
class TrackSpec:
    """Everything that defines a tracking run (the flags of ``dq-taskspace track``)."""

    robot: str = "panda"
    """Robot name (``robots/<name>.toml``) or a path to a TOML file."""
    law: str | type[Law] = "dq"
    """A name of :data:`~dq_taskspace.laws.ARM_LAWS` (``dq`` | ``se3`` | ``geodesic``) or a
    :class:`~dq_taskspace.Law` subclass."""
    trajectory: str = "circle"
    """``pose`` | ``line`` | ``circle`` | ``figure8``."""
    target: tuple[float, ...] | None = None
    """(7,) ``[x, y, z, qw, qx, qy, qz]`` base frame, for ``pose`` [m, -]."""
    radius: float = 0.1
    """Circle / figure-eight radius [m]."""
    period: float = 5.0
    """Circle / figure-eight period [s]."""
    tilt: float = 0.3
    """Amplitude of the orientation oscillation along circle / figure-eight [rad]."""
    ramp: float = 1.0
    """Ramp-in time of the reference [s] (0 = step)."""
    velocity: tuple[float, float, float] = (0.02, 0.0, 0.0)
    """Base-frame velocity of ``line`` [m/s]."""
    duration: float = 10.0
    """Simulated time [s]."""
    dt: float = 1e-3
    """Simulation step and control period [s], at least :data:`~dq_taskspace._checks.MIN_DT`."""
    kp: tuple[float, ...] | None = None
    """(6,) proportional gains, paper order [rot, trans]; None = the robot's defaults."""
    kd: tuple[float, ...] | None = None
    """(6,) derivative gains; None = the robot's defaults."""
    q0: tuple[float, ...] | None = None
    """(nq,) initial joint positions [rad]; None = the robot's home."""
    solver: str = "osqp"
    """QP solver (``osqp`` native, or a qpsolvers backend)."""
    seed: int = 0
    """Seed of the measurement noise."""
    noise_q: float = 0.0
    """Measurement noise std on q [rad]."""
    noise_v: float = 0.0
    """Measurement noise std on v [rad/s]."""
    mass_error: float = 1.0
    """Controller-side scale of the link masses (1 = exact model)."""
    payload: float = 0.0
    """Point mass at the end effector the controller does not know [kg]."""
    delay: int = 0
    """Measurement delay in control steps."""
    torque_scale: float = 1.0
    """Scale of the torque limits, (0, 1]."""
    log_every: int = 1
    """Log one row every this many simulation steps."""
    governor: bool = True
    """Keep the controller's reference governor (a reference farther than 0.1 m / 0.5 rad from
    the arm is replaced by the pose that far along the screw toward it; see
    :class:`~dq_taskspace.TaskSpaceController`). Off: each law sees the raw error."""
    route: str = "auto"
    """Route to a pose target: ``auto`` (the straight screw when it is clear of the joint
    limits, else a joint-space route), ``screw`` or ``joint``
    (:mod:`dq_taskspace.trajectories.joint_route`); only ``auto`` and ``screw`` for the other
    trajectory kinds, which have no route choice."""
    observer: bool = True
    """Feed the generalized-momentum disturbance observer's estimate into the QP's dynamics
    (:class:`~dq_taskspace.control.observer.MomentumObserver`, gain and bound from the robot
    TOML's ``[observer]``); False: the plain model."""
    self_collision: bool = True
    """Keep the arm's bodies 1 cm apart (the whole-arm self pairs of
    :class:`~dq_taskspace.qp.constraints.WholeArmAvoidance`; ``--no-self-collision``: off)."""
    extra: dict[str, Any] = field(default_factory=dict)
    """Extra keyword arguments for the law (e.g. ``delta`` of the dq law's hysteresis)."""
    backend: str | None = None
    """``native`` (the compiled step and closed loop, :mod:`dq_taskspace.native`; the default,
    None, when built), or ``python`` (the reference implementation); see
    :attr:`~dq_taskspace.jobs.loop.LoopSpec.backend`."""
    plant: PlantSpec = field(default_factory=PlantSpec)
    """The simulated arm (:attr:`~dq_taskspace.jobs.loop.LoopSpec.plant`)."""
    friction_compensation: bool = False
    """Compensate the robot TOML's ``[friction]`` model
    (:attr:`~dq_taskspace.jobs.loop.LoopSpec.friction_compensation`)."""
    torque_rate: bool = True
    """Bound the commanded torque's rate in the QP (on by default; ``--no-torque-rate``: off;
    :attr:`~dq_taskspace.jobs.loop.LoopSpec.torque_rate`)."""

    def __post_init__(self) -> None:
        """Check every field (InvalidInput naming it) before any model is loaded: the run's
        own here, the loop's by building :meth:`loop_spec`."""
        law_class(self.law, choices=ARM_LAWS)
        number_in(self.duration, "duration", 0.0, lo_open=True)
        number_in(self.dt, "dt", MIN_DT)
        periodic = isinstance(self.trajectory, str) and self.trajectory in ("circle", "figure8")
        if periodic and isinstance(self.period, int | float) and not isinstance(self.period, bool) \
                and self.period < MIN_PERIOD_STEPS * self.dt:  # fmt: skip
            raise InvalidInput(
                f"period: {self.period!r} s is shorter than {MIN_PERIOD_STEPS} control periods "
                f"({MIN_PERIOD_STEPS} × dt = {MIN_PERIOD_STEPS * self.dt:g} s): the reference "
                "would be aliased, not tracked",
                name="period",
                value=self.period,
            )
        if self.dt > self.duration:
            raise InvalidInput(
                f"dt ({self.dt!r} s) is longer than duration ({self.duration!r} s)",
                name="dt",
                value=self.dt,
            )
        self.faults  # noqa: B018 - validates the faults before the target
        integer(self.log_every, "log_every", 1)
        if isinstance(self.trajectory, str) and self.trajectory == "pose" and self.target is None:
            raise InvalidInput("target: --trajectory pose needs --target x,y,z,qw,qx,qy,qz",
                               name="target")  # fmt: skip
        if self.target is not None:
            try:
                t = np.asarray(self.target, dtype=float)
            except (TypeError, ValueError):
                t = np.full(1, np.nan)
            if t.shape != (7,) or not np.all(np.isfinite(t)):
                raise InvalidInput(
                    f"target: expected 7 finite numbers x,y,z,qw,qx,qy,qz, got {self.target!r}",
                    name="target",
                    value=self.target,
                )
            if np.linalg.norm(t[3:]) < 1e-9:
                raise InvalidInput(f"target: the quaternion of {self.target!r} is zero",
                                   name="target", value=self.target)  # fmt: skip
        self.loop_spec()

    @property
    def faults(self) -> Faults:
        """The run's faults."""
        return Faults(
            noise_q=self.noise_q,
            noise_v=self.noise_v,
            delay=self.delay,
            seed=self.seed,
            mass_error=self.mass_error,
            payload=self.payload,
            torque_scale=self.torque_scale,
        )

    def target7(self) -> np.ndarray | None:
        """The target ``[x, y, z, qw, qx, qy, qz]`` with its quaternion normalised (None: no
        target)."""
        if self.target is None:
            return None
        t7 = np.asarray(self.target, dtype=float).copy()
        t7[3:] /= np.linalg.norm(t7[3:])
        return t7

    def loop_spec(self) -> LoopSpec:
        """The closed loop of this run (the target as a unit dual quaternion)."""
        t7 = self.target7()
        return LoopSpec(
            robot=self.robot,
            law=self.law,
            kp=self.kp,
            kd=self.kd,
            law_options=self.extra,
            reference=ReferenceSpec(
                self.trajectory,
                target=None if t7 is None else tuple(dq_from_pose7(t7).tolist()),
                radius=self.radius,
                period=self.period,
                tilt=self.tilt,
                ramp=self.ramp,
                velocity=self.velocity,
            ),
            q0=self.q0,
            dt=self.dt,
            solver=self.solver,
            governor=self.governor,
            route=self.route,
            observer=self.observer,
            self_collision=self.self_collision,
            faults=self.faults,
            log_every=self.log_every,
            backend=self.backend,
            plant=self.plant,
            friction_compensation=self.friction_compensation,
            torque_rate=self.torque_rate,
        )

    @property
    def law_name(self) -> str:
        """The law's registry name (``law`` itself, or a subclass's ``name``)."""
        return law_class(self.law).name


@dataclass(frozen=True)
class TrackResult:
    """The outcome of :func:`run_track`."""

    spec: TrackSpec
    robot: Robot
    """The plant's robot."""
    trajectory: Trajectory
    log: SimLog
    metrics: TrackMetrics
    swept: Any = None
    """The :class:`~dq_taskspace.analysis.sweep.SweptVolume` of the end effector (5 mm voxels),
    or None when not computed."""
    warnings: tuple[str, ...] = ()
    """Warnings raised during the run (e.g. a target outside the workspace)."""
    backend: str = "python"
    """The backend that ran the control steps (``native`` or ``python``)."""
    observer: Any = None
    """The :class:`~dq_taskspace.control.observer.ObserverStats` of the run (None without an
    observer)."""
    route: str | None = None
    """The route to a pose target, ``"screw"`` or ``"joint"`` (None for the other kinds)."""
    route_reason: str | None = None
    """Why that route (:func:`~dq_taskspace.trajectories.joint_route.choose_route`)."""

    notes: tuple[str, ...] = ()
    """How to read the figures (e.g. path length from a decimated log), and why the run took
    the Python backend when the default asked for the native one (:attr:`backend_note`)."""
    backend_note: str | None = None
    """Why the Python backend ran although the default (native) was asked for (the
    :class:`~dq_taskspace.errors.NativeUnsupported` reason; also first in :attr:`notes`);
    None when the backend asked for ran."""
    contacts: Any = None
    """The arm's contacts with obstacles (:class:`~dq_taskspace.sim.plant.ContactReport`, the
    MuJoCo plant), or None (the Pinocchio plant simulates no contact)."""
    clearance: Any = None
    """The raw-mesh clearance (:class:`~dq_taskspace.jobs.clearance.Clearance`) of a run with
    the whole-arm rows, or None."""

    @property
    def touched(self) -> bool:
        """Did a body come inside an obstacle or touch another body (raw meshes)?"""
        return self.clearance is not None and bool(self.clearance.messages)

    @property
    def fallback_share(self) -> float:
        """Share of the control steps whose QP failed (the safe torque was applied)."""
        return self.log.fallback_count / max(self.log.control_steps, 1)

    @property
    def torque_rate(self) -> TorqueRateStats:
        """The commanded torque's rate (:func:`~dq_taskspace.analysis.metrics.torque_rate`),
        the first step against the gravity torque of the start posture (the QP's τ_prev)."""
        r = self.robot
        tau0 = np.clip(r.gravity(self.log.q[0]), -r.tau_limit, r.tau_limit)
        return torque_rate(self.log, self.spec.dt, tau0, r.torque_rate_limit)

    @property
    def fell_back(self) -> bool:
        """Did the controller mostly fall back (share above :data:`FALLBACK_LIMIT`)?"""
        return self.fallback_share > FALLBACK_LIMIT

    @property
    def simulated_s(self) -> float:
        """Simulated time [s]: ``round(duration / dt)`` steps of ``dt``."""
        return float(self.log.t[-1])

    @property
    def swept_volume_m3(self) -> float | None:
        """Volume swept by the end-effector geometry [m³] (None when not computed)."""
        return None if self.swept is None else float(self.swept.volume_m3)
