"""Bench case: `skitter sweep` of 16 bridge runs at 1 worker and at 2 (issue 13: 2 workers
must reach at least 1.8 times the throughput of 1).

Throughput is runs over the whole command's wall time (planning, the fork server's start
and warm-up, the runs, the table), so that what a user waits for is what is measured. The
runs are the bridge as shipped (its 9 s, about 1-1.3 s of wall each); the sweep's fixed cost
is 0.8-0.9 s whatever its workers (one warm-up, in the fork server, overlapping the plan;
1.3-1.8 s while the kernels were numba's JIT ones, before kernels/aot.py). Since that cost
is paid once on 1 worker and on 2 alike, the ratio is (F + 16 r) / (F + 8 r), at or over
1.8 only while F < 2 r: with the 5 s runs the case once used (r about 0.5-0.7 s) it could
not be. The pair (1 worker, then 2) is timed ROUNDS times. As
for every other case of the bench, each side's best sample (its fastest round: the machine
at its least busy) gives the throughput, and the ratio is theirs; the median of the rounds'
own ratios is reported beside it. On this shared machine (two vCPUs of a busy host) a
round's 2 workers get anywhere from 1 to 1.9 cores, and one pair's ratio moves by 0.2 to
0.6 with them: `cores_used_*` show it. `make bench` pins itself to one core; the sweep is
given every core this machine has (it is the one case about using more than one)."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["SWEEP_SCALING_TARGET", "sweep_scaling"]

SWEEP_SCALING_TARGET = 1.8  # 2 workers' throughput over 1 worker's
ROUNDS = 5
SPEC = """\
scene = "bridge"
[[axes]]
key = "creature.mass_scale"
values = [1.0, 1.5, 2.0, 2.5]
[[axes]]
key = "bridge.hinge_stiffness"
values = [0.04, 0.08, 0.12, 0.16]
"""


def _every_core() -> None:
    os.sched_setaffinity(0, range(os.cpu_count() or 1))


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _sweep_seconds(spec: Path, out: Path, workers: int) -> tuple[float, float, float, float]:
    """(wall, CPU, the runs' own wall summed, a run's simulated) seconds of the sweep; its
    CPU is every process of it (the workers included: they are waited for)."""
    command = [sys.executable, "-m", "skitter", "sweep", str(spec), "--out", str(out)]
    cpu = _children_cpu_s()
    start = time.perf_counter()
    subprocess.run(
        [*command, "--workers", str(workers)],
        check=True,
        capture_output=True,
        preexec_fn=_every_core if hasattr(os, "sched_setaffinity") else None,
    )
    wall, cpu = time.perf_counter() - start, _children_cpu_s() - cpu
    rows = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    return wall, cpu, sum(row["wall_s"] for row in rows), rows[0]["metrics"]["sim_seconds"]


def sweep_scaling() -> dict:
    """Wall seconds and runs per second of the 16-run sweep at 1 and at 2 workers, each into
    a fresh folder (nothing resumed), and their throughput ratio: of each side's fastest of
    ROUNDS rounds (and the median round's, beside it). `cores_used_*` (CPU
    seconds over wall seconds) tell a busy machine from a pool that does not scale: on a
    machine whose cores others keep busy, 2 workers get no more CPU than 1 (Linux shares
    the CPU between sessions first, then between a session's processes: sched_autogroup),
    and the ratio says nothing of the pool."""
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "bench.toml"
        spec.write_text(SPEC, encoding="utf-8")
        rounds = [
            {n: _sweep_seconds(spec, Path(tmp) / f"r{r}w{n}", n) for n in (1, 2)}
            for r in range(ROUNDS)
        ]
    ratios = [r[1][0] / r[2][0] for r in rounds]
    median = sorted(ratios)[len(ratios) // 2]
    best = {n: min((r[n] for r in rounds), key=lambda sample: sample[0]) for n in (1, 2)}
    seconds = {n: wall for n, (wall, *_) in best.items()}
    runs = 16
    return {
        "rounds": ROUNDS,
        "round_ratios": ratios,
        "round_walls_s": [{str(n): r[n][0] for n in (1, 2)} for r in rounds],
        "throughput_ratio_median_round": median,
        "cores_used_1_worker": best[1][1] / best[1][0],
        "cores_used_2_workers": best[2][1] / best[2][0],
        "runs": runs,
        "run_sim_seconds": round(best[1][3], 6),
        # F and r of the docstring: a run's mean wall, and the rest of the sweep's wall.
        "run_wall_s_1_worker": best[1][2] / runs,
        "run_wall_s_2_workers": best[2][2] / runs,
        "fixed_s_1_worker": seconds[1] - best[1][2],
        "fixed_s_2_workers": seconds[2] - best[2][2] / 2,
        "cpus": os.cpu_count(),
        "wall_s_1_worker": seconds[1],
        "wall_s_2_workers": seconds[2],
        "runs_per_s_1_worker": runs / seconds[1],
        "runs_per_s_2_workers": runs / seconds[2],
        "throughput_ratio": seconds[1] / seconds[2],
    }


if __name__ == "__main__":
    print(json.dumps(sweep_scaling(), indent=2))
