"""The shared tail of the commands that run the arm (``track``, ``demo``, ``run``, ``soak``): the
``--view`` / ``--linger`` / ``--video`` flags, the live Meshcat view, the warnings and notes on
stderr, and :func:`report` (the table, the files written, the video, the JSON, the lingering
server).
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Callable, Iterable, Iterator
from typing import Any

from dq_taskspace._checks import printable
from dq_taskspace.cli._common import positive, write_json

__all__ = ["add_view_flags", "live_view", "print_warnings", "report"]


def add_view_flags(p: argparse.ArgumentParser) -> None:
    """``--view`` and ``--linger`` (``track``, ``demo``, ``run``: see :func:`_linger`)."""
    p.add_argument(
        "--view",
        action="store_true",
        help="stream to a live Meshcat (127.0.0.1) while simulating, at real time; the "
        "server keeps serving after the run until Ctrl-C or --linger (replay: dq-taskspace "
        "view --run DIR)",
    )
    p.add_argument(
        "--linger",
        type=positive("--linger", allow_zero=True),
        default=None,
        metavar="SECONDS",
        help="with --view: serve this long after the run, then exit (default: until Ctrl-C)",
    )
    p.add_argument("--video", metavar="PATH", type=_video_path, default=None,
                   help="also render the run to a video (.gif, or .mp4 with ffmpeg): the arm "
                   "and the end effector's path, headless (matplotlib)")  # fmt: skip


def _video_path(text: str) -> str:
    from dq_taskspace.errors import InvalidInput
    from dq_taskspace.viz.video import check_video_path

    try:
        return check_video_path(text)
    except InvalidInput as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--video: ")) from None


def print_warnings(command: str, caught: Any, notes: Any = ()) -> None:
    """The run's workspace and fallback warnings (``caught``, from
    ``warnings.catch_warnings(record=True)``) and its ``notes``, one stderr line each, control
    characters escaped; numpy's RuntimeWarnings and library notices are not for the user."""
    from dq_taskspace.jobs.track import FallbackWarning, WorkspaceWarning

    for w in caught:
        if issubclass(w.category, WorkspaceWarning | FallbackWarning):
            sys.stderr.write(f"dq-taskspace {command}: warning: {printable(w.message)}\n")
    for note in notes:
        sys.stderr.write(f"dq-taskspace {command}: note: {printable(note)}\n")


def _linger(viewer: Any, seconds: float | None) -> None:
    """Keep the live Meshcat server up after the run: ``seconds``, or until Ctrl-C (None).
    SIGTERM / SIGHUP still end the command (exit 128 + N)."""
    import time

    from dq_taskspace._process import Terminated

    if seconds == 0:
        return
    until = "until Ctrl-C" if seconds is None else f"for {seconds:g} s"
    sys.stderr.write(f"run finished; serving {viewer.url} {until}\n")
    sys.stderr.flush()
    deadline = None if seconds is None else time.monotonic() + seconds
    try:
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.2 if deadline is None else min(0.2, max(deadline - time.monotonic(), 0)))
            if viewer.server.process.poll() is not None:
                sys.stderr.write("the Meshcat server exited\n")
                return
    except Terminated:
        raise
    except KeyboardInterrupt:
        pass


@contextlib.contextmanager
def live_view(robot: Any, enabled: bool) -> Iterator[Any]:
    """The live Meshcat view of a run (``track --view``, ``run --view``), or None when not
    ``enabled``; its server is closed on the way out, whatever ends the run."""
    if not enabled:
        yield None
        return
    from dq_taskspace.viz.meshcat import LiveView

    viewer = LiveView(robot, realtime=True)
    sys.stderr.write(f"Meshcat (live, 127.0.0.1, real time): {viewer.url}\n")
    try:
        yield viewer
    finally:
        viewer.close()


def report(
    args: argparse.Namespace,
    summary: str,
    write: Callable[[], Iterable[Any]] | None,
    doc: Any,
    viewer: Any,
    *,
    video: tuple[Any, Any] | None = None,
) -> None:
    """The tail of a run's command: the summary table (stderr when the JSON goes to stdout),
    ``write()`` of the output files (None: no ``--out``) and the list of what it wrote, the
    ``--video`` of ``video = (robot, log)``, the JSON document, then the live view kept up
    for ``--linger``."""
    text_out = sys.stderr if args.json == "-" else sys.stdout
    if not args.quiet:
        text_out.write(summary + "\n")
    if write is not None:
        paths = write()
        if not args.quiet:
            text_out.write(f"wrote {', '.join(printable(p) for p in paths)}\n")
    if getattr(args, "video", None) and video is not None:
        from dq_taskspace.viz.video import write_video

        robot, log = video
        write_video(robot, log.t, log.q, args.video, title=args.command, progress=not args.quiet)
        if not args.quiet:
            text_out.write(f"wrote {printable(args.video)}\n")
    write_json(doc, args.json)
    if viewer is not None:
        _linger(viewer, args.linger)
