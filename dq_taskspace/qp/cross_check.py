"""The torque QP's cross-check solvers: ``daqp``, ``quadprog``, ``proxqp`` and ``osqp`` per call,
through ``qpsolvers.solve_qp`` on the same problem (:meth:`~dq_taskspace.qp.problem.QPProblem.\
qpsolvers_form`). They rebuild the problem each call and are not meant for the loop.

:class:`QpsolversCrossCheck` is a base class of :class:`~dq_taskspace.qp.torque_qp.TorqueQP`.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np

from dq_taskspace.qp.osqp_api import OSQP_SETTINGS
from dq_taskspace.qp.problem import QPResult
from dq_taskspace.robot.model import State

__all__ = ["QpsolversCrossCheck"]


class QpsolversCrossCheck:
    """The ``qpsolvers`` path of :class:`~dq_taskspace.qp.torque_qp.TorqueQP` (a base class of
    it), for ``solver`` other than ``"osqp"``."""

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
        if not self._rows_ok():
            return self._fallback(state, "bad_constraint_rows", 0, 0.0)
        name = "osqp" if self.solver == "qpsolvers-osqp" else self.solver
        opts: dict[str, Any] = {}
        if name == "osqp":
            opts = {k: OSQP_SETTINGS[k] for k in ("eps_abs", "eps_rel", "max_iter", "polishing")}
        G, hv, lb, ub = pr.qpsolvers_form()
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():  # per-call conversions/status chatter
                warnings.simplefilter("ignore")
                x = qpsolvers.solve_qp(pr.P, pr.p, G, hv, lb=lb, ub=ub, solver=name, **opts)
        except Exception as e:  # solver-specific errors (e.g. quadprog's ValueError)
            return self._fallback(state, f"{name}:{type(e).__name__}", 0, time.perf_counter() - t0)
        dt_s = time.perf_counter() - t0
        if x is None or not np.all(np.isfinite(x)):
            return self._fallback(state, f"{name}:failed", 0, dt_s)
        x = np.asarray(x, dtype=float)
        # active rows: within 1e-6 relative of a bound (the solvers' own tolerances)
        Ax = pr.A @ x
        tol = 1e-6 * (1.0 + np.abs(Ax))
        side = np.where(pr.upper - Ax <= tol, 1.0, 0.0) - np.where(Ax - pr.lower <= tol, 1.0, 0.0)
        side[(pr.upper - Ax <= tol) & (Ax - pr.lower <= tol)] = 1.0  # an equality row
        return self._finish(state, x, "solved", 0, dt_s, side)
