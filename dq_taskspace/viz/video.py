"""A run as a video a person can share: ``--video PATH`` on ``demo``, ``track`` and ``run``.

The renderer is matplotlib's, off screen (the Agg backend: no display, no browser): per frame,
the arm as the polyline through its joint origins (Pinocchio forward kinematics of the logged
joint positions, base frame, metres), the end effector's path so far (blue) over the whole
path in grey, from a fixed camera whose box holds every frame. Frames are taken at ``fps`` of
simulated time (at most :data:`MAX_FRAMES`, evenly spread over the run when it is longer).
``.gif`` is written with Pillow (a matplotlib dependency), ``.mp4`` (H.264) with ffmpeg: the one
on the ``PATH``, else the static binary of the ``imageio-ffmpeg`` wheel (``pip install
'.[video]'``; the test extra has it). The file appears whole (temporary name, then rename).
"""

from __future__ import annotations

import os
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dq_taskspace.errors import InvalidInput

__all__ = [
    "MAX_FRAMES",
    "SUFFIXES",
    "arm_axes",
    "arm_points",
    "check_video_path",
    "ffmpeg_exe",
    "write_video",
]

#: most frames a video gets (a longer run is sampled evenly)
MAX_FRAMES = 600
#: the formats written
SUFFIXES = (".gif", ".mp4")


def ffmpeg_exe() -> str | None:
    """The ffmpeg executable: the one on the ``PATH``, else imageio-ffmpeg's bundled binary,
    else None."""
    found = shutil.which("ffmpeg")
    if found is not None:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError:  # the wheel's binary is missing for this platform
        return None


def check_video_path(path: str) -> str:
    """``path`` when it ends in a written format (and ffmpeg is there for ``.mp4``); else
    :class:`InvalidInput` naming ``--video`` (an argparse ``type``)."""
    suffix = Path(path).suffix.lower()
    if suffix not in SUFFIXES:
        raise InvalidInput(f"--video: {path!r} must end in .gif or .mp4", name="--video",
                           value=path)  # fmt: skip
    if suffix == ".mp4" and ffmpeg_exe() is None:
        raise InvalidInput(f"--video: {path!r}: MP4 needs ffmpeg (none on the PATH and no "
                           "imageio-ffmpeg: pip install 'dq-taskspace[video]'); write a .gif "
                           "instead", name="--video", value=path)  # fmt: skip
    return path


def arm_points(robot: Any, q: np.ndarray) -> np.ndarray:
    """(len(q), joints + 2, 3) base-frame points of each configuration: the base, every joint
    origin, the end-effector frame [m]."""
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    out = np.empty((len(q), model.njoints + 1, 3))
    for k, qk in enumerate(np.asarray(q, dtype=float)):
        pin.forwardKinematics(model, data, qk)
        pin.updateFramePlacement(model, data, robot.frame_id)
        out[k, : model.njoints] = [data.oMi[j].translation for j in range(model.njoints)]
        out[k, -1] = data.oMf[robot.frame_id].translation
    return out


def arm_axes(fig: Any, points: Sequence[np.ndarray], *, min_half: float, pad: float,
             elev: float, azim: float) -> tuple[Any, np.ndarray, float]:  # fmt: skip
    """A 3-D axes on ``fig`` (a matplotlib Figure) for the arm, base frame, metres: an
    equal-sided box centred on the bounding box of ``points`` (arrays of shape (..., 3) [m]),
    half side ``max(half its largest extent, min_half) × pad`` [m], the axes labelled, the
    camera at elevation ``elev`` and azimuth ``azim`` [deg]. Returns (axes, the box's centre
    (3,) [m], its half side [m]); the video's and the picture's (:mod:`.picture`) set-up."""
    lo = np.min([p.reshape(-1, 3).min(0) for p in points], axis=0)
    hi = np.max([p.reshape(-1, 3).max(0) for p in points], axis=0)
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, min_half) * pad
    ax = fig.add_subplot(projection="3d")
    for set_lim, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        set_lim(c - half, c + half)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    return ax, centre, half


def _frames(t: np.ndarray, fps: float) -> np.ndarray:
    """Log rows at ``fps`` of simulated time, at most :data:`MAX_FRAMES`, the last row last."""
    times = np.arange(t[0], t[-1], 1.0 / fps)
    idx = np.unique(np.append(np.searchsorted(t, times).clip(0, len(t) - 1), len(t) - 1))
    if len(idx) > MAX_FRAMES:
        idx = idx[np.linspace(0, len(idx) - 1, MAX_FRAMES).round().astype(int)]
    return idx


def write_video(robot: Any, t: Any, q: Any, path: str | os.PathLike[str], *, fps: float = 15.0,
                title: str = "", progress: bool = True) -> int:  # fmt: skip
    """Render the run (log times ``t`` [s], joint positions ``q`` (N, nq) [rad]) into ``path``
    (``.gif`` or ``.mp4``; module docstring); returns the number of frames."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import animation
    from matplotlib.figure import Figure
    from tqdm import tqdm

    path = Path(check_video_path(str(path)))
    t, q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
    idx = _frames(t, fps)
    pts = arm_points(robot, q[idx])
    ee = arm_points(robot, q[:: max(1, len(q) // 2000)])[:, -1]
    fig = Figure(figsize=(6.4, 4.8), dpi=100)
    ax, _, _ = arm_axes(fig, [pts, ee], min_half=0.1, pad=1.1, elev=25, azim=-60)
    ax.plot(*ee.T, color="0.75", lw=1)
    (arm,) = ax.plot([], [], [], "-o", color="0.2", lw=3, ms=4)
    (trail,) = ax.plot([], [], [], color="tab:blue", lw=2)
    label = ax.set_title("")
    if path.suffix.lower() == ".gif":
        writer: Any = animation.PillowWriter(fps=fps)
    else:
        matplotlib.rcParams["animation.ffmpeg_path"] = ffmpeg_exe()
        yuv420 = ["-pix_fmt", "yuv420p"]  # the pixel format every player decodes
        writer = animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=yuv420)
    tmp = path.with_name(f".{path.stem}.partial-{os.getpid()}{path.suffix}")
    trail_pts = pts[:, -1]
    try:
        with writer.saving(fig, str(tmp), dpi=100):
            for k in tqdm(range(len(idx)), desc="video", unit="frame", file=sys.stderr,
                          disable=not progress):  # fmt: skip
                arm.set_data_3d(*pts[k].T)
                trail.set_data_3d(*trail_pts[: k + 1].T)
                label.set_text(f"{title}  t = {t[idx[k]]:.2f} s".strip())
                writer.grab_frame()
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return len(idx)
