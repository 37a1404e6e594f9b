"""No module of the package reads another module's private state, and nothing picks a code path
with ``type(x) is`` (issue 19 item 6; the native bridge hands parameters over through each
piece's public ``native_config``, DESIGN.md).

The check is static (the AST of every file of ``dq_taskspace``):

(a) an attribute read ``x._name`` is allowed only when ``x`` is ``self`` or ``cls``, when
    ``_name`` is defined in the same file (``self._name = …``, ``def _name``, a class-level
    ``_name = …``: the file's own classes reading each other's state), or when ``x`` is a module
    from outside the package (``os._exit``); dunder names (``__self__``) are public;
(b) no ``from dq_taskspace.… import _name`` (``import x as _x`` of a public name is fine);
(c) no ``type(x) is / is not / in / not in …`` comparison.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import dq_taskspace

PACKAGE = Path(dq_taskspace.__file__).parent

#: (file relative to the package, the offending source text): each kept on purpose. Empty.
ALLOWED: frozenset[tuple[str, str]] = frozenset()

#: a namedtuple's public API is spelled with an underscore
NAMEDTUPLE_API = frozenset({"_replace", "_fields", "_asdict", "_make", "_field_defaults"})


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _defined_here(tree: ast.AST) -> set[str]:
    """Private names this file defines: functions/classes, class-level and ``self.`` targets."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.arg):
            names.add(node.arg)
    return {n for n in names if _private(n)}


def _foreign_modules(tree: ast.AST) -> set[str]:
    """Local names bound to modules from outside the package (``import os``)."""
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if not a.name.startswith("dq_taskspace"):
                    out.add(a.asname or a.name.split(".")[0])
    return out


def violations(source: str, filename: str = "<snippet>") -> list[str]:
    """Every breach of rules (a)-(c) in ``source``, as ``file:line: text``."""
    tree = ast.parse(source, filename)
    own = _defined_here(tree)
    foreign = _foreign_modules(tree)
    out: list[str] = []

    def add(node: ast.AST, what: str) -> None:
        text = ast.get_source_segment(source, node) or what
        if (filename, text) not in ALLOWED:
            out.append(f"{filename}:{getattr(node, 'lineno', 0)}: {what}: {text}")

    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr):
            v = node.value
            if isinstance(v, ast.Name) and (v.id in ("self", "cls") or v.id in foreign):
                continue
            if node.attr in own or node.attr in NAMEDTUPLE_API:
                continue
            add(node, "private read")
        elif isinstance(node, ast.ImportFrom):
            internal = node.level > 0 or (node.module or "").startswith("dq_taskspace")
            for a in node.names:
                if internal and _private(a.name):
                    add(node, f"private import {a.name}")
        elif isinstance(node, ast.Compare):
            left = node.left
            typed = (
                isinstance(left, ast.Call)
                and isinstance(left.func, ast.Name)
                and left.func.id == "type"
            )
            if typed and any(isinstance(op, ast.Is | ast.IsNot | ast.In | ast.NotIn)
                             for op in node.ops):  # fmt: skip
                add(node, "type() dispatch")
    return out


def test_the_package_reads_no_private_state_of_other_modules() -> None:
    found: list[str] = []
    for f in sorted(PACKAGE.rglob("*.py")):
        found += violations(f.read_text(encoding="utf-8"), str(f.relative_to(PACKAGE)))
    assert found == []


@pytest.mark.parametrize(
    ("snippet", "what"),
    [
        ("def f(law):\n    return law._kp\n", "private read"),
        ("def f(qp):\n    return qp._prob._solver\n", "private read"),
        ("from dq_taskspace.sim.arm import _errors\n", "private import _errors"),
        ("from ..qp.torque_qp import _OSQP_STATUS\n", "private import _OSQP_STATUS"),
        ("def f(x, A):\n    return type(x) is A\n", "type() dispatch"),
        ("def f(x, A, B):\n    return type(x) in (A, B)\n", "type() dispatch"),
        ("import dq_taskspace.sim.arm as arm\narm._errors\n", "private read"),
    ],
)
def test_the_checker_finds_a_private_read_added_back(snippet: str, what: str) -> None:
    found = violations(snippet)
    assert found and all(f": {what}:" in f for f in found), found


@pytest.mark.parametrize(
    "snippet",
    [
        "class A:\n    def f(self):\n        return self._x\n",
        "class A:\n    def __init__(self):\n        self._x = 1\n    def g(self, o):\n"
        "        return o._x\n",  # the file's own state
        "import os\nos._exit(0)\n",
        "def f(m):\n    return m.__self__, m.__func__\n",
        "def f(t):\n    return t._replace(a=1)\n",
        "from dq_taskspace.robot.model import check_keys as _check_keys\n",
        "def f(x, A):\n    return isinstance(x, A)\n",
    ],
)
def test_the_checker_lets_public_and_own_reads_pass(snippet: str) -> None:
    assert violations(snippet) == []
