"""Legs on the trunk segments behind the root (a centipede's): laid in the root's frame anew
each tick from where their segments stand.

Everything the controller plans a leg with is a row of an array in the root's frame: its hip
(`LegChains.attach`), its leg frame (`LegChains.frame`), its nominal foothold
(`StepParams.footholds`) and its ellipse's direction (`LegState.direction`). On a rigid
trunk those rows never change. A leg on a segment behind the root hangs from a body that
bends and tilts against the root as the trunk follows its track (trunk.py), so after each
trunk update `lay` writes those rows again from the segment's pose relative to the root;
the foot paths, the foothold search, lift-off and the IK then read them as they read a rigid
trunk's. Each segment walks the command in its own frame (its legs' ellipses are laid
there, `WalkCommand.own_direction`, and turned into the root's here): on an arc every
segment of a train moves along its own heading and turns at the same rate.

The root's pose follows its near feet only (`root_pose`), the first `NEAR_PAIRS` pairs: the
far ones stand where the segments behind were carried along the root's track, and a root
following them would follow itself. It stands at their footprint's rest offset from the
centre of their targets, as a rigid creature stands over its feet; at body height over the
plane through the places the feet of the first `UP_PAIRS` pairs last touched the support
(its anchors; a foot in the air counts where it lifted off), which gives its up too: that
is the support under the root, and both sides always count (on a metachronal wave the
standing feet alone lie along one side at times, a line with no up).

Its heading is steered: it turns at the yaw rate walked, as a rigid creature's would, its
feet turning with it. Taken from the feet it would be the trunk's: the near feet behind the
root stand where the track carried their segments, so a heading from them follows the
track (it turns as slowly as the trunk bends), and corrected for the trunk's bend it
follows itself (a turn or a push would stay). The steering closes the loop on it (the
path's pursuit, `control.hold_heading`).
"""

from __future__ import annotations

import numpy as np

from skitter.control.trunk import TrunkTrain
from skitter.geometry import frame_from_forward_up, unit
from skitter.kernels import kernel
from skitter.kinematics import LegChains
from skitter.posture import Posture

__all__ = ["NEAR_PAIRS", "SegmentLegs"]

NEAR_PAIRS = 4  # the leg pairs whose feet the root's pose follows
UP_PAIRS = 3  # of those, the pairs whose footprint gives its up and height


class SegmentLegs:
    """The legs hanging from trunk segments behind the root; with none, `active` is False
    and nothing here does anything."""

    def __init__(
        self,
        chains: LegChains,
        origins: np.ndarray,
        footholds: np.ndarray,
        own_footholds: np.ndarray,
    ) -> None:
        segment = chains.segment
        self.legs = np.nonzero(segment > 0)[0]
        self.active = len(self.legs) > 0
        if not self.active:
            return
        self.near = np.nonzero(chains.pair < NEAR_PAIRS)[0]
        self.front = np.nonzero(chains.pair < UP_PAIRS)[0]
        # The near footprint's rest offset from the root, across the trunk (x and y).
        self.offset = np.zeros(3)
        self.offset[:2] = footholds[self.near, :2].mean(axis=0)
        self.follower = segment[self.legs] - 1  # row in TrunkTrain's arrays
        # In each leg's own segment frame (origin at the segment's joint).
        self.attach = chains.attach[self.legs] - origins[segment[self.legs]]
        self.frame = chains.frame[self.legs].copy()
        self.holds = own_footholds[self.legs].copy()
        self.relative = np.tile(np.eye(3), (len(self.legs), 1, 1))  # segment -> root frame
        # `steer` by its compiled kernel (kernels/segments.py), unless the kernels are off.
        self._steer = kernel("segments", "steer") if chains.compiled else None

    def root_pose(
        self,
        feet: np.ndarray,
        touched: np.ndarray,
        forward: np.ndarray,
        up: np.ndarray,
        body_height: float,
        ground: np.ndarray | None = None,
    ) -> Posture:
        """The root's target pose from the feet's targets (L, 3) and last anchors
        (`touched`: where each stands, or where it lifted off, on the support as it stands
        now), heading along `forward` (the last heading, turned as walked) with `up`
        the last up (for the plane's side). The plane of its up takes in `ground` too: the
        support found under its head (clearance.py)."""
        points = touched[self.front]
        if ground is not None and len(ground):
            points = np.vstack([points, ground])
        mid = points.mean(axis=0)
        spread = points - mid
        normal = np.linalg.eigh(spread.T @ spread)[1][:, 0]  # the least-squares plane's
        if float(normal @ up) < 0.0:
            normal = -normal
        heading = forward - float(forward @ normal) * normal
        if float(heading @ heading) < 1e-18:  # walking straight into the plane: any way on
            heading = np.cross(normal, [0.0, 1.0, 0.0] if abs(normal[1]) < 0.9 else [1.0, 0, 0])
        heading = unit(heading)
        frame = frame_from_forward_up(heading, normal)
        place = feet[self.near].mean(axis=0) - frame @ self.offset
        base = touched[self.front].mean(axis=0)  # the height: over its feet's plane
        place += (body_height - float((place - base) @ normal)) * normal
        return Posture(place, heading, normal, frame=frame)

    def lay(
        self,
        origin: np.ndarray,
        rotation: np.ndarray,
        trunk: TrunkTrain,
        attach: np.ndarray,
        frame: np.ndarray,
        footholds: np.ndarray | None = None,
    ) -> None:
        """Write the rows of the legs on segments behind the root into `attach`, `frame`
        and `footholds` (in the root frame `origin`, `rotation`) from where their segments
        stand now.

        Laid twice a tick: in the kinematic root's frame for the IK; then for the next
        tick's foot paths and foothold searches, which are laid in the target (unfiltered)
        root's frame: in its rotation, so that a leg 20 segments back does not swing by the
        target's turns times its lever, but from the kinematic root's origin, since the
        segments follow the kinematic root's track: from the target's, they would stand
        behind by the filter's lag, and the feet following them would slow the root."""
        if not self.active:
            return
        R, o = rotation, origin
        seg_rot = trunk.rot[self.follower]
        turn = self.relative
        np.matmul(R.T, seg_rot, out=turn)
        at = (trunk.pos[self.follower] - o) @ R
        attach[self.legs] = at + (turn @ self.attach[:, :, None])[:, :, 0]
        frame[self.legs] = turn @ self.frame
        if footholds is not None:
            footholds[self.legs] = at + (turn @ self.holds[:, :, None])[:, :, 0]

    def steer(self, direction: np.ndarray, own_direction: np.ndarray) -> None:
        """Turn the ellipses of the legs behind the root, laid in their segments' frames
        (`own_direction`), into the root's frame (`direction`, written in place)."""
        if not self.active:
            return
        if self._steer is not None:
            self._steer(direction, own_direction, self.legs, self.relative)
            return
        direction[self.legs] = (self.relative @ own_direction[self.legs, :, None])[:, :, 0]
