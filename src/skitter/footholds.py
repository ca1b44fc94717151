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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skitter.backend.interface import Backend, RayHits

__all__ = ["FAN_DEGREES", "Footholds", "Path", "find_footholds", "first_entry"]

FAN_DEGREES = (25.0, 45.0, 60.0, 72.0, 82.0)
_FAN = np.stack([np.cos(np.radians(FAN_DEGREES)), np.sin(np.radians(FAN_DEGREES))], axis=1)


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


def first_entry(
    backend: Backend,
    starts: np.ndarray,
    ends: np.ndarray,
    tolerance: float,
    back: float = 0.0,
) -> Path:
    """Where each segment `starts` → `ends` (N, 3) first enters a support through a face
    that faces it, in one engine query. A face within `tolerance` of the end is the end's
    own surface, not a block. `back` starts each ray that far behind its start, so that a
    start lying on a surface (a foot just lifting off it) still sees that surface if the
    segment goes into it. A ray whose first face is one it leaves (it starts inside a
    solid) is not blocked."""
    return _entry_and_rays(backend, starts, ends, tolerance, back)[0]


def _entry_and_rays(
    backend: Backend,
    starts: np.ndarray,
    ends: np.ndarray,
    tolerance: float,
    back: float = 0.0,
    rays: tuple[np.ndarray, np.ndarray, float] | None = None,
) -> tuple[Path, RayHits | None]:
    """`first_entry`, and in the same engine query the `rays` (origins, directions,
    length), whose hits come back as `cast_rays` gives them, misses beyond the length
    included as misses."""
    n = len(starts)
    v = ends - starts
    length = np.sqrt((v * v).sum(axis=1))
    direction = v / np.maximum(length, 1e-12)[:, None]
    if length.min() <= 1e-12:
        direction[length <= 1e-12] = (0.0, 0.0, 1.0)
    origin = starts - back * direction if back else starts
    reach = float(length.max()) + back
    extra = None
    if rays is None:
        hits = backend.cast_rays(origin, direction, reach)
    else:
        both = backend.cast_rays(
            np.concatenate([origin, rays[0]]),
            np.concatenate([direction, rays[1]]),
            max(reach, rays[2]),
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
    hips: np.ndarray,
    reach: np.ndarray,
    span: float,
    preferred_bodies: np.ndarray,
    distance_first: np.ndarray | None = None,
    clearance: float = 0.0,
) -> Footholds:
    """Footholds near `nominal` (N, 3) for legs whose hips are at `hips`, reaching `reach`.

    `toward_body` (N, 3) are unit vectors, normal to up, from each point to the midline.
    Rays start `span` above each point, or short of it by `clearance` (a foot's radius) in
    front of the first face between the hip and there. Legs flagged in `distance_first`
    (their last hold was a thread or a blade, which rays miss) first try the
    nearest-support query within `span` of their point, before any ray.
    """
    # The rays' origins, on the hips' side of every surface, checked in one query with
    # the rays straight down from them; the few origins pulled back look down again.
    origin = nominal + up * span
    down = np.broadcast_to(-up, origin.shape)
    path, below = _entry_and_rays(backend, hips, origin, 0.0, 0.0, (origin, down, 2.0 * span))
    assert below is not None
    if path.blocked.any():
        b = path.blocked
        pulled = np.maximum(path.distance[b] - clearance, 0.5 * path.distance[b])
        origin[b] = hips[b] + path.direction[b] * pulled[:, None]
        again = backend.cast_rays(origin[b], down[b], 2.0 * span)
        below = RayHits(
            *(f.copy() for f in (below.distance, below.body, below.point, below.normal))
        )
        below.distance[b], below.body[b] = again.distance, again.body
        below.point[b], below.normal[b] = again.point, again.normal
    q = _Query(
        nominal, origin, up, toward_body, hips, reach, span, preferred_bodies, clearance, below
    )
    n = len(nominal)
    out = Footholds(np.zeros(n, bool), nominal.copy(), np.zeros(n, int), np.zeros(n, bool))
    if distance_first is not None and distance_first.any():
        # Only what lies as close as the rays would look (within `span`): anything farther
        # is left to the rays first, then to the full-reach query as usual.
        first = np.nonzero(distance_first)[0]
        _nearest(backend, q, first, out, span)
    looking = np.nonzero(~out.found)[0]
    if len(looking):
        _by_rays(backend, q, looking, out)
    missing = np.nonzero(~out.found)[0]
    if len(missing):
        _nearest(backend, q, missing, out, None)
    out.point[~out.found] = nominal[~out.found]
    return out


@dataclass(frozen=True)
class _Query:
    nominal: np.ndarray
    origin: np.ndarray  # (N, 3) where the rays start: on the creature's side of any surface
    up: np.ndarray
    toward_body: np.ndarray
    hips: np.ndarray
    reach: np.ndarray
    span: float
    preferred_bodies: np.ndarray
    clearance: float
    below: RayHits  # (N,) the rays straight down from each origin


def _facing(normal: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Hits on faces that face their ray (not the far wall of a solid it started in)."""
    return (normal * direction).sum(axis=-1) < 0.0


def _by_rays(backend: Backend, q: _Query, legs: np.ndarray, out: Footholds) -> None:
    """Straight down (cast with the origins' check), then each leg's whole fan in one
    query: the best ray hits a preferred body, then is the least tilted. Fills rows `legs`
    of `out` it finds."""
    origin = q.origin[legs]
    hips, reach = q.hips[legs], q.reach[legs]
    b = q.below
    hits = RayHits(b.distance[legs], b.body[legs], b.point[legs], b.normal[legs])
    hit = np.isfinite(hits.distance) & _within(hits.point, hips, reach)
    hit &= hits.normal @ q.up > 0.0  # a face toward the ray, not a solid's far wall
    out.found[legs[hit]] = True
    out.point[legs[hit]], out.body[legs[hit]] = hits.point[hit], hits.body[hit]
    looking = np.nonzero(~hit)[0]
    if not len(looking):
        return
    toward = q.toward_body[legs[looking]]
    dirs = toward[:, None] * _FAN[None, :, 1:2] - q.up * _FAN[None, :, 0:1]
    fan = backend.cast_fans(origin[looking], dirs, 4.0 * q.span)
    close = np.isfinite(fan.distance) & _facing(fan.normal, dirs)
    close &= _within(fan.point, hips[looking, None], reach[looking, None])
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
    backend: Backend, q: _Query, legs: np.ndarray, out: Footholds, max_distance: float | None
) -> None:
    """The nearest narrow support point within reach (and `max_distance` of the nominal
    point, if given), for rows `legs` of `out`. A point seen from its ray origin only
    through another face (the far side of a pole, a blade behind a blade) gives way to that
    face, if it is within reach."""
    limit = float(q.reach[legs].max()) if max_distance is None else max_distance
    near, where, which = backend.nearest_support_points(q.nominal[legs], limit)
    near &= _within(where, q.hips[legs], q.reach[legs])
    if near.any():
        rows = np.nonzero(near)[0]
        path = first_entry(backend, q.origin[legs[rows]], where[rows], q.clearance)
        if path.blocked.any():
            swap = rows[path.blocked]
            where[swap], which[swap] = path.point[path.blocked], path.body[path.blocked]
            near[swap] = _within(where[swap], q.hips[legs[swap]], q.reach[legs[swap]])
    idx = legs[near]
    out.found[idx], out.by_distance[idx] = True, True
    out.point[idx], out.body[idx] = where[near], which[near]
