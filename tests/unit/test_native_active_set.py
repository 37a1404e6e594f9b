"""The dense active-set solve of the native QP (issue 22 item 1; on by default with
``unconstrained_first``, as the jobs run): on random states with bounds active it returns the
optimum of refined OSQP (the exact KKT point of the same strictly convex QP) to 1e-8 N·m with
the status ``solved``, and it answers almost all of those steps without OSQP (its OSQP
iteration count is then 0). A step on which the active set does not converge goes to this
controller's own OSQP, whose warm-start history differs: it may end in another status there
(counted, at most 3 % of the compared steps).

Without the module these tests skip, unless ``DQ_REQUIRE_NATIVE=1`` makes that a failure.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from dq_taskspace.control.controller import TaskSpaceController
from dq_taskspace.jobs.bench import state_sets
from dq_taskspace.laws import make_law
from dq_taskspace.native import native_available, native_controller, unavailable_reason
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.robot.model import load_robot
from dq_taskspace.trajectories.trajectory import make_trajectory

if not native_available():
    if os.environ.get("DQ_REQUIRE_NATIVE") == "1":
        raise RuntimeError(f"DQ_REQUIRE_NATIVE=1 but the native module is unavailable: "
                           f"{unavailable_reason()}")  # fmt: skip
    pytest.skip(f"native module unavailable: {unavailable_reason()}", allow_module_level=True)

TAU_TOL = 1e-8  # N·m


def _pose_task(r):
    x0 = r.state(r.q_home, np.zeros(r.nv)).x
    return make_trajectory("pose", x0, target=(0.3, -0.4, 0.3, 0.0, 1.0, 0.0, 0.0), ramp=0.0)


def _states_low_limits(r, n: int):
    """Random states of the Panda with 0.3 of its torque limits: the torque rows bind."""
    rng = np.random.default_rng(5)
    qs = np.array([r.random_configuration(rng, margin=0.02) for _ in range(n)])
    return np.arange(n) * 1e-3, qs, rng.normal(scale=1.5, size=(n, r.nv))


def _states_bench(r, n: int):
    """``dq-taskspace bench``'s random states with bounds active (jobs.bench.state_sets)."""
    z = np.zeros((n, r.nv))
    return state_sets(r, np.arange(n) * 1e-3, z, z)["random_bounds_active"]


@pytest.mark.parametrize(
    ("scale", "states"),
    [(0.3, _states_low_limits), (1.0, _states_bench)],
    ids=["low_torque_limits", "bench_random_set"],
)
def test_active_set_gives_refined_osqps_optimum_on_states_with_bounds_active(scale, states):
    """The jobs' native step (the closed form, else the active set, else OSQP) against the same
    controller with refined OSQP after the closed form (``active_set=False``), on the same
    random states: the closed-form steps bit for bit, the active set's steps at refined OSQP's
    optimum to 1e-8 N·m with the status ``solved`` (a verified KKT point), and the steps it
    leaves to OSQP (it did not converge: a QP OSQP finds infeasible, or a singular KKT system)
    with OSQP's status; this controller's OSQP has another warm-start history, so such a step
    may end in another status (counted, at most 3 %; when both fall back, the same safe torque,
    whatever OSQP's reason)."""
    base = load_robot("panda")
    r = base.variant(torque_scale=scale) if scale != 1.0 else base
    x0 = r.state(r.q_home, np.zeros(r.nv)).x
    traj = _pose_task(r) if scale != 1.0 else make_trajectory("circle", x0)  # bench's circle

    def build(active_set: bool | None):
        ctrl = TaskSpaceController(r, make_law("dq", r.config.kp, r.config.kd), traj, TorqueQP(r))
        return native_controller(ctrl, unconstrained_first=True, active_set=active_set)

    ref, act = build(False), build(None)
    assert act.active_set and not ref.active_set  # on by default with unconstrained_first
    ts, qs, vs = states(r, 300)
    compared = without_osqp = elsewhere = 0
    for t, q, v in zip(ts, qs, vs, strict=True):
        skipped = ref.skipped_count
        tr, ta = ref.step(float(t), q, v), act.step(float(t), q, v)
        rr, ra = ref.last_qp, act.last_qp
        if ref.skipped_count > skipped:  # the closed form: the same on both
            assert np.array_equal(tr, ta)
            continue
        if ra.iterations == 0:  # the active set's answer: the verified optimum
            assert ra.status == "solved" and not ra.fallback, (t, ra.status)
            assert rr.status in ("solved", "solved_refined"), (t, rr.status)
            assert np.abs(ta - tr).max() <= TAU_TOL, (t, np.abs(ta - tr).max())
            compared += 1
            without_osqp += 1
            continue
        if ra.fallback and rr.fallback:  # OSQP found no optimum on either: the safe torque
            assert np.abs(ta - tr).max() <= TAU_TOL  # (its OSQP status may differ)
            continue
        if ra.status != rr.status:  # OSQP on both, after different histories
            elsewhere += 1
            continue
        if not ra.fallback and ra.status in ("solved", "solved_refined"):
            assert np.abs(ta - tr).max() <= TAU_TOL
            compared += 1
    assert compared > 150, compared  # bounds active on most steps
    assert without_osqp >= 0.9 * compared, (without_osqp, compared)
    assert elsewhere <= 0.03 * compared, (elsewhere, compared)
