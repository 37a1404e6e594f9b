"""Shared fixtures: the shipped robots, each loaded once per test session.

- ``panda``: the Panda (``robots/panda.toml``).
- ``robot``: parametrised over every shipped robot (``available_robots()``); a test taking it
  runs once per robot, with ids such as ``[ur5]``.
- ``shipped_robot``: ``shipped_robot(name) -> Robot`` for tests that pick robots by name.

A :class:`~dq_taskspace.robot.model.Robot` keeps Pinocchio work buffers but no state between
calls (``Robot.state`` fills them afresh), so one instance serves every test; a test that
needs a changed model builds one with :meth:`Robot.variant`, which never modifies the shared
robot.
"""

from __future__ import annotations

import os
import signal
import warnings
from collections.abc import Callable

import pytest
from hypothesis import settings

from dq_taskspace.robot.model import Robot, available_robots, load_robot

# CI (``.ci/run`` sets HYPOTHESIS_PROFILE=ci) draws the same examples on every run, so a red CI
# is reproducible; a local run draws new ones each time (and keeps failures in .hypothesis/).
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))

SHIPPED_ROBOTS = tuple(available_robots())


@pytest.fixture(scope="session")
def shipped_robot() -> Callable[[str], Robot]:
    """``get(name)``: the shipped robot ``name``, loaded on first use, then the same object."""
    loaded: dict[str, Robot] = {}

    def get(name: str) -> Robot:
        if name not in loaded:
            loaded[name] = load_robot(name)
        return loaded[name]

    return get


@pytest.fixture(scope="session")
def panda(shipped_robot) -> Robot:
    """The Panda, loaded once per session."""
    return shipped_robot("panda")


@pytest.fixture(scope="session", params=SHIPPED_ROBOTS)
def robot(request, shipped_robot) -> Robot:
    """Each shipped robot in turn (a parametrised fixture)."""
    return shipped_robot(request.param)


# -- test hygiene --------------------------------------------------------------------------------

_HELD_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP")
                      if hasattr(signal, n))  # fmt: skip


@pytest.fixture(autouse=True)
def _signal_handlers_restored(request):
    """A test that leaves a signal handler changed in the test process (SIGINT ignored, say)
    would change every child process started after it: a child inherits an ignored SIGINT, and
    Python keeps it ignored, so a later test's Ctrl-C to its child would be lost. Each test's
    handlers are put back as they were, and a change is a warning in the run's summary."""
    before = {sig: signal.getsignal(sig) for sig in _HELD_SIGNALS}
    yield
    for sig, handler in before.items():
        if signal.getsignal(sig) is not handler and handler is not None:
            signal.signal(sig, handler)
            warnings.warn(f"{request.node.nodeid} left the {signal.Signals(sig).name} handler "
                          "changed (restored)", stacklevel=1)  # fmt: skip


def pytest_collection_modifyitems(items) -> None:
    """The longest test (a wheel built and installed into an empty venv) first, so that on
    ``-n 2`` it overlaps the rest of the suite instead of running alone at its end."""
    items.sort(key=lambda item: 0 if item.nodeid.startswith("tests/test_install.py") else 1)
