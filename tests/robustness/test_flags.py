"""Command-line errors name the flag the user typed, and index flags are checked before the
work (issue 23, item 10's non-backend parts).

Reproduced on a3375f8: ``track --torque-scale 0.05`` said ``torque_scale: ...`` and ``track
--q0 0,0,0`` said ``q0: ...`` (the spec's fields, found once the robot was loaded), ``compare
--tracking --periods 8,0`` said ``periods_s: ...``; ``compare --scene-task 0`` ran the whole
study and only then exited 2 (``0 is not one of the study's task indices [1, 4]``: the
indices counted the rejected candidates). ``--scene-task K`` is now the study's K-th task
(0 .. N-1, the order of ``compare.json``'s ``task_list``), checked before any run.
"""

from __future__ import annotations

import json

import pytest

FAST = ["--duration", "0.1", "--quiet"]


@pytest.mark.parametrize(
    "argv, start",
    [
        (["track", "--torque-scale", "0.05", *FAST],
         "--torque-scale: with the torque limits scaled by 0.05 and a payload of 0 kg, joint 4 "
         "needs 22 N·m against gravity at q0"),
        (["track", "--payload", "100", *FAST], "--payload: with the torque limits scaled by 1"),
        (["track", "--q0", "0,0,0", *FAST],
         "--q0: expected 7 finite joint positions for panda, got [0.0, 0.0, 0.0]"),
        (["track", "--q0", "9,0,0,-1,0,1,0", *FAST],
         "--q0: joint 1 = 9 rad is outside its limits [-2.8973, 2.8973]"),
        (["demo", "--q0", "0,0,0", *FAST], "--q0: expected 7 finite joint positions"),
        (["compare", "--tracking", "--periods", "8,0"], "--periods: expected positive numbers"),
        (["compare", "--tasks", "2", "--scene-task", "2"],
         "--scene-task: 2 is not a task of this 2-task study (0 is its first task, 1 its last, "
         "in the order of compare.json's task_list)"),
        (["compare", "--tracking", "--periods", "8", "--starts", "2", "--scene-task", "4"],
         "--scene-task: 4 is not a task of this 4-task study"),
    ],
)  # fmt: skip
def test_an_error_line_names_the_flag_as_typed(tmp_path, cli, argv, start) -> None:
    out = tmp_path / "o"
    code, stdout, err = cli([*argv, "--out", str(out)])
    assert code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"dq-taskspace {argv[0]}: error: {start}"), lines[0]
    assert stdout == "" and not out.exists()


def test_scene_task_is_the_studys_kth_task(tmp_path, cli) -> None:
    """--scene-task 1 of a 2-task study draws the scene of compare.json's task_list[1], whose
    candidate index is not 1 when candidates were rejected (seed 1: the tasks are candidates
    3 and 5; on a3375f8 ``--scene-task 1`` ran the study, then exit 2)."""
    out = tmp_path / "o"
    code, stdout, err = cli(["compare", "--tasks", "2", "--seed", "1", "--duration", "1.5",
                             "--workers", "1", "--no-progress", "--no-plots", "--scene-task",
                             "1", "--out", str(out)])  # fmt: skip
    assert code == 0, err
    index = json.loads((out / "compare.json").read_text())["task_list"][1]["index"]
    assert index != 1
    assert f"scene.html: task {index}, laws " in stdout
    assert (out / "scene.html").is_file()
