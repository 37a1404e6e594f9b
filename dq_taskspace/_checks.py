"""Validation of scalar arguments at public entry points (one implementation for every module).

Each check returns the value as a float or raises :class:`~dq_taskspace.errors.InvalidInput`
whose message names the argument and the bad value.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from dq_taskspace.errors import InvalidInput

__all__ = [
    "MAX_GAIN",
    "MIN_DT",
    "MIN_PERIOD_STEPS",
    "boolean",
    "finite_number",
    "gain",
    "instance",
    "integer",
    "is_complex",
    "nonnegative",
    "number_in",
    "per_joint",
    "positive",
    "printable",
    "real_array",
    "vector3",
]

#: Largest PD gain accepted anywhere (law gains, robot files, the command line) [1/s², 1/s]:
#: a 1 kHz loop with kp = 1e6 1/s² is already at its stability limit (kp dt² ≈ 1), and the
#: numbers beyond overflow.
MAX_GAIN = 1e6
#: Smallest simulation step / control period accepted by the jobs [s]: 10 µs is 100 times
#: finer than the default, and below it a run's cost and log grow without bound (``dt =
#: 1e-7`` reached 1.5 GB in 30 s) and subnormal steps break the QP's rows.
MIN_DT = 1e-5
#: A periodic reference (circle, figure-eight) must last at least this many control periods
#: per period: a 1 MHz circle sampled at 1 kHz is not tracked, it is aliased.
MIN_PERIOD_STEPS = 20


def boolean(value: Any, name: str) -> bool:
    """True or False (a bool, not a truthy value)."""
    if not isinstance(value, bool):
        raise InvalidInput(f"{name} must be True or False, got {value!r}", name=name, value=value)
    return value


def gain(value: Any, name: str, *, text: str | None = None) -> tuple[float, ...]:
    """A PD gain as six floats in the paper's order [rot x3, trans x3]: one number means six
    equal ones; each finite and in (0, :data:`MAX_GAIN`] [1/s², 1/s].

    The one gain check (laws, specs, the study, the command line). ``text``: the value as the
    user typed it, shown in the message instead of the parsed numbers.
    """
    shown = repr(text) if text is not None else None
    if isinstance(value, bool):
        raise InvalidInput(
            f"{name}: expected a number or 6 numbers, got {value!r}", name=name, value=value
        )
    try:
        a = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InvalidInput(
            f"{name}: expected a number or 6 numbers, got {value!r}", name=name, value=value
        ) from None
    if a.size == 1:
        a = np.full(6, a[0])
    if a.size != 6:
        raise InvalidInput(
            f"{name}: expected 1 or 6 gains (paper order: 3 rotation, 3 translation), "
            f"got {a.size}: {shown or repr(value)}",
            name=name,
            value=value,
        )
    if not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        raise InvalidInput(f"{name}: gains must be finite and > 0, got {shown or a.tolist()}",
                           name=name, value=value)  # fmt: skip
    if np.any(a > MAX_GAIN):
        raise InvalidInput(f"{name}: gains must be in (0, {MAX_GAIN:g}], got {shown or a.tolist()}",
                           name=name, value=value)  # fmt: skip
    return tuple(float(k) for k in a)


def instance(value: Any, cls: type, name: str, hint: str = "") -> Any:
    """``value`` itself when it is a ``cls``; else InvalidInput ``"{name}: expected a
    {cls} ({hint}), got {type} {value!r}"`` (``hint``: how to make one)."""
    if not isinstance(value, cls):
        how = f" ({hint})" if hint else ""
        raise InvalidInput(
            f"{name}: expected a {cls.__name__}{how}, got {type(value).__name__} {value!r}",
            name=name,
            value=value,
        )
    return value


def integer(value: Any, name: str, minimum: int = 0) -> int:
    """An integer >= ``minimum`` (a Python or numpy integer; not a bool, not a float)."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise InvalidInput(
            f"{name}: expected an integer >= {minimum}, got {value!r}", name=name, value=value
        )
    return int(value)


def number_in(
    value: Any, name: str, lo: float, hi: float = math.inf, *, lo_open: bool = False
) -> float:
    """A real number (int, float or numpy scalar; not a bool, string or array), finite, in
    ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``): the check of a spec's fields."""
    if math.isinf(hi):
        rng = f"{'>' if lo_open else '>='} {lo:g}"
    else:
        rng = f"in {'(' if lo_open else '['}{lo:g}, {hi:g}]"
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
    v = float(value) if ok else math.nan
    if not (math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi):
        raise InvalidInput(
            f"{name}: expected a finite number {rng}, got {value!r}", name=name, value=value
        )
    return v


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


def per_joint(values: Any, nv: int, name: str) -> np.ndarray:
    """A per-joint entry of a robot TOML as (nv,): empty is zeros, one number is every joint,
    else exactly nv numbers (InvalidInput naming ``name`` otherwise)."""
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size == 0:
        return np.zeros(nv)
    if v.size == 1:
        return np.full(nv, v[0])
    if v.size != nv:
        raise InvalidInput(
            f"{name}: expected 1 or {nv} numbers (one per joint), got {v.size}",
            name=name,
            value=tuple(v),
        )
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


def printable(text: Any) -> str:
    """``str(text)`` with every non-printable character escaped (``\\x1b``, ``\\n``...): for
    text from files or users written to a terminal, where an escape sequence could retitle
    or rewrite it."""
    s = str(text)
    if s.isprintable():
        return s
    return "".join(ch if ch.isprintable() else repr(ch)[1:-1] for ch in s)


def real_array(
    value: Any, name: str, shape: tuple[int, ...] | None = None, *, finite: bool = True
) -> np.ndarray:
    """``value`` as a float array (no copy when it already is a float64 array): real numbers
    (not complex, not strings or objects), of ``shape`` when given, finite unless
    ``finite=False``; else :class:`InvalidInput` naming ``name`` and the bad value."""
    if not (isinstance(value, np.ndarray) and value.dtype == np.float64):
        if is_complex(value):
            raise InvalidInput(f"{name} must be real numbers, got {value!r}", name=name,
                               value=value)  # fmt: skip
        try:
            a = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InvalidInput(f"{name} must be numbers, got {type(value).__name__} {value!r}",
                               name=name, value=value) from None  # fmt: skip
    else:
        a = value
    if shape is not None and a.shape != shape:
        raise InvalidInput(f"{name} must have shape {shape}, got {a.shape}", name=name,
                           value=value)  # fmt: skip
    if finite and not np.isfinite(a).all():
        raise InvalidInput(f"{name} must be finite, got {value!r}", name=name, value=value)
    return a


def vector3(value: Any, name: str) -> tuple[float, float, float]:
    """Three finite real numbers (a 3-vector, e.g. a position [m] or a velocity [m/s])."""
    if is_complex(value):
        raise InvalidInput(
            f"{name}: expected 3 real numbers, got {value!r}", name=name, value=value
        )
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput(
            f"{name}: expected 3 numbers, got {value!r}", name=name, value=value
        ) from None
    if a.shape != (3,):
        raise InvalidInput(
            f"{name}: expected 3 numbers, got shape {a.shape}: {value!r}", name=name, value=value
        )
    if not np.all(np.isfinite(a)):
        raise InvalidInput(f"{name}: must be finite, got {a.tolist()}", name=name, value=value)
    return (float(a[0]), float(a[1]), float(a[2]))


def is_complex(value: Any) -> bool:
    """Does ``value`` hold complex numbers (a complex scalar, array or nested list)? False for
    anything numpy cannot read as an array (the caller's own check reports that)."""
    if isinstance(value, complex | np.complexfloating):
        return True
    try:
        return bool(np.iscomplexobj(value))
    except Exception:
        return False
