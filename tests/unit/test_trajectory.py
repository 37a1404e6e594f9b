"""References (issue 4 item 2): pose, twist and twist derivative consistent for every kind,
start at x0, the shapes they promise, and bad input named."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dq_taskspace import InvalidInput, InvalidPose
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.geometry._fast import exp_screw as _exp_screw
from dq_taskspace.trajectories.trajectory import (
    KINDS,
    Circle,
    Figure8,
    Line,
    PoseTarget,
    make_trajectory,
    min_jerk,
)

H = 1e-5  # central-difference step (s); truncation error ~ H² · (third derivative) ≲ 1e-8


def pose(q, t) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    return dq.dq_from_rt(q / np.linalg.norm(q), t)


X0 = pose([0.1, 0.9, -0.4, 0.05], [0.3, 0.0, 0.5])  # tool roughly pointing down
XT = pose([0.3, -0.5, 0.7, 0.4], [0.45, -0.2, 0.3])


def same_pose(a, b, tol=1e-12) -> bool:
    return min(np.abs(a - b).max(), np.abs(a + b).max()) <= tol


def build(kind: str, ramp: float, **kw):
    return make_trajectory(kind, X0, target=XT, ramp=ramp, tilt=0.4, **kw)


CASES = [(k, r) for k in KINDS for r in (0.0, 1.5)]


def kinks(kind: str, ramp: float) -> list[float]:
    return [0.0, ramp]


def sample_times(kind: str, ramp: float, n: int = 40) -> np.ndarray:
    ts = np.random.default_rng(0).uniform(0.0, 6.0, n)
    # keep 10 H away from the ends of the ramp, where the minimum jerk has a jerk step
    return np.array([t for t in ts if min(abs(t - k) for k in kinks(kind, ramp)) > 10 * H])


# --------------------------------------------------------------------------------------------
# consistency: finite differences of the pose and of the twist
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("kind", "ramp"), CASES)
@pytest.mark.parametrize("plane", ["xy", "yz"])
def test_twist_is_pose_derivative(kind: str, ramp: float, plane: str) -> None:
    """ω̂_d = 2 x_d* ẋ_d with ẋ_d by central differences; Ω̂_d = dω̂_d/dt likewise."""
    traj = build(kind, ramp, plane=plane)
    for t in sample_times(kind, ramp):
        r = traj(t)
        xdot = (traj(t + H).x_d - traj(t - H).x_d) / (2 * H)
        np.testing.assert_allclose(dq.twist_from_derivative(r.x_d, xdot), r.twist_d, atol=1e-8)
        dtw = (traj(t + H).twist_d - traj(t - H).twist_d) / (2 * H)
        np.testing.assert_allclose(dtw, r.dtwist_d, atol=1e-7)


@pytest.mark.parametrize(("kind", "ramp"), CASES)
def test_call_matches_batched_sample(kind: str, ramp: float) -> None:
    """The plain-float hot path and the batched numpy version agree (t < 0 included)."""
    traj = build(kind, ramp)
    ts = np.linspace(-1.0, 8.0, 181)
    x, tw, dtw = traj.sample(ts)
    assert x.shape == (181, 8) and tw.shape == (181, 6) and dtw.shape == (181, 6)
    for i, t in enumerate(ts):
        r = traj(float(t))
        np.testing.assert_allclose(r.x_d, x[i], atol=1e-13)
        np.testing.assert_allclose(r.twist_d, tw[i], atol=1e-13)
        np.testing.assert_allclose(r.dtwist_d, dtw[i], atol=1e-13)


@pytest.mark.parametrize(("kind", "ramp"), CASES)
def test_poses_are_unit(kind: str, ramp: float) -> None:
    x, _, _ = build(kind, ramp).sample(np.linspace(0.0, 20.0, 401))
    np.testing.assert_allclose(dq.dq_norm(x), np.tile([1.0, 0.0], (401, 1)), atol=1e-12)


@pytest.mark.parametrize(("kind", "ramp"), CASES)
def test_starts_at_x0(kind: str, ramp: float) -> None:
    traj = build(kind, ramp)
    r = traj(0.0)
    if kind == "pose" and ramp == 0.0:
        assert same_pose(r.x_d, XT)  # a step: the target from t = 0
    else:
        assert same_pose(r.x_d, X0)
        assert same_pose(traj.x0, X0)
    if ramp > 0.0:  # ramped references start at rest, with continuous acceleration
        np.testing.assert_array_equal(r.twist_d, np.zeros(6))
        np.testing.assert_array_equal(r.dtwist_d, np.zeros(6))
        before = traj(-0.5)
        assert same_pose(before.x_d, X0)
        np.testing.assert_array_equal(before.twist_d, np.zeros(6))


@pytest.mark.parametrize(("kind", "ramp"), CASES)
def test_outputs_are_fresh_arrays(kind: str, ramp: float) -> None:
    traj = build(kind, ramp)
    r = traj(0.7)
    r.x_d[:] = 0.0
    r.twist_d[:] = 0.0
    assert np.abs(traj(0.7).x_d).max() > 0.1
    assert not traj.x0.flags.writeable


# --------------------------------------------------------------------------------------------
# the shapes
# --------------------------------------------------------------------------------------------


def test_min_jerk_profile() -> None:
    s, ds, dds = min_jerk(np.array([-1.0, 0.0, 0.5, 1.0, 2.0]))
    np.testing.assert_allclose(s, [0.0, 0.0, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(ds, [0.0, 0.0, 1.875, 0.0, 0.0])
    np.testing.assert_allclose(dds, [0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("ramp", [0.5, 2.0])
def test_pose_target_is_sclerp(ramp: float) -> None:
    traj = PoseTarget(X0, XT, ramp)
    for tau in (0.0, 0.25, 0.5, 0.8):
        s = float(min_jerk(tau)[0])
        assert same_pose(traj(tau * ramp).x_d, dq.sclerp(X0, XT, s), 1e-12)
    for t in (ramp, ramp + 3.0):
        r = traj(t)
        assert same_pose(r.x_d, XT, 1e-12)
        np.testing.assert_array_equal(r.twist_d, np.zeros(6))
    # the twist is along the constant screw axis ξ = log6(x_s* x_t), peak speed 1.875 |ξ|/ramp
    xi = dq.dq_log_screw(dq.dq_error(X0, XT))
    np.testing.assert_allclose(traj(0.5 * ramp).twist_d, 1.875 / ramp * xi, atol=1e-12)


def test_pose_target_short_way() -> None:
    """A target given with the other sign (−x_t, the same pose) gives the same reference."""
    a, b = PoseTarget(X0, XT, 1.0), PoseTarget(X0, -XT, 1.0)
    for t in (0.3, 0.6, 1.0):
        assert same_pose(a(t).x_d, b(t).x_d, 1e-12)
        np.testing.assert_allclose(a(t).twist_d, b(t).twist_d, atol=1e-12)
    angle = dq.rotation_angle(dq.dq_error(X0, XT)[:4])
    assert np.linalg.norm(a(0.5).twist_d[:3]) == pytest.approx(1.875 * angle)


def test_pose_step() -> None:
    traj = PoseTarget(X0, XT, 0.0)
    for t in (0.0, 1.0, 10.0):
        r = traj(t)
        np.testing.assert_allclose(r.x_d, XT, atol=1e-15)
        np.testing.assert_array_equal(r.twist_d, np.zeros(6))
        np.testing.assert_array_equal(r.dtwist_d, np.zeros(6))


def test_line_paper_section4() -> None:
    """The paper's §4 line: x_dl(t) = (0.7775, 0.3631, 0.3631, 0.3631)
    + ε(−0.1089, 0.0777, 0.0777, 0.0777) t, i.e. 0.2 m/s along each axis, 2 log q = π/4 (1,1,1)."""
    q = dq.quat_exp(np.full(3, math.pi / 8))  # 2 log q = (π/4)(1, 1, 1)
    np.testing.assert_allclose(q, [0.7775, 0.3631, 0.3631, 0.3631], atol=1e-4)
    traj = Line(dq.dq_from_rt(q, np.zeros(3)), [0.2, 0.2, 0.2])
    for t in (0.0, 1.0, 2.5, 7.0):
        r = traj(t)
        np.testing.assert_allclose(r.x_d[:4], q, atol=1e-15)
        np.testing.assert_allclose(r.x_d[4:], np.array([-0.1089, 0.0777, 0.0777, 0.0777]) * t,
                                   atol=1e-4 * t + 1e-15)  # fmt: skip
        np.testing.assert_allclose(dq.dq_translation(r.x_d), [0.2 * t] * 3, atol=1e-14)
        np.testing.assert_allclose(r.twist_d[:3], 0.0)
        np.testing.assert_allclose(dq.quat_rotate(q, r.twist_d[3:]), [0.2] * 3, atol=1e-14)
        np.testing.assert_array_equal(r.dtwist_d, np.zeros(6))


def test_line_ramp_distance() -> None:
    """With a ramp the line lags the unramped one by velocity · ramp/2 after the ramp."""
    u = np.array([0.01, -0.02, 0.03])
    a, b = Line(X0, u, ramp=2.0), Line(X0, u)
    for t in (2.0, 5.0):
        d = dq.dq_translation(b(t).x_d) - dq.dq_translation(a(t).x_d)
        np.testing.assert_allclose(d, u * 1.0, atol=1e-14)
        np.testing.assert_allclose(a(t).twist_d, b(t).twist_d, atol=1e-15)


@pytest.mark.parametrize("plane", ["xy", "yz", "zx"])
@pytest.mark.parametrize("ramp", [0.0, 1.0])
def test_circle_geometry(plane: str, ramp: float) -> None:
    r, period = 0.15, 4.0
    traj = Circle(X0, r, period, tilt=0.3, plane=plane, ramp=ramp)
    e1 = {"xy": [1, 0, 0], "yz": [0, 1, 0], "zx": [0, 0, 1]}[plane]
    normal = {"xy": 2, "yz": 0, "zx": 1}[plane]
    t0 = dq.dq_translation(X0)
    centre = t0 - r * np.array(e1)
    ts = np.linspace(0.0, 12.0, 241)
    x, tw, _ = traj.sample(ts)
    pts = dq.dq_translation(x)
    np.testing.assert_allclose(np.linalg.norm(pts - centre, axis=1), r, atol=1e-14)
    np.testing.assert_allclose(pts[:, normal], t0[normal], atol=1e-14)
    # full speed 2πr/T after the ramp; periodic with the period
    speed = np.linalg.norm(dq.quat_rotate(x[:, :4], tw[:, 3:]), axis=1)
    np.testing.assert_allclose(speed[ts > ramp], 2 * math.pi * r / period, atol=1e-12)
    t_a = ramp + 0.3
    assert same_pose(traj(t_a).x_d, traj(t_a + period).x_d, 1e-12)


def test_figure8_geometry() -> None:
    r, period = 0.1, 6.0
    traj = Figure8(X0, r, period, tilt=0.2)
    t0 = dq.dq_translation(X0)
    pts = dq.dq_translation(traj.sample(np.linspace(0.0, period, 601))[0]) - t0
    assert pts[:, 0].max() == pytest.approx(r, abs=1e-6)
    assert pts[:, 0].min() == pytest.approx(-r, abs=1e-6)
    assert pts[:, 1].max() == pytest.approx(r / 2, abs=1e-6)
    np.testing.assert_allclose(pts[:, 2], 0.0, atol=1e-14)
    # through the start at θ = 0, π, 2π
    for t in (0.0, period / 2, period):
        np.testing.assert_allclose(dq.dq_translation(traj(t).x_d), t0, atol=1e-14)


@pytest.mark.parametrize("cls", [Circle, Figure8])
def test_orientation_turns_with_tilt(cls) -> None:
    """tilt = 0: constant orientation; tilt A: rot_x(A sin θ) ∘ rot_z(A(1 − cos θ)), so the
    angle from q0 reaches its maximum near θ = π/2..π and returns to 0 after a period."""
    ts = np.linspace(0.0, 5.0, 501)
    x, tw, _ = cls(X0, 0.1, 5.0, tilt=0.0).sample(ts)
    np.testing.assert_allclose(x[:, :4], np.tile(X0[:4], (501, 1)), atol=1e-15)
    np.testing.assert_allclose(tw[:, :3], 0.0, atol=1e-15)
    A = 0.35
    x, _, _ = cls(X0, 0.1, 5.0, tilt=A).sample(ts)
    ang = dq.rotation_angle(dq.quat_mul(dq.quat_conj(X0[:4]), x[:, :4]))
    assert ang[-1] < 1e-12
    assert 1.5 * A < ang.max() < 2.3 * A  # rot_x(±A) composed with rot_z(up to 2A)
    i = 125  # θ = π/2: α = A, β = A
    want = dq.quat_mul(dq.quat_exp([A / 2, 0, 0]), dq.quat_exp([0, 0, A / 2]))
    assert same_pose(dq.quat_mul(dq.quat_conj(X0[:4]), x[i, :4]), want, 1e-12)


@settings(max_examples=200, deadline=None)
@given(xi=st.tuples(*[st.floats(-4, 4)] * 6), scale=st.sampled_from([1.0, 1e-3, 1e-5, 1e-9]))
def test_plain_exp_screw_matches_dualquat(xi, scale: float) -> None:
    v = np.array(xi) * scale
    np.testing.assert_allclose(np.array(_exp_screw(tuple(v))), dq.dq_exp_screw(v), atol=1e-13)


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------

BAD = [
    ("circle", {"radius": 0.0}, "radius"),
    ("circle", {"radius": -0.1}, "radius"),
    ("figure8", {"radius": math.nan}, "radius"),
    ("circle", {"period": 0.0}, "period"),
    ("figure8", {"period": -2.0}, "period"),
    ("circle", {"period": math.inf}, "period"),
    ("circle", {"ramp": -1.0}, "ramp"),
    ("line", {"ramp": -0.1}, "ramp"),
    ("pose", {"ramp": math.nan}, "ramp"),
    ("circle", {"tilt": math.nan}, "tilt"),
    ("figure8", {"tilt": 4.0}, "tilt"),
    ("circle", {"plane": "ab"}, "plane"),
    ("line", {"velocity": [1.0, 2.0]}, "velocity"),
    ("line", {"velocity": [1.0, math.nan, 0.0]}, "velocity"),
    ("pose", {"target": None}, "target"),
    ("pose", {"target": [1.0, 0, 0, 0, 0, 0, 0]}, "target"),
    ("pose", {"target": [math.nan, 0, 0, 0, 0, 0, 0, 0]}, "target"),
    ("pose", {"target": [2.0, 0, 0, 0, 0, 0, 0, 0]}, "target"),
    ("pose", {"target": [0.0] * 8}, "target"),
    ("circle", {"radius": "big"}, "radius"),
]


@pytest.mark.parametrize(("kind", "kw", "name"), BAD, ids=[f"{k}-{n}" for k, _, n in BAD])
def test_bad_values_named(kind: str, kw: dict, name: str) -> None:
    args = {"target": XT, **kw}
    with pytest.raises(InvalidInput, match=name) as exc:
        make_trajectory(kind, X0, **args)
    assert exc.value.name == name


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(
    "x0",
    [[math.nan] + [0.0] * 7, [1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0]],
    ids=["nan", "short", "not-unit"],
)
def test_bad_x0_named(kind: str, x0) -> None:
    with pytest.raises(InvalidPose, match=r"x0|x_start"):
        make_trajectory(kind, x0, target=XT)


def test_unknown_kind_named() -> None:
    with pytest.raises(InvalidInput, match="'spiral'"):
        make_trajectory("spiral", X0)


def test_accepts_dual_quaternion_and_projects() -> None:
    """A DualQuaternion object is accepted; a pose within 1e-6 of unit is projected exactly."""
    from dq_taskspace import DualQuaternion

    traj = make_trajectory("circle", DualQuaternion(X0))
    assert same_pose(traj(0.0).x_d, X0)
    near = X0 * (1.0 + 5e-7)
    x = make_trajectory("line", near).x0
    np.testing.assert_allclose(dq.dq_norm(x), [1.0, 0.0], atol=1e-15)


def test_target_as_command_line_pose7() -> None:
    """``x, y, z, qw, qx, qy, qz`` (quaternion normalised) is accepted for the target."""
    t = dq.dq_translation(XT)
    q = XT[:4] * 3.0
    traj = make_trajectory("pose", X0, target=np.r_[t, q], ramp=0.0)
    assert same_pose(traj(0.0).x_d, XT, 1e-12)
