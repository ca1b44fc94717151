"""What ends a run, compiled: every creature's checks after a control period's steps in one
call (`watch.RunWatch.check`).

For each creature, in the order the run's status takes them: its root left the scene; its
root's path since the last check went through a support (one ray each, cast as
`footholds.first_entry` casts them, by kernels/paths.py's pieces); its body dropped more
than a body length from the kinematic body; it rolled over (its up more than 90 deg from
the kinematic up). The contact check (`Backend.penetration`) sits between the first and
the second and stays with the engine's contacts, outside.

The numpy reference is `watch.check_reference`, which this mirrors operation for
operation; the tests hold the two equal.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from skitter.kernels.paths import entries, segments
from skitter.kernels.rays import Tables, cast, example_tables

__all__ = ["CROSSED", "DROPPED", "LEFT", "OK", "ROLLED", "check", "warm_up"]

OK, LEFT, CROSSED, DROPPED, ROLLED = 0, 1, 2, 3, 4


@njit(cache=True, nogil=True)
def check(
    poses: np.ndarray,
    last: np.ndarray,
    has_last: np.ndarray,
    kin_roots: np.ndarray,
    kin_ups: np.ndarray,
    body_lengths: np.ndarray,
    extent: float,
    tables: Tables,
    cast_path: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each creature's verdict: a code (`OK`, `LEFT`, `CROSSED`, `DROPPED`, `ROLLED`), the
    figure it names (the root's largest coordinate, the gap, the tilt's cosine) and where
    the path crossed, from the roots' poses (W, 7: position, w-first quaternion), where
    they were at the last check (`last`, where `has_last`), the kinematic roots and ups
    (W, 3) and the body lengths. `last` and `has_last` are brought up to now. Without
    `cast_path` the paths are not cast (a cloth to be seen: the engine casts them)."""
    w_count = poses.shape[0]
    code = np.zeros(w_count, dtype=np.int64)
    value = np.zeros(w_count)
    point = np.zeros((w_count, 3))
    crossed = np.zeros(w_count, dtype=np.bool_)
    rows = np.nonzero(has_last)[0]
    if cast_path and rows.shape[0]:
        starts = np.empty((rows.shape[0], 3))
        ends = np.empty((rows.shape[0], 3))
        for k in range(rows.shape[0]):
            for j in range(3):
                starts[k, j] = last[rows[k], j]
                ends[k, j] = poses[rows[k], j]
        direction, length, origin, reach = segments(starts, ends, 0.0)
        dist, _, normal = cast(origin, direction, tables, reach)
        for k in range(dist.shape[0]):
            if dist[k] < 0.0:
                dist[k] = np.inf
        tolerance = np.zeros(rows.shape[0])
        blocked, _, entered = entries(starts, ends, direction, length, tolerance, 0.0, dist, normal)
        for k in range(rows.shape[0]):
            if blocked[k]:
                crossed[rows[k]] = True
                for j in range(3):
                    point[rows[k], j] = entered[k, j]
    for i in range(w_count):
        far = max(abs(poses[i, 0]), abs(poses[i, 1]), abs(poses[i, 2]))
        o0 = poses[i, 0] - kin_roots[i, 0]
        o1 = poses[i, 1] - kin_roots[i, 1]
        o2 = poses[i, 2] - kin_roots[i, 2]
        gap = math.sqrt(o0 * o0 + o1 * o1 + o2 * o2)
        qw, qx, qy, qz = poses[i, 3], poses[i, 4], poses[i, 5], poses[i, 6]
        up0 = 2 * (qx * qz + qw * qy)
        up1 = 2 * (qy * qz - qw * qx)
        up2 = 1 - 2 * (qx * qx + qy * qy)
        tilt = up0 * kin_ups[i, 0] + up1 * kin_ups[i, 1] + up2 * kin_ups[i, 2]
        if far > extent:
            code[i], value[i] = LEFT, far
        elif crossed[i]:
            code[i] = CROSSED
        elif gap > body_lengths[i]:
            code[i], value[i] = DROPPED, gap
        elif tilt < 0.0:
            code[i], value[i] = ROLLED, tilt
        for j in range(3):
            last[i, j] = poses[i, j]
        has_last[i] = True
    return code, value, point


def warm_up() -> None:
    """Build it for the argument types every call passes: one creature standing."""
    pose = np.array([[0.0, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0]])
    check(
        pose, np.zeros((1, 3)), np.ones(1, dtype=np.bool_), np.zeros((1, 3)),
        np.array([[0.0, 0.0, 1.0]]), np.ones(1), 10.0, example_tables(), True,
    )  # fmt: skip
