"""skitter's Python API, which the command line itself uses: `load` a scene (validated),
`simulate` it, get its metrics and arrays back, and publish its run folder if asked.

    import skitter
    run = skitter.load("bridge", overrides={"creature.mass_scale": 2.0})
    result = skitter.simulate(run, seconds=2.0)
    print(result.metrics["support_sag_m"]["loaded_max"], result.arrays["body_pos"].shape)
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from skitter.errors import ConfigError

if TYPE_CHECKING:
    import numpy as np

    from skitter.config.creature import CreatureConfig
    from skitter.config.load import LoadedRun
    from skitter.config.scene import SceneConfig
    from skitter.simulation import RunResult, Simulation

__all__ = ["Result", "Run", "load", "simulate"]


@dataclass(frozen=True)
class Run:
    """A scene and its creature(s), loaded and validated: what `simulate` runs."""

    loaded: LoadedRun

    @property
    def scene(self) -> SceneConfig:
        return self.loaded.scene

    @property
    def creature(self) -> CreatureConfig:
        """The creature (with `[[creatures]]`: the first one's)."""
        return self.loaded.creature

    @property
    def seconds(self) -> float:
        """The scene's own duration: what `simulate` runs when given no `seconds`."""
        return self.loaded.scene.seconds


@dataclass(frozen=True)
class Result:
    """What a run gave: `metrics` (the content of metrics.json, before its non-finite
    numbers become null), `arrays` (those of trajectory.npz) and the run folder, if one was
    published."""

    metrics: dict[str, Any]
    arrays: dict[str, np.ndarray] = field(repr=False)
    out: Path | None = None

    @property
    def status(self) -> str:
        """ok, arrived, fell, penetrated or diverged."""
        return str(self.metrics["status"])


def load(
    scene: str | Path, creature: str | Path | None = None, overrides: Mapping[str, Any] = {}
) -> Run:
    """Load and validate a scene (a packaged name or a path to a .toml file), with its own
    creature or `creature` (a packaged name or a path), `overrides` applied: dotted keys
    into the scene, or with the prefix `creature.` into the creature file, each with its
    value (as `--set` gives them: `{"bridge.hinge_stiffness": 0.16}`). Raises ConfigError
    naming the file, the field and the reason."""
    from skitter.config.load import load_run

    return Run(load_run(str(scene), None if creature is None else str(creature), dict(overrides)))


def simulate(
    run: Run,
    seconds: float | None = None,
    video: bool = False,
    out: Path | str | None = None,
    *,
    overlays: frozenset[str] = frozenset(),
    progress: Callable[[float], None] | None = None,
    watch: Callable[[], None] | None = None,
    export: str | None = None,
    seconds_field: tuple[str, str] = ("simulate", "seconds"),
) -> Result:
    """Run `run` for `seconds` (default: the scene's) and return its metrics and arrays.

    With `out`, the run folder (metrics.json, trajectory.npz, the resolved files, and
    video.mp4 with `video`, the `export` formats with `export`) is written beside `out`
    and renamed into place whole when the run ends; without it nothing is written.
    `progress` is called with the fraction done after every control tick; `watch` before
    every control tick, and what it raises ends the run (nothing is published).
    `seconds_field` is the (source, field) a bad duration is reported against. Raises
    ConfigError on bad input."""
    from skitter.config.scene import MAX_SECONDS
    from skitter.outputs import check_target
    from skitter.run_metrics import assemble_metrics
    from skitter.simulation import Simulation

    source, name = seconds_field
    if seconds is not None and not 0 < seconds <= MAX_SECONDS:
        raise ConfigError(source, name, f"must be in (0, {MAX_SECONDS:g}], got {seconds}")
    target = None if out is None else Path(out)
    if target is None and (video or export is not None):
        what = "video" if video else "export"
        raise ConfigError("simulate", what, "is written into the run folder: give `out`")
    loaded = run.loaded
    duration = seconds if seconds is not None else loaded.scene.seconds
    if target is not None:
        check_target(target)
    sim = Simulation(loaded, overlays=overlays)
    try:
        if watch is not None:
            sim.hooks.before_tick.append(lambda _sim: watch())
        budget = seconds_field if seconds is not None else (loaded.scene_source, "seconds")
        sim.check_budget(duration, *budget)
        with _published(target) as stage, warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            frames = stage / "video.mp4" if video and stage is not None else None
            result = _execute(sim, duration, frames, progress)
            metrics = assemble_metrics(sim, result, caught, video)
            if stage is not None:
                _write_run_folder(stage, sim.run, metrics, result.arrays, duration, export)
    finally:
        sim.backend.close()
    return Result(metrics, result.arrays, target)


@contextmanager
def _published(target: Path | None) -> Iterator[Path | None]:
    """The staged run folder of `target` (outputs.staged_output), or None without one."""
    if target is None:
        yield None
        return
    from skitter.outputs import staged_output

    with staged_output(target) as stage:
        yield stage


def _execute(
    sim: Simulation,
    duration: float,
    video: Path | None,
    progress: Callable[[float], None] | None,
) -> RunResult:
    """Run the loop, rendering into the file `video` if given."""
    writer = None
    if video is not None:
        from skitter.video import VideoWriter

        v = sim.run.scene.video
        writer = VideoWriter(video, v.width, v.height, v.fps)
    try:
        return sim.execute(duration, writer.add if writer else None, progress)
    finally:
        if writer is not None:
            writer.close()


def _write_run_folder(
    stage: Path,
    loaded: LoadedRun,
    metrics: dict[str, Any],
    arrays: dict[str, np.ndarray],
    duration: float,
    export: str | None,
) -> None:
    """metrics.json, trajectory.npz, the resolved files and the exports, into the staged
    run folder."""
    from skitter.outputs import write_metrics, write_trajectory
    from skitter.resolved import write_resolved

    write_metrics(stage, metrics)
    write_trajectory(stage, arrays)
    write_resolved(stage, loaded, duration)
    if export is not None:  # into the staged folder: published with the rest
        from skitter.export import export_run

        export_run(stage, export)
