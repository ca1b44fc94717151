"""A swing's foothold search and its gap check in one compiled call (`Landing.aim`'s
common part): the hips and the fans' bounds from the body's pose, the whole search
(kernels/footholds.py `find`), and which footholds lie down in a gap (`Landing._in_gap`:
the rays and the narrow supports' nearest points it asks for, in the same call).

The numpy reference is `Landing.search` and `Landing._in_gap` with the kernels off, which
this mirrors operation for operation; only rounding differs (numpy's products with the
body frame are BLAS's). What is left to Python is the rare rest: footholds lost to a gap,
looked for along the stride.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from skitter.kernels.footholds import Narrow, find, nearest
from skitter.kernels.rays import Tables, example_tables, hits
from skitter.kernels.stepping import late_in_swing

__all__ = ["aim", "aim_late", "warm_up"]


@njit(cache=True, nogil=True)
def aim(
    which: np.ndarray,
    ends: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    up: np.ndarray,
    attach: np.ndarray,
    side: np.ndarray,
    reach: np.ndarray,
    step_height: float,
    search_depth: float,
    clearance: float,
    preferred_bodies: np.ndarray,
    held_by_distance: np.ndarray,
    hold_found: np.ndarray,
    hold_point: np.ndarray,
    hold_body: np.ndarray,
    fan: np.ndarray,
    tables: Tables,
    narrow: Narrow,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Footholds for legs `which` near their nominal `ends` (n, 3), the body at
    `position`, `rotation`: written into the legs' `held_by_distance`, `hold_found`,
    `hold_point`, `hold_body` (L, ...) as `Landing.search` writes them. Returns found (n,),
    the points (n, 3) and which are lost: not found, or down in a gap."""
    n = which.shape[0]
    hips = np.empty((n, 3))
    toward = np.empty((n, 3))
    inward = np.empty(n)
    legs_reach = np.empty(n)
    first = np.empty(n, dtype=np.bool_)
    for k in range(n):
        leg = which[k]
        for i in range(3):
            hips[k, i] = position[i] + (
                attach[leg, 0] * rotation[i, 0]
                + attach[leg, 1] * rotation[i, 1]
                + attach[leg, 2] * rotation[i, 2]
            )
            toward[k, i] = -side[leg] * rotation[i, 1]
        # As far toward the midline as it, plus half the hip's offset from it.
        own_side = -(
            (ends[k, 0] - position[0]) * toward[k, 0]
            + (ends[k, 1] - position[1]) * toward[k, 1]
            + (ends[k, 2] - position[2]) * toward[k, 2]
        )
        inward[k] = max(own_side, 0.0) + 0.5 * abs(attach[leg, 1])
        legs_reach[k] = reach[leg]
        first[k] = held_by_distance[leg]
    span = step_height + search_depth
    found, point, body, by_distance = find(
        ends, up, toward, inward, hips, legs_reach, span, preferred_bodies, first, clearance,
        fan, tables, narrow,
    )  # fmt: skip
    for k in range(n):
        leg = which[k]
        held_by_distance[leg] = by_distance[k]
        hold_found[leg] = found[k]
        hold_point[leg, :] = point[k]
        hold_body[leg] = body[k]
    # Down in a gap (Landing._in_gap): deeper than a foot looks; or more than a step below
    # on a face turned from up; unless on a narrow support.
    deep = np.zeros(n, dtype=np.bool_)
    low = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        depth = (
            (ends[k, 0] - point[k, 0]) * up[0]
            + (ends[k, 1] - point[k, 1]) * up[1]
            + (ends[k, 2] - point[k, 2]) * up[2]
        )
        deep[k] = depth > span
        low[k] = depth > step_height and not deep[k]
    rows = np.nonzero(low)[0]
    if rows.shape[0]:
        origins = np.empty((rows.shape[0], 3))
        down = np.empty((rows.shape[0], 3))
        for r in range(rows.shape[0]):
            origins[r] = point[rows[r]] + up * step_height
            down[r] = -up
        dist, _bodies, _points, normal = hits(origins, down, tables, 2.0 * step_height)
        for r in range(rows.shape[0]):
            facing = normal[r, 0] * up[0] + normal[r, 1] * up[1] + normal[r, 2] * up[2]
            deep[rows[r]] = not np.isfinite(dist[r]) or facing < 0.5
    rows = np.nonzero(deep)[0]
    if rows.shape[0]:
        on_narrow, _nearest, _gaps = nearest(point[rows], clearance, narrow)
        for r in range(rows.shape[0]):
            deep[rows[r]] = not on_narrow[r]
    lost = np.empty(n, dtype=np.bool_)
    for k in range(n):
        lost[k] = not found[k] or (deep[k] and not by_distance[k])
    return found, point, lost


@njit(cache=True, nogil=True)
def planted_bodies(mode: np.ndarray, anchor_body: np.ndarray) -> np.ndarray:
    """The bodies the planted legs (`mode` 0) stand on, in leg order: a search's preferred
    ones (`Landing.search`'s `anchor_body[planted]`)."""
    count = 0
    for leg in range(mode.shape[0]):
        count += mode[leg] == 0
    bodies = np.empty(count, dtype=np.int64)
    k = 0
    for leg in range(mode.shape[0]):
        if mode[leg] == 0:
            bodies[k] = anchor_body[leg]
            k += 1
    return bodies


@njit(cache=True, nogil=True)
def aim_late(
    mode: np.ndarray,
    swing_start: np.ndarray,
    cycles: float,
    span: float,
    tick: int,
    position: np.ndarray,
    rotation: np.ndarray,
    up: np.ndarray,
    footholds: np.ndarray,
    stride: np.ndarray,
    direction: np.ndarray,
    attach: np.ndarray,
    side: np.ndarray,
    reach: np.ndarray,
    step_height: float,
    search_depth: float,
    clearance: float,
    anchor_body: np.ndarray,
    held_by_distance: np.ndarray,
    hold_found: np.ndarray,
    hold_point: np.ndarray,
    hold_body: np.ndarray,
    touch_adjust: np.ndarray,
    fan: np.ndarray,
    tables: Tables,
    narrow: Narrow,
    searched: np.ndarray,
    searched_ends: np.ndarray,
    searched_found: np.ndarray,
    searched_point: np.ndarray,
    searched_lost: np.ndarray,
) -> tuple[int, bool]:
    """`Swings.aim_late` on a rigid trunk: the swinging legs (`mode` 2) late in their
    swings (their progress at the gait's `cycles`, from `swing_start` over swings of `span`
    cycles, as `stepping.swing_progress`: every third tick past half way, every tick over
    the last 15%)
    search again near their nominal ends (`Swings.end`), by `aim`. Where none is lost, each
    swing's bend toward its foothold (`touch_adjust`) is written as `Landing.aim` writes it;
    where some are, nothing is, and the caller settles them (`Landing.settle`). Into the
    first rows of `searched` (L,), `searched_ends` (L, 3), `searched_found` (L,),
    `searched_point` (L, 3) and `searched_lost` (L,): the legs searched, their ends, found,
    points and lost (in place: a returned array is boxed anew at every call). Returns how
    many legs were searched, and whether any foothold was lost."""
    L = mode.shape[0]
    count = 0
    late = np.zeros(L, dtype=np.bool_)
    for leg in range(L):
        if mode[leg] == 2:
            u = min(max((cycles - swing_start[leg]) / span, 0.0), 1.0)
            late[leg] = late_in_swing(u, tick, 0.0)
            count += late[leg]
    which = np.empty(count, dtype=np.int64)
    ends = np.empty((count, 3))
    k = 0
    for leg in range(L):
        if late[leg]:
            which[k] = leg
            for i in range(3):
                rel = footholds[leg, i] + 0.5 * stride[leg] * direction[leg, i]
                ends[k, i] = rel
            k += 1
    for k in range(count):
        e0, e1, e2 = ends[k, 0], ends[k, 1], ends[k, 2]
        for i in range(3):
            ends[k, i] = position[i] + (
                e0 * rotation[i, 0] + e1 * rotation[i, 1] + e2 * rotation[i, 2]
            )
    if count == 0:
        return 0, False
    preferred = planted_bodies(mode, anchor_body)
    found, point, lost = aim(
        which, ends, position, rotation, up, attach, side, reach, step_height, search_depth,
        clearance, preferred, held_by_distance, hold_found, hold_point, hold_body, fan,
        tables, narrow,
    )  # fmt: skip
    lost_any = bool(lost.any())
    for k in range(count):
        searched[k], searched_found[k], searched_lost[k] = which[k], found[k], lost[k]
        searched_ends[k] = ends[k]
        searched_point[k] = point[k]
        if not lost_any:
            for i in range(3):
                touch_adjust[which[k], i] = point[k, i] - ends[k, i] if found[k] else 0.0
    return count, lost_any


def warm_up(only: str | None = None) -> None:
    """Build it for the argument types every call passes: one leg over a box. Only `only` where
    it names one of them (`kernels.kernel` asks for the one it hands out)."""
    every = only not in ("aim", "aim_late")
    tables = example_tables()
    no_narrow = (
        np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros(0),
        np.zeros(0), tables[5], tables[6],
    )  # fmt: skip
    one = np.zeros(1, dtype=np.int64)
    fan = np.array([[1.0, 0.0], [0.8, 0.6]])
    if every or only == "aim":
        aim(
            one, np.array([[0.0, 0.0, 0.1]]), np.array([0.0, 0.0, 0.2]), np.eye(3),
            np.array([0.0, 0.0, 1.0]), np.zeros((1, 3)), np.ones(1), np.full(1, 0.3), 0.02,
            0.02, 1e-3, one, np.zeros(1, dtype=np.bool_), np.zeros(1, dtype=np.bool_),
            np.zeros((1, 3)), one.copy(), fan, tables, no_narrow,
        )  # fmt: skip
    if every or only == "aim_late":
        v = np.zeros((1, 3))
        aim_late(
            np.full(1, 2, dtype=np.int64), np.zeros(1), 0.5, 0.5, 0, np.array([0.0, 0.0, 0.2]),
            np.eye(3),
            np.array([0.0, 0.0, 1.0]), v, np.ones(1), v, v, np.ones(1), np.full(1, 0.3), 0.02,
            0.02, 1e-3, one, np.zeros(1, dtype=np.bool_), np.zeros(1, dtype=np.bool_), v.copy(),
            one.copy(), v.copy(), fan, tables, no_narrow, one.copy(), v.copy(),
            np.zeros(1, dtype=np.bool_), v.copy(), np.zeros(1, dtype=np.bool_),
        )  # fmt: skip
