"""The creature resolved once: every length, mass, gain, time and rate at its scale.

A creature file (config/creature.py) is written for scale 1 and mass_scale 1; `resolve`
applies the law of dynamic similarity (similarity.py states it) to every number in it, once,
so that the model (backend/mjcf.py), the leg chains (kinematics.py) and the controller
(control/) read quantities at the creature's own size and never multiply by the scale.

The morphology is a tree. Its trunk is a tuple of segments, each with a parent (-1 for the
root) and the indices of the legs attached to it; today there is one segment, the rigid
trunk, holding every body part. Legs are listed L1..LP then R1..RP (the order of the leg
chains and of the engine's joints), left legs as written and right legs their mirror image.

Each product is formed by the same floating-point expression, in the same order, as the code
that applied the law at each use did: the shipped walks amplify a last-bit difference.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, TypeVar

import numpy as np

from skitter.config.creature import CreatureConfig
from skitter.gaits import gait_duty, gait_offsets, gait_pattern
from skitter.geometry import normalize
from skitter.similarity import Similarity, similarity

__all__ = [
    "AppendageSpec",
    "BodyGains",
    "GaitSpec",
    "GripGains",
    "JointGains",
    "LegSpec",
    "Morphology",
    "PostureSpec",
    "TrunkPart",
    "TrunkSegment",
    "resolve",
]

# The creature's joints in the engine, at scale 1 and mass_scale 1: passive damping
# (N·m·s/rad) and armature (kg·m²). Foot attachments: time constant (s) and impedance width
# (m) of the point constraint that holds a planted foot.
JOINT_DAMPING = 0.002
JOINT_ARMATURE = 2e-5
FOOT_TIME_CONSTANT = 0.01
FOOT_IMPEDANCE_WIDTH = 0.001


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@dataclass(frozen=True)
class TrunkPart:
    """A rigid part of a trunk segment, in the segment's frame."""

    name: str
    shape: str  # ellipsoid | sphere | capsule | box
    size: tuple[float, ...]  # half-extents/radii, m
    pos: tuple[float, ...]  # m
    mass: float  # kg
    rgba: tuple[float, ...]


@dataclass(frozen=True)
class TrunkJoint:
    """A segment's yaw and pitch joints to its parent, at `attach` in the parent's frame,
    held by servos of `kp`, `kd`."""

    attach: np.ndarray  # (3,) m
    yaw_limit: float  # rad, ±
    pitch_limit: float  # rad, ±
    kp: float  # N·m/rad
    kd: float  # N·m·s/rad


@dataclass(frozen=True)
class TrunkSegment:
    """One rigid segment of the trunk: its parts and the legs attached to it."""

    name: str
    parent: int  # index into Morphology.segments; -1 for the root
    # The joint to the parent segment; None for the root. Segments form a chain behind the
    # root (segment k hangs from k - 1); legs attach to any of them.
    joint: TrunkJoint | None
    parts: tuple[TrunkPart, ...]
    legs: tuple[int, ...]  # indices into Morphology.legs
    appendages: tuple[int, ...] = ()  # indices into Morphology.appendages


@dataclass(frozen=True, eq=False)
class LegSpec:
    """One leg. Its frame has its origin at `attach`, x along the rest direction
    (horizontal, `rest_yaw` from the segment's forward axis, positive to the left), z
    along the segment's up. Joint k turns about `axes[k]`, in the frame of segment k-1
    (the leg frame for k = 0); segment k runs along its own x axis."""

    name: str  # "L1", "R1", ...
    side: float  # +1 left, -1 right
    pair: int  # index of the pair, 0 = front
    segment: int  # the trunk segment it is attached to
    attach: np.ndarray  # (3,) hip in the segment frame, m
    rest_yaw: float  # rad
    lengths: np.ndarray  # (J,) segment lengths, m
    radii: np.ndarray  # (J,) segment radii, m
    masses: np.ndarray  # (J,) segment masses, kg
    axes: np.ndarray  # (J, 3) unit joint axes, mirrored for a right leg
    limits: np.ndarray  # (J, 2) joint limits, rad
    rest: np.ndarray  # (J,) rest angles, rad

    @property
    def n_joints(self) -> int:
        return len(self.lengths)


@dataclass(frozen=True, eq=False)
class AppendageSpec:
    """A jointed chain that does not walk (config/creature.py `Appendage`), in a leg's frame
    and joint conventions; posed at `rest` plus `sway` × sin(2π t / `sway_period`)."""

    name: str  # "L_claw", "R_claw", "tail", ...
    side: float  # +1 left, -1 right, 0 on the midline
    pair: int  # index of the entry in the creature file
    segment: int  # the trunk segment it is attached to
    attach: np.ndarray  # (3,) m
    rest_yaw: float  # rad
    lengths: np.ndarray  # (J,) m
    radii: np.ndarray  # (J,) m
    masses: np.ndarray  # (J,) kg
    axes: np.ndarray  # (J, 3) unit, mirrored for a right one
    limits: np.ndarray  # (J, 2) rad
    rest: np.ndarray  # (J,) rad
    sway: np.ndarray  # (J,) rad, amplitude about rest
    sway_period: float  # s
    kp: float  # N·m/rad, the servo holding each joint
    kd: float  # N·m·s/rad
    tip: str  # none | pincer | sting
    swollen_tip: bool
    rgba: tuple[float, ...]

    @property
    def n_joints(self) -> int:
        return len(self.lengths)


@dataclass(frozen=True)
class JointGains:
    """The leg joints' PD actuators, the integral the controller adds to their targets, and
    their passive dynamics; per joint index, the same for every leg."""

    kp: tuple[float, ...]  # N·m/rad
    ki: tuple[float, ...]  # N·m/(rad·s)
    kd: tuple[float, ...]  # N·m·s/rad
    integral_limit: float  # rad·s, anti-windup
    # ki / kp (1/s): the weight of the angle error's integral added to a joint's target.
    i_ratio: tuple[float, ...]
    damping: float  # N·m·s/rad, passive
    armature: float  # kg·m²


@dataclass(frozen=True)
class BodyGains:
    """The PID force pulling the dynamic root after the kinematic one, per kg of the
    creature. The engine's mass multiplies them (`for_mass`): its geoms carry the masses
    as the model text writes them, and that product comes first, as it always has."""

    kp: float  # (N/m)/kg at scale 1, divided by time² at this scale
    ki: float  # (N/(m·s))/kg at scale 1, divided by time³
    kd: float  # (N·s/m)/kg at scale 1, divided by time
    time: float  # the similarity time factor √s
    integral_limit: float  # m·s, at this scale

    def for_mass(self, mass: float) -> tuple[float, float, float]:
        """kp (N/m), ki (N/(m·s)), kd (N·s/m) of a creature of `mass` kg at this scale."""
        T = self.time
        return mass * self.kp / T**2, mass * self.ki / T**3, mass * self.kd / T


@dataclass(frozen=True)
class GripGains:
    """The feet's grip on a line of footholds, in units of the tipping torque m·g·h."""

    kp: float  # per radian
    kd: float  # seconds at scale 1, times `time` at this scale
    time: float  # the similarity time factor √s

    def for_tipping(self, tipping: float) -> tuple[float, float]:
        """kp (N·m/rad) and kd (N·m·s/rad) for a tipping torque of `tipping` N·m."""
        return tipping * self.kp, tipping * self.kd * self.time


@dataclass(frozen=True)
class GaitSpec:
    stride_length: float  # m, the foot ellipse's long axis
    step_height: float  # m, its half minor axis
    period: float  # s per cycle
    duty_factor: float  # fraction of the cycle in stance
    phase_offsets: tuple[float, ...]  # cycles, per leg (Morphology.legs order)
    search_depth: float  # m a foot reaches down past its path
    search_seconds: float  # s the gait waits for a searching foot
    # The preset the offsets are (gaits.py), or "custom": given leg by leg, or a preset
    # changed by some.
    pattern: str = "custom"


@dataclass(frozen=True)
class PostureSpec:
    body_height: float  # m, root above the mean of the feet
    # The posture filter's weight of the newest sample per control tick, at the run's
    # control rate (the scene's × rate_factor) with its time constant × √s.
    ema_per_tick: float


@dataclass(frozen=True)
class Morphology:
    """A creature at its scale and mass_scale: a trunk tree with legs, gains, gait, posture."""

    name: str
    scale: float  # for reporting: nothing downstream multiplies by it
    mass_scale: float
    law: Similarity  # the factors, for constants outside the creature that follow its scale
    rate_factor: int  # the physics and control rates × this (similarity.py)
    segments: tuple[TrunkSegment, ...]
    legs: tuple[LegSpec, ...]
    appendages: tuple[AppendageSpec, ...]
    walk_heading: float  # rad from forward toward the left: the way "forward" walks
    leg_rgba: tuple[float, ...]
    foot_radius: float  # m
    friction: float
    leg_collision: str  # which leg parts collide: "feet" or "all"
    body_length: float  # m, front-to-back extent of the trunk parts
    joints: JointGains
    body_pid: BodyGains
    grip: GripGains
    gait: GaitSpec
    posture: PostureSpec
    foot_time_constant: float  # s, of a planted foot's point constraint (solref)
    foot_impedance_width: float  # m, of the same (solimp)

    @property
    def segment_origins(self) -> np.ndarray:
        """(B, 3): each trunk segment's joint (its frame's origin) in the root frame at
        rest, the trunk straight; the root's is zero."""
        origins = np.zeros((len(self.segments), 3))
        for k, seg in enumerate(self.segments[1:], start=1):
            assert seg.joint is not None  # every segment but the root has one
            origins[k] = origins[seg.parent] + seg.joint.attach
        return origins

    @property
    def segment_mass(self) -> np.ndarray:
        """(B,) kg: each trunk segment's parts and the legs on it."""
        return np.array(
            [
                sum(p.mass for p in seg.parts)
                + sum(float(self.legs[i].masses.sum()) for i in seg.legs)
                for seg in self.segments
            ]
        )

    @property
    def total_mass(self) -> float:
        """kg: every trunk part and leg segment."""
        parts = sum(p.mass for seg in self.segments for p in seg.parts)
        legs = sum(float(leg.masses.sum()) for leg in self.legs)
        return parts + legs + sum(float(a.masses.sum()) for a in self.appendages)


def _chain(entry: Any, s: float, mass_k: float) -> dict[str, Any]:
    """The fields a leg and an appendage share, from their file entry, at scale `s` and
    mass factor `mass_k`."""
    return {
        "attach": _frozen(np.array(entry.attach) * s),
        "rest_yaw": float(np.radians(entry.rest_yaw_deg)),
        "lengths": _frozen(np.array(entry.segment_lengths) * s),
        "radii": _frozen(np.array(entry.segment_radii) * s),
        "masses": _frozen(np.array(entry.segment_masses) * mass_k),
        "axes": _frozen(normalize(np.array(entry.joint_axes, dtype=float))),
        "limits": _frozen(np.radians(np.array(entry.joint_limits_deg, float))),
        "rest": _frozen(np.radians(np.array(entry.rest_angles_deg, float))),
    }


Limb = TypeVar("Limb", "LegSpec", "AppendageSpec")


def _mirrored(limb: Limb) -> Limb:
    """The right-hand mirror image of a left limb, across the sagittal plane. A mirror image
    of a rotation about (ax, ay, az) in a right-handed leg frame on the other side is a
    rotation about (-ax, ay, -az) by the same angle."""
    return replace(
        limb,
        name="R" + limb.name[1:],
        side=-1.0,
        attach=_frozen(limb.attach * np.array([1.0, -1.0, 1.0])),
        rest_yaw=-limb.rest_yaw,
        axes=_frozen(limb.axes * np.array([-1.0, 1.0, -1.0])),
    )


def _legs(c: CreatureConfig, s: float, mass_k: float) -> tuple[LegSpec, ...]:
    """Left legs as written, then right legs mirrored across the sagittal plane."""
    index = {seg.name: k + 1 for k, seg in enumerate(c.segments)} | {"": 0}
    left = [
        LegSpec(
            name=f"L{leg.name}",
            side=1.0,
            pair=p,
            segment=index[leg.segment],
            **_chain(leg, s, mass_k),
        )
        for p, leg in enumerate(c.legs)
    ]
    return (*left, *(_mirrored(leg) for leg in left))


def _appendages(c: CreatureConfig, law: Similarity) -> tuple[AppendageSpec, ...]:
    """Each entry as written (a left one, or one on the midline), then the mirror images of
    the paired ones, as `_legs` mirrors legs."""
    written = [
        AppendageSpec(
            name=f"L_{a.name}" if a.paired else a.name,
            side=1.0 if a.paired else 0.0,
            pair=k,
            segment=0,
            **_chain(a, law.length, law.mass),
            # Validated (config/load.py): no sway, or one amplitude per joint.
            sway=_frozen(np.radians(np.array(a.sway_deg or [0.0] * len(a.segment_lengths)))),
            sway_period=a.sway_period * law.time,
            kp=a.stiffness * law.torque,
            kd=a.damping * law.torque * law.time,
            tip=a.tip,
            swollen_tip=a.swollen_tip,
            rgba=a.rgba,
        )
        for k, a in enumerate(c.appendages)
    ]
    return (*written, *(_mirrored(a) for a in written if a.side > 0))


def _parts(c: CreatureConfig, law: Similarity, segment: str) -> tuple[TrunkPart, ...]:
    """The body parts of `segment` ("" for the root) at the creature's scale."""
    s = law.length
    return tuple(
        TrunkPart(
            name=p.name,
            shape=p.shape,
            size=tuple((np.array(p.size) * s).tolist()),
            pos=tuple((np.array(p.pos) * s).tolist()),
            mass=p.mass * law.mass,
            rgba=p.rgba,
        )
        for p in c.body
        if p.segment == segment
    )


def _followers(
    c: CreatureConfig, law: Similarity, legs: tuple[LegSpec, ...]
) -> tuple[TrunkSegment, ...]:
    """The segments behind the root, in order, each with its joint, parts and legs."""
    s = law.length
    out = []
    for k, seg in enumerate(c.segments):
        parts = _parts(c, law, seg.name)
        joint = TrunkJoint(
            attach=_frozen(np.array(seg.attach) * s),
            yaw_limit=float(np.radians(seg.yaw_limit_deg)),
            pitch_limit=float(np.radians(seg.pitch_limit_deg)),
            kp=seg.stiffness * law.torque,
            kd=seg.damping * law.torque * law.time,
        )
        mine = tuple(i for i, leg in enumerate(legs) if leg.segment == k + 1)
        out.append(TrunkSegment(seg.name, k, joint, parts, legs=mine))
    return tuple(out)


def resolve(c: CreatureConfig) -> Morphology:
    """`c` at its scale and mass_scale (similarity.py's law applied to every number)."""
    law = similarity(c)
    s, T = law.length, law.time
    mass_k = law.mass
    damp_k = law.torque * law.time  # kd and damping: torque × time
    legs = _legs(c, s, mass_k)
    parts = _parts(c, law, "")
    # Each part's place along the body at rest: a segment's parts behind its joint.
    joint_x, x = {"": 0.0}, 0.0
    for seg in c.segments:
        x += seg.attach[0]
        joint_x[seg.name] = x
    front = max(joint_x[p.segment] + p.pos[0] + p.size[0] for p in c.body)
    back = min(joint_x[p.segment] + p.pos[0] - p.size[0] for p in c.body)
    trunk = TrunkSegment(
        name=c.body[0].name,
        parent=-1,
        joint=None,
        parts=parts,
        legs=tuple(i for i, leg in enumerate(legs) if leg.segment == 0),
        appendages=tuple(range(len(c.appendages) + sum(a.paired for a in c.appendages))),
    )
    jp, bp, g = c.joint_pid, c.body_pid, c.gait
    kp = np.array(jp.kp)
    i_ratio = np.divide(jp.ki, kp, out=np.zeros(len(kp)), where=kp > 0) / T
    joints = JointGains(
        kp=tuple(k * law.torque for k in jp.kp),
        ki=tuple(k * law.torque / law.time for k in jp.ki),
        kd=tuple(k * damp_k for k in jp.kd),
        integral_limit=jp.integral_limit * T,
        i_ratio=tuple(i_ratio.tolist()),
        damping=JOINT_DAMPING * damp_k,
        armature=JOINT_ARMATURE * law.inertia,
    )
    return Morphology(
        name=c.name,
        scale=s,
        mass_scale=c.mass_scale,
        law=law,
        rate_factor=law.rate_factor,
        segments=(trunk, *_followers(c, law, legs)),
        legs=legs,
        appendages=_appendages(c, law),
        walk_heading=float(np.radians(c.walk_heading_deg)),
        leg_rgba=c.leg_rgba,
        foot_radius=c.foot_radius * s,
        friction=c.friction,
        leg_collision=c.leg_collision,
        body_length=(front - back) * s,
        joints=joints,
        body_pid=BodyGains(bp.kp, bp.ki, bp.kd, T, bp.integral_limit * s * T),
        grip=GripGains(c.grip.kp, c.grip.kd, T),
        gait=GaitSpec(
            stride_length=g.stride_length * s,
            step_height=g.step_height * s,
            period=g.period * T,
            duty_factor=gait_duty(g, len(legs)),
            phase_offsets=gait_offsets(g, [leg.name for leg in legs]),
            pattern=gait_pattern(g, [leg.name for leg in legs]),
            search_depth=g.search_depth * s,
            search_seconds=g.search_seconds * T,
        ),
        posture=PostureSpec(
            body_height=c.posture.body_height * s,
            ema_per_tick=law.per_tick(c.posture.ema_factor),
        ),
        foot_time_constant=FOOT_TIME_CONSTANT * T,
        foot_impedance_width=FOOT_IMPEDANCE_WIDTH * s,
    )
