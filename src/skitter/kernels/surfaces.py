"""Which surface a touched-down foot stands on, compiled (`backend/surfaces.py`
`SurfaceTable.of`, its numpy reference, which this mirrors operation for operation).

For each point: the nearest of its body's geoms (by the distance to each geom's surface,
either side, for its shape), a box's face by where the point lies in it; a body without
geoms of its own is its own surface; a body that is no support, none (-1).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["surfaces_of", "warm_up"]

# MuJoCo's geom kinds (mjtGeom), as backend/surfaces.py names them.
_PLANE, _SPHERE, _CAPSULE, _ELLIPSOID, _CYLINDER, _BOX = 0, 2, 3, 4, 5, 6


@njit(cache=True, nogil=True)
def _gap(kind: int, size: np.ndarray, rbound: float, p: np.ndarray) -> float:
    """How far the local point `p` lies from the surface of a geom of `kind` and `size`."""
    norm = math.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
    r, half = size[0], size[1]
    if kind == _PLANE:
        return abs(p[2])
    if kind == _SPHERE:
        return abs(norm - r)
    if kind == _CAPSULE:
        z = p[2] - min(max(p[2], -half), half)
        return abs(math.sqrt(p[0] * p[0] + p[1] * p[1] + z * z) - r)
    if kind == _CYLINDER:
        radial = math.hypot(p[0], p[1]) - r
        axial = abs(p[2]) - half
        if radial > 0.0 and axial > 0.0:
            return math.hypot(max(radial, 0.0), max(axial, 0.0))
        return abs(max(radial, axial))
    if kind == _BOX:
        d0, d1, d2 = abs(p[0]) - size[0], abs(p[1]) - size[1], abs(p[2]) - size[2]
        m0, m1, m2 = max(d0, 0.0), max(d1, 0.0), max(d2, 0.0)
        outside = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
        return outside if outside > 0.0 else -max(d0, d1, d2)
    if kind == _ELLIPSOID:
        s0, s1, s2 = max(size[0], 1e-12), max(size[1], 1e-12), max(size[2], 1e-12)
        q0, q1, q2 = p[0] / s0, p[1] / s1, p[2] / s2
        scaled = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        return abs(scaled - 1.0) * min(size[0], size[1], size[2])
    return abs(norm - rbound)  # a shape not known: its bounding sphere


@njit(cache=True, nogil=True)
def surfaces_of(
    bodies: np.ndarray,
    points: np.ndarray,
    body_start: np.ndarray,
    body_rows: np.ndarray,
    geoms: np.ndarray,
    kinds: np.ndarray,
    sizes: np.ndarray,
    rbound: np.ndarray,
    first: np.ndarray,
    body_surface: np.ndarray,
    xpos: np.ndarray,
    xmat: np.ndarray,
) -> np.ndarray:
    """(N,) the surface each world point `points` (N, 3) on body `bodies` (N,) lies on:
    `SurfaceTable.of`. A body's support geoms are rows `body_rows[body_start[b]:
    body_start[b + 1]]` of the table (`geoms`, `kinds`, `sizes`, `rbound`, `first`)."""
    n = points.shape[0]
    out = np.full(n, -1, dtype=np.int64)
    local = np.empty(3)
    best_local = np.empty(3)
    for i in range(n):
        b = bodies[i]
        if b < 0 or b + 1 >= body_start.shape[0] or body_start[b] == body_start[b + 1]:
            if 0 <= b < body_surface.shape[0]:
                out[i] = body_surface[b]
            continue
        start, end = body_start[b], body_start[b + 1]
        best_row, best_gap = -1, np.inf
        for k in range(start, end):
            row = body_rows[k]
            g = geoms[row]
            for j in range(3):
                local[j] = (
                    (points[i, 0] - xpos[g, 0]) * xmat[g, j]
                    + (points[i, 1] - xpos[g, 1]) * xmat[g, 3 + j]
                    + (points[i, 2] - xpos[g, 2]) * xmat[g, 6 + j]
                )
            gap = 0.0 if end - start == 1 else _gap(kinds[row], sizes[row], rbound[row], local)
            if best_row < 0 or gap < best_gap:
                best_row, best_gap = row, gap
                best_local[:] = local
        out[i] = first[best_row]
        if kinds[best_row] == _BOX:
            axis, largest = 0, -1.0
            for j in range(3):
                q = abs(best_local[j] / sizes[best_row, j])
                if q > largest:
                    axis, largest = j, q
            negative = best_local[axis] / sizes[best_row, axis] < 0.0
            out[i] += axis + (3 if negative else 0)
    return out


def warm_up(only: str | None = None) -> None:
    """Build it for the argument types every call passes: a point on a box."""
    surfaces_of(
        np.zeros(1, np.int64), np.zeros((1, 3)), np.array([0, 1]), np.zeros(1, np.int64),
        np.zeros(1, np.int64), np.array([_BOX], np.int32), np.ones((1, 3)), np.ones(1),
        np.zeros(1, np.int64), np.full(1, -1, np.int64), np.zeros((1, 3)), np.eye(3).reshape(1, 9),
    )  # fmt: skip
