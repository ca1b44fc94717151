"""Finding where a foot can land: straight down first, then a fan of rays toward the body,
then the nearest narrow support.

A swing's nominal end can lie over nothing (beside a thread, off a branch's flank, over a
gap). Rather than grope blindly, the foot looks along -up, and where that finds nothing
within reach it tries rays tilted ever more toward the body's midline, which find the flank
of a narrow support. Hits on a body the other feet already stand on are preferred. A thread
is too thin for rays to find, so last comes a distance query: the nearest point of any
narrow support (capsule, cylinder) within the leg's reach.

Never through a support: the rays start on the creature's side of every surface (each
origin is pulled back toward its hip in front of the first face the hip sees on the way
to it), a hit counts only on a face that faces its ray (not the inside of a solid the ray
started in), and a nearest point reached only through another support is replaced by the
face met on the way to it. So no foothold lies inside a support or on the far side of the
surface the foot steps from — a 4 cm plate cannot be stepped through to the ground below.

With the kernels on (scene `sim.kernels`), `find_footholds` and `first_entry` run compiled
(kernels/footholds.py, kernels/paths.py) against the supports' geometry as the engine holds
it; the numpy code here is their reference, and what a scene with a cloth runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skitter.backend.interface import Backend, RayHits
from skitter.kernels import kernel

__all__ = ["FAN_DEGREES", "Footholds", "Path", "find_footholds", "first_entry"]

FAN_DEGREES = (25.0, 45.0, 60.0, 72.0, 82.0)
FAN_COS_SIN = np.stack([np.cos(np.radians(FAN_DEGREES)), np.sin(np.radians(FAN_DEGREES))], axis=1)


def _within(points: np.ndarray, hips: np.ndarray, reach: np.ndarray) -> np.ndarray:
    d = points - hips
    return (d * d).sum(axis=-1) <= reach * reach


@dataclass(frozen=True)
class Footholds:
    found: np.ndarray  # (N,) bool
    point: np.ndarray  # (N, 3)
    body: np.ndarray  # (N,) int
    by_distance: np.ndarray  # (N,) bool: found by the nearest-support query, not a ray


@dataclass(frozen=True)
class Path:
    """Where straight segments first enter a support."""

    blocked: np.ndarray  # (N,) bool: a face is entered before the segment's end
    distance: np.ndarray  # (N,) along the segment to that face (its length where free)
    point: np.ndarray  # (N, 3) the face's point (the segment's end where free)
    body: np.ndarray  # (N,) int: the entered support body (meaningful where blocked)
    normal: np.ndarray  # (N, 3) the entered face's normal (meaningful where blocked)
    direction: np.ndarray  # (N, 3) unit, start to end
    length: np.ndarray  # (N,)

    def take(self, rows: np.ndarray | slice) -> Path:
        """The segments `rows` (an index, a mask or a slice)."""
        return Path(
            self.blocked[rows],
            self.distance[rows],
            self.point[rows],
            self.body[rows],
            self.normal[rows],
            self.direction[rows],
            self.length[rows],
        )


def first_entry(
    backend: Backend,
    starts: np.ndarray,
    ends: np.ndarray,
    tolerance: float,
    back: float = 0.0,
    cloth: bool = True,
) -> Path:
    """Where each segment `starts` → `ends` (N, 3) first enters a support through a face
    that faces it, in one engine query. A face within `tolerance` of the end is the end's
    own surface, not a block. `back` starts each ray that far behind its start, so that a
    start lying on a surface (a foot just lifting off it) still sees that surface if the
    segment goes into it. A ray whose first face is one it leaves (it starts inside a
    solid) is not blocked. `cloth=False` looks past cloths."""
    tables = backend.ray_tables(cloth)
    if tables is not None:  # the compiled query (kernels/paths.py)
        return Path(
            *kernel("paths", "first_entry")(
                np.ascontiguousarray(starts, dtype=float),
                np.ascontiguousarray(ends, dtype=float),
                np.full(len(starts), float(tolerance)),
                float(back),
                tables,
            )
        )
    return _entry_and_rays(backend, starts, ends, tolerance, back, cloth=cloth)[0]


def _entry_and_rays(
    backend: Backend,
    starts: np.ndarray,
    ends: np.ndarray,
    tolerance: float | np.ndarray,
    back: float = 0.0,
    rays: tuple[np.ndarray, np.ndarray, float] | None = None,
    cloth: bool = True,
) -> tuple[Path, RayHits | None]:
    """`first_entry` (`tolerance` may be one per segment), and in the same engine query
    the `rays` (origins, directions, length), whose hits come back as `cast_rays` gives
    them, hits beyond the length counted as misses."""
    n = len(starts)
    tables = None if rays is None else backend.ray_tables(cloth)
    if rays is not None and tables is not None:  # the compiled query (kernels/paths.py)
        every = np.broadcast_to(np.asarray(tolerance, float), (n,))
        cast = (np.require(rays[0], float, ("C", "W")), np.require(rays[1], float, ("C", "W")))
        path, extra_hits = kernel("paths", "entries_and_rays")(
            np.ascontiguousarray(starts, dtype=float),
            np.ascontiguousarray(ends, dtype=float),
            np.require(every, None, ("C", "W")),
            float(back),
            (*cast, float(rays[2])),
            tables,
        )
        return Path(*path), RayHits(*extra_hits)
    v = ends - starts
    length = np.sqrt((v * v).sum(axis=1))
    direction = v / np.maximum(length, 1e-12)[:, None]
    if length.min() <= 1e-12:
        direction[length <= 1e-12] = (0.0, 0.0, 1.0)
    origin = starts - back * direction if back else starts
    reach = float(length.max()) + back
    extra = None
    if rays is None:
        hits = backend.cast_rays(origin, direction, reach, cloth)
    else:
        both = backend.cast_rays(
            np.concatenate([origin, rays[0]]),
            np.concatenate([direction, rays[1]]),
            max(reach, rays[2]),
            cloth,
        )
        hits = RayHits(both.distance[:n], both.body[:n], both.point[:n], both.normal[:n])
        far = both.distance[n:]
        far = np.where(far <= rays[2], far, np.inf)
        extra = RayHits(far, both.body[n:], both.point[n:], both.normal[n:])
    along = hits.distance - back
    # Entered (a face turned toward the ray) before the end; false for misses (inf) and
    # for segments of no length.
    blocked = (along < length - tolerance) & ((hits.normal * direction).sum(axis=1) < 0.0)
    blocked &= length > 1e-12
    if not blocked.any():
        return Path(blocked, length, ends, hits.body, hits.normal, direction, length), extra
    distance = np.where(blocked, np.maximum(along, 0.0), length)
    point = ends.copy()
    point[blocked] = starts[blocked] + direction[blocked] * distance[blocked, None]
    return Path(blocked, distance, point, hits.body, hits.normal, direction, length), extra


def find_footholds(
    backend: Backend,
    nominal: np.ndarray,
    up: np.ndarray,
    toward_body: np.ndarray,
    inward: np.ndarray,
    hips: np.ndarray,
    reach: np.ndarray,
    span: float,
    preferred_bodies: np.ndarray,
    distance_first: np.ndarray | None = None,
    clearance: float = 0.0,
) -> Footholds:
    """Footholds near `nominal` (N, 3) for legs whose hips are at `hips`, reaching `reach`.

    `toward_body` (N, 3) are unit vectors, normal to up, from each point to the midline. A
    fan's hit may lie at most `inward` (N,) toward the midline from its point: as far as the
    midline and a little past it (a narrow support under the body), not across the body to
    where the other side's feet stand (a foot over a board's seam, whose tilted rays reach
    the board under the body). Rays start `span` above each point, or short of it by
    `clearance` (a foot's radius) in front of the first face between the hip and there.
    Legs flagged in `distance_first` (their last hold was a thread or a blade, which rays
    miss) first try the nearest-support query within `span` of their point, before any ray.
    """
    n = len(nominal)
    geometry = backend.foothold_tables()
    if geometry is not None:
        f64 = np.float64
        found, point, body, by_distance = kernel("footholds", "find")(
            np.ascontiguousarray(nominal, f64), np.ascontiguousarray(up, f64),
            np.ascontiguousarray(toward_body, f64), np.ascontiguousarray(inward, f64),
            np.ascontiguousarray(hips, f64),
            np.ascontiguousarray(reach, f64), float(span),
            np.ascontiguousarray(preferred_bodies, np.int64),
            np.zeros(n, bool) if distance_first is None else np.ascontiguousarray(distance_first),
            float(clearance), FAN_COS_SIN, *geometry,
        )  # fmt: skip
        return Footholds(found, point, body, by_distance)
    out = Footholds(np.zeros(n, bool), nominal.copy(), np.zeros(n, int), np.zeros(n, bool))
    origin = nominal + up * span
    down = np.broadcast_to(-up, origin.shape)
    # Legs whose last hold was found by distance try that first, within `span` (anything
    # farther is left to the rays, then to the full-reach query, as for the others).
    near, where, which = np.zeros(0, dtype=int), np.zeros((0, 3)), np.zeros(0, dtype=int)
    if distance_first is not None and distance_first.any():
        first = np.nonzero(distance_first)[0]
        found, where, which = backend.nearest_support_points(nominal[first], span)
        found &= _within(where, hips[first], reach[first])
        near, where, which = first[found], where[found], which[found]
    rays = np.ones(n, dtype=bool)
    rays[near] = False
    # One query: each ray origin seen from its hip (it must lie on the hip's side of every
    # surface), each nearest point seen from its ray origin, and the rays straight down.
    path, cast = _entry_and_rays(
        backend,
        np.concatenate([hips, origin[near]]),
        np.concatenate([origin, where]),
        np.concatenate([np.zeros(n), np.full(len(near), clearance)]),
        0.0,
        (origin[rays], down[rays], 2.0 * span),
    )
    assert cast is not None
    below = RayHits(np.full(n, np.inf), np.zeros(n, dtype=int), origin.copy(), np.zeros((n, 3)))
    _fill(below, rays, cast)
    entry, seen = path.take(slice(0, n)), path.take(slice(n, None))
    if entry.blocked.any():
        # Pulled back in front of the face; their nearest points are seen from there again.
        b = entry.blocked
        pulled = np.maximum(entry.distance[b] - clearance, 0.5 * entry.distance[b])
        origin[b] = hips[b] + entry.direction[b] * pulled[:, None]
        moved = b[near]
        if moved.any():
            again = first_entry(backend, origin[near[moved]], where[moved], clearance)
            seen = _replace(seen, moved, again)
    if len(near):
        _take_nearest(out, near, where, which, seen, hips, reach)
    looking = np.nonzero(~out.found)[0]
    if len(looking):
        # Rays down from the origins pulled back, and for nearest points that failed.
        stale = looking[~rays[looking] | entry.blocked[looking]]
        if len(stale):
            _fill(below, stale, backend.cast_rays(origin[stale], down[stale], 2.0 * span))
        q = _Query(nominal, origin, up, toward_body, inward, hips, reach, span, preferred_bodies)
        _by_rays(backend, q, looking, out, below)
        missing = np.nonzero(~out.found)[0]
        if len(missing):
            _nearest(backend, q, missing, out, clearance)
    out.point[~out.found] = nominal[~out.found]
    return out


def _fill(hits: RayHits, rows: np.ndarray, new: RayHits) -> None:
    """Write `new` into rows `rows` (an index or a mask) of `hits`."""
    hits.distance[rows], hits.body[rows] = new.distance, new.body
    hits.point[rows], hits.normal[rows] = new.point, new.normal


def _replace(path: Path, rows: np.ndarray, new: Path) -> Path:
    """`path` with its segments `rows` (a mask) replaced by `new`."""
    fields = []
    for old, value in zip(
        (path.blocked, path.distance, path.point, path.body, path.normal, path.direction,
         path.length),
        (new.blocked, new.distance, new.point, new.body, new.normal, new.direction,
         new.length),
        strict=True,
    ):  # fmt: skip
        old = old.copy()
        old[rows] = value
        fields.append(old)
    return Path(*fields)


def _take_nearest(
    out: Footholds,
    legs: np.ndarray,
    where: np.ndarray,
    which: np.ndarray,
    seen: Path,
    hips: np.ndarray,
    reach: np.ndarray,
) -> None:
    """Nearest support points `where` (on bodies `which`) as footholds of rows `legs`: a
    point its ray origin sees only through another face (the far side of a pole, a blade
    behind a blade) gives way to that face, if it is within reach."""
    where, which = where.copy(), which.copy()
    ok = np.ones(len(legs), dtype=bool)
    if seen.blocked.any():
        b = seen.blocked
        where[b], which[b] = seen.point[b], seen.body[b]
        ok[b] = _within(where[b], hips[legs[b]], reach[legs[b]])
    idx = legs[ok]
    out.found[idx], out.by_distance[idx] = True, True
    out.point[idx], out.body[idx] = where[ok], which[ok]


@dataclass(frozen=True)
class _Query:
    nominal: np.ndarray
    origin: np.ndarray  # (N, 3) where the rays start: on the creature's side of any surface
    up: np.ndarray
    toward_body: np.ndarray
    inward: np.ndarray
    hips: np.ndarray
    reach: np.ndarray
    span: float
    preferred_bodies: np.ndarray


def _facing(normal: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Hits on faces that face their ray (not the far wall of a solid it started in)."""
    return (normal * direction).sum(axis=-1) < 0.0


def _by_rays(backend: Backend, q: _Query, legs: np.ndarray, out: Footholds, below: RayHits) -> None:
    """Straight down (cast with the origins' check), then each leg's whole fan in one
    query: the best ray hits a preferred body, then is the least tilted. Fills rows `legs`
    of `out` it finds."""
    origin = q.origin[legs]
    hips, reach = q.hips[legs], q.reach[legs]
    hits = RayHits(below.distance[legs], below.body[legs], below.point[legs], below.normal[legs])
    hit = np.isfinite(hits.distance) & _within(hits.point, hips, reach)
    hit &= hits.normal @ q.up > 0.0  # a face toward the ray, not a solid's far wall
    out.found[legs[hit]] = True
    out.point[legs[hit]], out.body[legs[hit]] = hits.point[hit], hits.body[hit]
    looking = np.nonzero(~hit)[0]
    if not len(looking):
        return
    toward = q.toward_body[legs[looking]]
    dirs = toward[:, None] * FAN_COS_SIN[None, :, 1:2] - q.up * FAN_COS_SIN[None, :, 0:1]
    fan = backend.cast_fans(origin[looking], dirs, 4.0 * q.span)
    close = np.isfinite(fan.distance) & _facing(fan.normal, dirs)
    close &= _within(fan.point, hips[looking, None], reach[looking, None])
    nominal, inward = q.nominal[legs[looking]], q.inward[legs[looking]]
    close &= ((fan.point - nominal[:, None]) * toward[:, None]).sum(axis=-1) <= inward[:, None]
    rank = np.arange(len(FAN_DEGREES))
    preferred = (fan.body[..., None] == q.preferred_bodies).any(axis=-1)
    score = np.where(close, np.where(preferred, rank, rank + len(FAN_DEGREES)), np.inf)
    pick = np.argmin(score, axis=1)
    rows = np.arange(len(looking))
    good = close[rows, pick]
    idx = legs[looking[good]]
    out.found[idx] = True
    out.point[idx], out.body[idx] = fan.point[rows, pick][good], fan.body[rows, pick][good]


def _nearest(
    backend: Backend, q: _Query, legs: np.ndarray, out: Footholds, clearance: float
) -> None:
    """The nearest narrow support point within reach, for rows `legs` of `out` (seen from
    its ray origin, as `_take_nearest` says)."""
    near, where, which = backend.nearest_support_points(q.nominal[legs], float(q.reach[legs].max()))
    near &= _within(where, q.hips[legs], q.reach[legs])
    if near.any():
        rows = legs[near]
        seen = first_entry(backend, q.origin[rows], where[near], clearance)
        _take_nearest(out, rows, where[near], which[near], seen, q.hips, q.reach)
