"""The torque QP: desired body-twist derivative -> joint torques under a list of constraints.

Variables: the joint accelerations ``q̈`` (nv) alone; ``τ = M q̈ + h`` is substituted. The
pieces, each a module of this package (the compiled core mirrors them in ``native/src/qp/``):

- :mod:`~dq_taskspace.qp.problem`: the cost ``½‖J q̈ + J̇q̇ − a*‖²_W + ½ w_post ‖q̈ − q̈_post‖²
  + ½ w_τ ‖M q̈ + h‖²``, the stacked constraint rows ``lower ≤ A q̈ ≤ upper``, :class:`QPResult`,
  :class:`QPProblem`;
- :mod:`~dq_taskspace.qp.osqp_api`: OSQP set up once with a fixed sparsity, updated and
  warm-started each step (:data:`OSQP_SETTINGS` and their reasons);
- :mod:`~dq_taskspace.qp.active_set`: the exact refinement on OSQP's active set (status
  ``"solved_refined"``, or ``"inaccurate"``: :data:`INACCURATE`) and the closed form;
- :mod:`~dq_taskspace.qp.cross_check`: the ``qpsolvers`` solvers (:data:`SOLVERS`), for
  cross-checks;
- this module: :class:`TorqueQP` (their settings, the torque check and the safe fallback).

After the solve, τ is clipped to the limits (removing the solver's residual violation, below
1e-3·τ_max when accepted) and, if clipping changed it, q̈ is recomputed from ``M q̈ = τ − h``
so that ``τ = M q̈ + h`` holds exactly and ``pin.aba`` reproduces q̈. A failed solve (an
infeasible one, or an inaccurate one whose refinement does not verify), a non-finite input or
solution, or a limit violation above that threshold yields the safe torque
``τ = clip(h(q, v) − c M v)`` (computed-torque damping, ``c = fallback_damping`` [1/s]: within
the limits it gives ``q̈ = −c v``, every joint slowing down, none pushed past its velocity
limit; an earlier ``g(q) − c·diag(M)·v`` ignored the Coriolis terms and the coupling of M and
could speed a joint up); it is counted in :attr:`TorqueQP.fallback_count` (and, with
``TorqueQP(raise_on_failure=True)``, raised as :class:`~dq_taskspace.errors.QPFailure`
carrying that safe step instead of returned). No non-finite
torque is ever returned (if h or M is not finite: gravity compensation alone, last resort:
zeros). After a fallback the warm start is
reset to zero.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.linalg.lapack import dposv as _dposv

from dq_taskspace._checks import boolean, instance, nonnegative, positive
from dq_taskspace.errors import InvalidInput, NativeUnsupported, QPFailure, require_own_maths
from dq_taskspace.qp.active_set import ActiveSetRefinement
from dq_taskspace.qp.constraints import Constraint, ConstraintRows, TorqueRate
from dq_taskspace.qp.cross_check import QpsolversCrossCheck
from dq_taskspace.qp.osqp_api import OSQP_SETTINGS, OsqpSolve, osqp_status_name, settings_dict
from dq_taskspace.qp.problem import (
    INACCURATE,
    QPAssembly,
    QPProblem,
    QPResult,
    as_weights,
    check_solve_args,
)
from dq_taskspace.robot.model import Robot, State

__all__ = [
    "INACCURATE",
    "NATIVE_ROWS",
    "OSQP_SETTINGS",
    "SOLVERS",
    "QPProblem",
    "QPResult",
    "TorqueQP",
    "osqp_status_name",
]


#: Solvers selectable by name: ``"osqp"`` is the native, set-up-once path; the others (and
#: ``"qpsolvers-osqp"``) go through ``qpsolvers.solve_qp`` per call.
SOLVERS = ("osqp", "daqp", "quadprog", "proxqp", "qpsolvers-osqp")

#: The constraint blocks the compiled core implements, in its row order, each named by the
#: first key its constraint's ``native_config`` hands over (TorqueLimits, JointLimits).
NATIVE_ROWS: tuple[str, ...] = ("tau_limit", "position_margin")
#: The optional blocks the core stacks after :data:`NATIVE_ROWS`, named the same way
#: (ObstacleAvoidance, :mod:`dq_taskspace.qp.constraints.obstacles`).
NATIVE_EXTRA_ROWS: tuple[str, ...] = ("obstacle_model",)
#: The optional torque-rate block the core stacks after the joint rows, before the obstacle rows
#: (TorqueRate, :mod:`dq_taskspace.qp.constraints.torque_rate`).
NATIVE_RATE_ROWS: tuple[str, ...] = ("torque_rate_max",)
#: ... or, instead, the whole-arm rows (WholeArmAvoidance, :mod:`.constraints.whole_arm`).
NATIVE_WHOLE_ARM_ROWS: tuple[str, ...] = ("whole_arm_model",)

# accepted residual torque-limit violation before clipping, relative to the limit
_TAU_VIOLATION_TOL = 1e-3
# ndarray.max() goes through a Python wrapper; the ufunc reduction is ~1 µs cheaper per call
_max = np.maximum.reduce
_min = np.minimum.reduce


class TorqueQP(QPAssembly, OsqpSolve, ActiveSetRefinement, QpsolversCrossCheck):
    """Task-space torque QP of one robot (see the module docstring for the math).

    Args:
        robot: the controller's model of the arm (limits, home, defaults).
        task_weight: (6,) or scalar, ``W`` diagonal, paper order [rot, trans]; default from
            the robot's TOML.
        w_posture, w_tau: regularisation weights (defaults from the TOML).
        posture_kp, posture_kd: joint PD of ``q̈_post`` [1/s², 1/s].
        dt: control period [s], given to every constraint at set-up.
        constraints: the constraints, stacked in this order (each a
            :class:`~dq_taskspace.qp.constraints.Constraint`; bound copies are kept in
            :attr:`constraints`). Default :func:`~dq_taskspace.qp.constraints.default_constraints`.
        position_margin, max_braking: settings of the default
            :class:`~dq_taskspace.qp.constraints.JointLimits` (0.01 rad and 4 when not given);
            with ``constraints`` given, set them on its JointLimits instead.
        solver: one of :data:`SOLVERS`.
        osqp_settings: overrides of :data:`OSQP_SETTINGS`.
        unconstrained_first: try the closed form ``−P⁻¹p`` before OSQP and skip OSQP when it
            is feasible (it is then the exact optimum: the QP is strictly convex). The same
            τ and q̈ to round-off, ``iterations = 0`` and ``solve_time_s = 0`` on skipped
            steps, OSQP warm-started from the last solution when a constraint becomes active.
            Off by default (DESIGN.md §5 runs OSQP every step); about 13 µs less per step on
            the Panda when no limit is active.
        raise_on_failure: when True, a step that would return the safe torque raises
            :class:`~dq_taskspace.errors.QPFailure` instead (its ``status`` the fallback
            status, its ``result`` that safe step; still counted in ``fallback_count``), for
            callers that handle a failed step themselves. Default False: the safe torque is
            returned and the loop goes on.

    Attributes:
        constraints: the bound constraints, in stacking order.
        n_rows: total constraint rows m.
        solve_count, fallback_count, skipped_count, inaccurate_count: solves, fallbacks to
            the safe torque, solves answered by the closed form without OSQP, and steps
            returned with status ``"inaccurate"`` (refinement not verified), since
            construction or :meth:`reset`.
        active_counts: per constraint name, the solves whose solution has an active row of it
            (``active_counts[name] / solve_count`` is the fraction of steps at that bound).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        task_weight: Any = None,
        w_posture: float | None = None,
        w_tau: float | None = None,
        posture_kp: float | None = None,
        posture_kd: float | None = None,
        dt: float = 1e-3,
        constraints: Any = None,
        position_margin: float | None = None,
        max_braking: float | None = None,
        solver: str = "osqp",
        osqp_settings: dict[str, Any] | None = None,
        unconstrained_first: bool = False,
        raise_on_failure: bool = False,
    ) -> None:
        cfg = instance(robot, Robot, "robot", "load_robot(name)").config.qp
        n = robot.nv
        if solver not in SOLVERS:
            raise InvalidInput(
                f"unknown QP solver {solver!r} (known: {', '.join(SOLVERS)})",
                name="solver",
                value=solver,
            )
        self.robot = robot
        self.solver = solver
        self.n = n
        self.task_weight = as_weights(
            cfg.task_weight if task_weight is None else task_weight,
            6,
            "task_weight",
            allow_zero=True,
        )
        self.w_posture = positive(cfg.w_posture if w_posture is None else w_posture, "w_posture")
        self.w_tau = nonnegative(cfg.w_tau if w_tau is None else w_tau, "w_tau")
        self.posture_kp = nonnegative(
            cfg.posture_kp if posture_kp is None else posture_kp, "posture_kp"
        )
        self.posture_kd = nonnegative(
            cfg.posture_kd if posture_kd is None else posture_kd, "posture_kd"
        )
        self.dt = positive(dt, "dt")
        self.unconstrained_first = boolean(unconstrained_first, "unconstrained_first")
        self.raise_on_failure = boolean(raise_on_failure, "raise_on_failure")
        self.fallback_count = 0
        self.solve_count = 0
        self.skipped_count = 0  # solves answered by the closed form without OSQP
        self.inaccurate_count = 0  # OSQP's answer used unverified (status "inaccurate")
        self._last_qdd: np.ndarray | None = None  # a skipped step's solution (warm start)

        self._tau_lim = robot.tau_limit.copy()
        self._ntau_lim = -self._tau_lim
        self._act_tol = -1e-6 * self._tau_lim
        self._damp = cfg.fallback_damping
        # CSC order of the upper triangle of P: column j holds rows 0..j
        cols = np.concatenate([np.full(j + 1, j) for j in range(n)])
        rows = np.concatenate([np.arange(j + 1) for j in range(n)])
        self._triu_flat = rows * n + cols
        # --- the cost as a stacked least-squares problem  ½‖G q̈ + r‖²  (module docstring):
        # G = [√W J; √w_τ M; √w_post I], r = [√W (J̇q̇ − a*); √w_τ h; −√w_post q̈_post], so
        # P = GᵀG and p = Gᵀr come from two products; the posture rows of G change only with
        # posture_scale.
        self._sw = np.sqrt(self.task_weight)
        self._sw_col = self._sw[:, None].copy()
        self._unit_w = bool(np.all(self.task_weight == 1.0))  # skip multiplying by √W
        self._swt = math.sqrt(self.w_tau)
        self._G = np.zeros((6 + 2 * n, n))
        self._Gf = self._G.reshape(-1)  # view
        self._r = np.zeros(6 + 2 * n)
        # r_post = S [q; v; 1] = √w_post (k_p (q − q_home) + k_d v)  (= −√w_post q̈_post); the
        # rows of S and G change only with posture_scale
        self._S = np.zeros((n, 2 * n + 1))
        self._wp = math.nan  # w_post · posture_scale the posture rows of S and G hold
        self._post_delta: np.ndarray | None = None  # posture reference offset δ [rad/s²]
        self._qv1 = np.zeros(2 * n + 1)
        self._qv1[-1] = 1.0
        self._q_home = robot.q_home.copy()
        # views kept, not sliced per step (each slice costs a fraction of a µs)
        G, r = self._G, self._r
        self._qv_q, self._qv_v = self._qv1[:n], self._qv1[n : 2 * n]
        self._r_task, self._r_tau, self._r_post = r[:6], r[6 : 6 + n], r[6 + n :]
        self._G_task, self._G_tau = G[:6], G[6 : 6 + n]

        self._bind_constraints(constraints, position_margin, max_braking)
        m = self.n_rows
        # A in CSC (column-major) order: column j of A is row j of Aᵀ, so OSQP's Ax is Aᵀ's
        # C-order data; each constraint writes its rows through a view of Aᵀ
        self._At = np.zeros((n, m))
        self._A = self._At.T  # view: A (m, n)
        self._Ax = self._At.reshape(-1)  # view: OSQP's Ax
        self._l = np.zeros(m)
        self._u = np.zeros(m)
        self._K = np.zeros((n + m, n + m))
        self._outs: list[tuple[Constraint, ConstraintRows]] = []
        self._slices: list[tuple[str, slice]] = []
        r0 = 0
        for c in self.constraints:
            sl = slice(r0, r0 + c.n_rows)
            r0 = sl.stop
            self._slices.append((c.name, sl))
            if c.n_rows:
                self._outs.append((c, ConstraintRows(self._At[:, sl].T, self._l[sl], self._u[sl])))
        # rows checked each step: those of the constraints that do not vouch for them
        self._checked = [
            (out.A, out.lower, out.upper, np.empty(c.n_rows))
            for c, out in self._outs
            if not c.trusted_rows
        ]
        self.active_counts: dict[str, int] = {c.name: 0 for c in self.constraints}
        self._check_constraints(robot.state(robot.q_home, np.zeros(n)))
        # the torque-rate rows' constraint (its τ_prev follows every returned torque; the safe
        # torque is clipped into its box), or None
        rate = [c for c in self.constraints if isinstance(c, TorqueRate) and c.n_rows]
        self._rate: TorqueRate | None = rate[0] if rate else None

        self._prob = None
        self._ext = None
        if solver == "osqp":
            self._setup_osqp(osqp_settings or {})
        elif osqp_settings:
            raise InvalidInput(
                "osqp_settings only apply to solver='osqp'",
                name="osqp_settings",
                value=osqp_settings,
            )

    # ---------------------------------------------------------------- solve
    def solve(self, state: State, accel_des: np.ndarray, posture_scale: float = 1.0) -> QPResult:
        """Joint torques for the desired body-twist derivative ``accel_des`` (6,) [rad/s²,
        m/s², EE frame, paper order] at ``state``; ``posture_scale`` multiplies ``w_posture``
        for this step (the controller raises it while its reference governor saturates).
        Never raises on numerical trouble (see the fallback in the module docstring), unless
        built with ``raise_on_failure=True``: then a failed step raises
        :class:`~dq_taskspace.errors.QPFailure`. A ``state`` that is not a :class:`State` or
        an ``accel_des`` that is not 6 real numbers raises
        :class:`~dq_taskspace.errors.InvalidInput`."""
        if not isinstance(state, State) or getattr(accel_des, "shape", None) != (6,):
            accel_des = check_solve_args(state, accel_des)
        rate = self._rate
        if rate is None:
            return self._solve(state, accel_des, posture_scale)
        try:
            res = self._solve(state, accel_des, posture_scale)
        except QPFailure as e:  # the safe torque is what the arm gets
            rate.commanded(e.result.tau)
            raise
        rate.commanded(res.tau)
        return res

    def _finish(
        self,
        state: State,
        qdd: np.ndarray,
        status: str,
        iters: int,
        dt_s: float,
        side: np.ndarray | None,
    ) -> QPResult:
        M, h = state.M, state.h
        tau = M @ qdd + h
        lim = self._tau_lim
        excess = np.abs(tau) - lim
        worst = _max(excess)
        if not worst <= 0.0:  # residual violation (or NaN): judge it, then clip
            if not math.isfinite(worst) or (excess / lim).max() > _TAU_VIOLATION_TOL:
                return self._fallback(state, f"torque_violation:{status}", iters, dt_s)
            tau = np.minimum(np.maximum(tau, self._ntau_lim), lim)
            if self._rate is not None:
                tau = np.clip(tau, *self._rate.box(state))
            qdd = _dposv(M, tau - h)[1]  # keep tau = M qdd + h exact
        elif self._rate is not None:  # OSQP's unverified answer may miss a rate row by its
            lo, hi = self._rate.box(state)  # tolerance: clipped into the box
            if _min(tau - lo) < 0.0 or _max(tau - hi) > 0.0:
                tau = np.clip(tau, lo, hi)
                qdd = _dposv(M, tau - h)[1]
        active = self._active(side)
        return QPResult(tau, qdd, status, int(iters), dt_s, False, excess >= self._act_tol, active)

    def _fallback(self, state: State, reason: str, iters: int, dt_s: float) -> QPResult:
        """Safe torque ``clip(h − c M v)``: computed-torque damping (q̈ = −c v when within the
        limits), clipped to the limits; ``clip(g(q))`` when that is not finite, zero when
        ``q`` itself is not (a NaN state never reaches Pinocchio nor the arm)."""
        self.fallback_count += 1
        lim = self._tau_lim
        with np.errstate(all="ignore"):
            tau = state.h - self._damp * (state.M @ state.v)
            if not np.all(np.isfinite(tau)):
                q = state.q
                ok = isinstance(q, np.ndarray) and q.shape == (self.n,) and np.isfinite(q).all()
                tau = self.robot.gravity_unchecked(q) if ok else np.zeros(self.n)
            tau = np.clip(tau, -lim, lim)
            if not np.all(np.isfinite(tau)):
                tau = np.zeros(self.n)
            if self._rate is not None:  # no torque beyond the torque or torque-rate limits
                lo, hi = self._rate.box(state)
                if np.isfinite(lo).all() and np.isfinite(hi).all():
                    tau = np.clip(tau, lo, hi)
            try:
                qdd = np.linalg.solve(state.M, tau - state.h)
            except np.linalg.LinAlgError:
                qdd = np.full(self.n, np.nan)
        if self._ext is not None:  # do not warm-start the next step from a bad iterate
            self._ext.warm_start(np.zeros(self.n), np.zeros(self.n_rows))
        active = np.abs(tau) >= lim * (1 - 1e-6)
        res = QPResult(tau, qdd, f"fallback:{reason}", int(iters), dt_s, True, active)
        if self.raise_on_failure:
            raise QPFailure(
                f"torque QP step failed ({reason}); the safe torque is in .result",
                status=res.status,
                result=res,
            )
        return res

    def native_config(self) -> dict[str, Any]:
        """The compiled core's QP keys (the protocol of :mod:`dq_taskspace.laws.base`): this
        QP's weights, gains, period, fallback damping, ``unconstrained_first`` and every OSQP
        setting of its solver, merged with each constraint's own ``native_config``.

        The core has the torque rows then the joint-limit rows (:data:`NATIVE_ROWS`, each block
        named by the first key its constraint hands over), then optionally the obstacle rows
        (:data:`NATIVE_EXTRA_ROWS`; ``obstacles`` 1 says they are there);
        :class:`~dq_taskspace.errors.NativeUnsupported` names what else is asked for (another
        solver, a constraint without ``native_config``, another set or order of constraints,
        a subclass overriding the QP's maths)."""
        require_own_maths(self, TorqueQP, "solve", "problem", "reset")
        if self.solver != "osqp":
            raise NativeUnsupported(f"the native step solves with OSQP only, not {self.solver!r}")
        blocks = []
        for c in self.constraints:
            cfg = getattr(c, "native_config", None)
            if cfg is None:
                raise NativeUnsupported(
                    f"constraint {c.name!r} ({type(c).__name__}) has no native_config: a Python "
                    f"constraint"
                )
            blocks.append(cfg())
        keys = tuple(next(iter(b), None) for b in blocks)
        if keys not in tuple(
            NATIVE_ROWS + rate + extra
            for rate in ((), NATIVE_RATE_ROWS)
            for extra in ((), NATIVE_EXTRA_ROWS, NATIVE_WHOLE_ARM_ROWS)
        ):
            names = ", ".join(type(c).__name__ for c in self.constraints) or "none"
            raise NativeUnsupported(
                f"the native step implements the default constraints (TorqueLimits, "
                f"JointLimits, TorqueRate) and then ObstacleAvoidance or WholeArmAvoidance, "
                f"not {names}"
            )
        ext = self._ext if self._ext is not None else getattr(self._prob, "_solver", None)
        if ext is None:  # pragma: no cover - osqp 1.x always has it
            raise NativeUnsupported("cannot read the OSQP settings of the Python TorqueQP")
        out: dict[str, Any] = {"obstacles": int(NATIVE_EXTRA_ROWS[0] in keys)}
        for b in blocks:
            out.update(b)
        return {
            **out,
            "q_home": self._q_home.astype(float).tolist(),
            "task_weight": np.asarray(self.task_weight, dtype=float).reshape(-1).tolist(),
            "w_posture": self.w_posture,
            "w_tau": self.w_tau,
            "posture_kp": self.posture_kp,
            "posture_kd": self.posture_kd,
            "dt": self.dt,
            "fallback_damping": self._damp,
            "unconstrained_first": int(self.unconstrained_first),
            "osqp_settings": settings_dict(ext.get_settings()),
        }

    def reset(self) -> None:
        """Forget the warm start, the counters and the posture reference."""
        self._post_delta = None
        self.fallback_count = 0
        self.solve_count = 0
        self.skipped_count = 0
        self.inaccurate_count = 0
        self.active_counts = dict.fromkeys(self.active_counts, 0)
        self._last_qdd = None
        if self._rate is not None:
            self._rate.reset()
        if self._ext is not None:
            self._ext.warm_start(np.zeros(self.n), np.zeros(self.n_rows))
