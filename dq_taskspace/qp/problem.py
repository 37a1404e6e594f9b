"""The torque QP's problem of one step: its cost, its stacked constraint rows, its result.

Variables: the joint accelerations ``q̈`` (nv) alone. The dynamics ``τ = M q̈ + h`` are
substituted, so the problem has nv variables (and, with the default constraints, 2·nv rows)
instead of 2·nv variables and an nv-row equality block: a smaller KKT system for OSQP each
step, and τ is recovered exactly from q̈ (no equality residual between τ and M q̈ + h).

Cost (all terms in the EE frame / joint space, paper order ``[rot, trans]``)::

    ½ (J q̈ + J̇q̇ − a*)ᵀ W (J q̈ + J̇q̇ − a*) + ½ w_post ‖q̈ − q̈_post‖² + ½ w_τ ‖M q̈ + h‖²

    ⇒  P = Jᵀ W J + w_post I + w_τ M²,   p = Jᵀ W (J̇q̇ − a*) − w_post q̈_post + w_τ M h

with ``W = diag(task_weight)``, ``a*`` the law's desired body-twist derivative and
``q̈_post = k_p,post (q_home − q) − k_d,post v`` a joint PD toward the home posture, or, after
:meth:`TorqueQP.set_posture_reference` ``(q_r, v_r, a_r)`` (a planned joint path),
``q̈_post = a_r + k_p,post (q_r − q) + k_d,post (v_r − v)``: the home PD plus the constant
offset ``δ = a_r + k_p,post (q_r − q_home) + k_d,post v_r`` (one subtraction in the hot path).

In the loop the cost is formed as one stacked least-squares problem ``½‖G q̈ + r‖²`` with
``G = [√W J; √w_τ M; √w_post I]`` and ``r = [√W (J̇q̇ − a*); √w_τ h; −√w_post q̈_post]``:
``P = GᵀG`` and ``p = Gᵀr`` are two matrix products, and one more product of a constant
matrix with ``[q; v; 1]`` gives the posture residual (the hot path is ~30 small numpy calls;
weights, gains and limits are fixed at construction).

Constraints: whatever list of :class:`~dq_taskspace.qp.constraints.Constraint` objects the QP
is given (default :func:`~dq_taskspace.qp.constraints.default_constraints`: the hard torque
limits ``−τ_max − h ≤ M q̈ ≤ τ_max − h`` and the limit-keeping joint bounds
``q̈_lo(q, v) ≤ q̈ ≤ q̈_hi(q, v)``, see :mod:`dq_taskspace.qp.constraints`). Each constraint is
bound to the robot and ``dt`` at construction and declares its row count there; the QP stacks
their rows in order, ``lower ≤ A q̈ ≤ upper`` with ``A`` of ``m = Σ m_i`` rows, and nothing in
it knows which constraints exist.

:class:`QPAssembly` is the part of :class:`~dq_taskspace.qp.torque_qp.TorqueQP` that builds
this problem (a base class of it: its attributes are set by ``TorqueQP.__init__``).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from dq_taskspace._checks import is_complex
from dq_taskspace.errors import InvalidInput
from dq_taskspace.qp.constraints import (
    Constraint,
    ConstraintRows,
    JointLimits,
    TorqueRate,
    default_constraints,
)
from dq_taskspace.robot.model import State

__all__ = ["INACCURATE", "QPAssembly", "QPProblem", "QPResult", "as_weights", "check_solve_args"]

#: Status of a step whose refinement did not verify: OSQP's own answer (its 1e-4 tolerances),
#: used as it is but never reported as solved; counted in :attr:`TorqueQP.inaccurate_count`.
INACCURATE = "inaccurate"

# ndarray.max() goes through a Python wrapper; the ufunc reduction is ~1 µs cheaper per call
_min = np.minimum.reduce
_sum = np.add.reduce
# OSQP_INFTY: bounds beyond it are no bound for OSQP
_OSQP_INF = 1e30


class QPResult(NamedTuple):
    """Diagnostics of one torque-QP solve (arrays owned by the result)."""

    tau: np.ndarray
    """(nv,) joint torques to apply [N·m], always finite and within ±tau_limit."""
    qdd: np.ndarray
    """(nv,) joint accelerations [rad/s²] with ``tau = M qdd + h`` (model prediction)."""
    status: str
    """``"solved"`` (the closed form, or OSQP's active set refined and KKT-verified; for the
    qpsolvers backends, the backend's own answer), ``"solved_refined"`` (OSQP stopped at
    max_iter or "solved inaccurate" and the refinement verified), ``"inaccurate"``
    (:data:`INACCURATE`: OSQP reported solved but the refinement did not verify, so the step
    uses OSQP's answer within its 1e-4 tolerances), or ``"fallback:<reason>"`` when the safe
    torque is used."""
    iterations: int
    """Solver iterations (0 when the solver did not run)."""
    solve_time_s: float
    """Wall time of OSQP's update + solve [s], without building the data and without the
    refinement (for qpsolvers backends: the whole solve_qp call)."""
    fallback: bool
    """True when the safe torque (gravity compensation + damping) was returned."""
    active_torque_limits: np.ndarray
    """(nv,) bool, joints whose torque is at its limit (within 1e-6 relative)."""
    active_constraints: tuple[str, ...] = ()
    """Names of the constraints with a row in the solution's active set (the refinement's
    active set on the native path; rows within 1e-6 relative of a bound for the qpsolvers
    backends); empty after a fallback."""


class QPProblem(NamedTuple):
    """The dense QP of one step: min ½ q̈ᵀPq̈ + pᵀq̈ s.t. lower ≤ A q̈ ≤ upper."""

    P: np.ndarray
    """(nv, nv) symmetric Hessian."""
    p: np.ndarray
    """(nv,) linear term."""
    A: np.ndarray
    """(m, nv) the constraints' rows, stacked in the QP's order."""
    lower: np.ndarray
    """(m,) lower bounds of ``A q̈`` (each row in its constraint's unit)."""
    upper: np.ndarray
    """(m,) upper bounds of ``A q̈``."""
    rows: dict[str, ConstraintRows]
    """Each constraint's rows by name (views of ``A``, ``lower``, ``upper``)."""

    def qpsolvers_form(
        self,
    ) -> tuple[np.ndarray | None, np.ndarray | None, np.ndarray | None, np.ndarray | None]:
        """``(G, h, lb, ub)`` for ``qpsolvers.solve_qp``: ``G q̈ ≤ h``, ``lb ≤ q̈ ≤ ub``.

        Rows that are a unit vector ``e_j`` go into the box (intersected per joint), the
        others into ``G`` as ``A`` (finite upper bounds) and ``−A`` (finite lower bounds): an
        exact rewriting. With the default constraints ``G = [M; −M]`` and the joint bounds
        are the box. Parts without rows are None."""
        A, lo, hi = self.A, self.lower, self.upper
        n = self.P.shape[0]
        nz = A != 0.0
        unit = (nz.sum(axis=1) == 1) & (A.sum(axis=1) == 1.0)
        lb = ub = None
        if unit.any():
            j = np.argmax(nz[unit], axis=1)
            lb, ub = np.full(n, -np.inf), np.full(n, np.inf)
            np.maximum.at(lb, j, lo[unit])
            np.minimum.at(ub, j, hi[unit])
        gu, gl = ~unit & np.isfinite(hi), ~unit & np.isfinite(lo)
        G = h = None
        if gu.any() or gl.any():
            G = np.vstack((A[gu], -A[gl]))
            h = np.concatenate((hi[gu], -lo[gl]))
        return G, h, lb, ub


def as_weights(value: Any, n: int, name: str, *, allow_zero: bool) -> np.ndarray:
    """``value`` (a scalar or ``n`` numbers) as ``n`` finite weights, each >= 0 (``allow_zero``)
    or > 0 and at least one > 0; else InvalidInput naming ``name``."""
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


def check_solve_args(state: Any, accel_des: Any) -> np.ndarray:
    """``accel_des`` as a (6,) float array, or InvalidInput naming the bad argument."""
    if not isinstance(state, State):
        raise InvalidInput(f"state: expected a State (Robot.state(q, v)), got "
                           f"{type(state).__name__}", name="state")  # fmt: skip
    if is_complex(accel_des):
        raise InvalidInput(f"accel_des: expected 6 real numbers, got {accel_des!r}",
                           name="accel_des", value=accel_des)  # fmt: skip
    try:
        a = np.asarray(accel_des, dtype=float)
    except (TypeError, ValueError):
        a = np.empty(0)
    if a.shape != (6,):
        raise InvalidInput(f"accel_des: expected 6 numbers [rot, trans], got {accel_des!r}",
                           name="accel_des", value=accel_des)  # fmt: skip
    return a


class QPAssembly:
    """The problem-building part of :class:`~dq_taskspace.qp.torque_qp.TorqueQP`: its
    constraints bound and stacked, the cost's least-squares rows, the dense problem of a step.
    A base class of TorqueQP (every attribute it reads is set in ``TorqueQP.__init__``)."""

    def _bind_constraints(
        self, constraints: Any, position_margin: float | None, max_braking: float | None
    ) -> None:
        if constraints is None:
            constraints = default_constraints(
                position_margin=0.01 if position_margin is None else position_margin,
                max_braking=4.0 if max_braking is None else max_braking,
            )
        elif position_margin is not None or max_braking is not None:
            raise InvalidInput(
                "position_margin and max_braking configure the default JointLimits; with "
                "constraints given, set them on its JointLimits",
                name="constraints",
                value=constraints,
            )
        try:
            given = tuple(constraints)
        except TypeError:
            raise InvalidInput(
                f"constraints must be a sequence of Constraint objects, got {constraints!r}",
                name="constraints",
                value=constraints,
            ) from None
        bad = [c for c in given if not isinstance(c, Constraint)]
        if bad:
            raise InvalidInput(
                f"constraints must be Constraint objects, got {bad[0]!r}",
                name="constraints",
                value=bad[0],
            )
        names = [c.name for c in given]
        dup = sorted({x for x in names if names.count(x) > 1})
        if dup:
            raise InvalidInput(
                f"constraint names must be unique, {dup} appear more than once",
                name="constraints",
                value=dup,
            )
        self.constraints: tuple[Constraint, ...] = tuple(c.bind(self.robot, self.dt) for c in given)
        self.n_rows = sum(c.n_rows for c in self.constraints)
        rate = next((c for c in self.constraints if isinstance(c, TorqueRate) and c.n_rows), None)
        for c in self.constraints:  # braking planned for the rate rows' bound (joint_limits.py)
            if isinstance(c, JointLimits):
                c.rate_aware(None if rate is None else rate.rate_per_joint)

    def constraint(self, name: str) -> Constraint:
        """The bound constraint called ``name``."""
        for c in self.constraints:
            if c.name == name:
                return c
        known = ", ".join(c.name for c in self.constraints) or "none"
        raise InvalidInput(f"no constraint {name!r} (known: {known})", name="name", value=name)

    def _fill(self, state: State) -> None:
        """Every constraint's rows at ``state`` into ``Aᵀ``, ``l``, ``u`` (hot path)."""
        for c, out in self._outs:
            r = c.compute(state, out)
            if r is not out:
                self._copy_rows(c, r, out)

    @staticmethod
    def _copy_rows(c: Constraint, r: Any, out: ConstraintRows) -> None:
        """Copy a constraint's own arrays into its views of the stacked problem."""
        try:
            A, lo, hi = (np.asarray(a, dtype=float) for a in r)
        except (TypeError, ValueError):
            raise InvalidInput(
                f"constraint {c.name!r}: compute() must return ConstraintRows(A, lower, upper), "
                f"got {r!r}",
                name="constraints",
                value=r,
            ) from None
        for got, want, what in zip((A, lo, hi), out, ConstraintRows._fields, strict=True):
            if got.shape != want.shape:
                raise InvalidInput(
                    f"constraint {c.name!r}: {what} has shape {got.shape}, expected {want.shape}",
                    name="constraints",
                    value=got.shape,
                )
            want[...] = got

    def _check_constraints(self, state: State) -> None:
        """Rows at ``state`` (the home posture at rest, at set-up): A finite, lower ≤ upper."""
        self._fill(state)
        for c in self.constraints:
            sl = dict(self._slices)[c.name]
            A, lo, hi = self._At[:, sl].T, self._l[sl], self._u[sl]
            if not np.all(np.isfinite(A)) or not np.all(lo <= hi):
                raise InvalidInput(
                    f"constraint {c.name!r}: rows at the home posture are not finite or have "
                    f"lower > upper (lower={lo!r}, upper={hi!r})",
                    name="constraints",
                    value=c.name,
                )

    def _set_posture(self, wp: float) -> None:
        """Posture rows of S and G for the weight ``wp`` = w_post · posture_scale."""
        n = self.n
        swp = math.sqrt(wp)
        S = self._S
        S[:, :n] = swp * self.posture_kp * np.eye(n)
        S[:, n : 2 * n] = swp * self.posture_kd * np.eye(n)
        S[:, -1] = -swp * self.posture_kp * self._q_home
        self._G[6 + n :] = swp * np.eye(n)
        self._wp = wp

    def set_posture_reference(
        self, q_ref: np.ndarray | None, v_ref: np.ndarray | None = None,
        a_ref: np.ndarray | None = None,
    ) -> None:  # fmt: skip
        """The posture task's reference for the next solves: ``q̈_post = a_ref + k_p (q_ref − q)
        + k_d (v_ref − v)`` [rad, rad/s, rad/s²] (v_ref, a_ref default 0); ``q_ref=None``: back
        to home at rest. Hot path (called each control step by a controller following a joint
        plan): no validation beyond the shape."""
        if q_ref is None:
            self._post_delta = None
            return
        d = self.posture_kp * (np.asarray(q_ref, dtype=float) - self._q_home)
        if v_ref is not None:
            d += self.posture_kd * np.asarray(v_ref, dtype=float)
        if a_ref is not None:
            d += np.asarray(a_ref, dtype=float)
        if d.shape != (self.n,):
            raise InvalidInput(f"posture reference: expected {self.n} numbers, got {d.shape}",
                               name="q_ref", value=q_ref)  # fmt: skip
        self._post_delta = d

    def _data(
        self, state: State, accel_des: np.ndarray, posture_scale: float
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """P (full, symmetric), p, and whether every input was finite. Hot path: 1-D
        contiguous numpy calls."""
        G, r = self._G, self._r
        wp = self.w_posture * posture_scale
        if wp != self._wp:
            self._set_posture(wp)
        self._qv_q[...] = state.q
        self._qv_v[...] = state.v
        np.matmul(self._S, self._qv1, out=self._r_post)
        if self._post_delta is not None:  # posture reference: q̈_post += δ
            self._r_post -= math.sqrt(wp) * self._post_delta
        np.subtract(state.Jdot_qdot, accel_des, out=self._r_task)
        np.multiply(state.h, self._swt, out=self._r_tau)
        np.multiply(state.M, self._swt, out=self._G_tau)
        if self._unit_w:
            self._G_task[...] = state.J
        else:
            self._r_task *= self._sw
            np.multiply(state.J, self._sw_col, out=self._G_task)
        # squares, not sums: ±inf entries must not produce inf − inf warnings; √0 · ±inf and
        # NaN stay NaN, so every input (J, M, h, J̇q̇, a*, q, v) is covered, and a finite
        # ‖G‖² + ‖r‖² bounds every entry of P and p
        ok = math.isfinite(self._Gf @ self._Gf + r @ r)
        return G.T @ G, G.T @ r, ok

    def _rows_ok(self) -> bool:
        """The rows of every constraint not marked ``trusted_rows`` are usable: A finite,
        lower ≤ upper and no NaN bound; infinite bounds (a row without that side) become
        ±``_OSQP_INF`` (OSQP's own infinity: its update path passes ±inf through, and ADMM
        then stalls at max_iter)."""
        for A, lo, hi, d in self._checked:
            np.subtract(hi, lo, out=d)
            if not (_min(d) >= 0.0 and math.isfinite(_sum(A * A, axis=None))):
                return False
            if not math.isfinite(_sum(d)):
                np.maximum(lo, -_OSQP_INF, out=lo)
                np.minimum(hi, _OSQP_INF, out=hi)
        return True

    def problem(self, state: State, accel_des: np.ndarray, posture_scale: float = 1.0) -> QPProblem:
        """The dense problem of this step (for cross-checks and tests; not the hot path)."""
        P, p, _ = self._data(state, np.asarray(accel_des, dtype=float), posture_scale)
        self._fill(state)
        A, lo, hi = self._At.T.copy(), self._l.copy(), self._u.copy()
        rows = {name: ConstraintRows(A[sl], lo[sl], hi[sl]) for name, sl in self._slices}
        return QPProblem(0.5 * (P + P.T), p, A, lo, hi, rows)
