"""Soak runs, network binding, output confinement and config safety (issue 8, items 5 and 6).

* ``dq-taskspace soak``: a short soak passes with every count at zero and steady memory, and a
  soak whose robot cannot hold itself (torque limits below gravity) fails with exit status 1.
* The live Meshcat server listens on 127.0.0.1 only (checked in ``/proc/net/tcp``, not only
  in the URL string). ``tests/viz/test_viz.py`` (viz owner) did not test the socket when this was
  written; this test checks the listening sockets and is skipped where viz.py is missing.
* ``track --out DIR`` writes files only under DIR (run in an empty temporary cwd).
* Nothing in a robot TOML is executed: a loader / frame string holding Python code is looked
  up as a name, fails with a ConfigError and has no side effect.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from urllib.parse import urlparse

import pytest

from dq_taskspace.cli import main
from dq_taskspace.errors import ConfigError, InvalidInput
from dq_taskspace.jobs.soak import SoakSpec, rss_mb, run_soak
from dq_taskspace.robot.model import ROBOTS_DIR, load_robot

INJECT = "__import__('os').system('touch PWNED')"


def _main(argv, capsys) -> tuple[int, str, str]:
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else 2
    out, err = capsys.readouterr()
    return code, out, err


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


# ---------------------------------------------------------------------------------------------
# soak
# ---------------------------------------------------------------------------------------------


def test_short_soak_passes_and_reports_the_counts(tmp_path, capsys) -> None:
    out = tmp_path / "soak.json"
    code, _, err = _main(["soak", "--minutes", "0.05", "--hold", "1.5", "--ramp", "0.8",
                          "--seed", "3", "--json", str(out), "--quiet"], capsys)  # fmt: skip
    assert code == 0, err
    assert err == ""
    data = json.loads(out.read_text())
    assert data["passed"] is True and data["failures"] == []
    assert data["warnings"] == [] and data["qp_fallback_share"] == 0.0
    assert data["targets"] == 2
    assert data["simulated_s"] == pytest.approx(3.0)
    assert data["steps"] == 3000
    for key in ("nan_count", "torque_limit_violations", "position_limit_violations",
                "velocity_limit_violations"):  # fmt: skip
        assert data[key] == 0, key
    assert 0.0 < data["max_speed_ratio"] <= 1.0 + 1e-6
    assert 0.0 < data["max_torque_ratio"] <= 1.0
    assert isinstance(data["qp_inaccurate"], int) and data["qp_inaccurate"] >= 0
    mem = data["memory"]
    assert mem["failures"] == 0 and mem["rss_max_growth_mb"] <= 64.0
    assert mem["rss_baseline_mb"] > 0.0


def test_soak_takes_the_joint_route_when_asked(tmp_path, capsys) -> None:
    """``soak --route joint`` (refused before: its loop's reference was the default circle, for
    which the joint route does not apply) routes every target by the joint route and passes."""
    out = tmp_path / "soak.json"
    code, _, err = _main(["soak", "--route", "joint", "--minutes", "0.05", "--hold", "1.5",
                          "--ramp", "0.8", "--seed", "3", "--json", str(out), "--quiet"],
                         capsys)  # fmt: skip
    assert code == 0, err
    data = json.loads(out.read_text())
    assert data["passed"] is True and data["failures"] == []
    assert data["targets"] == 2 and data["routes"] == {"screw": 0, "joint": 2}


def test_soak_fails_with_exit_1_when_the_arm_cannot_hold_itself(tmp_path, capsys) -> None:
    """A Panda whose torque limits are 5 % of the model's (joint 4 needs 22 N·m at home, gets
    4.35 N·m) falls; the soak reports the joint-limit violations and exits 1."""
    weak = tmp_path / "weak_panda.toml"
    weak.write_text(
        (ROBOTS_DIR / "panda.toml")
        .read_text()
        .replace('name = "panda"', 'name = "weak_panda"')
        .replace("torque_limit_scale = 1.0", "torque_limit_scale = 0.05")
    )
    out = tmp_path / "soak.json"
    code, text, err = _main(["soak", "--robot", str(weak), "--minutes", "0.02", "--hold", "1.2",
                             "--ramp", "0.5", "--json", str(out)], capsys)  # fmt: skip
    assert code == 1, err
    data = json.loads(out.read_text())
    assert data["passed"] is False
    assert data["position_limit_violations"] + data["velocity_limit_violations"] > 0
    assert data["torque_limit_violations"] == 0 and data["nan_count"] == 0
    assert data["qp_fallbacks"] > 0
    assert any("limit violations" in f for f in data["failures"])
    assert "FAILED" in text


def test_a_soak_that_mostly_fell_back_warns_and_exits_1(tmp_path, capsys) -> None:
    """The QP failed in more than 10 % of the soak's control steps (here all 1200: the Panda
    with 5 % of its torque limits falls against its joint limits, where no torque within the
    limits brakes it): the fallback warning of ``track`` and ``run`` (one stderr line, the
    JSON's ``warnings``, ``qp_fallback_share``) and exit 1; the verdict names it beside the
    check failures, and it alone fails the soak (``passed`` without the check failures)."""
    from dataclasses import replace

    from dq_taskspace.cli.soak import _summary
    from dq_taskspace.jobs.track import FallbackWarning

    weak = tmp_path / "weak_panda.toml"
    weak.write_text((ROBOTS_DIR / "panda.toml").read_text()
                    .replace("torque_limit_scale = 1.0", "torque_limit_scale = 0.05"))  # fmt: skip
    out = tmp_path / "soak.json"
    code, text, err = _main(["soak", "--robot", str(weak), "--minutes", "0.02", "--hold", "1.2",
                             "--ramp", "0.5", "--json", str(out), "--quiet"], capsys)  # fmt: skip
    assert code == 1, err
    warning = (
        "the torque QP failed in 1200 of 1200 control steps (100%): those steps applied "
        "the safe torque (gravity and damping), not the task; the run did not track"
    )
    assert err.splitlines() == [f"dq-taskspace soak: warning: {warning}"]
    assert text == ""
    data = json.loads(out.read_text())
    assert data["warnings"] == [warning]
    assert data["qp_fallback_share"] == 1.0 and data["qp_fallbacks"] == data["steps"] == 1200
    assert data["passed"] is False
    with pytest.warns(FallbackWarning, match="failed in 1200 of 1200"):
        res = run_soak(SoakSpec(robot=str(weak), minutes=0.02, hold=1.2, ramp=0.5))
    assert res.fell_back and res.warnings == (warning,)
    verdict = _summary(res).splitlines()[-1 - len(res.failures)]  # then the failure lines
    n = len(res.failures)
    assert verdict.endswith(f"FAILED ({n} failures; the QP failed in 100% of the control steps)")
    only = replace(res, failures=())  # the fallbacks alone
    assert not only.passed
    assert _summary(only).splitlines()[-1].endswith(
        "FAILED (the QP failed in 100% of the control steps)")  # fmt: skip


def test_soak_reports_qp_inaccurate_steps_per_target_and_in_total(capsys) -> None:
    """The count of control steps whose QP answer was used unverified: per target (the loop's
    count), their sum in the JSON, and a line of the printed summary."""
    from dq_taskspace.cli.soak import _summary
    from dq_taskspace.jobs.soak import soak_json

    res = run_soak(SoakSpec(minutes=0.05, hold=1.5, ramp=0.8, seed=3))
    data = soak_json(res, targets=True)
    per = [t["qp_inaccurate"] for t in data["per_target"]]
    assert len(per) == 2 and all(isinstance(n, int) and n >= 0 for n in per)
    assert data["qp_inaccurate"] == res.qp_inaccurate == sum(per)
    line = next(x for x in _summary(res).splitlines() if x.startswith("QP steps inaccurate"))
    assert line.split()[-1] == str(res.qp_inaccurate)


@pytest.mark.parametrize(
    ("fields", "name"),
    [
        ({"minutes": 0.0}, "minutes"),
        ({"minutes": -1.0}, "minutes"),
        ({"minutes": float("nan")}, "minutes"),
        ({"hold": 1.0, "ramp": 1.0}, "ramp"),
        ({"law": "pid"}, "law"),
        ({"seed": -1}, "seed"),
        ({"memory_limit_mb": 0.0}, "memory_limit_mb"),
        ({"robot": "nosuch"}, "robot"),
    ],
)
def test_soak_spec_is_validated(fields, name) -> None:
    with pytest.raises(InvalidInput, match=name):
        run_soak(SoakSpec(**fields))


def test_rss_is_measured() -> None:
    """rss_mb sees 64 MB of freshly mapped pages once they are touched (an anonymous mmap, so
    the allocator cannot hand back pages that are already resident)."""
    import mmap

    a = rss_mb()
    block = mmap.mmap(-1, 64 * 2**20)
    try:
        for i in range(0, len(block), mmap.PAGESIZE):
            block[i] = 1
        b = rss_mb()
    finally:
        block.close()
    assert a > 10.0 and b - a > 32.0


# ---------------------------------------------------------------------------------------------
# network binding
# ---------------------------------------------------------------------------------------------


def _listening(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp{,6}) of the sockets listening on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            parts = line.split()
            addr, hexport = parts[1].split(":")
            if parts[3] == "0A" and int(hexport, 16) == port:  # 0A = LISTEN
                found.add(addr)
    return found


@pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc/net/tcp")
def test_live_meshcat_server_listens_on_loopback_only() -> None:
    """Both of the server's sockets (HTTP/websocket and ZeroMQ) listen on 127.0.0.1 only:
    checked in the kernel's socket table, not only in the URLs it prints."""
    viz = pytest.importorskip("dq_taskspace.viz.meshcat")
    loopback = {"0100007F", "0000000000000000FFFF00000100007F", "00000000000000000000000001000000"}
    with viz.MeshcatServer() as server:
        web, zmq = urlparse(server.web_url), urlparse(server.zmq_url)
        assert web.hostname == "127.0.0.1" and zmq.hostname == "127.0.0.1"
        for port in (web.port, zmq.port):
            addrs = _listening(port)
            assert addrs, f"nothing listens on port {port}"
            assert addrs <= loopback, f"port {port} also listens on {addrs - loopback}"


def test_track_view_starts_without_a_traceback(capsys) -> None:
    """Regression: 'track --view' imported viz.LiveViewer, which viz.py never had (ImportError
    traceback); fixed by the lead in e9b236f (viz.LiveView)."""
    try:
        code, _, err = _main(
            ["track", "--view", "--duration", "0.002", "--quiet", "--linger", "0"], capsys
        )
    except ImportError as e:
        pytest.fail(f"ImportError escaped main(): {e}")
    assert code == 0, err


# ---------------------------------------------------------------------------------------------
# files only under --out
# ---------------------------------------------------------------------------------------------


def test_track_writes_only_under_out(tmp_path, monkeypatch, capsys) -> None:
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    out = cwd / "results" / "run1"
    args = ["track", "--duration", "0.02", "--quiet", "--out", str(out)]
    if importlib.util.find_spec("dq_taskspace.viz.meshcat") is None:
        args.append("--no-scene")  # viz.py (viz owner) not there yet
    before_tmp = _files(tmp_path)
    code, _, err = _main(args, capsys)
    assert code == 0, err
    new = _files(tmp_path) - before_tmp
    assert new, "nothing was written"
    outside = {p for p in new if out not in p.parents and p != out and p not in out.parents}
    assert not outside, f"written outside --out: {sorted(map(str, outside))}"
    names = {p.name for p in out.iterdir()}
    assert {"metrics.json", "run.npz"} <= names


# ---------------------------------------------------------------------------------------------
# nothing in a config file is executed
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("key", "line"),
    [
        ("loader", 'loader = "panda"'),
        ("ee_frame", 'ee_frame = "panda_hand_tcp"'),
        ("name", 'name = "panda"'),
    ],
)
def test_code_in_a_robot_toml_is_not_executed(tmp_path, monkeypatch, capsys, key, line) -> None:
    monkeypatch.chdir(tmp_path)
    evil = tmp_path / "evil.toml"
    text = (ROBOTS_DIR / "panda.toml").read_text()
    assert line in text
    evil.write_text(text.replace(line, f'{key} = "{INJECT}"'))
    if key == "name":
        # the name is only a label: the robot loads and nothing runs
        robot = load_robot(evil)
        assert robot.name == INJECT
    else:
        with pytest.raises(ConfigError, match=key):
            load_robot(evil)
        # and from the command line: exit 2, one line, no side effect
        code, _, err = _main(["track", "--robot", str(evil), "--duration", "0.01"], capsys)
        assert code == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "PWNED").exists()
    assert not Path("PWNED").exists()


def test_robot_name_is_not_a_path_or_code(tmp_path, monkeypatch) -> None:
    """A robot *name* is looked up in robots/ only: code or '../' does not leave it."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "panda.toml").write_text("this is not a robot")  # a decoy in the cwd
    assert load_robot("panda").config.path.resolve().parent == ROBOTS_DIR.resolve()
    with pytest.raises(InvalidInput, match="unknown robot"):
        load_robot(INJECT.replace("/", ""))
    assert not (tmp_path / "PWNED").exists()


def test_the_package_does_not_import_eval_helpers() -> None:
    """No module of the package calls eval/exec or pickle-loads data (a static check of the
    sources: none of these names appears in code)."""
    import dq_taskspace

    root = Path(dq_taskspace.__file__).parent
    bad = []
    for p in root.rglob("*.py"):
        src = p.read_text(encoding="utf-8")
        for needle in ("eval(", "exec(", "pickle.load", "allow_pickle=True", "yaml.load("):
            for i, ln in enumerate(src.splitlines(), 1):
                s = ln.strip()
                if needle in s and not s.startswith("#") and ".eval(" not in s:
                    bad.append(f"{p.relative_to(root)}:{i}: {s}")
    assert not bad, bad
