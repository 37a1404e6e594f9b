"""``--out`` never deletes or overwrites a file the project did not write there (issue 23,
items 2 and 9).

Each run writes ``.dq-taskspace-manifest.json`` (the files it wrote, their SHA-256 and the
command) into its folder; a later run removes or overwrites only what that manifest lists as
its own command's. The user's files of the issue (``errors.png``, ``path.png``,
``torques.png``, ``scene.html``, ``metrics.json``, ``run.npz``, ``notes.txt``) in the folder:
``track``, ``run`` and ``compare`` exit 2 with one line naming ``--out`` before any work, the
files byte-identical; with ``--force`` the outputs this run writes are overwritten and every
other file stays (the old code deleted the plots and the scene of a ``--no-plots --no-scene``
run). A scenario named ``demo`` does not replace the ``demo`` command's ``results/demo``. A
run refused after the output check leaves no folder behind.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from dq_taskspace.report.outputs import MANIFEST

USER_FILES = ("errors.png", "path.png", "torques.png", "scene.html", "metrics.json", "run.npz",
              "notes.txt")  # fmt: skip
TRACK = ["track", "--duration", "0.2", "--quiet"]
SCENARIO = '[[segment]]\nkind = "hold"\nduration = 0.05\n'
QUIET = ["--quiet", "--no-plots", "--no-scene"]


def _user_folder(folder: Path, names: tuple[str, ...] = USER_FILES) -> dict[str, bytes]:
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        (folder / name).write_bytes(f"the user's own {name}\n".encode())
    return _contents(folder)


def _contents(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _refused(cli, argv: list[str], folder: Path) -> str:
    code, stdout, err = cli(argv)
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert stdout == ""
    assert f"--out: '{folder}/" in lines[0] and "--force" in lines[0], lines[0]
    return lines[0]


def _scenario(tmp_path: Path, name: str = "s") -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(f'name = "{name}"\nsettle = 0.05\n' + SCENARIO)
    return path


@pytest.mark.parametrize("command", ["track", "run"])
def test_the_users_files_are_refused_then_kept_with_force(tmp_path, cli, command) -> None:
    out = tmp_path / "out"
    before = _user_folder(out)
    argv = ([*TRACK, "--no-plots", "--no-scene"] if command == "track"
            else ["run", str(_scenario(tmp_path)), *QUIET])  # fmt: skip
    argv += ["--out", str(out)]
    line = _refused(cli, argv, out)
    assert "was not written by dq-taskspace" in line
    assert _contents(out) == before  # nothing deleted, nothing overwritten, no manifest
    code, _, err = cli([*argv, "--force"])
    assert code == 0, err
    after = _contents(out)
    # the outputs this run wrote replace the user's; the plots and the scene it did not write
    # are the user's and stay (the old code deleted them as "stale outputs")
    assert after.keys() == before.keys() | {MANIFEST}
    for name in ("errors.png", "path.png", "torques.png", "scene.html", "notes.txt"):
        assert after[name] == before[name], name
    for name in ("metrics.json", "run.npz"):
        assert after[name] != before[name], name
    listed = json.loads(after[MANIFEST])["files"]
    assert sorted(listed) == ["metrics.json", "run.npz"]
    assert listed["run.npz"]["sha256"] == hashlib.sha256(after["run.npz"]).hexdigest()


def test_a_rerun_replaces_its_own_outputs_but_not_an_edited_one(tmp_path, cli) -> None:
    out = tmp_path / "out"
    code, _, err = cli([*TRACK, "--no-scene", "--out", str(out)])
    assert code == 0, err
    code, _, err = cli([*TRACK, "--no-scene", "--no-plots", "--out", str(out)])
    assert code == 0, err  # its own files: replaced, the PNGs removed as stale
    assert sorted(_contents(out)) == [MANIFEST, "metrics.json", "run.npz"]
    (out / "metrics.json").write_text('{"edited": "by the user"}')
    before = _contents(out)
    line = _refused(cli, [*TRACK, "--no-scene", "--out", str(out)], out)
    assert "metrics.json' was changed since dq-taskspace wrote it" in line
    assert _contents(out) == before


def test_compare_keeps_the_users_files(tmp_path, cli) -> None:
    out = tmp_path / "out"
    before = _user_folder(out, ("scene.html", "runs.csv", "compare.json", "notes.txt"))
    argv = ["compare", "--tasks", "1", "--duration", "1.5", "--workers", "1", "--no-progress",
            "--no-plots", "--no-scene", "--out", str(out)]  # fmt: skip
    _refused(cli, argv, out)
    assert _contents(out) == before
    code, _, err = cli([*argv, "--force"])
    assert code == 0, err
    after = _contents(out)
    assert after["scene.html"] == before["scene.html"]  # the old code deleted it
    assert after["notes.txt"] == before["notes.txt"]
    assert after["runs.csv"] != before["runs.csv"]
    assert sorted(json.loads(after[MANIFEST])["files"]) == ["compare.json", "runs.csv"]


def test_a_scenario_named_demo_does_not_replace_the_demo_commands_folder(
    tmp_path, cli, monkeypatch
) -> None:
    monkeypatch.chdir(tmp_path)
    code, _, err = cli(["demo", "--duration", "0.2", *QUIET])
    assert code == 0, err
    demo = Path("results/demo").resolve()
    before = _contents(demo)
    assert MANIFEST in before
    path = _scenario(tmp_path, "demo")
    line = _refused(cli, ["run", str(path), *QUIET], Path("results/demo"))
    assert "was written by 'dq-taskspace demo', not by this command" in line
    assert _contents(demo) == before
    # another scenario file of the same name is another source too
    other = tmp_path / "elsewhere"
    other.mkdir()
    code, _, err = cli(["run", str(_scenario(tmp_path, "mine")), *QUIET])
    assert code == 0, err
    code, _, err = cli(["run", str(_scenario(tmp_path, "mine")), *QUIET])
    assert code == 0, err  # the same scenario file: its own files
    line = _refused(cli, ["run", str(_scenario(other, "mine")), *QUIET], Path("results/mine"))
    assert f"was written by 'dq-taskspace run {tmp_path / 'mine.toml'}'" in line


def test_a_run_refused_after_the_output_check_leaves_no_folder(tmp_path, cli) -> None:
    code, _, err = cli([*TRACK, "--robot", str(tmp_path / "none.toml"),
                        "--out", str(tmp_path / "a" / "b")])  # fmt: skip
    assert code == 2 and "no such robot file" in err, err
    path = tmp_path / "q0.toml"
    path.write_text("q0 = [9, 0, 0, -1, 0, 1, 0]\n" + SCENARIO)  # q0 needs the robot: late
    code, _, err = cli(["run", str(path), "--out", str(tmp_path / "c" / "d"), *QUIET])
    assert code == 2 and "key 'q0'" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["q0.toml"]
