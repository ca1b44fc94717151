"""The checks on a scene's `[[disturbances]]` beyond types and ranges: each kind takes its
own keys, windows end after they start, vectors are not zero, a shake names a support it
can move. (A push's `target` is checked against the built model's bodies, in
`disturbances.py`: only the model knows every body's name.)"""

from __future__ import annotations

import dataclasses

import numpy as np

from skitter.config.scene import Disturbance, SceneConfig
from skitter.errors import ConfigError

__all__ = ["KEYS", "REQUIRED", "check_disturbances", "shakeable"]

# The keys each kind takes, and those it needs.
KEYS = {
    "push": ("t", "kind", "target", "impulse", "magnitude", "heading_deg", "t_end", "seed"),
    "wind": (
        "t",
        "kind",
        "t_end",
        "acceleration",
        "direction",
        "gust",
        "gust_seconds",
        "seed",
    ),
    "shake": ("t", "kind", "t_end", "target", "amplitude", "frequency", "axis"),
}
REQUIRED = {
    "push": ("t",),
    "wind": ("t", "t_end", "acceleration", "direction"),
    "shake": ("t", "t_end", "target", "amplitude", "frequency", "axis"),
}


def shakeable(s: SceneConfig) -> list[str]:
    """The supports whose anchors a shake can move: the bridge, and every rod."""
    return (["bridge"] if s.bridge is not None else []) + [r.name for r in s.rods]


def check_disturbances(s: SceneConfig, source: str) -> None:
    """Raise ConfigError naming `disturbances[i].<key>` for the first bad entry."""
    for i, d in enumerate(s.disturbances):
        _check_one(d, s, source, f"disturbances[{i}]")


def _check_one(d: Disturbance, s: SceneConfig, source: str, where: str) -> None:
    given = {f.name for f in dataclasses.fields(d) if getattr(d, f.name) is not None}
    for key in sorted(given - set(KEYS[d.kind])):
        raise ConfigError(
            source,
            f"{where}.{key}",
            f"a {d.kind} takes no {key!r} (its keys: {', '.join(KEYS[d.kind])})",
        )
    for key in REQUIRED[d.kind]:
        if key not in given:
            raise ConfigError(source, f"{where}.{key}", f"a {d.kind} needs it")
    if d.t_end is not None and d.t_end <= d.t:
        raise ConfigError(source, f"{where}.t_end", f"{d.t_end:g} s must be after t ({d.t:g} s)")
    for key in ("direction", "axis"):
        value = getattr(d, key)
        if value is not None and float(np.linalg.norm(value)) < 1e-9:
            raise ConfigError(source, f"{where}.{key}", "must be a non-zero vector")
    if d.kind == "push":
        if (d.impulse is None) == (d.magnitude is None):
            raise ConfigError(
                source,
                f"{where}.impulse",
                "a push needs either impulse = [x, y, z] (N·s) or a magnitude (N·s, "
                "horizontal, heading_deg or drawn from seed), not both",
            )
        if d.heading_deg is not None and d.magnitude is None:
            raise ConfigError(
                source, f"{where}.heading_deg", "goes with magnitude, not with impulse"
            )
    if d.kind == "shake":
        supports = shakeable(s)
        if d.target not in supports:
            known = ", ".join(supports) if supports else "none: the scene has no bridge or rod"
            raise ConfigError(
                source,
                f"{where}.target",
                f"{d.target!r} is not a support a shake can move (its anchors: the bridge's "
                f"posts or a rod's ends; this scene's: {known})",
            )
