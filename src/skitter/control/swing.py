"""Foot targets: planted feet on their anchors, swinging feet on their arcs, and every foot
in the air kept out of solids."""

from __future__ import annotations

import numpy as np

from skitter.backend.interface import Backend
from skitter.control.landing import Landing
from skitter.control.legs import LegState
from skitter.control.params import StepParams
from skitter.footholds import first_entry
from skitter.gait import smoothstep, swing_arc
from skitter.geometry import clamp
from skitter.kernels import kernel
from skitter.posture import Posture

__all__ = ["Swings"]

_BODY_UP = np.array([0.0, 0.0, 1.0])


class Swings:
    """Where each foot should be this tick, in the frame of the unfiltered target posture."""

    def __init__(self, backend: Backend, params: StepParams, landing: Landing) -> None:
        self.backend = backend
        self.params = params
        self.landing = landing
        # The compiled kernels (kernels/swing.py; None: the numpy references), resolved with
        # the model, not at the first touch-down mid-walk.
        self.compiled_arcs = kernel("swing", "arc_points") if backend.compiled else None
        self.compiled_clear = kernel("swing", "clear_moves") if backend.compiled else None

    def foot_targets(
        self,
        legs: LegState,
        target: Posture,
        anchors: np.ndarray,
        progress: np.ndarray,
        tick: int,
    ) -> np.ndarray:
        """(L, 3) world: planted feet on their anchors (`anchors`: world, read this tick),
        hanging feet held in the body's frame, swinging feet at `progress` (L,) along
        their arcs."""
        R = target.rotation
        feet = legs.feet.copy()
        planted = legs.planted
        if planted.any():
            feet[planted] = anchors
        hanging = legs.hanging
        if hanging.any():
            feet[hanging] = target.position + legs.hold_rel[hanging] @ R.T
        swing = np.nonzero(legs.swinging)[0]
        if len(swing):
            feet[swing] = self.targets(legs, swing, progress[swing], target, tick)
            legs.search_left[swing] = self.params.search_depth
        in_air = legs.swinging | hanging
        legs.free_feet[~in_air] = feet[~in_air]  # on a foothold, or reaching down to one
        moving = np.nonzero(in_air)[0]
        if len(moving):
            feet[moving] = self.clear_moves(legs, moving, feet[moving])
        return feet

    def targets(
        self, legs: LegState, which: np.ndarray, u: np.ndarray, target: Posture, tick: int
    ) -> np.ndarray:
        """Points on the upper half-ellipse, bent from the lift-off point to the foothold."""
        p = target
        R = p.rotation
        u = clamp(u, 0.0, 1.0)
        self.aim_late(legs, which, u, p, tick)
        if self.compiled_arcs is not None:
            points: np.ndarray = self.compiled_arcs(
                p.position, R, np.ascontiguousarray(which, np.int64), u, self.params.footholds,
                legs.stride, legs.direction, self.params.step_height, legs.liftoff_offset,
                legs.touch_adjust,
            )  # fmt: skip
            return points
        rel = self.params.footholds[which] + swing_arc(
            u, legs.stride[which], self.params.step_height, legs.direction[which], _BODY_UP
        )
        w = smoothstep(u)[:, None]
        return (
            p.position
            + (rel + (1.0 - w) * legs.liftoff_offset[which]) @ R.T
            + w * legs.touch_adjust[which]
        )

    def aim_late(
        self, legs: LegState, which: np.ndarray, u: np.ndarray, target: Posture, tick: int
    ) -> None:
        """Search again for the footholds of swinging legs `which`, at progress `u` (in
        [0, 1]), late in their swings (`Landing.aim`)."""
        # The support under the end point moves; look again in the swing's second half, when
        # the bend toward it carries most weight (the first look is at lift-off): every
        # third tick, then every tick over the last 15%, so that the foot comes down on the
        # surface and not above it, which would stall the gait while it reaches down.
        # (Looking only a few times and riding the foothold on its body in between was
        # tried: it costs a quarter of the bridge's distance, as feet arrive off target.)
        late = (u >= 0.85) | ((u >= 0.5) & (tick % 3 == 0))
        if late.any():
            self.landing.aim(legs, which[late], self.end(legs, which[late], target), target)

    def end(self, legs: LegState, which: np.ndarray, target: Posture) -> np.ndarray:
        """Nominal touch-down points (world): the front of each ellipse."""
        end_rel = (
            self.params.footholds[which] + 0.5 * legs.stride[which, None] * legs.direction[which]
        )
        return target.position + end_rel @ target.rotation.T

    def start_offset(self, legs: LegState, which: np.ndarray, target: Posture) -> np.ndarray:
        """(n, 3) body frame: each foot's lift-off point minus the start of its arc, which
        the swing bends away from."""
        rel = (legs.feet[which] - target.position) @ target.rotation
        start = self.params.footholds[which] + swing_arc(
            np.zeros(len(which)),
            legs.stride[which],
            self.params.step_height,
            legs.direction[which],
            _BODY_UP,
        )
        return rel - start

    def clear_moves(self, legs: LegState, which: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """`targets` for feet `which` in the air, such that a swing path never passes through
        a support (the ground under a tilted body, a step's riser, a ramp's edge, a plate).

        Each foot keeps the last point known to lie outside every support (`free_feet`: its
        lift-off point, then each target its straight move from there reaches freely). A
        target that move reaches only through a face, more than a foot's radius behind it,
        is put back onto the face (it slides along it), as far as a free move from in front
        of the face gets; a shallower one is kept (the foot brushes the face: a swing
        grazing a pole's flank) but is not trusted as free. A cloth does not stop a foot:
        a swing presses it aside (and a hammock's sag rises around the feet all the time).
        One query, one more for the feet put back.
        """
        slack, clearance = self.params.touch_slack, self.params.clearance
        start = legs.free_feet[which]
        tables, clear = self.backend.ray_tables(cloth=False), self.compiled_clear
        if tables is not None and clear is not None:  # tables only with the kernels on
            out, free = clear(
                start, np.ascontiguousarray(targets, np.float64), slack, clearance, tables
            )
            legs.free_feet[which[free]] = out[free]
            return out
        path = first_entry(self.backend, start, targets, slack, clearance, cloth=False)
        free = ~path.blocked
        out = targets
        if path.blocked.any():
            rows = np.nonzero(path.blocked)[0]
            n = path.normal[rows]
            behind = ((path.point[rows] - targets[rows]) * n).sum(axis=1)
            deep = behind > clearance
            if deep.any():
                r, n, behind = rows[deep], n[deep], behind[deep]
                reached = np.maximum(path.distance[r] - slack, 0.0)
                stop = start[r] + path.direction[r] * reached[:, None]
                onto = targets[r] + behind[:, None] * n
                again = first_entry(self.backend, stop, onto, slack, cloth=False)
                short = np.where(again.blocked, slack, 0.0)
                out = targets.copy()
                out[r] = stop + again.direction * np.maximum(again.distance - short, 0.0)[:, None]
                free[r] = True
        legs.free_feet[which[free]] = out[free]
        return out
