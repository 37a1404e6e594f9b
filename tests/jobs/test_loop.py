"""The one closed-loop builder (jobs/loop.py): what it assembles, that it runs the very loop a
hand-wired one runs, and that its specs refuse bad fields when they are built."""

from __future__ import annotations

import numpy as np
import pytest

from dq_taskspace.control.controller import TaskSpaceController
from dq_taskspace.errors import InvalidInput
from dq_taskspace.jobs.loop import Faults, LoopSpec, ReferenceSpec, build_loop, run_loop
from dq_taskspace.laws import SE3Law, make_law
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.sim.arm import Simulator
from dq_taskspace.trajectories.trajectory import PoseTarget, make_trajectory


@pytest.fixture(scope="module")
def z1(shipped_robot):
    return shipped_robot("z1")


def test_build_loop_assembles_what_the_spec_says(z1) -> None:
    spec = LoopSpec(
        robot="z1", law="se3", kp=2.0, dt=5e-4, control_period=1e-3, governor=False,
        faults=Faults(mass_error=0.9, payload=0.2, torque_scale=0.8, delay=1, seed=4),
        reference=ReferenceSpec("line", velocity=(0.0, 0.01, 0.0)), log_every=2,
    )  # fmt: skip
    loop = build_loop(spec, robot=z1)
    assert isinstance(loop.law, SE3Law) and loop.law.kp.tolist() == [2.0] * 6
    np.testing.assert_array_equal(loop.law.kd, z1.config.kd)
    assert loop.plant.payload == 0.2 and loop.plant.mass_scale == 1.0
    assert loop.robot.mass_scale == 0.9 and loop.robot.payload == 0.0
    np.testing.assert_allclose(loop.plant.tau_limit, 0.8 * z1.tau_limit, rtol=1e-15)
    np.testing.assert_allclose(loop.robot.tau_limit, 0.8 * z1.tau_limit, rtol=1e-15)
    assert loop.qp.robot is loop.robot and loop.qp.dt == 1e-3
    assert loop.controller.qp is loop.qp and loop.controller.trajectory is loop.trajectory
    assert loop.controller.max_position_error is None
    sim = loop.simulator
    assert (sim.dt, sim.control_every, sim.delay, sim.seed, sim.log_every) == (5e-4, 2, 1, 4, 2)
    np.testing.assert_array_equal(loop.trajectory.x0, z1.ee_pose(z1.q_home))
    np.testing.assert_array_equal(loop.trajectory.velocity, [0.0, 0.01, 0.0])
    # without model errors the plant and the controller share the robot
    nominal = build_loop(LoopSpec(robot="z1"), robot=z1)
    assert nominal.plant is z1 and nominal.robot is z1


def test_run_loop_is_the_hand_wired_loop(z1) -> None:
    """Bit for bit: the builder adds nothing to the loop it wires (the Python backend; the
    native one agrees to round-off, tests/unit/test_native.py)."""
    q0 = tuple(np.asarray(z1.q_home) + 0.05)
    spec = LoopSpec(robot="z1", law="dq", q0=q0,
                    reference=ReferenceSpec("circle", radius=0.05, period=2.0, ramp=0.2),
                    faults=Faults(noise_q=1e-4, seed=3), backend="python")  # fmt: skip
    log = run_loop(spec, 0.3, robot=z1)
    x0 = z1.state(np.array(q0), np.zeros(z1.nv)).x
    traj = make_trajectory("circle", x0, radius=0.05, period=2.0, ramp=0.2)
    ctrl = TaskSpaceController(z1, make_law("dq", z1.config.kp, z1.config.kd), traj, TorqueQP(z1))
    ref = Simulator(z1, ctrl, noise_q=1e-4, seed=3).run(np.array(q0), None, 0.3)
    for a, b in ((log.q, ref.q), (log.v, ref.v), (log.tau, ref.tau), (log.x_ref, ref.x_ref)):
        np.testing.assert_array_equal(a, b)
    assert log.q.shape == (301, z1.nq) and np.all(np.isfinite(log.qp_solve_us[:-1]))


def test_retarget_keeps_law_and_qp_and_starts_a_fresh_controller(z1) -> None:
    loop = build_loop(LoopSpec(robot="z1"), robot=z1)
    first = loop.run(0.2)
    x1 = z1.ee_pose(first.q[-1])
    target = z1.ee_pose(z1.q_home + 0.1)
    again = loop.retarget(PoseTarget(x1, target, 0.1))
    assert again.law is loop.law and again.qp is loop.qp
    assert again.controller is not loop.controller and again.controller.steps == 0
    log = again.run(0.3, first.q[-1], first.v[-1])
    assert log.pos_err[-1] < first.pos_err.max() + 0.05  # it tracks the new target
    np.testing.assert_array_equal(log.x_ref[-1], PoseTarget(x1, target, 0.1)(0.3).x_d)


@pytest.mark.parametrize(
    ("build", "name"),
    [
        (lambda: Faults(torque_scale=1.5), "torque_scale"),
        (lambda: Faults(torque_scale=0.0), "torque_scale"),
        (lambda: Faults(delay=-1), "delay"),
        (lambda: Faults(delay=1.0), "delay"),
        (lambda: Faults(noise_q=float("nan")), "noise_q"),
        (lambda: Faults(mass_error="a"), "mass_error"),
        (lambda: Faults(seed=True), "seed"),
        (lambda: ReferenceSpec("spiral"), "trajectory"),
        (lambda: ReferenceSpec("pose"), "target"),
        (lambda: ReferenceSpec("circle", radius=-1.0), "radius"),
        (lambda: ReferenceSpec("pose", target=(0, 0, 0.5, 0, 0, 0, 0)), "target"),
        (lambda: LoopSpec(law="nope"), "law"),
        (lambda: LoopSpec(kp=(1.0, 2.0)), "kp"),
        (lambda: LoopSpec(kd=-1.0), "kd"),
        (lambda: LoopSpec(dt=0.0), "dt"),
        (lambda: LoopSpec(control_period=float("inf")), "control_period"),
        (lambda: LoopSpec(log_every=0), "log_every"),
        (lambda: LoopSpec(q0=("a",)), "q0"),
        (lambda: LoopSpec(reference="circle"), "reference"),
        (lambda: LoopSpec(faults={"delay": 1}), "faults"),
    ],
)
def test_specs_refuse_bad_fields_when_built(build, name) -> None:
    with pytest.raises(InvalidInput) as e:
        build()
    assert e.value.name == name and str(e.value).startswith(f"{name}")


def test_build_loop_refuses_what_needs_the_robot_to_check(z1) -> None:
    with pytest.raises(InvalidInput, match="q0: expected 6 finite joint positions"):
        build_loop(LoopSpec(q0=(0.0,) * 3), robot=z1)
    with pytest.raises(InvalidInput, match="q0: joint 1 = 9 rad is outside its limits"):
        build_loop(LoopSpec(q0=(9.0,) + (0.0,) * 5), robot=z1)
    with pytest.raises(InvalidInput, match="spec: expected a LoopSpec"):
        build_loop({"robot": "z1"})  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("flags", "line"),
    [
        (["--delay", "-1"], "--delay: expected an integer >= 0, got -1"),
        (["--torque-scale", "1.5"], "--torque-scale: expected a finite number in (0, 1], got 1.5"),
        (["--log-every", "0"], "--log-every: expected an integer >= 1, got 0"),
        (["--kp", "0"], "--kp: gains must be finite and > 0, got '0'"),
    ],
)
def test_the_command_line_names_the_flag_of_a_spec_error(capsys, flags, line) -> None:
    """The spec validates; the command line only renames its field to the flag."""
    from dq_taskspace.cli import main

    assert main(["track", "--duration", "0.01", "--quiet", *flags]) == 2
    assert capsys.readouterr().err == f"dq-taskspace track: error: {line}\n"


def test_the_loop_is_assembled_in_one_place() -> None:
    """No module of the package but jobs/loop.py wires a TaskSpaceController or a Simulator
    (static check of the calls): every job goes through build_loop."""
    import ast
    from pathlib import Path

    import dq_taskspace

    root = Path(dq_taskspace.__file__).parent
    wired = {"TaskSpaceController", "Simulator"}
    found = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        if rel == "jobs/loop.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call):
                f = node.func
                name = f.id if isinstance(f, ast.Name) else getattr(f, "attr", None)
                if name in wired:
                    found.append(f"{rel}:{node.lineno} {name}(...)")
    assert not found, "assemble the loop with jobs.loop.build_loop: " + ", ".join(found)


def test_route_and_observer_are_loop_options(shipped_robot) -> None:
    """issue 12: the route to a pose target and the disturbance observer are options of the
    loop spec; by default (the comparison study's loop) the screw and no observer."""
    panda = shipped_robot("panda")
    spec = LoopSpec()
    assert spec.route == "screw" and spec.observer is False
    with pytest.raises(InvalidInput, match="route"):
        LoopSpec(route="zigzag")
    with pytest.raises(InvalidInput, match="route"):
        LoopSpec(route="joint")  # a circle has no joint route
    with pytest.raises(InvalidInput, match="observer"):
        LoopSpec(observer=1)
    x0 = panda.ee_pose(panda.q_home)
    q1 = panda.q_home + np.array([0.6, 0.0, 0.0, 0.3, 0.0, 0.0, 0.5])
    ref = ReferenceSpec("pose", target=tuple(panda.ee_pose(q1).tolist()), ramp=1.0)
    loop = build_loop(LoopSpec(reference=ref, route="joint", observer=True), robot=panda)
    assert loop.route.route == "joint" and loop.posture is not None
    assert loop.observer is loop.controller.observer
    np.testing.assert_allclose(np.abs(loop.trajectory(0.0).x_d), np.abs(x0), atol=1e-12)
    back = loop.route_to(q1, x0, ramp=1.0, route="screw")
    assert back.route.route == "screw" and back.posture is None
    assert back.observer is loop.observer and back.controller is not loop.controller
    screw = build_loop(LoopSpec(reference=ref), robot=panda)
    assert screw.route.route == "screw" and screw.observer is None
