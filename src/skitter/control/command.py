"""The walking command: rate limited, and laid out as each leg's ellipse (direction, stride)."""

from __future__ import annotations

import numpy as np

from skitter.config.scene import Command
from skitter.control.legs import LegState
from skitter.control.params import StepParams
from skitter.kernels import kernel
from skitter.steering import RateLimiter, clip_to_limit, leg_velocities, walking_to_body

__all__ = ["WalkCommand"]


class WalkCommand:
    """(forward m/s, lateral m/s, yaw rad/s): the one asked for and the one being walked.

    Commands are given along the creature's walking heading (`heading`, rad from its
    forward toward its left: a crab's is its side) and walked in its body frame."""

    def __init__(
        self, command: Command, params: StepParams, heading: float = 0.0, compiled: bool = False
    ) -> None:
        self.params = params
        self.heading = heading
        self.limiter = RateLimiter(command.max_accel, command.max_yaw_accel, params.dt)
        self.target = np.zeros(3)  # asked for, scaled into the feet's limit
        self._given: np.ndarray | None = None
        self._walked: np.ndarray | None = None  # the command the ellipses were laid for
        self._steady = False  # the limiter has reached the target, and it stands
        # Each ellipse's direction in its leg's segment frame (the root's on a rigid trunk).
        self.own_direction = np.tile([1.0, 0.0, 0.0], (len(params.footholds), 1))
        # `follow` in one compiled call (kernels/stepping.py), where the kernels are on: a
        # command that changes (a ramp, a turn, a heading held) lays the ellipses anew on
        # every tick, a dozen numpy calls of 5-10 µs each in the walk.
        self._lay = kernel("stepping", "lay_ellipses") if compiled else None

    @property
    def value(self) -> np.ndarray:
        """The command being walked, after rate limiting."""
        return self.limiter.value

    def set(self, target: np.ndarray) -> None:
        """Steer toward `target`, scaled into the feet's limit."""
        if target is self._given:
            return  # the same command as last tick (a schedule hands out the same array)
        self._given = target
        self._steady = False
        body = walking_to_body(np.asarray(target, float), self.heading)
        self.target = clip_to_limit(body, self.params.own_footholds, self.params.max_speed)

    def halt(self) -> None:
        """Stop moving at once, past the rate limit (a drop ahead: control/edge.py); a
        turn being walked goes on. The next `follow` lays the ellipses anew."""
        self.limiter.value = self.limiter.value * np.array([0.0, 0.0, 1.0])
        self._steady = False

    def follow(self, legs: LegState) -> None:
        """Lay each leg's ellipse along its foot's stance velocity, stride from its speed."""
        if self._steady:
            return  # a steady command: the ellipses stand as laid
        if self._lay is not None:
            walked = self._walked
            p = self.params
            command, laid, steady = self._lay(
                self.limiter.value, self.target, self.limiter.step_limit,
                self.target if walked is None else walked, walked is not None,
                p.own_footholds, self.own_direction, legs.direction, legs.stride, p.duty,
                p.period,
            )  # fmt: skip
            self.limiter.value = command  # a new array: the last tick's command holds
            if laid:
                self._walked = command
            else:
                self._steady = steady
            return
        command = self.limiter.update(self.target)
        if self._walked is not None and (command == self._walked).all():
            self._steady = bool((command == self.target).all())
            return
        self._walked = command
        # Each leg's in its own segment's frame (control/segment_legs.py turns those on
        # the segments behind the root into the root's, tick by tick).
        velocity = leg_velocities(command, self.params.own_footholds)
        speed = np.sqrt((velocity * velocity).sum(axis=1))
        moving = speed > 1e-9
        self.own_direction[moving] = velocity[moving] / speed[moving, None]
        legs.direction[moving] = self.own_direction[moving]
        legs.stride = speed * self.params.duty * self.params.period
