"""Find, parse, override and validate scene and creature files."""

from __future__ import annotations

import copy
import math
import re
import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from skitter.config.creature import CreatureConfig
from skitter.config.disturbance_checks import check_disturbances
from skitter.config.names import check_model_names
from skitter.config.scene import (
    MAX_CLOTH_NODES,
    MAX_GRASS_BLADES,
    MIN_GRAVITY,
    MIN_SEGMENT,
    SceneConfig,
    Start,
)
from skitter.config.schema import from_dict
from skitter.errors import ConfigError
from skitter.gaits import PATTERNS, gait_problem

if TYPE_CHECKING:
    from skitter.morphology import Morphology

__all__ = [
    "LoadedRun",
    "Member",
    "find_file",
    "load_creature",
    "load_run",
    "load_scene",
    "packaged_names",
    "parse_overrides",
    "read_toml",
]


@dataclass(frozen=True)
class LoadedRun:
    scene: SceneConfig
    creature: CreatureConfig  # with `members`: the first one's
    scene_source: str
    creature_source: str
    # A scene with `[[creatures]]`: each of them, in order; empty for a scene with one.
    members: tuple[Member, ...] = ()


@dataclass(frozen=True)
class Member:
    """One creature of a scene with `[[creatures]]`."""

    name: str
    # The run as this creature sees it: the scene with its own creature, start, command
    # and goal (and no `creatures`), and its creature file.
    run: LoadedRun
    start_delay: float
    entry: str  # the scene's field holding it: "creatures[3]"


def packaged_names(kind: str) -> list[str]:
    """Names of the packaged scenes or creatures (`kind` is 'scenes' or 'creatures')."""
    folder = resources.files("skitter") / "assets" / kind
    return sorted(
        p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml")
    )


def find_file(name_or_path: str, kind: str) -> Path:
    """A packaged name ('bridge') or a path to a .toml file."""
    if not name_or_path.strip():
        raise ConfigError("command line", kind[:-1], f"an empty {kind[:-1]} name or path")
    if "\x00" in name_or_path:
        raise ConfigError("command line", kind[:-1], "a NUL character in a name or path")
    path = Path(name_or_path)
    if path.suffix == ".toml" or "/" in name_or_path:
        try:
            if path.is_dir():
                raise ConfigError(name_or_path, "", "is a folder, not a file")
            if not path.is_file():
                found = path.exists()
                raise ConfigError(
                    name_or_path, "", "is not a regular file" if found else "file not found"
                )
        except OSError as exc:
            raise ConfigError(name_or_path, "", f"cannot open: {exc.strerror or exc}") from None
        return path
    # Looked up among the packaged names, not probed on disk: any text may be given here.
    names = packaged_names(kind)
    if name_or_path not in names:
        raise ConfigError(
            name_or_path, "", f"no packaged {kind[:-1]} of that name (known: {', '.join(names)})"
        )
    packaged = resources.files("skitter") / "assets" / kind / f"{name_or_path}.toml"
    return Path(str(packaged))


# Byte-order marks of encodings other than UTF-8, longest first (UTF-32-LE starts like -16).
_BOMS = (
    (b"\xff\xfe\x00\x00", "UTF-32"),
    (b"\x00\x00\xfe\xff", "UTF-32"),
    (b"\xff\xfe", "UTF-16"),
    (b"\xfe\xff", "UTF-16"),
)
MAX_FILE_BYTES = 16 * 2**20  # a scene or creature file; the packaged ones are a few kB


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file, read as bytes and decoded as UTF-8 so a bad byte is named."""
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise ConfigError(
                str(path),
                "",
                f"is {size / 2**20:.0f} MiB; a scene or creature file is at most "
                f"{MAX_FILE_BYTES // 2**20} MiB",
            )
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(str(path), "", f"cannot read: {exc.strerror or exc}") from None
    for bom, encoding in _BOMS:
        if raw.startswith(bom):
            raise ConfigError(
                str(path),
                "",
                f"is {encoding} text (it starts with a byte-order mark); save it as UTF-8",
            )
    raw = raw.removeprefix(b"\xef\xbb\xbf")  # UTF-8 with a byte-order mark is still UTF-8
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ConfigError(
            str(path),
            "",
            f"not UTF-8 text: byte 0x{raw[exc.start]:02x} on line {line} (save the file as UTF-8)",
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), "", f"malformed TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(str(path), "", "malformed TOML: nested too deeply") from None


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """`--set a.b=value` items: the value is read as a TOML value, else as a plain string."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError("--set", item, "expected dotted.key=value")
        try:
            parsed = tomllib.loads(f"v = {raw}")
        except tomllib.TOMLDecodeError:
            parsed = {}
        except RecursionError:
            raise ConfigError("--set", key, "the value is nested too deeply") from None
        # One TOML value, nothing after it: text that parses only by adding more keys or
        # tables ("1\nname = 'x'") is not a value, and is taken as the plain string it is.
        out[key] = parsed["v"] if list(parsed) == ["v"] else raw
    return out


# A list index in a dotted key: ASCII digits only (str.isdigit also admits '²', which int()
# refuses), short enough to be an index at all.
_INDEX = re.compile(r"[0-9]{1,9}")


def _apply_overrides(data: dict[str, Any], overrides: dict[str, Any], source: str) -> None:
    for dotted, given in overrides.items():
        # A copy: a later key reaching into this value ("disturbances.0.seed" after
        # "disturbances") must not change the caller's (a sweep's [set], shared by its runs).
        value = copy.deepcopy(given)
        parts = dotted.split(".")
        node: Any = data
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):
                if not _INDEX.fullmatch(part) or int(part) >= len(node):
                    shown = part if len(part) <= 20 else part[:20] + "..."
                    raise ConfigError(
                        source, dotted, f"no entry {shown!r} in that list of {len(node)}"
                    )
                if last:
                    node[int(part)] = value
                else:
                    node = node[int(part)]
            elif isinstance(node, dict):
                if last:
                    node[part] = value
                else:
                    node = node.setdefault(part, {})
            else:
                raise ConfigError(source, dotted, "cannot set a field inside a plain value")


def _load(
    kind: str, cls: type, name_or_path: str, overrides: dict[str, Any] | None, override_label: str
) -> tuple[Any, str, dict[str, Any]]:
    """Find, parse, override and validate one file; `kind` is 'scenes' or 'creatures'.
    Returns the config, the source naming it in errors and the parsed table."""
    path = find_file(name_or_path, kind)
    source = str(path) if "/" in name_or_path or name_or_path.endswith(".toml") else name_or_path
    data = read_toml(path)
    if overrides:
        _apply_overrides(data, overrides, f"{source} ({override_label})")
    return from_dict(cls, data, source), source, data


def load_creature(
    name_or_path: str, overrides: dict[str, Any] | None = None
) -> tuple[CreatureConfig, str]:
    creature, source, _ = _load(
        "creatures", CreatureConfig, name_or_path, overrides, "--set creature.*"
    )
    _check_creature(creature, source)
    return creature, source


def load_scene(
    name_or_path: str, overrides: dict[str, Any] | None = None
) -> tuple[SceneConfig, str]:
    scene, source, data = _load("scenes", SceneConfig, name_or_path, overrides, "--set")
    if scene.creatures is not None:
        for key in _PER_CREATURE:
            if key in data:
                raise ConfigError(
                    source,
                    key,
                    "a scene with [[creatures]] gives each its own creature, start, command and "
                    "goal in its entry; remove the top-level one",
                )
    _check_scene(scene, source)
    return scene, source


# The keys a scene with one creature gives at its top, and one with several in each entry.
_PER_CREATURE = ("creature", "start", "command", "goal")


def load_run(
    scene_name: str, creature_name: str | None = None, overrides: dict[str, Any] | None = None
) -> LoadedRun:
    """Load a scene and its creature; overrides starting with 'creature.' go to the creature."""
    overrides = overrides or {}
    scene_over = {k: v for k, v in overrides.items() if not k.startswith("creature.")}
    creature_over = {
        k.removeprefix("creature."): v for k, v in overrides.items() if k.startswith("creature.")
    }
    scene, scene_source = load_scene(scene_name, scene_over)
    if scene.creatures is not None:
        return _load_members(scene, scene_source, creature_name, creature_over)
    creature_ref = scene.creature if creature_name is None else creature_name
    creature, creature_source = load_creature(creature_ref, creature_over)
    _check_pair(scene, creature, creature_source, scene_source)
    run = LoadedRun(scene, creature, scene_source, creature_source)
    check_model_names(run)
    return run


def _load_members(
    scene: SceneConfig,
    scene_source: str,
    creature_name: str | None,
    creature_over: dict[str, Any],
) -> LoadedRun:
    """A scene with `[[creatures]]`: each entry's creature file (`creature_name` replaces
    every one, and the `creature.*` overrides apply to every one), checked against the
    scene with that entry's start, command and goal. They share one scale."""
    assert scene.creatures is not None
    files: dict[str, tuple[CreatureConfig, str]] = {}  # each file loaded once
    members = []
    for i, entry in enumerate(scene.creatures):
        where = f"creatures[{i}]"
        ref = entry.creature if creature_name is None else creature_name
        if ref not in files:
            files[ref] = load_creature(ref, creature_over)
        creature, creature_source = files[ref]
        own = replace(
            scene,
            creature=ref,
            start=entry.start,
            command=entry.command,
            goal=entry.goal,
            creatures=None,
        )
        try:
            _check_pair(own, creature, creature_source, scene_source)
        except ConfigError as exc:
            if exc.source != scene_source:
                raise
            field = f"{where}.{exc.field}" if exc.field else where
            raise ConfigError(scene_source, field, exc.reason) from None
        run = LoadedRun(own, creature, scene_source, creature_source)
        members.append(Member(entry.name, run, entry.start_delay, where))
        first = members[0].run.creature
        if creature.scale != first.scale:
            raise ConfigError(
                scene_source,
                f"{where}.creature",
                f"{creature.name!r} is at scale {creature.scale:g} and {first.name!r} "
                f"(creatures[0]) at {first.scale:g}: the creatures of one scene share one "
                "scale (the contacts' softness and the rates follow it)",
            )
    head = members[0].run
    loaded = LoadedRun(scene, head.creature, scene_source, head.creature_source, tuple(members))
    check_model_names(loaded)
    return loaded


def _check_unique(names: list[str], source: str, list_key: str) -> None:
    """Raise ConfigError at the second entry of `list_key` that repeats an earlier name."""
    first: dict[str, int] = {}
    for i, name in enumerate(names):
        if name in first:
            raise ConfigError(
                source, f"{list_key}[{i}].name", f"{name!r} is already {list_key}[{first[name]}]"
            )
        first[name] = i


def _check_chain(chain: Any, where: str, joints: int, rule: str, source: str) -> None:
    """A leg's or an appendage's per-joint lists: `joints` entries each, non-zero axes,
    limits [low, high] holding the rest angle."""
    per_joint = {
        "segment_lengths": chain.segment_lengths,
        "segment_radii": chain.segment_radii,
        "segment_masses": chain.segment_masses,
        "joint_axes": chain.joint_axes,
        "joint_limits_deg": chain.joint_limits_deg,
        "rest_angles_deg": chain.rest_angles_deg,
    }
    for key, values in per_joint.items():
        if len(values) != joints:
            raise ConfigError(
                source, f"{where}.{key}", f"has {len(values)} entries; {rule} ({joints})"
            )
    for k, axis in enumerate(chain.joint_axes):
        if len(axis) != 3 or np.linalg.norm(axis) < 1e-9:
            raise ConfigError(source, f"{where}.joint_axes[{k}]", "must be a non-zero 3-vector")
    for k, (lim, rest) in enumerate(
        zip(chain.joint_limits_deg, chain.rest_angles_deg, strict=True)
    ):
        if len(lim) != 2 or lim[0] >= lim[1]:
            raise ConfigError(source, f"{where}.joint_limits_deg[{k}]", "must be [low, high]")
        if not lim[0] <= rest <= lim[1]:
            raise ConfigError(
                source, f"{where}.rest_angles_deg[{k}]", f"{rest} is outside the joint limits"
            )


def _check_segments(c: CreatureConfig, source: str) -> None:
    """Trunk segments: unique names, each with a part of its own and behind the one before
    it; every part and leg pair on the root or on a segment that exists; the root part on
    the root."""
    _check_unique([seg.name for seg in c.segments], source, "segments")
    names = {seg.name for seg in c.segments}
    if c.body[0].segment:
        raise ConfigError(
            source, "body[0].segment", "the first part is the root's: it names no segment"
        )
    for i, part in enumerate(c.body):
        if part.segment and part.segment not in names:
            raise ConfigError(
                source, f"body[{i}].segment", f"no segment named {part.segment!r} in [[segments]]"
            )
    for i, leg in enumerate(c.legs):
        if leg.segment and leg.segment not in names:
            raise ConfigError(
                source, f"legs[{i}].segment", f"no segment named {leg.segment!r} in [[segments]]"
            )
    for k, seg in enumerate(c.segments):
        if not any(p.segment == seg.name for p in c.body):
            raise ConfigError(
                source, f"segments[{k}]", f"segment {seg.name!r} has no [[body]] part naming it"
            )
        if seg.attach[0] >= 0.0:
            raise ConfigError(
                source,
                f"segments[{k}].attach",
                "a segment follows behind the one before it: its joint's x must be negative",
            )


def _check_appendages(c: CreatureConfig, source: str) -> None:
    """Appendages: unique names, each chain well formed, a sway within the joint limits,
    an unpaired one on the midline."""
    names = [f"{side}_{a.name}" for a in c.appendages if a.paired for side in "LR"]
    names += [a.name for a in c.appendages if not a.paired]
    taken = {f"{side}{leg.name}" for leg in c.legs for side in "LR"}
    for i, a in enumerate(c.appendages):
        where = f"appendages[{i}]"
        mine = [f"{side}_{a.name}" for side in "LR"] if a.paired else [a.name]
        for name in mine:
            if names.count(name) > 1 or name in taken:
                raise ConfigError(source, f"{where}.name", f"{name!r} names two chains")
        joints = len(a.segment_lengths)
        _check_chain(a, where, joints, "one per joint, as segment_lengths", source)
        if a.sway_deg and len(a.sway_deg) != joints:
            raise ConfigError(
                source,
                f"{where}.sway_deg",
                f"has {len(a.sway_deg)} entries; give none or one per joint ({joints})",
            )
        for k, (lim, rest) in enumerate(zip(a.joint_limits_deg, a.rest_angles_deg, strict=True)):
            sway = a.sway_deg[k] if a.sway_deg else 0.0
            if rest - sway < lim[0] - 1e-9 or rest + sway > lim[1] + 1e-9:
                raise ConfigError(
                    source,
                    f"{where}.sway_deg[{k}]",
                    f"rest {rest:g} ± {sway:g} leaves the joint limits {list(lim)}",
                )
        if not a.paired and abs(a.attach[1]) > 1e-9:
            raise ConfigError(
                source,
                f"{where}.attach",
                "an unpaired appendage lies on the midline (attach y = 0); "
                "set paired = true for a left one and its mirror",
            )


def _check_creature(c: CreatureConfig, source: str) -> None:
    from skitter.kinematics import LegChains
    from skitter.morphology import resolve

    _check_unique([p.name for p in c.body], source, "body")
    _check_unique([leg.name for leg in c.legs], source, "legs")

    for i, leg in enumerate(c.legs):
        count = len(leg.segment_lengths)
        _check_chain(leg, f"legs[{i}]", count, "one per joint, as segment_lengths", source)
    # Legs may differ in joint count; gains are per joint index, for the longest leg's.
    joints = max(len(leg.segment_lengths) for leg in c.legs)
    _check_appendages(c, source)
    _check_segments(c, source)
    names = {f"{side}{leg.name}" for leg in c.legs for side in "LR"}
    for joints_key in ("kp", "ki", "kd"):
        values = getattr(c.joint_pid, joints_key)
        if len(values) != joints:
            raise ConfigError(
                source,
                f"joint_pid.{joints_key}",
                f"needs one gain per joint index, as many as the most joints of any leg ({joints})",
            )
    unknown = set(c.gait.phase_offsets) - names
    if unknown:
        raise ConfigError(source, f"gait.phase_offsets.{sorted(unknown)[0]}", "no leg of that name")
    missing = names - set(c.gait.phase_offsets)
    if missing and not c.gait.pattern:
        raise ConfigError(
            source,
            "gait.phase_offsets",
            f"missing legs {sorted(missing)} (name every leg, or set gait.pattern to a preset: "
            f"{', '.join(PATTERNS)})",
        )
    problem = gait_problem(c.gait, [f"{side}{leg.name}" for side in "LR" for leg in c.legs])
    if problem is not None:
        raise ConfigError(source, *problem)
    m = resolve(c)
    # A one-off check: by the numpy reference, which needs no compiler (sim.kernels).
    chains = replace(LegChains.of(m), compiled=False)
    reach = chains.stride_reach_error(m.gait.stride_length, m.posture.body_height)
    if reach is not None:
        # The posture rule stands the root part over the centre of the feet. A root far from
        # that centre (a head listed first) shifts every foot, whatever the stride.
        centre = chains.rest_feet()[:, :2].mean(axis=0)
        offset = float(np.linalg.norm(centre))
        if offset > 0.1 * float(chains.lengths.sum(axis=1).mean()):
            raise ConfigError(
                source,
                "body[0]",
                f"the legs' rest footprint is centred {offset:.3f} m from the root part "
                f"{c.body[0].name!r}, and skitter stands the root over the centre of the feet: "
                "list first the trunk part the legs surround, with attach points and body "
                f"parts' pos around it ({reach})",
            )
        raise ConfigError(source, "gait.stride_length", reach)


def _check_scene(s: SceneConfig, source: str) -> None:
    if s.sim.control_hz > s.sim.physics_hz:
        raise ConfigError(
            source,
            "sim.control_hz",
            f"{s.sim.control_hz} Hz is above the physics rate ({s.sim.physics_hz} Hz)",
        )
    ratio = s.sim.physics_hz / s.sim.control_hz
    if abs(ratio - round(ratio)) > 1e-9:
        raise ConfigError(
            source, "sim.control_hz", "the physics rate must be a whole multiple of it"
        )
    for key in ("width", "height"):
        if getattr(s.video, key) % 16:
            raise ConfigError(source, f"video.{key}", "must be a multiple of 16 (H.264 blocks)")
    if s.creatures is None and s.start is None:
        raise ConfigError(source, "start", "required key is missing (or give [[creatures]])")
    if s.creatures is not None:
        _check_unique([c.name for c in s.creatures], source, "creatures")
    _check_unique([r.name for r in s.rods], source, "rods")
    _check_unique([t.name for t in s.terrain], source, "terrain")
    g = float(np.linalg.norm(s.sim.gravity))
    if g < MIN_GRAVITY:
        raise ConfigError(
            source,
            "sim.gravity",
            f"|g| = {g:.3g} m/s² is below {MIN_GRAVITY} m/s²: a creature stands and loads its "
            "supports by its weight, so it needs gravity",
        )
    starts = [("start", s.start)] if s.start is not None else []
    starts += [(f"creatures[{i}].start", c.start) for i, c in enumerate(s.creatures or ())]
    for where, start in starts:
        _check_start(start, s.sim.gravity, source, where)
    if s.grass is not None and s.grass.count[0] * s.grass.count[1] > MAX_GRASS_BLADES:
        n = s.grass.count[0] * s.grass.count[1]
        raise ConfigError(
            source, "grass.count", f"{n} blades is over the limit of {MAX_GRASS_BLADES}"
        )
    # Rods and blades are chains of capsules: each must be long enough for the engine to
    # build (a length that underflows when divided by the segments is no length at all).
    lengths = [(f"rods[{i}].length", r.length, r.segments) for i, r in enumerate(s.rods)]
    if s.grass is not None:
        lengths.append(("grass.height", s.grass.height, s.grass.segments))
    for field, length, segments in lengths:
        if length / segments < MIN_SEGMENT:
            raise ConfigError(
                source,
                field,
                f"{length:g} m in {segments} segments makes segments of {length / segments:.3g} m; "
                f"each must be at least {MIN_SEGMENT:g} m",
            )
    for i, r in enumerate(s.rods):
        if np.linalg.norm(r.direction) < 1e-9:
            raise ConfigError(source, f"rods[{i}].direction", "must be a non-zero vector")
        if r.pretension > 0 and (r.anchored != "both" or r.stretch_stiffness <= 0):
            raise ConfigError(
                source,
                f"rods[{i}].pretension",
                "needs anchored = 'both' and a stretch_stiffness to hold it",
            )
    if s.cloth is not None:
        _check_cloth(s.cloth, source)
    for i, t in enumerate(s.terrain):
        need = 3 if t.shape == "box" else 2
        if len(t.size) != need:
            raise ConfigError(source, f"terrain[{i}].size", f"a {t.shape} needs {need} values")
    check_disturbances(s, source)


def _check_start(start: Start, gravity: Any, source: str, where: str) -> None:
    """A start's vectors: 2 or 3 values, non-zero, the direction along the surface."""
    for key in ("position", "direction"):
        if len(getattr(start, key)) > 3:
            raise ConfigError(source, f"{where}.{key}", "expected 2 or 3 values")
    if start.up is not None and np.linalg.norm(start.up) < 1e-9:
        raise ConfigError(source, f"{where}.up", "must be a non-zero vector")
    g = np.asarray(gravity, float)
    up = -g / np.linalg.norm(g) if start.up is None else np.asarray(start.up)
    direction = np.zeros(3)
    direction[: len(start.direction)] = start.direction
    norm = float(np.linalg.norm(direction))
    if norm > 1e-9 and np.linalg.norm(np.cross(direction / norm, up / np.linalg.norm(up))) < 0.1:
        raise ConfigError(
            source,
            f"{where}.direction",
            "is (nearly) parallel to the up direction; it must lie along the surface walked on",
        )
    if np.linalg.norm(start.direction) < 1e-9:
        raise ConfigError(source, f"{where}.direction", "must be a non-zero vector")


def _check_cloth(c: Any, source: str) -> None:
    nx, ny = c.count
    if nx < 2 or ny < 2:
        raise ConfigError(source, "cloth.count", f"needs at least 2 x 2 nodes, got {nx} x {ny}")
    if nx * ny > MAX_CLOTH_NODES:
        raise ConfigError(
            source, "cloth.count", f"{nx * ny} nodes is over the limit of {MAX_CLOTH_NODES}"
        )
    if c.span > c.length:
        raise ConfigError(source, "cloth.span", "cannot exceed the cloth's length")
    if c.pins == "ids":
        if not c.pin_ids:
            raise ConfigError(source, "cloth.pin_ids", "pins = 'ids' needs node ids to pin")
        bad = [i for i in c.pin_ids if not 0 <= i < nx * ny]
        if bad:
            raise ConfigError(
                source,
                "cloth.pin_ids",
                f"no node {bad[0]}: the cloth has {nx * ny} (0 to {nx * ny - 1})",
            )


def _check_pair(s: SceneConfig, c: CreatureConfig, creature_source: str, scene_source: str) -> None:
    from skitter.kinematics import LegChains
    from skitter.morphology import resolve
    from skitter.steering import command_limit_error

    m = resolve(c)
    chains = LegChains.of(m)
    holds = chains.nominal_footholds(m.posture.body_height)
    period = m.gait.period  # times follow √scale (skitter/similarity.py)
    dt = 1.0 / (s.sim.control_hz * m.rate_factor)
    at = "" if m.scale == 1 else f" ({period:.3g} s at scale {m.scale:g})"
    if period < 4 * dt:
        raise ConfigError(
            creature_source,
            "gait.period",
            f"{c.gait.period} s{at} is shorter than four control steps ({4 * dt:.3g} s)",
        )
    # A sway sampled fewer than four times a period aliases (at one sample a period it
    # would stand still).
    for i, (entry, a) in enumerate(zip(c.appendages, m.appendages, strict=False)):
        if entry.sway_deg and any(entry.sway_deg) and a.sway_period < 4 * dt:
            raise ConfigError(
                creature_source,
                f"appendages[{i}].sway_period",
                f"{entry.sway_period} s{'' if m.scale == 1 else f' at scale {m.scale:g}'} is "
                f"shorter than four control steps ({4 * dt:.3g} s)",
            )
    # Stance and swing each last at least one control step (the speed limit divides by the
    # stance time; a swing shorter than a tick would never lift the foot).
    stance = m.gait.duty_factor * period
    if min(stance, period - stance) < dt:
        raise ConfigError(
            creature_source,
            "gait.duty_factor",
            f"{m.gait.duty_factor} of a {c.gait.period} s period{at} leaves a stance of "
            f"{stance:.3g} s and a swing of {period - stance:.3g} s; each must last at least "
            f"one control step ({dt:.3g} s)",
        )
    v_max = m.gait.stride_length / stance
    cmd = s.command
    checks: list[tuple[str, float | None, float, float]] = [
        ("command", cmd.forward, cmd.lateral, cmd.yaw_rate)
    ]
    forward, lateral, yaw = cmd.forward, cmd.lateral, cmd.yaw_rate
    for i, step in enumerate(cmd.schedule):
        # A schedule step changes what it sets; the rest holds from the step before.
        forward = forward if step.forward is None else step.forward
        lateral = lateral if step.lateral is None else step.lateral
        yaw = yaw if step.yaw_rate is None else step.yaw_rate
        checks.append((f"command.schedule[{i}]", forward, lateral, yaw))
    for field, forward, lateral, yaw in checks:
        error = command_limit_error(
            v_max if forward is None else forward, lateral, yaw, holds, v_max, m.walk_heading
        )
        if error:
            raise ConfigError(scene_source, field, error)
    if s.goal is not None:
        if s.goal.speed is not None and s.goal.speed > v_max:
            raise ConfigError(
                scene_source,
                "goal.speed",
                f"{s.goal.speed} m/s is above the creature's top speed {v_max:.3g} m/s "
                "(stride_length / (duty_factor × period))",
            )
        for i, w in enumerate(s.goal.waypoints):
            if len(w) != 3:
                raise ConfigError(scene_source, f"goal.waypoints[{i}]", "must be [x, y, z]")
    times = [step.t for step in cmd.schedule]
    if times != sorted(times):
        raise ConfigError(scene_source, "command.schedule", "steps must be sorted by t")
    _check_scale_fits(s, m, holds, creature_source, scene_source)


def _check_scale_fits(
    s: SceneConfig, m: Morphology, holds: Any, creature_source: str, scene_source: str
) -> None:
    """Refuse a scale whose footprint the scene cannot hold: on a bridge, the feet at their
    nominal footholds (across the walking direction, foot radius included) must fit on the
    boards' width, or the outer feet would stand on air beside them."""
    if s.bridge is None:
        return
    d = np.zeros(3)
    assert s.start is not None  # a creature's scene has its start
    d[: len(s.start.direction)] = s.start.direction
    # The body faces the start direction turned back by the walking heading (a crab walks
    # along its side).
    heading = float(np.arctan2(d[1], d[0])) - m.walk_heading
    # The footholds' extent across the span (world y, the boards' width), facing `heading`.
    across = np.sin(heading) * holds[:, 0] + np.cos(heading) * holds[:, 1]
    foot = m.foot_radius
    width = float(across.max() - across.min()) + 2.0 * foot
    board = s.bridge.board_size[1]
    if width > board * (1.0 + 1e-9):
        largest = math.floor(100.0 * m.scale * board / width) / 100.0
        raise ConfigError(
            creature_source,
            "scale",
            f"at scale {m.scale:g} the {m.name}'s feet stand {width:.3g} m apart across its "
            f"walking direction, wider than the bridge's {board:g} m boards "
            f"({scene_source}: bridge.board_size[1]); the largest scale that fits is {largest:g}",
        )
