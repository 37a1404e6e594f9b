"""The generalized-momentum disturbance observer (control/observer.py, issue 12 item 3)."""

from __future__ import annotations

import numpy as np
import pytest

from dq_taskspace.control.controller import TaskSpaceController
from dq_taskspace.control.observer import MomentumObserver, ObserverMemory
from dq_taskspace.errors import ConfigError, InvalidInput
from dq_taskspace.laws import make_law
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.robot.model import ROBOTS_DIR, load_config, load_robot
from dq_taskspace.sim.arm import Simulator, fault_models
from dq_taskspace.trajectories.trajectory import make_trajectory


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def _hold_run(plant, ctrl_robot, observer, duration=1.5):
    """Regulate the home pose (a pose target at the start pose) on ``plant``."""
    x0 = ctrl_robot.ee_pose(ctrl_robot.q_home)
    traj = make_trajectory("pose", x0, target=x0, ramp=0.0)
    law = make_law("dq", ctrl_robot.config.kp, ctrl_robot.config.kd)
    ctrl = TaskSpaceController(ctrl_robot, law, traj, TorqueQP(ctrl_robot), observer=observer)
    log = Simulator(plant, ctrl).run(ctrl_robot.q_home, None, duration)
    return ctrl, log


def test_the_estimate_follows_the_discrete_filter_of_the_true_disturbance(panda) -> None:
    """Open loop on a plant with a 2 kg payload under the nominal model's gravity torque: the
    estimate equals the low-pass ``r_k = r_{k-1} + α (d_k − r_{k-1})`` of the true missing
    torque ``d = M̂ q̈ + ĥ − τ`` (q̈ from the plant's ABA) to round-off, and approaches it with
    the time constant 1/K_o."""
    import pinocchio as pin

    plant = panda.variant(payload=2.0)
    obs = MomentumObserver(panda, gain=100.0, dt=1e-3)
    q, v = panda.q_home.copy(), np.zeros(panda.nv)
    pdata = plant.model.createData()
    r_ref = np.zeros(panda.nv)
    alpha = 1.0 - np.exp(-100.0 * 1e-3)
    d_prev = None
    for _ in range(300):
        st = panda.state(q, v)
        obs.compensate(st)
        if d_prev is not None:
            r_ref += alpha * (d_prev - r_ref)
        np.testing.assert_allclose(obs.raw_estimate, r_ref, atol=1e-9)
        tau = panda.gravity(q)
        obs.applied(tau)
        a = pin.aba(plant.model, pdata, q, v, tau)
        d_prev = st.M @ a + st.h - tau
        v = v + 1e-3 * a
        q = pin.integrate(plant.model, q, 1e-3 * v)
    # 300 steps = 30 time constants: the estimate is the disturbance of the last step
    np.testing.assert_allclose(obs.raw_estimate, r_ref, atol=1e-9)
    assert np.max(np.abs(obs.raw_estimate - d_prev)) < 0.05 * np.max(np.abs(d_prev))


def test_perfect_model_leaves_the_estimate_at_round_off(panda) -> None:
    ctrl, _ = _hold_run(panda, panda, MomentumObserver(panda), duration=0.5)
    st = ctrl.observer.stats()
    assert st.updates == 499
    assert st.estimate_max_ratio < 1e-9
    assert st.bounded_steps == 0


def test_a_payload_at_rest_is_estimated_and_held(panda) -> None:
    """Holding the home pose with an unknown 2 kg payload: at rest the estimate converges to
    ĝ(q) − g_plant(q) (the payload's gravity torque, sign of τ_ext) and the pose error
    vanishes; without the observer the arm sags."""
    plant, ctrl_robot = fault_models(panda, payload=2.0)
    ctrl, log = _hold_run(plant, ctrl_robot, MomentumObserver(ctrl_robot), duration=1.5)
    q = log.q[-1]
    expected = ctrl_robot.gravity(q) - plant.gravity(q)
    np.testing.assert_allclose(ctrl.observer.estimate, expected, atol=0.02)  # N·m
    assert np.max(np.abs(expected)) > 2.0  # the payload is felt
    assert log.pos_err[-1] < 1e-4 and log.rot_err[-1] < 1e-3
    _, log0 = _hold_run(plant, ctrl_robot, None, duration=1.5)
    assert log0.pos_err[-1] > 10 * log.pos_err[-1]
    assert log0.pos_err[-1] > 1e-3


def test_the_estimate_is_bounded(panda) -> None:
    plant, ctrl_robot = fault_models(panda, payload=2.0)
    obs = MomentumObserver(ctrl_robot, max_ratio=0.01)
    _, log = _hold_run(plant, ctrl_robot, obs, duration=0.3)
    st = obs.stats()
    assert st.bounded_steps > 0
    assert st.estimate_max_ratio > 0.01
    bound = 0.01 * ctrl_robot.tau_limit
    assert np.all(np.abs(obs.estimate) <= bound * (1 + 1e-12))
    assert np.all(np.abs(log.tau) <= plant.tau_limit * (1 + 1e-9))


def test_a_new_controller_keeps_the_observer_reset_forgets_it(panda) -> None:
    """A loop retargeted to a new reference builds a new controller around the same observer:
    the estimate carries over (the arm and its load are the same); reset() forgets it."""
    plant, ctrl_robot = fault_models(panda, payload=1.0)
    ctrl, _ = _hold_run(plant, ctrl_robot, MomentumObserver(ctrl_robot), duration=0.3)
    est = ctrl.observer.estimate
    assert np.max(np.abs(est)) > 1.0
    x0 = ctrl_robot.ee_pose(ctrl_robot.q_home)
    traj = make_trajectory("pose", x0, target=x0, ramp=0.0)
    law = make_law("dq", 1.0, 1.0)
    again = TaskSpaceController(ctrl_robot, law, traj, TorqueQP(ctrl_robot),
                                observer=ctrl.observer)  # fmt: skip
    np.testing.assert_array_equal(again.observer.estimate, est)
    again.reset()
    assert np.all(again.observer.estimate == 0.0)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"gain": 0.0}, "observer gain"),
        ({"gain": float("nan")}, "observer gain"),
        ({"max_ratio": 1.5}, "max_ratio"),
        ({"max_ratio": -0.1}, "max_ratio"),
        ({"dt": 0.0}, "dt"),
    ],
)
def test_bad_settings_are_named(panda, kwargs, needle) -> None:
    with pytest.raises(InvalidInput, match=needle):
        MomentumObserver(panda, **kwargs)


def test_the_controller_refuses_a_foreign_observer(panda) -> None:
    x0 = panda.ee_pose(panda.q_home)
    traj = make_trajectory("pose", x0, target=x0, ramp=0.0)
    with pytest.raises(InvalidInput, match="observer"):
        TaskSpaceController(panda, make_law("dq", 1.0, 1.0), traj, observer="on")


@pytest.mark.parametrize(
    "table, key",
    [
        ("[observer]\ngain = 0\n", "observer.gain"),
        ("[observer]\nmax_ratio = 2.0\n", "observer.max_ratio"),
        ("[observer]\nbandwidth = 5\n", "observer.bandwidth"),
        ("observer = 3\n", "observer"),
    ],
)
def test_toml_observer_table_is_checked(tmp_path, table, key) -> None:
    text = (ROBOTS_DIR / "panda.toml").read_text()
    text = text[: text.index("[observer]")]
    if not table.startswith("["):
        text = table + text
    else:
        text += table
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_config(p)


def test_the_robot_tomls_set_the_observer() -> None:
    for name in ("panda", "ur5", "xarm7", "z1"):
        cfg = load_config(ROBOTS_DIR / f"{name}.toml").observer
        # the Panda's 400/s: tuned on the MuJoCo plant with its identified friction
        assert cfg.gain == (400.0 if name == "panda" else 200.0) and 0.0 < cfg.max_ratio <= 1.0


def test_memory_and_restore_continue_the_estimate(panda) -> None:
    """An observer restored from another's memory (what the native step takes over and hands
    back) continues exactly as the original does; a memory of another arm is refused."""
    plant = panda.variant(payload=2.0)
    import pinocchio as pin

    a, b = MomentumObserver(panda, gain=50.0), MomentumObserver(panda, gain=50.0)
    assert b.memory().M is None and b.memory().tau is None  # nothing recorded yet
    q, v = panda.q_home.copy(), np.zeros(panda.nv)
    pdata = plant.model.createData()
    for k in range(120):
        st = panda.state(q, v)
        tau = panda.gravity(q)
        a.compensate(st)
        a.applied(tau)
        if k == 60:  # b takes over a's memory after its 60th update
            b.restore(a.memory())
        elif k > 60:
            b.compensate(st)
            b.applied(tau)
        acc = pin.aba(plant.model, pdata, q, v, tau)
        v = v + 1e-3 * acc
        q = pin.integrate(plant.model, q, 1e-3 * v)
    np.testing.assert_array_equal(b.raw_estimate, a.raw_estimate)
    np.testing.assert_array_equal(b.estimate, a.estimate)
    assert b.stats() == a.stats() and a.stats().updates == 119
    assert float(np.max(np.abs(a.estimate))) > 1.0
    with pytest.raises(InvalidInput, match="observer memory"):
        b.restore(ObserverMemory(np.zeros(3), np.zeros(3), None, None, None, None, 0.0, 0, 0))
