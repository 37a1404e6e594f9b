"""The law registry: every law the package ships, with what the jobs need to know of it.

A new law is one module in this package (a :class:`~dq_taskspace.laws.base.Law` subclass) plus
one :class:`LawEntry` line in :data:`_ENTRIES` below. The command line's ``--law`` choices, the
comparison study's default laws (:data:`ARM_LAWS`), the bench and the plot/scene colours all
follow from it.

A user's own law needs no registration: every job that takes a law name also takes a
:class:`~dq_taskspace.laws.base.Law` subclass (see :func:`law_class` and
``examples/custom_law.py``).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import NamedTuple

from dq_taskspace.errors import InvalidInput
from dq_taskspace.laws.base import Law
from dq_taskspace.laws.decoupled import DecoupledLaw
from dq_taskspace.laws.dq import DQLaw
from dq_taskspace.laws.geodesic import GeodesicLaw
from dq_taskspace.laws.se3 import SE3Law

__all__ = ["ARM_LAWS", "LAWS", "LAW_REGISTRY", "LawEntry", "law_class", "law_color"]


class LawEntry(NamedTuple):
    """One registered law."""

    name: str
    """Registry name (``--law`` on the command line); equals ``cls.name``."""
    cls: type[Law]
    """The implementation."""
    arm: bool
    """Meant for the arm: offered by ``track``/``soak`` and compared by default in studies
    (the paper's "conventional" decoupled law is a rigid-body baseline only)."""
    color: tuple[float, float, float]
    """RGB in [0, 1] for plots and Meshcat scenes."""
    summary: str
    """One line for help texts and reports."""


_ENTRIES: tuple[LawEntry, ...] = (
    LawEntry("dq", DQLaw, True, (0.12, 0.47, 0.71),
             "the paper's dual-quaternion law (eq. 41), λ with hysteresis"),
    LawEntry("se3", SE3Law, True, (1.0, 0.5, 0.05), "Bullo & Murray's SE(3)-log PD"),
    LawEntry("geodesic", GeodesicLaw, True, (0.17, 0.63, 0.17),
             "double geodesic: SO(3) rotation, base-frame translation"),
    LawEntry("decoupled", DecoupledLaw, False, (0.84, 0.15, 0.16),
             "the paper's Fig. 3 conventional law (omits ω × p)"),
)  # fmt: skip

#: name -> entry, read-only, in registry order.
LAW_REGISTRY: Mapping[str, LawEntry] = MappingProxyType({e.name: e for e in _ENTRIES})

#: Every registered law name (the rigid body's ``--law`` choices).
LAWS: tuple[str, ...] = tuple(LAW_REGISTRY)

#: The laws meant for the arm (``track``/``soak`` choices, the study's default laws).
ARM_LAWS: tuple[str, ...] = tuple(e.name for e in _ENTRIES if e.arm)

_EXTRA_COLORS = ((0.58, 0.40, 0.74), (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5))


def law_class(law: str | type[Law], *, choices: tuple[str, ...] = LAWS) -> type[Law]:
    """The class of ``law``: a registered name among ``choices``, or a Law subclass as is.

    Raises :class:`~dq_taskspace.errors.InvalidInput` naming the value otherwise.
    """
    if isinstance(law, type) and issubclass(law, Law):
        if not isinstance(getattr(law, "name", None), str) or not law.name:
            raise InvalidInput(
                f"law: {law.__name__} needs a non-empty class attribute 'name'",
                name="law",
                value=law,
            )
        return law
    entry = LAW_REGISTRY.get(law) if isinstance(law, str) else None
    if entry is None or entry.name not in choices:
        raise InvalidInput(
            f"law: unknown law {law!r}; expected one of {', '.join(choices)} "
            "or a dq_taskspace.Law subclass",
            name="law",
            value=law,
        )
    return entry.cls


def law_color(name: str, index: int = 0) -> tuple[float, float, float]:
    """The registered colour of law ``name`` (the part before the first ``-`` or ``_``);
    unregistered names cycle through a fixed palette by ``index``."""
    entry = LAW_REGISTRY.get(str(name).split("-")[0].split("_")[0].lower())
    return entry.color if entry is not None else _EXTRA_COLORS[index % len(_EXTRA_COLORS)]
