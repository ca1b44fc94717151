"""A local sweep worker: `python -m skitter.sweep.worker RUNS_DIR`, started by the process
pool (local_pool.py). It reads one job a line (JSON) on stdin, says `started` when it begins
one and `done` with the outcome when it ends, each a JSON line on stdout, and exits at the
end of stdin.

It dies with its parent (the kernel sends it SIGKILL when the sweep goes, however it goes),
leaves SIGINT to the sweep (a Ctrl-C reaches the whole process group; the sweep decides),
and on SIGTERM ends its run without publishing it (the staged folder is removed)."""

from __future__ import annotations

import ctypes
import faulthandler
import json
import os
import signal
import sys
import warnings
from pathlib import Path
from typing import Any

__all__ = ["main"]

_PR_SET_PDEATHSIG = 1  # prctl(2)


class _Stopped(BaseException):
    """SIGTERM: the sweep is stopping; raised in the run so that its stage is removed."""


def _die_with_parent(parent: int) -> None:
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: the worker still ends at the end of stdin
        return
    if os.getppid() != parent:  # the parent went before the request was made
        os._exit(1)


def _warm_up() -> None:
    """Import the engine and the controller and load the compiled kernels now, before the
    first job: its wall time, and its time limit, are then the run's own."""
    import skitter.simulation  # noqa: F401
    from skitter.errors import ConfigError
    from skitter.kernels import MODULES, kernel

    try:
        for module in MODULES:
            kernel(module, "warm_up")
    except ConfigError:
        pass  # a run that needs them reports it as its error


def main(argv: list[str]) -> int:
    runs_dir = Path(argv[0])
    _die_with_parent(int(os.environ.get("SKITTER_SWEEP_PARENT", os.getppid())))
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    stopping = False

    def stop(signum: int, frame: object) -> None:
        nonlocal stopping
        stopping = True
        raise _Stopped

    def watch() -> None:
        if stopping:
            raise _Stopped

    signal.signal(signal.SIGTERM, stop)
    faulthandler.enable()  # a segfault's stack goes to the worker log
    # The messages keep stdout to themselves: anything else printed goes to the log.
    out = os.fdopen(os.dup(sys.stdout.fileno()), "w")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    _warm_up()
    from skitter.sweep.job import execute_job

    def say(message: dict[str, Any]) -> None:
        out.write(json.dumps(message) + "\n")
        out.flush()

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a run's own warnings are kept in its metrics
        try:
            for line in sys.stdin:
                job = json.loads(line)
                say({"started": job["key"]})
                outcome = execute_job(job, runs_dir / job["key"], watch)
                say({"done": job["key"], "outcome": outcome})
        except (_Stopped, BrokenPipeError):
            return 0
    return 0


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    # Skip the interpreter's teardown (the engine's and the compiled kernels' finalisers):
    # it costs a third of a second a worker, paid by the sweep at its end, and a worker
    # has nothing left to clean up once its last run is published.
    os._exit(code)
