"""Figures of a run (analysis/metrics.py) against brute-force definitions."""

from __future__ import annotations

import numpy as np

from dq_taskspace.analysis.metrics import screw_deviation
from dq_taskspace.geometry.dualquat import dq_from_rt, dq_translation, quat_mul, sclerp


def test_screw_deviation_is_the_largest_distance_to_the_nearest_path_sample():
    """The k-d tree search returns what comparing every position with every one of the n
    screw-path samples returns (relative 1e-12), on a wandering path around a 120° screw."""
    rng = np.random.default_rng(3)
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    q_goal = np.concatenate([[np.cos(1.05)], np.sin(1.05) * axis])
    x0 = dq_from_rt([1.0, 0.0, 0.0, 0.0], [0.4, 0.0, 0.5])
    x1 = dq_from_rt(q_goal, [0.2, 0.3, 0.3])
    s = np.linspace(0.0, 1.0, 700)
    base = sclerp(np.broadcast_to(x0, (700, 8)), np.broadcast_to(x1, (700, 8)), s)
    t = dq_translation(base) + rng.normal(0.0, 0.01, (700, 3)) * np.sin(np.pi * s)[:, None]
    q = quat_mul(base[:, :4], np.array([1.0, 0.0, 0.0, 0.0]))
    x = dq_from_rt(q, t)
    for n in (2, 50, 400):
        path = dq_translation(sclerp(np.broadcast_to(x0, (n, 8)), np.broadcast_to(x1, (n, 8)),
                                     np.linspace(0.0, 1.0, n)))  # fmt: skip
        brute = np.linalg.norm(t[:, None, :] - path[None], axis=-1).min(axis=1).max()
        got = screw_deviation(x, x0, x1, n=n)
        assert brute > 1e-3
        assert abs(got - brute) <= 1e-12 * brute
