"""Output files that appear whole and together, or not at all; checked before any work.

Two pieces shared by every job that writes files:

* :func:`check_outputs` — before the run: every output folder can be created and written (a
  real probe file is created and removed: ``os.access`` says yes to root on ``/sys``), and no
  output path is a directory or another non-regular file. Raises
  :class:`~dq_taskspace.errors.InvalidInput` naming the flag, so a long run never ends in
  "cannot write".
* :class:`OutputDir` — the files of one run in one folder, as a transaction. Each file is
  written under a temporary name in the folder (``.<stem>.partial-<pid><suffix>``, the suffix
  kept so that matplotlib and numpy pick the format); :meth:`OutputDir.commit` then renames
  them all into place (``os.replace``, atomic on POSIX) with SIGINT/SIGTERM/SIGHUP held back,
  so an interrupted run leaves no half-written file and no mix of old and new files.

Stale files: at commit, the files an earlier run of the same command left in the folder
(``stale`` glob patterns, e.g. the PNGs of a run with plots when this one has
``--no-plots``) that this run did not write are removed; no other file in the folder is
touched (nor any hidden file). Temporary files of a run that was killed (SIGKILL) are removed
too. A single file outside the folder (``--md``, ``--json``) joins the same commit
(:meth:`OutputDir.file`).
"""

from __future__ import annotations

import contextlib
import os
import signal
import stat
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from dq_taskspace.errors import InvalidInput

__all__ = ["OutputDir", "check_outputs", "probe_folder"]

_PARTIAL = ".partial-"
_HELD = (signal.SIGINT, signal.SIGTERM, *((signal.SIGHUP,) if hasattr(signal, "SIGHUP") else ()))


def probe_folder(folder: str | os.PathLike[str], flag: str) -> Path:
    """Create ``folder`` (and its parents) if missing and check that a file can be created in
    it, by creating and removing one. InvalidInput naming ``flag`` otherwise."""
    p = Path(folder)
    if p.exists() and not p.is_dir():
        raise InvalidInput(f"{flag}: {str(p)!r} exists and is not a directory",
                           name=flag, value=str(p))  # fmt: skip
    try:
        p.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".dq-taskspace-probe-", dir=p)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise InvalidInput(f"{flag}: cannot write in {str(p)!r} ({exc.strerror or exc})",
                           name=flag, value=str(p)) from None  # fmt: skip
    return p


def _check_target(path: Path, flag: str, *, streams: bool = False) -> bool:
    """``path`` may be written: it is absent or a regular file (or, with ``streams``, a
    character device or FIFO such as ``/dev/null``, written to directly). Returns whether it
    is such a stream."""
    try:
        mode = path.stat().st_mode if streams else path.lstat().st_mode
    except FileNotFoundError:
        return False
    except OSError as exc:
        raise InvalidInput(f"{flag}: cannot use {str(path)!r} ({exc.strerror or exc})",
                           name=flag, value=str(path)) from None  # fmt: skip
    if streams and (stat.S_ISCHR(mode) or stat.S_ISFIFO(mode)):
        if not os.access(path, os.W_OK):
            raise InvalidInput(f"{flag}: {str(path)!r} is not writable", name=flag,
                               value=str(path))  # fmt: skip
        return True
    if not stat.S_ISREG(mode):
        kind = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
        raise InvalidInput(f"{flag}: {str(path)!r} is {kind}", name=flag, value=str(path))
    return False


def check_outputs(
    *,
    out_dir: str | os.PathLike[str] | None = None,
    names: Iterable[str] = (),
    files: Mapping[str, str | os.PathLike[str] | None] | None = None,
    out_flag: str = "--out",
) -> None:
    """Check before any work that every output can be written (module doc).

    Args:
        out_dir: the run's output folder (created if missing), or None.
        names: file names the run will write in ``out_dir``.
        files: flag -> single output file (``--json``, ``--md``...); None and ``-`` (stdout)
            are skipped.
        out_flag: the flag that names ``out_dir`` in messages.
    """
    if out_dir is not None:
        root = probe_folder(out_dir, out_flag)
        for name in names:
            _check_target(root / name, out_flag)
    for flag, path in (files or {}).items():
        if path is None or str(path) == "-":
            continue
        p = Path(path)
        if not _check_target(p, flag, streams=True):
            probe_folder(p.parent, flag)


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP that arrive within the block are handled after it (the
    previous handlers run then); in a thread other than the main one, nothing is deferred."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, _frame: caught.append(signum))
                for sig in _HELD}  # fmt: skip
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, signal.SIG_DFL if old is None else old)
        for sig in caught[:1]:
            handler = previous[sig]
            if callable(handler):
                handler(sig, None)
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), sig)


class OutputDir:
    """The files of one run in ``root``, committed together (module doc).

    Usage::

        with OutputDir(out, stale=("metrics.json", "*.png")) as d:
            np.savez(d.path("run.npz"), ...)
            fig.savefig(d.path("errors.png"))
            d.write_text_to(md_path, text, flag="--md")   # a file outside ``out`` (--md)
        d.written   # the final paths, once committed

    Leaving the block normally commits; an exception (Ctrl-C and signals included) discards
    every temporary file and leaves the folder as it was.

    A file outside ``root`` (:meth:`file`, e.g. a report given by ``--md``) is written under a
    temporary name beside its target (a rename is atomic only within one file system) and
    renamed in the same commit; a character device or FIFO target (``/dev/null``) is written
    to directly after the renames (renaming over it would replace the device).
    """

    def __init__(self, root: str | os.PathLike[str], *, stale: Sequence[str] = ()) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self._stale = tuple(stale)
        self._pending: dict[Path, tuple[Path, str]] = {}  # final path -> (temporary, flag)
        self._streams: dict[Path, Path] = {}  # device or FIFO -> temporary in root
        self.written: list[Path] = []
        for old in self.root.glob(f".*{_PARTIAL}*"):  # left by a killed run
            with contextlib.suppress(OSError):
                if old.is_file():
                    old.unlink()

    @staticmethod
    def _partial(folder: Path, name: str) -> Path:
        p = Path(name)
        return folder / f".{p.stem}{_PARTIAL}{os.getpid()}{p.suffix}"

    def path(self, name: str) -> Path:
        """The temporary path to write ``name`` to (renamed to ``root/name`` at commit)."""
        if not name or "/" in name or name.startswith("."):
            raise InvalidInput(f"output name {name!r} must be a plain file name", name="name")
        tmp = self._partial(self.root, name)
        self._pending[self.root / name] = (tmp, "--out")
        return tmp

    def file(self, target: str | os.PathLike[str], flag: str) -> Path:
        """The temporary path to write the single file ``target`` (given by ``flag``, anywhere)
        to: renamed to ``target`` in the same commit (class doc)."""
        target = Path(target)
        if target.parent.resolve() == self.root.resolve():
            return self.path(target.name)
        if _check_target(target, flag, streams=True):
            tmp = self._partial(self.root, f"stream-{len(self._streams)}{target.suffix}")
            self._streams[target] = tmp
            return tmp
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = self._partial(target.parent, target.name)
        self._pending[target] = (tmp, flag)
        return tmp

    def write_text(self, name: str, text: str) -> None:
        """Write ``text`` (UTF-8) as ``name``."""
        self.path(name).write_text(text, encoding="utf-8")

    def write_text_to(self, target: str | os.PathLike[str], text: str, *, flag: str) -> None:
        """Write ``text`` (UTF-8) as the single file ``target`` (:meth:`file`)."""
        self.file(target, flag).write_text(text, encoding="utf-8")

    def commit(self) -> list[Path]:
        """Rename every written file into place and remove the stale ones; returns the final
        paths. Signals are held back until it is done (it takes microseconds)."""
        for final in [f for f, (tmp, _) in self._pending.items() if not tmp.is_file()]:
            del self._pending[final]  # asked for but not written (e.g. a skipped scene)
        for final, (_, flag) in self._pending.items():
            _check_target(final, flag)
        with _signals_deferred():
            for pattern in self._stale:
                for f in self.root.glob(pattern):
                    if (f not in self._pending and not f.name.startswith(".")
                            and f.is_file() and not f.is_symlink()):  # fmt: skip
                        f.unlink()
            for final, (tmp, _) in self._pending.items():
                os.replace(tmp, final)
                self.written.append(final)
            self._pending.clear()
        for target, tmp in self._streams.items():
            if tmp.is_file():
                with target.open("wb") as f:
                    f.write(tmp.read_bytes())
                tmp.unlink()
                self.written.append(target)
        self._streams.clear()
        return self.written

    def discard(self) -> None:
        """Remove every temporary file written so far."""
        for tmp in [t for t, _ in self._pending.values()] + list(self._streams.values()):
            with contextlib.suppress(OSError):
                tmp.unlink()
        self._pending.clear()
        self._streams.clear()

    def __enter__(self) -> OutputDir:
        return self

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
