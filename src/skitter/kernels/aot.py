"""The kernels compiled ahead of time: one extension module holding every kernel, built by
`python -m skitter.kernels` (make setup; kernels/aot_build.py) with numba's AOT compiler
(numba.pycc), and loaded by `kernels.kernel` in place of numba's just-in-time dispatchers.

Why: loading the JIT kernels from numba's cache costs a process about a second (importing
numba 0.4 s, its compiler's set-up 0.3 s, a dozen cached libraries 0.5 s). Every `skitter
run`, and every sweep before its first run, waits for it. The extension loads in under a
millisecond and needs no numba at all.

What it holds is the same machine code: each kernel compiled by the same numba, for this
machine's CPU, from the signatures its module's `warm_up` builds, with every array taken in
any layout. The tests hold its runs bit-identical to the JIT kernels', and it is called
faster (aot_build.py says why).

It is keyed by a fingerprint of what the code depends on: the kernel modules' sources, the
numba, llvmlite and numpy versions, the Python version and the CPU's instruction set. A
module whose fingerprint is not the present one is never loaded (a run uses the JIT kernels
until setup builds it again). SKITTER_KERNELS_AOT=0 turns it off (to compare the two)."""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
import platform
import sys
import sysconfig
from importlib import metadata
from pathlib import Path
from types import ModuleType

__all__ = ["AOT_ENV", "export_name", "fingerprint", "library", "library_path", "module_name"]

AOT_ENV = "SKITTER_KERNELS_AOT"  # "0": load the JIT kernels even where the module is built
KERNELS_DIR = Path(__file__).resolve().parent
# Beside numba's own cache of these kernels (__pycache__): a place a fresh clone can write.
AOT_DIR = KERNELS_DIR / "__pycache__" / "aot"
_DEPENDENCIES = ("numba", "llvmlite", "numpy")


def export_name(module: str, name: str) -> str:
    """The kernel `module.name`'s name in the extension module."""
    return f"{module}__{name}"


def _cpu_flags() -> str:
    """The CPU's instruction-set flags: the module is compiled for this CPU (as the JIT)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("flags"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def fingerprint(kernels_dir: Path = KERNELS_DIR) -> str:
    """What the compiled code depends on, hashed: the kernel sources under `kernels_dir`,
    the compiler's and numpy's versions, Python's version and the CPU."""
    digest = hashlib.sha256()
    for source in sorted(kernels_dir.glob("*.py")):
        digest.update(source.name.encode() + b"\0" + source.read_bytes() + b"\0")
    for package in _DEPENDENCIES:
        try:
            version = metadata.version(package)
        except metadata.PackageNotFoundError:
            version = "none"
        digest.update(f"{package}={version}\0".encode())
    digest.update(f"{sys.version}\0{platform.machine()}\0{_cpu_flags()}".encode())
    return digest.hexdigest()[:16]


def module_name(key: str) -> str:
    """The extension module's name for fingerprint `key` (its file and its init function)."""
    return f"skitter_kernels_{key}"


def library_path(key: str | None = None) -> Path:
    """Where the extension module of fingerprint `key` (default: the present one) lives."""
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    return AOT_DIR / f"{module_name(key or fingerprint())}{suffix}"


@functools.cache
def library() -> ModuleType | None:
    """The extension module built for the present fingerprint, or None (not built, built for
    other sources or another machine, unloadable, or turned off by SKITTER_KERNELS_AOT=0):
    the JIT kernels are used then."""
    if os.environ.get(AOT_ENV, "1") == "0":
        return None
    key = fingerprint()
    path = library_path(key)
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location(module_name(key), path)
    if spec is None or spec.loader is None:
        return None
    try:
        module = importlib.util.module_from_spec(spec)  # the extension is loaded here
        spec.loader.exec_module(module)
    except ImportError:  # a truncated or foreign file: the JIT kernels are as good
        return None
    return module
