"""Edge awareness: a drop ahead stops the walk, or turns it back (`control.at_edge`).

The foothold search is the first to know: a swing whose search finds nothing ahead along
its stride, not even across a gap (landing.py `none_ahead`), may be at an edge. Only then
is the way ahead probed, along the walking direction from a quarter of a leg's length to a
leg's length beyond the front of the footprint: a face turned toward it from a foot's
search depth above the footprint's plane to a leg's length below it, or a narrow support
(a thread, a rod) within that depth of the probes, means the support goes on and the walk
is left alone. Where nothing does, the creature is
at an edge: with "stop" the command's motion toward the drop is taken out (it stands, its
feet planted, and may still turn or walk away); with "turn" it turns in place until it
faces away from the drop, then walks its command again. Either is recorded as an event.
A support moves, so a creature stopped at a drop looks again now and then, and walks on
(`resume`, an event too) once every probe finds support: a board sagging out of reach
under a column of creatures comes back; a real edge stays one.

Nothing here runs on a tick where no search came up empty ahead, so a walk that never
meets a drop is the walk it was.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from skitter.backend.interface import Backend
from skitter.control.landing import Landing
from skitter.control.params import StepParams
from skitter.geometry import normalize
from skitter.posture import Posture
from skitter.steering import walking_to_body

__all__ = ["EdgeWatch"]

# Probes beyond the front of the footprint, in units of the mean leg length: from where the
# foothold search looked past a swing's end (landing.py, up to half a leg's length) out to
# a leg's length, an eighth apart, so a gap a step can cross (a seam between boards for an
# ant-sized creature) is no drop.
_PROBES = np.linspace(0.25, 1.0, 7)
# Turning back ends once the walking direction is this far from the drop's (cos 170°).
_TURNED_COS = -0.985
COURSE_GAIN = 2.0  # 1/s: how hard a straight walk over edges turns back to its plane
RECHECK_S = 0.2  # how often a creature stopped at a drop looks again (`EdgeWatch.recheck`)


class EdgeWatch:
    """Watches for a drop ahead and steers away from it, as `action` says."""

    def __init__(
        self,
        action: str,
        backend: Backend,
        params: StepParams,
        leg_length: float,
        landing: Landing,
        heading: float,
    ) -> None:
        self.action = action
        self.backend = backend
        self.params = params
        self.landing = landing
        self.heading = heading  # the walking heading (rad from forward toward the left)
        self.probes = _PROBES * leg_length
        self.leave = leg_length  # it is past the edge once this far from where it stopped
        self.events: list[dict[str, Any]] = []
        self.drop: np.ndarray | None = None  # world: the way to the drop, in the tangent plane
        self.where: np.ndarray | None = None  # where the body stood when it found the drop
        self.turning = False
        self._steered = np.zeros(3)
        self._checked = -np.inf  # when `recheck` last looked
        # Over edges (`control.over_edges`): the normal of the plane the walk started in
        # (its left), which a straight command keeps to across faces (`_keep_course`).
        self._course: np.ndarray | None = None

    def look(
        self, time: float, walked: np.ndarray, direction: np.ndarray, posture: Posture
    ) -> bool:
        """After a tick's stepping: whether a search that found nothing ahead means a drop
        (True: a new one, to stop at at once). `walked` is the command walked and
        `direction` (L, 3) each leg's stride direction (body frame), `posture` the body's."""
        if not self.landing.any_none_ahead:
            return False
        flagged = self.landing.none_ahead
        self.landing.any_none_ahead = False
        # A leg in the front of the footprint, along its own stride: a rear leg's search
        # ends among the others' footholds, where a miss says nothing of the way ahead.
        front = (self.params.footholds * direction).sum(axis=1) > 0.0
        ahead = bool((flagged & front).any())
        flagged[:] = False
        if not ahead:
            return False
        if self.drop is not None and self.where is not None:
            if float(np.linalg.norm(posture.position - self.where)) < self.leave:
                return False  # the drop it already knows
            self.drop = self.where = None
            self.turning = False
        R = posture.rotation
        way = R[:, 0] * walked[0] + R[:, 1] * walked[1]
        way -= (way @ posture.up) * posture.up
        if float(np.linalg.norm(way)) < 1e-6:
            return False  # turning in place: no way ahead to probe
        way = normalize(way)
        if not self._drop_ahead(way, posture):
            return False
        self.drop, self.where = way, posture.position.copy()
        self._checked = float(time)
        self.turning = self.action == "turn"
        if self.turning and self._course is not None:
            self._course = -self._course  # walking back, it keeps to its plane the other way
        self.events.append({"t": round(float(time), 6), "kind": "edge", "action": self.action})
        return True

    def _drop_ahead(self, way: np.ndarray, p: Posture) -> bool:
        """No support within a foot's search depth along `way` beyond the footprint."""
        held = self._held_ahead(way, p)
        return held is not None and not held.any()

    def _held_ahead(self, way: np.ndarray, p: Posture) -> np.ndarray | None:
        """Which probes along `way` beyond the footprint find a support within a foot's
        search depth (a broad face below, or a narrow support near); None where a face
        rises ahead (the foot of a slope, a wall): the support turns up, on."""
        params = self.params
        front = float(((params.footholds @ p.rotation.T) @ way).max())
        plane = p.position - params.body_height * p.up  # the footprint's plane
        depth = params.step_height + params.search_depth
        points = plane + np.outer(front + self.probes, way)
        lifted = plane + params.step_height * p.up
        far = front + float(self.probes[-1])
        rising = self.backend.cast_rays(lifted[None], way[None], far)
        if np.isfinite(rising.distance).any():
            return None
        # Down onto a face, from a search depth above the plane to a leg's length below it:
        # the support may rise ahead as well as fall, and a body pitched in a fold of the
        # support (a sagging bridge's boards under a column of creatures) probes above it.
        down = np.broadcast_to(-p.up, points.shape)
        hits = self.backend.cast_rays(points + depth * p.up, down, depth + self.leave)
        broad = np.isfinite(hits.distance) & (hits.normal @ p.up > 0.0)
        narrow, _, _ = self.backend.nearest_support_points(points, depth)
        held = np.asarray(broad | narrow, dtype=bool)
        if self.landing.over_edges and not held.all():
            # Over edges (`control.over_edges`): a face around a convex edge, found by a ray
            # back toward the creature from below the plane beyond it (landing.py), holds.
            rows = np.nonzero(~held)[0]
            back = np.broadcast_to(-way, (len(rows), 3))
            around = self.backend.cast_rays(points[rows] - depth * p.up, back, self.leave)
            held[rows] = np.isfinite(around.distance) & (around.normal @ way > 0.0)
        return held

    def recheck(self, time: float, posture: Posture) -> None:
        """Standing at a known drop ("stop"): look again every `RECHECK_S`. A support
        moves: a sagging board ahead, a swaying branch, may have been out of reach when it
        was first probed. Where every probe finds support now, the walk goes on (an
        event, `resume`); one that still finds none keeps it standing."""
        if self.drop is None or self.action != "stop" or time - self._checked < RECHECK_S:
            return
        self._checked = time
        held = self._held_ahead(self.drop, posture)
        if held is None or held.all():
            self.drop = self.where = None
            self.events.append({"t": round(float(time), 6), "kind": "edge", "action": "resume"})

    def steer(self, asked: np.ndarray, posture: Posture | None) -> np.ndarray:
        """The command to walk (walking frame), given the one `asked`: unchanged (the same
        array) away from a known drop; over edges, on its course (`_keep_course`)."""
        if self.drop is None or posture is None:
            if self.landing.over_edges and posture is not None:
                return self._keep_course(asked, posture)
            return asked
        R = posture.rotation
        if self.turning:
            facing = R[:, 0] * np.cos(self.heading) + R[:, 1] * np.sin(self.heading)
            if float(facing @ self.drop) <= _TURNED_COS:
                self.turning = False  # it faces away: its command walks it back
            else:
                return self._hold(np.array([0.0, 0.0, self.params.max_yaw_rate * 0.8]))
        if self.action == "turn":
            return asked
        # Stop: no motion toward the drop; the rest of the command (a turn, a step away) stands.
        body = walking_to_body(np.asarray(asked, float), self.heading)
        toward = R[:, :2].T @ self.drop  # the drop's direction in the body's plane
        norm = float(np.linalg.norm(toward))
        if norm > 1e-9:
            toward = toward / norm
            along = float(body[:2] @ toward)
            if along > 0.0:
                body = body.copy()
                body[:2] -= along * toward
        return self._hold(walking_to_body(body, -self.heading))

    def _keep_course(self, asked: np.ndarray, p: Posture) -> np.ndarray:
        """A straight command (no yaw rate asked) walked over edges keeps to the plane it
        started in (`_course`, its normal): the yaw rate turns the walking direction toward
        that plane's line on the face underfoot (normal × up) at `COURSE_GAIN` × the angle
        between them — a heading hold that measures across faces, where the start's walking
        plane cannot (up the wall it is edge-on)."""
        R = p.rotation
        facing = R[:, 0] * np.cos(self.heading) + R[:, 1] * np.sin(self.heading)
        if self._course is None:
            self._course = normalize(np.cross(p.up, facing))
        if asked[2] != 0.0 or not (asked[0] or asked[1]):
            return asked
        line = np.cross(self._course, p.up)
        if float(line @ line) < 1e-6:
            return asked  # the face underfoot lies in the plane: no line to keep to
        line = normalize(line)
        error = float(np.arctan2(np.cross(facing, line) @ p.up, facing @ line))
        limit = 0.5 * self.params.max_yaw_rate
        out = np.array(asked, float)
        out[2] = min(max(COURSE_GAIN * error, -limit), limit)
        return out

    def _hold(self, command: np.ndarray) -> np.ndarray:
        """The same array while the command stands, so the walk is not laid anew each tick."""
        if not np.array_equal(command, self._steered):
            self._steered = command
        return self._steered
