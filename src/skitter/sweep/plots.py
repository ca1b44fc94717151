"""A sweep plot per axis: each metric asked for against the axis's values, every run a
point, and at each value the mean with its spread (± one standard deviation over the runs
that share it: the other axes' values, seeds and repeats)."""

from __future__ import annotations

import io
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from skitter.sweep.spec import Axis

__all__ = ["plot_axes"]


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    return float(value)


def plot_axes(
    folder: Path, axes: tuple[Axis, ...], metrics: tuple[str, ...], rows: list[dict[str, Any]]
) -> list[Path]:
    """Write plot_<axis key>.png per axis into `folder`, from the rows that ended ok or
    arrived; returns the files written."""
    if not metrics or not axes:
        return []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from skitter.outputs import write_atomic

    good = [r for r in rows if r["status"] in ("ok", "arrived")]
    written = []
    for axis in axes:
        xs = [r["overrides"].get(axis.key) for r in good]
        numeric = all(_number(x) is not None for x in xs)
        labels = sorted({repr(x) for x in xs}) if not numeric else []
        fig, panels = plt.subplots(
            len(metrics), 1, figsize=(6, 2.6 * len(metrics)), squeeze=False, sharex=True
        )
        for panel, metric in zip(panels[:, 0], metrics, strict=True):
            groups: dict[float, list[float]] = defaultdict(list)
            for x, r in zip(xs, good, strict=True):
                y = _number(r["metrics"].get(metric))
                if y is None:
                    continue
                at = float(x) if numeric else float(labels.index(repr(x)))
                groups[at].append(y)
            points = [(x, y) for x, ys in groups.items() for y in ys]
            if points:
                px, py = zip(*points, strict=True)
                panel.plot(px, py, "o", color="0.6", ms=3, label="runs")
                where = sorted(groups)
                mean = [float(np.mean(groups[x])) for x in where]
                spread = [float(np.std(groups[x])) for x in where]
                panel.errorbar(where, mean, yerr=spread, fmt="-o", color="C0", ms=4, capsize=3,
                               label="mean ± sd")  # fmt: skip
            panel.set_ylabel(metric, fontsize=8)
            panel.grid(alpha=0.3)
        panels[0, 0].set_title(f"{len(good)} runs (ok) against {axis.key}", fontsize=9)
        if labels:
            panels[-1, 0].set_xticks(range(len(labels)), labels, fontsize=7)
        panels[-1, 0].set_xlabel(axis.key)
        fig.tight_layout()
        path = folder / f"plot_{axis.key}.png"
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=90)
        plt.close(fig)
        written.append(write_atomic(path, buffer.getvalue()))
    return written
