"""Outputs appear whole and together or not at all, and are checked before the work (issue 16,
items 2 and 6).

* ``track --out DIR`` interrupted (SIGINT or SIGTERM, sent the moment its first temporary file
  appears in DIR) leaves DIR exactly as the earlier run left it: same files, same bytes, no
  temporary file; ``run.npz`` stays readable.
* A re-run with ``--no-plots`` removes the earlier run's PNGs (stale outputs); files that are
  not outputs of the command are never touched.
* An output path that is a directory, a folder that cannot be written (``/sys``), or
  ``compare --scene-task`` out of range: exit 2, one stderr line, before any work (nothing on
  stdout, nothing written).
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from dq_taskspace._process import Terminated
from dq_taskspace.cli import main as cli_main
from dq_taskspace.errors import InvalidInput
from dq_taskspace.report.outputs import MANIFEST, OutputDir, check_outputs

TRACK = ["track", "--duration", "0.2", "--quiet"]


def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.iterdir()) if p.is_file()}  # fmt: skip


def _names(folder: Path) -> list[str]:
    """The files in ``folder`` but the project's manifest."""
    return sorted(p.name for p in folder.iterdir() if p.name != MANIFEST)


def _sys_unwritable() -> bool:
    try:
        fd, tmp = tempfile.mkstemp(dir="/sys")
    except OSError:
        return True
    os.close(fd)
    os.unlink(tmp)
    return False


needs_unwritable_sys = pytest.mark.skipif(not _sys_unwritable(), reason="/sys is writable here")


def _signal_status(pid: int) -> str:
    """The SigIgn/SigCgt masks of ``pid`` (Linux ``/proc``), or '' elsewhere."""
    try:
        lines = Path(f"/proc/{pid}/status").read_text().splitlines()
    except OSError:
        return ""
    return " ".join(line for line in lines if line.startswith(("SigIgn", "SigCgt")))


@pytest.mark.parametrize(
    "stop", [KeyboardInterrupt(), Terminated(signal.SIGTERM)], ids=["SIGINT", "SIGTERM"]
)
def test_a_clean_up_failing_under_the_interrupt_still_ends_as_interrupted(
    monkeypatch, capsys, stop
) -> None:
    """The interrupt landing inside a library call whose clean-up then raises over it
    (``zipfile``'s close inside ``np.savez_compressed`` raised ``ValueError`` when SIGINT hit a
    member's write: exit 1 and a traceback, found by the test below under load): the run still
    ends as interrupted, 130 (SIGTERM 143), one stderr line, no traceback."""
    import dq_taskspace.cli.track as track

    def run(args) -> int:
        try:
            raise stop
        finally:
            raise ValueError(
                "Can't close the ZIP file while there is an open writing handle on it."
            )

    monkeypatch.setattr(track, "run", run)
    assert cli_main(["track", "--quiet"]) == (130 if type(stop) is KeyboardInterrupt else 143)
    err = capsys.readouterr().err
    assert "Traceback" not in err and "ZIP" not in err and len(err.splitlines()) == 1, err


def _interrupt_when_writing(proc: subprocess.Popen, out: Path, sig: int) -> None:
    """Send ``sig`` to ``proc`` the moment its first temporary file appears in ``out`` (the
    writing has begun); it must exit 130 (SIGINT) or 143 (SIGTERM) without a traceback."""
    deadline = time.monotonic() + 600.0
    while not any(".partial-" in p.name for p in out.iterdir()):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline
        time.sleep(0.002)
    status = _signal_status(proc.pid)  # what the child does with signals, for the message
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == (130 if sig == signal.SIGINT else 143), f"{status}\n{err}"
    assert "Traceback" not in err


# ---------------------------------------------------------------------------------------------
# OutputDir itself
# ---------------------------------------------------------------------------------------------


def test_output_dir_commits_together_and_discards_on_interrupt(tmp_path) -> None:
    (tmp_path / "a.txt").write_text("old a")
    (tmp_path / "b.png").write_text("old b")
    (tmp_path / "mine.txt").write_text("not an output")
    with OutputDir(tmp_path, force=True) as d:  # an earlier run of this source wrote them
        d.write_text("a.txt", "old a")
        d.write_text("b.png", "old b")
    with pytest.raises(KeyboardInterrupt), OutputDir(tmp_path, stale=("*.txt", "*.png")) as d:
        d.write_text("a.txt", "new a")
        assert (tmp_path / "a.txt").read_text() == "old a"  # nothing in place before commit
        raise KeyboardInterrupt
    before = _digest(tmp_path)
    assert {n: before[n] for n in _names(tmp_path)} == {
        n: hashlib.sha256(t.encode()).hexdigest() for n, t in
        (("a.txt", "old a"), ("b.png", "old b"), ("mine.txt", "not an output"))}  # fmt: skip
    with OutputDir(tmp_path, stale=("*.txt", "b.png")) as d:
        d.write_text("a.txt", "new a")
    assert d.written == [tmp_path / "a.txt"]
    # b.png stale (the manifest lists it); mine.txt matches "*.txt" but is not listed: kept
    assert _names(tmp_path) == ["a.txt", "mine.txt"]
    assert (tmp_path / "a.txt").read_text() == "new a"


class _InterruptsWhenPickled:
    """An object that sends this process SIGINT when it is pickled: a Ctrl-C landing inside
    a member's write of a NumPy archive."""

    def __reduce__(self):
        os.kill(os.getpid(), signal.SIGINT)
        return (int, (7,))


def test_save_npz_holds_an_interrupt_back_until_the_archive_is_whole(tmp_path) -> None:
    """A Ctrl-C during :meth:`OutputDir.save_npz` is raised after the archive is closed,
    every member written (``zipfile`` cannot be unwound from inside a member's write: its
    close raised over the interrupt and printed a traceback, found by
    test_interrupted_track_leaves_the_earlier_run_intact under load)."""
    interrupted = False
    with OutputDir(tmp_path) as d:
        try:
            d.save_npz("run.npz", first=np.array([_InterruptsWhenPickled()], dtype=object),
                       second=np.arange(3.0))  # fmt: skip
        except KeyboardInterrupt:
            interrupted = True
    assert interrupted
    with np.load(tmp_path / "run.npz", allow_pickle=True) as z:
        assert sorted(z.files) == ["first", "second"]
        assert z["first"].tolist() == [7] and z["second"].tolist() == [0.0, 1.0, 2.0]
    # a name NumPy would extend (".npz" appended to the temporary file): refused, naming it
    with pytest.raises(InvalidInput, match=r"'run' must end in \.npz"), OutputDir(tmp_path) as d:
        d.save_npz("run", x=np.zeros(2))


def test_output_dir_removes_the_temporary_files_of_a_killed_run(tmp_path) -> None:
    (tmp_path / ".metrics.partial-12345.json").write_text("{")
    with OutputDir(tmp_path) as d:
        d.write_text("metrics.json", "{}")
    assert sorted(p.name for p in tmp_path.iterdir()) == [MANIFEST, "metrics.json"]


def test_check_outputs_refuses_directories_and_unwritable_folders(tmp_path) -> None:
    (tmp_path / "scene.html").mkdir()
    with pytest.raises(InvalidInput, match=r"--out: .*scene.html' is a directory"):
        check_outputs(out_dir=tmp_path, names=["metrics.json", "scene.html"])
    with pytest.raises(InvalidInput, match=r"--json: .* is a directory"):
        check_outputs(files={"--json": tmp_path})
    (tmp_path / "file").write_text("")
    with pytest.raises(InvalidInput, match=r"--out: .* is not a directory"):
        check_outputs(out_dir=tmp_path / "file")
    check_outputs(out_dir=tmp_path / "new" / "dir", files={"--json": tmp_path / "x" / "m.json"})
    assert not (tmp_path / "new").exists() and not (tmp_path / "x").exists()  # probed, removed


# ---------------------------------------------------------------------------------------------
# track --out
# ---------------------------------------------------------------------------------------------


def test_no_plots_rerun_removes_the_earlier_pngs(tmp_path, cli) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    code, _, err = cli([*TRACK, "--out", str(out), "--no-scene"])
    assert code == 0, err
    assert {"errors.png", "torques.png", "path.png", "run.npz"} <= {p.name for p in out.iterdir()}
    code, _, err = cli([*TRACK, "--out", str(out), "--no-plots", "--no-scene"])
    assert code == 0, err
    assert _names(out) == ["metrics.json", "notes.txt", "run.npz"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_track_leaves_the_earlier_run_intact(tmp_path, cli, sig) -> None:
    out = tmp_path / "out"
    code, _, err = cli([*TRACK, "--out", str(out)])
    assert code == 0, err
    before = _digest(out)
    proc = subprocess.Popen(
        [sys.executable, "-m", "dq_taskspace", "track", "--duration", "0.5", "--quiet",
         "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    _interrupt_when_writing(proc, out, sig)
    assert _digest(out) == before  # same files, same bytes, no temporary file left
    with np.load(out / "run.npz") as data:
        assert data["q"].shape[0] == 201


def test_scene_html_a_directory_is_refused_before_the_run(tmp_path, cli) -> None:
    out = tmp_path / "out"
    (out / "scene.html").mkdir(parents=True)
    code, stdout, err = cli([*TRACK, "--out", str(out)])
    assert code == 2
    assert err.splitlines() == [f"dq-taskspace track: error: --out: '{out}/scene.html' is a "
                                "directory"]  # fmt: skip
    assert stdout == ""
    assert [p.name for p in out.iterdir()] == ["scene.html"]


@needs_unwritable_sys
@pytest.mark.parametrize(
    "argv, flag",
    [
        (["track", "--duration", "5", "--json", "/sys/x.json"], "--json"),
        (["bench", "--json", "/sys/b.json"], "--json"),
        (["paper", "--quick", "--out", "OUT", "--md", "/sys/x.md"], "--md"),
        (["soak", "--json", "/sys/x.json"], "--json"),
        (["rigid", "--json", "/sys/x.json"], "--json"),
        (["view", "--html", "/sys/x.html"], "--html"),
        (["compare", "--tasks", "2", "--out", "/sys/cmp"], "--out"),
        (["track", "--out", "/sys/run"], "--out"),
    ],
)
def test_unwritable_outputs_are_refused_before_the_work(tmp_path, cli, argv, flag) -> None:
    argv = [str(tmp_path / "p") if a == "OUT" else a for a in argv]
    code, stdout, err = cli(argv)
    assert code == 2
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"dq-taskspace {argv[0]}: error: {flag}: ")
    assert "/sys" in lines[0]
    assert stdout == ""


def test_compare_scene_task_out_of_range_is_refused_before_the_study(tmp_path, cli) -> None:
    out = tmp_path / "out"
    code, stdout, err = cli(["compare", "--tasks", "4", "--scene-task", "99", "--no-progress",
                "--out", str(out)])  # fmt: skip
    assert code == 2
    assert err.splitlines() == [
        "dq-taskspace compare: error: --scene-task: 99 is not a task of this 4-task study (0 is "
        "its first task, 3 its last, in the order of compare.json's task_list)"
    ]
    assert stdout == ""
    assert not out.exists() or list(out.iterdir()) == []


# ---------------------------------------------------------------------------------------------
# paper --out: the figures, paper.json and the report in one transaction
# ---------------------------------------------------------------------------------------------

PAPER = ["paper", "--quick"]


@pytest.fixture(scope="module")
def paper_before(tmp_path_factory) -> Path:
    """A finished ``paper --quick --out DIR`` (the earlier run the later ones write over)."""
    from dq_taskspace.cli import main

    out = tmp_path_factory.mktemp("paper") / "out"
    assert main([*PAPER, "--out", str(out)]) == 0
    return out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_paper_leaves_the_earlier_outputs_intact(tmp_path, paper_before, sig) -> None:
    import shutil

    out = tmp_path / "out"
    shutil.copytree(paper_before, out)
    before = _digest(out)
    assert set(before) == {
        MANIFEST,
        "fig1_regulation.png",
        "fig1_printed_sign.png",
        "fig2_tracking.png",
        "fig3_se2_paths.png",
        "fig3_swept.png",
        "paper.json",
        "paper.md",
    }
    proc = subprocess.Popen([sys.executable, "-m", "dq_taskspace", *PAPER, "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    _interrupt_when_writing(proc, out, sig)
    assert _digest(out) == before  # same files, same bytes, no temporary file left


def test_paper_rerun_replaces_every_output_and_removes_stale_ones(tmp_path, paper_before,
                                                                  cli) -> None:  # fmt: skip
    """A finished re-run with the report elsewhere: every figure and paper.json are the new
    run's, the earlier run's paper.md and a figure only an earlier run drew are gone, the
    user's own file stays (even one named like a figure); the report and --json file appear
    in the same commit."""
    import json
    import shutil

    out = tmp_path / "out"
    shutil.copytree(paper_before, out)
    old_fig = out / "fig4_from_an_earlier_version.png"
    old_fig.write_bytes(b"old figure")
    manifest = json.loads((out / MANIFEST).read_text())
    manifest["files"][old_fig.name] = {"sha256": hashlib.sha256(b"old figure").hexdigest(),
                                       "size": 10, "by": "paper"}  # fmt: skip
    (out / MANIFEST).write_text(json.dumps(manifest))
    (out / "notes.txt").write_text("mine")
    (out / "fig9_mine.png").write_text("mine")
    old = _digest(out)
    md, js = tmp_path / "report" / "paper.md", tmp_path / "j" / "paper.json"
    started = time.time_ns() - 10**7  # file times may be coarser than the clock (10 ms)
    code, _, err = cli([*PAPER, "--out", str(out), "--md", str(md), "--json", str(js)])
    assert code == 0, err
    new = _digest(out)
    assert sorted(new) == [
        MANIFEST,
        "fig1_printed_sign.png",
        "fig1_regulation.png",
        "fig2_tracking.png",
        "fig3_se2_paths.png",
        "fig3_swept.png",
        "fig9_mine.png",
        "notes.txt",
        "paper.json",
    ]
    assert new["notes.txt"] == old["notes.txt"] and new["fig9_mine.png"] == old["fig9_mine.png"]
    # the studies are deterministic, so the bytes match the earlier run's: the file times say
    # that every output is this run's (no earlier figure left beside the new ones)
    for name in new.keys() - {"notes.txt", "fig9_mine.png"}:
        assert (out / name).stat().st_mtime_ns >= started, name
    assert js.read_text() == (out / "paper.json").read_text()
    assert "](../out/fig1_regulation.png)" in md.read_text()


def test_paper_output_that_is_a_directory_is_refused_before_the_studies(tmp_path, cli) -> None:
    out = tmp_path / "out"
    (out / "fig3_swept.png").mkdir(parents=True)
    code, stdout, err = cli([*PAPER, "--out", str(out)])
    assert code == 2
    assert err.splitlines() == [f"dq-taskspace paper: error: --out: '{out}/fig3_swept.png' is a "
                                "directory"]  # fmt: skip
    assert stdout == ""
