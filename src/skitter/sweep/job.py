"""One run of a sweep, as a worker executes it: load, simulate, publish its run folder, and
give back its status and every scalar metric. The same function serves the local process
pool and Ray; neither needs more than the job's plain data."""

from __future__ import annotations

import ctypes
import math
import os
import signal
import time
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["FAULTS", "execute_job", "job_of", "scalar_metrics"]

# Test-only faults a job may carry (`SKITTER_SWEEP_FAULTS`, see runner.py): how a run can
# go wrong in ways a sweep must survive. "-once": only on the first attempt.
FAULTS = frozenset(
    {"raise", "raise-once", "sigkill", "sigkill-once", "segfault", "segfault-once", "hang"}
)


def job_of(run: Any, attempt: int, fault: str = "") -> dict[str, Any]:
    """The plain data a worker needs to execute planned run `run` (plan.PlannedRun)."""
    return {
        "index": run.index,
        "key": run.key,
        "scene": run.load_scene,
        "creature": run.load_creature,
        "overrides": run.overrides,
        "seconds": run.seconds,
        "attempt": attempt,
        "fault": fault,
    }


def scalar_metrics(metrics: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Every scalar of metrics.json by dotted key (`support_sag_m.loaded_max`); lists
    (events, warnings, per-creature entries) are left out, non-finite numbers are None."""
    out: dict[str, Any] = {}
    for k, v in metrics.items():
        key = f"{prefix}.{k}" if prefix else str(k)
        if isinstance(v, dict):
            out.update(scalar_metrics(v, key))
        elif isinstance(v, bool) or v is None or isinstance(v, str):
            out[key] = v
        elif isinstance(v, (int, float)) or hasattr(v, "item"):
            try:
                number = v.item() if hasattr(v, "item") else v
            except (ValueError, AttributeError):
                continue  # an array, not a scalar
            if isinstance(number, float) and not math.isfinite(number):
                number = None
            out[key] = number
    return out


def _inject(fault: str, attempt: int) -> None:
    """The test-only fault of a job, if it applies to this attempt."""
    if not fault or (fault.endswith("-once") and attempt > 1):
        return
    kind = fault.removesuffix("-once")
    if kind == "raise":
        raise RuntimeError("injected fault: the run raised")
    if kind == "sigkill":
        os.kill(os.getpid(), signal.SIGKILL)
    if kind == "segfault":
        ctypes.string_at(0)  # reads address 0: SIGSEGV
    if kind == "hang":
        while True:
            time.sleep(1.0)


def execute_job(
    job: dict[str, Any], folder: Path, watch: Callable[[], None] | None = None
) -> dict[str, Any]:
    """Execute `job`, publishing its run folder at `folder` (outputs.staged_output: whole or
    not at all). Returns {status, reason, error, wall_s, metrics}; a run that raises is
    `crashed` with its error. `watch` is called before every control tick (a stop request
    raised there ends the run, publishing nothing)."""
    from skitter.api import load, simulate

    start = time.perf_counter()
    try:
        _inject(job.get("fault", ""), job["attempt"])
        run = load(job["scene"], job["creature"], job["overrides"])
        result = simulate(run, job["seconds"], video=False, out=folder, watch=watch)
    except Exception as exc:
        last = traceback.extract_tb(exc.__traceback__)[-1:]
        where = f" ({Path(last[0].filename).name}:{last[0].lineno})" if last else ""
        return {
            "status": "crashed",
            "reason": "",
            "error": f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}{where}",
            "wall_s": time.perf_counter() - start,
            "metrics": {},
        }
    return {
        "status": result.status,
        "reason": str(result.metrics.get("reason", "")),
        "error": "",
        "wall_s": time.perf_counter() - start,
        "metrics": scalar_metrics(result.metrics),
    }
