"""The "conventional" law of the paper's Fig. 3: rotation and translation controlled apart,
the translation through the body-frame p of eq. 9 as if ``ṗ`` were its velocity.

The paper (§4): "Recall that all the control laws are built from (11). In conventional methods
the term ω^b × p is omitted. That is to say, the rotation's influence on translation is not
taken into account." Eq. 11 reads ``ω̂ = ω + ε(ṗ + ω × p)``; omitting ``ω × p`` means treating
``(log q, p)`` as independent coordinates with velocities ``(ω, ṗ)`` and closing a PD on each.
This module is that reading, written for tracking with the error ``ê = x_d* x`` of eq. 36
(``p_e`` its body-frame translation, ``ω̂_e = [ω_e, v_e]`` its twist, eq. 38)::

    ṗ_e  = v_e − ω_e × p_e                       (eq. 11 solved for ṗ)
    ω̇_e* = −K_p,a ∘ θ − K_d,a ∘ ω_e             (θ = log3(R_e), angle in [0, π])
    p̈_e* = −K_p,b ∘ p_e − K_d,b ∘ ṗ_e            (a linear PD on the body-frame p)
    ω̂̇*  = U_tr + [ω̇_e*, p̈_e* + ω̇_e* × p_e + ω_e × ṗ_e]    (eq. 23 for ê, eq. 39)

so the closed loop is exactly ``p̈_e = −K_p p_e − K_d ṗ_e``: the body-frame p goes straight to 0
in body coordinates while the body turns. In regulation (``ω̂_d = Ω̂_d = 0``) this is
``ω̇ = −K_p θ − K_d ω``, ``p̈ = −K_p p − K_d ṗ``; from rest with equal translation gains
``p(t) = s(t) p(0)`` with a scalar ``s`` falling from 1 to 0, and the base-frame offset of the
origin from the target is ``t − t_d = R(t) p(t)``: the shrinking body-frame offset carried
round by the body's own rotation. The origin's path therefore bows to the side the body turns
toward, by at most the rotation still to go, and ends straight at the target once the rotation
has settled; it does not spiral. Measured on the paper's Fig. 3 task (SE(2), heading π/2 → 0
from 1 m at rest, rotation gains 1/0.5 and translation gains 8/4; ``dq-taskspace paper``,
docs/paper.md): the offset turns by 0.55 rad about the target while farther than 0.1 m from it
(1.86 rad down to 1 cm) and the path strays at most 0.096 m from the straight line; the
base-frame :mod:`.geodesic` law turns 0.00 rad on the same task.

It differs from :mod:`.geodesic` (translation error in the BASE frame, which gives a straight
path from rest) and from :mod:`.dq` (whose dual part ``v̇ = −K_p p − K_d v`` uses the true
``v = ṗ + ω × p``). Reading it as the double-geodesic law of Bullo & Murray, as the paper does,
holds only with this body-frame translation.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from dq_taskspace.errors import require_own_maths
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.laws.base import (
    Array,
    Law,
    LawOutput,
    Reference,
    short_rotation_log,
    tracking_error,
)

__all__ = ["DecoupledLaw"]


class DecoupledLaw(Law):
    """Paper Fig. 3 "conventional" law: PD on (log3 R_e, body-frame p_e) with velocity ṗ_e."""

    name: ClassVar[str] = "decoupled"

    def native_config(self) -> dict[str, Any]:
        """This law's keys of the compiled core's config (the protocol of
        :mod:`dq_taskspace.laws.base`); :class:`~dq_taskspace.errors.NativeUnsupported` when a
        subclass overrides its maths."""
        require_own_maths(self, DecoupledLaw, "compute")
        return self._native_keys(3)

    def compute(self, x: Array, twist: Array, ref: Reference) -> LawOutput:
        """Desired body-twist derivative (EE frame, [rad/s², m/s²])."""
        err = tracking_error(x, twist, ref)
        kp, kd = np.asarray(self._kp), np.asarray(self._kd)
        we, ve, p = err.twist_e[:3], err.twist_e[3:], err.p_e
        s = ve - dq.cross(we, p)  # ṗ_e = v_e − ω_e × p_e
        a = -kp[:3] * short_rotation_log(err.e) - kd[:3] * we  # ω̇_e*
        lin = -kp[3:] * p - kd[3:] * s + dq.cross(a, p) + dq.cross(we, s)
        return err.output(err.u + np.concatenate((a, lin)))
