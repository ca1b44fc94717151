"""The rigid tick's constants in one flat array, and its views of that array.

kernels/tick.py `rigid_tick` and `walk_tick` take their constants (the gait clock's, the
swing's and the posture's numbers, the chains, the gains, the parts kept off the support,
the foothold search's) as this one array, where they took eighteen arrays and fifteen
numbers: a compiled call unpacks each array it is handed, about 0.1 µs each, several
times that after the engine's steps have filled the caches.

`constant_views` is written once for both sides: control/rigid_tick.py fills the views in
numpy, and the kernel, compiled from this same function, reads them. No numba here: a run
that loads the kernels built ahead of time (aot.py) imports this module.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import as_strided

__all__ = ["FLOATS", "constant_views", "constants_size"]

# The numbers first, in this order (the kernel reads them by position).
FLOATS = (
    "span", "step_height", "search_depth", "slack", "clearance", "body_height", "factor",
    "tolerance", "joint_limit", "dt", "force_limit", "clear_above", "clear_reach", "duty",
    "max_stride",
)  # fmt: skip
_N = 15  # len(FLOATS), a plain int for the compiled views


def constants_size(legs: int, joints: int, samples: int, fan: int) -> int:
    """The flat array's length for `legs` legs of `joints` joints, `samples` points of
    the parts kept off the support and a fan of `fan` rays."""
    L, J, S, K = legs, joints, samples, fan
    return _N + 3 * L + L + 3 * L + 9 * L + 3 * L * J + 4 * L * J + 9 + 4 * S + 3 * L + 2 * K


def constant_views(
    c: np.ndarray, legs: int, joints: int, samples: int, fan: int
) -> tuple[np.ndarray, ...]:
    """Views of the flat array `c` (float64, contiguous): the numbers (`FLOATS`), the
    nominal footholds (L, 3), the posture's forward weights (L,), the chains' attachments
    (L, 3), frames (L, 3, 3), axes (L, J, 3), lengths, lower and upper limits (L, J each),
    the joints' integral ratios (L, J), the body force's gains (3,), the world's up (3,),
    the weight's feedforward (3,), the parts' points (S, 3) and their keep flags (S,), the
    legs' phase offsets in the gait (L,), sides (L,) and reaches (L,), and the foothold
    search's fan of rays, (cos, sin) of each tilt (K, 2)."""
    L, J, S, K = legs, joints, samples, fan
    floats = c[0:_N]
    o = _N
    footholds = as_strided(c[o : o + 3 * L], shape=(L, 3), strides=(24, 8))
    o += 3 * L
    forward_weights = c[o : o + L]
    o += L
    attach = as_strided(c[o : o + 3 * L], shape=(L, 3), strides=(24, 8))
    o += 3 * L
    frame = as_strided(c[o : o + 9 * L], shape=(L, 3, 3), strides=(72, 24, 8))
    o += 9 * L
    axes = as_strided(c[o : o + 3 * L * J], shape=(L, J, 3), strides=(24 * J, 24, 8))
    o += 3 * L * J
    lengths = as_strided(c[o : o + L * J], shape=(L, J), strides=(8 * J, 8))
    o += L * J
    lo = as_strided(c[o : o + L * J], shape=(L, J), strides=(8 * J, 8))
    o += L * J
    hi = as_strided(c[o : o + L * J], shape=(L, J), strides=(8 * J, 8))
    o += L * J
    i_ratio = as_strided(c[o : o + L * J], shape=(L, J), strides=(8 * J, 8))
    o += L * J
    gains = c[o : o + 3]
    world_up = c[o + 3 : o + 6]
    feedforward = c[o + 6 : o + 9]
    o += 9
    clear_samples = as_strided(c[o : o + 3 * S], shape=(S, 3), strides=(24, 8))
    o += 3 * S
    clear_keep = c[o : o + S]
    o += S
    offsets = c[o : o + L]
    side = c[o + L : o + 2 * L]
    reach = c[o + 2 * L : o + 3 * L]
    o += 3 * L
    fan_cos_sin = as_strided(c[o : o + 2 * K], shape=(K, 2), strides=(16, 8))
    return (
        floats, footholds, forward_weights, attach, frame, axes, lengths, lo, hi, i_ratio,
        gains, world_up, feedforward, clear_samples, clear_keep, offsets, side, reach,
        fan_cos_sin,
    )  # fmt: skip
