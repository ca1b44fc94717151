"""What the supports carry and how well the feet hold, recomputed from a run's
trajectory.npz and held to its metrics.json: the figures every go-anywhere scene's test
asserts (issue 12: the weight ratio over the whole walk, every support's force counted;
the median slip of the planted feet)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from skitter.config.load import load_run


def assert_supports_carry_it(scene: str, metrics: dict, a: Any) -> None:
    """The supports' force along world up while walking, over the weight, in [0.9, 1.1]
    and equal to the reported `weight_support_ratio`; the planted feet's median slip under
    2 mm and equal to the reported `foot_slip_m.median`."""
    run = load_run(scene)
    weight = metrics["creature_mass_kg"] * float(np.linalg.norm(run.scene.sim.gravity))
    walking = a["walking"]
    ratio = float((a["support_force"][walking] @ a["world_up"]).mean() / weight)
    assert ratio == pytest.approx(metrics["weight_support_ratio"], rel=1e-9)
    assert 0.9 <= ratio <= 1.1
    on = a["foot_attached"]
    gap = np.linalg.norm(a["foot_pos"] - a["anchor_pos"], axis=-1)
    slip = float(np.median(gap[on]))
    assert slip == pytest.approx(metrics["foot_slip_m"]["median"], rel=1e-6, abs=1e-9)
    assert slip < 0.002
