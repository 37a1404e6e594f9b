"""Fault injection, singularities and infeasibility on the Panda (issue 8, items 3 and 4).

Every run goes through :func:`dq_taskspace.jobs.track.run_track` with the fault fields of
:class:`~dq_taskspace.jobs.track.TrackSpec` (the flags of ``dq-taskspace track``). The task is a
short circle (radius 0.1 m, period 2 s, 0.5 s ramp, 2 s simulated) or a pose target.

What every run must show ("safe"): every logged q, v, τ and pose finite; 0 torque-limit
violations (``|τ_i| <= τ_max,i (1 + 1e-9)``, τ_max of the plant, i.e. scaled by
``torque_scale``); ``|v_i| <= v_max,i (1 + 1e-3)``. For each fault the metrics must report the
degradation: an error above the fault-free run's, below the bound stated in ``BOUNDS``
(measured values are in docs/reliability.md).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from dq_taskspace.control.controller import TaskSpaceController
from dq_taskspace.jobs.track import TrackSpec, WorkspaceWarning, run_track, track_json
from dq_taskspace.laws import make_law
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.sim.arm import Simulator, fault_models
from dq_taskspace.trajectories.trajectory import make_trajectory

# the PD alone (no disturbance observer): the faults' own degradation; the observer's effect
# on the model-error faults is tested below (OBSERVER_BOUNDS)
CIRCLE = {"trajectory": "circle", "radius": 0.1, "period": 2.0, "ramp": 0.5, "duration": 2.0,
          "observer": False}  # fmt: skip

#: fault -> (TrackSpec fields, bound on the max position error [m], bound on the max
#: orientation error [rad]). Measured (2 s circle): nominal 0.35 mm / 0.0011 rad;
#: noise_q 0.36 mm; noise_v 0.35 mm (rms 0.120 vs 0.092 mm); mass 0.8: 95 mm; mass 1.2:
#: 17.5 mm; payload 2 kg: 55 mm / 0.20 rad; delay 5 steps: 2.0 mm; torque_scale 0.3: 0.35 mm.
BOUNDS: dict[str, tuple[dict, float, float]] = {
    "noise_q=1e-3": ({"noise_q": 1e-3}, 2e-3, 0.01),
    "noise_v=1e-2": ({"noise_v": 1e-2}, 2e-3, 0.01),
    "mass_error=0.8": ({"mass_error": 0.8}, 0.15, 0.1),
    "mass_error=1.2": ({"mass_error": 1.2}, 0.03, 0.05),
    "payload=2": ({"payload": 2.0}, 0.08, 0.3),
    "delay=5": ({"delay": 5}, 5e-3, 0.02),
    "torque_scale=0.3": ({"torque_scale": 0.3}, 2e-3, 0.01),
}


@pytest.fixture(scope="module")
def nominal(panda):
    return run_track(TrackSpec(**CIRCLE), robot=panda, swept=False)


@pytest.fixture(scope="module")
def fault_runs(panda):
    """fault name -> result, run once per module (each run costs a few seconds)."""
    cache: dict[str, object] = {}

    def get(fault: str):
        if fault not in cache:
            cache[fault] = _run(panda, **BOUNDS[fault][0])[0]
        return cache[fault]

    return get


def _run(panda, **fields):
    spec = TrackSpec(**{**CIRCLE, **fields})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = run_track(spec, robot=panda, swept=False)
    return res, [w for w in caught if issubclass(w.category, WorkspaceWarning)]


def _assert_safe(res) -> None:
    log, plant = res.log, res.robot
    for name in ("q", "v", "tau", "x", "pos_err", "rot_err"):
        assert np.all(np.isfinite(getattr(log, name))), name
    assert res.metrics.torque_limit_violations == 0
    assert np.all(np.abs(log.tau) <= plant.tau_limit * (1 + 1e-9))
    assert np.all(np.abs(log.v) <= plant.v_limit * (1 + 1e-3))
    assert res.metrics.qp_failures == log.fallback_count


def _joint_limit_margin(res) -> float:
    """Smallest distance to a joint position limit over the run [rad] (< 0: violated)."""
    r = res.robot
    return float(min(np.min(res.log.q - r.q_lower), np.min(r.q_upper - res.log.q)))


#: the model-error faults with the disturbance observer (on by default): the steady error
#: (last half) stays below these on this circle [m, rad]. Measured (2 s circle): see README.
OBSERVER_BOUNDS: dict[str, tuple[dict, float, float]] = {
    "mass_error=0.8": ({"mass_error": 0.8}, 1e-3, 0.01),
    "mass_error=1.2": ({"mass_error": 1.2}, 1e-3, 0.01),
    "payload=2": ({"payload": 2.0}, 1e-3, 0.01),
}


@pytest.mark.slow
@pytest.mark.parametrize("fault", list(OBSERVER_BOUNDS))
def test_the_observer_removes_the_steady_error_of_a_model_error(panda, fault_runs, fault):
    fields, pos_bound, rot_bound = OBSERVER_BOUNDS[fault]
    res, _ = _run(panda, **{**fields, "observer": True})
    _assert_safe(res)
    m, m0 = res.metrics, fault_runs(fault).metrics
    assert m.position_error_m.steady_max < pos_bound
    assert m.orientation_error_rad.steady_max < rot_bound
    assert m.position_error_m.steady_max < 0.1 * m0.position_error_m.steady_max
    assert res.observer is not None and res.observer.bounded_steps == 0
    assert track_json(res)["observer"] is True
    assert _joint_limit_margin(res) > 0.0


def test_fault_free_run_is_the_reference(nominal) -> None:
    _assert_safe(nominal)
    assert nominal.metrics.position_error_m.max < 1e-3  # measured 0.35 mm
    assert nominal.metrics.qp_failures == 0
    assert _joint_limit_margin(nominal) > 0.1


@pytest.mark.parametrize("fault", list(BOUNDS))
def test_each_fault_stays_bounded_and_reports_its_degradation(
    panda, nominal, fault_runs, fault
) -> None:
    fields, pos_bound, rot_bound = BOUNDS[fault]
    res = fault_runs(fault)
    _assert_safe(res)
    m, m0 = res.metrics, nominal.metrics
    assert m.position_error_m.max < pos_bound
    assert m.orientation_error_rad.max < rot_bound
    if fault.startswith("torque_scale"):
        # same task, same errors; the torques sit closer to the (scaled) limits
        assert np.all(res.robot.tau_limit == pytest.approx(0.3 * panda.tau_limit))
        assert m.torque_ratio_max > 2.0 * m0.torque_ratio_max
        assert m.torque_ratio_max <= 1.0
    else:
        # the degradation shows in the figures (rms: the noise may not raise the max)
        assert m.position_error_m.rms > m0.position_error_m.rms
    key = next(iter(fields))
    assert track_json(res)["faults"][key] == fields[key]


@pytest.mark.parametrize("fault", list(BOUNDS))
def test_faults_keep_the_joint_position_limits(fault_runs, fault) -> None:
    """Regression: with mass_error=0.8 joint 2 used to pass its lower limit by 0.43 rad (the
    null space sagging under the under-compensated gravity); fixed in qp.py by the position
    margin of the limit-keeping bounds (commit 221270d)."""
    res = fault_runs(fault)
    assert _joint_limit_margin(res) > 0.0


# ---------------------------------------------------------------------------------------------
# singularities and infeasibility
# ---------------------------------------------------------------------------------------------

FAR_X = (1.5, 0.0, 0.3, 0.0, 1.0, 0.0, 0.0)  # 1.5 m along base x: the Panda reaches ~1.2 m


@pytest.mark.slow
@pytest.mark.parametrize(
    "target",
    [FAR_X, (0.0, 0.0, 2.0, 0.0, 1.0, 0.0, 0.0)],
    ids=["stretched-along-x", "straight-up"],
)
def test_unreachable_target_is_warned_and_the_arm_stays_within_limits(panda, target) -> None:
    res, caught = _run(panda, trajectory="pose", target=target, duration=3.0, ramp=1.0)
    _assert_safe(res)
    assert caught and "beyond its reach" in str(caught[0].message)
    assert res.warnings and "beyond its reach" in res.warnings[0]
    assert _joint_limit_margin(res) > 0.0
    # the metrics report it: the arm stops short by more than 0.3 m
    assert res.metrics.position_error_m.final > 0.3


@pytest.mark.slow
def test_unreachable_target_the_arm_comes_to_rest(panda) -> None:
    """Regression: the stretched arm used to thrash at up to 2 rad/s for the whole run
    (measured 1.3-2.1 rad/s over the last second); fixed by the robot owner's reference
    governor (e8e1fbe). Bound: every joint below 0.2 rad/s over the last second."""
    res, _ = _run(panda, trajectory="pose", target=FAR_X, duration=3.0, ramp=1.0)
    last = res.log.t >= res.log.t[-1] - 1.0
    assert np.max(np.abs(res.log.v[last])) < 0.2


@pytest.mark.slow
def test_near_singular_wrist_and_elbow_start(panda) -> None:
    """Joint 6 at 0.02 rad (joints 5 and 7 almost aligned) and the elbow almost stretched
    (joint 4 at -0.1 rad, its limit is -0.07): the circle runs safely and the QP keeps the
    joints inside their limits; the elbow limit costs accuracy (measured max 133 mm, final
    40 mm), which the metrics report."""
    q0 = panda.q_home.copy()
    q0[5] = 0.02
    q0[3] = -0.1
    res, _ = _run(panda, q0=tuple(q0))
    _assert_safe(res)
    assert _joint_limit_margin(res) > -1e-6
    assert 0.01 < res.metrics.position_error_m.max < 0.2


def _sim_tiny_torque(panda, scale: float, duration: float):
    """The plant and controller of ``torque_scale=scale`` built directly (run_track may
    refuse such a run), circle task."""
    plant, ctrl_robot = fault_models(panda, torque_scale=scale)
    x0 = panda.state(panda.q_home, np.zeros(panda.nv)).x
    traj = make_trajectory("circle", x0, radius=0.1, period=2.0, ramp=0.5)
    law = make_law("dq", panda.config.kp, panda.config.kd)
    ctrl = TaskSpaceController(ctrl_robot, law, traj, TorqueQP(ctrl_robot))
    return plant, Simulator(plant, ctrl).run(panda.q_home, None, duration)


@pytest.mark.slow
def test_torque_limits_below_gravity_fall_back_without_nan_or_violation(panda) -> None:
    """torque_scale 0.05: joint 4 needs 22 N·m against gravity at home, its limit becomes
    4.35 N·m. The QP is infeasible; every such step falls back to the safe torque and is
    counted; the torque limits still hold and nothing is NaN."""
    plant, log = _sim_tiny_torque(panda, 0.05, 1.0)
    assert np.all(np.isfinite(log.q)) and np.all(np.isfinite(log.tau))
    assert np.all(np.abs(log.tau) <= plant.tau_limit * (1 + 1e-9))
    assert log.fallback_count > 100
    assert int(np.count_nonzero(log.qp_fallback & log.control_step)) == log.fallback_count
    assert all(s.startswith("fallback:") for s in log.qp_status[log.qp_fallback])


def test_torque_limits_below_gravity_are_refused_up_front(panda) -> None:
    """Regression: run_track used to start such a run; the arm then fell through its joint
    limits at up to 11x v_max (measured). Fixed by the lead in 7f2ebb3 (check_holdable)."""
    from dq_taskspace.errors import InvalidInput

    with pytest.raises(InvalidInput, match="torque_scale"):
        run_track(TrackSpec(**{**CIRCLE, "torque_scale": 0.05}), robot=panda, swept=False)


def test_safe_torque_does_not_push_past_the_velocity_limit(panda) -> None:
    """States with one joint at its velocity limit (others up to half of theirs) in which the
    braking torque h - M·10·v is within the torque limits: the fallback's model prediction
    v + dt·q̈ must stay within v_max (no velocity overshoot is needed there)."""
    qp = TorqueQP(panda)
    rng = np.random.default_rng(0)
    worst, checked = 0.0, 0
    for _ in range(300):
        q = panda.random_configuration(rng, 0.2)
        v = rng.uniform(-0.5, 0.5, panda.nv) * panda.v_limit
        j = rng.integers(panda.nv)
        v[j] = rng.choice([-1.0, 1.0]) * panda.v_limit[j]
        s = panda.state(q, v)
        if np.any(np.abs(s.h - s.M @ (10.0 * v)) > panda.tau_limit):
            continue
        res = qp.solve(s, np.full(6, np.nan))  # a non-finite demand forces the fallback
        assert res.fallback
        checked += 1
        worst = max(worst, float(np.max(np.abs(v + 1e-3 * res.qdd) / panda.v_limit)))
    assert checked > 100
    assert worst <= 1.0 + 1e-9
