"""Find, parse, override and validate scene and creature files."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from skitter.config.creature import CreatureConfig
from skitter.config.scene import SceneConfig
from skitter.config.schema import from_dict
from skitter.errors import ConfigError

__all__ = [
    "LoadedRun",
    "find_file",
    "load_creature",
    "load_run",
    "load_scene",
    "packaged_names",
    "parse_overrides",
]


@dataclass(frozen=True)
class LoadedRun:
    scene: SceneConfig
    creature: CreatureConfig
    scene_source: str
    creature_source: str


def packaged_names(kind: str) -> list[str]:
    """Names of the packaged scenes or creatures (`kind` is 'scenes' or 'creatures')."""
    folder = resources.files("skitter") / "assets" / kind
    return sorted(
        p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml")
    )


def find_file(name_or_path: str, kind: str) -> Path:
    """A packaged name ('bridge') or a path to a .toml file."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or "/" in name_or_path:
        if not path.is_file():
            raise ConfigError(name_or_path, "", "file not found")
        return path
    packaged = resources.files("skitter") / "assets" / kind / f"{name_or_path}.toml"
    if not packaged.is_file():
        names = ", ".join(packaged_names(kind))
        raise ConfigError(
            name_or_path, "", f"no packaged {kind[:-1]} of that name (known: {names})"
        )
    return Path(str(packaged))


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), "", f"malformed TOML: {exc}") from None
    except OSError as exc:
        raise ConfigError(str(path), "", f"cannot read: {exc.strerror}") from None


def parse_overrides(items: list[str]) -> dict[str, Any]:
    """`--set a.b=value` items: the value is read as a TOML value, else as a plain string."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ConfigError("--set", item, "expected dotted.key=value")
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw
        out[key] = value
    return out


def _apply_overrides(data: dict[str, Any], overrides: dict[str, Any], source: str) -> None:
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        node: Any = data
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ConfigError(source, dotted, f"no entry {part!r} in that list")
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
) -> tuple[Any, str]:
    """Find, parse, override and validate one file; `kind` is 'scenes' or 'creatures'."""
    path = find_file(name_or_path, kind)
    source = str(path) if "/" in name_or_path or name_or_path.endswith(".toml") else name_or_path
    data = _read_toml(path)
    if overrides:
        _apply_overrides(data, overrides, f"{source} ({override_label})")
    return from_dict(cls, data, source), source


def load_creature(
    name_or_path: str, overrides: dict[str, Any] | None = None
) -> tuple[CreatureConfig, str]:
    creature, source = _load(
        "creatures", CreatureConfig, name_or_path, overrides, "--set creature.*"
    )
    _check_creature(creature, source)
    return creature, source


def load_scene(
    name_or_path: str, overrides: dict[str, Any] | None = None
) -> tuple[SceneConfig, str]:
    scene, source = _load("scenes", SceneConfig, name_or_path, overrides, "--set")
    _check_scene(scene, source)
    return scene, source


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
    creature, creature_source = load_creature(creature_name or scene.creature, creature_over)
    _check_pair(scene, creature, creature_source, scene_source)
    return LoadedRun(scene, creature, scene_source, creature_source)


def _check_creature(c: CreatureConfig, source: str) -> None:
    from skitter.kinematics import LegChains

    joints = len(c.legs[0].segment_lengths)
    for i, leg in enumerate(c.legs):
        where = f"legs[{i}]"
        per_joint = {
            "segment_lengths": leg.segment_lengths,
            "segment_radii": leg.segment_radii,
            "segment_masses": leg.segment_masses,
            "joint_axes": leg.joint_axes,
            "joint_limits_deg": leg.joint_limits_deg,
            "rest_angles_deg": leg.rest_angles_deg,
        }
        for key, values in per_joint.items():
            if len(values) != joints:
                raise ConfigError(
                    source,
                    f"{where}.{key}",
                    f"has {len(values)} entries; every leg needs one per joint ({joints})",
                )
        for k, axis in enumerate(leg.joint_axes):
            if len(axis) != 3 or np.linalg.norm(axis) < 1e-9:
                raise ConfigError(source, f"{where}.joint_axes[{k}]", "must be a non-zero 3-vector")
        for k, (lim, rest) in enumerate(
            zip(leg.joint_limits_deg, leg.rest_angles_deg, strict=True)
        ):
            if len(lim) != 2 or lim[0] >= lim[1]:
                raise ConfigError(source, f"{where}.joint_limits_deg[{k}]", "must be [low, high]")
            if not lim[0] <= rest <= lim[1]:
                raise ConfigError(
                    source, f"{where}.rest_angles_deg[{k}]", f"{rest} is outside the joint limits"
                )
    names = {f"{side}{leg.name}" for leg in c.legs for side in "LR"}
    if len(names) != 2 * len(c.legs):
        raise ConfigError(source, "legs", "leg names must be unique")
    for joints_key in ("kp", "ki", "kd"):
        values = getattr(c.joint_pid, joints_key)
        if len(values) != joints:
            raise ConfigError(
                source, f"joint_pid.{joints_key}", f"needs one gain per joint ({joints})"
            )
    unknown = set(c.gait.phase_offsets) - names
    if unknown:
        raise ConfigError(source, f"gait.phase_offsets.{sorted(unknown)[0]}", "no leg of that name")
    missing = names - set(c.gait.phase_offsets)
    if missing:
        raise ConfigError(source, "gait.phase_offsets", f"missing legs {sorted(missing)}")
    chains = LegChains.from_config(c)
    reach = chains.stride_reach_error(
        c.gait.stride_length * c.scale, c.posture.body_height * c.scale
    )
    if reach is not None:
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
    for key in ("position", "direction"):
        if len(getattr(s.start, key)) > 3:
            raise ConfigError(source, f"start.{key}", "expected 2 or 3 values")
    if s.start.up is not None and np.linalg.norm(s.start.up) < 1e-9:
        raise ConfigError(source, "start.up", "must be a non-zero vector")
    names = [r.name for r in s.rods]
    if len(set(names)) != len(names):
        raise ConfigError(source, "rods", "rod names must be unique")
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
    if np.linalg.norm(s.start.direction) < 1e-9:
        raise ConfigError(source, "start.direction", "must be a non-zero vector")


def _check_cloth(c: Any, source: str) -> None:
    from skitter.config.scene import MAX_CLOTH_NODES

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
    from skitter.steering import command_limit_error

    chains = LegChains.from_config(c)
    holds = chains.nominal_footholds(c.posture.body_height * c.scale)
    v_max = c.gait.stride_length * c.scale / (c.gait.duty_factor * c.gait.period)
    cmd = s.command
    checks = [("command", cmd.forward, cmd.lateral, cmd.yaw_rate)]
    state = [cmd.forward, cmd.lateral, cmd.yaw_rate]
    for i, step in enumerate(cmd.schedule):
        for k, value in enumerate((step.forward, step.lateral, step.yaw_rate)):
            if value is not None:
                state[k] = value
        checks.append((f"command.schedule[{i}]", *state))
    for field, forward, lateral, yaw in checks:
        error = command_limit_error(
            v_max if forward is None else forward, lateral, yaw, holds, v_max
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
    dt = 1.0 / s.sim.control_hz
    if c.gait.period < 4 * dt:
        raise ConfigError(
            creature_source,
            "gait.period",
            f"{c.gait.period} s is shorter than four control steps ({4 * dt} s)",
        )
