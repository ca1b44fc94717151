"""The trunk behind the root, compiled: `TrunkTrain.update` in one call (control/trunk.py):
the root's track brought up to its new place, each segment's joint read off it (smeared
over a segment's length where segments carry legs), standing over its feet, and its yaw
and pitch toward the segment ahead; and `TrunkTrain.drive`: the joints' targets and each
segment's pull after its kinematic joint, written where the engine reads them.

The numpy references are `TrunkTrain.update` and `drive` with the kernels off, which these
mirror step for step; only the rounding of numpy's sums and products differs (~1e-16),
and the tests hold the two within 1e-9 on every tick of walks.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["drive", "follow", "warm_up"]


@njit(cache=True, nogil=True)
def _at(track: np.ndarray, along: np.ndarray, distances: np.ndarray) -> np.ndarray:
    """`TrunkTrain._at`: points (N, 6) at `distances` along the polyline `track`."""
    m = along.shape[0]
    out = np.empty((distances.shape[0], 6))
    for r in range(distances.shape[0]):
        d = distances[r]
        i = 0
        while i < m and along[i] < d:  # numpy's searchsorted, side left
            i += 1
        i = min(max(i - 1, 0), m - 2)
        w = (d - along[i]) / max(along[i + 1] - along[i], 1e-15)
        for c in range(6):
            out[r, c] = track[i, c] + w * (track[i + 1, c] - track[i, c])
    return out


@njit(cache=True, nogil=True)
def _unit_rows(v: np.ndarray) -> None:
    """Each row of `v` (N, 3) over its length (at least 1e-12), in place."""
    for k in range(v.shape[0]):
        n = max(math.sqrt(v[k, 0] * v[k, 0] + v[k, 1] * v[k, 1] + v[k, 2] * v[k, 2]), 1e-12)
        for c in range(3):
            v[k, c] = v[k, c] / n


@njit(cache=True, nogil=True)
def _cross(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """geometry.cross of two (3,) rows, into `out`."""
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True, nogil=True)
def follow(
    origin: np.ndarray,
    up: np.ndarray,
    root_rot: np.ndarray,
    track: np.ndarray,
    step: float,
    need: float,
    smear_reach: float,
    stands: bool,
    distances: np.ndarray,
    smears: int,
    count: int,
    touched: np.ndarray,
    floor: np.ndarray,
    has_floor: bool,
    over: np.ndarray,
    count_over: np.ndarray,
    body_height: float,
    limits: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The kept track, the joints (count, 3), frames (count, 3, 3) and yaw and pitch
    (count, 2) for the root at `origin` with `up` and frame `root_rot`. `distances` are the
    track distances read (smeared, `smears` of each, where the trunk `stands`); `touched`
    (L, 3), where its feet last touched the support, or no rows: the segments follow the
    track alone; `floor` (count, 3) where `has_floor`."""
    # Points the root has walked back over are dropped; a new point every `step`.
    start = 0
    n = track.shape[0]
    while n - start > 2:
        dot = 0.0
        for c in range(3):
            dot += (origin[c] - track[start + 1, c]) * (track[start, c] - track[start + 1, c])
        if dot < 0.0:
            start += 1
        else:
            break
    d0 = origin[0] - track[start, 0]
    d1 = origin[1] - track[start, 1]
    d2 = origin[2] - track[start, 2]
    first = start if math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) > step else start + 1
    rows = n - first + 1
    grown = np.empty((rows + 1, 6))  # room for the straight extension below
    for c in range(3):
        grown[0, c] = origin[c]
        grown[0, 3 + c] = up[c]
    for k in range(first, n):
        for c in range(6):
            grown[k - first + 1, c] = track[k, c]
    along = np.empty(rows + 1)
    along[0] = 0.0
    for k in range(1, rows):
        e0 = grown[k, 0] - grown[k - 1, 0]
        e1 = grown[k, 1] - grown[k - 1, 1]
        e2 = grown[k, 2] - grown[k - 1, 2]
        along[k] = along[k - 1] + math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    if along[rows - 1] < need:  # too short (walking back past the rest): extend it straight
        t0 = grown[rows - 1, 0] - grown[rows - 2, 0]
        t1 = grown[rows - 1, 1] - grown[rows - 2, 1]
        t2 = grown[rows - 1, 2] - grown[rows - 2, 2]
        norm = max(math.sqrt(t0 * t0 + t1 * t1 + t2 * t2), 1e-12)
        reach = need - along[rows - 1] + step
        grown[rows, 0] = grown[rows - 1, 0] + t0 / norm * reach
        grown[rows, 1] = grown[rows - 1, 1] + t1 / norm * reach
        grown[rows, 2] = grown[rows - 1, 2] + t2 / norm * reach
        for c in range(3, 6):
            grown[rows, c] = grown[rows - 1, c]
        along[rows] = need + step
        rows += 1
    grown = grown[:rows]
    along = along[:rows]
    keep = 0
    bound = need + 2.0 * step + smear_reach
    while keep < rows and along[keep] < bound:
        keep += 1
    kept = grown[: min(keep + 2, rows)].copy()
    read = _at(grown, along, distances)
    points: np.ndarray
    if stands:
        # Averaged over a segment's length of track (control/trunk.py says why).
        width = distances.shape[0] // smears
        points = np.empty((width, 6))
        for j in range(width):
            for c in range(6):
                total = read[j, c]
                for s in range(1, smears):
                    total += read[s * width + j, c]
                points[j, c] = total / smears
    else:
        points = read
    joints = points[:count, :3].copy()
    ahead = points[count:, :3]
    rot = np.zeros((count, 3, 3))
    forward = np.empty((count, 3))
    side = np.empty(3)
    if stands and touched.shape[0] > 0:
        ups = points[:count, 3:].copy()
        _unit_rows(ups)
        # The support's height at each joint, from its feet's (TrunkTrain._stand).
        target = np.empty(count)
        for b in range(count):
            total = 0.0
            for leg in range(touched.shape[0]):
                h = ups[b, 0] * touched[leg, 0] + ups[b, 1] * touched[leg, 1]
                h += ups[b, 2] * touched[leg, 2]
                total += over[b, leg] * h
            target[b] = total / count_over[b] + body_height
        if count > 2:
            smoothed = target.copy()
            for b in range(1, count - 1):
                smoothed[b] = 0.25 * (target[b - 1] + target[b + 1]) + 0.5 * target[b]
            target = smoothed
        lift = np.empty(count)
        for b in range(count):
            height = joints[b, 0] * ups[b, 0] + joints[b, 1] * ups[b, 1] + joints[b, 2] * ups[b, 2]
            lift[b] = target[b] - height
            if has_floor:
                least = 0.0
                for c in range(3):
                    least += (floor[b, c] - joints[b, c]) * ups[b, c]
                if least > lift[b]:  # never below the floor (NaN: none found there)
                    lift[b] = least
        for b in range(count):
            for c in range(3):
                joints[b, c] = joints[b, c] + lift[b] * ups[b, c]
        for b in range(count):
            for c in range(3):
                if b + 1 < count:
                    behind = joints[b + 1, c]
                else:
                    behind = ahead[count - 1, c] + lift[count - 1] * ups[count - 1, c]
                forward[b, c] = joints[b, c] - behind
        _unit_rows(forward)
        left = np.empty((count, 3))
        for b in range(count):
            _cross(ups[b], forward[b], left[b])
        _unit_rows(left)
        for b in range(count):
            _cross(forward[b], left[b], side)
            for c in range(3):
                rot[b, c, 0] = forward[b, c]
                rot[b, c, 1] = left[b, c]
                rot[b, c, 2] = side[c]
    else:
        # Each segment faces along the track toward its joint, normal to the root's up.
        for b in range(count):
            for c in range(3):
                forward[b, c] = joints[b, c] - ahead[b, c]
            along_up = forward[b, 0] * up[0] + forward[b, 1] * up[1] + forward[b, 2] * up[2]
            for c in range(3):
                forward[b, c] -= along_up * up[c]
        _unit_rows(forward)
        for b in range(count):
            _cross(up, forward[b], side)
            for c in range(3):
                rot[b, c, 0] = forward[b, c]
                rot[b, c, 1] = side[c]
                rot[b, c, 2] = up[c]
    # Yaw then pitch of each against the one ahead (the root for the first).
    q = np.empty((count, 2))
    for b in range(count):
        r = np.empty(3)  # the first column of (frame ahead)ᵀ · frame
        for i in range(3):
            total = 0.0
            for j in range(3):
                ahead_ji = root_rot[j, i] if b == 0 else rot[b - 1, j, i]
                total += ahead_ji * rot[b, j, 0]
            r[i] = total
        yaw = math.atan2(r[1], r[0])
        pitch = math.atan2(-r[2], math.hypot(r[0], r[1]))
        q[b, 0] = min(max(yaw, -limits[b, 0]), limits[b, 0])
        q[b, 1] = min(max(pitch, -limits[b, 1]), limits[b, 1])
    return kept, joints, rot, q


@njit(cache=True, nogil=True)
def drive(
    q: np.ndarray,
    pos: np.ndarray,
    dynamic_pos: np.ndarray,
    world_up: np.ndarray,
    vertical: bool,
    last_error: np.ndarray,
    rate_known: bool,
    integral: np.ndarray,
    limit: float,
    gains: np.ndarray,
    mass: np.ndarray,
    dt: float,
    ctrl: np.ndarray,
    actuators: np.ndarray,
    forces: np.ndarray,
    bodies: np.ndarray,
) -> None:
    """`TrunkTrain.drive`: each segment's yaw and pitch `q` (count, 2) set at its
    `actuators`' controls, and the pull after its kinematic joint `pos` from its dynamic
    one `dynamic_pos`, mass × (kp e + ki ∫e + kd ė) (normal to `world_up` unless
    `vertical`), set at its body's row of `forces`. `last_error` (the rate's, where
    `rate_known`) and `integral` (clamped to ±`limit`) are updated in place."""
    kp, ki, kd = gains[0], gains[1], gains[2]
    for b in range(q.shape[0]):
        ctrl[actuators[b, 0]] = q[b, 0]
        ctrl[actuators[b, 1]] = q[b, 1]
        e0 = pos[b, 0] - dynamic_pos[b, 0]
        e1 = pos[b, 1] - dynamic_pos[b, 1]
        e2 = pos[b, 2] - dynamic_pos[b, 2]
        if not vertical:
            s = e0 * world_up[0] + e1 * world_up[1] + e2 * world_up[2]
            e0, e1, e2 = e0 - s * world_up[0], e1 - s * world_up[1], e2 - s * world_up[2]
        error = (e0, e1, e2)
        for c in range(3):
            rate = (error[c] - last_error[b, c]) / dt if rate_known else 0.0
            last_error[b, c] = error[c]
            value = integral[b, c] + error[c] * dt
            integral[b, c] = min(max(value, -limit), limit)
            forces[bodies[b], c] = mass[b] * (kp * error[c] + ki * integral[b, c] + kd * rate)


def warm_up(only: str | None = None) -> None:
    """Build them for the argument types every call passes: two segments behind a root on
    a straight track, standing over two feet and not, driven."""
    track = np.zeros((4, 6))
    track[:, 0] = -0.01 * np.arange(4)
    track[:, 5] = 1.0
    for stands, feet in ((True, np.zeros((2, 3))), (False, np.zeros((0, 3)))):
        follow(
            np.zeros(3), np.array([0.0, 0.0, 1.0]), np.eye(3), track, 0.001, 0.02, 0.0,
            stands, np.array([0.01, 0.02, 0.02, 0.03]), 1, 2, feet, np.zeros((2, 3)), False,
            np.ones((2, 2)), np.ones(2), 0.01, np.ones((2, 2)),
        )  # fmt: skip
    two = np.zeros((2, 3))
    drive(
        np.zeros((2, 2)), two, two, np.array([0.0, 0.0, 1.0]), False, two.copy(), True,
        two.copy(), 1.0, np.ones(3), np.ones(2), 0.01, np.zeros(4),
        np.arange(4, dtype=np.int64).reshape(2, 2), np.zeros((3, 3)), np.arange(1, 3),
    )  # fmt: skip
