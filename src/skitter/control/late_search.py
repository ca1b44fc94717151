"""The late foothold searches of a compiled tick, before its numeric part: the swings in
their second half look again for where they will land (`Swings.aim_late` says why), by
kernels/landing.py `aim_late` in one call where no cloth is seen, with numpy's help past a
gap or an edge (`Landing.settle`), and by `Swings.aim_late` in numpy where the compiled
search cannot see every support."""

from __future__ import annotations

import numpy as np

from skitter.backend.interface import Backend
from skitter.control.legs import SWING, LegState
from skitter.control.params import StepParams
from skitter.control.swing import Swings
from skitter.footholds import FAN_COS_SIN
from skitter.geometry import clamp
from skitter.kernels import kernel
from skitter.posture import Posture

__all__ = ["LateSearches"]


class LateSearches:
    def __init__(self, backend: Backend, params: StepParams, swings: Swings) -> None:
        self.params = params
        self.swings = swings
        self.span = 1.0 - params.duty  # a swing's length in gait cycles (swing_progress)
        self.aim_late = kernel("landing", "aim_late")
        # The foothold search's geometry, resolved once (None with a cloth to see: then the
        # searches are numpy's).
        self.foothold_tables = backend.foothold_tables()
        # What the compiled searches write (in place, their first rows): the legs searched,
        # their ends, found, points and lost.
        n = len(params.footholds)
        self.searched = (
            np.zeros(n, dtype=np.int64), np.zeros((n, 3)), np.zeros(n, dtype=bool),
            np.zeros((n, 3)), np.zeros(n, dtype=bool),
        )  # fmt: skip

    def run(self, legs: LegState, target: Posture, cycles: float, tick: int, late: bool) -> None:
        """Search again for the swings late in their swing at the gait's `cycles`, from the
        last tick's `target` pose. Without `late` no swing searches this tick (the gait
        clock's kernel says so: kernels/stepping.py `clock`), and the compiled searches are
        not called."""
        geometry = self.foothold_tables
        if geometry is not None and late:
            landing, p = self.swings.landing, self.params
            count, lost = self.aim_late(
                legs.mode, legs.swing_start, cycles, self.span, tick, target.position,
                target.rotation, target.up,
                p.footholds, legs.stride, legs.direction, landing.chains.attach,
                landing.side, landing.reach, p.step_height, p.search_depth, p.clearance,
                legs.anchor_body, legs.held_by_distance, legs.hold_found, legs.hold_point,
                legs.hold_body, legs.touch_adjust, FAN_COS_SIN, *geometry, *self.searched,
            )  # fmt: skip
            if lost or landing.over_edges:  # a gap, an edge: landing.py
                self.settle(legs, target, count)
        elif geometry is None:
            swing = np.flatnonzero(legs.mode == SWING)
            if len(swing):
                u = clamp((cycles - legs.swing_start[swing]) / self.span, 0.0, 1.0)
                self.swings.aim_late(legs, swing, u, target, tick)

    def settle(self, legs: LegState, target: Posture, count: int) -> None:
        """`Landing.settle` the `count` legs the compiled search wrote into `searched`
        (a foothold lost to a gap, or over edges)."""
        which, ends, found, point, lost_at = (x[:count] for x in self.searched)
        self.swings.landing.settle(legs, which, ends, target, found, point, lost_at)
