"""The gait's lift-off decision, compiled: which standing legs start their swing this tick
(`Stepper.advance` after its touch-downs).

The numpy reference is `Stepper.advance` with the kernels off, which this mirrors step for
step: legs due by the clock lift if they have somewhere to go (the command moves them, or
they were left off-centre), and a leg carried out of its comfortable reach lifts early
while half the legs stay down. Only rounding differs (numpy's product with the body frame
is BLAS's); its only use is in comparisons.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["clock", "late_in_swing", "lay_ellipses", "lift_off", "warm_up"]


@njit(cache=True, nogil=True)
def late_in_swing(progress: float, tick: int, margin: float) -> bool:
    """Whether a swing at `progress` searches again for its foothold on `tick`
    (`Swings.aim_late`'s rule): every tick over its last 15%, every third tick past half
    way; each threshold less `margin`."""
    return progress >= 0.85 - margin or (progress >= 0.5 - margin and tick % 3 == 0)


@njit(cache=True, nogil=True)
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
    """(L,) bool: the legs that lift off. `stance` (L,) bool: down now; the phases before
    and after this tick's advance; `feet` (L, 3) world; the body's `position` and
    `rotation` (3, 3) in which `footholds` (L, 3) are the nominal ones."""
    n = stance.shape[0]
    lift = np.zeros(n, dtype=np.bool_)
    due = np.zeros(n, dtype=np.bool_)
    any_due, all_stance = False, True
    for i in range(n):
        due[i] = stance[i] and old_phase[i] < duty and new_phase[i] >= duty
        any_due = any_due or due[i]
        all_stance = all_stance and stance[i]
    if not (any_due or all_stance):
        return lift
    drift = np.empty(n)
    for i in range(n):
        d0 = feet[i, 0] - position[0]
        d1 = feet[i, 1] - position[1]
        d2 = feet[i, 2] - position[2]
        # How far each standing foot has been carried from its nominal foothold.
        x = d0 * rotation[0, 0] + d1 * rotation[1, 0] + d2 * rotation[2, 0] - footholds[i, 0]
        y = d0 * rotation[0, 1] + d1 * rotation[1, 1] + d2 * rotation[2, 1] - footholds[i, 1]
        drift[i] = math.sqrt(x * x + y * y)
    early = np.zeros(n, dtype=np.bool_)
    lifting, down = 0, 0
    for i in range(n):
        moving = stride[i] > 0.05 * max_stride
        lift[i] = due[i] and (moving or drift[i] > 0.15 * max_stride)
        early[i] = stance[i] and not due[i] and drift[i] > 0.65 * max_stride
        lifting += lift[i]
        down += not stance[i]
    if early.any():
        room = n // 2 - (down + lifting)
        key = np.where(early, -drift, 1.0)  # the farthest carried first
        order = np.argsort(key)[: max(room, 0)]
        for i in order:
            if early[i]:
                lift[i] = True
    return lift


@njit(cache=True, nogil=True)
def clock(
    mode: np.ndarray,
    swing_start: np.ndarray,
    cycles: float,
    new_cycles: float,
    tick: int,
    offsets: np.ndarray,
    duty: float,
    feet: np.ndarray,
    position: np.ndarray,
    rotation: np.ndarray,
    footholds: np.ndarray,
    stride: np.ndarray,
    max_stride: float,
    phases: np.ndarray,
    landing: np.ndarray,
    lift: np.ndarray,
) -> tuple[bool, bool, bool]:
    """`Stepper.advance` but its touch-downs: each leg's phase before and after the clock
    moves from `cycles` to `new_cycles` (`GaitClock.phases`: into `phases` (2, L)); the
    legs that land this tick (in the air, and searching for the support or at the end of
    their swing: into `landing` (L,)); and, where none lands, the legs that lift (`lift_off`
    into `lift` (L,); where some land, none yet: the caller asks `lift_off` again after
    their touch-downs). Written in place (a returned array is boxed anew at every call).
    Returns whether any lands, and any lifts.
    `mode` holds LegMode values (control/legs.py: 0 planted, 1 hanging, 2 swing, 3
    search). The same arithmetic as numpy's, to the bit.

    Last, whether a swing may search again this tick (`tick`): kernels/landing.py
    `aim_late`'s rule on the swings now, at `new_cycles` (less a margin), so that it holds
    wherever that search finds a leg to search (the legs landing leave their swing, the legs
    lifting start theirs, and the clock that waits stays at `cycles`): where it does not, the
    search is not called (it would search none, and change nothing)."""
    n = offsets.shape[0]
    old, new = phases[0], phases[1]
    stance = np.zeros(n, dtype=np.bool_)
    any_landing = False
    late = False
    for i in range(n):
        old[i] = np.mod(cycles + offsets[i], 1.0)
        new[i] = np.mod(new_cycles + offsets[i], 1.0)
        progress = (new_cycles - swing_start[i]) / (1.0 - duty)
        ended = progress >= 1.0 - 1e-9
        landing[i] = mode[i] >= 2 and (mode[i] == 3 or ended)
        any_landing = any_landing or landing[i]
        stance[i] = mode[i] <= 1
        if mode[i] == 2:  # aim_late's rule (on its progress clamped to [0, 1]: the same)
            late = late or late_in_swing(progress, tick, 1e-6)
    lift[:] = False
    if any_landing:
        return True, False, late
    lift[:] = lift_off(
        stance, old, new, duty, feet, position, rotation, footholds, stride, max_stride
    )
    return False, bool(lift.any()), late


@njit(cache=True, nogil=True)
def lay_ellipses(
    value: np.ndarray,
    target: np.ndarray,
    step_limit: np.ndarray,
    walked: np.ndarray,
    has_walked: bool,
    footholds: np.ndarray,
    own_direction: np.ndarray,
    direction: np.ndarray,
    stride: np.ndarray,
    duty: float,
    period: float,
) -> tuple[np.ndarray, bool, bool]:
    """`WalkCommand.follow` but its early return: the command being walked, `value` (3,),
    moved toward `target` no faster than `step_limit` (`RateLimiter.update`: a new
    array), and where it differs from the one the ellipses were laid for (`walked`, where
    `has_walked`), each leg's ellipse laid anew along its foot's stance velocity over its
    nominal foothold (`leg_velocities`): its direction into `own_direction` and
    `direction` (L, 3) where it moves, its stride (`stride`, L) from its speed. Returns the
    new command, whether the ellipses were laid, and whether it has reached the target
    (where they were not). The same arithmetic as numpy's, to the bit."""
    command = np.empty(3)
    for i in range(3):
        command[i] = value[i] + min(max(target[i] - value[i], -step_limit[i]), step_limit[i])
    same = command[0] == walked[0] and command[1] == walked[1] and command[2] == walked[2]
    if has_walked and same:
        reached = command[0] == target[0] and command[1] == target[1]
        return command, False, reached and command[2] == target[2]
    vx, vy, w = command[0], command[1], command[2]
    for leg in range(footholds.shape[0]):
        v0 = vx - w * footholds[leg, 1]
        v1 = vy + w * footholds[leg, 0]
        speed = np.sqrt(v0 * v0 + v1 * v1 + 0.0 * 0.0)
        if speed > 1e-9:
            own_direction[leg, 0], own_direction[leg, 1] = v0 / speed, v1 / speed
            own_direction[leg, 2] = 0.0 / speed
            for i in range(3):
                direction[leg, i] = own_direction[leg, i]
        stride[leg] = speed * duty * period
    return command, True, False


def warm_up(only: str | None = None) -> None:
    """Build them for the argument types every call passes, on two legs. Only `only` where it
    names one of them (`kernels.kernel` asks for the one it hands out)."""
    every = only not in ("lift_off", "clock", "lay_ellipses")
    yes = np.ones(2, dtype=np.bool_)
    if every or only == "lift_off":
        lift_off(
            yes, np.zeros(2), np.ones(2), 0.5, np.zeros((2, 3)), np.zeros(3), np.eye(3),
            np.ones((2, 3)), np.ones(2), 0.1,
        )  # fmt: skip
    if every or only == "clock":
        clock(
            np.zeros(2, dtype=np.int64), np.zeros(2), 0.0, 0.1, 0, np.zeros(2), 0.5,
            np.zeros((2, 3)), np.zeros(3), np.eye(3), np.ones((2, 3)), np.ones(2), 0.1,
            np.zeros((2, 2)), yes.copy(), yes.copy(),
        )  # fmt: skip
    if every or only == "lay_ellipses":
        v = np.zeros(3)
        lay_ellipses(
            v, np.ones(3), np.full(3, 0.1), v.copy(), False, np.ones((2, 3)), np.zeros((2, 3)),
            np.zeros((2, 3)), np.zeros(2), 0.5, 1.0,
        )  # fmt: skip
