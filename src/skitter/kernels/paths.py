"""Where straight segments first enter a support, compiled: `footholds.first_entry` and
`footholds._entry_and_rays` in one call each, the rays cast against the supports' geometry
(kernels/rays.py) between the arithmetic before the cast (`segments`) and after it
(`entries`).

The numpy reference is `footholds._entry_and_rays` with the kernels off, which this
mirrors operation for operation (the same sums in the same order), so the two agree to
the last bit on every input the tests give them.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from skitter.kernels.rays import Tables, cast, example_tables, hits

__all__ = ["entries", "entries_and_rays", "first_entry", "segments", "warm_up"]


@njit(cache=True, nogil=True)
def segments(
    starts: np.ndarray, ends: np.ndarray, back: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Each segment's unit direction (straight up for one of no length), its length, the
    ray's origin (`back` behind its start) and the longest ray needed."""
    n = starts.shape[0]
    direction = np.empty((n, 3))
    length = np.empty(n)
    origin = np.empty((n, 3))
    reach = 0.0
    for i in range(n):
        v0 = ends[i, 0] - starts[i, 0]
        v1 = ends[i, 1] - starts[i, 1]
        v2 = ends[i, 2] - starts[i, 2]
        d = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        length[i] = d
        scale = max(d, 1e-12)
        if d <= 1e-12:
            direction[i, 0], direction[i, 1], direction[i, 2] = 0.0, 0.0, 1.0
        else:
            direction[i, 0], direction[i, 1], direction[i, 2] = v0 / scale, v1 / scale, v2 / scale
        for j in range(3):
            origin[i, j] = starts[i, j] - back * direction[i, j] if back else starts[i, j]
        reach = max(reach, d)
    return direction, length, origin, reach + back


@njit(cache=True, nogil=True)
def entries(
    starts: np.ndarray,
    ends: np.ndarray,
    direction: np.ndarray,
    length: np.ndarray,
    tolerance: np.ndarray,
    back: float,
    hit_distance: np.ndarray,
    hit_normal: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From the rays' hits (distance inf for a miss): whether each segment enters a face
    that faces it before its end (less `tolerance`), how far along, and that point (its
    end where free)."""
    n = starts.shape[0]
    blocked = np.zeros(n, dtype=np.bool_)
    distance = length.copy()
    point = ends.copy()
    for i in range(n):
        along = hit_distance[i] - back
        facing = (
            hit_normal[i, 0] * direction[i, 0]
            + hit_normal[i, 1] * direction[i, 1]
            + hit_normal[i, 2] * direction[i, 2]
        ) < 0.0
        if along < length[i] - tolerance[i] and facing and length[i] > 1e-12:
            blocked[i] = True
            distance[i] = max(along, 0.0)
            for j in range(3):
                point[i, j] = starts[i, j] + direction[i, j] * distance[i]
    return blocked, distance, point


@njit(cache=True, nogil=True)
def first_entry(
    starts: np.ndarray, ends: np.ndarray, tolerance: np.ndarray, back: float, tables: Tables
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`segments`, the rays against the geoms of `tables` (`rays.cast`), then `entries`,
    in one call: `footholds.first_entry` where no cloth is to be seen. Returns the fields
    of a `footholds.Path` in its order."""
    direction, length, origin, reach = segments(starts, ends, back)
    dist, body, normal = cast(origin, direction, tables, reach)
    for i in range(dist.shape[0]):
        if dist[i] < 0.0:
            dist[i] = np.inf
    blocked, distance, point = entries(
        starts, ends, direction, length, tolerance, back, dist, normal
    )
    return blocked, distance, point, body, normal, direction, length


@njit(cache=True, nogil=True)
def entries_and_rays(
    starts: np.ndarray,
    ends: np.ndarray,
    tolerance: np.ndarray,
    back: float,
    rays: tuple[np.ndarray, np.ndarray, float],
    tables: Tables,
) -> tuple[
    tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
]:
    """`first_entry`, and in the same cast the `rays` (origins, directions, length; hits
    beyond the length are misses): `footholds._entry_and_rays` where no cloth is to be
    seen. Returns the `Path` fields and the rays' `RayHits` fields."""
    ray_origins, ray_directions, ray_length = rays
    n = starts.shape[0]
    direction, length, origin, reach = segments(starts, ends, back)
    every_origin = np.concatenate((origin, ray_origins))
    every_direction = np.concatenate((direction, ray_directions))
    dist, body, point, normal = hits(every_origin, every_direction, tables, max(reach, ray_length))
    blocked, distance, entry = entries(
        starts, ends, direction, length, tolerance, back, dist[:n], normal[:n]
    )
    far = dist[n:].copy()
    for i in range(far.shape[0]):
        if not far[i] <= ray_length:
            far[i] = np.inf
    path = (blocked, distance, entry, body[:n].copy(), normal[:n].copy(), direction, length)
    return path, (far, body[n:].copy(), point[n:].copy(), normal[n:].copy())


def warm_up(only: str | None = None) -> None:
    """Build both queries for the argument types every call passes, on one segment. Only `only`
    where it names one of them (`kernels.kernel` asks for the one it hands out)."""
    every = only not in ("first_entry", "entries_and_rays")
    start, end = np.zeros((1, 3)), np.ones((1, 3))
    tables = example_tables()
    if every or only == "first_entry":
        first_entry(start, end, np.zeros(1), 0.0, tables)
    if every or only == "entries_and_rays":
        entries_and_rays(start, end, np.zeros(1), 0.0, (start, end, 1.0), tables)
