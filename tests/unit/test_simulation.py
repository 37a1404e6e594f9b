"""Closed-loop simulator (issue 3): gravity compensation holds still, joint limits hold when the
task pulls past them, tracking on every robot, zero-order hold, fault hooks, bad input."""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest

from dq_taskspace import InvalidInput, SimulationError
from dq_taskspace.control.base import Controller
from dq_taskspace.control.controller import GravityCompensation, TaskSpaceController
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.laws import make_law
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.robot.model import Robot, available_robots, load_robot
from dq_taskspace.sim.arm import SimLog, Simulator, fault_models
from dq_taskspace.trajectories.trajectory import make_trajectory

ROBOTS = available_robots()


@functools.cache
def robot(name: str) -> Robot:
    return load_robot(name)


def controller(r: Robot, traj, law: str = "dq", qp_robot: Robot | None = None, **qp_kw):
    c_robot = qp_robot or r
    return TaskSpaceController(
        c_robot,
        make_law(law, r.config.kp, r.config.kd),
        traj,
        TorqueQP(c_robot, **qp_kw),
    )


def rot_z(angle: float) -> np.ndarray:
    return np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])


def assert_sane(log: SimLog, r: Robot) -> None:
    for a in (log.q, log.v, log.tau, log.x):
        assert np.all(np.isfinite(a))
    assert np.all(np.abs(log.tau) <= r.tau_limit * (1 + 1e-12))
    assert np.all(log.q <= r.q_upper + 1e-12) and np.all(log.q >= r.q_lower - 1e-12)


@pytest.mark.parametrize("name", ROBOTS)
def test_gravity_compensation_holds_the_arm_still(name: str) -> None:
    r = robot(name)
    log = Simulator(r, GravityCompensation(r)).run(r.q_home, None, 2.0)
    assert log.t[-1] == pytest.approx(2.0)
    assert log.pos_err.max() < 1e-6  # EE drift [m] over 2 s
    assert log.rot_err.max() < 1e-6
    assert np.abs(log.q - r.q_home).max() < 1e-6


def test_without_compensation_the_arm_falls() -> None:
    """The drift test can fail: zero torque moves the EE by centimetres in 0.5 s."""

    class Zero(GravityCompensation):  # the Controller protocol's read-outs: none
        def __call__(self, t, state):
            return np.zeros(self.robot.nv)

    r = robot("panda")
    log = Simulator(r, Zero(r)).run(r.q_home, None, 0.5)
    assert log.pos_err.max() > 1e-2


@pytest.mark.parametrize("angle", [2.9, 3.0])
def test_a_task_pulling_a_joint_past_its_limit_stops_short_of_it(angle: float) -> None:
    """Rotating the Panda's hand about its axis by `angle` needs joint 7 beyond 2.8973 rad."""
    r = robot("panda")
    x0 = r.ee_pose(r.q_home)
    target = dq.dq_mul(x0, dq.dq_from_rt(rot_z(angle), np.zeros(3)))
    c = controller(r, make_trajectory("pose", x0, target=target, ramp=0.5))
    log = Simulator(r, c).run(r.q_home, None, 2.0)
    assert_sane(log, r)
    margin = c.qp.constraint("joint_limits").position_margin
    q7 = log.q[:, 6]
    assert q7.max() <= r.q_upper[6] - margin + 1e-9
    assert q7.max() > r.q_upper[6] - margin - 1e-3  # the task really pushed it there
    assert np.all(np.abs(log.v) <= r.v_limit * (1 + 1e-9))
    assert log.fallback_count == 0


@pytest.mark.parametrize("name", ROBOTS)
def test_tracking_a_circle_on_every_robot(name: str) -> None:
    r = robot(name)
    x0 = r.ee_pose(r.q_home)
    traj = make_trajectory("circle", x0, radius=0.05, period=4.0, tilt=0.2)
    log = Simulator(r, controller(r, traj)).run(r.q_home, None, 4.0)
    assert_sane(log, r)
    steady = log.t > 1.0
    # the zero-order hold lags one control period: |v_ref| dt ≈ 0.08 m/s · 1 ms
    assert log.pos_err[steady].max() < 1e-3
    assert log.rot_err[steady].max() < 5e-3
    assert log.fallback_count == 0 and not log.saturated.any()
    assert set(log.qp_status) == {"solved"}
    assert np.all(np.isfinite(log.control_us[log.control_step]))


@pytest.mark.parametrize("law", ["dq", "se3", "geodesic"])
def test_regulation_to_a_pose_converges(law: str) -> None:
    r = robot("panda")
    x0 = r.ee_pose(r.q_home)
    target = dq.dq_mul(x0, dq.dq_from_rt(rot_z(0.4), np.array([0.05, -0.05, 0.05])))
    log = Simulator(r, controller(r, make_trajectory("pose", x0, target=target), law)).run(
        r.q_home, None, 3.0
    )
    assert_sane(log, r)
    assert log.pos_err[-1] < 1e-4 and log.rot_err[-1] < 1e-4
    assert np.abs(log.v[-1]).max() < 1e-3


def test_control_period_holds_the_torque_between_control_steps() -> None:
    r = robot("ur5")
    x0 = r.ee_pose(r.q_home)
    traj = make_trajectory("circle", x0, radius=0.05, period=4.0)
    sim = Simulator(r, controller(r, traj, dt=4e-3), dt=1e-3, control_period=4e-3)
    log = sim.run(r.q_home, None, 1.0)
    assert_sane(log, r)
    assert log.control_steps == 250
    rows = np.flatnonzero(log.control_step)
    np.testing.assert_array_equal(rows, np.arange(0, 1000, 4))
    for k in range(1000):
        np.testing.assert_array_equal(log.tau[k], log.tau[k - k % 4])
    assert np.isnan(log.control_us[1]) and np.isfinite(log.control_us[0])
    # the QP's own solve time is logged on the control rows only, inside the step's time
    qp_rows = np.isfinite(log.qp_solve_us)
    np.testing.assert_array_equal(qp_rows, log.control_step)
    assert np.all(log.qp_solve_us[qp_rows] >= 0.0)
    assert np.all(log.qp_solve_us[qp_rows] <= log.control_us[qp_rows])
    assert np.all(log.qp_iterations[qp_rows] >= 1)


def test_both_controllers_implement_the_protocol_and_others_are_refused() -> None:
    r = robot("z1")
    traj = make_trajectory("pose", r.ee_pose(r.q_home), target=r.ee_pose(r.q_home))
    c = controller(r, traj)
    g = GravityCompensation(r)
    assert isinstance(c, Controller) and isinstance(g, Controller)
    log = Simulator(r, g).run(r.q_home, None, 0.01)
    assert np.all(np.isnan(log.qp_solve_us)) and set(log.qp_status) == {""}
    with pytest.raises(InvalidInput, match="controller must implement the Controller protocol"):
        Simulator(r, lambda t, state: np.zeros(r.nv))


@pytest.mark.parametrize(("name", "every"), [("panda", 1), ("ur5", 4)])
def test_every_row_pairs_the_state_with_the_reference_at_its_own_time(name, every) -> None:
    """x_ref[i] = trajectory(t[i]), also on the final row (t_n, after the last control step)
    and between control steps; a stale reference would add |v_ref| dt to the final error."""
    r = robot(name)
    x0 = r.ee_pose(r.q_home)
    traj = make_trajectory("circle", x0, radius=0.05, period=1.0, tilt=0.2)
    dt = 1e-3
    sim = Simulator(r, controller(r, traj, dt=every * dt), dt=dt, control_period=every * dt)
    log = sim.run(r.q_home, None, 0.5)
    assert log.t[-1] == pytest.approx(0.5) and not log.control_step[-1]
    expect = np.array([traj(float(t)).x_d for t in log.t])
    np.testing.assert_allclose(log.x_ref, expect, rtol=0, atol=1e-15)
    # the final error is the tracking error, not the reference's advance over one period
    step_m = np.linalg.norm(dq.dq_translation(expect[-1]) - dq.dq_translation(expect[-2]))
    assert step_m > 1e-4  # 0.05 m · 2π / 1 s · 1 ms ≈ 0.3 mm
    assert abs(log.pos_err[-1] - log.pos_err[-2]) < 0.25 * step_m


@pytest.mark.parametrize(
    "faults", [{}, {"noise_q": 1e-3}, {"delay": 1}, {"mass_error": 0.8, "payload": 0.5}]
)
def test_the_logged_pose_is_the_true_pose_of_the_logged_q(faults: dict) -> None:
    """The log reuses the controller's State pose only when it is the plant's true pose
    (exact, current measurement, same kinematics); noisy or delayed rows run FK."""
    r = robot("panda")
    meas = {k: faults.pop(k) for k in ("noise_q", "delay") if k in faults}
    plant, ctrl_robot = fault_models(r, **faults)
    x0 = r.ee_pose(r.q_home)
    traj = make_trajectory("circle", x0, radius=0.05, period=1.0)
    log = Simulator(plant, controller(r, traj, qp_robot=ctrl_robot), **meas).run(
        r.q_home, None, 0.3
    )
    fk = np.array([r.ee_pose(q) for q in log.q])
    fk *= np.sign(np.sum(fk[:, :4] * log.x[:, :4], axis=1))[:, None]
    np.testing.assert_allclose(log.x, fk, rtol=0, atol=1e-15)
    assert np.all(np.sum(log.x[1:, :4] * log.x[:-1, :4], axis=1) > 0)  # continuous sign


def test_one_step_matches_aba_and_the_manifold_integrator() -> None:
    r = robot("panda")
    q0 = r.q_home + 0.1
    v0 = np.linspace(-0.2, 0.2, r.nv)
    c = GravityCompensation(r)
    log = Simulator(r, c, dt=1e-3).run(q0, v0, 1e-3)
    d = r.model.createData()
    a = pin.aba(r.model, d, q0, v0, log.tau[0])
    v1 = v0 + 1e-3 * a
    np.testing.assert_allclose(log.v[1], v1, atol=1e-14)
    np.testing.assert_allclose(log.q[1], pin.integrate(r.model, q0, 1e-3 * v1), atol=1e-14)


def test_log_every_decimates_and_keeps_the_final_state() -> None:
    r = robot("z1")
    log = Simulator(r, GravityCompensation(r), log_every=7).run(r.q_home, None, 0.1)
    assert log.t.shape == (16,)  # rows 0, 7, ..., 98 and the final one at 100
    assert log.t[-1] == pytest.approx(0.1) and log.t[-2] == pytest.approx(0.098)
    assert log.x.shape == (16, 8) and log.q.shape == (16, r.nq)


# --------------------------------------------------------------------------------------------
# fault hooks (issue 8 builds on these)
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("faults", "bound_m"),
    [
        ({"noise_q": 1e-4, "noise_v": 1e-3}, 5e-3),
        ({"delay": 2}, 5e-3),
    ],
)
def test_measurement_faults_stay_bounded(faults: dict, bound_m: float) -> None:
    r = robot("panda")
    x0 = r.ee_pose(r.q_home)
    traj = make_trajectory("circle", x0, radius=0.05, period=4.0)
    log = Simulator(r, controller(r, traj), **faults).run(r.q_home, None, 2.0)
    assert_sane(log, r)
    assert log.pos_err[log.t > 1.0].max() < bound_m


@pytest.mark.parametrize(
    ("kw", "bound_m"),
    [
        # no integral action: a gravity-model error is a static offset (measured 2.6, 1.8 and
        # 3.0 cm with the Panda's default gains)
        ({"mass_error": 0.8}, 5e-2),
        ({"mass_error": 1.2}, 5e-2),
        ({"payload": 1.0}, 5e-2),
        ({"torque_scale": 0.5}, 1e-3),
    ],
)
def test_model_faults_stay_bounded(kw: dict, bound_m: float) -> None:
    r = robot("panda")
    plant, ctrl_robot = fault_models(r, **kw)
    x0 = r.ee_pose(r.q_home)
    traj = make_trajectory("circle", x0, radius=0.05, period=4.0)
    log = Simulator(plant, controller(r, traj, qp_robot=ctrl_robot)).run(r.q_home, None, 2.0)
    assert_sane(log, plant)
    assert log.pos_err[log.t > 1.0].max() < bound_m


def test_model_errors_make_a_difference() -> None:
    """The fault hooks are wired: a 2 kg unknown payload degrades regulation measurably."""
    r = robot("panda")
    x0 = r.ee_pose(r.q_home)
    traj = make_trajectory("pose", x0, target=x0)
    errs = []
    for payload in (0.0, 2.0):
        plant, ctrl_robot = fault_models(r, payload=payload)
        log = Simulator(plant, controller(r, traj, qp_robot=ctrl_robot)).run(r.q_home, None, 1.0)
        errs.append(log.pos_err[-1])
    assert errs[1] > 10 * errs[0] + 1e-5


# --------------------------------------------------------------------------------------------
# input validation
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kw", "name"),
    [
        ({"dt": 0.0}, "dt"),
        ({"dt": float("nan")}, "dt"),
        ({"control_period": 1.5e-3}, "control_period"),
        ({"control_period": 5e-4}, "control_period"),
        ({"noise_q": -1.0}, "noise_q"),
        ({"delay": -1}, "delay"),
        ({"delay": 1.5}, "delay"),
        ({"log_every": 0}, "log_every"),
    ],
)
def test_bad_simulator_settings_are_named(kw: dict, name: str) -> None:
    r = robot("z1")
    with pytest.raises(InvalidInput) as ei:
        Simulator(r, GravityCompensation(r), **kw)
    assert ei.value.name == name


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.zeros(3), None, 1.0), "shape"),
        ((None, None, 0.0), "duration"),
        ((None, None, -1.0), "duration"),
        ((None, None, float("inf")), "duration"),
        ((None, np.full(6, np.nan), 1.0), "finite"),
    ],
)
def test_bad_run_arguments_are_named(args, match: str) -> None:
    r = robot("z1")
    q0, v0, duration = args
    with pytest.raises(InvalidInput, match=match):
        Simulator(r, GravityCompensation(r)).run(r.q_home if q0 is None else q0, v0, duration)


def test_a_controller_returning_nan_stops_the_run_with_a_named_error() -> None:
    class Bad(GravityCompensation):
        def __call__(self, t, state):
            return np.full(self.robot.nv, np.nan)

    r = robot("z1")
    with pytest.raises(SimulationError, match="non-finite"):
        Simulator(r, Bad(r)).run(r.q_home, None, 0.01)


def test_controller_rejects_what_is_not_a_law_trajectory_or_qp() -> None:
    r = robot("z1")
    x0 = r.ee_pose(r.q_home)
    traj = make_trajectory("pose", x0, target=x0)
    law = make_law("dq", 1.0, 1.0)
    with pytest.raises(InvalidInput, match="law"):
        TaskSpaceController(r, object(), traj)
    with pytest.raises(InvalidInput, match="trajectory"):
        TaskSpaceController(r, law, 3.0)
    with pytest.raises(InvalidInput, match="qp"):
        TaskSpaceController(r, law, traj, TorqueQP(robot("ur5")))


def test_the_controller_keeps_the_pose_sign_continuous() -> None:
    """Rotating the hand through q_w = 0 flips the State's sign convention; the controller
    hands the law a continuous x, so the dq law's λ does not switch."""
    r = robot("panda")
    x0 = r.ee_pose(r.q_home)
    target = dq.dq_mul(x0, dq.dq_from_rt(rot_z(1.0), np.zeros(3)))
    c = controller(r, make_trajectory("pose", x0, target=target, ramp=1.0))
    log = Simulator(r, c).run(r.q_home, None, 1.5)
    assert log.lambda_switches[-1] == 0
    signs = np.sign(np.sum(log.x[1:, :4] * log.x[:-1, :4], axis=1))
    assert np.all(signs > 0)


def test_bench_script_runs_and_reports_every_figure(tmp_path, capsys) -> None:
    """Smoke test of scripts/bench_step.py, the wrapper over dq_taskspace.jobs.bench.run_bench
    (figures only; timings not asserted)."""
    import importlib.util
    import json
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / "bench_step.py"
    spec = importlib.util.spec_from_file_location("bench_step", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = tmp_path / "bench.json"
    argv = ["--robot", "ur5", "--steps", "60", "--warmup", "5", "--qpsolvers-steps", "10"]
    assert mod.main([*argv, "--json", str(out)]) == 0
    table = capsys.readouterr().out
    for label, _ in mod.ROWS:
        assert label in table
    assert "native TorqueQP.solve vs qpsolvers per call" in table
    res = json.loads(out.read_text())
    for _, key in mod.ROWS:
        assert res[key]["median"] > 0 and res[key]["p99"] >= res[key]["median"]
    assert res["osqp_update_solve_us"]["median"] < res["qp_us"]["median"]
    assert res["qp_fallbacks"] == 0 and res["naive_steps"] == 10
    assert res["qpsolvers_max_rel_diff_task_accel"] < 1e-2
    assert res["sim_realtime_factor"] is None  # skipped without --sim-duration
    assert mod.main(["--robot", "ur5", "--steps", "0"]) == 2
    assert "steps" in capsys.readouterr().err
    with pytest.raises(InvalidInput, match="steps"):
        mod.run_bench("ur5", steps=0)


@pytest.mark.parametrize(
    "pose7", [(1.5, 0.0, 0.3, 0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 2.0, 0.0, 1.0, 0.0, 0.0)]
)
def test_an_unreachable_target_is_governed_and_the_arm_comes_to_rest(pose7) -> None:
    r = robot("panda")
    x0 = r.ee_pose(r.q_home)
    target = dq.dq_from_pose7(np.array(pose7))
    c = controller(r, make_trajectory("pose", x0, target=target, ramp=1.0))
    log = Simulator(r, c).run(r.q_home, None, 3.0)
    assert_sane(log, r)
    last = log.t >= log.t[-1] - 1.0
    assert np.abs(log.v[last]).max() < 0.2  # no self-motion at the reach boundary
    assert c.governed_steps > 1000
    np.testing.assert_allclose(log.x_ref[-1], target, atol=1e-12)  # the true reference
    assert log.pos_err[-1] > 0.5  # and reports how far short the arm stops


def test_without_the_governor_the_stretched_arm_keeps_moving() -> None:
    """The governor test can fail: with saturation off the arm wanders at ~2 rad/s."""
    r = robot("panda")
    x0 = r.ee_pose(r.q_home)
    target = dq.dq_from_pose7(np.array([1.5, 0.0, 0.3, 0.0, 1.0, 0.0, 0.0]))
    c = TaskSpaceController(
        r,
        make_law("dq", r.config.kp, r.config.kd),
        make_trajectory("pose", x0, target=target, ramp=1.0),
        TorqueQP(r),
        max_position_error=None,
        max_rotation_error=None,
    )
    log = Simulator(r, c).run(r.q_home, None, 3.0)
    assert np.abs(log.v[log.t >= 2.0]).max() > 0.5 and c.governed_steps == 0


@pytest.mark.parametrize(
    "kw",
    [
        {"control_period": 1e308},
        {"max_steps": "abc"},
        {"max_steps": 0},
        {"seed": -1},
        {"seed": "abc"},
        {"seed": 1.5},
        {"seed": True},
    ],
)
def test_hostile_simulator_arguments_are_invalid_input(kw: dict) -> None:
    r = robot("z1")
    with pytest.raises(InvalidInput):
        Simulator(r, GravityCompensation(r), **kw)
