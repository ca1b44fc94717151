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
    n = len(nominal)
    found = np.zeros(n, dtype=bool)
    point, body = nominal.copy(), np.zeros(n, dtype=int)
    by_distance = np.zeros(n, dtype=bool)
    tried = np.zeros(n, dtype=bool)
    if distance_first is not None and distance_first.any():
        # Only what lies as close as the rays would look (within `span`): anything farther
        # is left to the rays first, then to the full-reach query as usual.
        first = np.nonzero(distance_first)[0]
        _nearest(backend, nominal, hips, reach, first, found, point, body, by_distance, span)
        tried[first] = found[first]
    looking = np.nonzero(~found)[0]
    if len(looking):
        _by_rays(backend, nominal[looking], up, toward_body[looking], hips[looking],
                 reach[looking], span, preferred_bodies, looking, found, point, body)  # fmt: skip
    missing = np.nonzero(~found & ~tried)[0]
    if len(missing):
        _nearest(backend, nominal, hips, reach, missing, found, point, body, by_distance)
    point[~found] = nominal[~found]
    return Footholds(found, point, body, by_distance)


def _by_rays(
    backend: Backend,
    nominal: np.ndarray,
    up: np.ndarray,
    toward_body: np.ndarray,
    hips: np.ndarray,
    reach: np.ndarray,
    span: float,
    preferred_bodies: np.ndarray,
    legs: np.ndarray,
    found: np.ndarray,
    point: np.ndarray,
    body: np.ndarray,
) -> None:
    """Straight down, then each leg's whole fan in one query: the best ray hits a
    preferred body, then is the least tilted. Fills rows `legs` of the outputs it finds."""
    origin = nominal + up * span
    down = np.empty_like(origin)
    down[:] = -up
    hits = backend.cast_rays(origin, down, 2.0 * span)
    down = np.isfinite(hits.distance) & _within(hits.point, hips, reach)
    found[legs[down]] = True
    point[legs[down]], body[legs[down]] = hits.point[down], hits.body[down]
    looking = np.nonzero(~down)[0]
    if not len(looking):
        return
    dirs = toward_body[looking, None] * _FAN[None, :, 1:2] - up * _FAN[None, :, 0:1]
    fan = backend.cast_fans(origin[looking], dirs, 4.0 * span)
    close = np.isfinite(fan.distance)
    close &= _within(fan.point, hips[looking, None], reach[looking, None])
    rank = np.arange(len(FAN_DEGREES))
    preferred = (fan.body[..., None] == preferred_bodies).any(axis=-1)
    score = np.where(close, np.where(preferred, rank, rank + len(FAN_DEGREES)), np.inf)
    pick = np.argmin(score, axis=1)
    rows = np.arange(len(looking))
    hit = close[rows, pick]
    idx = legs[looking[hit]]
    found[idx] = True
    point[idx], body[idx] = fan.point[rows, pick][hit], fan.body[rows, pick][hit]


def _nearest(
    backend: Backend,
    nominal: np.ndarray,
    hips: np.ndarray,
    reach: np.ndarray,
    legs: np.ndarray,
    found: np.ndarray,
    point: np.ndarray,
    body: np.ndarray,
    by_distance: np.ndarray,
    max_distance: float | None = None,
) -> None:
    """The nearest narrow support point within reach (and `max_distance` of the nominal
    point, if given), for rows `legs` of the outputs."""
    limit = float(reach[legs].max()) if max_distance is None else max_distance
    near, where, which = backend.nearest_support_points(nominal[legs], limit)
    near &= _within(where, hips[legs], reach[legs])
    idx = legs[near]
    found[idx], by_distance[idx] = True, True
    point[idx], body[idx] = where[near], which[near]
