"""Walking in any direction: turning in place, backward, sideways, paths, start and stop."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from skitter.config.load import load_run, parse_overrides
from skitter.metrics import body_yaw, compute_metrics, smoothed_velocity
from skitter.simulation import Simulation
from skitter.steering import PurePursuit, leg_velocities


def _run(scene: str, seconds: float | None = None, *overrides: str) -> tuple[Any, dict, Simulation]:
    sim = Simulation(load_run(scene, overrides=parse_overrides(list(overrides))))
    result = sim.execute(seconds if seconds is not None else sim.run.scene.seconds)
    return result, compute_metrics(result.arrays, {**result.info}), sim


def _settled(arrays: dict[str, np.ndarray], after: float) -> np.ndarray:
    return arrays["t"] >= after


@pytest.mark.parametrize("scene", ["flat", "bridge"])
def test_turn_in_place(scene: str) -> None:
    """Yaw rate within 20% of the command, a full turn within 1.3 × 2π/ω, drift < ½ body."""
    rate = 0.5
    result, metrics, _ = _run(scene, 15.0, "command.forward=0", f"command.yaw_rate={rate}")
    a = result.arrays
    assert result.status == "ok", result.reason
    yaw = body_yaw(a)
    steady = _settled(a, 2.0)
    achieved = np.polyfit(a["t"][steady], yaw[steady], 1)[0]
    assert abs(achieved - rate) < 0.2 * rate
    full = np.nonzero(yaw - yaw[0] >= 2 * np.pi)[0]
    assert len(full) and a["t"][full[0]] < 1.3 * 2 * np.pi / rate
    drift = np.linalg.norm(a["body_pos"][:, :2] - a["body_pos"][0, :2], axis=1).max()
    assert drift < 0.5 * metrics["body_length_m"]


@pytest.mark.parametrize(
    ("command", "expected"),
    [
        (("command.forward=-0.1",), np.array([-0.1, 0.0])),
        (("command.forward=0", "command.lateral=0.1"), np.array([0.0, 0.1])),
        (("command.forward=0", "command.lateral=-0.12"), np.array([0.0, -0.12])),
    ],
)
def test_backward_and_sideways(command: tuple[str, ...], expected: np.ndarray) -> None:
    """Displacement direction within 15° of the command, speed within 25% of it."""
    result, metrics, _ = _run("flat", 6.0, *command)
    a = result.arrays
    steady = _settled(a, 1.5)
    velocity = np.polyfit(a["t"][steady], a["body_pos"][steady, :2], 1)[0]
    angle = np.degrees(
        np.arccos(velocity @ expected / np.linalg.norm(velocity) / np.linalg.norm(expected))
    )
    assert angle < 15.0
    assert abs(np.linalg.norm(velocity) - np.linalg.norm(expected)) < 0.25 * np.linalg.norm(
        expected
    )
    # The reported achieved speeds say the same, in the body frame.
    cva = metrics["commanded_vs_achieved"]
    assert abs(cva["forward_mps"]["achieved"] - expected[0]) < 0.03
    assert abs(cva["lateral_mps"]["achieved"] - expected[1]) < 0.03


def test_square_is_followed_and_arrives() -> None:
    """Mean cross-track error under half a body length, and status 'arrived'."""
    result, metrics, _ = _run("square")
    assert result.status == "arrived"
    path = metrics["path"]
    assert path["arrived"] and path["time_to_arrive_s"] < 40.0
    assert path["cross_track_mean_m"] < 0.5 * metrics["body_length_m"]
    # The reported error agrees with the trajectory: the distance to the path in the
    # plane of the body's up, here within a millimetre of the horizontal distance.
    a = result.arrays
    from skitter.geometry import quat_up
    from skitter.steering import polyline_distance

    ups = quat_up(a["body_quat"])
    pairs = zip(a["body_pos"], ups, strict=True)
    errors = [polyline_distance(p, a["path"], up=u)[0] for p, u in pairs]
    assert abs(np.mean(errors) - path["cross_track_mean_m"]) < 1e-12
    flat = [polyline_distance(p, a["path"])[0] for p in a["body_pos"]]
    assert abs(np.mean(flat) - path["cross_track_mean_m"]) < 1e-3


def test_a_path_up_a_wall_is_followed_in_the_walls_plane() -> None:
    """Waypoints on the wall's face (x = 0.5): up it, then across it. Pursuit steers in the
    plane of the face (the horizontal x-y of a level walk says nothing on a wall), so the
    spider arrives, close to its path, at the last waypoint; the horizontal pursuit it
    replaced walked on up past it."""
    goal = "goal={waypoints=[[0.5, 0.0, 0.6], [0.5, 0.3, 0.8]], lookahead=0.15}"
    result, metrics, sim = _run("wall", 20.0, goal)
    assert result.status == "arrived", result.reason
    path = metrics["path"]
    assert path["time_to_arrive_s"] < 10.0
    assert path["cross_track_mean_m"] < 0.02 and path["cross_track_max_m"] < 0.05
    a = result.arrays
    end = a["body_pos"][-1]
    # On the wall still (up along -x, the body off the face by about its height), within
    # the arrival radius of the last waypoint in the face's plane.
    from skitter.geometry import quat_up

    assert quat_up(a["body_quat"][-1]) @ np.array([-1.0, 0.0, 0.0]) > 0.95
    assert np.hypot(end[1] - 0.3, end[2] - 0.8) < sim.run.scene.goal.arrive_radius + 0.005
    # It turned across the face: its forward ends toward +y, from +z at the start.
    assert a["kin_forward"][0] @ np.array([0.0, 0.0, 1.0]) > 0.95
    assert a["kin_forward"][-1] @ np.array([0.0, 1.0, 0.0]) > 0.5


def test_pursuit_steers_in_the_plane_of_its_up() -> None:
    """On a wall (up -x, facing +z) a goal at +y is on the left: a positive (counter-
    clockwise about up) yaw; reached when near in the face's plane, not from a face a
    plate's thickness behind it."""
    from skitter.config.scene import Goal

    goal = Goal(waypoints=((0.5, 0.0, 1.0), (0.5, 0.5, 1.0)), lookahead=0.2)
    up = np.array([-1.0, 0.0, 0.0])
    pp = PurePursuit(goal, np.array([0.45, 0.0, 0.0]), 0.2, 1.0, stand_off=0.05)
    ahead = pp.update(np.array([0.45, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), up)
    assert ahead[0] > 0.1 and abs(ahead[2]) < 1e-9
    left = pp.update(np.array([0.45, 0.0, 0.95]), np.array([0.0, 0.0, 1.0]), up)
    assert left[2] > 0.0
    behind = pp.update(np.array([0.7, 0.5, 1.0]), np.array([0.0, 1.0, 0.0]), -up)
    assert not pp.state.arrived and behind[0] >= 0.0  # 0.2 m behind the face: not there
    pp.update(np.array([0.45, 0.49, 1.0]), np.array([0.0, 1.0, 0.0]), up)
    assert pp.state.arrived


def test_start_and_stop_keep_the_feet_planted() -> None:
    """Through 0 → full speed → 0 → backward → 0, median slip stays under 2 mm, and the
    body never jumps (no sample-to-sample speed above 2.5 × the top speed)."""
    schedule = (
        "command.schedule=[{t=0.5, forward=0.2}, {t=2.5, forward=0.0}, "
        "{t=3.5, forward=-0.15, lateral=0.05}, {t=5.0, forward=0.0, lateral=0.0}]"
    )
    result, metrics, sim = _run("flat", 6.5, "command.forward=0", schedule)
    assert result.status == "ok"
    assert metrics["foot_slip_m"]["median"] < 0.002
    a = result.arrays
    step = np.linalg.norm(np.diff(a["body_pos"], axis=0), axis=1) / np.diff(a["t"])
    assert step.max() < 2.5 * sim.controller.max_speed
    # It really stopped at the end: the last second barely moves.
    last = a["t"] > 5.8
    assert np.ptp(a["body_pos"][last, 0]) < 0.01


def test_commands_ramp_smoothly() -> None:
    """The walked command changes by at most max_accel × dt per tick."""
    result, _, sim = _run("flat", 2.0, "command.forward=0.2")
    cmd = result.arrays["command"]
    limit = sim.run.scene.command.max_accel * sim.control_dt
    assert np.abs(np.diff(cmd[:, 0])).max() <= limit + 1e-12


def test_leg_velocities_are_rigid_body_motion() -> None:
    holds = np.array([[0.1, 0.1, 0], [-0.1, -0.1, 0]])
    v = leg_velocities(np.array([0.1, 0.0, 1.0]), holds)
    assert np.allclose(v, [[0.0, 0.1, 0], [0.2, -0.1, 0]])


def test_pure_pursuit_points_at_the_path() -> None:
    from skitter.config.scene import Goal

    goal = Goal(waypoints=((1.0, 0.0, 0.0), (1.0, 1.0, 0.0)), lookahead=0.2)
    pp = PurePursuit(goal, np.zeros(3), 0.2, 1.0)
    ahead = pp.update(np.zeros(3), np.array([1.0, 0, 0]))
    assert ahead[0] > 0.1 and abs(ahead[2]) < 1e-9
    left = pp.update(np.array([0.9, 0.0, 0.0]), np.array([1.0, 0, 0]))
    assert left[2] > 0  # turns left toward the second leg of the path
    assert not pp.state.arrived
    pp.update(np.array([1.0, 0.99, 0.0]), np.array([0, 1.0, 0]))
    assert pp.state.arrived


def test_smoothed_velocity_of_a_straight_line() -> None:
    t = np.arange(100) * 0.01
    arrays = {
        "t": t,
        "body_pos": np.stack([0.1 * t, 0 * t, 0 * t], 1),
        "body_quat": np.tile([1.0, 0, 0, 0], (100, 1)),
    }
    v, w = smoothed_velocity(arrays, 10)
    assert np.allclose(v, [0.1, 0.0]) and np.allclose(w, 0.0)


def test_heading_hold_counts_only_the_walking_time_and_turns_toward_the_heading() -> None:
    """The held heading integrates the commanded yaw rate only while walking, and the
    correction turns the body toward it, counter-clockwise about the plane's up, also in
    an upside-down plane (a ceiling: up = -z)."""
    from skitter.steering import HeadingHold

    floor = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    hold = HeadingHold(floor, np.array([1.0, 0.0, 0.0]), 2.0, 1.0, 0.01)
    for _ in range(50):  # standing half a second with a yaw command
        out = hold.update(np.array([0.0, 0.0, 0.2]), np.array([1.0, 0.0, 0.0]), False)
    assert hold.desired == 0.0 and out[2] == pytest.approx(0.2)
    out = hold.update(np.array([0.0, 0.0, 0.2]), np.array([1.0, 0.0, 0.0]), True)
    assert hold.desired == pytest.approx(0.002) and out[2] > 0.2
    # Under a ceiling the walking plane's left is -y (up -z): a body turned toward +y has
    # turned clockwise about its up, so the correction is counter-clockwise (positive).
    ceiling = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    hold = HeadingHold(ceiling, np.array([1.0, 0.0, 0.0]), 2.0, 1.0, 0.01)
    turned = np.array([np.cos(0.1), np.sin(0.1), 0.0])
    assert hold.update(np.zeros(3), turned, True)[2] == pytest.approx(0.2, rel=1e-6)


@pytest.mark.parametrize("scene", ["square", "bridge_turn", "centipede_curve"])
def test_compiled_ellipses_equal_numpys_on_every_tick(scene: str) -> None:
    """`WalkCommand.follow` by kernels/stepping.py `lay_ellipses` against its numpy steps,
    from the same state on every tick of a walk whose command ramps and turns (a path, a
    heading held, a schedule): the command walked, the ellipses' directions and strides,
    to the bit."""
    sim = Simulation(load_run(scene))
    c = sim.walkers[0].controller
    walk = c.walk
    assert walk._lay is not None
    follow, lay = walk.follow, walk._lay
    laid: list[bool] = []

    def state(legs: Any) -> list[Any]:
        walked = None if walk._walked is None else walk._walked.copy()
        return [walk.limiter.value.copy(), walked, walk._steady, walk.own_direction.copy(),
                legs.direction.copy(), legs.stride.copy()]  # fmt: skip

    def restore(legs: Any, saved: list[Any]) -> None:
        walk.limiter.value, walk._walked, walk._steady = saved[0].copy(), saved[1], saved[2]
        walk.own_direction[...], legs.direction[...], legs.stride[...] = saved[3:]

    def both(legs: Any) -> None:
        before = state(legs)
        follow(legs)
        got = state(legs)
        restore(legs, before)
        walk._lay = None
        try:
            follow(legs)
        finally:
            walk._lay = lay
        want = state(legs)
        for a, b in zip(got, want, strict=True):
            assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, (a, b)
        laid.append(got[1] is not None and not np.array_equal(got[1], before[1]))

    walk.follow = both  # type: ignore[method-assign]
    assert sim.execute(4.0).status in ("ok", "arrived")
    assert sum(laid) >= 20, sum(laid)  # ticks whose ellipses were laid anew
