"""Write a run folder's plots and report.html, each file whole (temp file, then rename)."""

from __future__ import annotations

import json
import tomllib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from skitter.errors import ConfigError
from skitter.export import export_run
from skitter.metrics import creature_arrays
from skitter.outputs import write_atomic
from skitter.report.page import render_page
from skitter.report.plots import render_plots

__all__ = ["write_report"]


def write_report(folder: Path, progress: Callable[[float], None] | None = None) -> list[Path]:
    """gait.png, forces.png, sag.png, slip.png, speed.png and report.html in `folder`
    (exporting animation.glb there first if it is not). Returns the files written."""
    folder = Path(folder)
    metrics_file = folder / "metrics.json"
    if not metrics_file.is_file():
        raise ConfigError(str(folder), metrics_file.name, "missing: report needs the run's outputs")
    glb = folder / "animation.glb"
    written = []
    if not glb.is_file():
        written += export_run(folder, "gltf", progress=lambda f: _tell(progress, 0.6 * f))
    try:
        metrics = json.loads(metrics_file.read_text(encoding="utf-8"))
        scene = tomllib.loads((folder / "scene.resolved.toml").read_text(encoding="utf-8"))
        with np.load(folder / "trajectory.npz") as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(str(folder), "", f"cannot be read: {exc}") from None
    gravity = float(np.linalg.norm(scene.get("sim", {}).get("gravity", [0, 0, -9.81])))
    title = f"{metrics.get('scene', '')}"
    own_metrics = metrics
    follow = "creature"
    if "creature_names" in arrays:  # several creatures: the first one's legs, its weight
        first = str(arrays["creature_names"][0])
        own = creature_arrays(arrays, first)
        own_metrics = metrics["creatures"][0]
        title += f", {first}"
        follow = first
    else:
        own = arrays
    plots = render_plots(own, own_metrics, gravity, title)
    _tell(progress, 0.8)
    for name, png in plots.items():
        written.append(write_atomic(folder / f"{name}.png", png))
    page = render_page(metrics, glb.read_bytes(), plots, follow)
    written.append(write_atomic(folder / "report.html", page.encode("utf-8")))
    _tell(progress, 1.0)
    return written


def _tell(progress: Callable[[float], None] | None, fraction: float) -> None:
    if progress is not None:
        progress(fraction)
