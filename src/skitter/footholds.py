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


def find_footholds(
    backend: Backend,
    nominal: np.ndarray,
    up: np.ndarray,
    toward_body: np.ndarray,
    hips: np.ndarray,
    reach: np.ndarray,
    span: float,
    preferred_bodies: np.ndarray,
) -> Footholds:
    """Footholds near `nominal` (N, 3) for legs whose hips are at `hips`, reaching `reach`.

    `toward_body` (N, 3) are unit vectors, normal to up, from each point to the midline.
    Rays start `span` above each point.
    """
    origin = nominal + up * span
    hits = backend.cast_rays(origin, np.broadcast_to(-up, origin.shape), 2.0 * span)
    found = np.isfinite(hits.distance) & _within(hits.point, hips, reach)
    point, body = hits.point.copy(), hits.body.copy()
    looking = np.nonzero(~found)[0]
    if len(looking):
        # Each such leg's whole fan in one query; the best ray hits a preferred body, then
        # is the least tilted.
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
        idx = looking[hit]
        found[idx], point[idx], body[idx] = (
            True,
            fan.point[rows, pick][hit],
            fan.body[rows, pick][hit],
        )
    missing = np.nonzero(~found)[0]
    if len(missing):
        near, where, which = backend.nearest_support_points(nominal[missing], float(reach.max()))
        near &= _within(where, hips[missing], reach[missing])
        idx = missing[near]
        found[idx], point[idx], body[idx] = True, where[near], which[near]
    point[~found] = nominal[~found]
    return Footholds(found, point, body)
