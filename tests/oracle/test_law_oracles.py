"""The compiled core's laws and the Python path's laws against the readable oracles of
:mod:`law_oracles`, on random states (hypothesis), parametrised over the four laws.

The core's law is read through :func:`dq_taskspace.native.rigid_simulate` with no step: its
row 0 is the law's output at the initial pose and twist for the reference at t = 0 (a circle
or a line of random size and orientation, so the reference twist and its derivative are not
zero). States whose error is within 1e-3 of a half turn are left out (there the short sheet,
and log3's axis, are a tie broken by round-off).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from law_oracles import ORACLES

from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.laws import make_law
from dq_taskspace.native import native_available, rigid_simulate
from dq_taskspace.trajectories.trajectory import make_trajectory

LAWS = tuple(ORACLES)
TOL = 1e-9  # relative to the largest term of the output


@st.composite
def unit_pose(draw) -> np.ndarray:
    q = np.array(draw(st.lists(st.floats(-1, 1), min_size=4, max_size=4)))
    assume(np.linalg.norm(q) > 0.1)
    t = np.array(draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3)))
    return dq.dq_from_rt(q / np.linalg.norm(q), t)


vec6 = st.lists(st.floats(-2, 2), min_size=6, max_size=6).map(np.array)
gains = st.lists(st.floats(0.5, 50), min_size=6, max_size=6).map(np.array)


@st.composite
def reference(draw):
    """A circle, figure eight or line from a random pose, sampled at t = 0."""
    kind = draw(st.sampled_from(["circle", "figure8", "line"]))
    return make_trajectory(
        kind,
        draw(unit_pose()),
        radius=draw(st.floats(0.05, 0.5)),
        period=draw(st.floats(1.0, 10.0)),
        tilt=draw(st.floats(-1.0, 1.0)),
        plane=draw(st.sampled_from(["xy", "yz", "xz"])),
        velocity=tuple(draw(st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3))),
        ramp=0.0,
    )


def _clear_of_half_turn(x: np.ndarray, x_d: np.ndarray) -> bool:
    return abs(dq.dq_error(x_d, x)[0]) > 1e-3


def _close(a: np.ndarray, b: np.ndarray) -> None:
    scale = max(1.0, float(np.max(np.abs(b))))
    np.testing.assert_allclose(a, b, rtol=0, atol=TOL * scale)


@pytest.mark.parametrize("law", LAWS)
@settings(max_examples=150, deadline=None)
@given(x=unit_pose(), twist=vec6, x_d=unit_pose(), twist_d=vec6, dtwist_d=vec6, kp=gains,
       kd=gains)  # fmt: skip
def test_the_python_law_is_the_oracle(law, x, twist, x_d, twist_d, dtwist_d, kp, kd) -> None:
    from dq_taskspace.laws.base import Reference

    assume(_clear_of_half_turn(x, x_d))
    out = make_law(law, kp, kd).compute(x, twist, Reference(x_d, twist_d, dtwist_d))
    _close(out.accel, ORACLES[law](x, twist, x_d, twist_d, dtwist_d, kp, kd))


@pytest.mark.skipif(not native_available(), reason="the native module is not built")
@pytest.mark.parametrize("law", LAWS)
@settings(max_examples=150, deadline=None)
@given(x=unit_pose(), twist=vec6, ref=reference(), kp=gains, kd=gains)
def test_the_compiled_law_is_the_oracle(law, x, twist, ref, kp, kd) -> None:
    r = ref(0.0)
    assume(_clear_of_half_turn(x, r.x_d))
    log = rigid_simulate(make_law(law, kp, kd), x, twist, 0, 1e-3, ref)
    _close(log.accel[0], ORACLES[law](x, twist, r.x_d, r.twist_d, r.dtwist_d, kp, kd))


def test_the_oracle_catches_a_wrong_sign() -> None:
    """The check can fail: the dq law with its printed λ sign (eq. 29/35) on the long sheet
    is not the oracle."""
    from dq_taskspace.laws.base import Reference

    x = dq.dq_from_rt([-0.8, 0.6, 0.0, 0.0], [0.1, 0.0, 0.0])  # 1.3 rad about x, w < 0
    x_d = dq.dq_from_rt([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    assert dq.dq_error(x_d, x)[0] < -1e-3  # λ = −1
    z = np.zeros(6)
    wrong = make_law("dq", 2.0, 1.0, sign="paper").compute(x, z, Reference(x_d, z, z)).accel
    right = ORACLES["dq"](x, z, x_d, z, z, np.full(6, 2.0), np.full(6, 1.0))
    assert np.max(np.abs(wrong - right)) > 0.1
