"""Compiled kernels (numba) for the controller's hot loops.

Each kernel mirrors a numpy reference kept next to its caller, and the tests hold the two
equal. Kernels are loaded at first use (`kernel`): from their module built ahead of time
(aot.py) where it matches the sources, else compiled or read from numba's cache.
"""

from __future__ import annotations

import functools
import importlib
from collections.abc import Callable
from importlib import metadata
from typing import Any

import numpy as np

from skitter.errors import ConfigError

__all__ = [
    "CROSSED", "DROPPED", "FOOTFALLS_DONE", "LEFT", "LEGS_LEFT", "LEG_FLAGS", "LEG_INTS",
    "LEG_SCALARS", "LEG_VECTORS", "LIFT_UNDONE", "MODULES", "OK", "RECORD_KINDS", "ROLLED",
    "ROW_FIELDS", "TOUCH_UNDONE", "kernel",
]  # fmt: skip

# The run checks' verdicts (kernels/status.py gives them, watch.py reads them), here where
# reading them needs no numba: the numpy references run without it.
OK, LEFT, CROSSED, DROPPED, ROLLED = 0, 1, 2, 3, 4

# What kernels/footfalls.py `land_and_lift` says of a tick's touch-downs and lift-offs,
# which control/stepping.py reads: all done; nothing done (a foothold lost to a gap while
# touching down: all of it numpy's); touched down, with legs left in the air (numpy goes
# on from there); touched down where any did, but the lift-offs' search lost a foothold
# (numpy lifts them).
FOOTFALLS_DONE, TOUCH_UNDONE, LEGS_LEFT, LIFT_UNDONE = 0, 1, 2, 3

# control/legs.py LegState's arrays, stacked by kind in these rows (each field a view of its
# row), as the rigid tick's kernel takes them (kernels/tick.py): three arrays, not thirteen.
LEG_VECTORS = (
    "feet", "free_feet", "anchor_local", "hold_rel", "direction", "liftoff_offset",
    "touch_adjust", "hold_point",
)  # fmt: skip  # (L, 3) float64 each
LEG_SCALARS = ("swing_start", "stride", "search_left")  # (L,) float64
LEG_INTS = ("mode", "anchor_body", "surface", "hold_body", "missed")  # (L,) int64
LEG_FLAGS = ("hold_found", "held_by_distance")  # (L,) bool

# The fields of a run's record (recorder.py) one compiled call writes each tick
# (kernels/record.py `record_row`), in its order, here where the recorder reads them
# without numba: all of them (the appendage and trunk copies' rows of the kinematic part
# poses are display.py's to write after it). Stacked by dtype (`RECORD_KINDS`): each
# tick's row one line of each stack, each field its columns.
ROW_FIELDS = (
    "t", "body_pos", "body_quat", "kin_body_pos", "foot_pos", "kin_foot_pos", "foot_attached",
    "foot_surface", "anchor_pos", "support_pos", "momentum", "root_force", "grip_torque",
    "walking", "command", "kin_forward", "kin_q", "q", "appendage_q", "trunk_pos",
    "support_quat", "scenery_pos", "scenery_quat", "cloth_pos", "part_pos", "part_quat",
    "kin_part_pos", "kin_part_quat",
)  # fmt: skip
RECORD_KINDS = (np.float64, np.float32, np.bool_, np.int16)

# Every kernel module (each has a `warm_up`); `python -m skitter.kernels` builds them all.
MODULES = (
    "ccd",
    "posture",
    "rays",
    "paths",
    "footholds",
    "swing",
    "drive",
    "stepping",
    "tick",
    "landing",
    "footfalls",
    "display",
    "status",
    "trunk",
    "segments",
    "surfaces",
    "state",
    "record",
)


@functools.cache
def kernel(module: str, name: str) -> Callable[..., Any]:
    """The compiled function `name` of `skitter.kernels.<module>`, built (or read from
    numba's cache) and run once on the module's `warm_up` inputs for it (`name`
    "warm_up": every kernel of the module, as `python -m skitter.kernels` builds them).

    Where the kernels are built ahead of time for the present sources and machine
    (kernels/aot.py), it is that module's function: the same code, loaded without numba.

    Raises ConfigError in one line when numba is missing or cannot build it: a run stops
    rather than fall back to numpy unannounced."""
    if name != "warm_up":
        from skitter.kernels.aot import export_name, library

        built = library()
        compiled: Callable[..., Any] | None = getattr(built, export_name(module, name), None)
        if compiled is not None:
            return compiled
    try:
        numba_version = metadata.version("numba")
    except metadata.PackageNotFoundError:
        numba_version = "not installed"
    try:
        mod = importlib.import_module(f"skitter.kernels.{module}")
        mod.warm_up(name)  # that kernel alone (any other name: all of the module's)
        function: Callable[..., Any] = getattr(mod, name)
    except Exception as exc:
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(
            "numba",
            "",
            f"the compiled kernel {module}.{name} could not be built: {reason} "
            f"(numba {numba_version}, numpy {np.__version__})",
        ) from exc
    return function
