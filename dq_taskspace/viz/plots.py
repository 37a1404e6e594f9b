"""PNG plots of a tracking run (matplotlib's object API with the Agg canvas: no pyplot, no
global state, nothing opens a window).

Every function takes plain arrays (SI units) and the output path, writes one PNG and returns
its path.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from dq_taskspace.geometry.dualquat import dq_translation

__all__ = ["plot_errors", "plot_path", "plot_torques"]


def save_figure(fig: Figure, path: str | Path, title: str) -> Path:
    """Title (if any), tight layout, write the PNG; return its path."""
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def _mark(axes: Any, marks: Sequence[float]) -> None:
    """Dotted vertical lines at the times ``marks`` [s] (segment boundaries)."""
    for ax in axes:
        for m in marks:
            ax.axvline(m, color="0.45", ls=":", lw=0.9)


def plot_errors(
    path: str | Path,
    t: ArrayLike,
    pos_err: ArrayLike,
    rot_err: ArrayLike,
    title: str = "",
    *,
    marks: Sequence[float] = (),
) -> Path:
    """Position error (mm) and orientation error (rad) over time, log scale; dotted vertical
    lines at the times ``marks`` [s] (a scenario's segment boundaries)."""
    t = np.asarray(t)
    fig = Figure(figsize=(8, 5.5))
    axes = fig.subplots(2, 1, sharex=True)
    floor = 1e-9
    axes[0].semilogy(t, np.maximum(np.asarray(pos_err) * 1e3, floor * 1e3), color="C0")
    axes[0].axhline(1.0, color="grey", ls=":", lw=1, label="1 mm")
    axes[0].set_ylabel("position error [mm]")
    axes[0].legend(loc="upper right")
    axes[1].semilogy(t, np.maximum(np.asarray(rot_err), floor), color="C3")
    axes[1].axhline(0.01, color="grey", ls=":", lw=1, label="0.01 rad")
    axes[1].set_ylabel("orientation error [rad]")
    axes[1].set_xlabel("time [s]")
    axes[1].legend(loc="upper right")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    _mark(axes, marks)
    return save_figure(fig, path, title)


def plot_torques(
    path: str | Path,
    t: ArrayLike,
    tau: ArrayLike,
    tau_limit: ArrayLike,
    title: str = "",
    *,
    marks: Sequence[float] = (),
) -> Path:
    """Each joint's torque (N·m) with its ± limit dashed; dotted vertical lines at ``marks``
    [s]."""
    t = np.asarray(t)
    tau = np.asarray(tau)
    lim = np.asarray(tau_limit)
    nv = tau.shape[1]
    cols = 2 if nv > 3 else 1
    rows = int(np.ceil(nv / cols))
    fig = Figure(figsize=(9, 1.6 * rows + 1))
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
    for j in range(rows * cols):
        ax = axes[j // cols][j % cols]
        if j >= nv:
            ax.axis("off")
            continue
        ax.plot(t, tau[:, j], lw=1, color="C0")
        ax.axhline(lim[j], color="C3", ls="--", lw=1)
        ax.axhline(-lim[j], color="C3", ls="--", lw=1)
        ax.set_ylabel(f"τ{j + 1} [N·m]")
        ax.grid(True, alpha=0.3)
        _mark([ax], marks)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    return save_figure(fig, path, title)


def plot_path(path: str | Path, x: ArrayLike, x_ref: ArrayLike, title: str = "",
              obstacles: Sequence[Any] = ()) -> Path:  # fmt: skip
    """The executed end-effector path in 3-D (base frame) with the reference drawn over it
    (dashed, so it stays visible where the two coincide) and the ``obstacles`` (each with a
    ``kind`` and its ``params``, a scenario's ``[[obstacle]]``: a sphere as a wire sphere, a
    box as its edges, a plane as a square patch; other kinds are not drawn)."""
    p = dq_translation(np.asarray(x))
    r = dq_translation(np.asarray(x_ref))
    fig = Figure(figsize=(6.5, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*p.T, color="C0", lw=3.0, alpha=0.55, label="executed")
    ax.plot(*r.T, color="black", ls="--", lw=1.0, label="reference")
    ax.scatter(*p[0], color="C2", s=25, label="start")
    ax.scatter(*p[-1], color="C3", s=25, label="end")
    allp = np.vstack([p, r])
    centre = 0.5 * (allp.max(0) + allp.min(0))
    half = 0.5 * max(float((allp.max(0) - allp.min(0)).max()), 1e-3)
    for i, ob in enumerate(obstacles):
        _draw_obstacle(ax, ob.kind, ob.params, centre, half, "obstacle" if i == 0 else None)
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left")
    if title:
        ax.set_title(title)
    return save_figure(fig, path, "")


def _draw_obstacle(ax: Any, kind: str, params: dict[str, Any], centre: np.ndarray, half: float,
                   label: str | None) -> None:  # fmt: skip
    """One obstacle on the path's 3-D axes (``centre`` ± ``half``: the plotted cube)."""
    style = {"color": "C1", "alpha": 0.45, "lw": 0.8}
    if kind == "sphere":
        c, rad = np.asarray(params["center"], dtype=float), float(params["radius"])
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(0, np.pi, 13))
        xs = c[0] + rad * np.cos(u) * np.sin(v)
        ys = c[1] + rad * np.sin(u) * np.sin(v)
        ax.plot_wireframe(xs, ys, c[2] + rad * np.cos(v), label=label, **style)
    elif kind == "box":
        c, size = np.asarray(params["center"], dtype=float), np.asarray(params["size"], float)
        corners = c + 0.5 * size * np.array(list(itertools.product((-1, 1), repeat=3)))
        for a, b in itertools.combinations(range(8), 2):
            if np.count_nonzero(corners[a] != corners[b]) == 1:  # an edge
                ax.plot(*np.array([corners[a], corners[b]]).T, label=label, **style)
                label = None
    elif kind == "plane":
        pt, n = np.asarray(params["point"], dtype=float), np.asarray(params["normal"], float)
        n = n / np.linalg.norm(n)
        e1 = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(n, e1)
        o = pt + (centre - pt) - np.dot(centre - pt, n) * n  # the plot's centre on the plane
        s = np.linspace(-half, half, 2)
        a, b = np.meshgrid(s, s)
        pts = o[:, None, None] + e1[:, None, None] * a + e2[:, None, None] * b
        ax.plot_surface(*pts, color="C1", alpha=0.2, label=label)
