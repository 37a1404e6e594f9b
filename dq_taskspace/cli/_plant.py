"""The plant flags shared by ``track``, ``demo``, ``run``, ``soak`` and ``compare``:
``--plant {pinocchio,mujoco}`` and the MuJoCo plant's physics overrides."""

from __future__ import annotations

import argparse

from dq_taskspace.cli._common import parse_floats
from dq_taskspace.errors import InvalidInput
from dq_taskspace.sim.plant import PLANTS, PlantSpec

__all__ = ["add_plant_flags", "plant_spec_from_args"]

_OVERRIDES = (
    ("--plant-damping", "damping", "N·m·s/rad"),
    ("--plant-friction", "frictionloss", "N·m"),
    ("--plant-armature", "armature", "kg·m²"),
)


def add_plant_flags(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("plant (the simulated arm)")
    g.add_argument(
        "--plant",
        default="pinocchio",
        choices=PLANTS,
        help="simulator the controller drives: its own Pinocchio model (default) or MuJoCo "
        "with the robot TOML's [plant] friction, damping and armature, obstacles as geoms",
    )
    g.add_argument(
        "--friction-compensation",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the controller compensates the joint friction it knows (the robot TOML's "
        "[friction]: Coulomb and viscous terms added to its model); default: on with "
        "--plant mujoco (a plant with friction), off with the Pinocchio plant",
    )
    for flag, key, unit in _OVERRIDES:
        g.add_argument(
            flag,
            default=None,
            metavar="X[,X...]",
            help=f"MuJoCo plant: joint {key} [{unit}], one number or one per joint "
            "(default: the robot TOML's [plant])",
        )
    g.add_argument(
        "--torque-rate",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the QP bounds the commanded torque's rate |dτ/dt| by the robot TOML's "
        "[qp] torque_rate_limit (the Panda's 1,000 N·m/s, libfranka's limit); on by default "
        "(run: the scenario's torque_rate, default on)",
    )
    g.add_argument(
        "--plant-noise",
        action="store_true",
        help="the plant's sensors are noisy (either plant): Gaussian noise on the measured joint "
        "positions and velocities, of the robot TOML's [plant] noise_q and noise_v (the Panda's: "
        "see robots/panda.toml), seeded (track: --seed; else seed 0)",
    )
    for flag, unit in (("--plant-noise-q", "rad"), ("--plant-noise-v", "rad/s")):
        g.add_argument(
            flag,
            type=float,
            default=None,
            metavar="SIGMA",
            help=f"the measurement noise's standard deviation [{unit}] instead of the TOML's "
            "(turns --plant-noise on)",
        )


def plant_spec_from_args(args: argparse.Namespace) -> PlantSpec:
    """The :class:`~dq_taskspace.sim.plant.PlantSpec` of the parsed flags (errors name the
    flag as typed); resolves ``--friction-compensation``'s default on ``args`` (on for the
    MuJoCo plant)."""
    if getattr(args, "friction_compensation", False) is None:
        args.friction_compensation = args.plant == "mujoco"
    values = {}
    for flag, key, _ in _OVERRIDES:
        text = getattr(args, flag[2:].replace("-", "_"))
        if text is None:
            continue
        v = parse_floats(text, flag=flag)
        if (v < 0).any():
            raise InvalidInput(
                f"{flag}: expected numbers >= 0, got {text!r}", name=flag, value=text
            )
        values[key] = tuple(float(x) for x in v)
    if values and args.plant != "mujoco":
        flags = ", ".join(f for f, k, _ in _OVERRIDES if k in values)
        raise InvalidInput(f"{flags}: needs --plant mujoco (the Pinocchio plant has no friction)",
                           name="--plant", value=args.plant)  # fmt: skip
    for flag in ("--plant-noise-q", "--plant-noise-v"):
        v = getattr(args, flag[2:].replace("-", "_"))
        if v is not None and not v >= 0:  # NaN too
            raise InvalidInput(f"{flag}: expected a number >= 0, got {v!r}", name=flag, value=v)
    return PlantSpec(args.plant, **values, noise=args.plant_noise, noise_q=args.plant_noise_q,
                     noise_v=args.plant_noise_v)  # fmt: skip
