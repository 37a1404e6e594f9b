"""The Python API raises only the documented exceptions (issue 16, item 11).

README "Reliability": every public entry point raises a :class:`DQTaskspaceError` subclass for
bad input. hypothesis calls every public name of ``dq_taskspace.__all__`` that can be called
(classes and functions), and the public methods of the objects they make (DualQuaternion,
Robot, TorqueQP, Trajectory, Simulator), with NaN, None, wrong shapes, wrong types (strings,
dicts, complex numbers, bools, numpy integers...) in every argument position; any exception
other than a ``DQTaskspaceError`` fails the test. Success is allowed (some constructors take
anything, e.g. the NamedTuple result types), as long as nothing else escapes.

Not covered, by documentation: ``Law.compute`` (the hot path, "no validation, plain-float
math"). The regression cases of the issue are listed explicitly below as well.
"""

from __future__ import annotations

import inspect
import itertools
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dq_taskspace
from dq_taskspace import DQTaskspaceError

#: values none of the public entry points can accept for a pose, a vector, a robot...
SCALARS = [None, np.nan, np.inf, -np.inf, "panda", "", b"x", {}, [], (),
           True, 1j, np.int64(3), -1, 0, 1e300, object()]  # fmt: skip
ARRAYS = [np.full(8, np.nan), np.zeros(3), np.zeros((2, 3, 4)), np.ones(8) * 1j,
          np.array(["a"] * 8), np.array([None] * 8, dtype=object),
          np.zeros(0), [1, 2, "x"], [[1, 2], [3]], np.full(6, np.inf),
          np.zeros(7), np.zeros(6) + 1e300]  # fmt: skip
bad = st.one_of(st.sampled_from(SCALARS), st.sampled_from(ARRAYS))

_SKIP = {"__version__"}


def _callables() -> list[tuple[str, object]]:
    out = []
    for name in dq_taskspace.__all__:
        if name in _SKIP:
            continue
        obj = getattr(dq_taskspace, name)
        if inspect.isclass(obj) and issubclass(obj, BaseException):
            continue
        if inspect.isabstract(obj) or getattr(obj, "_is_protocol", False):
            continue  # an interface, not an entry point
        if callable(obj):
            out.append((name, obj))
    return out


def _arity(fn) -> tuple[int, int]:
    """(required, all) positional parameters of ``fn``."""
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return 1, 1
    pos = [p for p in sig.parameters.values()
           if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]  # fmt: skip
    return sum(p.default is inspect.Parameter.empty for p in pos), len(pos)


def _draw_args(data, fn) -> list:
    """Bad values for the required positional parameters, and for one optional one."""
    need, total = _arity(fn)
    k = data.draw(st.integers(need, min(total, need + 1)))
    return [data.draw(bad) for _ in range(k)]


def _call(fn, args) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # warnings are not exceptions here
        try:
            fn(*args)
        except DQTaskspaceError:
            pass


CALLABLES = _callables()
FUZZ = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip


def test_every_public_callable_is_covered() -> None:
    names = {n for n, _ in CALLABLES}
    assert {"DualQuaternion", "Robot", "TorqueQP", "Simulator", "run_track", "load_robot",
            "make_law", "make_trajectory", "swept_volume", "TrackSpec"} <= names  # fmt: skip


@pytest.mark.parametrize("name, fn", CALLABLES, ids=[n for n, _ in CALLABLES])
@FUZZ
@given(data=st.data())
def test_public_callables_raise_only_documented_errors(name, fn, data) -> None:
    _call(fn, _draw_args(data, fn))


# ---------------------------------------------------------------------------------------------
# methods of the objects the public names make
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def objects():
    from dq_taskspace import DualQuaternion, Simulator, TorqueQP, load_robot, make_trajectory
    from dq_taskspace.control.controller import GravityCompensation

    robot = load_robot("panda")
    x0 = robot.state(robot.q_home, np.zeros(robot.nv)).x
    return {
        "dq": DualQuaternion.identity(),
        "robot": robot,
        "qp": TorqueQP(robot, dt=1e-3),
        "trajectory": make_trajectory("circle", x0),
        "simulator": Simulator(robot, GravityCompensation(robot), dt=1e-3),
    }


METHODS = [
    ("dq", m) for m in ("log", "log_screw", "ad", "sclerp", "equivalent", "transform_points",
                        "to_se3", "to_xyzquat", "matrix", "normalized", "exp", "exp_screw",
                        "from_rt", "from_se3", "from_xyzquat", "identity", "stack")
] + [
    ("robot", m) for m in ("state", "check_qv", "ee_pose", "gravity", "random_configuration",
                           "variant")
] + [("qp", "solve"), ("trajectory", "sample"), ("trajectory", "__call__"),
     ("simulator", "run")]  # fmt: skip


@pytest.mark.parametrize("owner, method", METHODS, ids=[f"{o}.{m}" for o, m in METHODS])
@FUZZ
@given(data=st.data())
def test_public_methods_raise_only_documented_errors(objects, owner, method, data) -> None:
    _call(getattr(objects[owner], method), _draw_args(data, fn=getattr(objects[owner], method)))


# ---------------------------------------------------------------------------------------------
# the cases of the issue, one by one
# ---------------------------------------------------------------------------------------------


def test_issue_cases(objects) -> None:
    from dq_taskspace import DualQuaternion, InvalidInput, InvalidPose, TrackSpec, run_track

    robot, qp = objects["robot"], objects["qp"]
    with pytest.raises(InvalidInput, match="spec: expected a TrackSpec"):
        run_track(None)
    with pytest.raises(InvalidInput, match="robot: expected a Robot"):
        run_track(TrackSpec(duration=0.01), robot="panda")
    with pytest.raises(InvalidInput, match=r"the given robot is 'panda' .* spec.robot is 'ur5'"):
        run_track(TrackSpec(robot="ur5", duration=0.01), robot=robot)
    spec = TrackSpec(seed=np.int64(1), delay=np.int64(1), log_every=np.int64(2))
    assert (spec.seed, spec.delay, spec.log_every) == (1, 1, 2)
    with pytest.raises(InvalidPose, match=r"from_se3: expected a pinocchio\.SE3"):
        DualQuaternion.from_se3(None)
    with pytest.raises(InvalidInput, match=r"q must have shape \(7,\), got \(3,\)"):
        robot.state(np.zeros(3), np.zeros(7))
    with pytest.raises(InvalidInput, match=r"q must have shape \(7,\), got \(\)"):
        robot.state(None, None)
    with pytest.raises(InvalidInput, match="q must be finite"):
        robot.state(np.full(7, np.nan), np.zeros(7))
    s = robot.state(robot.q_home, np.zeros(7))
    with pytest.raises(InvalidInput, match="accel_des: expected 6 numbers"):
        qp.solve(s, np.zeros(3))
    with pytest.raises(InvalidPose, match="to_xyzquat: not a unit dual quaternion"):
        DualQuaternion([2, 0, 0, 0, 0, 0, 0, 0]).to_xyzquat()
    with pytest.raises(InvalidPose, match="is complex, expected real numbers"):
        DualQuaternion(np.array([1j, 0, 0, 0, 0, 0, 0, 0]))


#: Found open by the hypothesis tests above at the end of the issue-16 round (strict xfail
#: until fixed; docs/reliability.md §7).
FORMERLY_OPEN = ["Box", "Robot", "TorqueQP", "make_trajectory", "swept_volume", "dq.identity",
                 "dq.stack", "robot.random_configuration", "robot.ee_pose", "robot.gravity",
                 "trajectory.sample", "trajectory.__call__"]  # fmt: skip


@pytest.mark.parametrize("name", FORMERLY_OPEN)
def test_formerly_open_entry_points_take_every_bad_value(objects, name) -> None:
    """Not a sample: every bad value in every position (each one and each pair of the
    positional parameters that hypothesis draws)."""
    owner, _, method = name.rpartition(".")
    fn = getattr(objects[owner], method) if owner else dict(CALLABLES)[name]
    need, total = _arity(fn)
    values = SCALARS + ARRAYS
    for k in range(need, min(total, need + 1) + 1):
        for args in itertools.product(values, repeat=k):
            _call(fn, list(args))


def test_formerly_open_entry_points(objects) -> None:
    """The 12 entry points this test found letting a TypeError/ValueError/AttributeError out
    (docs/reliability.md §7), one bad input each, with the message naming the value."""
    from dq_taskspace import (
        Box,
        DualQuaternion,
        InvalidInput,
        InvalidPose,
        Robot,
        TorqueQP,
        make_trajectory,
        swept_volume,
    )

    robot, traj = objects["robot"], objects["trajectory"]
    with pytest.raises(InvalidInput, match=r"Box size: expected 3 numbers, got 'panda'"):
        Box("panda")
    with pytest.raises(InvalidInput, match=r"placement: expected a DualQuaternion"):
        Box((0.1, 0.1, 0.1), np.zeros(3))
    with pytest.raises(InvalidInput, match=r"config: expected a RobotConfig .* got str 'panda'"):
        Robot("panda")
    with pytest.raises(InvalidInput, match=r"robot: expected a Robot .* got NoneType None"):
        TorqueQP(None)
    with pytest.raises(InvalidInput, match=r"trajectory: unknown kind array"):
        make_trajectory(np.full(8, np.nan), np.zeros(8))
    with pytest.raises(InvalidInput, match=r"voxel: expected a number, got None"):
        swept_volume(Box((0.1, 0.1, 0.1)), DualQuaternion.identity(), None)
    with pytest.raises(InvalidInput, match=r"identity: shape must be a tuple of integers"):
        DualQuaternion.identity(None)
    with pytest.raises(InvalidInput, match=r"identity: shape: expected an integer >= 0, got -1"):
        DualQuaternion.identity((2, -1))
    assert DualQuaternion.identity(np.int64(3)).coeffs.shape == (3, 8)
    with pytest.raises(InvalidPose, match=r"stack: expected a non-empty sequence .* got 3"):
        DualQuaternion.stack(3)
    with pytest.raises(InvalidInput, match=r"rng: expected a Generator .* got int 0"):
        robot.random_configuration(0)
    with pytest.raises(InvalidInput, match=r"margin: expected a finite number in \[0, "):
        robot.random_configuration(np.random.default_rng(0), 1e300)
    for method in (robot.ee_pose, robot.gravity):
        with pytest.raises(InvalidInput, match="q must be finite") as e:
            method(np.full(7, np.nan))
        assert e.value.name == "q"
        with pytest.raises(InvalidInput, match=r"q must have shape \(7,\), got \(3,\)"):
            method(np.zeros(3))
        with pytest.raises(InvalidInput, match=r"q must be real numbers"):
            method(np.ones(7) * 1j)
    with pytest.raises(InvalidInput, match=r"t: expected a number, got 'panda'"):
        traj("panda")
    with pytest.raises(InvalidInput, match=r"t: must be finite, got inf"):
        traj(np.inf)
    with pytest.raises(InvalidInput, match=r"ts must be finite"):
        traj.sample([0.0, np.nan])
    with pytest.raises(InvalidInput, match=r"ts must be numbers, got list \[1, 2, 'x'\]"):
        traj.sample([1, 2, "x"])
    # the checked and the unchecked path give the same reference
    for t in (0.0, 0.37, 2.0):
        a, b = traj(t), traj._at(t)
        assert all(np.array_equal(u, w) for u, w in zip(a, b, strict=True))
    x, _, _ = traj.sample(np.array([0.37]))
    np.testing.assert_allclose(x[0], traj(0.37).x_d, atol=1e-12)
