"""Task-space laws: pose, body twist and reference -> desired body-twist derivative.

``LAWS`` lists the names; :func:`make_law` builds one. All share :class:`Law`'s interface
(:mod:`.base`) so they can be swapped under the same torque QP and the same gains:

* ``dq``        the paper's dual-quaternion law (eq. 41), λ with hysteresis (:mod:`.dq`);
* ``se3``       Bullo & Murray's SE(3)-log PD (:mod:`.se3`);
* ``geodesic``  double geodesic: SO(3) rotation, base-frame translation (:mod:`.geodesic`);
* ``decoupled`` the paper's Fig. 3 "conventional" law that omits ω × p (:mod:`.decoupled`).
"""

from __future__ import annotations

from typing import Any

from numpy.typing import ArrayLike

from dq_taskspace.errors import InvalidInput
from dq_taskspace.laws.base import Law, LawOutput, Reference, validate_gain
from dq_taskspace.laws.decoupled import DecoupledLaw
from dq_taskspace.laws.dq import DEFAULT_DELTA, DQLaw
from dq_taskspace.laws.geodesic import GeodesicLaw
from dq_taskspace.laws.se3 import SE3Law

__all__ = [
    "DEFAULT_DELTA",
    "LAWS",
    "DQLaw",
    "DecoupledLaw",
    "GeodesicLaw",
    "Law",
    "LawOutput",
    "Reference",
    "SE3Law",
    "make_law",
    "validate_gain",
]

#: Law names accepted by :func:`make_law` (and the command line's ``--law``).
LAWS: tuple[str, ...] = ("dq", "se3", "geodesic", "decoupled")

_CLASSES: dict[str, type[Law]] = {
    "dq": DQLaw,
    "se3": SE3Law,
    "geodesic": GeodesicLaw,
    "decoupled": DecoupledLaw,
}


def make_law(name: str, kp: ArrayLike, kd: ArrayLike, **opts: Any) -> Law:
    """A law by name with gains ``kp``, ``kd`` (scalar or 6, paper order, > 0).

    ``opts`` go to the law's constructor (``dq``: ``delta``, ``sign``); an option the law does
    not take, or an unknown name, raises :class:`~dq_taskspace.errors.InvalidInput`.
    """
    cls = _CLASSES.get(name) if isinstance(name, str) else None
    if cls is None:
        raise InvalidInput(
            f"law: unknown law {name!r}; expected one of {', '.join(LAWS)}",
            name="law",
            value=name,
        )
    try:
        return cls(kp, kd, **opts)
    except TypeError:
        bad = ", ".join(sorted(opts))
        raise InvalidInput(
            f"law {name!r} does not take option(s) {bad}", name="opts", value=opts
        ) from None
