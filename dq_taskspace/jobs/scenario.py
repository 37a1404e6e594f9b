"""Scenario files: a scripted demo (segments, obstacles) parsed from TOML: :class:`ScenarioSpec`.

``load_scenario(path)`` parses and validates a file into a :class:`ScenarioSpec` (every key
checked: an unknown key, a wrong type, NaN, a non-positive duration, a value out of its range
(:data:`MAX_TIME` and the other ``MAX_`` constants, gains up to
:data:`~dq_taskspace._checks.MAX_GAIN`), an unknown kind or a target without orientation raise
:class:`~dq_taskspace.errors.ConfigError` naming the file, the segment or obstacle and the key;
the file must be a regular file of at most 1 MiB). :mod:`dq_taskspace.jobs.run` runs it
(``run_scenario``) and writes its outputs.

The file format (segments numbered from 1 in messages and in the JSON)::

    robot = "panda"        # name or TOML path (relative: to this file's folder); optional:
                           # law, kp, kd, dt, q0, observer (default true), mass_error, payload,
                           # name, description, settle, position_tolerance,
                           # orientation_tolerance, avoidance_kp, avoidance_kd
    [[obstacle]]           # kind = plane (point, normal) | sphere (center, radius)
    kind = "plane"         #        | box (center, size: axis-aligned); margin (default 0.01 m)
    point = [0.0, 0.0, 0.10]
    normal = [0.0, 0.0, 1.0]
    [[segment]]            # kind = move | line (duration, target or offset; move: route)
    kind = "move"          #        | hold (duration) | circle | figure8 (radius, period,
    target = [0.45, -0.15, 0.25, 0.0, 1.0, 0.0, 0.0]   # cycles, plane, tilt, ramp)
    duration = 2.5
    route = "screw"        # auto | screw (both the screw) | joint (planned when the move
                           # starts, from the arm's joint positions then; see run_scenario)

Frames: targets are ``[x, y, z, qw, qx, qy, qz]`` in the base frame, offsets base-frame
translations [m]; obstacles are fixed in the base frame.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dq_taskspace._checks import MAX_GAIN
from dq_taskspace.errors import ConfigError, InvalidInput
from dq_taskspace.geometry.shapes import SHAPES, make_shape
from dq_taskspace.laws import ARM_LAWS
from dq_taskspace.qp.constraints.obstacles import DEFAULT_MARGIN, Obstacle
from dq_taskspace.qp.constraints.whole_arm import DEFAULT_SELF_MARGIN
from dq_taskspace.robot.model import check_keys as _check_keys
from dq_taskspace.robot.model import config_error as _err
from dq_taskspace.robot.model import label_value as _label
from dq_taskspace.robot.model import number_value as _num
from dq_taskspace.robot.model import numbers_value as _nums
from dq_taskspace.robot.model import read_config_text
from dq_taskspace.robot.model import string_value as _str
from dq_taskspace.trajectories.segments import (
    ROUTES,
    SEGMENT_KINDS,
    SegmentSpec,
)
from dq_taskspace.trajectories.trajectory import PLANES

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "MAX_TIME",
    "ObstacleSpec",
    "ScenarioSpec",
    "load_scenario",
    "parse_scenario",
]


@dataclass(frozen=True)
class ObstacleSpec:
    """One ``[[obstacle]]`` table."""

    kind: str
    """``plane`` | ``sphere`` | ``box``."""
    params: dict[str, Any]
    """plane: ``point``, ``normal``; sphere: ``center``, ``radius``; box: ``center``, ``size``
    (base frame, m)."""
    margin: float = DEFAULT_MARGIN
    """Clearance the robot keeps [m]."""
    name: str = ""

    def obstacle(self) -> Obstacle:
        return Obstacle(make_shape(self.kind, **self.params), self.margin, self.name)


@dataclass(frozen=True)
class ScenarioSpec:
    """A parsed scenario file (see the module docstring)."""

    segments: tuple[SegmentSpec, ...]
    obstacles: tuple[ObstacleSpec, ...] = ()
    robot: str = "panda"
    """A shipped robot's name, or a robot TOML path (a relative path in the file is taken
    relative to the file's folder; kept here joined to it)."""
    law: str = "dq"
    kp: tuple[float, ...] | None = None
    kd: tuple[float, ...] | None = None
    dt: float = 1e-3
    q0: tuple[float, ...] | None = None
    observer: bool = True
    """Feed the generalized-momentum disturbance observer's estimate into the QP's dynamics,
    as ``track``, ``demo`` and ``soak`` do by default (``observer = false``: the plain model;
    :attr:`~dq_taskspace.jobs.loop.LoopSpec.observer`)."""
    mass_error: float = 1.0
    """Controller-side scale of the link masses and inertias, in [0.1, 10] (1 = exact model;
    ``track --mass-error``)."""
    payload: float = 0.0
    """Point mass at the end effector that only the simulated arm has, in [0, MAX_PAYLOAD] kg
    (``track --payload``)."""
    name: str = "scenario"
    description: str = ""
    settle: float = 0.5
    """Simulated time after the last segment [s]."""
    position_tolerance: float = 0.005
    """A segment is reached when its final position error is at most this [m] ..."""
    orientation_tolerance: float = 0.05
    """... and its final orientation error at most this [rad]."""
    avoidance_kp: float = 100.0
    """Stiffness of the obstacle inequality [1/s²]."""
    avoidance_kd: float | None = None
    """Damping of the obstacle inequality [1/s] (default 2 √kp)."""
    self_collision: bool = True
    """Keep the arm's bodies ``self_margin`` apart (``self_collision = false``: off)."""
    self_margin: float = DEFAULT_SELF_MARGIN
    """Clearance between two bodies of the arm [m]."""
    torque_rate: bool = True
    """Bound the commanded torque's rate (``torque_rate = false``: off;
    :attr:`~dq_taskspace.jobs.loop.LoopSpec.torque_rate`)."""
    path: Path | None = None

    @property
    def duration(self) -> float:
        """Simulated time: the segments plus ``settle`` [s]."""
        return sum(s.duration_s for s in self.segments) + self.settle


# --------------------------------------------------------------------------------------------
# parsing
# --------------------------------------------------------------------------------------------

_TOP = {
    "robot", "law", "kp", "kd", "dt", "q0", "observer", "mass_error", "payload", "name",
    "description", "settle", "position_tolerance", "orientation_tolerance", "avoidance_kp",
    "avoidance_kd", "obstacle", "segment", "self_collision", "self_margin", "torque_rate",
}  # fmt: skip
_OBSTACLE_KEYS = {
    "plane": ({"point", "normal"}, set()),
    "sphere": ({"center", "radius"}, set()),
    "box": ({"center", "size"}, set()),
    "capsule": ({"a", "b", "radius"}, set()),
    "mesh": ({"file"}, {"position", "scale"}),
}
_SEGMENT_KEYS = {
    "move": ({"duration"}, {"target", "offset", "route"}),
    "line": ({"duration"}, {"target", "offset"}),
    "hold": ({"duration"}, set()),
    "circle": (set(), {"radius", "period", "cycles", "plane", "tilt", "ramp"}),
    "figure8": (set(), {"radius", "period", "cycles", "plane", "tilt", "ramp"}),
}


def _typed_table(path: Path, what: str, i: int, raw: Any, kinds: tuple[str, ...],
                 keys: dict[str, tuple[set[str], set[str]]],
                 extra: frozenset[str] = frozenset()) -> tuple[str, str]:  # fmt: skip
    """Check the ``i``-th ``[[what]]`` table: a table, a known ``kind`` (one of ``kinds``),
    only the keys of that kind (``keys[kind]``: required, optional; plus ``extra``, ``kind``
    and ``name``) and every required key. Returns (the key prefix ``what[i].``, the kind)."""
    pre = f"{what}[{i}]."
    if not isinstance(raw, dict):
        raise _err(path, f"{what}[{i}]", "expected a table", raw)
    if "kind" not in raw:
        raise _err(path, pre + "kind", f"missing required key (one of {', '.join(kinds)})")
    kind = raw["kind"]
    if not isinstance(kind, str) or kind not in kinds:
        raise _err(path, pre + "kind", f"unknown kind {kind!r}; expected one of "
                   f"{', '.join(kinds)}", kind)  # fmt: skip
    required, optional = keys[kind]
    allowed = required | optional | extra | {"kind", "name"}
    label = f"a {kind} {what}"
    for k in raw:
        if k not in allowed:
            raise _err(path, pre + k, f"unknown key for {label} (allowed: "
                       f"{', '.join(sorted(allowed))})", k)  # fmt: skip
    for k in sorted(required):
        if k not in raw:
            raise _err(path, pre + k, f"missing required key for {label}")
    return pre, kind


# Ranges of the scenario's numbers: a value outside is refused with its key and the range (far
# beyond them a run would only show where floating point overflows).
#: Longest segment, settle time and whole scenario (segments + settle) [s].
MAX_TIME = 3600.0
#: Largest |coordinate| of a target or an offset [m] (the shipped arms reach about 1 m).
MAX_REACH = 10.0
#: Largest |coordinate| of an obstacle, largest sphere radius or box side [m].
MAX_WORLD = 100.0
#: Largest obstacle margin [m].
MAX_MARGIN = 1.0
#: Largest unmodelled payload [kg] (the shipped arms carry a few kg; an arm that cannot hold
#: it against gravity at q0 is refused when the run starts).
MAX_PAYLOAD = 100.0
#: Largest circle / figure-eight radius [m].
MAX_RADIUS = 10.0
#: Most circle / figure-eight periods in one segment.
MAX_CYCLES = 1000.0
#: Most segments and obstacles in one scenario (each obstacle adds rows to every control
#: step's QP; 2,000 obstacles with a 0.05 s hold ran past 120 s).
MAX_SEGMENTS = 2000
MAX_OBSTACLES = 50
#: Most simulation steps of one scenario: the segments and settle over dt (3600 s at the
#: default 1 ms; the log keeps a row per step).
MAX_SCENARIO_STEPS = 3_600_000


def _vec(path: Path, key: str, v: Any, n: int, bound: float) -> tuple[float, ...]:
    """``n`` finite numbers within ``[-bound, bound]``."""
    t = _nums(path, key, v, n)
    for c in t:
        if abs(c) > bound:
            raise _err(path, key, f"coordinates must be in [-{bound:g}, {bound:g}], got {c!r}",
                       v)  # fmt: skip
    return t


def _pose7(path: Path, key: str, v: Any) -> tuple[float, ...]:
    if isinstance(v, list) and len(v) == 3:
        raise _err(path, key, "a target needs an orientation: x, y, z, qw, qx, qy, qz (7 "
                   "numbers); use offset = [dx, dy, dz] for a translation", v)  # fmt: skip
    t = _vec(path, key, v, 7, MAX_REACH)
    if math.sqrt(sum(c * c for c in t[3:])) < 1e-9:
        raise _err(path, key, "the quaternion qw, qx, qy, qz is zero", v)
    return t


def _bool(path: Path, key: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise _err(path, key, f"expected true or false, got {v!r}", v)
    return v


def _parse_obstacle(path: Path, i: int, raw: Any) -> ObstacleSpec:
    pre, kind = _typed_table(path, "obstacle", i, raw, SHAPES, _OBSTACLE_KEYS,
                             frozenset({"margin"}))  # fmt: skip
    req = _OBSTACLE_KEYS[kind][0]
    params: dict[str, Any] = {}
    for k in sorted(req | (_OBSTACLE_KEYS[kind][1] & set(raw))):
        if k == "file":
            f = _str(path, pre + k, raw[k])
            params[k] = str(Path(f) if Path(f).is_absolute() else path.parent / f)
        elif k == "scale":
            params[k] = _num(path, pre + k, raw[k], lo=0.0, hi=MAX_WORLD)
        elif k == "radius":
            params[k] = _num(path, pre + k, raw[k], lo=0.0, hi=MAX_WORLD)
        elif k == "size":
            params[k] = _nums(path, pre + k, raw[k], 3, positive=True, hi=MAX_WORLD)
        else:
            params[k] = _vec(path, pre + k, raw[k], 3, MAX_WORLD)
    margin = _num(path, pre + "margin", raw.get("margin", DEFAULT_MARGIN), lo=0.0,
                  lo_open=False, hi=MAX_MARGIN)  # fmt: skip
    name = _label(path, pre + "name", raw.get("name", f"{kind} {i}"))
    spec = ObstacleSpec(kind, params, margin, name)
    try:
        spec.obstacle()
    except InvalidInput as e:
        raise _err(path, pre + (e.name or "kind"), str(e), e.value) from None
    return spec


def _parse_segment(path: Path, i: int, raw: Any) -> SegmentSpec:
    pre, kind = _typed_table(path, "segment", i, raw, SEGMENT_KINDS, _SEGMENT_KEYS)
    kw: dict[str, Any] = {"kind": kind, "name": _label(path, pre + "name", raw.get("name", kind))}
    if "duration" in raw:
        kw["duration"] = _num(path, pre + "duration", raw["duration"], lo=0.0, hi=MAX_TIME)
    if kind in ("move", "line"):
        has_t, has_o = "target" in raw, "offset" in raw
        if has_t == has_o:
            raise _err(path, pre + "target", f"a {kind} segment takes exactly one of target "
                       "[x, y, z, qw, qx, qy, qz] or offset [dx, dy, dz]")  # fmt: skip
        if has_t:
            kw["target"] = _pose7(path, pre + "target", raw["target"])
        else:
            o = _vec(path, pre + "offset", raw["offset"], 3, MAX_REACH)
            kw["offset"] = (o[0], o[1], o[2])
    if "route" in raw:
        r = raw["route"]
        if not isinstance(r, str) or r not in ROUTES:
            raise _err(path, pre + "route", f"unknown route {r!r}; expected one of "
                       f"{', '.join(ROUTES)}", r)  # fmt: skip
        kw["route"] = r
    for k, hi in (("radius", MAX_RADIUS), ("period", MAX_TIME), ("cycles", MAX_CYCLES)):
        if k in raw:
            kw[k] = _num(path, pre + k, raw[k], lo=0.0, hi=hi)
    if "tilt" in raw:
        kw["tilt"] = _num(path, pre + "tilt", raw["tilt"])
        if abs(kw["tilt"]) > math.pi:
            raise _err(path, pre + "tilt", f"must be in [-π, π] rad, got {kw['tilt']!r}")
    if "ramp" in raw:
        kw["ramp"] = _num(path, pre + "ramp", raw["ramp"], lo=0.0, lo_open=False, hi=MAX_TIME)
    if "plane" in raw:
        p = raw["plane"]
        if not isinstance(p, str) or p not in PLANES:
            raise _err(path, pre + "plane", f"expected one of {', '.join(PLANES)}, got {p!r}", p)
        kw["plane"] = p
    seg = SegmentSpec(**kw)
    if kind in ("circle", "figure8") and seg.ramp_s > seg.cycles * seg.period:
        raise _err(path, pre + "ramp", f"{seg.ramp_s:g} s is longer than cycles × period = "
                   f"{seg.cycles * seg.period:g} s", seg.ramp)  # fmt: skip
    if seg.duration_s > MAX_TIME:
        raise _err(path, pre + "cycles", f"cycles × period + ramp = {seg.duration_s:g} s is "
                   f"longer than {MAX_TIME:g} s", seg.cycles)  # fmt: skip
    return seg


def parse_scenario(text: str, path: str | Path = "<scenario>") -> ScenarioSpec:
    """A :class:`ScenarioSpec` from TOML text (``path`` names it in messages)."""
    path = Path(path)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: malformed TOML: {e}", path=path) from None
    except RecursionError:
        raise ConfigError(f"{path}: malformed TOML: nested too deeply", path=path) from None
    _check_keys(path, raw, _TOP, "")
    segs_raw = raw.get("segment")
    if not isinstance(segs_raw, list) or not segs_raw:
        raise _err(path, "segment", "a scenario needs at least one [[segment]] table", segs_raw)
    obs_raw = raw.get("obstacle", [])
    if not isinstance(obs_raw, list):
        raise _err(path, "obstacle", "expected [[obstacle]] tables", obs_raw)
    kw: dict[str, Any] = {
        "segments": tuple(_parse_segment(path, i + 1, s) for i, s in enumerate(segs_raw)),
        "obstacles": tuple(_parse_obstacle(path, i + 1, o) for i, o in enumerate(obs_raw)),
        "path": path,
        "name": _folder_name(path, raw.get("name", path.stem)),
    }
    if "robot" in raw:
        kw["robot"] = _robot_path(path, _str(path, "robot", raw["robot"]))
    if "law" in raw:
        law = raw["law"]
        if not isinstance(law, str) or law not in ARM_LAWS:
            raise _err(path, "law", f"unknown law {law!r}; expected one of {', '.join(ARM_LAWS)}",
                       law)  # fmt: skip
        kw["law"] = law
    for k in ("kp", "kd"):
        if k in raw:
            kw[k] = _nums(path, k, raw[k], 6, positive=True, hi=MAX_GAIN)
    if "q0" in raw:
        kw["q0"] = _nums(path, "q0", raw["q0"])
    for k, lo_open, hi in (
        ("dt", True, 0.01),
        ("settle", False, MAX_TIME),
        ("position_tolerance", True, 1.0),
        ("orientation_tolerance", True, math.pi),
        ("avoidance_kp", True, MAX_GAIN),
        ("avoidance_kd", False, MAX_GAIN),
        ("self_margin", False, MAX_MARGIN),
    ):
        if k in raw:
            kw[k] = _num(path, k, raw[k], lo=0.0, lo_open=lo_open, hi=hi)
    if "self_collision" in raw:
        kw["self_collision"] = _bool(path, "self_collision", raw["self_collision"])
    if "observer" in raw:
        kw["observer"] = _bool(path, "observer", raw["observer"])
    if "torque_rate" in raw:
        kw["torque_rate"] = _bool(path, "torque_rate", raw["torque_rate"])
    if "mass_error" in raw:
        kw["mass_error"] = _num(path, "mass_error", raw["mass_error"], lo=0.1, lo_open=False,
                                hi=10.0)  # fmt: skip
    if "payload" in raw:
        kw["payload"] = _num(path, "payload", raw["payload"], lo=0.0, lo_open=False,
                             hi=MAX_PAYLOAD)  # fmt: skip
    if "description" in raw:
        d = raw["description"]
        if not isinstance(d, str):
            raise _err(path, "description", "expected a string", d)
        kw["description"] = d
    spec = ScenarioSpec(**kw)
    if spec.duration > MAX_TIME:
        raise _err(path, "segment", f"the segments and settle last {spec.duration:g} s, longer "
                   f"than {MAX_TIME:g} s", spec.duration)  # fmt: skip
    _check_cost(path, spec)
    return spec


def _check_cost(path: Path, spec: ScenarioSpec) -> None:
    """The bounds on a scenario's size and cost, each a ConfigError naming the file and the
    key: at most :data:`MAX_SEGMENTS` segments and :data:`MAX_OBSTACLES` obstacles, ``dt`` at
    least :data:`~dq_taskspace._checks.MIN_DT`, at most :data:`MAX_SCENARIO_STEPS` steps, each
    segment at least one control period long, a circle / figure-eight period at least
    :data:`~dq_taskspace._checks.MIN_PERIOD_STEPS` control periods."""
    from dq_taskspace._checks import MIN_DT, MIN_PERIOD_STEPS

    for key, items, most in (("segment", spec.segments, MAX_SEGMENTS),
                             ("obstacle", spec.obstacles, MAX_OBSTACLES)):  # fmt: skip
        if len(items) > most:
            raise _err(path, key, f"{len(items)} [[{key}]] tables, more than {most}", len(items))
    dt = spec.dt
    if dt < MIN_DT:
        raise _err(path, "dt", f"must be in [{MIN_DT:g}, 0.01] s, got {dt!r}", dt)
    steps = spec.duration / dt
    if steps > MAX_SCENARIO_STEPS:
        raise _err(path, "dt", f"{dt:g} s over the {spec.duration:g} s of the segments and settle "
                   f"is {steps:.3g} simulation steps, more than {MAX_SCENARIO_STEPS:,}; use a "
                   "larger dt or shorter segments", dt)  # fmt: skip
    for i, s in enumerate(spec.segments, start=1):
        if s.duration_s < dt:
            why = f"{s.duration_s:g} s is shorter than one control period (dt = {dt:g} s)"
            raise _err(path, f"segment[{i}].duration", why, s.duration_s)
        if s.kind in ("circle", "figure8") and s.period < MIN_PERIOD_STEPS * dt:
            raise _err(path, f"segment[{i}].period", f"{s.period:g} s is shorter than "
                       f"{MIN_PERIOD_STEPS} control periods ({MIN_PERIOD_STEPS} × dt = "
                       f"{MIN_PERIOD_STEPS * dt:g} s): the reference would be aliased, not "
                       "tracked", s.period)  # fmt: skip


def _robot_path(path: Path, robot: str) -> str:
    """A robot name as it is; a relative robot TOML path (ends in ``.toml`` or holds a path
    separator, as :func:`~dq_taskspace.robot.model.load_robot` reads it) joined to the scenario
    file's folder, as include paths are, so the file runs from any working directory."""
    if not (robot.endswith(".toml") or "/" in robot or "\\" in robot):
        return robot
    p = Path(robot).expanduser()
    return str(p if p.is_absolute() else path.parent / p)


def _folder_name(path: Path, v: Any) -> str:
    """The scenario's ``name`` (default: the file's stem): a label that is also a plain folder
    name, since ``run`` writes to ``results/<name>`` by default (no ``/``, not ``.``/``..``)."""
    name = _label(path, "name", v)
    if "/" in name or "\\" in name or name in (".", ".."):
        raise _err(path, "name", f"must be a plain folder name (no '/' or '\\', not '.' or "
                   f"'..'), got {name!r}", name)  # fmt: skip
    return name


def load_scenario(path: str | Path) -> ScenarioSpec:
    """Read and validate a scenario file (:func:`parse_scenario`): a regular file of at most
    1 MiB (:func:`~dq_taskspace.robot.model.read_config_text`; a device, FIFO, directory or
    huge file is refused before it is read)."""
    path = Path(path)
    return parse_scenario(read_config_text(path, "scenario file"), path)
