"""Hostile files and absurd values: exit 2 and exactly one stderr line (issue 16, items 3, 4, 5,
7 (the up-front ranges) and 12).

* ``view --run`` on a bad ``.npz``: truncated, corrupt compressed data, object arrays, strings,
  complex numbers, a single ``.npy`` renamed: one line naming the file (and the array).
* A robot "TOML" that is a device (``/dev/zero``), a FIFO, a directory or larger than 1 MiB is
  refused before it is read.
* ``view --run D --robot my/arm.toml`` replays with the given robot; without ``--robot`` a run of
  a robot file that still exists replays from it.
* Hostile TOML values: a name with terminal escape codes, ``lock_positions`` far outside the
  joint's limits, ``torque_limit_scale`` = 1e-300 (named by its TOML key), QP weights and
  gains of 1e300 — each refused with its key and the allowed range.
"""

from __future__ import annotations

import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

from dq_taskspace.robot.model import ROBOTS_DIR

PANDA = (ROBOTS_DIR / "panda.toml").read_text()


def _one_line_error(code: int, out: str, err: str, command: str) -> str:
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"dq-taskspace {command}: error: ")
    assert "Traceback" not in err and "\x1b" not in err
    return lines[0]


def _toml(tmp_path: Path, old: str, new: str, name: str = "arm.toml") -> Path:
    assert old in PANDA
    p = tmp_path / name
    p.write_text(PANDA.replace(old, new))
    return p


# ---------------------------------------------------------------------------------------------
# view --run on bad .npz files
# ---------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def good_npz(tmp_path_factory) -> Path:
    from dq_taskspace.robot.model import load_robot

    d = tmp_path_factory.mktemp("npz")
    q = np.tile(load_robot("panda").q_home, (400, 1)) + np.linspace(0, 0.1, 400)[:, None]
    np.savez_compressed(d / "run.npz", t=np.arange(400) * 1e-3, q=q, law=np.array("dq"),
                        robot=np.array("panda"))  # fmt: skip
    return d / "run.npz"


def _corrupt_data(src: Path, dst: Path) -> None:
    """Flip bytes inside the compressed data of the 'q' member (the zip directory intact)."""
    raw = bytearray(src.read_bytes())
    with zipfile.ZipFile(src) as z:
        info = z.getinfo("q.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra)
    for k in range(start + 20, start + info.compress_size - 20, 7):
        raw[k] ^= 0x5A
    dst.write_bytes(bytes(raw))


@pytest.mark.parametrize(
    "kind, message",
    [
        ("truncated", r"cannot read '.*bad.npz': File is not a zip file"),
        ("corrupt", r"'.*bad.npz': cannot read array 'q' \(error: Error -3 while decompressing"),
        ("object", r"cannot read array 'q' \(ValueError: Object arrays cannot be loaded"),
        ("strings", r"array 'q' must be real numbers, 2-D; got dtype <U3, shape \(3, 7\)"),
        ("complex", r"array 'q' must be real numbers, 2-D; got dtype complex128"),
        ("npy", r"'.*bad.npz' is a single array, not an .npz archive"),
        ("law array", r"'law' must be a string, got dtype float64, shape \(3,\)"),
        ("no q", r"'.*bad.npz' has no 'q' array"),
    ],
)
def test_view_refuses_a_bad_npz_in_one_line(tmp_path, cli, good_npz, kind, message) -> None:
    bad = tmp_path / "bad.npz"
    if kind == "truncated":
        bad.write_bytes(good_npz.read_bytes()[: good_npz.stat().st_size // 2])
    elif kind == "corrupt":
        _corrupt_data(good_npz, bad)
    elif kind == "object":
        np.savez(bad, q=np.array([[1.0, 2.0], [3.0]], dtype=object), allow_pickle=True)
    elif kind == "strings":
        np.savez(bad, q=np.full((3, 7), "0.1"))
    elif kind == "complex":
        np.savez(bad, q=np.ones((3, 7)) * 1j)
    elif kind == "npy":
        with bad.open("wb") as f:
            np.save(f, np.ones((3, 7)))
    elif kind == "law array":
        np.savez(bad, q=np.zeros((3, 7)), law=np.ones(3))
    else:
        np.savez(bad, t=np.zeros(3))
    line = _one_line_error(*cli(["view", "--run", str(bad), "--html", str(tmp_path / "s.html")]),
                           "view")  # fmt: skip
    assert __import__("re").search(message, line), line
    assert not (tmp_path / "s.html").exists()


def test_view_replays_a_run_of_a_robot_file(tmp_path, cli) -> None:
    arm = _toml(tmp_path, 'name = "panda"', 'name = "myarm"', "my_arm.toml")
    out = tmp_path / "run"
    code, _, err = cli(["track", "--robot", str(arm), "--duration", "0.05", "--out", str(out),
                        "--quiet", "--no-plots", "--no-scene"])  # fmt: skip
    assert code == 0, err
    html = tmp_path / "s.html"
    code, _, err = cli(["view", "--run", str(out), "--robot", str(arm), "--html", str(html)])
    assert code == 0, err
    assert html.stat().st_size > 0
    html.unlink()
    code, _, err = cli(["view", "--run", str(out), "--html", str(html)])  # the stored path
    assert code == 0, err
    arm.rename(tmp_path / "moved.toml")
    line = _one_line_error(*cli(["view", "--run", str(out), "--html", str(html)]), "view")
    assert line.endswith("the run was made with robot 'myarm', which is not a packaged robot; "
                         "pass --robot PATH.toml")  # fmt: skip


# ---------------------------------------------------------------------------------------------
# robot files
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["/dev/zero", "fifo", "directory", "2 MiB"])
def test_special_or_huge_robot_files_are_refused_before_reading(tmp_path, cli, kind) -> None:
    if kind == "/dev/zero":
        path = "/dev/zero"
    elif kind == "fifo":
        path = str(tmp_path / "arm.toml")
        os.mkfifo(path)  # opening it for reading would block forever
    elif kind == "directory":
        path = str(tmp_path / "arm.toml")
        os.mkdir(path)
    else:
        path = str(tmp_path / "arm.toml")
        Path(path).write_text("#" * (2 << 20))
    line = _one_line_error(*cli(["track", "--robot", path, "--duration", "0.05"]), "track")
    want = "larger than 1024 KiB, not a robot file" if kind == "2 MiB" else "not a regular file"
    assert line == f"dq-taskspace track: error: {path!r}: {want}"


@pytest.mark.parametrize(
    "old, new, message",
    [
        (
            'name = "panda"',
            'name = "\\u001b]0;PWNED\\u0007arm"',
            "key 'name': expected at most 64 printable characters, got '\\x1b]0;PWNED\\x07arm'",
        ),
        (
            "lock_positions = [0.04, 0.04]",
            "lock_positions = [1e300, -1e300]",
            "key 'lock_positions': 1e+300 for joint 'panda_finger_joint1' is outside its limits "
            "[0, 0.04]",
        ),
        (
            "torque_limit_scale = 1.0",
            "torque_limit_scale = 1e-300",
            "key 'torque_limit_scale': must be in [0.001, 1], got 1e-300",
        ),
        (
            "torque_limit_scale = 1.0",
            "torque_limit_scale = 0.01",
            "key 'torque_limit_scale': 0.01: joint 2 needs 3.99 N·m against gravity at q0 but its "
            "limit is 0.87 N·m: the arm cannot be held",
        ),
        ("w_tau = 1e-7", "w_tau = 1e300", "key 'qp.w_tau': must be in [0, 1000], got 1e+300"),
        (
            "w_posture = 1e-5",
            "w_posture = 1e300",
            "key 'qp.w_posture': must be in (0, 1000], got 1e+300",
        ),
        (
            "posture_kp = 100.0",
            "posture_kp = 1e300",
            "key 'qp.posture_kp': must be in (0, 10000], got 1e+300",
        ),
    ],
)
def test_hostile_toml_values_are_refused_with_their_key(tmp_path, cli, old, new, message) -> None:
    arm = _toml(tmp_path, old, new)
    line = _one_line_error(*cli(["track", "--robot", str(arm), "--duration", "0.05"]), "track")
    assert line == f"dq-taskspace track: error: {arm}: {message}"


def test_a_name_with_escape_codes_is_never_printed_raw(tmp_path, cli) -> None:
    """Even a Robot built from Python with such a name (no TOML check) prints escaped."""
    from dq_taskspace._checks import printable

    assert printable("arm\x1b]0;PWNED\x07") == "arm\\x1b]0;PWNED\\x07"
    path = tmp_path / "\x1b[2Jarm.toml"  # a file name with escape codes, in an error line
    line = _one_line_error(*cli(["track", "--robot", str(path)]), "track")
    assert "\\x1b[2Jarm.toml" in line


@pytest.mark.parametrize(
    "argv, message",
    [
        (["track", "--kp", "1e300"], "--kp: gains must be in (0, 1e+06], got '1e300'"),
        (
            ["track", "--kd", "1,1,1,1,1,1e7"],
            "--kd: gains must be in (0, 1e+06], got '1,1,1,1,1,1e7'",
        ),
        (["rigid", "--kp", "1e300"], "--kp: gains must be in (0, 1e+06], got '1e300'"),
        (["compare", "--kp", "1e300"], "--kp: gains must be in (0, 1e+06], got '1e300'"),
    ],
)
def test_absurd_gains_are_refused_up_front(cli, argv, message) -> None:
    line = _one_line_error(*cli(argv), argv[0])
    assert line == f"dq-taskspace {argv[0]}: error: {message}"
