"""JSON output shared by every job: numpy values become plain numbers, non-finite floats
become ``null``, files are written whole (a temporary name in the same folder, then renamed)."""

from __future__ import annotations

import json
import math
import os
import secrets
import stat
import sys
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["json_text", "jsonable", "write_json", "write_text_atomic"]


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy arrays/scalars as lists/numbers and non-finite floats as ``None``."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def json_text(data: Any) -> str:
    """``data`` as indented strict JSON text (no NaN/Infinity literals), newline-terminated."""
    return json.dumps(jsonable(data), indent=2, allow_nan=False) + "\n"


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all: a temporary file beside it, then
    :func:`os.replace` (atomic on POSIX). The parent folder is created if missing; the file
    gets the usual permissions (0666 less the umask), as a plain ``open`` would give it.

    A character device or a FIFO (``/dev/null``, ``/dev/stdout``, a named pipe) is written to
    directly: renaming a file over it would replace the device."""
    p = Path(path)
    if _is_stream(p):
        with p.open("w", encoding="utf-8") as f:
            f.write(text)
        return
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.parent / f".{p.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _is_stream(p: Path) -> bool:
    """Is ``p`` an existing character device or FIFO?"""
    try:
        mode = p.stat().st_mode
    except OSError:
        return False
    return stat.S_ISCHR(mode) or stat.S_ISFIFO(mode)


def write_json(data: dict[str, Any], path: str | None) -> None:
    """Write ``data`` as JSON to ``path`` (``-`` is stdout, ``None`` nothing)."""
    if path is None:
        return
    text = json_text(data)
    if path == "-":
        sys.stdout.write(text)
        sys.stdout.flush()
    else:
        write_text_atomic(path, text)
