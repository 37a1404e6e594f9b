"""``dq-taskspace track``: simulate the arm tracking a task-space reference in closed loop.

Prints a short summary table (on stderr when ``--json -`` takes stdout), writes the JSON of
:func:`dq_taskspace.jobs.track.track_json` with ``--json``, and plots, ``run.npz`` and the
Meshcat ``scene.html`` into ``--out``.
"""

from __future__ import annotations

import argparse
import warnings
from typing import Any

from dq_taskspace.cli._common import (
    add_backend_flag,
    add_force_flag,
    add_json_flag,
    add_self_collision_flag,
    check_writable,
    flag_errors,
    parse_floats,
    parse_gain,
    parse_pose,
    positive,
)
from dq_taskspace.cli._outputs import add_view_flags, live_view, print_warnings, report
from dq_taskspace.cli._plant import add_plant_flags, plant_spec_from_args

__all__ = [
    "add_parser",
    "add_track_flags",
    "add_view_flags",
    "print_warnings",
    "run",
    "spec_from_args",
]


def add_track_flags(p: argparse.ArgumentParser, *, trajectory: str = "circle",
                    out: str | None = None) -> None:  # fmt: skip
    """The flags shared by ``track`` and ``demo``."""
    from dq_taskspace.laws import ARM_LAWS
    from dq_taskspace.trajectories.trajectory import KINDS

    p.add_argument("--robot", default="panda", help="robot name in robots/ or a TOML path")
    p.add_argument("--law", default="dq", choices=ARM_LAWS, help="task-space law (default dq)")
    p.add_argument("--trajectory", default=trajectory, choices=KINDS,
                   help=f"reference kind (default {trajectory})")  # fmt: skip
    p.add_argument(
        "--target",
        default=None,
        metavar="x,y,z,qw,qx,qy,qz",
        help="target pose for --trajectory pose (base frame, scalar-first)",
    )
    p.add_argument("--radius", type=positive("--radius"), default=0.1, help="m (default 0.1)")
    p.add_argument("--period", type=positive("--period"), default=5.0, help="s (default 5)")
    p.add_argument(
        "--tilt",
        type=positive("--tilt", allow_zero=True),
        default=0.3,
        help="orientation oscillation amplitude, rad (default 0.3)",
    )
    p.add_argument(
        "--ramp",
        type=positive("--ramp", allow_zero=True),
        default=1.0,
        help="ramp-in time of the reference, s (0 = step; default 1)",
    )
    p.add_argument(
        "--velocity",
        default="0.02,0,0",
        metavar="vx,vy,vz",
        help="base-frame velocity of --trajectory line, m/s (default 0.02,0,0)",
    )
    p.add_argument(
        "--duration",
        type=positive("--duration"),
        default=10.0,
        help="simulated time, s (default 10)",
    )
    p.add_argument(
        "--dt",
        type=positive("--dt"),
        default=1e-3,
        help="simulation step = control period, s (default 0.001)",
    )
    p.add_argument("--kp", default=None, help="one gain or six (paper order: rot x3, trans x3)")
    p.add_argument("--kd", default=None, help="one gain or six (paper order)")
    p.add_argument("--q0", default=None, help="initial joint positions, comma-separated rad")
    p.add_argument(
        "--solver",
        default="osqp",
        help="QP solver: osqp (native) or a qpsolvers backend (daqp, quadprog, ...)",
    )
    add_backend_flag(p)
    p.add_argument("--seed", type=int, default=0, help="seed of the measurement noise")
    p.add_argument(
        "--log-every",
        type=int,
        default=1,
        metavar="K",
        help="log one row every K simulation steps (default 1; for long runs)",
    )
    p.add_argument(
        "--out",
        default=out,
        metavar="DIR",
        help="write metrics.json, plots, run.npz and scene.html here",
    )
    add_force_flag(p)
    p.add_argument("--no-plots", action="store_true", help="do not write PNG plots")
    p.add_argument("--no-scene", action="store_true", help="do not write scene.html")
    p.add_argument("--quiet", action="store_true", help="no summary table")
    p.add_argument(
        "--no-governor",
        action="store_true",
        help="let the law see the raw error of a far target (default: a reference "
        "governor caps it at 0.1 m / 0.5 rad along the screw toward the target)",
    )
    p.add_argument(
        "--route",
        default="auto",
        choices=("auto", "screw", "joint"),
        help="route to a --trajectory pose target: the straight screw, a joint-space route "
        "(IK + time-scaled joint path), or auto (default): the screw when it is clear of the "
        "joint limits, the joint route when it is not",
    )
    p.add_argument(
        "--no-observer",
        action="store_true",
        help="no disturbance observer (default: the generalized-momentum observer's estimate "
        "of the model error enters the QP's dynamics; gain in the robot TOML's [observer])",
    )
    add_self_collision_flag(p)
    add_json_flag(p)
    add_plant_flags(p)
    g = p.add_argument_group("faults (off by default)")
    g.add_argument(
        "--noise-q",
        type=positive("--noise-q", allow_zero=True),
        default=0.0,
        help="Gaussian measurement noise std on q, rad",
    )
    g.add_argument(
        "--noise-v",
        type=positive("--noise-v", allow_zero=True),
        default=0.0,
        help="Gaussian measurement noise std on v, rad/s",
    )
    g.add_argument(
        "--mass-error",
        type=positive("--mass-error"),
        default=1.0,
        help="controller-side scale of the link masses, in [0.1, 10] (e.g. 0.8, 1.2)",
    )
    g.add_argument(
        "--payload",
        type=positive("--payload", allow_zero=True),
        default=0.0,
        help="kg at the end effector, unknown to the controller",
    )
    g.add_argument("--delay", type=int, default=0, help="measurement delay, control steps")
    add_view_flags(p)
    g.add_argument("--torque-scale", type=positive("--torque-scale"), default=1.0,
                   help="scale of the torque limits, (0, 1]")  # fmt: skip


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "track",
        help="simulate the arm tracking a task-space reference",
        description="Simulate the arm tracking a task-space reference in closed loop "
        "(law -> torque QP -> Pinocchio forward dynamics) and print its figures.",
    )
    add_track_flags(p)
    p.set_defaults(func=run)
    return p


def spec_from_args(args: argparse.Namespace):
    """A :class:`~dq_taskspace.jobs.track.TrackSpec` from parsed flags (the spec validates
    them; its errors name the flag)."""
    from dq_taskspace.errors import InvalidInput
    from dq_taskspace.jobs.track import TrackSpec

    target = None if args.target is None else parse_pose(args.target, flag="--target")
    if target is not None and args.trajectory != "pose":
        raise InvalidInput(
            f"--target: only used with --trajectory pose (got --trajectory {args.trajectory})",
            name="--target",
            value=args.target,
        )
    kp = None if args.kp is None else tuple(parse_gain(args.kp, flag="--kp").tolist())
    kd = None if args.kd is None else tuple(parse_gain(args.kd, flag="--kd").tolist())
    velocity = tuple(float(v) for v in parse_floats(args.velocity, flag="--velocity", count=3))
    q0 = None if args.q0 is None else tuple(parse_floats(args.q0, flag="--q0").tolist())
    plant = plant_spec_from_args(args)
    with flag_errors():
        return TrackSpec(
            robot=args.robot,
            law=args.law,
            trajectory=args.trajectory,
            target=None if target is None else tuple(float(v) for v in target),
            radius=args.radius,
            period=args.period,
            tilt=args.tilt,
            ramp=args.ramp,
            velocity=velocity,
            duration=args.duration,
            dt=args.dt,
            kp=kp,
            kd=kd,
            q0=q0,
            solver=args.solver,
            seed=args.seed,
            noise_q=args.noise_q,
            noise_v=args.noise_v,
            mass_error=args.mass_error,
            payload=args.payload,
            delay=args.delay,
            torque_scale=args.torque_scale,
            governor=not args.no_governor,
            observer=not args.no_observer,
            self_collision=not args.no_self_collision,
            route=args.route,
            log_every=args.log_every,
            backend=args.backend,
            plant=plant,
            friction_compensation=args.friction_compensation,
            torque_rate=args.torque_rate is not False,
        )


def execute(args: argparse.Namespace) -> int:
    """Run, print, write: shared by ``track`` and ``demo``."""
    from dq_taskspace.jobs.track import (
        OUTPUT_NAMES,
        FallbackWarning,
        WorkspaceWarning,
        run_track,
        summary_table,
        track_json,
        write_outputs,
    )

    spec = spec_from_args(args)
    check_writable(out_dir=args.out, json_path=args.json, names=OUTPUT_NAMES,
                   source=args.command, force=args.force, video=args.video)  # fmt: skip
    from dq_taskspace.robot.model import load_robot

    robot = load_robot(spec.robot)
    with live_view(robot, getattr(args, "view", False)) as viewer:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", WorkspaceWarning)
            warnings.simplefilter("always", FallbackWarning)
            with flag_errors(vars(args)):  # "q0: ...", "torque_scale: ..." found at the run
                result = run_track(spec, robot=robot, viewer=viewer)
        print_warnings(args.command, caught, result.notes)
        out, plots, scene = args.out, not args.no_plots, not args.no_scene
        write = (lambda: write_outputs(result, out, plots=plots, scene=scene, source=args.command,
                                       force=args.force)) if out else None  # fmt: skip
        report(args, summary_table(result), write, track_json(result), viewer,
               video=(robot, result.log))  # fmt: skip
    return 1 if result.fell_back or result.touched else 0


def run(args: argparse.Namespace) -> int:
    return execute(args)
