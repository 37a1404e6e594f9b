"""dq-taskspace: dual-quaternion task-space torque control for robot arms.

Conventions (DESIGN.md §3) are stated in :mod:`dq_taskspace.geometry.dualquat` and the README.

The public names below are re-exported here. The dual-quaternion algebra and the errors load
with the package; the rest (Pinocchio, OSQP, Meshcat behind them) load on first use, so that
``import dq_taskspace`` stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

from dq_taskspace.errors import (
    ConfigError,
    DQTaskspaceError,
    InvalidInput,
    InvalidPose,
    QPFailure,
    SimulationError,
)
from dq_taskspace.geometry.dualquat import DualQuaternion

__version__ = "0.1.0"

#: Lazily re-exported name -> defining module.
_LAZY = {
    "Box": "analysis.body_geometry",
    "Constraint": "qp.constraints",
    "ConstraintRows": "qp.constraints",
    "Controller": "control.base",
    "Law": "laws",
    "LawOutput": "laws",
    "Loop": "jobs.loop",
    "LoopSpec": "jobs.loop",
    "QPResult": "qp.torque_qp",
    "Setpoint": "laws",
    "Robot": "robot.model",
    "SimLog": "sim.arm",
    "Simulator": "sim.arm",
    "State": "robot.model",
    "TaskSpaceController": "control.controller",
    "TorqueQP": "qp.torque_qp",
    "TrackResult": "jobs.track",
    "TrackSpec": "jobs.track",
    "Trajectory": "trajectories.trajectory",
    "build_loop": "jobs.loop",
    "load_robot": "robot.model",
    "make_law": "laws",
    "make_trajectory": "trajectories.trajectory",
    "run_loop": "jobs.loop",
    "run_track": "jobs.track",
    "swept_volume": "analysis.swept_volume",
}

__all__ = [
    "Box",
    "ConfigError",
    "Constraint",
    "ConstraintRows",
    "Controller",
    "DQTaskspaceError",
    "DualQuaternion",
    "InvalidInput",
    "InvalidPose",
    "Law",
    "LawOutput",
    "Loop",
    "LoopSpec",
    "QPFailure",
    "QPResult",
    "Robot",
    "Setpoint",
    "SimLog",
    "SimulationError",
    "Simulator",
    "State",
    "TaskSpaceController",
    "TorqueQP",
    "TrackResult",
    "TrackSpec",
    "Trajectory",
    "__version__",
    "build_loop",
    "load_robot",
    "make_law",
    "make_trajectory",
    "run_loop",
    "run_track",
    "swept_volume",
]


def __getattr__(name: str) -> Any:
    if name == "Reference":  # the former name of Setpoint, kept for one release
        import warnings

        warnings.warn("dq_taskspace.Reference is deprecated: use dq_taskspace.Setpoint",
                      DeprecationWarning, stacklevel=2)  # fmt: skip
        return importlib.import_module(".laws.base", __name__).Setpoint
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'dq_taskspace' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
