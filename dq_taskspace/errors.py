"""One exception root for dq-taskspace, with subclasses that carry context.

Every error the package raises on purpose derives from :class:`DQTaskspaceError`. Input errors
also derive from :class:`ValueError`, so ``except ValueError`` keeps working for callers who do
not know this package. The command line maps every :class:`DQTaskspaceError` to one line on
stderr and exit status 2, or the error's ``exit_status`` when it has one
(:class:`ClusterLost`: 1, the run's own failure, not the input's).
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "Busy",
    "ClusterLost",
    "ConfigError",
    "DQTaskspaceError",
    "InvalidInput",
    "InvalidPose",
    "NativeUnsupported",
    "QPFailure",
    "SimulationError",
    "require_own_maths",
]


class DQTaskspaceError(Exception):
    """Root of every error raised on purpose by dq-taskspace."""


class InvalidInput(DQTaskspaceError, ValueError):
    """A value given to a public entry point is malformed or out of range.

    Attributes:
        name: what the value is (``"duration"``, ``"kp"``, ``"x0"``...).
        value: the offending value, as given.
    """

    def __init__(self, message: str, *, name: str | None = None, value: Any = None) -> None:
        super().__init__(message)
        self.name = name
        self.value = value


class InvalidPose(InvalidInput):
    """A pose or dual quaternion is NaN/inf, of the wrong shape, degenerate or not unit."""


class ConfigError(InvalidInput):
    """A robot configuration (TOML) is missing, malformed, or has unknown keys.

    Attributes:
        path: the file the error comes from, when there is one.
        key: the offending key, when there is one.
    """

    def __init__(
        self, message: str, *, path: Any = None, key: str | None = None, value: Any = None
    ) -> None:
        super().__init__(message, name=key, value=value)
        self.path = path
        self.key = key


class QPFailure(DQTaskspaceError, RuntimeError):
    """The torque QP could not be solved, raised where no fallback is wanted: by
    ``TorqueQP.solve`` when the QP was built with ``raise_on_failure=True`` (by default the
    step returns the safe torque instead, and the control loop never sees this error).

    Attributes:
        status: the step's status string (``"fallback:<reason>"``).
        result: the step's ``QPResult`` with the safe torque (finite, within the limits), for
            a caller that wants to apply it after all; None when there is none.
    """

    def __init__(self, message: str, *, status: str | None = None, result: Any = None) -> None:
        super().__init__(message)
        self.status = status
        self.result = result


class SimulationError(DQTaskspaceError, RuntimeError):
    """The simulated state left the finite numbers (NaN or inf) or another run-time fault."""


class Busy(DQTaskspaceError, RuntimeError):
    """An object that runs one call at a time (a :class:`~dq_taskspace.jobs.loop.Loop`, a
    :class:`~dq_taskspace.native.NativeController`) is already running in another thread;
    the message names it. Build one per thread."""


class ClusterLost(DQTaskspaceError, RuntimeError):
    """The Dask cluster of a study went away mid-study (the scheduler, or every worker); the
    message says which and how many runs had finished. Exit status 1 on the command line."""

    exit_status = 1


class NativeUnsupported(DQTaskspaceError):
    """The controller uses something the compiled core does not implement (a user's own law,
    trajectory or constraint, a subclass that overrides a built-in's maths, a qpsolvers
    backend); the message names it in one line. Raised by a built-in piece's
    ``native_config()`` (the protocol of :mod:`dq_taskspace.laws.base`) and by
    :func:`dq_taskspace.native.native_controller`; with the default backend the job then runs
    on the Python path and its ``notes`` say why."""


def require_own_maths(obj: object, base: type, *methods: str) -> None:
    """Raise :class:`NativeUnsupported` when ``type(obj)`` overrides one of ``base``'s
    ``methods`` (a user subclass that changes the maths the compiled core has its own copy
    of). Called by each built-in piece's ``native_config`` in its own module."""
    cls = type(obj)
    for name in methods:
        if getattr(cls, name) is not getattr(base, name):
            raise NativeUnsupported(
                f"{cls.__name__} overrides {base.__name__}.{name} (the compiled core has only "
                f"the built-in {base.__name__}'s maths)"
            )
