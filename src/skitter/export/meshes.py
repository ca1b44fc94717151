"""Triangle meshes of the engine's primitive shapes, in their body's frame."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skitter.backend.shapes import GeomShape
from skitter.export.frames import quat_rotate

__all__ = ["TriMesh", "geom_mesh"]

_AROUND = 16  # segments around a round shape
_PLANE_HALF = 10.0  # metres: an infinite plane is drawn this far


@dataclass(frozen=True)
class TriMesh:
    positions: np.ndarray  # (V, 3) float
    normals: np.ndarray  # (V, 3) unit
    indices: np.ndarray  # (F, 3) int


def _grid(rows: int, cols: int) -> np.ndarray:
    """Triangles of a (rows+1) × (cols+1) vertex grid, wrapping around the columns."""
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    a = r * (cols + 1) + c
    b = a + cols + 1
    return np.concatenate([np.stack([a, b, a + 1], -1), np.stack([a + 1, b, b + 1], -1)]).reshape(
        -1, 3
    )


def _sphere(radii: np.ndarray, rings: int = 10) -> TriMesh:
    theta = np.linspace(0.0, np.pi, rings + 1)[:, None]
    phi = np.linspace(0.0, 2 * np.pi, _AROUND + 1)[None, :]
    unit = np.stack(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta) + 0 * phi], -1
    ).reshape(-1, 3)
    normals = unit / radii
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    return TriMesh(unit * radii, normals, _grid(rings, _AROUND)[:, ::-1])


def _capsule(radius: float, half: float, rings: int = 6) -> TriMesh:
    """Along z: two hemispheres joined by a cylinder."""
    top = np.linspace(0.0, np.pi / 2, rings + 1)
    theta = np.concatenate([top, top + np.pi / 2])[:, None]
    offset = np.where(np.arange(len(theta)) <= rings, half, -half)[:, None]
    phi = np.linspace(0.0, 2 * np.pi, _AROUND + 1)[None, :]
    n = np.stack(
        [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta) + 0 * phi], -1
    )
    p = n * radius
    p[..., 2] += offset
    return TriMesh(p.reshape(-1, 3), n.reshape(-1, 3), _grid(2 * rings + 1, _AROUND)[:, ::-1])


def _cylinder(radius: float, half: float) -> TriMesh:
    phi = np.linspace(0.0, 2 * np.pi, _AROUND + 1)
    ring = np.stack([np.cos(phi), np.sin(phi), 0 * phi], -1)
    side_p = np.concatenate([ring * radius + [0, 0, half], ring * radius - [0, 0, half]])
    side_n = np.concatenate([ring, ring])
    side_i = _grid(1, _AROUND)[:, ::-1]
    parts = [TriMesh(side_p, side_n, side_i)]
    for z in (half, -half):
        centre = np.array([[0.0, 0.0, z]])
        p = np.concatenate([centre, ring * radius + [0, 0, z]])
        n = np.tile([0.0, 0.0, np.sign(z)], (len(p), 1))
        k = np.arange(1, _AROUND + 1)
        tri = np.stack([np.zeros_like(k), k, k + 1], -1)
        parts.append(TriMesh(p, n, tri if z > 0 else tri[:, ::-1]))
    return _join(parts)


def _box(half: np.ndarray) -> TriMesh:
    parts = []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            u, v = np.eye(3)[(axis + 1) % 3], np.eye(3)[(axis + 2) % 3]
            if sign < 0:
                u, v = v, u
            corners = np.array([n + a * u + b * v for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
            parts.append(
                TriMesh(corners * half, np.tile(n, (4, 1)), np.array([[0, 1, 2], [0, 2, 3]]))
            )
    return _join(parts)


def _plane(size: np.ndarray) -> TriMesh:
    hx = size[0] if size[0] > 0 else _PLANE_HALF
    hy = size[1] if size[1] > 0 else _PLANE_HALF
    p = np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])
    return TriMesh(p, np.tile([0.0, 0.0, 1.0], (4, 1)), np.array([[0, 1, 2], [0, 2, 3]]))


def _join(parts: list[TriMesh]) -> TriMesh:
    offsets = np.cumsum([0] + [len(p.positions) for p in parts[:-1]])
    return TriMesh(
        np.concatenate([p.positions for p in parts]),
        np.concatenate([p.normals for p in parts]),
        np.concatenate([p.indices + o for p, o in zip(parts, offsets, strict=True)]),
    )


def geom_mesh(g: GeomShape) -> TriMesh:
    """`g` as triangles (counter-clockwise seen from outside), placed in its body's frame."""
    s = g.size
    if g.kind == "sphere":
        local = _sphere(np.full(3, s[0]))
    elif g.kind == "ellipsoid":
        local = _sphere(s[:3].copy())
    elif g.kind == "capsule":
        local = _capsule(float(s[0]), float(s[1]))
    elif g.kind == "cylinder":
        local = _cylinder(float(s[0]), float(s[1]))
    elif g.kind == "box":
        local = _box(s[:3])
    elif g.kind == "plane":
        local = _plane(s)
    else:
        raise ValueError(f"no mesh for a {g.kind}")
    q = np.broadcast_to(g.quat, (len(local.positions), 4))
    return TriMesh(
        quat_rotate(q, local.positions) + g.pos, quat_rotate(q, local.normals), local.indices
    )
