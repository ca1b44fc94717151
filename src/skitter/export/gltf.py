"""A recorded run as glTF 2.0 binary (animation.glb): shapes, materials and motion.

Nodes: every creature body (named as the engine's bodies: `creature` is the root,
`L1_seg0`..., `ant3_` before each in a scene of several), in their body tree, with
translation and rotation channels; a `<leg>_tip` node at each leg's foot; every moving
scene body (boards, rope, rod and blade segments) animated in the world; the world's own
shapes (ground, terrain, posts) static. The cloth is a skinned mesh: one joint per cloth
node, each vertex bound to its own node with weight 1, the joints' translations animated
(skinning, not morph targets: morph targets would need a target per key frame and a
weight track per target, T² numbers, where a joint per node is T × N translations).
Axes: y up, converted from the engine's z up at the top nodes; metres."""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any

import numpy as np

from skitter.backend.shapes import BodyShape, GeomShape, SceneShapes
from skitter.export.frames import (
    Z_TO_Y,
    Z_TO_Y_QUAT,
    key_frames,
    quat_mul,
    quat_rotate,
    relative_poses,
)
from skitter.export.glb import ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER, GlbBuilder
from skitter.export.meshes import TriMesh, geom_mesh
from skitter.export.run_folder import CreatureRecord, RunRecord

__all__ = ["build_gltf", "safe_name", "tip_name"]

Progress = Callable[[float], None]
_UNSAFE = re.compile(r"[^A-Za-z0-9_-]")


def safe_name(name: str) -> str:
    """A node name three.js keeps as it is: letters, digits, `_` and `-`."""
    return _UNSAFE.sub("_", name) or "node"


def tip_name(prefix: str, leg: str) -> str:
    return safe_name(f"{prefix}{leg}_tip")


def _xyzw(q: np.ndarray) -> np.ndarray:
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def _to_y_up(pos: np.ndarray, quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return pos @ Z_TO_Y.T, quat_mul(np.broadcast_to(Z_TO_Y_QUAT, quat.shape), quat)


class _Writer:
    def __init__(self, times: np.ndarray) -> None:
        self.glb = GlbBuilder()
        self.times = self.glb.accessor(times, 1, bounds=True)
        self.channels: list[dict[str, Any]] = []
        self.samplers: list[dict[str, Any]] = []
        self._meshes: dict[bytes, int] = {}

    def mesh(self, geoms: tuple[GeomShape, ...], label: str) -> int | None:
        """A mesh of `geoms` (one primitive each), shared by bodies of the same shapes."""
        geoms = tuple(g for g in geoms if g.rgba[3] > 0)
        if not geoms:
            return None
        key = b"".join(
            g.kind.encode() + np.concatenate([g.size, g.pos, g.quat, g.rgba]).tobytes()
            for g in geoms
        )
        if key in self._meshes:
            return self._meshes[key]
        prims = [self._primitive(geom_mesh(g), self.glb.material(g.rgba)) for g in geoms]
        self.glb.doc["meshes"].append({"name": safe_name(label), "primitives": prims})
        self._meshes[key] = len(self.glb.doc["meshes"]) - 1
        return self._meshes[key]

    def _primitive(self, m: TriMesh, material: int, extra: dict[str, int] | None = None) -> dict:
        attributes = {
            "POSITION": self.glb.accessor(m.positions, 3, ARRAY_BUFFER, bounds=True),
            "NORMAL": self.glb.accessor(m.normals, 3, ARRAY_BUFFER),
            **(extra or {}),
        }
        indices = self.glb.accessor(m.indices.ravel(), 1, ELEMENT_ARRAY_BUFFER, integer=True)
        return {"attributes": attributes, "indices": indices, "material": material}

    def animate(self, node: int, pos: np.ndarray | None, quat: np.ndarray | None) -> None:
        for path, values, width in (("translation", pos, 3), ("rotation", quat, 4)):
            if values is None:
                continue
            data = _xyzw(values) if path == "rotation" else values
            out = self.glb.accessor(data, width)
            self.samplers.append({"input": self.times, "output": out, "interpolation": "LINEAR"})
            self.channels.append(
                {"sampler": len(self.samplers) - 1, "target": {"node": node, "path": path}}
            )

    def posed(
        self, name: str, pos: np.ndarray, quat: np.ndarray, mesh: int | None, parent: int | None
    ) -> int:
        node: dict[str, Any] = {
            "name": safe_name(name),
            "translation": [float(v) for v in pos],
            "rotation": [float(v) for v in _xyzw(quat)],
        }
        if mesh is not None:
            node["mesh"] = mesh
        return self.glb.node(node, parent)


def _world_pose(bodies: dict[str, BodyShape], name: str) -> tuple[np.ndarray, np.ndarray]:
    """A body's pose as built (for static bodies: where they always are)."""
    b = bodies[name]
    pos, quat = b.pos.copy(), b.quat.copy()
    while b.parent:
        b = bodies[b.parent]
        pos = quat_rotate(b.quat, pos) + b.pos
        quat = quat_mul(b.quat, quat)
    return pos, quat


def _creature(
    w: _Writer, c: CreatureRecord, shapes: SceneShapes, keys: np.ndarray, kinematic: bool
) -> None:
    prefix = f"{c.name}_" if c.name else ""
    index = {n: i for i, n in enumerate(c.part_names)}
    nodes: dict[str, int] = {}
    for i, name in enumerate(c.part_names):
        body = shapes.bodies[name]
        own = name.removeprefix(prefix)
        copy = f"{prefix}kin_root" if own == "creature" else f"{prefix}kin_{own}"
        geoms = shapes.bodies[copy].geoms if kinematic and copy in shapes.bodies else body.geoms
        pos, quat = c.pos[keys, i], c.quat[keys, i]
        parent = index.get(body.parent)
        if parent is None:
            pos, quat = _to_y_up(pos, quat)
            under = None
        else:
            pos, quat = relative_poses(c.pos[keys, parent], c.quat[keys, parent], pos, quat)
            under = nodes[body.parent]
        label = c.name if own == "creature" and c.name else name
        node = w.posed(label, pos[0], quat[0], w.mesh(geoms, name), under)
        nodes[name] = node
        w.animate(node, pos, quat)
    for leg in c.leg_names:
        segs = [n for n in c.part_names if re.fullmatch(rf"{re.escape(prefix + leg)}_seg\d+", n)]
        last = max(segs, key=lambda n: int(n.rsplit("seg", 1)[1]))
        foot = [g for g in shapes.bodies[last].geoms if g.name == f"{prefix}{leg}_foot"]
        tip = foot[0].pos if foot else np.zeros(3)
        w.posed(tip_name(prefix, leg), tip, np.array([1.0, 0, 0, 0]), None, nodes[last])


def _cloths(w: _Writer, record: RunRecord, shapes: SceneShapes, keys: np.ndarray) -> None:
    start = 0
    for cloth in shapes.cloths:
        n = cloth.vertices
        path = record.cloth_pos[keys, start : start + n] @ Z_TO_Y.T  # (K, N, 3)
        start += n
        rest = path[0]
        group = w.glb.node({"name": safe_name(f"{cloth.name}_nodes")})
        joints = []
        for k in range(n):
            j = w.posed(f"{cloth.name}_node{k}", rest[k], np.array([1.0, 0, 0, 0]), None, group)
            w.animate(j, path[:, k], None)
            joints.append(j)
        inverse_bind = np.tile(np.eye(4), (n, 1, 1))
        inverse_bind[:, 3, :3] = -rest  # column-major: the translation is the last column
        glb = w.glb
        skin = {
            "name": safe_name(cloth.name),
            "joints": joints,
            "skeleton": group,
            "inverseBindMatrices": glb.accessor(inverse_bind.reshape(n, 16), 16),
        }
        glb.doc.setdefault("skins", []).append(skin)
        tris = cloth.triangles
        # Both faces: a sheet is seen from either side.
        normals = np.zeros_like(rest)
        e = np.cross(rest[tris[:, 1]] - rest[tris[:, 0]], rest[tris[:, 2]] - rest[tris[:, 0]])
        for c in range(3):
            np.add.at(normals, tris[:, c], e)
        normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
        joint_ids = np.zeros((n, 4), dtype=np.uint16)
        joint_ids[:, 0] = np.arange(n)
        weights = np.zeros((n, 4))
        weights[:, 0] = 1.0
        extra = {
            "JOINTS_0": glb.accessor(joint_ids, 4, ARRAY_BUFFER, integer=True),
            "WEIGHTS_0": glb.accessor(weights, 4, ARRAY_BUFFER),
        }
        material = glb.material(cloth.rgba, double_sided=True)
        prim = w._primitive(TriMesh(rest, normals, tris), material, extra)
        glb.doc["meshes"].append({"name": safe_name(cloth.name), "primitives": [prim]})
        glb.node(
            {"name": safe_name(cloth.name), "mesh": len(glb.doc["meshes"]) - 1,
             "skin": len(glb.doc["skins"]) - 1}
        )  # fmt: skip


def build_gltf(
    record: RunRecord,
    shapes: SceneShapes,
    kinematic: bool = True,
    fps: float = 30.0,
    progress: Progress | None = None,
) -> bytes:
    """The run as a GLB: key frames at `fps`, each on a recorded sample (the last one
    always), times from 0."""
    keys = key_frames(record.t, fps)
    w = _Writer(record.t[keys] - record.t[0])
    steps = len(record.creatures) + 3
    done = 0

    def tick() -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(done / steps)

    identity = np.array([1.0, 0.0, 0.0, 0.0])
    for g in shapes.world:  # ground and terrain
        mesh = w.mesh((g,), g.name or "world")
        node = w.posed(g.name or "world", np.zeros(3), identity, mesh, None)
        pos, quat = _to_y_up(np.zeros(3), identity)
        w.glb.doc["nodes"][node]["translation"] = [float(v) for v in pos]
        w.glb.doc["nodes"][node]["rotation"] = [float(v) for v in _xyzw(quat)]
    in_creature = {n for c in record.creatures for n in c.part_names}
    for name, body in shapes.bodies.items():  # posts, landings: welded to the world
        if body.static and body.geoms and name not in in_creature:
            pos, quat = _to_y_up(*_world_pose(shapes.bodies, name))
            w.posed(name, pos, quat, w.mesh(body.geoms, name), None)
    tick()
    for i, name in enumerate(record.scenery_names):
        pos, quat = _to_y_up(record.scenery_pos[keys, i], record.scenery_quat[keys, i])
        node = w.posed(name, pos[0], quat[0], w.mesh(shapes.bodies[name].geoms, name), None)
        w.animate(node, pos, quat)
    tick()
    for c in record.creatures:
        _creature(w, c, shapes, keys, kinematic)
        tick()
    _cloths(w, record, shapes, keys)
    w.glb.doc["animations"] = [{"name": "run", "channels": w.channels, "samplers": w.samplers}]
    tick()
    return w.glb.to_bytes()
