"""The plant's measurement noise (PlantSpec.noise, ``--plant-noise``): the compiled loop draws
the Python loop's noise, both plants take it, the JSON says it, and the rate stays bounded."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from dq_taskspace import InvalidInput
from dq_taskspace.jobs.loop import LoopSpec, build_loop
from dq_taskspace.sim.plant import PlantSpec


def test_the_compiled_loop_sees_the_python_loop_s_noise() -> None:
    """The same seeded noise reaches the controller on both backends: the same run to round-off
    (and not the noiseless one)."""
    spec = LoopSpec(robot="panda", plant=PlantSpec(noise=True), torque_rate=True)
    logs = {b: build_loop(replace(spec, backend=b)).run(0.2) for b in ("python", "native")}
    np.testing.assert_allclose(logs["native"].tau, logs["python"].tau, rtol=0, atol=1e-7)
    quiet = build_loop(LoopSpec(robot="panda", torque_rate=True)).run(0.2)
    assert np.abs(logs["native"].tau - quiet.tau).max() > 1e-3
    assert build_loop(spec).simulator.noise_v == 0.002  # robots/panda.toml [plant] noise_v


def test_noise_values_and_flags() -> None:
    from dq_taskspace.cli import build_parser
    from dq_taskspace.cli._plant import plant_spec_from_args
    from dq_taskspace.robot.model import load_robot

    robot = load_robot("panda")
    assert PlantSpec().noise_of(robot) == (0.0, 0.0)
    assert PlantSpec(noise=True).noise_of(robot) == (1.4e-6, 0.002)
    assert PlantSpec("mujoco", noise_v=0.01).noise_of(robot) == (1.4e-6, 0.01)
    with pytest.raises(InvalidInput, match="plant_noise_q"):
        PlantSpec(noise_q=-1.0)
    args = build_parser().parse_args(["track", "--plant-noise-v", "0.005"])
    assert plant_spec_from_args(args).noise_of(robot) == (1.4e-6, 0.005)
    args = build_parser().parse_args(["track", "--plant-noise-q", "nan"])
    with pytest.raises(InvalidInput, match="--plant-noise-q"):
        plant_spec_from_args(args)


@pytest.mark.parametrize("plant", ["pinocchio", "mujoco"])
def test_with_noise_the_rate_holds_and_the_json_says_so(plant: str) -> None:
    """A short circle with the Panda's noise and the rate rows: every step within 1,000 N·m/s
    (the noise alone asks for more), and the JSON has the plant's noise and the rate figures."""
    from dq_taskspace.jobs.track import TrackSpec, run_track, track_json

    spec = TrackSpec(duration=0.5, plant=PlantSpec(plant, noise=True), torque_rate=True)
    d = track_json(run_track(spec, swept=False))
    assert d["plant"]["noise_v_rad_s"] == 0.002 and d["plant"]["kind"] == plant
    assert d["torque_rate_limit_nm_s"] == 1000.0
    assert d["torque_rate_violations"] == 0
    assert 500.0 < d["torque_rate_max_nm_s"] <= 1000.0 * (1 + 1e-6)
    off = track_json(run_track(TrackSpec(duration=0.5, plant=PlantSpec(plant, noise=True),
                                         torque_rate=False),
                               swept=False))  # fmt: skip
    assert off["torque_rate_violations"] > 0  # without the rows the noise breaks the limit
