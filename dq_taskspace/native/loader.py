"""Loading the compiled core (``dq_taskspace.native._core``) and handing data over to it.

:func:`core_module`, :func:`native_available`, :func:`unavailable_reason`,
:func:`resolve_backend` (the backend of a job: ``"native"`` by default when the module is
built, else the Python path with a :class:`NativeUnavailableWarning`), :func:`seal_model` (the
Pinocchio model as sealed ``Model.saveToString()`` text) and the small converters the other
modules of :mod:`dq_taskspace.native` share (:func:`floats`, :func:`config_of`,
:data:`TRAJ_KINDS`).
"""

from __future__ import annotations

import functools
import importlib
import importlib.metadata
import warnings
import zlib
from typing import Any

import numpy as np

from ..errors import InvalidInput, NativeUnsupported

__all__ = [
    "BACKENDS",
    "TRAJ_KINDS",
    "NativeUnavailableWarning",
    "config_of",
    "core_module",
    "floats",
    "load_core",
    "native_available",
    "resolve_backend",
    "seal_model",
    "unavailable_reason",
]

#: Backends of ``--backend``: the compiled step or the Python reference path.
BACKENDS: tuple[str, ...] = ("native", "python")

# reference codes of the core (core.cpp TrajKind); each built-in hands its own over
TRAJ_KINDS = {"pose": 0, "line": 1, "circle": 2, "figure8": 3, "joint": 4, "constant": 5}


class NativeUnavailableWarning(UserWarning):
    """The native module is missing or does not match the installed Pinocchio/OSQP; the Python
    reference path runs instead."""


@functools.lru_cache(maxsize=1)
def load_core() -> tuple[Any, str | None]:
    """(the ``_core`` module or None, the reason it is unavailable or None)."""
    try:
        import pinocchio  # noqa: F401  (loads libpinocchio_default before the extension)
    except ImportError as e:  # pragma: no cover - pin is a dependency
        return None, f"pinocchio cannot be imported: {e}"
    try:
        core = importlib.import_module("dq_taskspace.native._core")
    except ImportError as e:
        return None, f"the native module is not built ({e})"
    for dist, built in (("pin", core.BUILD_PIN_VERSION), ("osqp", core.BUILD_OSQP_VERSION)):
        try:
            have = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:  # pragma: no cover
            have = "none"
        if have != built:
            return None, f"the native module was built against {dist} {built}, {have} is installed"
    return core, None


def core_module() -> Any:
    """The compiled module ``_core`` (for the thin classes over its objects, such as
    :class:`~dq_taskspace.sim.plant.MujocoPlant`); :class:`NativeUnsupported` naming why when
    it cannot be used."""
    core, reason = load_core()
    if core is None:
        raise NativeUnsupported(f"native backend unavailable: {reason}")
    return core


def native_available() -> bool:
    """True when the compiled module is built and matches the installed pin and osqp."""
    return load_core()[0] is not None


def unavailable_reason() -> str | None:
    """Why the native module cannot be used (None when it can)."""
    return load_core()[1]


def resolve_backend(backend: str | None) -> str:
    """The backend a job runs: ``"python"`` when asked, or when the native module is missing
    (with a :class:`NativeUnavailableWarning` naming the reason); ``"native"`` otherwise
    (``None`` means the default, native)."""
    if backend is None:
        backend = "native"
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise InvalidInput(
            f"backend: expected one of {', '.join(BACKENDS)}, got {backend!r}",
            name="backend",
            value=backend,
        )
    if backend == "native" and not native_available():
        warnings.warn(
            f"native backend unavailable: {unavailable_reason()}; using the Python backend",
            NativeUnavailableWarning,
            stacklevel=2,
        )
        return "python"
    return backend


def seal_model(model: Any) -> bytes:
    """A Pinocchio model as the compiled core reads it: ``Model.saveToString()`` text behind a
    header with its length and CRC-32 (``b"dqts-model <crc32 hex> <length>\\n" + text``), so
    that the core refuses a corrupted text before Pinocchio's reader (which crashes on some)
    sees it."""
    text = model.saveToString().encode()
    return b"dqts-model %08x %d\n" % (zlib.crc32(text), len(text)) + text


def floats(a: Any) -> list[float]:
    return [float(v) for v in np.asarray(a, dtype=float).reshape(-1)]


def config_of(piece: Any, what: str) -> dict[str, Any]:
    """``piece.native_config()`` (the protocol of :mod:`dq_taskspace.laws.base`): the keys a
    built-in piece hands the core; a piece without it (a user's own) is NativeUnsupported."""
    config = getattr(piece, "native_config", None)
    if config is None:
        raise NativeUnsupported(
            f"the {what} {type(piece).__name__} has no native_config (a Python {what})"
        )
    return config()
