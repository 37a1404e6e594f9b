"""The compiled backend (issue 14) against the Python reference path, on the same states.

Every test feeds one (t, q, v) sequence to a Python :class:`TaskSpaceController` and to its
native twin and requires the same torques to ``TAU_TOL`` = 1e-9 N·m, the same QP status and the
same law state. Where a constraint is active the refined solution is the exact KKT point of the
active set, so the same tolerance holds. The exception, stated and counted: a nearly infeasible
step on which OSQP runs 25 to 400 iterations (random states far outside the limits' braking
envelope): the two problem assemblies (numpy/BLAS against Eigen) differ at round-off, ADMM
amplifies that over tens of iterations, and the two may end in different statuses (one
refines, the other falls back) or keep OSQP's own iterate, equal to OSQP's tolerance only.

Without the module these tests skip, unless ``DQ_REQUIRE_NATIVE=1`` (CI) makes that a failure.
"""

from __future__ import annotations

import functools
import os

import numpy as np
import pytest

from dq_taskspace.control.controller import TaskSpaceController
from dq_taskspace.laws import make_law
from dq_taskspace.native import (
    NativeUnsupported,
    native_available,
    native_controller,
    resolve_backend,
    simulate,
    unavailable_reason,
)
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.reference.trajectory import make_trajectory
from dq_taskspace.robot.model import Robot, available_robots, load_robot
from dq_taskspace.sim.arm import Simulator

TAU_TOL = 1e-9  # N·m
OSQP_TOL = 1e-3  # × τ_max: OSQP's own iterate (eps 1e-4), where a refinement was rejected
DEGENERATE_ITERS = 25  # OSQP iterations of a hard step (5 to 15 on a regular one)

if not native_available():
    if os.environ.get("DQ_REQUIRE_NATIVE") == "1":
        raise RuntimeError(f"DQ_REQUIRE_NATIVE=1 but the native module is unavailable: "
                           f"{unavailable_reason()}")  # fmt: skip
    pytest.skip(f"native module unavailable: {unavailable_reason()}", allow_module_level=True)


@functools.cache
def robot(name: str = "panda") -> Robot:
    return load_robot(name)


def pair(r: Robot, law: str = "dq", traj=None, qp_opts=None, law_opts=None, **ctrl_opts):
    """A Python controller and its native twin (fresh, identical parameters)."""
    x0 = r.state(r.q_home, np.zeros(r.nv)).x
    if traj is None:
        traj = make_trajectory("circle", x0)

    def build():
        return TaskSpaceController(
            r,
            make_law(law, r.config.kp, r.config.kd, **(law_opts or {})),
            traj,
            TorqueQP(r, **(qp_opts or {})),
            **ctrl_opts,
        )

    py_ctrl = build()
    return py_ctrl, native_controller(build())


def compare(py_ctrl, nat, ts, qs, vs, *, degenerate_ok: bool = False) -> dict[str, int]:
    """Step both on the sequence; assert agreement; count the statuses.

    ``degenerate_ok``: a step on which OSQP needed ``DEGENERATE_ITERS`` or more iterations on
    either side (a nearly infeasible problem) may end in another status (round-off-level
    differences of the data take ADMM elsewhere), counted as ``"diverged"``; a "solved" step
    whose refinement was rejected on either side keeps OSQP's own iterate, equal to OSQP's
    tolerance only (``OSQP_TOL`` × the torque limit), counted as ``"osqp_iterate"``."""
    counts: dict[str, int] = {}
    lim = py_ctrl.qp._tau_lim
    for t, q, v in zip(ts, qs, vs, strict=True):
        tp = py_ctrl(float(t), py_ctrl.robot.state(q, v))
        tn = nat.step(float(t), q, v)
        rp, rn = py_ctrl.last_qp, nat.last_qp
        err = np.abs(tn - tp)
        degenerate = max(rp.iterations, rn.iterations) >= DEGENERATE_ITERS
        if degenerate_ok and degenerate and rn.status != rp.status:
            counts["diverged"] = counts.get("diverged", 0) + 1
            continue
        assert rn.status == rp.status, (t, rp.status, rn.status)
        if degenerate_ok and degenerate and err.max() > TAU_TOL:
            assert np.all(err <= OSQP_TOL * lim), (t, rp.status, err.max())
            counts["osqp_iterate"] = counts.get("osqp_iterate", 0) + 1
        else:
            assert err.max() <= TAU_TOL, (t, rp.status, err.max())
            np.testing.assert_array_equal(rn.active_torque_limits, rp.active_torque_limits)
            assert rn.active_constraints == rp.active_constraints, (t, rp.active_constraints)
            np.testing.assert_allclose(
                nat.last_law.accel, py_ctrl.last_law.accel, rtol=0, atol=1e-9
            )
        assert nat.lambda_switches == py_ctrl.law.lambda_switches
        assert (nat.last_governed_ref is None) == (py_ctrl.last_governed_ref is None)
        counts[rp.status] = counts.get(rp.status, 0) + 1
    if not degenerate_ok:
        assert nat.fallback_count == py_ctrl.fallback_count
    assert nat.steps == py_ctrl.steps
    assert nat.governed_steps == py_ctrl.governed_steps
    return counts


def run_python(r: Robot, law: str, duration: float, traj=None, **ctrl_opts):
    py_ctrl, _ = pair(r, law, traj, **ctrl_opts)
    log = Simulator(r, py_ctrl).run(r.q_home, np.zeros(r.nv), duration)
    return log


# ------------------------------------------------------------------------------------------
# the State
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", available_robots())
def test_state_terms_match_robot_state(name: str) -> None:
    r = robot(name)
    _, nat = pair(r)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = r.random_configuration(rng)
        v = rng.normal(size=r.nv)
        s = r.state(q, v)
        x, tw, J, jd, M, h = nat.state_terms(q, v)
        for a, b in ((x, s.x), (tw, s.twist), (J, s.J), (jd, s.Jdot_qdot), (M, s.M), (h, s.h)):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * (1 + np.abs(b).max()))


# ------------------------------------------------------------------------------------------
# the step
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("law", ["dq", "se3", "geodesic", "decoupled"])
def test_step_matches_python_along_a_run(law: str) -> None:
    """The states of a Python closed-loop circle run, stepped by both (no limit active)."""
    r = robot()
    log = run_python(r, law, 1.5)
    py_ctrl, nat = pair(r, law)
    counts = compare(py_ctrl, nat, log.t[:-1], log.q[:-1], log.v[:-1])
    assert counts.get("solved", 0) == len(log.t) - 1


@pytest.mark.parametrize("kind", ["pose", "line", "figure8"])
def test_step_matches_python_other_references(kind: str) -> None:
    r = robot()
    x0 = r.state(r.q_home, np.zeros(r.nv)).x
    target = (0.45, 0.2, 0.45, 0.0, 1.0, 0.0, 0.0)
    traj = make_trajectory(kind, x0, target=target if kind == "pose" else None, ramp=0.5)
    log = run_python(r, "dq", 1.0, traj=traj)
    py_ctrl, nat = pair(r, "dq", traj=traj)
    compare(py_ctrl, nat, log.t[:-1], log.q[:-1], log.v[:-1])


def test_active_limits_governor_and_fallbacks_match() -> None:
    """Random states with reduced torque limits, a far step target (the governor saturates)
    and fast joints (acceleration bounds and braking): constraints active on most steps."""
    r = robot().variant(torque_scale=0.3)
    x0 = r.state(r.q_home, np.zeros(r.nv)).x
    traj = make_trajectory("pose", x0, target=(0.3, -0.4, 0.3, 0.0, 1.0, 0.0, 0.0), ramp=0.0)
    py_ctrl, nat = pair(r, "dq", traj=traj)
    rng = np.random.default_rng(7)
    n = 300
    qs = np.array([r.random_configuration(rng, margin=0.02) for _ in range(n)])
    vs = rng.normal(scale=1.5, size=(n, r.nv))
    counts = compare(py_ctrl, nat, np.arange(n) * 1e-3, qs, vs, degenerate_ok=True)
    assert py_ctrl.governed_steps > 0
    assert sum(c for k, c in counts.items() if k != "osqp_iterate") == n
    # only a few degenerate steps leave the exact agreement (9 of 300 here)
    assert counts.get("diverged", 0) + counts.get("osqp_iterate", 0) <= 0.05 * n, counts
    # most steps have an active constraint: the refinement path, not the closed form
    assert counts.get("solved", 0) + counts.get("solved_refined", 0) > n // 2
    assert nat.last_qp is not None


def test_native_default_skips_osqp_with_the_same_torques() -> None:
    """The jobs' native backend (``unconstrained_first=True``: OSQP only when the closed form
    violates a constraint) against the Python path as configured by default (OSQP every step):
    the same torques along a run, and on the hard random states up to the counted
    degenerate steps."""
    r = robot()
    log = run_python(r, "dq", 1.0)
    x0 = r.state(r.q_home, np.zeros(r.nv)).x
    traj = make_trajectory("circle", x0)
    py_ctrl = TaskSpaceController(r, make_law("dq", r.config.kp, r.config.kd), traj, TorqueQP(r))
    nat = native_controller(
        TaskSpaceController(r, make_law("dq", r.config.kp, r.config.kd), traj, TorqueQP(r)),
        unconstrained_first=True,
    )
    for t, q, v in zip(log.t[:-1], log.q[:-1], log.v[:-1], strict=True):
        tp = py_ctrl(float(t), r.state(q, v))
        tn = nat.step(float(t), q, v)
        assert np.abs(tn - tp).max() <= TAU_TOL
        assert nat.last_qp.status == py_ctrl.last_qp.status == "solved"
    assert nat.skipped_count == nat.steps == len(log.t) - 1


def test_options_match() -> None:
    """unconstrained_first, the paper's sign, non-unit task weights, no governor."""
    r = robot()
    log = run_python(r, "dq", 0.5)
    py_ctrl, nat = pair(
        r,
        "dq",
        qp_opts={"unconstrained_first": True, "task_weight": [1, 2, 3, 1, 0.5, 2]},
        law_opts={"sign": "paper", "delta": 0.0},
        max_position_error=None,
        max_rotation_error=None,
    )
    compare(py_ctrl, nat, log.t[:-1], log.q[:-1], log.v[:-1])
    assert nat.skipped_count == py_ctrl.qp.skipped_count > 0


def test_nonfinite_state_falls_back_like_python() -> None:
    r = robot()
    py_ctrl, nat = pair(r)
    q = r.q_home.copy()
    v = np.zeros(r.nv)
    v[2] = np.nan
    # Robot.state refuses NaN (InvalidInput); the State a corrupted measurement would give
    # (NaN in v reaches the twist and h = C v + g)
    s0 = r.state(q, np.zeros(r.nv))
    nan6 = np.full(6, np.nan)
    tp = py_ctrl(0.0, s0._replace(v=v, twist=nan6, Jdot_qdot=nan6, h=np.full(r.nv, np.nan)))
    tn = nat.step(0.0, q, v)
    assert nat.last_qp.status == py_ctrl.last_qp.status == "fallback:nonfinite_input"
    assert np.all(np.isfinite(tn))
    np.testing.assert_allclose(tn, tp, rtol=0, atol=TAU_TOL)


def test_unsupported_things_are_named() -> None:
    r = robot()
    x0 = r.state(r.q_home, np.zeros(r.nv)).x
    ctrl = TaskSpaceController(
        r,
        make_law("dq", r.config.kp, r.config.kd),
        make_trajectory("circle", x0),
        TorqueQP(r, solver="daqp"),
    )
    with pytest.raises(NativeUnsupported, match="daqp"):
        native_controller(ctrl)
    from dq_taskspace.qp.constraints import TorqueLimits

    only_torque = TaskSpaceController(
        r,
        make_law("dq", r.config.kp, r.config.kd),
        make_trajectory("circle", x0),
        TorqueQP(r, constraints=[TorqueLimits()]),
    )
    with pytest.raises(NativeUnsupported, match="default constraints"):
        native_controller(only_torque)
    assert resolve_backend("python") == "python"
    assert resolve_backend(None) == "native"


# ------------------------------------------------------------------------------------------
# the closed loop
# ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("log_every", [1, 7])
def test_native_simulation_matches_python(log_every: int) -> None:
    r = robot()
    py_ctrl, nat = pair(r)
    a = Simulator(r, py_ctrl, log_every=log_every).run(r.q_home, np.zeros(r.nv), 1.0)
    b = simulate(Simulator(r, nat, log_every=log_every), nat, r.q_home, np.zeros(r.nv), 1.0)
    np.testing.assert_array_equal(a.t, b.t)
    for name in ("q", "v", "x", "x_ref", "pos_err", "rot_err"):
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-7)
    for name in ("qp_fallback", "qp_status", "control_step", "lambda_switches", "saturated"):
        np.testing.assert_array_equal(getattr(b, name), getattr(a, name))
    assert (b.fallback_count, b.control_steps) == (a.fallback_count, a.control_steps)
    assert np.all(np.isfinite(b.control_us[b.control_step]))


def test_native_simulation_with_model_error_and_payload() -> None:
    from dq_taskspace.sim.arm import fault_models

    plant, crobot = fault_models(robot(), mass_error=0.8, payload=1.0)
    py_ctrl, nat = pair(crobot)
    a = Simulator(plant, py_ctrl).run(plant.q_home, np.zeros(plant.nv), 1.0)
    b = simulate(Simulator(plant, nat), nat, plant.q_home, np.zeros(plant.nv), 1.0)
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(b.qp_status, a.qp_status)


# ------------------------------------------------------------------------------------------
# the jobs' backend switch
# ------------------------------------------------------------------------------------------


def test_track_backends_agree() -> None:
    from dq_taskspace.jobs.track import TrackSpec, run_track, track_json

    runs = {  # the native step has no disturbance observer (see below)
        b: run_track(TrackSpec(duration=0.5, backend=b, observer=False), robot=robot(), swept=False)
        for b in ("native", "python")
    }
    a, b = runs["python"].log, runs["native"].log
    assert runs["native"].backend == "native" and runs["python"].backend == "python"
    assert track_json(runs["native"])["backend"] == "native"
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-7)
    np.testing.assert_array_equal(b.qp_status, a.qp_status)
    # the native default skips OSQP on these unconstrained steps; the Python path runs it
    assert np.all(b.qp_iterations == 0) and np.all(a.qp_iterations > 0)


def test_the_observer_and_the_joint_route_run_on_the_python_backend() -> None:
    """The native step implements neither the disturbance observer nor the posture reference
    of the joint route (issue 12): asked for explicitly it says so and runs Python; by default
    (track's observer on) it runs Python silently."""
    import warnings

    import dq_taskspace.native as native
    from dq_taskspace.jobs.track import TrackSpec, run_track

    with pytest.warns(native.NativeUnavailableWarning, match="disturbance observer"):
        res = run_track(TrackSpec(duration=0.02, backend="native"), robot=robot(), swept=False)
    assert res.backend == "python" and res.observer is not None
    with warnings.catch_warnings():
        warnings.simplefilter("error", native.NativeUnavailableWarning)
        res = run_track(TrackSpec(duration=0.02), robot=robot(), swept=False)
    assert res.backend == "python"
    assert run_track(TrackSpec(duration=0.02, observer=False), robot=robot(),
                     swept=False).backend == "native"  # fmt: skip


def test_missing_module_warns_and_uses_python(monkeypatch) -> None:
    import dq_taskspace.native as native
    from dq_taskspace.jobs.track import TrackSpec, run_track

    monkeypatch.setattr(native, "_load", lambda: (None, "the native module is not built (test)"))
    with pytest.warns(native.NativeUnavailableWarning, match="not built"):
        assert native.resolve_backend(None) == "python"
    with pytest.warns(native.NativeUnavailableWarning, match="not built"):
        res = run_track(TrackSpec(duration=0.05), robot=robot(), swept=False)
    assert res.backend == "python"
    with pytest.raises(native.InvalidInput, match="backend"):
        native.resolve_backend("fortran")


def test_compare_study_backends_give_the_same_runs() -> None:
    """The comparison study on the arm: native and Python runs agree to round-off (the
    trajectory figures; the timings are wall clock)."""
    import dataclasses

    from dq_taskspace.jobs.compare import run_study

    kw = {"seed": 3, "duration": 0.6, "workers": 1, "progress": False, "task_indices": [0, 1]}
    a = run_study("panda", backend="python", **kw)
    b = run_study("panda", backend="native", **kw)
    assert len(a.runs) == len(b.runs) > 0
    # timings are wall clock; the per-step QP diagnostics need the Python controller (None
    # on the native backend, jobs/compare.py)
    timing = {"qp_solve_us", "control_step_us", "active_bound_fraction", "accel_miss_50ms",
              "accel_miss"}  # fmt: skip
    for ra, rb in zip(a.runs, b.runs, strict=True):
        da, db = dataclasses.asdict(ra), dataclasses.asdict(rb)
        for k, va in da.items():
            if k in timing:
                continue
            vb = db[k]
            if isinstance(va, float):
                assert vb == pytest.approx(va, rel=1e-6, abs=1e-9), (k, va, vb)
            else:
                assert vb == va, (k, va, vb)
