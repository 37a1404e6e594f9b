"""Scripted references: segments join continuously in pose and body twist; the per-step and
batched evaluations agree; circles stop at rest after their cycles."""

from __future__ import annotations

import numpy as np
import pytest

from dq_taskspace.errors import InvalidInput
from dq_taskspace.geometry import dualquat as dq
from dq_taskspace.trajectories.segments import SegmentSpec, StraightLine, build_segments
from dq_taskspace.trajectories.trajectory import Circle

X0 = dq.dq_from_pose7(np.array([0.307, 0.0, 0.487, 0.0, 1.0, 0.0, 0.0]))

SPECS = [
    SegmentSpec("move", 2.0, target=(0.45, -0.15, 0.25, 0.0, 1.0, 0.0, 0.0)),
    SegmentSpec("hold", 0.5),
    SegmentSpec("line", 1.5, offset=(0.0, 0.1, 0.0)),
    SegmentSpec("circle", radius=0.05, period=3.0, tilt=0.2),
    SegmentSpec("figure8", radius=0.05, period=3.0, plane="yz"),
    SegmentSpec("line", 1.0, target=(0.4, 0.0, 0.4, 0.0, 0.9, 0.3, 0.0)),
]


@pytest.fixture(scope="module")
def traj():
    return build_segments(X0, SPECS)


def test_segments_are_placed_end_to_end(traj):
    ends = [p.end for p in traj.pieces]
    assert traj.pieces[0].start == 0.0
    assert [p.start for p in traj.pieces[1:]] == ends[:-1]
    assert traj.duration == pytest.approx(2.0 + 0.5 + 1.5 + (3.0 + 1.0) * 2 + 1.0)
    np.testing.assert_allclose(dq.dq_translation(traj.pieces[0].x_end), [0.45, -0.15, 0.25],
                               atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(dq.dq_translation(traj.pieces[2].x_end), [0.45, -0.05, 0.25],
                               atol=1e-12)  # fmt: skip
    # a whole circle and a whole figure eight come back to where they started
    for k in (3, 4):
        np.testing.assert_allclose(traj.pieces[k].x_end, traj.pieces[k - 1].x_end, atol=1e-9)


def test_pose_and_twist_continuous_across_every_boundary(traj):
    for p in traj.pieces:
        a, b = traj(p.end - 1e-9), traj(p.end + 1e-9)
        assert np.abs(a.x_d - b.x_d).max() < 1e-7
        assert np.abs(a.twist_d - b.twist_d).max() < 1e-6
        # every segment ends at rest
        assert np.abs(a.twist_d).max() < 1e-6
    ts = np.arange(-0.2, traj.duration + 0.2, 1e-3)
    x, tw, _ = traj.sample(ts)
    assert np.abs(np.diff(x, axis=0)).max() < 1e-3  # no jump (max speed ~0.2 m/s)
    assert np.abs(np.diff(tw, axis=0)).max() < 0.02  # no twist jump (bounded accel)


def test_call_matches_sample_and_twist_is_the_derivative(traj):
    ts = np.linspace(-0.5, traj.duration + 0.5, 701)
    x, tw, dtw = traj.sample(ts)
    for i in range(0, len(ts), 7):
        r = traj(ts[i])
        np.testing.assert_allclose(r.x_d, x[i], atol=1e-12)
        np.testing.assert_allclose(r.twist_d, tw[i], atol=1e-12)
        np.testing.assert_allclose(r.dtwist_d, dtw[i], atol=1e-12)
    # body twist ω̂ = 2 x* ẋ (finite difference), and its derivative
    h = 1e-6
    for t in np.linspace(0.1, traj.duration - 0.1, 37):
        xp, xm = traj(t + h).x_d, traj(t - h).x_d
        twn = 2.0 * dq.dq_mul(dq.dq_conj(traj(t).x_d), (xp - xm) / (2 * h))
        r = traj(t)
        np.testing.assert_allclose(twn[1:4], r.twist_d[:3], atol=1e-6)
        dn = (traj(t + h).twist_d - traj(t - h).twist_d) / (2 * h)
        np.testing.assert_allclose(r.dtwist_d, dn, atol=2e-4)


def test_straight_line_keeps_the_tool_point_on_the_segment():
    goal = dq.dq_from_pose7(np.array([0.5, 0.1, 0.3, 0.0, 0.8, 0.6, 0.0]))
    line = StraightLine(X0, goal, 2.0)
    x, _, _ = line.sample(np.linspace(0, 2, 101))
    p = dq.dq_translation(x)
    a, b = p[0], p[-1]
    u = (b - a) / np.linalg.norm(b - a)
    off = (p - a) - ((p - a) @ u)[:, None] * u
    assert np.abs(off).max() < 1e-12
    np.testing.assert_allclose(x[-1] * np.sign(x[-1, 0] * goal[0] + x[-1, 1] * goal[1]), goal,
                               atol=1e-12)  # fmt: skip


def test_circle_with_cycles_stops_at_rest():
    c = Circle(X0, 0.05, 2.0, 0.0, ramp=0.5, cycles=1.5)
    assert c.duration == pytest.approx(3.5)
    r = c(3.5 + 1.0)
    assert np.abs(r.twist_d).max() == 0.0
    assert np.abs(c(3.5 - 1e-9).twist_d).max() < 1e-6
    # 1.5 cycles: ends on the far side of the circle (2 r from the start)
    d = np.linalg.norm(dq.dq_translation(r.x_d) - dq.dq_translation(X0))
    assert d == pytest.approx(0.1, abs=1e-9)
    with pytest.raises(InvalidInput, match="ramp"):
        Circle(X0, 0.05, 1.0, 0.0, ramp=2.0, cycles=1)


def test_a_joint_move_is_not_placed_here_the_runner_plans_it():
    """A joint move is planned when it starts, from the arm's joint positions then
    (jobs.run.run_scenario): build_segments, which places segments from poses, says so."""
    spec = SegmentSpec("move", 1.0, target=(0.4, 0.0, 0.4, 0.0, 1.0, 0.0, 0.0), route="joint")
    with pytest.raises(InvalidInput, match=r"segment 1.*'joint' move is planned when it starts"):
        build_segments(X0, [spec])
