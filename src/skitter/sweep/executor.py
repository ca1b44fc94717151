"""What runs a sweep's jobs: the local process pool (local_pool.py) or Ray (ray_pool.py).
The sweep (runner.py) hands them jobs, collects what finished, and cancels a job over its
time limit; a worker that dies is reported as the job's outcome, `crashed`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

__all__ = ["Executor", "Finished", "crashed"]


@dataclass(frozen=True)
class Finished:
    key: str
    outcome: dict[str, Any]  # status, reason, error, wall_s, metrics (job.execute_job)


def crashed(error: str, wall_s: float) -> dict[str, Any]:
    """The outcome of a job whose worker died under it."""
    return {"status": "crashed", "reason": "", "error": error, "wall_s": wall_s, "metrics": {}}


class Executor(Protocol):
    capacity: int  # jobs it runs at once; the sweep submits no more

    def submit(self, job: dict[str, Any]) -> None:
        """Start `job` (job.job_of) on a free worker."""

    def wait(self, timeout: float) -> list[Finished]:
        """The jobs that finished, waiting up to `timeout` seconds for one."""

    def started(self) -> dict[str, float]:
        """Key -> time.monotonic() at which each running job started."""

    def cancel(self, key: str) -> None:
        """Kill the job `key` (its worker too, if need be); it reports nothing after."""

    def close(self) -> None:
        """Stop every worker; a running job ends without publishing its folder."""
