"""The creature file: body parts, legs, gains, gait and posture, as typed data."""

from __future__ import annotations

from dataclasses import dataclass

from skitter.config.schema import spec
from skitter.gaits import DIRECTIONS, PATTERNS

__all__ = [
    "Appendage",
    "BodyPID",
    "BodyPart",
    "BodySegment",
    "CreatureConfig",
    "Gait",
    "Grip",
    "JointPID",
    "LegPair",
    "Posture",
]

Vec3 = tuple[float, ...]

# Upper bounds (the README's Limits table).
MAX_BODY_PARTS = 64
MAX_LEG_PAIRS = 32  # 64 legs: room for a centipede
MAX_JOINTS = 8  # per leg
MAX_APPENDAGES = 16  # entries: claws, pedipalps, antennae, a tail
MAX_SEGMENTS = 32  # trunk segments behind the root
MIN_SCALE, MAX_SCALE = 0.03, 10.0


@dataclass(frozen=True, kw_only=True)
class BodyPart:
    """A rigid part of the trunk. The first part listed is the root (cephalothorax)."""

    name: str = spec(name=True)
    shape: str = spec(choices=("ellipsoid", "sphere", "capsule", "box"))
    size: tuple[float, ...] = spec(
        gt=0.0, le=10.0, length=3
    )  # half-extents/radii, metres at scale 1
    mass: float = spec(gt=0.0, le=1000.0)  # kg at scale 1, mass_scale 1
    pos: tuple[float, ...] = spec([0.0, 0.0, 0.0], ge=-10.0, le=10.0, length=3)  # in the root frame
    rgba: tuple[float, ...] = spec([0.35, 0.22, 0.12, 1.0], ge=0.0, le=1.0, length=4)
    # The trunk segment it belongs to (`[[segments]]`), "" for the root; `pos` is in that
    # segment's frame, whose origin is its joint.
    segment: str = spec("")


@dataclass(frozen=True, kw_only=True)
class BodySegment:
    """A trunk segment behind the root, joined to the one before it (the root, for the
    first listed) by a yaw and a pitch joint at `attach`, in that one's frame. Its parts are
    the `[[body]]` entries naming it. In the kinematic model it follows the root's path like
    a train its track; its joints are held toward those angles by servos of `stiffness` and
    `damping`, and a horizontal force pulls it after its kinematic place as the root's does."""

    name: str = spec(name=True)
    attach: tuple[float, ...] = spec(ge=-10.0, le=10.0, length=3)  # m at scale 1
    yaw_limit_deg: float = spec(35.0, gt=0.0, le=90.0)
    pitch_limit_deg: float = spec(20.0, gt=0.0, le=90.0)
    stiffness: float = spec(1.0, gt=0.0, le=1e6)  # N·m/rad at scale 1 (× mass_scale·scale⁴)
    damping: float = spec(0.01, ge=0.0, le=1e6)  # N·m·s/rad at scale 1 (× mass_scale·scale⁴·⁵)


@dataclass(frozen=True, kw_only=True)
class LegPair:
    """One left leg and its mirror image on the right (arthropods are bilateral).

    Leg frame: origin at `attach`; x along the rest direction (horizontal, `rest_yaw_deg`
    from the body's forward axis, towards the left); z along the body's up; y = z × x.
    Joint k sits at the start of segment k and turns about `joint_axes[k]`, given in the frame
    of segment k-1 (the leg frame for k = 0). Segment k runs along its own x axis.
    """

    name: str = spec(name=True)  # "1" gives legs L1 and R1
    attach: tuple[float, ...] = spec(
        ge=-10.0, le=10.0, length=3
    )  # left leg, its segment's frame (the root's by default), metres at scale 1
    # The trunk segment (`[[segments]]`) the pair hangs from; "" for the root.
    segment: str = spec("")
    rest_yaw_deg: float = spec(ge=0.0, le=180.0)
    segment_lengths: tuple[float, ...] = spec(gt=0.0, le=10.0, min_length=2, max_length=MAX_JOINTS)
    segment_radii: tuple[float, ...] = spec(gt=0.0, le=1.0, min_length=2, max_length=MAX_JOINTS)
    segment_masses: tuple[float, ...] = spec(gt=0.0, le=100.0, min_length=2, max_length=MAX_JOINTS)
    joint_axes: tuple[tuple[float, ...], ...] = spec(min_length=2, max_length=MAX_JOINTS)
    joint_limits_deg: tuple[tuple[float, ...], ...] = spec(min_length=2, max_length=MAX_JOINTS)
    rest_angles_deg: tuple[float, ...] = spec(
        ge=-360.0, le=360.0, min_length=2, max_length=MAX_JOINTS
    )


@dataclass(frozen=True, kw_only=True)
class Appendage:
    """A jointed chain that does not walk: a claw, a pedipalp, an antenna, a tail.

    Built like a leg (same frame and joint conventions, attached to the root part) and posed
    by its rest angles plus an optional idle sway: joint k swings by `sway_deg[k]` about its
    rest angle, sinusoidally with `sway_period`. Its joints are held by position servos of
    `stiffness` and `damping`, so its weight and its swing act on the trunk. It never
    touches a support. `paired` makes a left one as written and its mirror on the right
    (named `L_<name>`, `R_<name>`); unpaired, it lies on the midline (attach y = 0) and is
    named `<name>`.
    """

    name: str = spec(name=True)
    paired: bool = spec(True)
    attach: tuple[float, ...] = spec(ge=-10.0, le=10.0, length=3)  # root frame, m at scale 1
    rest_yaw_deg: float = spec(ge=0.0, le=180.0)  # from forward toward the left
    segment_lengths: tuple[float, ...] = spec(gt=0.0, le=10.0, min_length=1, max_length=MAX_JOINTS)
    segment_radii: tuple[float, ...] = spec(gt=0.0, le=1.0, min_length=1, max_length=MAX_JOINTS)
    segment_masses: tuple[float, ...] = spec(gt=0.0, le=100.0, min_length=1, max_length=MAX_JOINTS)
    joint_axes: tuple[tuple[float, ...], ...] = spec(min_length=1, max_length=MAX_JOINTS)
    joint_limits_deg: tuple[tuple[float, ...], ...] = spec(min_length=1, max_length=MAX_JOINTS)
    rest_angles_deg: tuple[float, ...] = spec(
        ge=-360.0, le=360.0, min_length=1, max_length=MAX_JOINTS
    )
    # "pincer": a chela's two fingers at the end (claws, a scorpion's pedipalps); "sting": a
    # telson's bulb and barb (a scorpion's tail); "none": a plain chain (antennae).
    tip: str = spec("none", choices=("none", "pincer", "sting"))
    # The last segment drawn as an ellipsoid (a chela's swollen hand) instead of a capsule.
    swollen_tip: bool = spec(False)
    sway_deg: tuple[float, ...] = spec([], ge=0.0, le=90.0, max_length=MAX_JOINTS)  # per joint
    sway_period: float = spec(2.0, gt=0.0, le=60.0)  # seconds at scale 1 (× √scale)
    stiffness: float = spec(2.0, gt=0.0, le=1e6)  # N·m/rad at scale 1 (× mass_scale·scale⁴)
    damping: float = spec(0.02, ge=0.0, le=1e6)  # N·m·s/rad at scale 1 (× mass_scale·scale⁴·⁵)
    rgba: tuple[float, ...] = spec([0.3, 0.18, 0.1, 1.0], ge=0.0, le=1.0, length=4)


@dataclass(frozen=True, kw_only=True)
class JointPID:
    """Per-joint-index gains, the same for every leg, for scale 1 and mass_scale 1."""

    kp: tuple[float, ...] = spec(ge=0.0, le=1e6, min_length=1)  # N·m/rad
    ki: tuple[float, ...] = spec(ge=0.0, le=1e6, min_length=1)  # N·m/(rad·s)
    kd: tuple[float, ...] = spec(ge=0.0, le=1e6, min_length=1)  # N·m·s/rad
    integral_limit: float = spec(0.2, ge=0.0, le=100.0)  # rad·s, anti-windup


@dataclass(frozen=True, kw_only=True)
class BodyPID:
    """Gains of the force that pulls the dynamic root after the kinematic one, per kg."""

    kp: float = spec(ge=0.0, le=1e6)  # (N/m)/kg
    ki: float = spec(ge=0.0, le=1e6)  # (N/(m·s))/kg
    kd: float = spec(ge=0.0, le=1e6)  # (N·s/m)/kg
    integral_limit: float = spec(0.05, ge=0.0, le=100.0)  # m·s, anti-windup


@dataclass(frozen=True, kw_only=True)
class Grip:
    """How hard the planted feet, as a group, resist the body tipping off its support.

    Point constraints at the feet carry forces but no torque, so on a line of footholds (a
    thread, a thin stem) nothing stops the body rolling about the line. Grasping claws do.
    The torque is m·g·body_height·(kp·tilt + kd·tilt rate), scaled by how nearly the stance
    is a line (0 on a footprint); its reaction goes into the gripped supports.
    """

    kp: float = spec(
        4.0, ge=0.0, le=1000.0
    )  # per radian, in units of the tipping torque m·g·body_height
    kd: float = spec(0.25, ge=0.0, le=100.0)  # seconds at scale 1 (× √scale)


@dataclass(frozen=True, kw_only=True)
class Gait:
    """Elliptical foot paths relative to the body, with a phase schedule."""

    stride_length: float = spec(gt=0.0, le=10.0)  # metres at scale 1: the ellipse's long axis
    step_height: float = spec(gt=0.0, le=10.0)  # metres at scale 1: the ellipse's half minor axis
    period: float = spec(gt=0.0, le=60.0)  # seconds per cycle at scale 1 (× √scale)
    # A named phase pattern (skitter/gaits.py), for any number of pairs; "" for none: then
    # phase_offsets names every leg and duty_factor is required.
    pattern: str = spec("", choices=("", *PATTERNS))
    # Fraction of the cycle in stance; unset with a pattern: the pattern's own.
    duty_factor: float | None = spec(None, gt=0.0, lt=1.0)
    # By leg name, in cycles; with a pattern, the legs given override the pattern's.
    phase_offsets: dict[str, float] = spec({}, ge=0.0, lt=1.0, max_length=2 * MAX_LEG_PAIRS)
    # metachronal: cycles each pair lags its neighbour, in (0, 0.5]; unset: 1 / pairs.
    wave_lag: float | None = spec(None, gt=0.0, lt=1.0)
    # The way the wave runs along the pairs (tetrapod, ripple, wave and metachronal).
    wave_direction: str = spec("back_to_front", choices=DIRECTIONS)
    search_depth: float = spec(
        0.03, ge=0.0, le=10.0
    )  # metres at scale 1 a foot reaches down past its path
    search_seconds: float = spec(
        0.3, ge=0.0, le=60.0
    )  # seconds at scale 1 (× √scale) the gait waits for a searching foot


@dataclass(frozen=True, kw_only=True)
class Posture:
    body_height: float = spec(gt=0.0, le=10.0)  # metres at scale 1, root above the mean of the feet
    ema_factor: float = spec(gt=0.0, le=1.0)  # weight of the newest sample, per control step


@dataclass(frozen=True, kw_only=True)
class CreatureConfig:
    name: str = spec(name=True)
    description: str = spec("")
    # uniform geometric scale; the tested range, from ant to dog size (README: Limits).
    # The file is written for scale 1; at scale s it follows dynamic (Froude) similarity
    # (skitter/similarity.py): lengths × s, masses × mass_scale·s³, times × √s, joint kp ×
    # mass_scale·s⁴, kd × mass_scale·s⁴·⁵, ki × mass_scale·s³·⁵, body-PID gains per kg
    # kp × 1/s, kd × 1/√s, ki × s⁻¹·⁵, contact time constants × √s; below scale 1 the
    # physics and control rates × round(1/√s).
    scale: float = spec(1.0, ge=MIN_SCALE, le=MAX_SCALE)
    mass_scale: float = spec(1.0, ge=0.01, le=100.0)  # multiplies every mass
    foot_radius: float = spec(0.004, gt=0.0, le=1.0)  # metres at scale 1
    friction: float = spec(1.0, ge=0.0)
    # Which leg parts collide with supports: "feet" (tips only, far fewer contacts) or "all".
    leg_collision: str = spec("feet", choices=("feet", "all"))
    body: tuple[BodyPart, ...] = spec(min_length=1, max_length=MAX_BODY_PARTS)
    legs: tuple[LegPair, ...] = spec(min_length=1, max_length=MAX_LEG_PAIRS)
    appendages: tuple[Appendage, ...] = spec([], max_length=MAX_APPENDAGES)
    # Trunk segments behind the root, in order: the first hangs from the root, each next one
    # from the one before. None: the trunk is one rigid body.
    segments: tuple[BodySegment, ...] = spec([], max_length=MAX_SEGMENTS)
    leg_rgba: tuple[float, ...] = spec([0.22, 0.13, 0.07, 1.0], ge=0.0, le=1.0, length=4)
    # The direction it walks when commanded forward, degrees from its forward axis toward
    # its left: 90 for a crab, which walks sideways. Placement turns the body so that this
    # heading points along the scene's start direction.
    walk_heading_deg: float = spec(0.0, ge=-180.0, le=180.0)
    joint_pid: JointPID = spec()
    body_pid: BodyPID = spec()
    grip: Grip = spec(Grip())
    gait: Gait = spec()
    posture: Posture = spec()
