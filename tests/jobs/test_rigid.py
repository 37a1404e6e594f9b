"""The rigid-body job from Python (``jobs/rigid.py``, behind ``dq-taskspace rigid``)."""

from __future__ import annotations

import pytest

from dq_taskspace import InvalidInput
from dq_taskspace.jobs.rigid import MAX_STEPS, TRACE_POINTS, RigidSpec, run_rigid


def test_regulation_from_the_papers_start_reaches_minus_identity() -> None:
    res = run_rigid(RigidSpec(duration=40.0, dt=5e-3))
    s = res.summary
    assert s["converged"] and s["equilibrium"] == "-" and s["final_log_norm"] < 1e-6
    assert len(s["t"]) == len(s["dq"]) == TRACE_POINTS
    assert s["t"][-1] == pytest.approx(40.0) and res.simulation.t[-1] == pytest.approx(40.0)


def test_line_tracking_starts_at_the_fig2_pose() -> None:
    res = run_rigid(RigidSpec(reference="line", duration=40.0, dt=1e-2))
    assert res.simulation.x[0].tolist() == [1.0, 0.0, 0.0, 0.0, 0.0, -2.0, 0.0, 0.0]
    assert res.summary["equilibrium"] == "+" and res.summary["converged"]


@pytest.mark.parametrize(
    ("kw", "name"),
    [({"dt": 2.0, "duration": 1.0}, "--dt"), ({"dt": 1e-6, "duration": 100.0}, "--duration")],
)
def test_spec_validates_the_step_count_when_built(kw, name) -> None:
    with pytest.raises(InvalidInput) as ei:
        RigidSpec(**kw)
    assert ei.value.name == name
    assert 100.0 / 1e-6 > MAX_STEPS


@pytest.mark.parametrize("reference", [None, "line"])
def test_backends_give_the_same_summary(reference) -> None:
    """``backend``: native by default (when built), the same summary as the Python loop to
    round-off; the summary says which ran. Without the module this skips, unless
    ``DQ_REQUIRE_NATIVE=1`` (CI) makes that a failure."""
    import os

    from dq_taskspace.native import native_available, unavailable_reason

    if not native_available():
        if os.environ.get("DQ_REQUIRE_NATIVE") == "1":
            pytest.fail(f"DQ_REQUIRE_NATIVE=1 but the native module is unavailable: "
                        f"{unavailable_reason()}")  # fmt: skip
        pytest.skip(f"native module unavailable: {unavailable_reason()}")
    kw = {"reference": reference, "duration": 8.0, "law": "se3", "twist0": (0.3, 0, 0, 0, 0.1, 0)}
    a = run_rigid(RigidSpec(backend="python", **kw))
    b = run_rigid(RigidSpec(**kw))
    assert a.summary["backend"] == a.backend == "python"
    assert b.summary["backend"] == b.backend == "native"
    for key, va in a.summary.items():
        vb = b.summary[key]
        if key == "backend":
            continue
        if isinstance(va, float) or hasattr(va, "shape"):
            assert vb == pytest.approx(va, rel=1e-9, abs=1e-12), key
        else:
            assert vb == va, key


def test_spec_refuses_an_unknown_backend() -> None:
    with pytest.raises(InvalidInput, match="backend: expected one of native, python, got 'gpu'"):
        RigidSpec(backend="gpu")
