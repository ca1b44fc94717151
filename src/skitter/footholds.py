"""Finding where a foot can land: straight down first, then a fan of rays toward the body,
then the nearest narrow support.

A swing's nominal end can lie over nothing (beside a thread, off a branch's flank, over a
gap). Rather than grope blindly, the foot looks along -up, and where that finds nothing
within reach it tries rays tilted ever more toward the body's midline, which find the flank
of a narrow support. Hits on a body the other feet already stand on are preferred. A thread
is too thin for rays to find, so last comes a distance query: the nearest point of any
narrow support (capsule, cylinder) within the leg's reach.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skitter.backend.interface import Backend

__all__ = ["FAN_DEGREES", "Footholds", "find_footholds"]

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
) -> Footholds:
    """Footholds near `nominal` (N, 3) for legs whose hips are at `hips`, reaching `reach`.

    `toward_body` (N, 3) are unit vectors, normal to up, from each point to the midline.
    Rays start `span` above each point. Legs flagged in `distance_first` (their last hold
    was a thread or a blade, which rays miss) first try the nearest-support query within
    `span` of their point, before any ray.
    """
    q = _Query(nominal, up, toward_body, hips, reach, span, preferred_bodies)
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
    up: np.ndarray
    toward_body: np.ndarray
    hips: np.ndarray
    reach: np.ndarray
    span: float
    preferred_bodies: np.ndarray


def _by_rays(backend: Backend, q: _Query, legs: np.ndarray, out: Footholds) -> None:
    """Straight down, then each leg's whole fan in one query: the best ray hits a
    preferred body, then is the least tilted. Fills rows `legs` of `out` it finds."""
    origin = q.nominal[legs] + q.up * q.span
    hips, reach = q.hips[legs], q.reach[legs]
    down = np.empty_like(origin)
    down[:] = -q.up
    hits = backend.cast_rays(origin, down, 2.0 * q.span)
    hit = np.isfinite(hits.distance) & _within(hits.point, hips, reach)
    out.found[legs[hit]] = True
    out.point[legs[hit]], out.body[legs[hit]] = hits.point[hit], hits.body[hit]
    looking = np.nonzero(~hit)[0]
    if not len(looking):
        return
    toward = q.toward_body[legs[looking]]
    dirs = toward[:, None] * _FAN[None, :, 1:2] - q.up * _FAN[None, :, 0:1]
    fan = backend.cast_fans(origin[looking], dirs, 4.0 * q.span)
    close = np.isfinite(fan.distance)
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
    point, if given), for rows `legs` of `out`."""
    limit = float(q.reach[legs].max()) if max_distance is None else max_distance
    near, where, which = backend.nearest_support_points(q.nominal[legs], limit)
    near &= _within(where, q.hips[legs], q.reach[legs])
    idx = legs[near]
    out.found[idx], out.by_distance[idx] = True, True
    out.point[idx], out.body[idx] = where[near], which[near]
