"""Keeping a low trunk off the support under it: how far each trunk segment must rise.

A centipede walks a centimetre or two above the support, and its segments stand over
where their feet last touched it (trunk.py, segment_legs.py). A support that moves fast
(the board bridge bounces by a centimetre at a few hertz under its walkers) can rise into
a segment before the feet it stands over tell: the kinematic segment is then inside the
board, and its legs, posed to reach their anchors from there, pull the dynamic segment into
it. So each tick rays look down (along the kinematic up) from each trunk part's centre and
toward its ends, and give each segment the lowest place its joint may take: where its
lowest part stands its half height plus a margin above the support found (`floors`). One
batched query.

A rigid trunk (every leg on the root) stands high over its feet, but a long one reaches
far behind them: a board rising under a scorpion's mesosoma took it 1.2-1.4 cm inside in
two of seven starts on the bridge. Its parts are kept out of the supports too
(`Clearance(rigid=True)`), with no margin and no look ahead: only a part that would lie
inside a support lifts it (on flat ground, slopes and steps none does: its parts'
bottoms stand 2-3 cm above its feet's plane), and onto a step its posture still follows
its feet. On the pole the spider's abdomen, hanging over the pole's flanks, is lifted by
up to 3.4 mm most ticks; the scorpion and the crab by up to 1.1 cm on the boards.
"""

from __future__ import annotations

import numpy as np

from skitter.backend.interface import Backend
from skitter.morphology import Morphology
from skitter.posture import Posture

__all__ = ["Clearance"]

MARGIN = 1.0  # of a part's half height: the clearance kept beneath it
# The root's parts (the head) keep more: the root leads onto slopes the feet have not told
# of yet, and its head is pushed down hardest where the support rises into it.
ROOT_MARGIN = 1.5
RIGID_MARGIN = 0.0  # a rigid trunk's parts (see above)


class Clearance:
    def __init__(self, morphology: Morphology, rigid: bool = False) -> None:
        segments = morphology.segments[:1] if rigid else morphology.segments
        parts = [(b, p) for b, seg in enumerate(segments) for p in seg.parts]
        # Each part is looked under at its centre and at its front and back ends (a slope
        # ahead rises first under the front of a long head), in its segment's frame.
        samples, segment, half = [], [], []
        for b, p in parts:
            h = p.size[2] if p.shape in ("ellipsoid", "box") else p.size[0]
            length = p.size[0]
            # The root's parts look a little ahead too: a step up ahead (a landing beyond
            # a sagging bridge) must lift the head before the head reaches it.
            ahead = (1.6 * length, 2.5 * length) if b == 0 and not rigid else ()
            for along in (0.0, 0.7 * length, -0.7 * length, *ahead):
                samples.append(np.array(p.pos, dtype=float) + np.array([along, 0.0, 0.0]))
                segment.append(b)
                # An ellipsoid is thinner toward its ends: its half height there.
                end = abs(along) == 0.7 * length and p.shape == "ellipsoid"
                half.append(h * (np.sqrt(1.0 - 0.49) if end else 1.0))
        self.segment = np.array(segment)
        self.centre = np.array(samples)
        self.half = np.array(half)
        margin = np.where(self.segment == 0, RIGID_MARGIN if rigid else ROOT_MARGIN, MARGIN)
        self.keep = (1.0 + margin) * self.half
        # Rays start this far above each sample (so that a support already above it, a
        # step's top, is seen from above) and reach this far.
        self.above = morphology.posture.body_height
        self.reach = self.above + 4.0 * float(self.keep.max()) + morphology.posture.body_height
        self.count = len(segments)
        self.origins = morphology.segment_origins  # the straight trunk, in the root frame

    def floors(
        self, backend: Backend, positions: np.ndarray, rotations: np.ndarray, cloth: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """For each trunk segment (poses (B, 3), (B, 3, 3): the root's then its followers'),
        the lowest place its joint may take along its up to keep its parts clear of the
        support (B, 3): its place moved along its up by what its parts lack (up) or have
        to spare (down); NaN where no support lies under it. And the support points found
        under the root's parts (K, 3), which the root's up takes in (segment_legs.py
        `root_pose`), so that its head tilts up a slope ahead. Cloths are seen unless
        `cloth` is false."""
        R = rotations[self.segment]
        up = R[:, :, 2]
        centres = positions[self.segment] + (R @ self.centre[:, :, None])[:, :, 0]
        hits = backend.cast_rays(centres + self.above * up, -up, self.reach, cloth)
        found = np.isfinite(hits.distance)
        short = np.where(found, self.keep + self.above - hits.distance, -np.inf)
        worst = np.full(self.count, -np.inf)
        np.maximum.at(worst, self.segment, short)
        seen = np.isfinite(worst)
        floor = np.full((self.count, 3), np.nan)
        floor[seen] = positions[seen] + worst[seen, None] * rotations[seen, :, 2]
        return floor, hits.point[found & (self.segment == 0)]

    def lift_straight(self, backend: Backend, root: Posture) -> Posture:
        """`root` raised along its up until the trunk laid straight behind it is clear of
        the support under it (placement: a branch's top stands above the feet on its
        flanks)."""
        for _ in range(2):
            R = root.rotation
            places = root.position + self.origins @ R.T
            floor, _ = self.floors(backend, places, np.broadcast_to(R, (len(places), 3, 3)))
            short = float(np.nan_to_num((floor - places) @ root.up, nan=0.0).max())
            if short <= 0.0:
                break
            root = Posture(root.position + short * root.up, root.forward, root.up, frame=R)
        return root
