"""The compiled backend: the whole control step, and the closed loop, in one native call.

``dq_taskspace.native._core`` (C++, ``native/src``) transcribes the Python reference path:
:meth:`Robot.state <dq_taskspace.robot.model.Robot.state>` (Pinocchio's C++ API),
the sign continuity and reference governor of
:class:`~dq_taskspace.control.controller.TaskSpaceController`, the four trajectory kinds of
:mod:`dq_taskspace.trajectories.trajectory`, a scenario's
:class:`~dq_taskspace.trajectories.segments.SegmentedTrajectory` (its pieces, the straight line)
and the joint route's :class:`~dq_taskspace.trajectories.joint_route.JointPath` (its time scaling
and its forward kinematics, also the QP's posture reference), the disturbance observer of
:mod:`dq_taskspace.control.observer`, the four laws of :mod:`dq_taskspace.laws` and the
torque QP of :mod:`dq_taskspace.qp.torque_qp` with the obstacle rows of
:mod:`dq_taskspace.qp.constraints.obstacles` (the same data, bounds, OSQP settings, exact
refinement, torque check and safe-torque fallback; OSQP is the osqp wheel's own C library,
set up once and updated per step). The Python modules stay the readable reference and the
fallback; ``tests/unit/test_native.py`` runs both on the same states.

The joint route is evaluated natively (the half-sine trapezoid of ``s(t)`` and Pinocchio's
second-order forward kinematics of ``q(t)``) rather than sampled in Python and handed over as
arrays: the native step takes any ``t`` (the closed loop also evaluates the reference at the
logged rows between control steps), and sampling would tie the controller to one time grid
and one duration. The observer's memory (:class:`~dq_taskspace.control.observer.ObserverMemory`)
is taken from the Python observer when a native controller is built and handed back after each
native run (:meth:`NativeController.sync_observer`), so a retargeted loop keeps its estimate.

:func:`native_controller` turns a ``TaskSpaceController`` into a :class:`NativeController`
(same parameters, handed over by its objects through the one documented protocol: each
built-in piece's public ``native_config()``, see :mod:`dq_taskspace.laws.base`; this module
reads no private state of other modules' objects and picks no path by ``type(x) is``; an
object without ``native_config`` — a user's own law, trajectory or constraint — is
:class:`NativeUnsupported`, with the reason); :func:`simulate` runs a
:class:`~dq_taskspace.sim.arm.Simulator`'s closed loop natively (Pinocchio ABA, semi-implicit
Euler on the manifold, zero-order hold, the plant's torque saturation) when its faults are
off, and records the comparison study's per-control-step probe when asked
(:meth:`NativeController.record_probe`, :meth:`NativeController.probe` ->
:class:`StepProbeLog`). :func:`rigid_simulate` runs the free rigid body's loop of
:func:`dq_taskspace.sim.rigid_body.simulate` (scheme cg2) compiled -> :class:`RigidLog`.
:func:`resolve_backend` picks the backend of a job: ``"native"`` by default when the module is
built, else the Python path with a :class:`NativeUnavailableWarning`.

The Pinocchio model crosses the boundary as sealed ``Model.saveToString()`` text
(:func:`seal_model`: length and CRC-32 ahead of it; Pinocchio's own
serialisation): the Python bindings' objects are not handed to C++.
"""

from __future__ import annotations

from ..errors import Busy, InvalidInput, NativeUnsupported  # noqa: F401 (kept importable)
from .closed_loop import simulate
from .controller import NativeController, StepProbeLog, native_controller, status_string
from .loader import (
    BACKENDS,
    NativeUnavailableWarning,
    core_module,
    native_available,
    resolve_backend,
    seal_model,
    unavailable_reason,
)
from .rigid_body import RIGID_MAX_STEPS, RigidLog, rigid_simulate

__all__ = [
    "BACKENDS",
    "RIGID_MAX_STEPS",
    "NativeController",
    "NativeUnavailableWarning",
    "NativeUnsupported",
    "RigidLog",
    "StepProbeLog",
    "core_module",
    "native_available",
    "native_controller",
    "resolve_backend",
    "rigid_simulate",
    "seal_model",
    "simulate",
    "status_string",
    "unavailable_reason",
]
