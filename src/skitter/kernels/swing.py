"""Swinging feet, compiled: the points on their arcs (`Swings.targets` after its aim), and
feet in the air kept out of solids (`Swings.clear_moves`, its two segment queries against
the supports' geometry, kernels/paths.py).

The numpy references are those two methods with the kernels off, which this mirrors
operation for operation: `clear_moves` to the bit, `arc_points` to rounding (numpy's
product with the body's frame is BLAS's).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from skitter.kernels.paths import first_entry
from skitter.kernels.rays import Tables, example_tables

__all__ = ["arc_points", "clear_moves", "warm_up"]


@njit(cache=True, nogil=True)
def clear_moves(
    starts: np.ndarray, targets: np.ndarray, slack: float, clearance: float, tables: Tables
) -> tuple[np.ndarray, np.ndarray]:
    """Each foot's move from `starts` (its last point known free) to `targets` (N, 3): the
    target, or where a move that enters a face more than `clearance` deep is put back onto
    that face, slid along it as far as a free move gets. Returns the targets to use and
    which of them are known free. Cloths are not seen (a foot presses one aside)."""
    n = starts.shape[0]
    blocked, distance, point, _body, normal, direction, _free = first_entry(
        starts, targets, np.full(n, slack), clearance, tables
    )
    out = targets.copy()
    behind = np.zeros(n)
    deep = np.empty(n, dtype=np.int64)  # the rows of the moves that enter too deep
    n_deep = 0
    for i in range(n):
        if blocked[i]:
            behind[i] = (
                (point[i, 0] - targets[i, 0]) * normal[i, 0]
                + (point[i, 1] - targets[i, 1]) * normal[i, 1]
                + (point[i, 2] - targets[i, 2]) * normal[i, 2]
            )
            if behind[i] > clearance:
                deep[n_deep] = i
                n_deep += 1
        blocked[i] = not blocked[i]
    free = blocked  # no longer blocked: each move's `not blocked`, in place
    rows = deep[:n_deep]
    if n_deep == 0:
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


@njit(cache=True, nogil=True)
def arc_points(
    position: np.ndarray,
    rotation: np.ndarray,
    which: np.ndarray,
    u: np.ndarray,
    footholds: np.ndarray,
    stride: np.ndarray,
    direction: np.ndarray,
    step_height: float,
    liftoff_offset: np.ndarray,
    touch_adjust: np.ndarray,
) -> np.ndarray:
    """World points (n, 3) of legs `which` at swing progress `u` (n,): on the upper half
    of each leg's ellipse about its nominal foothold (body frame, `footholds` (L, 3),
    `stride` (L,), `direction` (L, 3)), bent from its lift-off point (`liftoff_offset`,
    body frame) toward its foothold (`touch_adjust`, world) by smoothstep(u), in the body
    frame `rotation` at `position`."""
    n = which.shape[0]
    out = np.empty((n, 3))
    v = np.empty(3)
    for k in range(n):
        leg = which[k]
        t = min(max(u[k], 0.0), 1.0)
        along = -0.5 * math.cos(math.pi * t) * stride[leg]
        lift = math.sin(math.pi * t) * step_height
        w = t * t * (3.0 - 2.0 * t)
        for c in range(3):
            arc = along * direction[leg, c] + lift * (1.0 if c == 2 else 0.0)
            v[c] = (footholds[leg, c] + arc) + (1.0 - w) * liftoff_offset[leg, c]
        for j in range(3):
            turned = rotation[j, 0] * v[0] + rotation[j, 1] * v[1] + rotation[j, 2] * v[2]
            out[k, j] = (position[j] + turned) + w * touch_adjust[leg, j]
    return out


def warm_up(only: str | None = None) -> None:
    """Build it for the argument types every call passes: one foot over a box. Only `only`
    where it names one of them (`kernels.kernel` asks for the one it hands out)."""
    every = only not in ("clear_moves", "arc_points")
    tables = example_tables()
    if every or only == "clear_moves":
        clear_moves(np.array([[0.0, 0.0, 0.2]]), np.zeros((1, 3)), 1e-3, 5e-3, tables)
    if every or only == "arc_points":
        one, leg = np.zeros((1, 3)), np.zeros(1, dtype=np.int64)
        arc_points(np.zeros(3), np.eye(3), leg, np.ones(1), one, np.ones(1), one, 0.01, one, one)
