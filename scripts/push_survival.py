"""Push survival on the bridge: for each impulse, a `skitter sweep` of seeded random pushes
on the walking spider, and the share of runs that end ok.

Each run starts the spider on the boards (x = 0.3 m, board 1), walks it for 2.5 s, and
pushes its trunk once, horizontally, at a heading and a time drawn from the run's seed
(`disturbances.0.seed`): the heading uniform over the circle, the time uniform in
[1.0, 1.8] s, so every push comes at least 0.7 s before the end (a fall shows well within
that). The impulse is given in multiples of the spider's momentum at walking speed, m·v
with v the commanded forward speed (the bridge's: the nominal speed).

    python scripts/push_survival.py [--multiples 0.5 1 ... 128] [--runs 100] [--workers 2]
                                    [--out out/push_survival]

prints a table of the success rate against impulse and writes it to OUT/survival.json.
`tests/test_push_survival.py` runs one level of it (`sweep_spec`) in `make test`.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

SCENE = "bridge"
SECONDS = 2.5
START = "start.position = [0.3, 0.0]"  # on the boards
WINDOW = (1.0, 1.8)  # the pushes' times are drawn from it
METRICS = ("distance_m", "foot_slip_m.median", "kin_dyn_divergence_m.max")


def walking_momentum(scene: str = SCENE) -> tuple[float, float, float]:
    """The creature's mass (kg), its commanded forward speed (m/s) and their product, the
    momentum at walking speed (N·s), as the scene runs it."""
    from skitter.config.load import load_run
    from skitter.simulation import Simulation

    sim = Simulation(load_run(scene))
    forward = sim.scene.command.forward
    speed = float(forward if forward is not None else sim.controller.max_speed)
    mass = float(sim.backend.creature_mass)
    sim.backend.close()
    return mass, speed, mass * speed


def sweep_spec(impulse: float, runs: int, first_seed: int = 0) -> str:
    """A sweep spec of `runs` seeded random pushes of `impulse` N·s (seeds from
    `first_seed`)."""
    seeds = ", ".join(str(first_seed + i) for i in range(runs))
    metrics = ", ".join(f'"{m}"' for m in METRICS)
    return (
        f'scene = "{SCENE}"\n'
        f"seconds = {SECONDS}\n"
        f"metrics = [{metrics}]\n"
        f"seeds = [{seeds}]\n"
        'seed_keys = ["disturbances.0.seed"]\n'
        "[set]\n"
        f"{START}\n"
        f'disturbances = [{{t = {WINDOW[0]}, t_end = {WINDOW[1]}, kind = "push", '
        f"magnitude = {impulse!r}}}]\n"
    )


def run_sweep(spec: str, out: Path, workers: int) -> list[dict[str, Any]]:
    """Run `skitter sweep` on `spec` into `out`; its results rows (results.jsonl)."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "spec.toml"
    path.write_text(spec, encoding="utf-8")
    command = [sys.executable, "-m", "skitter", "sweep", str(path), "--out", str(out / "sweep")]
    subprocess.run([*command, "--workers", str(workers)], check=True)
    lines = (out / "sweep" / "results.jsonl").read_text(encoding="utf-8").splitlines()
    return [json.loads(line) for line in lines if line.strip()]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    levels = [0.5, 1, 2, 4, 8, 16, 32, 64, 128]  # × m·v; the rate drops between 64 and 128
    parser.add_argument("--multiples", type=float, nargs="+", default=levels)
    parser.add_argument("--runs", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("out/push_survival"))
    args = parser.parse_args()
    mass, speed, momentum = walking_momentum()
    print(f"m = {mass:.3f} kg, v = {speed:.4f} m/s, m·v = {momentum:.4f} N·s")
    table = []
    for multiple in args.multiples:
        impulse = multiple * momentum
        rows = run_sweep(sweep_spec(impulse, args.runs), args.out / f"x{multiple:g}", args.workers)
        counts: dict[str, int] = {}
        for row in rows:
            counts[row["status"]] = counts.get(row["status"], 0) + 1
        ok = counts.get("ok", 0) / len(rows)
        table.append({"multiple": multiple, "impulse": impulse, "runs": len(rows), **counts})
        print(f"{multiple:g} × m·v = {impulse:.4f} N·s: {100 * ok:.0f}% ok {counts}")
    summary = {"mass_kg": mass, "speed_mps": speed, "momentum": momentum, "levels": table}
    (args.out / "survival.json").write_text(json.dumps(summary, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
