"""Deprecated: moved to :mod:`dq_taskspace.trajectories.segments` (this alias is kept for one
release)."""

from __future__ import annotations

import warnings

from dq_taskspace.trajectories.segments import *  # noqa: F403
from dq_taskspace.trajectories.segments import __all__  # noqa: F401

warnings.warn(
    "dq_taskspace.reference.segments is deprecated: use dq_taskspace.trajectories.segments",
    DeprecationWarning,
    stacklevel=2,
)
