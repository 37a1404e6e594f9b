"""Robot bridge: ``robots/<name>.toml`` -> reduced Pinocchio model -> :class:`State` at (q, v).

Frames and conventions (DESIGN.md §3):

- The end-effector (EE) pose is the unit dual quaternion ``x = q + ε q°`` of ``T_base_ee``
  (``data.oMf[frame]``), ``q° = ½ t ∘ q`` with ``t`` the base-frame translation, as the
  8-vector ``[q_w, q_x, q_y, q_z, q°_w, q°_x, q°_y, q°_z]``. The sign is chosen with
  ``q_w >= 0`` (the same hemisphere as ``dualquat.quat_from_matrix``); a controller that wants
  a continuous sign along a trajectory flips it itself (see ``controller.py``).
- Twists and Jacobian rows are in the paper's order ``[angular; linear]``; Pinocchio's
  ``Motion.vector`` is ``[linear, angular]`` and is swapped here, at the robot boundary only.
- The body twist is ``getFrameVelocity(..., LOCAL)``; ``J`` is the LOCAL frame Jacobian, so
  ``twist = J v``. ``Jdot_qdot`` is the LOCAL spatial acceleration at ``q̈ = 0`` (Pinocchio's
  ``getFrameAcceleration(LOCAL)``, not the classical acceleration), so the body-twist
  derivative is ``J q̈ + Jdot_qdot``.

One ``pin.computeAllTerms`` plus ``pin.updateFramePlacement`` (the EE frame only) per state:
``computeAllTerms`` runs the forward kinematics with ``(q, v, a = 0)``, so ``data.a`` already
holds the joint accelerations at ``q̈ = 0`` and ``J̇q̇`` comes without a second
``forwardKinematics`` (``tests/unit/test_robot.py`` checks this against
``forwardKinematics(q, v, 0)``).

The TOML's schema and checks are :mod:`dq_taskspace.robot.config` (its names are importable
from here too). Robot descriptions live in the repository's top-level ``robots/*.toml``, shipped
inside the wheel as the package data ``dq_taskspace.robot.data`` (pyproject maps that package to
``robots/``) and found through :mod:`importlib.resources`, never from the working directory
or the source tree. A TOML names its model either by an example-robot-data ``loader`` or by a
``urdf`` file (relative to the TOML, or absolute) with optional mesh ``package_dirs``.
"""

from __future__ import annotations

import math
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin

from dq_taskspace._checks import instance, number_in, real_array
from dq_taskspace.errors import ConfigError, InvalidInput
from dq_taskspace.geometry.dualquat import dq_from_xyzquat_list

# the TOML schema (robot/config.py), its names kept importable from here
from dq_taskspace.robot.config import (  # noqa: F401
    MAX_CONFIG_BYTES,
    PLANT_INTEGRATORS,
    CollisionSphere,
    EEGeometry,
    FrictionConfig,
    ObserverConfig,
    PlantConfig,
    QPConfig,
    RobotConfig,
    check_keys,
    config_error,
    label_value,
    load_config,
    number_value,
    numbers_value,
    read_config_text,
    string_value,
)
from dq_taskspace.robot.config import config_error as _err

if TYPE_CHECKING:  # pragma: no cover
    from dq_taskspace.geometry.dualquat import DualQuaternion

__all__ = [
    "ROBOTS_DIR",
    "CollisionSphere",
    "EEGeometry",
    "FrictionConfig",
    "ObserverConfig",
    "PlantConfig",
    "QPConfig",
    "Robot",
    "RobotConfig",
    "State",
    "available_robots",
    "frame_id",
    "load_config",
    "load_robot",
    "read_config_text",
]


def _robots_dir() -> Path:
    """The folder of the shipped robot TOMLs: the package ``dq_taskspace.robot.data`` (the
    repository's ``robots/`` in a source or editable install, ``site-packages/dq_taskspace/
    robot/data`` in a wheel install)."""
    folder = resources.files("dq_taskspace.robot.data")
    if not isinstance(folder, Path):  # pragma: no cover - a zipped install, not supported
        raise ConfigError(f"the robot TOMLs are not in a folder on disk ({folder!r})")
    return folder


#: Directory holding one TOML per robot (package data, located by importlib.resources).
ROBOTS_DIR: Path = _robots_dir()

# Paper order [angular; linear] from Pinocchio's [linear; angular].
_SWAP = np.array([3, 4, 5, 0, 1, 2])


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------


def _build_source(
    config: RobotConfig, path: Path
) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """(full model, visual, collision) from the config's example-robot-data loader or URDF."""
    if config.urdf is None:
        import example_robot_data as erd

        try:
            wrapper = erd.load(config.loader)
        except Exception as e:  # example-robot-data raises plain exceptions
            raise _err(
                path, "loader", f"example_robot_data cannot load it: {e}", config.loader
            ) from None
        return wrapper.model, wrapper.visual_model, wrapper.collision_model
    urdf = config.urdf
    if not urdf.is_file():
        raise _err(path, "urdf", f"no such URDF file {str(urdf)!r}", str(urdf))
    try:  # malformed XML: a clear error here, not urdfdom's multi-line message on stderr
        ElementTree.parse(urdf)
    except (ElementTree.ParseError, OSError) as e:
        raise _err(path, "urdf", f"{str(urdf)!r} is not valid XML: {e}", str(urdf)) from None
    dirs = [str(d) for d in config.package_dirs] or [str(urdf.parent)]
    try:
        wrapper = pin.RobotWrapper.BuildFromURDF(str(urdf), dirs)
    except Exception as e:  # Pinocchio raises ValueError/RuntimeError for a bad URDF or mesh
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        msg = f"Pinocchio cannot build {str(urdf)!r}: {msg}"
        raise _err(path, "urdf", msg, str(urdf)) from None
    return wrapper.model, wrapper.visual_model, wrapper.collision_model


def available_robots() -> list[str]:
    """Names of the shipped robots (``ROBOTS_DIR/*.toml``, the package data), sorted."""
    return sorted(p.stem for p in ROBOTS_DIR.glob("*.toml"))


def _resolve(name_or_path: str | Path) -> Path:
    s = str(name_or_path)
    if s.endswith(".toml") or "/" in s or "\\" in s:
        return Path(s)
    p = ROBOTS_DIR / f"{s}.toml"
    if not p.is_file():
        known = ", ".join(available_robots()) or "none"
        raise InvalidInput(f"unknown robot {s!r} (known: {known})", name="robot", value=s)
    return p


def load_robot(name_or_path: str | Path, **variant: Any) -> Robot:
    """Load a shipped robot by name (``robots/<name>.toml``, see :data:`ROBOTS_DIR`) or any
    robot by TOML path (a name ends in ``.toml`` or holds a path separator to count as a path).

    ``variant`` keywords (``mass_scale``, ``torque_scale``, ``payload``) are passed to
    :meth:`Robot.variant`; unknown robots raise :class:`InvalidInput` naming them.
    """
    robot = Robot(load_config(_resolve(name_or_path)))
    return robot.variant(**variant) if variant else robot


# --------------------------------------------------------------------------------------------
# State and Robot
# --------------------------------------------------------------------------------------------


def frame_id(model: pin.Model, name: str) -> int:
    """Index of the frame ``name`` in ``model``, the BODY frame when several share the name
    (a link and its joint's frame, as in the Z1's URDF)."""
    try:
        fid = model.getFrameId(name, pin.BODY)
    except Exception:
        fid = model.getFrameId(name)
    if fid >= model.nframes:
        fid = model.getFrameId(name)
    return fid


class State(NamedTuple):
    """Kinematic and dynamic state of the arm at ``(q, v)`` (all arrays owned by the State)."""

    q: np.ndarray
    """(nq,) joint positions [rad]."""
    v: np.ndarray
    """(nv,) joint velocities [rad/s]."""
    x: np.ndarray
    """(8,) EE pose ``T_base_ee`` as unit dual-quaternion coefficients, ``q_w >= 0``."""
    twist: np.ndarray
    """(6,) EE body twist ``[ω, v]`` in the EE frame (LOCAL) [rad/s, m/s]."""
    J: np.ndarray
    """(6, nv) LOCAL frame Jacobian, rows ``[ω; v]``: ``twist = J v``."""
    Jdot_qdot: np.ndarray
    """(6,) LOCAL spatial acceleration at ``q̈ = 0`` ``[rad/s², m/s²]``."""
    M: np.ndarray
    """(nv, nv) joint-space mass matrix [kg·m²], symmetric."""
    h: np.ndarray
    """(nv,) nonlinear effects ``C(q, v) v + g(q)`` [N·m]."""

    @property
    def pose(self) -> DualQuaternion:
        """The EE pose as a :class:`~dq_taskspace.geometry.dualquat.DualQuaternion`."""
        from dq_taskspace.geometry.dualquat import DualQuaternion

        return DualQuaternion(self.x)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


class Robot:
    """A reduced Pinocchio arm model with its EE frame, limits and defaults.

    Attributes:
        config: the parsed :class:`RobotConfig`.
        model: the reduced ``pin.Model`` (locked joints removed). Do not modify.
        visual_model, collision_model: reduced ``pin.GeometryModel`` s.
        nq, nv: sizes. frame_id: EE frame index in ``model``.
        q_home (nq,), tau_limit (nv,) [N·m] (model effort limit × torque scale),
        v_limit (nv,) [rad/s], q_lower, q_upper (nq,) [rad], accel_limit (nv,) [rad/s²]:
        read-only arrays.
        mass_scale, payload: the plant variation this Robot was built with (1.0, 0.0 nominal).
    """

    def __init__(
        self,
        config: RobotConfig,
        *,
        mass_scale: float = 1.0,
        torque_scale: float = 1.0,
        payload: float = 0.0,
        _source: tuple[pin.Model, pin.GeometryModel, pin.GeometryModel] | None = None,
    ) -> None:
        instance(config, RobotConfig, "config", "load_config(path); load_robot(name) for a Robot")
        path = config.path or Path(config.name)
        if _source is None:  # (full model, visual, collision) as loaded; never modified
            _source = _build_source(config, path)
        src_key = "loader" if config.urdf is None else "urdf"  # the key a model error names
        self._source = _source
        full = _source[0]
        lock_ids = []
        q_ref = pin.neutral(full)
        for name, pos in zip(config.lock_joints, config.lock_positions, strict=True):
            if not full.existJointName(name):
                raise _err(path, "lock_joints", f"no joint {name!r} in the model", name)
            jid = full.getJointId(name)
            if full.joints[jid].nq != 1:
                raise _err(path, "lock_joints", f"joint {name!r} is not 1-dof", name)
            iq = full.joints[jid].idx_q
            lo = max(float(full.lowerPositionLimit[iq]), -1e3)
            hi = min(float(full.upperPositionLimit[iq]), 1e3)
            if not lo <= pos <= hi:
                raise _err(path, "lock_positions", f"{pos!r} for joint {name!r} is outside its "
                           f"limits [{lo:g}, {hi:g}]", pos)  # fmt: skip
            lock_ids.append(jid)
            q_ref[iq] = pos
        geoms = [_source[1], _source[2]]
        if lock_ids:
            model, (visual, collision) = pin.buildReducedModel(full, geoms, lock_ids, q_ref)
        else:
            model, visual, collision = full.copy(), geoms[0].copy(), geoms[1].copy()
        if model.nq != model.nv:
            raise _err(
                path, src_key, f"only arms with nq == nv are supported (nq={model.nq})", model.nq
            )
        if not model.existFrame(config.ee_frame):
            raise _err(path, "ee_frame", f"no frame {config.ee_frame!r} in the model")
        fid = frame_id(model, config.ee_frame)
        n = model.nv
        if len(config.home) != n:
            raise _err(
                path,
                "home",
                f"expected {n} numbers (reduced model nv), got {len(config.home)}",
                config.home,
            )
        acc = config.qp.accel_limit or (10.0,) * n
        if len(acc) != n:
            raise _err(path, "qp.accel_limit", f"expected {n} numbers, got {len(acc)}", acc)
        for name in config.ee_geometry.collision:
            if not collision.existGeometryName(name):
                raise _err(path, "ee_geometry.collision", f"no collision geometry {name!r}", name)
            g = collision.geometryObjects[collision.getGeometryId(name)]
            if g.parentJoint != model.frames[fid].parentJoint:
                raise _err(
                    path,
                    "ee_geometry.collision",
                    f"{name!r} is not attached to the EE frame's joint",
                    name,
                )
        for i, cs in enumerate(config.collision_spheres):
            if not model.existFrame(cs.frame):
                raise _err(
                    path, f"collision_sphere[{i}].frame", f"no frame {cs.frame!r} in the model"
                )

        mass_scale = number_in(mass_scale, "mass_scale", 0.0, lo_open=True)
        torque_scale = number_in(torque_scale, "torque_scale", 0.0, 1.0, lo_open=True)
        payload = number_in(payload, "payload", 0.0)
        if mass_scale != 1.0:
            for i in range(1, model.njoints):
                I = model.inertias[i]
                model.inertias[i] = pin.Inertia(
                    I.mass * mass_scale, I.lever.copy(), I.inertia * mass_scale
                )
        if payload > 0.0:
            f = model.frames[fid]
            # a small solid sphere of radius 3 cm at the EE frame origin
            Ip = pin.Inertia(payload, np.zeros(3), np.eye(3) * 0.4 * payload * 0.03**2)
            model.inertias[f.parentJoint] = model.inertias[f.parentJoint] + f.placement.act(Ip)

        self.config = config
        self.model = model
        self.visual_model = visual
        self.collision_model = collision
        self.data = model.createData()
        self.nq = model.nq
        self.nv = n
        self.frame_id = fid
        self.mass_scale = float(mass_scale)
        self.torque_scale = float(torque_scale)
        self.payload = float(payload)
        self.q_home = _readonly(config.home)
        self.tau_limit = _readonly(model.effortLimit * config.torque_limit_scale * torque_scale)
        self.v_limit = _readonly(model.velocityLimit)
        self.q_lower = _readonly(model.lowerPositionLimit)
        self.q_upper = _readonly(model.upperPositionLimit)
        self.accel_limit = _readonly(acc)
        rate = config.qp.torque_rate_limit
        if rate and len(rate) not in (1, n):
            raise _err(path, "qp.torque_rate_limit", f"expected 1 or {n} numbers, got "
                       f"{len(rate)}", rate)  # fmt: skip
        #: (nv,) the largest commanded torque rate [N·m/s] (``[qp] torque_rate_limit``), or
        #: (0,) when the TOML gives none
        self.torque_rate_limit = _readonly(np.broadcast_to(np.array(rate, dtype=float), (n,))
                                           if rate else np.zeros(0))  # fmt: skip
        if np.any(self.q_home < self.q_lower) or np.any(self.q_home > self.q_upper):
            raise _err(path, "home", "home posture outside the joint limits", config.home)
        if not np.all(self.tau_limit > 0) or not np.all(self.v_limit > 0):
            raise _err(path, src_key, "model has non-positive torque or velocity limits")
        # Does computeAllTerms fill the whole mass matrix? (Pinocchio documents the upper
        # triangle only; check once and symmetrise in the hot path only if needed.)
        pin.computeAllTerms(model, self.data, self.q_home, np.zeros(n))
        self._symmetrize = not np.array_equal(self.data.M, self.data.M.T)
        self._gdata = model.createData()

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def source(self) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
        """The models as loaded, before locking joints: (full model, visual, collision); never
        modified, shared by this Robot's :meth:`variant` s (one identity = the same
        kinematics source)."""
        return self._source

    @property
    def ee_geometry(self) -> EEGeometry:
        """The EE geometry description of the TOML."""
        return self.config.ee_geometry

    def ee_geometry_objects(self) -> list[tuple[str, pin.GeometryObject, pin.SE3]]:
        """EE collision geometries with their constant placement ``T_ee_geom`` in the EE frame."""
        out = []
        f = self.model.frames[self.frame_id]
        for name in self.config.ee_geometry.collision:
            g = self.collision_model.geometryObjects[self.collision_model.getGeometryId(name)]
            # both are placed relative to the same parent joint
            out.append((name, g, f.placement.inverse() * g.placement))
        return out

    def variant(
        self, *, mass_scale: float = 1.0, torque_scale: float = 1.0, payload: float = 0.0
    ) -> Robot:
        """A new Robot from the same config, with masses/inertias scaled by ``mass_scale``,
        torque limits scaled by ``torque_scale`` (0, 1], and a point-like ``payload`` [kg] at
        the EE frame. Used for fault injection (model error on the controller side, payload on
        the plant side)."""
        return Robot(
            self.config,
            mass_scale=self.mass_scale * mass_scale,
            torque_scale=self.torque_scale * torque_scale,
            payload=self.payload + payload,
            _source=self._source,  # reuse the loaded URDF (no second parse)
        )

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.05) -> np.ndarray:
        """A uniform random configuration (nq,) [rad] inside the joint limits shrunk by
        ``margin`` [rad] (infinite or > 2π ranges are clamped to ±π around 0).

        ``rng``: a ``numpy.random.Generator`` (``np.random.default_rng(seed)``); ``margin``: a
        finite number in [0, half the narrowest range]. Anything else raises
        :class:`~dq_taskspace.errors.InvalidInput` naming it.
        """
        instance(rng, np.random.Generator, "rng", "np.random.default_rng(seed)")
        lo = np.maximum(self.q_lower, -np.pi)
        hi = np.minimum(self.q_upper, np.pi)
        half = float(np.min(hi - lo)) / 2
        margin = number_in(margin, "margin", 0.0, half)
        return rng.uniform(lo + margin, hi - margin)

    def check_qv(self, q: Any, v: Any) -> tuple[np.ndarray, np.ndarray]:
        """Validate and convert (q, v) (public entry points; not used in the hot path)."""
        return real_array(q, "q", (self.nq,)), real_array(v, "v", (self.nv,))

    def state(self, q: np.ndarray, v: np.ndarray) -> State:
        """The :class:`State` at ``(q, v)`` (hot path: float arrays of the right shape
        expected). Anything else (wrong shape or type, None, NaN/inf) raises
        :class:`~dq_taskspace.errors.InvalidInput` from :meth:`check_qv`; the check costs
        nothing on good input (it runs only when Pinocchio refuses the input or the result
        is not finite)."""
        model, data, fid = self.model, self.data, self.frame_id
        try:
            pin.computeAllTerms(model, data, q, v)
        except Exception:  # Pinocchio's C++ / Boost.Python errors: say what is wrong instead
            q, v = self.check_qv(q, v)
            pin.computeAllTerms(model, data, q, v)
        if not math.isfinite(data.nle.sum()):  # NaN or inf in q or v reaches h = C v + g
            self.check_qv(q, v)
            raise InvalidInput("state: the dynamics at (q, v) are not finite", name="q", value=q)
        # only the EE frame's placement (the frame Jacobian and the LOCAL frame velocity and
        # acceleration need no other frame)
        T = pin.updateFramePlacement(model, data, fid)
        x = dq_from_xyzquat_list(pin.SE3ToXYZQUAT(T).tolist())
        # rows [v; ω] -> [ω; v]: swapping the two 3-row blocks copies (half the cost of
        # fancy-indexing the rows)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL).reshape(2, 3, -1)[::-1]
        J = J.reshape(6, -1)
        twist = pin.getFrameVelocity(model, data, fid, pin.LOCAL).vector[_SWAP]
        jdqd = pin.getFrameAcceleration(model, data, fid, pin.LOCAL).vector[_SWAP]
        M = data.M.copy()
        if self._symmetrize:
            M = np.triu(M) + np.triu(M, 1).T
        return State(q, v, x, twist, J, jdqd, M, data.nle.copy())

    def ee_pose(self, q: Any) -> np.ndarray:
        """(8,) EE pose ``T_base_ee`` at ``q`` (nq,) [rad] (kinematics only; own data, not the
        hot path). ``q`` must be nq finite real numbers, else
        :class:`~dq_taskspace.errors.InvalidInput` naming it."""
        return self._ee_pose(real_array(q, "q", (self.nq,)))

    def _ee_pose(self, q: np.ndarray) -> np.ndarray:
        """:meth:`ee_pose` without the check of ``q`` (internal callers with a valid q)."""
        m, d = self.model, self._gdata
        pin.forwardKinematics(m, d, q)
        return dq_from_xyzquat_list(
            pin.SE3ToXYZQUAT(pin.updateFramePlacement(m, d, self.frame_id)).tolist()
        )

    def gravity(self, q: Any) -> np.ndarray:
        """Generalised gravity torque ``g(q)`` (nv,) [N·m] at ``q`` (nq,) [rad] (own data; not
        the hot path). ``q`` must be nq finite real numbers, else
        :class:`~dq_taskspace.errors.InvalidInput` naming it."""
        return self.gravity_unchecked(real_array(q, "q", (self.nq,)))

    def gravity_unchecked(self, q: np.ndarray) -> np.ndarray:
        """:meth:`gravity` without the check of ``q``: the per-step path of
        ``GravityCompensation`` and the QP's safe torque, whose callers guarantee (or check)
        a finite (nq,) float ``q``."""
        return pin.computeGeneralizedGravity(self.model, self._gdata, q).copy()

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nv={self.nv}, ee_frame={self.config.ee_frame!r})"
