"""A run folder as exporters read it: what they need, checked, or one line naming what is
missing (bad input)."""

from __future__ import annotations

import tomllib
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from skitter.errors import ConfigError

__all__ = ["CreatureRecord", "RunRecord", "read_run"]

# What an export reads from trajectory.npz: shared, then per creature.
_SHARED = ("t", "scenery_names", "scenery_pos", "scenery_quat", "cloth_pos")
_OWN = ("part_names", "part_pos", "part_quat", "kin_part_pos", "kin_part_quat", "leg_names")


@dataclass(frozen=True)
class CreatureRecord:
    name: str  # "" for a scene's lone creature
    part_names: list[str]  # engine body names, parents first
    pos: np.ndarray  # (T, P, 3) of the model asked for
    quat: np.ndarray  # (T, P, 4) w-first
    leg_names: list[str]


@dataclass(frozen=True)
class RunRecord:
    folder: Path
    t: np.ndarray  # (T,)
    creatures: list[CreatureRecord]
    scenery_names: list[str]
    scenery_pos: np.ndarray  # (T, M, 3)
    scenery_quat: np.ndarray  # (T, M, 4)
    cloth_pos: np.ndarray  # (T, N, 3)
    scene_file: Path
    creature_files: dict[str, Path]  # by creatures' entry index ("" for a lone one)


def _finite_poses(pos: np.ndarray, quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poses with any non-finite sample (after a blow-up) held at the last finite one."""
    pos, quat = pos.astype(float), quat.astype(float)
    bad = ~(np.isfinite(pos).all(-1) & np.isfinite(quat).all(-1))
    if bad.any():
        for k in range(1, len(pos)):
            pos[k][bad[k]] = pos[k - 1][bad[k]]
            quat[k][bad[k]] = quat[k - 1][bad[k]]
        still = ~(np.isfinite(pos).all(-1) & np.isfinite(quat).all(-1))
        pos[still] = 0.0
        quat[still] = (1.0, 0.0, 0.0, 0.0)
    quat /= np.maximum(np.linalg.norm(quat, axis=-1, keepdims=True), 1e-12)
    return pos, quat


def read_run(folder: Path, model: str = "kinematic") -> RunRecord:
    """Read `folder` (a `skitter run` output) for export: the kinematic or the dynamic
    model's poses. Raises ConfigError naming the file and what it lacks."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ConfigError(str(folder), "", "is not a run folder (no such folder)")
    npz = folder / "trajectory.npz"
    scene_file = folder / "scene.resolved.toml"
    for f in (npz, scene_file):
        if not f.is_file():
            raise ConfigError(str(folder), f.name, "missing: export needs the run's outputs")
    try:
        with np.load(npz) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ConfigError(str(npz), "", f"cannot be read: {exc}") from None
    try:
        scene = tomllib.loads(scene_file.read_text(encoding="utf-8"))
    except (OSError, UnicodeError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(str(scene_file), "", f"cannot be read: {exc}") from None
    names = [str(n) for n in arrays.get("creature_names", np.array([""]))]
    crowd = "creature_names" in arrays

    def need(key: str) -> np.ndarray:
        if key not in arrays:
            raise ConfigError(
                str(npz),
                key,
                "missing: this run was recorded before export existed; run it again",
            )
        return arrays[key]

    for key in _SHARED:
        need(key)
    creatures = []
    creature_files: dict[str, Path] = {}
    entries = scene.get("creatures") or []
    for i, name in enumerate(names):
        pre = f"{name}." if crowd else ""
        own = {k: need(pre + k) for k in _OWN}
        which = "kin_part" if model == "kinematic" else "part"
        pos, quat = own[f"{which}_pos"], own[f"{which}_quat"]
        if model == "kinematic":  # a body with no kinematic copy shows its dynamic pose
            none = ~np.isfinite(pos).all(-1).all(0)
            pos, quat = pos.copy(), quat.copy()
            pos[:, none], quat[:, none] = own["part_pos"][:, none], own["part_quat"][:, none]
        pos, quat = _finite_poses(pos, quat)
        creatures.append(
            CreatureRecord(
                name if crowd else "",
                [str(n) for n in own["part_names"]],
                pos,
                quat,
                [str(n) for n in own["leg_names"]],
            )
        )
        if crowd:
            ref = entries[i].get("creature", "") if i < len(entries) else ""
            path = folder / ref
            if not ref or not path.is_file():
                raise ConfigError(
                    str(scene_file), f"creatures[{i}].creature", f"{ref!r} missing beside it"
                )
            creature_files[str(i)] = path
    if not crowd:
        path = folder / "creature.resolved.toml"
        if not path.is_file():
            raise ConfigError(str(folder), path.name, "missing: export needs the run's outputs")
        creature_files[""] = path
    t = need("t")
    if len(t) < 1:
        raise ConfigError(str(npz), "t", "the run recorded no sample")
    scenery_pos, scenery_quat = _finite_poses(arrays["scenery_pos"], arrays["scenery_quat"])
    cloth = np.nan_to_num(arrays["cloth_pos"].astype(float))
    return RunRecord(
        folder,
        t.astype(float),
        creatures,
        [str(n) for n in arrays["scenery_names"]],
        scenery_pos,
        scenery_quat,
        cloth,
        scene_file,
        creature_files,
    )
