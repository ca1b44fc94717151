"""Run metrics, computed only from the trajectory arrays, so anyone can recompute them."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from skitter.gaits import relative_phases
from skitter.geometry import plane_axes, quat_up

__all__ = [
    "SHARED_ARRAYS",
    "body_yaw",
    "compute_metrics",
    "creature_arrays",
    "crowd_arrays",
    "crowd_metrics",
    "foot_slip",
    "gait_metrics",
    "measured_duty",
    "measured_phases",
    "smoothed_velocity",
    "steering_metrics",
    "support_sag",
    "surfaces_visited",
    "up_turn_deg",
    "walking_plane",
]


def support_sag(arrays: dict[str, np.ndarray]) -> dict[str, float]:
    """Depth of the lowest support reference point below the pinned ends, metres.

    rest: with the supports settled and no creature; loaded_max: the deepest during the
    run; loaded_p95: the 95th percentile of that depth over the run's samples, which one
    blade knocked flat or one jolt does not decide.
    """
    up = arrays["world_up"]
    top = float(arrays["support_anchor_height"])
    if arrays["support_rest_pos"].size == 0:
        return {"rest": 0.0, "loaded_max": 0.0, "loaded_p95": 0.0}
    rest = top - float((arrays["support_rest_pos"] @ up).min())
    heights = arrays["support_pos"] @ up
    if not heights.size:
        return {"rest": rest, "loaded_max": rest, "loaded_p95": rest}
    depth = top - heights.min(axis=1)
    return {
        "rest": rest,
        "loaded_max": float(depth.max()),
        "loaded_p95": float(np.percentile(depth, 95)),
    }


def foot_slip(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """Distances (N,) of planted dynamic feet from their anchor points, over all samples."""
    planted = arrays["foot_attached"]
    gap = arrays["foot_pos"][planted] - arrays["anchor_pos"][planted]
    return np.sqrt((gap * gap).sum(axis=-1))


def surfaces_visited(arrays: dict[str, np.ndarray]) -> list[str]:
    """The supports' surfaces (`surface_names`: a geom, a box's face `wall:+x`, a cloth) in
    the order the feet first touched them, from each planted foot's surface every tick
    (`foot_surface`); feet touching new ones in the same tick in leg order."""
    touched = arrays["foot_surface"].reshape(-1)
    touched = touched[touched >= 0]
    _, first = np.unique(touched, return_index=True)
    names = arrays["surface_names"]
    return [str(names[k]) for k in touched[np.sort(first)]]


def up_turn_deg(arrays: dict[str, np.ndarray]) -> float:
    """The total turn of the dynamic body's up over the run, degrees: the length of its path
    on the sphere, followed one gait period at a time (the mean up of each period), so the
    sway of every step does not add up into a turn. A walk on one face turns it by a few
    degrees; from the floor up a wall, 90."""
    q = arrays["body_quat"]
    n = len(q)
    dt = float(arrays["control_dt"])
    per = max(round(float(arrays["gait_period"]) / dt), 1)
    if n < 2 * per:
        return 0.0
    means = quat_up(q)[: n // per * per].reshape(-1, per, 3).mean(axis=1)
    means /= np.linalg.norm(means, axis=1, keepdims=True)
    cos = np.clip((means[1:] * means[:-1]).sum(axis=1), -1.0, 1.0)
    return float(np.degrees(np.arccos(cos)).sum())


def walking_plane(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """Axes (2, 3) of the plane the creature started walking in: the walking direction
    and, counter-clockwise about the start's up, its left. World x and y on flat ground;
    on a wall or a ceiling, the wall's or the ceiling's plane."""
    up = np.asarray(arrays.get("start_up", (0.0, 0.0, 1.0)), float)
    d = np.asarray(arrays.get("walk_dir", (1.0, 0.0, 0.0)), float)
    return plane_axes(d, up)


def body_yaw(arrays: dict[str, np.ndarray]) -> np.ndarray:
    """Unwrapped heading (T,) of the dynamic root's forward axis in the walking plane."""
    q = arrays["body_quat"]
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    forward = np.stack(
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + z * w), 2.0 * (x * z - y * w)], axis=1
    )
    f = forward @ walking_plane(arrays).T
    return np.unwrap(np.arctan2(f[:, 1], f[:, 0]))


def smoothed_velocity(arrays: dict[str, np.ndarray], window: int) -> tuple[np.ndarray, np.ndarray]:
    """Root velocity (T, 2) in the walking plane and yaw rate (T,), each a central
    difference over `window` samples (a gait period: it cancels the stride's sway)."""
    t, yaw = arrays["t"], body_yaw(arrays)
    p = arrays["body_pos"] @ walking_plane(arrays).T
    n = len(t)
    if n < 2:
        return np.zeros((n, 2)), np.zeros(n)
    half = max(1, min(window // 2, (n - 1) // 2))
    lo = np.clip(np.arange(n) - half, 0, n - 1)
    hi = np.clip(np.arange(n) + half, 0, n - 1)
    span = np.maximum(t[hi] - t[lo], 1e-12)
    return (p[hi] - p[lo]) / span[:, None], (yaw[hi] - yaw[lo]) / span


def steering_metrics(arrays: dict[str, np.ndarray], status: str) -> dict[str, Any]:
    """Commanded against achieved speeds, heading error, and path tracking."""
    window = round(float(arrays["gait_period"]) / float(arrays["control_dt"]))
    velocity, yaw_rate = smoothed_velocity(arrays, window)
    yaw = body_yaw(arrays)
    c, s = np.cos(yaw), np.sin(yaw)
    forward = velocity[:, 0] * c + velocity[:, 1] * s
    lateral = -velocity[:, 0] * s + velocity[:, 1] * c
    cmd = arrays["command"]
    walking = arrays["walking"]
    mean = (lambda v: float(v[walking].mean())) if walking.any() else (lambda v: 0.0)
    out: dict[str, Any] = {
        "commanded_vs_achieved": {
            "forward_mps": {"commanded": mean(cmd[:, 0]), "achieved": mean(forward)},
            "lateral_mps": {"commanded": mean(cmd[:, 1]), "achieved": mean(lateral)},
            "yaw_rate_rps": {"commanded": mean(cmd[:, 2]), "achieved": mean(yaw_rate)},
        }
    }
    # Heading error: the achieved direction of travel against the commanded one, in the
    # world, wherever the command asks for real motion.
    cmd_world = np.stack([cmd[:, 0] * c - cmd[:, 1] * s, cmd[:, 0] * s + cmd[:, 1] * c], 1)
    cmd_speed = np.sqrt((cmd_world**2).sum(axis=1))
    moving = walking & (cmd_speed > 0.25 * max(float(cmd_speed.max(initial=0.0)), 1e-9))
    if moving.any():
        diff = np.arctan2(velocity[:, 1], velocity[:, 0]) - np.arctan2(
            cmd_world[:, 1], cmd_world[:, 0]
        )
        diff = (diff + np.pi) % (2 * np.pi) - np.pi
        out["heading_error_deg"] = float(np.degrees(np.abs(diff[moving])).mean())
    else:
        out["heading_error_deg"] = 0.0
    path = arrays["path"]
    if len(path) >= 2:
        from skitter.steering import polyline_distance

        # Off the path in the plane of the surface walked (the body's up): on level ground
        # the horizontal distance; its height off the face does not count.
        ups = quat_up(arrays["body_quat"])
        pairs = zip(arrays["body_pos"], ups, strict=True)
        errors = np.array([polyline_distance(p, path, up=u)[0] for p, u in pairs])
        arrived = status == "arrived"
        out["path"] = {
            "cross_track_mean_m": float(errors.mean()),
            "cross_track_max_m": float(errors.max()),
            "arrived": arrived,
            "time_to_arrive_s": float(arrays["t"][-1]) if arrived else None,
        }
    return out


def _touchdowns(attached: np.ndarray) -> list[np.ndarray]:
    """Per leg, the indices of the samples where its foot goes from free to attached."""
    lands = attached[1:] & ~attached[:-1]
    return [np.nonzero(lands[:, k])[0] + 1 for k in range(attached.shape[1])]


def measured_phases(t: np.ndarray, attached: np.ndarray, period: float) -> list[float | None]:
    """Per leg, its phase (cycles, in [0, 1)) ahead of the first leg's, from touch-downs.

    The phase_offsets convention: a leg touching down Δ cycles after the first leg has
    phase 1 - Δ. Each touch-down is timed against the first leg's nearest one, as a
    fraction of `period`, and the fractions are averaged on the circle. None for a leg
    that touched down fewer than twice (all of them when the first leg did)."""
    downs = [t[i] for i in _touchdowns(attached)]
    ref = downs[0] if downs else np.zeros(0)
    out: list[float | None] = []
    for times in downs:
        if len(times) < 2 or len(ref) < 2:
            out.append(None)
            continue
        at = np.clip(np.searchsorted(ref, times), 1, len(ref) - 1)
        nearest = np.where(times - ref[at - 1] < ref[at] - times, ref[at - 1], ref[at])
        z = np.exp(2j * np.pi * (times - nearest) / period).mean()
        if abs(z) < 1e-9:  # spread evenly round the cycle: no mean
            out.append(None)
            continue
        phase = float(np.mod(-np.angle(z) / (2.0 * np.pi), 1.0))
        out.append(0.0 if phase >= 1.0 - 1e-12 else phase)
    return out


def measured_duty(t: np.ndarray, attached: np.ndarray, period: float, dt: float) -> np.ndarray:
    """(L,) fraction of the samples each foot is attached, over whole gait cycles: those
    after the first (which starts from a standing creature, every foot down) when there
    are two or more, else the one, else every sample."""
    if not len(t):
        return np.zeros(attached.shape[1])
    cycles = math.floor((t[-1] - t[0] + dt) / period + 1e-9)
    first = 1 if cycles >= 2 else 0
    if cycles >= 1:
        # Half a sample's margin: sample times are sums of dt, not exact multiples.
        start, end = t[0] + first * period, t[0] + cycles * period
        keep = (t >= start - 0.5 * dt) & (t < end - 0.5 * dt)
        attached = attached[keep]
    return attached.mean(axis=0)


def gait_metrics(arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The gait declared against the gait walked, over the walking samples."""
    names = [str(n) for n in arrays["leg_names"]]
    period = float(arrays["gait_period"])
    walking = arrays["walking"]
    t, attached = arrays["t"][walking], arrays["foot_attached"][walking]
    declared = relative_phases(arrays["gait_phase_offsets"])
    phases = measured_phases(t, attached, period)
    duty = measured_duty(t, attached, period, float(arrays["control_dt"]))
    body = arrays["body_pos"]
    distance = float((body[-1] - body[0]) @ arrays["walk_dir"]) if len(body) else 0.0
    seconds = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    speed = distance / seconds if seconds > 0 else 0.0  # as mean_speed_mps
    return {
        "pattern": str(arrays["gait_pattern"]),
        "period_s": period,
        "declared_duty": float(arrays["gait_duty"]),
        "declared_phase": {n: float(v) for n, v in zip(names, declared, strict=True)},
        "measured_phase": dict(zip(names, phases, strict=True)),
        "measured_duty": {n: float(v) for n, v in zip(names, duty, strict=True)},
        "speed_body_lengths_per_s": speed / float(arrays["body_length"]),
    }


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
        "gait": gait_metrics(arrays),
        "footholds_missed": info["footholds_missed"],
        "surfaces_visited": surfaces_visited(arrays),
        "up_turn_deg": up_turn_deg(arrays),
        **steering_metrics(arrays, info.get("status", "ok")),
    }


# The arrays of a scene with several creatures that all share: the times, the supports and
# the world. Every other array is a creature's own, under `<name>.<key>`.
SHARED_ARRAYS = (
    "t",
    "support_pos",
    "support_rest_pos",
    "support_names",
    "surface_names",
    "support_anchor_height",
    "world_up",
    "control_dt",
    "support_quat",
    "scenery_names",
    "scenery_pos",
    "scenery_quat",
    "cloth_pos",
)


def crowd_arrays(names: list[str], each: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The arrays of several creatures as trajectory.npz holds them: the shared ones once,
    each creature's own under `<name>.<key>`, `creature_names`, and the whole crowd's
    `support_force`, `walking` (any of them walks) and `creature_mass`."""
    out = {key: each[0][key] for key in SHARED_ARRAYS}
    for name, arrays in zip(names, each, strict=True):
        out.update({f"{name}.{k}": v for k, v in arrays.items() if k not in SHARED_ARRAYS})
    out["creature_names"] = np.array(names)
    out["support_force"] = np.sum([a["support_force"] for a in each], axis=0)
    out["walking"] = np.any([a["walking"] for a in each], axis=0)
    return out


def creature_arrays(arrays: dict[str, np.ndarray], name: str) -> dict[str, np.ndarray]:
    """One creature's arrays out of a crowd's (`crowd_arrays`, trajectory.npz), keyed as a
    scene with it alone records them: what `metrics.compute_metrics` reads."""
    prefix = f"{name}."
    own = {k.removeprefix(prefix): v for k, v in arrays.items() if k.startswith(prefix)}
    return {**{key: arrays[key] for key in SHARED_ARRAYS}, **own}


def crowd_metrics(arrays: dict[str, np.ndarray], info: dict[str, Any]) -> dict[str, Any]:
    """The metrics of a scene with several creatures (`crowd_arrays`): the crowd's figures,
    and under `creatures` each creature's, as `compute_metrics` gives them for a scene with
    it alone (its `status` and `reason` first; the supports' sag is the crowd's)."""
    t, walking = arrays["t"], arrays["walking"]
    n = len(t)
    weight = info["creature_mass_kg"] * info["gravity"]
    vertical = arrays["support_force"][walking] @ arrays["world_up"]
    creatures = []
    for entry in info["creatures"]:
        own = creature_arrays(arrays, entry["name"])
        entry = dict(entry)
        arrived_at = entry.pop("arrived_at_s", None)
        figures = compute_metrics(own, {**info, **entry})
        for key in ("sim_seconds", "support_sag_m"):
            figures.pop(key)
        if "path" in figures:  # it arrived when it did, not when the run ended
            figures["path"]["time_to_arrive_s"] = arrived_at
        creatures.append({**entry, **figures})
    return {
        "sim_seconds": float(t[-1] + (t[1] - t[0] if n > 1 else 0.0)) if n else 0.0,
        "creature_mass_kg": info["creature_mass_kg"],
        # The supports' force on all of them over the weight of all, while any walks.
        "weight_support_ratio": float(vertical.mean() / weight) if len(vertical) else 0.0,
        "support_sag_m": support_sag(arrays),
        "creatures": creatures,
    }
