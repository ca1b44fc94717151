"""Steps 3-6 of a tick on a rigid trunk in one compiled call (kernels/tick.py).

The controller's step-by-step path (swing.py, body.py, drive.py) is the reference: it runs
with the kernels off, and where the supports' shapes are not all the compiled caster's. Here
the queries of those steps are answered first (the late foothold searches,
late_search.py); the rest reads only arrays: the leg state, the
engine's body poses and geometry tables, the posture filter's state, the integrals. What
the kernel returns is put back where the step-by-step path would leave it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from skitter.backend.interface import Backend, DynamicState
from skitter.control.body import KinematicBody
from skitter.control.clearance import Clearance
from skitter.control.drive import BodyFollow, JointDrive
from skitter.control.late_search import LateSearches
from skitter.control.legs import LegState
from skitter.control.params import IK_SWEEPS, StepParams
from skitter.control.stepping import Stepper
from skitter.control.swing import Swings
from skitter.footholds import FAN_COS_SIN
from skitter.kernels import kernel
from skitter.kernels.constants import FLOATS, constant_views, constants_size
from skitter.kinematics import LegChains
from skitter.posture import FootLayout, Posture, PostureFilter
from skitter.slabs import slab_views

__all__ = ["CompiledTick", "RigidTick", "TickOut", "cannot_walk", "out_shapes", "take_out"]

_LANDS_OR_LIFTS = -1.0  # kernels/tick.py walk_tick's stops: a leg lands or lifts


def out_shapes(legs: int, joints: int) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """What kernels/tick.py `rigid_tick` writes into its output slab, in its order: each
    array's name and shape, for `legs` legs of `joints` joints."""
    L, J = legs, joints
    return (
        ("position", (3,)), ("forward", (3,)), ("up", (3,)),
        ("frame", (3, 3)), ("k_position", (3,)), ("k_forward", (3,)), ("k_up", (3,)),
        ("k_frame", (3, 3)), ("q", (L, J)), ("points", (L, J + 1, 3)),
        ("joint_axes", (L, J, 3)), ("base_pos", (L, 3)), ("base_rot", (L, 3, 3)),
        ("reached", (L, 3)), ("force", (3,)), ("anchors", (L, 3)),
    )  # fmt: skip


class TickOut:
    """One output slab of `kernels/tick.py` `rigid_tick` and its arrays' views, by the
    names of `out_shapes` (made once; the kernel writes them in place)."""

    position: np.ndarray  # the target pose's (3,), forward, up and frame (3, 3)
    forward: np.ndarray
    up: np.ndarray
    frame: np.ndarray
    k_position: np.ndarray  # the kinematic (filtered) pose's
    k_forward: np.ndarray
    k_up: np.ndarray
    k_frame: np.ndarray
    q: np.ndarray  # (L, J)
    points: np.ndarray  # (L, J + 1, 3)
    joint_axes: np.ndarray  # (L, J, 3)
    base_pos: np.ndarray  # (L, 3)
    base_rot: np.ndarray  # (L, 3, 3)
    reached: np.ndarray  # (L, 3)
    force: np.ndarray  # (3,)
    anchors: np.ndarray  # (L, 3)

    def __init__(self, legs: int, joints: int) -> None:
        shapes = out_shapes(legs, joints)
        self.slab, views = slab_views(tuple(shape for _, shape in shapes))
        for (name, _), view in zip(shapes, views, strict=True):
            setattr(self, name, view)
        self.planted = np.zeros(legs, dtype=bool)
        self.surface = np.zeros(legs, dtype=np.int64)
        # The poses on these views, made once (a frozen dataclass costs microseconds cold,
        # after the kernel): the target's made anew only where its line weight changed.
        self.target = Posture(self.position, self.forward, self.up, 0.0, self.frame)
        self.kinematic = Posture(self.k_position, self.k_forward, self.k_up, frame=self.k_frame)


class CompiledTick:
    """What both compiled ticks hold (this one's on a rigid trunk, segment_tick.py's on one
    with legs behind its root): the kernel named `name`, the engine's tables it reads and
    writes, the late searches before it, and its two output slabs, taken in turn
    (`next_out`)."""

    def __init__(
        self,
        backend: Backend,
        params: StepParams,
        chains: LegChains,
        smoothing: PostureFilter,
        swings: Swings,
        joints: JointDrive,
        follow: BodyFollow,
        name: tuple[str, str],
        cloth: bool,
    ) -> None:
        self.params = params
        self.span = 1.0 - params.duty  # a swing's length in gait cycles (swing_progress)
        self.smoothing = smoothing
        self.joints = joints
        self.follow = follow
        self.run_kernel = kernel(*name)
        self.xpos, self.xmat = backend.body_poses()
        self.drive = backend.drive_tables()  # the kernel sets the joint targets and force
        # The supports' geometry, resolved once (views the engine keeps current): None
        # where the caster cannot see every support (cloths too, where `cloth`): then the
        # step-by-step path runs.
        self.ray_tables = backend.ray_tables(cloth=cloth)
        self.searches = LateSearches(backend, params, swings)
        self.outs = tuple(TickOut(chains.n_legs, chains.n_joints) for _ in range(2))
        self._turn = 0  # the slab the last tick wrote

    def next_out(self) -> TickOut:
        """The slab this tick writes: not the last tick's, whose arrays still hold."""
        self._turn ^= 1
        return self.outs[self._turn]


class RigidTick(CompiledTick):
    """The compiled foot targets, posture, IK and drive of one controller."""

    def __init__(
        self,
        backend: Backend,
        params: StepParams,
        chains: LegChains,
        layout: FootLayout,
        smoothing: PostureFilter,
        swings: Swings,
        joints: JointDrive,
        follow: BodyFollow,
        clearance: Clearance,
        stepper: Stepper,
    ) -> None:
        # The swing moves' caster need not see cloths (a swing presses one aside).
        super().__init__(
            backend, params, chains, smoothing, swings, joints, follow, ("tick", "rigid_tick"),
            cloth=False,
        )  # fmt: skip
        self.ring = layout.ring
        self.samples = len(clearance.centre)
        self.constants = _constants(
            params, chains, layout, smoothing, joints, follow, clearance, self.span, swings,
            stepper.clock.offsets,
        )  # fmt: skip
        self.stepper = stepper
        # A walking tick in one call (`walk`) where the foothold searches are compiled and
        # settle nothing over edges; else the gait's steps and `run`.
        geometry = self.searches.foothold_tables
        self.walks = False
        self.walk_kernel: Callable[..., Any] = cannot_walk
        narrow: tuple[np.ndarray, ...] = ()
        if geometry is not None and not swings.landing.over_edges:
            self.walks, self.walk_kernel = True, kernel("tick", "walk_tick")
            narrow = geometry[1]
        self.said = np.zeros(5, dtype=np.int64)  # what walk_tick says where it stops
        # The kernels' arguments that are the same arrays on every tick, in their places
        # in the argument lists, gathered once (each attribute read costs a few tenths
        # of a µs after the engine's steps): the tables, and per output slab its tail.
        self.run_tables = (self.ray_tables, self.xpos, self.xmat, self.ring)
        self.walk_tables = (self.ray_tables, narrow, self.xpos, self.xmat, self.ring)
        self.run_tails = tuple(
            (*self.drive, out.slab, out.planted, out.surface) for out in self.outs
        )
        self.walk_tails = tuple(
            (*tail, *stepper.clock_arrays, self.searches.searched, self.said)
            for tail in self.run_tails
        )

    def run(
        self,
        body: KinematicBody,
        legs: LegState,
        cycles: float,
        state: DynamicState,
        tick: int,
        late: bool = True,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The tick's steps 3-6, from the last tick's target pose, at the gait's `cycles`
        (each swing's progress is taken in the kernels, as `swing_progress` takes it).
        The kernel writes the joint targets and the body force to the engine. Returns, as
        views of this tick's slab (`TickOut`), the feet the kinematic legs reach (L, 3)
        and the force (3,); and for the tick's record which legs are planted (L,), their
        feet (L, 3, NaN elsewhere) and the surface under each (L,, -1 elsewhere). Without
        `late` no swing searches again this tick (late_search.py)."""
        target = body.target
        self.searches.run(legs, target, cycles, tick, late)
        joints, follow, posture = self.joints.integral, self.follow, body.posture
        turn = self._turn = self._turn ^ 1  # `next_out`'s
        line = self.run_kernel(
            target.position, target.rotation, *legs.stacks[:3], cycles, *self.run_tables,
            target.forward, body.start_up, self.smoothing.state, self.constants,
            self.samples, body.q, body.q_before, IK_SWEEPS, state.joint_q, joints.integral,
            follow.prev_kin_pos, state.root_pos, state.root_vel, follow.pid.integral,
            follow.vertical, posture.position, posture.rotation, *self.run_tails[turn],
        )  # fmt: skip
        return take_out(self.outs[turn], body, line)

    def walk(
        self, body: KinematicBody, legs: LegState, state: DynamicState, tick: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """A walking tick's gait clock, late searches and steps 3-6 (`run`'s, returned as
        it returns them) in one compiled call (kernels/tick.py `walk_tick`) where no leg
        lands or lifts and no foothold is lost: most ticks. Where one does, the kernel
        stops first and the rest is done step by step, as `Stepper.advance` and `run` do
        it."""
        target, posture, stepper = body.target, body.posture, self.stepper
        cycles = stepper.clock.cycles
        new_cycles = stepper.next_cycles()
        joints, follow = self.joints.integral, self.follow
        turn = self._turn = self._turn ^ 1  # `next_out`'s
        line = self.walk_kernel(
            target.position, target.rotation, target.up, *legs.stacks, cycles, new_cycles,
            tick, *self.walk_tables, target.forward, body.start_up, self.smoothing.state,
            self.constants, self.samples, body.q, body.q_before, IK_SWEEPS, state.joint_q,
            joints.integral, follow.prev_kin_pos, state.root_pos, state.root_vel,
            follow.pid.integral, follow.vertical, posture.position, posture.rotation,
            *self.walk_tails[turn],
        )  # fmt: skip
        if line >= 0.0:
            stepper.ticked(new_cycles)
            return take_out(self.outs[turn], body, line)
        self._turn ^= 1  # it wrote no slab: `run` writes this one
        if line == _LANDS_OR_LIFTS:
            stepper.after_clock(legs, target, posture, tick, new_cycles, self.said)
            return self.run(body, legs, stepper.clock.cycles, state, tick, stepper.late_swings)
        stepper.ticked(new_cycles)  # a foothold lost: numpy settles the searches
        self.searches.settle(legs, target, int(self.said[3]))
        return self.run(body, legs, new_cycles, state, tick, late=False)


def cannot_walk(*_: Any) -> float:
    """A compiled tick's `walk_kernel` where it cannot walk (the controller does not call
    it)."""
    raise RuntimeError("this tick's searches or footfalls are not compiled: use `run`")


def take_out(
    out: TickOut, body: KinematicBody, line: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Put what a compiled tick wrote into `out` where the step-by-step path leaves it
    (the target pose of line weight `line` and the kinematic one, the angles, chains and
    bases; the kernel wrote the feet into the legs' own). Returns the feet reached, the
    force, the planted legs, their feet and the surfaces under them, as `RigidTick.run`
    does."""
    if out.target.line_weight != line:
        out.target = Posture(out.position, out.forward, out.up, line, out.frame)
    body.target, body.posture = out.target, out.kinematic
    body.q_before, body.q, body.chain = body.q, out.q, (out.points, out.joint_axes)
    body.base_pos, body.base_rot = out.base_pos, out.base_rot
    return out.reached, out.force, out.planted, out.anchors, out.surface


def _constants(
    params: StepParams,
    chains: LegChains,
    layout: FootLayout,
    smoothing: PostureFilter,
    joints: JointDrive,
    follow: BodyFollow,
    clearance: Clearance,
    span: float,
    swings: Swings,
    offsets: np.ndarray,
) -> np.ndarray:
    """The rigid tick's constants in one flat array (kernels/constants.py), copied: none
    of them changes on a rigid trunk after the controller is built."""
    L, J, p, c = chains.n_legs, chains.n_joints, params, clearance
    fan = len(FAN_COS_SIN)
    flat = np.zeros(constants_size(L, J, len(c.centre), fan))
    views = constant_views(flat, L, J, len(c.centre), fan)
    numbers = {
        "span": span, "step_height": p.step_height, "search_depth": p.search_depth,
        "slack": p.touch_slack, "clearance": p.clearance, "body_height": p.body_height,
        "factor": smoothing.factor, "tolerance": p.ik_tolerance,
        "joint_limit": joints.integral.limit, "dt": p.dt, "force_limit": follow.pid.limit,
        "clear_above": c.above, "clear_reach": c.reach, "duty": p.duty,
        "max_stride": p.max_stride,
    }  # fmt: skip
    views[0][:] = [numbers[name] for name in FLOATS]
    axes, lengths, lo, hi = chains.kernel_tables
    arrays = (
        p.footholds, layout.forward_weights, chains.attach, chains.frame, axes, lengths, lo,
        hi, joints.i_ratio, follow.gains, follow.world_up, follow.weight_feedforward,
        c.centre, c.keep, offsets, swings.landing.side, swings.landing.reach, FAN_COS_SIN,
    )  # fmt: skip
    for view, array in zip(views[1:], arrays, strict=True):
        view[...] = array
    return flat
