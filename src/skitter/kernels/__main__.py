"""`python -m skitter.kernels`: build every compiled kernel into numba's cache now (a first
run would otherwise spend about two minutes on it), then into the module built ahead of
time (aot_build.py: about a second off every run's start; nothing to do when it is built
for the present sources), and say how long each took."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from skitter.errors import ConfigError
from skitter.kernels import MODULES, aot, kernel


def clear_jit_cache(kernels_dir: Path = aot.KERNELS_DIR) -> int:
    """Remove numba's cached JIT kernels under `kernels_dir` (its `__pycache__` index and
    data files); returns how many files went. numba checks a cached function against its
    own source file only: after an edit to a kernel it calls from another module, its cache
    would still hold the old callee. Called where no ahead-of-time module matches the
    present sources (they changed since the last build, or none was built)."""
    gone = 0
    for cached in (*kernels_dir.glob("__pycache__/*.nbi"), *kernels_dir.glob("__pycache__/*.nbc")):
        cached.unlink(missing_ok=True)
        gone += 1
    return gone


def main() -> int:
    start = time.perf_counter()
    if not aot.library_path().is_file():
        clear_jit_cache()
    try:
        for module in MODULES:
            kernel(module, "warm_up")
    except ConfigError as exc:
        sys.stderr.write(f"skitter: error: {exc}\n")
        return 2
    print(f"skitter: compiled kernels ready ({time.perf_counter() - start:.1f} s)")
    from skitter.kernels.aot_build import build

    try:
        path, count, left_out, seconds = build(MODULES)
    except Exception as exc:  # runs still have the JIT kernels: say so, and go on
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        print(f"skitter: ahead-of-time kernels not built ({reason}); runs load the JIT ones")
        return 0
    if count < 0:
        print(f"skitter: ahead-of-time kernels ready ({path.name})")
        return 0
    kept = f"; left JIT: {', '.join(left_out)}" if left_out else ""
    print(f"skitter: ahead-of-time kernels built ({count} kernels, {seconds:.1f} s{kept})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
