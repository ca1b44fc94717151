"""The small typed boundary between the controller and a physics engine.

The controller (gait, IK, posture, PID) is plain numpy and sees the engine only through
`Backend`. MuJoCo implements it today; Bullet, the paper's engine, will be a second module
implementing the same protocol.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np

from skitter.backend.shapes import SceneShapes
from skitter.slabs import slab_views
from skitter.units import length

__all__ = [
    "Backend",
    "Camera",
    "CopyRows",
    "DynamicState",
    "EngineChecks",
    "EngineInputs",
    "Penetration",
    "RayHits",
    "StateSlab",
    "SupportState",
    "World",
    "state_shapes",
]


class DynamicState(NamedTuple):
    """The creature's state read from the engine at a control tick (`Backend.read_state`).
    A named tuple, made every tick at a fifth of a frozen dataclass's cost (`tick_state`'s
    arrays are the backend's own, valid through its next call)."""

    time: float
    root_pos: np.ndarray  # (3,)
    root_quat: np.ndarray  # (4,) w-first
    root_vel: np.ndarray  # (3,) linear velocity, world frame
    root_up: np.ndarray  # (3,) the root's local z axis in the world
    root_frame: np.ndarray  # (3, 3) the root's axes in the world, as columns
    root_spin: np.ndarray  # (3,) angular velocity in the root's frame (the free joint's)
    joint_q: np.ndarray  # (L, J)
    foot_pos: np.ndarray  # (L, 3) dynamic foot tips
    support_pos: np.ndarray  # (S, 3) reference point of each moving support body
    segment_pos: np.ndarray  # (B-1, 3) the joint of each trunk segment behind the root

    @property
    def root_angvel(self) -> np.ndarray:
        """(3,) angular velocity, world frame: made when read (only the grip reads it), as
        the product costs a cold BLAS call, about 10 µs a tick, in the loop."""
        return self.root_frame @ self.root_spin


def state_shapes(
    legs: int, joints: int, supports: int, segments: int
) -> tuple[tuple[int, ...], ...]:
    """The shapes of a `DynamicState`'s arrays, in its order (after `time`)."""
    L = legs
    return ((3,), (4,), (3,), (3,), (3, 3), (3,), (L, joints), (L, 3), (supports, 3), (segments, 3))


class StateSlab:
    """A `DynamicState`'s arrays as views of one flat array, made once: a compiled read
    writes the flat array (kernels/state.py), and no array is made a tick."""

    def __init__(self, shapes: tuple[tuple[int, ...], ...]) -> None:
        self.flat, self.views = slab_views(shapes)

    def state(self, time: float) -> DynamicState:
        return DynamicState(time, *self.views)


@dataclass(frozen=True)
class RayHits:
    # (N,) per ray, or (N, K) for fans of rays
    distance: np.ndarray  # metres along the ray; inf where nothing was hit
    body: np.ndarray  # int, the touched support body (0 = the static world)
    point: np.ndarray  # (..., 3) world hit points
    normal: np.ndarray  # (..., 3) outward normals at the hits (a cloth's: toward the ray)


@dataclass(frozen=True)
class Penetration:
    """A part of the dynamic creature found inside a support, deeper than it may be."""

    part: str  # e.g. "the abdomen", "the foot of L1"
    support: str  # e.g. "terrain ramp", "the ground", "board3"
    depth: float  # metres
    threshold: float  # metres: the depth allowed for that part
    time: float  # simulated seconds

    @property
    def reason(self) -> str:
        return (
            f"{self.part} is {length(self.depth)} inside {self.support} "
            f"at t={self.time:.2f} s (allowed {length(self.threshold)})"
        )


@dataclass(frozen=True)
class SupportState:
    """Positions and velocities of the supports' own joints, keyed by joint name."""

    qpos: dict[str, np.ndarray]
    qvel: dict[str, np.ndarray]
    support_pos: np.ndarray  # (S, 3)


@dataclass(frozen=True)
class EngineInputs:
    """Everything the controller has set on the engine that the next physics steps read:
    the joint targets, the force and torque applied to each body (the body force, the grip
    and its reactions on the supports) and each foot's attachment. `Backend.inputs()` takes
    a copy; `Backend.load_inputs()` puts one back (the bench's replay). With several
    creatures each has its own; the wrenches are every body's, the world's, in each."""

    joint_targets: np.ndarray  # (L, J)
    wrenches: np.ndarray  # (B, 6) force then torque on each engine body, world frame
    feet_attached: np.ndarray  # (L,) bool
    feet_body: np.ndarray  # (L,) int: the support body each foot's constraint holds it to
    feet_local: np.ndarray  # (L, 3) its anchor in that body's frame
    appendage_targets: np.ndarray  # (N,) every appendage joint's target, flat
    trunk_targets: np.ndarray  # (B-1, 2) each trunk segment's yaw and pitch targets


@dataclass(frozen=True)
class EngineChecks:
    """What the run's checks read of the engine after each period (`World.engine_checks`):
    views the engine keeps current, and the tables to read them with. kernels/status.py
    reads them; `World.instability` and `Backend.penetration` are its reference."""

    qpos: np.ndarray  # (nq,)
    qvel: np.ndarray  # (nv,)
    warnings: np.ndarray  # (number of engine warnings,) the engine's counts
    bad: np.ndarray  # the warnings that end a run
    seen: np.ndarray  # (len(bad),) their counts at the last check (World.instability)
    creature_of: np.ndarray  # (ngeom,) the creature each geom is part of, -1 for none
    allowed_depth: np.ndarray  # (ngeom,) how deep a creature's geom may sink
    flex_radius: np.ndarray  # (nflex,) a cloth's thickness, added to what may sink in it
    root_columns: np.ndarray  # (7 W,) each creature's free joint in qpos (World.root_poses)


@dataclass(frozen=True)
class CopyRows:
    """Where each body of the kinematic copy goes among the creature's parts
    (`Backend.part_names`): the part row of the root's copy, of each leg segment's (L, J),
    of each appendage segment's and each trunk segment's (in the orders the copy is posed
    in), -1 where a part has none (a shorter leg's padding)."""

    root: int
    segments: np.ndarray  # (L, J) int
    appendages: np.ndarray  # (A,) int
    trunk: np.ndarray  # (B-1,) int


@dataclass(frozen=True)
class Camera:
    lookat: np.ndarray  # (3,)
    distance: float
    azimuth_deg: float
    elevation_deg: float


class Backend(Protocol):
    engine: str  # e.g. "mujoco"
    engine_version: str
    timestep: float
    creature_mass: float  # kg, 0 without a creature
    support_names: tuple[str, ...]
    appendage_joint_names: tuple[str, ...]  # flat, the order of every appendage array
    # The arithmetic of queries, and the controller's, by the compiled kernels (skitter/
    # kernels), or false by their numpy references; per simulation (scene `sim.kernels`).
    compiled: bool

    def step(self, n: int) -> None: ...

    @property
    def time(self) -> float:
        """Simulated seconds."""
        ...

    def read_state(self) -> DynamicState: ...

    def tick_state(self) -> DynamicState:
        """`read_state` for the control loop (`Simulation.control_tick`, once a tick): its
        arrays may be the backend's own, valid through the next call; copy what is kept."""
        ...

    def root_position(self) -> np.ndarray: ...

    def root_up(self) -> np.ndarray:
        """The dynamic root's up axis (its local z) in the world, now."""
        ...

    def cast_rays(
        self,
        origins: np.ndarray,
        directions: np.ndarray,
        max_distance: float,
        cloth: bool = True,
    ) -> RayHits:
        """One ray per origin; `cloth=False` looks past cloths (flexes), which a foot
        presses aside rather than passes through."""
        ...

    def ray_tables(self, cloth: bool = True) -> tuple[np.ndarray, ...] | None:
        """The supports' geometry for the compiled queries, or None where the backend
        cannot give it (`cloth`: cloths must be seen)."""
        ...

    def foothold_tables(self) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]] | None:
        """The supports' geometry for the compiled foothold search, or None where the
        backend cannot give it."""
        ...

    def cast_fans(
        self, origins: np.ndarray, directions: np.ndarray, max_distance: float
    ) -> RayHits:
        """K rays from each of N origins, `directions` (N, K, 3): hits shaped (N, K)."""
        ...

    def nearest_support_points(
        self, points: np.ndarray, max_distance: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    @property
    def surface_names(self) -> tuple[str, ...]:
        """The supports' surfaces: each geom, a box's every face (`wall:+x`), a cloth."""
        ...

    def surfaces(self, bodies: np.ndarray, points: np.ndarray) -> np.ndarray:
        """(N,) the surface (index into `surface_names`) each world point of `points` on its
        body of `bodies` lies on; -1 on a body that is no support."""
        ...

    def surface_tables(self) -> tuple[tuple[np.ndarray, ...], np.ndarray, np.ndarray]:
        """What `surfaces` reads, for a compiled kernel to read: the surfaces' table
        (kernels/surfaces.py `surfaces_of`'s) and the engine's geoms' poses (G, 3), (G, 9)
        (live)."""
        ...

    def face_normals(self, surfaces: np.ndarray) -> np.ndarray:
        """(N, 3) the world outward normal of each of `surfaces` that is a box's face; NaN
        for any other surface, or none (-1)."""
        ...

    def face_box(self, surface: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int] | None:
        """The box whose face `surface` is: its world centre, frame (columns its axes), half
        sizes and first surface (its `+x` face; then +y, +z, -x, -y, -z); None for any
        other surface."""
        ...

    def to_world(self, bodies: np.ndarray, local_points: np.ndarray) -> np.ndarray: ...

    def body_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """Every body's world position (B, 3) and row-major frame (B, 9), the engine's own
        arrays (live, not copies): what `to_world` reads, for a compiled kernel to read."""
        ...

    def to_local(self, bodies: np.ndarray, world_points: np.ndarray) -> np.ndarray: ...

    def attach_feet(
        self, legs: np.ndarray, bodies: np.ndarray, local_points: np.ndarray
    ) -> None: ...

    def release_feet(self, legs: np.ndarray) -> None: ...

    def apply_root_force(self, force: np.ndarray) -> None: ...

    def apply_grip_torque(self, torque: np.ndarray, bodies: np.ndarray) -> None:
        """Torque the root by `torque` and `bodies` (support bodies, 0 = the static world)
        by equal shares of its reaction. It replaces the previous call's torques."""
        ...

    def set_joint_targets(self, q: np.ndarray) -> None: ...

    def foot_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Where `attach_feet` and `release_feet` write, for a compiled kernel to write
        there too: each leg's foot constraint (L,), and the engine's constraints' other
        bodies (E,), their data (E, D: the anchor at 3:6) and whether each is on (E,),
        its own arrays (live)."""
        ...

    def drive_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """Where `set_joint_targets` and `apply_root_force` write, for a compiled kernel to
        write there too: the engine's actuator controls (nu,) and forces on bodies (nbody,
        3), its own arrays (live); each leg joint slot's control (L, J; -1 in a slot the
        leg lacks) and the root body's row."""
        ...

    def trunk_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Where `set_trunk_targets` and `apply_segment_forces` write, for a compiled kernel
        to write there too: the engine's actuator controls and forces on bodies, as
        `drive_tables`; each segment's yaw and pitch control (B-1, 2) and body (B-1,)."""
        ...

    def set_appendage_targets(self, q: np.ndarray) -> None:
        """Targets (N,) of every appendage joint, flat (chain by chain, joint by joint)."""
        ...

    def appendage_tables(self) -> tuple[np.ndarray, np.ndarray]:
        """Where `set_appendage_targets` writes, for a compiled kernel to write there too:
        the engine's actuator controls, as `drive_tables`, and each appendage joint's (N,)."""
        ...

    def inputs(self) -> EngineInputs:
        """A copy of the inputs set now (joint targets, applied forces, foot attachments)."""
        ...

    def load_inputs(self, inputs: EngineInputs) -> None:
        """Set the inputs to `inputs`, replacing every joint target, applied force and
        torque, and foot attachment."""
        ...

    def set_creature_pose(
        self,
        root_pos: np.ndarray,
        root_quat: np.ndarray,
        q: np.ndarray,
        appendage_q: np.ndarray | None = None,
    ) -> None: ...

    def set_kinematic_pose(
        self,
        root_pos: np.ndarray,
        root_quat: np.ndarray,
        segment_pos: np.ndarray,
        segment_quat: np.ndarray,
    ) -> None: ...

    def set_kinematic_appendages(self, segment_pos: np.ndarray, segment_quat: np.ndarray) -> None:
        """Pose the kinematic copy's appendage segments (N, 3), (N, 4), flat."""
        ...

    def set_trunk_targets(self, q: np.ndarray) -> None:
        """Yaw and pitch targets (B-1, 2) of the trunk segments behind the root."""
        ...

    def apply_segment_forces(self, forces: np.ndarray) -> None:
        """Forces (B-1, 3), world frame, on the trunk segments behind the root (at their
        joints), replacing the last ones."""
        ...

    def set_kinematic_trunk(self, pos: np.ndarray, quat: np.ndarray) -> None:
        """Pose the kinematic copy's trunk segments behind the root: (B-1, 3), (B-1, 4)."""
        ...

    def support_force(self) -> np.ndarray: ...

    @property
    def part_names(self) -> tuple[str, ...]:
        """The engine names of every body of the creature, parents first."""
        ...

    def part_poses(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """World poses of the creature's bodies (P, 3), (P, 4) w-first, then of their
        kinematic copies as last posed (NaN where a body has none)."""
        ...

    @property
    def copy_rows(self) -> CopyRows:
        """The part rows of the kinematic copy's bodies, for recording the copy's poses
        as computed, without posing it in the engine."""
        ...

    def part_pose_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every body's world position (nbody, 3) and w-first quaternion (nbody, 4), views
        the engine keeps current, and the creature's parts' rows in them (P,)."""
        ...

    def creature_momentum(self) -> np.ndarray: ...

    def momentum_tables(
        self,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """What the creature's momentum is computed from (kernels/record.py `momentum`):
        the engine's com-based body velocities (nbody, 6), centres of mass (nbody, 3), trees'
        centres of mass (nbody, 3) and masses (nbody,), views it keeps current; the
        creature's bodies, and the body whose tree's centre the velocities are taken at."""
        ...

    def instability(self) -> str | None: ...

    def engine_checks(self) -> EngineChecks:
        """The engine views and tables of the run's checks, resolved once."""
        ...

    def contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """This step's contacts: their distances (nc,), geoms (nc, 2) and flexes (nc, 2)."""
        ...

    def penetration(self) -> Penetration | None:
        """The creature part sunk deepest into a support, relative to what its size
        allows, if any is sunk deeper than that (from the current contacts); else None."""
        ...

    def penetration_at(
        self, part: int, support: int, flex: int, depth: float, allowed: float
    ) -> Penetration:
        """The penetration of this creature's geom `part` `depth` into the support geom
        `support` (or a cloth, `flex`), `allowed` being what it may sink, named."""
        ...

    def support_state(self) -> SupportState: ...

    def load_support_state(self, state: SupportState) -> None: ...

    def render(
        self,
        camera: Camera,
        width: int,
        height: int,
        show_creature: bool = True,
        overlay: Any = None,
    ) -> np.ndarray: ...

    def close(self) -> None: ...

    def raw_step_rate(self, steps: int) -> float: ...


class World(Backend, Protocol):
    """A backend holding a scene's supports and all its creatures. `creatures` are their
    own views of it, one per controller: the creature-facing methods of each act on that
    creature, the supports, queries and stepping are the world's. The creature-facing
    methods of the world itself act on the first creature."""

    @property
    def creatures(self) -> tuple[Backend, ...]: ...

    scenery_names: tuple[str, ...]  # every moving scene body (no creature's, no cloth node)
    cloth_node_count: int

    def support_quats(self) -> np.ndarray:
        """(S, 4) w-first: the orientation of each support body (`support_names`)."""
        ...

    def scenery_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """(M, 3), (M, 4): every moving scene body's pose (`scenery_names`)."""
        ...

    def cloth_nodes(self) -> np.ndarray:
        """(N, 3): every cloth node's position."""
        ...

    def record_tables(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every body's world position (nbody, 3) and w-first quaternion (nbody, 4) and the
        cloth's nodes (N, 3), views the engine keeps current; the support bodies' rows in
        them (S,: `support_quats`) and the moving scenery's (M,: `scenery_poses`)."""
        ...

    def root_poses(self) -> np.ndarray:
        """(C, 7): each creature's root position and w-first quaternion (`creatures`)."""
        ...

    def shapes(self) -> SceneShapes:
        """The model's shapes as plain data, for exporters."""
        ...

    # Disturbances (skitter/disturbances.py): ids resolved when they are set up.
    def body_id(self, name: str) -> int:
        """The engine id of the body named `name`, or -1."""
        ...

    def push(self, body: int, impulse: np.ndarray) -> None:
        """An impulse (N·s, world) at body `body`'s centre of mass, at once."""
        ...

    def set_field(self, acceleration: np.ndarray) -> None:
        """Every moving body accelerated by `acceleration` beside gravity (0: none)."""
        ...

    def anchor(self, support: str) -> tuple[int, np.ndarray]:
        """A shaken support's anchor id and rest position; (-1, zeros) where none."""
        ...

    def move_anchor(self, row: int, position: np.ndarray) -> None:
        """Put a shaken support's anchor at `position`."""
        ...
