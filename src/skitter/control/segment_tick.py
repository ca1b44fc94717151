"""Steps 3-6 of a tick on a trunk with legs behind its root (a centipede's) in one compiled
call (kernels/segments.py), as rigid_tick.py runs them on a rigid trunk.

The controller's step-by-step path is the reference: it runs with the kernels off, and
where the compiled caster cannot see every support (a cloth: the trunk's floors look for
cloths too). The late foothold searches go first (late_search.py); the rest reads only
arrays: the leg state, the engine's body poses and geometry tables, the posture filter's
state, the trunk's segments and track, the legs' rows in their segments' frames, the
integrals. What the kernel writes is put back where the step-by-step path leaves it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from skitter.backend.interface import Backend, DynamicState
from skitter.control.body import KinematicBody
from skitter.control.clearance import Clearance
from skitter.control.drive import BodyFollow, JointDrive
from skitter.control.legs import LegState
from skitter.control.params import IK_SWEEPS, StepParams
from skitter.control.rigid_tick import CompiledTick, cannot_walk, take_out
from skitter.control.segment_legs import SegmentLegs
from skitter.control.stepping import Stepper
from skitter.control.swing import Swings
from skitter.control.trunk import TrunkTrain
from skitter.footholds import FAN_COS_SIN
from skitter.kernels import kernel
from skitter.kinematics import LegChains
from skitter.posture import PostureFilter

__all__ = ["SegmentTick"]


class SegmentTick(CompiledTick):
    """The compiled foot targets, trunk, posture, IK and drive of one controller whose
    trunk carries legs behind its root."""

    def __init__(
        self,
        backend: Backend,
        params: StepParams,
        chains: LegChains,
        smoothing: PostureFilter,
        swings: Swings,
        joints: JointDrive,
        follow: BodyFollow,
        clearance: Clearance,
        trunk: TrunkTrain,
        segment_legs: SegmentLegs,
        stepper: Stepper,
        own_direction: np.ndarray,
    ) -> None:
        # The trunk's floors see cloths too, as the step-by-step path's do.
        super().__init__(
            backend, params, chains, smoothing, swings, joints, follow,
            ("segments", "segment_tick"), cloth=True,
        )  # fmt: skip
        self.trunk = trunk
        p = params
        self.swing_constants = (
            p.footholds, p.step_height, p.search_depth, p.touch_slack, p.clearance,
        )  # fmt: skip
        axes, lengths, lo, hi = chains.kernel_tables
        # The attach and frame rows of the legs behind are laid in place, each tick.
        self.chain_tables = (chains.attach, chains.frame, axes, lengths, lo, hi)
        near = segment_legs
        self.root_rule = (near.near, near.front, near.offset, params.body_height)
        c = clearance
        self.floors = (
            c.segment.astype(np.int64), np.ascontiguousarray(c.centre, np.float64),
            c.keep.astype(np.float64), float(c.above), float(c.reach),
        )  # fmt: skip
        t = trunk
        self.track_rule = (
            t.step, t.need, t.smear_reach, t.stands, t.read, t.smears, t.over, t.count_over,
            t.limits,
        )  # fmt: skip
        self.laid = (
            near.legs, near.follower, near.attach, near.frame, near.holds, near.relative,
        )  # fmt: skip
        self.stepper = stepper
        # A walking tick in one call (`walk`) where the foothold searches are compiled and
        # settle nothing over edges, as on a rigid trunk (rigid_tick.py `RigidTick.walk`).
        # (Compiled footfalls: `Stepper.footfalls`, built where nothing is settled over edges.)
        geometry, falls = self.searches.foothold_tables, stepper.footfalls
        self.walks = False
        self.walk_kernel: Callable[..., Any] = cannot_walk
        self.said = np.zeros(6, dtype=np.int64)  # what segment_walk says where it stops
        self.own_direction = own_direction  # the legs' ellipses in their segments' frames
        if geometry is not None and falls is not None:
            self.walks, self.walk_kernel = True, kernel("segments", "segment_walk")
            # Its arguments that are the same arrays on every tick, gathered once (each
            # attribute read costs a few tenths of a µs after the engine's steps).
            landing = swings.landing
            self.walk_tables = (
                self.span, *self.swing_constants, self.ray_tables, geometry[1], self.xpos,
                self.xmat, *self.root_rule, smoothing.state, smoothing.factor,
            )  # fmt: skip
            self.walk_rules = (*self.track_rule, *self.laid, *self.chain_tables)
            self.walk_gains = (IK_SWEEPS, params.ik_tolerance)
            self.walk_tails = tuple(
                (
                    *self.drive, out.slab, out.planted, out.surface, stepper.clock.offsets,
                    params.duty, params.max_stride, landing.side, landing.reach, FAN_COS_SIN,
                    *stepper.clock_arrays, self.searches.searched, stepper.landing_slack,
                    *falls.surfaces, *falls.attach, falls.ends, falls.left, self.said,
                )
                for out in self.outs
            )  # fmt: skip

    def run(
        self,
        body: KinematicBody,
        legs: LegState,
        cycles: float,
        state: DynamicState,
        tick: int,
        late: bool,
        turn: float,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The tick's steps 3-6 as `RigidTick.run` takes them, the root's heading turned
        by `turn` (rad) about its up, as walked; returns what that returns."""
        target, posture, trunk = body.target, body.posture, self.trunk
        self.searches.run(legs, target, cycles, tick, late)
        joints, follow = self.joints.integral, self.follow
        out = self.next_out()
        trunk.track = self.run_kernel(
            target.position, target.rotation, legs.mode, legs.feet, legs.free_feet,
            legs.anchor_body, legs.anchor_local, legs.hold_rel, legs.swing_start, cycles,
            self.span, legs.stride, legs.direction, legs.liftoff_offset, legs.touch_adjust,
            legs.search_left, *self.swing_constants, self.ray_tables, self.xpos, self.xmat,
            turn, target.up, target.forward, *self.root_rule, self.smoothing.state,
            self.smoothing.factor, posture.position, posture.rotation, *self.floors,
            trunk.pos, trunk.rot, trunk.q, trunk.track, *self.track_rule, *self.laid,
            *self.chain_tables, body.q, body.q_before, IK_SWEEPS, self.params.ik_tolerance,
            state.joint_q, joints.integral, self.joints.i_ratio, joints.limit,
            self.params.dt, follow.prev_kin_pos, state.root_pos, state.root_vel,
            follow.pid.integral, follow.gains, follow.pid.limit, follow.world_up,
            follow.vertical, follow.weight_feedforward, legs.surface, *self.drive, out.slab,
            out.planted, out.surface,
        )  # fmt: skip
        return take_out(out, body, 0.0)

    def walk(
        self, body: KinematicBody, legs: LegState, state: DynamicState, tick: int, turn: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A walking tick's turning of the legs behind, gait clock, touch-downs and
        lift-offs, late searches and steps 3-6 (`run`'s, returned as it returns them) in
        one compiled call (kernels/segments.py `segment_walk`) where the footfalls need no
        numpy and no foothold is lost. Where they do, or one is, the kernel stops first and
        the rest is done step by step, as `Stepper` and `run` do it."""
        target, posture, stepper, trunk = body.target, body.posture, self.stepper, self.trunk
        cycles = stepper.clock.cycles
        new_cycles = stepper.next_cycles()
        joints, follow = self.joints.integral, self.follow
        turn_out = self._turn = self._turn ^ 1  # `next_out`'s
        kept = self.walk_kernel(
            target.position, target.rotation, target.up, target.forward, *legs.stacks,
            self.own_direction, cycles, new_cycles, tick, turn, *self.walk_tables,
            posture.position, posture.rotation, *self.floors, trunk.pos, trunk.rot, trunk.q,
            trunk.track, *self.walk_rules, body.q, body.q_before, *self.walk_gains,
            state.joint_q, joints.integral, self.joints.i_ratio, joints.limit,
            self.params.dt, follow.prev_kin_pos, state.root_pos, state.root_vel,
            follow.pid.integral, follow.gains, follow.pid.limit, follow.world_up,
            follow.vertical, follow.weight_feedforward, *self.walk_tails[turn_out],
        )  # fmt: skip
        said = self.said
        if said[5]:  # footfalls left to Python: it wrote no slab, `run` writes it
            self._turn ^= 1
            stepper.after_footfalls(legs, target, posture, tick, new_cycles, said)
            return self.run(
                body, legs, stepper.clock.cycles, state, tick, stepper.late_swings, turn
            )
        stepper.ticked(new_cycles)
        if said[4]:  # a foothold lost: numpy settles the searches
            self._turn ^= 1
            self.searches.settle(legs, target, int(said[3]))
            return self.run(body, legs, new_cycles, state, tick, False, turn)
        trunk.track = kept
        return take_out(self.outs[turn_out], body, 0.0)
