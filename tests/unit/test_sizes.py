"""Sizes a reader can take in: no package file over 700 lines, no function over 150, no CLI
module over 300 (the command line only parses flags; the work is in the jobs).

The files and functions still over a limit are listed in :data:`ALLOWED`, each with why it is
still there; the list only shrinks (a new file or function over a limit fails). A synthetic
source shows each limit is enforced.
"""

from __future__ import annotations

import ast
from pathlib import Path

import dq_taskspace

PACKAGE = Path(dq_taskspace.__file__).parent
FILE_LINES = 700
CLI_LINES = 300
FUNCTION_LINES = 150

#: Over a limit for now, with the reason (``file`` or ``file::function``, package-relative).
#: Empty: every file and function fits; a new entry needs a reason and a plan to split it.
ALLOWED: dict[str, str] = {}


def oversize(source: str, rel: str) -> list[str]:
    """What in ``source`` (the file ``rel`` of the package) is over a limit."""
    out = []
    n = len(source.splitlines())
    limit = CLI_LINES if rel.startswith("cli/") else FILE_LINES
    if n > limit:
        out.append(f"{rel}: {n} lines > {limit}")

    def walk(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            name = prefix
            if isinstance(child, ast.ClassDef):
                name = f"{prefix}{child.name}."
            elif isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef):
                size = (child.end_lineno or child.lineno) - child.lineno + 1
                if size > FUNCTION_LINES:
                    out.append(f"{rel}::{prefix}{child.name}: {size} lines > {FUNCTION_LINES}")
                name = f"{prefix}{child.name}."
            walk(child, name)

    walk(ast.parse(source), "")
    return out


def test_no_file_or_function_over_its_limit() -> None:
    found = []
    for f in sorted(PACKAGE.rglob("*.py")):
        rel = f.relative_to(PACKAGE).as_posix()
        found += oversize(f.read_text(encoding="utf-8"), rel)
    new = [v for v in found if v.split(":")[0] not in ALLOWED and v.split(": ")[0] not in ALLOWED]
    assert new == [], "split these (or, with a reason, list them in ALLOWED)"


def test_the_allow_list_names_only_what_is_still_over() -> None:
    found = []
    for f in sorted(PACKAGE.rglob("*.py")):
        found += oversize(f.read_text(encoding="utf-8"), f.relative_to(PACKAGE).as_posix())
    over = {v.split(": ")[0] for v in found} | {v.split(":")[0] for v in found}
    assert sorted(set(ALLOWED) - over) == [], "remove these from ALLOWED: they fit now"


def test_each_limit_is_enforced_on_a_synthetic_source() -> None:
    body = "\n".join(f"    x{i} = {i}" for i in range(150))
    long_function = f"def f():\n{body}\n    return 0\n"
    assert oversize(long_function, "jobs/x.py") == ["jobs/x.py::f: 152 lines > 150"]
    method = f"class A:\n    def g(self):\n{body.replace('    ', '        ')}\n        return 0\n"
    assert oversize(method, "jobs/x.py") == ["jobs/x.py::A.g: 152 lines > 150"]
    assert oversize("x = 1\n" * 701, "jobs/x.py") == ["jobs/x.py: 701 lines > 700"]
    assert oversize("x = 1\n" * 301, "cli/x.py") == ["cli/x.py: 301 lines > 300"]
    assert oversize("x = 1\n" * 300, "cli/x.py") == oversize("x = 1\n" * 700, "jobs/x.py") == []
