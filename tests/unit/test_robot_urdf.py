"""Robots from a URDF file (``urdf = ...`` in the TOML instead of an example-robot-data
``loader``): the same model as the loader gives, paths taken from the TOML's folder, a URDF
without meshes, and clear errors for bad files."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from example_robot_data.robots_loader import ROBOTS as ERD_ROBOTS

from dq_taskspace import ConfigError, TrackSpec, run_track
from dq_taskspace.robot.model import ROBOTS_DIR, load_config, load_robot

UR5_TOML = (ROBOTS_DIR / "ur5.toml").read_text()


@pytest.fixture(scope="module")
def ur5_urdf() -> tuple[str, Path]:
    """(URDF text of example-robot-data's UR5, the folder its ``package://`` paths start in)."""
    loader = ERD_ROBOTS["ur5"]()
    share = (Path(loader.model_path) / ".." / "..").resolve()
    return Path(loader.df_path).read_text(), share


def _toml(tmp_path: Path, source: str, name: str = "my_ur5.toml", text: str = UR5_TOML) -> Path:
    assert 'loader = "ur5"' in text
    p = tmp_path / name
    p.write_text(text.replace('loader = "ur5"', source))
    return p


def test_urdf_robot_is_the_loader_robot(tmp_path, monkeypatch, ur5_urdf) -> None:
    """A copy of the UR5's URDF, named relative to the TOML and loaded from another cwd, gives
    the model the example-robot-data loader gives: the same State at random (q, v), exactly."""
    text, share = ur5_urdf
    (tmp_path / "desc").mkdir()
    (tmp_path / "desc" / "arm.urdf").write_text(text)
    toml = _toml(tmp_path, f'urdf = "desc/arm.urdf"\npackage_dirs = ["{share}"]')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    mine, ref = load_robot(str(toml)), load_robot("ur5")
    assert mine.config.urdf == tmp_path / "desc" / "arm.urdf" and mine.config.loader is None
    assert mine.config.package_dirs == (share,)
    assert (mine.nv, mine.config.ee_frame) == (ref.nv, ref.config.ee_frame)
    for a in ("tau_limit", "v_limit", "q_lower", "q_upper", "q_home"):
        np.testing.assert_array_equal(getattr(mine, a), getattr(ref, a), err_msg=a)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = ref.random_configuration(rng), rng.normal(size=ref.nv)
        s, r = mine.state(q, v), ref.state(q, v)
        for field in s._fields:
            np.testing.assert_allclose(getattr(s, field), getattr(r, field), atol=1e-12)
    # the EE collision meshes were found through package_dirs
    assert [n for n, *_ in mine.ee_geometry_objects()] == ["wrist_3_link_0", "ee_link_0"]


def test_urdf_without_meshes_tracks_a_circle(tmp_path, ur5_urdf) -> None:
    """A bare kinematic/dynamic URDF (no visual or collision elements) with a box as the EE
    geometry, named by an absolute path: the closed loop runs on it."""
    text, _ = ur5_urdf
    bare = re.sub(r"<(visual|collision)>.*?</\1>", "", text, flags=re.S)
    assert "<mesh" not in bare
    urdf = tmp_path / "bare.urdf"
    urdf.write_text(bare)
    body = UR5_TOML.replace(
        'collision = ["wrist_3_link_0", "ee_link_0"]', "box = [0.05, 0.05, 0.05]"
    )
    toml = _toml(tmp_path, f'urdf = "{urdf}"', text=body)
    robot = load_robot(toml)
    assert robot.collision_model.ngeoms == 0 and robot.ee_geometry.box == (0.05, 0.05, 0.05)
    res = run_track(TrackSpec(robot=str(toml), duration=1.0, radius=0.05))
    assert res.metrics.qp_failures == 0
    assert res.metrics.position_error_m.max < 0.01  # 1 cm on a 5 cm circle's ramp-in


@pytest.mark.parametrize(
    ("source", "key", "needle"),
    [
        ('loader = "ur5"\nurdf = "arm.urdf"', "loader", "exactly one of 'loader' and 'urdf'"),
        ("", "loader", "exactly one of 'loader' and 'urdf'"),
        ('loader = "ur5"\npackage_dirs = ["."]', "package_dirs", "only for a 'urdf' robot"),
        ('urdf = "arm.urdf"\npackage_dirs = "."', "package_dirs", "list of strings"),
        ("urdf = 3", "urdf", "non-empty string"),
    ],
)
def test_model_source_errors_name_the_key(tmp_path, source, key, needle) -> None:
    p = _toml(tmp_path, source)
    with pytest.raises(ConfigError, match=re.escape(needle)) as ei:
        load_config(p)
    assert ei.value.key == key and str(p) in str(ei.value)


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (None, "no such URDF file"),
        ('<robot name="x"><link name=', "is not valid XML"),
        ('<robot name="x"></robot>', "Pinocchio cannot build"),
    ],
)
def test_bad_urdf_files_raise_config_errors(tmp_path, content, needle) -> None:
    if content is not None:
        (tmp_path / "arm.urdf").write_text(content)
    p = _toml(tmp_path, 'urdf = "arm.urdf"')
    with pytest.raises(ConfigError, match=needle) as ei:
        load_robot(p)
    assert ei.value.key == "urdf" and str(tmp_path / "arm.urdf") in str(ei.value)


def test_missing_mesh_names_the_mesh(tmp_path, ur5_urdf) -> None:
    """Without package_dirs the ``package://`` meshes are looked up beside the URDF only."""
    (tmp_path / "arm.urdf").write_text(ur5_urdf[0])
    with pytest.raises(ConfigError, match=r"base\.stl could not be found") as ei:
        load_robot(_toml(tmp_path, 'urdf = "arm.urdf"'))
    assert ei.value.key == "urdf"
