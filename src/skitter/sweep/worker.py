"""A local sweep worker: a process forked by the fork server (fork_server.py) that runs one
job at a time. It reads one job a line (JSON) on stdin, says `started` when it begins one and
`done` with the outcome when it ends, each a JSON line on stdout, and ends at the end of
stdin.

It dies with the fork server (the kernel sends it SIGKILL when the server goes, and the
server goes with the sweep, however the sweep goes), leaves SIGINT to the sweep (a Ctrl-C
reaches the whole process group; the sweep decides), and on SIGTERM ends its run without
publishing it (the staged folder is removed)."""

from __future__ import annotations

import contextlib
import ctypes
import faulthandler
import json
import os
import signal
import sys
import warnings
from pathlib import Path
from typing import Any

__all__ = ["die_with_parent", "serve", "warm_up"]

_PR_SET_PDEATHSIG = 1  # prctl(2)


class _Stopped(BaseException):
    """SIGTERM: the sweep is stopping; raised in the run so that its stage is removed."""


def die_with_parent(parent: int) -> None:
    """Have the kernel SIGKILL this process when `parent` (its parent's pid) ends."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    except (OSError, AttributeError):  # not Linux: a worker still ends at the end of stdin
        return
    if os.getppid() != parent:  # the parent went before the request was made
        os._exit(1)


# The warm-up's run: the default scene, a few control ticks. It loads what every run uses:
# the engine, the controller and the kernels, from their module built ahead of time (under a
# millisecond; without it numba and the dozen cached kernels of a rigid trunk's path, about
# a second, on a sweep's critical path).
WARM_UP_SCENE = "flat"
WARM_UP_SECONDS = 0.03


def warm_up() -> None:
    """Import and load now what runs use, before the first job (in the fork server, once for
    all its workers): a job's wall time, and its time limit, are then the run's own."""
    import skitter.sweep.job  # noqa: F401
    from skitter.config.load import load_run
    from skitter.simulation import Simulation

    # A fault here (a kernel that cannot build, say) is left to the first run that meets
    # it: that run reports it as its error.
    with contextlib.suppress(Exception):
        Simulation(load_run(WARM_UP_SCENE)).execute(WARM_UP_SECONDS)


def serve(runs_dir: Path) -> int:
    """Run the jobs read from stdin until its end (or SIGTERM); the exit code."""
    from skitter.sweep.job import execute_job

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
    faulthandler.enable()  # a segfault's stack goes to the worker log (stderr)
    # The messages keep stdout to themselves: anything else printed goes to the log.
    out = os.fdopen(os.dup(sys.stdout.fileno()), "w")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())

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
