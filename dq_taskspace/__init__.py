"""dq-taskspace: dual-quaternion task-space torque control for robot arms.

Conventions (DESIGN.md §3) are stated in :mod:`dq_taskspace.dualquat` and the README.
"""

from .dualquat import DualQuaternion
from .errors import (
    ConfigError,
    DQTaskspaceError,
    InvalidInput,
    InvalidPose,
    QPFailure,
    SimulationError,
)

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "DQTaskspaceError",
    "DualQuaternion",
    "InvalidInput",
    "InvalidPose",
    "QPFailure",
    "SimulationError",
    "__version__",
]
