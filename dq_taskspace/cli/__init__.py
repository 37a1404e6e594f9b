"""The ``dq-taskspace`` command.

Each subcommand lives in its own module of this package and exposes two functions::

    def add_parser(subparsers) -> argparse.ArgumentParser   # registers its flags
    def run(args: argparse.Namespace) -> int                 # does the work, returns exit status

Contract (DESIGN.md §6): every subcommand has ``--help``; bad input gives one line on stderr
that names the bad value and exit status 2, never a traceback; ``--json PATH`` (``-`` for
stdout) writes the figures as JSON.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from collections.abc import Sequence

from dq_taskspace.errors import DQTaskspaceError

__all__ = ["main"]

#: Subcommand name -> module (relative to this package). Imported lazily so that
#: ``dq-taskspace --help`` and light subcommands do not pay for the heavy ones.
SUBCOMMANDS: dict[str, str] = {
    "demo": ".demo",
    "track": ".track",
    "rigid": ".rigid",
    "paper": ".paper",
    "compare": ".compare",
    "bench": ".bench",
    "view": ".view",
    "soak": ".soak",
    "run": ".run",
    "robot": ".robot",
}


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line on stderr and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


def _available() -> dict[str, object]:
    modules = {}
    for name, mod in SUBCOMMANDS.items():
        try:
            modules[name] = importlib.import_module(mod, __name__)
        except ModuleNotFoundError as exc:  # a subcommand not written yet
            if exc.name and exc.name.startswith(__name__):
                continue
            raise
    return modules


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, one sub-parser per available subcommand."""
    parser = _Parser(
        prog="dq-taskspace",
        description="Dual-quaternion task-space torque control for robot arms (Pinocchio + OSQP).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for mod in _available().values():
        mod.add_parser(sub)  # type: ignore[attr-defined]
    return parser


_NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d)")


def _attach_negative_values(argv: list[str]) -> list[str]:
    """``--x0 -0.66,0.09,...`` -> ``--x0=-0.66,0.09,...``: argparse takes a value that starts
    with '-' for an option unless it is a single number, which a comma-separated list is not."""
    out: list[str] = []
    for tok in argv:
        prev = out[-1] if out else ""
        if prev.startswith("--") and "=" not in prev and _NEGATIVE_VALUE.match(tok):
            out[-1] = f"{prev}={tok}"
        else:
            out.append(tok)
    return out


def _interruption(exc: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C or terminating signal (:class:`KeyboardInterrupt`) that ``exc`` was raised
    while handling, if any: a library's clean-up can fail as an interrupt unwinds through it
    (``zipfile``'s close raises ``ValueError`` over it when the interrupt lands inside a
    member's write; :meth:`~dq_taskspace.report.outputs.OutputDir.save_npz` holds signals back
    for that reason), and the interrupt, not that error, is what ended the run."""
    seen: set[int] = set()
    ctx = exc.__context__
    while ctx is not None and id(ctx) not in seen:
        if isinstance(ctx, KeyboardInterrupt):
            return ctx
        seen.add(id(ctx))
        ctx = ctx.__context__
    return None


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``dq-taskspace`` console script.

    Exit status: 0 done, 1 the run's own checks failed (see each subcommand) or its cluster
    went away (:class:`~dq_taskspace.errors.ClusterLost`), 2 bad input or an
    output that cannot be written, 130 Ctrl-C, 128 + N stopped by signal N (SIGTERM 143, SIGHUP
    129). SIGTERM and SIGHUP unwind like Ctrl-C: servers and worker processes are stopped, and
    no partial output is left (:mod:`dq_taskspace._process`)."""
    from dq_taskspace._checks import printable
    from dq_taskspace._process import Terminated, terminate_on_signals

    parser = build_parser()
    argv = _attach_negative_values(list(sys.argv[1:] if argv is None else argv))
    args = parser.parse_args(argv)
    args.argv = argv  # for subcommands that re-run themselves (bench)
    try:
        try:
            with terminate_on_signals():  # a signal unwinds through the except clauses below
                return int(args.func(args) or 0)
        except Exception as exc:
            stop = _interruption(exc)
            if stop is None:
                raise
            raise stop from None  # a clean-up that failed as the interrupt unwound (below)
    except DQTaskspaceError as exc:
        sys.stderr.write(f"dq-taskspace {args.command}: error: {printable(exc)}\n")
        return int(getattr(exc, "exit_status", 2))
    except OSError as exc:  # e.g. an output that cannot be written
        where = f" {printable(repr(exc.filename))}" if getattr(exc, "filename", None) else ""
        sys.stderr.write(f"dq-taskspace {args.command}: error: cannot write{where}: "
                         f"{exc.strerror or exc}\n")  # fmt: skip
        return 2
    except Terminated as exc:
        sys.stderr.write(f"dq-taskspace {args.command}: terminated ({exc})\n")
        return 128 + exc.signum
    except KeyboardInterrupt:
        sys.stderr.write("dq-taskspace: interrupted\n")
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
