"""Benchmark: skitter's full loop against the engine's own stepping of the same model.

Run with `make bench` (pinned to one core). For each case, in one process:
- skitter: the whole loop (controller + physics, no video);
- raw: the same compiled model stepped with no controller from the same start (the
  creature stands; the engine's best case);
- replay: the same model stepped with no controller but fed, tick by tick, the inputs
  skitter gave it (joint targets, body force, grip torque, foot attach/release), so the
  engine does exactly the work of the walk. skitter / replay is the cost of the
  controller alone. The inputs are taken by a `before_physics` hook of the simulation
  (`Backend.inputs()` of each creature after each control tick) and put back with
  `Backend.load_inputs()`.
Writes bench/results.json.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
from sweep_case import SWEEP_SCALING_TARGET, sweep_scaling  # bench/, beside this script

from skitter.backend import EngineInputs
from skitter.config.load import load_run, parse_overrides
from skitter.controller import Tick
from skitter.simulation import Simulation

CASES = [
    ("bridge", []),
    ("bridge", ["sim.control_hz=50", "creature.posture.ema_factor=0.23"]),
    ("flat", []),
    ("square", []),
    ("bridge_turn", []),
    ("hammock", []),
    ("branch", []),
    ("thread", []),
    ("thread_under", []),
    ("grass", []),
    ("ant_bridge", []),
    ("crab_bridge", []),
    ("scorpion_slope", []),
    ("centipede_bridge", []),
    # Ten ants on the bridge: ten controllers a tick, one engine step for all.
    ("colony", []),
]
REPEATS = 3
SECONDS = 5.0
# What skitter must reach (issue 9): (case, figure, at least or at most, value).
TARGETS = [
    ("bridge", "ratio_to_replay", ">=", 0.85),
    ("bridge", "ratio_to_raw", ">=", 0.7),
    ("bridge", "controller_share_of_wall", "<=", 0.12),
    ("bridge", "controller_us_per_tick", "<=", 50.0),
    ("thread", "ratio_to_replay", ">=", 0.85),
    ("branch", "ratio_to_replay", ">=", 0.85),
    ("grass", "ratio_to_replay", ">=", 0.85),
    ("colony", "realtime_factor", ">=", 1.0),  # issue 10
]
STARTUP_TARGET_S = 1.5  # `skitter run flat --seconds 0.5 --no-video` over `import mujoco`
# Cost linear in legs (issue 10): the controller's µs a tick a leg for the centipede, at most
# this times the spider's on the bridge.
PER_LEG_TARGET = ("centipede_bridge", "bridge", 1.25)


def startup_seconds() -> dict:
    """Wall seconds of `skitter run flat --seconds 0.5 --no-video` after a first run (the
    kernels cached) and of `python -c "import mujoco"`, best of three each."""
    import subprocess
    import tempfile

    def best(command: list[str]) -> float:
        times = []
        for _ in range(3):
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True)
            times.append(time.perf_counter() - start)
        return min(times)

    with tempfile.TemporaryDirectory() as tmp:
        run = [sys.executable, "-m", "skitter", "run", "flat", "--seconds", "0.5"]
        run += ["--no-video", "--out", str(Path(tmp) / "run")]
        subprocess.run(run, check=True, capture_output=True)  # the first run fills caches
        skitter = best(run)
    engine = best([sys.executable, "-c", "import mujoco"])
    return {"skitter_run_s": skitter, "import_mujoco_s": engine, "more_s": skitter - engine}


EXPORT_TARGET_S = 10.0  # issue 11: `skitter export` (glTF and BVH) of the 9 s bridge run


def export_seconds() -> dict:
    """Wall seconds of `skitter export RUN --format all` (glTF and BVH) of the bridge's
    whole run (the scene's 9 s), best of three; the run itself is not timed."""
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        folder = str(Path(tmp) / "bridge")
        run = [sys.executable, "-m", "skitter", "run", "bridge", "--no-video", "--out", folder]
        subprocess.run(run, check=True, capture_output=True)
        export = [sys.executable, "-m", "skitter", "export", folder, "--format", "all"]
        times = []
        for _ in range(3):
            start = time.perf_counter()
            subprocess.run(export, check=True, capture_output=True)
            times.append(time.perf_counter() - start)
    seconds = load_run("bridge").scene.seconds
    return {"scene": "bridge", "sim_seconds": seconds, "export_s": min(times)}


def judged(results: list[dict], startup: dict | None, export: dict | None = None) -> list[dict]:
    """Each target with the figure measured and whether it is met."""
    out = []
    for scene, key, how, value in TARGETS:
        row = next((r for r in results if r["scene"] == scene and not r["overrides"]), None)
        if row is None:
            continue
        got = row[key]
        met = got >= value if how == ">=" else got <= value
        out.append({"case": scene, "figure": key, "target": f"{how} {value:g}", "measured": got,
                    "met": met})  # fmt: skip
    many, spider, factor = PER_LEG_TARGET
    rows = {r["scene"]: r for r in results if not r["overrides"]}
    if many in rows and spider in rows:
        key = "controller_us_per_tick_per_leg"
        got = rows[many][key] / rows[spider][key]
        out.append({"case": many, "figure": f"{key} / the spider's on {spider}",
                    "target": f"<= {factor:g}", "measured": got, "met": got <= factor})  # fmt: skip
    if startup is not None:
        more = startup["more_s"]
        out.append({"case": "flat start-up", "figure": "seconds over import mujoco",
                    "target": f"<= {STARTUP_TARGET_S:g}", "measured": more,
                    "met": more <= STARTUP_TARGET_S})  # fmt: skip
    if export is not None:
        took = export["export_s"]
        out.append({"case": "bridge export (9 s run)", "figure": "seconds, glTF and BVH",
                    "target": f"<= {EXPORT_TARGET_S:g}", "measured": took,
                    "met": took <= EXPORT_TARGET_S})  # fmt: skip
    return out


def record_inputs(sim: Simulation, seconds: float) -> list[list[EngineInputs]]:
    """Run `sim`, taking the inputs its controllers set on the engine before each control
    period's physics steps: each creature's."""
    ticks: list[list[EngineInputs]] = []

    def take(sim: Simulation, tick: Tick) -> None:
        ticks.append([view.inputs() for view in sim.backend.creatures])

    sim.hooks.before_physics.append(take)
    sim.execute(seconds)
    return ticks


def replay_rate(sim: Simulation, ticks: list[list[EngineInputs]]) -> tuple[float, np.ndarray]:
    """Engine steps/s feeding `ticks` to a fresh simulation, and its final root positions
    (one row per creature)."""
    backend = sim.backend
    views = backend.creatures
    start = time.perf_counter()
    for inputs in ticks:
        for view, one in zip(views, inputs, strict=True):
            view.load_inputs(one)
        backend.step(sim.substeps)
    elapsed = time.perf_counter() - start
    return len(ticks) * sim.substeps / elapsed, roots(sim)


def roots(sim: Simulation) -> np.ndarray:
    """Every creature's dynamic root position now, (C, 3)."""
    return np.array([view.root_position() for view in sim.backend.creatures])


def measure_once(scene: str, overrides: list[str]) -> dict:
    """One sample of every rate for a case: raw, skitter, replay, back to back."""
    run = load_run(scene, overrides=parse_overrides(overrides))
    raw_sim = Simulation(run)
    raw = raw_sim.backend.raw_step_rate(round(SECONDS * run.scene.sim.physics_hz))
    sim = Simulation(run)
    start = time.perf_counter()
    result = sim.execute(SECONDS)
    wall = time.perf_counter() - start
    ticks = len(result.arrays["t"])
    done = ticks * sim.substeps
    inputs = record_inputs(Simulation(run), SECONDS)
    replay, replay_root = replay_rate(Simulation(run), inputs)
    # Same start, same inputs, deterministic engine: the replay ends where skitter did.
    assert np.allclose(replay_root, roots(sim), atol=1e-9)
    return {
        "run": run,
        "status": result.status,
        "skitter": done / wall,
        "raw": raw,
        "replay": replay,
        "rtf": done * sim.backend.timestep / wall,
        "share": sim.controller_seconds / wall,
        "controller_us": 1e6 * sim.controller_seconds / ticks,
        "legs": sum(w.chains.n_legs for w in sim.walkers),  # of every creature
        "physics": done / sim.physics_seconds,
        # Where a tick's wall time goes, µs: the loop's stages as the simulation times them.
        "stages_us": {
            "controller": 1e6 * sim.controller_seconds / ticks,
            "recording": 1e6 * sim.recording_seconds / ticks,
            "physics": 1e6 * sim.physics_seconds / ticks,
            "status": 1e6 * sim.status_seconds / ticks,
            "rest": 1e6
            * (
                wall
                - sim.controller_seconds
                - sim.recording_seconds
                - sim.physics_seconds
                - sim.status_seconds
            )
            / ticks,
        },
    }


def summarise(scene: str, overrides: list[str], samples: list[dict]) -> dict:
    """The best sample (the machine at its least busy) and the medians."""
    best = max(samples, key=lambda x: x["skitter"])
    run = best["run"]
    median = {k: statistics.median(x[k] for x in samples) for k in ("skitter", "raw", "rtf")}
    return {
        "scene": scene,
        "overrides": overrides,
        "physics_hz": run.scene.sim.physics_hz,
        "control_hz": run.scene.sim.control_hz,
        "sim_seconds": SECONDS,
        "status": best["status"],
        "skitter_steps_per_s": best["skitter"],
        "raw_engine_steps_per_s": max(x["raw"] for x in samples),
        "ratio_to_raw": best["skitter"] / max(x["raw"] for x in samples),
        "ratio_to_raw_median": median["skitter"] / median["raw"],
        "replay_engine_steps_per_s": max(x["replay"] for x in samples),
        "ratio_to_replay": best["skitter"] / max(x["replay"] for x in samples),
        # Each sample's walk over its own replay, measured right after it: the two best
        # samples above may come from minutes the host gave unlike shares of a core.
        "ratio_to_replay_paired_median": statistics.median(
            x["skitter"] / x["replay"] for x in samples
        ),
        "realtime_factor": best["rtf"],
        "realtime_factor_median": median["rtf"],
        "controller_share_of_wall": best["share"],
        "controller_us_per_tick": min(x["controller_us"] for x in samples),
        # Cost per leg: the creatures differ in leg count (issue 10 asks it stay linear).
        "legs": best["legs"],
        "controller_us_per_tick_per_leg": min(x["controller_us"] for x in samples) / best["legs"],
        # The engine's own rate inside the walking run: contacts and constraints switching
        # under a walking creature cost more than the raw run's standing creature.
        "physics_only_steps_per_s_in_run": best["physics"],
        "stage_us_per_tick": best["stages_us"],
        "repeats": len(samples),
    }


def main(argv: list[str]) -> int:
    # `bench/run.py branch thread` measures only those scenes (without writing the file).
    cases = [c for c in CASES if not argv or c[0] in argv]
    # Rounds over all cases, rather than each case's repeats back to back: this machine's
    # speed drifts over minutes, and every case should see its good and its bad moments.
    samples: list[list[dict]] = [[] for _ in cases]
    for _ in range(REPEATS):
        for i, (scene, over) in enumerate(cases):
            samples[i].append(measure_once(scene, over))
    results = [summarise(s, o, x) for (s, o), x in zip(cases, samples, strict=True)]
    # Steering's cost: controller time per tick against straight walking on the same
    # support (square against flat ground, bridge_turn against the bridge).
    straight = {r["scene"]: r["controller_us_per_tick"] for r in results if not r["overrides"]}
    baseline = {"square": "flat", "bridge_turn": "bridge", "bridge_slalom": "bridge"}
    for r in results:
        ref = straight.get(baseline.get(r["scene"], r["scene"]), r["controller_us_per_tick"])
        r["controller_time_vs_straight"] = r["controller_us_per_tick"] / ref
    startup = None if argv else startup_seconds()
    export = None if argv else export_seconds()
    sweep = None if argv else sweep_scaling()
    targets = judged(results, startup, export)
    if sweep is not None:  # issue 13: a 16-run sweep, 2 workers against 1
        ratio = sweep["throughput_ratio"]
        targets.append({"case": "sweep (16 runs)", "figure": "throughput 2 workers / 1",
                        "target": f">= {SWEEP_SCALING_TARGET:g}", "measured": ratio,
                        "met": ratio >= SWEEP_SCALING_TARGET})  # fmt: skip
    payload = {
        "machine": {
            "python": sys.version.split()[0],
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
        },
        "targets": targets,
        "startup": startup,
        "export": export,
        "sweep": sweep,
        "columns": {
            "raw": "engine alone, creature standing, no controller",
            "replay": "engine alone, fed the walk's recorded inputs, no controller",
        },
        "results": results,
    }
    out = Path(__file__).with_name("results.json")
    if not argv:
        out.write_text(json.dumps(payload, indent=2) + "\n")
    print(
        f"{'case':44s} {'skitter/s':>10s} {'raw/s':>10s} {'ratio':>6s} {'rtf':>6s} "
        f"{'ctrl%':>6s} {'replay/s':>9s} {'ratio':>6s} {'paired':>6s} {'us/tick':>8s} "
        f"{'vs str':>6s}"
    )
    for r in results:
        label = r["scene"] + (" " + " ".join(r["overrides"]) if r["overrides"] else "")
        print(
            f"{label[:44]:44s} {r['skitter_steps_per_s']:10.0f} "
            f"{r['raw_engine_steps_per_s']:10.0f} "
            f"{r['ratio_to_raw']:6.2f} {r['realtime_factor']:6.2f} "
            f"{100 * r['controller_share_of_wall']:5.1f}% "
            f"{r['replay_engine_steps_per_s']:9.0f} {r['ratio_to_replay']:6.2f} "
            f"{r['ratio_to_replay_paired_median']:6.2f} {r['controller_us_per_tick']:8.0f} "
            f"{r['controller_time_vs_straight']:6.2f}"
        )
    for t in targets:
        verdict = "met" if t["met"] else "not met"
        print(f"target {t['case']} {t['figure']} {t['target']}: {t['measured']:.3g} ({verdict})")
    if not argv:
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
