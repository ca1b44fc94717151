"""The kernels compiled ahead of time (kernels/aot.py): built by `make setup`, loaded without
numba, bit-identical to the JIT kernels in whole runs, and never loaded for other sources."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from skitter.api import load, simulate
from skitter.kernels import aot, kernel

# A rigid trunk on a bending support (grip, rays), a segmented trunk, appendages, a thread
# (nearest-support queries) and a thin slab's edge (the fold).
SCENES = ["bridge", "centipede_bridge", "ant_bridge", "thread", "table_edge"]
SECONDS = 1.5

_WITHOUT_NUMBA = """
import json, sys
sys.modules["numba"] = None  # numba cannot be imported in this process
from skitter.cli import main
run = ["run", sys.argv[1], "--seconds", "0.5", "--no-video", "--out", sys.argv[2]]
code = main(run)
compilers = ("numba", "llvmlite")
loaded = [m for m, v in sys.modules.items() if v is not None and m.split(".")[0] in compilers]
print(json.dumps(loaded))
sys.exit(code)
"""


def test_setup_built_them_for_these_sources_and_this_machine() -> None:
    """`make setup` (python -m skitter.kernels) left the module of the present fingerprint,
    and it holds every kernel a run asks for."""
    assert aot.library_path().is_file()
    built = aot.library()
    assert built is not None
    for module, name in [("tick", "rigid_tick"), ("landing", "aim"), ("trunk", "follow"),
                         ("status", "check_run"), ("ccd", "solve_local"),
                         ("footfalls", "touch_down_swings")]:  # fmt: skip
        assert hasattr(built, aot.export_name(module, name)), (module, name)


@pytest.mark.parametrize("scene", ["bridge", "centipede_bridge"])
def test_a_run_loads_no_numba(scene: str, tmp_path: Path) -> None:
    """In a process where numba cannot be imported, the compiled default runs: every kernel
    it asks for comes from the extension module, and neither numba nor llvmlite loads."""
    command = [sys.executable, "-c", _WITHOUT_NUMBA, scene, str(tmp_path / "run")]
    done = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout.strip().splitlines()[-1]) == []
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["status"] == "ok"


_RUN_JIT = """
import os, sys
os.environ["SKITTER_KERNELS_AOT"] = "0"
from skitter.api import load, simulate
simulate(load(sys.argv[1]), float(sys.argv[2]), out=sys.argv[3])
"""


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal to the bit, a NaN (a foot without an anchor) equal to a NaN."""
    return bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))


@pytest.mark.parametrize("scene", SCENES)
def test_runs_equal_the_jit_kernels_to_the_bit(scene: str, tmp_path: Path) -> None:
    """The same scene on the ahead-of-time kernels (here) and on numba's JIT ones (a
    process with SKITTER_KERNELS_AOT=0) records the same trajectory, every array to the
    bit: the same compiler on the same machine, only loaded differently."""
    assert aot.library() is not None
    here = simulate(load(scene), SECONDS).arrays
    command = [sys.executable, "-c", _RUN_JIT, scene, str(SECONDS), str(tmp_path / "jit")]
    done = subprocess.run(command, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    with np.load(tmp_path / "jit" / "trajectory.npz") as jit:
        assert sorted(jit.files) == sorted(here)
        differ = [k for k in jit.files if not _same(jit[k], here[k])]
    assert differ == []


def test_other_sources_never_load_it(tmp_path: Path) -> None:
    """The fingerprint follows every byte of the kernel sources, so a module built before
    an edit is not the edited sources' module."""
    copy = tmp_path / "kernels"
    shutil.copytree(aot.KERNELS_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    assert aot.fingerprint(copy) == aot.fingerprint()
    source = copy / "ccd.py"
    source.write_text(source.read_text() + "\n", encoding="utf-8")
    assert aot.fingerprint(copy) != aot.fingerprint()


def test_without_it_the_jit_kernels_run(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """No module for the present fingerprint (an edited source, a new machine) or
    SKITTER_KERNELS_AOT=0: kernels.kernel hands out numba's dispatchers, and runs go on."""
    from numba.core.registry import CPUDispatcher

    try:
        for where, switch in ((tmp_path, "1"), (aot.AOT_DIR, "0")):
            monkeypatch.setattr(aot, "AOT_DIR", where)
            monkeypatch.setenv(aot.AOT_ENV, switch)
            aot.library.cache_clear()
            kernel.cache_clear()
            assert aot.library() is None
            assert isinstance(kernel("tick", "rigid_tick"), CPUDispatcher)
        assert simulate(load("flat"), 0.3).status == "ok"
    finally:
        monkeypatch.undo()
        aot.library.cache_clear()
        kernel.cache_clear()
    assert aot.library() is not None
    assert not isinstance(kernel("tick", "rigid_tick"), CPUDispatcher)


def test_a_foreign_file_is_not_loaded(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """A truncated or foreign file where the module should be is passed over, not a crash."""
    monkeypatch.setattr(aot, "AOT_DIR", tmp_path)
    aot.library_path().write_bytes(b"not an extension module")
    try:
        aot.library.cache_clear()
        assert aot.library() is None
    finally:
        monkeypatch.undo()
        aot.library.cache_clear()
    assert os.environ.get(aot.AOT_ENV, "1") != "0"


def test_a_build_for_new_sources_starts_from_an_empty_jit_cache(tmp_path: Path) -> None:
    """`python -m skitter.kernels` clears numba's cached kernels when the sources changed
    (numba would keep a kernel compiled against an old callee in another module): its
    index and data files go, and nothing else in `__pycache__`."""
    from skitter.kernels.__main__ import clear_jit_cache

    cache = tmp_path / "__pycache__"
    cache.mkdir()
    for name in ("tick.rigid_tick-160.py311.nbi", "tick.rigid_tick-160.py311.1.nbc", "tick.pyc"):
        (cache / name).write_bytes(b"x")
    (cache / "aot").mkdir()
    assert clear_jit_cache(tmp_path) == 2
    assert sorted(p.name for p in cache.iterdir()) == ["aot", "tick.pyc"]
