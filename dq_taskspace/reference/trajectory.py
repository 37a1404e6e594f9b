"""Deprecated: moved to :mod:`dq_taskspace.trajectories.trajectory` (this alias is kept for one
release)."""

from __future__ import annotations

import warnings

from dq_taskspace.trajectories.trajectory import *  # noqa: F403
from dq_taskspace.trajectories.trajectory import __all__  # noqa: F401

warnings.warn(
    "dq_taskspace.reference.trajectory is deprecated: use dq_taskspace.trajectories.trajectory",
    DeprecationWarning,
    stacklevel=2,
)
