"""Every script of ``examples/`` runs from the ``examples/`` folder and exits 0 (short runs)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def run_example(name: str, *args: str) -> str:
    out = subprocess.run([sys.executable, name, *args], cwd=EXAMPLES, capture_output=True,
                         text=True, timeout=1200)  # fmt: skip
    assert out.returncode == 0, f"{name}: exit {out.returncode}\n{out.stdout}\n{out.stderr}"
    return out.stdout


def test_every_example_is_tested_and_has_a_main() -> None:
    scripts = sorted(p.name for p in EXAMPLES.glob("*.py"))
    tested = {"track_circle.py", "custom_law.py", "urdf_arm.py", "compare_executor.py"}
    assert set(scripts) == tested
    for name in scripts:
        text = (EXAMPLES / name).read_text()
        assert "def main(" in text and 'if __name__ == "__main__":' in text, name


def test_track_circle_plots(tmp_path) -> None:
    out = run_example("track_circle.py", "--duration", "1", "--out", str(tmp_path))
    for png in ("errors.png", "path.png"):
        assert (tmp_path / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    err_mm = float(re.search(r"position error max ([\d.]+) mm", out).group(1))
    assert err_mm < 1.0  # [mm] on the ramp-in of a 10 cm circle


def test_custom_law_matches_the_builtin_dq_law() -> None:
    out = run_example("custom_law.py", "--duration", "1")
    assert "dq_memoryless" in out
    diff = float(re.search(r"largest torque difference between the two runs: (\S+)", out)[1])
    assert diff < 1e-6  # [N·m]: λ stays +1 on the circle, the same law


def test_urdf_arm_loads_and_tracks(tmp_path) -> None:
    out = run_example("urdf_arm.py", "--duration", "1", "--out", str(tmp_path))
    assert (tmp_path / "my_arm.toml").is_file()
    assert "Robot('my_arm', nv=6, ee_frame='tool0')" in out and "QP failures 0" in out


@pytest.mark.slow
def test_compare_with_a_process_pool() -> None:
    out = run_example("compare_executor.py", "--tasks", "2", "--workers", "2",
                      "--duration", "1.0")  # fmt: skip
    assert out.startswith("2 tasks") and "success rate" in out
