"""A robot's TOML (``robots/<name>.toml``) read and checked: :class:`RobotConfig` and its tables.

Every key is checked: unknown keys, missing keys and wrong types raise
:class:`~dq_taskspace.errors.ConfigError` naming the file and the key. The field readers
(:func:`config_error`, :func:`check_keys`, :func:`string_value`, ...) are public for the other
TOML readers of the package (the scenario files of :mod:`dq_taskspace.jobs.run`). The model
these configurations describe is built in :mod:`dq_taskspace.robot.model`.
"""

from __future__ import annotations

import math
import stat
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dq_taskspace._checks import MAX_GAIN
from dq_taskspace.errors import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "MAX_CONFIG_BYTES",
    "PLANT_INTEGRATORS",
    "CollisionSphere",
    "EEGeometry",
    "FrictionConfig",
    "ObserverConfig",
    "PlantConfig",
    "QPConfig",
    "RobotConfig",
    "check_keys",
    "config_error",
    "label_value",
    "load_config",
    "number_value",
    "numbers_value",
    "read_config_text",
    "string_value",
    "strings_value",
]


@dataclass(frozen=True)
class EEGeometry:
    """End-effector geometry used for the swept volume.

    Either ``collision`` (names of collision geometries of the loaded model, all rigidly
    attached to the EE frame's joint) or ``box`` (size [m], axis-aligned in the EE frame,
    centred at ``box_offset`` [m] in the EE frame), or both.
    """

    collision: tuple[str, ...] = ()
    box: tuple[float, float, float] | None = None
    box_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class CollisionSphere:
    """A sphere rigidly attached to a frame of the model, for the obstacle constraints.

    ``center`` [m] is expressed in the frame ``frame`` (a frame name of the reduced model, e.g.
    a link); ``radius`` [m]; ``name`` labels it in messages (default ``<frame>#<index>``).
    The spheres of a robot TOML (``[[collision_sphere]]`` tables) should cover the links that
    can come near an obstacle (hand, fingers, wrist, forearm).
    """

    frame: str
    center: tuple[float, float, float]
    radius: float
    name: str = ""


@dataclass(frozen=True)
class QPConfig:
    """Default torque-QP settings of a robot (see ``qp.TorqueQP``).

    Attributes:
        task_weight: (6,) weights of the squared body-twist-derivative error, paper order
            ``[rot, trans]``; cost term ``½ Σ w_i e_i²``.
        w_posture: weight of ``½ ‖q̈ − q̈_post‖²`` (s⁴ per rad² scale, dimensionless here).
        w_tau: weight of ``½ ‖τ‖²`` [1/(N·m)² relative to the task term].
        posture_kp: joint PD stiffness toward home [1/s²] for ``q̈_post``.
        posture_kd: joint PD damping [1/s] for ``q̈_post``.
        accel_limit: (nv,) joint acceleration bound [rad/s²] used for the limit-keeping
            acceleration bounds (braking uses ``braking_fraction`` of it).
        braking_fraction: share of ``accel_limit`` assumed available to brake before a
            position limit (0, 1].
        fallback_damping: damping of the safe torque ``h − c M v`` (q̈ = −c v) [1/s].
        torque_rate_limit: (nv,) largest commanded torque rate ``|τ̇|`` [N·m/s] (the QP's
            :class:`~dq_taskspace.qp.constraints.TorqueRate` rows); empty: no such rows.
    """

    task_weight: tuple[float, ...] = (1.0,) * 6
    w_posture: float = 1e-5
    w_tau: float = 1e-7
    posture_kp: float = 100.0
    posture_kd: float = 20.0
    accel_limit: tuple[float, ...] = ()
    braking_fraction: float = 0.5
    fallback_damping: float = 10.0
    torque_rate_limit: tuple[float, ...] = ()


@dataclass(frozen=True)
class ObserverConfig:
    """Default settings of the disturbance observer (see ``control.observer.MomentumObserver``).

    Attributes:
        gain: ``K_o`` [1/s], the observer's bandwidth: its estimate follows the true
            disturbance torque as a first-order lag of time constant ``1/K_o``.
        max_ratio: bound of the estimate used by the controller, per joint, as a fraction of
            the joint's torque limit, in (0, 1].
    """

    gain: float = 200.0
    max_ratio: float = 0.3


@dataclass(frozen=True)
class FrictionConfig:
    """The joint friction the controller believes the arm has (``[friction]`` of a robot
    TOML; :class:`~dq_taskspace.control.friction.FrictionCompensation` adds it to the model's
    ``h``). Per-joint tuples (a TOML scalar means all joints; empty: no such term).

    Attributes:
        coulomb: (nv,) Coulomb level [N·m]: ``τ_f = c ∘ tanh(q̇ / v_s) + d ∘ q̇``.
        viscous: (nv,) viscous coefficient ``d`` [N·m·s/rad].
        smoothing: ``v_s`` [rad/s], the speed over which the Coulomb term turns (> 0).
    """

    coulomb: tuple[float, ...] = ()
    viscous: tuple[float, ...] = ()
    smoothing: float = 0.05


@dataclass(frozen=True)
class PlantConfig:
    """The simulated arm's own physics for a plant that is not the controller's model
    (``[plant]`` of a robot TOML; used by the MuJoCo plant, :mod:`dq_taskspace.sim.mujoco_model`).

    Per-joint tuples have one entry per joint of the reduced model (a TOML scalar means all
    equal); empty means zero on every joint.

    Attributes:
        damping: (nv,) viscous joint damping [N·m·s/rad], ``τ_f = −d q̇``.
        frictionloss: (nv,) dry (Coulomb) joint friction [N·m], the largest friction torque.
        armature: (nv,) reflected rotor inertia added to the diagonal of ``M`` [kg·m²].
        timestep: the plant's integration step [s]; the control period must be a whole
            number of them.
        integrator: MuJoCo integrator name (``implicitfast``, ``Euler``, ``implicit``, ``RK4``).
        noise_q: standard deviation of the joint-position measurement noise [rad].
        noise_v: standard deviation of the joint-velocity measurement noise [rad/s].
        known_armature: the controller's model includes ``armature`` (Pinocchio's
            ``model.armature``); false: the controller does not know it.
    """

    damping: tuple[float, ...] = ()
    frictionloss: tuple[float, ...] = ()
    armature: tuple[float, ...] = ()
    timestep: float = 1e-3
    integrator: str = "implicitfast"
    noise_q: float = 0.0
    noise_v: float = 0.0
    known_armature: bool = False


#: MuJoCo integrators a ``[plant]`` table may name.
PLANT_INTEGRATORS: tuple[str, ...] = ("implicitfast", "Euler", "implicit", "RK4")


@dataclass(frozen=True)
class RobotConfig:
    """One robot description, parsed from ``robots/<name>.toml``.

    Exactly one of ``loader`` and ``urdf`` names the model.

    Attributes:
        name: robot name (the TOML's ``name``).
        loader: ``example_robot_data.load`` name, or ``None`` for a URDF robot.
        ee_frame: end-effector frame name in the model.
        lock_joints: joints removed from the model (fixed at ``lock_positions``).
        lock_positions: positions [rad or m] of the locked joints.
        home: (nv,) home posture of the reduced model [rad].
        torque_limit_scale: factor applied to the model's effort limits [0.001, 1].
        ee_geometry: end-effector geometry for the swept volume.
        kp, kd: (6,) default law gains, paper order ``[rot, trans]`` [1/s², 1/s].
        qp: default torque-QP settings.
        observer: default disturbance-observer settings.
        plant: the simulated arm's own physics (friction, armature, noise) for the MuJoCo
            plant.
        friction: the friction model the controller may compensate (``[friction]``), or
            None when the TOML has none.
        description: free text.
        collision_spheres: spheres attached to links, for the obstacle constraints.
        path: the TOML file.
        urdf: the URDF file (absolute; the TOML gives it relative to itself or absolute), or
            ``None`` for an example-robot-data robot.
        package_dirs: folders in which the URDF's ``package://`` mesh paths are looked up
            (absolute; default: the URDF's folder).
    """

    name: str
    loader: str | None
    ee_frame: str
    home: tuple[float, ...]
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    lock_joints: tuple[str, ...] = ()
    lock_positions: tuple[float, ...] = ()
    torque_limit_scale: float = 1.0
    ee_geometry: EEGeometry = field(default_factory=EEGeometry)
    qp: QPConfig = field(default_factory=QPConfig)
    observer: ObserverConfig = field(default_factory=ObserverConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    friction: FrictionConfig | None = None
    description: str = ""
    collision_spheres: tuple[CollisionSphere, ...] = ()
    path: Path | None = None
    urdf: Path | None = None
    package_dirs: tuple[Path, ...] = ()
    srdf: Path | None = None
    """The SRDF whose ``disable_collisions`` pairs the self-collision rows leave out (the TOML's
    ``srdf``, relative to it; None: example-robot-data's for a ``loader``)."""


_TOP_KEYS = {
    "collision_sphere",
    "srdf",
    "name",
    "loader",
    "urdf",
    "package_dirs",
    "ee_frame",
    "home",
    "lock_joints",
    "lock_positions",
    "torque_limit_scale",
    "description",
    "ee_geometry",
    "gains",
    "qp",
    "observer",
    "plant",
    "friction",
}
_REQUIRED_TOP = ("name", "ee_frame", "home", "gains")
_GEOM_KEYS = {"collision", "box", "box_offset"}
_SPHERE_KEYS = {"frame", "center", "radius", "name"}
_OBSERVER_KEYS = {"gain", "max_ratio"}
_PLANT_KEYS = {
    "damping",
    "frictionloss",
    "armature",
    "timestep",
    "integrator",
    "noise_q",
    "noise_v",
    "known_armature",
}
_GAIN_KEYS = {"kp", "kd"}
_QP_KEYS = {
    "task_weight",
    "w_posture",
    "w_tau",
    "posture_kp",
    "posture_kd",
    "accel_limit",
    "braking_fraction",
    "fallback_damping",
    "torque_rate_limit",
}


def _err(path: Path, key: str, msg: str, value: Any = None) -> ConfigError:
    return ConfigError(f"{path}: key {key!r}: {msg}", path=path, key=key, value=value)


def _rate_limit(path: Path, value: Any) -> tuple[float, ...]:
    """``[qp] torque_rate_limit``: one number for every joint or one per joint [N·m/s], each
    in (0, 1e7]; absent: none."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        value = [value]
    return _nums(path, "qp.torque_rate_limit", value, positive=True, hi=1e7) if value else ()


def _check_keys(path: Path, table: dict, allowed: set[str], prefix: str) -> None:
    for k in table:
        if k not in allowed:
            name = f"{prefix}{k}"
            raise _err(path, name, f"unknown key (allowed: {', '.join(sorted(allowed))})", k)


def _table(path: Path, raw: dict, key: str, allowed: set[str]) -> dict:
    """The optional sub-table ``key`` of ``raw`` (empty when absent), its keys checked."""
    t = raw.get(key, {})
    if not isinstance(t, dict):
        raise _err(path, key, "expected a table", t)
    _check_keys(path, t, allowed, f"{key}.")
    return t


def _str(path: Path, key: str, v: Any) -> str:
    if not isinstance(v, str) or not v:
        raise _err(path, key, f"expected a non-empty string, got {v!r}", v)
    return v


def _num(path: Path, key: str, v: Any, *, lo: float | None = None, lo_open: bool = True,
         hi: float | None = None) -> float:  # fmt: skip
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise _err(path, key, f"expected a finite number, got {v!r}", v)
    try:
        fv = float(v)  # a TOML integer may be too large for a float
    except OverflowError:
        fv = math.inf
    if not math.isfinite(fv):
        shown = v if isinstance(v, float) else f"an integer of {len(str(v))} digits"
        raise _err(path, key, f"expected a finite number, got {shown}", v)
    v = fv
    if lo is not None and (v <= lo if lo_open else v < lo):
        if hi is not None:
            rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
            raise _err(path, key, f"must be in {rng}, got {v!r}", v)
        raise _err(path, key, f"must be {'>' if lo_open else '>='} {lo}, got {v!r}", v)
    if hi is not None and v > hi:
        lo_s = "-inf" if lo is None else f"{lo:g}"
        rng = f"{'(' if lo_open or lo is None else '['}{lo_s}, {hi:g}]"
        raise _err(path, key, f"must be in {rng}, got {v!r}", v)
    return v


def _nums(
    path: Path, key: str, v: Any, n: int | None = None, *, positive: bool = False,
    hi: float | None = None,
) -> tuple[float, ...]:  # fmt: skip
    if isinstance(v, int | float) and not isinstance(v, bool) and n is not None:
        v = [v] * n  # a scalar means all equal
    if not isinstance(v, list):
        raise _err(path, key, f"expected a list of numbers, got {v!r}", v)
    out = tuple(_num(path, key, e, lo=0.0 if positive else None, hi=hi) for e in v)
    if n is not None and len(out) != n:
        raise _err(path, key, f"expected {n} numbers, got {len(out)}", v)
    return out


def _label(path: Path, key: str, v: Any) -> str:
    """A non-empty string of printable characters of at most 64 (a name shown in tables and
    terminal titles: an escape sequence could retitle or rewrite the terminal)."""
    s = _str(path, key, v)
    if len(s) > 64 or not s.isprintable():
        raise _err(path, key, f"expected at most 64 printable characters, got {s!r}", s)
    return s


def _strs(path: Path, key: str, v: Any) -> tuple[str, ...]:
    if not isinstance(v, list):
        raise _err(path, key, f"expected a list of strings, got {v!r}", v)
    return tuple(_str(path, key, e) for e in v)


# The TOML field readers, public for the other TOML readers of the package (the scenario files
# of jobs/run.py): each raises ConfigError naming the file and the key.
# The TOML field readers, public for the other TOML readers of the package (the scenario files
# of jobs/run.py): each raises ConfigError naming the file and the key.
config_error = _err
check_keys = _check_keys
string_value = _str
strings_value = _strs
number_value = _num
numbers_value = _nums
label_value = _label

#: Largest robot TOML read [bytes] (the packaged ones are about 2 KiB).
MAX_CONFIG_BYTES = 1 << 20


def read_config_text(path: Path, what: str) -> str:
    """The UTF-8 text of a small configuration file (a robot TOML, a scenario): ``path`` must
    be a regular file of at most :data:`MAX_CONFIG_BYTES`, so a device such as ``/dev/zero``,
    a FIFO (a read would block) or a huge file is refused before it is read. ConfigError
    naming the file (and ``what`` it should be) otherwise."""
    try:
        mode = path.stat().st_mode
        if not stat.S_ISREG(mode):  # /dev/zero, a FIFO (would block), a directory
            raise ConfigError(f"{str(path)!r}: not a regular file", path=path)
        with path.open("rb") as f:
            data = f.read(MAX_CONFIG_BYTES + 1)
        if len(data) > MAX_CONFIG_BYTES:
            raise ConfigError(f"{str(path)!r}: larger than {MAX_CONFIG_BYTES // 1024} KiB, "
                              f"not a {what}", path=path)  # fmt: skip
        return data.decode("utf-8")
    except ConfigError:
        raise
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such {what}", path=path) from None
    except (OSError, ValueError) as e:  # ValueError: undecodable bytes, NUL byte in the path
        raise ConfigError(f"{str(path)!r}: cannot read: {e}", path=path) from None


def _plant_config(path: Path, t: dict) -> PlantConfig:
    """The ``[plant]`` table: per-joint lists (or one number for every joint, kept as a
    1-tuple; :func:`~dq_taskspace._checks.per_joint` expands it), non-negative."""

    def per_joint(key: str) -> tuple[float, ...]:
        v = t.get(key, [])
        if isinstance(v, int | float) and not isinstance(v, bool):
            v = [v]
        return _nums(path, f"plant.{key}", v, positive=False, hi=1e4) if v else ()

    d = PlantConfig()
    values = {k: per_joint(k) for k in ("damping", "frictionloss", "armature")}
    for k, vals in values.items():
        bad = [x for x in vals if x < 0.0]
        if bad:
            raise _err(path, f"plant.{k}", f"must be >= 0, got {bad[0]!r}", bad[0])
    integrator = t.get("integrator", d.integrator)
    if integrator not in PLANT_INTEGRATORS:
        raise _err(path, "plant.integrator",
                   f"expected one of {', '.join(PLANT_INTEGRATORS)}, got {integrator!r}",
                   integrator)  # fmt: skip
    known = t.get("known_armature", d.known_armature)
    if not isinstance(known, bool):
        raise _err(path, "plant.known_armature", f"expected true or false, got {known!r}", known)

    def bounded(key: str, lo: float, hi: float) -> float:
        return _num(path, f"plant.{key}", t.get(key, getattr(d, key)), lo=lo, lo_open=False, hi=hi)

    return PlantConfig(
        **values,
        timestep=bounded("timestep", 1e-5, 0.1),
        integrator=integrator,
        noise_q=bounded("noise_q", 0.0, 1.0),
        noise_v=bounded("noise_v", 0.0, 10.0),
        known_armature=known,
    )


def load_config(path: str | Path) -> RobotConfig:
    """Parse and validate one robot TOML (no model is loaded; sizes are checked later).

    The file must be a regular file of at most :data:`MAX_CONFIG_BYTES` (1 MiB): a device such
    as ``/dev/zero``, a FIFO or a huge file is refused before it is read."""
    path = Path(path)
    text = read_config_text(path, "robot file")
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: malformed TOML: {e}", path=path) from None
    except RecursionError:  # tomllib recurses on nested arrays/tables
        raise ConfigError(f"{path}: malformed TOML: nested too deeply", path=path) from None
    _check_keys(path, raw, _TOP_KEYS, "")
    for k in _REQUIRED_TOP:
        if k not in raw:
            raise _err(path, k, "missing required key")
    loader, urdf, package_dirs = _model_source(path, raw)

    gains = raw["gains"]
    if not isinstance(gains, dict):
        raise _err(path, "gains", "expected a table", gains)
    _check_keys(path, gains, _GAIN_KEYS, "gains.")
    for k in ("kp", "kd"):
        if k not in gains:
            raise _err(path, f"gains.{k}", "missing required key")

    geom_raw = raw.get("ee_geometry", {})
    if not isinstance(geom_raw, dict):
        raise _err(path, "ee_geometry", "expected a table", geom_raw)
    _check_keys(path, geom_raw, _GEOM_KEYS, "ee_geometry.")
    box = geom_raw.get("box")
    geom = EEGeometry(
        collision=_strs(path, "ee_geometry.collision", geom_raw.get("collision", [])),
        box=None if box is None else _nums(path, "ee_geometry.box", box, 3, positive=True),
        box_offset=_nums(path, "ee_geometry.box_offset", geom_raw.get("box_offset", [0.0] * 3), 3),
    )
    if not geom.collision and geom.box is None:
        raise _err(path, "ee_geometry", "give 'collision' names or a 'box' size")

    qp_raw = _table(path, raw, "qp", _QP_KEYS)
    d = QPConfig()

    def qnum(key: str, lo: float, hi: float, *, lo_open: bool = True) -> float:
        return _num(path, f"qp.{key}", qp_raw.get(key, getattr(d, key)), lo=lo, hi=hi,
                    lo_open=lo_open)  # fmt: skip

    # physically sensible ranges (README, robot files): outside them the QP is dominated by
    # one term or badly scaled, and the controller would mostly fall back
    qp = QPConfig(
        task_weight=_nums(
            path, "qp.task_weight", qp_raw.get("task_weight", list(d.task_weight)), 6, hi=1e6
        ),
        w_posture=qnum("w_posture", 0.0, 1e3),
        w_tau=qnum("w_tau", 0.0, 1e3, lo_open=False),
        posture_kp=qnum("posture_kp", 0.0, 1e4),
        posture_kd=qnum("posture_kd", 0.0, 1e3),
        accel_limit=_nums(
            path, "qp.accel_limit", qp_raw.get("accel_limit", []), positive=True, hi=1e5
        ),
        braking_fraction=qnum("braking_fraction", 0.0, 1.0),
        fallback_damping=qnum("fallback_damping", 0.0, 1e3, lo_open=False),
        torque_rate_limit=_rate_limit(path, qp_raw.get("torque_rate_limit", [])),
    )
    if any(w < 0 for w in qp.task_weight) or not any(w > 0 for w in qp.task_weight):
        raise _err(path, "qp.task_weight", "weights must be >= 0, not all zero", qp.task_weight)

    obs_raw = _table(path, raw, "observer", _OBSERVER_KEYS)
    od = ObserverConfig()
    observer = ObserverConfig(
        gain=_num(path, "observer.gain", obs_raw.get("gain", od.gain), lo=0.0, hi=1e5),
        max_ratio=_num(
            path, "observer.max_ratio", obs_raw.get("max_ratio", od.max_ratio), lo=0.0, hi=1.0
        ),
    )
    plant = _plant_config(path, _table(path, raw, "plant", _PLANT_KEYS))
    friction = None
    if "friction" in raw:
        t = _table(path, raw, "friction", {"coulomb", "viscous", "smoothing"})

        def terms(key: str) -> tuple[float, ...]:
            v = t.get(key, [])
            v = [v] if isinstance(v, int | float) and not isinstance(v, bool) else v
            vals = _nums(path, f"friction.{key}", v, hi=1e4) if v else ()
            if any(x < 0 for x in vals):
                raise _err(path, f"friction.{key}", f"must be >= 0, got {list(vals)!r}", v)
            return vals

        friction = FrictionConfig(
            coulomb=terms("coulomb"),
            viscous=terms("viscous"),
            smoothing=_num(path, "friction.smoothing", t.get("smoothing", 0.05), lo=0.0, hi=10.0),
        )

    lock = _strs(path, "lock_joints", raw.get("lock_joints", []))
    lock_pos = _nums(path, "lock_positions", raw.get("lock_positions", [0.0] * len(lock)))
    if len(lock_pos) != len(lock):
        raise _err(path, "lock_positions", f"expected {len(lock)} numbers (one per lock_joints)")
    scale = _num(path, "torque_limit_scale", raw.get("torque_limit_scale", 1.0), lo=0.0)
    if not 1e-3 <= scale <= 1.0:
        raise _err(path, "torque_limit_scale", f"must be in [0.001, 1], got {scale!r}", scale)
    desc = raw.get("description", "")
    if not isinstance(desc, str):
        raise _err(path, "description", "expected a string", desc)
    spheres_raw = raw.get("collision_sphere", [])
    if not isinstance(spheres_raw, list):
        raise _err(path, "collision_sphere", "expected an array of tables [[collision_sphere]]")
    spheres = []
    for i, sr in enumerate(spheres_raw):
        pre = f"collision_sphere[{i}]."
        if not isinstance(sr, dict):
            raise _err(path, f"collision_sphere[{i}]", "expected a table", sr)
        _check_keys(path, sr, _SPHERE_KEYS, pre)
        for k in ("frame", "center", "radius"):
            if k not in sr:
                raise _err(path, pre + k, "missing required key")
        frame = _str(path, pre + "frame", sr["frame"])
        c = _nums(path, pre + "center", sr["center"], 3)
        spheres.append(
            CollisionSphere(
                frame=frame,
                center=(c[0], c[1], c[2]),
                radius=_num(path, pre + "radius", sr["radius"], lo=0.0),
                name=_str(path, pre + "name", sr.get("name", f"{frame}#{i}")),
            )
        )
    return RobotConfig(
        name=_label(path, "name", raw["name"]),
        loader=loader,
        ee_frame=_str(path, "ee_frame", raw["ee_frame"]),
        home=_nums(path, "home", raw["home"]),
        kp=_nums(path, "gains.kp", gains["kp"], 6, positive=True, hi=MAX_GAIN),
        kd=_nums(path, "gains.kd", gains["kd"], 6, positive=True, hi=MAX_GAIN),
        lock_joints=lock,
        lock_positions=lock_pos,
        torque_limit_scale=scale,
        ee_geometry=geom,
        qp=qp,
        observer=observer,
        plant=plant,
        friction=friction,
        description=desc,
        collision_spheres=tuple(spheres),
        path=path,
        urdf=urdf,
        package_dirs=package_dirs,
        srdf=_srdf(path, raw),
    )


def _srdf(path: Path, raw: dict) -> Path | None:
    """The TOML's ``srdf`` (relative to the TOML's folder), which must be a file."""
    if "srdf" not in raw:
        return None
    p = Path(_str(path, "srdf", raw["srdf"]))
    p = p if p.is_absolute() else path.parent / p
    if not p.is_file():
        raise _err(path, "srdf", f"no SRDF file {str(p)!r}", raw["srdf"])
    return p


def _model_source(path: Path, raw: dict) -> tuple[str | None, Path | None, tuple[Path, ...]]:
    """``(loader, urdf, package_dirs)`` of a TOML: exactly one of ``loader`` and ``urdf``;
    relative ``urdf`` and ``package_dirs`` are taken from the TOML's folder (not the cwd)."""
    if ("loader" in raw) == ("urdf" in raw):
        which = "both" if "loader" in raw else "neither"
        raise _err(path, "loader", f"give exactly one of 'loader' and 'urdf' (got {which})")
    if "package_dirs" in raw and "urdf" not in raw:
        raise _err(path, "package_dirs", "only for a 'urdf' robot", raw["package_dirs"])
    if "loader" in raw:
        return _str(path, "loader", raw["loader"]), None, ()
    base = path.resolve().parent
    urdf = base / Path(_str(path, "urdf", raw["urdf"]))
    dirs = tuple(base / Path(d) for d in _strs(path, "package_dirs", raw.get("package_dirs", [])))
    return None, urdf, dirs
