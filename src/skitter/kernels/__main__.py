"""`python -m skitter.kernels`: build every compiled kernel into numba's cache now (a first
run would otherwise spend about two minutes on it), then into the module built ahead of
time (aot_build.py: about a second off every run's start; nothing to do when it is built
for the present sources), and say how long each took."""

from __future__ import annotations

import sys
import time

from skitter.errors import ConfigError
from skitter.kernels import MODULES, kernel


def main() -> int:
    start = time.perf_counter()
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
