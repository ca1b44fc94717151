"""Run metrics, computed only from the trajectory arrays, so anyone can recompute them."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["compute_metrics", "foot_slip", "support_sag"]


def support_sag(arrays: dict[str, np.ndarray]) -> dict[str, float]:
    """Depth of the lowest support reference point below the pinned ends, metres.

    rest: with the supports settled and no creature; loaded_max: the deepest during the run.
    """
    up = arrays["world_up"]
    top = float(arrays["support_anchor_height"])
    if arrays["support_rest_pos"].size == 0:
        return {"rest": 0.0, "loaded_max": 0.0}
    rest = top - float((arrays["support_rest_pos"] @ up).min())
    heights = arrays["support_pos"] @ up
    loaded = top - float(heights.min()) if heights.size else rest
    return {"rest": rest, "loaded_max": loaded}


def foot_slip(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """Distances (N,) of planted dynamic feet from their anchor points, over all samples."""
    planted = arrays["foot_attached"]
    gap = arrays["foot_pos"][planted] - arrays["anchor_pos"][planted]
    return np.sqrt((gap * gap).sum(axis=-1))


def compute_metrics(arrays: dict[str, np.ndarray], info: dict[str, Any]) -> dict[str, Any]:
    """The metrics of metrics.json (see the README's output schema)."""
    t = arrays["t"]
    walk_dir = arrays["walk_dir"]
    walking = arrays["walking"]
    body = arrays["body_pos"]
    n = len(t)
    distance = float((body[-1] - body[0]) @ walk_dir) if n else 0.0
    walk_t = t[walking]
    walk_seconds = float(walk_t[-1] - walk_t[0]) if len(walk_t) > 1 else 0.0
    weight = info["creature_mass_kg"] * info["gravity"]
    vertical = arrays["support_force"][walking] @ arrays["world_up"]
    slip = foot_slip(arrays)
    gap = np.linalg.norm(arrays["kin_body_pos"] - body, axis=-1)
    stance = (
        arrays["foot_attached"][walking].mean(axis=0)
        if walking.any()
        else np.zeros(len(arrays["leg_names"]))
    )
    return {
        "sim_seconds": float(t[-1] + (t[1] - t[0] if n > 1 else 0.0)) if n else 0.0,
        "creature_mass_kg": info["creature_mass_kg"],
        "body_length_m": info["body_length_m"],
        "distance_m": distance,
        "mean_speed_mps": distance / walk_seconds if walk_seconds > 0 else 0.0,
        "weight_support_ratio": float(vertical.mean() / weight) if len(vertical) else 0.0,
        "support_sag_m": support_sag(arrays),
        "foot_slip_m": {
            "median": float(np.median(slip)) if len(slip) else 0.0,
            "p95": float(np.percentile(slip, 95)) if len(slip) else 0.0,
        },
        "kin_dyn_divergence_m": {
            "mean": float(gap.mean()) if n else 0.0,
            "max": float(gap.max()) if n else 0.0,
        },
        "stance_fraction": {
            str(name): float(v) for name, v in zip(arrays["leg_names"], stance, strict=True)
        },
        "footholds_missed": info["footholds_missed"],
    }
