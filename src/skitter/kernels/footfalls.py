"""A tick's footfalls compiled: the swings that end this tick planting on the footholds found
for them, and the legs that lift off starting their swings (`Stepper.touch_down`'s and
`Stepper.lift`'s common paths), each in one call with the search they make.

Their numpy reference is the steps' own code with the kernels off, which this follows in
order: the nominal ends and the last search (`Swings.end`, `Landing.aim` by
kernels/landing.py `aim`), each swing's bend toward its foothold, the arc's end
(kernels/swing.py `arc_points`), the plant (the anchor in the touched body's frame, the
surface under it, the foot's point constraint) and the lift (the offset a swing bends away
from, the swing's start, the constraint let go). To the bit: numpy's products with a frame
are OpenBLAS's, and are taken here as it takes them (`_times_rt`, `_times_r`: fused
multiply-adds in its kernels' order), so a run is the same with these on or off.

Where a search loses a foothold (a gap) the rest is numpy's (`Landing.settle` looks along
the stride): then these change nothing and say so, and the caller runs the numpy steps
from the same state. A foot that does not come down on its foothold is left to the numpy
rest of the touch-down (it is kept out of solids, and searches down).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from skitter.kernels import FOOTFALLS_DONE, LEGS_LEFT, LIFT_UNDONE, TOUCH_UNDONE
from skitter.kernels.drive import _fma
from skitter.kernels.footholds import Narrow
from skitter.kernels.landing import aim, planted_bodies
from skitter.kernels.rays import Tables, example_tables
from skitter.kernels.stepping import lift_off
from skitter.kernels.surfaces import surfaces_of
from skitter.kernels.swing import arc_points

__all__ = ["land_and_lift", "lift_swings", "touch_down_swings", "warm_up"]

PLANTED, HANGING, SWING = 0, 1, 2  # control/legs.py LegMode

# What a search reads (`Landing.aim`'s): the nominal footholds (L, 3), strides (L,) and
# their directions (L, 3), the hips (L, 3), sides (L,) and reaches (L,), the step height,
# the search's depth, the clearance, the fan's cosines and sines, the supports' tables.
Search = tuple[
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    np.ndarray,
    float,
    float,
    float,
    np.ndarray,
    Tables,
    Narrow,
]
# What it writes, and reads: the legs' anchor bodies (L,) and hold state (`held_by_distance`,
# `hold_found`, `hold_point`, `hold_body`), and each swing's bend (`touch_adjust`, (L, 3)).
Holds = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
# The supports' surfaces, by body (kernels/surfaces.py `surfaces_of`'s tables, in order).
SurfaceTables = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray
]


@njit(cache=True, nogil=True, inline="always")
def _times_rt(a0: float, a1: float, a2: float, r: np.ndarray, i: int, alone: bool) -> float:
    """Element i of (a @ r.T) for a row a of an (n, 3) @ (3, 3) product, as numpy rounds
    it: OpenBLAS's gemm, fused in order; for a single row (`alone`) its gemv, in its order."""
    if alone:
        return _fma(a2, r[i, 2], _fma(a0, r[i, 0], a1 * r[i, 1]))
    return _fma(a2, r[i, 2], _fma(a1, r[i, 1], a0 * r[i, 0]))


@njit(cache=True, nogil=True, inline="always")
def _times_r(a0: float, a1: float, a2: float, r: np.ndarray, j: int) -> float:
    """Element j of (a @ r) for a row a of an (n, 3) @ (3, 3) product, as numpy rounds it
    (and each of an (n, 1, 3) @ (n, 3, 3)'s): fused in order, whatever n."""
    return _fma(a2, r[2, j], _fma(a1, r[1, j], a0 * r[0, j]))


@njit(cache=True, nogil=True)
def _legs_in(mask: np.ndarray) -> np.ndarray:
    """The legs where `mask` (L,) holds, in order."""
    count = 0
    for leg in range(mask.shape[0]):
        count += mask[leg]
    which = np.empty(count, dtype=np.int64)
    k = 0
    for leg in range(mask.shape[0]):
        if mask[leg]:
            which[k] = leg
            k += 1
    return which


@njit(cache=True, nogil=True)
def _search_ends(
    which: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    up: np.ndarray,
    mode: np.ndarray,
    search: Search,
    holds: Holds,
) -> bool:
    """`Landing.aim` for legs `which` at their nominal ends (`Swings.end`): the search, and
    each swing's bend toward its foothold (`touch_adjust`). False, with the legs' hold
    state as it was and no bend written, where a foothold is lost (then `Landing.settle`
    looks along the stride, in numpy)."""
    footholds, stride, direction, attach, side, reach, height, depth, clearance = search[:9]
    fan, tables, narrow = search[9:]
    anchor_body, held_by_distance, hold_found, hold_point, hold_body, touch_adjust = holds
    n = which.shape[0]
    ends = np.empty((n, 3))
    for k in range(n):
        leg = which[k]
        e0 = footholds[leg, 0] + 0.5 * stride[leg] * direction[leg, 0]
        e1 = footholds[leg, 1] + 0.5 * stride[leg] * direction[leg, 1]
        e2 = footholds[leg, 2] + 0.5 * stride[leg] * direction[leg, 2]
        for i in range(3):
            ends[k, i] = position[i] + _times_rt(e0, e1, e2, rotation, i, n == 1)
    by_distance, was_found = held_by_distance[which], hold_found[which]
    was_point, was_body = hold_point[which], hold_body[which]
    found, point, lost = aim(
        which, ends, position, rotation, up, attach, side, reach, height, depth, clearance,
        planted_bodies(mode, anchor_body), held_by_distance, hold_found, hold_point,
        hold_body, fan, tables, narrow,
    )  # fmt: skip
    if lost.any():
        for k in range(n):
            leg = which[k]
            held_by_distance[leg], hold_found[leg] = by_distance[k], was_found[k]
            hold_point[leg, :] = was_point[k]
            hold_body[leg] = was_body[k]
        return False
    for k in range(n):
        for i in range(3):
            touch_adjust[which[k], i] = point[k, i] - ends[k, i] if found[k] else 0.0
    return True


@njit(cache=True, nogil=True)
def touch_down_swings(
    landing: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    up: np.ndarray,
    mode: np.ndarray,
    search: Search,
    holds: Holds,
    liftoff_offset: np.ndarray,
    slack: float,
    anchor_local: np.ndarray,
    feet: np.ndarray,
    free_feet: np.ndarray,
    surface: np.ndarray,
    surface_tables: SurfaceTables,
    geom_xpos: np.ndarray,
    geom_xmat: np.ndarray,
    xpos: np.ndarray,
    xmat: np.ndarray,
    constraints: bool,
    foot_eqs: np.ndarray,
    eq_obj2id: np.ndarray,
    eq_data: np.ndarray,
    eq_active: np.ndarray,
    ends: np.ndarray,
    left: np.ndarray,
) -> tuple[bool, int]:
    """The first part of `Stepper.touch_down` for the legs `landing` (L,) this tick, in
    the target frame `position`, `rotation`, `up`: the swings among them search a last
    time (`search`, into `holds`) and take their arcs' ends (into `ends` (L, 3)); each that
    comes down within `slack` of its foothold plants there (`plant`: `mode`, the anchor
    body, `anchor_local` in the body's frame (`xpos`, `xmat`), `feet`, `free_feet`,
    `surface`: by `surface_tables` and the geoms' poses), its point constraint attached
    where `constraints` (`attach_feet`: `eq_obj2id`, `eq_data`, `eq_active` at
    `foot_eqs`). Into `left` (L,): the landing legs not planted, for the rest of the
    touch-down (numpy's). Returns True and how many are left (none, on most touch-downs:
    then the caller makes no array); False, with nothing changed, where a foothold is
    lost: then all of it is numpy's."""
    footholds, stride, direction, height = search[0], search[1], search[2], search[6]
    anchor_body, hold_found, hold_point, hold_body = holds[0], holds[2], holds[3], holds[4]
    swinging = np.empty(mode.shape[0], dtype=np.bool_)
    for leg in range(mode.shape[0]):
        left[leg] = landing[leg]
        swinging[leg] = landing[leg] and mode[leg] == SWING
    which = _legs_in(swinging)
    count = which.shape[0]
    if count == 0:
        return True, int(left.sum())
    if not _search_ends(which, position, rotation, up, mode, search, holds):
        return False, 0
    arc_ends = arc_points(
        position, rotation, which, np.ones(count), footholds, stride, direction, height,
        liftoff_offset, holds[5],
    )  # fmt: skip
    on = np.zeros(count, dtype=np.bool_)
    for k in range(count):
        leg = which[k]
        ends[leg] = arc_ends[k]
        off = 0.0
        for i in range(3):
            d = arc_ends[k, i] - hold_point[leg, i]
            off += d * d
        on[k] = hold_found[leg] and off <= slack * slack
    plant = which[on]
    points = hold_point[plant]
    bodies = hold_body[plant]
    under = surfaces_of(bodies, points, *surface_tables, geom_xpos, geom_xmat)
    for k in range(plant.shape[0]):
        leg, b = plant[k], bodies[k]
        left[leg] = False
        mode[leg] = PLANTED
        anchor_body[leg] = b
        d0 = points[k, 0] - xpos[b, 0]
        d1 = points[k, 1] - xpos[b, 1]
        d2 = points[k, 2] - xpos[b, 2]
        for j in range(3):  # the point in the body's frame (`Backend.to_local`; row-major)
            local = _fma(d1, xmat[b, 3 + j], d0 * xmat[b, j])
            anchor_local[leg, j] = _fma(d2, xmat[b, 6 + j], local)
        feet[leg] = points[k]
        free_feet[leg] = points[k]
        surface[leg] = under[k]
        if constraints:
            eq = foot_eqs[leg]
            eq_obj2id[eq] = b
            for j in range(3):
                eq_data[eq, 3 + j] = anchor_local[leg, j]
            eq_active[eq] = True
    return True, int(left.sum())


@njit(cache=True, nogil=True)
def lift_swings(
    lifting: np.ndarray,
    cycles: float,
    position: np.ndarray,
    rotation: np.ndarray,
    up: np.ndarray,
    mode: np.ndarray,
    search: Search,
    holds: Holds,
    liftoff_offset: np.ndarray,
    swing_start: np.ndarray,
    feet: np.ndarray,
    constraints: bool,
    foot_eqs: np.ndarray,
    eq_active: np.ndarray,
) -> bool:
    """`Stepper.lift` for the legs `lifting` (L,), in the target frame `position`,
    `rotation`, `up`, at the gait's `cycles`: each one's lift-off point less its arc's
    start (`Swings.start_offset`: `liftoff_offset`, body frame), its swing's start, the
    search for where it will land (`search`, into `holds`), its mode a swing's, its point
    constraint let go where `constraints` (`eq_active` at `foot_eqs`). False, with nothing
    changed, where a foothold is lost: then the numpy steps run."""
    footholds, stride, direction = search[0], search[1], search[2]
    which = _legs_in(lifting)
    if not _search_ends(which, position, rotation, up, mode, search, holds):
        return False
    for k in range(which.shape[0]):
        leg = which[k]
        along = -0.5 * stride[leg]  # gait.swing_arc at u = 0 (its height: 0 × up)
        d0 = feet[leg, 0] - position[0]
        d1 = feet[leg, 1] - position[1]
        d2 = feet[leg, 2] - position[2]
        for j in range(3):  # (feet - position) @ rotation, less the arc's start
            start = footholds[leg, j] + (along * direction[leg, j] + 0.0)
            liftoff_offset[leg, j] = _times_r(d0, d1, d2, rotation, j) - start
        swing_start[leg] = cycles
        mode[leg] = SWING
        if constraints:
            eq_active[foot_eqs[leg]] = False
    return True


@njit(cache=True, nogil=True)
def land_and_lift(
    landing_any: bool,
    lifting: bool,
    landing: np.ndarray,
    lift: np.ndarray,
    phases: np.ndarray,
    cycles: float,
    duty: float,
    max_stride: float,
    slack: float,
    position: np.ndarray,
    rotation: np.ndarray,
    up: np.ndarray,
    mode: np.ndarray,
    search: Search,
    holds: Holds,
    liftoff_offset: np.ndarray,
    anchor_local: np.ndarray,
    feet: np.ndarray,
    free_feet: np.ndarray,
    surface: np.ndarray,
    swing_start: np.ndarray,
    surface_tables: SurfaceTables,
    geom_xpos: np.ndarray,
    geom_xmat: np.ndarray,
    xpos: np.ndarray,
    xmat: np.ndarray,
    constraints: bool,
    foot_eqs: np.ndarray,
    eq_obj2id: np.ndarray,
    eq_data: np.ndarray,
    eq_active: np.ndarray,
    ends: np.ndarray,
    left: np.ndarray,
) -> int:
    """`Stepper._after_clock` in one call where it needs no numpy, once the gait clock has
    said which legs are `landing` (any: `landing_any`) and, where none lands, which `lift`
    (any: `lifting`), each leg's phase before and after in `phases` (2, L), the clock
    moving to `cycles`: the touch-downs (`touch_down_swings`, into `ends` and `left`);
    where any landed, the lift-off decision again with the legs down now (`lift_off`, into
    its own array, as `Stepper` makes one); the lift-offs (`lift_swings`). The same
    kernels in the same order as `Stepper` calls them, so the same arithmetic to the bit.

    Says what it did (kernels/__init__.py): FOOTFALLS_DONE; TOUCH_UNDONE, with nothing
    changed (a foothold lost while touching down: the caller runs it all); LEGS_LEFT,
    touched down with legs left in the air (in `left`: the caller goes on from there, as
    `Stepper.touch_down` does after its compiled part); LIFT_UNDONE, touched down where
    any did, but the lift-offs' search lost a foothold (the caller decides them again
    where any landed, and lifts them)."""
    if landing_any:
        done, n_left = touch_down_swings(
            landing, position, rotation, up, mode, search, holds, liftoff_offset, slack,
            anchor_local, feet, free_feet, surface, surface_tables, geom_xpos, geom_xmat,
            xpos, xmat, constraints, foot_eqs, eq_obj2id, eq_data, eq_active, ends, left,
        )  # fmt: skip
        if not done:
            return TOUCH_UNDONE
        if n_left:
            return LEGS_LEFT
        stance = np.empty(mode.shape[0], dtype=np.bool_)
        for leg in range(mode.shape[0]):
            stance[leg] = mode[leg] <= HANGING  # LegState.stance
        decided = lift_off(
            stance, phases[0], phases[1], duty, feet, position, rotation, search[0],
            search[1], max_stride,
        )  # fmt: skip
        if decided.any() and not lift_swings(
            decided, cycles, position, rotation, up, mode, search, holds, liftoff_offset,
            swing_start, feet, constraints, foot_eqs, eq_active,
        ):  # fmt: skip
            return LIFT_UNDONE
    elif lifting and not lift_swings(
        lift, cycles, position, rotation, up, mode, search, holds, liftoff_offset,
        swing_start, feet, constraints, foot_eqs, eq_active,
    ):  # fmt: skip
        return LIFT_UNDONE
    return FOOTFALLS_DONE


def warm_up(only: str | None = None) -> None:
    """Build them for the argument types every call passes: one leg over a box."""
    tables = example_tables()
    no_narrow = (
        np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0),
        np.zeros(0), tables[5], tables[6],
    )  # fmt: skip
    one = np.zeros(1, dtype=np.int64)
    fan = np.array([[1.0, 0.0], [0.8, 0.6]])
    v = np.zeros((1, 3))
    none = np.zeros(0, dtype=np.int64)
    surface_tables = (
        np.zeros(2, dtype=np.int64), none, none, np.zeros(0, dtype=np.int32), np.zeros((0, 3)),
        np.zeros(0), none, np.full(1, -1, dtype=np.int64),
    )  # fmt: skip
    xpos, xmat = np.zeros((1, 3)), np.eye(3).reshape(1, 9)
    search = (
        v, np.ones(1), v.copy(), v.copy(), np.ones(1), np.full(1, 0.3), 0.02, 0.02, 1e-3, fan,
        tables, no_narrow,
    )  # fmt: skip
    holds = (
        one, np.zeros(1, dtype=np.bool_), np.zeros(1, dtype=np.bool_), v.copy(), one.copy(),
        v.copy(),
    )  # fmt: skip
    pose = (np.array([0.0, 0.0, 0.2]), np.eye(3), np.array([0.0, 0.0, 1.0]))
    mode = np.full(1, SWING, dtype=np.int64)
    landing = np.ones(1, dtype=np.bool_)
    eqs = np.zeros(1, dtype=np.int64)
    active = np.zeros(1, dtype=np.bool_)
    if only in (None, "touch_down_swings"):
        touch_down_swings(
            landing, *pose, mode, search, holds, v.copy(), 1e-3, v.copy(), v.copy(),
            v.copy(), one.copy(), surface_tables, xpos, xmat, xpos, xmat, True, eqs,
            np.zeros(1, dtype=np.int32), np.zeros((1, 11)), active, v.copy(),
            np.zeros(1, dtype=np.bool_),
        )  # fmt: skip
    if only in (None, "lift_swings"):
        lift_swings(
            landing, 0.5, *pose, mode, search, holds, v.copy(), np.zeros(1), v.copy(), True,
            eqs, active,
        )  # fmt: skip
    if only in (None, "land_and_lift"):
        land_and_lift(
            True, False, landing, landing.copy(), np.zeros((2, 1)), 0.5, 0.5, 0.05, 1e-3,
            *pose, mode, search, holds, v.copy(), v.copy(), v.copy(), v.copy(), one.copy(),
            np.zeros(1), surface_tables, xpos, xmat, xpos, xmat, True, eqs,
            np.zeros(1, dtype=np.int32), np.zeros((1, 11)), active, v.copy(),
            np.zeros(1, dtype=np.bool_),
        )  # fmt: skip
