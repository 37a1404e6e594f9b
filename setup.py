"""Build of the compiled control step ``dq_taskspace.native._core`` (issue 14).

Everything comes from the build requirements of pyproject.toml, nothing is downloaded:

- Pinocchio's headers and ``libpinocchio_default`` from the ``pin`` wheel (its ``cmeel.prefix``),
  Eigen's headers from ``cmeel-eigen``, Boost's from ``cmeel-boost`` (a dependency of ``pin``);
- OSQP's public C headers from the ``osqp`` wheel (``osqp/codegen/codegen_src/inc/public``);
  the library itself is the wheel's ``ext_builtin``, loaded at run time (``qp/osqp_api.cpp``);
- pybind11 for the module.

The sources of ``_core`` are every ``.cpp`` under ``native/src`` but ``analysis/`` (a tree that
mirrors the package, DESIGN.md §2; only ``robot/`` includes Pinocchio), compiled side by
side on two jobs; headers are included from ``native/src`` (``#include "qp/torque_qp.hpp"``).

A second module, ``dq_taskspace.native._sweep`` (``analysis/sweep.cpp``: the swept volume's voxel
marking), needs neither Pinocchio nor OSQP; it is compiled with ``-ffp-contract=off`` so that its
floating-point operations are the numpy reference's, one by one (no fused multiply-add), and
``-fno-trapping-math``, which changes no result and lets the compiler vectorise its comparisons.
``_core`` is compiled with ``-ffp-contract=off`` too: its kernels' baseline and AVX2 copies
(``native/src/common.hpp``) then give the same results bit for bit whatever CFLAGS bring.

The ``pin`` and ``osqp`` of the build must be the ones installed at run time (the same pinned
versions in ``[build-system] requires`` and ``dependencies``): the extension uses Pinocchio's C++
ABI and OSQP's struct layouts. At run time ``libpinocchio_default`` is found through the rpath
``$ORIGIN/../../cmeel.prefix/lib`` (a regular install) or as the library ``import pinocchio``
has already loaded (an editable install; the wrapper imports pinocchio first).

``DQ_TASKSPACE_NO_NATIVE=1`` skips the extension (a pure-Python install: the Python backend,
with a warning when the native one is asked for).

A build cache (:class:`CachedBuildExt`) keeps each compiled module under
``~/.cache/dq-taskspace/native/<key>/`` (``DQ_TASKSPACE_BUILD_CACHE=DIR`` elsewhere, ``=0`` off),
keyed by the SHA-256 of everything that goes into it: every source and header of
``native/src``, this file, the compile and link commands (``CFLAGS`` and the like included) and
the compiler's ``--version``, the Python ABI, and the versions of
pin, coal, osqp, mujoco, pybind11 and cmeel-eigen in the build environment. A second install of
the same sources against the same versions (``pip install .`` after ``pip install -e .``)
copies the module instead of compiling it again; anything changed is a new key, a new compile.
``build_ext --force`` and ``--dry-run`` never use it.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from setuptools import setup


def _cmeel_prefix() -> Path:
    for entry in sys.path:
        prefix = Path(entry) / "cmeel.prefix"
        if (prefix / "include" / "pinocchio").is_dir() and (prefix / "include" / "eigen3").is_dir():
            return prefix
    raise RuntimeError(
        "dq-taskspace native build: no cmeel.prefix with Pinocchio and Eigen headers on sys.path "
        "(the build requires pin and cmeel-eigen; set DQ_TASKSPACE_NO_NATIVE=1 to skip it)"
    )


def _osqp_include() -> Path:
    spec = importlib.util.find_spec("osqp")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("dq-taskspace native build: the osqp package is not installed")
    inc = Path(next(iter(spec.submodule_search_locations))) / "codegen" / "codegen_src" / "inc"
    if not (inc / "public" / "osqp.h").is_file():
        raise RuntimeError(f"dq-taskspace native build: no OSQP headers in {inc}")
    return inc


def _mujoco_include() -> Path:
    """MuJoCo's C headers from the mujoco wheel (the MuJoCo plant's types; its library is loaded
    at run time from the installed wheel, sim/mujoco_plant.cpp)."""
    spec = importlib.util.find_spec("mujoco")
    if spec is None or not spec.submodule_search_locations:
        raise RuntimeError("dq-taskspace native build: the mujoco package is not installed")
    inc = Path(next(iter(spec.submodule_search_locations))) / "include"
    if not (inc / "mujoco" / "mujoco.h").is_file():
        raise RuntimeError(f"dq-taskspace native build: no MuJoCo headers in {inc}")
    return inc


def _extensions() -> list:
    if os.environ.get("DQ_TASKSPACE_NO_NATIVE", "") not in ("", "0"):
        return []
    from pybind11.setup_helpers import ParallelCompile, Pybind11Extension

    ParallelCompile("NPY_NUM_BUILD_JOBS", default=2).install()  # two sources side by side

    prefix = _cmeel_prefix()
    osqp_inc = _osqp_include()
    src = Path("dq_taskspace") / "native" / "src"
    # every source of the tree, robot.cpp (Pinocchio: the longest) first so that it overlaps the rest
    core = sorted(
        (p for p in src.rglob("*.cpp") if p.parent.name != "analysis"),
        key=lambda p: (p.name != "robot.cpp", str(p)),
    )
    return [
        Pybind11Extension(
            "dq_taskspace.native._core",
            [str(p) for p in core],
            include_dirs=[
                str(src),
                str(src / "qp"),  # osqp_configure.h, found by osqp.h
                str(osqp_inc / "public"),
                str(_mujoco_include()),
                str(prefix / "include"),
                str(prefix / "include" / "eigen3"),
            ],
            define_macros=[
                ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None),
                ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
                ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
                ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
                ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
                # the versions built against, checked at import (dq_taskspace.native)
                ("DQ_BUILD_PIN_VERSION", f'"{importlib.metadata.version("pin")}"'),
                ("DQ_BUILD_OSQP_VERSION", f'"{importlib.metadata.version("osqp")}"'),
            ],
            library_dirs=[str(prefix / "lib")],
            libraries=["pinocchio_default", "coal", "boost_serialization", "dl"],
            runtime_library_dirs=["$ORIGIN/../../cmeel.prefix/lib"],
            # -fno-math-errno, -fno-trapping-math: the same values (no errno after sqrt, no FP
            # traps assumed), sqrt inlined and sin/cos of one angle shared; no -march (portable:
            # the AVX2 copies of the kernels are chosen at run time, native/src/common.hpp);
            # -ffp-contract=off: no FMA whatever CFLAGS bring, so that both copies give the same
            # results bit for bit
            extra_compile_args=["-O3", "-fno-math-errno", "-fno-trapping-math", "-ffp-contract=off",
                                "-Wno-deprecated-declarations"],
            cxx_std=17,
        ),
        Pybind11Extension(
            "dq_taskspace.native._sweep",
            [str(src / "analysis" / "sweep.cpp")],
            extra_compile_args=["-O3", "-ffp-contract=off", "-fno-trapping-math"],
            cxx_std=17,
        ),
    ]


_CACHE_VERSIONS = ("pin", "coal", "osqp", "mujoco", "pybind11", "cmeel-eigen")


def _cache_dir() -> Path | None:
    where = os.environ.get("DQ_TASKSPACE_BUILD_CACHE", "")
    if where in ("0", "off", "no"):
        return None
    return Path(where) if where else Path.home() / ".cache" / "dq-taskspace" / "native"


def _cache_key(ext, compiler: list[str]) -> str:
    """SHA-256 of everything the module ``ext`` is built from (module doc)."""
    h = hashlib.sha256()
    src = Path("dq_taskspace") / "native" / "src"
    # paths relative to the project (the same key from any clone), this file by its name
    files = sorted({*map(Path, ext.sources), *(p for p in src.rglob("*") if p.is_file())})
    for f in [*files, Path(__file__)]:
        name = f.name if f == Path(__file__) else f.as_posix()
        h.update(name.encode() + b"\0" + f.read_bytes() + b"\0")
    for name in _CACHE_VERSIONS:
        try:
            h.update(f"{name}={importlib.metadata.version(name)}\0".encode())
        except importlib.metadata.PackageNotFoundError:
            h.update(f"{name}=-\0".encode())
    h.update(f"{sys.version}\0{sysconfig.get_config_var('EXT_SUFFIX')}\0".encode())
    h.update(repr((ext.name, ext.extra_compile_args, ext.define_macros, ext.libraries)).encode())
    h.update(repr(compiler).encode())  # the compile and link commands, CFLAGS etc. included
    try:
        version = subprocess.run([compiler[0], "--version"], capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        version = b"unknown compiler"
    h.update(version)
    return h.hexdigest()[:32]


def _cmdclass() -> dict:
    if os.environ.get("DQ_TASKSPACE_NO_NATIVE", "") not in ("", "0"):
        return {}
    from pybind11.setup_helpers import build_ext

    class CachedBuildExt(build_ext):
        """``build_ext`` that copies a module compiled before from the same inputs (module
        doc) instead of compiling it again, and stores each module it compiles."""

        def build_extension(self, ext) -> None:
            cache = _cache_dir()
            if cache is None or self.force or self.dry_run:
                super().build_extension(ext)
                return
            target = Path(self.get_ext_fullpath(ext.name))
            key = _cache_key(ext, [*self.compiler.compiler_so, *self.compiler.linker_so])
            cached = cache / key / target.name
            if cached.is_file():
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(cached, target)
                print(f"dq-taskspace: {ext.name} from the build cache {cached}")
                return
            super().build_extension(ext)
            try:  # a cache that cannot be written is no error: the module is built
                cached.parent.mkdir(parents=True, exist_ok=True)
                tmp = cached.with_name(f".{cached.name}.{os.getpid()}")
                shutil.copyfile(target, tmp)
                os.replace(tmp, cached)
            except OSError:
                pass

    return {"build_ext": CachedBuildExt}


setup(ext_modules=_extensions(), cmdclass=_cmdclass())
