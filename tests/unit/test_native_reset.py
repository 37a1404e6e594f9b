"""``reset()`` of the native controller forgets everything carried between steps (issue 22
item 4): the sign memory, the law's λ, the governor and its filter, the observer, the QP's
counters and warm start, and OSQP's own internals (its ρ, adapted along the history, with the
factorisation made with it, its data scaling and its iterates).

Two controllers, one fresh and one reset after a different history, given the same states on
which the bounds bind (OSQP, or the jobs' dense active set, solves most steps), return the same
torques bit for bit, the same statuses and the same OSQP iteration counts.

Without the module these tests skip, unless ``DQ_REQUIRE_NATIVE=1`` makes that a failure.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from dq_taskspace.control.controller import TaskSpaceController
from dq_taskspace.control.observer import MomentumObserver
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


def _states(r, seed: int, n: int):
    rng = np.random.default_rng(seed)
    qs = np.array([r.random_configuration(rng, margin=0.02) for _ in range(n)])
    vs = rng.normal(scale=1.5, size=(n, r.nv))
    return qs, vs


@pytest.mark.parametrize(
    ("observer", "jobs"),
    [(False, False), (True, False), (False, True)],
    ids=["plain", "observer", "jobs"],
)
def test_a_reset_controller_is_a_fresh_one_bit_for_bit(observer: bool, jobs: bool) -> None:
    """OSQP every step (the Python path's configuration), or as the jobs run it (``jobs``: the
    closed form, else the dense active set warm-started from the last active set, else
    OSQP)."""
    r = load_robot("panda").variant(torque_scale=0.3)  # low limits: torque rows bind
    x0 = r.state(r.q_home, np.zeros(r.nv)).x
    traj = make_trajectory("pose", x0, target=(0.3, -0.4, 0.3, 0.0, 1.0, 0.0, 0.0), ramp=0.0)

    def build():
        return native_controller(
            TaskSpaceController(
                r,
                make_law("dq", r.config.kp, r.config.kd),
                traj,
                TorqueQP(r),
                observer=MomentumObserver(r) if observer else None,
            ),
            unconstrained_first=jobs,
        )

    used, fresh = build(), build()
    hq, hv = _states(r, 1, 200)  # a history the fresh one never saw
    for k, (q, v) in enumerate(zip(hq, hv, strict=True)):
        used.step(k * 1e-3, q, v)
    used.reset()
    qs, vs = _states(r, 7, 300)
    osqp_steps = solved_steps = skips = 0
    for k, (q, v) in enumerate(zip(qs, vs, strict=True)):
        ta, tb = used.step(k * 1e-3, q, v), fresh.step(k * 1e-3, q, v)
        ra, rb = used.last_qp, fresh.last_qp
        assert (ra.status, ra.iterations) == (rb.status, rb.iterations), k
        assert np.array_equal(ta, tb), (k, ra.status, np.abs(ta - tb).max())
        osqp_steps += rb.iterations > 0
        solved_steps += rb.status in ("solved", "solved_refined") and fresh.skipped_count == skips
        skips = fresh.skipped_count
    # the bounds bind: OSQP (or the active set, as the jobs run) solved most steps
    assert (solved_steps if jobs else osqp_steps) > 150, (osqp_steps, solved_steps)
    assert used.steps == fresh.steps == len(qs)
    assert used.fallback_count == fresh.fallback_count
