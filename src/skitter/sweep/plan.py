"""A sweep's runs: every scene × creature × grid point × random sample × seed × repeat,
each loaded (so that bad values are refused before anything runs) and keyed by a hash of
its resolved configuration and the skitter version: the key a rerun recognises it by."""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from skitter.errors import ConfigError
from skitter.sweep.spec import Axis, SweepSpec

__all__ = ["PlannedRun", "draw_samples", "plan_runs"]


@dataclass(frozen=True)
class PlannedRun:
    index: int  # its place in the sweep's order
    key: str  # hash of its resolved configuration and the skitter version
    scene: str  # as the spec names it
    creature: str  # as the spec names it; empty: the scene's own
    overrides: dict[str, Any]  # every override it runs with: [set], axes, seed keys
    seed: int
    repeat: int
    seconds: float  # the duration run
    load_scene: str  # what to load: the name, or the path resolved against the spec's folder
    load_creature: str | None


def draw_samples(axes: tuple[Axis, ...], samples: int, seed: int) -> list[dict[str, Any]]:
    """`samples` draws of every random axis, in axis order within each draw, from one
    generator seeded with `seed`: the same spec and seed give the same draws."""
    rng = np.random.default_rng(seed)
    random = [a for a in axes if a.random]
    draws = []
    for _ in range(samples):
        draw: dict[str, Any] = {}
        for axis in random:
            if axis.kind == "uniform":
                low, high = axis.values
                draw[axis.key] = float(rng.uniform(low, high))
            else:
                draw[axis.key] = axis.values[int(rng.integers(len(axis.values)))]
        draws.append(draw)
    return draws or [{}]


def _located(name: str, folder: Path) -> str:
    """A path in the spec is relative to the spec's folder; a packaged name stays a name."""
    if "/" in name or name.endswith(".toml"):
        path = Path(name)
        return str(path if path.is_absolute() else folder / path)
    return name


def run_key(texts: dict[str, str], seed: int, repeat: int) -> str:
    """The hash a run is known by: its resolved files (scene and creature(s), overrides
    applied, defaults written, the duration), its seed and repeat, and skitter's version."""
    from skitter import __version__

    payload = json.dumps(
        {"skitter": __version__, "files": texts, "seed": seed, "repeat": repeat}, sort_keys=True
    )
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()[:20]


def plan_runs(spec: SweepSpec) -> list[PlannedRun]:
    """Every run of `spec`, in order, each loaded and keyed. Raises ConfigError naming the
    spec, the run and the reason when one of them is bad input."""
    from skitter.api import load
    from skitter.resolved import resolved_texts

    grid_axes = [a for a in spec.axes if not a.random]
    grid = list(itertools.product(*(a.values for a in grid_axes)))
    draws = draw_samples(spec.axes, spec.samples, spec.seed)
    runs: list[PlannedRun] = []
    seen: dict[str, int] = {}
    combos = itertools.product(spec.scenes, spec.creatures, grid, draws, spec.seeds)
    for scene, creature, point, draw, seed in combos:
        varied = dict(zip((a.key for a in grid_axes), point, strict=True))
        overrides = {**spec.fixed, **varied, **draw, **dict.fromkeys(spec.seed_keys, seed)}
        load_scene = _located(scene, spec.folder)
        load_creature = None if creature is None else _located(creature, spec.folder)
        where = f"runs[{len(runs)}]"
        try:
            loaded = load(load_scene, load_creature, overrides).loaded
        except ConfigError as exc:
            shown = ", ".join(f"{k} = {v!r}" for k, v in {**varied, **draw}.items())
            given = f" ({shown})" if shown else ""
            raise ConfigError(spec.source, where, f"{scene}{given}: {exc}") from None
        seconds = spec.seconds if spec.seconds is not None else loaded.scene.seconds
        texts = resolved_texts(loaded, seconds)
        for repeat in range(spec.repeats):
            key = run_key(texts, seed, repeat)
            if key in seen:
                raise ConfigError(
                    spec.source,
                    "axes",
                    f"runs[{seen[key]}] and runs[{len(runs)}] are the same run (their "
                    "resolved configurations are equal): an axis repeats a value, or sets a "
                    "key to its default beside it",
                )
            seen[key] = len(runs)
            runs.append(
                PlannedRun(
                    index=len(runs),
                    key=key,
                    scene=scene,
                    creature=creature or "",
                    overrides=overrides,
                    seed=seed,
                    repeat=repeat,
                    seconds=seconds,
                    load_scene=load_scene,
                    load_creature=load_creature,
                )
            )
    return runs
