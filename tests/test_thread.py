"""A thread walked on top: the feet grip it, the thread takes the weight and the grip's
reaction, and without the grip the spider rolls under."""

from __future__ import annotations

import numpy as np

from skitter.config.load import load_run, parse_overrides
from skitter.geometry import quat_to_matrix
from skitter.metrics import compute_metrics
from skitter.simulation import Simulation


def _run(*overrides: str, seconds: float | None = None):
    sim = Simulation(load_run("thread", overrides=parse_overrides(list(overrides))))
    result = sim.execute(seconds if seconds is not None else sim.run.scene.seconds)
    return result, compute_metrics(result.arrays, result.info)


def test_spider_stays_on_top_of_the_thread_and_the_thread_carries_it() -> None:
    result, metrics = _run()
    a = result.arrays
    assert result.status == "ok", result.reason
    up = quat_to_matrix(a["body_quat"])[:, :, 2]
    # Upright the whole way: the body's up stays within 40 degrees of world up...
    assert up[:, 2].min() > np.cos(np.radians(40.0))
    # ...and the body stays above the thread: above every foot it stands on.
    planted = a["foot_attached"]
    feet_z = np.where(planted, a["anchor_pos"][:, :, 2], np.nan)
    assert (a["body_pos"][:, 2] > np.nanmax(feet_z, axis=1)).mean() > 0.99
    # The feet grip: a torque was needed, so the grip did work here.
    assert np.abs(a["grip_torque"]).max() > 0.05
    assert 0.85 <= metrics["weight_support_ratio"] <= 1.15
    assert metrics["distance_m"] > 0.48  # three body lengths


def test_without_the_grip_the_spider_rolls_under() -> None:
    result, _ = _run("control.grip=false", seconds=4.0)
    assert result.status == "fell"
    assert "rolled over" in result.reason
    # It kept what it recorded up to the fall.
    assert 0 < len(result.arrays["t"]) < 400


def _median_sag(result) -> float:
    a = result.arrays
    sag = a["support_anchor_height"] - a["support_pos"][:, :, 2].min(axis=1)
    return float(np.median(sag[a["walking"]]))


def test_thread_sags_more_under_a_heavier_spider_and_less_when_strung_tighter() -> None:
    light_run, light = _run(seconds=5.0)
    _, heavy = _run("creature.mass_scale=2", seconds=5.0)
    tight_run, _ = _run("rods.0.pretension=60", seconds=5.0)
    assert 0.85 <= heavy["weight_support_ratio"] <= 1.15
    assert light["support_sag_m"]["loaded_max"] > light["support_sag_m"]["rest"] + 0.02
    assert heavy["support_sag_m"]["loaded_max"] > light["support_sag_m"]["loaded_max"] + 0.015
    # A taut string under a load W sags about W·a·(L-a)/(T·L): three times the tension,
    # well under half the sag, as long as stretching adds little tension of its own.
    assert _median_sag(tight_run) < 0.7 * _median_sag(light_run)


def test_grip_is_zero_on_a_footprint() -> None:
    """On the bridge the feet span a footprint, so the paper's method runs unchanged."""
    sim = Simulation(load_run("bridge", overrides={}))
    result = sim.execute(2.0)
    assert np.abs(result.arrays["grip_torque"]).max() == 0.0
