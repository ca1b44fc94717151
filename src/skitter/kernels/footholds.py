"""The foothold search, compiled: `footholds.find_footholds` in one call, its rays cast
against the supports' geometry as the engine holds it this tick (kernels/rays.py) and its
nearest-point queries against the narrow supports' capsules and cylinders.

The numpy reference is `footholds.find_footholds` with the kernels off, which this mirrors
step for step: the distance-first legs, the one query of origins seen from their hips and
the rays straight down, origins pulled back in front of a face, the nearest points seen
from their origins, the fan of rays toward the body, the nearest narrow support last. A
scene with a cloth keeps the numpy search (only the engine's rays see a cloth).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from skitter.kernels.paths import entries_and_rays, first_entry
from skitter.kernels.rays import Tables, example_tables, hits, near_geoms

__all__ = ["Narrow", "find", "nearest", "warm_up"]

# The narrow supports for nearest-point queries: their geoms' indices into the engine's
# arrays (M,), bodies (M,), half-lengths, radii and bounding radii (M,), and the engine's
# geom positions (ngeom, 3) and row-major frames (ngeom, 9), read in place.
Narrow = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@njit(cache=True, nogil=True)
def _within(point: np.ndarray, hip: np.ndarray, reach: float) -> bool:
    d0, d1, d2 = point[0] - hip[0], point[1] - hip[1], point[2] - hip[2]
    return d0 * d0 + d1 * d1 + d2 * d2 <= reach * reach


@njit(cache=True, nogil=True)
def nearest(
    points: np.ndarray, max_distance: float, narrow: Narrow
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`MujocoBackend.nearest_support_points`: for each point the nearest surface point of
    a narrow support, whether it lies within `max_distance`, and its body."""
    geoms_all, bodies_all, half_all, radius_all, bounds, positions, frames = narrow
    n = points.shape[0]
    found = np.zeros(n, dtype=np.bool_)
    surface = points.copy()
    body = np.zeros(n, dtype=np.int64)
    # Only supports within reach of some point can be one's nearest within reach (the
    # nearest beyond it is not found either way, and its point is not used).
    keep = near_geoms(points, max_distance, geoms_all, bounds, positions)
    geoms, bodies = geoms_all[keep], bodies_all[keep]
    half, radius = half_all[keep], radius_all[keep]
    m = geoms.shape[0]
    if m == 0:
        return found, surface, body
    a = np.empty((m, 3))
    ab = np.empty((m, 3))
    ab2 = np.empty(m)
    for j in range(m):
        g = geoms[j]
        for c in range(3):
            axis = frames[g, 3 * c + 2]
            a[j, c] = positions[g, c] - axis * half[j]
            ab[j, c] = 2.0 * axis * half[j]
        ab2[j] = ab[j, 0] * ab[j, 0] + ab[j, 1] * ab[j, 1] + ab[j, 2] * ab[j, 2]
    for i in range(n):
        best, best_score, gap = 0, np.inf, 0.0
        closest_best = np.empty(3)
        off_best = np.empty(3)
        for j in range(m):
            r0 = points[i, 0] - a[j, 0]
            r1 = points[i, 1] - a[j, 1]
            r2 = points[i, 2] - a[j, 2]
            t = (r0 * ab[j, 0] + r1 * ab[j, 1] + r2 * ab[j, 2]) / ab2[j]
            t = min(max(t, 0.0), 1.0)
            c0, c1, c2 = a[j, 0] + t * ab[j, 0], a[j, 1] + t * ab[j, 1], a[j, 2] + t * ab[j, 2]
            o0, o1, o2 = points[i, 0] - c0, points[i, 1] - c1, points[i, 2] - c2
            dist = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2)
            if dist - radius[j] < best_score:  # the first of equals, as np.argmin
                best, best_score, gap = j, dist - radius[j], dist
                closest_best[0], closest_best[1], closest_best[2] = c0, c1, c2
                off_best[0], off_best[1], off_best[2] = o0, o1, o2
        scale = max(gap, 1e-12)
        for c in range(3):
            surface[i, c] = closest_best[c] + off_best[c] / scale * radius[best]
        found[i] = gap - radius[best] <= max_distance
        body[i] = bodies[best]
    return found, surface, body


@njit(cache=True, nogil=True)
def _take_nearest(
    found: np.ndarray,
    point: np.ndarray,
    body: np.ndarray,
    by_distance: np.ndarray,
    legs: np.ndarray,
    where: np.ndarray,
    which: np.ndarray,
    seen_blocked: np.ndarray,
    seen_point: np.ndarray,
    seen_body: np.ndarray,
    hips: np.ndarray,
    reach: np.ndarray,
) -> None:
    """footholds._take_nearest: nearest points as footholds, or the face in front of one
    seen only through another support, if that is within reach."""
    for k in range(legs.shape[0]):
        leg = legs[k]
        p, b, ok = where[k], which[k], True
        if seen_blocked[k]:
            p, b = seen_point[k], seen_body[k]
            ok = _within(p, hips[leg], reach[leg])
        if ok:
            found[leg], by_distance[leg] = True, True
            point[leg] = p
            body[leg] = b


@njit(cache=True, nogil=True)
def find(
    nominal: np.ndarray,
    up: np.ndarray,
    toward_body: np.ndarray,
    inward: np.ndarray,
    hips: np.ndarray,
    reach: np.ndarray,
    span: float,
    preferred_bodies: np.ndarray,
    distance_first: np.ndarray,
    clearance: float,
    fan: np.ndarray,
    tables: Tables,
    narrow: Narrow,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`footholds.find_footholds` (its arguments, `distance_first` all false for none, and
    `fan`: its fan of rays as (cos, sin) of each tilt, (K, 2)): returns the `Footholds`
    fields found, point, body, by_distance."""
    n = nominal.shape[0]
    found = np.zeros(n, dtype=np.bool_)
    point = nominal.copy()
    body = np.zeros(n, dtype=np.int64)
    by_distance = np.zeros(n, dtype=np.bool_)
    origin = np.empty((n, 3))
    for i in range(n):
        for c in range(3):
            origin[i, c] = nominal[i, c] + up[c] * span
    # Legs whose last hold was found by distance try that first, within `span`.
    first = np.nonzero(distance_first)[0]
    near = np.zeros(0, dtype=np.int64)
    where = np.zeros((0, 3))
    which = np.zeros(0, dtype=np.int64)
    if first.shape[0]:
        got, at, on = nearest(nominal[first], span, narrow)
        keep = np.zeros(first.shape[0], dtype=np.bool_)
        for k in range(first.shape[0]):
            keep[k] = got[k] and _within(at[k], hips[first[k]], reach[first[k]])
        near, where, which = first[keep], at[keep], on[keep]
    rays = np.ones(n, dtype=np.bool_)
    rays[near] = False
    # One query: each ray origin seen from its hip, each nearest point from its origin, and
    # the rays straight down.
    m = near.shape[0]
    starts = np.concatenate((hips, origin[near]))
    ends = np.concatenate((origin, where))
    tolerance = np.concatenate((np.zeros(n), np.full(m, clearance)))
    ray_rows = np.nonzero(rays)[0]
    down = np.empty((ray_rows.shape[0], 3))
    for k in range(ray_rows.shape[0]):
        down[k] = -up
    path, cast = entries_and_rays(
        starts, ends, tolerance, 0.0, (origin[ray_rows], down, 2.0 * span), tables
    )
    blocked, distance, _point, _body, _normal, direction, _free = path
    below_distance = np.full(n, np.inf)
    below_body = np.zeros(n, dtype=np.int64)
    below_point = origin.copy()
    below_normal = np.zeros((n, 3))
    for k in range(ray_rows.shape[0]):
        r = ray_rows[k]
        below_distance[r], below_body[r] = cast[0][k], cast[1][k]
        below_point[r], below_normal[r] = cast[2][k], cast[3][k]
    seen_blocked = path[0][n:].copy()
    seen_point = path[2][n:].copy()
    seen_body = path[3][n:].copy()
    entry_blocked = blocked[:n]
    if entry_blocked.any():
        # Pulled back in front of the face; their nearest points are seen from there again.
        for i in range(n):
            if entry_blocked[i]:
                pulled = max(distance[i] - clearance, 0.5 * distance[i])
                for c in range(3):
                    origin[i, c] = hips[i, c] + direction[i, c] * pulled
        moved = np.zeros(m, dtype=np.bool_)
        for k in range(m):
            moved[k] = entry_blocked[near[k]]
        if moved.any():
            rows = np.nonzero(moved)[0]
            again = first_entry(
                origin[near[rows]], where[rows], np.full(rows.shape[0], clearance), 0.0, tables
            )
            for k in range(rows.shape[0]):
                r = rows[k]
                seen_blocked[r], seen_point[r], seen_body[r] = again[0][k], again[2][k], again[3][k]
    if m:
        _take_nearest(
            found, point, body, by_distance, near, where, which, seen_blocked, seen_point,
            seen_body, hips, reach,
        )  # fmt: skip
    looking = np.nonzero(~found)[0]
    if looking.shape[0]:
        # Rays down from the origins pulled back, and for nearest points that failed.
        stale_list = [r for r in looking if not rays[r] or entry_blocked[r]]
        if len(stale_list):
            stale = np.array(stale_list, dtype=np.int64)
            down = np.empty((stale.shape[0], 3))
            for k in range(stale.shape[0]):
                down[k] = -up
            again_rays = hits(origin[stale], down, tables, 2.0 * span)
            for k in range(stale.shape[0]):
                r = stale[k]
                below_distance[r], below_body[r] = again_rays[0][k], again_rays[1][k]
                below_point[r], below_normal[r] = again_rays[2][k], again_rays[3][k]
        _by_rays(
            nominal, origin, up, toward_body, inward, hips, reach, span, preferred_bodies,
            looking, found, point, body, below_distance, below_body, below_point, below_normal,
            fan, tables,
        )  # fmt: skip
        missing = np.nonzero(~found)[0]
        if missing.shape[0]:
            far = 0.0
            for r in missing:
                far = max(far, reach[r])
            got, at, on = nearest(nominal[missing], far, narrow)
            keep = np.zeros(missing.shape[0], dtype=np.bool_)
            for k in range(missing.shape[0]):
                keep[k] = got[k] and _within(at[k], hips[missing[k]], reach[missing[k]])
            if keep.any():
                rows = missing[keep]
                seen = first_entry(
                    origin[rows], at[keep], np.full(rows.shape[0], clearance), 0.0, tables
                )
                _take_nearest(
                    found, point, body, by_distance, rows, at[keep], on[keep], seen[0],
                    seen[2], seen[3], hips, reach,
                )  # fmt: skip
    for i in range(n):
        if not found[i]:
            point[i] = nominal[i]
    return found, point, body, by_distance


@njit(cache=True, nogil=True)
def _by_rays(
    nominal: np.ndarray,
    origin: np.ndarray,
    up: np.ndarray,
    toward_body: np.ndarray,
    inward: np.ndarray,
    hips: np.ndarray,
    reach: np.ndarray,
    span: float,
    preferred_bodies: np.ndarray,
    legs: np.ndarray,
    found: np.ndarray,
    point: np.ndarray,
    body: np.ndarray,
    below_distance: np.ndarray,
    below_body: np.ndarray,
    below_point: np.ndarray,
    below_normal: np.ndarray,
    fan: np.ndarray,
    tables: Tables,
) -> None:
    """footholds._by_rays: straight down, then each leg's whole fan in one cast; the best
    ray hits a preferred body, then is the least tilted; a fan's hit lies no more than
    `inward` toward the midline from its nominal point."""
    looking_list = []
    for leg in legs:
        hit = np.isfinite(below_distance[leg]) and _within(below_point[leg], hips[leg], reach[leg])
        normal = below_normal[leg]
        hit = hit and normal[0] * up[0] + normal[1] * up[1] + normal[2] * up[2] > 0.0
        if hit:
            found[leg] = True
            point[leg], body[leg] = below_point[leg], below_body[leg]
        else:
            looking_list.append(leg)
    if not len(looking_list):
        return
    k_fan = fan.shape[0]
    looking = np.array(looking_list, dtype=np.int64)
    count = looking.shape[0]
    origins = np.empty((count * k_fan, 3))
    dirs = np.empty((count * k_fan, 3))
    for a in range(count):
        leg = looking[a]
        for k in range(k_fan):
            origins[a * k_fan + k] = origin[leg]
            for c in range(3):
                dirs[a * k_fan + k, c] = toward_body[leg, c] * fan[k, 1] - up[c] * fan[k, 0]
    dist, fan_body, fan_point, fan_normal = hits(origins, dirs, tables, 4.0 * span)
    for a in range(count):
        leg = looking[a]
        best, best_score = 0, np.inf
        for k in range(k_fan):
            r = a * k_fan + k
            n = fan_normal[r]
            d = dirs[r]
            close = np.isfinite(dist[r]) and (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]) < 0.0
            close = close and _within(fan_point[r], hips[leg], reach[leg])
            toward = 0.0
            for c in range(3):
                toward += (fan_point[r, c] - nominal[leg, c]) * toward_body[leg, c]
            close = close and toward <= inward[leg]
            if not close:
                continue
            preferred = False
            for p in preferred_bodies:
                if fan_body[r] == p:
                    preferred = True
            score = k if preferred else k + k_fan
            if score < best_score:
                best, best_score = k, score
        if best_score < np.inf:
            r = a * k_fan + best
            found[leg] = True
            point[leg], body[leg] = fan_point[r], fan_body[r]


def warm_up(only: str | None = None) -> None:
    """Build the search for the argument types every call passes: one foot over a box. Only
    `only` where it names one of them (`kernels.kernel` asks for the one it hands out)."""
    every = only not in ("find", "nearest")
    tables = example_tables()
    one = np.zeros(1, dtype=np.int64)
    narrow = (one, one, np.full(1, 0.1), np.full(1, 0.01), np.full(1, 0.11), *tables[-2:])
    up = np.array([0.0, 0.0, 1.0])
    point = np.array([[0.0, 0.0, 0.2]])
    if every or only == "find":
        find(
            point, up, np.array([[0.0, 1.0, 0.0]]), np.ones(1), point + up * 0.05, np.ones(1), 0.02,
            one,
            np.ones(1, dtype=np.bool_), 0.005, np.array([[0.6, 0.8]]), tables, narrow,
        )  # fmt: skip
    if every or only == "nearest":
        nearest(point, 0.1, narrow)  # called from Python too (the backend's nearest points)
