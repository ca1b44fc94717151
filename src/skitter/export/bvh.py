"""A creature's motion as BVH (skeleton.bvh), the file animators retarget from.

One skeleton per creature: the ROOT is its trunk's root body (`creature`), each other body
a JOINT in the body tree (trunk segments, each leg's segments as a chain, appendages), each
leaf an End Site at its far end (a leg's foot). OFFSETs are the bodies' real offsets in
their parents' frames, in metres. Axes are y up: every frame of the engine's (z up) is
turned by −90° about x, so the rest pose stands upright. Channels: the ROOT has
`Xposition Yposition Zposition Zrotation Xrotation Yrotation`, every JOINT
`Zrotation Xrotation Yrotation`; rotations in degrees, applied in that order
(R = Rz · Rx · Ry), each a joint's rotation relative to its parent."""

from __future__ import annotations

import numpy as np

from skitter.backend.shapes import BodyShape, SceneShapes
from skitter.export.frames import Z_TO_Y, key_frames, quat_to_matrix, relative_poses
from skitter.export.gltf import safe_name
from skitter.export.run_folder import CreatureRecord

__all__ = ["build_bvh", "euler_zxy"]


def euler_zxy(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations as (z, x, y) angles in radians, R = Rz(z) · Rx(x) · Ry(y)."""
    x = np.arcsin(np.clip(R[..., 2, 1], -1.0, 1.0))
    z = np.arctan2(-R[..., 0, 1], R[..., 1, 1])
    y = np.arctan2(-R[..., 2, 0], R[..., 2, 2])
    return np.stack([z, x, y], -1)


def _far_end(body: BodyShape) -> np.ndarray:
    """Where a leaf body ends: the point of its shapes farthest from its origin."""
    best = np.zeros(3)
    for g in body.geoms:
        points = [g.pos]
        if g.kind in ("capsule", "cylinder"):
            axis = quat_to_matrix(g.quat)[:, 2] * g.size[1]
            points = [g.pos + axis, g.pos - axis]
        for p in points:
            if np.linalg.norm(p) > np.linalg.norm(best):
                best = p
    return best


def build_bvh(c: CreatureRecord, shapes: SceneShapes, t: np.ndarray, fps: float = 30.0) -> str:
    """The BVH text of creature `c`'s motion, a frame every 1/fps (the recorded sample
    nearest each; `Frame Time` is 1/fps)."""
    keys = key_frames(t, fps)
    names = c.part_names
    index = {n: i for i, n in enumerate(names)}
    children: dict[str, list[str]] = {n: [] for n in names}
    root = names[0]
    for n in names[1:]:
        children[shapes.bodies[n].parent].append(n)
    C = Z_TO_Y
    R_world = quat_to_matrix(c.quat[keys])  # (K, P, 3, 3)
    pos = c.pos[keys]
    order: list[str] = []
    lines = ["HIERARCHY"]

    def offset(v: np.ndarray) -> str:
        return " ".join(f"{x:.6f}" for x in C @ v)

    def write(name: str, depth: int) -> None:
        pad = "  " * depth
        order.append(name)
        if name == root:
            lines.append(f"ROOT {safe_name(name)}")
            lines.append(f"{pad}{{")
            lines.append(f"{pad}  OFFSET 0.000000 0.000000 0.000000")
            lines.append(
                f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            )
        else:
            parent = shapes.bodies[name].parent
            i, p = index[name], index[parent]
            local, _ = relative_poses(c.pos[:, p], c.quat[:, p], c.pos[:, i], c.quat[:, i])
            lines.append(f"{pad}JOINT {safe_name(name)}")
            lines.append(f"{pad}{{")
            lines.append(f"{pad}  OFFSET {offset(np.median(local, axis=0))}")
            lines.append(f"{pad}  CHANNELS 3 Zrotation Xrotation Yrotation")
        for child in children[name]:
            write(child, depth + 1)
        if not children[name]:
            lines.append(f"{pad}  End Site")
            lines.append(f"{pad}  {{")
            lines.append(f"{pad}    OFFSET {offset(_far_end(shapes.bodies[name]))}")
            lines.append(f"{pad}  }}")
        lines.append(f"{pad}}}")

    write(root, 0)
    columns = []
    for name in order:
        i = index[name]
        if name == root:
            R = C @ R_world[:, i] @ C.T
            columns.append(pos[:, i] @ C.T)
        else:
            p = index[shapes.bodies[name].parent]
            R = C @ (R_world[:, p].transpose(0, 2, 1) @ R_world[:, i]) @ C.T
        columns.append(np.degrees(np.unwrap(euler_zxy(R), axis=0)))
    motion = np.concatenate(columns, axis=1)
    lines += ["MOTION", f"Frames: {len(keys)}", f"Frame Time: {1.0 / fps:.9f}"]
    lines += [" ".join(f"{v:.5f}" for v in row) for row in motion]
    return "\n".join(lines) + "\n"
