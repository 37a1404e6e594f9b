"""Disturbance observer: the generalized-momentum observer of De Luca and Mattone (2003, 2005).

The plant obeys ``M(q) q̈ + C(q, v) v + g(q) = τ + τ_ext``, where ``τ_ext`` [N·m] (joint
space) is everything the controller's model gets wrong: a mass or inertia error, an unknown
payload, friction, a push. With the generalized momentum ``p = M v`` and ``Ṁ = C + Cᵀ``,
``ṗ = τ + Cᵀ v − g + τ_ext``, and the observer

    r(t) = K_o ( p(t) − p(0) − ∫₀ᵗ (τ + Cᵀ v − g + r) ds )

obeys ``ṙ = K_o (τ_ext − r)``: ``r`` is ``τ_ext`` through a first-order low-pass of time
constant ``1/K_o``, with no acceleration measurement and no inversion of M. The model terms are
the controller's (its :class:`~dq_taskspace.robot.model.State`: ``M``, ``h = C v + g``).

Discrete form, one update per control step of period ``dt`` (``k`` the step). Over a step with
the torque ``τ_{k−1}`` held, ``p_k − p_{k−1} = M_{k−1} (v_k − v_{k−1}) + (M_k − M_{k−1}) v_k``,
and ``∫ (Cᵀv − g) = ∫ (Ṁ v − h) ≈ (M_k − M_{k−1}) v_k − dt h_{k−1}``; the ``ΔM v`` terms
cancel, and with the exact (zero-order-hold) discretisation of the filter::

    d_k = M_{k−1} (v_k − v_{k−1}) / dt + h_{k−1} − τ_{k−1}          [N·m]
    r_k = r_{k−1} + α (d_k − r_{k−1}),   α = 1 − exp(−K_o dt)

(``r_0 = 0``). ``d_k`` is the torque the model misses over the last step; the simulator's
semi-implicit Euler step makes it exact (``d_k = τ_ext`` to round-off), so with a perfect model
the estimate is 0 to round-off and the loop is unchanged. No Coriolis matrix is needed.
Measurement noise ``σ_v`` on ``v`` reaches the estimate as white torque noise of about
``K_o M σ_v``.

The controller uses the **bounded** estimate ``τ̂_ext = clip(r, ±max_ratio · τ_max)`` (per joint)
in the QP's dynamics, ``M q̈ + h − τ̂_ext = τ``: the torque limits still bound the commanded
``τ``, and a wild estimate (a collision, a wrong model far beyond the expected error) cannot take
more than ``max_ratio`` of any joint's torque. The filter itself integrates the raw ``r`` (it is a
stable low-pass, nothing winds up); only its output is clipped.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from dq_taskspace._checks import positive
from dq_taskspace.errors import InvalidInput, require_own_maths
from dq_taskspace.robot.model import Robot, State

__all__ = ["MomentumObserver", "ObserverMemory", "ObserverStats"]


class ObserverStats(NamedTuple):
    """What the observer did since its last reset."""

    gain_1_s: float
    """``K_o`` [1/s]."""
    max_ratio: float
    """The bound of the estimate as a fraction of each joint's torque limit."""
    estimate_max_ratio: float
    """``max_k,i |r_i| / τ_max,i`` of the raw estimate (above ``max_ratio``: it was bounded)."""
    bounded_steps: int
    """Control steps on which the bound clipped at least one joint."""
    updates: int
    """Control steps the observer ran."""
    final_estimate_nm: tuple[float, ...]
    """The bounded estimate at the last step [N·m] (nv)."""


class ObserverMemory(NamedTuple):
    """Everything a :class:`MomentumObserver` carries from one control step to the next
    (:meth:`MomentumObserver.memory`, :meth:`MomentumObserver.restore`): what the compiled
    step (:mod:`dq_taskspace.native`) takes over and hands back, so that a loop's estimate
    survives a change of backend or controller."""

    r: np.ndarray
    """(nv,) the raw observer state ``r`` [N·m]."""
    estimate: np.ndarray
    """(nv,) the bounded estimate ``τ̂_ext`` of the last step [N·m]."""
    M: np.ndarray | None
    """(nv, nv) the previous step's mass matrix [kg·m²] (None before the first step)."""
    h: np.ndarray | None
    """(nv,) the previous step's ``h = C v + g`` [N·m] (uncompensated; None before the first)."""
    v: np.ndarray | None
    """(nv,) the previous step's joint velocities [rad/s] (None before the first step)."""
    tau: np.ndarray | None
    """(nv,) the torque commanded at the previous step [N·m] (None: none recorded)."""
    max_ratio_seen: float
    """``max_k,i |r_i| / τ_max,i`` so far."""
    bounded_steps: int
    """Steps on which the bound clipped."""
    updates: int
    """Steps the observer ran."""


class MomentumObserver:
    """Generalized-momentum disturbance observer (module docstring for the math).

    Args:
        robot: the controller's model (limits; the State it is given is computed with it).
        gain: ``K_o`` [1/s] (default: the robot TOML's ``[observer] gain``).
        max_ratio: bound of the estimate per joint, fraction of ``robot.tau_limit`` in (0, 1]
            (default: the TOML's ``[observer] max_ratio``).
        dt: control period [s] (the time between two :meth:`compensate` calls).

    Per control step: ``state = obs.compensate(state)`` (the State with ``h − τ̂_ext``), then
    ``obs.applied(τ)`` with the torque commanded for that step.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        gain: float | None = None,
        max_ratio: float | None = None,
        dt: float = 1e-3,
    ) -> None:
        cfg = robot.config.observer
        self.robot = robot
        self.gain = positive(cfg.gain if gain is None else gain, "observer gain")
        self.max_ratio = positive(cfg.max_ratio if max_ratio is None else max_ratio,
                                  "observer max_ratio")  # fmt: skip
        if self.max_ratio > 1.0:
            raise InvalidInput(
                f"observer max_ratio: must be in (0, 1], got {max_ratio!r}",
                name="max_ratio",
                value=max_ratio,
            )
        self.dt = positive(dt, "dt")
        self._alpha = -math.expm1(-self.gain * self.dt)
        self._bound = self.max_ratio * robot.tau_limit
        self._inv_lim = 1.0 / robot.tau_limit
        self.reset()

    def native_config(self) -> dict[str, Any]:
        """The compiled core's observer keys (the protocol of :mod:`dq_taskspace.laws.base`):
        its own α = 1 − e^(−gain·dt), 1/dt [1/s], the bound ``max_ratio · τ_max`` [N·m] and
        1/τ_max, to the last bit; :class:`~dq_taskspace.errors.NativeUnsupported` when a subclass
        overrides its update."""
        require_own_maths(self, MomentumObserver, "compensate", "applied", "reset")
        return {
            "observer": 1,
            "observer_alpha": float(self._alpha),
            "observer_inv_dt": 1.0 / self.dt,
            "observer_max_ratio": float(self.max_ratio),
            "observer_bound": np.asarray(self._bound, dtype=float).reshape(-1).tolist(),
            "observer_inv_limit": np.asarray(self._inv_lim, dtype=float).reshape(-1).tolist(),
        }

    def reset(self) -> None:
        """Forget the estimate and the previous step (``r = 0``; the next step only records)."""
        n = self.robot.nv
        self._r = np.zeros(n)
        self._est = np.zeros(n)
        self._prev: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # (M, h, v)
        self._tau: np.ndarray | None = None
        self._max_ratio_seen = 0.0
        self._bounded = 0
        self._updates = 0

    @property
    def estimate(self) -> np.ndarray:
        """(nv,) the bounded estimate ``τ̂_ext`` of the last step [N·m] (a copy)."""
        return self._est.copy()

    @property
    def raw_estimate(self) -> np.ndarray:
        """(nv,) the unbounded observer state ``r`` [N·m] (a copy)."""
        return self._r.copy()

    def compensate(self, state: State) -> State:
        """Update with this step's measurement and return ``state`` with ``h − τ̂_ext``.

        Uses the previous step's ``M``, ``h``, ``v`` (kept from the last call) and the torque
        given to :meth:`applied`; on the first step (or when no torque was recorded) the
        estimate is kept. Hot path: a few small numpy calls."""
        prev, tau = self._prev, self._tau
        if prev is not None and tau is not None:
            M0, h0, v0 = prev
            d = M0 @ (state.v - v0)
            d *= 1.0 / self.dt
            d += h0
            d -= tau
            if np.all(np.isfinite(d)):  # a non-finite measurement leaves the estimate as is
                r = self._r
                r += self._alpha * (d - r)
                ratio = float(np.max(np.abs(r) * self._inv_lim))
                if ratio > self._max_ratio_seen:
                    self._max_ratio_seen = ratio
                b = self._bound
                if ratio > self.max_ratio:
                    self._bounded += 1
                    self._est = np.minimum(np.maximum(r, -b), b)
                else:
                    self._est = r.copy()
                self._updates += 1
        self._prev = (state.M, state.h, state.v)
        self._tau = None
        return state._replace(h=state.h - self._est)

    def applied(self, tau: Any) -> None:
        """The torque [N·m] commanded for the step just computed (held until the next)."""
        self._tau = np.asarray(tau, dtype=float)

    def memory(self) -> ObserverMemory:
        """A copy of what the observer carries between steps (see :meth:`restore`)."""
        prev, tau = self._prev, self._tau
        M, h, v = (None, None, None) if prev is None else (a.copy() for a in prev)
        return ObserverMemory(self._r.copy(), self._est.copy(), M, h, v,
                              None if tau is None else tau.copy(), self._max_ratio_seen,
                              self._bounded, self._updates)  # fmt: skip

    def restore(self, memory: ObserverMemory) -> None:
        """Continue from ``memory`` (of this observer, or of the native step running it):
        the next :meth:`compensate` is the one that would have followed it."""
        n = self.robot.nv
        if not isinstance(memory, ObserverMemory) or np.shape(memory.r) != (n,):
            raise InvalidInput(f"observer memory: expected an ObserverMemory of {n} joints, "
                               f"got {memory!r}", name="memory")  # fmt: skip
        self._r = np.array(memory.r, dtype=float)
        self._est = np.array(memory.estimate, dtype=float)
        parts = (memory.M, memory.h, memory.v)
        if any(a is None for a in parts):
            self._prev = None
        else:
            M, h, v = (np.array(a, dtype=float) for a in parts)
            self._prev = (M, h, v)
        self._tau = None if memory.tau is None else np.array(memory.tau, dtype=float)
        self._max_ratio_seen = float(memory.max_ratio_seen)
        self._bounded = int(memory.bounded_steps)
        self._updates = int(memory.updates)

    def stats(self) -> ObserverStats:
        """Counts and extremes since the last :meth:`reset`."""
        return ObserverStats(
            self.gain,
            self.max_ratio,
            self._max_ratio_seen,
            self._bounded,
            self._updates,
            tuple(float(e) for e in self._est),
        )
