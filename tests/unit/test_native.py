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
from dq_taskspace.robot.model import Robot, available_robots, load_robot
from dq_taskspace.sim.arm import Simulator
from dq_taskspace.trajectories.trajectory import make_trajectory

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


@pytest.mark.parametrize("kind", ["circle", "figure8"])
@pytest.mark.parametrize("tilt", [0.3, -1.2, 2.5, np.pi, -np.pi])
def test_tilted_references_match_python_to_round_off(kind: str, tilt: float) -> None:
    """The native reference of a tilted circle or figure eight (its tilt's half angles by the
    core's own sine and cosine, trajectory.cpp sincos_small) against the Python path's
    (``np.sin``, ``np.cos``), over two periods and the ramps: the pose to 2 ulp, the twist and
    its derivative to round-off of their size."""
    r = robot()
    x0 = r.state(r.q_home, np.zeros(r.nv)).x
    traj = make_trajectory(kind, x0, tilt=tilt, period=1.7)
    _, nat = pair(r, "dq", traj=traj)
    q, v = r.q_home, np.zeros(r.nv)
    for t in np.linspace(0.0, 6.0, 601):
        nat.step(float(t), q, v)
        got, want = nat.last_ref, traj(float(t))
        x = got.x_d if got.x_d @ want.x_d >= 0 else -got.x_d
        np.testing.assert_allclose(x, want.x_d, rtol=0, atol=4.5e-16)
        np.testing.assert_allclose(got.twist_d, want.twist_d, rtol=0, atol=1e-14)
        np.testing.assert_allclose(got.dtwist_d, want.dtwist_d, rtol=0, atol=1e-13)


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
# the disturbance observer and the joint route (issue 14: the default runs)
# ------------------------------------------------------------------------------------------


def observer_pair(r: Robot, traj=None, posture=None, **obs_opts):
    """A Python controller with a MomentumObserver and posture reference, and its native twin
    (each with an observer of its own, the same settings)."""
    from dq_taskspace.control.observer import MomentumObserver

    x0 = r.ee_pose(r.q_home)
    traj = make_trajectory("circle", x0) if traj is None else traj

    def build():
        return TaskSpaceController(r, make_law("dq", r.config.kp, r.config.kd), traj,
                                   TorqueQP(r), observer=MomentumObserver(r, **obs_opts),
                                   posture=posture)  # fmt: skip

    return build(), native_controller(build())


def compare_observers(py_ctrl, nat, ts, qs, vs) -> None:
    """``compare`` plus the observer: its raw state r and bounded estimate τ̂_ext after every
    step to 1e-9 N·m, and its counters."""
    for t, q, v in zip(ts, qs, vs, strict=True):
        compare(py_ctrl, nat, [t], [q], [v])
        mp, mn = py_ctrl.observer.memory(), nat.observer_memory()
        np.testing.assert_allclose(mn.r, mp.r, rtol=0, atol=TAU_TOL)
        np.testing.assert_allclose(mn.estimate, mp.estimate, rtol=0, atol=TAU_TOL)
        assert (mn.bounded_steps, mn.updates) == (mp.bounded_steps, mp.updates)
        assert mn.max_ratio_seen == pytest.approx(mp.max_ratio_seen, rel=1e-9, abs=1e-15)
    nat.sync_observer()
    sp, sn = py_ctrl.observer.stats(), nat.observer.stats()
    np.testing.assert_allclose(sn.final_estimate_nm, sp.final_estimate_nm, rtol=0, atol=TAU_TOL)
    assert sn.updates == sp.updates == len(ts) - 1


@pytest.mark.parametrize("max_ratio", [None, 0.02])
def test_observer_step_matches_python(max_ratio) -> None:
    """The states of a Python closed-loop run on a plant the model gets wrong (0.8 × the
    masses, a 1 kg payload), stepped by both with an observer: the same torques and the same
    estimate at every step to 1e-9 N·m; with ``max_ratio`` 0.02 the bound clips (counted)."""
    from dq_taskspace.control.observer import MomentumObserver
    from dq_taskspace.sim.arm import fault_models

    plant, crobot = fault_models(robot(), mass_error=0.8, payload=1.0)
    opts = {} if max_ratio is None else {"max_ratio": max_ratio}
    traj = make_trajectory("circle", crobot.ee_pose(crobot.q_home))
    run_ctrl = TaskSpaceController(crobot, make_law("dq", crobot.config.kp, crobot.config.kd),
                                   traj, TorqueQP(crobot),
                                   observer=MomentumObserver(crobot, **opts))  # fmt: skip
    log = Simulator(plant, run_ctrl).run(crobot.q_home, np.zeros(crobot.nv), 0.6)
    py_ctrl, nat = observer_pair(crobot, traj, **opts)
    compare_observers(py_ctrl, nat, log.t[:-1], log.q[:-1], log.v[:-1])
    st = py_ctrl.observer.stats()
    assert max(abs(e) for e in st.final_estimate_nm) > 1.0
    assert (st.bounded_steps > 0) == (max_ratio is not None)


def test_observer_on_hard_random_states_matches_python() -> None:
    """Random states far from any run (the estimate jumps and is bounded, non-finite steps
    leave it as is): the same estimate to 1e-9 N·m at every step; the torques as ``compare``
    allows on such states."""
    r = robot()
    py_ctrl, nat = observer_pair(r, max_ratio=0.5)
    rng = np.random.default_rng(11)
    n = 120
    qs = np.array([r.random_configuration(rng, margin=0.05) for _ in range(n)])
    vs = rng.normal(scale=0.5, size=(n, r.nv))
    for k, (q, v) in enumerate(zip(qs, vs, strict=True)):
        py_ctrl(k * 1e-3, r.state(q, v))
        nat.step(k * 1e-3, q, v)
        mp, mn = py_ctrl.observer.memory(), nat.observer_memory()
        np.testing.assert_allclose(mn.r, mp.r, rtol=0, atol=TAU_TOL * (1 + np.abs(mp.r).max()))
        np.testing.assert_allclose(mn.estimate, mp.estimate, rtol=0,
                                   atol=TAU_TOL * (1 + np.abs(mp.estimate).max()))  # fmt: skip
        np.testing.assert_allclose(mn.tau, mp.tau, rtol=0, atol=OSQP_TOL * r.tau_limit.max())
    assert mn.bounded_steps == mp.bounded_steps > 0 and mn.updates == mp.updates == n - 1


@pytest.fixture(scope="module")
def paths():
    """Joint paths of the Panda: a long one (cruise phase), a short one slowed to a minimum
    duration (no cruise), and one that does not move (away from home)."""
    from dq_taskspace.trajectories.joint_route import JointPath

    r = robot()
    q1 = r.q_home + np.array([1.2, 0.3, -0.5, 0.4, 0.8, -0.3, 1.0])
    q2 = r.q_home + np.array([0.02, -0.01, 0.0, 0.01, 0.0, 0.0, 0.03])
    return {
        "cruise": JointPath(r, r.q_home, q1, min_duration=0.5),
        "short": JointPath(r, r.q_home, q2, min_duration=0.4),
        "still": JointPath(r, q1, q1),
    }


@pytest.mark.parametrize("name", ["cruise", "short", "still"])
def test_joint_route_reference_and_posture_match_python(paths, name: str) -> None:
    """The joint route natively: its reference (the forward kinematics of the path, the sign
    kept by the path's table) equals ``JointPath.__call__`` to 1e-12 at control times before,
    along and after the path, and with the path's posture as the QP's posture reference the
    torques match to 1e-9 N·m, while differing from those toward home (the posture term is
    live)."""
    r = robot()
    path = paths[name]
    T = path.duration
    assert (T == 0.0) == (name == "still")
    ts = np.concatenate([[-0.01, 0.0], np.linspace(0.0, max(T, 0.1) * 1.1, 200)[1:]])
    py_ctrl, nat = pair(r, traj=path, posture=path.posture)
    home_ctrl, _ = pair(r, traj=path)
    q, v = r.q_home.copy(), np.zeros(r.nv)
    diff = 0.0
    for t in ts:
        qt, vt, _ = path.posture(max(float(t), 0.0))
        q, v = qt + 1e-3 * np.sin(7 * t + np.arange(r.nv)), vt + 1e-2 * np.cos(5 * t)
        compare(py_ctrl, nat, [t], [q], [v])
        ref, nref = path(float(t)), nat.last_ref
        for a, b in ((nref.x_d, ref.x_d), (nref.twist_d, ref.twist_d),
                     (nref.dtwist_d, ref.dtwist_d)):  # fmt: skip
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
        diff = max(diff, float(np.abs(home_ctrl(float(t), r.state(q, v)) - nat._tau).max()))
    assert diff > 1e-3, diff  # N·m: the posture reference moves the torques


def test_retargeted_loops_keep_the_observer_on_both_backends() -> None:
    """A loop run, retargeted to a joint route and run again (as ``soak`` does): the
    observer's estimate carries over the same way on both backends (the Python observer holds
    the native memory after each run): the same joint positions to 1e-9 rad and the same
    final estimate to 1e-7 N·m."""
    from dq_taskspace.jobs.loop import Faults, LoopSpec, ReferenceSpec, build_loop

    target = (0.45, 0.2, 0.45, 0.0, 1.0, 0.0, 0.0)
    out = {}
    for b in ("native", "python"):
        spec = LoopSpec(backend=b, observer=True, faults=Faults(mass_error=0.8, payload=1.0),
                        reference=ReferenceSpec(kind="pose", target=target, ramp=0.3))  # fmt: skip
        loop = build_loop(spec, robot=robot())
        a = loop.run(0.3)
        after_first = loop.observer.stats()
        loop = loop.route_to(a.q[-1], robot().ee_pose(robot().q_home), ramp=0.3, route="joint")
        c = loop.run(0.3, a.q[-1], a.v[-1])
        out[b] = (loop.backend, a, c, after_first, loop.observer.stats())
    (bn, an, cn, fn, sn), (bp, ap, cp, fp, sp) = out["native"], out["python"]
    assert (bn, bp) == ("native", "python")
    for x, y in ((an, ap), (cn, cp)):
        np.testing.assert_allclose(x.q, y.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fn.final_estimate_nm, fp.final_estimate_nm, rtol=0, atol=1e-7)
    np.testing.assert_allclose(sn.final_estimate_nm, sp.final_estimate_nm, rtol=0, atol=1e-7)
    assert sn.updates == sp.updates == fp.updates + 300  # the second run continued the first
    assert max(abs(e) for e in fp.final_estimate_nm) > 1.0


def test_observer_through_the_python_loop_with_the_native_step() -> None:
    """With measurement noise the loop runs in Python and calls the native step; the observer
    runs natively and its memory reaches the Python observer after the run (Loop.run): the
    same run and the same estimate as the Python backend (q to 1e-9 rad, estimate 1e-7 N·m)."""
    from dataclasses import replace

    from dq_taskspace.jobs.track import TrackSpec, run_track

    spec = TrackSpec(duration=0.3, noise_v=1e-3, seed=2, mass_error=0.8, payload=1.0)
    runs = {b: run_track(replace(spec, backend=b), robot=robot(), swept=False)
            for b in ("native", "python")}  # fmt: skip
    a, b = runs["python"], runs["native"]
    assert (a.backend, b.backend) == ("python", "native")
    np.testing.assert_allclose(b.log.q, a.log.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.observer.final_estimate_nm, a.observer.final_estimate_nm,
                               rtol=0, atol=1e-7)  # fmt: skip
    assert b.observer.updates == a.observer.updates == 299
    assert max(abs(e) for e in a.observer.final_estimate_nm) > 1.0


def test_soak_backends_agree() -> None:
    """``soak`` (observer on, routes chosen per target, the loop retargeted from target to
    target) runs natively by default and gives the Python path's run: the same routes and
    counts, the extremes to 1e-9 (relative)."""
    from dataclasses import replace

    from dq_taskspace.jobs.soak import SoakSpec, run_soak, soak_json

    spec = SoakSpec(minutes=0.05, hold=1.0, ramp=0.5, seed=5, warmup_targets=0)
    res = {b: run_soak(replace(spec, backend=b)) for b in ("python", None)}
    a, b = res["python"], res[None]
    assert (a.backend, b.backend) == ("python", "native")
    assert soak_json(b)["backend"] == "native" and b.passed and a.passed
    assert b.routes == a.routes and sum(a.routes.values()) == a.targets == 3
    assert (b.steps, b.reached, b.qp_fallbacks) == (a.steps, a.reached, a.qp_fallbacks)
    for name in ("max_speed_ratio", "max_final_speed", "max_torque_ratio",
                 "worst_final_position_error_m"):  # fmt: skip
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-9, abs=1e-12), name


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
    """``track`` as it runs by default (the disturbance observer on), on a plant the model gets
    wrong (0.8 × the masses, a 1 kg payload: the estimate is tens of N·m): both backends give
    the same run, the joint positions to 1e-9 rad, the torques to 1e-7 N·m and the observer's
    final estimate to 1e-7 N·m."""
    from dataclasses import replace

    from dq_taskspace.jobs.track import TrackSpec, run_track, track_json

    spec = TrackSpec(duration=0.5, mass_error=0.8, payload=1.0)
    runs = {
        b: run_track(replace(spec, backend=b), robot=robot(), swept=False)
        for b in ("native", "python")
    }
    a, b = runs["python"].log, runs["native"].log
    assert runs["native"].backend == "native" and runs["python"].backend == "python"
    assert track_json(runs["native"])["backend"] == "native"
    assert track_json(runs["native"])["observer"] is True
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-7)
    # the same statuses, but where a torque-rate row sits on its bound to round-off: the native
    # closed form finds it met ("solved"), the Python path's refinement active (the same torque)
    tie = {("solved", "solved_refined")}
    diff = [(x, y) for x, y in zip(b.qp_status, a.qp_status, strict=True) if x != y]
    assert set(diff) <= tie and len(diff) <= 2, diff
    oa, ob = runs["python"].observer, runs["native"].observer
    assert max(abs(e) for e in oa.final_estimate_nm) > 1.0  # the observer has work to do
    np.testing.assert_allclose(ob.final_estimate_nm, oa.final_estimate_nm, rtol=0, atol=1e-7)
    assert (ob.updates, ob.bounded_steps) == (oa.updates, oa.bounded_steps) == (499, 0)
    assert ob.estimate_max_ratio == pytest.approx(oa.estimate_max_ratio, rel=1e-9)
    # the native default skips OSQP on these unconstrained steps; the Python path runs it
    assert np.all(b.qp_iterations == 0) and np.all(a.qp_iterations > 0)


@pytest.mark.filterwarnings("ignore:the joint route takes")
def test_the_observer_and_the_joint_route_run_natively_by_default() -> None:
    """track's defaults (observer on) and a joint route run on the native backend without a
    warning; a posture reference that is not a JointPath's is named and refused."""
    import warnings

    import dq_taskspace.native as native
    from dq_taskspace.jobs.track import TrackSpec, run_track

    with warnings.catch_warnings():
        warnings.simplefilter("error", native.NativeUnavailableWarning)
        res = run_track(TrackSpec(duration=0.02), robot=robot(), swept=False)
        assert res.backend == "native" and res.observer is not None
        res = run_track(TrackSpec(duration=0.02, trajectory="pose", route="joint",
                                  target=(0.45, 0.2, 0.45, 0.0, 1.0, 0.0, 0.0)),
                        robot=robot(), swept=False)  # fmt: skip
        assert res.backend == "native" and res.route == "joint"
    r = robot()
    ctrl = TaskSpaceController(r, make_law("dq", r.config.kp, r.config.kd),
                               make_trajectory("circle", r.ee_pose(r.q_home)), TorqueQP(r),
                               posture=lambda t: (r.q_home, None, None))  # fmt: skip
    with pytest.raises(NativeUnsupported, match="posture reference is a JointPath"):
        native_controller(ctrl)


def test_missing_module_warns_and_uses_python(monkeypatch) -> None:
    import dq_taskspace.native as native
    from dq_taskspace.jobs.track import TrackSpec, run_track

    monkeypatch.setattr(
        native.loader, "load_core", lambda: (None, "the native module is not built (test)")
    )
    with pytest.warns(native.NativeUnavailableWarning, match="not built"):
        assert native.resolve_backend(None) == "python"
    with pytest.warns(native.NativeUnavailableWarning, match="not built"):
        res = run_track(TrackSpec(duration=0.05), robot=robot(), swept=False)
    assert res.backend == "python"
    with pytest.raises(native.InvalidInput, match="backend"):
        native.resolve_backend("fortran")


def test_compare_study_backends_give_the_same_runs() -> None:
    """The comparison study on the arm: native and Python runs agree to round-off (the
    trajectory figures, and the per-step probe's active-bound fraction and acceleration miss,
    which the native closed loop records per control step; the timings are wall
    clock)."""
    import dataclasses

    from dq_taskspace.studies.compare.runner import run_study

    kw = {"seed": 3, "duration": 0.6, "workers": 1, "progress": False, "task_indices": [0, 1]}
    a = run_study("panda", backend="python", **kw)
    b = run_study("panda", backend="native", **kw)
    assert len(a.runs) == len(b.runs) > 0
    timing = {"qp_solve_us", "control_step_us"}  # wall clock
    assert all(r.active_bound_fraction is not None and r.accel_miss is not None for r in b.runs)
    assert any(r.active_bound_fraction > 0 for r in a.runs)  # the limits bind at these gains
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


RIGID_TOL = 1e-11  # the same Crouch–Grossman step; the laws' sums in another order


def _rigid_references():
    from dq_taskspace.sim.rigid_body import paper_line_reference

    circle = make_trajectory("circle", np.array([1.0, 0, 0, 0, 0, 0.2, 0, 0.1]), radius=0.1)
    return {"target": None, "line": paper_line_reference(), "circle": circle}


@pytest.mark.parametrize("law", ["dq", "se3", "geodesic", "decoupled"])
@pytest.mark.parametrize("ref", ["target", "line", "circle"])
def test_rigid_body_native_matches_python(law: str, ref: str) -> None:
    """The compiled rigid-body loop (``native/src/sim/rigid_body.cpp`` ``rigid_simulate``) against
    ``sim/rigid_body.simulate``: every recorded sample to ``RIGID_TOL`` and the same λ
    switches, from the paper's Fig. 1 start (a large error: the dq law's λ starts at −1) with
    a spinning initial twist, regulating to a pose or tracking a line or a circle."""
    from dq_taskspace.sim.rigid_body import paper_fig1_start
    from dq_taskspace.sim.rigid_body import simulate as rigid

    x0 = paper_fig1_start()[1]
    target = np.array([0.0, 0.0, 0.0, 1.0, 0.1, 0.0, 0.0, 0.0]) if ref == "target" else None
    kw = {"duration": 2.0, "dt": 1e-3, "target": target, "reference": _rigid_references()[ref],
          "twist0": np.array([0.5, -1.0, 2.0, 0.1, 0.0, -0.3])}  # fmt: skip
    a = rigid(make_law(law, [2.0, 1.5, 1.0, 3.0, 2.5, 2.0], 1.2), x0, **kw)
    b = rigid(make_law(law, [2.0, 1.5, 1.0, 3.0, 2.5, 2.0], 1.2), x0, **kw, backend="native")
    assert a.lambda_switches == b.lambda_switches
    for f in ("t", "x", "twist", "accel", "x_ref", "error", "log_error_norm"):
        np.testing.assert_allclose(getattr(b, f), getattr(a, f), rtol=0, atol=RIGID_TOL, err_msg=f)


def test_rigid_body_native_counts_lambda_switches() -> None:
    """A run in which the dq law's λ flips (a half-turn error with a spin through it): the
    native loop counts the same flips."""
    from dq_taskspace.sim.rigid_body import simulate as rigid

    x0 = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    kw = {"duration": 3.0, "twist0": np.array([6.0, 0.0, 0.0, 0.0, 0.0, 0.0])}
    a = rigid(make_law("dq", 1.0, 0.2), x0, **kw)
    b = rigid(make_law("dq", 1.0, 0.2), x0, **kw, backend="native")
    assert a.lambda_switches >= 1
    assert b.lambda_switches == a.lambda_switches
    np.testing.assert_allclose(b.x, a.x, rtol=0, atol=RIGID_TOL)


def test_rigid_body_native_refuses_what_it_does_not_run() -> None:
    from dq_taskspace.errors import InvalidInput
    from dq_taskspace.sim.rigid_body import IDENTITY
    from dq_taskspace.sim.rigid_body import simulate as rigid

    law = make_law("dq", 1.0, 1.0)
    for kw in ({"scheme": "cg3"}, {"planar": True}, {"record_every": 2},
               {"accel": lambda t, x, w: np.zeros(6)}):  # fmt: skip
        with pytest.raises(NativeUnsupported, match="native rigid body"):
            rigid(law, IDENTITY, duration=0.01, backend="native", **kw)
    with pytest.raises(InvalidInput, match="backend"):
        rigid(law, IDENTITY, duration=0.01, backend="fortran")


@pytest.mark.parametrize("law", ["dq", "se3", "geodesic", "decoupled"])
def test_rigid_body_native_reports_a_state_that_left_the_finite_numbers(law: str) -> None:
    from dq_taskspace.errors import SimulationError
    from dq_taskspace.sim.rigid_body import IDENTITY
    from dq_taskspace.sim.rigid_body import simulate as rigid

    # a target 1.6e308 m away: the law's demand overflows at the first step on both backends
    kw = {"duration": 1.0, "target": np.array([1.0, 0, 0, 0, 0, 8e307, 0, 0])}
    with pytest.raises(SimulationError) as a, np.errstate(over="ignore", invalid="ignore"):
        rigid(make_law(law, 1.0, 1.0), IDENTITY, **kw)
    with pytest.raises(SimulationError) as b:
        rigid(make_law(law, 1.0, 1.0), IDENTITY, **kw, backend="native")
    assert str(a.value) == str(b.value)


def test_compare_rigid_study_backends_give_the_same_runs() -> None:
    """The comparison study on the free rigid body, regulation and tracking: native and
    Python runs give the same records (every figure to 1e-9 relative)."""
    import dataclasses

    from dq_taskspace.studies.compare.cases import TrackingDesign
    from dq_taskspace.studies.compare.runner import run_study

    track = TrackingDesign(starts=1, periods_s=(2.0,))
    for kw in ({"duration": 1.0, "task_indices": [0, 1]},
               {"tracking": track, "task_indices": [0]}):  # fmt: skip
        common = {"seed": 5, "workers": 1, "progress": False, "rigid": True, **kw}
        a = run_study("panda", backend="python", **common)
        b = run_study("panda", backend="native", **common)
        assert b.backend == "native" and a.backend == "python"
        assert len(a.runs) == len(b.runs) > 0
        for ra, rb in zip(a.runs, b.runs, strict=True):
            da, db = dataclasses.asdict(ra), dataclasses.asdict(rb)
            for k, va in da.items():
                vb = db[k]
                if isinstance(va, float):
                    assert vb == pytest.approx(va, rel=1e-9, abs=1e-12), (k, va, vb)
                else:
                    assert vb == va, (k, va, vb)


@pytest.mark.parametrize(("control_every", "log_every"), [(1, 1), (3, 7)])
def test_native_probe_matches_the_python_probe(control_every: int, log_every: int) -> None:
    """The study's per-step probe recorded inside the compiled loop (``StepProbe``,
    :meth:`NativeController.probe`) against the Python probe wrapped around the Python
    controller on the same run: the same control steps and times, the same active flags, |a*|
    and |J q̈ + J̇ q̇ − a*| to round-off; a step toward a far pose, so the limits bind. Off by
    default, and cleared by a step called from Python."""
    from dq_taskspace.studies.compare.probe import StepProbe

    r = robot()
    x0 = r.state(r.q_home, np.zeros(r.nv)).x
    far = np.asarray(make_trajectory("circle", x0, radius=0.25)(1.2).x_d)
    traj = make_trajectory("pose", x0, target=far, ramp=0.0)
    py_ctrl, nat = pair(r, law="se3", traj=traj)
    steps = round(0.6 / 1e-3)
    probe = StepProbe(py_ctrl, steps + 1)
    kw = {"control_period": control_every * 1e-3, "log_every": log_every}
    a = Simulator(r, probe, **kw).run(r.q_home, np.zeros(r.nv), 0.6)
    simulate(Simulator(r, nat, **kw), nat, r.q_home, np.zeros(r.nv), 0.6)
    assert nat.probe().t.size == 0  # not asked for
    nat.reset()
    nat.record_probe()
    b = simulate(Simulator(r, nat, **kw), nat, r.q_home, np.zeros(r.nv), 0.6)
    log = nat.probe()
    assert log.t.size == probe.k == a.control_steps == b.control_steps
    np.testing.assert_array_equal(log.t, probe.t[: probe.k])
    np.testing.assert_array_equal(log.active, probe.active[: probe.k])
    assert log.active.any() and not log.active.all()
    np.testing.assert_allclose(log.demand, probe.demand[: probe.k], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(log.miss, probe.miss[: probe.k], rtol=1e-9, atol=1e-9)
    nat.step(0.0, r.q_home, np.zeros(r.nv))
    assert nat.probe().t.size == 0  # a Python-called step clears it


def test_rigid_simulate_checks_its_inputs() -> None:
    """``native.rigid_simulate`` is public: it refuses what the Python loop would, naming the
    value; ``simulate`` refuses a reference that is not callable on both backends."""
    from dq_taskspace.errors import InvalidInput, InvalidPose
    from dq_taskspace.native import rigid_simulate
    from dq_taskspace.sim.rigid_body import IDENTITY
    from dq_taskspace.sim.rigid_body import simulate as rigid

    law = make_law("dq", 1.0, 1.0)
    z = np.zeros(6)
    bad = [
        ({"x0": [3.0, 0, 0, 0, 0, 0, 0, 0]}, InvalidPose, "x0"),
        ({"twist0": np.full(6, 1e6)}, InvalidInput, "twist0"),
        ({"dt": -1.0}, InvalidInput, "dt"),
        ({"n_steps": 2.5}, InvalidInput, "n_steps"),
        ({"reference": np.array([2.0, 0, 0, 0, 0, 0.3, 0, 0])}, InvalidPose, "target"),
    ]
    for change, err, name in bad:
        kw = {"x0": IDENTITY, "twist0": z, "n_steps": 3, "dt": 1e-3, "reference": IDENTITY,
              **change}  # fmt: skip
        with pytest.raises(err) as ei:
            rigid_simulate(law, **kw)
        assert ei.value.name == name, (change, ei.value)
    for backend in ("python", "native"):
        with pytest.raises(InvalidInput, match="reference: expected a callable"):
            rigid(law, IDENTITY, duration=0.01, reference=IDENTITY, backend=backend)
    with pytest.raises(InvalidInput, match="needs a law"):
        rigid(None, IDENTITY, duration=0.01, backend="native")
