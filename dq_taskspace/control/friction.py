"""Compensation of a known joint friction: the controller's model gets the friction torque.

The arm's joints resist motion (the MuJoCo plant's ``frictionloss`` and ``damping``, a real
arm's gears). When the controller knows a model of it (the robot TOML's ``[friction]``,
:class:`~dq_taskspace.robot.model.FrictionConfig`), the dynamics the QP plans with become

    M q̈ + h + τ_f(q̇) = τ,      τ_f(q̇) = c ∘ tanh(q̇ / v_s) + d ∘ q̇        [N·m]

(``c`` the Coulomb level, ``d`` the viscous coefficient, ``v_s`` the speed over which the
Coulomb term turns: a smooth sign, so that measurement noise at rest does not chatter the
torque), i.e. ``h ← h + τ_f(q̇)`` with the measured ``q̇``. The disturbance observer, when on,
estimates what remains. The torque limits still bound τ.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from dq_taskspace._checks import per_joint
from dq_taskspace.errors import ConfigError

if TYPE_CHECKING:  # pragma: no cover
    from dq_taskspace.robot.model import Robot, State

__all__ = ["FrictionCompensation"]


class FrictionCompensation:
    """The known friction model of ``robot`` (its TOML's ``[friction]``; module docstring).

    Attributes:
        coulomb: (nv,) ``c`` [N·m]. viscous: (nv,) ``d`` [N·m·s/rad]. smoothing: ``v_s``
        [rad/s].
    """

    def __init__(self, robot: Robot) -> None:
        cfg = robot.config.friction
        if cfg is None:
            raise ConfigError(
                f"{robot.config.path}: no [friction] table: the controller knows no friction "
                "model to compensate",
                path=robot.config.path,
                key="friction",
            )
        n = robot.nv
        self.coulomb = per_joint(cfg.coulomb, n, "friction.coulomb")
        self.viscous = per_joint(cfg.viscous, n, "friction.viscous")
        self.smoothing = float(cfg.smoothing)
        self._inv_s = 1.0 / self.smoothing

    def torque(self, v: np.ndarray) -> np.ndarray:
        """``τ_f(q̇)`` (nv,) [N·m] at the joint velocities ``v`` [rad/s]."""
        return self.coulomb * np.tanh(v * self._inv_s) + self.viscous * v

    def compensate(self, state: State) -> State:
        """``state`` with ``h + τ_f(q̇)``."""
        return state._replace(h=state.h + self.torque(state.v))

    def native_config(self) -> dict[str, Any]:
        """The core's keys (``native/src/control/controller.cpp``)."""
        return {
            "friction": 1,
            "friction_coulomb": self.coulomb.tolist(),
            "friction_viscous": self.viscous.tolist(),
            "friction_inv_smoothing": self._inv_s,
        }
