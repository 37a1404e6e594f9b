"""Soak test: random reachable targets one after another, checked after each (issue 8).

``run_soak(SoakSpec(minutes=M))`` drives the arm in closed loop (the same law -> torque QP ->
Pinocchio ABA loop as ``track``) through a sequence of random pose targets for ``M`` minutes
of **simulated** time. Each target is the end-effector pose ``T_base_ee = FK(q_t)`` of a random
joint configuration ``q_t`` drawn uniformly inside the joint limits shrunk by ``margin`` rad,
so it is kinematically reachable; targets whose origin lies below ``min_height`` or within
``min_radius`` of the base z axis (under the table, inside the arm's own base) are redrawn.
With the self-collision rows on, so is a target whose joint route ends at an inverse-kinematics
solution closer than ``self_margin`` to self-contact on the raw meshes (the rows would hold the
arm off it, short of the target; up to :data:`REDRAWS` times, counted in
:attr:`SoakResult.redrawn_self_contact`).
Each target is approached along the shortest screw (ScLERP, minimum-jerk timing over ``ramp``
seconds) from the pose where the previous one left the arm, and held until ``hold`` seconds
have passed; the state (q, v) carries over from one target to the next, and so does the
controller (:meth:`~dq_taskspace.control.controller.TaskSpaceController.retarget`: the law's
memory is reset per target, the disturbance observer's estimate and the QP's warm start are
kept).

After every target the log of every simulation step is checked:

* **finite**: q, v, τ and the end-effector pose are finite (a non-finite state also aborts
  the simulator with :class:`~dq_taskspace.errors.SimulationError`, counted as a NaN failure);
* **torque limits**: ``|τ_i| <= τ_max,i (1 + 1e-9)`` (the metrics' rule);
* **joint limits**: ``q_lo - 1e-6 <= q <= q_hi + 1e-6`` rad and ``|v_i| <= v_max,i (1 + 1e-6)``;
* **memory steady**: the process's resident set size (RSS, ``/proc/self/statm``; the peak RSS
  of ``getrusage`` where there is no ``/proc``) after each target must stay within
  ``memory_limit_mb`` of its value after the first ``warmup_targets`` targets (the warm-up
  fills the allocator's pools and the solvers' workspaces). A leak of a few kB per control
  step would break this within a minute of simulated time; the logs of one target (a few MB)
  are freed before the next one.

QP fallbacks (safe torque) and targets not reached within ``reach_tol_m`` / ``reach_tol_rad``
by the end of their hold are counted and reported but are not failures: a random target may
lie where the torque or joint limits do not let the arm settle in time. Any failure makes
:attr:`SoakResult.passed` false (``dq-taskspace soak`` exits 1); so does a soak whose QP failed
in more than :data:`~dq_taskspace.jobs.track.FALLBACK_LIMIT` (10 %) of all its control steps,
as in ``track`` and ``run``: the controller mostly applied the safe torque, so the soak did not
exercise it; a :class:`~dq_taskspace.jobs.track.FallbackWarning` and
:attr:`SoakResult.warnings` say so (:func:`~dq_taskspace.jobs.track.fallback_message`).
"""

from __future__ import annotations

import math
import resource
import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from dq_taskspace._checks import integer, number_in
from dq_taskspace.errors import InvalidInput, SimulationError
from dq_taskspace.laws import ARM_LAWS, Law, law_class
from dq_taskspace.sim.plant import PlantSpec

if TYPE_CHECKING:  # pragma: no cover
    from dq_taskspace.jobs.loop import LoopSpec

__all__ = [
    "SoakResult",
    "SoakSpec",
    "TargetRecord",
    "reachable_configuration",
    "rss_mb",
    "run_soak",
    "soak_json",
]

#: The soak's loop has a pose reference (so that every route applies, the joint route
#: included); this one only stands for its kind: each target's pose replaces it when it is run.
_ANY_POSE = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)

#: Redraws of a target whose joint route ends in self-contact (then the last one is run).
REDRAWS = 20
#: Relative slack on the torque limits (as in :mod:`dq_taskspace.analysis.metrics`).
TORQUE_RTOL = 1e-9
#: Slack on the joint position limits [rad].
Q_TOL = 1e-6
#: Relative slack on the joint velocity limits.
V_RTOL = 1e-6


def rss_mb() -> float:
    """Current resident set size of this process [MB] (peak RSS where /proc is missing)."""
    statm = Path("/proc/self/statm")
    try:
        pages = int(statm.read_text().split()[1])
        return pages * resource.getpagesize() / 2**20
    except (OSError, ValueError, IndexError):  # pragma: no cover - non-Linux
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


@dataclass(frozen=True)
class SoakSpec:
    """A soak run (the flags of ``dq-taskspace soak``)."""

    minutes: float = 10.0
    """Simulated time [min], > 0 (fractions allowed)."""
    robot: str = "panda"
    """Robot name (``robots/<name>.toml``) or TOML path."""
    law: str | type[Law] = "dq"
    """A name of :data:`~dq_taskspace.laws.ARM_LAWS` or a :class:`~dq_taskspace.Law` subclass."""
    seed: int = 0
    """Seed of the target sequence."""
    hold: float = 3.0
    """Time per target [s] (ramp + settling)."""
    ramp: float = 1.5
    """Minimum-jerk approach time of each target [s], < hold."""
    dt: float = 1e-3
    """Simulation step = control period [s]."""
    margin: float = 0.2
    """Joint-limit margin of the random configurations [rad]."""
    min_height: float = 0.15
    """Lowest admissible target height above the base [m]."""
    min_radius: float = 0.25
    """Smallest admissible target distance from the base z axis [m]."""
    memory_limit_mb: float = 64.0
    """Largest admissible RSS growth after the warm-up [MB]."""
    warmup_targets: int = 2
    """Targets run before the RSS baseline is taken."""
    reach_tol_m: float = 0.005
    """A target counts as reached when the final position error is below this [m] ..."""
    reach_tol_rad: float = 0.05
    """... and the final orientation error below this [rad]."""
    route: str = "auto"
    """Route to each target: ``auto`` (the straight screw when it is clear of the joint limits,
    else the joint route), ``screw`` or ``joint``
    (:func:`~dq_taskspace.trajectories.joint_route.choose_route`; the joint route takes at least
    ``ramp``)."""
    observer: bool = True
    """Feed the disturbance observer's estimate into the QP's dynamics (one observer for the
    whole run: its estimate carries over from target to target, like the arm's state)."""
    self_collision: bool = True
    """Self-collision rows (the whole-arm self pairs); each target's log is then measured on
    the raw meshes and a contact (self distance ≤ 0) is a failure of that target."""
    backend: str | None = None
    """``native``, ``python`` or None (native when built), as
    :attr:`~dq_taskspace.jobs.loop.LoopSpec.backend`."""
    plant: PlantSpec = field(default_factory=PlantSpec)
    """The simulated arm (:attr:`~dq_taskspace.jobs.loop.LoopSpec.plant`)."""
    friction_compensation: bool = False
    """Compensate the robot TOML's ``[friction]`` model (as ``track``)."""
    torque_rate: bool = True
    """Bound the torque rate in the QP (``LoopSpec.torque_rate``; on by default,
    ``--no-torque-rate``: off). The commanded torque's rate is checked either way: a step
    beyond the robot's ``torque_rate_limit`` is a failure of its target."""

    def __post_init__(self) -> None:
        """Check every field (InvalidInput naming it): the soak's own here, the loop's by
        building :meth:`loop_spec` (as :class:`~dq_taskspace.jobs.track.TrackSpec` does)."""
        for name in ("minutes", "hold", "dt", "memory_limit_mb", "reach_tol_m", "reach_tol_rad"):
            number_in(getattr(self, name), name, 0.0, lo_open=True)
        for name in ("ramp", "margin", "min_height", "min_radius"):
            number_in(getattr(self, name), name, 0.0)
        if self.ramp >= self.hold:
            raise InvalidInput(
                f"ramp ({self.ramp!r} s) must be shorter than hold ({self.hold!r} s)",
                name="ramp",
                value=self.ramp,
            )
        if self.dt > self.hold:
            raise InvalidInput(f"dt ({self.dt!r} s) is longer than hold ({self.hold!r} s)",
                               name="dt", value=self.dt)  # fmt: skip
        law_class(self.law, choices=ARM_LAWS)
        for name in ("seed", "warmup_targets"):
            integer(getattr(self, name), name, 0)
        self.loop_spec()

    def loop_spec(self) -> LoopSpec:
        """The closed loop of this soak: its reference a pose target, each target's, set when
        it is run (so that every route applies, the joint route included)."""
        from dq_taskspace.jobs.loop import LoopSpec, ReferenceSpec

        return LoopSpec(robot=self.robot, law=self.law, dt=self.dt, route=self.route,
                        reference=ReferenceSpec(kind="pose", target=_ANY_POSE),
                        observer=self.observer, backend=self.backend,
                        self_collision=self.self_collision, plant=self.plant,
                        friction_compensation=self.friction_compensation,
                        torque_rate=self.torque_rate)  # fmt: skip

    @property
    def law_name(self) -> str:
        """The law's registry name (``law`` itself, or a subclass's ``name``)."""
        return law_class(self.law).name


class TargetRecord(NamedTuple):
    """The outcome of one target."""

    index: int
    """0-based index in the sequence."""
    target: tuple[float, ...]
    """(7,) ``[x, y, z, qw, qx, qy, qz]`` base frame [m, -]."""
    duration_s: float
    """Simulated time spent on this target [s]."""
    final_position_error_m: float
    """``|t − t_d|`` at the end of the hold [m]."""
    final_orientation_error_rad: float
    """Rotation angle of ``q_d* q`` at the end of the hold [rad]."""
    reached: bool
    """Both final errors within the spec's tolerances."""
    max_speed_ratio: float
    """``max_t,i |v_i| / v_max,i`` over the target."""
    final_speed: float
    """``max_i |v_i|`` at the end of the hold [rad/s] (small: the arm came to rest)."""
    max_torque_ratio: float
    """``max_t,i |τ_i| / τ_max,i`` over the target."""
    qp_fallbacks: int
    """Control steps that used the safe torque."""
    rss_mb: float
    """Resident set size after the target [MB]."""
    failures: tuple[str, ...]
    """What failed on this target (empty when all checks passed)."""
    route: str = "screw"
    """The route taken to it (``"screw"`` or ``"joint"``)."""
    qp_inaccurate: int = 0
    """Control steps whose QP answer was used unverified (status ``"inaccurate"``)."""


@dataclass(frozen=True)
class SoakResult:
    """Counts of a soak run; :attr:`passed` is false on any failure."""

    spec: SoakSpec
    robot: str
    targets: int
    """Targets run."""
    reached: int
    """Targets reached within the tolerances by the end of their hold."""
    simulated_s: float
    steps: int
    """Simulation steps (= control steps)."""
    nan_count: int
    """Targets with a non-finite state, torque or pose."""
    torque_limit_violations: int
    """(step, joint) pairs with ``|τ| > τ_max (1 + 1e-9)``."""
    position_limit_violations: int
    """(step, joint) pairs outside ``[q_lo, q_hi]`` by more than 1e-6 rad."""
    velocity_limit_violations: int
    """(step, joint) pairs with ``|v| > v_max (1 + 1e-6)``."""
    qp_fallbacks: int
    max_speed_ratio: float
    max_final_speed: float
    """Largest ``max_i |v_i|`` at the end of a hold [rad/s]."""
    max_torque_ratio: float
    worst_final_position_error_m: float
    rss_baseline_mb: float
    """RSS after the warm-up targets [MB]."""
    rss_final_mb: float
    rss_max_growth_mb: float
    """Largest RSS rise above the baseline seen after any target [MB]."""
    memory_failures: int
    """Targets after which the RSS growth exceeded the limit."""
    failures: tuple[str, ...]
    records: tuple[TargetRecord, ...]
    routes: dict[str, int] | None = None
    """Targets approached by each route."""
    backend: str = "python"
    """The backend the loop ran (``native`` or ``python``)."""
    qp_inaccurate: int = 0
    """Control steps whose QP answer was used unverified (status ``"inaccurate"``: OSQP's
    answer, its refinement did not verify)."""
    warnings: tuple[str, ...] = ()
    """The fallback warning when the QP failed in more than 10 % of the control steps."""
    backend_note: str | None = None
    """Why the Python backend ran although the default (native) was asked for (None when the
    backend asked for ran); also the JSON's ``notes``."""
    min_self_distance_m: float | None = None
    """Smallest raw-mesh distance of a self pair over the run [m] (None: not measured)."""
    closest_self: dict[str, Any] | None = None
    """Where: ``{target, links, t_s}`` (``t_s`` from that target's start)."""
    self_collisions: int = 0
    """Targets during which two bodies touched (self distance ≤ 0): failures."""
    torque_rate_max_nm_s: float = 0.0
    """Largest commanded torque rate ``|τ_k − τ_{k−1}| / Δt`` over the run [N·m/s], target
    changes included."""
    torque_rate_violations: int = 0
    """(control step, joint) pairs above the robot's ``torque_rate_limit`` (1e-3 slack)."""
    redrawn_self_contact: int = 0
    """Targets not run but redrawn: their joint route ended at an IK solution within
    ``self_margin`` of self-contact (the rows would hold the arm off it, short of the target)."""

    @property
    def fallback_share(self) -> float:
        """Share of all control steps whose QP failed (the safe torque was applied)."""
        return self.qp_fallbacks / max(self.steps, 1)

    @property
    def fell_back(self) -> bool:
        """Did the controller mostly fall back (share above
        :data:`~dq_taskspace.jobs.track.FALLBACK_LIMIT`)?"""
        from dq_taskspace.jobs.track import FALLBACK_LIMIT

        return self.fallback_share > FALLBACK_LIMIT

    @property
    def passed(self) -> bool:
        """No check failed and the controller did not mostly fall back."""
        return not self.failures and not self.fell_back


def reachable_configuration(
    robot: Any, rng: np.random.Generator, *, margin: float = 0.2, min_height: float = 0.15,
    min_radius: float = 0.25, draws: int = 200,
) -> np.ndarray | None:  # fmt: skip
    """(nq,) a uniform random configuration within the joint limits less ``margin`` [rad]
    whose EE origin is at least ``min_height`` [m] above the base and ``min_radius`` [m] from
    its z axis, redrawn up to ``draws`` times (None when none qualifies). The soak's sampler
    (and that of the random pose targets of issue 12)."""
    from dq_taskspace.geometry.dualquat import dq_translation

    for _ in range(draws):
        q = robot.random_configuration(rng, margin=margin)
        t = dq_translation(robot.ee_pose(q))
        if t[2] >= min_height and math.hypot(t[0], t[1]) >= min_radius:
            return q
    return None  # pragma: no cover - only for odd robots


def _sample_target(robot: Any, rng: np.random.Generator, spec: SoakSpec) -> np.ndarray:
    """(8,) FK of a :func:`reachable_configuration` (the home pose if none in 200 draws)."""
    q = reachable_configuration(robot, rng, margin=spec.margin, min_height=spec.min_height,
                                min_radius=spec.min_radius)  # fmt: skip
    return robot.ee_pose(robot.q_home if q is None else q)


class _SelfContacts:
    """The soak's self-collision figures: after each target, the smallest distance between
    the arm's own raw collision meshes over that target's log (jobs/clearance.py), when the
    whole-arm rows ran (``enabled`` and the robot has collision meshes)."""

    def __init__(self, robot: Any, enabled: bool) -> None:
        self.robot, self.enabled = robot, enabled
        self.raw: Any = None  # the raw meshes, loaded on the first check
        self.min_m, self.hits = math.inf, 0  # smallest self distance [m], targets in contact
        self.where: tuple[int, dict[str, Any]] | None = None  # (target, closest_self)
        self.redrawn = 0  # targets redrawn: their joint route ended in self-contact

    def _on(self, loop: Any) -> bool:
        from dq_taskspace.jobs.loop import collision_model

        return self.enabled and collision_model(loop.spec, loop.robot) == "whole_arm"

    def _raw(self) -> Any:
        from dq_taskspace.robot.geometry import ArmGeometry, RawMeshes

        if self.raw is None:
            self.raw = RawMeshes(ArmGeometry(self.robot))
        return self.raw

    def route_clear(self, loop: Any) -> bool:
        """Does ``loop``'s route end clear of self-contact? A joint route ends at its IK
        solution: every self pair's raw-mesh distance there must be at least the loop's
        ``self_margin`` (the rows keep that much; a route ending closer cannot be followed to
        its end). A screw route, or no self rows: True."""
        route = loop.route
        if not self._on(loop) or route is None or route.posture is None:
            return True
        raw = self._raw()
        raw.place(route.posture(route.trajectory.duration)[0])
        margin = loop.spec.self_margin
        return all(raw.body_body(i, j) >= margin for i, j in raw.arm.self_pairs)

    def check(self, index: int, loop: Any, log: Any, fails: list[str]) -> None:
        """Measure target ``index``'s log; a contact (distance ≤ 0) is appended to ``fails``."""
        from dq_taskspace.jobs.clearance import measure_clearance

        if not self._on(loop):
            return
        c = measure_clearance(self.robot, (), log.t, log.q, raw=self._raw())
        d = c.min_self_distance_m
        if d is not None and d < self.min_m:
            self.min_m, self.where = d, (index, c.closest_self)
        if d is not None and d <= 0.0:
            self.hits += 1
            fails.append(f"target {index}: {c.messages[-1]}")

    def closest(self) -> dict[str, Any]:
        """The JSON's ``closest_self``: the target and the pair's ``links`` and ``t_s``."""
        assert self.where is not None
        return {"target": self.where[0], **self.where[1]}


class _RateCheck:
    """The soak's torque-rate figures: each target's commanded torque against the one before
    (the first against the previous target's last torque, the run's first against the gravity
    torque of home; :func:`~dq_taskspace.analysis.metrics.torque_rate`). A step beyond the
    robot's ``torque_rate_limit`` fails its target when the QP has the rate rows."""

    def __init__(self, robot: Any, spec: SoakSpec) -> None:
        self.robot, self.dt, self.enforced = robot, spec.dt, spec.torque_rate
        self.tau = robot.gravity(robot.q_home)  # the torque held before the next target
        self.max_nm_s, self.violations = 0.0, 0

    def check(self, index: int, log: Any, fails: list[str]) -> None:
        from dq_taskspace.analysis.metrics import torque_rate

        r = torque_rate(log, self.dt, self.tau, self.robot.torque_rate_limit)
        self.tau = np.array(log.tau[-1], dtype=float)
        if r.max_nm_s is not None and math.isfinite(r.max_nm_s):
            self.max_nm_s = max(self.max_nm_s, r.max_nm_s)
        if r.violations:
            self.violations += r.violations
            if self.enforced:
                fails.append(f"target {index}: {r.violations} torque-rate violations "
                             f"(max {r.max_nm_s:.0f} N·m/s)")  # fmt: skip


def _next_target(
    loop: Any, loop_spec: Any, robot: Any, rng: np.random.Generator, spec: SoakSpec,
    q: np.ndarray, ramp: float, selfcheck: _SelfContacts,
) -> tuple[Any, np.ndarray]:  # fmt: skip
    """The next target and the loop routed to it from ``q`` (built on the first target); a
    target whose joint route ends in self-contact is redrawn (:meth:`_SelfContacts.route_clear`,
    up to :data:`REDRAWS` times)."""
    from dq_taskspace.jobs.loop import build_loop
    from dq_taskspace.trajectories.trajectory import PoseTarget

    for _ in range(REDRAWS + 1):
        x_target = _sample_target(robot, rng, spec)
        if loop is None:  # the first target: build the loop once (as given: routed below)
            first = PoseTarget(robot.ee_pose(q), x_target, ramp)
            loop = build_loop(replace(loop_spec, reference=first, route="screw"), robot=robot)
        loop = loop.route_to(q, x_target, ramp=ramp, route=spec.route)
        if selfcheck.route_clear(loop):
            break
        selfcheck.redrawn += 1
    return loop, x_target


def run_soak(
    spec: SoakSpec, *, progress: Callable[[TargetRecord], None] | None = None
) -> SoakResult:
    """Run the soak of ``spec``; ``progress`` is called with each target's record."""
    if not isinstance(spec, SoakSpec):
        raise InvalidInput(f"spec: expected a SoakSpec, got {spec!r}", name="spec", value=spec)
    from dq_taskspace.geometry.dualquat import dq_to_xyzquat
    from dq_taskspace.jobs.loop import Loop
    from dq_taskspace.robot.model import load_robot

    robot = load_robot(spec.robot)
    loop_spec = spec.loop_spec()
    loop: Loop | None = None  # built on the first target, then retargeted (same law, QP and
    # observer: its estimate carries over from target to target, like the arm's state)
    rng = np.random.default_rng(spec.seed)
    lim, vlim, qlo, qhi = robot.tau_limit, robot.v_limit, robot.q_lower, robot.q_upper

    total = spec.minutes * 60.0
    q, v = robot.q_home.copy(), np.zeros(robot.nv)
    elapsed = 0.0
    steps = 0
    records: list[TargetRecord] = []
    routes = {"screw": 0, "joint": 0}
    failures: list[str] = []
    nan_count = tau_viol = q_viol = v_viol = fallbacks = inaccurate = mem_fail = 0
    speed_max = torque_max = 0.0
    worst_pe = 0.0
    baseline = rss_mb()
    growth_max = 0.0
    index = 0
    selfcheck, ratecheck = _SelfContacts(robot, spec.self_collision), _RateCheck(robot, spec)
    while total - elapsed > 0.5 * spec.dt:
        seg = min(spec.hold, total - elapsed)
        ramp = min(spec.ramp, 0.5 * seg)
        loop, x_target = _next_target(loop, loop_spec, robot, rng, spec, q, ramp, selfcheck)
        xyzq = dq_to_xyzquat(x_target)
        target7 = (*xyzq[:3].tolist(), float(xyzq[6]), *xyzq[3:6].tolist())
        route = loop.route.route if loop.route is not None else "screw"
        routes[route] += 1
        fails: list[str] = []
        try:
            log = loop.run(seg, q, v, tau0=ratecheck.tau)
        except SimulationError as e:
            nan_count += 1
            fails.append(f"target {index}: {e}")
            log = None
        lost = log is None
        if log is not None:
            arrays = (log.q, log.v, log.tau, log.x)
            if not all(np.all(np.isfinite(a)) for a in arrays):
                nan_count += 1
                fails.append(f"target {index}: non-finite state, torque or pose")
            n_tau = int(np.count_nonzero(np.abs(log.tau) > lim * (1.0 + TORQUE_RTOL)))
            n_q = int(np.count_nonzero((log.q < qlo - Q_TOL) | (log.q > qhi + Q_TOL)))
            n_v = int(np.count_nonzero(np.abs(log.v) > vlim * (1.0 + V_RTOL)))
            for n, what in ((n_tau, "torque"), (n_q, "joint position"), (n_v, "joint velocity")):
                if n:
                    fails.append(f"target {index}: {n} {what}-limit violations")
            tau_viol += n_tau
            q_viol += n_q
            v_viol += n_v
            selfcheck.check(index, loop, log, fails)
            ratecheck.check(index, log, fails)
            fallbacks += log.fallback_count
            inaccurate += log.qp_inaccurate_count
            steps += log.control_steps
            sr = float(np.max(np.abs(log.v) / vlim))
            vf = float(np.max(np.abs(log.v[-1])))
            tr = float(np.max(np.abs(log.tau) / lim))
            pe, re = float(log.pos_err[-1]), float(log.rot_err[-1])
            q, v = log.q[-1].copy(), log.v[-1].copy()
            fb, ia = log.fallback_count, log.qp_inaccurate_count
            log = arrays = None  # free the logs before the memory check
        else:
            sr = tr = pe = re = vf = math.nan
            fb = ia = 0
        elapsed += seg
        rss = rss_mb()
        if index + 1 == spec.warmup_targets:
            baseline = rss
        elif index + 1 > spec.warmup_targets:
            growth = rss - baseline
            growth_max = max(growth_max, growth)
            if growth > spec.memory_limit_mb:
                mem_fail += 1
                fails.append(
                    f"target {index}: RSS grew {growth:.1f} MB above the {baseline:.1f} MB "
                    f"baseline (limit {spec.memory_limit_mb:g} MB)"
                )
        reached = pe <= spec.reach_tol_m and re <= spec.reach_tol_rad
        rec = TargetRecord(index, target7, seg, pe, re, bool(reached), sr, vf, tr, fb, rss,
                           tuple(fails), route, ia)  # fmt: skip
        records.append(rec)
        failures.extend(fails)
        speed_max = max(speed_max, sr) if math.isfinite(sr) else speed_max
        torque_max = max(torque_max, tr) if math.isfinite(tr) else torque_max
        worst_pe = max(worst_pe, pe) if math.isfinite(pe) else worst_pe
        if progress is not None:
            progress(rec)
        index += 1
        if lost:  # the state is gone: stop here
            break
    from dq_taskspace.jobs.track import FallbackWarning, fallback_message

    if msg := fallback_message(fallbacks, steps):
        warnings.warn(msg, FallbackWarning, stacklevel=2)
    return SoakResult(
        spec=spec,
        robot=robot.name,
        targets=len(records),
        reached=sum(r.reached for r in records),
        simulated_s=elapsed,
        steps=steps,
        nan_count=nan_count,
        torque_limit_violations=tau_viol,
        position_limit_violations=q_viol,
        velocity_limit_violations=v_viol,
        qp_fallbacks=fallbacks,
        max_speed_ratio=speed_max,
        max_final_speed=max(
            (r.final_speed for r in records if math.isfinite(r.final_speed)), default=0.0
        ),
        max_torque_ratio=torque_max,
        worst_final_position_error_m=worst_pe,
        rss_baseline_mb=baseline,
        rss_final_mb=records[-1].rss_mb if records else baseline,
        rss_max_growth_mb=growth_max,
        memory_failures=mem_fail,
        failures=tuple(failures),
        records=tuple(records),
        routes=routes,
        backend="python" if loop is None else loop.backend,
        qp_inaccurate=inaccurate,
        warnings=() if msg is None else (msg,),
        backend_note=None if loop is None else loop.backend_note,
        min_self_distance_m=None if selfcheck.where is None else selfcheck.min_m,
        closest_self=None if selfcheck.where is None else selfcheck.closest(),
        self_collisions=selfcheck.hits,
        torque_rate_max_nm_s=ratecheck.max_nm_s,
        torque_rate_violations=ratecheck.violations,
        redrawn_self_contact=selfcheck.redrawn,
    )


def soak_json(result: SoakResult, *, targets: bool = False) -> dict[str, Any]:
    """The JSON of ``dq-taskspace soak`` (SI units; ``targets`` adds one row per target)."""
    s = result.spec
    out: dict[str, Any] = {
        "passed": result.passed,
        "robot": result.robot,
        "law": s.law_name,
        "seed": s.seed,
        "minutes": s.minutes,
        "hold_s": s.hold,
        "observer": s.observer,
        "self_collision": s.self_collision,
        "min_self_distance_m": result.min_self_distance_m,
        "closest_self": result.closest_self,
        "self_collisions": result.self_collisions,
        "redrawn_self_contact": result.redrawn_self_contact,
        "backend": result.backend,
        "plant": s.plant.kind,
        "route": s.route,
        "routes": result.routes,
        "reached_at_rest": sum(r.reached and r.final_speed <= 0.05 for r in result.records),
        "max_final_speed_reached_rad_s": max(
            (r.final_speed for r in result.records if r.reached), default=0.0
        ),
        "dt_s": s.dt,
        "targets": result.targets,
        "reached": result.reached,
        "simulated_s": result.simulated_s,
        "steps": result.steps,
        "nan_count": result.nan_count,
        "torque_limit_violations": result.torque_limit_violations,
        "position_limit_violations": result.position_limit_violations,
        "velocity_limit_violations": result.velocity_limit_violations,
        "torque_rate": s.torque_rate,
        "torque_rate_max_nm_s": result.torque_rate_max_nm_s,
        "torque_rate_violations": result.torque_rate_violations,
        "qp_fallbacks": result.qp_fallbacks,
        "qp_fallback_share": result.fallback_share,
        "qp_inaccurate": result.qp_inaccurate,
        "max_speed_ratio": result.max_speed_ratio,
        "max_final_speed_rad_s": result.max_final_speed,
        "max_torque_ratio": result.max_torque_ratio,
        "worst_final_position_error_m": result.worst_final_position_error_m,
        "memory": {
            "criterion": f"RSS growth after {s.warmup_targets} warm-up targets "
            f"<= {s.memory_limit_mb:g} MB",
            "rss_baseline_mb": result.rss_baseline_mb,
            "rss_final_mb": result.rss_final_mb,
            "rss_max_growth_mb": result.rss_max_growth_mb,
            "failures": result.memory_failures,
        },
        "failures": list(result.failures),
        "warnings": list(result.warnings),
        "notes": [] if result.backend_note is None else [result.backend_note],
    }
    if targets:
        out["per_target"] = [r._asdict() for r in result.records]
    out["spec"] = asdict(s)
    return out
