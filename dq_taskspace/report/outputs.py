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

The manifest: every commit writes (whole: temporary file, then ``os.replace``, in the same
signal-held block) ``.dq-taskspace-manifest.json`` in the folder, listing each file the
project wrote there with its SHA-256, size and ``by`` (the command that wrote it: ``track``,
``demo``, ``compare``, ``paper``, ``run <scenario path>``). A later run into the folder
removes or overwrites only a file that the manifest lists as written by the same command and
that is unchanged since (same digest): a *foreign* file (not listed, listed for another
command, or changed since) with an output's name is refused by :func:`check_outputs` before
any work (InvalidInput naming ``--out``: exit 2, one line), unless ``force`` (``--force``),
which lets this run overwrite it; a foreign file is never removed, ``force`` or not.

Stale files: at commit, the files an earlier run of the same command wrote in the folder
(``stale`` glob patterns, e.g. the PNGs of a run with plots when this one has
``--no-plots``; listed in the manifest) that this run did not write are removed; no other
file in the folder is touched (nor any hidden file). Temporary files of a run that was killed
(SIGKILL) are removed too. A single file outside the folder (``--md``, ``--json``) joins the
same commit (:meth:`OutputDir.file`); a file named by such a flag is the user's choice and is
not checked against the manifest.

Folders: :func:`check_outputs` creates a missing output folder only to probe it and removes
what it created; :class:`OutputDir` creates it for the writing and removes what it created if
the run is discarded, so a refused or interrupted run leaves no empty folder behind.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import signal
import stat
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dq_taskspace.errors import InvalidInput

__all__ = [
    "MANIFEST",
    "OutputDir",
    "check_outputs",
    "foreign_reason",
    "probe_folder",
    "read_manifest",
]

_PARTIAL = ".partial-"
#: the file listing what the project wrote in an output folder (module doc)
MANIFEST = ".dq-taskspace-manifest.json"
_MANIFEST_MAX = 1 << 20  # bytes; a larger "manifest" is not ours


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_manifest(root: str | os.PathLike[str]) -> dict[str, dict[str, Any]]:
    """The files the manifest in ``root`` lists: name -> ``{"sha256", "size", "by"}``; empty
    when there is none or it is not a well-formed manifest (then every file counts as
    foreign)."""
    path = Path(root) / MANIFEST
    try:
        if not path.is_file() or path.is_symlink() or path.stat().st_size > _MANIFEST_MAX:
            return {}
        files = json.loads(path.read_text(encoding="utf-8"))["files"]
    except (OSError, ValueError, TypeError, KeyError):
        return {}
    if not isinstance(files, dict):
        return {}
    return {name: e for name, e in files.items()
            if isinstance(name, str) and isinstance(e, dict) and isinstance(e.get("sha256"), str)
            and isinstance(e.get("size"), int) and isinstance(e.get("by"), str)}  # fmt: skip


def foreign_reason(root: Path, name: str, manifest: Mapping[str, Mapping[str, Any]],
                   source: str) -> str | None:  # fmt: skip
    """Why ``root/name`` may not be replaced or removed by a run of ``source`` (module doc),
    or None when it is absent or the manifest lists it, unchanged, as ``source``'s."""
    path = root / name
    try:
        size = path.lstat().st_size
    except FileNotFoundError:
        return None
    entry = manifest.get(name)
    if entry is None:
        return f"was not written by dq-taskspace (not listed in {MANIFEST})"
    if entry["by"] != source:
        return f"was written by 'dq-taskspace {entry['by']}', not by this command"
    if entry["size"] != size or entry["sha256"] != _sha256(path):
        return "was changed since dq-taskspace wrote it"
    return None


def _foreign_error(path: Path, reason: str, flag: str) -> InvalidInput:
    return InvalidInput(f"{flag}: {str(path)!r} {reason}; move it, choose another {flag} or "
                        "pass --force to overwrite it", name=flag, value=str(path))  # fmt: skip


def _missing_dirs(p: Path) -> list[Path]:
    """``p`` and its ancestors that do not exist, deepest first."""
    missing = []
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    return missing


def _remove_empty(dirs: Iterable[Path]) -> None:
    """rmdir each of ``dirs`` (deepest first) that is empty; stop at the first that is not."""
    for d in dirs:
        try:
            d.rmdir()
        except OSError:
            return


_HELD = (signal.SIGINT, signal.SIGTERM, *((signal.SIGHUP,) if hasattr(signal, "SIGHUP") else ()))


def probe_folder(folder: str | os.PathLike[str], flag: str) -> Path:
    """Check that ``folder`` can be created (if missing) and written, by creating it and a
    file in it; the file and the folders this created are removed again (a run refused later
    leaves no empty folder). InvalidInput naming ``flag`` otherwise."""
    p = Path(folder)
    if p.exists() and not p.is_dir():
        raise InvalidInput(f"{flag}: {str(p)!r} exists and is not a directory",
                           name=flag, value=str(p))  # fmt: skip
    created = _missing_dirs(p)
    try:
        p.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".dq-taskspace-probe-", dir=p)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise InvalidInput(f"{flag}: cannot write in {str(p)!r} ({exc.strerror or exc})",
                           name=flag, value=str(p)) from None  # fmt: skip
    finally:
        _remove_empty(created)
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
    source: str | None = None,
    patterns: Iterable[str] = (),
    force: bool = False,
) -> None:
    """Check before any work that every output can be written (module doc).

    Args:
        out_dir: the run's output folder (probed; not left behind if it was missing), or None.
        names: file names the run will write in ``out_dir``.
        files: flag -> single output file (``--json``, ``--md``...); None and ``-`` (stdout)
            are skipped.
        out_flag: the flag that names ``out_dir`` in messages.
        source: the command that will write ``out_dir`` (the manifest's ``by``); given, every
            existing file of ``names`` and of the glob ``patterns`` (the files it may replace
            or remove) must be this command's own (:func:`foreign_reason`), unless ``force``.
    """
    if out_dir is not None:
        root = probe_folder(out_dir, out_flag)
        for name in names:
            _check_target(root / name, out_flag)
        if source is not None and not force and root.is_dir():
            manifest = read_manifest(root)
            candidates = dict.fromkeys(names)
            for pattern in patterns:
                candidates.update(dict.fromkeys(f.name for f in sorted(root.glob(pattern))
                                                if not f.name.startswith(".")))  # fmt: skip
            for name in candidates:
                reason = foreign_reason(root, name, manifest, source)
                if reason is not None:
                    raise _foreign_error(root / name, reason, out_flag)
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
            d.save_npz("run.npz", t=t, q=q)
            fig.savefig(d.path("errors.png"))
            d.write_text_to(md_path, text, flag="--md")   # a file outside ``out`` (--md)
        d.written   # the final paths, once committed

    Leaving the block normally commits; an exception (Ctrl-C and signals included) discards
    every temporary file and leaves the folder as it was (a folder it created is removed).

    ``source`` is the command writing (the manifest's ``by``); a file of ``root`` that is not
    ``source``'s own (:func:`foreign_reason`) is never removed, and overwritten only with
    ``force`` (else :meth:`commit` raises InvalidInput and discards: :func:`check_outputs`
    refuses the same before the work, so this is only for a file that appeared meanwhile).

    A file outside ``root`` (:meth:`file`, e.g. a report given by ``--md``) is written under a
    temporary name beside its target (a rename is atomic only within one file system) and
    renamed in the same commit; a character device or FIFO target (``/dev/null``) is written
    to directly after the renames (renaming over it would replace the device).
    """

    def __init__(self, root: str | os.PathLike[str], *, stale: Sequence[str] = (),
                 source: str = "api", force: bool = False) -> None:  # fmt: skip
        self.root = Path(root)
        self._created = _missing_dirs(self.root)  # removed again if the run is discarded
        self.root.mkdir(parents=True, exist_ok=True)
        self._stale = tuple(stale)
        self.source = source
        self.force = force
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

    def save_npz(self, name: str, *, compressed: bool = True, **arrays: Any) -> None:
        """Write ``arrays`` as the NumPy archive ``name`` (``np.savez_compressed``, or
        ``np.savez`` without ``compressed``), with SIGINT, SIGTERM and SIGHUP held back until
        the archive is closed: ``zipfile`` cannot be unwound from inside a member's write (its
        ``close``, run again by the garbage collector, raises over the interrupt and prints a
        traceback), so a signal lands after the archive is whole and then discards it with
        the rest of the run."""
        if not name.endswith(".npz"):  # NumPy would append ".npz" to the temporary name
            raise InvalidInput(f"output name {name!r} must end in .npz", name="name", value=name)
        save = np.savez_compressed if compressed else np.savez
        path = self.path(name)
        with _signals_deferred():
            save(path, **arrays)

    def write_text_to(self, target: str | os.PathLike[str], text: str, *, flag: str) -> None:
        """Write ``text`` (UTF-8) as the single file ``target`` (:meth:`file`)."""
        self.file(target, flag).write_text(text, encoding="utf-8")

    def commit(self) -> list[Path]:
        """Rename every written file into place, remove the stale ones and write the manifest
        (module doc); returns the final paths. Signals are held back until it is done."""
        for final in [f for f, (tmp, _) in self._pending.items() if not tmp.is_file()]:
            del self._pending[final]  # asked for but not written (e.g. a skipped scene)
        manifest = read_manifest(self.root)
        for final, (_, flag) in self._pending.items():
            _check_target(final, flag)
            reason = (foreign_reason(self.root, final.name, manifest, self.source)
                      if final.parent == self.root and flag == "--out" else None)  # fmt: skip
            if reason is not None and not self.force:
                self.discard()
                raise _foreign_error(final, reason, flag)
        entries = {final.name: {"sha256": _sha256(tmp), "size": tmp.stat().st_size,
                                "by": self.source}
                   for final, (tmp, _) in self._pending.items()
                   if final.parent == self.root}  # fmt: skip
        with _signals_deferred():
            for pattern in self._stale:
                for f in self.root.glob(pattern):
                    if (f not in self._pending and not f.name.startswith(".")
                            and f.is_file() and not f.is_symlink()
                            and foreign_reason(self.root, f.name, manifest,
                                               self.source) is None):  # fmt: skip
                        f.unlink()
            for final, (tmp, _) in self._pending.items():
                os.replace(tmp, final)
                self.written.append(final)
            self._pending.clear()
            if entries:
                self._write_manifest({**manifest, **entries})
        for target, tmp in self._streams.items():
            if tmp.is_file():
                with target.open("wb") as f:
                    f.write(tmp.read_bytes())
                tmp.unlink()
                self.written.append(target)
        self._streams.clear()
        return self.written

    def _write_manifest(self, files: Mapping[str, Any]) -> None:
        """The manifest, whole (temporary file + rename), listing the ``files`` still there."""
        present = {n: e for n, e in sorted(files.items()) if (self.root / n).is_file()}
        tmp = self._partial(self.root, MANIFEST.lstrip("."))
        tmp.write_text(json.dumps({"tool": "dq-taskspace", "version": 1, "files": present},
                                  indent=1) + "\n", encoding="utf-8")  # fmt: skip
        os.replace(tmp, self.root / MANIFEST)

    def discard(self) -> None:
        """Remove every temporary file written so far."""
        for tmp in [t for t, _ in self._pending.values()] + list(self._streams.values()):
            with contextlib.suppress(OSError):
                tmp.unlink()
        self._pending.clear()
        self._streams.clear()
        _remove_empty(self._created)

    def __enter__(self) -> OutputDir:
        return self

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()
