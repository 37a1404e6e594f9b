"""Fixtures of the robustness tests."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import pytest

from dq_taskspace.cli import main


@pytest.fixture
def cli(capsys) -> Callable[[Sequence[str]], tuple[int, str, str]]:
    """``cli(argv)`` runs ``dq-taskspace argv`` in this process: (exit status, stdout, stderr)."""

    def run(argv: Sequence[str]) -> tuple[int, str, str]:
        capsys.readouterr()
        try:
            code = main(list(argv))
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 2
        out, err = capsys.readouterr()
        return code, out, err

    return run
