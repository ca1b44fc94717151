"""Lengths written for people: a 4.8 mm spider and a 1.6 m one both read sensibly."""

from __future__ import annotations

__all__ = ["length"]


def length(metres: float) -> str:
    """`metres` with three significant digits, in mm below 1 cm, cm below 1 m, else m."""
    size = abs(metres)
    if size < 0.01:
        return f"{1000 * metres:.3g} mm"
    if size < 1.0:
        return f"{100 * metres:.3g} cm"
    return f"{metres:.3g} m"
