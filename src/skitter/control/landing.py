"""Where a swing comes down: the foothold found near its end, or, past a gap, along its stride.

Every function here queries the supports (through `footholds.find_footholds` and ray casts,
compiled or by the engine); the results land in the leg state (`hold_*`, `held_by_distance`,
`touch_adjust`).
"""

from __future__ import annotations

import numpy as np

from skitter.backend.interface import Backend
from skitter.control.legs import LegState
from skitter.control.params import StepParams
from skitter.footholds import FAN_COS_SIN, Footholds, find_footholds
from skitter.kernels import kernel
from skitter.kinematics import LegChains
from skitter.posture import Posture

__all__ = ["Landing"]

# Over edges (`control.over_edges`, `Landing._over_edges`), in units of the search's span
# (a step height plus the search depth): how far below a swing end's plane the rays back
# around a convex edge start, in the order tried; how far ahead of a foothold its face may
# end for the foot to go around already. And how much of its reach a leg may stretch to a
# foothold across an edge.
_AROUND = np.array([1.0, 0.5, 1.5, 2.0])
_AHEAD = 1.5
_COMFORT = 0.9
# Where a swing's end finds no foothold: shifts along the stride tried in turn, in units of
# half the leg's length, nearest first, ahead before behind (behind first, a creature can
# stall at a gap's edge, stepping back onto the side it stands on).
_GAP_SHIFTS = np.array([1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6, -6, 7, -7, 8, -8]) / 8.0


class Landing:
    """Foothold searches for legs' swing ends, in the frame of a posture."""

    def __init__(
        self, backend: Backend, chains: LegChains, params: StepParams, over_edges: bool = False
    ) -> None:
        self.backend = backend
        # `control.over_edges`: every search is settled here too (`settle`), which looks
        # ahead for a face rising across a concave edge and back around a convex one.
        self.over_edges = over_edges
        # The swing (its `swing_start`) in which each leg took a foothold across an edge,
        # and that foothold: the later searches of the swing keep it (`_over_edges`).
        self.crossed_in = np.full(chains.n_legs, np.nan)
        self.crossed_point = np.zeros((chains.n_legs, 3))
        self.crossed_body = np.zeros(chains.n_legs, dtype=int)
        self.chains = chains
        self.params = params
        # The search and its gap check in one compiled call (kernels/landing.py), and the
        # arrays as it was built for; None: the numpy steps below, its reference.
        self.compiled_aim = kernel("landing", "aim") if backend.compiled else None
        self.side = np.ascontiguousarray(chains.side, np.float64)
        self.reach = np.ascontiguousarray(params.reach, np.float64)
        # Legs whose last search found no foothold ahead along their stride, not even
        # across a gap: a drop may lie ahead (edge.py reads and clears it).
        self.none_ahead = np.zeros(chains.n_legs, dtype=bool)
        self.any_none_ahead = False  # any of them: one attribute read for the tick to ask

    def _inward(
        self, which: np.ndarray, nominal: np.ndarray, toward: np.ndarray, p: Posture
    ) -> np.ndarray:
        """How far toward the midline a tilted ray's foothold may lie from each nominal
        point (find_footholds `inward`): to the midline, plus half the hip's offset from it."""
        own_side = np.maximum(-((nominal - p.position) * toward).sum(axis=1), 0.0)
        return own_side + 0.5 * np.abs(self.chains.attach[which, 1])

    def search(
        self, legs: LegState, which: np.ndarray, nominal: np.ndarray, p: Posture
    ) -> Footholds:
        """Search near the nominal points for where legs `which` can stand (footholds.py),
        and remember what was found."""
        params = self.params
        hips = p.position + self.chains.attach[which] @ p.rotation.T
        toward = -self.chains.side[which, None] * p.rotation[:, 1]
        holds = find_footholds(
            self.backend,
            nominal,
            p.up,
            toward,
            self._inward(which, nominal, toward, p),
            hips,
            params.reach[which],
            params.step_height + params.search_depth,
            legs.anchor_body[legs.planted],  # repeats are harmless: only membership is asked
            legs.held_by_distance[which],
            params.clearance,
        )
        legs.held_by_distance[which] = holds.by_distance
        legs.hold_found[which], legs.hold_point[which] = holds.found, holds.point
        legs.hold_body[which] = holds.body
        return holds

    def aim(self, legs: LegState, which: np.ndarray, ends: np.ndarray, target: Posture) -> None:
        """Bend each swing's end onto the foothold found near its nominal end point, or,
        where there is none or it lies down in a gap (between boards, off an edge), onto
        the nearest one found along the swing's direction, ahead or behind."""
        geometry = None if self.compiled_aim is None else self.backend.foothold_tables()
        if geometry is not None:
            assert self.compiled_aim is not None
            p, params = target, self.params
            found, point, lost = self.compiled_aim(
                np.ascontiguousarray(which, np.int64), np.ascontiguousarray(ends, np.float64),
                p.position, p.rotation, p.up, self.chains.attach, self.side, self.reach,
                params.step_height, params.search_depth, params.clearance,
                legs.anchor_body[legs.planted], legs.held_by_distance, legs.hold_found,
                legs.hold_point, legs.hold_body, FAN_COS_SIN, *geometry,
            )  # fmt: skip
        else:
            holds = self.search(legs, which, ends, target)
            found, point = holds.found, holds.point
            lost = ~found | (self._in_gap(target, ends, point) & ~holds.by_distance)
        self.settle(legs, which, ends, target, found, point, lost)

    def settle(
        self,
        legs: LegState,
        which: np.ndarray,
        ends: np.ndarray,
        target: Posture,
        found: np.ndarray,
        point: np.ndarray,
        lost: np.ndarray,
    ) -> None:
        """The end of `aim`, its search done (`found`, `point`): footholds `lost` (none,
        or down in a gap) looked for along the stride; each swing bent toward its own.
        With `over_edges`, first the faces across an edge (`_over_edges`)."""
        if self.over_edges and len(which):
            found, point, lost = self._over_edges(legs, which, ends, target, found, point, lost)
        rows = np.nonzero(lost)[0]
        if len(rows):
            rows = rows[~self._foot_spans(legs, target, which[rows], ends[rows])]
        if len(rows):
            found, point = found.copy(), point.copy()
            there, where, body = self._across_gap(legs, target, which[rows], ends[rows])
            along = legs.direction[which[rows]] @ target.rotation.T
            ahead = there & (((where - ends[rows]) * along).sum(axis=1) > 0.0)
            if not ahead.all():
                self.none_ahead[which[rows[~ahead]]] = True
                self.any_none_ahead = True
            found[rows] |= there
            point[rows] = np.where(there[:, None], where, point[rows])
            moved = which[rows[there]]  # the touch-down plants on the foothold found instead
            legs.hold_found[moved], legs.hold_point[moved] = True, where[there]
            legs.hold_body[moved] = body[there]
            legs.held_by_distance[moved] = False
        legs.touch_adjust[which] = np.where(found[:, None], point - ends, 0.0)

    def _in_gap(self, p: Posture, ends: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Footholds down in a gap between broad supports: more than a step height below
        their nominal ends, on a face turned more than 60° from up (a board's end face
        below the seam), or deeper than a foot looks at all (step height plus search
        depth). A foothold on a narrow support (a thread, a blade, a pole) is where it is:
        its flank is what a foot holds."""
        depth = (ends - points) @ p.up
        h = self.params.step_height
        deep = depth > h + self.params.search_depth
        low = (depth > h) & ~deep
        if low.any():
            rows = np.nonzero(low)[0]
            down = np.broadcast_to(-p.up, (len(rows), 3))
            hits = self.backend.cast_rays(points[rows] + p.up * h, down, 2.0 * h)
            deep[rows] = ~np.isfinite(hits.distance) | (hits.normal @ p.up < 0.5)
        if deep.any():
            rows = np.nonzero(deep)[0]
            narrow, _, _ = self.backend.nearest_support_points(points[rows], self.params.clearance)
            deep[rows] = ~narrow
        return deep

    def _foot_spans(
        self, legs: LegState, p: Posture, which: np.ndarray, ends: np.ndarray
    ) -> np.ndarray:
        """Whether a surface lies within a foot's radius of each end, ahead or behind along
        the stride: then the gap there is narrower than the foot, which rests on its edge
        (the spider at scale 1 on the seams of the board bridge)."""
        along = legs.direction[which] @ p.rotation.T
        r = self.params.clearance
        probes = np.concatenate([ends + r * along, ends - r * along])
        span = self.params.step_height + self.params.search_depth
        down = np.broadcast_to(-p.up, probes.shape)
        hits = self.backend.cast_rays(probes + p.up * span, down, 2.0 * span)
        ok = np.isfinite(hits.distance) & (hits.normal @ p.up >= 0.5)
        ok &= (np.concatenate([ends, ends]) - hits.point) @ p.up <= span
        return ok.reshape(2, -1).any(axis=0)

    def _across_gap(
        self, legs: LegState, p: Posture, which: np.ndarray, ends: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Footholds (found, point, body) for legs `which` whose nominal ends `ends` have
        none: the nearest found along the stride's direction, up to half the leg's length
        ahead or behind. A gap narrower than the foot is bridged by the foot itself; one
        wider (the seams of a board bridge, for an ant-sized creature) needs a step that
        avoids it."""
        chains, params = self.chains, self.params
        n, k = len(which), len(_GAP_SHIFTS)
        along = legs.direction[which] @ p.rotation.T  # (n, 3) world
        shift = 0.5 * chains.lengths[which].sum(axis=1)[:, None] * _GAP_SHIFTS[None, :]
        candidates = (ends[:, None] + shift[..., None] * along[:, None]).reshape(-1, 3)
        rep = np.repeat(which, k)
        hips = p.position + chains.attach[rep] @ p.rotation.T
        toward = -chains.side[rep, None] * p.rotation[:, 1]
        holds = find_footholds(
            self.backend,
            candidates,
            p.up,
            toward,
            self._inward(rep, candidates, toward, p),
            hips,
            params.reach[rep],
            params.step_height + params.search_depth,
            legs.anchor_body[legs.planted],
            None,
            params.clearance,
        )
        ok = (holds.found & ~self._in_gap(p, candidates, holds.point)).reshape(n, k)
        pick = np.argmax(ok, axis=1)  # the first found: the shifts go out from the end
        rows = np.arange(n)
        return (
            ok[rows, pick],
            holds.point.reshape(n, k, 3)[rows, pick],
            holds.body.reshape(n, k)[rows, pick],
        )

    def _over_edges(
        self,
        legs: LegState,
        which: np.ndarray,
        ends: np.ndarray,
        p: Posture,
        found: np.ndarray,
        point: np.ndarray,
        lost: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Footholds across an edge (`control.over_edges`), written into the legs' holds;
        returns `found`, `point`, `lost` with them.

        Concave (the foot of a wall): a ray from each hip toward a step height above its
        nominal end, on to the leg's reach, that meets a face turned toward it, more than
        60° from up and facing the way walked (the wall rising ahead) gives the foothold on
        that face, in place of the one below. Convex (a wall's top, a table's edge): a leg
        that found nothing looks back around the edge, along its stride toward the
        creature, from points below its nominal end's plane beyond it (`_AROUND`), each
        reached from that end without passing through a face (not through a thin slab,
        from under a table's top onto its upper face): the first face turned toward such a
        ray within `_COMFORT` of the leg's reach (the top beyond a wall's edge) is its
        foothold. A leg whose face ends within `_AHEAD` ahead of the
        foothold it found (seen from its hip: not past a concave corner) goes around from
        there already, so that enough feet reach the new face for up to turn over the
        edge; it keeps its foothold where nothing is found around. A foothold taken across
        an edge is kept for the rest of its swing, while within reach. Where nothing is
        found across an edge, nothing changes: a real drop is still one (edge.py)."""
        chains, params = self.chains, self.params
        along = legs.direction[which] @ p.rotation.T
        size = np.linalg.norm(along, axis=1)
        striding = size > 1e-9  # a leg with no stride direction has no way ahead to look
        along = np.where(striding[:, None], along / np.maximum(size, 1e-12)[:, None], p.forward)
        hips = p.position + chains.attach[which] @ p.rotation.T
        reach = params.reach[which]
        aim = ends + params.step_height * p.up - hips
        aim /= np.maximum(np.linalg.norm(aim, axis=1), 1e-12)[:, None]
        hits = self.backend.cast_rays(hips, aim, float(reach.max()))
        wall = np.isfinite(hits.distance) & (hits.distance <= _COMFORT * reach)
        wall &= ((hits.normal * aim).sum(axis=1) < 0.0) & (hits.normal @ p.up < 0.5)
        wall &= (hits.normal * along).sum(axis=1) < -0.5  # it faces the way walked
        wall &= striding
        found, point, lost = found.copy(), point.copy(), lost.copy()
        if wall.any():
            found[wall], point[wall], lost[wall] = True, hits.point[wall], False
            self._hold(legs, which[wall], hits.point[wall], hits.body[wall])
        span = params.step_height + params.search_depth
        base = ends.copy()
        # A foot whose face ends just ahead of its foothold (a wall's top edge) goes around
        # the edge already, from that far ahead: nothing rises on the way there and
        # nothing lies below it...
        near = np.nonzero(found & ~wall & striding)[0]
        if len(near):
            lifted = point[near] + params.step_height * p.up
            way = self.backend.cast_rays(lifted, along[near], _AHEAD * span)
            probe = point[near] + _AHEAD * span * along[near]
            down = np.broadcast_to(-p.up, probe.shape)
            below = self.backend.cast_rays(probe + span * p.up, down, 2.0 * span)
            edge = ~np.isfinite(below.distance) & ~np.isfinite(way.distance)
            # ...and it is seen from the hip: a probe behind a face (past a concave corner,
            # below the floor ahead) is no edge.
            to = probe + params.step_height * p.up - hips[near]
            gap = np.maximum(np.linalg.norm(to, axis=1), 1e-12)
            seen = self.backend.cast_rays(hips[near], to / gap[:, None], float(gap.max()))
            edge &= ~(seen.distance < gap)
            rows = near[edge]
            base[rows] = probe[edge]
            found[rows], lost[rows] = False, True
        rows_around: list[int] = []
        rows = np.nonzero(~found & striding)[0]
        if len(rows):
            # Around: rays back toward the creature from below the plane beyond the edge
            # find the face there.
            far = float(reach[rows].max())
            # Each ray starts off the edge, below the plane: a start behind a face turned
            # toward it (through a thin slab, a table's top, onto its upper face) is no way
            # round.
            down = np.broadcast_to(-p.up, (len(rows), 3))
            below = self.backend.cast_rays(base[rows], down, float(_AROUND.max() * span))
            entered = np.isfinite(below.distance) & (below.normal @ p.up > 0.0)
            blocked = np.where(entered, below.distance, np.inf)  # aligned with `rows`
            for depth in _AROUND * span:
                back = -along[rows]
                around = self.backend.cast_rays(base[rows] - depth * p.up, back, far)
                ok = np.isfinite(around.distance) & ((around.normal * back).sum(axis=1) < 0.0)
                ok &= blocked >= depth
                d = around.point - hips[rows]
                ok &= (d * d).sum(axis=1) <= (_COMFORT * reach[rows]) ** 2
                if ok.any():
                    got = rows[ok]
                    rows_around.extend(got.tolist())
                    found[got], point[got], lost[got] = True, around.point[ok], False
                    self._hold(legs, which[got], around.point[ok], around.body[ok])
                    rows, blocked = rows[~ok], blocked[~ok]
                    if not len(rows):
                        break
        # Those sent around that found nothing there keep the foothold they had.
        back_home = np.nonzero(~found & (base != ends).any(axis=1))[0]
        if len(back_home):
            found[back_home], lost[back_home] = True, False
        # A foothold taken across an edge is kept for the rest of its swing, while within
        # reach: the searches late in a swing would otherwise flip it between the faces
        # as the body moves, and the foot would cut through the edge between them.
        start = legs.swing_start[which]
        taken = wall.copy()
        taken[rows_around] = True
        keep = self.crossed_in[which] == start
        d = self.crossed_point[which] - hips
        keep &= (d * d).sum(axis=1) <= (_COMFORT * reach) ** 2
        if keep.any():
            k = np.nonzero(keep)[0]
            found[k], point[k], lost[k] = True, self.crossed_point[which[k]], False
            self._hold(legs, which[k], point[k], self.crossed_body[which[k]])
        new = taken & ~keep
        if new.any():
            k = which[new]
            self.crossed_in[k] = start[new]
            self.crossed_point[k] = point[new]
            self.crossed_body[k] = legs.hold_body[k]
        return found, point, lost

    @staticmethod
    def _hold(legs: LegState, which: np.ndarray, points: np.ndarray, bodies: np.ndarray) -> None:
        """Legs `which` will plant on `points` of `bodies` (a foothold found by a ray)."""
        legs.hold_found[which], legs.hold_point[which] = True, points
        legs.hold_body[which] = bodies
        legs.held_by_distance[which] = False
