"""The compiled modules' own entry points (private names, still reachable) never crash the
interpreter (issue 23 item 4).

Targeted: ``_sweep.mark`` with NaN/inf in ``t`` (a NaN cell index was used as an array index),
``_core.Controller`` with ``joint_nref = 2**30 - 1`` and an empty ``joint_xref`` (``4 (n + 1)``
overflowed an int), ``set_plant`` with corrupted Pinocchio model text (``pinocchio::Data``'s
constructor trusts the model, and Pinocchio's own text reader crashes on some corrupted texts:
the core takes the text sealed with its length and CRC-32, ``native.seal_model``): each the
package's InvalidInput. Then a fuzz over every function,
class and method the two modules expose (random shapes, NaN, huge sizes, wrong types), in a
subprocess so that a crash fails the test instead of ending the session; the subprocess writes
each call before making it, so a crash names the call.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from dq_taskspace.native import native_available

pytestmark = pytest.mark.skipif(not native_available(), reason="the native module is not built")

# a valid native controller's construction arguments (the protocol's keys), for the fuzz
SETUP = textwrap.dedent(
    """
    import math
    import numpy as np
    import osqp.ext_builtin
    from dq_taskspace.native.loader import load_core as _load
    from dq_taskspace.native.loader import seal_model
    from dq_taskspace.laws import make_law
    from dq_taskspace.qp.torque_qp import TorqueQP
    from dq_taskspace.trajectories.joint_route import JointPath
    from dq_taskspace.robot.model import load_robot
    from dq_taskspace.native import _sweep

    core = _load()[0]
    robot = load_robot("panda")
    MODEL = seal_model(robot.model)
    path = JointPath(robot, robot.q_home, robot.q_home + 0.2)

    def config():
        return {**TorqueQP(robot).native_config(), **make_law("dq", 10, 5).native_config(),
                **path.native_config(), "posture": 0, "observer": 0,
                "max_position_error": math.inf, "max_rotation_error": math.inf,
                "governed_posture_scale": 0.0, "governor_time_constant": 0.1}

    def controller(cfg=None):
        return core.Controller(MODEL, int(robot.frame_id), osqp.ext_builtin.__file__,
                               config() if cfg is None else cfg)
    """
)


def _run(code: str, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", SETUP + textwrap.dedent(code)],
                          capture_output=True, text=True, timeout=timeout)  # fmt: skip


def test_the_four_entry_points_refuse_with_invalid_input() -> None:
    proc = _run(
        """
        from dq_taskspace.errors import InvalidInput
        out = []
        for bad in (np.nan, np.inf, -np.inf):
            t = np.zeros((2, 3)); t[1, 0] = bad
            try:
                _sweep.mark(np.zeros(1000, np.uint8), np.tile(np.eye(3), (2, 1, 1)), t,
                            np.zeros((4, 3)), np.full(4, 0.3), np.array([100, 10, 1]))
            except InvalidInput as e:
                out.append(str(e))
        cfg = config(); cfg["joint_nref"] = 2**30 - 1; cfg["joint_xref"] = []
        try:
            controller(cfg)
        except InvalidInput as e:
            out.append(str(e))
        c = controller()
        text = MODEL.decode()
        try:
            core.Controller(b"garbage", 0, "", config())
        except InvalidInput as e:
            out.append(str(e).split(" (")[0])
        unsealed = MODEL.split(b"\\n", 1)[1].decode()
        for corrupt in (text[: len(text) // 2], text.replace(" 8 ", " 80 ", 1), "garbage",
                        unsealed):
            try:
                c.set_plant(corrupt.encode(), list(robot.tau_limit))
            except InvalidInput as e:
                out.append(str(e).split(" (")[0])
        print("|".join(out))
        """
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    got = proc.stdout.strip().split("|")
    assert got[:3] == ["mark: t has NaN or inf"] * 3
    assert got[3] == "config joint_nref: must be in [0, 2^20], got 1073741823"
    assert len(got) == 9 and all(g.startswith("model: ") for g in got[4:]), got
    assert got[6] == "model: the model text is corrupted"


def test_corrupted_model_texts_never_crash() -> None:
    """300 corruptions of the Panda's sealed model text (a digit changed, a token dropped, the
    text cut; Pinocchio's own reader crashed on the 101st of these unsealed) handed to
    set_plant: each loads or is refused (InvalidInput), never a crash."""
    proc = _run(
        """
        import random, resource
        from dq_taskspace.errors import InvalidInput
        resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))  # MemoryError, not the OOM
        rng = random.Random(7)
        c = controller()
        toks = MODEL.decode().split(" ")
        counts = {"loaded": 0, "refused": 0, "other": 0}
        for i in range(300):
            t = list(toks)
            k = rng.randrange(len(t))
            how = i % 3
            if how == 0:
                t[k] = str(rng.choice([0, 1, 2, 3, 7, 8, 9, 64, 10**6, -1]))
            elif how == 1:
                del t[k]
            else:
                t = t[:k]
            try:
                c.set_plant(" ".join(t).encode(), list(robot.tau_limit))
                counts["loaded"] += 1
            except InvalidInput:
                counts["refused"] += 1
            except (MemoryError, RuntimeError, ValueError):
                counts["other"] += 1
        print(counts["loaded"], counts["refused"], counts["other"])
        """
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    loaded, refused, other = map(int, proc.stdout.split())
    assert loaded + refused + other == 300 and refused > 100


FUZZ = """
import random, resource, sys
resource.setrlimit(resource.RLIMIT_AS, (4 << 30, 4 << 30))
rng = random.Random(int(sys.argv[1]))
log = open(sys.argv[2], "w", buffering=1)

def array():
    shape = rng.choice([(), (0,), (1,), (3,), (6,), (7,), (8,), (2, 3), (3, 3), (7, 7), (2, 3, 3),
                        (5, 8), (1000,), (1 << 16,)])
    dtype = rng.choice([np.float64, np.float32, np.int64, np.uint8, np.int32, object])
    a = np.zeros(shape, dtype=dtype) if dtype is not object else np.empty(shape, dtype=object)
    if dtype in (np.float64, np.float32) and a.size:
        a.flat[rng.randrange(a.size)] = rng.choice([np.nan, np.inf, -np.inf, 1e308, -1.0])
    return a if rng.random() < 0.8 else a.T

def scalar():
    return rng.choice([0, 1, -1, 7, 2**31, 2**62, -(2**62), 0.0, 1e-300, 1e308, np.nan, np.inf,
                       -np.inf, True, None, "x", b"y"])

def dictionary():
    cfg = config()
    for _ in range(rng.randint(1, 4)):
        k = rng.choice(list(cfg))
        cfg[k] = rng.choice([scalar(), array(), [], [np.nan] * 7, "text", {}]) \
            if rng.random() < 0.7 else cfg[k]
        if rng.random() < 0.2:
            del cfg[k]
    return rng.choice([cfg, {}, {"r": [1.0]}, {"t": np.zeros(3)}])

def arg():
    return rng.choice([scalar, array, array, dictionary, lambda: MODEL,
                       lambda: MODEL[: rng.randrange(len(MODEL))], lambda: [1.0] * 7])()

valid = controller()
targets = []
for mod in (core, _sweep):
    for name in dir(mod):
        obj = getattr(mod, name)
        if name.startswith("__") or not callable(obj):
            continue
        if isinstance(obj, type):
            targets.append((f"{mod.__name__}.{name}", obj))
            for meth in dir(obj):
                if not meth.startswith("_") and callable(getattr(valid, meth, None)):
                    targets.append((f"Controller.{meth}", getattr(valid, meth)))
        else:
            targets.append((f"{mod.__name__}.{name}", obj))
calls = 0
for i in range(int(sys.argv[3])):
    name, f = rng.choice(targets)
    args = [arg() for _ in range(rng.randint(0, 9))]
    if name == "Controller.simulate" and len(args) > 2:
        args[2] = rng.choice([-1, 0, 1, 5])  # a long run is slow, not unsafe (its logs bound it)
    log.write(f"{i} {name} {[type(a).__name__ + str(np.shape(a)) for a in args]}\\n")
    try:
        f(*args)
    except Exception:
        pass
    calls += 1
print(calls, len(targets))
"""


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fuzz_every_compiled_entry_point(seed: int, tmp_path) -> None:
    log = tmp_path / "calls.txt"
    proc = subprocess.run([sys.executable, "-c", SETUP + FUZZ, str(seed), str(log), "3000"],
                          capture_output=True, text=True, timeout=900)  # fmt: skip
    last = log.read_text().splitlines()[-1:] if log.exists() else []
    assert proc.returncode == 0, f"crashed at {last}: {proc.stderr[-2000:]}"
    calls, targets = map(int, proc.stdout.split())
    assert calls == 3000 and targets >= 14  # rigid_simulate, Controller, its 12 methods, mark
