"""Rays against the supports' primitive geoms, compiled: every ray of a query in one call.

The engine's own `mj_multiRay` casts from one origin, and each call walks every geom of the
model (about 10 µs on the bridge); the controller casts a few rays a tick from different
origins. This casts them all at once against only the geoms a ray may see (the supports),
given their poses read from the engine in one batch (`MujocoBackend.cast_rays`).

It mirrors MuJoCo's `mju_rayGeom` (engine_ray.c) for planes, spheres, capsules, cylinders
and boxes: the nearest non-negative distance along each unit direction to a geom's surface
(from inside a solid, the face it leaves), a plane seen from its front only and within its
size where that is set, and the outward normal of the face hit. The tests hold it to
`mj_multiRay` on rays cast in every packaged scene.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "BOX", "CAPSULE", "CYLINDER", "PLANE", "SPHERE", "Tables", "cast", "example_tables", "hits",
    "near_geoms", "warm_up",
]  # fmt: skip

# MuJoCo's mjtGeom values for the shapes handled here.
PLANE, SPHERE, CAPSULE, CYLINDER, BOX = 0, 2, 3, 5, 6
_MINVAL = 1e-15  # mjMINVAL

# The geometry a ray sees: the geoms' indices into the engine's arrays (G,), their shapes
# (G,), bodies (G,), sizes (G, 3) and bounding radii (G,; inf for a plane), and the
# engine's geom positions (ngeom, 3) and row-major frames (ngeom, 9), read in place
# (`MujocoBackend._ray_tables`).
Tables = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def example_tables() -> Tables:
    """One box at the origin: the tables the kernels are built (warmed up) with."""
    one = np.zeros(1, dtype=np.int64)
    return (
        one, np.full(1, BOX, dtype=np.int32), one, np.full((1, 3), 0.1), np.full(1, 0.2),
        np.zeros((1, 3)), np.eye(3).reshape(1, 9),
    )  # fmt: skip


@njit(cache=True, nogil=True)
def near_geoms(
    points: np.ndarray, reach: float, geoms: np.ndarray, bounds: np.ndarray, positions: np.ndarray
) -> np.ndarray:
    """Indices (into `geoms`) of the geoms whose bounding sphere (`bounds`, radii) reaches
    the box around `points` (N, 3) grown by `reach`: the only ones a query that far from
    those points can meet. In their order, so the first of equals stays the first."""
    lo0 = lo1 = lo2 = np.inf
    hi0 = hi1 = hi2 = -np.inf
    for i in range(points.shape[0]):
        lo0, hi0 = min(lo0, points[i, 0]), max(hi0, points[i, 0])
        lo1, hi1 = min(lo1, points[i, 1]), max(hi1, points[i, 1])
        lo2, hi2 = min(lo2, points[i, 2]), max(hi2, points[i, 2])
    keep = np.empty(geoms.shape[0], dtype=np.int64)
    count = 0
    for i in range(geoms.shape[0]):
        g = geoms[i]
        margin = bounds[i] + reach + 1e-9
        p0, p1, p2 = positions[g, 0], positions[g, 1], positions[g, 2]
        inside = not (
            p0 + margin < lo0 or p0 - margin > hi0
            or p1 + margin < lo1 or p1 - margin > hi1
            or p2 + margin < lo2 or p2 - margin > hi2
        )  # fmt: skip
        if inside:
            keep[count] = i
            count += 1
    return keep[:count]


@njit(cache=True, nogil=True)
def _quad(a: float, b: float, c: float) -> tuple[float, float, float]:
    """Both roots of a x² + 2 b x + c = 0 (-1 where none), and the least non-negative."""
    det = b * b - a * c
    if det < 0.0 or a < _MINVAL:
        return -1.0, -1.0, -1.0
    det = math.sqrt(det)
    x0 = (-b - det) / a
    x1 = (-b + det) / a
    if x0 >= 0.0:
        return x0, x1, x0
    if x1 >= 0.0:
        return x0, x1, x1
    return x0, x1, -1.0


@njit(cache=True, nogil=True)
def _sphere_hit(pos: np.ndarray, dist_sqr: float, pnt: np.ndarray, vec: np.ndarray) -> float:
    d0, d1, d2 = pnt[0] - pos[0], pnt[1] - pos[1], pnt[2] - pos[2]
    a = vec[0] * vec[0] + vec[1] * vec[1] + vec[2] * vec[2]
    b = vec[0] * d0 + vec[1] * d1 + vec[2] * d2
    c = d0 * d0 + d1 * d1 + d2 * d2 - dist_sqr
    return _quad(a, b, c)[2]


@njit(cache=True, nogil=True)
def _to_world(mat: np.ndarray, n0: float, n1: float, n2: float, out: np.ndarray) -> None:
    """out = mat · n (mat row-major, as the engine's xmat)."""
    out[0] = mat[0] * n0 + mat[1] * n1 + mat[2] * n2
    out[1] = mat[3] * n0 + mat[4] * n1 + mat[5] * n2
    out[2] = mat[6] * n0 + mat[7] * n1 + mat[8] * n2


@njit(cache=True, nogil=True)
def _normalized(n0: float, n1: float, n2: float) -> tuple[float, float, float]:
    """mju_normalize3, to the bit (it multiplies by the inverse): a vector too short to
    normalise becomes (1, 0, 0)."""
    norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if norm < _MINVAL:
        return 1.0, 0.0, 0.0
    inverse = 1.0 / norm
    return n0 * inverse, n1 * inverse, n2 * inverse


@njit(cache=True, nogil=True, inline="always")
def _ray_geom(
    kind: int,
    pos: np.ndarray,
    mat: np.ndarray,
    size: np.ndarray,
    pnt: np.ndarray,
    vec: np.ndarray,
    normal: np.ndarray,
    lp: np.ndarray,
    lv: np.ndarray,
) -> float:
    """Distance along `vec` from `pnt` to the geom's surface, or -1; its normal into
    `normal` where hit. `lp`, `lv` (3,) are the caller's scratch for the ray in the geom's
    frame (one pair for all of a query's rays: no allocation per ray and geom)."""
    if kind == SPHERE:
        x = _sphere_hit(pos, size[0] * size[0], pnt, vec)
        if x >= 0.0:
            n0, n1, n2 = _normalized(
                pnt[0] + x * vec[0] - pos[0],
                pnt[1] + x * vec[1] - pos[1],
                pnt[2] + x * vec[2] - pos[2],
            )
            normal[0], normal[1], normal[2] = n0, n1, n2
        return x
    if kind == CAPSULE:
        ssz = size[0] + size[1]
        bound = ssz * ssz
    elif kind == PLANE:
        bound = -1.0
    else:
        bound = size[0] * size[0] + size[1] * size[1]
        if kind == BOX:
            bound += size[2] * size[2]
    if bound >= 0.0 and _sphere_hit(pos, bound, pnt, vec) < 0.0:
        return -1.0
    # Into the geom's frame: l = mat' (p - pos).
    d0, d1, d2 = pnt[0] - pos[0], pnt[1] - pos[1], pnt[2] - pos[2]
    lp[0] = mat[0] * d0 + mat[3] * d1 + mat[6] * d2
    lp[1] = mat[1] * d0 + mat[4] * d1 + mat[7] * d2
    lp[2] = mat[2] * d0 + mat[5] * d1 + mat[8] * d2
    lv[0] = mat[0] * vec[0] + mat[3] * vec[1] + mat[6] * vec[2]
    lv[1] = mat[1] * vec[0] + mat[4] * vec[1] + mat[7] * vec[2]
    lv[2] = mat[2] * vec[0] + mat[5] * vec[1] + mat[8] * vec[2]
    if kind == PLANE:
        if lv[2] > -_MINVAL:
            return -1.0
        x = -lp[2] / lv[2]
        if x < 0.0:
            return -1.0
        p0 = lp[0] + x * lv[0]
        p1 = lp[1] + x * lv[1]
        if (size[0] <= 0.0 or abs(p0) <= size[0]) and (size[1] <= 0.0 or abs(p1) <= size[1]):
            normal[0], normal[1], normal[2] = mat[2], mat[5], mat[8]
            return x
        return -1.0
    if kind == BOX:
        x = -1.0
        axis, side_hit = -1, 0
        for i in range(3):
            if abs(lv[i]) > _MINVAL:
                j, k = (1, 2) if i == 0 else ((0, 2) if i == 1 else (0, 1))
                for side in (-1, 1):
                    sol = (side * size[i] - lp[i]) / lv[i]
                    if sol >= 0.0:
                        p0 = lp[j] + sol * lv[j]
                        p1 = lp[k] + sol * lv[k]
                        inside = abs(p0) <= size[j] and abs(p1) <= size[k]
                        if inside and (x < 0.0 or sol < x):
                            x, axis, side_hit = sol, i, side
        if x >= 0.0:
            n0 = float(side_hit) if axis == 0 else 0.0
            n1 = float(side_hit) if axis == 1 else 0.0
            n2 = float(side_hit) if axis == 2 else 0.0
            _to_world(mat, n0, n1, n2, normal)
        return x
    radius, half = size[0], size[1]
    x = -1.0
    part = 0  # -1: bottom, 0: round side, 1: top
    if kind == CYLINDER and abs(lv[2]) > _MINVAL:
        for side in (-1, 1):
            sol = (side * half - lp[2]) / lv[2]
            if sol >= 0.0:
                p0 = lp[0] + sol * lv[0]
                p1 = lp[1] + sol * lv[1]
                if p0 * p0 + p1 * p1 <= radius * radius and (x < 0.0 or sol < x):
                    x, part = sol, side
    a = lv[0] * lv[0] + lv[1] * lv[1]
    b = lv[0] * lp[0] + lv[1] * lp[1]
    c = lp[0] * lp[0] + lp[1] * lp[1] - radius * radius
    sol = _quad(a, b, c)[2]
    if sol >= 0.0 and abs(lp[2] + sol * lv[2]) <= half and (x < 0.0 or sol < x):
        x, part = sol, 0
    if kind == CAPSULE:
        a = lv[0] * lv[0] + lv[1] * lv[1] + lv[2] * lv[2]
        for cap in (1, -1):  # the top cap, then the bottom one, as the engine
            e2 = lp[2] - cap * half
            b = lv[0] * lp[0] + lv[1] * lp[1] + lv[2] * e2
            c = lp[0] * lp[0] + lp[1] * lp[1] + e2 * e2 - radius * radius
            x0, x1, _ = _quad(a, b, c)
            for root in (x0, x1):
                z = lp[2] + root * lv[2]
                on_cap = z >= half if cap == 1 else z <= -half
                if root >= 0.0 and on_cap and (x < 0.0 or root < x):
                    x, part = root, cap
    if x < 0.0:
        return -1.0
    if kind == CAPSULE:
        n2 = 0.0 if part == 0 else lp[2] + lv[2] * x - half * part
        n0, n1, n2 = _normalized(lp[0] + lv[0] * x, lp[1] + lv[1] * x, n2)
    elif part == 0:
        n0, n1, n2 = _normalized(lp[0] + lv[0] * x, lp[1] + lv[1] * x, 0.0)
    else:
        n0, n1, n2 = 0.0, 0.0, float(part)
    _to_world(mat, n0, n1, n2, normal)
    return x


@njit(cache=True, nogil=True)
def cast(
    origins: np.ndarray, directions: np.ndarray, tables: Tables, max_distance: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rays `origins` + x `directions` (N, 3, unit) against the geoms of `tables`.

    Returns per ray the distance (-1 for a miss or beyond `max_distance`), the body hit (0
    for a miss) and the normal of the face hit (zero for a miss).
    """
    geoms, kinds, bodies, sizes, bounds, positions, frames = tables
    n = origins.shape[0]
    dist = np.full(n, -1.0)
    body = np.zeros(n, dtype=np.int64)
    normal = np.zeros((n, 3))
    # The scratch of every ray and geom: a hit's normal, the ray in the geom's frame.
    scratch = np.zeros(9)
    one, lp, lv = scratch[0:3], scratch[3:6], scratch[6:9]
    # A geom beyond every ray's reach cannot be the nearest hit within it (grass: 400
    # blades, a handful near the feet).
    candidates = near_geoms(origins, max_distance, geoms, bounds, positions)
    for r in range(n):
        pnt, vec = origins[r], directions[r]
        best = -1.0
        for i in candidates:
            g = geoms[i]
            x = _ray_geom(kinds[i], positions[g], frames[g], sizes[i], pnt, vec, one, lp, lv)
            if x >= 0.0 and (best < 0.0 or x < best):
                best = x
                body[r] = bodies[i]
                normal[r] = one
        if best > max_distance:
            best, body[r] = -1.0, 0
            normal[r] = 0.0
        dist[r] = best
    return dist, body, normal


@njit(cache=True, nogil=True)
def hits(
    origins: np.ndarray, directions: np.ndarray, tables: Tables, max_distance: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`cast` as a `RayHits`: distance (inf for a miss), body, point (the origin for a
    miss) and normal."""
    dist, body, normal = cast(origins, directions, tables, max_distance)
    point = origins.copy()
    for r in range(dist.shape[0]):
        if dist[r] < 0.0:
            dist[r] = np.inf
        else:
            for j in range(3):
                point[r, j] = origins[r, j] + directions[r, j] * dist[r]
    return dist, body, point, normal


def warm_up(only: str | None = None) -> None:
    """Build the kernel for the argument types every call passes: a ray at each shape. Only
    `only` where it names one of them (`kernels.kernel` asks for the one it hands out)."""
    every = only not in ("cast", "hits")
    kinds = np.array([PLANE, SPHERE, CAPSULE, CYLINDER, BOX], dtype=np.int32)
    geoms = np.arange(5)
    positions = np.array([[0.0, 0.0, 0.0], [0, 0, 1], [0, 0, 2], [0, 0, 3], [0, 0, 4]])
    frames = np.tile(np.eye(3).ravel(), (5, 1))
    sizes = np.full((5, 3), 0.1)
    down = np.array([[0.0, 0.0, -1.0]])
    start = np.array([[0.0, 0.0, 5.0]])
    tables = (geoms, kinds, geoms, sizes, np.full(5, np.inf), positions, frames)
    if every or only == "cast":
        cast(start, down, tables, 10.0)
    if every or only == "hits":
        hits(start, down, tables, 10.0)
