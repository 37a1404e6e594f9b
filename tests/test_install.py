"""The install a user makes: a fresh clone, ``pip install .`` (not editable) into a fresh venv,
then the CLI from another directory. The robot TOMLs must come from the wheel (package data),
not from the clone or the working directory.

Slow: it builds the wheel and installs every dependency into an empty venv (no
``--system-site-packages``, so a dependency missing from pyproject.toml fails here). The wheel's
native module comes from setup.py's build cache when this checkout's own install compiled the
same sources against the same versions (CI: ``make test``'s ``pip install -e``), else it is
compiled (a few minutes); either way it must load from site-packages and run the default track
natively. It tests the committed ``HEAD`` of this checkout (``git clone`` copies commits, not
the working tree).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


def _run(argv: list[str], cwd: Path, env: dict[str, str]) -> subprocess.CompletedProcess:
    out = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True, timeout=1800)
    assert out.returncode == 0, f"{argv}: exit {out.returncode}\n{out.stdout}\n{out.stderr}"
    return out


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git")
def test_pip_install_of_a_fresh_clone_runs_from_any_directory(tmp_path) -> None:
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    clone, venv, elsewhere = tmp_path / "clone", tmp_path / "venv", tmp_path / "elsewhere"
    elsewhere.mkdir()
    _run(["git", "clone", "-q", str(REPO), str(clone)], tmp_path, env)
    _run([sys.executable, "-m", "venv", str(venv)], tmp_path, env)
    py = venv / "bin" / "python"
    _run([str(py), "-m", "pip", "install", "-q", "."], clone, env)

    track = _run(
        [
            str(venv / "bin" / "dq-taskspace"),
            "track",
            "--duration",
            "1",
            "--json",
            "-",
        ],
        elsewhere,
        env,
    )
    data = json.loads(track.stdout)
    assert data["robot"] == "panda" and data["qp_failures"] == 0
    # the wheel built the native module and it loads from site-packages (issue 14); the
    # default run (disturbance observer on) is native
    assert data["backend"] == "native" and data["observer"] is True, track.stderr
    assert data["position_error_m"]["max"] < 1e-3  # [m]; the default circle is tracked to ~0.02 mm

    code = (
        "import json, dq_taskspace\n"
        "from dq_taskspace.robot.model import ROBOTS_DIR, available_robots, load_robot\n"
        "robots = available_robots()\n"
        "print(json.dumps({'package': dq_taskspace.__file__, 'robots_dir': str(ROBOTS_DIR),\n"
        "    'robots': {n: load_robot(n).nv for n in robots}}))\n"
    )
    info = json.loads(_run([str(py), "-c", code], elsewhere, env).stdout)
    shipped = sorted(p.stem for p in (REPO / "robots").glob("*.toml"))
    assert sorted(info["robots"]) == shipped and len(shipped) >= 4
    assert all(nv >= 6 for nv in info["robots"].values())
    # everything comes from the venv's site-packages: not the clone, not the cwd
    site = str(venv / "lib")
    assert info["package"].startswith(site) and info["robots_dir"].startswith(site)

    # the example scenarios ship in the wheel: listed and run by name from an empty folder
    cli = str(venv / "bin" / "dq-taskspace")
    listed = json.loads(_run([cli, "run", "--list", "--json", "-"], elsewhere, env).stdout)
    names = sorted(r["name"] for r in listed["scenarios"])
    assert names == sorted(p.stem for p in (REPO / "examples" / "scenarios").glob("*.toml"))
    assert all(r["file"].startswith(site) for r in listed["scenarios"])
    empty = tmp_path / "empty"
    empty.mkdir()
    pp = json.loads(_run([cli, "run", "pick_and_place", "--json", "-"], empty, env).stdout)
    assert pp["scenario"] == "pick_and_place" and pp["segments"], pp
    assert all(s["reached"] for s in pp["segments"]), pp["segments"]
