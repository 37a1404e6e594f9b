"""The torque QP's exact refinement of OSQP's answer on its active set, and the closed form.

When OSQP stops at ``max_iter`` or "solved inaccurate" (it does on degenerate steps, which DAQP
solves), the active-set refinement is tried from its iterate and accepted only if the KKT
conditions verify (status ``"solved_refined"``). When OSQP reports solved but the refinement
does not verify (degenerate active sets, e.g. more active rows than variables or parallel
rows), the step uses OSQP's answer (within its 1e-4 tolerances, its torques still checked and
clipped) with the distinct status ``"inaccurate"``
(:data:`~dq_taskspace.qp.problem.INACCURATE`), counted in ``TorqueQP.inaccurate_count``: never
reported as solved. Without active constraints the answer is the closed form ``−P⁻¹p``.

:class:`ActiveSetRefinement` is a base class of :class:`~dq_taskspace.qp.torque_qp.TorqueQP`
(its attributes are set by ``TorqueQP.__init__``); the compiled twin is
``native/src/qp/active_set.cpp``.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgesv as _dgesv
from scipy.linalg.lapack import dposv as _dposv

from dq_taskspace.qp.problem import QPResult
from dq_taskspace.robot.model import State

__all__ = ["ActiveSetRefinement", "active_guess"]

_max = np.maximum.reduce
_min = np.minimum.reduce

# active-set corrections after OSQP (see TorqueQP._refine)
_REFINE_ITERS = 8
# primal feasibility tolerance of the refined solution [in each row's unit: N·m on torque rows,
# rad/s² on joint rows]; the KKT solution is exact to round-off (~1e-12) on its active set
_FEAS_TOL = 1e-8


class ActiveSetRefinement:
    """The closed form and the active-set refinement of
    :class:`~dq_taskspace.qp.torque_qp.TorqueQP` (a base class of it)."""

    def _unconstrained(
        self, state: State, P: np.ndarray, p: np.ndarray, iters: int, dt_s: float
    ) -> QPResult | None:
        """The result at ``q̈ = −P⁻¹p`` if it satisfies every constraint row (``l``, ``u``
        within ``_FEAS_TOL``) with the torques within their limits, else None."""
        _, xr, info = _dposv(P, -p)
        if info:
            return None
        if self.n_rows:
            Ax = self._A @ xr
            if _max(Ax - self._u) > _FEAS_TOL or _min(Ax - self._l) < -_FEAS_TOL:
                return None
        tau = state.M @ xr
        tau += state.h
        excess = np.abs(tau)
        excess -= self._tau_lim
        if _max(excess) <= 0.0:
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
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Exact solution on OSQP's active set (what OSQP's polishing does, without its
        console message, plus a few active-set corrections): ``(q̈, side)`` with ``side`` (m,)
        the active set (+1 upper, −1 lower, 0 inactive) when the KKT conditions verify, else
        ``(x, None)`` (OSQP's iterate).

        OSQP's ADMM leaves y_i at round-off level on constraints whose projection is inactive,
        so ``|y_i| > 1e-9 max(1, ‖y‖∞)`` is the active-set guess (y > 0: upper bound, y < 0:
        lower). Solve the equality-constrained KKT system on it; then, one row at a time, drop
        the row with the most wrongly signed multiplier or else add the most violated row, at
        most ``_REFINE_ITERS`` solves.
        Accept only a solution that is primal feasible (``_FEAS_TOL``) with correctly signed
        multipliers."""
        n = self.n
        At = self._At
        tol = _FEAS_TOL
        if y @ y <= 1e-24:  # fast path: no active constraint, x = −P⁻¹ p
            _, xr, info = _dposv(P, -p)
            if info == 0:
                Ax = At.T @ xr
                if _max(np.maximum(l_ - Ax, Ax - u_), initial=-np.inf) <= tol:
                    return xr, np.zeros(self.n_rows)
        side = active_guess(y)
        for _ in range(_REFINE_ITERS):
            act = np.flatnonzero(side)
            m = act.size
            if m > n:
                return x, None
            try:
                if m == 0:
                    _, xr, info = _dposv(P, -p)
                    if info:
                        return x, None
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
                        return x, None
                    xr = sol[:n]
                    nu = sol[n:] * sa  # >= 0 when correctly signed
            except np.linalg.LinAlgError:
                return x, None
            Ax = At.T @ xr
            lo_v = l_ - Ax
            hi_v = Ax - u_
            worst = np.maximum(lo_v, hi_v)
            if nu is not None and nu.min() < -1e-9 * (1.0 + np.abs(nu).max()):
                side[act[np.argmin(nu)]] = 0.0  # drop the most wrongly signed row
            elif _max(worst, initial=-np.inf) > tol:
                i = int(np.argmax(worst))  # add the most violated row
                side[i] = 1.0 if hi_v[i] > lo_v[i] else -1.0
            else:
                return xr, side
        return x, None

    def _active(self, side: np.ndarray | None) -> tuple[str, ...]:
        """Names of the constraints with a nonzero entry of ``side`` (m,), counted in
        :attr:`active_counts`."""
        if side is None or not side.any():
            return ()
        names = tuple(name for name, sl in self._slices if side[sl].any())
        for name in names:
            self.active_counts[name] += 1
        return names


def active_guess(y: np.ndarray) -> np.ndarray:
    """OSQP's active set from its multipliers y (m,): +1 upper, −1 lower, 0 inactive, where
    ``|y_i| > 1e-9 max(1, ‖y‖∞)`` (ADMM leaves y_i at round-off on inactive rows)."""
    ay = np.abs(y)
    side = np.sign(y)
    side[ay <= 1e-9 * max(1.0, _max(ay, initial=0.0))] = 0.0
    return side
