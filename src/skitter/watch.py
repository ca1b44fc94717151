"""What ends a run: every creature's checks after a control period's physics steps.

A creature fails when its root leaves the scene (`diverged`), a part of it sinks into a
support deeper than its size allows or its root's path since the last check went through a
support (`penetrated`: the contact check sees only what is inside a support now, so a body
dragged clean through a thin one within one period is caught by the path), its body drops
more than a body length from the kinematic body, or it rolls over, its up more than 90 deg
from the kinematic up (`fell`).

The checks, the engine's instability first, run as one compiled call for all the
creatures (`RunWatch.after_period`, kernels/status.py); with the kernels off, or where a
cloth is to be seen (only the engine's rays see it), the instability is the world's, the
contacts each creature's, the paths go to `footholds.first_entry` and the rest to
`check_reference`, which the kernel mirrors.
"""

from __future__ import annotations

import math

import numpy as np

from skitter.backend import Backend, World
from skitter.backend.interface import Penetration
from skitter.footholds import first_entry
from skitter.geometry import quat_up
from skitter.kernels import CROSSED, DROPPED, LEFT, OK, ROLLED, kernel
from skitter.units import length

__all__ = ["RunWatch", "check_reference"]


def check_reference(
    poses: np.ndarray,
    crossed: np.ndarray,
    kin_roots: np.ndarray,
    kin_ups: np.ndarray,
    body_lengths: np.ndarray,
    extent: float,
) -> tuple[np.ndarray, np.ndarray]:
    """kernels/status.py `check` in numpy, its paths' crossings given (`crossed`, (W,)):
    each creature's code and the figure it names."""
    code = np.zeros(len(poses), dtype=np.int64)
    value = np.zeros(len(poses))
    for i, pose in enumerate(poses):
        far = float(np.abs(pose[:3]).max())
        off = pose[:3] - kin_roots[i]
        gap = math.sqrt(float(off @ off))
        tilt = float(quat_up(pose[3:7]) @ kin_ups[i])
        if far > extent:
            code[i], value[i] = LEFT, far
        elif crossed[i]:
            code[i] = CROSSED
        elif gap > body_lengths[i]:
            code[i], value[i] = DROPPED, gap
        elif tilt < 0.0:
            code[i], value[i] = ROLLED, tilt
    return code, value


class RunWatch:
    """The checks of a world's creatures (`World.creatures`, in order), run after each
    control period: it keeps where each root was at the last check."""

    def __init__(self, world: World, body_lengths: np.ndarray, extent: float) -> None:
        self.world = world
        self.views: tuple[Backend, ...] = world.creatures
        self.body_lengths = np.ascontiguousarray(body_lengths, dtype=float)
        self.extent = float(extent)
        n = len(self.views)
        self.last = np.zeros((n, 3))
        self.has_last = np.zeros(n, dtype=bool)
        e = world.engine_checks()
        # kernels/status.py `Engine`: resolved once; the views stay current.
        self._engine_views = (
            e.qpos, e.qvel, e.warnings, e.bad, e.seen, e.creature_of, e.allowed_depth,
            e.flex_radius,
        )  # fmt: skip
        self._root_columns = e.root_columns
        self._run_kernel = kernel("status", "check_run") if world.compiled else None
        # The verdicts while every check holds: one list, handed out as is (not a copy).
        self.all_ok: list[tuple[str, str]] = [("ok", "")] * n
        # What the compiled checks write each period: each creature's deepest contact
        # (its ratio to the depth allowed, the geoms, the flex, the depth, the allowed),
        # and its verdict's code, value and point.
        self._worst, self._code = np.zeros((n, 6)), np.zeros(n, dtype=np.int64)
        self._value, self._point = np.zeros(n), np.zeros((n, 3))

    def after_period(
        self, kin_roots: np.ndarray, kin_ups: np.ndarray, dt: float
    ) -> tuple[str | None, list[tuple[str, str]]]:
        """The engine's instability (a sentence; None while it holds), else each creature's
        status and reason now ("ok", "" while it holds), from the engine's state and the
        kinematic roots and ups (W, 3), now (the engine's time, read only for a verdict's
        sentence), `dt` after the last check: in one compiled call where the kernels see
        every support."""
        tables = self.world.ray_tables()
        if tables is None or self._run_kernel is None:
            problem = self.world.instability()
            if problem:
                return problem, []
            time_s = self.world.time
            return None, self.check(self.world.root_poses(), kin_roots, kin_ups, time_s, dt)
        worst, code, value, point = self._worst, self._code, self._value, self._point
        holds, grew, finite = self._run_kernel(
            self._engine_views, self.world.contacts(), self._root_columns, self.last,
            self.has_last, kin_roots, kin_ups, self.body_lengths, self.extent, tables, worst,
            code, value, point,
        )  # fmt: skip
        if holds:
            return None, self.all_ok
        if grew >= 0 or not finite:
            problem = self.world.instability()  # its sentence (the reference's own check)
            if problem:
                return problem, []
        sunk = [
            None
            if worst[i, 0] <= 1.0
            else view.penetration_at(
                int(worst[i, 1]),
                int(worst[i, 2]),
                int(worst[i, 3]),
                float(worst[i, 4]),
                float(worst[i, 5]),
            )
            for i, view in enumerate(self.views)
        ]
        return None, self._verdicts(code, value, point, None, sunk, self.world.time, dt)

    def check(
        self,
        poses: np.ndarray,
        kin_roots: np.ndarray,
        kin_ups: np.ndarray,
        time_s: float,
        dt: float,
    ) -> list[tuple[str, str]]:
        """Each creature's status and reason ("ok", "" while it holds) now, from its root's
        pose (W, 7: `World.root_poses`) and its kinematic root and up (W, 3), at time
        `time_s`, `dt` after the last check; its contacts as the engine has them now."""
        tables = self.world.ray_tables()
        if tables is not None:
            code, value, point = kernel("status", "check")(
                poses, self.last, self.has_last, kin_roots, kin_ups, self.body_lengths,
                self.extent, tables, True,
            )  # fmt: skip
        else:
            code, value, point = self._check_by_engine(poses, kin_roots, kin_ups)
        pairs = zip(code, self.views, strict=True)
        sunk = [None if c == LEFT else view.penetration() for c, view in pairs]
        return self._verdicts(code, value, point, poses, sunk, time_s, dt)

    def _verdicts(
        self,
        code: np.ndarray,
        value: np.ndarray,
        point: np.ndarray,
        poses: np.ndarray | None,
        sunk: list[Penetration | None],
        time_s: float,
        dt: float,
    ) -> list[tuple[str, str]]:
        """Each creature's status and reason from the checks' codes and figures, and the
        part of it sunk too deep (`sunk`), which comes after leaving the scene."""
        verdicts = []
        for i in range(len(self.views)):
            if code[i] == LEFT:
                if poses is None:
                    poses = self.world.root_poses()
                root = np.round(poses[i, :3], 2).tolist()
                verdicts.append(("diverged", f"the creature left the scene (root at {root})"))
                continue
            deepest = sunk[i]
            if deepest is not None:
                verdicts.append(("penetrated", deepest.reason))
            elif code[i] == CROSSED:
                verdicts.append(
                    (
                        "penetrated",
                        f"the body passed through a support (at "
                        f"{np.round(point[i], 3).tolist()}) between t={time_s - dt:.2f} s "
                        f"and t={time_s:.2f} s",
                    )
                )
            elif code[i] == DROPPED:
                verdicts.append(
                    ("fell", f"the body dropped {length(value[i])} away from its footing")
                )
            elif code[i] == ROLLED:
                angle = math.degrees(math.acos(max(value[i], -1.0)))
                verdicts.append(
                    ("fell", f"the body rolled over, its up {angle:.0f} deg from the kinematic up")
                )
            else:
                assert code[i] == OK
                verdicts.append(("ok", ""))
        return verdicts

    def _check_by_engine(
        self, poses: np.ndarray, kin_roots: np.ndarray, kin_ups: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`check`'s figures with the paths cast by the engine (a cloth to be seen, or the
        kernels off) and the rest by `check_reference`."""
        crossed = np.zeros(len(poses), dtype=bool)
        point = np.zeros((len(poses), 3))
        rows = np.nonzero(self.has_last)[0]
        if len(rows):
            path = first_entry(self.world, self.last[rows], poses[rows, :3], 0.0)
            crossed[rows] = path.blocked
            point[rows[path.blocked]] = path.point[path.blocked]
        code, value = check_reference(
            poses, crossed, kin_roots, kin_ups, self.body_lengths, self.extent
        )
        self.last[:] = poses[:, :3]
        self.has_last[:] = True
        return code, value, point
