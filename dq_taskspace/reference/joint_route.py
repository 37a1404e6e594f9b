"""Deprecated: moved to :mod:`dq_taskspace.trajectories.joint_route` (this alias is kept for one
release)."""

from __future__ import annotations

import warnings

from dq_taskspace.trajectories.joint_route import *  # noqa: F403
from dq_taskspace.trajectories.joint_route import __all__  # noqa: F401

warnings.warn(
    "dq_taskspace.reference.joint_route is deprecated: use dq_taskspace.trajectories.joint_route",
    DeprecationWarning,
    stacklevel=2,
)
