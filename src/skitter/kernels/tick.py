"""A control tick's numeric part in one compiled call, once its queries are answered.

After the gait steps and the foothold searches (which ask the supports), the rest of a
tick on a rigid trunk is arithmetic over arrays: the foot targets (planted feet on their
anchors, read from the engine's body poses; hanging feet held in the body's frame; swinging
feet on their arcs, kept out of solids against the supports' geometry tables), the posture
from the feet and its filter, CCD IK, the joint targets and the body force. Run as separate
kernels with Python between them, the calls and the glue cost several times the arithmetic.

The numpy reference is the controller's own step-by-step path with the kernels off
(`sim.kernels = "numpy"`): `Swings.foot_targets`, `follow_feet`, `pose_legs`,
`JointDrive.drive`, `BodyFollow.force`. This calls the same compiled kernels those steps
call when compiled, in the same order, so it equals them to the bit; the tests hold both
to the reference.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numba import njit

from skitter.kernels import LEG_FLAGS, LEG_INTS, LEG_SCALARS, LEG_VECTORS
from skitter.kernels.ccd import pose_legs
from skitter.kernels.constants import FLOATS, constant_views, constants_size
from skitter.kernels.drive import body_force, joint_targets
from skitter.kernels.footholds import Narrow
from skitter.kernels.landing import aim_late
from skitter.kernels.posture import _dot, _frame, _unit, follow_feet
from skitter.kernels.rays import Tables, example_tables, hits
from skitter.kernels.stepping import clock
from skitter.kernels.swing import arc_points, clear_moves

__all__ = [
    "HANGING", "PLANTED", "SEARCH", "SWING", "anchor_world", "drive_and_write", "part_floors",
    "rigid_tick", "root_floor", "walk_tick", "warm_up",
]  # fmt: skip

# control/legs.py LegMode, as the kernel reads it.
PLANTED, HANGING, SWING, SEARCH = 0, 1, 2, 3
# The rows of the legs' stacks the rigid tick reads (control/legs.py).
_FEET, _FREE_FEET = LEG_VECTORS.index("feet"), LEG_VECTORS.index("free_feet")
_ANCHOR_LOCAL, _HOLD_REL = LEG_VECTORS.index("anchor_local"), LEG_VECTORS.index("hold_rel")
_DIRECTION = LEG_VECTORS.index("direction")
_LIFTOFF_OFFSET = LEG_VECTORS.index("liftoff_offset")
_TOUCH_ADJUST = LEG_VECTORS.index("touch_adjust")
_SWING_START, _STRIDE = LEG_SCALARS.index("swing_start"), LEG_SCALARS.index("stride")
_SEARCH_LEFT = LEG_SCALARS.index("search_left")
_MODE, _ANCHOR_BODY = LEG_INTS.index("mode"), LEG_INTS.index("anchor_body")
_SURFACE = LEG_INTS.index("surface")
_HOLD_POINT, _HOLD_BODY = LEG_VECTORS.index("hold_point"), LEG_INTS.index("hold_body")
_HOLD_FOUND = LEG_FLAGS.index("hold_found")
_HELD_BY_DISTANCE = LEG_FLAGS.index("held_by_distance")
# kernels/constants.py's views, compiled from the function numpy runs.
_constant_views = njit(cache=True, nogil=True, inline="always")(constant_views)
_constants_size = njit(cache=True, nogil=True, inline="always")(constants_size)


@njit(cache=True, nogil=True, inline="always")
def _put(out: np.ndarray, at: int, values: np.ndarray) -> int:
    """Write `values` (any shape, C order) into `out` from `at`; the offset after them."""
    for v in values.ravel():
        out[at] = v
        at += 1
    return at


@njit(cache=True, nogil=True, inline="always")
def anchor_world(
    xpos: np.ndarray, xmat: np.ndarray, body: int, local: np.ndarray, out: np.ndarray
) -> None:
    """The point `local` (3,) of body `body` in the world, into `out` (3,): the engine's
    body pose (`xpos`, row-major frames `xmat`) on it, as `Backend.to_world` takes it."""
    for i in range(3):
        out[i] = xpos[body, i] + (
            xmat[body, 3 * i] * local[0]
            + xmat[body, 3 * i + 1] * local[1]
            + xmat[body, 3 * i + 2] * local[2]
        )


@njit(cache=True, nogil=True)
def foot_targets(
    t_pos: np.ndarray,
    t_rot: np.ndarray,
    mode: np.ndarray,
    last_feet: np.ndarray,
    free_feet: np.ndarray,
    anchor_body: np.ndarray,
    anchor_local: np.ndarray,
    hold_rel: np.ndarray,
    swing_start: np.ndarray,
    cycles: float,
    span: float,
    stride: np.ndarray,
    direction: np.ndarray,
    liftoff_offset: np.ndarray,
    touch_adjust: np.ndarray,
    search_left: np.ndarray,
    footholds: np.ndarray,
    step_height: float,
    search_depth: float,
    slack: float,
    clearance: float,
    tables: Tables,
    xpos: np.ndarray,
    xmat: np.ndarray,
) -> np.ndarray:
    """`Swings.foot_targets` after its aim: (L, 3) world targets in the target frame
    `t_pos`, `t_rot`, each swing at its progress from `swing_start` over `span` cycles at
    `cycles`. `free_feet` and `search_left` are updated in place, as there."""
    L = mode.shape[0]
    feet = last_feet.copy()
    n_swing = 0
    n_air = 0
    for leg in range(L):
        m = mode[leg]
        if m == PLANTED:  # on its anchor
            anchor_world(xpos, xmat, anchor_body[leg], anchor_local[leg], feet[leg])
        elif m == HANGING:  # held still in the body's frame
            for i in range(3):
                feet[leg, i] = t_pos[i] + (
                    hold_rel[leg, 0] * t_rot[i, 0]
                    + hold_rel[leg, 1] * t_rot[i, 1]
                    + hold_rel[leg, 2] * t_rot[i, 2]
                )
        if m == SWING:
            n_swing += 1
        if HANGING <= m <= SWING:  # in the air, as the reference's `swinging | hanging`
            n_air += 1
    if n_swing:
        swing = np.empty(n_swing, dtype=np.int64)
        u = np.empty(n_swing)
        k = 0
        for leg in range(L):
            if mode[leg] == SWING:
                swing[k] = leg
                u[k] = (cycles - swing_start[leg]) / span  # stepping.swing_progress
                k += 1
        points = arc_points(
            t_pos, t_rot, swing, u, footholds, stride, direction, step_height, liftoff_offset,
            touch_adjust,
        )  # fmt: skip
        for k in range(n_swing):
            feet[swing[k]] = points[k]
            search_left[swing[k]] = search_depth
    moving = np.empty(n_air, dtype=np.int64)
    k = 0
    for leg in range(L):
        if HANGING <= mode[leg] <= SWING:
            moving[k] = leg
            k += 1
        else:  # on a foothold, or reaching down to one
            free_feet[leg] = feet[leg]
    if n_air:
        starts = np.empty((n_air, 3))
        ends = np.empty((n_air, 3))
        for k in range(n_air):
            starts[k] = free_feet[moving[k]]
            ends[k] = feet[moving[k]]
        out, free = clear_moves(starts, ends, slack, clearance, tables)
        for k in range(n_air):
            if free[k]:
                free_feet[moving[k]] = out[k]
            feet[moving[k]] = out[k]
    return feet


@njit(cache=True, nogil=True)
def part_floors(
    root_pos: np.ndarray,
    root_rot: np.ndarray,
    seg_pos: np.ndarray,
    seg_rot: np.ndarray,
    part_segment: np.ndarray,
    centre: np.ndarray,
    keep: np.ndarray,
    above: float,
    reach: float,
    tables: Tables,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`Clearance.floors`' rays: for the root at `root_pos`, `root_rot` and the segments
    behind it at `seg_pos`, `seg_rot`, a ray down (along each part's segment's up) from
    `above` over each part's sample `centre` (K, 3, its segment's frame; `part_segment`
    (K,), 0 the root). Returns how far along its up each segment (B,) must move for its
    parts to keep `keep` (K,) above the support under them (-inf where none lies under
    them), and each ray's distance (inf: a miss) and point."""
    K = centre.shape[0]
    origins = np.empty((K, 3))
    down = np.empty((K, 3))
    for k in range(K):
        b = part_segment[k]
        R = root_rot if b == 0 else seg_rot[b - 1]
        p = root_pos if b == 0 else seg_pos[b - 1]
        for i in range(3):
            at = p[i] + (R[i, 0] * centre[k, 0] + R[i, 1] * centre[k, 1] + R[i, 2] * centre[k, 2])
            origins[k, i] = at + above * R[i, 2]
            down[k, i] = -R[i, 2]
    dist, _bodies, points, _normals = hits(origins, down, tables, reach)
    worst = np.full(seg_pos.shape[0] + 1, -np.inf)
    for k in range(K):
        if np.isfinite(dist[k]):
            b = part_segment[k]
            worst[b] = max(worst[b], keep[k] + above - dist[k])
    return worst, dist, points


@njit(cache=True, nogil=True)
def root_floor(
    position: np.ndarray,
    rotation: np.ndarray,
    samples: np.ndarray,
    keep: np.ndarray,
    above: float,
    reach: float,
    tables: Tables,
) -> float:
    """`Clearance.floors` for a rigid trunk: how far along its up (`rotation[:, 2]`) the
    root at `position` must move for its parts (sampled at `samples` (K, 3), root frame)
    to keep `keep` (K,) above the support under them; -inf where none lies under them."""
    worst, _dist, _points = part_floors(
        position, rotation, np.empty((0, 3)), np.empty((0, 3, 3)),
        np.zeros(samples.shape[0], dtype=np.int64), samples, keep, above, reach, tables,
    )  # fmt: skip
    return worst[0]


@njit(cache=True, nogil=True)
def drive_and_write(
    mode: np.ndarray,
    surface: np.ndarray,
    feet: np.ndarray,
    q_new: np.ndarray,
    joint_q: np.ndarray,
    joint_integral: np.ndarray,
    i_ratio: np.ndarray,
    joint_limit: float,
    dt: float,
    k_pos: np.ndarray,
    prev_kin_pos: np.ndarray,
    root_pos: np.ndarray,
    root_vel: np.ndarray,
    force_integral: np.ndarray,
    gains: np.ndarray,
    force_limit: float,
    world_up: np.ndarray,
    vertical: bool,
    feedforward: np.ndarray,
    ctrl: np.ndarray,
    actuators: np.ndarray,
    forces: np.ndarray,
    root_body: int,
    poses: tuple[
        np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray
    ],
    chain: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    out: np.ndarray,
    planted_out: np.ndarray,
    under_out: np.ndarray,
    leg_feet: np.ndarray,
) -> None:
    """Step 6 and the record of a compiled tick (`rigid_tick`, kernels/segments.py
    `segment_tick`): the joint targets toward the angles `q_new` and the body force toward
    the kinematic root `k_pos`, written where the engine reads them (`ctrl` at each joint
    slot's `actuators`, -1: none; `forces` at `root_body`); which legs are planted and the
    surface under each into `planted_out` and `under_out`; the feet into the legs' own
    (`leg_feet`: control/legs.py), after every input is read; and into `out`, in
    control/rigid_tick.py `out_shapes`'s order, the target's position, forward, up and
    frame and the kinematic ones (`poses`, the kinematic position `k_pos`), the
    angles, the chain's points and axes, the bases and the feet reached (`chain`), the
    force and the planted feet (NaN elsewhere)."""
    targets = joint_targets(q_new, joint_q, joint_integral, i_ratio, joint_limit, dt)
    force = body_force(
        k_pos, prev_kin_pos, root_pos, root_vel, force_integral, gains, force_limit, world_up,
        vertical, feedforward, dt,
    )  # fmt: skip
    prev_kin_pos[:] = k_pos
    for leg in range(targets.shape[0]):
        for k in range(targets.shape[1]):
            if actuators[leg, k] >= 0:
                ctrl[actuators[leg, k]] = targets[leg, k]
    for i in range(3):
        forces[root_body, i] = force[i]
    anchors = np.full_like(feet, np.nan)
    for leg in range(feet.shape[0]):
        planted = mode[leg] == PLANTED
        planted_out[leg] = planted
        under_out[leg] = surface[leg] if planted else -1
        if planted:
            anchors[leg] = feet[leg]
    position, fwd, up, t_frame, k_fwd, k_up, k_frame = poses
    points, joint_axes, base_pos, base_rot, reached = chain
    # `out_shapes`'s order (each a separate call: a tuple of arrays of several ranks cannot
    # be looped over in numba).
    leg_feet[:, :] = feet
    at = _put(out, 0, position)
    at = _put(out, at, fwd)
    at = _put(out, at, up)
    at = _put(out, at, t_frame)
    at = _put(out, at, k_pos)
    at = _put(out, at, k_fwd)
    at = _put(out, at, k_up)
    at = _put(out, at, k_frame)
    at = _put(out, at, q_new)
    at = _put(out, at, points)
    at = _put(out, at, joint_axes)
    at = _put(out, at, base_pos)
    at = _put(out, at, base_rot)
    at = _put(out, at, reached)
    at = _put(out, at, force)
    _put(out, at, anchors)


@njit(cache=True, nogil=True)
def rigid_tick(
    t_pos: np.ndarray,
    t_rot: np.ndarray,
    leg_vectors: np.ndarray,
    leg_scalars: np.ndarray,
    leg_ints: np.ndarray,
    cycles: float,
    tables: Tables,
    xpos: np.ndarray,
    xmat: np.ndarray,
    ring: np.ndarray,
    t_forward: np.ndarray,
    start_up: np.ndarray,
    filtered: np.ndarray,
    constants: np.ndarray,
    samples: int,
    q: np.ndarray,
    q_before: np.ndarray,
    sweeps: int,
    joint_q: np.ndarray,
    joint_integral: np.ndarray,
    prev_kin_pos: np.ndarray,
    root_pos: np.ndarray,
    root_vel: np.ndarray,
    force_integral: np.ndarray,
    vertical: bool,
    last_pos: np.ndarray,
    last_rot: np.ndarray,
    ctrl: np.ndarray,
    actuators: np.ndarray,
    forces: np.ndarray,
    root_body: int,
    out: np.ndarray,
    planted_out: np.ndarray,
    under_out: np.ndarray,
) -> float:
    """Steps 3-6 of `HybridController.tick` on a rigid trunk, from the last tick's target
    pose `t_pos`, `t_rot`, `t_forward`, at the gait's `cycles` (each swing's progress from
    `swing_start` over `span` cycles): foot targets, posture (kept off the support under
    the parts of the last kinematic pose `last_pos`, `last_rot`: `root_floor`), IK, drive.

    Updated in place as the reference updates them: `free_feet`, `search_left`, the
    posture filter's `filtered`, both integrals and `prev_kin_pos`. Written into `out`
    (flat: control/rigid_tick.py `out_shapes`'s arrays in order; written in place, as a
    returned array is boxed anew at every call, about half a microsecond each after the
    engine's steps), after every input is read (so it may hold last
    tick's inputs): the feet (L, 3); the target's position, forward, up and frame; the
    kinematic (filtered) position, forward, up and frame; the angles (L, J), the chain's
    points and axes, the bases' positions and frames, the feet reached; the body force
    (3,); the planted feet (L, 3, NaN elsewhere). For the tick's record, which legs are
    planted into `planted_out` (L,) and the surface under each into `under_out` (L,:
    `surface`'s, -1 elsewhere), as `HybridController.tick` takes them in numpy. Returns the
    target's line weight.

    The joint targets and the force are written where the engine reads them
    (`Backend.drive_tables`): `ctrl` at each joint slot's `actuators` (-1: none), and
    `forces` at `root_body`, as `set_joint_targets` and `apply_root_force` write them.

    The legs' state comes stacked (control/legs.py: `leg_vectors`, `leg_scalars`,
    `leg_ints`, in kernels/__init__.py `LEG_*`'s rows), and the constants in one flat array
    (kernels/constants.py, for `samples` points of the parts kept off the support): each
    array a compiled call is handed costs it a tenth of a microsecond or more. The feet are
    written back into the legs' (`drive_and_write`)."""
    n_legs, n_joints = q.shape
    fan = (constants.shape[0] - _constants_size(n_legs, n_joints, samples, 0)) // 2
    (
        floats, footholds, forward_weights, attach, frame, axes, lengths, lo, hi, i_ratio,
        gains, world_up, feedforward, clear_samples, clear_keep, _, _, _, _,
    ) = _constant_views(constants, n_legs, n_joints, samples, fan)  # fmt: skip
    span, step_height, search_depth, slack = floats[0], floats[1], floats[2], floats[3]
    clearance, body_height, factor, tolerance = floats[4], floats[5], floats[6], floats[7]
    joint_limit, dt, force_limit = floats[8], floats[9], floats[10]
    clear_above, clear_reach = floats[11], floats[12]
    last_feet, free_feet = leg_vectors[_FEET], leg_vectors[_FREE_FEET]
    anchor_local, hold_rel = leg_vectors[_ANCHOR_LOCAL], leg_vectors[_HOLD_REL]
    direction, liftoff_offset = leg_vectors[_DIRECTION], leg_vectors[_LIFTOFF_OFFSET]
    touch_adjust = leg_vectors[_TOUCH_ADJUST]
    swing_start, stride = leg_scalars[_SWING_START], leg_scalars[_STRIDE]
    search_left = leg_scalars[_SEARCH_LEFT]
    mode, anchor_body, surface = leg_ints[_MODE], leg_ints[_ANCHOR_BODY], leg_ints[_SURFACE]
    floor_height = root_floor(
        last_pos, last_rot, clear_samples, clear_keep, clear_above, clear_reach, tables
    )
    feet = foot_targets(
        t_pos, t_rot, mode, last_feet, free_feet, anchor_body, anchor_local, hold_rel,
        swing_start, cycles, span, stride, direction, liftoff_offset, touch_adjust,
        search_left, footholds, step_height, search_depth, slack, clearance, tables, xpos,
        xmat,
    )  # fmt: skip
    # On a line of footholds the roll is kept from the start (control/body.py follow_feet).
    forward = t_forward
    s = start_up[0] * forward[0] + start_up[1] * forward[1] + start_up[2] * forward[2]
    keep_up = np.empty(3)
    for i in range(3):
        keep_up[i] = start_up[i] - s * forward[i]
    planted = mode == PLANTED
    position, fwd, up, line, t_frame, k_pos, k_fwd, k_up, k_frame = follow_feet(
        feet, ring, forward_weights, planted, body_height, forward, keep_up, filtered, factor
    )
    if floor_height > -np.inf:  # up off a support that rose into a part, the filter too
        last_up = last_rot[:, 2].copy()
        short = _dot(last_pos + floor_height * last_up - k_pos, k_up)
        if short > 0.0:  # PostureFilter.raise_by
            filtered[0] = filtered[0] + short * _unit(filtered[2])
            k_up = _unit(filtered[2])
            k_fwd = _unit(filtered[1] - _dot(filtered[1], k_up) * k_up)
            k_pos = filtered[0].copy()
            k_frame = _frame(k_fwd, k_up)
    q_new, points, joint_axes, base_pos, base_rot, reached = pose_legs(
        k_pos, k_frame, attach, frame, axes, lengths, lo, hi, feet, q, q_before, sweeps,
        tolerance,
    )  # fmt: skip
    drive_and_write(
        mode, surface, feet, q_new, joint_q, joint_integral, i_ratio, joint_limit, dt, k_pos,
        prev_kin_pos, root_pos, root_vel, force_integral, gains, force_limit, world_up,
        vertical, feedforward, ctrl, actuators, forces, root_body,
        (position, fwd, up, t_frame, k_fwd, k_up, k_frame),
        (points, joint_axes, base_pos, base_rot, reached), out, planted_out, under_out,
        last_feet,
    )  # fmt: skip
    return line


@njit(cache=True, nogil=True)
def walk_tick(
    t_pos: np.ndarray,
    t_rot: np.ndarray,
    t_up: np.ndarray,
    leg_vectors: np.ndarray,
    leg_scalars: np.ndarray,
    leg_ints: np.ndarray,
    leg_flags: np.ndarray,
    cycles: float,
    new_cycles: float,
    tick: int,
    tables: Tables,
    narrow: Narrow,
    xpos: np.ndarray,
    xmat: np.ndarray,
    ring: np.ndarray,
    t_forward: np.ndarray,
    start_up: np.ndarray,
    filtered: np.ndarray,
    constants: np.ndarray,
    samples: int,
    q: np.ndarray,
    q_before: np.ndarray,
    sweeps: int,
    joint_q: np.ndarray,
    joint_integral: np.ndarray,
    prev_kin_pos: np.ndarray,
    root_pos: np.ndarray,
    root_vel: np.ndarray,
    force_integral: np.ndarray,
    vertical: bool,
    last_pos: np.ndarray,
    last_rot: np.ndarray,
    ctrl: np.ndarray,
    actuators: np.ndarray,
    forces: np.ndarray,
    root_body: int,
    out: np.ndarray,
    planted_out: np.ndarray,
    under_out: np.ndarray,
    phases: np.ndarray,
    landing: np.ndarray,
    lift: np.ndarray,
    searched: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    said: np.ndarray,
) -> float:
    """A walking tick on a rigid trunk in one call, where nothing needs Python: the gait
    clock from `cycles` to `new_cycles` (kernels/stepping.py `clock`, into `phases`,
    `landing`, `lift`), the swings late in their swing searching again (kernels/landing.py
    `aim_late`, into `searched`'s rows: `LateSearches.run`), then `rigid_tick` at
    `new_cycles`. Returns its line weight.

    It stops where Python has more to do, and says so into `said` (int64, (5,): whether
    any leg lands, any lifts, a swing may search this tick, how many were searched, any
    foothold lost): with -1 after the clock, where a leg lands or lifts (nothing else
    written: the touch-downs and lift-offs are Python's, then `rigid_tick`); with -2 after
    the searches, where a foothold is lost (the clock's cycles taken, the searches'
    results in `searched`: `Landing.settle`'s, then `rigid_tick` without them). The same
    calls in the same order as the steps one by one, so the same arithmetic to the bit."""
    n_legs, n_joints = q.shape
    fan = (constants.shape[0] - _constants_size(n_legs, n_joints, samples, 0)) // 2
    (
        floats, footholds, _, attach, _, _, _, _, _, _, _, _, _, _, _, offsets, side, reach,
        fan_cos_sin,
    ) = _constant_views(constants, n_legs, n_joints, samples, fan)  # fmt: skip
    span, step_height, search_depth = floats[0], floats[1], floats[2]
    clearance, duty, max_stride = floats[4], floats[13], floats[14]
    feet, direction = leg_vectors[_FEET], leg_vectors[_DIRECTION]
    mode, swing_start, stride = leg_ints[_MODE], leg_scalars[_SWING_START], leg_scalars[_STRIDE]
    landing_any, lifting, late = clock(
        mode, swing_start, cycles, new_cycles, tick, offsets, duty, feet, t_pos, t_rot,
        footholds, stride, max_stride, phases, landing, lift,
    )  # fmt: skip
    said[0], said[1], said[2], said[3], said[4] = landing_any, lifting, late, 0, 0
    if landing_any or lifting:
        return -1.0
    if late:
        count, lost = aim_late(
            mode, swing_start, new_cycles, span, tick, t_pos, t_rot, t_up, footholds,
            stride, direction, attach, side, reach, step_height, search_depth, clearance,
            leg_ints[_ANCHOR_BODY], leg_flags[_HELD_BY_DISTANCE], leg_flags[_HOLD_FOUND],
            leg_vectors[_HOLD_POINT], leg_ints[_HOLD_BODY], leg_vectors[_TOUCH_ADJUST],
            fan_cos_sin, tables, narrow, searched[0], searched[1], searched[2], searched[3],
            searched[4],
        )  # fmt: skip
        said[3], said[4] = count, lost
        if lost:
            return -2.0
    return rigid_tick(
        t_pos, t_rot, leg_vectors, leg_scalars, leg_ints, new_cycles, tables, xpos, xmat,
        ring, t_forward, start_up, filtered, constants, samples, q, q_before, sweeps,
        joint_q, joint_integral, prev_kin_pos, root_pos, root_vel, force_integral, vertical,
        last_pos, last_rot, ctrl, actuators, forces, root_body, out, planted_out, under_out,
    )  # fmt: skip


def warm_up(only: str | None = None) -> None:
    """Build them for the argument types every call passes: one one-joint leg over a box,
    in swing (`walk_tick` where `only` is None or names it)."""
    tables = example_tables()
    eye = np.eye(3)
    idx = np.zeros(1, dtype=np.int64)
    v = np.zeros(3)
    vectors = np.zeros((len(LEG_VECTORS), 1, 3))
    vectors[_FREE_FEET, 0, 2] = 0.3
    scalars = np.zeros((len(LEG_SCALARS), 1))
    scalars[_STRIDE] = 1.0
    ints = np.zeros((len(LEG_INTS), 1), dtype=np.int64)
    ints[_MODE], ints[_SURFACE] = SWING, -1
    flags = np.zeros((len(LEG_FLAGS), 1), dtype=np.bool_)
    fan = 2
    constants = np.zeros(constants_size(1, 1, 1, fan))
    views = constant_views(constants, 1, 1, 1, fan)
    numbers = dict(
        span=0.5, step_height=0.01, search_depth=0.01, slack=1e-3, clearance=5e-3,
        body_height=0.01, factor=0.5, tolerance=1e-3, joint_limit=0.2, dt=0.01,
        force_limit=1.0, clear_above=0.05, clear_reach=0.2, duty=0.5, max_stride=0.05,
    )  # fmt: skip
    views[0][:] = [numbers[name] for name in FLOATS]
    views[2][:], views[4][:], views[5][:] = 1.0, eye, 1.0 / np.sqrt(3.0)  # weights, frame, axes
    views[6][:], views[7][:], views[8][:] = 1.0, -1.0, 1.0  # lengths, lo, hi
    views[10][:], views[11][2], views[14][:] = 1.0, 1.0, 0.01  # gains, up, keep
    views[16][:], views[17][:], views[18][:] = 1.0, 0.3, [[1.0, 0.0], [0.8, 0.6]]  # side..fan
    t_pose: list[Any] = [np.array([0.0, 0.0, 0.3]), eye]
    legs: list[Any] = [vectors, scalars, ints]
    engine: list[Any] = [tables, np.zeros((1, 3)), np.eye(3).reshape(1, 9)]
    rest: list[Any] = [
        idx, np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]),
        np.array([[0.0, 0.0, 0.3], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), constants, 1,
        np.zeros((1, 1)), np.zeros((1, 1)), 1, np.zeros((1, 1)), np.zeros((1, 1)), v.copy(),
        v, v, v.copy(), False, np.array([0.0, 0.0, 0.3]), eye, np.zeros(1),
        idx.reshape(1, 1), np.zeros((1, 3)), 0,
        np.zeros(128),  # room for one one-joint leg's outputs (67)
        np.zeros(1, dtype=np.bool_), np.zeros(1, dtype=np.int64),
    ]  # fmt: skip
    rigid: Callable[..., Any] = rigid_tick  # (the arguments' lists are typed Any)
    rigid(*t_pose, *legs, 0.25, *engine, *rest)
    if only in (None, "walk_tick"):
        no_narrow = (
            np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0),
            np.zeros(0), np.zeros(0), tables[5], tables[6],
        )  # fmt: skip
        searched = (
            idx.copy(), np.zeros((1, 3)), np.zeros(1, dtype=np.bool_), np.zeros((1, 3)),
            np.zeros(1, dtype=np.bool_),
        )  # fmt: skip
        up = np.array([0.0, 0.0, 1.0])
        lands = np.zeros(1, dtype=np.bool_)
        walk: Callable[..., Any] = walk_tick
        walk(
            *t_pose, up, *legs, flags, 0.25, 0.26, 0, tables, no_narrow, *engine[1:], *rest,
            np.zeros((2, 1)), lands, lands.copy(), searched, np.zeros(5, dtype=np.int64),
        )  # fmt: skip
