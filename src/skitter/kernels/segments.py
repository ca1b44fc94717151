"""A control tick's numeric part on a trunk with legs behind its root (a centipede's), in
one compiled call once its queries are answered: control/segment_tick.py calls it.

On such a trunk the root's pose follows its near feet (control/segment_legs.py
`root_pose`: a least-squares plane through the places its front feet last touched), the
segments behind it follow its track standing over their own feet (control/trunk.py), and
the legs hanging from them are laid anew in the root's frame from where their segments
stand, before the IK and again for the next tick's foot paths (`SegmentLegs.lay`). Run
step by step, that is some forty numpy calls and as many small arrays a tick: five
times the spider's whole controller. Here it is loops over the same arrays.

The numpy reference is the controller's step-by-step path with the kernels off
(`HybridController.step_by_step`): `Swings.foot_targets`, `Clearance.floors`,
`SegmentLegs.root_pose`, `PostureFilter`, `TrunkTrain.update`, `SegmentLegs.lay`,
`pose_legs`, `JointDrive.drive`, `BodyFollow.force`. The plane's normal is the least
eigenvector of the points' scatter by Jacobi rotations (numpy's `eigh` is LAPACK's, and
costs ~100 µs a call after the engine's steps); sums run in loop order. So only the
rounding differs (~1e-16), and the tests hold the two within 1e-9 on every tick of walks.
"""

from __future__ import annotations

import inspect
import math
from typing import Any

import numpy as np
from numba import njit

from skitter.kernels import FOOTFALLS_DONE, LEG_FLAGS, LEG_INTS, LEG_SCALARS, LEG_VECTORS
from skitter.kernels.ccd import pose_legs
from skitter.kernels.footfalls import SurfaceTables, land_and_lift
from skitter.kernels.footholds import Narrow
from skitter.kernels.landing import aim_late
from skitter.kernels.posture import _frame, _unit3
from skitter.kernels.rays import Tables, example_tables
from skitter.kernels.stepping import clock
from skitter.kernels.tick import (  # the legs' stacks' rows (kernels/__init__.py `LEG_*`)
    _ANCHOR_BODY,
    _ANCHOR_LOCAL,
    _DIRECTION,
    _FEET,
    _FREE_FEET,
    _HELD_BY_DISTANCE,
    _HOLD_BODY,
    _HOLD_FOUND,
    _HOLD_POINT,
    _HOLD_REL,
    _LIFTOFF_OFFSET,
    _MODE,
    _SEARCH_LEFT,
    _STRIDE,
    _SURFACE,
    _SWING_START,
    _TOUCH_ADJUST,
    SWING,
    anchor_world,
    drive_and_write,
    foot_targets,
    part_floors,
)
from skitter.kernels.trunk import follow

__all__ = ["least_axis", "segment_tick", "segment_walk", "steer", "warm_up"]


@njit(cache=True, nogil=True)
def least_axis(m: np.ndarray) -> np.ndarray:
    """The unit eigenvector (3,) of the least eigenvalue of the symmetric (3, 3) `m`, by
    cyclic Jacobi rotations (each zeroes one off-diagonal entry; a few sweeps reach
    rounding). Its sign is either; where eigenvalues tie, the first axis of them."""
    a = m.copy()
    v = np.eye(3)
    for _sweep in range(16):
        off = a[0, 1] * a[0, 1] + a[0, 2] * a[0, 2] + a[1, 2] * a[1, 2]
        scale = a[0, 0] * a[0, 0] + a[1, 1] * a[1, 1] + a[2, 2] * a[2, 2]
        if off <= 1e-36 * scale or off == 0.0:
            break
        for p, q in ((0, 1), (0, 2), (1, 2)):
            if a[p, q] == 0.0:
                continue
            theta = (a[q, q] - a[p, p]) / (2.0 * a[p, q])
            if abs(theta) > 1e150:  # theta² would overflow: t → 1 / (2 theta)
                t = 0.5 / theta
            else:
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
            c = 1.0 / math.sqrt(t * t + 1.0)
            s = t * c
            for k in range(3):  # a ← a J (columns p, q)
                akp, akq = a[k, p], a[k, q]
                a[k, p] = c * akp - s * akq
                a[k, q] = s * akp + c * akq
            for k in range(3):  # a ← Jᵀ a (rows p, q)
                apk, aqk = a[p, k], a[q, k]
                a[p, k] = c * apk - s * aqk
                a[q, k] = s * apk + c * aqk
            for k in range(3):  # the rotations' product: the eigenvectors, as columns
                vkp, vkq = v[k, p], v[k, q]
                v[k, p] = c * vkp - s * vkq
                v[k, q] = s * vkp + c * vkq
    least = 0
    for i in range(1, 3):
        if a[i, i] < a[least, least]:
            least = i
    return v[:, least].copy()


@njit(cache=True, nogil=True)
def _floors(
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
) -> tuple[np.ndarray, np.ndarray]:
    """`Clearance.floors` for the root at `root_pos`, `root_rot` and its followers at
    `seg_pos`, `seg_rot`: each segment's lowest place (B, 3; NaN where no support lies
    under it) and the support points found under the root's parts (G, 3)."""
    worst, dist, points = part_floors(
        root_pos, root_rot, seg_pos, seg_rot, part_segment, centre, keep, above, reach, tables
    )
    floor = np.full((worst.shape[0], 3), np.nan)
    for b in range(worst.shape[0]):
        if np.isfinite(worst[b]):
            R = root_rot if b == 0 else seg_rot[b - 1]
            p = root_pos if b == 0 else seg_pos[b - 1]
            for i in range(3):
                floor[b, i] = p[i] + worst[b] * R[i, 2]
    under_root = (part_segment == 0) & np.isfinite(dist)
    ground = np.empty((int(under_root.sum()), 3))
    g = 0
    for k in range(dist.shape[0]):
        if under_root[k]:
            ground[g] = points[k]
            g += 1
    return floor, ground


@njit(cache=True, nogil=True)
def _root_pose(
    feet: np.ndarray,
    touched: np.ndarray,
    near: np.ndarray,
    front: np.ndarray,
    offset: np.ndarray,
    forward: np.ndarray,
    up: np.ndarray,
    body_height: float,
    ground: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`SegmentLegs.root_pose`: the root's target position, forward, up and frame."""
    n = front.shape[0] + ground.shape[0]
    points = np.empty((n, 3))
    for k in range(front.shape[0]):
        points[k] = touched[front[k]]
    for k in range(ground.shape[0]):
        points[front.shape[0] + k] = ground[k]
    mid = np.zeros(3)
    for k in range(n):
        for i in range(3):
            mid[i] += points[k, i]
    mid /= n
    scatter = np.zeros((3, 3))
    for k in range(n):
        for i in range(3):
            for j in range(3):
                scatter[i, j] += (points[k, i] - mid[i]) * (points[k, j] - mid[j])
    normal = least_axis(scatter)
    if normal[0] * up[0] + normal[1] * up[1] + normal[2] * up[2] < 0.0:
        normal = -normal
    along = forward[0] * normal[0] + forward[1] * normal[1] + forward[2] * normal[2]
    heading = forward - along * normal
    if heading[0] * heading[0] + heading[1] * heading[1] + heading[2] * heading[2] < 1e-18:
        # Walking straight into the plane: any way on (normal × y, or × x near y).
        if abs(normal[1]) < 0.9:
            heading = np.array([-normal[2], 0.0, normal[0]])
        else:
            heading = np.array([0.0, normal[2], -normal[1]])
    h0, h1, h2 = _unit3(heading[0], heading[1], heading[2])
    heading = np.array([h0, h1, h2])
    frame = _frame(heading, normal)
    place = np.zeros(3)
    for k in range(near.shape[0]):
        for i in range(3):
            place[i] += feet[near[k], i]
    place /= near.shape[0]
    for i in range(3):
        place[i] -= frame[i, 0] * offset[0] + frame[i, 1] * offset[1] + frame[i, 2] * offset[2]
    base = np.zeros(3)
    for k in range(front.shape[0]):
        for i in range(3):
            base[i] += touched[front[k], i]
    base /= front.shape[0]
    height = 0.0
    for i in range(3):
        height += (place[i] - base[i]) * normal[i]
    lift = body_height - height
    for i in range(3):
        place[i] += lift * normal[i]
    return place, heading, normal, frame


@njit(cache=True, nogil=True)
def _filtered_pose(filtered: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`PostureFilter._pose`: the filter's position, its forward and up re-orthonormalised,
    and their frame."""
    u0, u1, u2 = _unit3(filtered[2, 0], filtered[2, 1], filtered[2, 2])
    w0, w1, w2 = filtered[1, 0], filtered[1, 1], filtered[1, 2]
    s = w0 * u0 + w1 * u1 + w2 * u2
    f0, f1, f2 = _unit3(w0 - s * u0, w1 - s * u1, w2 - s * u2)
    up = np.array([u0, u1, u2])
    fwd = np.array([f0, f1, f2])
    return filtered[0].copy(), fwd, up, _frame(fwd, up)


@njit(cache=True, nogil=True)
def _lay(
    origin: np.ndarray,
    rotation: np.ndarray,
    seg_pos: np.ndarray,
    seg_rot: np.ndarray,
    legs: np.ndarray,
    follower: np.ndarray,
    own_attach: np.ndarray,
    own_frame: np.ndarray,
    own_holds: np.ndarray,
    relative: np.ndarray,
    attach: np.ndarray,
    frame: np.ndarray,
    footholds: np.ndarray,
    with_holds: bool,
) -> None:
    """`SegmentLegs.lay`: the rows `legs` of `attach`, `frame` (and with `with_holds`
    `footholds`) in the root frame `origin`, `rotation`, from where their segments stand;
    each segment's frame in the root's into `relative`."""
    R = rotation
    for n in range(legs.shape[0]):
        leg, f = legs[n], follower[n]
        for i in range(3):
            for j in range(3):
                relative[n, i, j] = (
                    R[0, i] * seg_rot[f, 0, j]
                    + R[1, i] * seg_rot[f, 1, j]
                    + R[2, i] * seg_rot[f, 2, j]
                )
        for i in range(3):
            at = (
                (seg_pos[f, 0] - origin[0]) * R[0, i]
                + (seg_pos[f, 1] - origin[1]) * R[1, i]
                + (seg_pos[f, 2] - origin[2]) * R[2, i]
            )
            r0, r1, r2 = relative[n, i, 0], relative[n, i, 1], relative[n, i, 2]
            attach[leg, i] = at + (
                r0 * own_attach[n, 0] + r1 * own_attach[n, 1] + r2 * own_attach[n, 2]
            )
            if with_holds:
                footholds[leg, i] = at + (
                    r0 * own_holds[n, 0] + r1 * own_holds[n, 1] + r2 * own_holds[n, 2]
                )
            for j in range(3):
                frame[leg, i, j] = (
                    r0 * own_frame[n, 0, j] + r1 * own_frame[n, 1, j] + r2 * own_frame[n, 2, j]
                )


@njit(cache=True, nogil=True)
def steer(
    direction: np.ndarray, own_direction: np.ndarray, legs: np.ndarray, relative: np.ndarray
) -> None:
    """`SegmentLegs.steer`: the ellipses' directions of legs `legs`, laid in their
    segments' frames (`own_direction`), turned into the root's (`direction`, in place)."""
    for n in range(legs.shape[0]):
        leg = legs[n]
        d0, d1, d2 = own_direction[leg, 0], own_direction[leg, 1], own_direction[leg, 2]
        for i in range(3):
            direction[leg, i] = (
                relative[n, i, 0] * d0 + relative[n, i, 1] * d1 + (relative[n, i, 2] * d2)
            )


@njit(cache=True, nogil=True)
def segment_tick(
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
    turn: float,
    t_up: np.ndarray,
    t_forward: np.ndarray,
    near: np.ndarray,
    front: np.ndarray,
    offset: np.ndarray,
    body_height: float,
    filtered: np.ndarray,
    factor: float,
    last_pos: np.ndarray,
    last_rot: np.ndarray,
    part_segment: np.ndarray,
    part_centre: np.ndarray,
    part_keep: np.ndarray,
    part_above: float,
    part_reach: float,
    seg_pos: np.ndarray,
    seg_rot: np.ndarray,
    seg_q: np.ndarray,
    track: np.ndarray,
    track_step: float,
    track_need: float,
    smear_reach: float,
    stands: bool,
    distances: np.ndarray,
    smears: int,
    over: np.ndarray,
    count_over: np.ndarray,
    seg_limits: np.ndarray,
    seg_legs: np.ndarray,
    follower: np.ndarray,
    own_attach: np.ndarray,
    own_frame: np.ndarray,
    own_holds: np.ndarray,
    relative: np.ndarray,
    attach: np.ndarray,
    frame: np.ndarray,
    axes: np.ndarray,
    lengths: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    q: np.ndarray,
    q_before: np.ndarray,
    sweeps: int,
    tolerance: float,
    joint_q: np.ndarray,
    joint_integral: np.ndarray,
    i_ratio: np.ndarray,
    joint_limit: float,
    dt: float,
    prev_kin_pos: np.ndarray,
    root_pos: np.ndarray,
    root_vel: np.ndarray,
    force_integral: np.ndarray,
    gains: np.ndarray,
    force_limit: float,
    world_up: np.ndarray,
    vertical: bool,
    feedforward: np.ndarray,
    surface: np.ndarray,
    ctrl: np.ndarray,
    actuators: np.ndarray,
    forces: np.ndarray,
    root_body: int,
    out: np.ndarray,
    planted_out: np.ndarray,
    under_out: np.ndarray,
) -> np.ndarray:
    """Steps 3-6 of `HybridController.tick` on a trunk with legs behind its root
    (`HybridController.step_by_step`'s path there), from the last tick's target pose
    `t_pos`, `t_rot`, `t_up`, `t_forward` (its heading turned by `turn` about its up, as
    walked), its kinematic pose `last_pos`, `last_rot` and its segments' `seg_pos`,
    `seg_rot`: foot targets; the trunk's floors; the root's pose from its near feet, its
    filter, kept off the floor; the segments along the track; the legs behind laid for the
    IK; IK; the legs laid for the next tick's paths; drive.

    Updated in place as the reference updates them: `free_feet`, `search_left`, the
    filter's `filtered`, the segments' `seg_pos`, `seg_rot`, `seg_q`, the laid rows of
    `attach`, `frame`, `footholds` and the segments' frames in the root's (`relative`),
    both integrals and `prev_kin_pos`. Written into `out` as kernels/tick.py `rigid_tick`
    writes it (control/rigid_tick.py `out_shapes`), with `planted_out` and `under_out`;
    the joint targets and the force where the engine reads them; the feet into
    `last_feet`, last. Returns the track kept."""
    L = mode.shape[0]
    touched = np.empty((L, 3))  # where each foot stands or lifted off (Backend.to_world)
    for leg in range(L):
        anchor_world(xpos, xmat, anchor_body[leg], anchor_local[leg], touched[leg])
    feet = foot_targets(
        t_pos, t_rot, mode, last_feet, free_feet, anchor_body, anchor_local, hold_rel,
        swing_start, cycles, span, stride, direction, liftoff_offset, touch_adjust,
        search_left, footholds, step_height, search_depth, slack, clearance, tables, xpos,
        xmat,
    )  # fmt: skip
    floor, ground = _floors(
        last_pos, last_rot, seg_pos, seg_rot, part_segment, part_centre, part_keep,
        part_above, part_reach, tables,
    )  # fmt: skip
    # The heading turned as walked (geometry.axis_angle_matrices about the target's up).
    x, y, z = t_up[0], t_up[1], t_up[2]
    c, s = math.cos(turn), math.sin(turn)
    t = 1.0 - c
    spin = np.array(
        [
            [c + x * x * t, x * y * t - z * s, x * z * t + y * s],
            [y * x * t + z * s, c + y * y * t, y * z * t - x * s],
            [z * x * t - y * s, z * y * t + x * s, c + z * z * t],
        ]
    )
    heading = np.empty(3)
    for i in range(3):
        heading[i] = (
            spin[i, 0] * t_forward[0] + spin[i, 1] * t_forward[1] + (spin[i, 2] * t_forward[2])
        )
    position, fwd, up, t_frame = _root_pose(
        feet, touched, near, front, offset, heading, t_up, body_height, ground
    )
    for i in range(3):  # PostureFilter.update
        filtered[0, i] += factor * (position[i] - filtered[0, i])
        filtered[1, i] += factor * (fwd[i] - filtered[1, i])
        filtered[2, i] += factor * (up[i] - filtered[2, i])
    k_pos, k_fwd, k_up, k_frame = _filtered_pose(filtered)
    short = 0.0
    for i in range(3):
        short += (floor[0, i] - k_pos[i]) * k_up[i]
    if short > 0.0:  # up off the support under it, and the filter with it (raise_by)
        u0, u1, u2 = _unit3(filtered[2, 0], filtered[2, 1], filtered[2, 2])
        filtered[0, 0] += short * u0
        filtered[0, 1] += short * u1
        filtered[0, 2] += short * u2
        k_pos, k_fwd, k_up, k_frame = _filtered_pose(filtered)
    count = seg_pos.shape[0]
    kept, joints, rot, angles = follow(
        k_pos, k_up, k_frame, track, track_step, track_need, smear_reach, stands, distances,
        smears, count, touched, floor[1:], True, over, count_over, body_height, seg_limits,
    )  # fmt: skip
    seg_pos[:] = joints
    seg_rot[:] = rot
    seg_q[:] = angles
    _lay(
        k_pos, k_frame, seg_pos, seg_rot, seg_legs, follower, own_attach, own_frame,
        own_holds, relative, attach, frame, footholds, False,
    )  # fmt: skip
    q_new, points, joint_axes, base_pos, base_rot, reached = pose_legs(
        k_pos, k_frame, attach, frame, axes, lengths, lo, hi, feet, q, q_before, sweeps,
        tolerance,
    )  # fmt: skip
    _lay(
        k_pos, t_frame, seg_pos, seg_rot, seg_legs, follower, own_attach, own_frame,
        own_holds, relative, attach, frame, footholds, True,
    )  # fmt: skip
    drive_and_write(
        mode, surface, feet, q_new, joint_q, joint_integral, i_ratio, joint_limit, dt, k_pos,
        prev_kin_pos, root_pos, root_vel, force_integral, gains, force_limit, world_up,
        vertical, feedforward, ctrl, actuators, forces, root_body,
        (position, fwd, up, t_frame, k_fwd, k_up, k_frame),
        (points, joint_axes, base_pos, base_rot, reached), out, planted_out, under_out,
        last_feet,
    )  # fmt: skip
    return kept


@njit(cache=True, nogil=True)
def segment_walk(
    t_pos: np.ndarray,
    t_rot: np.ndarray,
    t_up: np.ndarray,
    t_forward: np.ndarray,
    leg_vectors: np.ndarray,
    leg_scalars: np.ndarray,
    leg_ints: np.ndarray,
    leg_flags: np.ndarray,
    own_direction: np.ndarray,
    cycles: float,
    new_cycles: float,
    tick: int,
    turn: float,
    span: float,
    footholds: np.ndarray,
    step_height: float,
    search_depth: float,
    slack: float,
    clearance: float,
    tables: Tables,
    narrow: Narrow,
    xpos: np.ndarray,
    xmat: np.ndarray,
    near: np.ndarray,
    front: np.ndarray,
    offset: np.ndarray,
    body_height: float,
    filtered: np.ndarray,
    factor: float,
    last_pos: np.ndarray,
    last_rot: np.ndarray,
    part_segment: np.ndarray,
    part_centre: np.ndarray,
    part_keep: np.ndarray,
    part_above: float,
    part_reach: float,
    seg_pos: np.ndarray,
    seg_rot: np.ndarray,
    seg_q: np.ndarray,
    track: np.ndarray,
    track_step: float,
    track_need: float,
    smear_reach: float,
    stands: bool,
    distances: np.ndarray,
    smears: int,
    over: np.ndarray,
    count_over: np.ndarray,
    seg_limits: np.ndarray,
    seg_legs: np.ndarray,
    follower: np.ndarray,
    own_attach: np.ndarray,
    own_frame: np.ndarray,
    own_holds: np.ndarray,
    relative: np.ndarray,
    attach: np.ndarray,
    frame: np.ndarray,
    axes: np.ndarray,
    lengths: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    q: np.ndarray,
    q_before: np.ndarray,
    sweeps: int,
    tolerance: float,
    joint_q: np.ndarray,
    joint_integral: np.ndarray,
    i_ratio: np.ndarray,
    joint_limit: float,
    dt: float,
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
    out: np.ndarray,
    planted_out: np.ndarray,
    under_out: np.ndarray,
    offsets: np.ndarray,
    duty: float,
    max_stride: float,
    side: np.ndarray,
    reach: np.ndarray,
    fan: np.ndarray,
    phases: np.ndarray,
    landing: np.ndarray,
    lift: np.ndarray,
    searched: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    landing_slack: float,
    surface_tables: SurfaceTables,
    geom_xpos: np.ndarray,
    geom_xmat: np.ndarray,
    constraints: bool,
    foot_eqs: np.ndarray,
    eq_obj2id: np.ndarray,
    eq_data: np.ndarray,
    eq_active: np.ndarray,
    ends: np.ndarray,
    left: np.ndarray,
    said: np.ndarray,
) -> np.ndarray:
    """A walking tick on a trunk with legs behind its root in one call, as kernels/tick.py
    `walk_tick` is one on a rigid trunk: the ellipses of the legs behind turned into the
    root's frame (`steer`, from `own_direction`), the gait clock from `cycles` to
    `new_cycles` (kernels/stepping.py `clock`, into `phases`, `landing`, `lift`), the swings
    late in their swing searching again (kernels/landing.py `aim_late`, into `searched`'s
    rows: `LateSearches.run`), then `segment_tick` at `new_cycles`, with the legs' state
    stacked (control/legs.py) where it takes its arrays one by one. Returns the track kept,
    as `segment_tick` does.

    Where a leg lands or lifts, the touch-downs and lift-offs are done here too
    (kernels/footfalls.py `land_and_lift`, with `landing_slack`, the surfaces' tables,
    the foot constraints' and `ends`, `left`): a centipede's legs land on a quarter of its
    ticks, a spider's on one in twenty-five (where `walk_tick` leaves them to Python).

    It stops where Python has more to do and says why into `said` (int64, (6,): any leg
    landing, any lifting, a swing may search this tick, how many were searched, any
    foothold lost, what `land_and_lift` said; a stop returns `track` as it was): after the
    footfalls where they need numpy (`said[5]` not FOOTFALLS_DONE), after the searches
    where a foothold is lost (`said[4]`). The footholds, the attach rows and the
    directions of the legs behind are the ones the last tick laid, as in the steps one by
    one."""
    feet, direction, ints = leg_vectors[_FEET], leg_vectors[_DIRECTION], leg_ints
    mode, swing_start, stride = ints[_MODE], leg_scalars[_SWING_START], leg_scalars[_STRIDE]
    steer(direction, own_direction, seg_legs, relative)
    landing_any, lifting, late = clock(
        mode, swing_start, cycles, new_cycles, tick, offsets, duty, feet, t_pos, t_rot,
        footholds, stride, max_stride, phases, landing, lift,
    )  # fmt: skip
    said[0], said[1], said[2], said[3], said[4] = landing_any, lifting, late, 0, 0
    said[5] = FOOTFALLS_DONE
    if landing_any or lifting:
        search = (
            footholds, stride, direction, attach, side, reach, step_height, search_depth,
            clearance, fan, tables, narrow,
        )  # fmt: skip
        holds = (
            ints[_ANCHOR_BODY], leg_flags[_HELD_BY_DISTANCE], leg_flags[_HOLD_FOUND],
            leg_vectors[_HOLD_POINT], ints[_HOLD_BODY], leg_vectors[_TOUCH_ADJUST],
        )  # fmt: skip
        said[5] = land_and_lift(
            landing_any, lifting, landing, lift, phases, new_cycles, duty, max_stride,
            landing_slack, t_pos, t_rot, t_up, mode, search, holds,
            leg_vectors[_LIFTOFF_OFFSET], leg_vectors[_ANCHOR_LOCAL], feet,
            leg_vectors[_FREE_FEET], ints[_SURFACE], swing_start, surface_tables, geom_xpos,
            geom_xmat, xpos, xmat, constraints, foot_eqs, eq_obj2id, eq_data, eq_active,
            ends, left,
        )  # fmt: skip
        if said[5] != FOOTFALLS_DONE:
            return track
    if late:
        count, lost = aim_late(
            mode, swing_start, new_cycles, span, tick, t_pos, t_rot, t_up, footholds,
            stride, direction, attach, side, reach, step_height, search_depth, clearance,
            ints[_ANCHOR_BODY], leg_flags[_HELD_BY_DISTANCE], leg_flags[_HOLD_FOUND],
            leg_vectors[_HOLD_POINT], ints[_HOLD_BODY], leg_vectors[_TOUCH_ADJUST], fan,
            tables, narrow, searched[0], searched[1], searched[2], searched[3], searched[4],
        )  # fmt: skip
        said[3], said[4] = count, lost
        if lost:
            return track
    return segment_tick(
        t_pos, t_rot, mode, feet, leg_vectors[_FREE_FEET], ints[_ANCHOR_BODY],
        leg_vectors[_ANCHOR_LOCAL], leg_vectors[_HOLD_REL], swing_start, new_cycles, span,
        stride, direction, leg_vectors[_LIFTOFF_OFFSET], leg_vectors[_TOUCH_ADJUST],
        leg_scalars[_SEARCH_LEFT], footholds, step_height, search_depth, slack, clearance,
        tables, xpos, xmat, turn, t_up, t_forward, near, front, offset, body_height,
        filtered, factor, last_pos, last_rot, part_segment, part_centre, part_keep,
        part_above, part_reach, seg_pos, seg_rot, seg_q, track, track_step, track_need,
        smear_reach, stands, distances, smears, over, count_over, seg_limits, seg_legs,
        follower, own_attach, own_frame, own_holds, relative, attach, frame, axes, lengths,
        lo, hi, q, q_before, sweeps, tolerance, joint_q, joint_integral, i_ratio,
        joint_limit, dt, prev_kin_pos, root_pos, root_vel, force_integral, gains,
        force_limit, world_up, vertical, feedforward, ints[_SURFACE], ctrl, actuators,
        forces, root_body, out, planted_out, under_out,
    )  # fmt: skip


def warm_up(only: str | None = None) -> None:
    """Build them for the argument types every call passes: a root with one one-joint leg
    and one segment behind it carrying another, over a box, both in swing."""
    every = only not in ("least_axis", "segment_tick", "steer")
    if every or only == "least_axis":
        least_axis(np.diag(np.array([3.0, 1.0, 2.0])))
    idx2, idx1 = np.arange(2), np.ones(1, dtype=np.int64)
    relative = np.tile(np.eye(3), (1, 1, 1))
    if every or only == "steer":
        steer(np.zeros((2, 3)), np.ones((2, 3)), idx1, relative)
    if not (every or only in ("segment_tick", "segment_walk")):
        return
    eye = np.eye(3)
    two3, one3 = np.zeros((2, 3)), np.zeros((1, 3))
    two1 = np.zeros((2, 1))
    up, fwd, v = np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0]), np.zeros(3)
    track = np.zeros((4, 6))
    track[:, 0] = -0.01 * np.arange(4)
    track[:, 5] = 1.0
    args = dict(
        t_pos=np.array([0.0, 0.0, 0.3]),
        t_rot=eye,
        mode=np.full(2, SWING, dtype=np.int64),
        last_feet=two3.copy(),
        free_feet=np.array([[0.0, 0.0, 0.3], [0.0, 0.0, 0.3]]),
        anchor_body=np.zeros(2, dtype=np.int64),
        anchor_local=two3,
        hold_rel=two3,
        swing_start=np.zeros(2),
        cycles=0.25,
        span=0.5,
        stride=np.ones(2),
        direction=two3,
        liftoff_offset=two3,
        touch_adjust=two3,
        search_left=np.zeros(2),
        footholds=two3.copy(),
        step_height=0.01,
        search_depth=0.01,
        slack=1e-3,
        clearance=5e-3,
        tables=example_tables(),
        xpos=one3,
        xmat=np.eye(3).reshape(1, 9),
        turn=0.0,
        t_up=up,
        t_forward=fwd,
        near=idx2,
        front=idx2,
        offset=v.copy(),
        body_height=0.01,
        filtered=np.array([[0.0, 0.0, 0.3], fwd, up]),
        factor=0.5,
        last_pos=np.array([0.0, 0.0, 0.3]),
        last_rot=eye,
        part_segment=np.zeros(2, dtype=np.int64),
        part_centre=two3,
        part_keep=np.full(2, 0.01),
        part_above=0.05,
        part_reach=0.2,
        seg_pos=one3.copy(),
        seg_rot=np.tile(eye, (1, 1, 1)),
        seg_q=np.zeros((1, 2)),
        track=track,
        track_step=0.001,
        track_need=0.02,
        smear_reach=0.0,
        stands=True,
        distances=np.array([0.01, 0.02]),
        smears=1,
        over=np.ones((1, 2)),
        count_over=np.ones(1),
        seg_limits=np.ones((1, 2)),
        seg_legs=idx1,
        follower=np.zeros(1, dtype=np.int64),
        own_attach=one3,
        own_frame=relative.copy(),
        own_holds=one3,
        relative=relative.copy(),
        attach=two3.copy(),
        frame=np.tile(eye, (2, 1, 1)),
        axes=np.ones((2, 1, 3)) / np.sqrt(3.0),
        lengths=np.ones((2, 1)),
        lo=-np.ones((2, 1)),
        hi=np.ones((2, 1)),
        q=two1.copy(),
        q_before=two1.copy(),
        sweeps=1,
        tolerance=1e-3,
        joint_q=two1,
        joint_integral=two1.copy(),
        i_ratio=two1,
        joint_limit=0.2,
        dt=0.01,
        prev_kin_pos=v.copy(),
        root_pos=v,
        root_vel=v,
        force_integral=v.copy(),
        gains=np.ones(3),
        force_limit=1.0,
        world_up=up,
        vertical=False,
        feedforward=v,
        surface=np.full(2, -1, dtype=np.int64),
        ctrl=np.zeros(2),
        actuators=np.zeros((2, 1), dtype=np.int64),
        forces=one3.copy(),
        root_body=0,
        out=np.zeros(256),
        planted_out=np.zeros(2, dtype=np.bool_),
        under_out=np.zeros(2, dtype=np.int64),
    )
    if every or only == "segment_tick":
        segment_tick(**args)
    if every or only == "segment_walk":
        segment_walk(*_walk_arguments(args))


def _walk_arguments(one: dict[str, Any]) -> list[Any]:
    """`segment_walk`'s arguments for the warm-up, from `segment_tick`'s `one`: its legs'
    arrays stacked, with the clock's and the searches' own."""
    stacks: list[np.ndarray] = [
        np.zeros((len(LEG_VECTORS), 2, 3)), np.zeros((len(LEG_SCALARS), 2)),
        np.zeros((len(LEG_INTS), 2), dtype=np.int64), np.zeros((len(LEG_FLAGS), 2), np.bool_),
    ]  # fmt: skip
    for stack, names in zip(stacks, (LEG_VECTORS, LEG_SCALARS, LEG_INTS), strict=False):
        for row, name in enumerate(names):
            stack[row] = one.get(name, stack[row])
    stacks[0][_FEET] = one["last_feet"]
    tables, lands = one["tables"], np.zeros(2, dtype=np.bool_)
    none = np.zeros(0, dtype=np.int64)
    own = dict(
        leg_vectors=stacks[0], leg_scalars=stacks[1], leg_ints=stacks[2],
        leg_flags=stacks[3], own_direction=np.ones((2, 3)), new_cycles=0.26, tick=0,
        narrow=(
            np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), np.zeros(0),
            np.zeros(0), np.zeros(0), tables[5], tables[6],
        ),
        offsets=np.zeros(2), duty=0.5, max_stride=0.05, side=np.ones(2),
        reach=np.full(2, 0.3), fan=np.array([[1.0, 0.0], [0.8, 0.6]]),
        phases=np.zeros((2, 2)), landing=lands, lift=lands.copy(),
        searched=(
            np.zeros(2, dtype=np.int64), np.zeros((2, 3)), np.zeros(2, dtype=np.bool_),
            np.zeros((2, 3)), np.zeros(2, dtype=np.bool_),
        ),
        landing_slack=1e-3,
        surface_tables=(
            np.zeros(2, dtype=np.int64), none, none, np.zeros(0, dtype=np.int32),
            np.zeros((0, 3)), np.zeros(0), none, np.full(1, -1, dtype=np.int64),
        ),
        geom_xpos=one["xpos"], geom_xmat=one["xmat"], constraints=True,
        foot_eqs=np.zeros(2, dtype=np.int64), eq_obj2id=np.zeros(2, dtype=np.int32),
        eq_data=np.zeros((2, 11)), eq_active=np.zeros(2, dtype=np.bool_),
        ends=np.zeros((2, 3)), left=np.zeros(2, dtype=np.bool_),
        said=np.zeros(6, dtype=np.int64),
    )  # fmt: skip
    values = {**one, **own}
    return [values[name] for name in inspect.signature(segment_walk.py_func).parameters]
