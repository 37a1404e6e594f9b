"""The paper's free rigid body (eq. 22) under one law: :class:`RigidSpec` -> :class:`RigidResult`
(the job behind ``dq-taskspace rigid``).

Regulates to ``target`` (default Ô) or tracks ``reference="line"`` (the paper's q̂_dl(t), a line
at 0.2 m/s per axis along (1,1,1) with constant rotation), from ``x0`` with body twist
``twist0``, integrated by the geometric Crouch–Grossman step of
:mod:`dq_taskspace.sim.rigid_body`. Poses are unit dual quaternions (8, DESIGN.md §3), twists
``[ω, v]`` in the body frame [rad/s, m/s], gains 6-vectors in the paper's order. The loop
runs compiled by default (``backend``: :func:`dq_taskspace.native.rigid_simulate`, the same
run to round-off) or as the Python reference (``backend="python"``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dq_taskspace.errors import InvalidInput
from dq_taskspace.laws import make_law
from dq_taskspace.sim.rigid_body import (
    RigidBodyResult,
    paper_fig1_start,
    paper_line_reference,
    path_length,
    rotation_turned,
    simulate,
)

__all__ = ["CONVERGED_TOL", "MAX_STEPS", "TRACE_POINTS", "RigidResult", "RigidSpec", "run_rigid"]

#: Below this final double-cover log norm the run counts as converged.
CONVERGED_TOL = 1e-6
#: Largest number of samples in the JSON trace.
TRACE_POINTS = 501
#: Largest number of integration steps a run may take (the traces are in memory).
MAX_STEPS = 20_000_000
#: The paper's Fig. 2 start (1,0,0,0) + ε(0,−2,0,0), at rest.
FIG2_START = (1.0, 0.0, 0.0, 0.0, 0.0, -2.0, 0.0, 0.0)


@dataclass(frozen=True)
class RigidSpec:
    """One rigid-body run. ``x0`` None: the paper's Fig. 1 start (projected) for regulation,
    its Fig. 2 start for ``reference="line"``. Validated when built (the step count is bounded
    because the traces are kept in memory)."""

    law: str = "dq"
    kp: Any = 1.5
    """K_p: a number or six, paper order [rot, trans] [1/s²]."""
    kd: Any = 0.8
    """K_d: a number or six [1/s]."""
    x0: tuple[float, ...] | None = None
    """(8,) initial pose, a unit dual quaternion."""
    twist0: tuple[float, ...] = (0.0,) * 6
    """(6,) initial body twist ``[ω, v]``."""
    target: tuple[float, ...] | None = None
    """(8,) regulation target (None: Ô)."""
    reference: str | None = None
    """``"line"``: track the paper's q̂_dl(t) instead of regulating."""
    duration: float = 20.0
    """Simulated time [s]."""
    dt: float = 1e-3
    """Integration step [s]."""
    backend: str | None = None
    """``native`` (the compiled loop; None: the default, the Python loop with a warning when
    the module is missing) or ``python``."""

    def __post_init__(self) -> None:
        from dq_taskspace.native import BACKENDS

        if self.backend is not None and self.backend not in BACKENDS:
            raise InvalidInput(f"backend: expected one of {', '.join(BACKENDS)}, got "
                               f"{self.backend!r}", name="backend", value=self.backend)  # fmt: skip
        if self.dt > self.duration:
            raise InvalidInput(
                f"--dt {self.dt} is larger than --duration {self.duration}",
                name="--dt",
                value=self.dt,
            )
        steps = self.duration / self.dt
        if steps > MAX_STEPS:
            raise InvalidInput(
                f"--duration {self.duration:g} s at --dt {self.dt:g} s needs {steps:.3g} steps, "
                f"more than {MAX_STEPS:,} (the traces are kept in memory)",
                name="--duration",
                value=self.duration,
            )


@dataclass(frozen=True)
class RigidResult:
    """The outcome of :func:`run_rigid`: the simulation and its JSON figures."""

    spec: RigidSpec
    simulation: RigidBodyResult
    summary: dict[str, Any]
    """See :func:`summarize` (plus ``backend``)."""
    backend: str = "python"
    """The backend the loop ran on."""


def run_rigid(spec: RigidSpec) -> RigidResult:
    """Simulate ``spec`` and summarise it."""
    from dq_taskspace.native import resolve_backend

    backend = resolve_backend(spec.backend)
    if spec.x0 is not None:
        x0 = np.asarray(spec.x0, dtype=float)
    elif spec.reference == "line":
        x0 = np.asarray(FIG2_START)
    else:
        x0 = paper_fig1_start()[1]
    target = None if spec.target is None else np.asarray(spec.target, dtype=float)
    reference = paper_line_reference() if spec.reference == "line" else None
    result = simulate(
        make_law(spec.law, spec.kp, spec.kd),
        x0,
        np.asarray(spec.twist0, dtype=float),
        duration=spec.duration,
        dt=spec.dt,
        target=target,
        reference=reference,
        backend=backend,
    )
    return RigidResult(spec, result, {**summarize(result, spec.law), "backend": backend},
                       backend)  # fmt: skip


def summarize(result: RigidBodyResult, law_name: str) -> dict[str, Any]:
    """The JSON figures of a :class:`~dq_taskspace.sim.rigid_body.RigidBodyResult`:
    ``final_dq`` (8), ``final_log_norm`` (min(‖log ê‖, ‖log(−ê)‖) at the end), ``equilibrium``
    ("+" for ê → Ô, "-" for ê → −Ô, None when not converged), ``converged``
    (final_log_norm < :data:`CONVERGED_TOL`), ``path_length_m``, ``rotation_angle_rad``,
    ``lambda_switches`` and a trace of at most :data:`TRACE_POINTS` samples (``t``, ``dq``)."""
    final_norm = float(result.log_error_norm[-1])
    converged = final_norm < CONVERGED_TOL
    equilibrium = None
    if converged:
        equilibrium = "+" if result.error[-1, 0] >= 0 else "-"
    n = len(result.t)
    keep = np.unique(np.linspace(0, n - 1, min(n, TRACE_POINTS)).round().astype(int))
    return {
        "law": law_name,
        "final_dq": result.x[-1],
        "final_error_dq": result.error[-1],
        "final_log_norm": final_norm,
        "final_twist_norm": float(np.linalg.norm(result.twist[-1])),
        "equilibrium": equilibrium,
        "converged": bool(converged),
        "path_length_m": path_length(result.x),
        "rotation_angle_rad": rotation_turned(result.x),
        "lambda_switches": int(result.lambda_switches),
        "duration_s": float(result.t[-1]),
        "dt_s": result.dt,
        "t": result.t[keep],
        "dq": result.x[keep],
    }
