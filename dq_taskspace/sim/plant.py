"""Plants: what the controller's torque drives in a closed loop.

One interface (:class:`Plant`) that both simulators implement and that a real robot's 1 kHz
loop fits next (libfranka: ``readOnce`` → torques → ``writeOnce``)::

    plant.reset(q, v)          # start from (q, v) [rad, rad/s]
    q, v = plant.q, plant.v    # the joint state now (what the robot's sensors read)
    plant.apply(tau, period)   # hold τ [N·m] for one control period [s]; False: not finite

* ``pinocchio`` — the controller's own model, :func:`pin.aba` and semi-implicit Euler on the
  manifold (:mod:`dq_taskspace.sim.arm`, the native closed loop); the default.
* ``mujoco`` — MuJoCo, a simulator the controller does not own, with the arm's own joint
  friction, damping and rotor inertia (the robot TOML's ``[plant]``), its collision geometry
  and the scenario's obstacles as geoms, so contact is real (:class:`MujocoPlant`, over the
  compiled core's ``MujocoPlant``: MuJoCo's C library of the ``mujoco`` wheel; the model is
  :func:`dq_taskspace.sim.mujoco_model.mjcf`).

The torques a plant is given are the joint torques with gravity included (this project's
controller compensates gravity itself; a Franka adapter would subtract the robot's own gravity
model at its boundary).
"""

from __future__ import annotations

import glob
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

from dq_taskspace.errors import DQTaskspaceError, InvalidInput

if TYPE_CHECKING:  # pragma: no cover
    from dq_taskspace.qp.constraints.obstacles import Obstacle
    from dq_taskspace.robot.model import Robot

__all__ = [
    "PLANTS",
    "ContactReport",
    "MujocoPlant",
    "Plant",
    "PlantSpec",
    "PlantUnavailable",
    "mujoco_library",
]

#: Plants of ``--plant``.
PLANTS: tuple[str, ...] = ("pinocchio", "mujoco")


class PlantUnavailable(DQTaskspaceError, RuntimeError):
    """The plant asked for cannot be made here (MuJoCo is not installed, or the native module
    is missing)."""


@runtime_checkable
class Plant(Protocol):
    """The interface of a plant (module docstring)."""

    def reset(self, q: np.ndarray, v: np.ndarray) -> None: ...

    @property
    def q(self) -> np.ndarray: ...

    @property
    def v(self) -> np.ndarray: ...

    def apply(self, tau: np.ndarray, period: float) -> bool: ...


def _per_joint(value: Any, name: str) -> tuple[float, ...] | None:
    if value is None:
        return None
    a = np.asarray(value, dtype=float).reshape(-1)
    if a.size == 0 or not np.all(np.isfinite(a)) or np.any(a < 0):
        raise InvalidInput(
            f"{name}: expected one number or one per joint, each finite and >= 0, got {value!r}",
            name=name,
            value=value,
        )
    return tuple(float(x) for x in a)


@dataclass(frozen=True)
class PlantSpec:
    """Which plant a loop drives and how it differs from the robot TOML's ``[plant]``.

    Attributes:
        kind: ``pinocchio`` or ``mujoco`` (:data:`PLANTS`).
        damping, frictionloss, armature: overrides of ``[plant]`` (one number for every joint
            or one per joint) [N·m·s/rad, N·m, kg·m²]; None keeps the TOML's.
        noise: the plant's sensors are noisy: Gaussian measurement noise on the joint
            positions and velocities the controller reads, of the standard deviations of
            ``[plant] noise_q`` [rad] and ``noise_v`` [rad/s] (both plants; seeded by the
            loop's ``seed``); False: the controller reads the exact state.
        noise_q, noise_v: the standard deviations instead of the TOML's [rad, rad/s] (>= 0;
            either given turns ``noise`` on); None keeps the TOML's.
    """

    kind: str = "pinocchio"
    damping: tuple[float, ...] | None = None
    frictionloss: tuple[float, ...] | None = None
    armature: tuple[float, ...] | None = None
    noise: bool = False
    noise_q: float | None = None
    noise_v: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.kind, str) or self.kind not in PLANTS:
            raise InvalidInput(
                f"plant: expected one of {', '.join(PLANTS)}, got {self.kind!r}",
                name="plant",
                value=self.kind,
            )
        for key in ("damping", "frictionloss", "armature"):
            object.__setattr__(self, key, _per_joint(getattr(self, key), f"plant_{key}"))
        for key in ("noise_q", "noise_v"):
            value = getattr(self, key)
            if value is not None:
                v = _per_joint(value, f"plant_{key}")
                if v is None or len(v) != 1:
                    raise InvalidInput(f"plant_{key}: expected one number >= 0, got {value!r}",
                                       name=f"plant_{key}", value=value)  # fmt: skip
                object.__setattr__(self, key, v[0])
                object.__setattr__(self, "noise", True)
        if not isinstance(self.noise, bool):
            raise InvalidInput(f"plant noise: expected true or false, got {self.noise!r}",
                               name="plant_noise", value=self.noise)  # fmt: skip
        if self.kind != "mujoco" and self.overrides:
            raise InvalidInput(
                f"plant overrides ({', '.join(self.overrides)}) need the MuJoCo plant "
                "(the Pinocchio plant is the controller's own model: no friction, no armature)",
                name="plant",
                value=self.kind,
            )

    def noise_of(self, robot: Robot) -> tuple[float, float]:
        """``(σ_q [rad], σ_v [rad/s])``: the measurement noise of this plant for ``robot``
        (``(0, 0)`` without ``noise``)."""
        if not self.noise:
            return 0.0, 0.0
        cfg = robot.config.plant
        return (cfg.noise_q if self.noise_q is None else self.noise_q,
                cfg.noise_v if self.noise_v is None else self.noise_v)  # fmt: skip

    @property
    def overrides(self) -> dict[str, tuple[float, ...]]:
        """The ``[plant]`` entries this spec replaces (:class:`MujocoPlant` keywords)."""
        return {
            key: value
            for key in ("damping", "frictionloss", "armature")
            if (value := getattr(self, key)) is not None
        }


def mujoco_library() -> str:
    """The path of MuJoCo's C library in the installed ``mujoco`` wheel."""
    try:
        import mujoco
    except ImportError as e:
        raise PlantUnavailable(
            f"the MuJoCo plant needs the mujoco package (pip install 'dq-taskspace[mujoco]'): {e}"
        ) from e
    folder = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(folder, "libmujoco.so*")))
    if not found:  # pragma: no cover - every Linux wheel ships it
        raise PlantUnavailable(f"no libmujoco.so in {folder}")
    return found[0]


class ContactReport(NamedTuple):
    """Arm-obstacle contacts over a run of the MuJoCo plant."""

    steps: int
    """Plant steps with at least one contact between the arm and an obstacle."""
    max_force_n: float
    """The largest normal force of one contact [N]."""
    bodies: tuple[str, ...]
    """The arm's bodies that touched an obstacle (MuJoCo body names: the joint names of the
    reduced model, the body of a link being its joint's)."""

    def __add__(self, other: ContactReport) -> ContactReport:  # type: ignore[override]
        """The contacts of two consecutive runs: steps summed, the larger force, the bodies of
        either (in order of first contact)."""
        return ContactReport(self.steps + other.steps, max(self.max_force_n, other.max_force_n),
                             tuple(dict.fromkeys(self.bodies + other.bodies)))  # fmt: skip


class MujocoPlant:
    """The MuJoCo plant of ``robot`` with ``obstacles`` as geoms (module docstring).

    Args:
        robot: the simulated arm (the true model: a variant with a payload is simulated with
            it); its ``[plant]`` table gives friction, damping, armature and the timestep.
        obstacles: scenario obstacles, static geoms colliding with the arm.
        overrides: ``[plant]`` entries replaced (``damping``, ``frictionloss``, ``armature``,
            ``timestep``, ``integrator``).
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle] = (), **overrides: Any) -> None:
        from dq_taskspace.native import core_module
        from dq_taskspace.sim.mujoco_model import mjcf

        core = core_module()
        self.robot = robot
        self.mjcf = mjcf(robot, obstacles, **overrides)
        try:
            self.core = core.MujocoPlant(mujoco_library(), self.mjcf)
        except (ValueError, RuntimeError) as e:
            raise PlantUnavailable(f"MuJoCo plant: {e}") from e
        self.timestep: float = float(self.core.timestep)

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        q, v = self.robot.check_qv(q, v)
        self.core.reset(q, v)

    @property
    def q(self) -> np.ndarray:
        return self.core.q()

    @property
    def v(self) -> np.ndarray:
        return self.core.v()

    def apply(self, tau: np.ndarray, period: float) -> bool:
        return bool(self.core.apply(np.asarray(tau, dtype=float), float(period)))

    def dynamics(self) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's ``M(q)`` (nv, nv) [kg·m²] and bias forces ``h(q, v)`` (nv,) [N·m] now (armature
        included in ``M``, friction not in ``h``)."""
        return self.core.dynamics()

    def contacts(self) -> ContactReport:
        steps, force, bodies = self.core.contacts()
        return ContactReport(int(steps), float(force), tuple(bodies))

    def clear_contacts(self) -> None:
        self.core.clear_contacts()
