"""Validation of scalar arguments at public entry points (one implementation for every module).

Each check returns the value as a float or raises :class:`~dq_taskspace.errors.InvalidInput`
whose message names the argument and the bad value.
"""

from __future__ import annotations

import math
from typing import Any

from dq_taskspace.errors import InvalidInput

__all__ = ["finite_number", "nonnegative", "positive"]


def finite_number(value: Any, name: str) -> float:
    """``value`` as a finite float (a bool is not a number here)."""
    if isinstance(value, bool):
        raise InvalidInput(f"{name}: expected a number, got {value!r}", name=name, value=value)
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInput(
            f"{name}: expected a number, got {value!r}", name=name, value=value
        ) from None
    if not math.isfinite(v):
        raise InvalidInput(f"{name}: must be finite, got {value!r}", name=name, value=value)
    return v


def positive(value: Any, name: str) -> float:
    """A finite number > 0."""
    v = finite_number(value, name)
    if v <= 0.0:
        raise InvalidInput(f"{name}: must be > 0, got {value!r}", name=name, value=value)
    return v


def nonnegative(value: Any, name: str) -> float:
    """A finite number >= 0."""
    v = finite_number(value, name)
    if v < 0.0:
        raise InvalidInput(f"{name}: must be >= 0, got {value!r}", name=name, value=value)
    return v
