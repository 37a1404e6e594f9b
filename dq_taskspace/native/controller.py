"""The compiled control step as a controller: :class:`NativeController` and
:func:`native_controller` (a ``TaskSpaceController`` handed over to the core through each
built-in piece's public ``native_config()``), :class:`StepProbeLog`, :func:`status_string`.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from ..errors import Busy, InvalidInput, NativeUnsupported
from .loader import config_of as _config_of
from .loader import floats as _floats
from .loader import load_core as _load
from .loader import seal_model

if TYPE_CHECKING:  # pragma: no cover
    from ..control.controller import TaskSpaceController
    from ..control.observer import ObserverMemory
    from ..laws.base import LawOutput, Reference
    from ..qp.torque_qp import QPResult
    from ..robot.model import State


__all__ = ["NativeController", "StepProbeLog", "native_controller", "status_string"]

# status codes of core.cpp (enum Status) -> QPResult.status
(_SOLVED, _REFINED, _FB_NONFINITE, _FB_TORQUE_SOLVED, _FB_TORQUE_REFINED, _FB_OSQP, _INACCURATE,
 _FB_TORQUE_INACCURATE, _FB_BAD_ROWS) = range(9)  # fmt: skip
# scalar block indices (core.cpp enum Scalar)
(_S_STATUS, _S_OSQP_STATUS, _S_ITERATIONS, _S_SOLVE_TIME, _S_FALLBACK, _S_POS_ERR, _S_ROT_ERR,
 _S_GOVERNED, _S_LAMBDA, _S_SWITCHES, _S_STEPS, _S_FALLBACKS, _S_SOLVES, _S_SKIPPED,
 _S_GOVERNED_STEPS, _S_GOV_FILTER, _S_ACTIVE_TORQUE, _S_ACTIVE_JOINT, _S_INACCURATES,
 _S_ACTIVE_OBSTACLES, _S_ACTIVE_TORQUE_RATE) = range(21)  # fmt: skip
_N_SCALARS = 21
# the scalar that flags each native constraint's rows in the active set, by constraint name
_ACTIVE_SCALAR = {
    "torque_limits": _S_ACTIVE_TORQUE,
    "joint_limits": _S_ACTIVE_JOINT,
    "obstacles": _S_ACTIVE_OBSTACLES,
    "whole_arm": _S_ACTIVE_OBSTACLES,  # the obstacle slot: a QP has the spheres or the whole arm
    "torque_rate": _S_ACTIVE_TORQUE_RATE,
}


def _posture_config(posture: Any) -> dict[str, Any]:
    """The posture reference: None, or the ``posture`` method of an object that hands the core
    its posture keys (a JointPath's ``native_posture_config``)."""
    if posture is None:
        return {"posture": 0}
    owner = getattr(posture, "__self__", None)
    config = getattr(owner, "native_posture_config", None)
    if config is None or getattr(posture, "__func__", None) is not getattr(
        type(owner), "posture", None
    ):
        raise NativeUnsupported(
            f"the native step's posture reference is a JointPath's posture, not {posture!r}"
        )
    return config()


def _observer_config(observer: Any) -> dict[str, Any]:
    """The disturbance observer's keys (``{"observer": 0}`` without one)."""
    if observer is None:
        return {"observer": 0}
    return _config_of(observer, "observer")


def _osqp_library() -> str:
    import osqp.ext_builtin

    return osqp.ext_builtin.__file__


class StepProbeLog(NamedTuple):
    """Per control step of the last native closed loop (``core.cpp`` ``StepProbe``), what the
    comparison study's probe records (:class:`dq_taskspace.studies.compare.probe.StepProbe`).

    Fields (K = control steps run):
        t: (K,) time of the step [s].
        active: (K,) bool, the QP fell back or had a torque or joint-limit row active.
        demand: (K,) ``|a*|``, the law's body-twist-derivative demand (LOCAL) [rad/s², m/s²].
        miss: (K,) ``|J q̈ + J̇ q̇ − a*|`` with the QP's q̈ and the controller model's ``J`` and
            ``J̇ q̇`` (LOCAL) [rad/s², m/s²].
    """

    t: np.ndarray
    active: np.ndarray
    demand: np.ndarray
    miss: np.ndarray


class NativeController:
    """A :class:`~dq_taskspace.control.controller.TaskSpaceController` whose whole step runs
    natively: ``step(t, q, v) -> τ`` (nv,) [N·m], or ``__call__(t, state)`` (only ``state.q``
    and ``state.v`` are read: the native step computes its own State).

    Build it with :func:`native_controller`. The attributes of the Python controller are
    mirrored (``robot``, ``law``, ``trajectory``, ``qp``, ``last_law``, ``last_qp``,
    ``last_ref``, ``last_governed_ref``, ``steps``, ``governed_steps``, ``fallback_count``,
    ``lambda_switches``); the ``last_*`` values are built from the native output block when
    read. The Python objects are not stepped: their state (the law's λ, the QP's counters) is
    the native one's, read through this object. The disturbance observer (``observer``, the
    Python :class:`~dq_taskspace.control.observer.MomentumObserver` or None) runs natively
    from the Python observer's memory at construction; :meth:`sync_observer` writes the
    native memory back into it (:func:`simulate` and :meth:`reset` do).
    """

    def __init__(
        self,
        ctrl: TaskSpaceController,
        *,
        unconstrained_first: bool | None = None,
        active_set: bool | None = None,
    ) -> None:
        core, reason = _load()
        if core is None:
            raise NativeUnsupported(f"native backend unavailable: {reason}")
        self.robot = ctrl.robot
        self.law = _LawView(ctrl.law, self)
        self.trajectory = ctrl.trajectory
        self.qp = ctrl.qp
        qp_cfg = _config_of(ctrl.qp, "QP")
        if unconstrained_first is not None:
            qp_cfg["unconstrained_first"] = int(bool(unconstrained_first))
        self.unconstrained_first = bool(qp_cfg["unconstrained_first"])
        # the dense active-set solve before OSQP (None: with unconstrained_first, as the jobs run)
        self.active_set = self.unconstrained_first if active_set is None else bool(active_set)
        qp_cfg["active_set"] = int(self.active_set)
        cfg: dict[str, Any] = {
            **qp_cfg,
            **_config_of(ctrl.law, "law"),
            **_config_of(ctrl.trajectory, "trajectory"),
            **_posture_config(ctrl.posture),
            **_observer_config(ctrl.observer),
            **({} if ctrl.friction is None else _config_of(ctrl.friction, "friction model")),
            "max_position_error": math.inf
            if ctrl.max_position_error is None
            else float(ctrl.max_position_error),
            "max_rotation_error": math.inf
            if ctrl.max_rotation_error is None
            else float(ctrl.max_rotation_error),
            "governed_posture_scale": ctrl.governed_posture_scale,
            "governor_time_constant": ctrl.governor_time_constant,
        }
        #: the governor's parameters, as the Python controller has them (read-only copies)
        self.max_position_error = ctrl.max_position_error
        self.max_rotation_error = ctrl.max_rotation_error
        self.governed_posture_scale = ctrl.governed_posture_scale
        self.governor_time_constant = ctrl.governor_time_constant
        robot = ctrl.robot
        self._core = core.Controller(
            seal_model(robot.model), int(robot.frame_id), _osqp_library(), cfg
        )
        #: the Python observer whose memory the native step continues (None: no observer)
        self.observer = ctrl.observer
        #: the posture reference ``posture(t) -> (q, q̇, q̈)`` (None: toward home)
        self.posture = ctrl.posture
        if self.observer is not None:
            self._core.set_observer_memory(_memory_dict(self.observer.memory()))
        self.n = n = robot.nv
        lay = self._core.layout
        out = self._core.out
        self._out = out
        self._tau = out[lay["tau"] : lay["tau"] + n]
        self._qdd = out[lay["qdd"] : lay["qdd"] + n]
        self._accel = out[lay["accel"] : lay["accel"] + 6]
        self._x = out[lay["x"] : lay["x"] + 8]
        self._xd = out[lay["x_d"] : lay["x_d"] + 8]
        self._twd = out[lay["twist_d"] : lay["twist_d"] + 6]
        self._dtwd = out[lay["dtwist_d"] : lay["dtwist_d"] + 6]
        self._xg = out[lay["x_gov"] : lay["x_gov"] + 8]
        self._active = out[lay["active"] : lay["active"] + n]
        self._sc = out[lay["scalars"] : lay["scalars"] + _N_SCALARS]
        # QPResult.active_constraints names, in the QP's order, with their scalar slots
        self._names = tuple((c.name, _ACTIVE_SCALAR[type(c).name]) for c in ctrl.qp.constraints)
        # one call at a time: the core's buffers (and simulate, which releases the GIL)
        self._lock = threading.Lock()

    # ------------------------------------------------------------------ one call at a time
    def _busy(self) -> Busy:
        return Busy(
            f"NativeController at 0x{id(self):x} is busy: another thread is running it (one "
            f"call at a time; build one controller or loop per thread)"
        )

    @contextlib.contextmanager
    def using(self) -> Iterator[Any]:
        """Hold this controller for one native call (its compiled core is yielded): raises
        :class:`~dq_taskspace.errors.Busy` at once when another thread holds it."""
        if not self._lock.acquire(blocking=False):
            raise self._busy()
        try:
            yield self._core
        finally:
            self._lock.release()

    # ------------------------------------------------------------------ stepping
    def bench_step(self, t: float, q: Any, v: Any) -> tuple[int, int, int]:
        """One step at time ``t`` [s] from ``q``, ``v`` (as :meth:`step_raw`, the outputs in the
        views), timed inside the compiled module between the Pinocchio calls alone, all three on
        the step's own Pinocchio data (same model, same cache), for ``dq-taskspace bench``:
        ``(floor, step, compute_all_terms)`` [ns], ``floor`` the Pinocchio calls the step makes
        (forwardKinematics(q, v, 0) + crba + nonLinearEffects + the frame placement, Jacobian,
        velocity and acceleration), ``compute_all_terms`` computeAllTerms + the same frame calls
        (what :meth:`Robot.state` calls)."""
        with self.using() as core:
            return core.bench_step(float(t), q, v)

    def step_raw(self, t: float, q: Any, v: Any) -> int:
        """One native step at time ``t`` [s] for the measurement ``q`` (nq,) [rad], ``v``
        (nv,) [rad/s]: the status code; the outputs stay in the views (``last_*``). Bad input
        raises :class:`~dq_taskspace.errors.InvalidInput`, a call while another thread runs
        this controller :class:`~dq_taskspace.errors.Busy`."""
        if not self._lock.acquire(blocking=False):
            raise self._busy()
        try:
            return self._core.step(t, q, v)
        except TypeError:
            raise InvalidInput(
                f"step: expected a number t and arrays of numbers q, v, got "
                f"({type(t).__name__}, {type(q).__name__}, {type(v).__name__})",
                name="step",
            ) from None
        except ValueError as e:
            raise InvalidInput(f"step: {_one_line(e)}", name="step") from None
        finally:
            self._lock.release()

    def reset(self) -> None:
        """Forget the sign memory, the law's λ, the governor, the QP's warm start and the
        observer's estimate (the Python observer's too)."""
        with self.using() as core:
            core.reset()
            self._sync_observer(core)

    def hold_torque(self, tau: np.ndarray | None) -> None:
        """The torque the arm holds [N·m] (nv): the torque-rate rows' ``τ_prev`` of the next
        step (``TorqueRate.tau_prev``); None: the gravity torque of that step's posture."""
        with self.using() as core:
            core.hold_torque(None if tau is None else np.ascontiguousarray(tau, dtype=float))

    def observer_memory(self) -> ObserverMemory | None:
        """The native observer's memory (None without an observer)."""
        with self.using() as core:
            return self._observer_memory(core)

    def _observer_memory(self, core: Any) -> ObserverMemory | None:
        if self.observer is None:
            return None
        from ..control.observer import ObserverMemory

        d = core.observer_memory()
        prev = d["have_prev"]
        return ObserverMemory(
            d["r"], d["estimate"], d["M"] if prev else None, d["h"] if prev else None,
            d["v"] if prev else None, d["tau"] if d["have_tau"] else None,
            float(d["max_ratio_seen"]), int(d["bounded_steps"]), int(d["updates"]),
        )  # fmt: skip

    def sync_observer(self) -> None:
        """Write the native observer's memory into the Python observer (its ``stats()``,
        ``estimate`` and the controllers built from it after this one continue from it)."""
        with self.using() as core:
            self._sync_observer(core)

    def sync_observer_from(self, core: Any) -> None:
        """:meth:`sync_observer` inside :meth:`using` (``core`` the module it yielded): what the
        native closed loop (:func:`dq_taskspace.native.closed_loop.simulate`) calls after a run."""
        self._sync_observer(core)

    def _sync_observer(self, core: Any) -> None:
        mem = self._observer_memory(core)
        if mem is not None:
            self.observer.restore(mem)

    def step(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """τ (nv,) [N·m] for the measurement (q, v) at time t (a new array); see
        :meth:`step_raw` for the errors."""
        self.step_raw(t, q, v)
        return self._tau.copy()

    def __call__(self, t: float, state: State) -> np.ndarray:
        """:meth:`step` at the measurement ``state.q``, ``state.v`` of a
        :class:`~dq_taskspace.robot.model.State` (or any object with them)."""
        try:
            q, v = state.q, state.v
        except AttributeError:
            raise InvalidInput(f"state: expected a State (with q and v), got {state!r}"[:200],
                               name="state", value=state) from None  # fmt: skip
        self.step_raw(t, q, v)
        return self._tau.copy()

    def reference(self, t: float) -> Reference:
        """The trajectory's reference at ``t`` [s] (the Python trajectory object)."""
        return self.trajectory(t)

    def state_terms(self, q: Any, v: Any) -> tuple[np.ndarray, ...]:
        """The native State ``(x, twist, J, Jdot_qdot, M, h)`` at (q, v) (for tests)."""
        with self.using() as core:
            try:
                return core.state(np.asarray(q, dtype=float), np.asarray(v, dtype=float))
            except (TypeError, ValueError) as e:
                raise InvalidInput(f"state_terms: bad (q, v): {_one_line(e)}",
                                   name="q") from None  # fmt: skip

    def last_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The last step's QP row bounds ``(lower, upper)`` (m,) of ``l ≤ A q̈ ≤ u``, the
        constraints' rows in the order of the Python twin's ``qp.constraints`` (for tests:
        the core's rows against the Python ones)."""
        with self.using() as core:
            return core.last_bounds()

    def record_probe(self, on: bool = True) -> None:
        """Record the per-control-step probe (:meth:`probe`) in the following native
        :func:`simulate` runs; off by default (it keeps 25 bytes a control step)."""
        with self.using() as core:
            core.set_record_probe(bool(on))

    def probe(self) -> StepProbeLog:
        """The per-control-step probe of the last native :func:`simulate` run with
        :meth:`record_probe` on (copies); empty otherwise, and after a step called from
        Python."""
        with self.using() as core:
            return StepProbeLog(*core.probe())

    # ------------------------------------------------------------------ diagnostics
    @property
    def steps(self) -> int:
        return int(self._sc[_S_STEPS])

    @property
    def governed_steps(self) -> int:
        return int(self._sc[_S_GOVERNED_STEPS])

    @property
    def fallback_count(self) -> int:
        """QP fallbacks (safe torque used) since the last reset."""
        return int(self._sc[_S_FALLBACKS])

    @property
    def solve_count(self) -> int:
        return int(self._sc[_S_SOLVES])

    @property
    def inaccurate_count(self) -> int:
        """Steps returned with status ``"inaccurate"`` (OSQP's answer, refinement not
        verified) since the last reset."""
        return int(self._sc[_S_INACCURATES])

    @property
    def skipped_count(self) -> int:
        """Solves answered by the closed form without OSQP (``unconstrained_first``)."""
        return int(self._sc[_S_SKIPPED])

    @property
    def lambda_switches(self) -> int:
        return int(self._sc[_S_SWITCHES])

    @property
    def iterations(self) -> int:
        """OSQP iterations of the last step (0 when OSQP did not run)."""
        return int(self._sc[_S_ITERATIONS])

    @property
    def osqp_solve_time_s(self) -> float:
        """Wall time of the last step's OSQP update + solve [s] (``QPResult.solve_time_s``)."""
        return float(self._sc[_S_SOLVE_TIME])

    @property
    def last_fallback(self) -> bool:
        """The last step returned the safe torque."""
        return bool(self._sc[_S_FALLBACK])

    @property
    def lam(self) -> int:
        """The dq law's current λ (0 before the first step)."""
        return int(self._sc[_S_LAMBDA])

    @property
    def status(self) -> str:
        """The last step's QPResult status string."""
        return status_string(int(self._sc[_S_STATUS]), int(self._sc[_S_OSQP_STATUS]))

    @property
    def last_qp(self) -> QPResult | None:
        if self.steps == 0:
            return None
        from ..qp.torque_qp import QPResult

        sc = self._sc
        return QPResult(
            self._tau.copy(),
            self._qdd.copy(),
            self.status,
            int(sc[_S_ITERATIONS]),
            float(sc[_S_SOLVE_TIME]),
            bool(sc[_S_FALLBACK]),
            self._active != 0.0,
            tuple(name for name, slot in self._names if sc[slot]),
        )

    @property
    def last_law(self) -> LawOutput | None:
        if self.steps == 0:
            return None
        from ..laws.base import LawOutput

        sc = self._sc
        return LawOutput(self._accel.copy(), float(sc[_S_POS_ERR]), float(sc[_S_ROT_ERR]))

    @property
    def last_ref(self) -> Reference | None:
        if self.steps == 0:
            return None
        from ..laws.base import Reference

        return Reference(self._xd.copy(), self._twd.copy(), self._dtwd.copy())

    @property
    def last_governed_ref(self) -> Reference | None:
        if self.steps == 0 or not self._sc[_S_GOVERNED]:
            return None
        from ..laws.base import Reference

        return Reference(self._xg.copy(), np.zeros(6), np.zeros(6))

    @property
    def last_pose(self) -> np.ndarray:
        """(8,) the last step's EE pose, sign kept continuous along the run."""
        return self._x.copy()


class _LawView:
    """The Python law object as a NativeController's ``law``: its parameters, with the state
    kept between steps (λ, its switch count) read from the native step."""

    def __init__(self, law: Any, ctrl: NativeController) -> None:
        self._law = law
        self._ctrl = ctrl

    @property
    def lambda_switches(self) -> int:
        return self._ctrl.lambda_switches

    @property
    def lam(self) -> int:
        return self._ctrl.lam

    def __getattr__(self, name: str) -> Any:
        return getattr(self._law, name)

    def __repr__(self) -> str:
        return f"native {self._law!r}"


def _one_line(e: BaseException) -> str:
    """An exception's message on one line (pybind11's type errors list the signatures)."""
    return " ".join(str(e).split())[:300]


def _memory_dict(mem: ObserverMemory) -> dict[str, Any]:
    """An ObserverMemory as core.cpp's set_observer_memory reads it (zeros where None)."""
    n = len(mem.r)
    z = [0.0] * n
    prev = mem.M is not None and mem.h is not None and mem.v is not None
    return {
        "r": _floats(mem.r),
        "estimate": _floats(mem.estimate),
        "M": _floats(mem.M) if prev else [0.0] * (n * n),
        "h": _floats(mem.h) if prev else z,
        "v": _floats(mem.v) if prev else z,
        "tau": _floats(mem.tau) if mem.tau is not None else z,
        "have_prev": prev,
        "have_tau": mem.tau is not None,
        "max_ratio_seen": float(mem.max_ratio_seen),
        "bounded_steps": int(mem.bounded_steps),
        "updates": int(mem.updates),
    }


def status_string(code: int, osqp_status: int) -> str:
    """The QPResult status of a native status code (core.cpp ``enum Status``)."""
    if code == _SOLVED:
        return "solved"
    if code == _REFINED:
        return "solved_refined"
    if code == _FB_NONFINITE:
        return "fallback:nonfinite_input"
    if code == _FB_TORQUE_SOLVED:
        return "fallback:torque_violation:solved"
    if code == _FB_TORQUE_REFINED:
        return "fallback:torque_violation:solved_refined"
    if code == _INACCURATE:
        from ..qp.torque_qp import INACCURATE

        return INACCURATE
    if code == _FB_TORQUE_INACCURATE:
        return "fallback:torque_violation:inaccurate"
    if code == _FB_BAD_ROWS:
        return "fallback:bad_constraint_rows"
    if code == _FB_OSQP:
        from ..qp.torque_qp import osqp_status_name

        return "fallback:" + osqp_status_name(osqp_status)
    return ""


def native_controller(
    ctrl: TaskSpaceController,
    *,
    unconstrained_first: bool | None = None,
    active_set: bool | None = None,
) -> NativeController:
    """The native twin of ``ctrl`` (same robot, law, trajectory, QP settings, governor,
    disturbance observer and posture reference: a JointPath's ``posture``).

    ``unconstrained_first`` overrides the QP's option of that name (None: keep it): True skips
    OSQP on the steps whose closed-form optimum ``−P⁻¹p`` meets every constraint (it is then
    the exact solution of the strictly convex QP, the one OSQP + refinement returns, to
    round-off) and runs OSQP, warm-started from the last solution, on the others; the jobs'
    native backend uses it (DESIGN.md §5). ``active_set`` (None: on exactly when
    ``unconstrained_first`` is, so the jobs' native backend has it) solves the steps the closed
    form does not meet by a dense primal active-set iteration warm-started from the last
    solved step's active set (at most 3 nv KKT solves; it stops at a KKT point: every row met
    to 1e-8, every multiplier ≥ 0, the optimum of the strictly convex QP, status ``solved``,
    0 OSQP iterations), OSQP + refinement (warm-started, as without it) when it does not
    converge. Raises :class:`NativeUnsupported` naming what it
    does not implement (or why the module is unavailable)."""
    from ..control.controller import TaskSpaceController

    if isinstance(ctrl, NativeController):
        return ctrl
    if not isinstance(ctrl, TaskSpaceController):
        raise NativeUnsupported(f"the native step replaces a TaskSpaceController, not {ctrl!r}")
    return NativeController(ctrl, unconstrained_first=unconstrained_first, active_set=active_set)
