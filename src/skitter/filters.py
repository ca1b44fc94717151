"""Discrete-time filters and feedback laws used by the controller, vectorised."""

from __future__ import annotations

import numpy as np

from skitter.geometry import clamp

__all__ = ["PID"]


class PID:
    """u = kp e + ki ∫e dt + kd ė, elementwise, with the integral clamped to ±limit.

    The caller passes the error rate (often a velocity difference it already has), so no
    noisy finite difference is taken here.
    """

    def __init__(
        self,
        kp: np.ndarray | float,
        ki: np.ndarray | float,
        kd: np.ndarray | float,
        integral_limit: float,
        shape: tuple[int, ...],
    ) -> None:
        self.kp = np.broadcast_to(np.asarray(kp, dtype=float), shape)
        self.ki = np.broadcast_to(np.asarray(ki, dtype=float), shape)
        self.kd = np.broadcast_to(np.asarray(kd, dtype=float), shape)
        self.limit = integral_limit
        self.integral = np.zeros(shape)

    def reset(self) -> None:
        self.integral[...] = 0.0

    def update(self, error: np.ndarray, error_rate: np.ndarray | float, dt: float) -> np.ndarray:
        self.integral = clamp(self.integral + error * dt, -self.limit, self.limit)
        return self.kp * error + self.ki * self.integral + self.kd * error_rate
