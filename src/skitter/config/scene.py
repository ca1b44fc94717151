"""The scene file: rates, switches, ground, supports and the creature's start."""

from __future__ import annotations

from dataclasses import dataclass

from skitter.config.schema import spec

__all__ = [
    "Bridge",
    "Cloth",
    "Command",
    "CommandStep",
    "Control",
    "CreatureEntry",
    "Disturbance",
    "Goal",
    "Grass",
    "Ground",
    "Rod",
    "SceneConfig",
    "Sim",
    "Start",
    "Terrain",
    "Video",
]


# Upper bounds on counts, rates and sizes (the README's Limits table): beyond them a run
# would not fit this class of machine's memory or time, or the engine would not hold it.
MAX_SECONDS = 3600.0  # simulated seconds of one run
MAX_SETTLE_SECONDS = 60.0
MAX_PHYSICS_HZ = 20000.0
MAX_PHYSICS_STEPS = 50_000_000  # settling and the run together
MIN_GRAVITY = 0.1  # m/s²: the creature stands by its weight
MAX_EXTENT = 100.0  # metres from the origin, and the largest size of anything
MAX_BOARDS = 200
MAX_RODS = 64
MAX_GRASS_BLADES = 2500  # in all (count x times count y)
MAX_CLOTH_NODES = 900
MAX_LIST = 1000  # terrain pieces, waypoints, schedule steps
MAX_CREATURES = 32  # entries of [[creatures]]
MIN_SEGMENT = 1e-4  # metres: the shortest capsule of a rod or grass blade the engine is given
MAX_DISTURBANCES = 1000  # entries of [[disturbances]]


@dataclass(frozen=True, kw_only=True)
class Sim:
    physics_hz: float = spec(1000.0, ge=10.0, le=MAX_PHYSICS_HZ)
    solver: str = spec("Newton", choices=("Newton", "CG", "PGS"))  # CG is far faster for cloth
    tolerance: float = spec(1e-8, gt=0.0)
    iterations: int = spec(100, ge=1, le=1000)  # solver iterations per step, at most
    control_hz: float = spec(100.0, ge=10.0, le=1000.0)
    settle_seconds: float = spec(
        2.0, ge=0.0, le=MAX_SETTLE_SECONDS
    )  # empty supports settle this long first
    stand_seconds: float = spec(
        0.5, ge=0.0, le=MAX_SETTLE_SECONDS
    )  # the creature stands before it walks
    gravity: tuple[float, ...] = spec([0.0, 0.0, -9.81], ge=-100.0, le=100.0, length=3)
    # The controller's and the queries' arithmetic: the compiled kernels (skitter/kernels),
    # or "numpy", their references (slower; equal within rounding).
    kernels: str = spec("compiled", choices=("compiled", "numpy"))


@dataclass(frozen=True, kw_only=True)
class Control:
    follow_vertical: bool = spec(False)  # ablation: keep the vertical part of the body force
    foot_constraints: bool = spec(True)  # ablation: False leaves friction only
    # On a line of footholds (a thread) point constraints carry no roll, so the planted feet
    # grip and resist the body tipping off it (creature.grip), in proportion to how nearly
    # the stance is a line: zero on a footprint, as in the paper. False is the ablation.
    grip: bool = spec(True)
    # Steer the yaw rate to keep the heading the command asks for (the start heading plus
    # the commanded yaw rate's integral), `heading_gain` × the error (1/s). Posture follows
    # the feet, so an open-loop walk turns slowly where nothing mirrors the gait's left and
    # right halves, as when walking sideways over the bridge's swinging boards (the crab).
    # False leaves the command as given.
    hold_heading: bool = spec(False)
    heading_gain: float = spec(2.0, gt=0.0, le=100.0)
    # Where no foothold lies within reach ahead and no surface continues past it (a drop):
    # "stop" with the feet planted, or "turn" back (control/edge.py). Either is an event.
    at_edge: str = spec("stop", choices=("stop", "turn"))
    # Walk over edges onto the next face (control/landing.py): at a face rising ahead (the
    # foot of a wall) the foothold search also looks ahead for it; where nothing lies ahead
    # (a wall's top, a table's edge) it looks back around the edge for the face beyond.
    # False (the default): footholds only below the feet, and a convex edge is a drop.
    over_edges: bool = spec(False)


@dataclass(frozen=True, kw_only=True)
class Ground:
    height: float = spec(0.0, ge=-MAX_EXTENT, le=MAX_EXTENT)
    # false: feet never seek footholds on the ground (rays ignore it); it still collides.
    footholds: bool = spec(True)
    size: float = spec(5.0, gt=0.0, le=MAX_EXTENT)  # half-extent, metres
    friction: float = spec(1.0, ge=0.0)


@dataclass(frozen=True, kw_only=True)
class Bridge:
    """Boards hinged edge to edge, hung between the tops of two posts.

    The chain is `slack` longer than the gap between the posts, so it hangs; it is built in
    that hanging shape, which is also the hinges' spring rest. A landing sits on each post.
    """

    boards: int = spec(ge=1, le=MAX_BOARDS)
    board_size: tuple[float, ...] = spec(gt=0.0, le=5.0, length=3)  # along span, width, thickness
    board_mass: float = spec(gt=0.0, le=1000.0)
    hinge_stiffness: float = spec(ge=0.0)  # N·m/rad
    hinge_damping: float = spec(ge=0.0)  # N·m·s/rad
    slack: float = spec(0.02, ge=0.0, lt=0.5)  # chain length / post gap - 1
    # The chain hangs from the first post by a stretchy rope: a spring along the span.
    rope_stiffness: float = spec(0.0, ge=0.0)  # N/m; 0 pins the chain rigidly
    rope_damping: float = spec(1.0, ge=0.0)  # N·s/m
    height: float = spec(gt=0.0, le=MAX_EXTENT)  # post tops above the ground
    start: tuple[float, ...] = spec(
        [0.0, 0.0], ge=-MAX_EXTENT, le=MAX_EXTENT, length=2
    )  # x, y of the first post's edge
    landing_length: float = spec(
        0.5, gt=0.0, le=MAX_EXTENT
    )  # the flat top of each post, along the span
    friction: float = spec(1.0, ge=0.0)


@dataclass(frozen=True, kw_only=True)
class Rod:
    """An elastic rod of capsule segments joined by pairs of hinges (bending both ways):
    a branch cantilevered from its base, or pinned at both ends. Each hinge's stiffness is
    bending_stiffness / segment length, the discrete form of a beam of stiffness EI."""

    name: str = spec("branch", name=True)
    base: tuple[float, ...] = spec(
        ge=-MAX_EXTENT, le=MAX_EXTENT, length=3
    )  # the anchored end, metres
    direction: tuple[float, ...] = spec([1.0, 0.0, 0.0], length=3)  # from the base along it
    length: float = spec(gt=0.0, le=MAX_EXTENT)
    radius: float = spec(gt=0.0, le=1.0)
    segments: int = spec(8, ge=2, le=64)
    bending_stiffness: float = spec(gt=0.0)  # EI, N·m²
    damping: float = spec(0.05, ge=0.0)  # N·m·s/rad per hinge
    density: float = spec(400.0, gt=0.0)  # kg/m³
    anchored: str = spec("one", choices=("one", "both"))
    slack: float = spec(0.0, ge=0.0, lt=0.5)  # pinned at both ends: length / gap - 1
    # Pinned at both ends: the base end slides along the rod on this spring, so the rod can
    # stretch like silk (N/m); 0 keeps it inextensible.
    stretch_stiffness: float = spec(0.0, ge=0.0)
    # Pinned at both ends and stretchy: the tension the rod is strung with (N), a tightrope.
    pretension: float = spec(0.0, ge=0.0)
    tip_mass: float = spec(0.0, ge=0.0)  # kg hung at the free end (the static check)
    # Which segments the creature touches and stands on: all, or only the one at the free end
    # (grass: a fraction of the bodies for the engine's collision search).
    touch: str = spec("all", choices=("all", "tip"))
    friction: float = spec(1.0, ge=0.0)
    rgba: tuple[float, ...] = spec([0.42, 0.3, 0.18, 1.0], ge=0.0, le=1.0, length=4)


@dataclass(frozen=True, kw_only=True)
class Cloth:
    """A sheet (MuJoCo flex) hung between two pinned edges, or pinned at chosen nodes.

    Nodes are numbered i * ny + j, i along x (the length) and j along y (the width). The
    sheet is built hanging: `length` of cloth over a `span` between the pinned ends.
    """

    name: str = spec("cloth", name=True)
    center: tuple[float, ...] = spec(
        ge=-MAX_EXTENT, le=MAX_EXTENT, length=3
    )  # middle of the pinned ends, metres
    length: float = spec(gt=0.0, le=MAX_EXTENT)  # along x
    width: float = spec(gt=0.0, le=MAX_EXTENT)  # along y
    span: float = spec(gt=0.0)  # gap between the pinned short edges, at most `length`
    count: tuple[int, ...] = spec(
        ge=2, le=MAX_CLOTH_NODES, length=2
    )  # nodes along x and y; at least 2 x 2
    mass: float = spec(gt=0.0, le=1000.0)  # kg of the moving part
    pins: str = spec("edges", choices=("edges", "corners", "ids"))
    pin_ids: tuple[int, ...] = spec([], max_length=MAX_CLOTH_NODES)  # with pins = "ids"
    radius: float = spec(0.005, gt=0.0, le=1.0)  # node collision radius
    edge_solref: tuple[float, ...] = spec(
        [0.01, 1.0], gt=0.0, le=10.0, length=2
    )  # stretch softness
    contact_solref: tuple[float, ...] = spec([0.005, 1.0], gt=0.0, le=10.0, length=2)
    friction: float = spec(1.0, ge=0.0)
    rgba: tuple[float, ...] = spec([0.85, 0.45, 0.25, 1.0], ge=0.0, le=1.0, length=4)


@dataclass(frozen=True, kw_only=True)
class Grass:
    """A field of blades, each a short elastic rod rooted in the ground, in a grid."""

    origin: tuple[float, ...] = spec(
        ge=-MAX_EXTENT, le=MAX_EXTENT, length=2
    )  # x, y of the first blade
    count: tuple[int, ...] = spec(ge=1, le=MAX_GRASS_BLADES, length=2)  # blades along x and along y
    spacing: tuple[float, ...] = spec(gt=0.0, le=1.0, length=2)  # metres between blades, x and y
    height: float = spec(gt=0.0, le=2.0)
    radius: float = spec(gt=0.0, le=0.1)
    segments: int = spec(3, ge=2, le=16)
    bending_stiffness: float = spec(gt=0.0)  # EI, N·m²
    damping: float = spec(0.002, ge=0.0)
    density: float = spec(600.0, gt=0.0)
    jitter: float = spec(0.3, ge=0.0, lt=0.5)  # random offset, fraction of the spacing
    seed: int = spec(0, ge=0)  # the offsets are seeded: the same field every run
    friction: float = spec(1.0, ge=0.0)
    # Which part of a blade the creature touches and stands on: the tip segment alone (the
    # engine then searches a fraction of the bodies for contacts) or every segment.
    touch: str = spec("all", choices=("all", "tip"))


@dataclass(frozen=True, kw_only=True)
class Start:
    # (x, y): stand on whatever is below; (x, y, z): on what lies along -up from there.
    position: tuple[float, ...] = spec(ge=-MAX_EXTENT, le=MAX_EXTENT, min_length=2, max_length=3)
    direction: tuple[float, ...] = spec([1.0, 0.0], min_length=2, max_length=3)  # walking direction
    up: tuple[float, ...] | None = spec(None, length=3)  # default: against gravity


@dataclass(frozen=True, kw_only=True)
class Terrain:
    """A static support: a box (slopes, steps, walls, ceilings) or a cylinder (poles)."""

    name: str = spec(name=True)
    shape: str = spec("box", choices=("box", "cylinder"))
    pos: tuple[float, ...] = spec(ge=-MAX_EXTENT, le=MAX_EXTENT, length=3)
    # box: half-extents (x, y, z); cylinder: (radius, half-length), its axis along local z
    size: tuple[float, ...] = spec(gt=0.0, le=MAX_EXTENT, min_length=2, max_length=3)
    euler_deg: tuple[float, ...] = spec([0.0, 0.0, 0.0], length=3)  # x-y-z rotations
    friction: float = spec(1.0, ge=0.0)
    rgba: tuple[float, ...] = spec([0.55, 0.57, 0.6, 1.0], ge=0.0, le=1.0, length=4)


@dataclass(frozen=True, kw_only=True)
class CommandStep:
    """From time `t` on, steer toward these body-frame speeds (unset keys carry over)."""

    t: float = spec(ge=0.0, le=MAX_SECONDS)
    forward: float | None = spec(None)  # m/s
    lateral: float | None = spec(None)  # m/s, toward the left
    yaw_rate: float | None = spec(None)  # rad/s, counter-clockwise seen from above


@dataclass(frozen=True, kw_only=True)
class Command:
    """The velocity command, in the body frame. Unset `forward` means the creature's
    nominal speed, stride_length / (duty_factor × period)."""

    forward: float | None = spec(None)
    lateral: float = spec(0.0)
    yaw_rate: float = spec(0.0)
    schedule: tuple[CommandStep, ...] = spec(
        [], max_length=MAX_LIST
    )  # a time table; steps sorted by t
    max_accel: float = spec(0.5, gt=0.0)  # m/s², how fast the speeds may change
    max_yaw_accel: float = spec(2.0, gt=0.0)  # rad/s²


@dataclass(frozen=True, kw_only=True)
class Goal:
    """Waypoints to follow (pure pursuit); the run ends 'arrived' at the last one."""

    waypoints: tuple[tuple[float, ...], ...] = spec(
        min_length=1, max_length=MAX_LIST
    )  # [[x, y, z], ...]
    speed: float | None = spec(None, gt=0.0)  # m/s; unset: 80% of the nominal speed
    lookahead: float = spec(0.25, gt=0.0)  # m
    arrive_radius: float = spec(0.06, gt=0.0)  # m
    # How far along the body's up the nearest point of the path's next segment may lie
    # for the progress to move onto it (m); unset: any. A path that climbs a face and
    # comes back over its own approach on another (up a table's leg, back along the
    # underside of its top) is otherwise taken, seen in the tangent plane, as already
    # walked there.
    next_within: float | None = spec(None, gt=0.0)
    # Walk straight on while the aim lies above the face underfoot, across a concave edge
    # (a face rising ahead, an overhang above): no yaw rate asked, so a walk over edges
    # keeps to its course plane (control/edge.py) up to the face the aim is on. Seen in
    # the tangent plane such an aim lies close in front of the body, where the gait's
    # sway of a few millimetres is a large heading error. False: pursuit everywhere.
    straight_across: bool = spec(False)
    # Walk straight on, too, while the aim lies more than this behind the face underfoot
    # (m; unset: never): on the far face of a thin slab, round its convex edge (from a
    # table top's underside onto its top). Seen in the tangent plane such an aim lies
    # behind the body, which pursuit would turn round to; walked straight, the walk keeps
    # to its course plane round the edge (control/fold.py) onto the face the aim is on.
    straight_round: float | None = spec(None, gt=0.0)


@dataclass(frozen=True, kw_only=True)
class CreatureEntry:
    """One creature of a scene with several (`[[creatures]]`): which creature file, where
    it starts, how it is steered, and how long it stands before it walks."""

    name: str = spec(name=True)  # its engine elements are prefixed `<name>_`
    creature: str = spec("spider")  # packaged name or path
    start: Start = spec()
    command: Command = spec(Command())
    goal: Goal | None = spec(None)
    # Seconds it stands, after `sim.stand_seconds`, before it starts walking.
    start_delay: float = spec(0.0, ge=0.0, le=MAX_SECONDS)


@dataclass(frozen=True, kw_only=True)
class Disturbance:
    """Something done to the scene at time `t` (`skitter/disturbances.py`): a `push` (an
    impulse on the creature's trunk or on a named support body), `wind` (an acceleration
    field on every moving body over [t, t_end], with seeded gusts) or `shake` (a support's
    anchors moved sinusoidally over [t, t_end]). Each kind takes its own keys; the others
    stay unset (checked in config.load). Unset keys of its own kind take the defaults in
    `disturbances.py`."""

    t: float = spec(ge=0.0, le=MAX_SECONDS)  # when it happens or starts, simulated seconds
    kind: str = spec(choices=("push", "wind", "shake"))
    # push: the body pushed ("" the creature's trunk) or shaken (a support: bridge or a rod)
    target: str | None = spec(None)
    impulse: tuple[float, ...] | None = spec(None, ge=-1e3, le=1e3, length=3)  # N·s, world
    # push, instead of `impulse`: its size (N·s), horizontal, heading_deg counter-clockwise
    # from the walking direction (unset: drawn from `seed`)
    magnitude: float | None = spec(None, ge=0.0, le=1e3)
    heading_deg: float | None = spec(None, ge=-360.0, le=360.0)
    # push: with t_end, its time is drawn from [t, t_end] by `seed`; wind and shake: their end
    t_end: float | None = spec(None, ge=0.0, le=MAX_SECONDS)
    seed: int | None = spec(None, ge=0, lt=2**63)  # push's draws; wind's gusts
    # wind: the mean acceleration of every moving body (m/s², N per kg) along `direction`
    acceleration: float | None = spec(None, ge=0.0, le=100.0)
    direction: tuple[float, ...] | None = spec(None, ge=-MAX_EXTENT, le=MAX_EXTENT, length=3)
    gust: float | None = spec(None, ge=0.0, le=10.0)  # wind: gusts' spread, × the mean
    gust_seconds: float | None = spec(None, ge=0.01, le=MAX_SECONDS)  # wind: between gusts
    amplitude: float | None = spec(None, gt=0.0, le=1.0)  # shake: metres
    frequency: float | None = spec(None, gt=0.0, le=50.0)  # shake: Hz
    axis: tuple[float, ...] | None = spec(None, ge=-MAX_EXTENT, le=MAX_EXTENT, length=3)  # shake


@dataclass(frozen=True, kw_only=True)
class Video:
    width: int = spec(640, ge=16, le=1920)  # the offscreen buffer is 1920 x 1080
    height: int = spec(480, ge=16, le=1080)
    fps: float = spec(30.0, ge=1.0, le=120.0)
    distance: float = spec(1.0, gt=0.0, le=100.0)  # camera distance, metres
    azimuth_deg: float = spec(115.0)  # relative to the walking direction
    elevation_deg: float = spec(-22.0, ge=-89.0, le=89.0)


@dataclass(frozen=True, kw_only=True)
class SceneConfig:
    name: str = spec(name=True)
    description: str = spec("")
    creature: str = spec("spider")  # packaged name or path
    seconds: float = spec(10.0, gt=0.0, le=MAX_SECONDS)
    sim: Sim = spec(Sim())
    control: Control = spec(Control())
    ground: Ground = spec(Ground())
    bridge: Bridge | None = spec(None)
    terrain: tuple[Terrain, ...] = spec([], max_length=MAX_LIST)
    rods: tuple[Rod, ...] = spec([], max_length=MAX_RODS)
    grass: Grass | None = spec(None)
    cloth: Cloth | None = spec(None)
    # One creature: `creature`, `start`, `command`, `goal`. Several: `creatures`, each with
    # its own (and then none of those four at the top).
    start: Start | None = spec(None)
    command: Command = spec(Command())
    goal: Goal | None = spec(None)
    creatures: tuple[CreatureEntry, ...] | None = spec(None, min_length=1, max_length=MAX_CREATURES)
    video: Video = spec(Video())
    disturbances: tuple[Disturbance, ...] = spec([], max_length=MAX_DISTURBANCES)

    @property
    def dump_omit(self) -> tuple[str, ...]:
        """The fields its file leaves out (config.dump): with `creatures`, the top-level
        creature and command (each entry has its own)."""
        return ("creature", "command") if self.creatures is not None else ()
