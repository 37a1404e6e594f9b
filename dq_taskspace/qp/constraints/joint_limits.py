"""Joint position, velocity and acceleration limits as one box on q̈.

The three limits of one joint are one pair of bounds ``q̈_lo(q, v) ≤ q̈ ≤ q̈_hi(q, v)`` (nv
identity rows), not three constraints: the acceleration cap yields to a braking demand (below),
which no intersection of separate boxes expresses, and parallel rows of separate boxes active
together would make the KKT system of the QP's refinement singular.

The bounds keep both limits reachable in discrete time with period ``dt`` (the control period,
semi-implicit Euler ``v⁺ = v + dt q̈``, ``q⁺ = q + dt v⁺``), with the position limits moved
inward by ``position_margin`` (default 0.01 rad): the next velocity must not exceed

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
infeasible step falls back, see :mod:`dq_taskspace.qp.torque_qp`).

``accel_limit`` [rad/s²] and ``braking_fraction`` come from the robot's TOML (``[qp]``),
``v_max`` [rad/s] and the position limits [rad] from its model.

**With a torque-rate bound** (the QP also has :class:`~dq_taskspace.qp.constraints.TorqueRate`
rows, ``|τ − τ_prev| ≤ τ̇_max Δt``; the QP then calls :meth:`JointLimits.rate_aware`) the
torque, and so ``q̈``, cannot jump: braking at a ceiling must be planned before the ceiling is
reached. Per joint, the acceleration may change by ``J = rate_fraction · τ̇_max / Σ_k |M_ik|``
[rad/s³] per second (the share ``rate_fraction``, default 0.5, of the rate that a change of
``q̈_i`` alone costs on the worst torque row of ``M``; the rest is left to the task, the other
joints and the change of ``h``). With ``e`` a velocity margin (ceiling − v) the largest
acceleration from which ``q̈`` can still ramp down to the ceiling's own rate is

    φ(e) = J (−dt + sqrt(dt² + 2 e / J))   (e ≥ 0: v⁺ + q̈²/(2J) ≤ ceiling)
    φ(e) = e / dt                          (e < 0)

and the bounds are ``q̈_hi = min(φ(v_c − v), ċ + φ(c − v), (max(d, 0)/dt − v)/dt)``: the
velocity limit (``v_c = v_max (1 − RATED_V_MARGIN)``), the braking ceiling ``c`` and the
no-step-past rule, with ``d = q_max − m − q``.
The braking ceiling includes the ramp ``T = a_b / J`` to the braking deceleration: the speed
from which a stop within ``D = max(d − dt v, 0)`` takes ``c²/(2 a_b) + c T / 2 = D``, i.e.
``c = sqrt((a_b T/2)² + 2 a_b D) − a_b T/2``, and ``ċ = −a_b max(v, 0) / (c + a_b T/2)``
(≥ −a_b) is the rate at which that ceiling falls as the joint moves on. Following ``q̈ = q̈_hi``
changes ``q̈`` by at most about ``J dt`` a step, so the rows stay feasible with the rate rows.
The lower side is mirrored. Without a rate bound (``J = ∞``) these are the bounds above.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from dq_taskspace._checks import nonnegative, positive
from dq_taskspace.errors import InvalidInput, NativeUnsupported, require_own_maths
from dq_taskspace.qp.constraints.base import Constraint, ConstraintRows

if TYPE_CHECKING:  # pragma: no cover
    from dq_taskspace.robot.model import Robot, State

__all__ = ["JointLimits"]

_min = np.minimum.reduce

#: With a bounded torque rate the velocity ceiling is ``v_max (1 − RATED_V_MARGIN)``: the
#: approach ends on the ceiling with the acceleration ramped to 0, and what the model does not
#: predict of that last step (a friction residual: 5.5e-5 relative on the MuJoCo soak) stays
#: inside ``v_max``.
RATED_V_MARGIN = 1e-3


class JointLimits(Constraint):
    """Limit-keeping joint acceleration bounds, nv rows ``q̈_lo ≤ I q̈ ≤ q̈_hi`` [rad/s²]
    (module docstring). Finite for every finite state (infinite position limits are clipped
    at 1e6 rad) and ordered by construction (``trusted_rows``; tests/unit/test_qp.py checks
    the order outside the limits too).

    Args:
        position_margin: the bounds keep each joint this far [rad] inside its position
            limits (default 0.01 rad), so that the arm stops short of the hardware limit.
        max_braking: a braking demand (velocity above the braking ceiling) may exceed
            accel_limit up to this factor (default 4, >= 1); beyond the one-period demand it
            is capped so that the step stays feasible whenever the torques allow that much.
    """

    name = "joint_limits"
    trusted_rows = True

    def __init__(
        self, *, position_margin: float = 0.01, max_braking: float = 4.0, rate_fraction: float = 0.5
    ) -> None:
        self.position_margin = nonnegative(position_margin, "position_margin")
        self.max_braking = positive(max_braking, "max_braking")
        if self.max_braking < 1.0:
            raise InvalidInput(
                f"max_braking must be >= 1, got {max_braking!r}",
                name="max_braking",
                value=max_braking,
            )
        self.rate_fraction = positive(rate_fraction, "rate_fraction")
        if self.rate_fraction > 1.0:
            raise InvalidInput(
                f"rate_fraction must be in (0, 1], got {rate_fraction!r}",
                name="rate_fraction",
                value=rate_fraction,
            )
        self._jrate: np.ndarray | None = None  # rate_fraction · τ̇_max [N·m/s], or None

    def rate_aware(self, rate: np.ndarray | None) -> None:
        """Plan the braking for a torque rate bounded by ``rate`` τ̇_max [N·m/s] (nv) per
        joint (module docstring); None: the torque may change at once (the QP calls this
        after binding, with its :class:`~dq_taskspace.qp.constraints.TorqueRate`'s rate)."""
        if rate is None:
            self._jrate = None
            return
        r = np.asarray(rate, dtype=float).reshape(-1)
        if r.shape != (self._n,) or not np.all(np.isfinite(r)) or np.any(r <= 0):
            raise InvalidInput(f"rate_aware: expected {self._n} rates > 0, got {rate!r}",
                               name="torque_rate", value=rate)  # fmt: skip
        self._jrate = self.rate_fraction * np.concatenate((r, r))

    def native_config(self) -> dict[str, Any]:
        """The compiled core's joint-row keys (the protocol of
        :mod:`dq_taskspace.qp.constraints.base`): ``position_margin`` [rad], ``max_braking``,
        the bound robot's position [rad], velocity [rad/s] and acceleration [rad/s²] limits and
        its ``braking_fraction``."""
        require_own_maths(self, JointLimits, "setup", "compute")
        r = self.robot
        if r is None:
            raise NativeUnsupported(f"constraint {self.name!r} is not bound to a robot")

        def floats(a: Any) -> list[float]:
            return np.asarray(a, dtype=float).reshape(-1).tolist()

        return {
            "position_margin": self.position_margin,
            "max_braking": self.max_braking,
            "v_limit": floats(r.v_limit),
            "accel_limit": floats(r.accel_limit),
            "q_lower": floats(r.q_lower),
            "q_upper": floats(r.q_upper),
            "braking_fraction": r.config.qp.braking_fraction,
            "rate_fraction": self.rate_fraction,
        }

    def setup(self, robot: Robot, dt: float) -> int:
        m = self.position_margin
        if np.any(robot.q_upper - robot.q_lower <= 2 * m):
            raise InvalidInput(
                f"position_margin {m!r} leaves no joint range", name="position_margin", value=m
            )
        n = robot.nv
        k = 1.0 / dt
        # one product S [q; v; 1] gives every term of the bounds, in units of 1/dt:
        # rows   0..2n   B' = k² (lim₂ − s q)                  (distance to the limit / dt²)
        #       2n..4n   C' = 2 a_b k² (lim₂ − s (q + dt v))   (braking-distance term)
        #       4n..6n   V' = k s v
        # with s = [+1; −1] (upper side; lower side mirrored), lim₂ = [q_max − m; −(q_min + m)]
        # (infinite limits clipped at 1e6 rad: the same bounds, and finite terms)
        lim2 = np.concatenate((robot.q_upper - m, -(robot.q_lower + m)))
        lim2 = np.clip(lim2, -1e6, 1e6)
        two_ab2 = 2.0 * robot.config.qp.braking_fraction * np.concatenate((robot.accel_limit,) * 2)
        I = np.eye(n)
        SI = np.vstack((I, -I))  # s as a (2n, n) map
        Z = np.zeros((2 * n, n))
        S = np.zeros((6 * n, 2 * n + 1))
        S[: 2 * n] = np.hstack((-(k * k) * SI, Z, (k * k) * lim2[:, None]))
        cq = two_ab2[:, None] * (k * k)
        S[2 * n : 4 * n] = np.hstack((-cq * SI, -cq * dt * SI, cq * lim2[:, None]))
        S[4 * n :] = np.hstack((Z, k * SI, np.zeros((2 * n, 1))))
        self._n = n
        self._S = S
        qv1 = np.zeros(2 * n + 1)
        qv1[-1] = 1.0
        w = np.zeros(6 * n)  # [B'; C'; V']
        # views kept, not sliced per call (each slice costs a fraction of a µs)
        self._qv1, self._qv_q, self._qv_v = qv1, qv1[:n], qv1[n : 2 * n]
        self._w, self._bc, self._b = w, w[: 4 * n], w[: 2 * n]
        self._d, self._vp = w[2 * n : 4 * n], w[4 * n :]
        self._d_hi, self._d_lo = w[2 * n : 3 * n], w[3 * n : 4 * n]
        self._vlimk2 = k * np.concatenate((robot.v_limit, robot.v_limit))
        self._amax = robot.accel_limit.copy()
        self._cap = self.max_braking * robot.accel_limit
        self._nlo = np.empty(n)
        self._eye = I
        self._written: ConstraintRows | None = None  # the `out` whose A holds the identity
        self._dt, self._lim2 = dt, lim2
        self._ab2 = 0.5 * two_ab2  # a_b per side (2n)
        self._sgn = np.concatenate((np.ones(n), -np.ones(n)))
        self._jrate = None
        return n

    def compute(self, state: State, out: ConstraintRows) -> ConstraintRows:
        """``(I, q̈_lo, q̈_hi)`` at ``state``: ``min(√C', k v_max, max(B', 0)) − V'`` is the raw
        bound (reach the ceiling in one period), then capped by accel_limit except where that
        would forbid the braking demand."""
        if out is not self._written:
            out.A[...] = self._eye
            self._written = out
        if self._jrate is not None:
            self._rated(state)
            return self._clipped(out)
        self._qv_q[...] = state.q
        self._qv_v[...] = state.v
        np.matmul(self._S, self._qv1, out=self._w)
        bc, d = self._bc, self._d
        np.maximum(bc, 0.0, out=bc)
        np.sqrt(d, out=d)  # braking-distance velocity ceiling (× k)
        np.minimum(d, self._vlimk2, out=d)
        np.minimum(d, self._b, out=d)  # no step past the limit
        d -= self._vp  # raw bounds [q̈_hi; −q̈_lo]: reach the ceiling in one period
        return self._clipped(out)

    def _rated(self, state: State) -> None:
        """The raw bounds ``[q̈_hi; −q̈_lo]`` under a bounded torque rate (module docstring)
        into ``self._d``."""
        dt, ab = self._dt, self._ab2
        s = self._sgn
        q2 = s * np.concatenate((state.q, state.q))
        v2 = s * np.concatenate((state.v, state.v))  # velocity towards the limit
        rs = np.abs(np.asarray(state.M)).sum(axis=1)
        jerk = self._jrate / np.concatenate((rs, rs))  # J [rad/s³]
        d = self._lim2 - q2
        half = 0.5 * ab * (ab / jerk)  # a_b T / 2
        c = np.sqrt(half * half + 2.0 * ab * np.maximum(d - dt * v2, 0.0)) - half
        cdot = np.maximum(-ab * np.maximum(v2, 0.0) / (c + half), -ab)
        vceil = self._vlimk2 * (dt * (1.0 - RATED_V_MARGIN))
        hi = np.minimum(_phi(vceil - v2, jerk, dt), cdot + _phi(c - v2, jerk, dt))
        self._d[...] = np.minimum(hi, (np.maximum(d, 0.0) / dt - v2) / dt)

    def _clipped(self, out: ConstraintRows) -> ConstraintRows:
        """``out``'s bounds from the raw ``[q̈_hi; −q̈_lo]`` in ``self._d``: capped by
        accel_limit except where that would forbid the braking demand."""
        d_hi, d_lo = self._d_hi, self._d_lo
        hi, nlo = out.upper, self._nlo
        np.minimum(d_hi, self._amax, out=hi)  # never accelerate harder than accel_limit ...
        np.minimum(d_lo, self._amax, out=nlo)
        if _min(hi + nlo) < 0.0:
            # ... but braking demands beyond accel_limit stay: with v above the ceiling the
            # clipped interval would be empty (or force too weak a braking); use the raw
            # interval on those joints, bounded only by the torque limits
            bad = hi + nlo < 0.0
            cap = self._cap[bad]
            h_ = np.clip(d_hi[bad], -cap, cap)
            # keep the interval at least 0.1·accel_limit wide: OSQP converges badly on
            # an equality-like box row (measured: max_iter on a problem DAQP solves)
            nlo[bad] = np.maximum(np.clip(d_lo[bad], -cap, cap), 0.025 * cap - h_)
            hi[bad] = h_
        np.negative(nlo, out=out.lower)
        return out


def _phi(e: np.ndarray, jerk: np.ndarray, dt: float) -> np.ndarray:
    """The largest ``q̈`` [rad/s²] from which ``q̈`` ramps to 0 at ``jerk`` [rad/s³] before a
    velocity margin ``e`` [rad/s] is used up, ``J (−dt + sqrt(dt² + 2 e / J))``, computed as
    ``2 e / (dt + sqrt(dt² + 2 e / J))`` (the same value without the cancellation of the first
    form when ``2 e / J ≪ dt²``); ``e / dt`` (one-period braking) when ``e < 0``."""
    ep = np.maximum(e, 0.0)
    pos = 2.0 * ep / (dt + np.sqrt(dt * dt + 2.0 * ep / jerk))
    return np.where(e > 0.0, pos, e / dt)
