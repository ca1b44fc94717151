"""Shared fixtures: headless GL, and bridge runs computed once per session."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from skitter.config.load import load_run, parse_overrides
from skitter.metrics import compute_metrics
from skitter.simulation import RunResult, Simulation

BridgeRun = tuple[RunResult, dict[str, Any], Simulation]


@pytest.fixture(scope="session")
def bridge_run() -> Callable[..., BridgeRun]:
    """Run the bridge scene with overrides, caching each distinct run for the session."""
    cache: dict[tuple[str, ...], BridgeRun] = {}

    def run(*overrides: str, seconds: float | None = None) -> BridgeRun:
        key = (*overrides, str(seconds))
        if key not in cache:
            loaded = load_run("bridge", overrides=parse_overrides(list(overrides)))
            sim = Simulation(loaded)
            result = sim.execute(seconds if seconds is not None else loaded.scene.seconds)
            cache[key] = (result, compute_metrics(result.arrays, result.info), sim)
        return cache[key]

    return run


def arrays_close(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    return bool(np.allclose(a, b, atol=tol, rtol=0))
