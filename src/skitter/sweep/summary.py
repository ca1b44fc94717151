"""What `skitter sweep` prints at its end: per axis, each metric asked for at each of the
axis's values (mean ± standard deviation over the runs that ended ok or arrived, and how
many), a warning for a metric asked for that no run has, then one line of counts by
status."""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

from skitter.sweep.runner import SweepOutcome

__all__ = ["summary_lines"]

MAX_VALUES_SHOWN = 12  # an axis of random draws has as many values as samples


def _mean_sd(values: list[float]) -> str:
    mean = sum(values) / len(values)
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))
    return f"{mean:.4g} ± {sd:.2g}"


def summary_lines(outcome: SweepOutcome) -> list[str]:
    spec = outcome.spec
    good = [r for r in outcome.rows if r["status"] in ("ok", "arrived")]
    lines = []
    for axis in spec.axes if spec.metrics else ():
        groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
        for r in good:
            groups[repr(r["overrides"].get(axis.key))].append(r)
        if not groups or len(groups) > MAX_VALUES_SHOWN:
            continue
        lines.append(f"{axis.key}:")
        for value, members in groups.items():
            cells = []
            for metric in spec.metrics:
                ys = [r["metrics"].get(metric) for r in members]
                numbers = [float(y) for y in ys if isinstance(y, (int, float))]
                cells.append(f"{metric} {_mean_sd(numbers) if numbers else '-'}")
            lines.append(f"  {value:>10s} (n={len(members)}): " + ", ".join(cells))
    for metric in spec.metrics:
        if good and all(metric not in r["metrics"] for r in good):
            lines.append(f"warning: metric {metric!r} is in no run's metrics.json (misspelt?)")
    counts = ", ".join(f"{n} {s}" for s, n in sorted(outcome.counts.items()))
    before = outcome.planned - outcome.ran
    lines.append(
        f"sweep: {outcome.planned} runs ({counts or 'none finished'}); {outcome.ran} run now, "
        f"{before} finished before -> {outcome.out}"
    )
    return lines
