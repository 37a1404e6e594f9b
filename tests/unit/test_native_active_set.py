"""The dense active-set solve of the native QP (issue 22 item 1, ``active_set=True``): on random
states with bounds active it returns the optimum of refined OSQP (the exact KKT point of the
same strictly convex QP) to 1e-8 N·m, with the same statuses, and it answers most of those steps
without OSQP (its OSQP iteration count is then 0). A step on which the active set does not
converge goes to this controller's own OSQP, whose warm-start history differs: it may end in
another status there (counted, at most 3 % of the compared steps).

Without the module these tests skip, unless ``DQ_REQUIRE_NATIVE=1`` makes that a failure.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from dq_taskspace.control.controller import TaskSpaceController
from dq_taskspace.laws import make_law
from dq_taskspace.native import native_available, native_controller, unavailable_reason
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.reference.trajectory import make_trajectory
from dq_taskspace.robot.model import load_robot

if not native_available():
    if os.environ.get("DQ_REQUIRE_NATIVE") == "1":
        raise RuntimeError(f"DQ_REQUIRE_NATIVE=1 but the native module is unavailable: "
                           f"{unavailable_reason()}")  # fmt: skip
    pytest.skip(f"native module unavailable: {unavailable_reason()}", allow_module_level=True)

TAU_TOL = 1e-8  # N·m


def test_active_set_gives_refined_osqps_optimum_on_states_with_bounds_active() -> None:
    r = load_robot("panda").variant(torque_scale=0.3)  # low limits: torque rows bind
    x0 = r.state(r.q_home, np.zeros(r.nv)).x
    traj = make_trajectory("pose", x0, target=(0.3, -0.4, 0.3, 0.0, 1.0, 0.0, 0.0), ramp=0.0)

    def build(active_set: bool):
        ctrl = TaskSpaceController(r, make_law("dq", r.config.kp, r.config.kd), traj, TorqueQP(r))
        return native_controller(ctrl, unconstrained_first=True, active_set=active_set)

    ref, act = build(False), build(True)
    rng = np.random.default_rng(5)
    n = 300
    compared = without_osqp = elsewhere = 0
    for k in range(n):
        q = r.random_configuration(rng, margin=0.02)
        v = rng.normal(scale=1.5, size=r.nv)
        tr, ta = ref.step(k * 1e-3, q, v), act.step(k * 1e-3, q, v)
        rr, ra = ref.last_qp, act.last_qp
        if rr.iterations == 0:  # the closed form: the same on both
            assert np.array_equal(tr, ta)
            continue
        if rr.status not in ("solved", "solved_refined") or rr.fallback:
            continue  # OSQP itself did not reach a verified optimum: nothing to compare with
        if ra.iterations > 0 and ra.status != rr.status:
            # the active set did not converge and this controller's OSQP (another warm-start
            # history: it skipped OSQP on the other steps) ended elsewhere: reported as it is
            elsewhere += 1
            continue
        assert ra.status in ("solved", "solved_refined"), (k, rr.status, ra.status)
        assert np.abs(ta - tr).max() <= TAU_TOL, (k, np.abs(ta - tr).max())
        compared += 1
        without_osqp += ra.iterations == 0
    assert compared > n // 2  # bounds active on most steps
    assert elsewhere <= 0.03 * compared, (elsewhere, compared)
    assert without_osqp > compared // 2, (without_osqp, compared)
