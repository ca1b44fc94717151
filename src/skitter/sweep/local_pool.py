"""The local process pool: one worker process per slot (`python -m skitter.sweep.worker`),
each running one job at a time and kept warm between jobs. A worker that dies (SIGKILL, a
segfault) ends only its own job, as `crashed`; a fresh worker takes its slot. Each worker
dies with the sweep (worker.py), so none is left behind.

The workers are started first (`LocalPool.start`), before the sweep plans its runs: each
takes over a second to load the engine and the compiled kernels, and the planning is done
meanwhile. Until the sweep folder is made (`keep_log`) what they print is held in a
temporary file of their own, then appended to `workers.log`, so that bad input found by
the planning still leaves nothing written."""

from __future__ import annotations

import contextlib
import json
import os
import selectors
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from skitter.sweep.executor import Finished, crashed

__all__ = ["LocalPool", "remove_partials"]

STOP_GRACE_S = 5.0  # a worker told to stop (SIGTERM) gets this long before SIGKILL


def remove_partials(runs_dir: Path, key: str = "") -> None:
    """Remove the staging folders (outputs.staged_output) of runs whose worker was killed
    before it could: `.<key>.*.partial` beside each run folder; every one with no key."""
    for stage in runs_dir.glob(f".{key or '*'}.*.partial"):
        shutil.rmtree(stage, ignore_errors=True)


@dataclass
class _Worker:
    process: subprocess.Popen[bytes]
    log: IO[bytes]  # its stderr: a temporary file, copied into the pool's log
    pending: bytes = b""
    logged: int = 0  # bytes of `log` copied so far
    job: dict[str, Any] | None = None
    sent_at: float = 0.0
    started_at: float | None = None

    @property
    def stdout(self) -> IO[bytes]:
        assert self.process.stdout is not None
        return self.process.stdout


class LocalPool:
    def __init__(self, runs_dir: Path, workers: int) -> None:
        self.capacity = workers
        self.runs_dir = runs_dir
        self.log: Path | None = None  # set by keep_log, once the sweep folder is made
        self.workers: list[_Worker] = []

    def start(self) -> None:
        """Start a worker for every slot now (they warm up while the sweep plans)."""
        while len(self.workers) < self.capacity:
            self._spawn()

    def keep_log(self, log: Path, jobs: int) -> None:
        """From now on what the workers print goes to `log` (appended); and with only
        `jobs` to run, the workers beyond them are stopped (idle: they hold nothing)."""
        self.log = log
        self.capacity = min(self.capacity, jobs)
        for worker in self.workers[self.capacity :]:
            worker.process.kill()
            worker.process.wait()
            self._close_pipes(worker)
        del self.workers[self.capacity :]
        for worker in self.workers:
            self._copy_log(worker)

    def _spawn(self) -> _Worker:
        env = {**os.environ, "SKITTER_SWEEP_PARENT": str(os.getpid())}
        log = tempfile.TemporaryFile()  # noqa: SIM115 (closed with the worker's pipes)
        process = subprocess.Popen(
            [sys.executable, "-m", "skitter.sweep.worker", str(self.runs_dir)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=log,
            env=env,
        )
        worker = _Worker(process, log)
        self.workers.append(worker)
        return worker

    def _copy_log(self, worker: _Worker) -> None:
        """Append what `worker` printed since the last copy to the pool's log."""
        if self.log is None:
            return
        worker.log.seek(worker.logged)
        printed = worker.log.read()
        worker.logged += len(printed)
        if printed:
            with open(self.log, "ab") as log:
                log.write(printed)

    def submit(self, job: dict[str, Any]) -> None:
        idle = [w for w in self.workers if w.job is None]
        worker = idle[0] if idle else self._spawn()
        worker.job = job
        worker.sent_at = time.monotonic()
        worker.started_at = None
        assert worker.process.stdin is not None
        try:
            worker.process.stdin.write((json.dumps(job) + "\n").encode())
            worker.process.stdin.flush()
        except BrokenPipeError:
            pass  # it died idle: wait() reports the job crashed

    def started(self) -> dict[str, float]:
        return {
            w.job["key"]: w.started_at
            for w in self.workers
            if w.job is not None and w.started_at is not None
        }

    def wait(self, timeout: float) -> list[Finished]:
        busy = [w for w in self.workers if w.job is not None]
        if not busy:
            time.sleep(min(timeout, 0.05))
            return []
        finished: list[Finished] = []
        with selectors.DefaultSelector() as selector:
            for w in busy:
                selector.register(w.stdout, selectors.EVENT_READ, w)
            for ready, _ in selector.select(timeout):
                worker: _Worker = ready.data
                chunk = os.read(worker.stdout.fileno(), 1 << 16)
                if not chunk:
                    finished.append(self._died(worker))
                    continue
                worker.pending += chunk
                *lines, worker.pending = worker.pending.split(b"\n")
                for line in lines:
                    done = self._message(worker, json.loads(line))
                    if done is not None:
                        finished.append(done)
        return finished

    def _message(self, worker: _Worker, message: dict[str, Any]) -> Finished | None:
        if "started" in message:
            worker.started_at = time.monotonic()
            return None
        assert worker.job is not None and message["done"] == worker.job["key"]
        worker.job = None
        return Finished(message["done"], message["outcome"])

    def _died(self, worker: _Worker) -> Finished:
        """The worker's stdout ended while it had a job: it died."""
        code = worker.process.wait()
        assert worker.job is not None
        key = worker.job["key"]
        self.workers.remove(worker)
        self._close_pipes(worker)
        remove_partials(self.runs_dir, key)
        if code < 0:
            error = f"the worker died: {signal.Signals(-code).name}"
        else:
            error = f"the worker exited with code {code}"
        return Finished(key, crashed(error, time.monotonic() - worker.sent_at))

    def cancel(self, key: str) -> None:
        for worker in [w for w in self.workers if w.job is not None and w.job["key"] == key]:
            worker.process.kill()
            worker.process.wait()
            self.workers.remove(worker)
            self._close_pipes(worker)
        remove_partials(self.runs_dir, key)

    def close(self) -> None:
        for worker in self.workers:
            assert worker.process.stdin is not None
            with contextlib.suppress(BrokenPipeError):
                worker.process.stdin.close()  # an idle worker ends at the end of its input
            if worker.job is not None and worker.process.poll() is None:
                worker.process.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + STOP_GRACE_S
        for worker in self.workers:
            try:
                worker.process.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                worker.process.kill()
                worker.process.wait()
            self._close_pipes(worker)
        self.workers.clear()
        remove_partials(self.runs_dir)

    def _close_pipes(self, worker: _Worker) -> None:
        """Close the worker's pipes and its log, what it printed copied first."""
        for pipe in (worker.process.stdin, worker.process.stdout):
            if pipe is not None:
                with contextlib.suppress(BrokenPipeError):
                    pipe.close()
        self._copy_log(worker)
        worker.log.close()
