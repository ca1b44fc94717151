"""A sweep, start to end: read the spec, plan its runs, skip those an earlier sweep into the
same folder finished, run the rest on the local process pool or Ray, record each row the
moment it finishes, retry a crashed run once, cancel one over its time limit, and write the
results table and the plots.

The sweep folder holds `.skitter-sweep` (its marker, locked while a sweep runs in it),
`results.jsonl` (the journal: a row per finished run), `results.csv`, `plot_<key>.png` per
axis, `runs/<key>/` (each run's folder, as `skitter run` writes it) and `workers.log` (what
the local workers printed: a segfault's stack, say)."""

from __future__ import annotations

import fcntl
import json
import os
import time
from collections import Counter, deque
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from skitter.errors import ConfigError
from skitter.sweep.executor import Executor
from skitter.sweep.job import FAULTS, job_of, scalar_metrics

# Planning and the table need numpy and the scene loader (0.2 s of imports): run_sweep
# imports them once its pool is started, so that its fork server's warm-up starts at once.
if TYPE_CHECKING:
    from skitter.sweep.journal import Journal
    from skitter.sweep.local_pool import LocalPool
    from skitter.sweep.plan import PlannedRun
    from skitter.sweep.progress import SweepProgress
    from skitter.sweep.spec import SweepSpec

__all__ = ["SWEEP_MARKER", "SweepOutcome", "default_workers", "run_sweep"]

SWEEP_MARKER = ".skitter-sweep"
FAULTS_ENV = "SKITTER_SWEEP_FAULTS"  # test-only: {"<run index>": "<fault>"} (job.FAULTS)
POLL_S = 0.2  # how often the sweep looks at the time limits and the progress bar


@dataclass(frozen=True)
class SweepOutcome:
    spec: SweepSpec
    out: Path
    rows: list[dict[str, Any]]  # one per planned run that has finished, in plan order
    planned: int
    ran: int  # runs finished by this sweep (the others were finished before)
    plots: list[Path]

    @property
    def counts(self) -> Counter[str]:
        return Counter(r["status"] for r in self.rows)


def default_workers() -> int:
    """One worker per core this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _faults(runs: list[PlannedRun]) -> dict[int, str]:
    raw = os.environ.get(FAULTS_ENV, "")
    if not raw:
        return {}
    try:
        faults = {int(k): str(v) for k, v in json.loads(raw).items()}
    except (ValueError, AttributeError):
        raise ConfigError(FAULTS_ENV, "", 'expected {"<run index>": "<fault>"}') from None
    for index, fault in faults.items():
        if fault not in FAULTS:
            raise ConfigError(FAULTS_ENV, str(index), f"unknown fault {fault!r}")
    return faults


def _check_folder(out: Path) -> None:
    def refuse(reason: str) -> ConfigError:
        return ConfigError("command line", "--out", f"{str(out)!r} {reason}")

    if out.is_symlink():
        raise refuse("is a symbolic link; give the folder itself")
    if out.exists() and not out.is_dir():
        raise refuse("is a file, not a folder")
    if out.is_dir() and not (out / SWEEP_MARKER).is_file() and any(out.iterdir()):
        raise refuse(
            f"holds files and is not a sweep folder (no {SWEEP_MARKER} marker); "
            "choose a new or empty folder"
        )


@contextmanager
def _locked(out: Path) -> Iterator[None]:
    """The sweep folder, made if need be and locked for this sweep alone."""
    try:
        (out / "runs").mkdir(parents=True, exist_ok=True)
        fd = os.open(out / SWEEP_MARKER, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise ConfigError("command line", "--out", f"cannot write {str(out)!r}: {exc}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ConfigError(
                "command line", "--out", f"{str(out)!r}: another sweep is running in it"
            ) from None
        if os.fstat(fd).st_size == 0:
            os.write(fd, b"a skitter sweep folder: results.jsonl is its journal\n")
        yield
    finally:
        os.close(fd)


def _recovered(run: PlannedRun, out: Path) -> dict[str, Any] | None:
    """The row of a run whose folder was published but whose row was not written (the
    sweep was killed in between): from its metrics.json, so that it is not run again."""
    from skitter.sweep.table import make_row

    metrics_file = out / "runs" / run.key / "metrics.json"
    try:
        metrics = json.loads(metrics_file.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    outcome = {
        "status": metrics.get("status", ""),
        "reason": metrics.get("reason", ""),
        "error": "",
        "wall_s": metrics.get("wall_seconds", 0.0),
        "metrics": scalar_metrics(metrics),
    }
    return make_row(run, outcome, 1, [])


def run_sweep(
    spec_path: Path,
    out: Path,
    workers: int | None = None,
    ray: str | None = None,
    run_timeout: float | None = None,
    watch: Callable[[], None] | None = None,
    stream: TextIO | None = None,
) -> SweepOutcome:
    """Run the sweep `spec_path` into the folder `out` on `workers` local processes (default
    one per core), or on Ray with `ray` (an address, or "" to start a local Ray). `watch`
    is called every POLL_S: what it raises (a signal's KeyboardInterrupt) stops the sweep,
    its workers ended, the rows so far kept. Raises ConfigError on bad input."""
    if workers is not None and workers < 1:
        raise ConfigError("command line", "--workers", f"must be at least 1, got {workers}")
    if run_timeout is not None and not run_timeout > 0:
        raise ConfigError("command line", "--run-timeout", f"must be positive, got {run_timeout}")
    out = Path(out)
    # The pool first: its fork server's warm-up (over a second) overlaps all the checks.
    pool = _local_pool(out, workers or default_workers()) if ray is None else None
    try:
        from skitter.sweep.spec import load_spec

        spec = load_spec(spec_path)
        if ray is not None:
            from skitter.sweep.ray_pool import check_ray

            check_ray(ray)
        _check_folder(out)
        return _sweep(spec, out, pool, workers, ray, run_timeout, watch, stream)
    finally:
        if pool is not None:
            pool.close()  # again, if need be: bad input or a signal while it planned


def _sweep(
    spec: SweepSpec,
    out: Path,
    pool: LocalPool | None,
    workers: int | None,
    ray: str | None,
    run_timeout: float | None,
    watch: Callable[[], None] | None,
    stream: TextIO | None,
) -> SweepOutcome:
    """run_sweep's work, the local pool (if any) started."""
    from skitter.sweep.journal import Journal
    from skitter.sweep.local_pool import remove_partials
    from skitter.sweep.plan import plan_runs
    from skitter.sweep.progress import SweepProgress
    from skitter.sweep.table import write_csv

    runs = plan_runs(spec)
    faults = _faults(runs)
    with _locked(out):
        journal = Journal(out / "results.jsonl")
        rows = journal.read()
        for run in runs:
            if run.key not in rows and (row := _recovered(run, out)) is not None:
                journal.append(row)
                rows[run.key] = row
        remove_partials(out / "runs")
        todo = [run for run in runs if run.key not in rows]
        before = len(runs) - len(todo)
        executor: Executor | None = None
        if pool is not None:
            pool.keep_log(out / "workers.log", len(todo))
            executor = pool
        elif todo:
            from skitter.sweep.ray_pool import RayPool

            executor = RayPool(out / "runs", workers or default_workers(), ray or None)
        progress = SweepProgress(len(runs), before, stream)
        finished = False
        try:
            _drive(executor if todo else None, todo, faults, run_timeout, journal, rows,
                   progress, watch)  # fmt: skip
            finished = True
        finally:
            if executor is not None:
                executor.close()
            ordered = [rows[run.key] for run in runs if run.key in rows]
            planned = {run.key for run in runs}
            journal.rewrite(ordered + [r for k, r in rows.items() if k not in planned])
            write_csv(out / "results.csv", ordered, spec.metrics)
        plots: list[Path] = []
        if finished:
            from skitter.sweep.plots import plot_axes

            plots = plot_axes(out, spec.axes, spec.metrics, ordered)
    return SweepOutcome(spec, out, ordered, len(runs), len(todo), plots)


def _local_pool(out: Path, workers: int) -> LocalPool:
    """The local pool, its workers started: they warm up while the runs are planned."""
    from skitter.sweep.local_pool import LocalPool

    pool = LocalPool(out / "runs", workers)
    pool.start()
    return pool


def _drive(
    executor: Executor | None,
    todo: list[PlannedRun],
    faults: dict[int, str],
    run_timeout: float | None,
    journal: Journal,
    rows: dict[str, dict[str, Any]],
    progress: SweepProgress,
    watch: Callable[[], None] | None,
) -> None:
    """Run `todo` on `executor`, recording each row in `rows` and the journal."""
    from skitter.sweep.table import make_row

    counts = Counter(r["status"] for r in rows.values())
    progress.update(counts, 0)
    if executor is None:
        progress.update(counts, 0, final=True)
        return
    queue = deque((run, 1) for run in todo)
    running: dict[str, tuple[PlannedRun, int]] = {}
    errors: dict[str, list[str]] = {}

    def finish(key: str, outcome: dict[str, Any]) -> None:
        run, attempt = running.pop(key)
        errors.setdefault(key, []).append(outcome["error"])
        if outcome["status"] == "crashed" and attempt == 1:
            queue.append((run, 2))  # once more, after the others queued
            return
        row = make_row(run, outcome, attempt, errors[key])
        journal.append(row)
        rows[key] = row
        counts[row["status"]] += 1

    while queue or running:
        if watch is not None:
            watch()
        while queue and len(running) < executor.capacity:
            run, attempt = queue.popleft()
            executor.submit(job_of(run, attempt, faults.get(run.index, "")))
            running[run.key] = (run, attempt)
        for done in executor.wait(POLL_S):
            finish(done.key, done.outcome)
        if run_timeout is not None:
            now = time.monotonic()
            for key, started in executor.started().items():
                if key in running and now - started > run_timeout:
                    executor.cancel(key)
                    error = f"over the time limit (--run-timeout {run_timeout:g} s)"
                    timeout = {"status": "timeout", "reason": "", "error": error,
                               "wall_s": now - started, "metrics": {}}  # fmt: skip
                    finish(key, timeout)
        progress.update(counts, len(running))
    progress.update(counts, 0, final=True)
