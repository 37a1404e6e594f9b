"""The paper's dual-quaternion tracking law (Han, Wei, Li 2008, eq. 41), with a λ hysteresis.

In acceleration form (DESIGN.md §4), with ``ê = x_d* ∘ x`` (eq. 36),
``ω̂_e = ω̂ − Ad_{ê*} ω̂_d`` (eq. 38) and ``U_tr = Ad_{ê*} Ω̂_d + (Ad_{ê*} ω̂_d) × ω̂_e`` (eq. 39)::

    ω̂̇* = U_tr − 2 K_p ∘ log(λ ê) − K_d ∘ ω̂_e

``log`` is the paper's logarithm (eq. 14), so ``2 log(λê) = [φ n, p_e]``: the rotation vector
of ``λ q_e`` (φ ∈ [0, 2π)) and the body-frame translation ``p_e = Rᵀ(t − t_d)`` of the error.
The term f of eq. 41 cancels: for the arm the input is the twist derivative itself
(the paper's ``Û = ω̂̇ − f``). Regulation is the case ``ω̂_d = Ω̂_d = 0``.

**Sign of λ (DESIGN.md §4).** Eq. 29 and 35 print ``−2 k_p λ log(λ q̂)``. Since
``2 (λê)˙ = (λê) ∘ ω̂_e``, the feedback that drives ``λê`` to ``Ô`` is ``−2 K_p log(λê)``
(no extra λ). With the printed extra λ and λ = −1 the rotation feedback is reversed (the error
goes the long way, towards ``ê = +Ô``) and the translation feedback ``+K_p p_e`` is
destabilising until λ flips. ``sign="paper"`` reproduces the printed law for comparison.

**λ as a hysteresis switch.** λ is set on the first call after construction / :meth:`reset`
from the sign of ê's quaternion scalar part (eq. 28: +1 if ``q_e,w ≥ 0``) and flipped whenever
``λ q_e,w < −δ`` (Kussaba, Figueredo, Ishihara, Adorno, "Hybrid kinematic control for rigid body
pose stabilization using dual quaternions", J. Franklin Inst. 354, 2017). δ ∈ [0, 1), default
0.2: ``q_e,w = cos(φ/2)`` so δ = 0.2 keeps λ while the error's rotation angle on the current
sheet stays below 2·acos(−0.2) ≈ 203° (23° past the half turn) — a margin against chattering
when the error hovers near ``q_e,w = 0`` (δ = 0 is the plain sign rule and chatters there).
``delta=1`` never flips (λ fixed from the first call, the paper's eq. 28). Each flip is counted
in :attr:`lambda_switches`. On the active sheet ``λ q_e,w ≥ −δ > −1``, where ``log`` is
continuous. λ refers to the representation: the caller keeps the sign of ``x`` continuous along
a run (``x`` and ``−x`` are the same pose; :class:`~dq_taskspace.TaskSpaceController`
does), otherwise a sign jump of the input reads as a jump of the error and may flip λ.

The printed eq. 34 (the translation dynamics under the regulation law) has ``k_p r × p``; the
dual part of eq. 30 with ``ω̇ = −2k_p r − k_d ω`` gives ``p̈ = −k_p p − k_d ṗ + 2 k_p r × p −
ω × ṗ`` (r = log q): the factor 2 is missing (tests/unit/test_laws.py checks it).
"""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike

from dq_taskspace.errors import InvalidInput, require_own_maths
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.laws.base import Array, Law, LawOutput, Reference, tracking_error

__all__ = ["DEFAULT_DELTA", "DQLaw"]

#: Default hysteresis half-width δ of the λ switch (on the scalar part of the error quaternion).
DEFAULT_DELTA = 0.2


class DQLaw(Law):
    """Dual-quaternion logarithmic PD tracking law (paper eq. 41) with hysteretic λ.

    Args:
        kp, kd: gains, scalar or 6 in the paper's order (rotation, translation), all > 0.
        delta: hysteresis δ ∈ [0, 1] of the λ switch (1: never switch).
        sign: ``"corrected"`` (default, ``−2K_p∘log(λê)``) or ``"paper"`` (eq. 29/35 as printed,
            ``−2K_p∘λ log(λê)``; only for showing the pitfall).
    """

    name: ClassVar[str] = "dq"

    def native_config(self) -> dict[str, Any]:
        """This law's keys of the compiled core's config (the protocol of
        :mod:`dq_taskspace.laws.base`); :class:`~dq_taskspace.errors.NativeUnsupported` when a
        subclass overrides its maths."""
        require_own_maths(self, DQLaw, "compute", "reset")
        return self._native_keys(0, delta=self._delta, paper_sign=self._paper_sign)

    def __init__(
        self,
        kp: ArrayLike,
        kd: ArrayLike,
        *,
        delta: float = DEFAULT_DELTA,
        sign: Literal["corrected", "paper"] = "corrected",
    ) -> None:
        super().__init__(kp, kd)
        try:
            d = float(delta)
        except (TypeError, ValueError):
            raise InvalidInput(
                f"delta: expected a number, got {delta!r}", name="delta", value=delta
            ) from None
        if not (math.isfinite(d) and 0.0 <= d <= 1.0):
            raise InvalidInput(
                f"delta: must be in [0, 1], got {delta!r}", name="delta", value=delta
            )
        if sign not in ("corrected", "paper"):
            raise InvalidInput(
                f"sign: expected 'corrected' or 'paper', got {sign!r}", name="sign", value=sign
            )
        self._delta = d
        self._paper_sign = sign == "paper"
        self._lam = 0
        self._switches = 0

    @property
    def delta(self) -> float:
        """Hysteresis δ of the λ switch."""
        return self._delta

    @property
    def lam(self) -> int:
        """Current λ (±1), 0 before the first :meth:`compute` after construction / reset."""
        return self._lam

    @property
    def lambda_switches(self) -> int:
        """Number of λ flips since construction / :meth:`reset` (the initial choice excluded)."""
        return self._switches

    def reset(self) -> None:
        """Forget λ and the switch count (λ is chosen again on the next call)."""
        self._lam = 0
        self._switches = 0

    def compute(self, x: Array, twist: Array, ref: Reference) -> LawOutput:
        """``ω̂̇* = U_tr − 2K_p∘log(λê) − K_d∘ω̂_e`` (EE frame, [rad/s², m/s²])."""
        err = tracking_error(x, twist, ref)
        qw = float(err.e[0])
        lam = self._lam
        if lam == 0:
            lam = 1 if qw >= 0.0 else -1
            self._lam = lam
        elif lam * qw < -self._delta:
            lam = -lam
            self._lam = lam
            self._switches += 1
        kp = np.asarray(self._kp)
        if self._paper_sign and lam < 0:
            kp = -kp
        # 2 log(λê) = [φ n, p_e] (eq. 14)
        return err.output(
            err.u - 2.0 * kp * dq.dq_log(lam * err.e) - np.asarray(self._kd) * err.twist_e
        )
