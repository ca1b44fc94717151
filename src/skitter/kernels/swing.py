"""Feet in the air kept out of solids, compiled: `Swings.clear_moves` in one call, its two
segment queries against the supports' geometry (kernels/paths.py).

The numpy reference is `Swings.clear_moves` with the kernels off, which this mirrors
operation for operation; the tests hold the two equal to the bit.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from skitter.kernels.paths import first_entry
from skitter.kernels.rays import Tables, example_tables

__all__ = ["clear_moves", "warm_up"]


@njit(cache=True, nogil=True)
def clear_moves(
    starts: np.ndarray, targets: np.ndarray, slack: float, clearance: float, tables: Tables
) -> tuple[np.ndarray, np.ndarray]:
    """Each foot's move from `starts` (its last point known free) to `targets` (N, 3): the
    target, or where a move that enters a face more than `clearance` deep is put back onto
    that face, slid along it as far as a free move gets. Returns the targets to use and
    which of them are known free. Cloths are not seen (a foot presses one aside)."""
    n = starts.shape[0]
    blocked, distance, point, _, normal, direction, _ = first_entry(
        starts, targets, np.full(n, slack), clearance, tables
    )
    free = ~blocked
    out = targets.copy()
    deep = np.zeros(n, dtype=np.bool_)
    behind = np.zeros(n)
    for i in range(n):
        if blocked[i]:
            behind[i] = (
                (point[i, 0] - targets[i, 0]) * normal[i, 0]
                + (point[i, 1] - targets[i, 1]) * normal[i, 1]
                + (point[i, 2] - targets[i, 2]) * normal[i, 2]
            )
            deep[i] = behind[i] > clearance
    rows = np.nonzero(deep)[0]
    if rows.shape[0] == 0:
        return out, free
    stop = np.empty((rows.shape[0], 3))
    onto = np.empty((rows.shape[0], 3))
    for k in range(rows.shape[0]):
        r = rows[k]
        reached = max(distance[r] - slack, 0.0)
        for c in range(3):
            stop[k, c] = starts[r, c] + direction[r, c] * reached
            onto[k, c] = targets[r, c] + behind[r] * normal[r, c]
    again = first_entry(stop, onto, np.full(rows.shape[0], slack), 0.0, tables)
    for k in range(rows.shape[0]):
        r = rows[k]
        short = slack if again[0][k] else 0.0
        step = max(again[1][k] - short, 0.0)
        for c in range(3):
            out[r, c] = stop[k, c] + again[5][k, c] * step
        free[r] = True
    return out, free


def warm_up() -> None:
    """Build it for the argument types every call passes: one foot over a box."""
    tables = example_tables()
    clear_moves(np.array([[0.0, 0.0, 0.2]]), np.zeros((1, 3)), 1e-3, 5e-3, tables)
