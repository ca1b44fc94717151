"""The hybrid controller of the paper: a kinematic model that leads, a dynamic one that follows.

Each control tick:
1. the gait clock advances (it waits while a foot is still looking for its foothold);
2. feet that end their swing touch down: a ray along -up finds the support, and the contact
   becomes a point constraint stored in the touched body's frame; feet that start a swing
   are released;
3. foot targets: planted feet follow their anchor on the (moving) support, swinging feet
   follow the upper half of their ellipse relative to the body;
4. posture follows the feet; CCD IK poses the kinematic legs from that posture;
5. the dynamic joints are driven toward the kinematic angles, and a horizontal PID force
   (normal to gravity) pulls the dynamic root after the kinematic one;
6. on a line of footholds (a thread), the planted feet grip (`control.grip`): a torque tips
   the dynamic root's up back onto the kinematic up, its reaction shared by the gripped
   supports. On a footprint it is zero, as in the paper.

Plain numpy, vectorised over legs; the engine is reached only through `Backend`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from skitter.backend.interface import Backend, DynamicState
from skitter.config.creature import CreatureConfig
from skitter.config.scene import Command, Control
from skitter.filters import PID
from skitter.footholds import Footholds, find_footholds, first_entry
from skitter.gait import GaitClock, smoothstep, swing_arc
from skitter.geometry import clamp, cross, matrix_to_quat, normalize
from skitter.kinematics import LegChains
from skitter.posture import FootLayout, Posture, PostureFilter, posture_from_feet
from skitter.similarity import similarity
from skitter.steering import RateLimiter, clip_to_limit, leg_velocities

__all__ = ["SEARCH", "STANCE", "SWING", "HybridController", "Tick"]

STANCE, SWING, SEARCH = 0, 1, 2
_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False
_NO_BODIES = np.zeros(0, dtype=int)
_IK_SWEEPS = 2  # at most, per tick, from the extrapolated angles; it stops at tolerance
_IK_TOLERANCE = 2e-4
# Where a swing's end finds no foothold: shifts along the stride tried in turn, in units of
# half the leg's length, nearest first, ahead before behind (behind first, a creature can
# stall at a gap's edge, stepping back onto the side it stands on).
_GAP_SHIFTS = np.array([1, -1, 2, -2, 3, -3, 4, -4, 5, -5, 6, -6, 7, -7, 8, -8]) / 8.0


@dataclass(frozen=True)
class Tick:
    """What one control tick decided, for recording."""

    kin_root_pos: np.ndarray  # (3,)
    kin_root_rot: np.ndarray  # (3, 3)
    kin_feet: np.ndarray  # (L, 3)
    planted: np.ndarray  # (L,) bool: on a foothold
    anchors: np.ndarray  # (L, 3) world anchor points, NaN where not planted
    root_force: np.ndarray  # (3,)
    grip_torque: np.ndarray  # (3,) on the root; zero on a footprint or with control.grip off
    command: np.ndarray  # (3,) forward, lateral, yaw rate being walked


class HybridController:
    def __init__(
        self,
        creature: CreatureConfig,
        chains: LegChains,
        backend: Backend,
        control: Control,
        control_dt: float,
        world_up: np.ndarray,
        gravity: float,
        command: Command,
    ) -> None:
        s = creature.scale
        g = creature.gait
        # Dynamic similarity (skitter/similarity.py): lengths × s, times × √s.
        law = similarity(creature)
        period = g.period * law.time
        self.ik_tolerance = _IK_TOLERANCE * s
        self.backend = backend
        self.chains = chains
        self.control = control
        self.dt = control_dt
        L, J = chains.n_legs, chains.n_joints
        self.step_height = g.step_height * s
        self.search_depth = g.search_depth * s
        self.search_seconds = g.search_seconds * law.time
        self.body_height = creature.posture.body_height * s
        self.footholds = chains.nominal_footholds(self.body_height)
        self.reach = 0.97 * chains.lengths.sum(axis=1)  # how far a foot may be from its hip
        self.max_stride = g.stride_length * s
        # Fastest a foot may travel under the body: the whole stride within one stance.
        self.max_speed = self.max_stride / (g.duty_factor * period)
        # Turning in place, the outermost nominal foothold moves fastest.
        self.max_yaw_rate = self.max_speed / float(
            np.sqrt((self.footholds[:, :2] ** 2).sum(axis=1)).max()
        )
        self.stride = np.zeros(L)  # per leg: the ellipse's long axis, from the command
        self.direction = np.tile([1.0, 0.0, 0.0], (L, 1))  # body frame, per leg
        self.swing_start = np.zeros(L)  # gait cycles at each leg's last lift-off
        self.limiter = RateLimiter(command.max_accel, command.max_yaw_accel, control_dt)
        self.command_target = np.zeros(3)
        self._command_given: np.ndarray | None = None
        swing_seconds = (1.0 - g.duty_factor) * period
        self.search_step = 2.0 * self.step_height / swing_seconds * control_dt
        self.touch_slack = 1e-3 * s  # a surface this near below a landing foot is touched
        # A foot's radius: how far in front of a face a look starts, and how far behind its
        # last target a foot in the air checks its next move from (footholds.first_entry).
        self.clearance = creature.foot_radius * s
        self.clock = GaitClock(
            period, g.duty_factor, np.array([g.phase_offsets[n] for n in chains.names])
        )
        self.world_up = normalize(world_up)
        self.start_up = self.world_up  # the up the creature is placed with
        self.mode = np.full(L, STANCE)
        self.has_anchor = np.zeros(L, dtype=bool)
        self.anchor_body = np.zeros(L, dtype=int)
        self.anchor_local = np.zeros((L, 3))
        self.hold_rel = np.zeros((L, 3))  # body-frame foot of a leg that found no foothold
        self.liftoff_offset = np.zeros((L, 3))
        self.touch_adjust = np.zeros((L, 3))
        # Each leg's last foothold search (world point, body): a foot that ends its swing
        # on it touches down there, on the face the search saw from the creature's side.
        self.hold_found = np.zeros(L, dtype=bool)
        self.hold_point = np.zeros((L, 3))
        self.hold_body = np.zeros(L, dtype=int)
        self.search_left = np.zeros(L)
        self.missed = np.zeros(L, dtype=int)
        self.stalled = 0.0
        self.feet = np.zeros((L, 3))
        self.free_feet = np.zeros((L, 3))  # per foot: its last point outside every support
        self.layout = FootLayout(chains.side, chains.pair)
        self.filter = PostureFilter(law.per_tick(creature.posture.ema_factor))
        self.posture: Posture | None = None  # filtered: the kinematic body
        # Unfiltered pose from the feet, the frame foot paths are laid in: planning swings
        # from the lagging filtered body would shorten every step by the filter's lag.
        self.target: Posture | None = None
        self.q = chains.rest.copy()
        self.q_before = self.q  # the angles one tick earlier, for the IK's extrapolated start
        self.chain = chains.local_chain(self.q)
        self._segment_quats = np.zeros((L, J, 4))
        self._bases: tuple[np.ndarray, np.ndarray] = (np.zeros((L, 3)), np.zeros((L, 3, 3)))
        self._display_stale = False
        mass = backend.creature_mass
        bp = creature.body_pid
        T = law.time  # per kg: kp × 1/T², ki × 1/T³, kd × 1/T; the limit (m·s) × s·T
        self.body_pid = PID(
            mass * bp.kp / T**2,
            mass * bp.ki / T**3,
            mass * bp.kd / T,
            bp.integral_limit * s * T,
            (3,),
        )
        jp = creature.joint_pid
        kp = np.array(jp.kp)
        self.joint_i_ratio = np.broadcast_to(
            np.divide(jp.ki, kp, out=np.zeros(J), where=kp > 0) / T, (L, J)
        )
        self.joint_integral = PID(0.0, 1.0, 0.0, jp.integral_limit * T, (L, J))
        self.prev_kin_pos = np.zeros(3)
        self.weight_feedforward = mass * gravity * self.world_up
        tipping = mass * gravity * self.body_height  # N·m: the weight's lever about the feet
        self.grip_gains = (tipping * creature.grip.kp, tipping * creature.grip.kd * T)
        self.prev_kin_up = self.world_up
        self._gripping = False  # a grip torque is applied
        self._ticks = 0
        # Per leg: its last foothold was found by distance (a thread, a blade), so the next
        # search starts there rather than with rays that will miss.
        self.held_by_distance = np.zeros(L, dtype=bool)
        self._walked: np.ndarray | None = None  # the command the ellipses were laid for

    # -- start ---------------------------------------------------------------------------
    def place(self, position: np.ndarray, direction: np.ndarray, up: np.ndarray) -> None:
        """Stand the creature on the support found along -`up` from `position`, facing
        `direction`. A 2-D position (x, y) is searched from high above."""
        up = normalize(np.asarray(up, float))
        direction = np.asarray(direction, float)
        forward = np.zeros(3)
        forward[: len(direction)] = direction
        forward = normalize(forward - forward.dot(up) * up)
        if len(position) == 2:
            origin, reach = np.array([position[0], position[1], 0.0]) + up * 50.0, 100.0
        else:
            origin, reach = np.asarray(position, float), 1.0
        hit = self.backend.cast_rays(origin[None], -up[None], reach)
        if np.isfinite(hit.distance[0]):
            ground = hit.point[0]
        else:  # thin supports (blades, threads) slip between rays: take the nearest one
            near, point, _ = self.backend.nearest_support_points(origin[None], 0.2)
            if not near[0]:
                raise ValueError("nothing to stand on along -up from the start position")
            ground = point[0]
        guess = Posture(ground + up * self.body_height, forward, up)
        nominal = guess.position + self.footholds @ guess.rotation.T
        legs = np.arange(self.chains.n_legs)
        holds = self._footholds(legs, nominal, guess)
        if not holds.found.all():
            missing = [self.chains.names[i] for i in np.nonzero(~holds.found)[0]]
            raise ValueError(f"legs {', '.join(missing)} find nothing to stand on at the start")
        self.feet = holds.point
        self._plant(legs, holds.body, holds.point)
        self.start_up = up
        self.posture = self.filter.reset(
            posture_from_feet(self.feet, self.layout, self.body_height, forward, up)
        )
        self.target = self.posture
        self.prev_kin_pos = self.posture.position.copy()
        self.prev_kin_up = self.posture.up
        R = self.posture.rotation
        base_pos, base_rot = self.chains.bases(self.posture.position, R)
        ik = self.chains.solve(
            base_pos,
            base_rot,
            self.feet,
            self.chains.rest,
            max_iterations=100,
            tolerance=self.ik_tolerance,
        )
        self.q = self.q_before = ik.angles
        self.chain = self.chains.local_chain(self.q)
        self.clock.cycles = -1e-9  # legs whose phase starts at the duty factor lift at once
        quat = matrix_to_quat(R)
        self.backend.set_creature_pose(self.posture.position, quat, self.q)
        self._bases = (base_pos, base_rot)
        self._display_stale = True
        self.pose_display()
        if self.control.foot_constraints:
            legs = np.arange(self.chains.n_legs)
            self.backend.attach_feet(legs, self.anchor_body, self.anchor_local)

    # -- the tick ------------------------------------------------------------------------
    def tick(self, state: DynamicState, walking: bool) -> Tick:
        assert self.posture is not None and self.target is not None, "place() the creature first"
        self._ticks += 1
        if walking:
            self._follow_command()
            self._advance_gait()
        feet = self._foot_targets()
        self.feet = feet
        planted = self.planted  # the touch-downs and lift-offs of this tick are done
        # On a line of footholds the roll is kept from the start: upright on a thread's top,
        # inverted beneath it. Elsewhere the feet's footprint decides.
        self.target = posture_from_feet(
            feet,
            self.layout,
            self.body_height,
            self.target.forward,
            self.start_up - self.start_up.dot(self.target.forward) * self.target.forward,
            planted,
        )
        self.posture = self.filter.update(self.target)
        R = self.posture.rotation
        base_pos, base_rot = self.chains.bases(self.posture.position, R)
        local = ((feet - base_pos)[:, None] @ base_rot)[:, 0]
        q, self.chain, _, _ = self.chains.track(
            local, self.q, self.q_before, _IK_SWEEPS, self.ik_tolerance
        )
        self.q_before, self.q = self.q, q
        self._bases = (base_pos, base_rot)
        self._display_stale = True
        kin_feet = base_pos + (self.chain[0][:, -1, None] @ base_rot.transpose(0, 2, 1))[:, 0]
        self._drive_joints(state)
        force = self._follow_force(state)
        torque = self._grip_torque(state, planted) if self.control.grip else _ZERO3
        anchors = np.where(planted[:, None], feet, np.nan)
        return Tick(
            self.posture.position,
            R,
            kin_feet,
            planted,
            anchors,
            force,
            torque,
            self.limiter.value.copy(),
        )

    def pose_display(self) -> None:
        """Pose the engine's kinematic copy (mocap bodies) as the kinematic model stands.

        The copy is only seen: it never collides and rays ignore it. So it is written when
        someone looks (a video frame, a viewer), not on every tick.
        """
        if self._display_stale:
            self._pose_kinematic(*self._bases)
            self._display_stale = False

    @property
    def planted(self) -> np.ndarray:
        return (self.mode == STANCE) & self.has_anchor

    # -- command -------------------------------------------------------------------------
    @property
    def command(self) -> np.ndarray:
        """The command being walked (forward, lateral, yaw rate), after rate limiting."""
        return self.limiter.value

    def set_command(self, target: np.ndarray) -> None:
        """Steer toward (forward m/s, lateral m/s, yaw rad/s), scaled into the feet's limit."""
        if target is self._command_given:
            return  # the same command as last tick (a schedule hands out the same array)
        self._command_given = target
        self.command_target = clip_to_limit(
            np.asarray(target, float), self.footholds, self.max_speed
        )

    def _follow_command(self) -> None:
        """Lay each leg's ellipse along its foot's stance velocity, stride from its speed."""
        command = self.limiter.update(self.command_target)
        if self._walked is not None and (command == self._walked).all():
            return  # a steady command: the ellipses stand as laid
        self._walked = command
        velocity = leg_velocities(command, self.footholds)
        speed = np.sqrt((velocity * velocity).sum(axis=1))
        moving = speed > 1e-9
        self.direction[moving] = velocity[moving] / speed[moving, None]
        self.stride = speed * self.clock.duty * self.clock.period

    # -- gait ----------------------------------------------------------------------------
    def _swing_progress(self, cycles: float, legs: np.ndarray | slice = slice(None)) -> np.ndarray:
        return (cycles - self.swing_start[legs]) / (1.0 - self.clock.duty)

    def _advance_gait(self) -> None:
        clock = self.clock
        old = clock.phases()
        new_cycles = clock.cycles + self.dt / clock.period
        new = clock.phases(new_cycles)
        airborne = self.mode != STANCE
        landing = airborne & (
            (self.mode == SEARCH) | (self._swing_progress(new_cycles) >= 1.0 - 1e-9)
        )
        if landing.any():
            self._touch_down(np.nonzero(landing)[0])
            waiting = landing & (self.mode != STANCE)
            if waiting.any():
                self.stalled += self.dt
                if self.stalled < self.search_seconds:
                    return  # the gait waits for the feet still searching
                self._give_up(np.nonzero(waiting)[0])
        self.stalled = 0.0
        clock.cycles = new_cycles
        stance = self.mode == STANCE
        due = stance & (old < clock.duty) & (new >= clock.duty)
        if not (due.any() or stance.all()):
            return
        # How far each standing foot has been carried from its nominal foothold.
        p = self.target
        assert p is not None
        off = (self.feet - p.position) @ p.rotation - self.footholds
        drift = np.sqrt(off[:, 0] ** 2 + off[:, 1] ** 2)
        # A leg steps on schedule when it has somewhere to go: the command moves it, or it
        # was left off-centre. A leg carried out of its comfortable reach steps early, as
        # long as half the legs stay down.
        moving = self.stride > 0.05 * self.max_stride
        lift = due & (moving | (drift > 0.15 * self.max_stride))
        early = stance & ~due & (drift > 0.65 * self.max_stride)
        if early.any():
            room = self.chains.n_legs // 2 - int((~stance).sum() + lift.sum())
            order = np.argsort(-np.where(early, drift, -1.0))[: max(room, 0)]
            lift[order[early[order]]] = True
        if lift.any():
            self._lift(np.nonzero(lift)[0])

    def _lift(self, legs: np.ndarray) -> None:
        p = self.target
        assert p is not None
        R = p.rotation
        rel = (self.feet[legs] - p.position) @ R
        start = self.footholds[legs] + swing_arc(
            np.zeros(len(legs)),
            self.stride[legs],
            self.step_height,
            self.direction[legs],
            np.array([0, 0, 1.0]),
        )
        self.liftoff_offset[legs] = rel - start
        self.swing_start[legs] = self.clock.cycles
        self._update_touch_adjust(legs, self._swing_end(legs))
        self.mode[legs] = SWING
        self.has_anchor[legs] = False
        if self.control.foot_constraints:
            self.backend.release_feet(legs)

    def _touch_down(self, legs: np.ndarray) -> None:
        """Feet at the end of their swing touch down on the foothold their search found
        there; the others (and searching feet) look along -up for the support."""
        up = self.posture.up if self.posture is not None else self.world_up
        h = self.step_height
        slack = max(0.5 * self.search_step, self.touch_slack)
        ending = legs[self.mode[legs] == SWING]
        if len(ending):
            # A swing that ends on the foothold found there (this tick: the search runs
            # every tick of a swing's last 15%) plants on it: that face was seen from the
            # creature's side. The others end where a free path takes them.
            ends = self._swing_targets(ending, np.ones(len(ending)))
            off = ends - self.hold_point[ending]
            on = self.hold_found[ending] & ((off * off).sum(axis=1) <= slack * slack)
            if on.any():
                self._plant(ending[on], self.hold_body[ending[on]], self.hold_point[ending[on]])
                legs = legs[~np.isin(legs, ending[on])]
                if not len(legs):
                    return
            if not on.all():
                self.feet[ending[~on]] = self._clear_moves(ending[~on], ends[~on])
        self.mode[legs] = SEARCH
        feet = self.feet[legs]
        # The look starts h above the foot, or below the first face above it (an overhang,
        # a plate's underside): never from behind a support. A face right at the foot is
        # touched.
        above = first_entry(self.backend, feet, feet + up * h, 0.0)
        touching = above.blocked & (above.distance <= slack)
        if touching.any():
            self._plant(legs[touching], above.body[touching], above.point[touching])
            legs, feet, above = legs[~touching], feet[~touching], above.take(~touching)
            if not len(legs):
                return
        lift = np.where(
            above.blocked, np.maximum(above.distance - self.clearance, 0.5 * above.distance), h
        )
        origin = feet + up * lift[:, None]
        reach = lift + np.maximum(self.search_left[legs], 0.0)
        down = np.empty_like(origin)
        down[:] = -up
        hits = self.backend.cast_rays(origin, down, float(reach.max()))
        found = np.isfinite(hits.distance) & (hits.distance <= reach)
        found &= hits.normal @ up > 0.0  # a face toward the foot, not a solid's far wall
        close = found & (hits.distance <= lift + slack)
        if close.any():
            self._plant(legs[close], hits.body[close], hits.point[close])
        deeper = legs[~close]
        if len(deeper):
            # Keep reaching down: toward the surface if one is in reach, else by one step.
            far = ~close
            gap = np.where(found[far], hits.distance[far] - lift[far], self.search_step)
            step = np.minimum(gap, self.search_step)
            self.feet[deeper] -= up * step[:, None]
            self.search_left[deeper] -= step

    def _give_up(self, legs: np.ndarray) -> None:
        p = self.target
        assert p is not None
        self.missed[legs] += 1
        self.mode[legs] = STANCE
        self.has_anchor[legs] = False
        self.hold_rel[legs] = (self.feet[legs] - p.position) @ p.rotation

    def _plant(self, legs: np.ndarray, bodies: np.ndarray, points: np.ndarray) -> None:
        self.mode[legs] = STANCE
        self.has_anchor[legs] = True
        self.anchor_body[legs] = bodies
        self.anchor_local[legs] = self.backend.to_local(bodies, points)
        self.feet[legs] = points
        self.free_feet[legs] = points
        if self.control.foot_constraints and self.posture is not None:
            self.backend.attach_feet(legs, bodies, self.anchor_local[legs])

    # -- targets -------------------------------------------------------------------------
    def _foot_targets(self) -> np.ndarray:
        p = self.target
        assert p is not None
        R = p.rotation
        feet = self.feet.copy()
        planted = self.planted
        if planted.any():
            feet[planted] = self.backend.to_world(
                self.anchor_body[planted], self.anchor_local[planted]
            )
        hanging = (self.mode == STANCE) & ~self.has_anchor
        if hanging.any():
            feet[hanging] = p.position + self.hold_rel[hanging] @ R.T
        swing = np.nonzero(self.mode == SWING)[0]
        if len(swing):
            feet[swing] = self._swing_targets(swing, self._swing_progress(self.clock.cycles, swing))
            self.search_left[swing] = self.search_depth
        in_air = (self.mode == SWING) | hanging
        self.free_feet[~in_air] = feet[~in_air]  # on a foothold, or reaching down to one
        moving = np.nonzero(in_air)[0]
        if len(moving):
            feet[moving] = self._clear_moves(moving, feet[moving])
        return feet

    def _clear_moves(self, legs: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """`targets` for feet `legs` in the air, such that a swing path never passes through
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
        start = self.free_feet[legs]
        path = first_entry(
            self.backend, start, targets, self.touch_slack, self.clearance, cloth=False
        )
        free = ~path.blocked
        out = targets
        if path.blocked.any():
            rows = np.nonzero(path.blocked)[0]
            n = path.normal[rows]
            behind = ((path.point[rows] - targets[rows]) * n).sum(axis=1)
            deep = behind > self.clearance
            if deep.any():
                r, n, behind = rows[deep], n[deep], behind[deep]
                reached = np.maximum(path.distance[r] - self.touch_slack, 0.0)
                stop = start[r] + path.direction[r] * reached[:, None]
                onto = targets[r] + behind[:, None] * n
                again = first_entry(self.backend, stop, onto, self.touch_slack, cloth=False)
                short = np.where(again.blocked, self.touch_slack, 0.0)
                out = targets.copy()
                out[r] = stop + again.direction * np.maximum(again.distance - short, 0.0)[:, None]
                free[r] = True
        self.free_feet[legs[free]] = out[free]
        return out

    def _swing_targets(self, legs: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Points on the upper half-ellipse, bent from the lift-off point to the foothold."""
        p = self.target
        assert p is not None
        R = p.rotation
        u = clamp(u, 0.0, 1.0)
        rel = self.footholds[legs] + swing_arc(
            u, self.stride[legs], self.step_height, self.direction[legs], np.array([0.0, 0.0, 1.0])
        )
        w = smoothstep(u)[:, None]
        # The support under the end point moves; look again in the swing's second half, when
        # the bend toward it carries most weight (the first look is at lift-off): every
        # third tick, then every tick over the last 15%, so that the foot comes down on the
        # surface and not above it, which would stall the gait while it reaches down.
        # (Looking only a few times and riding the foothold on its body in between was
        # tried: it costs a quarter of the bridge's distance, as feet arrive off target.)
        late = (u >= 0.85) | ((u >= 0.5) & (self._ticks % 3 == 0))
        if late.any():
            self._update_touch_adjust(legs[late], self._swing_end(legs[late]))
        return (
            p.position
            + (rel + (1.0 - w) * self.liftoff_offset[legs]) @ R.T
            + w * self.touch_adjust[legs]
        )

    def _swing_end(self, legs: np.ndarray) -> np.ndarray:
        """Nominal touch-down points (world): the front of each ellipse."""
        p = self.target
        assert p is not None
        end_rel = self.footholds[legs] + 0.5 * self.stride[legs, None] * self.direction[legs]
        return p.position + end_rel @ p.rotation.T

    def _footholds(self, legs: np.ndarray, nominal: np.ndarray, p: Posture) -> Footholds:
        """Search near the nominal points for where legs `legs` can stand (footholds.py)."""
        hips = p.position + self.chains.attach[legs] @ p.rotation.T
        toward = -self.chains.side[legs, None] * p.rotation[:, 1]
        planted = self.planted
        holds = find_footholds(
            self.backend,
            nominal,
            p.up,
            toward,
            hips,
            self.reach[legs],
            self.step_height + self.search_depth,
            self.anchor_body[planted],  # repeats are harmless: only membership is asked
            self.held_by_distance[legs],
            self.clearance,
        )
        self.held_by_distance[legs] = holds.by_distance
        self.hold_found[legs], self.hold_point[legs] = holds.found, holds.point
        self.hold_body[legs] = holds.body
        return holds

    def _update_touch_adjust(self, legs: np.ndarray, ends: np.ndarray) -> None:
        """Bend each swing's end onto the foothold found near its nominal end point, or,
        where there is none or it lies down in a gap (between boards, off an edge), onto
        the nearest one found along the swing's direction, ahead or behind."""
        assert self.target is not None
        holds = self._footholds(legs, ends, self.target)
        found, point = holds.found, holds.point
        lost = ~found | (self._in_gap(ends, point) & ~holds.by_distance)
        rows = np.nonzero(lost)[0]
        if len(rows):
            rows = rows[~self._foot_spans(legs[rows], ends[rows])]
        if len(rows):
            found, point = found.copy(), point.copy()
            there, where, body = self._across_gap(legs[rows], ends[rows])
            found[rows] |= there
            point[rows] = np.where(there[:, None], where, point[rows])
            moved = legs[rows[there]]  # the touch-down plants on the foothold found instead
            self.hold_found[moved], self.hold_point[moved] = True, where[there]
            self.hold_body[moved] = body[there]
            self.held_by_distance[moved] = False
        self.touch_adjust[legs] = np.where(found[:, None], point - ends, 0.0)

    def _in_gap(self, ends: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Footholds down in a gap between broad supports: more than a step height below
        their nominal ends, on a face turned more than 60° from up (a board's end face
        below the seam), or deeper than a foot looks at all (step height plus search
        depth). A foothold on a narrow support (a thread, a blade, a pole) is where it is:
        its flank is what a foot holds."""
        p = self.target
        assert p is not None
        depth = (ends - points) @ p.up
        h = self.step_height
        deep = depth > h + self.search_depth
        low = (depth > h) & ~deep
        if low.any():
            rows = np.nonzero(low)[0]
            down = np.broadcast_to(-p.up, (len(rows), 3))
            hits = self.backend.cast_rays(points[rows] + p.up * h, down, 2.0 * h)
            deep[rows] = ~np.isfinite(hits.distance) | (hits.normal @ p.up < 0.5)
        if deep.any():
            rows = np.nonzero(deep)[0]
            narrow, _, _ = self.backend.nearest_support_points(points[rows], self.clearance)
            deep[rows] = ~narrow
        return deep

    def _foot_spans(self, legs: np.ndarray, ends: np.ndarray) -> np.ndarray:
        """Whether a surface lies within a foot's radius of each end, ahead or behind along
        the stride: then the gap there is narrower than the foot, which rests on its edge
        (the spider at scale 1 on the seams of the board bridge)."""
        p = self.target
        assert p is not None
        along = self.direction[legs] @ p.rotation.T
        r = self.clearance
        probes = np.concatenate([ends + r * along, ends - r * along])
        span = self.step_height + self.search_depth
        down = np.broadcast_to(-p.up, probes.shape)
        hits = self.backend.cast_rays(probes + p.up * span, down, 2.0 * span)
        ok = np.isfinite(hits.distance) & (hits.normal @ p.up >= 0.5)
        ok &= (np.concatenate([ends, ends]) - hits.point) @ p.up <= span
        return ok.reshape(2, -1).any(axis=0)

    def _across_gap(
        self, legs: np.ndarray, ends: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Footholds (found, point, body) for legs `legs` whose nominal ends `ends` have
        none: the nearest found along the stride's direction, up to half the leg's length
        ahead or behind. A gap narrower than the foot is bridged by the foot itself; one
        wider (the seams of a board bridge, for an ant-sized creature) needs a step that
        avoids it."""
        p = self.target
        assert p is not None
        n, k = len(legs), len(_GAP_SHIFTS)
        along = self.direction[legs] @ p.rotation.T  # (n, 3) world
        shift = 0.5 * self.chains.lengths[legs].sum(axis=1)[:, None] * _GAP_SHIFTS[None, :]
        candidates = (ends[:, None] + shift[..., None] * along[:, None]).reshape(-1, 3)
        rep = np.repeat(legs, k)
        hips = p.position + self.chains.attach[rep] @ p.rotation.T
        holds = find_footholds(
            self.backend,
            candidates,
            p.up,
            -self.chains.side[rep, None] * p.rotation[:, 1],
            hips,
            self.reach[rep],
            self.step_height + self.search_depth,
            self.anchor_body[self.planted],
            None,
            self.clearance,
        )
        ok = (holds.found & ~self._in_gap(candidates, holds.point)).reshape(n, k)
        pick = np.argmax(ok, axis=1)  # the first found: the shifts go out from the end
        rows = np.arange(n)
        return (
            ok[rows, pick],
            holds.point.reshape(n, k, 3)[rows, pick],
            holds.body.reshape(n, k)[rows, pick],
        )

    # -- kinematic display and dynamic drive ---------------------------------------------
    def _pose_kinematic(self, base_pos: np.ndarray, base_rot: np.ndarray) -> np.ndarray:
        points = base_pos[:, None] + self.chain[0] @ base_rot.transpose(0, 2, 1)
        d = (points[:, 1:] - points[:, :-1]) / self.chains.lengths[..., None]
        # Capsules are round, so the shortest turn from +x onto each segment poses it:
        # q = (1 + dx, 0, -dz, dy) / sqrt(2 + 2 dx).
        quat = self._segment_quats
        quat[..., 0] = 1.0 + d[..., 0]
        quat[..., 2] = -d[..., 2]
        quat[..., 3] = d[..., 1]
        quat /= np.sqrt(np.maximum(2.0 * quat[..., :1], 1e-18))
        quat[quat[..., 0] < 1e-9] = (0.0, 0.0, 0.0, 1.0)  # pointing straight back along -x
        assert self.posture is not None
        self.backend.set_kinematic_pose(
            self.posture.position, matrix_to_quat(self.posture.rotation), points[:, :-1], quat
        )
        return points

    def _drive_joints(self, state: DynamicState) -> None:
        integral = self.joint_integral.update(self.q - state.joint_q, 0.0, self.dt)
        self.backend.set_joint_targets(self.q + self.joint_i_ratio * integral)

    def _follow_force(self, state: DynamicState) -> np.ndarray:
        assert self.posture is not None
        pos = self.posture.position
        error = pos - state.root_pos
        rate = (pos - self.prev_kin_pos) / self.dt - state.root_vel
        self.prev_kin_pos = pos.copy()
        if self.control.follow_vertical:
            # The ablation: a full 3-D position controller, which must carry the weight to
            # hold the body at the kinematic height. The support then feels little of it.
            force = self.body_pid.update(error, rate, self.dt) + self.weight_feedforward
        else:
            # Horizontal only (normal to gravity), as in the paper, so the supports carry
            # all the weight. On a wall or ceiling too: there the feet's constraints hold it.
            # (A plane normal to the body's up instead let a tilted body lean part of its
            # weight on this force: 8% on the 45° slope, 16% on the wall, up to 45% in grass.)
            up = self.world_up
            error = error - error.dot(up) * up
            rate = rate - rate.dot(up) * up
            self.body_pid.integral -= self.body_pid.integral.dot(up) * up
            force = self.body_pid.update(error, rate, self.dt)
        self.backend.apply_root_force(force)
        return force

    def _grip_torque(self, state: DynamicState, planted: np.ndarray) -> np.ndarray:
        """PD torque tipping the dynamic up onto the kinematic up (yaw is left to the legs),
        scaled by how nearly the stance is a line.

        Its reaction goes to the supports the planted feet hold, so the creature and its
        supports together gain no angular momentum from it, and no force: the weight still
        rests on the supports as before.
        """
        assert self.posture is not None and self.target is not None
        up, before = self.posture.up, self.prev_kin_up
        self.prev_kin_up = up
        weight = self.target.line_weight
        if weight <= 0.0 or not planted.any():
            if self._gripping:
                self.backend.apply_grip_torque(_ZERO3, _NO_BODIES)
                self._gripping = False
            return _ZERO3
        dyn_up = state.root_up
        axis = cross(dyn_up, up)
        sin = math.sqrt(float(axis @ axis))
        tilt = axis * (math.atan2(sin, float(dyn_up @ up)) / max(sin, 1e-12))
        spin = state.root_angvel - cross(before, up) / self.dt  # relative to the kinematic up
        spin = spin - float(spin @ dyn_up) * dyn_up
        kp, kd = self.grip_gains
        torque = weight * (kp * tilt - kd * spin)
        self.backend.apply_grip_torque(torque, self.anchor_body[planted])
        self._gripping = True
        return torque
