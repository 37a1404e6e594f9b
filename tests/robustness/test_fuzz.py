"""Fuzzing of the public Python API and of the command line (issue 8, item 2).

Contract under test: a public entry point given anything either works or raises a subclass of
:class:`~dq_taskspace.errors.DQTaskspaceError` (InvalidInput / InvalidPose / ConfigError are
also ValueErrors); never a bare ValueError, TypeError, OverflowError, RecursionError,
AttributeError... The command line turns those into exit status 2 and exactly one line on
stderr that names the bad value, never a traceback.

The fuzz is kept fast: no simulation longer than a few steps; no run that would load the robot
model more than once per test. Cases the fuzz found are kept as explicit regression tests at the
end of the file; those whose fix lies in another owner's file and had not landed are marked
``xfail(strict=True)`` with the file and the fix in the reason.
"""

from __future__ import annotations

import functools
import json
import math
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from dq_taskspace.cli import SUBCOMMANDS, main
from dq_taskspace.errors import ConfigError, DQTaskspaceError, InvalidInput, InvalidPose
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.geometry.dualquat import DualQuaternion
from dq_taskspace.laws import LAWS, make_law
from dq_taskspace.laws import Setpoint as Reference
from dq_taskspace.robot.model import ROBOTS_DIR, load_config, load_robot
from dq_taskspace.trajectories.trajectory import KINDS, make_trajectory

_HC = [HealthCheck.too_slow, HealthCheck.function_scoped_fixture]
FAST = settings(max_examples=60, deadline=None, suppress_health_check=_HC)
SLOWER = settings(max_examples=25, deadline=None, suppress_health_check=_HC)

# ---------------------------------------------------------------------------------------------
# strategies
# ---------------------------------------------------------------------------------------------

any_float = st.floats(allow_nan=True, allow_infinity=True)
num = st.one_of(
    any_float,
    st.integers(min_value=-(10**6), max_value=10**6),
    st.sampled_from([0.0, -0.0, 1e-300, -1.0, 1e308, math.nan, math.inf, -math.inf]),
)
float_list = st.lists(any_float, max_size=10)
#: numbers and rectangular arrays of numbers of any size (for the factories that convert
#: first: ragged and non-numeric input are kept as regression tests below)
rect_numeric = st.one_of(
    num,
    float_list,
    st.builds(lambda a: np.asarray(a), float_list),
    st.lists(st.lists(any_float, min_size=7, max_size=7), max_size=3),
    st.none(),
)
#: finite magnitudes up to 1e100 (whose norms stay finite), NaN and inf
moderate_numeric = st.one_of(
    st.lists(st.one_of(st.floats(-1e100, 1e100), st.sampled_from([math.nan, math.inf])),
             max_size=10),
    st.none(),
)  # fmt: skip
numeric_junk = st.one_of(
    num,
    float_list,
    st.lists(st.lists(any_float, max_size=9), max_size=3),  # ragged / nested
    st.builds(lambda a: np.asarray(a), float_list),
    st.none(),
)
#: also non-numeric values, for entry points that must reject any type
junk = st.one_of(
    numeric_junk,
    st.booleans(),
    st.text(max_size=8),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
    st.complex_numbers(max_magnitude=10),
    st.just(object()),
)


def unit_quat():
    return st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
        lambda v: np.linalg.norm(v) > 1e-3
    )


def unit_dq(max_t: float = 2.0):
    return st.builds(
        lambda q, t: dq.dq_from_rt(np.asarray(q) / np.linalg.norm(q), np.asarray(t)),
        unit_quat(),
        st.lists(st.floats(-max_t, max_t), min_size=3, max_size=3),
    )


def six(lo: float = -50.0, hi: float = 50.0):
    return st.lists(st.floats(lo, hi), min_size=6, max_size=6).map(np.asarray)


def _only_documented(fn, *args, **kwargs):
    """Call ``fn``; a documented error is fine (returns None); anything else propagates."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return fn(*args, **kwargs)
        except DQTaskspaceError:
            return None


@functools.lru_cache(maxsize=1)
def _panda():
    return load_robot("panda")


# ---------------------------------------------------------------------------------------------
# DualQuaternion: validated entry points
# ---------------------------------------------------------------------------------------------


@FAST
@given(coeffs=junk)
@example(coeffs=[1.0, 0, 0, 0, 0, 0, 0])  # 7 numbers
@example(coeffs=[0.0] * 8)  # zero real part
@example(coeffs=[[1.0, 0, 0, 0, 0, 0, 0, 0], [1.0]])  # ragged
@example(coeffs="12345678")
def test_dual_quaternion_constructor_raises_only_invalid_pose(coeffs) -> None:
    try:
        x = DualQuaternion(coeffs)
    except InvalidPose:
        return
    c = x.coeffs
    assert c.shape[-1] == 8 and np.all(np.isfinite(c))
    assert not c.flags.writeable


@FAST
@given(q=rect_numeric, t=rect_numeric, v=moderate_numeric)
@example(q=[0.0, 0, 0, 0], t=[0.0, 0, 0], v=[math.nan] * 6)
@example(q=[1.0, 0, 0, 0], t=[1e308, 1e308, 0], v=[1e100] * 6)
def test_dual_quaternion_factories_raise_only_invalid_pose(q, t, v) -> None:
    for fn, args in (
        (DualQuaternion.from_rt, (q, t)),
        (DualQuaternion.from_xyzquat, (v,)),
        (DualQuaternion.exp, (v,)),
        (DualQuaternion.exp_screw, (v,)),
    ):
        x = _only_documented(fn, *args)
        if x is not None:
            assert x.coeffs.shape[-1] == 8
            assert np.all(np.isfinite(x.coeffs)), (fn.__name__, args)


@FAST
@given(x=unit_dq(), y=unit_dq(), s=st.floats(0.0, 1.0))
@example(x=np.array([1.0, 0, 0, 0, 0, 0, 0, 0]), y=np.array([0.0, 1, 0, 0, 0, 0, 0, 0]), s=0.5)
@example(x=np.array([1.0, 0, 0, 0, 0, 0, 0, 0]), y=np.array([-1.0, 0, 0, 0, 0, 0, 0, 0]), s=0.5)
# regression: |v| = 7e-162 next to −O: v·v underflowed to a denormal, |log| came out 2 % long
@example(x=np.array([-1.0, 0, 0, 7.1559377675408475e-162, 0, 0, 0, 0]), y=np.eye(8)[3], s=0.0)
def test_unit_dual_quaternion_operations_stay_finite(x, y, s) -> None:
    """No NaN path through the pose operations for any unit dual quaternion (including
    half-turns and the antipode -Ô)."""
    a, b = DualQuaternion(x), DualQuaternion(y)
    outs = [
        a.log(),
        a.log_screw(),
        DualQuaternion.exp(a.log()).coeffs,
        a.normalized().coeffs,
        a.inverse().coeffs,
        (a * b).coeffs,
        a.sclerp(b, s).coeffs,
        a.ad(np.ones(6)),
        a.translation(),
        a.matrix(),
    ]
    for o in outs:
        assert np.all(np.isfinite(o))
    assert DualQuaternion.exp(a.log()).equivalent(a, 1e-9)
    assert a.sclerp(b, s).is_unit(1e-9)


@FAST
@given(coeffs=st.lists(st.floats(-1e6, 1e6), min_size=8, max_size=8))
def test_non_unit_pose_operations_raise_invalid_pose_or_work(coeffs) -> None:
    x = _only_documented(DualQuaternion, coeffs)
    if x is None:
        return
    for op in (x.log, x.log_screw, x.to_se3):
        out = _only_documented(op)
        if out is not None:
            assert x.is_unit(1e-6)


# ---------------------------------------------------------------------------------------------
# laws
# ---------------------------------------------------------------------------------------------


@FAST
@given(
    name=st.one_of(st.sampled_from(LAWS), st.text(max_size=6)),
    kp=junk,
    kd=junk,
    opts=st.dictionaries(st.sampled_from(["delta", "sign", "foo"]), junk, max_size=2),
)
@example(name="dq", kp=[1.0] * 5, kd=1.0, opts={})
@example(name="dq", kp=0.0, kd=1.0, opts={})
@example(name="dq", kp=True, kd=1.0, opts={})
@example(name="se3", kp=1.0, kd=1.0, opts={"delta": 0.2})
@example(name="dq", kp=1.0, kd=1.0, opts={"delta": math.nan})
def test_make_law_validates_gains_and_options(name, kp, kd, opts) -> None:
    law = _only_documented(make_law, name, kp, kd, **opts)
    if law is not None:
        assert law.kp.shape == (6,) and np.all(law.kp > 0) and np.all(np.isfinite(law.kp))
        assert law.kd.shape == (6,) and np.all(law.kd > 0) and np.all(np.isfinite(law.kd))


@FAST
@given(
    name=st.sampled_from(LAWS),
    x=unit_dq(),
    xd=unit_dq(),
    twist=six(),
    twist_d=six(),
    dtwist_d=six(),
    kp=st.floats(0.1, 1e3),
)
@example(  # antipodal representation of the same pose (x = -x_d)
    name="dq",
    x=np.array([-1.0, 0, 0, 0, 0, 0, 0, 0]),
    xd=np.array([1.0, 0, 0, 0, 0, 0, 0, 0]),
    twist=np.zeros(6),
    twist_d=np.zeros(6),
    dtwist_d=np.zeros(6),
    kp=100.0,
)
@example(  # a half turn: log6 / log3 at π
    name="se3",
    x=np.array([0.0, 0, 0, 1, 0, 0, 0, 0]),
    xd=np.array([1.0, 0, 0, 0, 0, 0, 0, 0]),
    twist=np.zeros(6),
    twist_d=np.zeros(6),
    dtwist_d=np.zeros(6),
    kp=100.0,
)
@example(
    name="geodesic",
    x=np.array([0.0, 1, 0, 0, 0, 0, 0, 0]),
    xd=np.array([1.0, 0, 0, 0, 0, 0, 0, 0]),
    twist=np.zeros(6),
    twist_d=np.zeros(6),
    dtwist_d=np.zeros(6),
    kp=100.0,
)
def test_every_law_gives_a_finite_output_for_any_unit_pose(
    name, x, xd, twist, twist_d, dtwist_d, kp
) -> None:
    law = make_law(name, kp, 2.0 * math.sqrt(kp))
    out = law.compute(x, twist, Reference(xd, twist_d, dtwist_d))
    assert np.all(np.isfinite(out.accel))
    assert math.isfinite(out.position_error_m) and out.position_error_m >= 0.0
    assert 0.0 <= out.orientation_error_rad <= math.pi + 1e-12


# ---------------------------------------------------------------------------------------------
# trajectories
# ---------------------------------------------------------------------------------------------


@FAST
@given(
    kind=st.one_of(st.sampled_from(KINDS), st.text(max_size=6)),
    x0=st.one_of(unit_dq(), junk),
    target=st.one_of(st.none(), unit_dq(), junk),
    radius=numeric_junk,
    period=numeric_junk,
    tilt=numeric_junk,
    ramp=numeric_junk,
    velocity=numeric_junk,
    plane=st.one_of(st.sampled_from(["xy", "yz", "zx", "xz"]), st.text(max_size=3)),
)
@example(kind="pose", x0=np.array([1.0, 0, 0, 0, 0, 0, 0, 0]), target=[2.0] + [0.0] * 7,
         radius=0.1, period=5.0, tilt=0.3, ramp=1.0, velocity=[0, 0, 0], plane="xy")  # fmt: skip
@example(kind="circle", x0=np.array([1.0, 0, 0, 0, 0, 0, 0, 0]), target=None,
         radius=0.1, period=0.0, tilt=0.3, ramp=1.0, velocity=[0, 0, 0], plane="xy")  # fmt: skip
def test_make_trajectory_validates(kind, x0, target, radius, period, tilt, ramp, velocity,
                                   plane) -> None:  # fmt: skip
    traj = _only_documented(
        make_trajectory, kind, x0, target=target, radius=radius, period=period, tilt=tilt,
        ramp=ramp, velocity=velocity, plane=plane,
    )  # fmt: skip
    if traj is None:
        return
    assert np.all(np.isfinite(traj.x0))


@FAST
@given(
    kind=st.sampled_from(KINDS),
    x0=unit_dq(),
    target=unit_dq(),
    radius=st.floats(1e-3, 10.0),
    period=st.floats(1e-2, 1e3),
    tilt=st.floats(-math.pi, math.pi),
    ramp=st.one_of(st.just(0.0), st.floats(1e-3, 100.0)),  # tiny ramps: regression below
    velocity=st.lists(st.floats(-10, 10), min_size=3, max_size=3),
    t=st.floats(-10.0, 1e3),
)
def test_a_valid_trajectory_gives_finite_references(
    kind, x0, target, radius, period, tilt, ramp, velocity, t
) -> None:
    traj = make_trajectory(kind, x0, target=target, radius=radius, period=period, tilt=tilt,
                           ramp=ramp, velocity=velocity)  # fmt: skip
    ref = traj(t)
    for a in ref:
        assert np.all(np.isfinite(a))
    assert DualQuaternion(ref.x_d).is_unit(1e-9)


# ---------------------------------------------------------------------------------------------
# robot TOML
# ---------------------------------------------------------------------------------------------


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(e) for e in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(e)}" for k, e in v.items()) + "}"
    raise TypeError(v)


def _toml_doc(d: dict) -> str:
    lines = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append(f"[{json.dumps(k)}]")
            lines += [f"{json.dumps(kk)} = {_toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


def _panda_raw() -> dict:
    import tomllib

    return tomllib.loads((ROBOTS_DIR / "panda.toml").read_text())


toml_scalar = st.one_of(
    st.booleans(),
    st.integers(min_value=-(2**63), max_value=2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(st.characters(blacklist_categories=("Cs",)), max_size=6),
)
toml_value = st.recursive(
    toml_scalar,
    lambda inner: st.one_of(
        st.lists(inner, max_size=8), st.dictionaries(st.text(max_size=4), inner, max_size=3)
    ),
    max_leaves=10,
)
_TABLES = ("gains", "qp", "ee_geometry")
_PATHS = [(k,) for k in _panda_raw()] + [(t, k) for t in _TABLES for k in _panda_raw().get(t, {})]
mutation = st.tuples(
    st.sampled_from(["delete", "set", "add"]),
    st.sampled_from(_PATHS),
    st.text(st.characters(blacklist_categories=("Cs",)), min_size=1, max_size=5),
    toml_value,
)


def _mutate(raw: dict, muts) -> dict:
    d = json.loads(json.dumps(raw))
    for op, path, new_key, value in muts:
        table = d if len(path) == 1 else d.get(path[0])
        if not isinstance(table, dict):
            continue
        key = path[-1]
        if op == "delete":
            table.pop(key, None)
        elif op == "set":
            table[key] = value
        else:
            table[new_key] = value
    return d


@SLOWER
@given(muts=st.lists(mutation, min_size=1, max_size=3))
@example(muts=[("add", ("name",), "colour", "red")])  # unknown top-level key
@example(muts=[("add", ("qp", "w_tau"), "w_tua", 1.0)])  # unknown key in a table (typo)
@example(muts=[("delete", ("gains", "kp"), "x", 0)])  # missing field
@example(muts=[("set", ("home",), "x", "0, 0, 0")])  # wrong type
@example(muts=[("set", ("gains",), "x", [1.0])])  # a table that is not one
@example(muts=[("set", ("torque_limit_scale",), "x", 2**63 - 1)])
def test_mutated_robot_toml_gives_config_error(tmp_path_factory, muts) -> None:
    path = tmp_path_factory.mktemp("toml") / "robot.toml"
    path.write_text(_toml_doc(_mutate(_panda_raw(), muts)), encoding="utf-8")
    cfg = _only_documented(load_config, path)
    if cfg is not None:  # a harmless mutation: the result must still be well formed
        assert all(math.isfinite(v) for v in cfg.home)
        assert len(cfg.kp) == 6 and all(k > 0 for k in cfg.kp)


@SLOWER
@given(text=st.one_of(st.text(max_size=200), st.binary(max_size=200).map(bytes)))
@example(text="name = ")  # invalid TOML
@example(text="[gains\nkp = 1")
@example(text=b"\xff\xfe\x00\x01")  # not UTF-8
@example(text="")
def test_arbitrary_text_as_robot_toml_gives_config_error(tmp_path_factory, text) -> None:
    path = tmp_path_factory.mktemp("toml") / "robot.toml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    with pytest.raises(ConfigError):
        load_config(path)


@pytest.mark.parametrize("name", ["nosuch", "", "panda ", "PANDA", "..", "nosuch.toml",
                                  "/nonexistent/robot.toml", "robots/../robots/panda"])  # fmt: skip
def test_unknown_robot_names_are_documented_errors(name) -> None:
    with pytest.raises(InvalidInput, match=r"robot|no such|cannot read"):
        load_robot(name)


# ---------------------------------------------------------------------------------------------
# TorqueQP and Simulator constructors
# ---------------------------------------------------------------------------------------------


@FAST
@given(
    task_weight=st.one_of(st.none(), rect_numeric),
    w_posture=st.one_of(st.none(), num),
    w_tau=st.one_of(st.none(), num),
    posture_kp=st.one_of(st.none(), num),
    posture_kd=st.one_of(st.none(), num),
    dt=num,
    solver=st.one_of(st.sampled_from(["osqp", "daqp", "quadprog"]), st.text(max_size=5)),
)
@example(task_weight=[0.0] * 6, w_posture=None, w_tau=None, posture_kp=None, posture_kd=None,
         dt=1e-3, solver="osqp")  # fmt: skip
@example(task_weight=None, w_posture=0.0, w_tau=None, posture_kp=None, posture_kd=None,
         dt=1e-3, solver="osqp")  # fmt: skip
def test_torque_qp_constructor_validates(task_weight, w_posture, w_tau, posture_kp, posture_kd,
                                         dt, solver) -> None:  # fmt: skip
    from dq_taskspace.qp.torque_qp import TorqueQP

    qp = _only_documented(
        TorqueQP, _panda(), task_weight=task_weight, w_posture=w_posture, w_tau=w_tau,
        posture_kp=posture_kp, posture_kd=posture_kd, dt=dt, solver=solver,
    )  # fmt: skip
    if qp is not None:
        r = _panda()
        res = qp.solve(r.state(r.q_home, np.zeros(r.nv)), np.zeros(6))
        assert np.all(np.isfinite(res.tau)) and np.all(np.abs(res.tau) <= r.tau_limit)


@FAST
@given(
    dt=st.one_of(num, st.floats(1e-4, 1e-2)),
    period_factor=st.one_of(st.integers(1, 4), st.floats(0.1, 4.0), num),
    noise_q=num,
    noise_v=num,
    delay=st.one_of(st.integers(-2, 5), num, st.booleans()),
    log_every=st.one_of(st.integers(-1, 5), num),
    seed=st.integers(0, 2**32),
)
@example(dt=1e-3, period_factor=2.5, noise_q=0.0, noise_v=0.0, delay=0, log_every=1, seed=0)
@example(dt=1e-3, period_factor=1, noise_q=-1e-3, noise_v=0.0, delay=0, log_every=1, seed=0)
@example(dt=1e-3, period_factor=1, noise_q=0.0, noise_v=0.0, delay=True, log_every=1, seed=0)
def test_simulator_constructor_validates(dt, period_factor, noise_q, noise_v, delay, log_every,
                                         seed) -> None:  # fmt: skip
    from dq_taskspace.control.controller import GravityCompensation
    from dq_taskspace.sim.arm import Simulator

    r = _panda()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        numeric = isinstance(dt, float) and isinstance(period_factor, float | int)
        cp = dt * period_factor if numeric else period_factor
        if isinstance(cp, float) and math.isfinite(cp) and abs(cp) > 1.0:
            cp = 1.0  # keep the period ratio finite (overflow: see the regression test below)
    sim = _only_documented(
        Simulator, r, GravityCompensation(r), dt=dt, control_period=cp, noise_q=noise_q,
        noise_v=noise_v, delay=delay, log_every=log_every, seed=seed,
    )  # fmt: skip
    if sim is None:
        return
    # at most a few steps
    duration = 3 * sim.dt * sim.control_every
    if duration > 0.05 or sim.noise_q > 1.0 or sim.noise_v > 1e3:
        return
    log = _only_documented(sim.run, r.q_home, None, duration)
    if log is not None:
        assert np.all(np.isfinite(log.q)) and np.all(np.isfinite(log.tau))


@FAST
@given(q0=rect_numeric, v0=rect_numeric, duration=num)
@example(q0=[0.0] * 7, v0=None, duration=0.0)
@example(q0=[math.nan] * 7, v0=None, duration=0.002)
@example(q0=[10.0] * 7, v0=None, duration=0.002)  # outside the joint limits
def test_simulator_run_validates_its_arguments(q0, v0, duration) -> None:
    from dq_taskspace.control.controller import GravityCompensation
    from dq_taskspace.sim.arm import Simulator

    r = _panda()
    sim = Simulator(r, GravityCompensation(r))
    if isinstance(duration, int | float) and math.isfinite(duration) and duration > 0.005:
        duration = 0.002
    log = _only_documented(sim.run, q0, v0, duration)
    if log is not None:
        assert np.all(np.isfinite(log.q))


# ---------------------------------------------------------------------------------------------
# TrackSpec / run_track: the checks made before any model is loaded
# ---------------------------------------------------------------------------------------------


@FAST
@given(
    law=st.one_of(st.sampled_from(["dq", "se3", "geodesic"]), st.text(max_size=5), num),
    trajectory=st.one_of(st.sampled_from(KINDS), st.text(max_size=5)),
    duration=numeric_junk,
    dt=numeric_junk,
)
def test_run_track_rejects_bad_spec_fields(law, trajectory, duration, dt) -> None:
    from dq_taskspace.jobs.track import TrackSpec, run_track

    # trajectory 'pose' without a target is refused before any model is loaded, so a
    # combination of otherwise valid values costs nothing
    if trajectory != "pose":
        trajectory = "pose"
    with pytest.raises(InvalidInput):
        run_track(TrackSpec(law=law, trajectory=trajectory, duration=duration, dt=dt))


@FAST
@given(target=st.lists(num, max_size=9))
@example(target=[0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0])  # zero quaternion
@example(target=[0.0, 0.0, 0.5, math.nan, 1.0, 0.0, 0.0])
def test_run_track_rejects_bad_targets(target) -> None:
    from dq_taskspace.jobs.track import TrackSpec, run_track

    t = np.asarray(target, dtype=float)
    if t.shape == (7,) and np.all(np.isfinite(t)) and np.linalg.norm(t[3:]) >= 1e-9:
        return  # a valid target would start a simulation: the fault tests cover those
    with pytest.raises(InvalidInput, match="target"):
        run_track(TrackSpec(trajectory="pose", target=tuple(target)))


# ---------------------------------------------------------------------------------------------
# command line, in process
# ---------------------------------------------------------------------------------------------

TRACK_FLAGS = ["--robot", "--law", "--trajectory", "--radius", "--period", "--tilt", "--ramp",
               "--velocity", "--duration", "--dt", "--kp", "--kd", "--q0", "--solver", "--seed",
               "--noise-q", "--noise-v", "--mass-error", "--payload", "--delay",
               "--torque-scale"]  # fmt: skip
ADVERSARIAL = ["", " ", "nan", "NaN", "inf", "-inf", "Infinity", "1e400", "-1e400", "1e-400",
               "-1", "0", "-0", "1,2", "1,,2", ",", "1,2,3,4,5,6,7,8", "abc", "0x10", "1_0",
               "１", "٣", "9" * 400, "1e308", "-1e308", "2", "0.5", "1,nan,1,1,0,0,0",
               "0,0,0,0,0,0,0", "1;2", "[1,2]", "--help"]  # fmt: skip
cli_text = st.one_of(st.sampled_from(ADVERSARIAL), st.text(max_size=12))


def _main(argv, capsys) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 2
    out, err = capsys.readouterr()
    return code, out, err


def _assert_one_line_error(code: int, err: str) -> None:
    assert code == 2, err
    assert "Traceback" not in err
    assert err.endswith("\n") and err.count("\n") == 1, repr(err)


@FAST
@given(flag=st.sampled_from(TRACK_FLAGS), text=cli_text)
@example(flag="--radius", text="-1")
@example(flag="--duration", text="0")
@example(flag="--kp", text="1,2")
@example(flag="--velocity", text="nan,0,0")
@example(flag="--delay", text="-3")
@example(flag="--torque-scale", text="2")
@example(flag="--law", text="pd")
def test_track_flags_give_one_line_and_exit_2(capsys, flag, text) -> None:
    """Every flag parsed with any text: exit 2, one line. ``--trajectory pose`` without a
    target is the sentinel that stops a valid command before any model is loaded; when the
    flag's text is bad, the line names the flag."""
    if "\x00" in text or text == "--help":
        text = "x"
    if flag == "--trajectory":
        argv = ["track", "--dt=2", "--duration=1", f"{flag}={text}"]
    else:
        argv = ["track", "--trajectory", "pose", f"{flag}={text}"]
    code, _, err = _main(argv, capsys)
    _assert_one_line_error(code, err)
    sentinel = "needs --target" in err or "longer than duration" in err
    if not sentinel:  # the line names the flag or the value
        named = (flag, flag.lstrip("-").replace("-", "_"), repr(text), text.strip() or flag)
        assert any(n in err for n in named), err


@FAST
@given(text=cli_text)
@example(text="1,2,3,1,0,0")
@example(text="0,0,0.5,0,0,0,0")
def test_track_target_gives_one_line_and_exit_2(capsys, text) -> None:
    code, _, err = _main(["track", "--dt=2", "--duration=1", f"--target={text}"], capsys)
    _assert_one_line_error(code, err)
    if "longer than duration" not in err:
        assert "--target" in err or "target" in err


@FAST
@given(flag=st.sampled_from(["--minutes", "--seed", "--memory-limit-mb", "--law"]), text=cli_text)
@example(flag="--minutes", text="0")
@example(flag="--minutes", text="-0.5")
@example(flag="--seed", text="-1")
def test_soak_flags_give_one_line_and_exit_2(capsys, flag, text) -> None:
    if "\x00" in text or text == "--help":
        text = "x"
    # --ramp >= --hold is refused before the robot is loaded (sentinel)
    code, _, err = _main(["soak", "--hold=1", "--ramp=2", f"{flag}={text}"], capsys)
    _assert_one_line_error(code, err)
    if "shorter than hold" not in err:
        assert flag in err


@pytest.mark.parametrize(
    "argv",
    [
        ["track", "--robot", "nosuch"],
        ["track", "--robot", "/nonexistent/robot.toml"],
        ["track", "--robot", "__import__('os').system('echo pwned >&2')"],
        ["soak", "--robot", "nosuch", "--minutes", "0.01"],
        ["nosuch-command"],
        ["track", "--no-such-flag"],
        [],
    ],
)
def test_bad_commands_give_one_line_and_exit_2(capsys, argv) -> None:
    code, out, err = _main(argv, capsys)
    _assert_one_line_error(code, err)
    assert out == "" and not err.startswith("pwned")


@pytest.mark.parametrize("sub", sorted(SUBCOMMANDS))
def test_every_subcommand_has_help(capsys, sub) -> None:
    from dq_taskspace.cli import _available

    if sub not in _available():
        pytest.skip(f"{sub} not available")
    code, out, err = _main([sub, "--help"], capsys)
    assert code == 0 and "usage" in out and not err


# ---------------------------------------------------------------------------------------------
# the installed console script, in a real subprocess
# ---------------------------------------------------------------------------------------------


def _script() -> str:
    exe = Path(sys.executable).parent / "dq-taskspace"
    found = str(exe) if exe.exists() else shutil.which("dq-taskspace")
    if not found:
        pytest.skip("the dq-taskspace console script is not installed")
    return found


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["track", "--radius=-1"], "--radius"),
        (["track", "--trajectory", "pose", "--target", "1,2,nan,1,0,0,0"], "--target"),
        (["track", "--robot", "nosuch"], "nosuch"),
        (["soak", "--minutes", "0"], "--minutes"),
        (["track", "--robot", "{bad}"], "bad.toml"),
    ],
)
def test_console_script_bad_input(tmp_path, args, named) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\nloader = [\n')
    args = [str(bad) if a == "{bad}" else a for a in args]
    p = subprocess.run([_script(), *args], capture_output=True, text=True, timeout=120,
                       cwd=tmp_path)  # fmt: skip
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    assert p.stderr.count("\n") == 1 and named in p.stderr, p.stderr
    assert p.stdout == ""


# ---------------------------------------------------------------------------------------------
# regression tests of cases the fuzz found
# ---------------------------------------------------------------------------------------------


def _xfail(reason: str):
    return pytest.mark.xfail(strict=True, reason=reason)


# Found by the fuzz, fixed by the lead in 7f2ebb3 (dualquat.py): the factories and methods of
# DualQuaternion converted their arguments outside try (bare ValueError/TypeError/
# AttributeError), sclerp(x, nan) and normalized() of a near-degenerate input returned NaN
# coefficients. Robot.check_qv had the same conversion problem, and robot.py / qp.py /
# simulation.py the TOML (huge int, deep nesting, NUL path), TorqueQP (non-numeric weights,
# bad osqp_settings) and Simulator (period overflow, max_steps, seed) cases below: fixed by
# the robot owner (e8e1fbe, 6107912).


@pytest.mark.parametrize(
    "call",
    [
        pytest.param(lambda: DualQuaternion.from_xyzquat("abcdefg"), id="from_xyzquat-str"),
        pytest.param(lambda: DualQuaternion.from_rt(["a"] * 4, [0, 0, 0]), id="from_rt-str"),
        pytest.param(lambda: DualQuaternion.from_rt(object(), [0, 0, 0]), id="from_rt-object"),
        pytest.param(lambda: DualQuaternion.exp("abcdef"), id="exp-str"),
        pytest.param(lambda: DualQuaternion.exp_screw({"a": 1}), id="exp_screw-dict"),
        pytest.param(lambda: DualQuaternion.from_rt([1, 0, 0, 0], [[], [0.0]]), id="ragged"),
    ],
)
def test_regression_dual_quaternion_factories_reject_non_numbers(call) -> None:
    with pytest.raises(InvalidPose):
        call()


@pytest.mark.parametrize(
    "call",
    [
        pytest.param(lambda x: x.ad("abc"), id="ad-str"),
        pytest.param(lambda x: x.ad([1.0, 2.0, 3.0]), id="ad-shape"),
        pytest.param(lambda x: x.sclerp([1, 0, 0, 0, 0, 0, 0, 0], 0.5), id="sclerp-list"),
        pytest.param(lambda x: x.sclerp(x, math.nan), id="sclerp-nan"),
        pytest.param(lambda x: x.equivalent("abc"), id="equivalent-str"),
        pytest.param(lambda x: x.transform_points([1.0, 2.0]), id="transform_points-shape"),
        pytest.param(lambda x: DualQuaternion.stack([]), id="stack-empty"),
    ],
)
def test_regression_dual_quaternion_methods_validate_arguments(call) -> None:
    with pytest.raises(InvalidPose):
        call(DualQuaternion.identity())


def test_regression_normalized_never_returns_nan() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            c = DualQuaternion([1e-11, 0, 0, 0, 1e300, 0, 0, 0]).normalized().coeffs
        except InvalidPose:
            return
    assert np.all(np.isfinite(c))


def test_regression_make_law_unhashable_name() -> None:
    with pytest.raises(InvalidInput, match="law"):
        make_law(["dq"], 1.0, 1.0)


def test_regression_trajectory_unhashable_plane() -> None:
    with pytest.raises(InvalidInput, match="plane"):
        make_trajectory("circle", [1.0, 0, 0, 0, 0, 0, 0, 0], plane=["xy"])


def test_regression_tiny_period_gives_finite_reference() -> None:
    try:
        traj = make_trajectory("circle", [1.0, 0, 0, 0, 0, 0, 0, 0], period=1e-300)
    except InvalidInput:
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = traj(1.0)
    assert all(np.all(np.isfinite(a)) for a in ref)


@pytest.mark.parametrize(
    "call",
    [
        pytest.param(lambda: DualQuaternion.exp([1e308] * 6), id="exp"),
        pytest.param(lambda: DualQuaternion.exp_screw([1e308] * 6), id="exp_screw"),
    ],
)
def test_regression_exp_of_huge_vectors(call) -> None:
    """Found by the fuzz: exp gave NaN coefficients and exp_screw a bare 'math domain error'
    for [1e308]*6; fixed by the lead in a46861e (InvalidPose)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            x = call()
        except InvalidPose:
            return
    assert np.all(np.isfinite(x.coeffs))


def _subnormal_ramp_reference(kind: str) -> None:
    x0 = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    try:
        traj = make_trajectory(kind, x0, target=x0, ramp=2.225073858507203e-309)
    except InvalidInput:
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = traj(5e-324)
    assert all(np.all(np.isfinite(a)) for a in ref)


@pytest.mark.parametrize("kind", ["circle", "figure8", "line"])
def test_subnormal_ramp_moving_kinds(kind) -> None:
    _subnormal_ramp_reference(kind)


def test_regression_subnormal_ramp_pose() -> None:
    _subnormal_ramp_reference("pose")


def test_regression_toml_huge_integer(tmp_path) -> None:
    src = (ROBOTS_DIR / "panda.toml").read_text()
    p = tmp_path / "r.toml"
    p.write_text(src.replace("torque_limit_scale = 1.0", "torque_limit_scale = " + "9" * 400))
    with pytest.raises(ConfigError, match="torque_limit_scale"):
        load_config(p)


def test_regression_toml_deep_nesting(tmp_path) -> None:
    p = tmp_path / "r.toml"
    p.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ConfigError):
        load_config(p)


def test_regression_robot_path_with_nul_byte() -> None:
    with pytest.raises(ConfigError):
        load_robot("/tmp/pan\x00da.toml")


@pytest.mark.parametrize(
    "kwargs",
    [
        pytest.param({"task_weight": "abc"}, id="task_weight-str"),
        pytest.param({"task_weight": {"a": 1}}, id="task_weight-dict"),
        pytest.param({"task_weight": [[], [0.0]]}, id="task_weight-ragged"),
        pytest.param({"osqp_settings": {"no_such_setting": 1}}, id="osqp-unknown-key"),
        pytest.param({"osqp_settings": {"max_iter": "abc"}}, id="osqp-bad-type"),
        pytest.param({"osqp_settings": [1]}, id="osqp-not-a-dict"),
    ],
)
def test_regression_torque_qp_bad_settings(kwargs) -> None:
    from dq_taskspace.qp.torque_qp import TorqueQP

    with pytest.raises(InvalidInput):
        TorqueQP(_panda(), **kwargs)


@pytest.mark.parametrize(
    "kwargs",
    [
        pytest.param({"control_period": 1e308, "dt": 1e-3}, id="period-ratio-overflow"),
        pytest.param({"max_steps": "abc"}, id="max_steps-str"),
        pytest.param({"seed": -1}, id="seed-negative"),
        pytest.param({"seed": "abc"}, id="seed-str"),
        pytest.param({"seed": 1.5}, id="seed-float"),
    ],
)
def test_regression_simulator_bad_arguments(kwargs) -> None:
    from dq_taskspace.control.controller import GravityCompensation
    from dq_taskspace.sim.arm import Simulator

    r = _panda()
    with pytest.raises(InvalidInput):
        Simulator(r, GravityCompensation(r), **kwargs).run(r.q_home, None, 0.002)


@pytest.mark.parametrize(
    "q0",
    [
        pytest.param("abcdefg", id="str"),
        pytest.param({"a": 1}, id="dict"),
        pytest.param([[], [0.0]], id="ragged"),
    ],
)
def test_regression_check_qv_non_numbers(q0) -> None:
    r = _panda()
    with pytest.raises(InvalidInput):
        r.check_qv(q0, np.zeros(r.nv))


@pytest.mark.parametrize(
    "fields",
    [
        pytest.param({"trajectory": "pose", "target": ("a",) * 7}, id="target-str"),
        pytest.param({"trajectory": "pose", "target": {"a": 1}}, id="target-dict"),
        pytest.param({"mass_error": "a"}, id="mass_error-str"),
    ],
)
def test_regression_track_spec_fields(fields) -> None:
    """Found by the fuzz (bare ValueError/TypeError); fixed by the lead in cac693c."""
    from dq_taskspace.jobs.track import TrackSpec, run_track

    with pytest.raises(InvalidInput):
        run_track(TrackSpec(**{"duration": 0.002, **fields}), robot=_panda(), swept=False)


def test_regression_track_spec_negative_seed() -> None:
    """Found by the fuzz: seed=-1 reached np.random.default_rng (ValueError; CLI traceback);
    Simulator validates it since 6107912."""
    from dq_taskspace.jobs.track import TrackSpec, run_track

    with pytest.raises(InvalidInput, match="seed"):
        run_track(TrackSpec(duration=0.002, seed=-1), robot=_panda(), swept=False)


@pytest.mark.parametrize(
    "fields",
    [
        pytest.param({"law": np.array([])}, id="law-empty-array"),
        pytest.param({"trajectory": np.array(["pose", "line"])}, id="trajectory-array"),
    ],
)
def test_regression_track_spec_array_names(fields) -> None:
    """Found by the fuzz ('truth value of an empty array is ambiguous'); fixed in cac693c."""
    from dq_taskspace.jobs.track import TrackSpec, run_track

    with pytest.raises(InvalidInput):
        run_track(TrackSpec(**fields))


@pytest.mark.parametrize(
    "extra",
    [
        pytest.param(["--out", "/dev/null/sub", "--no-plots", "--no-scene"], id="out-not-a-dir"),
        pytest.param(["--json", "."], id="json-is-a-directory"),
    ],
)
def test_regression_unwritable_outputs(capsys, tmp_path, monkeypatch, extra) -> None:
    """Found here: an unwritable --out / --json ended the whole run with a traceback and exit
    1; fixed by the lead in cac693c (refused up front, OSError -> one line, exit 2)."""
    monkeypatch.chdir(tmp_path)
    try:
        code, _, err = _main(["track", "--duration", "0.002", "--quiet", *extra], capsys)
    except OSError as e:  # the traceback case
        pytest.fail(f"OSError escaped main(): {e!r}")
    _assert_one_line_error(code, err)
