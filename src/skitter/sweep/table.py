"""The results table: one row per run (its overrides, status, error, attempts, wall time,
run folder and every scalar metric), as results.jsonl (nested: `overrides` and `metrics`
tables) and results.csv (flat: one column per override key and per metric)."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from skitter.outputs import json_safe, write_atomic
from skitter.sweep.plan import PlannedRun

__all__ = ["BASE_COLUMNS", "OUTCOME_COLUMNS", "make_row", "write_csv"]

BASE_COLUMNS = ("index", "run", "scene", "creature", "seed", "repeat")
OUTCOME_COLUMNS = ("status", "reason", "error", "attempts", "wall_s", "folder")


def make_row(
    run: PlannedRun, outcome: dict[str, Any], attempts: int, errors: list[str]
) -> dict[str, Any]:
    """The row of `run`: `outcome` (job.execute_job) of its last attempt, `errors` those of
    every attempt that failed, joined."""
    row = {
        "index": run.index,
        "run": run.key,
        "scene": run.scene,
        "creature": run.creature,
        "seed": run.seed,
        "repeat": run.repeat,
        "overrides": run.overrides,
        "status": outcome["status"],
        "reason": outcome["reason"],
        "error": " | ".join(e for e in errors if e),
        "attempts": attempts,
        "wall_s": round(float(outcome["wall_s"]), 3),
        "folder": f"runs/{run.key}" if outcome["status"] not in ("crashed", "timeout") else "",
        "metrics": outcome["metrics"],
    }
    safe: dict[str, Any] = json_safe(row)
    return safe


def _cell(value: Any) -> Any:
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return "" if value is None else value


def write_csv(path: Path, rows: list[dict[str, Any]], metrics: tuple[str, ...]) -> None:
    """results.csv: the base columns, one per override key, the outcome, the `metrics`
    asked for, then every other metric in the order metrics.json has them."""
    overrides = list(dict.fromkeys(k for r in rows for k in r["overrides"]))
    taken = {*BASE_COLUMNS, *OUTCOME_COLUMNS, *overrides}
    others = dict.fromkeys(k for r in rows for k in r["metrics"] if k not in taken)
    listed = [m for m in metrics if m not in taken]
    columns = [*BASE_COLUMNS, *overrides, *OUTCOME_COLUMNS, *listed]
    columns += [k for k in others if k not in listed]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for r in rows:
        cells = {
            **r["metrics"],
            **r["overrides"],
            **{k: r[k] for k in (*BASE_COLUMNS, *OUTCOME_COLUMNS)},
        }
        writer.writerow([_cell(cells.get(c)) for c in columns])
    write_atomic(path, buffer.getvalue().encode("utf-8"))
