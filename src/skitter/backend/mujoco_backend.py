"""The MuJoCo backend: the only module that imports the physics engine.

Every name is resolved to an index array when the model is built; the per-step methods
are index lookups and array writes.
"""

from __future__ import annotations

import math
import os
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

# The GL backend is read when mujoco is imported; headless machines need EGL or OSMesa.
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

from skitter.backend.interface import (
    Camera,
    CopyRows,
    DynamicState,
    EngineChecks,
    EngineInputs,
    Penetration,
    RayHits,
    StateSlab,
    SupportState,
    state_shapes,
)
from skitter.backend.mjcf import (
    GROUP_DYNAMIC,
    GROUP_KINEMATIC,
    GROUP_SCENERY,
    ModelNames,
    compose,
)
from skitter.backend.mujoco_shapes import describe
from skitter.backend.shapes import SceneShapes
from skitter.backend.surfaces import SurfaceTable
from skitter.config.creature import CreatureConfig
from skitter.config.scene import SceneConfig
from skitter.errors import EngineError
from skitter.geometry import clamp
from skitter.kernels import kernel
from skitter.kinematics import LegChains
from skitter.morphology import Morphology
from skitter.overlays import Overlay

__all__ = ["CreatureHandle", "MujocoBackend", "MujocoCreature"]

_RAY_GROUPS = np.array([1, 1, 0, 0, 0, 0], dtype=np.uint8)
# The shapes the compiled caster takes (kernels/rays.py holds the same numbers).
_RAY_SHAPES = [
    int(getattr(mujoco.mjtGeom, f"mjGEOM_{shape}"))
    for shape in ("PLANE", "SPHERE", "CAPSULE", "CYLINDER", "BOX")
]
# Every warning the engine raises while stepping means the simulation is no longer to be
# trusted: a non-finite or huge state, control or acceleration, or full constraint buffers.
_BAD_WARNINGS = [
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADCTRL,
    mujoco.mjtWarning.mjWARN_CONTACTFULL,
    mujoco.mjtWarning.mjWARN_CNSTRFULL,
]
_BAD_WARNING_IDS = np.array([int(w) for w in _BAD_WARNINGS])


def _hold_engine_warning(message: str) -> None:
    """MuJoCo's default prints each warning and appends it to MUJOCO_LOG.TXT in the working
    folder. skitter reads the warning counters of each simulation's own data instead
    (MujocoBackend.instability) and reports them in the run's status, so the text is
    dropped here: nothing is printed before an error line, nothing written outside --out."""


mujoco.set_mju_user_warning(_hold_engine_warning)


def _ray_geoms(m: mujoco.MjModel) -> np.ndarray:
    """The geoms a ray sees, as the engine's ray_eliminate decides with `_RAY_GROUPS`, no
    body excluded and static geoms kept: the supports, visible, in groups 0 and 1."""
    alpha = np.where(m.geom_matid >= 0, m.mat_rgba[np.maximum(m.geom_matid, 0), 3], 0.0)
    alpha = np.where(m.geom_matid >= 0, alpha, m.geom_rgba[:, 3])
    group = np.clip(m.geom_group, 0, len(_RAY_GROUPS) - 1)
    return np.nonzero((alpha != 0) & (_RAY_GROUPS[group] != 0))[0]


def _is_dof_warning(warning: mujoco.mjtWarning) -> bool:
    return warning in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL)


_ELEMENT = re.compile(r"Element name '([^']*)'")


def aim_camera(cam: mujoco.MjvCamera, camera: Camera) -> None:
    """Point a free MuJoCo camera as `camera` says."""
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = camera.lookat
    cam.distance = camera.distance
    cam.azimuth = camera.azimuth_deg
    cam.elevation = camera.elevation_deg


def draw_overlay(scene: mujoco.MjvScene, model: mujoco.MjModel, overlay: Overlay) -> None:
    """Append the overlay's lines and dots to a scene already updated from the data."""
    if overlay.ghost:
        # The kinematic copy becomes a translucent ghost over the dynamic model.
        for i in range(scene.ngeom):
            g = scene.geoms[i]
            if (
                g.objtype == mujoco.mjtObj.mjOBJ_GEOM
                and model.geom_group[g.objid] == GROUP_KINEMATIC
            ):
                g.rgba[3] = 0.45
                g.rgba[:3] = (0.3, 0.85, 1.0)
    eye = np.eye(3).ravel()

    def add(kind: int, size: np.ndarray, pos: np.ndarray, rgba: tuple[float, ...]) -> object:
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(g, kind, size, pos, eye, np.asarray(rgba, np.float32))
        scene.ngeom += 1
        return g

    line = mujoco.mjtGeom.mjGEOM_LINE
    for a, b, rgba in overlay.lines[: scene.maxgeom - scene.ngeom]:
        g = add(line, np.zeros(3), np.zeros(3), rgba)
        mujoco.mjv_connector(g, line, 2.0, np.asarray(a, float), np.asarray(b, float))
    for pos, radius, rgba in overlay.dots[: scene.maxgeom - scene.ngeom]:
        add(mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, radius), np.asarray(pos, float), rgba)


# How deep a part of the dynamic creature may sink into a support before the run ends
# `penetrated`, as a fraction of the part's own size (plus a cloth's half-thickness, its
# flex radius). A trunk part may sink by its smallest half-extent: deeper, its centre is
# past the support's surface. Walking every packaged scene, soft contacts let one sink by
# up to 0.2 of that (0.6 for a spider of twice the mass, whose abdomen rests on the sagging
# thread), while a part dragged into or through a support sinks further on its way: the
# spider's cephalothorax dragged through a 4 cm plate reaches 2.25 of it. A foot is the
# tip of a leg whose segments pass through supports freely (only feet and trunk collide),
# and the dynamic foot lags its kinematic target: a foot is pressed into a branch's or a
# pole's flank, or pulled by its new anchor's constraint through a branch or a post's
# corner, by up to 2.4 cm in normal walking (and so is the last segment, when the legs
# collide). So a foot or a leg segment may sink by 0.6 of that segment's length (3.1-4.1
# cm for the spider's feet), and at least by its diameter: their check catches legs driven
# deep into solids; the trunk's catches a creature dragged into or through anything.
TRUNK_DEPTH = 1.0  # of a trunk part's smallest half-extent
LEG_DEPTH = 0.6  # of a leg segment's length (a foot: of its segment's)


def _allowed_depths(m: mujoco.MjModel, creature_geom: np.ndarray, prefix: str = "") -> np.ndarray:
    """Per geom: the depth (m) a creature geom (its name after `prefix`) may sink into a
    support; inf elsewhere."""
    allowed = np.full(m.ngeom, np.inf)
    round_kinds = {
        int(mujoco.mjtGeom.mjGEOM_SPHERE),
        int(mujoco.mjtGeom.mjGEOM_CAPSULE),
        int(mujoco.mjtGeom.mjGEOM_CYLINDER),
    }
    for g in np.nonzero(creature_geom & (m.geom_contype > 0))[0]:
        name = (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(g)) or "").removeprefix(prefix)
        size = m.geom_size[g]
        # Its smallest half-extent: a radius, or the least of a box's or ellipsoid's three.
        least = float(size[0]) if int(m.geom_type[g]) in round_kinds else float(size.min())
        if name.endswith("_foot"):
            tip = float(np.linalg.norm(m.geom_pos[g]))  # the foot sits at its segment's end
            allowed[g] = max(LEG_DEPTH * tip, 2.0 * least)
        elif "_seg" in name:
            allowed[g] = max(LEG_DEPTH * 2.0 * float(size[1]), 2.0 * least)
        else:
            allowed[g] = TRUNK_DEPTH * least
    return allowed


def _part_name(name: str) -> str:
    """A creature geom's name as a reason reads it: the abdomen, the foot of L1."""
    leg, _, rest = name.partition("_")
    if rest == "foot":
        return f"the foot of {leg}"
    if rest.startswith("seg"):
        return f"segment {rest[3:]} of leg {leg}"
    return f"the {name}"


@dataclass(frozen=True)
class CreatureHandle:
    """One creature's ids in the compiled model, resolved once when it is built."""

    prefix: str  # of its element names ("ant3_"), "" for a lone creature
    root_body: int
    root_qpos: int
    root_dof: int
    # Joint-indexed arrays are (L, J), J the most joints of any leg. Where every leg has J
    # joints the engine's indices are (L, J) too; otherwise they are flat, over the joints
    # that exist, and `joint_mask` (L, J) says which slots those are.
    joint_mask: np.ndarray | None
    joint_qpos: np.ndarray
    joint_dof: np.ndarray
    actuators: np.ndarray
    foot_sites: np.ndarray
    foot_eqs: np.ndarray
    kin_root: int  # mocap ids
    kin_segments: np.ndarray
    app_actuators: np.ndarray  # appendages, flat: every joint of every chain
    app_qpos: np.ndarray
    app_dof: np.ndarray
    seg_bodies: np.ndarray  # trunk segments behind the root
    trunk_actuators: np.ndarray  # (B-1, 2): yaw, pitch
    kin_trunk: np.ndarray
    kin_appendages: np.ndarray
    in_creature: np.ndarray  # (nbody,) bool: the root body and everything under it
    creature_geom: np.ndarray  # (ngeom,) bool
    is_foot_eq: np.ndarray  # (neq,) bool
    allowed_depth: np.ndarray  # (ngeom,) see `_allowed_depths`
    least_allowed: float
    mass: float
    appendage_joint_names: tuple[str, ...]


def _creature_handle(m: mujoco.MjModel, names: ModelNames) -> CreatureHandle:
    """Resolve one creature's names (`names.prefix` before each) to ids."""
    p = names.prefix

    def ids(kind: mujoco.mjtObj, labels: list[str] | tuple[str, ...]) -> np.ndarray:
        return np.array([mujoco.mj_name2id(m, kind, p + n) for n in labels], dtype=int)

    def one(kind: mujoco.mjtObj, label: str) -> int:
        return int(mujoco.mj_name2id(m, kind, p + label))

    L, J = len(names.leg_names), names.n_joints
    legs = names.leg_names
    root_body = one(mujoco.mjtObj.mjOBJ_BODY, "creature")
    root_joint = one(mujoco.mjtObj.mjOBJ_JOINT, "creature_root")
    real = [(n, k) for n, count in zip(legs, names.leg_joints, strict=True) for k in range(count)]
    shape = (L, J) if len(real) == L * J else (len(real),)
    joint_mask: np.ndarray | None = None
    if len(real) != L * J:
        joint_mask = np.arange(J)[None, :] < np.array(names.leg_joints)[:, None]
    joints = ids(mujoco.mjtObj.mjOBJ_JOINT, [f"{n}_j{k}" for n, k in real])
    seg_bodies = ids(mujoco.mjtObj.mjOBJ_BODY, [f"kin_{n}_seg{k}" for n, k in real])
    app_joints = ids(mujoco.mjtObj.mjOBJ_JOINT, names.appendage_joints)
    trunk = names.trunk_segments
    trunk_joints = [f"{n}_{kind}" for n in trunk for kind in ("yaw", "pitch")]
    kin_trunk = ids(mujoco.mjtObj.mjOBJ_BODY, [f"kin_seg_{n}" for n in trunk])
    kin_app = ids(mujoco.mjtObj.mjOBJ_BODY, [f"kin_{n}" for n in names.appendage_segments])
    in_creature = np.zeros(m.nbody, dtype=bool)
    in_creature[root_body] = True
    for b in range(root_body + 1, m.nbody):
        in_creature[b] = in_creature[m.body_parentid[b]]
    creature_geom = in_creature[m.geom_bodyid]
    foot_eqs = ids(mujoco.mjtObj.mjOBJ_EQUALITY, [f"attach_{n}" for n in legs])
    is_foot_eq = np.zeros(m.neq, dtype=bool)
    is_foot_eq[foot_eqs] = True
    allowed = _allowed_depths(m, creature_geom, p)
    return CreatureHandle(
        prefix=p,
        root_body=root_body,
        root_qpos=int(m.jnt_qposadr[root_joint]),
        root_dof=int(m.jnt_dofadr[root_joint]),
        joint_mask=joint_mask,
        joint_qpos=m.jnt_qposadr[joints].reshape(shape),
        joint_dof=m.jnt_dofadr[joints].reshape(shape),
        actuators=ids(mujoco.mjtObj.mjOBJ_ACTUATOR, [f"{n}_j{k}" for n, k in real]).reshape(shape),
        foot_sites=ids(mujoco.mjtObj.mjOBJ_SITE, [f"{n}_foot" for n in legs]),
        foot_eqs=foot_eqs,
        kin_root=int(m.body_mocapid[one(mujoco.mjtObj.mjOBJ_BODY, "kin_root")]),
        kin_segments=m.body_mocapid[seg_bodies].reshape(shape),
        app_actuators=ids(mujoco.mjtObj.mjOBJ_ACTUATOR, names.appendage_joints),
        app_qpos=m.jnt_qposadr[app_joints],
        app_dof=m.jnt_dofadr[app_joints],
        seg_bodies=ids(mujoco.mjtObj.mjOBJ_BODY, [f"seg_{n}" for n in trunk]),
        trunk_actuators=ids(mujoco.mjtObj.mjOBJ_ACTUATOR, trunk_joints).reshape(-1, 2),
        kin_trunk=m.body_mocapid[kin_trunk],
        kin_appendages=m.body_mocapid[kin_app],
        in_creature=in_creature,
        creature_geom=creature_geom,
        is_foot_eq=is_foot_eq,
        allowed_depth=allowed,
        least_allowed=float(allowed.min()),
        mass=float(m.body_mass[in_creature].sum()),
        appendage_joint_names=names.appendage_joints,
    )


class MujocoCreature:
    """One creature of a MuJoCo world, as its controller sees the engine: the creature-facing
    part of the `Backend` protocol acts on this creature's ids (`CreatureHandle`), while the
    supports, the queries (rays, nearest points), stepping and rendering are the world's,
    shared with every other creature. Several can sit in one world, one per controller."""

    engine = "mujoco"
    engine_version = mujoco.__version__

    def __init__(self, world: MujocoBackend, handle: CreatureHandle, index: int) -> None:
        self.world = world
        self.handle = handle
        self.index = index  # among the world's creatures
        self.model, self.data = world.model, world.data
        self.timestep = world.timestep
        self.creature_mass = handle.mass
        self.support_names = world.support_names
        self.appendage_joint_names = handle.appendage_joint_names
        # The world's queries and state, shared (bound once: no extra call in the hot loop).
        self.step = world.step
        self.cast_rays = world.cast_rays
        self.ray_tables = world.ray_tables
        self.foothold_tables = world.foothold_tables
        self.cast_fans = world.cast_fans
        self.nearest_support_points = world.nearest_support_points
        self.to_world = world.to_world
        self.body_poses = world.body_poses
        self.to_local = world.to_local
        self.instability = world.instability
        self.engine_checks = world.engine_checks
        self.contacts = world.contacts
        self.support_state = world.support_state
        self.load_support_state = world.load_support_state
        self.render = world.render
        self.raw_step_rate = world.raw_step_rate
        d = self.data
        self._qpos, self._qvel, self._xmat = d.qpos, d.qvel, d.xmat
        self._site_xpos, self._xpos, self._xquat = d.site_xpos, d.xpos, d.xquat
        self._root_frame = d.xmat[handle.root_body].reshape(3, 3)  # a view, kept current
        self._momentum_tables = (
            d.cvel, d.xipos, d.subtree_com, self.model.body_mass,
            np.flatnonzero(handle.in_creature).astype(np.int64),
            int(self.model.body_rootid[handle.root_body]),
        )  # fmt: skip
        # Each leg's joint slots' qpos columns and actuators (L, J), -1 in a slot it lacks.
        self._joint_slots = self._slots(handle.joint_qpos)
        self._actuator_slots = self._slots(handle.actuators)
        self._read_kernel: Callable[..., Any] | None = None  # kernels/state.py, at first use
        self._support_points = world.support_point_ids
        sites, bodies = self._support_points
        legs, joints = self._joint_slots.shape
        supports = len(sites) + len(bodies)
        self._state_shapes = state_shapes(legs, joints, supports, len(handle.seg_bodies))
        # The control loop's states (`tick_state`): two slabs, taken in turn.
        self._tick_slabs = (StateSlab(self._state_shapes), StateSlab(self._state_shapes))
        self._tick_turn = 0
        # The read's arguments into each (views kept current): gathered once, as each
        # attribute read costs a few tenths of a µs after the engine's steps.
        self._tick_reads = tuple(self._read_arguments(slab) for slab in self._tick_slabs)
        # Its bodies (the root and everything under it, parents first) and the mocap body
        # of each one's kinematic copy (-1 where it has none), for recording whole poses.
        m, p = self.model, handle.prefix
        self._parts = np.nonzero(handle.in_creature)[0]
        self.part_names = tuple(
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(b)) or "" for b in self._parts
        )
        copies = []
        for label in self.part_names:
            own = label.removeprefix(p)
            kin = f"{p}kin_root" if own == "creature" else f"{p}kin_{own}"
            body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, kin)
            copies.append(int(m.body_mocapid[body]) if body >= 0 else -1)
        self._part_mocap = np.array(copies, dtype=int)
        # The parts with a copy, and their copies' mocap rows (resolved once, not per tick).
        self._with_copy = np.flatnonzero(self._part_mocap >= 0)
        self._copy_rows = self._part_mocap[self._with_copy]
        row_of = np.full(m.nmocap, -1, dtype=np.int64)  # mocap id -> its part's row
        row_of[self._copy_rows] = self._with_copy
        if handle.joint_mask is None:
            segments = row_of[handle.kin_segments]
        else:
            segments = np.full(handle.joint_mask.shape, -1, dtype=np.int64)
            segments[handle.joint_mask] = row_of[handle.kin_segments]
        self._copy_part_rows = CopyRows(
            root=int(row_of[handle.kin_root]),
            segments=np.ascontiguousarray(segments, dtype=np.int64),
            appendages=row_of[handle.kin_appendages],
            trunk=row_of[handle.kin_trunk],
        )
        self._part_ids = np.ascontiguousarray(self._parts, dtype=np.int64)

    @property
    def surface_names(self) -> tuple[str, ...]:
        return self.world.surface_names

    def surfaces(self, bodies: np.ndarray, points: np.ndarray) -> np.ndarray:
        return self.world.surfaces(bodies, points)

    def surface_tables(self) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray]:
        return self.world.surface_tables()

    def face_normals(self, surfaces: np.ndarray) -> np.ndarray:
        return self.world.face_normals(surfaces)

    def face_box(self, surface: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
        return self.world.face_box(surface)

    def part_poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """World poses of every body of the creature (`part_names`), (P, 3) and (P, 4)
        w-first, then of their kinematic copies as last posed (NaN where a body has none).
        The dynamic ones are the engine's frames, computed at the start of the last step."""
        d = self.data
        kin_pos = np.full((len(self._parts), 3), np.nan)
        kin_quat = np.full((len(self._parts), 4), np.nan)
        kin_pos[self._with_copy] = d.mocap_pos[self._copy_rows]
        kin_quat[self._with_copy] = d.mocap_quat[self._copy_rows]
        return d.xpos[self._parts], d.xquat[self._parts], kin_pos, kin_quat

    @property
    def copy_rows(self) -> CopyRows:
        return self._copy_part_rows

    def part_pose_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self._xpos, self._xquat, self._part_ids

    @property
    def compiled(self) -> bool:
        return self.world.compiled

    @compiled.setter
    def compiled(self, value: bool) -> None:
        self.world.compiled = value

    @property
    def time(self) -> float:
        return float(self.data.time)

    def close(self) -> None:
        """The world is closed by its owner."""

    # -- state ---------------------------------------------------------------------------
    def read_state(self) -> DynamicState:
        """The state now, in arrays of its own: in one compiled call (kernels/state.py) with
        the kernels on."""
        if not self.world.compiled:
            return self.read_state_reference()
        return self._read_into(StateSlab(self._state_shapes))

    def tick_state(self) -> DynamicState:
        """`read_state` into one of two slabs taken in turn (its arrays valid through the
        next call): views made once, where a compiled call's returned arrays would each be
        boxed anew, about half a microsecond each after the engine's steps."""
        if not self.world.compiled:
            return self.read_state_reference()
        turn = self._tick_turn = self._tick_turn ^ 1
        if self._read_kernel is None:
            self._read_kernel = kernel("state", "read_state")
        self._read_kernel(*self._tick_reads[turn])
        return self._tick_slabs[turn].state(float(self.data.time))

    def _read_into(self, slab: StateSlab) -> DynamicState:
        if self._read_kernel is None:
            self._read_kernel = kernel("state", "read_state")
        self._read_kernel(*self._read_arguments(slab))
        return slab.state(float(self.data.time))

    def _read_arguments(self, slab: StateSlab) -> tuple[Any, ...]:
        """kernels/state.py `read_state`'s arguments, to read the state into `slab`."""
        h = self.handle
        return (
            self._qpos, self._qvel, self._xpos, self._xmat, self._site_xpos, h.root_body,
            h.root_qpos, h.root_dof, self._joint_slots, h.foot_sites, *self._support_points,
            h.seg_bodies, slab.flat,
        )  # fmt: skip

    def read_state_reference(self) -> DynamicState:
        """`read_state` in numpy: the kernel's reference."""
        d, qpos, qvel, h = self.data, self._qpos, self._qvel, self.handle
        r, v = h.root_qpos, h.root_dof
        return DynamicState(
            time=float(d.time),
            root_pos=qpos[r : r + 3].copy(),
            root_quat=qpos[r + 3 : r + 7].copy(),
            root_vel=qvel[v : v + 3].copy(),
            root_up=self.root_up(),
            root_frame=self._root_frame.copy(),
            # A free joint's angular velocity is in the body frame.
            root_spin=qvel[v + 3 : v + 6].copy(),
            joint_q=self._per_leg(qpos[h.joint_qpos]),
            foot_pos=self._site_xpos[h.foot_sites],
            support_pos=self.world.support_positions(),
            segment_pos=self._xpos[h.seg_bodies],
        )

    def root_position(self) -> np.ndarray:
        r = self.handle.root_qpos
        return self.data.qpos[r : r + 3].copy()

    def root_up(self) -> np.ndarray:
        # From the free joint's quaternion: xmat is one step behind it after mj_step.
        r = self.handle.root_qpos + 3
        w, x, y, z = self._qpos[r : r + 4].tolist()
        return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])

    # -- actions -------------------------------------------------------------------------
    def attach_feet(self, legs: np.ndarray, bodies: np.ndarray, local_points: np.ndarray) -> None:
        eqs = self.handle.foot_eqs[legs]
        self.model.eq_obj2id[eqs] = bodies
        self.model.eq_data[eqs, 3:6] = local_points
        self.data.eq_active[eqs] = 1

    def release_feet(self, legs: np.ndarray) -> None:
        self.data.eq_active[self.handle.foot_eqs[legs]] = 0

    def foot_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        m, d = self.model, self.data
        return self.handle.foot_eqs, m.eq_obj2id, m.eq_data, d.eq_active

    def apply_root_force(self, force: np.ndarray) -> None:
        self.world.forces[self.handle.root_body] = force

    def apply_grip_torque(self, torque: np.ndarray, bodies: np.ndarray) -> None:
        # Creatures may grip the same support: the world sums every creature's reactions.
        self.world.grip(self.handle.root_body, torque, self.index, bodies)

    def _per_leg(self, values: np.ndarray) -> np.ndarray:
        """Values read at joint indices, as (L, J) (zero where a leg has fewer joints)."""
        if self.handle.joint_mask is None:
            return values
        out = np.zeros(self.handle.joint_mask.shape + values.shape[1:])
        out[self.handle.joint_mask] = values
        return out

    def _slots(self, ids: np.ndarray) -> np.ndarray:
        """Engine indices at the joints that exist (shaped as the joint indices) as (L, J)
        int64, -1 in a slot a leg does not have."""
        mask = self.handle.joint_mask
        out = np.full(ids.shape if mask is None else mask.shape, -1, dtype=np.int64)
        if mask is None:
            out[:] = ids
        else:
            out[mask] = ids
        return out

    def _real(self, per_leg: np.ndarray) -> np.ndarray:
        """(L, J, ...) values at the joints that exist, shaped as the joint indices."""
        return per_leg if self.handle.joint_mask is None else per_leg[self.handle.joint_mask]

    def set_joint_targets(self, q: np.ndarray) -> None:
        self.world.ctrl[self.handle.actuators] = self._real(q)

    def drive_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        # The arrays `set_joint_targets` and `apply_root_force` write.
        world = self.world
        return world.ctrl, self._actuator_slots, world.forces, int(self.handle.root_body)

    def trunk_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # The arrays `set_trunk_targets` and `apply_segment_forces` write.
        h = self.handle
        actuators = np.ascontiguousarray(h.trunk_actuators, np.int64).reshape(-1, 2)
        bodies = np.ascontiguousarray(h.seg_bodies, np.int64)
        return self.world.ctrl, actuators, self.world.forces, bodies

    def set_appendage_targets(self, q: np.ndarray) -> None:
        self.world.ctrl[self.handle.app_actuators] = q

    def appendage_tables(self) -> tuple[np.ndarray, np.ndarray]:
        # The array `set_appendage_targets` writes, and where.
        return self.world.ctrl, np.ascontiguousarray(self.handle.app_actuators, np.int64)

    def inputs(self) -> EngineInputs:
        d, eqs = self.data, self.handle.foot_eqs
        return EngineInputs(
            joint_targets=self._per_leg(d.ctrl[self.handle.actuators]),
            appendage_targets=d.ctrl[self.handle.app_actuators],
            trunk_targets=d.ctrl[self.handle.trunk_actuators],
            wrenches=d.xfrc_applied.copy(),
            feet_attached=d.eq_active[eqs].astype(bool),
            feet_body=self.model.eq_obj2id[eqs],
            feet_local=self.model.eq_data[eqs, 3:6],
        )

    def load_inputs(self, inputs: EngineInputs) -> None:
        d, eqs = self.data, self.handle.foot_eqs
        d.ctrl[self.handle.actuators] = self._real(inputs.joint_targets)
        d.ctrl[self.handle.app_actuators] = inputs.appendage_targets
        d.ctrl[self.handle.trunk_actuators] = inputs.trunk_targets
        d.xfrc_applied[:] = inputs.wrenches
        torqued = np.flatnonzero(np.any(inputs.wrenches[:, 3:] != 0.0, axis=1))
        self.world.gripped_as_loaded(torqued)
        self.model.eq_obj2id[eqs] = inputs.feet_body
        self.model.eq_data[eqs, 3:6] = inputs.feet_local
        d.eq_active[eqs] = inputs.feet_attached

    def set_creature_pose(
        self,
        root_pos: np.ndarray,
        root_quat: np.ndarray,
        q: np.ndarray,
        appendage_q: np.ndarray | None = None,
    ) -> None:
        d, r = self.data, self.handle.root_qpos
        d.qpos[r : r + 3] = root_pos
        d.qpos[r + 3 : r + 7] = root_quat
        d.qpos[self.handle.joint_qpos] = self._real(q)
        d.qvel[self.handle.root_dof : self.handle.root_dof + 6] = 0.0
        d.qvel[self.handle.joint_dof] = 0.0
        d.ctrl[self.handle.actuators] = self._real(q)
        if appendage_q is not None:
            d.qpos[self.handle.app_qpos] = appendage_q
            d.qvel[self.handle.app_dof] = 0.0
            d.ctrl[self.handle.app_actuators] = appendage_q
        mujoco.mj_forward(self.model, d)
        self.world.moved()

    def set_kinematic_pose(
        self,
        root_pos: np.ndarray,
        root_quat: np.ndarray,
        segment_pos: np.ndarray,
        segment_quat: np.ndarray,
    ) -> None:
        d = self.data
        d.mocap_pos[self.handle.kin_root] = root_pos
        d.mocap_quat[self.handle.kin_root] = root_quat
        d.mocap_pos[self.handle.kin_segments] = self._real(segment_pos)
        d.mocap_quat[self.handle.kin_segments] = self._real(segment_quat)

    def set_kinematic_appendages(self, segment_pos: np.ndarray, segment_quat: np.ndarray) -> None:
        d = self.data
        d.mocap_pos[self.handle.kin_appendages] = segment_pos
        d.mocap_quat[self.handle.kin_appendages] = segment_quat

    def set_trunk_targets(self, q: np.ndarray) -> None:
        self.world.ctrl[self.handle.trunk_actuators] = q

    def apply_segment_forces(self, forces: np.ndarray) -> None:
        self.world.forces[self.handle.seg_bodies] = forces

    def set_kinematic_trunk(self, pos: np.ndarray, quat: np.ndarray) -> None:
        d = self.data
        d.mocap_pos[self.handle.kin_trunk] = pos
        d.mocap_quat[self.handle.kin_trunk] = quat

    # -- measurements --------------------------------------------------------------------
    def support_force(self) -> np.ndarray:
        """Total force (3,) that supports exert on the creature through contacts and feet."""
        d = self.data
        total = np.zeros(3)
        nc = d.ncon
        if nc:
            geoms = d.contact.geom[:nc]
            on1 = self.handle.creature_geom[geoms[:, 0]]
            on2 = self.handle.creature_geom[geoms[:, 1]]
            mine = on1 ^ on2
            if mine.any():
                adr = d.contact.efc_address[:nc][mine]
                frame = d.contact.frame[:nc][mine].reshape(-1, 3, 3)
                local = np.stack([d.efc_force[adr], d.efc_force[adr + 1], d.efc_force[adr + 2]], -1)
                world = (local[:, None] @ frame)[:, 0]  # force geom1 exerts on geom2
                sign = np.where(on2[mine], 1.0, -1.0)
                total += (world * sign[:, None]).sum(axis=0)
        rows = np.nonzero(d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY)[0]
        rows = rows[self.handle.is_foot_eq[d.efc_id[rows]]]
        if len(rows):
            # A connect adds three world-frame rows (x, y, z); the foot is body1.
            total += d.efc_force[rows].reshape(-1, 3).sum(axis=0)
        return total

    def creature_momentum(self) -> np.ndarray:
        """Linear momentum (3,) of the whole creature: mass × centre-of-mass velocity; in one
        compiled call with the kernels on (kernels/record.py), else by the engine's subtree
        velocities."""
        if self.world.compiled:
            return kernel("record", "momentum")(*self.momentum_tables())
        self.world.subtree_velocities()
        return self.creature_mass * self.world.subtree_linvel[self.handle.root_body]

    def momentum_tables(
        self,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        return self._momentum_tables

    def penetration(self) -> Penetration | None:
        """The creature part sunk deepest into a support relative to its allowed depth
        (`_allowed_depths`), if that is exceeded; from this step's contacts, so cheap."""
        worst = self._deepest(None)
        if worst is None or worst[3] <= worst[4]:
            return None
        return self.penetration_at(*worst)

    def deepest_contact(self, floor: float | None = None) -> Penetration | None:
        """The contact between a creature part and a support sunk deepest relative to its
        part's allowed depth, among those deeper than `floor` (default: the least allowed
        depth of any part); None if there is none."""
        worst = self._deepest(floor)
        return None if worst is None else self.penetration_at(*worst)

    def _deepest(self, floor: float | None) -> tuple[int, int, int, float, float] | None:
        """`deepest_contact` as ids: the part's geom, the support's geom and flex, the depth
        and the depth allowed."""
        d = self.data
        nc = d.ncon
        if not nc:
            return None
        dist = d.contact.dist[:nc]
        least = self.handle.least_allowed if floor is None else floor
        deep = np.nonzero(dist < -least)[0]
        if not len(deep):
            return None
        geom = d.contact.geom[:nc][deep]
        mine = (geom >= 0) & self.handle.creature_geom[np.maximum(geom, 0)]
        own = mine[:, 0] ^ mine[:, 1]  # the creature on one side, a support on the other
        if not own.any():
            return None
        side = np.where(mine[:, 0], 0, 1)
        rows = np.arange(len(deep))
        part = geom[rows, side]
        depth = -dist[deep]
        allowed = self.handle.allowed_depth[part].copy()
        flex = d.contact.flex[:nc][deep][rows, 1 - side]
        on_cloth = (geom[rows, 1 - side] < 0) & (flex >= 0)
        allowed[on_cloth] += self.model.flex_radius[flex[on_cloth]]
        ratio = np.where(own, depth / allowed, -np.inf)
        k = int(np.argmax(ratio))
        other = 1 - int(side[k])
        return int(part[k]), int(geom[k, other]), int(flex[k]), float(depth[k]), float(allowed[k])

    def penetration_at(
        self, part: int, support: int, flex: int, depth: float, allowed: float
    ) -> Penetration:
        label = self.world.support_label(support, flex)
        return Penetration(self._geom_label(part), label, depth, allowed, float(self.data.time))

    def _geom_label(self, g: int) -> str:
        name = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"#{g}"
        return _part_name(name.removeprefix(self.handle.prefix))


class MujocoBackend:
    """A MuJoCo world: the supports, the queries on them, stepping and rendering, and its
    creatures (`creatures`, one `MujocoCreature` each, for their controllers). The
    creature-facing methods here act on the first creature: the whole `Backend` of a
    scene with one."""

    engine = "mujoco"
    engine_version = mujoco.__version__

    def __init__(
        self,
        scene: SceneConfig,
        creature: Morphology | CreatureConfig | None = None,  # a file is resolved by compose
        chains: LegChains | None = None,
        crowd: Sequence[tuple[str, Morphology, LegChains]] = (),  # several: mjcf.compose
    ) -> None:
        xml, names = compose(scene, creature, chains, crowd)
        self.xml = xml
        try:
            self.model = mujoco.MjModel.from_xml_string(xml)
        except ValueError as exc:
            message = " ".join(str(exc).replace("Error:", "").split())
            element = _ELEMENT.search(message)
            raise EngineError(message, element.group(1) if element else "") from None
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.timestep = float(m.opt.timestep)

        def ids(kind: mujoco.mjtObj, labels: list[str] | tuple[str, ...]) -> np.ndarray:
            return np.array([mujoco.mj_name2id(m, kind, n) for n in labels], dtype=int)

        self._support_sites = ids(mujoco.mjtObj.mjOBJ_SITE, names.support_sites)
        self._support_xbodies = ids(mujoco.mjtObj.mjOBJ_BODY, names.support_point_bodies)
        self.support_names = (*names.support_bodies, *names.support_point_bodies)
        self._flex_vert_body = [
            m.flex_vertbodyid[m.flex_vertadr[f] : m.flex_vertadr[f] + m.flex_vertnum[f]]
            for f in range(m.nflex)
        ]
        # Each creature's ids, resolved once; one creature's names are unprefixed.
        members = names.crowd or ((names,) if names.leg_names else ())
        handles = [_creature_handle(m, member) for member in members]
        self.creatures = tuple(MujocoCreature(self, h, i) for i, h in enumerate(handles))
        self.has_creature = bool(self.creatures)
        self.creature_mass = float(sum(h.mass for h in handles))  # of them all
        self.appendage_joint_names = handles[0].appendage_joint_names if handles else ()
        in_any = np.zeros(m.nbody, dtype=bool)
        for h in handles:
            in_any |= h.in_creature
        self._in_any_creature = in_any
        # Narrow supports (capsules, cylinders) for nearest-point foothold queries.
        narrow = np.isin(
            m.geom_type, [mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER]
        )
        support = (m.geom_contype & 1).astype(bool) & (m.geom_group == 0)
        self._narrow = np.nonzero(narrow & support)[0]
        # The supports' own joints (every joint outside the creature), keyed so that the
        # same joint is found in the model built without the creature.
        creature_body = self._in_any_creature
        self._support_joints = {}
        for j in range(m.njnt):
            body = int(m.jnt_bodyid[j])
            if creature_body[body] or m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                continue
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
            if not name:
                first = int(np.nonzero(m.jnt_bodyid == body)[0][0])
                name = f"{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, body)}#{j - first}"
            self._support_joints[name] = j
        self._warnings_seen = np.zeros(len(_BAD_WARNINGS), dtype=np.int64)
        # The grips' reactions (kernels/drive.py `grip_wrenches`): the support bodies
        # torqued now (the first `_n_gripped`), and each creature's, -1 after its last,
        # with the share each takes.
        self._gripped = np.zeros(m.nbody, dtype=np.int64)
        self._n_gripped = 0
        feet = max((len(h.foot_sites) for h in handles), default=0)
        self._grip_held = np.full((len(self.creatures), feet), -1, dtype=np.int64)
        self._grip_share = np.zeros((len(self.creatures), 3))
        self._geom_body = m.geom_bodyid.copy()
        seen = _ray_geoms(m).astype(np.int64)
        # The compiled caster (kernels/rays.py) takes the primitive shapes; a support of
        # another shape (a mesh, a height field) leaves every ray to the engine.
        self._ray_shapes_known = bool(np.isin(m.geom_type[seen], _RAY_SHAPES).all())
        self.compiled = True
        # Views into the engine's state (its buffers stay put): each attribute read of
        # MjData makes a new array object, a few hundred ns that the hot loop would pay.
        d = self.data
        self._geom_xpos, self._geom_xmat = d.geom_xpos, d.geom_xmat
        self._site_xpos, self._xpos, self._xmat = d.site_xpos, d.xpos, d.xmat
        self._xquat = d.xquat
        self.subtree_linvel = d.subtree_linvel  # filled by subtree_velocities
        self._warning_counts = d.warning.number  # a view: the engine's own counts
        self._qpos = d.qpos
        # The inputs the controllers write each tick, as views (the buffers stay put).
        self.forces, self._torques = d.xfrc_applied[:, :3], d.xfrc_applied[:, 3:]
        self.ctrl = d.ctrl
        self._grip_kernel: Callable[..., int] | None = None
        # Each creature's free joint: its position and w-first quaternion, one take for all.
        self._root_columns = np.array(
            [h.root_qpos + k for h in handles for k in range(7)], dtype=np.int64
        )
        # The narrow supports' nearest-point geometry (kernels/footholds.py `Narrow`).
        g = self._narrow
        self._narrow_tables = (
            g.astype(np.int64), m.geom_bodyid[g].astype(np.int64), m.geom_size[g, 1].copy(),
            m.geom_size[g, 0].copy(), m.geom_size[g, 0] + m.geom_size[g, 1],
            self._geom_xpos, self._geom_xmat,
        )  # fmt: skip
        # The compiled caster's geometry (kernels/rays.py `Tables`).
        kinds = m.geom_type[seen].astype(np.int32)
        plane = kinds == int(mujoco.mjtGeom.mjGEOM_PLANE)  # unbounded
        self._ray_tables = (
            seen, kinds, m.geom_bodyid[seen].astype(np.int64), m.geom_size[seen].copy(),
            np.where(plane, np.inf, m.geom_rbound[seen]), self._geom_xpos, self._geom_xmat,
        )  # fmt: skip
        # The supports' surfaces (a geom, a box's face), named for the foot-contact record.
        labels = [
            "" if in_any[b] else mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
            for b in range(m.nbody)
        ]
        for f in range(m.nflex):  # a cloth's nodes are its one surface
            flex = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_FLEX, f) or f"flex{f}"
            for b in self._flex_vert_body[f]:
                labels[int(b)] = flex
        self._surfaces = SurfaceTable(
            seen, kinds, m.geom_bodyid[seen].astype(np.int64), m.geom_size[seen].copy(),
            m.geom_rbound[seen].copy(),
            [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, int(g)) or "" for g in seen],
            labels, self._geom_xpos, self._geom_xmat,
        )  # fmt: skip
        self._renderer: mujoco.Renderer | None = None
        self._subtree_fresh = False  # data.subtree_linvel holds the state now
        # For recording whole poses (exporters): the support bodies, and every moving body
        # of the scene that is no creature's and no cloth node (boards, rope, rods, blades).
        self._support_body_ids = np.concatenate(
            [m.site_bodyid[self._support_sites], self._support_xbodies]
        ).astype(int)
        flex_bodies = np.zeros(m.nbody, dtype=bool)
        flex_bodies[m.flex_vertbodyid] = True
        moving = (m.body_weldid != 0) & (m.body_mocapid < 0) & ~in_any & ~flex_bodies
        moving[0] = False
        self._scenery = np.nonzero(moving)[0]
        self.scenery_names = tuple(
            mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(b)) or f"body{b}"
            for b in self._scenery
        )
        self.cloth_node_count = int(m.nflexvert)
        self._gravity = m.opt.gravity.copy()  # as built: a wind's field is added to it
        mujoco.mj_forward(m, self.data)

    # -- stepping and state --------------------------------------------------------------
    def step(self, n: int) -> None:
        mujoco.mj_step(self.model, self.data, nstep=n)
        self._subtree_fresh = False

    def moved(self) -> None:
        """The state was set from outside the steps: what was computed from it is stale."""
        self._subtree_fresh = False

    def subtree_velocities(self) -> None:
        """The engine's subtree velocities (every creature's momentum) of the state now,
        computed once however many creatures ask."""
        if not self._subtree_fresh:
            mujoco.mj_subtreeVel(self.model, self.data)
            self._subtree_fresh = True

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def support_point_ids(self) -> tuple[np.ndarray, np.ndarray]:
        """The sites, then the bodies, whose positions are the supports' reference points
        (`support_positions`)."""
        return self._support_sites, self._support_xbodies

    def support_positions(self) -> np.ndarray:
        if not len(self._support_xbodies):  # most scenes: one read, no joining
            return self._site_xpos[self._support_sites]
        return np.concatenate(
            [self._site_xpos[self._support_sites], self._xpos[self._support_xbodies]]
        )

    # -- queries -------------------------------------------------------------------------
    @property
    def compiled_rays(self) -> bool:
        """Rays by the compiled caster: kernels on, and every support a shape it takes."""
        return self.compiled and self._ray_shapes_known

    def cast_rays(
        self,
        origins: np.ndarray,
        directions: np.ndarray,
        max_distance: float,
        cloth: bool = True,
    ) -> RayHits:
        """Rays that see supports only (groups 0 and 1), never the creature or its copy,
        and the cloths (flexes) unless `cloth` is false. All in one call of the compiled
        caster (kernels/rays.py), or one engine call per ray (`compiled_rays` false)."""
        # C-ordered and writable, as the compiled caster was built for (a broadcast array
        # of one ray is read-only: a type of its own, compiled anew).
        origins = np.require(origins, np.float64, ("C", "W"))
        directions = np.require(directions, np.float64, ("C", "W"))
        tables = self.ray_tables(cloth)
        if tables is not None:
            found, body, point, normal = kernel("rays", "hits")(
                origins, directions, tables, max_distance
            )
            return RayHits(found, body, point, normal)
        found, body, normal = self._rays(origins, directions, max_distance)
        miss = found < 0.0
        found[miss] = np.inf
        if cloth and self._flex_vert_body:
            self._cast_at_flexes(
                origins, directions[:, None], max_distance, found[:, None], body[:, None],
                normal[:, None],
            )  # fmt: skip
            miss = ~np.isfinite(found)
        point = origins + directions * np.where(miss, 0.0, found)[:, None]
        return RayHits(found, body, point, normal)

    def ray_tables(self, cloth: bool = True) -> tuple[np.ndarray, ...] | None:
        """The supports' geometry the compiled queries read (kernels/rays.py `Tables`), or
        None where they cannot answer: kernels off, a shape the caster does not take, or a
        cloth to be seen (`cloth`), which only the engine's rays see."""
        if not self.compiled_rays or (cloth and self._flex_vert_body):
            return None
        return self._ray_tables

    def foothold_tables(self) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]] | None:
        """The geometry the compiled foothold search reads (kernels/footholds.py): the
        caster's (cloths seen) and the narrow supports'; None as `ray_tables`."""
        tables = self.ray_tables()
        return None if tables is None else (tables, self._narrow_tables)

    def cast_fans(
        self, origins: np.ndarray, directions: np.ndarray, max_distance: float
    ) -> RayHits:
        """Fans of rays, K from each of N origins (`directions` (N, K, 3)): hits (N, K)."""
        n, k = directions.shape[:2]
        origins = np.ascontiguousarray(origins, dtype=float)
        flat = np.ascontiguousarray(directions, dtype=float).reshape(n * k, 3)
        found, body, normal = self._rays(np.repeat(origins, k, axis=0), flat, max_distance)
        dist = np.where(found >= 0.0, found, np.inf).reshape(n, k)
        body, normal = body.reshape(n, k), normal.reshape(n, k, 3)
        if self._flex_vert_body:
            self._cast_at_flexes(origins, directions, max_distance, dist, body, normal)
        reached = np.where(np.isfinite(dist), dist, 0.0)
        point = origins[:, None] + directions * reached[..., None]
        return RayHits(dist, body, point, normal)

    def _rays(
        self, origins: np.ndarray, directions: np.ndarray, max_distance: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rays against the supports' geoms: distance (-1 for a miss, or beyond
        `max_distance`), body hit (0 for a miss) and face normal (zero for a miss)."""
        tables = self.ray_tables(cloth=False)  # a cloth's rays are added by the caller
        if tables is not None:
            found: np.ndarray
            found, body, normal = kernel("rays", "cast")(origins, directions, tables, max_distance)
            return found, body, normal
        return self.engine_rays(origins, directions, max_distance)

    def engine_rays(
        self, origins: np.ndarray, directions: np.ndarray, max_distance: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """`_rays` by the engine, one `mj_multiRay` call per ray: the compiled caster's
        reference, and the caster for shapes it does not take."""
        n = len(origins)
        geom = np.empty(n, dtype=np.int32)
        found = np.empty(n)
        normal = np.empty((n, 3))
        m, d = self.model, self.data
        for i in range(n):
            mujoco.mj_multiRay(
                m, d, origins[i], directions[i], _RAY_GROUPS, 1, -1, geom[i : i + 1],
                found[i : i + 1], normal[i], 1, max_distance,
            )  # fmt: skip
        miss = (found < 0.0) | (found > max_distance)
        found[miss] = -1.0
        body = self._geom_body[geom]  # a miss's geom is -1: fixed below
        body[miss] = 0
        normal[miss] = 0.0
        return found, body, normal

    def _cast_at_flexes(
        self,
        origins: np.ndarray,
        directions: np.ndarray,
        max_distance: float,
        dist: np.ndarray,
        body: np.ndarray,
        normal: np.ndarray,
    ) -> None:
        """Rays do not see flexes (cloth): each needs its own ray. A hit nearer than what
        the rays found replaces it, and belongs to the nearest node's body."""
        m, d = self.model, self.data
        vert = np.zeros(1, dtype=np.int32)
        one_normal = np.zeros(3)
        n, k = dist.shape
        for f, vert_body in enumerate(self._flex_vert_body):
            for i in range(n):
                for j in range(k):
                    x = mujoco.mj_rayFlex(
                        m, d, 0, True, True, True, False, f, origins[i], directions[i, j],
                        vert, one_normal,
                    )  # fmt: skip
                    if 0.0 <= x <= max_distance and x < dist[i, j]:
                        dist[i, j] = x
                        body[i, j] = vert_body[vert[0]]
                        # A cloth has two faces: the one the ray meets faces it.
                        flip = -1.0 if one_normal @ directions[i, j] > 0.0 else 1.0
                        normal[i, j] = flip * one_normal

    def nearest_support_points(
        self, points: np.ndarray, max_distance: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nearest surface points of narrow supports (capsules, cylinders: threads, rods,
        blades) to `points` (N, 3): (found (N,), surface point (N, 3), body (N,)); the point
        and body are meaningful where found (within `max_distance`). Compiled
        (kernels/footholds.py `nearest`) with the kernels on."""
        n = len(points)
        if len(self._narrow) == 0:
            return np.zeros(n, bool), points.copy(), np.zeros(n, int)
        if self.compiled:
            found, surface, body = kernel("footholds", "nearest")(
                np.ascontiguousarray(points, np.float64), float(max_distance), self._narrow_tables
            )
            return found, surface, body
        g = self._narrow
        d = self.data
        axis = d.geom_xmat[g].reshape(-1, 3, 3)[:, :, 2]
        half = self.model.geom_size[g, 1]
        radius = self.model.geom_size[g, 0]
        a = d.geom_xpos[g] - axis * half[:, None]
        ab = 2.0 * axis * half[:, None]
        rel = points[:, None, :] - a[None]  # (N, G, 3)
        t = clamp((rel * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
        closest = a[None] + t[..., None] * ab[None]
        off = points[:, None, :] - closest
        dist = np.sqrt((off * off).sum(-1))
        best = np.argmin(dist - radius[None], axis=1)
        rows = np.arange(n)
        gap = dist[rows, best]
        toward = off[rows, best] / np.maximum(gap, 1e-12)[:, None]
        surface = closest[rows, best] + toward * radius[best][:, None]
        found = gap - radius[best] <= max_distance
        return found, surface, self.model.geom_bodyid[g[best]]

    def body_poses(self) -> tuple[np.ndarray, np.ndarray]:
        return self._xpos, self._xmat

    def to_world(self, bodies: np.ndarray, local_points: np.ndarray) -> np.ndarray:
        d = self.data
        R = d.xmat[bodies].reshape(-1, 3, 3)
        return d.xpos[bodies] + (R @ local_points[..., None])[..., 0]

    def to_local(self, bodies: np.ndarray, world_points: np.ndarray) -> np.ndarray:
        d = self.data
        R = d.xmat[bodies].reshape(-1, 3, 3)
        return ((world_points - d.xpos[bodies])[:, None] @ R)[:, 0]

    # -- disturbances (skitter/disturbances.py) ------------------------------------------
    def body_id(self, name: str) -> int:
        """The engine id of the body named `name`, or -1: resolved once, when a disturbance
        is set up."""
        return int(mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name))

    def push(self, body: int, impulse: np.ndarray) -> None:
        """Give body `body` the impulse `impulse` (N·s, world frame) at its centre of mass,
        at once: the generalized velocities change by M⁻¹ Jᵀ impulse (J the Jacobian of
        its centre of mass), the velocity change a force impulse/dt over one step of
        length dt → 0 gives the joints' tree before any constraint answers. So the linear
        momentum of the whole creature (or of whatever tree the body is in) changes by the
        impulse exactly; its feet's constraints and contacts answer from the next step on.
        The derived quantities are brought up to the pushed state."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)  # the mass matrix and Jacobian of the state now
        jac = np.zeros((3, m.nv))
        mujoco.mj_jacBodyCom(m, d, jac, None, body)
        dq = np.zeros((1, m.nv))  # one right-hand side
        mujoco.mj_solveM(m, d, dq, (jac.T @ np.asarray(impulse, float))[None, :])
        d.qvel += dq[0]
        mujoco.mj_forward(m, d)
        self.moved()

    def set_field(self, acceleration: np.ndarray) -> None:
        """Accelerate every moving body by `acceleration` (m/s², world) beside gravity: a
        uniform force field, m·a on each body (a wind, `disturbances.py`). Zero restores
        gravity exactly."""
        self.model.opt.gravity[:] = self._gravity + np.asarray(acceleration, float)

    def anchor(self, support: str) -> tuple[int, np.ndarray]:
        """The mocap row of the anchor a support named `support` hangs from when shaken
        (`mjcf._shaken_base`), and its rest position; (-1, zeros) where there is none."""
        body = self.body_id(f"{support}_anchor")
        row = int(self.model.body_mocapid[body]) if body >= 0 else -1
        rest = self.model.body_pos[body].copy() if row >= 0 else np.zeros(3)
        return row, rest

    def move_anchor(self, row: int, position: np.ndarray) -> None:
        """Put a shaken support's anchor (`anchor`) at `position`; its constraints drag the
        support after it in the next steps."""
        self.data.mocap_pos[row] = position

    # -- whole poses, for exporters ------------------------------------------------------
    def support_quats(self) -> np.ndarray:
        """(S, 4) w-first: the orientation of each support body (`support_names`)."""
        return self._xquat.take(self._support_body_ids, axis=0)

    def scenery_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """(M, 3), (M, 4): every moving scene body's pose (`scenery_names`)."""
        return self._xpos.take(self._scenery, axis=0), self._xquat.take(self._scenery, axis=0)

    def cloth_nodes(self) -> np.ndarray:
        """(N, 3): every cloth node's position, the flexes' vertices in order."""
        return self.data.flexvert_xpos

    def record_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every body's world position (nbody, 3) and w-first quaternion (nbody, 4) and the
        cloth's nodes (N, 3), views the engine keeps current; the support bodies' rows in
        them (S,: `support_quats`) and the moving scenery's (M,: `scenery_poses`)."""
        d = self.data
        return d.xpos, d.xquat, self._support_body_ids, self._scenery, d.flexvert_xpos

    @property
    def surface_names(self) -> tuple[str, ...]:
        return self._surfaces.names

    def surfaces(self, bodies: np.ndarray, points: np.ndarray) -> np.ndarray:
        return self._surfaces.of(bodies, points, self.compiled)

    def surface_tables(self) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray]:
        surfaces = self._surfaces
        return surfaces.tables, surfaces.xpos, surfaces.xmat

    def face_normals(self, surfaces: np.ndarray) -> np.ndarray:
        return self._surfaces.face_normals(surfaces)

    def face_box(self, surface: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
        return self._surfaces.face_box(surface)

    def shapes(self) -> SceneShapes:
        """The model's shapes as plain data (`backend.shapes`)."""
        return describe(self.model)

    @property
    def part_names(self) -> tuple[str, ...]:
        return self.creatures[0].part_names if self.creatures else ()

    def part_poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.creatures[0].part_poses()

    @property
    def copy_rows(self) -> CopyRows:
        return self.creatures[0].copy_rows

    def part_pose_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.creatures[0].part_pose_tables()

    # -- the first creature's, for a scene with one (`creatures` for each) ---------------
    def read_state(self) -> DynamicState:
        return self.creatures[0].read_state()

    def tick_state(self) -> DynamicState:
        return self.creatures[0].tick_state()

    def root_position(self) -> np.ndarray:
        return self.creatures[0].root_position()

    def root_up(self) -> np.ndarray:
        return self.creatures[0].root_up()

    def attach_feet(self, legs: np.ndarray, bodies: np.ndarray, local_points: np.ndarray) -> None:
        self.creatures[0].attach_feet(legs, bodies, local_points)

    def release_feet(self, legs: np.ndarray) -> None:
        self.creatures[0].release_feet(legs)

    def apply_root_force(self, force: np.ndarray) -> None:
        self.creatures[0].apply_root_force(force)

    def apply_grip_torque(self, torque: np.ndarray, bodies: np.ndarray) -> None:
        self.creatures[0].apply_grip_torque(torque, bodies)

    def set_joint_targets(self, q: np.ndarray) -> None:
        self.creatures[0].set_joint_targets(q)

    def drive_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        return self.creatures[0].drive_tables()

    def foot_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.creatures[0].foot_tables()

    def trunk_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.creatures[0].trunk_tables()

    def set_appendage_targets(self, q: np.ndarray) -> None:
        self.creatures[0].set_appendage_targets(q)

    def appendage_tables(self) -> tuple[np.ndarray, np.ndarray]:
        return self.creatures[0].appendage_tables()

    def inputs(self) -> EngineInputs:
        return self.creatures[0].inputs()

    def load_inputs(self, inputs: EngineInputs) -> None:
        self.creatures[0].load_inputs(inputs)

    def set_creature_pose(
        self,
        root_pos: np.ndarray,
        root_quat: np.ndarray,
        q: np.ndarray,
        appendage_q: np.ndarray | None = None,
    ) -> None:
        self.creatures[0].set_creature_pose(root_pos, root_quat, q, appendage_q)

    def set_kinematic_pose(
        self,
        root_pos: np.ndarray,
        root_quat: np.ndarray,
        segment_pos: np.ndarray,
        segment_quat: np.ndarray,
    ) -> None:
        self.creatures[0].set_kinematic_pose(root_pos, root_quat, segment_pos, segment_quat)

    def set_kinematic_appendages(self, segment_pos: np.ndarray, segment_quat: np.ndarray) -> None:
        self.creatures[0].set_kinematic_appendages(segment_pos, segment_quat)

    def set_trunk_targets(self, q: np.ndarray) -> None:
        self.creatures[0].set_trunk_targets(q)

    def apply_segment_forces(self, forces: np.ndarray) -> None:
        self.creatures[0].apply_segment_forces(forces)

    def set_kinematic_trunk(self, pos: np.ndarray, quat: np.ndarray) -> None:
        self.creatures[0].set_kinematic_trunk(pos, quat)

    def support_force(self) -> np.ndarray:
        return self.creatures[0].support_force()

    def creature_momentum(self) -> np.ndarray:
        return self.creatures[0].creature_momentum()

    def momentum_tables(
        self,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        return self.creatures[0].momentum_tables()

    def root_poses(self) -> np.ndarray:
        """(C, 7): each creature's root position and w-first quaternion, in one read."""
        return self._qpos.take(self._root_columns).reshape(-1, 7)

    def penetration(self) -> Penetration | None:
        return self.creatures[0].penetration() if self.creatures else None

    def deepest_contact(self, floor: float | None = None) -> Penetration | None:
        return self.creatures[0].deepest_contact(floor) if self.creatures else None

    def penetration_at(
        self, part: int, support: int, flex: int, depth: float, allowed: float
    ) -> Penetration:
        return self.creatures[0].penetration_at(part, support, flex, depth, allowed)

    # -- grips shared by the creatures -----------------------------------------------------
    def grip(self, root: int, torque: np.ndarray, index: int, bodies: np.ndarray) -> None:
        """Creature `index` torques its root `root` by `torque`, and the support bodies of
        `bodies` (its planted feet's; the world's own, 0, takes nothing) each by an equal
        share of the reaction, replacing its previous grip; the supports' torques are the
        sum over the creatures gripping them. In one compiled call with the kernels on."""
        if self.compiled:
            if self._grip_kernel is None:
                self._grip_kernel = kernel("drive", "grip_wrenches")
            self._n_gripped = self._grip_kernel(
                self._torques, self._gripped, self._n_gripped, root, torque, index, bodies,
                self._grip_held, self._grip_share,
            )  # fmt: skip
            return
        # The kernel's numpy reference.
        held = bodies[bodies > 0]
        self._grip_share[index] = -torque / len(bodies) if len(held) else torque
        self._grip_held[index] = -1
        self._grip_held[index, : len(held)] = held
        torques = self._torques
        torques[self._gripped[: self._n_gripped]] = 0.0
        torques[root] = torque
        n = 0
        for mine, share in zip(self._grip_held, self._grip_share, strict=True):
            mine = mine[mine >= 0]
            np.add.at(torques, mine, share)  # np.add.at: two feet may grip the same body
            self._gripped[n : n + len(mine)] = mine
            n += len(mine)
        self._n_gripped = n

    def gripped_as_loaded(self, torqued: np.ndarray) -> None:
        """After `load_inputs`: the support bodies torqued now hold the grips' reactions."""
        gripped = torqued[~self._in_any_creature[torqued]]
        self._gripped[: len(gripped)] = gripped
        self._n_gripped = len(gripped)
        self._grip_held[:] = -1
        self._grip_share[:] = 0.0

    def instability(self) -> str | None:
        """The engine's newest instability warning since the last call, or a non-finite
        state, as a sentence; None while the simulation holds."""
        d = self.data
        counts = self._warning_counts[_BAD_WARNING_IDS]  # a copy (fancy indexing)
        if (counts > self._warnings_seen).any():
            grew = np.nonzero(counts > self._warnings_seen)[0]
            self._warnings_seen[:] = counts  # in place: engine_checks reads this array
            w = _BAD_WARNINGS[int(grew[0])]
            return self._warning_text(w, int(d.warning.lastinfo[int(w)]))
        self._warnings_seen[:] = counts
        # MuJoCo flags (and resets) a non-finite or exploding state itself; this catches
        # what slips between its checks (one sum: a NaN or an overflow anywhere shows).
        if not math.isfinite(float(d.qpos.sum()) + float(d.qvel.sum())):
            return "non-finite state"
        return None

    def engine_checks(self) -> EngineChecks:
        m = self.model
        creature_of = np.full(m.ngeom, -1, dtype=np.int64)
        allowed = np.ones(m.ngeom)
        for i, c in enumerate(self.creatures):
            mine = c.handle.creature_geom
            creature_of[mine] = i
            allowed[mine] = c.handle.allowed_depth[mine]
        d = self.data
        return EngineChecks(
            qpos=self._qpos,
            qvel=d.qvel,
            warnings=self._warning_counts,
            bad=_BAD_WARNING_IDS.astype(np.int64),
            seen=self._warnings_seen,
            creature_of=creature_of,
            allowed_depth=allowed,
            flex_radius=np.ascontiguousarray(m.flex_radius, dtype=np.float64),
            root_columns=self._root_columns,
        )

    def contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = self.data.contact
        return c.dist, c.geom, c.flex

    def _warning_text(self, warning: mujoco.mjtWarning, info: int) -> str:
        """The engine's warning, with the actuator or joint it names spelled out."""
        m = self.model
        text = mujoco.mju_warningText(warning, info).split(". The simulation")[0]
        where = ""
        if warning == mujoco.mjtWarning.mjWARN_BADCTRL and 0 <= info < m.nu:
            where = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, info) or ""
        elif _is_dof_warning(warning) and 0 <= info < m.nv:
            joint = int(m.dof_jntid[info])
            where = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, joint) or ""
        name = f" ({where})" if where else ""
        return f"engine instability: {text}{name} at t = {self.data.time:.3f} s"

    def support_label(self, g: int, flex: int) -> str:
        m = self.model
        if g < 0:
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_FLEX, flex) or f"#{flex}"
            return f"cloth {name}"
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if m.geom_bodyid[g] == 0:
            return "the ground" if name == "ground" else f"terrain {name or f'#{g}'}"
        return name or mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g]))

    def support_state(self) -> SupportState:
        m, d = self.model, self.data
        qpos = {
            n: d.qpos[m.jnt_qposadr[j] : m.jnt_qposadr[j] + 1].copy()
            for n, j in self._support_joints.items()
        }
        qvel = {
            n: d.qvel[m.jnt_dofadr[j] : m.jnt_dofadr[j] + 1].copy()
            for n, j in self._support_joints.items()
        }
        return SupportState(qpos, qvel, self.support_positions())

    def load_support_state(self, state: SupportState) -> None:
        m, d = self.model, self.data
        for name, j in self._support_joints.items():
            d.qpos[m.jnt_qposadr[j]] = state.qpos[name][0]
            d.qvel[m.jnt_dofadr[j]] = state.qvel[name][0]
        mujoco.mj_forward(m, d)
        self.moved()

    # -- output --------------------------------------------------------------------------
    def render(
        self,
        camera: Camera,
        width: int,
        height: int,
        show_creature: bool = True,
        overlay: Overlay | None = None,
    ) -> np.ndarray:
        if self._renderer is None or (self._renderer.width, self._renderer.height) != (
            width,
            height,
        ):
            if self._renderer is not None:
                self._renderer.close()
            self._renderer = mujoco.Renderer(self.model, height, width)
            self._cam = mujoco.MjvCamera()
            self._opt = mujoco.MjvOption()
            self._opt.geomgroup[GROUP_DYNAMIC] = 0
            self._opt.sitegroup[:] = 0
            self._opt.geomgroup[GROUP_SCENERY] = 1
        ghost = overlay is not None and overlay.ghost
        self._opt.geomgroup[GROUP_KINEMATIC] = int(show_creature)
        self._opt.geomgroup[GROUP_DYNAMIC] = int(show_creature and ghost)
        aim_camera(self._cam, camera)
        # Mocap poses written since the last step reach the body frames only here.
        mujoco.mj_kinematics(self.model, self.data)
        self._renderer.update_scene(self.data, camera=self._cam, scene_option=self._opt)
        if overlay is not None:
            draw_overlay(self._renderer.scene, self.model, overlay)
        return self._renderer.render()

    def raw_step_rate(self, steps: int) -> float:
        """Steps per second of the engine alone on this model, from the current state."""
        m = self.model
        d = mujoco.MjData(m)
        mujoco.mj_copyData(d, m, self.data)
        chunk = 100
        start = time.perf_counter()
        for _ in range(steps // chunk):
            mujoco.mj_step(m, d, nstep=chunk)
        return (steps // chunk) * chunk / (time.perf_counter() - start)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
