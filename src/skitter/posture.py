"""Posture control: the body pose follows the feet (method.md, 'legs first, body follows')."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from skitter.geometry import cross, frame_from_forward_up, unit

__all__ = ["FootLayout", "Posture", "PostureFilter", "posture_from_feet", "ring_order"]


class _KeptFrame:
    """`Posture.rotation`: made at its first read and kept in the posture's `__dict__`, as
    `functools.cached_property` does but without the lock Python 3.11's takes at every
    first read (postures are made, and read, every tick)."""

    def __get__(self, posture: Posture, owner: type | None = None) -> np.ndarray:
        frame = posture.frame
        if frame is None:
            frame = frame_from_forward_up(posture.forward, posture.up)
        posture.__dict__["rotation"] = frame  # read from there from now on
        return frame


@dataclass(frozen=True)
class Posture:
    position: np.ndarray  # (3,)
    forward: np.ndarray  # (3,) unit, orthogonal to up
    up: np.ndarray  # (3,) unit
    # 1 where the standing feet lie on a line (a thread), 0 where they span a footprint.
    line_weight: float = 0.0
    frame: np.ndarray | None = None  # `rotation`, where the maker already has it

    rotation = _KeptFrame()  # (3, 3), columns forward, left, up: `frame`, or made from these


def ring_order(side: np.ndarray, pair: np.ndarray) -> np.ndarray:
    """Leg indices around the footprint: left legs front to rear, then right rear to front.

    Seen from above with the creature upright this runs counter-clockwise, so the feet's
    triangles have normals pointing away from the support whatever the support's tilt.
    """
    left = np.nonzero(side > 0)[0]
    right = np.nonzero(side < 0)[0]
    return np.concatenate([left[np.argsort(pair[left])], right[np.argsort(-pair[right])]])


class FootLayout:
    """What the posture rule needs to know about the legs, worked out once."""

    def __init__(self, side: np.ndarray, pair: np.ndarray) -> None:
        self.ring = ring_order(side, pair)
        self.ring_next = np.roll(self.ring, -1)
        n_pairs = int(pair.max()) + 1
        pair_weight = np.linspace(1.0, -1.0, n_pairs) if n_pairs > 1 else np.zeros(1)
        # forward = sum over pairs of weight * midpoint = this per-leg weight @ feet
        self.forward_weights = 0.5 * pair_weight[pair]


def posture_from_feet(
    feet: np.ndarray,
    layout: FootLayout,
    body_height: float,
    fallback_forward: np.ndarray,
    fallback_up: np.ndarray | None = None,
    standing: np.ndarray | None = None,
) -> Posture:
    """Target pose from foot positions (L, 3), unfiltered.

    position = mean of the feet + body_height along up;
    forward = from the rear left/right midpoints to the front ones (front pairs weigh +1,
    rear pairs -1, linearly in between);
    up = mean unit normal of the triangles (centroid, foot i, foot i+1) around the footprint
    of the standing feet (all feet if no mask, or fewer than three stand).

    Standing feet (the `standing` mask) nearly on one line, left and right feet together on a
    thread, leave the roll about that line undefined; a sagging line would even tip those
    normals onto its own vertical plane. Given `fallback_up` (the up to keep), such a
    footprint keeps that up, turned only to stay normal to the line. It is blended in as the
    standing feet's width falls from 20% to 10% of their spread (`_line_weight`).
    """
    centre = feet.sum(axis=0) * (1.0 / len(feet))  # cheaper than mean() on small arrays
    forward = layout.forward_weights @ feet
    ring = layout.ring
    enough = standing is None or int(np.count_nonzero(standing)) >= 3
    if standing is not None and enough:
        ring = ring[standing[ring]]
    on = feet[ring]
    around = on - on.sum(axis=0) * (1.0 / len(on))  # about the standing feet's centre
    line_weight = 0.0
    if fallback_up is not None and enough:
        line_weight = _line_weight(around, fallback_up, fallback_forward)
    up = np.zeros(3)
    if line_weight < 1.0:
        following = np.concatenate((around[1:], around[:1]))
        normals = cross(around, following)
        area = np.sqrt((normals * normals).sum(axis=-1))
        good = area > 1e-12 * max(1.0, float(area.max()))
        up = (1.0 - line_weight) * unit((normals[good] / area[good, None]).sum(axis=0))
    if line_weight > 0.0:
        assert fallback_up is not None
        along = unit(forward)
        up = up + line_weight * unit(fallback_up - float(fallback_up @ along) * along)
    up = unit(up)
    forward = forward - float(forward @ up) * up
    if float(forward @ forward) < 1e-18:
        forward = fallback_forward - float(fallback_forward @ up) * up
    return Posture(centre + body_height * up, unit(forward), up, line_weight)


def _line_weight(rel: np.ndarray, up: np.ndarray, forward: np.ndarray) -> float:
    """1 where the standing feet (`rel`, about their centre) lie on a line, 0 where they span
    a footprint, smooth between.

    The footprint's width is how far the standing feet stray sideways from the best straight
    line through them (seen from above), over their spread: a bent or swinging thread still
    counts as a line. Under 10% it is a line, over 20% a footprint.
    """
    # Coordinates along the line and to its side (left = up x forward), in one product.
    axes = np.empty((3, 2))
    axes[:, 0] = forward
    axes[:, 1] = (
        up[1] * forward[2] - up[2] * forward[1],
        up[2] * forward[0] - up[0] * forward[2],
        up[0] * forward[1] - up[1] * forward[0],
    )
    coords = rel @ axes
    gram = coords.T @ coords
    aa, a_s, ss = float(gram[0, 0]), float(gram[0, 1]), float(gram[1, 1])
    left2 = float(axes[:, 1] @ axes[:, 1])
    # Least squares: the sideways offsets left over after the best slope along the line.
    residual = max(ss - a_s * a_s / max(aa, 1e-18), 0.0) / max(left2, 1e-18)
    width = math.sqrt(residual / max(float((rel * rel).sum()), 1e-18))
    u = min(max((width - 0.10) / 0.10, 0.0), 1.0)
    return 1.0 - u * u * (3.0 - 2.0 * u)  # smoothstep


class PostureFilter:
    """EMA low-pass on position, forward and up, re-orthonormalised after each update.

    Its state is one (3, 3) array (rows: position, forward, up), so the compiled
    `kernels.posture.follow_feet` can update it in place."""

    def __init__(self, factor: float) -> None:
        if not 0.0 < factor <= 1.0:
            raise ValueError("the posture filter's factor must be in (0, 1]")
        self.factor = factor
        self.state = np.zeros((3, 3))

    def reset(self, p: Posture) -> Posture:
        self.state[0], self.state[1], self.state[2] = p.position, p.forward, p.up
        return p

    def raise_by(self, height: float) -> Posture:
        """Move the filtered pose `height` along its up (keeping a body off a support that
        rose into it) and return it."""
        s = self.state
        s[0] = s[0] + height * unit(s[2])
        return self._pose()

    def update(self, p: Posture) -> Posture:
        s, k = self.state, self.factor
        s[0] = s[0] + k * (p.position - s[0])
        s[1] = s[1] + k * (p.forward - s[1])
        s[2] = s[2] + k * (p.up - s[2])
        return self._pose()

    def _pose(self) -> Posture:
        """The filtered pose, its forward and up re-orthonormalised."""
        s = self.state
        up = unit(s[2])
        fwd = unit(s[1] - s[1].dot(up) * up)
        return Posture(s[0].copy(), fwd, up)
