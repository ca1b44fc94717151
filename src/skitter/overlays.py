"""Debug drawings over the rendered scene, as plain data: what to draw, not how.

The controller's state becomes lines and dots; a backend draws them. Names:
- ghost: the kinematic model translucent over the (then visible) dynamic model;
- anchors: a line from each planted dynamic foot to its anchor point on the support, and
  a short yellow pin standing on the anchor so it shows beside the foot;
- paths: each foot's ellipse, laid out where the gait puts it now;
- posture: the forward (red) and up (blue) vectors of posture control;
- goal: the waypoints and the planned path.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import pairwise
from typing import Protocol

import numpy as np

from skitter.errors import ConfigError
from skitter.gait import swing_arc
from skitter.posture import Posture

__all__ = ["OVERLAYS", "Overlay", "OverlaySource", "build_overlay", "parse_overlays"]

OVERLAYS = ("ghost", "anchors", "paths", "posture", "goal")


@dataclass
class Overlay:
    ghost: bool = False
    lines: list[tuple[np.ndarray, np.ndarray, tuple[float, ...]]] = field(default_factory=list)
    dots: list[tuple[np.ndarray, float, tuple[float, ...]]] = field(default_factory=list)

    def polyline(self, points: np.ndarray, rgba: tuple[float, ...]) -> None:
        for a, b in pairwise(points):
            self.lines.append((a, b, rgba))


def parse_overlays(text: str | None, source: str = "--overlay") -> frozenset[str]:
    """'ghost,anchors' -> {'ghost', 'anchors'}; unknown names are bad input."""
    if not text:
        return frozenset()
    names = [n.strip() for n in text.split(",") if n.strip()]
    for name in names:
        if name not in OVERLAYS:
            raise ConfigError(source, name, f"unknown overlay (known: {', '.join(OVERLAYS)})")
    return frozenset(names)


class OverlaySource(Protocol):
    """What the drawings read from a controller (read only)."""

    @property
    def posture(self) -> Posture | None:
        """The kinematic body's filtered pose; None before placement."""
        ...

    @property
    def target(self) -> Posture | None:
        """The pose the feet ask for, before filtering (the ellipses hang from it)."""
        ...

    @property
    def planted(self) -> np.ndarray:
        """(L,) bool: feet on a foothold."""
        ...

    @property
    def feet(self) -> np.ndarray:
        """(L, 3) world foot targets (a planted foot's: its anchor)."""
        ...

    @property
    def footholds(self) -> np.ndarray:
        """(L, 3) nominal footholds, body frame: the ellipses' centres."""
        ...

    @property
    def stride(self) -> np.ndarray:
        """(L,) each ellipse's long axis."""
        ...

    @property
    def direction(self) -> np.ndarray:
        """(L, 3) each ellipse's direction, body frame."""
        ...

    @property
    def step_height(self) -> float: ...


def build_overlay(
    names: frozenset[str],
    controller: OverlaySource,
    dynamic_feet: np.ndarray,
    path: np.ndarray | None = None,
) -> Overlay:
    """The drawings for `names` from a controller's current state."""
    c = controller
    out = Overlay(ghost="ghost" in names)
    p = c.posture
    if p is None:
        return out
    if "anchors" in names:
        planted = c.planted
        anchors = c.feet[planted]
        pin = 0.025 * p.up
        for foot, anchor in zip(dynamic_feet[planted], anchors, strict=True):
            out.lines.append((foot, anchor, (1.0, 0.85, 0.1, 1.0)))
            out.lines.append((anchor, anchor + pin, (1.0, 0.85, 0.1, 1.0)))
            out.dots.append((anchor + pin, 0.003, (1.0, 0.85, 0.1, 1.0)))
    target = c.target
    if "paths" in names and target is not None:
        u = np.linspace(0.0, 1.0, 13)
        for leg in range(len(c.footholds)):
            n = len(u)
            arc = swing_arc(
                u,
                np.full(n, max(c.stride[leg], 1e-4)),
                c.step_height,
                np.broadcast_to(c.direction[leg], (n, 3)),
                np.array([0.0, 0.0, 1.0]),
            )
            rel = c.footholds[leg] + np.vstack([arc, arc[:1]])
            world = target.position + rel @ target.rotation.T
            out.polyline(world, (0.2, 0.9, 1.0, 1.0))
    if "posture" in names:
        length = 0.12
        out.lines.append((p.position, p.position + length * p.forward, (1.0, 0.1, 0.1, 1.0)))
        out.lines.append((p.position, p.position + length * p.up, (0.1, 0.3, 1.0, 1.0)))
    if "goal" in names and path is not None and len(path):
        out.polyline(path, (1.0, 0.3, 0.8, 1.0))
        for w in path[1:]:
            out.dots.append((w, 0.012, (1.0, 0.3, 0.8, 1.0)))
    return out
