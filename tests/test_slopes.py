"""The steepest ramp the spider climbs from flat ground: 85°. The concave edge at its foot
is crossed as on the 45° and 60° ones (`slope`, `slope60`); at 90° it is not (the foothold
search takes only faces turned toward the body's up, and a vertical face is not). Measured
from the run's arrays."""

from __future__ import annotations

import math

import numpy as np

from skitter.config.load import load_run, parse_overrides
from skitter.metrics import compute_metrics
from skitter.simulation import Simulation

STEEPEST_DEG = 85.0


def _ramp(deg: float) -> list[str]:
    """The slope60 scene's plate turned to `deg`, its top face still meeting the ground at
    x = 0.3 (centre: 0.6 m up the face, half its 4 cm thickness below it)."""
    a = math.radians(deg)
    x = 0.3 + 0.6 * math.cos(a) + 0.02 * math.sin(a)
    z = 0.6 * math.sin(a) - 0.02 * math.cos(a)
    return [f"terrain.0.pos=[{x}, 0.0, {z}]", f"terrain.0.euler_deg=[0.0, {-deg}, 0.0]"]


def test_the_steepest_ramp_is_climbed_on_its_face() -> None:
    sim = Simulation(load_run("slope60", overrides=parse_overrides(_ramp(STEEPEST_DEG))))
    result = sim.execute(sim.run.scene.seconds)
    a, metrics = result.arrays, compute_metrics(result.arrays, result.info)
    assert result.status == "ok", result.reason
    # Up the face by over 0.6 m in its 8 s (half the plate), standing on it at the end:
    # the body's up within 15° of the face's normal, every planted foot on the face.
    z = a["body_pos"][:, 2]
    assert z[-1] - z[0] > 0.6
    theta = math.radians(STEEPEST_DEG)
    normal = np.array([-math.sin(theta), 0.0, math.cos(theta)])
    up = a["body_quat"][-1]
    w, x, y, k = up
    body_up = np.array([2 * (x * k + w * y), 2 * (y * k - w * x), 1 - 2 * (x * x + y * y)])
    assert body_up @ normal > math.cos(math.radians(15.0))
    planted = a["foot_attached"][-1]
    on_face = (a["anchor_pos"][-1][planted] - np.array([0.3, 0.0, 0.0])) @ normal
    assert planted.sum() >= 4 and np.abs(on_face).max() < 0.003
    assert metrics["foot_slip_m"]["median"] < 0.002
    assert sum(metrics["footholds_missed"].values()) == 0
    # Its up turned from the floor's onto the face's, and no further: no flip on the way.
    assert abs(metrics["up_turn_deg"] - STEEPEST_DEG) < 10.0
    # The feet went from the ground onto the ramp's top face, and touched nothing else.
    assert metrics["surfaces_visited"] == ["ground", "ramp:+z"]
