"""Record every shipped scene's figures for tests/test_supports.py, with their spread.

Some walks amplify rounding: a swaying thread or a cloth turns a 1e-15 difference into
centimetres of distance. So beside each scene's figures (its default run) this records their
spread: the largest difference from them over runs started 1 and 2 nm (or up to `--shifts`
nm) to either side along x. A later run may differ from the figures by that spread, or 2%
(tests/test_supports.py), whichever is more; for the stable scenes the spread is nothing
and 2% decides.

    .venv/bin/python scripts/record_figures.py [SCENE ...] [--workers N] [--shifts N]

(`--shifts 5` for a scene whose figures scatter: ten nearby starts see more of the spread
than four.)

writes tests/data/scene_figures.json (the scenes named, or all). Takes a few minutes.
"""

from __future__ import annotations

import argparse
import json
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

OUT = Path(__file__).resolve().parent.parent / "tests" / "data" / "scene_figures.json"
SHIFT_M = 1e-9  # the starts are moved by whole multiples of this, to either side


def shifts(count: int) -> tuple[float, ...]:
    """The starts' moves along x: none first (the default run), then ±1 .. ±count nm."""
    return (0.0, *(sign * k * SHIFT_M for k in range(1, count + 1) for sign in (1.0, -1.0)))


KEYS = ("distance_m", "weight_support_ratio", "sag_m", "slip_m")


def figures(metrics: dict[str, Any], status: str) -> dict[str, Any]:
    """The figures the test compares (tests/test_supports.py `_figures`)."""
    return {
        "status": status,
        "distance_m": metrics["distance_m"],
        "weight_support_ratio": metrics["weight_support_ratio"],
        "sag_m": metrics["support_sag_m"]["loaded_max"],
        "slip_m": metrics["foot_slip_m"]["median"],
    }


def run_one(job: tuple[str, float]) -> dict[str, Any]:
    from skitter.config.load import load_run
    from skitter.metrics import compute_metrics
    from skitter.simulation import Simulation

    scene, shift = job
    run = load_run(scene)
    start = run.scene.start
    moved = (start.position[0] + shift, *start.position[1:])
    run = replace(run, scene=replace(run.scene, start=replace(start, position=moved)))
    result = Simulation(run).execute(run.scene.seconds)
    return figures(compute_metrics(result.arrays, result.info), result.status)


def main() -> None:
    from skitter.config.load import load_run, packaged_names

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--shifts", type=int, default=2, help="starts moved ±1 .. ±N nm")
    args = parser.parse_args()
    moves = shifts(args.shifts)
    # A scene of several creatures (colony) has its figures in tests/test_colony.py.
    scenes = args.scenes or [s for s in packaged_names("scenes") if not load_run(s).members]
    jobs = [(scene, shift) for scene in scenes for shift in moves]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(run_one, jobs))
    recorded = json.loads(OUT.read_text()) if OUT.exists() else {}
    for i, scene in enumerate(scenes):
        runs = results[i * len(moves) : (i + 1) * len(moves)]
        base = runs[0]
        spread = {k: max(abs(r[k] - base[k]) for r in runs[1:]) for k in KEYS}
        statuses = sorted({r["status"] for r in runs})
        recorded[scene] = {
            **base, "spread": spread, "statuses_seen": statuses, "starts": len(moves)
        }  # fmt: skip
        print(scene, base["status"], {k: round(v, 5) for k, v in spread.items()}, statuses)
    OUT.write_text(json.dumps(recorded, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
