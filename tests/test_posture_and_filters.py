"""Posture from synthetic foot layouts, and the EMA / PID step responses."""

from __future__ import annotations

import numpy as np

from skitter.filters import PID
from skitter.geometry import axis_angle_matrices
from skitter.posture import FootLayout, Posture, PostureFilter, posture_from_feet

SIDE = np.array([1, 1, 1, 1, -1, -1, -1, -1.0])
PAIR = np.array([0, 1, 2, 3, 0, 1, 2, 3])
LAYOUT = FootLayout(SIDE, PAIR)
# A spider-like footprint in the body frame: x forward, y left.
FEET = np.array(
    [
        [0.14, 0.10, 0],
        [0.05, 0.15, 0],
        [-0.05, 0.14, 0],
        [-0.15, 0.10, 0],
        [0.14, -0.10, 0],
        [0.05, -0.15, 0],
        [-0.05, -0.14, 0],
        [-0.15, -0.10, 0],
    ]
)


def _check(feet: np.ndarray, forward: np.ndarray, up: np.ndarray, height: float = 0.05) -> None:
    p = posture_from_feet(feet, LAYOUT, height, np.array([1.0, 0, 0]))
    assert np.allclose(p.up, up, atol=1e-9)
    assert np.allclose(p.forward, forward, atol=1e-9)
    assert np.allclose(p.position, feet.mean(axis=0) + height * up, atol=1e-12)
    assert np.allclose(p.rotation @ p.rotation.T, np.eye(3), atol=1e-12)


def test_flat_ground() -> None:
    _check(FEET, np.array([1.0, 0, 0]), np.array([0, 0, 1.0]))


def test_flat_ground_turned_and_shifted() -> None:
    R = axis_angle_matrices(np.array([0, 0, 1.0]), np.array(0.7))
    feet = FEET @ R.T + [2.0, -1.0, 0.3]
    _check(feet, R[:, 0], np.array([0, 0, 1.0]))


def test_tilted_plane() -> None:
    """On a plane pitched 30° nose-up, up tilts back by 30° and forward climbs."""
    R = axis_angle_matrices(np.array([0, 1.0, 0]), np.array(-np.radians(30)))
    _check(FEET @ R.T, R[:, 0], R[:, 2])
    assert R[2, 0] > 0.49  # forward climbs


def test_vertical_wall() -> None:
    """Feet on the wall x = 0, head up: up points out of the wall (+x), forward is +z."""
    R = np.array([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]]).T  # columns: fwd=+z, left=+y, up=+x
    R = np.stack([[0, 0, 1.0], [0, 1.0, 0], [1.0, 0, 0]], axis=1)
    R[:, 1] = np.cross(R[:, 2], R[:, 0])
    feet = FEET @ R.T
    assert np.allclose(feet[:, 0], 0.0)
    _check(feet, np.array([0, 0, 1.0]), np.array([1.0, 0, 0]))


def test_upside_down_on_a_ceiling() -> None:
    R = np.diag([1.0, -1.0, -1.0])
    _check(FEET @ R.T + [0, 0, 2.0], np.array([1.0, 0, 0]), np.array([0, 0, -1.0]))


def test_posture_filter_smooths_a_jump() -> None:
    f = PostureFilter(0.25)
    f.reset(Posture(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 0, 1.0])))
    jump = Posture(np.array([0.0, 0, 0.1]), np.array([0, 1.0, 0]), np.array([0, 0, 1.0]))
    first = f.update(jump)
    assert np.isclose(first.position[2], 0.025)
    for _ in range(60):
        last = f.update(jump)
    assert np.allclose(last.position, jump.position, atol=1e-6)
    assert np.allclose(last.forward, jump.forward, atol=1e-6)
    assert abs(first.forward @ first.up) < 1e-12


def test_posture_filter_step_response() -> None:
    """Position y_n = 1 - (1 - a)^n for a unit step, and it never overshoots."""
    f = PostureFilter(0.2)
    still = (np.array([1.0, 0, 0]), np.array([0, 0, 1.0]))
    f.reset(Posture(np.zeros(3), *still))
    ys = [float(f.update(Posture(np.ones(3), *still)).position[0]) for _ in range(30)]
    expected = 1 - 0.8 ** np.arange(1, 31)
    assert np.allclose(ys, expected, atol=1e-12)
    assert max(ys) <= 1.0


def test_pid_step_response_on_a_mass() -> None:
    """PID on a unit mass reaches a unit step within 2% by 3 s with < 25% overshoot, and
    the integral removes a constant disturbance's steady error."""
    pid = PID(40.0, 20.0, 9.0, integral_limit=10.0, shape=(1,))
    x, v, dt = np.zeros(1), np.zeros(1), 0.001
    xs = []
    for _ in range(6000):
        u = pid.update(1.0 - x, -v, dt) - 5.0  # a constant push of -5 N
        v = v + u * dt
        x = x + v * dt
        xs.append(x[0])
    xs = np.array(xs)
    assert xs.max() < 1.25
    assert abs(xs[-1] - 1.0) < 0.02
    assert abs(xs[3000:] - 1.0).max() < 0.05


def test_pid_integral_is_clamped() -> None:
    pid = PID(0.0, 1.0, 0.0, integral_limit=0.5, shape=(2,))
    for _ in range(100):
        out = pid.update(np.array([1.0, -1.0]), np.zeros(2), 0.1)
    assert np.allclose(out, [0.5, -0.5])


def _on_a_sagging_line(tilt_up: np.ndarray) -> Posture:
    """Feet in pairs on a thread that sags in its vertical plane (y = 0), L and R feet 2 mm
    apart, with `tilt_up` as the up to keep."""
    x = FEET[:, 0]
    feet = np.stack([x, 0.002 * SIDE, 0.3 * x * x], axis=1)
    return posture_from_feet(feet, LAYOUT, 0.05, np.array([1.0, 0, 0]), tilt_up, None)


def test_on_a_line_the_kept_up_holds_its_roll() -> None:
    """A sagging line's triangles all lie in its vertical plane, so their normals point
    sideways; the kept up must win instead, turned only to stay normal to the line."""
    p = _on_a_sagging_line(np.array([0, 0, 1.0]))
    assert p.line_weight == 1.0
    assert abs(p.up[1]) < 1e-9  # no roll toward the plane's normal (the y axis)
    assert p.up[2] > 0.99
    assert abs(p.up @ p.forward) < 1e-9
    hanging = _on_a_sagging_line(np.array([0, 0, -1.0]))  # beneath the thread
    assert hanging.up[2] < -0.99


def test_a_footprint_is_not_a_line() -> None:
    """A spider's ordinary footprint keeps the feet's own up whatever up is offered."""
    p = posture_from_feet(FEET, LAYOUT, 0.05, np.array([1.0, 0, 0]), np.array([0, 0.6, 0.8]))
    assert p.line_weight == 0.0
    assert np.allclose(p.up, [0, 0, 1.0], atol=1e-9)


def test_only_standing_feet_decide_the_up() -> None:
    """A swinging foot raised high does not tip the body: up comes from the feet down."""
    feet = FEET.copy()
    standing = np.array([1, 0, 1, 0, 0, 1, 0, 1], dtype=bool)
    feet[~standing, 2] = [0.03, 0.06, 0.02, 0.05]
    p = posture_from_feet(
        feet, LAYOUT, 0.05, np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), standing
    )
    assert np.allclose(p.up, [0, 0, 1.0], atol=1e-9)
