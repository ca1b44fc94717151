"""Building the ahead-of-time module of the kernels (kernels/aot.py loads it): every kernel
the modules' warm-ups build, compiled by numba's AOT compiler (numba.pycc) for this CPU.

Each kernel is exported once, for the types its warm-up passes with every array in any
layout, so that a strided view of the engine's arrays is read through its strides: pycc's
wrappers do not check an array's layout, and a kernel built for contiguous arrays would
read a view wrongly.

One change to numba's C helpers, made to a copy at build time: a returned array's dtype is
unpickled from a constant in the module. numba's JIT memoises that (serialize.py
`_numba_unpickle`); its AOT helper (`_helperlib.c` under PYCC_COMPILING) unpickles anew
every time, about a microsecond for each array a kernel returns, which made the AOT
kernels 1.3-2 times slower to call than the JIT ones. The copy memoises it by the
constant's address, as the JIT does; the objects are dtypes, immutable. The text replaced
is checked: another numba is refused (the runs then keep the JIT kernels)."""

from __future__ import annotations

import importlib
import os
import shutil
import tempfile
import time
import warnings
from pathlib import Path
from typing import Any

from skitter.kernels.aot import AOT_DIR, export_name, fingerprint, library_path, module_name

__all__ = ["build"]

_AOT_UNPICKLE = """#ifdef PYCC_COMPILING
/* AOT avoid the use of `numba.core.serialize` */"""
_AOT_UNPICKLE_MEMO = """
#define SKITTER_MEMO_SIZE 256
static const char *skitter_memo_keys[SKITTER_MEMO_SIZE];
static PyObject *skitter_memo_values[SKITTER_MEMO_SIZE];
static int skitter_memo_used;"""
_AOT_UNPICKLE_CALL = """    buf = PyBytes_FromStringAndSize(data, n);
    if (buf == NULL)
        return NULL;
    obj = PyObject_CallFunctionObjArgs(loads, buf, NULL);
    Py_DECREF(buf);
    return obj;
}

#else"""
_AOT_UNPICKLE_CALL_MEMO = """    for (int i = 0; i < skitter_memo_used; i++) {
        if (skitter_memo_keys[i] == data) {
            Py_INCREF(skitter_memo_values[i]);
            return skitter_memo_values[i];
        }
    }
    buf = PyBytes_FromStringAndSize(data, n);
    if (buf == NULL)
        return NULL;
    obj = PyObject_CallFunctionObjArgs(loads, buf, NULL);
    Py_DECREF(buf);
    if (obj != NULL && skitter_memo_used < SKITTER_MEMO_SIZE) {
        Py_INCREF(obj);
        skitter_memo_keys[skitter_memo_used] = data;
        skitter_memo_values[skitter_memo_used++] = obj;
    }
    return obj;
}

#else"""


def _memoised_helpers(numba_dir: Path, into: Path) -> Path:
    """A copy of numba's pycc module mixin whose helpers memoise the AOT unpickle: `into`
    gets `_helperlib.c` (changed) and `pycc/modulemixin.c` (which includes it by
    `../_helperlib.c`); the path of the mixin copy."""
    helpers = (numba_dir / "_helperlib.c").read_text(encoding="utf-8")
    for text in (_AOT_UNPICKLE, _AOT_UNPICKLE_CALL):
        if helpers.count(text) != 1:
            raise RuntimeError("numba's _helperlib.c is not the one skitter memoises")
    helpers = helpers.replace(_AOT_UNPICKLE, _AOT_UNPICKLE + _AOT_UNPICKLE_MEMO)
    helpers = helpers.replace(_AOT_UNPICKLE_CALL, _AOT_UNPICKLE_CALL_MEMO)
    (into / "pycc").mkdir(parents=True)
    (into / "_helperlib.c").write_text(helpers, encoding="utf-8")
    mixin = into / "pycc" / "modulemixin.c"
    shutil.copyfile(numba_dir / "pycc" / "modulemixin.c", mixin)
    return mixin


def _compiler(name: str, output_dir: Path, helpers_dir: Path) -> Any:
    """numba's CC for the module `name`, its mixin taken from the memoising copy."""
    import numba
    from numba.pycc import CC

    numba_dir = Path(numba.__file__).parent
    mixin = _memoised_helpers(numba_dir, helpers_dir)

    class MemoisingCC(CC):
        def _get_mixin_sources(self) -> list[str]:
            # Normalised: the compiler writes each object under the build folder by its
            # source's path, which must not climb out of a folder not yet made.
            return [
                str(mixin) if Path(source).name == mixin.name else os.path.normpath(source)
                for source in super()._get_mixin_sources()
            ]

        def _compile_mixins(self, build_dir: str) -> list[str]:
            # The copy's includes of numba's other files resolve against numba's folders.
            include_dirs = [*self._toolchain.get_python_include_dirs(),
                            str(numba_dir / "pycc"), str(numba_dir)]  # fmt: skip
            objects: list[str] = self._toolchain.compile_objects(
                self._get_mixin_sources(), build_dir, include_dirs=include_dirs,
                macros=self._get_mixin_defines(), extra_cflags=self._get_extra_cflags(),
            )  # fmt: skip
            return objects

    compiler = MemoisingCC(name)
    compiler.output_dir = str(output_dir)
    compiler.target_cpu = "host"  # as numba's JIT: this machine's instruction set
    compiler.verbose = False
    return compiler


def _any_layout(numba_type: Any) -> Any:
    """`numba_type` with every array in it taken in any layout, writable, and no literal."""
    from numba.core import types

    numba_type = types.unliteral(numba_type)
    if isinstance(numba_type, types.Array):
        return numba_type.copy(layout="A", readonly=False)
    if isinstance(numba_type, types.UniTuple):
        return types.UniTuple(_any_layout(numba_type.dtype), numba_type.count)
    if isinstance(numba_type, types.Tuple):
        return types.Tuple([_any_layout(t) for t in numba_type.types])
    return numba_type


def _one_signature(signatures: list[tuple[Any, ...]]) -> tuple[Any, ...] | None:
    """The arguments' types that take every call of `signatures`: theirs with arrays in any
    layout, if that makes them one; None where they still differ (an int where another call
    passed a float, say)."""
    relaxed = {tuple(_any_layout(t) for t in sig) for sig in signatures}
    return relaxed.pop() if len(relaxed) == 1 else None


def _exports(modules: tuple[str, ...]) -> tuple[dict[str, Any], list[str]]:
    """{export name: (python function, its arguments' types)} of every kernel that
    `modules`' warm-ups build, each for any layout of its arrays, and the kernels left out (those
    whose calls' types do not unify: they stay JIT)."""
    from numba.core.registry import CPUDispatcher

    exports: dict[str, Any] = {}
    left_out: list[str] = []
    for module in modules:
        mod = importlib.import_module(f"skitter.kernels.{module}")
        mod.warm_up(None)
        for name in getattr(mod, "__all__", ()):
            dispatcher = getattr(mod, name)
            if not isinstance(dispatcher, CPUDispatcher) or not dispatcher.signatures:
                continue
            args = _one_signature(dispatcher.signatures)
            if args is None:
                left_out.append(f"{module}.{name}")
                continue
            # The arguments alone: pycc infers the return type, as the JIT does.
            exports[export_name(module, name)] = (dispatcher.py_func, args)
    return exports, left_out


def build(modules: tuple[str, ...]) -> tuple[Path, int, list[str], float]:
    """Compile the kernels of `modules` into the extension module of the present
    fingerprint, unless it is built already: (its path, kernels in it or -1 if it was
    there, kernels left out, seconds taken). Written into a temporary folder and moved into
    place whole; the modules of other fingerprints are removed. Raises what the compiler
    raises."""
    start = time.perf_counter()
    key = fingerprint()
    path = library_path(key)
    if path.is_file():
        return path, -1, [], 0.0
    exports, left_out = _exports(modules)
    AOT_DIR.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=AOT_DIR, prefix=".build-") as tmp:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # pycc's pending deprecation; numba is pinned
            compiler = _compiler(module_name(key), Path(tmp), Path(tmp) / "helpers")
            for name, (function, signature) in exports.items():
                compiler.export(name, signature)(function)
            compiler.compile()
        os.replace(Path(tmp) / path.name, path)
    for other in AOT_DIR.glob("skitter_kernels_*"):
        if other != path:
            other.unlink(missing_ok=True)
    return path, len(exports), left_out, time.perf_counter() - start
