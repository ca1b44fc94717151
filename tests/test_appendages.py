"""Appendages (claws, pedipalps, a tail) and the walking heading: the crab and the scorpion.

Figures are recomputed from the recorded arrays; each scene runs once per module."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from skitter.backend.mjcf import bridge_layout
from skitter.config.load import load_run, parse_overrides
from skitter.errors import ConfigError
from skitter.geometry import quat_to_matrix
from skitter.metrics import compute_metrics, foot_slip
from skitter.simulation import RunResult, Simulation

Run = tuple[RunResult, dict[str, Any], Simulation]


def _run(scene: str, *overrides: str, seconds: float | None = None) -> Run:
    loaded = load_run(scene, overrides=parse_overrides(list(overrides)))
    sim = Simulation(loaded)
    result = sim.execute(seconds if seconds is not None else loaded.scene.seconds)
    return result, compute_metrics(result.arrays, result.info), sim


@pytest.fixture(scope="module")
def crab() -> Run:
    return _run("crab_bridge")


@pytest.fixture(scope="module")
def scorpion() -> Run:
    return _run("scorpion_slope")


def _weight_ratio(arrays: dict[str, np.ndarray], mass: float) -> float:
    walking = arrays["walking"]
    up = arrays["world_up"]
    g = float(np.linalg.norm(-9.81 * up))
    return float((arrays["support_force"][walking] @ up).mean() / (mass * g))


def test_crab_crosses_the_bridge_sideways(crab: Run) -> None:
    """ok, >= 80% of the post gap, weight 0.9-1.1 of m·g, median slip < 2 mm; it walks
    along its left (within 20°) and keeps its heading (within 20°, ending within 10°:
    control.hold_heading)."""
    result, metrics, sim = crab
    a = result.arrays
    assert result.status == "ok", result.reason
    gap = bridge_layout(sim.run.scene.bridge).gap
    travel = a["body_pos"][-1] - a["body_pos"][0]
    assert float(travel @ a["walk_dir"]) >= 0.8 * gap
    assert 0.9 <= _weight_ratio(a, result.info["creature_mass_kg"]) <= 1.1
    assert float(np.median(foot_slip(a))) < 0.002
    R = quat_to_matrix(a["body_quat"])  # (T, 3, 3): columns forward, left, up
    left = R[:, :, 1].mean(axis=0)
    cosine = float(travel @ left) / (np.linalg.norm(travel) * np.linalg.norm(left))
    assert cosine > np.cos(np.radians(20.0))
    heading = np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    assert float(np.abs(heading - heading[0]).max()) < np.radians(20.0)
    assert float(np.abs(heading[-1] - heading[0])) < np.radians(10.0)
    assert metrics["weight_support_ratio"] == pytest.approx(
        _weight_ratio(a, result.info["creature_mass_kg"]), rel=1e-9
    )


def test_crab_without_heading_hold_turns() -> None:
    """Open loop (control.hold_heading=false), walking sideways it turns: the hold is
    what keeps it straight, not the gait (more than 20° over 6 s)."""
    result, _, _ = _run("crab_bridge", "control.hold_heading=false", seconds=6.0)
    R = quat_to_matrix(result.arrays["body_quat"])
    heading = np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    assert float(np.abs(heading[-1] - heading[0])) > np.radians(20.0)


def test_placed_with_its_walking_heading_along_the_start_direction() -> None:
    """A crab (walk_heading_deg 90) is placed facing 90° right of its start direction."""
    loaded = load_run("crab_bridge")
    sim = Simulation(loaded)
    posture = sim.controller.posture
    assert posture is not None
    direction = np.array([*loaded.scene.start.direction, 0.0])
    assert np.allclose(posture.rotation[:, 1], direction, atol=1e-6)
    assert sim.controller.walk_forward is not None
    assert np.allclose(sim.controller.walk_forward, direction, atol=1e-6)


def test_scorpion_climbs_the_slope(scorpion: Run) -> None:
    """ok, up the 45° ramp (> 0.4 m above the ground), weight 0.9-1.1, slip < 2 mm."""
    result, _, _ = scorpion
    a = result.arrays
    assert result.status == "ok", result.reason
    assert a["body_pos"][-1, 2] > 0.4
    assert 0.9 <= _weight_ratio(a, result.info["creature_mass_kg"]) <= 1.1
    assert float(np.median(foot_slip(a))) < 0.002


def test_appendages_weigh_and_hold_their_pose(scorpion: Run) -> None:
    """The appendages' mass is the creature's; their dynamic joints stay within 6° of
    rest + sway while it walks; the tail's sting stands above the body (arched over)."""
    _, _, sim = scorpion
    m = sim.morphology
    b = sim.backend
    assert b.creature_mass == pytest.approx(m.total_mass, rel=1e-9)
    chains = sum(float(a.masses.sum()) for a in m.appendages)
    assert chains > 0.02
    q = b.data.qpos[b.creatures[0].handle.app_qpos]
    target = sim.controller.appendages.angles(b.time)
    assert float(np.abs(q - target).max()) < np.radians(6.0)
    # The record holds the appendages' angles, named, rest + sway at each tick's time.
    a = scorpion[0].arrays
    names = list(a["appendage_joint_names"])
    assert names[:3] == ["L_pedipalp_a0", "L_pedipalp_a1", "L_pedipalp_a2"]
    assert a["appendage_q"].shape == (len(a["t"]), len(names))
    app = sim.controller.appendages
    assert np.allclose(a["appendage_q"][-1], app.angles(float(a["t"][-1])), atol=1e-12)
    tail = b.model.body("tail_seg4").id
    root = b.model.body("creature").id
    up = b.data.xmat[root].reshape(3, 3)[:, 2]
    assert float((b.data.xpos[tail] - b.data.xpos[root]) @ up) > 0.03


def test_kinematic_appendages_follow_the_sway() -> None:
    """The kinematic copy's appendages move with the sway: two moments half a sway period
    apart pose the left chela differently (> 1 mm), and at rest + sway by forward
    kinematics."""
    loaded = load_run("scorpion_slope")
    sim = Simulation(loaded)
    app = sim.controller.appendages
    posture = sim.controller.posture
    assert posture is not None
    spec = sim.morphology.appendages[0]
    tips = []
    for t in (0.0, 0.5 * spec.sway_period):
        app.q = app.angles(t + 0.25 * spec.sway_period)
        app.pose(posture)
        mocap = sim.backend.creatures[0].handle.kin_appendages[spec.n_joints - 1]
        tips.append(sim.backend.data.mocap_pos[mocap].copy())
    assert float(np.linalg.norm(tips[1] - tips[0])) > 0.001


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ("creature.appendages=[{name='x', attach=[0.0, 0.01, 0.0], rest_yaw_deg=0.0, "
         "paired=false, segment_lengths=[0.02], segment_radii=[0.003], segment_masses=[0.001], "
         "joint_axes=[[0, 1, 0]], joint_limits_deg=[[-10, 10]], rest_angles_deg=[0]}]",
         "appendages[0].attach"),
        ("creature.appendages=[{name='x', attach=[0.0, 0.01, 0.0], rest_yaw_deg=0.0, "
         "segment_lengths=[0.02], segment_radii=[0.003], segment_masses=[0.001], "
         "joint_axes=[[0, 1, 0]], joint_limits_deg=[[-10, 10]], rest_angles_deg=[5], "
         "sway_deg=[8]}]",
         "appendages[0].sway_deg[0]"),
        ("creature.appendages=[{name='x', attach=[0.0, 0.01, 0.0], rest_yaw_deg=0.0, "
         "segment_lengths=[0.02, 0.02], segment_radii=[0.003], segment_masses=[0.001], "
         "joint_axes=[[0, 1, 0]], joint_limits_deg=[[-10, 10]], rest_angles_deg=[0]}]",
         "appendages[0].segment_radii"),
        ("creature.appendages=[{name='1', attach=[0.0, 0.0, 0.0], rest_yaw_deg=0.0, "
         "paired=false, segment_lengths=[0.02], segment_radii=[0.003], segment_masses=[0.001], "
         "joint_axes=[[0, 1, 0]], joint_limits_deg=[[-10, 10]], rest_angles_deg=[0]}, "
         "{name='1', attach=[0.0, 0.0, 0.0], rest_yaw_deg=0.0, paired=false, "
         "segment_lengths=[0.02], segment_radii=[0.003], segment_masses=[0.001], "
         "joint_axes=[[0, 1, 0]], joint_limits_deg=[[-10, 10]], rest_angles_deg=[0]}]",
         "appendages[0].name"),
    ],
)  # fmt: skip
def test_bad_appendages_are_refused(override: str, field: str) -> None:
    with pytest.raises(ConfigError) as err:
        load_run("flat", overrides=parse_overrides([override]))
    assert err.value.field == field, str(err.value)


@pytest.mark.parametrize("scene", ["ceiling", "wall"])
def test_heading_hold_turns_at_the_commanded_rate_on_any_plane(scene: str) -> None:
    """On a ceiling and a wall, holding the heading of a commanded 0.1 rad/s turn ends
    within 6° of 0.1 rad/s × the walking time, measured in the walking plane (the hold
    measures there too; the stand before walking adds nothing)."""
    from skitter.metrics import body_yaw

    result, _, _ = _run(scene, "control.hold_heading=true", "command.yaw_rate=0.1", seconds=4.0)
    assert result.status == "ok", result.reason
    a = result.arrays
    yaw = body_yaw(a)
    walked = float(a["walking"].sum()) * float(a["control_dt"])
    assert abs(float(yaw[-1] - yaw[0]) - 0.1 * walked) < np.radians(6.0)


def test_a_sideways_walkers_command_and_footprint_are_checked_along_its_heading() -> None:
    """The crab's commands are given along its walking heading and checked as walked: a
    lateral -0.07 m/s with a 0.9 rad/s turn needs 0.19 m/s of its feet (over its 0.16 m/s
    limit: refused), forward -0.07 with the same turn 0.16 (accepted). On the bridge its
    footprint across the boards is its front-to-back length: it fits up to scale 2.58."""
    too_fast = ["command.forward=0.0", "command.lateral=-0.07", "command.yaw_rate=0.9"]
    with pytest.raises(ConfigError) as err:
        load_run("flat", "crab", overrides=parse_overrides(too_fast))
    assert err.value.field == "command"
    assert "lateral -0.07" in err.value.reason and "0.193" in err.value.reason
    fine = ["command.forward=-0.07", "command.yaw_rate=0.9"]
    load_run("flat", "crab", overrides=parse_overrides(fine))
    load_run("crab_bridge", overrides=parse_overrides(["creature.scale=2.5"]))
    with pytest.raises(ConfigError) as err:
        load_run("crab_bridge", overrides=parse_overrides(["creature.scale=2.6"]))
    assert err.value.field == "scale" and "largest scale that fits is 2.58" in err.value.reason
