"""Which support a foothold is on, where it lies on two at once.

A foothold where two narrow supports meet (the joint of two segments of a thread, whose
capsules overlap there) lies on both surfaces, so which body it is found on turns on the
last bit of the query: numpy's products with the body frame (BLAS) round differently
from a compiled kernel's sums. The tests that hold a kernel to numpy accept either body
there, and only there: the points agree, and the point lies within `ON_SURFACE` of both
bodies' capsules (read from the engine's model and state).
"""

from __future__ import annotations

from typing import Any

import numpy as np

ON_SURFACE = 1e-9  # m
_CAPSULE, _CYLINDER = 3, 5  # MuJoCo's mjtGeom


def surface_distance(backend: Any, body: int, point: np.ndarray) -> float:
    """How far `point` (3,) lies from the nearest capsule or cylinder surface of `body`
    (inf where it has none)."""
    m, d = backend.model, backend.data
    best = np.inf
    for g in np.flatnonzero(m.geom_bodyid == body):
        if m.geom_type[g] not in (_CAPSULE, _CYLINDER):
            continue
        radius, half = m.geom_size[g, 0], m.geom_size[g, 1]
        axis = d.geom_xmat[g].reshape(3, 3)[:, 2]
        t = np.clip((point - d.geom_xpos[g]) @ axis, -half, half)
        gap = np.linalg.norm(point - (d.geom_xpos[g] + t * axis))
        best = min(best, abs(gap - radius))
    return best


def body_differences(
    backend: Any, got: np.ndarray, want: np.ndarray, points: np.ndarray
) -> np.ndarray:
    """Legs whose bodies `got` and `want` (L,) differ, other than where their point
    `points[leg]` lies on both."""
    rows = np.flatnonzero(got != want)
    return np.array(
        [
            r for r in rows
            if max(surface_distance(backend, int(b), points[r]) for b in (got[r], want[r]))
            > ON_SURFACE
        ],
        dtype=int,
    )  # fmt: skip


def state_differences(
    backend: Any, got: dict[str, Any], want: dict[str, Any], tolerance: float
) -> list[str]:
    """The keys of two snapshots of a controller's state that differ: floats by more than
    `tolerance` (NaN where both are), the rest exactly, and `legs.hold_body` but where the
    hold point lies on both bodies (`body_differences`)."""
    bad = []
    for key, a in got.items():
        a, b = np.asarray(a), np.asarray(want[key])
        if key == "legs.hold_body":
            if len(body_differences(backend, a, b, np.asarray(got["legs.hold_point"]))):
                bad.append(key)
        elif a.dtype.kind == "f":
            if a.shape != b.shape or not np.allclose(
                a, b, rtol=0.0, atol=tolerance, equal_nan=True
            ):
                bad.append(key)
        elif not np.array_equal(a, b):
            bad.append(key)
    return bad
