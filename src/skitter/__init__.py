"""skitter: physics-based arthropod locomotion on supports that move under the creature.

The Python API (`skitter.api`): `load` a scene, `simulate` it, get a `Result`. Its names are
imported on first use, so that `import skitter` (and the command line's start-up) does not
pay for the engine and the controller before they are needed.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"
__all__ = ["ConfigError", "Result", "Run", "__version__", "load", "simulate"]

if TYPE_CHECKING:
    from skitter.api import Result, Run, load, simulate
    from skitter.errors import ConfigError

_LAZY = {
    "load": "skitter.api",
    "simulate": "skitter.api",
    "Run": "skitter.api",
    "Result": "skitter.api",
    "ConfigError": "skitter.errors",
}


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module 'skitter' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(_LAZY[name]), name)
