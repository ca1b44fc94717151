"""Velocity commands: the body-frame speeds a creature is asked to walk at, where they come
from (a constant, a time table, a path to follow, a keyboard), and their limits.

A command is (forward m/s, lateral m/s toward the left, yaw rate rad/s counter-clockwise).
Plain numpy; nothing here knows the engine.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from skitter.config.scene import Command, Goal
from skitter.geometry import clamp

__all__ = [
    "CommandSchedule",
    "HeadingHold",
    "PurePursuit",
    "RateLimiter",
    "clip_to_limit",
    "command_limit_error",
    "leg_velocities",
    "polyline_distance",
    "walking_to_body",
]


def leg_velocities(command: np.ndarray, footholds: np.ndarray) -> np.ndarray:
    """Body-frame velocity (L, 3) of the body over each nominal foothold: v + ω ẑ × r.

    During stance each foot moves by minus this relative to the body, so this is also the
    direction along which that foot's ellipse is laid.
    """
    vx, vy, w = float(command[0]), float(command[1]), float(command[2])
    out = np.zeros_like(footholds)
    out[:, 0] = vx - w * footholds[:, 1]
    out[:, 1] = vy + w * footholds[:, 0]
    return out


def walking_to_body(command: np.ndarray, heading: float) -> np.ndarray:
    """A command (forward, lateral, yaw rate) given along the walking `heading` (rad from
    the body's forward toward its left), in the body frame."""
    if heading == 0.0:
        return command
    c, s = math.cos(heading), math.sin(heading)
    return np.array([c * command[0] - s * command[1], s * command[0] + c * command[1], command[2]])


def command_limit_error(
    forward: float,
    lateral: float,
    yaw_rate: float,
    footholds: np.ndarray,
    v_max: float,
    heading: float = 0.0,
) -> str | None:
    """A sentence when some foot would have to move faster than the stride allows. The
    command is given along the walking `heading` (rad from the body's forward, toward its
    left: a crab's side) and walked in the body frame, as control/command.py walks it."""
    body = walking_to_body(np.array([forward, lateral, yaw_rate]), heading)
    speeds = np.linalg.norm(leg_velocities(body, footholds), axis=1)
    worst = int(np.argmax(speeds))
    if speeds[worst] > v_max * (1.0 + 1e-9):
        return (
            f"command (forward {forward:g} m/s, lateral {lateral:g} m/s, yaw rate {yaw_rate:g} "
            f"rad/s) needs a foot speed of {speeds[worst]:.3g} m/s; the limit is "
            f"stride_length / (duty_factor × period) = {v_max:.3g} m/s (at scale s the stride "
            "goes × s and the period × √s)"
        )
    return None


def clip_to_limit(command: np.ndarray, footholds: np.ndarray, v_max: float) -> np.ndarray:
    """The command scaled down, if need be, so that no foot moves faster than `v_max`."""
    fastest = float(np.sqrt((leg_velocities(command, footholds) ** 2).sum(axis=1)).max())
    return command * min(1.0, v_max / fastest) if fastest > 0 else command


class RateLimiter:
    """Moves a command toward its target no faster than the acceleration limits."""

    def __init__(self, max_accel: float, max_yaw_accel: float, dt: float) -> None:
        self.step_limit = np.array([max_accel, max_accel, max_yaw_accel]) * dt
        self.value = np.zeros(3)

    def update(self, target: np.ndarray) -> np.ndarray:
        self.value = self.value + clamp(target - self.value, -self.step_limit, self.step_limit)
        return self.value


class CommandSchedule:
    """The scene's command: a constant, or piecewise-constant steps from a time table."""

    def __init__(self, command: Command, nominal_speed: float) -> None:
        forward = nominal_speed if command.forward is None else command.forward
        self.times = [0.0]
        self.values = [np.array([forward, command.lateral, command.yaw_rate])]
        for step in command.schedule:
            v = self.values[-1].copy()
            for k, x in enumerate((step.forward, step.lateral, step.yaw_rate)):
                if x is not None:
                    v[k] = x
            self.times.append(step.t)
            self.values.append(v)

    def at(self, t: float) -> np.ndarray:
        i = bisect.bisect_right(self.times, t) - 1  # searchsorted's, without an array made
        return self.values[max(i, 0)]


class HeadingHold:
    """The scene's command with its yaw rate corrected toward the heading it asks for: the
    start heading plus the integral of the commanded yaw rate while walking
    (`control.hold_heading`). Headings are measured in the plane the walk started in
    (`plane`: its forward and left axes, counter-clockwise about the start's up, as the
    yaw rate turns): the ground's, a wall's or a ceiling's."""

    def __init__(
        self, plane: np.ndarray, forward: np.ndarray, gain: float, max_yaw_rate: float, dt: float
    ) -> None:
        self.plane = plane
        self.desired = self.heading(forward)
        self.gain = gain
        self.max_yaw_rate = max_yaw_rate
        self.dt = dt

    def heading(self, forward: np.ndarray) -> float:
        """The angle of `forward` in the walking plane, rad."""
        x, y = (self.plane @ forward).tolist()
        return math.atan2(y, x)

    def update(self, command: np.ndarray, forward: np.ndarray, walking: bool) -> np.ndarray:
        """`command` for a body walking along `forward` (world)."""
        if walking:
            self.desired += float(command[2]) * self.dt
        heading = self.heading(forward)
        error = (self.desired - heading + math.pi) % (2.0 * math.pi) - math.pi
        out = np.array(command, float)
        limit = self.max_yaw_rate
        out[2] = min(max(out[2] + self.gain * error, -limit), limit)
        return out


def polyline_distance(
    point: np.ndarray,
    vertices: np.ndarray,
    segments: slice = slice(None),
    up: np.ndarray | None = None,
) -> tuple[float, float]:
    """Distance from `point` to a polyline, in the plane normal to the unit `up` (default
    +z: the horizontal x-y), and the arc length (in space) there.

    `segments` limits the search (a path that crosses itself needs to know where it is)."""
    n = np.array([0.0, 0.0, 1.0]) if up is None else np.asarray(up, float)

    def flat(v: np.ndarray) -> np.ndarray:
        return v - np.multiply.outer(v @ n, n)

    a, b = vertices[:-1, :3], vertices[1:, :3]
    offset = np.concatenate([[0.0], np.cumsum(np.sqrt(((b - a) ** 2).sum(axis=1)))])
    a, b, offset = a[segments], b[segments], offset[:-1][segments]
    length = np.sqrt(((b - a) ** 2).sum(axis=1))
    ab, ap = flat(b - a), flat(point[:3] - a)
    t = np.clip((ap * ab).sum(axis=1) / np.maximum((ab * ab).sum(axis=1), 1e-18), 0.0, 1.0)
    d = np.sqrt(((ap - t[:, None] * ab) ** 2).sum(axis=1))
    i = int(np.argmin(d))
    return float(d[i]), float(offset[i] + t[i] * length[i])


@dataclass
class PursuitState:
    arrived: bool = False
    arc: float = 0.0  # progress along the path, metres


Point = tuple[float, float, float]


def _sub(a: Point, b: Point) -> Point:
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


def _dot(a: Point, b: Point) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _lerp(a: Point, b: Point, t: float) -> Point:
    return a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2])


def _in_plane(d: Point, up: Point) -> Point:
    """`d` with its component along the unit `up` taken out."""
    k = _dot(d, up)
    return d[0] - k * up[0], d[1] - k * up[1], d[2] - k * up[2]


class PurePursuit:
    """Pure pursuit over waypoints, in the tangent plane of the surface walked on: steer at
    a point `lookahead` ahead along the path.

    The path is a polyline in space, from the start through the waypoints, so waypoints
    may lie on any face (a wall, a ramp, a table's top): the creature is steered in the
    plane normal to its body's up, toward the aim point as seen in that plane, and a
    waypoint counts as reached when it is within `arrive_radius` in that plane and no
    farther along up than the body stands off its surface (`stand_off`) plus that radius,
    so a goal on a floor below or a face above is not taken as reached. On level ground
    this is the horizontal pursuit it always was.

    Forward speed falls with the heading error (cos), so a sharp corner becomes a turn
    nearly in place; the yaw rate is v·2 sin(α)/lookahead, or a proportional turn when the
    creature is nearly stopped, clipped to what the feet can do.
    """

    def __init__(
        self,
        goal: Goal,
        start: np.ndarray,
        nominal_speed: float,
        max_yaw_rate: float,
        stand_off: float = 0.0,
    ) -> None:
        self.goal = goal
        self.path = np.vstack([start[None, :3], np.asarray(goal.waypoints, float)])
        # Plain floats: the per-tick work is a few segments, cheaper without numpy.
        self._points: list[Point] = [(float(x), float(y), float(z)) for x, y, z in self.path]
        pairs = zip(self._points[:-1], self._points[1:], strict=True)
        self._len = [math.dist(a, b) for a, b in pairs]
        self._ends = list(np.cumsum(self._len))
        self.total = float(self._ends[-1])
        self.speed = goal.speed if goal.speed is not None else 0.8 * nominal_speed
        self.max_yaw_rate = max_yaw_rate
        self.stand_off = stand_off
        self.state = PursuitState()
        self._segment = 0

    def _point_at(self, arc: float) -> Point:
        arc = min(max(arc, 0.0), self.total)
        i = min(bisect.bisect_left(self._ends, arc), len(self._len) - 1)
        t = (arc - (self._ends[i] - self._len[i])) / max(self._len[i], 1e-12)
        return _lerp(self._points[i], self._points[i + 1], t)

    def _progress(self, p: Point, up: Point) -> float:
        """Arc length of the nearest point, in the tangent plane, on the current segment or
        the next: a path that comes back to its start is not taken as done when it begins."""
        best, arc = math.inf, 0.0
        within = self.goal.next_within
        for i in range(self._segment, min(self._segment + 2, len(self._len))):
            a, b = self._points[i], self._points[i + 1]
            ab, ap = _in_plane(_sub(b, a), up), _in_plane(_sub(p, a), up)
            t = min(max(_dot(ap, ab) / max(_dot(ab, ab), 1e-18), 0.0), 1.0)
            off = (ap[0] - t * ab[0], ap[1] - t * ab[1], ap[2] - t * ab[2])
            d = math.sqrt(_dot(off, off))
            # The next segment only where it lies on the face underfoot, not across the
            # body's up from it (`Goal.next_within`).
            if within is not None and i > self._segment:
                off_face = abs(_dot(_sub(_lerp(a, b, t), p), up))
                if off_face > within:
                    continue
            if d < best:
                best, arc = d, self._ends[i] - self._len[i] + t * self._len[i]
        return arc

    def _reached(self, p: Point, up: Point) -> bool:
        off = _sub(self._points[-1], p)
        along = _in_plane(off, up)
        near = math.sqrt(_dot(along, along)) < self.goal.arrive_radius
        return near and abs(_dot(off, up)) < self.stand_off + self.goal.arrive_radius

    def update(
        self, position: np.ndarray, forward: np.ndarray, up: np.ndarray | None = None
    ) -> np.ndarray:
        """The command (forward, lateral, yaw rate) for a body at `position` facing
        `forward` (world) with its up `up` (unit; default +z)."""
        st = self.state
        p: Point = (float(position[0]), float(position[1]), float(position[2]))
        u: Point = (0.0, 0.0, 1.0) if up is None else (float(up[0]), float(up[1]), float(up[2]))
        st.arc = max(st.arc, self._progress(p, u))
        self._segment = min(bisect.bisect_left(self._ends, st.arc), len(self._len) - 1)
        near_end = self.total - st.arc < self.goal.lookahead
        if near_end and self._reached(p, u):
            st.arrived = True
        if st.arrived:
            return np.zeros(3)
        aim = self._point_at(st.arc + self.goal.lookahead)
        if st.arc + self.goal.lookahead >= self.total:
            aim = self._points[-1]
        d = _sub(aim, p)
        if self.goal.straight_across and _dot(d, u) + self.stand_off > self.goal.arrive_radius:
            # The aim is on a face above this one's plane (`Goal.straight_across`).
            return np.array([self.speed, 0.0, 0.0])
        behind = self.goal.straight_round
        if behind is not None and _dot(d, u) + self.stand_off < -behind:
            # The aim is on a face behind this one, round a slab's edge (`Goal.straight_round`).
            return np.array([self.speed, 0.0, 0.0])
        # The heading error in the tangent plane: the aim seen from the body's forward
        # (projected onto the plane) toward its left (up × forward).
        f = _in_plane((float(forward[0]), float(forward[1]), float(forward[2])), u)
        left = (u[1] * f[2] - u[2] * f[1], u[2] * f[0] - u[0] * f[2], u[0] * f[1] - u[1] * f[0])
        alpha = math.atan2(_dot(d, left), _dot(d, f))
        remaining = self.total - st.arc
        speed = self.speed * max(0.0, math.cos(alpha)) ** 2
        speed = min(speed, max(remaining, 0.0) * 2.0 + 0.2 * self.speed)
        yaw = 2.0 * speed * math.sin(alpha) / self.goal.lookahead + 1.5 * alpha * (
            1.0 - speed / self.speed
        )
        yaw = max(-self.max_yaw_rate, min(self.max_yaw_rate, yaw))
        return np.array([speed, 0.0, yaw])
