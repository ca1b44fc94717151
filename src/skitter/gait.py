"""Gait: a phase clock, a per-leg schedule, and elliptical foot paths relative to the body.

The path of each foot, seen from the body, is an ellipse whose long axis (the stride) lies
along that foot's direction of travel. The lower, flat half is the stance; the upper arc is
the swing from the rear extreme to the front one. Direction and stride are per leg, so a
commanded walking direction or a turn only changes those two arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skitter.geometry import clamp

__all__ = ["GaitClock", "ellipse_point", "smoothstep", "swing_arc", "swing_progress"]


@dataclass
class GaitClock:
    """Cycles elapsed; each leg's phase is (cycles + offset) mod 1."""

    period: float
    duty: float
    offsets: np.ndarray  # (L,) in cycles
    cycles: float = 0.0

    def phases(self, cycles: float | None = None) -> np.ndarray:
        c = self.cycles if cycles is None else cycles
        return np.mod(c + self.offsets, 1.0)


def swing_progress(phases: np.ndarray, duty: float) -> np.ndarray:
    """0 at lift-off, 1 at touch-down; negative during stance."""
    return (phases - duty) / (1.0 - duty)


def smoothstep(u: np.ndarray) -> np.ndarray:
    u = clamp(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def swing_arc(
    u: np.ndarray, stride: np.ndarray, step_height: float, direction: np.ndarray, up: np.ndarray
) -> np.ndarray:
    """Upper half-ellipse (L, 3): -stride/2 at u = 0, +stride/2 at u = 1, step_height at u = 1/2."""
    u = clamp(u, 0.0, 1.0)
    along = -0.5 * np.cos(np.pi * u) * stride
    return along[:, None] * direction + (np.sin(np.pi * u) * step_height)[:, None] * up


def ellipse_point(
    phases: np.ndarray,
    duty: float,
    stride: np.ndarray,
    step_height: float,
    direction: np.ndarray,
    up: np.ndarray,
) -> np.ndarray:
    """Offset (L, 3) of each foot from its nominal foothold at its phase.

    Stance (phase < duty): a straight line from +stride/2 to -stride/2 along `direction`,
    the flat bottom of the ellipse, lying on the support. Swing: the upper half-ellipse from
    -stride/2 back to +stride/2, `step_height` high at its top.
    """
    stance = phases < duty
    flat = ((0.5 - phases / duty) * stride)[:, None] * direction
    arc = swing_arc(swing_progress(phases, duty), stride, step_height, direction, up)
    return np.where(stance[:, None], flat, arc)
