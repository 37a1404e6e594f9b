"""PNG plots of a tracking run (matplotlib's object API with the Agg canvas: no pyplot, no
global state, nothing opens a window).

Every function takes plain arrays (SI units) and the output path, writes one PNG and returns
its path.
"""

from __future__ import annotations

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


def plot_path(path: str | Path, x: ArrayLike, x_ref: ArrayLike, title: str = "") -> Path:
    """The executed end-effector path in 3-D (base frame) with the reference."""
    p = dq_translation(np.asarray(x))
    r = dq_translation(np.asarray(x_ref))
    fig = Figure(figsize=(6.5, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*r.T, color="grey", ls="--", lw=1.2, label="reference")
    ax.plot(*p.T, color="C0", lw=1.5, label="executed")
    ax.scatter(*p[0], color="C2", s=25, label="start")
    ax.scatter(*p[-1], color="C3", s=25, label="end")
    allp = np.vstack([p, r])
    centre = 0.5 * (allp.max(0) + allp.min(0))
    half = 0.5 * max(float((allp.max(0) - allp.min(0)).max()), 1e-3)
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
