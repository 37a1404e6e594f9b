"""The native backend's Python API refuses bad input with the package's errors (issue 23 item 8:
``NativeController.step`` raised ValueError/TypeError, ``__call__(0, None)`` AttributeError,
``rigid_simulate(n_steps=10**12)`` MemoryError)."""

from __future__ import annotations

import numpy as np
import pytest

from dq_taskspace.errors import DQTaskspaceError, InvalidInput
from dq_taskspace.native import native_available

pytestmark = pytest.mark.skipif(not native_available(), reason="the native module is not built")


@pytest.fixture(scope="module")
def ctrl():
    from dq_taskspace.jobs.loop import LoopSpec, build_loop

    return build_loop(LoopSpec(robot="panda")).controller


@pytest.mark.parametrize(
    ("t", "q", "v", "needle"),
    [
        (0.0, np.zeros(3), np.zeros(7), "shape (7,)"),
        (0.0, np.zeros((7, 2)), np.zeros(7), "shape (7,)"),
        (0.0, "q", np.zeros(7), "got (float, str, ndarray)"),
        ("t", np.zeros(7), np.zeros(7), "got (str, ndarray, ndarray)"),
        (0.0, None, None, "shape (7,)"),
    ],
)
def test_step_refuses_bad_input_with_invalid_input(ctrl, t, q, v, needle) -> None:
    with pytest.raises(InvalidInput, match=r"^step: ") as info:
        ctrl.step(t, q, v)
    assert needle in str(info.value)
    with pytest.raises(InvalidInput):
        ctrl.step_raw(t, q, v)


def test_step_with_nan_gives_a_finite_safe_torque(ctrl) -> None:
    tau = ctrl.step(0.0, np.full(7, np.nan), np.zeros(7))
    assert np.all(np.isfinite(tau)) and ctrl.status == "fallback:nonfinite_input"


def test_call_without_a_state_is_invalid_input(ctrl) -> None:
    with pytest.raises(InvalidInput, match=r"^state: expected a State \(with q and v\), got None"):
        ctrl(0, None)


def test_state_terms_refuses_bad_shapes(ctrl) -> None:
    with pytest.raises(DQTaskspaceError):
        ctrl.state_terms(np.zeros(2), np.zeros(7))


def test_rigid_simulate_refuses_a_huge_run_before_allocating() -> None:
    from dq_taskspace.laws import make_law
    from dq_taskspace.native import RIGID_MAX_STEPS, rigid_simulate

    x = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
    with pytest.raises(InvalidInput, match=r"^n_steps: at most 20,000,000 steps, got 1,000,000,"):
        rigid_simulate(make_law("dq", 1, 1), x, np.zeros(6), 10**12, 1e-3, x)
    assert RIGID_MAX_STEPS == 20_000_000
    log = rigid_simulate(make_law("dq", 1, 1), x, np.zeros(6), 3, 1e-3, x)
    assert log.t.shape == (4,)
