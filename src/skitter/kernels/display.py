"""The kinematic copy's leg segments, compiled: where each segment starts and how it turns
(`KinematicDisplay._pose`), posed every tick for the recording that export reads.

The numpy reference is `KinematicDisplay._pose` with the kernels off, which this mirrors:
the chain's points taken into the world by each leg's base, and each capsule's shortest
turn from +x onto its segment. Only rounding differs (numpy's product with the base frame
is BLAS's); the copy is only seen, so nothing physical depends on it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["leg_segments", "warm_up"]


@njit(cache=True, nogil=True)
def leg_segments(
    base_pos: np.ndarray, base_rot: np.ndarray, chain: np.ndarray, lengths: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Each leg segment's world start (L, J, 3) and its w-first turn from +x onto the
    segment (L, J, 4), from the legs' bases (L, 3), (L, 3, 3) and their chain's points in
    the leg frames (L, J+1, 3); a padding link (length 0) keeps the turn along +x."""
    L, J1, _ = chain.shape
    J = J1 - 1
    points = np.empty((L, J1, 3))
    for leg in range(L):
        for k in range(J1):
            for i in range(3):
                points[leg, k, i] = base_pos[leg, i] + (
                    chain[leg, k, 0] * base_rot[leg, i, 0]
                    + chain[leg, k, 1] * base_rot[leg, i, 1]
                    + chain[leg, k, 2] * base_rot[leg, i, 2]
                )
    starts = np.empty((L, J, 3))
    quats = np.empty((L, J, 4))
    for leg in range(L):
        for k in range(J):
            starts[leg, k] = points[leg, k]
            d0, d1, d2 = 1.0, 0.0, 0.0
            if lengths[leg, k] > 0.0:
                d0 = (points[leg, k + 1, 0] - points[leg, k, 0]) / lengths[leg, k]
                d1 = (points[leg, k + 1, 1] - points[leg, k, 1]) / lengths[leg, k]
                d2 = (points[leg, k + 1, 2] - points[leg, k, 2]) / lengths[leg, k]
            # q = (1 + dx, 0, -dz, dy) / sqrt(2 + 2 dx); straight back along -x: about z.
            w = 1.0 + d0
            scale = math.sqrt(max(2.0 * w, 1e-18))
            q0, q2, q3 = w / scale, -d2 / scale, d1 / scale
            if q0 < 1e-9:
                quats[leg, k, 0], quats[leg, k, 1] = 0.0, 0.0
                quats[leg, k, 2], quats[leg, k, 3] = 0.0, 1.0
            else:
                quats[leg, k, 0], quats[leg, k, 1] = q0, 0.0
                quats[leg, k, 2], quats[leg, k, 3] = q2, q3
    return starts, quats


def warm_up() -> None:
    """Build it for the argument types every call passes: one one-link leg."""
    leg_segments(np.zeros((1, 3)), np.eye(3)[None], np.zeros((1, 2, 3)), np.ones((1, 1)))
