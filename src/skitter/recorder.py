"""Preallocated per-tick recording of a run; trimmed to what was recorded when it ends."""

from __future__ import annotations

import numpy as np

from skitter.backend.interface import DynamicState
from skitter.controller import Tick

__all__ = ["Recorder"]


class Recorder:
    def __init__(self, ticks: int, legs: int, supports: int) -> None:
        self.n = 0
        self.t = np.zeros(ticks)
        self.body_pos = np.zeros((ticks, 3))
        self.body_quat = np.zeros((ticks, 4))
        self.kin_body_pos = np.zeros((ticks, 3))
        self.foot_pos = np.zeros((ticks, legs, 3))
        self.kin_foot_pos = np.zeros((ticks, legs, 3))
        self.foot_attached = np.zeros((ticks, legs), dtype=bool)
        self.anchor_pos = np.zeros((ticks, legs, 3))
        self.support_pos = np.zeros((ticks, supports, 3))
        self.momentum = np.zeros((ticks + 1, 3))
        self.root_force = np.zeros((ticks, 3))
        self.grip_torque = np.zeros((ticks, 3))
        self.walking = np.zeros(ticks, dtype=bool)
        self.command = np.zeros((ticks, 3))
        self.kin_forward = np.zeros((ticks, 3))

    def add(self, state: DynamicState, tick: Tick, momentum: np.ndarray, walking: bool) -> None:
        i = self.n
        self.t[i] = state.time
        self.body_pos[i] = state.root_pos
        self.body_quat[i] = state.root_quat
        self.kin_body_pos[i] = tick.kin_root_pos
        self.foot_pos[i] = state.foot_pos
        self.kin_foot_pos[i] = tick.kin_feet
        self.foot_attached[i] = tick.planted
        self.anchor_pos[i] = tick.anchors
        self.support_pos[i] = state.support_pos
        self.momentum[i] = momentum
        self.root_force[i] = tick.root_force
        self.grip_torque[i] = tick.grip_torque
        self.walking[i] = walking
        self.command[i] = tick.command
        self.kin_forward[i] = tick.kin_root_rot[:, 0]
        self.n += 1

    def arrays(
        self, final_momentum: np.ndarray, mass: float, gravity: np.ndarray, dt: float
    ) -> dict[str, np.ndarray]:
        """The recorded arrays. `support_force` is what the supports delivered over each
        control period: by Newton, the creature's momentum change minus gravity and the body
        force, which are the only other external forces on it. Sampling the contact and
        constraint forces once per tick instead would be biased, since they swing within a
        period after each new set of joint targets."""
        n = self.n
        names = [
            "t",
            "body_pos",
            "body_quat",
            "kin_body_pos",
            "foot_pos",
            "kin_foot_pos",
            "foot_attached",
            "anchor_pos",
            "support_pos",
            "root_force",
            "grip_torque",
            "walking",
            "command",
            "kin_forward",
        ]
        out = {k: getattr(self, k)[:n].copy() for k in names}
        momentum = self.momentum[: n + 1].copy()
        momentum[n] = final_momentum
        out["support_force"] = np.diff(momentum, axis=0) / dt - mass * gravity - out["root_force"]
        return out
