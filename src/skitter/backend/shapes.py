"""A plain description of a compiled scene's shapes, for exporters: no engine types.

The engine module fills it (`mujoco_shapes.describe`); `skitter.export` turns it into
meshes. Every pose is in the engine's frame (z up, metres, quaternions w-first)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BodyShape", "ClothShape", "GeomShape", "SceneShapes"]


@dataclass(frozen=True)
class GeomShape:
    name: str  # the engine's geom name, "" where it has none
    kind: str  # plane, sphere, capsule, ellipsoid, cylinder, box
    size: np.ndarray  # (3,) the engine's size: half-extents, radius and half-length, ...
    pos: np.ndarray  # (3,) in its body's frame
    quat: np.ndarray  # (4,) w-first, in its body's frame
    rgba: np.ndarray  # (4,)


@dataclass(frozen=True)
class BodyShape:
    name: str  # the engine's body name
    parent: str  # the parent body's name, "" for the world's children
    static: bool  # welded to the world: never moves
    pos: np.ndarray  # (3,) its pose in its parent's frame, as built
    quat: np.ndarray  # (4,)
    geoms: tuple[GeomShape, ...]


@dataclass(frozen=True)
class ClothShape:
    name: str
    triangles: np.ndarray  # (F, 3) int, indices into the flex's vertices
    vertices: int  # how many
    rgba: np.ndarray  # (4,)


@dataclass(frozen=True)
class SceneShapes:
    """The world's own geoms (ground, terrain, posts: static), and every body's."""

    world: tuple[GeomShape, ...]
    bodies: dict[str, BodyShape]
    cloths: tuple[ClothShape, ...]
