"""`python -m skitter.kernels`: build every compiled kernel into numba's cache now (a first
run would otherwise spend about half a minute on it), and say how long that took."""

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
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
