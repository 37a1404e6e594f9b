"""The old public import paths of moved modules still work for one release, with a
DeprecationWarning naming the new place, and give the very same objects."""

from __future__ import annotations

import importlib
import sys

import pytest

#: old module -> (new module, the names both must give)
MOVED = {
    "dq_taskspace.jobs.paper": (
        "dq_taskspace.studies.paper",
        ["PaperResult", "PaperSpec", "reproduce", "run_paper"],
    ),
    "dq_taskspace.report.paper_md": (
        "dq_taskspace.studies.paper.report",
        ["FIGURES", "OUTPUT_NAMES", "paper_markdown", "write_figures", "write_report"],
    ),
    "dq_taskspace.jobs.compare": (
        "dq_taskspace.studies.compare",
        ["LAWS", "RunRecord", "StudyResult", "StudyRobot", "run_study", "summarize_law"],
    ),
    "dq_taskspace.jobs.compare_docs": ("dq_taskspace.studies.compare.docs", ["DocsSpec"]),
    "dq_taskspace.jobs.compare_scale": ("dq_taskspace.studies.compare.scale", ["time_study"]),
    "dq_taskspace.report.comparison": (
        "dq_taskspace.studies.compare.tables",
        ["summary_table", "write_csv", "write_outputs"],
    ),
    "dq_taskspace.viz.compare_plots": ("dq_taskspace.studies.compare.plots", ["box_plot"]),
    "dq_taskspace.reference.tasks": (
        "dq_taskspace.studies.compare.cases",
        ["SamplingBounds", "Task", "TrackingDesign", "sample_task"],
    ),
    "dq_taskspace.analysis.statistics": (
        "dq_taskspace.studies.compare.statistics",
        ["PairedStat", "holm", "paired_stat"],
    ),
    "dq_taskspace.reference.trajectory": (
        "dq_taskspace.trajectories.trajectory",
        ["Trajectory", "make_trajectory"],
    ),
    "dq_taskspace.reference.segments": (
        "dq_taskspace.trajectories.segments",
        ["SegmentedTrajectory", "SegmentSpec", "build_segments"],
    ),
    "dq_taskspace.reference.joint_route": ("dq_taskspace.trajectories.joint_route", ["JointPath"]),
    "dq_taskspace.analysis.sweep": (
        "dq_taskspace.analysis.swept_volume",
        ["swept_volume", "SweptVolume", "as_pose_array", "benchmark"],
    ),
}


@pytest.mark.parametrize("old", sorted(MOVED))
def test_an_old_path_warns_and_gives_the_new_objects(old: str) -> None:
    new, names = MOVED[old]
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=new.replace(".", r"\.")):
        mod = importlib.import_module(old)
    target = importlib.import_module(new)
    for name in names:
        assert getattr(mod, name) is getattr(target, name), name
    if old == "dq_taskspace.analysis.sweep":  # split in two: the geometry half too
        from dq_taskspace.analysis import body_geometry

        assert mod.Box is body_geometry.Box and mod.geometry_from_robot is not None


def test_reference_is_the_former_name_of_setpoint() -> None:
    import dq_taskspace
    from dq_taskspace import laws
    from dq_taskspace.laws.base import Setpoint

    for module in (dq_taskspace, laws):
        with pytest.warns(DeprecationWarning, match="use .*Setpoint"):
            assert module.Reference is Setpoint
    assert dq_taskspace.Setpoint is laws.Setpoint is Setpoint
    assert "Setpoint" in dq_taskspace.__all__ and "Reference" not in dq_taskspace.__all__


def test_the_main_api_is_at_the_package_top() -> None:
    import dq_taskspace
    from dq_taskspace.analysis.swept_volume import swept_volume
    from dq_taskspace.jobs.loop import LoopSpec, build_loop

    assert dq_taskspace.build_loop is build_loop and dq_taskspace.LoopSpec is LoopSpec
    assert dq_taskspace.swept_volume is swept_volume
