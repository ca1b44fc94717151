"""Round a thin slab's edge (`control.over_edges`): a table top's edge onto its underside.

Going round a wall's top edge, up turns as the feet move onto the new face (posture follows
the feet). Over a slab a few centimetres thick it cannot: the feet stand on the top, the
edge face and the underside at once, a slab's thickness apart, and the triangles between
them fold over the slab, so the up they give stays near the top's. So from the first tick
the planted feet stand on opposite faces of one box until every planted foot is on one
face, the target is set from the slab itself, latched on that first tick (`_Fold`):

- up turns about the edge's line from the top's normal toward the edge face's, by the share
  of the planted feet gone round (`FOLD_GAIN` × their mean of 0 on the top, 1/2 on the
  edge face and 1 on the underside, × 180°), never back;
- forward turns with it about the same line, so the heading across the edge is kept;
- the body's centre is kept a body height off the slab (pushed out along up).

The posture filter follows that target. Every planted foot must stand on the latched box's
top, edge face or underside; anywhere else, and in every scene without `over_edges`,
nothing here runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skitter.backend.interface import Backend
from skitter.control.body import KinematicBody
from skitter.control.legs import LegState
from skitter.geometry import normalize
from skitter.posture import Posture, PostureFilter

__all__ = ["FOLD_GAIN", "SlabFold"]

# How fast up turns with the share of the planted feet gone round the edge (1: 180° once
# every planted foot is on the underside). 0.8-1.4 all go round (16 of 16 nearby starts);
# past about 1.55 the turn lets go of the top, under about 0.8 it comes too late.
FOLD_GAIN = 1.1


@dataclass
class _Fold:
    """The fold's frame, latched on its first tick: the box's top, edge face and underside
    (surfaces), the top's outward normal, the edge face's (`out`) and the edge's line
    (top_normal × out); the heading across the edge and along it (its components on `out`
    and `line` then); the angle turned so far; the box (centre, frame, half sizes)."""

    top: int
    edge: int
    under: int
    top_normal: np.ndarray
    out: np.ndarray
    line: np.ndarray
    across: float
    along: float
    angle: float
    box: tuple[np.ndarray, np.ndarray, np.ndarray]


def _box_distance(
    point: np.ndarray, centre: np.ndarray, frame: np.ndarray, size: np.ndarray
) -> float:
    """A point's distance from a box (0 inside it)."""
    local = np.abs(frame.T @ (point - centre)) - size
    return float(np.linalg.norm(np.maximum(local, 0.0)))


class SlabFold:
    """One creature's turn round a thin slab's edge (the module's docstring)."""

    def __init__(self, backend: Backend, smoothing: PostureFilter, body_height: float) -> None:
        self.backend = backend
        self.smoothing = smoothing
        self.body_height = body_height
        self.folding: _Fold | None = None

    def follow(self, legs: LegState, body: KinematicBody) -> None:
        """The tick's fold, after its posture: the target `body.target` (and the posture
        filter's state) set from the slab while the planted feet of `legs` straddle its edge."""
        planted = legs.planted
        if int(np.count_nonzero(planted)) < 3:
            return
        surfaces = legs.surface[planted]  # each planted foot's, found as it planted
        fold = self.folding
        if fold is None:
            if (surfaces == surfaces[0]).all():
                return  # one face underfoot, the usual case: no fold to start
            fold = self._start(surfaces)
            if fold is None:
                return
        on_top, on_edge = surfaces == fold.top, surfaces == fold.edge
        on_under = surfaces == fold.under
        if not (on_top | on_edge | on_under).all() or on_top.all() or on_under.all():
            self.folding = None  # round (or back): the feet's footprint sets up again
            return
        self.folding = fold
        gone = 0.5 * int(np.count_nonzero(on_edge)) + int(np.count_nonzero(on_under))
        # Every planted foot round the top's edge: up the underside's.
        share = gone / len(surfaces) if on_top.any() else 1.0
        fold.angle = max(fold.angle, np.pi * min(FOLD_GAIN * share, 1.0))
        c, sn = np.cos(fold.angle), np.sin(fold.angle)
        up = c * fold.top_normal + sn * fold.out
        forward = fold.across * (c * fold.out - sn * fold.top_normal) + fold.along * fold.line
        target, h = body.target, self.body_height
        position = target.position + h * (up - target.up)
        # Keep the centre a body height off the slab: out along up until it is.
        centre, frame, size = fold.box
        lo, hi = 0.0, 4.0 * h
        if _box_distance(position, centre, frame, size) < h:
            for _ in range(24):
                mid = 0.5 * (lo + hi)
                if _box_distance(position + mid * up, centre, frame, size) < h:
                    lo = mid
                else:
                    hi = mid
            position = position + hi * up
        k = self.smoothing.factor
        st = self.smoothing.state
        st[0] += k * (position - target.position)
        st[1] += k * (forward - target.forward)
        st[2] += k * (up - target.up)
        body.target = Posture(position, forward, up)

    def _start(self, surfaces: np.ndarray) -> _Fold | None:
        """The fold's frame if the planted feet's `surfaces` are all one box's faces and two
        of them opposite faces; else None."""
        normals = self.backend.face_normals(surfaces)
        if not np.isfinite(normals).all():
            return None
        dots = normals @ normals.T
        i, j = np.unravel_index(int(np.argmin(dots)), dots.shape)
        if float(dots[i, j]) > -0.5:
            return None
        found = self.backend.face_box(int(surfaces[i]))
        if found is None:
            return None
        centre, frame, size, first = found
        if not ((surfaces >= first) & (surfaces < first + 6)).all():
            return None
        s = self.smoothing.state
        # The top: of the two opposite faces the one the body's up is still nearer.
        if float(normals[j] @ s[2]) > float(normals[i] @ s[2]):
            i, j = j, i
        top_normal = normals[i]
        # The edge face: of the box's faces square to the top, the one the body leans and
        # heads to.
        lean = s[2] + normalize(s[1])
        lean = lean - float(lean @ top_normal) * top_normal
        best, edge, out = -np.inf, -1, np.zeros(3)
        for axis in range(3):
            if abs(float(frame[:, axis] @ top_normal)) > 0.5:
                continue
            for sign, face in ((1.0, axis), (-1.0, axis + 3)):
                score = sign * float(frame[:, axis] @ lean)
                if score > best:
                    best, edge, out = score, first + face, sign * frame[:, axis]
        line = np.cross(top_normal, out)
        heading = s[1] - float(s[1] @ top_normal) * top_normal
        if float(heading @ heading) < 1e-12:
            heading = out
        heading = normalize(heading)
        angle = float(np.arctan2(s[2] @ out, s[2] @ top_normal))
        return _Fold(
            top=int(surfaces[i]), edge=edge, under=int(surfaces[j]),
            top_normal=top_normal, out=out, line=line,
            across=float(heading @ out), along=float(heading @ line),
            angle=min(max(angle, 0.0), np.pi), box=(centre, frame, size),
        )  # fmt: skip
