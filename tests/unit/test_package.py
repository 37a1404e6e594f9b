"""The package's public surface: every name in ``__all__`` resolves, and importing the package
stays light (the algebra needs neither Pinocchio nor OSQP)."""

from __future__ import annotations

import subprocess
import sys

import dq_taskspace


def test_every_public_name_resolves():
    for name in dq_taskspace.__all__:
        assert getattr(dq_taskspace, name) is not None, name
    assert len(set(dq_taskspace.__all__)) == len(dq_taskspace.__all__)


def test_import_is_light():
    code = (
        "import sys, dq_taskspace; "
        "print(','.join(m for m in ('pinocchio', 'osqp', 'meshcat') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
