"""A run's metrics.json: its status and names, the metrics computed from its arrays
(`metrics.py`), its times, the numeric warnings it raised and the settings it ran with."""

from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, Any

from skitter.metrics import compute_metrics, crowd_metrics

if TYPE_CHECKING:
    from skitter.simulation import RunResult, Simulation

__all__ = ["assemble_metrics"]

MAX_WARNINGS = 20  # each distinct warning once, at most this many


def assemble_metrics(
    sim: Simulation,
    result: RunResult,
    caught: list[warnings.WarningMessage],
    video: bool,
) -> dict[str, Any]:
    """The metrics of `result`, which `sim` ran; `caught` are the warnings recorded while it
    ran (kept here, not printed); `video` says whether frames were rendered."""
    run = sim.run
    wall = result.info["wall_seconds"]
    kinds = dict.fromkeys(m.run.creature.name for m in run.members) or [run.creature.name]
    metrics: dict[str, Any] = {
        "status": result.status,
        "reason": result.reason,
        "scene": run.scene.name,
        "creature": ", ".join(kinds),
        "engine": result.info["engine"],
    }
    if run.members:
        body = crowd_metrics(result.arrays, result.info)
    else:
        body = compute_metrics(result.arrays, result.info)
    metrics["sim_seconds"] = body.pop("sim_seconds")
    metrics["wall_seconds"] = wall
    metrics["render_seconds"] = result.info["render_seconds"]
    metrics["realtime_factor"] = metrics["sim_seconds"] / wall if wall > 0 else 0.0
    metrics.update(body)
    metrics["events"] = result.info["events"]
    metrics["warnings"] = sorted({f"{w.category.__name__}: {w.message}" for w in caught})[
        :MAX_WARNINGS
    ]
    metrics["settings"] = {
        # the rates run, after the creature's scale (similarity.rate_factor)
        "physics_hz": sim.physics_hz,
        "control_hz": sim.control_hz,
        "follow_vertical": run.scene.control.follow_vertical,
        "foot_constraints": run.scene.control.foot_constraints,
        "scale": run.creature.scale,
        "mass_scale": run.creature.mass_scale,
        "video": bool(video),
    }
    return metrics
