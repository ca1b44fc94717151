"""The hybrid controller of the paper: a kinematic model that leads, a dynamic one that follows.

Each control tick (`HybridController.tick`), in the method's six steps:
1. gait clock: the command lays each leg's ellipse, and the clock advances (it waits while
   a foot is still looking for its foothold) — command.py, stepping.py;
2. footholds: feet that end their swing touch down, the contact becoming a point constraint
   stored in the touched body's frame; feet that start a swing are released — stepping.py,
   landing.py;
3. foot targets: planted feet follow their anchor on the (moving) support, swinging feet the
   upper half of their ellipse relative to the body, kept out of solids — swing.py;
4. posture follows the feet — body.py;
5. CCD IK poses the kinematic legs from that posture — body.py;
6. drive: the dynamic joints are driven toward the kinematic angles, a horizontal PID force
   (normal to gravity) pulls the dynamic root after the kinematic one, and on a line of
   footholds (a thread) the planted feet grip (`control.grip`) — drive.py.

Numpy, vectorised over legs (legs.py holds their state), with the hot steps compiled
(skitter/kernels: the foothold queries, clear swing moves, posture, IK, drive) unless the
scene asks for the numpy references (`sim.kernels`); the engine is reached only through
`Backend`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from skitter.backend.interface import Backend, DynamicState
from skitter.config.scene import Command, Control
from skitter.control.appendages import Appendages
from skitter.control.body import KinematicBody, follow_feet, pose_legs
from skitter.control.clearance import Clearance
from skitter.control.command import WalkCommand
from skitter.control.display import KinematicDisplay
from skitter.control.drive import BodyFollow, Grip, JointDrive
from skitter.control.edge import EdgeWatch
from skitter.control.fold import SlabFold
from skitter.control.landing import Landing
from skitter.control.legs import LegMode, LegState
from skitter.control.params import StepParams
from skitter.control.placement import place
from skitter.control.rigid_tick import RigidTick
from skitter.control.segment_legs import SegmentLegs
from skitter.control.segment_tick import SegmentTick
from skitter.control.stepping import Stepper, swing_progress
from skitter.control.swing import Swings
from skitter.control.trunk import TrunkTrain
from skitter.gait import GaitClock
from skitter.geometry import axis_angle_matrices, normalize
from skitter.kinematics import LegChains
from skitter.morphology import Morphology
from skitter.posture import FootLayout, Posture, PostureFilter, posture_from_feet

if TYPE_CHECKING:  # the kernels' module imports numba: a run need not
    from skitter.kernels.display import RecordInputs

__all__ = ["HybridController", "LegMode", "Tick"]

_NO_POINTS = np.zeros((0, 3))
_NO_POINTS.flags.writeable = False
_NO_BODIES = np.zeros(0, dtype=np.int64)
_NO_BODIES.flags.writeable = False


class Tick(NamedTuple):
    """What one control tick decided, for recording. A named tuple, made every tick at a
    fifth of a frozen dataclass's cost. Its arrays are the controller's own, as the
    engine's data are: valid through the next tick (on a rigid trunk the tick after writes
    the other of two slabs: rigid_tick.py); copy what is kept longer."""

    kin_root_pos: np.ndarray  # (3,)
    kin_root_rot: np.ndarray  # (3, 3)
    kin_feet: np.ndarray  # (L, 3)
    planted: np.ndarray  # (L,) bool: on a foothold
    anchors: np.ndarray  # (L, 3) world anchor points, NaN where not planted
    root_force: np.ndarray  # (3,)
    grip_torque: np.ndarray  # (3,) on the root; zero on a footprint or with control.grip off
    command: np.ndarray  # (3,) forward, lateral, yaw rate being walked
    kin_q: np.ndarray  # (L, J) the kinematic joint angles (0 in a shorter leg's padding)
    appendage_q: np.ndarray  # (A,) every appendage joint's angle, flat
    surface: np.ndarray  # (L,) int: the surface under each planted foot, -1 elsewhere


class HybridController:
    """Build it, `place` the creature, then `tick` once per control period."""

    def __init__(
        self,
        morphology: Morphology,
        chains: LegChains,
        backend: Backend,
        control: Control,
        control_dt: float,
        world_up: np.ndarray,
        gravity: float,
        command: Command,
    ) -> None:
        params = StepParams.of(morphology, chains, control_dt)
        if chains.segment.any():
            # Legs on the segments behind the root: their rows of these are laid anew each
            # tick (segment_legs.py), in this controller's own copies.
            chains = replace(chains, attach=chains.attach.copy(), frame=chains.frame.copy())
            params = replace(params, footholds=params.footholds.copy())
        self.params = params
        self.backend = backend
        self.chains = chains
        # The compiled kernels or their numpy references, as the chains (scene `sim.kernels`).
        self.compiled = chains.compiled
        self.control = control
        self.world_up = normalize(world_up)
        self.legs = LegState.standing(chains.n_legs)
        offsets = np.array(morphology.gait.phase_offsets)
        self.clock = GaitClock(params.period, params.duty, offsets)
        self.walk = WalkCommand(command, params, morphology.walk_heading, chains.compiled)
        self.landing = Landing(backend, chains, params, control.over_edges)
        self.swings = Swings(backend, params, self.landing)
        self.stepper = Stepper(backend, control, params, self.clock, self.swings, self.landing)
        leg_length = float(chains.lengths.sum(axis=1).mean())
        self.edge = EdgeWatch(
            control.at_edge, backend, params, leg_length, self.landing, morphology.walk_heading
        )
        self.segment_legs = SegmentLegs(
            chains, morphology.segment_origins, params.footholds, params.own_footholds
        )
        self.layout = FootLayout(chains.side, chains.pair)
        self.smoothing = PostureFilter(morphology.posture.ema_per_tick)
        mass = backend.creature_mass
        self.joints = JointDrive(morphology.joints, chains.n_legs, chains.n_joints)
        # The trunk's segments behind the root follow its track (trunk.py), each pulled by
        # the force law for its own mass; the root's pull is for the rest.
        self.trunk = TrunkTrain(
            morphology, backend, self.world_up, control.follow_vertical, chains.compiled
        )
        self.follow = BodyFollow(
            morphology.body_pid,
            mass - self.trunk.follower_mass,
            gravity,
            self.world_up,
            control.follow_vertical,
        )
        self.grip = Grip(
            morphology.grip, mass, gravity, params.body_height, self.world_up, self.compiled
        )
        # Keeping the trunk's parts off the support under them (clearance.py): every
        # segment's on a trunk with legs behind the root, else the root's.
        self.clearance = Clearance(morphology, rigid=not self.segment_legs.active)
        self.appendages = Appendages(morphology, backend)
        self.display = KinematicDisplay(backend, chains, self.appendages, self.trunk)
        self.has_copies = self.display.has_copies  # appendage or trunk copies to record
        # Steps 3-6 in one compiled call on a rigid trunk (rigid_tick.py); the step-by-step
        # path below is its reference, and runs where the caster cannot see every support.
        self.rigid: RigidTick | None = None
        if self.compiled and not self.segment_legs.active:
            rigid = RigidTick(
                backend, params, chains, self.layout, self.smoothing, self.swings,
                self.joints, self.follow, self.clearance, self.stepper,
            )  # fmt: skip
            self.rigid = rigid if rigid.ray_tables is not None else None
        # And on a trunk with legs behind its root (segment_tick.py), where the caster sees
        # every support.
        self.segmented: SegmentTick | None = None
        if self.compiled and self.segment_legs.active:
            segmented = SegmentTick(
                backend, params, chains, self.smoothing, self.swings, self.joints,
                self.follow, self.clearance, self.trunk, self.segment_legs, self.stepper,
                self.walk.own_direction,
            )  # fmt: skip
            self.segmented = segmented if segmented.ray_tables is not None else None
        # A walking tick's clock and searches in that call too, where they are compiled
        # (`walk`): the compiled tick that walks so, else None (the gait's steps first).
        compiled = self.rigid or self.segmented
        walks = compiled is not None and compiled.walks
        self.walked = compiled if walks and self.stepper.compiled_clock is not None else None
        self.body: KinematicBody | None = None  # set by place()
        self._ticks = 0
        # Round a thin slab's edge (fold.py): only where the walk goes over edges.
        self.fold = (
            SlabFold(backend, self.smoothing, params.body_height) if control.over_edges else None
        )

    def place(self, position: np.ndarray, direction: np.ndarray, up: np.ndarray) -> None:
        """Stand the creature on the support found along -`up` from `position`, facing
        `direction` with its walking heading (a crab: its side; placement.py). A 2-D
        position (x, y) is searched from high above."""
        self.appendages.drive(0.0)
        body = place(
            self.backend,
            self.chains,
            self.control,
            self.params,
            self.legs,
            self.landing,
            self._stand_on,
            self.smoothing,
            self.clock,
            self.display,
            position,
            self._turned(np.asarray(direction, float), np.asarray(up, float), -1.0),
            up,
        )
        self.follow.reset(body.posture.position)
        self.grip.reset(body.posture.up)
        self.trunk.place(body.posture)
        self.body = body

    def tick(self, state: DynamicState, walking: bool) -> Tick:
        body = self.body
        if body is None:
            raise RuntimeError("place() the creature before its first tick")
        legs = self.legs
        ticks = self._ticks = self._ticks + 1
        # 1-2. The gait clock, touch-downs and lift-offs (in the last tick's frame).
        walked = walking and self.walked is not None  # 1-6 in one call on most ticks
        if walking:
            self.walk.follow(legs)
            if not walked:
                self.segment_legs.steer(legs.direction, self.walk.own_direction)
                self.stepper.advance(legs, body.target, body.posture, ticks)
        # 3-6. Foot targets, posture, IK and drive: in one compiled call.
        # (The touch-downs and lift-offs of this tick are done: the legs planted now stay.)
        late = self.stepper.late_swings if walking else True  # a swing may search
        if self.rigid is not None:
            if walked:  # (rigid_tick.py `walk`)
                kin_feet, force, planted, anchors, surface = self.rigid.walk(
                    body, legs, state, ticks
                )
            else:
                kin_feet, force, planted, anchors, surface = self.rigid.run(
                    body, legs, self.clock.cycles, state, ticks, late
                )
            if self.trunk.count:
                self.trunk.update(body.posture)
        elif self.segmented is not None:
            turn = float(self.walk.value[2]) * self.params.dt if walking else 0.0
            if walked:  # (segment_tick.py `walk`)
                kin_feet, force, planted, anchors, surface = self.segmented.walk(
                    body, legs, state, ticks, turn
                )
            else:
                kin_feet, force, planted, anchors, surface = self.segmented.run(
                    body, legs, self.clock.cycles, state, ticks, late, turn
                )
        else:
            planted = legs.planted
            kin_feet, force = self.step_by_step(body, state, walking, planted)
            anchors = np.where(planted[:, None], legs.feet, np.nan)
            surface = np.where(planted, legs.surface, -1)
        if self.fold is not None:
            self.fold.follow(self.legs, body)
        if self.control.over_edges and body.target.line_weight == 0.0:
            # Over edges up turns far from the start's: a line of feet keeps the roll of the
            # last footprint (posture.py), not the start's, which may lie along forward now.
            body.start_up = body.target.up.copy()  # a view of this tick's slab (rigid_tick.py)
        # A search that found nothing ahead this tick: a drop? Then stop at once (edge.py).
        looks = walking and self.landing.any_none_ahead  # one attribute read on most ticks
        if looks and self.edge.look(state.time, self.walk.value, legs.direction, body.posture):
            self.walk.halt()
        elif self.edge.drop is not None:  # standing at one: does the support go on now?
            self.edge.recheck(state.time, body.posture)
        return self._finish(body, state, kin_feet, planted, force, anchors, surface)

    def step_by_step(
        self, body: KinematicBody, state: DynamicState, walking: bool, planted: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Steps 3-6 one by one, each by its compiled kernel or its numpy reference: the
        reference of the one compiled call (rigid_tick.py on a rigid trunk, segment_tick.py
        on one with legs behind its root), and the path where the compiled caster cannot
        see every support. Returns the feet the kinematic legs reach and the body force."""
        legs, params, backend = self.legs, self.params, self.backend
        # 3. Foot targets. The anchors are read from the engine first: on a trunk with
        # legs behind the root, every foot's last one (segment_legs.py).
        near = self.segment_legs
        touched: np.ndarray | None = None
        if near.active:
            touched = backend.to_world(legs.anchor_body, legs.anchor_local)
            anchors = touched[planted]
        elif planted.any():
            anchors = backend.to_world(legs.anchor_body[planted], legs.anchor_local[planted])
        else:
            anchors = _NO_POINTS
        progress = swing_progress(legs, self.clock, self.clock.cycles)
        feet = self.swings.foot_targets(legs, body.target, anchors, progress, self._ticks)
        legs.feet = feet
        # 4. Posture follows the feet: the root's its near ones on a trunk with legs behind
        # it (segment_legs.py), whose segments follow its track, standing over theirs.
        if touched is None:
            last = body.posture  # the support under its parts is looked for from there
            floor, _ = self.clearance.floors(
                backend, last.position[None], last.rotation[None], cloth=False
            )
            follow_feet(
                body, feet, planted, self.layout, self.smoothing, params.body_height,
                self.compiled,
            )  # fmt: skip
            short = float((floor[0] - body.posture.position) @ body.posture.up)
            if short > 0.0:  # up off a support that rose into a part, the filter with it
                body.posture = self.smoothing.raise_by(short)
        else:
            floor, ground = self.clearance.floors(backend, *self.trunk.poses(body.posture))
            turn = float(self.walk.value[2]) * params.dt if walking else 0.0
            heading = axis_angle_matrices(body.target.up[None], np.array([turn]))[0] @ (
                body.target.forward
            )
            body.target = near.root_pose(
                feet, touched, heading, body.target.up, params.body_height, ground
            )
            body.posture = self.smoothing.update(body.target)
            short = float((floor[0] - body.posture.position) @ body.posture.up)
            if short > 0.0:  # up off the support under it, and the filter with it
                body.posture = self.smoothing.raise_by(short)
        self.trunk.update(body.posture, touched, None if touched is None else floor[1:])
        chains = self.chains
        kinematic = body.posture
        near.lay(kinematic.position, kinematic.rotation, self.trunk, chains.attach, chains.frame)
        # 5. CCD IK poses the kinematic legs.
        kin_feet = pose_legs(body, chains, feet, params.ik_tolerance, self.compiled)
        plans = body.target.rotation  # next tick's foot paths (segment_legs.py)
        holds = params.footholds
        near.lay(kinematic.position, plans, self.trunk, chains.attach, chains.frame, holds)
        # 6. Drive the dynamic model: joints, body force, grip; the appendages sway.
        self.joints.drive(backend, body.q, state, params.dt, self.compiled)
        position = body.posture.position
        force = self.follow.force(backend, position, state, params.dt, self.compiled)
        return kin_feet, force

    def _finish(
        self,
        body: KinematicBody,
        state: DynamicState,
        kin_feet: np.ndarray,
        planted: np.ndarray,
        force: np.ndarray,
        anchors: np.ndarray,
        surface: np.ndarray,
    ) -> Tick:
        """The end of a tick, the joints driven and the body force applied: the trunk's
        segments, the appendages and the grip driven; what the tick decided (`anchors`:
        the planted feet, NaN elsewhere; `surface`: under each planted foot, -1 elsewhere)."""
        self.display.stale = True
        # (Each call skipped where it has nothing to drive: a cold call costs about a µs.)
        if self.appendages.count:
            self.appendages.drive(state.time)
        if self.trunk.count:
            self.trunk.drive(state, self.params.dt)
        posture = body.posture
        if self.control.grip:
            weight = body.target.line_weight
            # The bodies the planted feet hold, where a line of feet grips (a cold boolean
            # index, several µs, on every tick otherwise).
            held = _NO_BODIES if weight <= 0.0 else self.legs.anchor_body[planted]
            torque = self.grip.torque(self.backend, posture, weight, state, held, self.params.dt)
        else:
            torque = Grip.off()
        return Tick(
            posture.position,
            posture.rotation,
            kin_feet,
            planted,
            anchors,
            force,
            torque,
            self.walk.value,  # the limiter's rebinds it, never writes it: this tick's
            body.q,
            self.appendages.q,
            surface,
        )

    def _stand_on(self, feet: np.ndarray, forward: np.ndarray, up: np.ndarray) -> Posture:
        """The pose standing on `feet` (all planted), facing `forward`, for placement."""
        near = self.segment_legs
        if not near.active:
            return posture_from_feet(feet, self.layout, self.params.body_height, forward, up)
        pose = near.root_pose(feet, feet, forward, up, self.params.body_height)
        return self.clearance.lift_straight(self.backend, pose)

    def _turned(self, direction: np.ndarray, up: np.ndarray, sign: float) -> np.ndarray:
        """`direction` turned about `up` by `sign` × the walking heading."""
        heading = self.walk.heading
        if heading == 0.0:
            return direction
        turn = axis_angle_matrices(normalize(up)[None], np.array([sign * heading]))[0]
        return turn @ direction

    @property
    def walk_forward(self) -> np.ndarray | None:
        """The way the creature walks when commanded forward (its forward turned by its
        walking heading); None before place()."""
        p = self.posture
        return None if p is None else self._turned(p.forward, p.up, 1.0)

    def _placed(self) -> KinematicBody:
        if self.body is None:
            raise RuntimeError("place() the creature before its first tick")
        return self.body

    def pose_display(self) -> None:
        """Pose the engine's kinematic copy as the kinematic model stands (display.py)."""
        if self.body is not None:
            self.display.pose(self.body)

    def record_poses(
        self, part_pos: np.ndarray, part_quat: np.ndarray, kin_pos: np.ndarray,
        kin_quat: np.ndarray,
    ) -> None:  # fmt: skip
        """Write the creature's part poses and its kinematic copy's into these recorded
        rows (display.py `record`)."""
        self.display.record(self._placed(), part_pos, part_quat, kin_pos, kin_quat)

    def record_inputs(self) -> RecordInputs:
        """What the recording's compiled call needs to write the part poses and the
        kinematic copy's root and legs (display.py `record_inputs`)."""
        return self.display.record_inputs(self._placed())

    def record_copies(self, kin_pos: np.ndarray, kin_quat: np.ndarray) -> None:
        """Write the appendage and trunk copies' poses into these recorded rows."""
        self.display.record_copies(self._placed(), kin_pos, kin_quat)

    # -- steering ------------------------------------------------------------------------
    def set_command(self, target: np.ndarray) -> None:
        """Steer toward (forward m/s, lateral m/s, yaw rad/s), scaled into the feet's limit."""
        self.walk.set(self.edge.steer(target, self.posture))

    def take_events(self) -> list[dict[str, Any]]:
        """What the controller met since last asked (an edge), each {"t": s, "kind": ...}."""
        events, self.edge.events = self.edge.events, []
        return events

    @property
    def command(self) -> np.ndarray:
        """The command being walked (forward, lateral, yaw rate), after rate limiting."""
        return self.walk.value

    @property
    def max_speed(self) -> float:
        return self.params.max_speed

    @property
    def max_yaw_rate(self) -> float:
        return self.params.max_yaw_rate

    # -- read by overlays and the run's summary ------------------------------------------
    @property
    def posture(self) -> Posture | None:
        """The kinematic body's pose; None before place()."""
        return self.body.posture if self.body is not None else None

    @property
    def target(self) -> Posture | None:
        """The unfiltered pose from the feet, the frame foot paths are laid in."""
        return self.body.target if self.body is not None else None

    @property
    def planted(self) -> np.ndarray:
        return self.legs.planted

    @property
    def feet(self) -> np.ndarray:
        return self.legs.feet

    @property
    def missed(self) -> np.ndarray:
        return self.legs.missed

    @property
    def stride(self) -> np.ndarray:
        return self.legs.stride

    @property
    def direction(self) -> np.ndarray:
        return self.legs.direction

    @property
    def footholds(self) -> np.ndarray:
        return self.params.footholds

    @property
    def step_height(self) -> float:
        return self.params.step_height
