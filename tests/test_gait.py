"""Elliptical foot paths and the phase schedule."""

from __future__ import annotations

import numpy as np

from skitter.gait import GaitClock, ellipse_point, swing_arc

UP = np.array([0.0, 0.0, 1.0])


def _path(phases: np.ndarray) -> np.ndarray:
    n = len(phases)
    return ellipse_point(phases, 0.5, np.full(n, 0.05), 0.02, np.tile([1.0, 0, 0], (n, 1)), UP)


def test_stance_lies_on_the_support() -> None:
    phases = np.linspace(0, 0.5, 50, endpoint=False)
    p = _path(phases)
    assert np.allclose(p[:, 2], 0.0)
    assert np.isclose(p[0, 0], 0.025) and p[-1, 0] > -0.025
    assert (np.diff(p[:, 0]) < 0).all()  # the foot moves back under the body


def test_swing_lies_above_the_support_and_closes_the_ellipse() -> None:
    phases = np.linspace(0.5, 1.0, 52)[1:-1]
    p = _path(phases)
    assert (p[:, 2] > 0).all()
    assert np.isclose(p[:, 2].max(), 0.02, atol=1e-4)
    assert (np.diff(p[:, 0]) > 0).all()
    ends = swing_arc(np.array([0.0, 1.0]), np.full(2, 0.05), 0.02, np.tile([1.0, 0, 0], (2, 1)), UP)
    assert np.allclose(ends, [[-0.025, 0, 0], [0.025, 0, 0]], atol=1e-12)


def test_paths_follow_a_per_leg_direction() -> None:
    """A commanded direction only changes the direction array: the path turns with it."""
    d = np.array([[0.0, 1.0, 0.0], [np.sqrt(0.5), np.sqrt(0.5), 0.0]])
    p = ellipse_point(np.array([0.0, 0.0]), 0.5, np.full(2, 0.04), 0.02, d, UP)
    assert np.allclose(p, 0.02 * d)


def test_alternating_tetrapod_phases() -> None:
    offsets = np.array([0.0, 0.5, 0.0, 0.5, 0.5, 0.0, 0.5, 0.0])
    clock = GaitClock(0.5, 0.5, offsets)
    in_stance = []
    for c in np.linspace(0, 3, 301, endpoint=False):
        in_stance.append(clock.phases(c) < 0.5)
    s = np.array(in_stance)
    assert np.isclose(s.mean(), 0.5, atol=0.01)
    assert (s[:, [0, 2, 5, 7]] == s[:, [0]]).all()  # L1 L3 R2 R4 together
    assert (s[:, 0] != s[:, 1]).all()
