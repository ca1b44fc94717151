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

import numpy as np

from skitter.backend.interface import Backend, DynamicState
from skitter.control.body import KinematicBody
from skitter.control.clearance import Clearance
from skitter.control.drive import BodyFollow, JointDrive
from skitter.control.legs import LegState
from skitter.control.params import IK_SWEEPS, StepParams
from skitter.control.rigid_tick import CompiledTick, take_out
from skitter.control.segment_legs import SegmentLegs
from skitter.control.swing import Swings
from skitter.control.trunk import TrunkTrain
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
