"""Which backend a job runs, and what it says about it (issue 19 item 5, issue 23 item 10).

A user's own law or constraint runs on the Python path: the JSON says ``"backend": "python"``
and its ``notes`` (and the table's backend row) say why; an explicit ``backend="native"`` that
cannot be honoured is the package's InvalidInput (exit 2, one line, on the command line).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from dq_taskspace.cli import main
from dq_taskspace.control.controller import TaskSpaceController
from dq_taskspace.errors import InvalidInput, NativeUnsupported
from dq_taskspace.jobs.track import TrackSpec, run_track, summary_table, track_json
from dq_taskspace.laws import DQLaw, Law, LawOutput, make_law
from dq_taskspace.laws import Setpoint as Reference
from dq_taskspace.native import native_available, native_controller
from dq_taskspace.qp.constraints import Constraint, ConstraintRows, default_constraints
from dq_taskspace.qp.torque_qp import TorqueQP
from dq_taskspace.trajectories.trajectory import make_trajectory

pytestmark = pytest.mark.skipif(not native_available(), reason="the native module is not built")


class _OwnLaw(Law):
    """A user's own law (a Law subclass with its own compute; here the dq law's output)."""

    name = "own"

    def __init__(self, kp, kd) -> None:
        super().__init__(kp, kd)
        self.inner = DQLaw(kp, kd)

    def compute(self, x: np.ndarray, twist: np.ndarray, ref: Reference) -> LawOutput:
        return self.inner.compute(x, twist, ref)


class _OverridingDQ(DQLaw):
    """A built-in law whose maths a subclass changes: the core cannot run it."""

    def compute(self, x: np.ndarray, twist: np.ndarray, ref: Reference) -> LawOutput:
        out = super().compute(x, twist, ref)
        return out._replace(accel=0.5 * out.accel)


class _NoRows(Constraint):
    """A user's own constraint (no rows)."""

    name = "mine"

    def setup(self, robot, dt: float) -> int:
        return 0

    def compute(self, state, out: ConstraintRows) -> ConstraintRows:
        return out


def test_a_users_law_runs_on_python_and_says_why(panda) -> None:
    res = run_track(TrackSpec(law=_OwnLaw, duration=0.05), robot=panda, swept=False)
    out = track_json(res)
    assert out["backend"] == "python"
    assert out["notes"][0] == "python backend: the law _OwnLaw has no native_config (a Python law)"
    row = next(line for line in summary_table(res).splitlines() if line.startswith("backend"))
    assert row.split(None, 1)[1] == "python (the law _OwnLaw has no native_config (a Python law))"
    # the same law through the API with an explicit native backend: refused, naming why
    with pytest.raises(InvalidInput, match=r"^backend: native cannot run this loop: the law _Own"):
        run_track(TrackSpec(law=_OwnLaw, duration=0.05, backend="native"), robot=panda)


def test_a_built_in_runs_native_with_no_note(panda) -> None:
    res = run_track(TrackSpec(duration=0.05), robot=panda, swept=False)
    out = track_json(res)
    assert out["backend"] == "native" and res.backend_note is None
    assert not any(n.startswith("python backend") for n in out["notes"])
    row = next(line for line in summary_table(res).splitlines() if line.startswith("backend"))
    assert row.split() == ["backend", "native"]


def test_a_subclass_that_overrides_the_maths_is_named(panda) -> None:
    with pytest.raises(NativeUnsupported, match=r"^_OverridingDQ overrides DQLaw.compute"):
        _OverridingDQ(1.0, 1.0).native_config()
    res = run_track(TrackSpec(law=_OverridingDQ, duration=0.05), robot=panda, swept=False)
    assert res.backend == "python" and "overrides DQLaw.compute" in res.notes[0]


def test_a_users_constraint_is_named(panda) -> None:
    x0 = panda.ee_pose(panda.q_home)
    qp = TorqueQP(panda, constraints=[*default_constraints(), _NoRows()])
    ctrl = TaskSpaceController(panda, make_law("dq", 1.0, 1.0), make_trajectory("circle", x0), qp)
    with pytest.raises(NativeUnsupported, match=r"constraint 'mine' \(_NoRows\) has no native_c"):
        native_controller(ctrl)


def test_track_daqp_native_exits_2_and_the_default_notes_it(capsys, tmp_path) -> None:
    code = main(["track", "--duration", "0.05", "--quiet", "--solver", "daqp",
                 "--backend", "native"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert "backend: native cannot run this loop" in err and "'daqp'" in err
    path = tmp_path / "t.json"
    code = main(["track", "--duration", "0.05", "--solver", "daqp", "--json", str(path)])
    captured = capsys.readouterr()
    doc = json.loads(path.read_text())
    assert code == 0 and doc["backend"] == "python"
    assert doc["notes"][0] == "python backend: the native step solves with OSQP only, not 'daqp'"
    assert "note: python backend: the native step solves with OSQP only" in captured.err
    assert "backend" in captured.out and "python (the native step solves" in captured.out


def test_soak_says_why_it_ran_python() -> None:
    from dq_taskspace.jobs.soak import SoakSpec, run_soak, soak_json

    doc = soak_json(run_soak(SoakSpec(minutes=0.005, law=_OwnLaw, hold=0.3, ramp=0.2)))
    assert doc["backend"] == "python"
    assert doc["notes"] == ["python backend: the law _OwnLaw has no native_config (a Python law)"]
    native = soak_json(run_soak(SoakSpec(minutes=0.005, hold=0.3, ramp=0.2)))
    assert native["backend"] == "native" and native["notes"] == []
