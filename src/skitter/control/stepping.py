"""Stepping: the gait clock, touch-down, lift-off, and feet that find nothing.

The clock waits while a foot is still searching for its foothold (up to
`StepParams.search_seconds`; then the foot gives up and hangs). A leg lifts when its phase
passes the duty factor and it has somewhere to go, or early when carried out of reach.
"""

from __future__ import annotations

import numpy as np

from skitter.backend.interface import Backend
from skitter.config.scene import Control
from skitter.control.landing import Landing
from skitter.control.legs import HANGING, PLANTED, SEARCH, SWING, LegState
from skitter.control.params import StepParams
from skitter.control.swing import Swings
from skitter.footholds import FAN_COS_SIN, first_entry
from skitter.gait import GaitClock
from skitter.kernels import LIFT_UNDONE, TOUCH_UNDONE, kernel
from skitter.posture import Posture

__all__ = ["Stepper", "lift_off", "plant", "swing_progress"]

_NO_LEGS = np.zeros(0, dtype=np.int64)
_NO_LEGS.flags.writeable = False


def swing_progress(
    legs: LegState, clock: GaitClock, cycles: float, which: np.ndarray | slice = slice(None)
) -> np.ndarray:
    """0 at lift-off, 1 at the end of the swing, for legs `which` at `cycles`."""
    return (cycles - legs.swing_start[which]) / (1.0 - clock.duty)


def plant(
    backend: Backend, legs: LegState, which: np.ndarray, bodies: np.ndarray, points: np.ndarray
) -> None:
    """Legs `which` stand on `points` (world) of `bodies`; the anchor is kept in the body's
    frame, so the foot moves with a support that bends or swings."""
    legs.mode[which] = PLANTED
    legs.anchor_body[which] = bodies
    legs.anchor_local[which] = backend.to_local(bodies, points)
    legs.feet[which] = points
    legs.free_feet[which] = points
    legs.surface[which] = backend.surfaces(bodies, points)


def lift_off(
    stance: np.ndarray,
    old_phase: np.ndarray,
    new_phase: np.ndarray,
    duty: float,
    feet: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    footholds: np.ndarray,
    stride: np.ndarray,
    max_stride: float,
) -> np.ndarray:
    """(L,) bool: the standing legs (`stance`) that lift off this tick, the clock having
    moved their phases from `old_phase` to `new_phase`; `feet` (L, 3) world, `footholds`
    (L, 3) nominal in the body frame at `position`, `rotation`. The numpy reference of
    kernels/stepping.py."""
    due = stance & (old_phase < duty) & (new_phase >= duty)
    lift = np.zeros(len(stance), dtype=bool)
    if not (due.any() or stance.all()):
        return lift
    # How far each standing foot has been carried from its nominal foothold.
    off = (feet - position) @ rotation - footholds
    drift = np.sqrt(off[:, 0] ** 2 + off[:, 1] ** 2)
    # A leg steps on schedule when it has somewhere to go: the command moves it, or it
    # was left off-centre. A leg carried out of its comfortable reach steps early, as
    # long as half the legs stay down.
    moving = stride > 0.05 * max_stride
    lift = due & (moving | (drift > 0.15 * max_stride))
    early = stance & ~due & (drift > 0.65 * max_stride)
    if early.any():
        room = len(stance) // 2 - int((~stance).sum() + lift.sum())
        order = np.argsort(-np.where(early, drift, -1.0))[: max(room, 0)]
        lift[order[early[order]]] = True
    return lift


class Stepper:
    """The gait clock and each leg's passage through its modes."""

    def __init__(
        self,
        backend: Backend,
        control: Control,
        params: StepParams,
        clock: GaitClock,
        swings: Swings,
        landing: Landing,
    ) -> None:
        self.backend = backend
        self.control = control
        self.params = params
        self.clock = clock
        self.swings = swings
        self.landing = landing
        self.stalled = 0.0  # seconds the clock has waited for searching feet
        # How near its foothold a foot coming down plants on it.
        self.landing_slack = max(0.5 * params.search_step, params.touch_slack)
        # The compiled kernels, resolved once (None: the numpy references).
        self.compiled_clock = kernel("stepping", "clock") if backend.compiled else None
        self.compiled_lift_off = kernel("stepping", "lift_off") if backend.compiled else None
        # Whether a swing may search again this tick (the compiled clock says; else yes).
        self.late_swings = True
        # What the compiled clock writes: each leg's phase before and after, the legs
        # landing and those lifting.
        n = len(params.footholds)
        self._phases = np.zeros((2, n))
        self._landing = np.zeros(n, dtype=bool)
        self._lift = np.zeros(n, dtype=bool)
        # The swings' ends and the lift-offs in one compiled call each (kernels/footfalls.py)
        # where the search is compiled and settles nothing over edges; else numpy's steps.
        geometry = backend.foothold_tables() if backend.compiled else None
        self.footfalls: _Footfalls | None = None
        if geometry is not None and not landing.over_edges:
            self.footfalls = _Footfalls(backend, control, params, landing, geometry)

    def advance(self, legs: LegState, target: Posture, posture: Posture, tick: int) -> None:
        """One control period of the gait: touch-downs, then the clock, then lift-offs.
        `target` is the last tick's unfiltered posture, `posture` the filtered one."""
        clock, params = self.clock, self.params
        new_cycles = self.next_cycles()
        if self.compiled_clock is not None:
            landing, lift = self._landing, self._lift  # the clock's, written in place
            landing_any, lifting, self.late_swings = self.compiled_clock(
                legs.mode, legs.swing_start, clock.cycles, new_cycles, tick, clock.offsets,
                clock.duty, legs.feet, target.position, target.rotation, params.footholds,
                legs.stride, params.max_stride, self._phases, landing, lift,
            )  # fmt: skip
            old, new = self._phases
            self._after_clock(
                legs, target, posture, tick, new_cycles, landing, landing_any, lift, lifting,
                old, new,
            )  # fmt: skip
            return
        self.late_swings = True
        old = clock.phases()
        new = clock.phases(new_cycles)
        landing = legs.airborne & (
            (legs.mode == SEARCH) | (swing_progress(legs, clock, new_cycles) >= 1.0 - 1e-9)
        )
        landing_any = bool(landing.any())
        self._after_clock(
            legs, target, posture, tick, new_cycles, landing, landing_any, None, False, old, new
        )

    def next_cycles(self) -> float:
        """The gait's cycles a control period on."""
        return self.clock.cycles + self.params.dt / self.clock.period

    @property
    def clock_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """What the compiled clock writes (kernels/stepping.py `clock`): each leg's phase
        before and after (2, L), the legs landing (L,) and those lifting (L,)."""
        return self._phases, self._landing, self._lift

    def ticked(self, new_cycles: float) -> None:
        """The clock moved on to `new_cycles`, with no leg landing or lifting (a compiled
        tick's: control/rigid_tick.py `RigidTick.walk`)."""
        self.stalled = 0.0
        self.clock.cycles = new_cycles

    def after_clock(
        self, legs: LegState, target: Posture, posture: Posture, tick: int, new_cycles: float,
        said: np.ndarray,
    ) -> None:  # fmt: skip
        """The rest of `advance` after its compiled clock, which `said` (kernels/tick.py
        `walk_tick`: any leg landing, any lifting, whether a swing may search this tick)
        and wrote into `clock_arrays`."""
        self.late_swings = bool(said[2])
        old, new = self._phases
        self._after_clock(
            legs, target, posture, tick, new_cycles, self._landing, bool(said[0]), self._lift,
            bool(said[1]), old, new,
        )  # fmt: skip

    def _after_clock(
        self,
        legs: LegState,
        target: Posture,
        posture: Posture,
        tick: int,
        new_cycles: float,
        landing: np.ndarray,
        landing_any: bool,
        lift: np.ndarray | None,
        lifting: bool,
        old: np.ndarray,
        new: np.ndarray,
    ) -> None:
        """`advance` once the clock has said which legs are `landing` (L,) and, where none
        lands and it knows, which `lift` (L,; None: ask `lift_off`), each leg's phase
        `old` and `new` (L,) moving to `new_cycles`."""
        if landing_any:
            lift = None
            if self.touch_down(legs, landing, target, posture.up, tick) and self._waits(
                legs, landing, target
            ):
                return
        self._lifts(legs, target, new_cycles, lift, lifting, old, new)

    def after_footfalls(
        self, legs: LegState, target: Posture, posture: Posture, tick: int, new_cycles: float,
        said: np.ndarray,
    ) -> None:  # fmt: skip
        """The rest of `advance` after a compiled walk's clock and footfalls, where these
        left Python more to do (kernels/footfalls.py `land_and_lift`, which said what in
        `said[5]`; the clock said the rest in `said`, as to `after_clock`)."""
        stop = int(said[5])
        if stop == TOUCH_UNDONE:  # nothing done: all of it here
            self.after_clock(legs, target, posture, tick, new_cycles, said)
            return
        self.late_swings = bool(said[2])
        old, new = self._phases
        if stop == LIFT_UNDONE:  # touched down where any did: the lift-offs' numpy
            lift = None if said[0] else self._lift  # (decided again after touch-downs)
            self._lifts(legs, target, new_cycles, lift, True, old, new)
            return
        # LEGS_LEFT: touched down, some landing legs not planted (`touch_down`'s rest).
        landing = self._landing
        left = self._left_swings(legs)
        if self._search_left(legs, landing, left, posture.up) and self._waits(
            legs, landing, target
        ):
            return
        self._lifts(legs, target, new_cycles, None, False, old, new)

    def _waits(self, legs: LegState, landing: np.ndarray, target: Posture) -> bool:
        """Feet among the legs `landing` still in the air after touching down: whether the
        gait waits for them this tick (up to `search_seconds`; then they give up)."""
        params = self.params
        self.stalled += params.dt
        if self.stalled < params.search_seconds:
            return True  # the gait waits for the feet still searching
        self.give_up(legs, np.nonzero(landing & ~legs.stance)[0], target)
        return False

    def _lifts(
        self,
        legs: LegState,
        target: Posture,
        new_cycles: float,
        lift: np.ndarray | None,
        lifting: bool,
        old: np.ndarray,
        new: np.ndarray,
    ) -> None:
        """The clock moves on to `new_cycles`, and the legs `lift` (L,; None: ask
        `lift_off`, from each leg's phase `old` and `new`) lift off."""
        clock, params = self.clock, self.params
        self.ticked(new_cycles)
        if lift is None:
            decide = self.compiled_lift_off or lift_off
            lift = decide(
                legs.stance, old, new, clock.duty, legs.feet, target.position,
                target.rotation, params.footholds, legs.stride, params.max_stride,
            )  # fmt: skip
            lifting = bool(lift.any())
        if lifting:
            falls = self.footfalls
            if falls is None or not falls.lift(legs, lift, target, clock.cycles):
                self.lift(legs, np.nonzero(lift)[0], target)

    def lift(self, legs: LegState, which: np.ndarray, target: Posture) -> None:
        """Legs `which` leave their footholds and start their swings; the search for where
        each will land starts now. (The numpy steps: kernels/footfalls.py's first.)"""
        legs.liftoff_offset[which] = self.swings.start_offset(legs, which, target)
        legs.swing_start[which] = self.clock.cycles
        self.landing.aim(legs, which, self.swings.end(legs, which, target), target)
        legs.mode[which] = SWING
        if self.control.foot_constraints:
            self.backend.release_feet(which)

    def touch_down(
        self, legs: LegState, landing: np.ndarray, target: Posture, up: np.ndarray, tick: int
    ) -> bool:
        """Feet at the end of their swing (the legs `landing`, (L,)) touch down on the
        foothold their search found there; the others (and searching feet) look along -`up`
        for the support. Returns whether any of them is still in the air."""
        slack = self.landing_slack
        left = (
            None
            if self.footfalls is None
            else self._swings_end_compiled(legs, landing, target, slack)
        )
        if left is None:
            left = self._swings_end(legs, np.flatnonzero(landing), target, tick, slack)
        return self._search_left(legs, landing, left, up)

    def _search_left(
        self, legs: LegState, landing: np.ndarray, left: np.ndarray, up: np.ndarray
    ) -> bool:
        """The legs `left` of those `landing` (L,), down on no foothold, search along -`up`
        for the support: whether any landing leg is still in the air."""
        if not len(left):
            return False  # all planted (no array made, on most touch-downs)
        self._search_down(legs, left, up, self.landing_slack)
        return bool((landing & ~legs.stance).any())

    def _swings_end_compiled(
        self, legs: LegState, landing: np.ndarray, target: Posture, slack: float
    ) -> np.ndarray | None:
        """`_swings_end` for the legs `landing` (L,) by kernels/footfalls.py, then the
        swings off their footholds kept out of solids; None where it did nothing (a
        foothold lost to a gap)."""
        assert self.footfalls is not None
        left_count = self.footfalls.touch_down(legs, landing, target, slack)
        if left_count is None:
            return None
        return self._left_swings(legs) if left_count else _NO_LEGS

    def _left_swings(self, legs: LegState) -> np.ndarray:
        """The landing legs the compiled touch-down left unplanted (`_Footfalls.left`),
        those of them swinging kept out of solids at their arcs' ends."""
        assert self.footfalls is not None
        left, ends = np.flatnonzero(self.footfalls.left), self.footfalls.ends
        off = left[legs.mode[left] == SWING]
        if len(off):
            legs.feet[off] = self.swings.clear_moves(legs, off, ends[off])
        return left

    def _swings_end(
        self, legs: LegState, which: np.ndarray, target: Posture, tick: int, slack: float
    ) -> np.ndarray:
        """The swings among the landing legs `which` come down: on the foothold found for
        each, if within `slack` of its arc's end, else where a free path takes them.
        Returns the landing legs not planted."""
        ending = which[legs.mode[which] == SWING]
        if len(ending):
            # A swing that ends on the foothold found there (this tick: the search runs
            # every tick of a swing's last 15%) plants on it: that face was seen from the
            # creature's side. The others end where a free path takes them.
            ends = self.swings.targets(legs, ending, np.ones(len(ending)), target, tick)
            off = ends - legs.hold_point[ending]
            on = legs.hold_found[ending] & ((off * off).sum(axis=1) <= slack * slack)
            if on.any():
                self._plant(
                    legs, ending[on], legs.hold_body[ending[on]], legs.hold_point[ending[on]]
                )
                # `which` less those planted (np.isin costs ~100 µs here, a mask ~2)
                left = np.ones(len(legs.mode), dtype=bool)
                left[ending[on]] = False
                which = which[left[which]]
                if not len(which):
                    return which
            if not on.all():
                legs.feet[ending[~on]] = self.swings.clear_moves(legs, ending[~on], ends[~on])
        return which

    def _search_down(self, legs: LegState, which: np.ndarray, up: np.ndarray, slack: float) -> None:
        """Legs `which`, down but on no foothold, search along -`up` for the support."""
        params = self.params
        h = params.step_height
        legs.mode[which] = SEARCH
        feet = legs.feet[which]
        # The look starts h above the foot, or below the first face above it (an overhang,
        # a plate's underside): never from behind a support. A face right at the foot is
        # touched.
        above = first_entry(self.backend, feet, feet + up * h, 0.0)
        touching = above.blocked & (above.distance <= slack)
        if touching.any():
            self._plant(legs, which[touching], above.body[touching], above.point[touching])
            which, feet, above = which[~touching], feet[~touching], above.take(~touching)
            if not len(which):
                return
        lift = np.where(
            above.blocked, np.maximum(above.distance - params.clearance, 0.5 * above.distance), h
        )
        origin = feet + up * lift[:, None]
        reach = lift + np.maximum(legs.search_left[which], 0.0)
        down = np.empty_like(origin)
        down[:] = -up
        hits = self.backend.cast_rays(origin, down, float(reach.max()))
        found = np.isfinite(hits.distance) & (hits.distance <= reach)
        found &= hits.normal @ up > 0.0  # a face toward the foot, not a solid's far wall
        close = found & (hits.distance <= lift + slack)
        if close.any():
            self._plant(legs, which[close], hits.body[close], hits.point[close])
        deeper = which[~close]
        if len(deeper):
            # Keep reaching down: toward the surface if one is in reach, else by one step.
            far = ~close
            gap = np.where(found[far], hits.distance[far] - lift[far], params.search_step)
            step = np.minimum(gap, params.search_step)
            legs.feet[deeper] -= up * step[:, None]
            legs.search_left[deeper] -= step

    def give_up(self, legs: LegState, which: np.ndarray, target: Posture) -> None:
        """Legs `which` found nothing: they hang, held still in the body's frame."""
        legs.missed[which] += 1
        legs.mode[which] = HANGING
        legs.hold_rel[which] = (legs.feet[which] - target.position) @ target.rotation

    def _plant(
        self, legs: LegState, which: np.ndarray, bodies: np.ndarray, points: np.ndarray
    ) -> None:
        plant(self.backend, legs, which, bodies, points)
        if self.control.foot_constraints:
            self.backend.attach_feet(which, bodies, legs.anchor_local[which])


class _Footfalls:
    """The swings' ends and the lift-offs by kernels/footfalls.py, in one call each, with
    the tables they read resolved once. Each says where it did nothing (a foothold lost
    to a gap): then the numpy steps run, from the same state."""

    def __init__(
        self,
        backend: Backend,
        control: Control,
        params: StepParams,
        landing: Landing,
        geometry: tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]],
    ) -> None:
        self.touch_kernel = kernel("footfalls", "touch_down_swings")
        self.lift_kernel = kernel("footfalls", "lift_swings")
        p, chains = params, landing.chains
        self.footholds = p.footholds
        # The search's constants (kernels/footfalls.py `Search` but the legs' strides and
        # directions, which the command lays anew).
        self.hips = (chains.attach, landing.side, landing.reach, p.step_height)
        self.reach = (p.search_depth, p.clearance, FAN_COS_SIN, *geometry)
        self.surfaces = backend.surface_tables()
        self.poses = backend.body_poses()
        constraints = bool(control.foot_constraints)
        eqs, obj2id, eq_data, eq_active = backend.foot_tables()
        self.attach = (constraints, eqs, obj2id, eq_data, eq_active)
        self.release = (constraints, eqs, eq_active)
        n = chains.n_legs
        self.ends = np.zeros((n, 3))
        self.left = np.zeros(n, dtype=bool)

    def _asked(self, legs: LegState) -> tuple[tuple, tuple]:
        """The search's inputs and the legs' hold state (the legs' own arrays, which
        assigning writes in place: control/legs.py)."""
        search = (self.footholds, legs.stride, legs.direction, *self.hips, *self.reach)
        holds = (
            legs.anchor_body, legs.held_by_distance, legs.hold_found, legs.hold_point,
            legs.hold_body, legs.touch_adjust,
        )  # fmt: skip
        return search, holds

    def touch_down(
        self, legs: LegState, landing: np.ndarray, target: Posture, slack: float
    ) -> int | None:
        """`Stepper._swings_end` for the legs `landing` (L,), but the swings off their
        footholds kept out of solids: how many landing legs are not planted (those in
        `left`, the swings' arc ends in `ends` (L, 3)); None where it did nothing."""
        search, holds = self._asked(legs)
        done, left = self.touch_kernel(
            landing, target.position, target.rotation, target.up, legs.mode, search, holds,
            legs.liftoff_offset, slack, legs.anchor_local, legs.feet, legs.free_feet,
            legs.surface, *self.surfaces, *self.poses, *self.attach, self.ends, self.left,
        )  # fmt: skip
        return int(left) if done else None

    def lift(self, legs: LegState, lifting: np.ndarray, target: Posture, cycles: float) -> bool:
        """`Stepper.lift` for the legs `lifting` (L,) at the gait's `cycles`; False where
        it did nothing."""
        search, holds = self._asked(legs)
        done: bool = self.lift_kernel(
            lifting, cycles, target.position, target.rotation, target.up, legs.mode, search,
            holds, legs.liftoff_offset, legs.swing_start, legs.feet, *self.release,
        )  # fmt: skip
        return done
