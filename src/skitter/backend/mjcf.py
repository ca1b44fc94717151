"""Compose the MuJoCo model (MJCF text) of a scene and a creature. No engine import here.

Collision bits: creature geoms collide only with supports (contype 2, conaffinity 1),
support geoms only with the creature (contype 1, conaffinity 2), and the kinematic copy
with nothing. Geom groups: 0 supports, 1 decoration, 2 kinematic creature (shown),
3 dynamic creature (hidden in videos), 5 scenery that collides but offers no footholds.
Ray casts see groups 0 and 1 only. Several creatures in one scene share those bits, so
they never touch one another: each walks through the others as through air (their
controllers see only the supports), and they meet only through the supports they load.
Each one's elements are then prefixed with its name (`ant3_L1_seg0`); a lone creature's are
not.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from skitter.config.creature import CreatureConfig
from skitter.config.scene import Bridge, Cloth, Grass, Rod, SceneConfig
from skitter.kinematics import LegChains
from skitter.morphology import AppendageSpec, Morphology, resolve

__all__ = ["BridgeLayout", "ModelNames", "bridge_layout", "compose"]

GROUP_SUPPORT, GROUP_DECOR, GROUP_KINEMATIC, GROUP_DYNAMIC = 0, 1, 2, 3
GROUP_SCENERY = 5  # drawn, collides, but rays for footholds ignore it
# The engine refuses moving bodies with an inertia below 1e-15 kg·m². Below scale ~0.06 a
# leg segment's inertia about its own long axis falls under that (it goes with s⁵); it is
# raised to this floor, about 2% of the joint armature at scale 0.03 (mass_scale 1), and it
# touches nothing at scale 1 (whose smallest inertia is about 1e-8).
MIN_INERTIA = 1e-14
SUPPORT_COLLISION = 'contype="1" conaffinity="2"'
CREATURE_COLLISION = 'contype="2" conaffinity="1"'
NO_COLLISION = 'contype="0" conaffinity="0"'


@dataclass(frozen=True)
class BridgeLayout:
    angles: np.ndarray  # (N,) slope of each board at rest, radians, positive = downhill
    gap: float  # distance between the post edges, metres
    x0: float
    y0: float
    height: float


@dataclass(frozen=True)
class ModelNames:
    """Names the backend resolves to ids once, after compiling."""

    support_bodies: tuple[str, ...]  # bodies with a reference site each
    support_sites: tuple[str, ...]
    support_point_bodies: tuple[str, ...]  # bodies that are their own reference (cloth nodes)
    support_joints: tuple[str, ...]
    leg_names: tuple[str, ...]
    n_joints: int  # the most of any leg
    body_parts: tuple[str, ...]
    leg_joints: tuple[int, ...] = ()  # each leg's own joint count
    # Every appendage joint (its actuator has the same name), and the segment it turns.
    appendage_joints: tuple[str, ...] = ()
    appendage_segments: tuple[str, ...] = ()
    trunk_segments: tuple[str, ...] = ()  # the segments behind the root, front to back
    prefix: str = ""  # of every element of this creature ("ant3_"), where there are several
    # Several creatures: each one's names (its creature fields and prefix); the creature
    # fields above are then empty.
    crowd: tuple[ModelNames, ...] = ()


def hanging_angles(n: int, link: float, slack: float) -> np.ndarray:
    """Slopes (n,) of a chain of n links hung between two points at the same height, the
    chain `slack` longer than the gap: linear in arc length (a parabola), positive downhill."""
    gap = n * link / (1.0 + slack)
    shape = 1.0 - 2.0 * (np.arange(n) + 0.5) / n
    lo, hi = 0.0, np.pi / 2
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if np.cos(mid * shape).sum() * link > gap:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi) * shape


def bridge_layout(b: Bridge) -> BridgeLayout:
    """Board slopes and the post gap of the bridge, hung with its slack."""
    n, length = b.boards, b.board_size[0]
    gap = n * length / (1.0 + b.slack)
    return BridgeLayout(hanging_angles(n, length, b.slack), gap, b.start[0], b.start[1], b.height)


def _f(v: object) -> str:
    return " ".join(f"{x:.6g}" for x in np.atleast_1d(np.asarray(v, dtype=float)))


def _quat_y(angle: float) -> str:
    return _f([np.cos(angle / 2), 0.0, np.sin(angle / 2), 0.0])


def _rot_y(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _hinge(name: str, axis: object, lo: float, hi: float, armature: float, damping: float) -> str:
    """A creature's hinge joint (a leg's, an appendage's, a trunk segment's)."""
    return (
        f'<joint name="{name}" type="hinge" axis="{_f(axis)}" range="{lo:.6g} {hi:.6g}" '
        f'armature="{armature:.6g}" damping="{damping:.6g}"/>'
    )


def _servo(joint: str, kp: float, kd: float) -> str:
    """A position servo on `joint`, named as it: torque kp (target - q) - kd q'."""
    return (
        f'<general name="{joint}" joint="{joint}" biastype="affine" gainprm="{kp:.6g}" '
        f'biasprm="0 {-kp:.6g} {-kd:.6g}"/>'
    )


def _frame_quat(R: np.ndarray) -> str:
    from skitter.geometry import matrix_to_quat

    return _f(matrix_to_quat(R))


def _bridge_xml(
    b: Bridge, layout: BridgeLayout, shaken: bool = False
) -> tuple[str, str, list[str], list[str]]:
    """World-body XML and equality XML of the bridge, with board body and joint names;
    `shaken`: hung from anchors a shake moves (`_shaken_base`)."""
    length, width, thick = b.board_size
    coll = f'{SUPPORT_COLLISION} group="{GROUP_SUPPORT}" friction="{b.friction} 0.005 0.0001"'
    x0, y0, h = layout.x0, layout.y0, layout.height
    land = b.landing_length
    post_w = 0.04
    parts = [
        f'<geom name="landing_a" type="box" {coll} material="wood_dark" '
        f'pos="{_f([x0 - land / 2, y0, h - 0.02])}" size="{_f([land / 2, width / 2, 0.02])}"/>',
        f'<geom name="landing_b" type="box" {coll} material="wood_dark" '
        f'pos="{_f([x0 + layout.gap + land / 2, y0, h - 0.02])}" '
        f'size="{_f([land / 2, width / 2, 0.02])}"/>',
    ]
    for name, x in (("a", x0 - post_w / 2), ("b", x0 + layout.gap + post_w / 2)):
        for side in (-1, 1):
            parts.append(
                f'<geom name="post_{name}{"lr"[side > 0]}" type="box" {NO_COLLISION} '
                f'group="{GROUP_DECOR}" material="post" '
                f'pos="{_f([x, y0 + side * (width / 2 - post_w / 2), h / 2])}" '
                f'size="{_f([post_w / 2, post_w / 2, h / 2])}"/>'
            )
    bodies: list[str] = []
    joints: list[str] = []
    chain = ""
    for i in reversed(range(b.boards)):
        rel = layout.angles[i] - (layout.angles[i - 1] if i > 0 else 0.0)
        pos = [x0, y0, h] if i == 0 else [length, 0.0, 0.0]
        mat = "wood" if i % 2 == 0 else "wood_alt"
        chain = (
            f'<body name="board{i}" pos="{_f(pos)}" quat="{_quat_y(rel)}">'
            f'<joint name="board{i}_hinge" type="hinge" axis="0 1 0" '
            f'stiffness="{b.hinge_stiffness}" damping="{b.hinge_damping}"/>'
            f'<geom name="board{i}" type="box" {coll} material="{mat}" mass="{b.board_mass}" '
            f'pos="{_f([length / 2, 0, -thick / 2])}" '
            f'size="{_f([length / 2 * 0.985, width / 2, thick / 2])}"/>'
            f'<site name="board{i}_ref" pos="{_f([length / 2, 0, 0])}" size="0.004"/>'
            f"{chain}</body>"
        )
        bodies.insert(0, f"board{i}")
        joints.insert(0, f"board{i}_hinge")
    if b.rope_stiffness > 0:
        # The first board then hangs from a rope end that slides along the span on a spring.
        chain = (
            f'<body name="bridge_rope" pos="{_f([x0, y0, h])}">'
            '<inertial pos="0 0 0" mass="0.005" diaginertia="1e-7 1e-7 1e-7"/>'
            f'<joint name="bridge_rope" type="slide" axis="1 0 0" '
            f'stiffness="{b.rope_stiffness}" damping="{b.rope_damping}"/>'
            + chain.replace(f'pos="{_f([x0, y0, h])}"', 'pos="0 0 0"', 1)
            + "</body>"
        )
        joints.insert(0, "bridge_rope")
    end = "world"
    if shaken:
        chain, base_eq, base_joints = _shaken_base("bridge", [x0, y0, h], chain)
        joints[:0] = base_joints
        end = "bridge_anchor"
    parts.append(chain)
    eq = (
        f'<connect name="bridge_end" body1="board{b.boards - 1}" body2="{end}" '
        f'anchor="{_f([length, 0, 0])}" solref="0.005 1"/>'
    )
    if shaken:
        eq += base_eq
    return "\n".join(parts), eq, bodies, joints


def _shaken_base(name: str, pos: list[float], chain: str) -> tuple[str, str, list[str]]:
    """A support's chain (its outermost body placed at `pos`) hung from an anchor a shake
    moves (skitter/disturbances.py): the chain goes onto a light base on three slide joints,
    and a connect pins the base to the mocap body `<name>_anchor`. Moving the anchor drags
    the support after it through the constraint, with its inertia (a support re-placed by
    hand each step would teleport, and its boards would never feel the shaking). The far
    end's pin is the caller's, to the same anchor. Returns the base and anchor bodies, the
    base's pin and its joints."""
    slides = [
        (f"{name}_shake_{a}", axis)
        for a, axis in zip("xyz", ("1 0 0", "0 1 0", "0 0 1"), strict=True)
    ]
    body = (
        f'<body name="{name}_base" pos="{_f(pos)}">'
        '<inertial pos="0 0 0" mass="0.005" diaginertia="1e-7 1e-7 1e-7"/>'
        + "".join(f'<joint name="{j}" type="slide" axis="{axis}"/>' for j, axis in slides)
        + chain.replace(f'pos="{_f(pos)}"', 'pos="0 0 0"', 1)
        + f'</body><body name="{name}_anchor" mocap="true" pos="{_f(pos)}"/>'
    )
    pin = (
        f'<connect name="{name}_base_pin" body1="{name}_base" body2="{name}_anchor" '
        'anchor="0 0 0" solref="0.005 1"/>'
    )
    return body, pin, [j for j, _ in slides]


def cloth_layout(c: Cloth) -> tuple[np.ndarray, list[int], list[int]]:
    """Node positions (nx*ny, 3) of a sheet hung on a circular arc (`length` of cloth over a
    `span`), its triangles, and the pinned node ids."""
    nx, ny = c.count
    if c.length - c.span < 1e-9:
        theta, radius = 0.0, np.inf
    else:
        lo, hi = c.span / 2 * (1 + 1e-12), 1e4
        for _ in range(200):  # the arc's radius: its length is 2 R asin(span / 2R)
            radius = 0.5 * (lo + hi)
            if 2 * radius * np.arcsin(c.span / (2 * radius)) > c.length:
                lo = radius
            else:
                hi = radius
        theta = 2 * np.arcsin(c.span / (2 * radius))
    a = np.linspace(-theta / 2, theta / 2, nx)
    if np.isfinite(radius):
        x = radius * np.sin(a)
        z = -(radius * np.cos(a) - radius * np.cos(theta / 2))
    else:
        x, z = np.linspace(-c.span / 2, c.span / 2, nx), np.zeros(nx)
    y = np.linspace(-c.width / 2, c.width / 2, ny)
    points = np.zeros((nx, ny, 3))
    points[..., 0] = x[:, None]
    points[..., 1] = y[None, :]
    points[..., 2] = z[:, None]
    points = points.reshape(-1, 3) + np.asarray(c.center)
    elements = []
    for i in range(nx - 1):
        for j in range(ny - 1):
            k = i * ny + j
            elements += [k, k + ny, k + ny + 1, k, k + ny + 1, k + 1]
    if c.pins == "edges":
        pins = [*range(ny), *range((nx - 1) * ny, nx * ny)]
    elif c.pins == "corners":
        pins = [0, ny - 1, (nx - 1) * ny, nx * ny - 1]
    else:
        pins = sorted(set(c.pin_ids))
    return points, elements, pins


def _cloth_xml(
    c: Cloth, contact_time: float = 1.0, contact_length: float = 1.0
) -> tuple[str, list[str]]:
    """The flexcomp of a cloth, and the bodies of the (unpinned) nodes used as its reference
    points: every other node along each side, so a 20 x 20 sheet reports 100."""
    points, elements, pins = cloth_layout(c)
    nx, ny = c.count
    pinned = set(pins)
    refs = [
        f"{c.name}_{i * ny + j}"
        for i in range(0, nx, 2)
        for j in range(0, ny, 2)
        if i * ny + j not in pinned
    ]
    # Contact softness follows the creature's scale (see `compose`).
    solimp = f'solimp="0.9 0.95 {0.001 * contact_length:.6g} 0.5 2" ' if contact_length != 1 else ""
    xml = (
        f'<flexcomp name="{c.name}" type="direct" dim="2" '
        # Pinned nodes drop their share of the mass: ask for more so `mass` moves.
        f'mass="{c.mass * nx * ny / (nx * ny - len(pins)):.6g}" '
        f'radius="{c.radius}" rgba="{_f(c.rgba)}" '
        f'point="{_f(points.ravel())}" element="{" ".join(map(str, elements))}">'
        f'<contact selfcollide="none" {SUPPORT_COLLISION} condim="3" '
        f'solref="{_f(np.array(c.contact_solref) * [contact_time, 1.0])}" {solimp}'
        f'friction="{c.friction} 0.005 0.0001"/>'
        f'<edge equality="true" solref="{_f(c.edge_solref)}"/>'
        f'<pin id="{" ".join(map(str, pins))}"/>'
        "</flexcomp>"
    )
    return xml, refs


def grass_blades(g: Grass | None) -> list[Rod]:
    """The blades of a grass field as rods rooted in the ground, seeded jitter included."""
    if g is None:
        return []
    rng = np.random.default_rng(g.seed)
    blades = []
    for i in range(g.count[0]):
        for j in range(g.count[1]):
            dx, dy = rng.uniform(-g.jitter, g.jitter, 2) * np.asarray(g.spacing)
            blades.append(
                Rod(
                    name=f"blade{i}_{j}_",
                    base=(
                        g.origin[0] + i * g.spacing[0] + dx,
                        g.origin[1] + j * g.spacing[1] + dy,
                        0.0,
                    ),
                    direction=(0.0, 0.0, 1.0),
                    length=g.height,
                    radius=g.radius,
                    segments=g.segments,
                    bending_stiffness=g.bending_stiffness,
                    damping=g.damping,
                    density=g.density,
                    friction=g.friction,
                    touch=g.touch,
                    rgba=(0.35, 0.6, 0.2, 1.0),
                )
            )
    return blades


def _rod_xml(r: Rod, dt: float, shaken: bool = False) -> tuple[str, str, list[str], list[str]]:
    """A rod's bodies (a chain from its base), its far-end pin, and body and joint names;
    `shaken`: hung from anchors a shake moves (`_shaken_base`).

    Thin, light segments on stiff hinges ring faster than the time step can follow, so each
    hinge gets an armature (rotor inertia) that holds its frequency to 1/(2 dt)."""
    n = r.segments
    seg = r.length / n
    d = np.asarray(r.direction, float) / np.linalg.norm(r.direction)
    # The chain's frame: x along the rod, z as close to world up as x allows.
    z = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.95 else np.array([1.0, 0.0, 0.0])
    y = np.cross(z, d)
    y /= np.linalg.norm(y)
    frame = np.stack([d, y, np.cross(d, y)], axis=1)
    mass = r.density * np.pi * r.radius**2 * seg
    k = r.bending_stiffness / seg
    armature = 4.0 * k * dt * dt
    # Pinned at both ends, the rod is built hanging with its slack (its springs' rest shape).
    slope = hanging_angles(n, seg, r.slack) if r.anchored == "both" else np.zeros(n)
    coll = f'{SUPPORT_COLLISION} group="{GROUP_SUPPORT}" friction="{r.friction} 0.005 0.0001"'
    untouched = f'{NO_COLLISION} group="{GROUP_SCENERY}"'
    chain = ""
    for i in reversed(range(n)):
        if i == 0:
            pos = f'pos="{_f(r.base)}" quat="{_frame_quat(frame @ _rot_y(slope[0]))}"'
        else:
            pos = f'pos="{seg:.6g} 0 0" quat="{_quat_y(slope[i] - slope[i - 1])}"'
        tip = ""
        if i == n - 1 and r.tip_mass > 0:
            tip = (
                f'<body name="{r.name}_tip_mass" pos="{seg:.6g} 0 0">'
                f'<geom type="sphere" size="{r.radius:.6g}" mass="{r.tip_mass}" '
                f'{NO_COLLISION} rgba="0.8 0.2 0.2 1"/></body>'
            )
        chain = (
            f'<body name="{r.name}{i}" {pos}>'
            f'<joint name="{r.name}{i}_bend_y" type="hinge" axis="0 1 0" stiffness="{k:.6g}" '
            f'damping="{r.damping}" armature="{armature:.6g}"/>'
            f'<joint name="{r.name}{i}_bend_z" type="hinge" axis="0 0 1" stiffness="{k:.6g}" '
            f'damping="{r.damping}" armature="{armature:.6g}"/>'
            f'<geom name="{r.name}{i}" type="capsule" fromto="0 0 0 {seg:.6g} 0 0" '
            f'size="{r.radius:.6g}" mass="{mass:.6g}" rgba="{_f(r.rgba)}" '
            f"{coll if r.touch == 'all' or i == n - 1 else untouched}/>"
            f'<site name="{r.name}{i}_ref" pos="{seg / 2:.6g} 0 {r.radius:.6g}" size="0.003"/>'
            f"{tip}{chain}</body>"
        )
    if r.anchored == "both" and r.stretch_stiffness > 0:
        first = f'pos="{_f(r.base)}" quat="{_frame_quat(frame @ _rot_y(slope[0]))}"'
        chain = (
            f'<body name="{r.name}_end_spring" pos="{_f(r.base)}" quat="{_frame_quat(frame)}">'
            '<inertial pos="0 0 0" mass="0.002" diaginertia="1e-8 1e-8 1e-8"/>'
            f'<joint name="{r.name}_stretch" type="slide" axis="1 0 0" '
            f'stiffness="{r.stretch_stiffness}" damping="{max(r.damping, 0.05)}" '
            # The spring's rest sits behind the base, so at the built length it pulls with
            # the pretension.
            f'springref="{-r.pretension / r.stretch_stiffness:.6g}"/>'
            + chain.replace(first, f'pos="0 0 0" quat="{_quat_y(slope[0])}"', 1)
            + "</body>"
        )
    eq, end = "", "world"
    base_joints: list[str] = []
    if shaken:
        chain, eq, base_joints = _shaken_base(r.name, list(r.base), chain)
        end = f"{r.name}_anchor"
    if r.anchored == "both":
        eq += (
            f'<connect name="{r.name}_end" body1="{r.name}{n - 1}" body2="{end}" '
            f'anchor="{seg:.6g} 0 0" solref="0.005 1"/>'
        )
    bodies = [f"{r.name}{i}" for i in range(n)]
    joints = [f"{r.name}{i}_bend_{a}" for i in range(n) for a in "yz"]
    if r.anchored == "both" and r.stretch_stiffness > 0:
        joints.insert(0, f"{r.name}_stretch")
    return chain, eq, bodies, base_joints + joints


def _creature_xml(m: Morphology, chains: LegChains) -> tuple[str, str, str]:
    """Dynamic creature, kinematic (mocap) copy, foot equalities and joint actuators."""
    # Every number comes at the creature's scale (skitter/morphology.py).
    dyn = f'{CREATURE_COLLISION} group="{GROUP_DYNAMIC}" friction="{m.friction} 0.005 0.0001"'
    kin = f'{NO_COLLISION} group="{GROUP_KINEMATIC}"'
    seg = dyn if m.leg_collision == "all" else f'{NO_COLLISION} group="{GROUP_DYNAMIC}"'
    root_geoms, kin_geoms = [], []
    for part in m.segments[0].parts:
        common = (
            f'type="{part.shape}" size="{_f(part.size)}" pos="{_f(part.pos)}" '
            f'rgba="{_f(part.rgba)}"'
        )
        root_geoms.append(f'<geom name="{part.name}" {common} {dyn} mass="{part.mass:.6g}"/>')
        kin_geoms.append(f'<geom name="kin_{part.name}" {common} {kin}/>')
    legs_xml, kin_legs, equalities, actuators = [], [], [], []
    g = m.joints
    for i, leg in enumerate(m.legs):  # the chains' order: row i is this leg
        name = leg.name
        inner = ""
        J = leg.n_joints  # its own: the chains pad a shorter leg, the model does not
        for k in reversed(range(J)):
            length = chains.lengths[i, k]
            radius = leg.radii[k]
            mass = leg.masses[k]
            lo, hi = chains.limits[i, k]
            foot = ""
            if k == J - 1:
                foot = (
                    f'<geom name="{name}_foot" type="sphere" size="{m.foot_radius:.6g}" '
                    f'pos="{_f([length, 0, 0])}" mass="0" {dyn} rgba="0.1 0.1 0.1 1"/>'
                    f'<site name="{name}_foot" pos="{_f([length, 0, 0])}" size="0.002"/>'
                )
            if k == 0:  # the hip, in the frame of the trunk segment the leg hangs from
                seg_pos, quat = leg.attach, _frame_quat(chains.frame[i])
            else:
                seg_pos, quat = np.array([chains.lengths[i, k - 1], 0, 0]), "1 0 0 0"
            inner = (
                f'<body name="{name}_seg{k}" pos="{_f(seg_pos)}" quat="{quat}">'
                + _hinge(f"{name}_j{k}", chains.axes[i, k], lo, hi, g.armature, g.damping)
                + f'<geom name="{name}_seg{k}" type="capsule" fromto="0 0 0 {length:.6g} 0 0" '
                f'size="{radius:.6g}" mass="{mass:.6g}" {seg} rgba="0.25 0.15 0.08 1"/>'
                f"{foot}{inner}</body>"
            )
            kin_legs.append(
                f'<body name="kin_{name}_seg{k}" mocap="true">'
                f'<geom type="capsule" fromto="0 0 0 {length:.6g} 0 0" size="{radius:.6g}" '
                f'{kin} rgba="{_f(m.leg_rgba)}"/></body>'
            )
            actuators.append(_servo(f"{name}_j{k}", g.kp[k], g.kd[k]))
        legs_xml.append((leg.segment, inner))
        tip = _f([chains.lengths[i, J - 1], 0, 0])
        equalities.append(
            f'<connect name="attach_{name}" body1="{name}_seg{J - 1}" body2="world" '
            f'anchor="{tip}" active="false" solref="{m.foot_time_constant:.6g} 1" '
            f'solimp="0.99 0.99 {m.foot_impedance_width:.6g}"/>'
        )
    app_dynamic, app_kinematic, app_actuators = _appendages_xml(m)
    on_segment = [[xml for k, xml in legs_xml if k == s] for s in range(len(m.segments))]
    trunk_dynamic, trunk_kinematic, trunk_actuators = _trunk_xml(m, dyn, kin, on_segment)
    dynamic = (
        '<body name="creature" pos="0 0 1"><freejoint name="creature_root"/>'
        + "".join(root_geoms)
        + "".join(on_segment[0])
        + app_dynamic
        + trunk_dynamic
        + "</body>"
    )
    kinematic = '<body name="kin_root" mocap="true">' + "".join(kin_geoms) + "</body>"
    kinematic += "".join(kin_legs) + app_kinematic + trunk_kinematic
    actuators_xml = "".join(actuators) + app_actuators + trunk_actuators
    return dynamic + kinematic, "".join(equalities), actuators_xml


def _trunk_xml(m: Morphology, dyn: str, kin: str, legs: list[list[str]]) -> tuple[str, str, str]:
    """The segments behind the root: a chain of bodies under the dynamic root, each on a
    yaw and a pitch hinge at its joint held by servos (their targets set every tick), its
    parts colliding as the root's do, with its legs (`legs[k]`, the bodies of segment k's);
    and their kinematic (mocap) copies."""
    inner, kinematic, actuators = "", [], []
    for b in range(len(m.segments) - 1, 0, -1):
        seg = m.segments[b]
        j = seg.joint
        assert j is not None  # every segment but the root has one
        geoms = "".join(
            f'<geom name="{p.name}" type="{p.shape}" size="{_f(p.size)}" pos="{_f(p.pos)}" '
            f'rgba="{_f(p.rgba)}" {dyn} mass="{p.mass:.6g}"/>'
            for p in seg.parts
        )
        turns = (("yaw", (0, 0, 1), j.yaw_limit), ("pitch", (0, 1, 0), j.pitch_limit))
        g = m.joints
        joints = "".join(
            _hinge(f"{seg.name}_{kind}", axis, -limit, limit, g.armature, g.damping)
            for kind, axis, limit in turns
        )
        inner = (
            f'<body name="seg_{seg.name}" pos="{_f(j.attach)}">'
            f"{joints}{geoms}{''.join(legs[b])}{inner}</body>"
        )
        kinematic.append(
            f'<body name="kin_seg_{seg.name}" mocap="true">'
            + "".join(
                f'<geom type="{p.shape}" size="{_f(p.size)}" pos="{_f(p.pos)}" '
                f'rgba="{_f(p.rgba)}" {kin}/>'
                for p in seg.parts
            )
            + "</body>"
        )
        actuators += [_servo(f"{seg.name}_{kind}", j.kp, j.kd) for kind, _, _ in turns]
    return inner, "".join(kinematic), "".join(actuators)


def _appendage_geoms(a: AppendageSpec, k: int, attrs: str, mass: float | None) -> str:
    """Segment k of appendage `a` in its own frame (x along it): a capsule, or a swollen
    hand, and at the tip a chela's fingers or a telson's bulb and barb. With a `mass` (the
    dynamic copy) the first geom carries it and the others none."""
    length, r = float(a.lengths[k]), float(a.radii[k])
    rgba = f'rgba="{_f(a.rgba)}"'
    massless = ' mass="0"' if mass is not None else ""
    rgba += massless
    last = k == a.n_joints - 1
    if last and a.swollen_tip:
        geoms = [
            f'<geom type="ellipsoid" size="{_f([length / 2, r, 0.7 * r])}" '
            f'pos="{_f([length / 2, 0, 0])}" {attrs} {rgba}/>'
        ]
    else:
        geoms = [
            f'<geom type="capsule" fromto="0 0 0 {length:.6g} 0 0" size="{r:.6g}" {attrs} {rgba}/>'
        ]
    if last and a.tip == "pincer":
        # Two fingers, a fixed one and the movable dactyl, opening about 30°.
        f = 0.7 * length
        for sign in (1.0, -1.0):
            end = [length + f * np.cos(0.26), sign * f * np.sin(0.26), 0.0]
            geoms.append(
                f'<geom type="capsule" fromto="{_f([length * 0.95, sign * 0.4 * r, 0])} '
                f'{_f(end)}" size="{0.3 * r:.6g}" {attrs} {rgba}/>'
            )
    elif last and a.tip == "sting":
        bulb = [length + 1.2 * r, 0.0, 0.0]
        geoms.append(
            f'<geom type="ellipsoid" size="{_f([1.4 * r, 1.1 * r, 1.1 * r])}" '
            f'pos="{_f(bulb)}" {attrs} {rgba}/>'
        )
        barb = [length + 3.0 * r, 0.0, -1.6 * r]
        geoms.append(
            f'<geom type="capsule" fromto="{_f([length + 2.4 * r, 0, -0.3 * r])} {_f(barb)}" '
            f'size="{0.3 * r:.6g}" {attrs} rgba="0.12 0.08 0.05 1"{massless}/>'
        )
    if mass is not None:
        geoms[0] = geoms[0].replace('mass="0"', f'mass="{mass:.6g}"')
    return "".join(geoms)


def _appendages_xml(m: Morphology) -> tuple[str, str, str]:
    """The appendages: chains under the dynamic root, each joint held by a position servo
    (its target is rest plus sway, set every tick), touching nothing; and their kinematic
    (mocap) copies, one body per segment."""
    if not m.appendages:
        return "", "", ""
    chains = LegChains.of_specs(m.appendages)
    g = m.joints
    hidden = f'{NO_COLLISION} group="{GROUP_DYNAMIC}"'
    kin = f'{NO_COLLISION} group="{GROUP_KINEMATIC}"'
    dynamic, kinematic, actuators = [], [], []
    for i, a in enumerate(m.appendages):
        inner = ""
        for k in reversed(range(a.n_joints)):
            lo, hi = a.limits[k]
            if k == 0:
                pos, quat = a.attach, _frame_quat(chains.frame[i])
            else:
                pos, quat = np.array([a.lengths[k - 1], 0, 0]), "1 0 0 0"
            body_geoms = _appendage_geoms(a, k, hidden, float(a.masses[k]))
            inner = (
                f'<body name="{a.name}_seg{k}" pos="{_f(pos)}" quat="{quat}">'
                + _hinge(f"{a.name}_a{k}", a.axes[k], lo, hi, g.armature, g.damping)
                + f"{body_geoms}{inner}</body>"
            )
            kinematic.append(
                f'<body name="kin_{a.name}_seg{k}" mocap="true">'
                f"{_appendage_geoms(a, k, kin, None)}</body>"
            )
            actuators.append(_servo(f"{a.name}_a{k}", a.kp, a.kd))
        dynamic.append(inner)
    return "".join(dynamic), "".join(kinematic), "".join(actuators)


def _creature_names(morph: Morphology, chains: LegChains) -> ModelNames:
    """The names of one creature's elements the backend resolves (no supports')."""
    chain_joints = [(a.name, k) for a in morph.appendages for k in range(a.n_joints)]
    return ModelNames(
        support_bodies=(),
        support_sites=(),
        support_point_bodies=(),
        support_joints=(),
        leg_names=chains.names,
        n_joints=chains.n_joints,
        body_parts=tuple(p.name for seg in morph.segments for p in seg.parts),
        leg_joints=tuple(leg.n_joints for leg in morph.legs),
        appendage_joints=tuple(f"{name}_a{k}" for name, k in chain_joints),
        appendage_segments=tuple(f"{name}_seg{k}" for name, k in chain_joints),
        trunk_segments=tuple(seg.name for seg in morph.segments[1:]),
    )


ASSETS = """
<asset>
  <texture name="sky" type="skybox" builtin="gradient" rgb1="0.62 0.75 0.88" rgb2="0.95 0.96 0.98"
    width="256" height="256"/>
  <texture name="grid" type="2d" builtin="checker" rgb1="0.55 0.62 0.48" rgb2="0.50 0.57 0.44"
    width="256" height="256"/>
  <material name="ground" texture="grid" texrepeat="12 12" reflectance="0.05"/>
  <material name="wood" rgba="0.72 0.55 0.34 1"/>
  <material name="wood_alt" rgba="0.66 0.49 0.29 1"/>
  <material name="wood_dark" rgba="0.55 0.57 0.60 1"/>
  <material name="post" rgba="0.42 0.44 0.48 1"/>
</asset>
"""


# The attributes of a creature's elements that give or take a name.
_NAMED = re.compile(r'\b(name|joint|body1|body2|site)="([^"]*)"')


def _prefixed(xml: str, prefix: str) -> str:
    """`xml` (one creature's elements) with every name it gives and every name it refers
    to prefixed, the world's excepted."""

    def one(m: re.Match[str]) -> str:
        key, value = m.group(1), m.group(2)
        return m.group(0) if value == "world" else f'{key}="{prefix}{value}"'

    return _NAMED.sub(one, xml)


def compose(
    scene: SceneConfig,
    creature: Morphology | CreatureConfig | None,
    chains: LegChains | None,
    crowd: Sequence[tuple[str, Morphology, LegChains]] = (),
) -> tuple[str, ModelNames]:
    """The MJCF text of `scene`, with `creature` in it unless it is None (empty supports).
    A creature file not yet resolved (`CreatureConfig`) is resolved here; `chains` are its
    legs (`LegChains.of`). Several creatures come as `crowd` instead (creature None): (name
    prefix, morphology, chains) each, all at one scale (their contacts' softness follows
    it)."""
    # jacobian="sparse": these models (a few dozen dofs, most in separate leg chains) step
    # 20-30% faster with sparse constraint Jacobians than with the dense ones MuJoCo's
    # "auto" picks below 60 dofs (bench, same walking states stepped both ways).
    dt = 1.0 / scene.sim.physics_hz
    g = scene.ground
    # Every contact in these models is between the creature and a support, so contact
    # softness can follow the creature's scale (skitter/similarity.py): time constants × √s,
    # impedance widths × s, for both geoms of every pair (a default for the geoms that name
    # none, and the cloth's own). A foot then sinks by the same fraction of the creature at
    # every scale. At scale 1 nothing is written and the engine's defaults stand.
    morph = resolve(creature) if isinstance(creature, CreatureConfig) else creature
    if crowd:
        assert morph is None, "one creature, or a crowd"
        morph = crowd[0][1]
    contact_time, contact_length = 1.0, 1.0
    defaults = ""
    if morph is not None and morph.law.length != 1.0:
        contact_time, contact_length = morph.law.time, morph.law.length
        defaults = (
            f'<default><geom solref="{0.02 * contact_time:.6g} 1" '
            f'solimp="0.9 0.95 {0.001 * contact_length:.6g} 0.5 2"/></default>'
        )
    world = [
        # A spotlight rather than a directional light: its shadow map covers only the
        # scene, so the software renderer draws shadows without acne.
        '<light name="sun" directional="false" pos="0.4 -1.4 3.5" dir="0.05 0.35 -1" '
        'cutoff="50" exponent="1" diffuse="0.8 0.8 0.8" castshadow="true"/>',
        f'<geom name="ground" type="plane" size="{g.size} {g.size} 0.1" pos="0 0 {g.height}" '
        f'material="ground" {SUPPORT_COLLISION} '
        f'group="{GROUP_SUPPORT if g.footholds else GROUP_SCENERY}" '
        f'friction="{g.friction} 0.005 0.0001"/>',
    ]
    for t in scene.terrain:
        size = t.size if t.shape == "box" else t.size[:2]
        world.append(
            f'<geom name="{t.name}" type="{t.shape}" pos="{_f(t.pos)}" size="{_f(size)}" '
            f'euler="{_f(np.radians(t.euler_deg))}" rgba="{_f(t.rgba)}" {SUPPORT_COLLISION} '
            f'group="{GROUP_SUPPORT}" friction="{t.friction} 0.005 0.0001"/>'
        )
    equality, actuators = [], []
    support_bodies: list[str] = []
    support_joints: list[str] = []
    # The supports a shake moves hang from anchors it can move (`_shaken_base`).
    shaken = {d.target for d in scene.disturbances if d.kind == "shake"}
    if scene.bridge is not None:
        bx, beq, support_bodies, support_joints = _bridge_xml(
            scene.bridge, bridge_layout(scene.bridge), "bridge" in shaken
        )
        world.append(bx)
        equality.append(beq)
    blades = grass_blades(scene.grass)
    for rod in [*scene.rods, *blades]:
        rx, req, rbodies, rjoints = _rod_xml(rod, dt, rod.name in shaken and rod not in blades)
        world.append(rx)
        equality.append(req)
        # A blade's reference point is its tip alone: hundreds of blades, one point each.
        support_bodies += rbodies[-1:] if rod in blades else rbodies
        support_joints += rjoints
    point_bodies: list[str] = []
    if scene.cloth is not None:
        cxml, point_bodies = _cloth_xml(scene.cloth, contact_time, contact_length)
        world.append(cxml)
    members: list[ModelNames] = []
    if morph is not None and chains is not None and not crowd:
        crowd = [("", morph, chains)]
    for prefix, member, member_chains in crowd:
        cx, ceq, cact = _creature_xml(member, member_chains)
        if prefix:
            cx, ceq, cact = _prefixed(cx, prefix), _prefixed(ceq, prefix), _prefixed(cact, prefix)
        world.append(cx)
        equality.append(ceq)
        actuators.append(cact)
        members.append(replace(_creature_names(member, member_chains), prefix=prefix))
    xml = f"""<mujoco model="skitter_{scene.name}">
<compiler angle="radian" autolimits="true" inertiafromgeom="true" boundinertia="{MIN_INERTIA:g}"/>
<option timestep="{dt:.6g}" integrator="implicitfast" cone="elliptic" jacobian="sparse"
  solver="{scene.sim.solver}" tolerance="{scene.sim.tolerance:.3g}"
  iterations="{scene.sim.iterations}"
  gravity="{_f(scene.sim.gravity)}"/>
<visual>
  <global offwidth="1920" offheight="1080"/>
  <quality shadowsize="4096"/>
  <headlight ambient="0.35 0.35 0.35" diffuse="0.4 0.4 0.4"/>
</visual>
{defaults}
{ASSETS}
<worldbody>
{chr(10).join(world)}
</worldbody>
<equality>{"".join(equality)}</equality>
<actuator>{"".join(actuators)}</actuator>
</mujoco>"""
    names = ModelNames(
        support_bodies=tuple(support_bodies),
        support_sites=tuple(f"{b}_ref" for b in support_bodies),
        support_point_bodies=tuple(point_bodies),
        support_joints=tuple(support_joints),
        leg_names=(),
        n_joints=0,
        body_parts=(),
    )
    if len(members) == 1 and not members[0].prefix:  # one creature, as named in it
        names = replace(
            members[0],
            support_bodies=names.support_bodies,
            support_sites=names.support_sites,
            support_point_bodies=names.support_point_bodies,
            support_joints=names.support_joints,
        )
    elif members:
        names = replace(names, crowd=tuple(members))
    return xml, names
