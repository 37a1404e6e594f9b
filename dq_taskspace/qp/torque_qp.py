"""The torque QP: desired body-twist derivative -> joint torques under torque and joint limits.

Variables: the joint accelerations ``q̈`` (nv) alone. The dynamics ``τ = M q̈ + h`` are
substituted, so the problem has nv variables and 2·nv constraint rows instead of 2·nv variables
and an nv-row equality block: a smaller KKT system for OSQP each step, and τ is recovered
exactly from q̈ (no equality residual between τ and M q̈ + h).

Cost (all terms in the EE frame / joint space, paper order ``[rot, trans]``)::

    ½ (J q̈ + J̇q̇ − a*)ᵀ W (J q̈ + J̇q̇ − a*) + ½ w_post ‖q̈ − q̈_post‖² + ½ w_τ ‖M q̈ + h‖²

    ⇒  P = Jᵀ W J + w_post I + w_τ M²,   p = Jᵀ W (J̇q̇ − a*) − w_post q̈_post + w_τ M h

with ``W = diag(task_weight)``, ``a*`` the law's desired body-twist derivative and
``q̈_post = k_p,post (q_home − q) − k_d,post v`` a joint PD toward the home posture.

In the loop the cost is formed as one stacked least-squares problem ``½‖G q̈ + r‖²`` with
``G = [√W J; √w_τ M; √w_post I]`` and ``r = [√W (J̇q̇ − a*); √w_τ h; −√w_post q̈_post]``:
``P = GᵀG`` and ``p = Gᵀr`` are two matrix products, and one more product of a constant
matrix with ``[q; v; 1]`` gives the posture residual and every term of the acceleration bounds
below (the hot path is ~30 small numpy calls; weights, gains and limits are fixed at
construction).

Constraints (``A = [M; I]``)::

    −τ_max − h ≤ M q̈ ≤ τ_max − h                     (hard torque limits)
    q̈_lo(q, v) ≤ q̈ ≤ q̈_hi(q, v)                       (joint position and velocity limits)

The acceleration bounds keep both limits reachable in discrete time with period ``dt`` (the
control period, semi-implicit Euler ``v⁺ = v + dt q̈``, ``q⁺ = q + dt v⁺``), with the position
limits moved inward by ``position_margin`` (default 0.01 rad): the next velocity must not
exceed

    v_ceil = min( v_max,  sqrt(2 a_b max(q_max − q − v dt, 0)),  max(q_max − q, 0) / dt )

(velocity limit; braking distance at deceleration ``a_b = braking_fraction · accel_limit``;
no step past the limit), so ``q̈_hi = min((v_ceil − v)/dt, accel_limit)``, and symmetrically
``q̈_lo = max((v_floor − v)/dt, −accel_limit)``. Inside the limits ``v_floor ≤ 0 ≤ v_ceil``,
so ``q̈_lo ≤ q̈_hi``. A braking demand is never clipped: when the velocity is above the
ceiling (model error, disturbance, a start outside the limits) ``(v_ceil − v)/dt`` is below
``−accel_limit`` and that joint gets the raw interval ``[(v_floor − v)/dt, (v_ceil − v)/dt]``,
clipped to ``±max_braking · accel_limit`` (default 4×: reaching the ceiling in one period can
ask for hundreds of rad/s², an infeasible step; clipping keeps the interval ordered) and
otherwise bounded only by the torque limits (clipping it at ``−accel_limit``, as a first
version did, let a joint under a 20 % gravity-model error brake too weakly and pass its
limit). Whether the torques can deliver that braking is the QP's feasibility question (an
infeasible step falls back, see below). When OSQP stops at ``max_iter`` or "solved
inaccurate" (it does on such degenerate steps, which DAQP solves), the active-set refinement
is tried from its iterate and accepted only if the KKT conditions verify (status
``"solved_refined"``).

OSQP is used through its own API, set up once with a dense, fixed sparsity pattern (explicit
zeros kept: the n(n+1)/2 upper-triangle entries of P and all 2n² entries of A), then each step
``update(Px, Ax, q, l, u)`` and a warm-started ``solve`` (the extension object's
``update_data_vec`` / ``update_data_mat`` / ``solve``, which is what ``OSQP.update`` and
``OSQP.solve`` call, without the wrapper's per-call bookkeeping). Settings, chosen on purpose
(``OSQP_SETTINGS``):

- ``eps_abs = eps_rel = 1e-4``: OSQP only has to find the active set; the answer itself comes
  from the exact refinement below. Tighter tolerances cost iterations (15 instead of 5 per
  warm-started step on the Panda) without changing the refined result.
- ``polishing = False``: OSQP 1.x prints "Polishing not needed" on stdout whenever no
  constraint is active, which is most steps. :meth:`TorqueQP._refine` does what polishing
  does (solve the KKT system of the detected active set; y_i is exactly 0 up to round-off on
  inactive rows after ADMM's projection), plus one-row-at-a-time active-set corrections, and
  accepts the result only if it is primal feasible (1e-8) with correctly signed multipliers.
  Without active constraints this is the closed-form solution ``−P⁻¹p`` to round-off.
- ``scaling = 5`` (Ruiz iterations, redone at each matrix update; 10 costs ~4 µs more per
  step here without fewer iterations), fixed ``adaptive_rho_interval = 25`` (reproducible
  iteration counts; the automatic interval depends on measured set-up time), ``max_iter =
  400``, ``check_termination = 5``, warm start on.

After the solve, τ is clipped to the limits (removing the solver's residual violation, below
1e-3·τ_max when accepted) and, if clipping changed it, q̈ is recomputed from ``M q̈ = τ − h``
so that ``τ = M q̈ + h`` holds exactly and ``pin.aba`` reproduces q̈. A failed solve (an
infeasible one, or an inaccurate one whose refinement does not verify), a non-finite input or
solution, or a limit violation above that threshold yields the safe torque
``τ = clip(h(q, v) − c M v)`` (computed-torque damping, ``c = fallback_damping`` [1/s]: within
the limits it gives ``q̈ = −c v``, every joint slowing down, none pushed past its velocity
limit; an earlier ``g(q) − c·diag(M)·v`` ignored the Coriolis terms and the coupling of M and
could speed a joint up); it is counted in :attr:`TorqueQP.fallback_count`. No non-finite
torque is ever returned (if h or M is not finite: gravity compensation alone, last resort:
zeros). After a fallback the warm start is
reset to zero.

Other solvers (``daqp``, ``quadprog``, ``proxqp``, and ``osqp`` per call) are reached through
``qpsolvers.solve_qp`` on the same problem, for cross-checks; they rebuild the problem each
call and are not meant for the loop.
"""

from __future__ import annotations

import math
import time
import warnings
from typing import Any, NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.linalg.lapack import dgesv as _dgesv
from scipy.linalg.lapack import dposv as _dposv

from dq_taskspace._checks import nonnegative, positive
from dq_taskspace.errors import InvalidInput
from dq_taskspace.robot.model import Robot, State

__all__ = ["OSQP_SETTINGS", "SOLVERS", "QPProblem", "QPResult", "TorqueQP"]

#: Solvers selectable by name: ``"osqp"`` is the native, set-up-once path; the others (and
#: ``"qpsolvers-osqp"``) go through ``qpsolvers.solve_qp`` per call.
SOLVERS = ("osqp", "daqp", "quadprog", "proxqp", "qpsolvers-osqp")

#: OSQP settings of the native path (see the module docstring for the reasons).
OSQP_SETTINGS: dict[str, Any] = {
    "verbose": False,
    "eps_abs": 1e-4,
    "eps_rel": 1e-4,
    "eps_prim_inf": 1e-6,
    "eps_dual_inf": 1e-6,
    "max_iter": 400,
    "check_termination": 5,
    "polishing": False,
    "warm_starting": True,
    "adaptive_rho": True,
    "adaptive_rho_interval": 25,
    "scaling": 5,
}

# further OSQP settings accepted in osqp_settings (OSQP 1.x names)
_OTHER_OSQP_SETTINGS = frozenset(
    {
        "rho",
        "sigma",
        "alpha",
        "delta",
        "time_limit",
        "linsys_solver",
        "polish_refine_iter",
        "scaled_termination",
        "adaptive_rho_tolerance",
        "adaptive_rho_fraction",
        "rho_is_vec",
    }
)

# accepted residual torque-limit violation before clipping, relative to the limit
_TAU_VIOLATION_TOL = 1e-3
# ndarray.max() goes through a Python wrapper; the ufunc reduction is ~1 µs cheaper per call
_max = np.maximum.reduce
_min = np.minimum.reduce

# active-set corrections after OSQP (see TorqueQP._refine)
_REFINE_ITERS = 8
# primal feasibility tolerance of the refined solution [N·m on torque rows, rad/s² on the
# acceleration rows]; the KKT solution is exact to round-off (~1e-12) on its active set
_FEAS_TOL = 1e-8


class QPResult(NamedTuple):
    """Diagnostics of one torque-QP solve (arrays owned by the result)."""

    tau: np.ndarray
    """(nv,) joint torques to apply [N·m], always finite and within ±tau_limit."""
    qdd: np.ndarray
    """(nv,) joint accelerations [rad/s²] with ``tau = M qdd + h`` (model prediction)."""
    status: str
    """Solver status (``"solved"``...), or ``"fallback:<reason>"`` when the safe torque is used."""
    iterations: int
    """Solver iterations (0 when the solver did not run)."""
    solve_time_s: float
    """Wall time of OSQP's update + solve [s], without building the data and without the
    refinement (for qpsolvers backends: the whole solve_qp call)."""
    fallback: bool
    """True when the safe torque (gravity compensation + damping) was returned."""
    active_torque_limits: np.ndarray
    """(nv,) bool, joints whose torque is at its limit (within 1e-6 relative)."""


class QPProblem(NamedTuple):
    """The dense QP of one step: min ½ q̈ᵀPq̈ + pᵀq̈ s.t. l ≤ A q̈ ≤ u, A = [M; I]."""

    P: np.ndarray
    """(nv, nv) symmetric Hessian."""
    p: np.ndarray
    """(nv,) linear term."""
    M: np.ndarray
    """(nv, nv) mass matrix (first constraint block)."""
    tau_lo: np.ndarray
    """(nv,) lower bound of M q̈ (= −τ_max − h) [N·m]."""
    tau_hi: np.ndarray
    """(nv,) upper bound of M q̈ (= τ_max − h) [N·m]."""
    qdd_lo: np.ndarray
    """(nv,) lower joint-acceleration bound [rad/s²]."""
    qdd_hi: np.ndarray
    """(nv,) upper joint-acceleration bound [rad/s²]."""


def _as_weights(value: Any, n: int, name: str, *, allow_zero: bool) -> np.ndarray:
    try:
        w = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(
            f"{name} must be a finite scalar or {n} numbers, got {value!r}", name=name, value=value
        ) from None
    if w.ndim == 0:
        w = np.full(n, float(w))
    if w.shape != (n,) or not np.all(np.isfinite(w)):
        raise InvalidInput(
            f"{name} must be a finite scalar or {n} numbers, got {value!r}", name=name, value=value
        )
    if np.any(w < 0) or (not allow_zero and np.any(w == 0)) or not np.any(w > 0):
        raise InvalidInput(
            f"{name} must be {'>= 0' if allow_zero else '> 0'}, got {value!r}",
            name=name,
            value=value,
        )
    return w


class TorqueQP:
    """Task-space torque QP of one robot (see the module docstring for the math).

    Args:
        robot: the controller's model of the arm (limits, home, defaults).
        task_weight: (6,) or scalar, ``W`` diagonal, paper order [rot, trans]; default from
            the robot's TOML.
        w_posture, w_tau: regularisation weights (defaults from the TOML).
        posture_kp, posture_kd: joint PD of ``q̈_post`` [1/s², 1/s].
        dt: control period [s] used by the limit-keeping acceleration bounds.
        position_margin: the bounds keep each joint this far [rad] inside its position
            limits (default 0.01 rad), so that the arm stops short of the hardware limit.
        max_braking: a braking demand (velocity above the braking ceiling) may exceed
            accel_limit up to this factor (default 4); beyond the one-period demand it is
            capped so that the step stays feasible whenever the torques allow that much.
        solver: one of :data:`SOLVERS`.
        osqp_settings: overrides of :data:`OSQP_SETTINGS`.
        unconstrained_first: try the closed form ``−P⁻¹p`` before OSQP and skip OSQP when it
            is feasible (it is then the exact optimum: the QP is strictly convex). The same
            τ and q̈ to round-off, ``iterations = 0`` and ``solve_time_s = 0`` on skipped
            steps, OSQP warm-started from the last solution when a constraint becomes active.
            Off by default (DESIGN.md §5 runs OSQP every step); about 13 µs less per step on
            the Panda when no limit is active.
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
        position_margin: float = 0.01,
        max_braking: float = 4.0,
        solver: str = "osqp",
        osqp_settings: dict[str, Any] | None = None,
        unconstrained_first: bool = False,
    ) -> None:
        cfg = robot.config.qp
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
        self.task_weight = _as_weights(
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
        self.position_margin = nonnegative(position_margin, "position_margin")
        self.max_braking = positive(max_braking, "max_braking")
        if self.max_braking < 1.0:
            raise InvalidInput(
                f"max_braking must be >= 1, got {max_braking!r}",
                name="max_braking",
                value=max_braking,
            )
        if np.any(robot.q_upper - robot.q_lower <= 2 * self.position_margin):
            raise InvalidInput(
                f"position_margin {position_margin!r} leaves no joint range",
                name="position_margin",
                value=position_margin,
            )
        self.fallback_count = 0
        self.solve_count = 0
        if not isinstance(unconstrained_first, bool):
            raise InvalidInput(
                f"unconstrained_first must be True or False, got {unconstrained_first!r}",
                name="unconstrained_first",
                value=unconstrained_first,
            )
        self.unconstrained_first = unconstrained_first
        self.skipped_count = 0  # solves answered by the closed form without OSQP
        self._last_qdd: np.ndarray | None = None  # a skipped step's solution (warm start)

        # constant per-robot arrays (bounds packed as [upper side; lower side mirrored])
        self._tau_lim = robot.tau_limit.copy()
        self._q_home = robot.q_home.copy()
        self._inv_dt = k = 1.0 / self.dt
        self._damp = cfg.fallback_damping
        # CSC order of the upper triangle of P: column j holds rows 0..j
        cols = np.concatenate([np.full(j + 1, j) for j in range(n)])
        rows = np.concatenate([np.arange(j + 1) for j in range(n)])
        self._triu = (rows, cols)
        self._triu_flat = rows * n + cols
        # A = [M; I] in CSC (column-major) order: column j = [M[:, j]; e_j]
        self._At = np.zeros((n, 2 * n))  # Aᵀ, C order = A's CSC data order
        self._At[:, n:] = np.eye(n)
        self._Ax = self._At.reshape(-1)  # view: OSQP's Ax
        self._K = np.zeros((3 * n, 3 * n))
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
        # --- one product S [q; v; 1] gives the posture residual and the bound terms:
        # rows   0..n    r_post = √w_post (k_p (q − q_home) + k_d v)   (= −√w_post q̈_post)
        #        n..3n   B' = k² (lim₂ − s q)                  (distance to the limit / dt²)
        #       3n..5n   C' = 2 a_b k² (lim₂ − s (q + dt v))   (braking-distance term)
        #       5n..7n   V' = k s v
        # with s = [+1; −1] (upper side; lower side mirrored), lim₂ = [q_max − m; −(q_min + m)]
        # (infinite limits clipped at 1e6 rad: the same bounds, and finite terms) and k = 1/dt
        # (the bounds in units of rad/s², module docstring). The posture rows of S and G
        # change only with posture_scale.
        m = self.position_margin
        lim2 = np.concatenate((robot.q_upper - m, -(robot.q_lower + m)))
        lim2 = np.clip(lim2, -1e6, 1e6)
        two_ab2 = 2.0 * cfg.braking_fraction * np.concatenate((robot.accel_limit,) * 2)
        I = np.eye(n)
        SI = np.vstack((I, -I))  # s as a (2n, n) map
        Z = np.zeros((2 * n, n))
        S = np.zeros((7 * n, 2 * n + 1))
        S[n : 3 * n] = np.hstack((-(k * k) * SI, Z, (k * k) * lim2[:, None]))
        cq = two_ab2[:, None] * (k * k)
        S[3 * n : 5 * n] = np.hstack((-cq * SI, -cq * self.dt * SI, cq * lim2[:, None]))
        S[5 * n :] = np.hstack((Z, k * SI, np.zeros((2 * n, 1))))
        self._S = S
        self._wp = math.nan  # w_post · posture_scale the posture rows of S and G hold
        self._qv1 = np.zeros(2 * n + 1)
        self._qv1[-1] = 1.0
        # work vector: [r (6 + 2n); B' (2n); C' (2n); V' (2n)]
        self._W = np.zeros(6 + 8 * n)
        self._r = self._W[: 6 + 2 * n]
        self._vlimk2 = k * np.concatenate((robot.v_limit, robot.v_limit))
        self._amax = robot.accel_limit.copy()
        self._nbrake2 = -self.max_braking * np.concatenate((robot.accel_limit,) * 2)
        self._ntau_lim = -self._tau_lim
        self._act_tol = -1e-6 * self._tau_lim
        self._l = np.empty(2 * n)
        self._u = np.empty(2 * n)
        self._nlo = np.empty(n)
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

    # ---------------------------------------------------------------- OSQP native set-up
    def _setup_osqp(self, overrides: dict[str, Any]) -> None:
        import osqp

        n = self.n
        if not isinstance(overrides, dict):
            raise InvalidInput(
                f"osqp_settings must be a dict, got {overrides!r}",
                name="osqp_settings",
                value=overrides,
            )
        unknown = sorted(set(overrides) - set(OSQP_SETTINGS) - _OTHER_OSQP_SETTINGS)
        if unknown:
            raise InvalidInput(
                f"osqp_settings: unknown setting(s) {unknown}",
                name="osqp_settings",
                value=overrides,
            )
        settings = {**OSQP_SETTINGS, **overrides}
        ones_triu = np.triu(np.ones((n, n)))
        P = sp.csc_matrix(ones_triu)  # all n(n+1)/2 entries structurally present
        # A = [M; I] with a full pattern: the identity block's off-diagonal zeros stay explicit
        A = sp.csc_matrix(
            (np.ones(2 * n * n), np.tile(np.arange(2 * n), n), np.arange(0, 2 * n * n + 1, 2 * n)),
            shape=(2 * n, n),
        )
        assert P.nnz == n * (n + 1) // 2 and A.nnz == 2 * n * n
        # a well-posed placeholder problem at home; real data come with the first update
        self._prob = osqp.OSQP()
        try:
            self._prob.setup(P, np.zeros(n), A, -np.ones(2 * n), np.ones(2 * n), **settings)
        except (TypeError, ValueError) as e:  # OSQP rejects a setting's type or value
            raise InvalidInput(
                f"osqp_settings: OSQP rejects {overrides!r}: {e}",
                name="osqp_settings",
                value=overrides,
            ) from None
        self.settings = settings
        # the extension object skips the Python wrapper's per-call copies and bookkeeping;
        # its update_data_vec/update_data_mat/solve are what OSQP.update/solve call
        ext = getattr(self._prob, "_solver", None)
        if ext is not None and all(
            hasattr(ext, a) for a in ("update_data_vec", "update_data_mat", "solve", "info")
        ):
            self._ext = ext

    # ---------------------------------------------------------------- problem data
    def _set_posture(self, wp: float) -> None:
        """Posture rows of S and G for the weight ``wp`` = w_post · posture_scale."""
        n = self.n
        swp = math.sqrt(wp)
        S = self._S
        S[:n] = 0.0
        S[:n, :n] = swp * self.posture_kp * np.eye(n)
        S[:n, n : 2 * n] = swp * self.posture_kd * np.eye(n)
        S[:n, -1] = -swp * self.posture_kp * self._q_home
        self._G[6 + n :] = swp * np.eye(n)
        self._wp = wp

    def _data(
        self, state: State, accel_des: np.ndarray, posture_scale: float
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """P (full, symmetric), p, and whether every input was finite; leaves the bound
        terms in the work vector (see ``__init__``). Hot path: 1-D contiguous numpy calls."""
        n = self.n
        G, W = self._G, self._W
        wp = self.w_posture * posture_scale
        if wp != self._wp:
            self._set_posture(wp)
        qv1 = self._qv1
        qv1[:n] = state.q
        qv1[n : 2 * n] = state.v
        np.matmul(self._S, qv1, out=W[6 + n :])  # r_post, B', C', V'
        np.subtract(state.Jdot_qdot, accel_des, out=W[:6])
        np.multiply(state.h, self._swt, out=W[6 : 6 + n])
        np.multiply(state.M, self._swt, out=G[6 : 6 + n])
        if self._unit_w:
            G[:6] = state.J
        else:
            W[:6] *= self._sw
            np.multiply(state.J, self._sw_col, out=G[:6])
        # squares, not sums: ±inf entries must not produce inf − inf warnings; √0 · ±inf and
        # NaN stay NaN, so every input (J, M, h, J̇q̇, a*, q, v) is covered, and a finite
        # ‖G‖² + ‖r‖² bounds every entry of P and p
        r = self._r
        ok = math.isfinite(self._Gf @ self._Gf + W @ W)
        return G.T @ G, G.T @ r, ok

    def _accel_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint acceleration bounds keeping position and velocity limits (module docstring),
        from the terms :meth:`_data` left in the work vector: ``(q̈_hi, −q̈_lo)``, written into
        ``u[n:]`` and a buffer (overwritten by the next call).

        In units of 1/dt: ``min(√C', k v_max, max(B', 0)) − V'`` is the raw bound (reach the
        ceiling in one period), then capped by accel_limit."""
        n = self.n
        W = self._W
        bc = W[6 + 2 * n : 6 + 6 * n]
        np.maximum(bc, 0.0, out=bc)
        d = bc[2 * n :]
        np.sqrt(d, out=d)  # braking-distance velocity ceiling (× k)
        np.minimum(d, self._vlimk2, out=d)
        np.minimum(d, bc[: 2 * n], out=d)  # no step past the limit
        d -= W[6 + 6 * n :]  # raw bounds [q̈_hi; −q̈_lo]: reach the ceiling in one period
        hi, nlo = self._u[n:], self._nlo
        np.minimum(d[:n], self._amax, out=hi)  # never accelerate harder than accel_limit ...
        np.minimum(d[n:], self._amax, out=nlo)
        if _min(hi + nlo) < 0.0:
            # ... but braking demands beyond accel_limit stay: with v above the ceiling the
            # clipped interval would be empty (or force too weak a braking); use the raw
            # interval on those joints, bounded only by the torque limits
            bad = hi + nlo < 0.0
            cap = -self._nbrake2[:n][bad]
            h_ = np.clip(d[:n][bad], -cap, cap)
            # keep the interval at least 0.1·accel_limit wide: OSQP converges badly on
            # an equality-like box row (measured: max_iter on a problem DAQP solves)
            nlo[bad] = np.maximum(np.clip(d[n:][bad], -cap, cap), 0.025 * cap - h_)
            hi[bad] = h_
        return hi, nlo

    def problem(self, state: State, accel_des: np.ndarray, posture_scale: float = 1.0) -> QPProblem:
        """The dense problem of this step (for cross-checks and tests; not the hot path)."""
        P, p, _ = self._data(state, np.asarray(accel_des, dtype=float), posture_scale)
        hi, nlo = self._accel_bounds()
        h = state.h
        return QPProblem(
            0.5 * (P + P.T),
            p,
            state.M.copy(),
            -self._tau_lim - h,
            self._tau_lim - h,
            -nlo,
            hi.copy(),
        )

    # ---------------------------------------------------------------- solve
    def solve(self, state: State, accel_des: np.ndarray, posture_scale: float = 1.0) -> QPResult:
        """Joint torques for the desired body-twist derivative ``accel_des`` (6,) [rad/s²,
        m/s², EE frame, paper order] at ``state``; ``posture_scale`` multiplies ``w_posture``
        for this step (the controller raises it while its reference governor saturates).
        Never raises on numerical trouble: see the fallback in the module docstring."""
        self.solve_count += 1
        if self.solver != "osqp":
            return self._solve_qpsolvers(state, accel_des, posture_scale)
        n = self.n
        # --- data: P (full, symmetric), p, A = [M; I], l, u
        P, p, ok = self._data(state, accel_des, posture_scale)
        if not ok:
            return self._fallback(state, "nonfinite_input", 0, 0.0)
        h = state.h
        l_, u_ = self._l, self._u
        _, nlo = self._accel_bounds()  # fills u[n:]
        if self.unconstrained_first:
            res = self._unconstrained(state, P, p, 0, 0.0)
            if res is not None:
                self.skipped_count += 1
                self._last_qdd = res.qdd
                return res
        Px = P.take(self._triu_flat)
        self._At[:, :n] = state.M  # row j of Aᵀ (= CSC column j of A) holds M[j, :]
        np.negative(nlo, out=l_[n:])
        np.subtract(self._ntau_lim, h, out=l_[:n])
        np.subtract(self._tau_lim, h, out=u_[:n])
        # --- update + solve
        t0 = time.perf_counter()
        ext = self._ext
        if self._last_qdd is not None:  # OSQP was skipped: start from that solution
            if ext is not None:
                ext.warm_start(self._last_qdd, np.zeros(2 * n))
            else:
                self._prob.warm_start(x=self._last_qdd, y=np.zeros(2 * n))
            self._last_qdd = None
        if ext is not None:
            ext.update_data_vec(q=p, l=l_, u=u_)
            ext.update_data_mat(P_x=Px, P_i=None, A_x=self._Ax, A_i=None)
            ext.solve()
            info = ext.info
            status_val, iters = info.status_val, info.iter
            sol = ext.solution
            x, y = sol.x, sol.y
        else:  # public API (same calls, plus the wrapper's bookkeeping)
            self._prob.update(Px=Px, q=p, l=l_, u=u_, Ax=self._Ax)
            res = self._prob.solve(raise_error=False)
            status_val, iters, x, y = res.info.status_val, res.info.iter, res.x, res.y
        dt_s = time.perf_counter() - t0  # OSQP update + solve (refinement not included)
        if status_val == 1:  # OSQP_SOLVED
            if y @ y <= 1e-24:  # no active constraint: x = −P⁻¹ p if feasible (_refine's
                # fast path, with _finish's torque check fused; else the general path)
                res = self._unconstrained(state, P, p, iters, dt_s)
                if res is not None:
                    return res
            x = self._refine(P, p, l_, u_, np.array(x), y)
            return self._finish(state, x, "solved", iters, dt_s)
        if status_val in (2, 7):  # solved_inaccurate / max_iter_reached: KKT-verify instead
            x0 = np.array(x)
            xr = self._refine(P, p, l_, u_, x0, y)
            if xr is not x0:  # _refine returns its input unless the KKT conditions hold
                return self._finish(state, xr, "solved_refined", iters, dt_s)
        return self._fallback(state, _OSQP_STATUS.get(status_val, str(status_val)), iters, dt_s)

    def _unconstrained(
        self, state: State, P: np.ndarray, p: np.ndarray, iters: int, dt_s: float
    ) -> QPResult | None:
        """The result at ``q̈ = −P⁻¹p`` if it satisfies every constraint (torques within the
        limits, the acceleration bounds :meth:`_accel_bounds` left in ``u[n:]`` and ``_nlo``
        within ``_FEAS_TOL``), else None."""
        _, xr, info = _dposv(P, -p)
        if info:
            return None
        n = self.n
        tau = state.M @ xr
        tau += state.h
        excess = np.abs(tau)
        excess -= self._tau_lim
        if (
            _max(excess) <= 0.0
            and _max(xr - self._u[n:]) <= _FEAS_TOL
            and _min(xr + self._nlo) >= -_FEAS_TOL
        ):
            return QPResult(tau, xr, "solved", int(iters), dt_s, False, excess >= self._act_tol)
        return None

    def _refine(
        self,
        P: np.ndarray,
        p: np.ndarray,
        l_: np.ndarray,
        u_: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
    ) -> np.ndarray:
        """Exact solution on OSQP's active set (what OSQP's polishing does, without its
        console message, plus a few active-set corrections).

        OSQP's ADMM leaves y_i at round-off level on constraints whose projection is inactive,
        so ``|y_i| > 1e-9 max(1, ‖y‖∞)`` is the active-set guess (y > 0: upper bound, y < 0:
        lower). Solve the equality-constrained KKT system on it; then, one row at a time, drop
        the row with the most wrongly signed multiplier or else add the most violated row, at
        most ``_REFINE_ITERS`` solves.
        Accept only a solution that is primal feasible (``_FEAS_TOL``) with correctly signed
        multipliers, else keep OSQP's iterate."""
        n = self.n
        At = self._At
        tol = _FEAS_TOL
        if y @ y <= 1e-24:  # fast path: no active constraint, x = −P⁻¹ p
            _, xr, info = _dposv(P, -p)
            if info == 0:
                Ax = At.T @ xr
                if _max(np.maximum(l_ - Ax, Ax - u_)) <= tol:
                    return xr
        ay = np.abs(y)
        aymax = _max(ay)
        side = np.sign(y)  # +1 upper, -1 lower active, 0 inactive
        side[ay <= 1e-9 * max(1.0, aymax)] = 0.0
        for _ in range(_REFINE_ITERS):
            act = np.flatnonzero(side)
            m = act.size
            if m > n:
                return x
            try:
                if m == 0:
                    _, xr, info = _dposv(P, -p)
                    if info:
                        return x
                    nu = None
                else:
                    sa = side[act]
                    Aa = At.T[act]
                    K = self._K[: n + m, : n + m]
                    K[:n, :n] = P
                    K[:n, n:] = Aa.T
                    K[n:, :n] = Aa
                    K[n:, n:] = 0.0
                    rhs = np.concatenate((-p, np.where(sa > 0, u_[act], l_[act])))
                    _, _, sol, info = _dgesv(K, rhs)
                    if info:
                        return x
                    xr = sol[:n]
                    nu = sol[n:] * sa  # >= 0 when correctly signed
            except np.linalg.LinAlgError:
                return x
            Ax = At.T @ xr
            lo_v = l_ - Ax
            hi_v = Ax - u_
            worst = np.maximum(lo_v, hi_v)
            if nu is not None and nu.min() < -1e-9 * (1.0 + np.abs(nu).max()):
                side[act[np.argmin(nu)]] = 0.0  # drop the most wrongly signed row
            elif worst.max() > tol:
                i = int(np.argmax(worst))  # add the most violated row
                side[i] = 1.0 if hi_v[i] > lo_v[i] else -1.0
            else:
                return xr
        return x

    def _finish(
        self, state: State, qdd: np.ndarray, status: str, iters: int, dt_s: float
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
            qdd = _dposv(M, tau - h)[1]  # keep tau = M qdd + h exact
        return QPResult(tau, qdd, status, int(iters), dt_s, False, excess >= self._act_tol)

    def _fallback(self, state: State, reason: str, iters: int, dt_s: float) -> QPResult:
        """Safe torque ``clip(h − c M v)``: computed-torque damping (q̈ = −c v when within the
        limits), clipped to the limits."""
        self.fallback_count += 1
        lim = self._tau_lim
        with np.errstate(all="ignore"):
            tau = state.h - self._damp * (state.M @ state.v)
            if not np.all(np.isfinite(tau)):
                tau = self.robot.gravity(state.q)
            tau = np.clip(tau, -lim, lim)
            if not np.all(np.isfinite(tau)):
                tau = np.zeros(self.n)
            try:
                qdd = np.linalg.solve(state.M, tau - state.h)
            except np.linalg.LinAlgError:
                qdd = np.full(self.n, np.nan)
        if self._ext is not None:  # do not warm-start the next step from a bad iterate
            self._ext.warm_start(np.zeros(self.n), np.zeros(2 * self.n))
        active = np.abs(tau) >= lim * (1 - 1e-6)
        return QPResult(tau, qdd, f"fallback:{reason}", int(iters), dt_s, True, active)

    def _solve_qpsolvers(
        self, state: State, accel_des: np.ndarray, posture_scale: float = 1.0
    ) -> QPResult:
        import qpsolvers

        accel_des = np.asarray(accel_des, dtype=float)
        if not (
            np.all(np.isfinite(accel_des))
            and np.all(np.isfinite(state.M))
            and np.all(np.isfinite(state.h))
        ):
            return self._fallback(state, "nonfinite_input", 0, 0.0)
        pr = self.problem(state, accel_des, posture_scale)
        name = "osqp" if self.solver == "qpsolvers-osqp" else self.solver
        opts: dict[str, Any] = {}
        if name == "osqp":
            opts = {k: OSQP_SETTINGS[k] for k in ("eps_abs", "eps_rel", "max_iter", "polishing")}
        G = np.vstack((pr.M, -pr.M))
        hv = np.concatenate((pr.tau_hi, -pr.tau_lo))
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():  # per-call conversions/status chatter
                warnings.simplefilter("ignore")
                x = qpsolvers.solve_qp(
                    pr.P, pr.p, G, hv, lb=pr.qdd_lo, ub=pr.qdd_hi, solver=name, **opts
                )
        except Exception as e:  # solver-specific errors (e.g. quadprog's ValueError)
            return self._fallback(state, f"{name}:{type(e).__name__}", 0, time.perf_counter() - t0)
        dt_s = time.perf_counter() - t0
        if x is None or not np.all(np.isfinite(x)):
            return self._fallback(state, f"{name}:failed", 0, dt_s)
        return self._finish(state, np.asarray(x, dtype=float), "solved", 0, dt_s)

    def reset(self) -> None:
        """Forget the warm start and the counters."""
        self.fallback_count = 0
        self.solve_count = 0
        self.skipped_count = 0
        self._last_qdd = None
        if self._ext is not None:
            self._ext.warm_start(np.zeros(self.n), np.zeros(2 * self.n))


_OSQP_STATUS = {
    2: "solved_inaccurate",
    3: "primal_infeasible",
    4: "primal_infeasible_inaccurate",
    5: "dual_infeasible",
    6: "dual_infeasible_inaccurate",
    7: "max_iter_reached",
    8: "time_limit_reached",
    9: "non_convex",
    10: "interrupted",
    11: "unsolved",
}
