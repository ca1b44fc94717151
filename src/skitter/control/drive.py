"""The dynamic model follows the kinematic one: joint targets, the body force, the grip.

The gains come at the creature's scale (morphology.py); the body force's and the grip's
are multiplied here by the engine's mass of the creature.
"""

from __future__ import annotations

import math

import numpy as np

from skitter.backend.interface import Backend, DynamicState
from skitter.filters import PID
from skitter.geometry import cross
from skitter.kernels import kernel
from skitter.morphology import BodyGains, GripGains, JointGains
from skitter.posture import Posture

__all__ = ["BodyFollow", "Grip", "JointDrive"]

_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False
_NO_BODIES = np.zeros(0, dtype=int)


class JointDrive:
    """Each dynamic joint is driven toward its kinematic angle; the engine's actuators are
    the P and D terms, the integral is added here to the target."""

    def __init__(self, gains: JointGains, n_legs: int, n_joints: int) -> None:
        self.i_ratio = np.tile(np.asarray(gains.i_ratio, float), (n_legs, 1))  # (L, J)
        self.integral = PID(0.0, 1.0, 0.0, gains.integral_limit, (n_legs, n_joints))

    def drive(
        self,
        backend: Backend,
        q: np.ndarray,
        state: DynamicState,
        dt: float,
        compiled: bool = True,
    ) -> None:
        """Set the joint targets toward the kinematic angles `q` (by kernels/drive.py, or
        in numpy)."""
        if compiled:
            pid = self.integral
            targets = kernel("drive", "joint_targets")(
                q, state.joint_q, pid.integral, self.i_ratio, pid.limit, dt
            )
            backend.set_joint_targets(targets)
            return
        integral = self.integral.update(q - state.joint_q, 0.0, dt)
        backend.set_joint_targets(q + self.i_ratio * integral)


class BodyFollow:
    """A PID force pulling the dynamic root after the kinematic root."""

    def __init__(
        self,
        gains: BodyGains,
        mass: float,
        gravity: float,
        world_up: np.ndarray,
        vertical: bool,
    ) -> None:
        self.pid = PID(*gains.for_mass(mass), gains.integral_limit, (3,))
        self.gains = np.array(gains.for_mass(mass))  # kp, ki, kd: the compiled kernel's
        self.world_up = world_up
        self.vertical = vertical  # the ablation: a full 3-D position controller
        self.weight_feedforward = mass * gravity * world_up
        self.prev_kin_pos = np.zeros(3)

    def reset(self, kin_pos: np.ndarray) -> None:
        self.prev_kin_pos = kin_pos.copy()

    def force(
        self,
        backend: Backend,
        kin_pos: np.ndarray,
        state: DynamicState,
        dt: float,
        compiled: bool = True,
    ) -> np.ndarray:
        """Apply and return the force (3,) on the dynamic root toward `kin_pos` (by
        kernels/drive.py, or in numpy)."""
        if compiled:
            force: np.ndarray = kernel("drive", "body_force")(
                kin_pos, self.prev_kin_pos, state.root_pos, state.root_vel, self.pid.integral,
                self.gains, self.pid.limit, self.world_up, self.vertical,
                self.weight_feedforward, dt,
            )  # fmt: skip
            self.prev_kin_pos = kin_pos.copy()
            backend.apply_root_force(force)
            return force
        pos = kin_pos
        error = pos - state.root_pos
        rate = (pos - self.prev_kin_pos) / dt - state.root_vel
        self.prev_kin_pos = pos.copy()
        if self.vertical:
            # The ablation: a full 3-D position controller, which must carry the weight to
            # hold the body at the kinematic height. The support then feels little of it.
            force = self.pid.update(error, rate, dt) + self.weight_feedforward
        else:
            # Horizontal only (normal to gravity), as in the paper, so the supports carry
            # all the weight. On a wall or ceiling too: there the feet's constraints hold it.
            # (A plane normal to the body's up instead let a tilted body lean part of its
            # weight on this force: 8% on the 45° slope, 16% on the wall, up to 45% in grass.)
            up = self.world_up
            error = error - error.dot(up) * up
            rate = rate - rate.dot(up) * up
            self.pid.integral -= self.pid.integral.dot(up) * up
            force = self.pid.update(error, rate, dt)
        backend.apply_root_force(force)
        return force


class Grip:
    """On a line of footholds (a thread), a PD torque tipping the dynamic up onto the
    kinematic up (yaw is left to the legs), scaled by how nearly the stance is a line.

    Its reaction goes to the supports the planted feet hold, so the creature and its
    supports together gain no angular momentum from it, and no force: the weight still
    rests on the supports as before. On a footprint it is zero, as in the paper.
    """

    def __init__(
        self,
        gains: GripGains,
        mass: float,
        gravity: float,
        body_height: float,
        world_up: np.ndarray,
        compiled: bool = True,
    ) -> None:
        tipping = mass * gravity * body_height  # N·m: the weight's lever about the feet
        self.gains = gains.for_tipping(tipping)
        # kernels/drive.py `grip_torque`, resolved once (None: the numpy below).
        self.compiled = kernel("drive", "grip_torque") if compiled else None
        self.prev_kin_up = world_up
        self.gripping = False  # a grip torque is applied

    def reset(self, kin_up: np.ndarray) -> None:
        self.prev_kin_up = kin_up

    def torque(
        self,
        backend: Backend,
        posture: Posture,
        line_weight: float,
        state: DynamicState,
        held: np.ndarray,
        dt: float,
    ) -> np.ndarray:
        """Apply and return the torque (3,) on the root; `held` are the bodies the planted
        feet hold (empty: nothing to grip)."""
        up, before = posture.up, self.prev_kin_up
        self.prev_kin_up = up
        if line_weight <= 0.0 or not len(held):
            if self.gripping:
                backend.apply_grip_torque(_ZERO3, _NO_BODIES)
                self.gripping = False
            return _ZERO3
        kp, kd = self.gains
        if self.compiled is not None:
            torque: np.ndarray = self.compiled(
                state.root_up, up, before, state.root_frame, state.root_spin, dt, kp, kd,
                line_weight,
            )  # fmt: skip
        else:
            dyn_up = state.root_up
            axis = cross(dyn_up, up)
            sin = math.sqrt(float(axis @ axis))
            tilt = axis * (math.atan2(sin, float(dyn_up @ up)) / max(sin, 1e-12))
            spin = state.root_angvel - cross(before, up) / dt  # relative to the kinematic up
            spin = spin - float(spin @ dyn_up) * dyn_up
            torque = line_weight * (kp * tilt - kd * spin)
        backend.apply_grip_torque(torque, held)
        self.gripping = True
        return torque

    @staticmethod
    def off() -> np.ndarray:
        """The torque with `control.grip` off."""
        return _ZERO3
