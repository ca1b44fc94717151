"""Read a compiled MuJoCo model's shapes into the plain `SceneShapes` (for exporters)."""

from __future__ import annotations

import mujoco
import numpy as np

from skitter.backend.shapes import BodyShape, ClothShape, GeomShape, SceneShapes

__all__ = ["describe"]

_KINDS = {
    mujoco.mjtGeom.mjGEOM_PLANE: "plane",
    mujoco.mjtGeom.mjGEOM_SPHERE: "sphere",
    mujoco.mjtGeom.mjGEOM_CAPSULE: "capsule",
    mujoco.mjtGeom.mjGEOM_ELLIPSOID: "ellipsoid",
    mujoco.mjtGeom.mjGEOM_CYLINDER: "cylinder",
    mujoco.mjtGeom.mjGEOM_BOX: "box",
}


def _geom(m: mujoco.MjModel, g: int) -> GeomShape | None:
    kind = _KINDS.get(int(m.geom_type[g]))
    if kind is None:
        return None
    rgba = m.geom_rgba[g].copy()
    mat = int(m.geom_matid[g])
    if mat >= 0:  # a material's colour replaces the geom's
        rgba = m.mat_rgba[mat].copy()
    label = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
    return GeomShape(
        label, kind, m.geom_size[g].copy(), m.geom_pos[g].copy(), m.geom_quat[g].copy(), rgba
    )


def describe(m: mujoco.MjModel) -> SceneShapes:
    """Every body's geoms, the world's, and each flex (cloth) as triangles."""

    def name(kind: mujoco.mjtObj, i: int) -> str:
        return mujoco.mj_id2name(m, kind, i) or f"body{i}"

    per_body: list[list[GeomShape]] = [[] for _ in range(m.nbody)]
    for g in range(m.ngeom):
        shape = _geom(m, g)
        if shape is not None:
            per_body[int(m.geom_bodyid[g])].append(shape)
    bodies = {}
    for b in range(1, m.nbody):
        label = name(mujoco.mjtObj.mjOBJ_BODY, b)
        parent = int(m.body_parentid[b])
        bodies[label] = BodyShape(
            name=label,
            parent=name(mujoco.mjtObj.mjOBJ_BODY, parent) if parent else "",
            static=int(m.body_weldid[b]) == 0 and int(m.body_mocapid[b]) < 0,
            pos=m.body_pos[b].copy(),
            quat=m.body_quat[b].copy(),
            geoms=tuple(per_body[b]),
        )
    cloths = []
    for f in range(m.nflex):
        if int(m.flex_dim[f]) != 2:
            continue
        start, count = int(m.flex_elemdataadr[f]), int(m.flex_elemnum[f])
        elems = m.flex_elem[start : start + 3 * count].reshape(count, 3).astype(np.int64)
        cloths.append(
            ClothShape(
                name=mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_FLEX, f) or f"cloth{f}",
                triangles=elems,
                vertices=int(m.flex_vertnum[f]),
                rgba=m.flex_rgba[f].copy(),
            )
        )
    return SceneShapes(tuple(per_body[0]), bodies, tuple(cloths))
