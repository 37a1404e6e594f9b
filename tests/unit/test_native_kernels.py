"""The compiled core's two copies of its vector kernels give the same results bit for bit.

``native/src/common.hpp``: the QP's cost (``qp_data``), the joint-limit rows under a torque
rate (``JointLimits::rated_rows``), the closed form and its own checks (``closed_form``,
``unconstrained``), the law's error terms and the planar reference are compiled twice, for the
baseline x86-64 and for AVX2, the copy chosen when the module loads (``_core.KERNELS``;
``DQ_TASKSPACE_NO_AVX2=1`` picks the baseline). Both copies do the same
operations lane by lane, without FMA or reassociation, so a controller must return the same
torques, statuses and iteration counts from either, on the circle's closed loop (the closed
form every step) and on random states where the bounds bind (the dense active set, OSQP; the
joint limits' own formula near a limit).

Without the module these tests skip, unless ``DQ_REQUIRE_NATIVE=1`` makes that a failure; on a
CPU without AVX2 there is one copy only and the comparison skips.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dq_taskspace.native import native_available, unavailable_reason

if not native_available():
    if os.environ.get("DQ_REQUIRE_NATIVE") == "1":
        raise RuntimeError(f"DQ_REQUIRE_NATIVE=1 but the native module is unavailable: "
                           f"{unavailable_reason()}")  # fmt: skip
    pytest.skip(f"native module unavailable: {unavailable_reason()}", allow_module_level=True)

# runs in a child process (the copy is chosen once, when the module loads): steps a native
# controller as the jobs run it over two state sets and saves what it returned
_RUN = r"""
import sys
import numpy as np
from dq_taskspace.jobs.loop import LoopSpec, build_loop
from dq_taskspace.native import native_controller
from dq_taskspace.native.loader import load_core
from dq_taskspace.robot.model import load_robot

out = sys.argv[1]
rows = {"kernels": np.array(load_core()[0].KERNELS)}
# (state set, torque scale, torque-rate rows, speed scale [rad/s])
for name, scale, rate, speed in (("circle", 1.0, True, 0.0), ("bound", 0.3, False, 1.5),
                                 ("limits", 1.0, True, 0.3)):
    robot = load_robot("panda").variant(torque_scale=scale)
    spec = LoopSpec(robot="panda", law="dq", backend="python", torque_rate=rate)
    ctrl = native_controller(build_loop(spec, robot=robot).controller, unconstrained_first=True)
    if name == "circle":  # the closed loop's own states
        log = build_loop(LoopSpec(robot="panda", law="dq", backend="native"), robot=robot).run(1.0)
        ts, qs, vs = log.t, log.q, log.v
    else:  # random states near the joint limits: the bounds bind
        rng = np.random.default_rng(3)
        qs = np.array([robot.random_configuration(rng, margin=0.02) for _ in range(400)])
        vs = rng.normal(scale=speed, size=qs.shape)
        ts = 1e-3 * np.arange(len(qs))
    tau, status, iters = [], [], []
    for t, q, v in zip(ts, qs, vs):
        tau.append(ctrl.step(float(t), q, v))
        status.append(ctrl.last_qp.status)
        iters.append(ctrl.last_qp.iterations)
    rows[name + "_tau"] = np.array(tau)
    rows[name + "_status"] = np.array(status)
    rows[name + "_iterations"] = np.array(iters)
np.savez(out, **rows)
"""


def _run(tmp_path: Path, baseline: bool) -> dict[str, np.ndarray]:
    out = tmp_path / ("baseline.npz" if baseline else "default.npz")
    env = dict(os.environ)
    env.pop("DQ_TASKSPACE_NO_AVX2", None)
    if baseline:
        env["DQ_TASKSPACE_NO_AVX2"] = "1"
    subprocess.run([sys.executable, "-c", _RUN, str(out)], env=env, check=True, timeout=600)
    with np.load(out) as z:
        return {k: z[k] for k in z.files}


def test_the_avx2_and_the_baseline_kernels_return_the_same_torques_bit_for_bit(tmp_path) -> None:
    default, baseline = _run(tmp_path, False), _run(tmp_path, True)
    assert str(baseline["kernels"]) == "baseline"
    if str(default["kernels"]) != "avx2":
        pytest.skip("this CPU has no AVX2: the module has one copy of its kernels")
    for name in ("circle", "bound", "limits"):
        a, b = default[name + "_tau"], baseline[name + "_tau"]
        assert a.shape == b.shape and len(a) > 300
        assert np.all(np.isfinite(a))
        assert np.array_equal(a, b), (name, np.abs(a - b).max())
        assert np.array_equal(default[name + "_status"], baseline[name + "_status"]), name
        assert np.array_equal(default[name + "_iterations"], baseline[name + "_iterations"]), name
    # the state sets reach the paths the kernels serve: the closed form on every step of the
    # circle; solves (the dense active set, OSQP) where the torque bounds bind; the rated joint
    # limits' own formula (joints near a limit) under OSQP, whose iteration counts and statuses
    # follow every bit of the rows
    assert np.all(default["circle_status"] == "solved")
    assert np.all(default["circle_iterations"] == 0)
    assert np.sum(np.char.startswith(default["bound_status"], "solved")) > 150
    assert np.mean(default["limits_iterations"] > 0) > 0.5
