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
        action="store_true",
        help="the controller compensates the joint friction it knows (the robot TOML's "
        "[friction]: Coulomb and viscous terms added to its model)",
    )
    for flag, key, unit in _OVERRIDES:
        g.add_argument(
            flag,
            default=None,
            metavar="X[,X...]",
            help=f"MuJoCo plant: joint {key} [{unit}], one number or one per joint "
            "(default: the robot TOML's [plant])",
        )


def plant_spec_from_args(args: argparse.Namespace) -> PlantSpec:
    """The :class:`~dq_taskspace.sim.plant.PlantSpec` of the parsed flags (errors name the
    flag as typed)."""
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
    return PlantSpec(args.plant, **values)
