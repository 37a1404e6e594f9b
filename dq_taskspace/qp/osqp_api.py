"""The torque QP through OSQP's own API: set up once, updated and warm-started each step.

OSQP is used through its own API, set up once with a dense, fixed sparsity pattern (explicit
zeros kept: the n(n+1)/2 upper-triangle entries of P and all m·n entries of A), then each step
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

:class:`OsqpSolve` is a base class of :class:`~dq_taskspace.qp.torque_qp.TorqueQP` (its
attributes are set by ``TorqueQP.__init__``); the compiled twin is ``native/src/qp/osqp_api.cpp``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import scipy.sparse as sp

from dq_taskspace.errors import InvalidInput
from dq_taskspace.qp.active_set import active_guess
from dq_taskspace.qp.problem import INACCURATE, QPResult
from dq_taskspace.robot.model import State

__all__ = ["OSQP_SETTINGS", "OsqpSolve", "osqp_status_name", "settings_dict"]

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


class OsqpSolve:
    """OSQP's set-up and each step's update and solve in
    :class:`~dq_taskspace.qp.torque_qp.TorqueQP` (a base class of it)."""

    def _setup_osqp(self, overrides: dict[str, Any]) -> None:
        import osqp

        n, m = self.n, self.n_rows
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
        # A (m, n) with a full pattern: zeros (the identity blocks' off-diagonal) stay explicit
        A = sp.csc_matrix(
            (np.ones(m * n), np.tile(np.arange(m), n), np.arange(n + 1) * m),
            shape=(m, n),
        )
        assert P.nnz == n * (n + 1) // 2 and A.nnz == m * n
        # a well-posed placeholder problem; real data come with the first update
        self._prob = osqp.OSQP()
        try:
            self._prob.setup(P, np.zeros(n), A, -np.ones(m), np.ones(m), **settings)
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

    def _solve(self, state: State, accel_des: np.ndarray, posture_scale: float) -> QPResult:
        self.solve_count += 1
        if self.solver != "osqp":
            return self._solve_qpsolvers(state, accel_des, posture_scale)
        # --- data: P (full, symmetric), p; the constraints' A, l, u
        P, p, ok = self._data(state, accel_des, posture_scale)
        if not ok:
            return self._fallback(state, "nonfinite_input", 0, 0.0)
        self._fill(state)
        if not self._rows_ok():
            return self._fallback(state, "bad_constraint_rows", 0, 0.0)
        l_, u_ = self._l, self._u
        if self.unconstrained_first:
            res = self._unconstrained(state, P, p, 0, 0.0)
            if res is not None:
                self.skipped_count += 1
                self._last_qdd = res.qdd
                return res
        Px = P.take(self._triu_flat)
        # --- update + solve
        t0 = time.perf_counter()
        ext = self._ext
        if self._last_qdd is not None:  # OSQP was skipped: start from that solution
            if ext is not None:
                ext.warm_start(self._last_qdd, np.zeros(self.n_rows))
            else:
                self._prob.warm_start(x=self._last_qdd, y=np.zeros(self.n_rows))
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
            x, side = self._refine(P, p, l_, u_, np.array(x), y)
            if side is not None:
                return self._finish(state, x, "solved", iters, dt_s, side)
            res = self._finish(state, x, INACCURATE, iters, dt_s, active_guess(y))
            self.inaccurate_count += not res.fallback
            return res
        if status_val in (2, 7):  # solved_inaccurate / max_iter_reached: KKT-verify instead
            xr, side = self._refine(P, p, l_, u_, np.array(x), y)
            if side is not None:  # the KKT conditions hold
                return self._finish(state, xr, "solved_refined", iters, dt_s, side)
        return self._fallback(state, _OSQP_STATUS.get(status_val, str(status_val)), iters, dt_s)


def settings_dict(s: Any) -> dict[str, Any]:
    """Every public OSQP setting of an extension's settings object, as plain numbers (the
    C library's fields; enums as their integer values)."""
    out: dict[str, Any] = {}
    for name in dir(s):
        if name.startswith("_"):
            continue
        val = getattr(s, name)
        if isinstance(val, bool | int | float):
            out[name] = val
        elif hasattr(val, "value"):  # pybind11 enums
            out[name] = int(val.value)
        else:
            out[name] = int(val)
    return out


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


def osqp_status_name(code: int) -> str:
    """OSQP's name of a non-solved status code (its ``OSQP_*`` enum; the code itself as text
    when unknown), as a fallback status reads it: ``"fallback:" + name``."""
    return _OSQP_STATUS.get(code, str(code))
