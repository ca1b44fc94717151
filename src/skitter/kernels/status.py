"""What ends a run, compiled: every creature's checks after a control period's steps in one
call (`watch.RunWatch.check`).

For each creature, in the order the run's status takes them: its root left the scene; its
root's path since the last check went through a support (one ray each, cast as
`footholds.first_entry` casts them, by kernels/paths.py's pieces); its body dropped more
than a body length from the kinematic body; it rolled over (its up more than 90 deg from
the kinematic up). The contact check (`Backend.penetration`) sits between the first and
the second: `engine_checks` reads the step's contacts for it, and the engine's warning
counts and state for an instability, which comes before all of these (`check_run` does
both in one call).

The numpy references are `watch.check_reference`, `World.instability` and
`Backend.penetration`, which these mirror operation for operation (the state's sums are
taken in order, not pairwise: they differ only past 1e300); the tests hold them equal.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from skitter.kernels import CROSSED, DROPPED, LEFT, OK, ROLLED
from skitter.kernels.paths import entries, segments
from skitter.kernels.rays import Tables, cast, example_tables

__all__ = [
    "CROSSED",
    "DROPPED",
    "LEFT",
    "OK",
    "ROLLED",
    "check",
    "check_run",
    "engine_checks",
    "warm_up",
]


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
        dist, _bodies, normal = cast(origin, direction, tables, reach)
        for k in range(dist.shape[0]):
            if dist[k] < 0.0:
                dist[k] = np.inf
        tolerance = np.zeros(rows.shape[0])
        blocked, _distance, entered = entries(
            starts, ends, direction, length, tolerance, 0.0, dist, normal
        )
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


# The engine's views and tables the checks read (watch.RunWatch, from `EngineChecks`):
# qpos (nq,), qvel (nv,), the warning counts, the warnings that end a run, their counts at
# the last check, each geom's creature (-1: none), each geom's allowed depth, each flex's
# radius. And a step's contacts: their distances (nc,), geoms and flexes (nc, 2).
Engine = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
    np.ndarray,
]  # fmt: skip
Contacts = tuple[np.ndarray, np.ndarray, np.ndarray]


@njit(cache=True, nogil=True)
def engine_checks(
    engine: Engine, contacts: Contacts, n_creatures: int
) -> tuple[int, bool, np.ndarray]:
    """The engine's side of the checks: the first of the warnings that end a run whose
    count grew past the last check's (-1: none), whether the state (qpos, qvel) is finite,
    and for each creature its contact sunk deepest relative to its part's allowed depth
    (W, 6: the ratio, -inf where it touches nothing; the part's geom, the other geom, the
    other side's flex, the depth, the depth allowed). A contact counts for a creature with
    its geom on one side and anything not its own on the other; in a cloth the flex's
    radius may sink too."""
    qpos, qvel, warnings, bad, seen, creature_of, allowed_depth, flex_radius = engine
    dist, geom, flex = contacts
    grew = -1
    for k in range(bad.shape[0]):
        if warnings[bad[k]] > seen[k]:
            grew = k
            break
    total_q = 0.0
    for i in range(qpos.shape[0]):
        total_q += qpos[i]
    total_v = 0.0
    for i in range(qvel.shape[0]):
        total_v += qvel[i]
    finite = math.isfinite(total_q + total_v)
    worst = np.zeros((n_creatures, 6))
    worst[:, 0] = -np.inf
    for c in range(dist.shape[0]):
        depth = -dist[c]
        for side in range(2):
            g = geom[c, side]
            if g < 0 or creature_of[g] < 0:
                continue
            me = creature_of[g]
            other = geom[c, 1 - side]
            if other >= 0 and creature_of[other] == me:
                continue  # two of its own parts
            allowed = allowed_depth[g]
            f = flex[c, 1 - side]
            if other < 0 and f >= 0:
                allowed += flex_radius[f]
            ratio = depth / allowed
            if ratio > worst[me, 0]:
                worst[me, 0], worst[me, 1], worst[me, 2] = ratio, g, other
                worst[me, 3], worst[me, 4], worst[me, 5] = f, depth, allowed
    return grew, finite, worst


@njit(cache=True, nogil=True)
def check_run(
    engine: Engine,
    contacts: Contacts,
    root_columns: np.ndarray,
    last: np.ndarray,
    has_last: np.ndarray,
    kin_roots: np.ndarray,
    kin_ups: np.ndarray,
    body_lengths: np.ndarray,
    extent: float,
    tables: Tables,
    worst_out: np.ndarray,
    code_out: np.ndarray,
    value_out: np.ndarray,
    point_out: np.ndarray,
) -> tuple[bool, int, bool]:
    """`engine_checks`, then `check` on the roots' poses read from qpos at `root_columns`
    (each creature's seven): one call for a period's checks. Returns whether all of them
    hold (no instability, every code `OK`, nothing sunk too deep), and `engine_checks`'s
    flags; its deepest contacts and `check`'s verdicts are written into `worst_out`,
    `code_out`, `value_out` and `point_out` (a returned array is boxed anew at every call,
    and most periods read none of them)."""
    grew, finite, worst = engine_checks(engine, contacts, kin_roots.shape[0])
    qpos = engine[0]
    poses = np.empty((kin_roots.shape[0], 7))
    for i in range(kin_roots.shape[0]):
        for j in range(7):
            poses[i, j] = qpos[root_columns[7 * i + j]]
    code, value, point = check(
        poses, last, has_last, kin_roots, kin_ups, body_lengths, extent, tables, True
    )
    holds = grew < 0 and finite
    for i in range(code.shape[0]):
        holds = holds and code[i] == OK and worst[i, 0] <= 1.0
    worst_out[...] = worst
    code_out[...] = code
    value_out[...] = value
    point_out[...] = point
    return holds, grew, finite


def warm_up(only: str | None = None) -> None:
    """Build them for the argument types every call passes: one creature standing. Only
    `only` where it names one of them (`kernels.kernel` asks for the one it hands out)."""
    every = only not in ("check", "check_run")
    pose = np.array([[0.0, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0]])
    if every or only == "check":
        check(
            pose, np.zeros((1, 3)), np.ones(1, dtype=np.bool_), np.zeros((1, 3)),
            np.array([[0.0, 0.0, 1.0]]), np.ones(1), 10.0, example_tables(), True,
        )  # fmt: skip
    if every or only == "check_run":
        engine = (
            pose[0], np.zeros(6), np.zeros(8, np.int32), np.array([0, 1]),
            np.zeros(2, np.int64), np.zeros(1, np.int64), np.ones(1), np.zeros(0),
        )  # fmt: skip
        contacts = np.zeros(0), np.zeros((0, 2), np.int32), np.zeros((0, 2), np.int32)
        # The ups as a run with one creature gives them (a column of its frame), and filled.
        for up in (np.eye(3)[None, :, 2], np.array([[0.0, 0.0, 1.0]])):
            check_run(
                engine, contacts, np.arange(7), np.zeros((1, 3)), np.ones(1, dtype=np.bool_),
                np.zeros((1, 3)), up, np.ones(1), 10.0, example_tables(), np.zeros((1, 6)),
                np.zeros(1, np.int64), np.zeros(1), np.zeros((1, 3)),
            )  # fmt: skip
