"""The compiled core's source tree stays readable (issue 19 item 2): it mirrors the Python package
(``native/src/<topic>/<piece>.{hpp,cpp}``), no file under ``native/src`` is over 600 lines and no
C++ function body is over 150 lines.

The function scanner is a small brace matcher: comments, string and character literals are blanked
out, then every ``{`` at namespace or class scope whose header (the text since the previous ``;``,
``{`` or ``}``) has a parameter list and is not a control statement opens a function body, which
ends at its matching ``}``; braces inside a body (blocks, lambdas, initialisers) belong to it.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "dq_taskspace" / "native" / "src"
MAX_FILE_LINES = 600
MAX_FUNCTION_LINES = 150
CPP_SUFFIXES = {".cpp", ".hpp", ".h"}

_LITERAL = re.compile(
    r'//[^\n]*|/\*.*?\*/|R"([^(]*)\(.*?\)\1"|"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])*\'', re.DOTALL
)
_NOT_FUNCTION = re.compile(r"^\s*(namespace|class|struct|union|enum|extern)\b")
_CONTROL = re.compile(r"\b(if|for|while|switch|catch|do|else)\s*(\(|$)")


def _blank(text: str) -> str:
    """The text with comments and literals replaced by spaces (newlines kept, so lines count)."""
    return _LITERAL.sub(lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)


def function_lengths(text: str) -> list[tuple[int, int]]:
    """(first line, number of lines) of each function body in C++ source ``text``, from the line
    of its ``{`` to the line of its ``}``."""
    code = _blank(text)
    out: list[tuple[int, int]] = []
    depth = 0
    body_depth: int | None = None  # depth at which the current function body opened
    start_line = 0
    header_start = 0
    line = 1
    for i, ch in enumerate(code):
        if ch == "\n":
            line += 1
        elif ch == ";":
            if body_depth is None:
                header_start = i + 1
        elif ch == "{":
            if body_depth is None:
                header = code[header_start:i]
                flat = " ".join(header.split())
                if "(" in flat and not _NOT_FUNCTION.match(flat) and not _CONTROL.match(flat):
                    body_depth = depth
                    start_line = line
                header_start = i + 1
            depth += 1
        elif ch == "}":
            depth -= 1
            if body_depth is not None and depth == body_depth:
                out.append((start_line, line - start_line + 1))
                body_depth = None
            if body_depth is None:
                header_start = i + 1
    return out


def _sources() -> list[Path]:
    return sorted(p for p in SRC.rglob("*") if p.is_file())


def test_the_tree_mirrors_the_package() -> None:
    names = {str(p.relative_to(SRC)) for p in _sources()}
    for piece in (
        "common.hpp",
        "geometry/dualquat.hpp",
        "robot/robot.cpp",
        "trajectories/trajectory.cpp",
        "trajectories/joint_route.cpp",
        "trajectories/segments.cpp",
        "robot/collision.cpp",
        "qp/constraints/obstacles.cpp",
        "robot/geometry.cpp",
        "qp/constraints/whole_arm.cpp",
        "laws/law.cpp",
        "laws/dq.cpp",
        "laws/se3.cpp",
        "laws/geodesic.cpp",
        "laws/decoupled.cpp",
        "control/observer.cpp",
        "control/governor.cpp",
        "control/controller.cpp",
        "qp/osqp_api.cpp",
        "qp/torque_qp.cpp",
        "qp/problem.cpp",
        "qp/constraints/torque_limits.cpp",
        "qp/constraints/joint_limits.cpp",
        "sim/closed_loop.cpp",
        "sim/rigid_body.cpp",
        "sim/motion.hpp",
        "sim/probe.hpp",
        "bindings/module.cpp",
        "analysis/sweep.cpp",
    ):
        assert piece in names, piece
    # only robot/ includes Pinocchio; pybind11 only in bindings/ (and the _sweep module)
    for p in _sources():
        rel = str(p.relative_to(SRC))
        text = p.read_text()
        if rel not in ("robot/robot.cpp", "robot/collision.cpp", "robot/geometry.cpp"):
            assert "<pinocchio/" not in text, rel
            assert "<coal/" not in text, rel
        if not rel.startswith(("bindings/", "analysis/")):
            assert "pybind11" not in _blank(text), rel


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(SRC)))
def test_no_source_file_is_over_600_lines(path: Path) -> None:
    n = len(path.read_text().splitlines())
    assert n <= MAX_FILE_LINES, f"{path.relative_to(SRC)}: {n} lines"


_CPP = [p for p in _sources() if p.suffix in CPP_SUFFIXES]


@pytest.mark.parametrize("path", _CPP, ids=lambda p: str(p.relative_to(SRC)))
def test_no_function_is_over_150_lines(path: Path) -> None:
    long = [(ln, n) for ln, n in function_lengths(path.read_text()) if n > MAX_FUNCTION_LINES]
    rel = path.relative_to(SRC)
    assert not long, f"{rel}: functions (line, lines) over {MAX_FUNCTION_LINES}: {long}"


def test_the_scanner_finds_an_overlong_function_and_ignores_braces_in_literals() -> None:
    body = "\n".join(f"  x += {i};" for i in range(160))
    text = (
        "namespace dqt {\n"
        "struct S {\n"
        "  int f(int a) const { return a; }\n"
        "  double v[3] = {1, 2, 3};\n"
        "};\n"
        "// a comment with a { brace\n"
        'const char* s = "}{";\n'
        "int long_one(int x) {\n" + body + "\n  if (x) {\n    x = 0;\n  }\n  return x;\n}\n"
        "S::S(int a) : a_(a) {\n  auto l = [](int b) { return b; };\n}\n"
        "}  // namespace dqt\n"
    )
    found = function_lengths(text)
    assert found[0] == (3, 1)  # the one-line member function
    assert found[1] == (8, 166)  # long_one: 160 statements + if block + return + braces
    assert found[2][1] == 3  # the constructor with its lambda
    assert len(found) == 3
    assert [n for _, n in found if n > MAX_FUNCTION_LINES] == [166]
