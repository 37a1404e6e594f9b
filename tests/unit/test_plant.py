"""The MuJoCo plant in the closed loop (sim/plant.py, native/src/sim/mujoco_plant.cpp)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from dq_taskspace.errors import InvalidInput
from dq_taskspace.jobs.loop import LoopSpec, build_loop
from dq_taskspace.sim.plant import PlantSpec

pytest.importorskip("mujoco")
native = pytest.importorskip("dq_taskspace.native")
if not native.native_available():  # pragma: no cover
    pytest.skip("the MuJoCo plant runs in the compiled core", allow_module_level=True)


def _loop(**plant):
    return build_loop(LoopSpec(robot="panda", observer=True, plant=PlantSpec("mujoco", **plant)))


def test_the_compiled_and_the_python_loop_drive_the_same_plant() -> None:
    """The native closed loop and the Python loop over the native step step the same MuJoCo
    plant: the same run to 1e-12 (q [rad], τ [N·m])."""
    loop = _loop()
    a = loop.run(0.5)
    b = _loop().simulator.run(loop.q0, loop.v0, 0.5)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-9)


def test_without_friction_mujoco_tracks_like_the_own_model() -> None:
    """With friction, damping and armature off, MuJoCo (its implicit-fast integrator) and the
    controller's own model (semi-implicit Euler) give the same tracking to 0.05 mm."""
    mj = _loop(frictionloss=(0.0,), damping=(0.0,), armature=(0.0,)).run(3.0)
    own = build_loop(LoopSpec(robot="panda", observer=True)).run(3.0)
    assert abs(mj.pos_err.max() - own.pos_err.max()) < 5e-5
    assert mj.pos_err.max() < 2e-4


def test_friction_is_felt_and_the_observer_takes_it() -> None:
    """The Panda's identified friction (robots/panda.toml [plant]) costs accuracy without the
    disturbance observer (> 5 mm) and much less with it (< 2 mm): the plant is not the
    controller's model."""
    on = _loop().run(3.0)
    off = build_loop(LoopSpec(robot="panda", observer=False, plant=PlantSpec("mujoco"))).run(3.0)
    assert off.pos_err.max() > 5e-3
    assert on.pos_err.max() < 2e-3


def test_plant_spec_refuses_bad_values() -> None:
    with pytest.raises(InvalidInput, match="plant: expected one of pinocchio, mujoco"):
        PlantSpec("bullet")
    with pytest.raises(InvalidInput, match="plant_damping"):
        PlantSpec("mujoco", damping=(-1.0,))
    with pytest.raises(InvalidInput, match="need the MuJoCo plant"):
        PlantSpec("pinocchio", frictionloss=(0.5,))
    with pytest.raises(InvalidInput, match="plant: expected a PlantSpec"):
        LoopSpec(plant=3)


def test_cli_plant_flags() -> None:
    def run(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "dq_taskspace", "track", *args],
                              capture_output=True, text=True, timeout=300)  # fmt: skip

    r = run("--plant-friction", "0.5", "--duration", "0.1")
    assert r.returncode == 2 and "--plant-friction: needs --plant mujoco" in r.stderr
    assert "Traceback" not in r.stderr
    r = run("--plant", "mujoco", "--plant-damping", "1,2", "--duration", "0.1")
    assert r.returncode == 2 and "plant.damping: expected 1 or 7 numbers" in r.stderr
    r = run("--plant", "mujoco", "--plant-armature", "0.1", "--duration", "0.2", "--json", "-",
            "--quiet")  # fmt: skip
    assert r.returncode == 0, r.stderr
    import json

    d = json.loads(r.stdout)
    assert d["plant"]["kind"] == "mujoco"
    assert d["plant"]["armature_kgm2"] == [0.1] * 7
    assert d["backend"] == "native"


def test_contact_is_real_and_avoidance_prevents_it() -> None:
    """A target 22 cm ahead of the hand behind a low wall (a box, the plant's geom): without
    the obstacle rows in the QP the hand hits the wall (contact steps, a force, the hand's
    body named); with them, no contact at all (the QP keeps the margin)."""
    from dq_taskspace.geometry import dualquat as dq
    from dq_taskspace.geometry.shapes import Box
    from dq_taskspace.jobs.loop import ReferenceSpec
    from dq_taskspace.qp.constraints.obstacles import Obstacle
    from dq_taskspace.robot.model import load_robot

    robot = load_robot("panda")
    x0 = robot.state(robot.q_home, np.zeros(7)).x
    p0 = dq.dq_translation(x0)
    target = dq.dq_from_pose7(np.r_[p0 + np.array([0.22, 0.0, 0.0]), x0[:4]])
    wall = Obstacle(
        Box(p0 + np.array([0.14, 0.0, -0.02]), (0.04, 0.3, 0.1)), margin=0.01, name="wall"
    )
    reports = {}
    for avoid in (False, True):
        loop = build_loop(
            LoopSpec(
                robot="panda",
                observer=True,
                plant=PlantSpec("mujoco"),
                obstacles=(wall,),
                avoidance=avoid,
                reference=ReferenceSpec("pose", target=tuple(target), ramp=2.0),
            )
        )
        loop.run(3.0)
        reports[avoid] = loop.contacts()
    hit, kept = reports[False], reports[True]
    assert hit.steps > 10 and hit.max_force_n > 1.0 and "panda_joint7" in hit.bodies
    assert kept.steps == 0 and kept.max_force_n == 0.0 and kept.bodies == ()
    with pytest.raises(InvalidInput, match="avoidance: expected True or False"):
        LoopSpec(avoidance="no")


def test_a_soak_on_mujoco_reaches_its_targets() -> None:
    """soak --plant mujoco: the retargeted loops drive one MuJoCo plant (its state carries
    over from target to target); every target reached, no violation."""
    from dq_taskspace.jobs.soak import SoakSpec, run_soak

    result = run_soak(SoakSpec(minutes=0.1, hold=3.0, seed=5, plant=PlantSpec("mujoco")))
    assert result.passed, result
    assert len(result.records) == 2
    assert all(not r.failures for r in result.records)


def test_friction_compensation_is_the_same_on_both_backends() -> None:
    """The known friction model (robots/panda.toml [friction]) added to h: the compiled step
    and the Python controller give the same run (q to 1e-9 rad) on the Pinocchio plant, where
    compensating a friction the plant does not have is a disturbance the observer takes."""
    runs = [
        build_loop(
            LoopSpec(robot="panda", observer=True, friction_compensation=True, backend=b)
        ).run(0.5)
        for b in ("native", "python")
    ]
    np.testing.assert_allclose(runs[0].q, runs[1].q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(runs[0].tau, runs[1].tau, rtol=0, atol=1e-6)


def test_friction_compensation_formula() -> None:
    from dq_taskspace.control.friction import FrictionCompensation
    from dq_taskspace.errors import ConfigError
    from dq_taskspace.robot.model import load_robot

    robot = load_robot("panda")
    fc = FrictionCompensation(robot)
    v = np.linspace(-0.3, 0.3, 7)
    c = np.array([0.273075, 0.43612, 0.32034, 0.6397, 0.41952, 0.151505, 0.282445])
    np.testing.assert_allclose(fc.torque(v), c * np.tanh(v / 0.05), rtol=1e-15, atol=0)
    with pytest.raises(ConfigError, match=r"no \[friction\] table"):
        FrictionCompensation(load_robot("ur5"))


def test_friction_compensation_brings_mujoco_accuracy_down() -> None:
    """On MuJoCo with the Panda's identified friction, the circle's last half: the observer
    alone leaves 0.75 mm / 14 mrad; with the known Coulomb level compensated, under 0.3 mm and
    3 mrad (measured 0.23 mm / 2.0 mrad)."""
    log = build_loop(LoopSpec(robot="panda", observer=True, friction_compensation=True,
                              plant=PlantSpec("mujoco"))).run(10.0)  # fmt: skip
    half = len(log.t) // 2
    assert log.pos_err[half:].max() < 3e-4
    assert log.rot_err[half:].max() < 3e-3
