"""Soak: walk `flat` for minutes of simulated time on a command schedule that turns and
reverses, and check that nothing drifts: it must not fall, its body height must stay
within 5 mm between the first and the last minute, and its peak memory (RSS) must grow by
under 10% from the end of the first minute.

    python scripts/soak.py [--seconds 600] [--out out/soak]

prints the figures and writes them to OUT/soak.json; exits 1 when a check fails.
`tests/test_soak.py` runs 60 s of it in `make test` (windows of 15 s); `make soak` runs
600 s.

The run is ticked here, not by `Simulation.execute`: its recorder keeps every tick (about
3.2 kB a tick for the spider, 190 MB for 600 s at 100 Hz) and would be most of the
memory measured. The soak watches the body height and the status each tick instead, in
arrays made before the run, so what grows is the simulation's own.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
from pathlib import Path
from typing import Any

import numpy as np

# One cycle of the schedule (seconds, forward m/s, yaw rate rad/s): out, turn in place,
# out, back, turn back, back: each leg walked is walked back, so the spider stays near
# its start however long it goes.
CYCLE = (
    (5.0, 0.1, 0.0),
    (4.0, 0.0, 0.5),
    (5.0, 0.1, 0.0),
    (5.0, -0.1, 0.0),
    (4.0, 0.0, -0.5),
    (5.0, -0.1, 0.0),
)


def schedule(seconds: float, start: float) -> list[dict[str, float]]:
    """The command time table from `start` (when the walk begins) to `seconds`."""
    steps, t = [], start
    while t < seconds:
        for length, forward, yaw in CYCLE:
            steps.append({"t": round(t, 6), "forward": forward, "yaw_rate": yaw})
            t += length
    return steps


def rss_bytes() -> int:
    """This process's resident memory now (Linux /proc/self/statm)."""
    with open("/proc/self/statm", encoding="ascii") as fh:
        pages = int(fh.read().split()[1])
    return pages * resource.getpagesize()


def soak(seconds: float, window: float = 60.0) -> dict[str, Any]:
    """Walk `flat` for `seconds`; the figures, comparing the first and last `window`
    seconds of the walk."""
    from skitter.config.load import load_run, parse_overrides
    from skitter.simulation import Simulation

    stand = 0.5
    table = schedule(seconds, stand)
    command = json.dumps(table).replace('"', "").replace(":", " =")
    overrides = parse_overrides([f"command.schedule={command}"])
    sim = Simulation(load_run("flat", overrides=overrides))
    sim.check_budget(seconds)
    ticks = round(seconds * sim.control_hz)
    time = np.zeros(ticks)
    height = np.zeros(ticks)  # the dynamic root above the ground
    ground = sim.scene.ground.height
    rss_after_window = 0
    # The peak while it walks, sampled each simulated second: not the process's lifetime
    # peak (ru_maxrss), which whatever ran before it in the process (a test worker) sets.
    peak = 0
    every = max(round(sim.control_hz), 1)
    status, reason, done = "ok", "", 0
    for i in range(ticks):
        state, tick, _ = sim.control_tick()
        time[i], height[i] = state.time, state.root_pos[2] - ground
        status, reason = sim.physics_steps(tick)
        done = i + 1
        if not rss_after_window and state.time >= stand + window:
            rss_after_window = rss_bytes()
        if rss_after_window and i % every == 0:
            peak = max(peak, rss_bytes())
        if status != "ok":
            break
    peak = max(peak, rss_bytes())
    time, height = time[:done], height[:done]
    first = (time >= stand) & (time < stand + window)
    last = time >= time[-1] - window
    drift = float(height[last].mean() - height[first].mean())
    root = sim.backend.root_position()
    figures = {
        "seconds": float(time[-1] + sim.control_dt),
        "status": status,
        "reason": reason,
        "window_s": window,
        "height_first_m": float(height[first].mean()),
        "height_last_m": float(height[last].mean()),
        "height_drift_m": drift,
        "rss_after_first_window_mb": rss_after_window / 2**20,
        "peak_rss_mb": peak / 2**20,
        "rss_growth": peak / rss_after_window - 1.0 if rss_after_window else None,
        "end_offset_m": float(np.linalg.norm(root[:2])),
        "wall_s": sim.controller_seconds + sim.physics_seconds,
    }
    sim.backend.close()
    return figures


def failures(figures: dict[str, Any]) -> list[str]:
    """What the soak's figures fail of its checks."""
    out = []
    if figures["status"] != "ok":
        out.append(f"status {figures['status']}: {figures['reason']}")
    if abs(figures["height_drift_m"]) >= 0.005:
        out.append(f"body height drifted {1000 * figures['height_drift_m']:.2f} mm")
    growth = figures["rss_growth"]
    if growth is None or growth >= 0.10:
        out.append(f"peak memory grew {growth if growth is None else f'{100 * growth:.1f}%'}")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=600.0)
    parser.add_argument("--window", type=float, default=60.0)
    parser.add_argument("--out", type=Path, default=Path("out/soak"))
    args = parser.parse_args()
    figures = soak(args.seconds, args.window)
    for key, value in figures.items():
        print(f"{key}: {value}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "soak.json").write_text(json.dumps(figures, indent=1), encoding="utf-8")
    problems = failures(figures)
    for problem in problems:
        print(f"soak: FAILED: {problem}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
