"""The local process pool: one worker process per slot, each running one job at a time and
kept warm between jobs. The workers are forked by one fork server (fork_server.py), which
loads the engine and the compiled kernels once: N workers cost one warm-up of over a second,
not N of them fighting for the cores, and a worker that dies (SIGKILL, a segfault), which
ends only its own job, as `crashed`, is replaced at once. Every worker dies with the server,
and the server with the sweep (fork_server.py), so none is left behind.

The server is started first (`LocalPool.start`), before the sweep plans its runs, so that
its warm-up and the planning overlap. Until the sweep folder is made (`keep_log`) what the
server and the workers print is held in temporary files of their own, then appended to
`workers.log`, so that bad input found by the planning still leaves nothing written."""

from __future__ import annotations

import contextlib
import json
import os
import selectors
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from skitter.sweep.executor import Finished, crashed
from skitter.sweep.fork_server import MAX_MESSAGE, SPAWN

__all__ = ["LocalPool", "remove_partials"]

STOP_GRACE_S = 5.0  # a worker told to stop (SIGTERM) gets this long before SIGKILL
TOLD_S = 10.0  # the longest the server may take to tell of a fork or an exit


def remove_partials(runs_dir: Path, key: str = "") -> None:
    """Remove the staging folders (outputs.staged_output) of runs whose worker was killed
    before it could: `.<key>.*.partial` beside each run folder; every one with no key."""
    for stage in runs_dir.glob(f".{key or '*'}.*.partial"):
        shutil.rmtree(stage, ignore_errors=True)


class _Log:
    """What a process prints (a temporary file), copied on into the pool's log."""

    def __init__(self) -> None:
        self.file: IO[bytes] = tempfile.TemporaryFile()  # noqa: SIM115 (closed by close)
        self.copied = 0  # bytes copied so far

    def copy_to(self, log: Path | None) -> None:
        if log is None:
            return
        self.file.seek(self.copied)
        printed = self.file.read()
        self.copied += len(printed)
        if printed:
            with open(log, "ab") as out:
                out.write(printed)

    def close(self, log: Path | None) -> None:
        self.copy_to(log)
        self.file.close()


@dataclass
class _Worker:
    jobs: IO[bytes]  # its stdin
    messages: IO[bytes]  # its stdout (unbuffered)
    log: _Log
    server: _ForkServer | None = None  # the server that forks it; None: the request failed
    pid: int | None = None  # once the server has told it
    pending: bytes = b""
    job: dict[str, Any] | None = None
    sent_at: float = 0.0
    started_at: float | None = None


@dataclass
class _ForkServer:
    """The pool's end of the fork server: requests sent, and what it told of them."""

    process: subprocess.Popen[bytes]
    control: socket.socket
    log: _Log
    unanswered: deque[_Worker] = field(default_factory=deque)  # in the order requested
    exit_codes: dict[int, int] = field(default_factory=dict)  # pid -> code, once ended
    alive: bool = True

    @classmethod
    def start(cls, runs_dir: Path) -> _ForkServer:
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        log = _Log()
        env = {**os.environ, "SKITTER_SWEEP_PARENT": str(os.getpid())}
        command = [sys.executable, "-m", "skitter.sweep.fork_server", str(runs_dir)]
        process = subprocess.Popen(
            [*command, str(theirs.fileno())],
            stdin=subprocess.DEVNULL,
            stdout=log.file,
            stderr=log.file,
            pass_fds=(theirs.fileno(),),
            env=env,
        )
        theirs.close()
        return cls(process, ours, log)

    def fork(self, worker: _Worker, fds: list[int]) -> None:
        """Ask for a worker on `fds` (its stdin, stdout and log)."""
        try:
            socket.send_fds(self.control, [SPAWN], fds)
        except OSError:
            self.alive = False  # its stdout then ends at once: the job is reported crashed
            return
        worker.server = self
        self.unanswered.append(worker)

    def read(self, block: bool = True) -> None:
        """One message: a worker's pid, or a worker's end; or the server's own end. Without
        `block`, none if none is waiting: a message the selector saw may have been read
        since, by `until` (a dead worker's exit code, read in the same round of events)."""
        try:
            message = self.control.recv(MAX_MESSAGE, 0 if block else socket.MSG_DONTWAIT)
        except TimeoutError:
            raise  # a wait's time limit (`until`), not the server's end
        except BlockingIOError:
            return
        except OSError:
            message = b""
        if not message:
            self.alive = False
            return
        told = json.loads(message)
        if "pid" in told:
            self.unanswered.popleft().pid = told["pid"]
        else:
            self.exit_codes[told["exited"]] = told["code"]

    def until(self, told: Callable[[], bool], timeout: float | None = None) -> bool:
        """Read what the server tells until `told()`, the server's end, or `timeout`."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while not told() and self.alive:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return False
            self.control.settimeout(left)
            try:
                self.read()
            except TimeoutError:
                return False
            finally:
                self.control.settimeout(None)
        return told()

    def exit_code(self, worker: _Worker, timeout: float | None = None) -> int | None:
        """The worker's exit code, waited for; None if the server went without telling."""
        self.until(lambda: worker.pid is not None and worker.pid in self.exit_codes, timeout)
        return None if worker.pid is None else self.exit_codes.pop(worker.pid, None)

    def close(self, log: Path | None) -> None:
        """End the server at once: its workers have gone, and it holds nothing else (it may
        still be warming up, deaf to its control channel)."""
        self.process.kill()
        self.process.wait()
        self.control.close()
        self.log.close(log)


class LocalPool:
    def __init__(self, runs_dir: Path, workers: int) -> None:
        self.capacity = workers
        self.runs_dir = runs_dir
        self.log: Path | None = None  # set by keep_log, once the sweep folder is made
        self.workers: list[_Worker] = []
        self.server: _ForkServer | None = None

    def start(self) -> None:
        """Start the fork server now (it warms up while the sweep plans)."""
        if self.server is None or not self.server.alive:
            if self.server is not None:
                self.server.close(self.log)
            self.server = _ForkServer.start(self.runs_dir)

    def keep_log(self, log: Path, jobs: int) -> None:
        """From now on what the server and the workers print goes to `log` (appended); and
        with only `jobs` to run, no more than that many workers are forked."""
        self.log = log
        self.capacity = min(self.capacity, jobs)
        if self.server is not None:
            self.server.log.copy_to(log)
        for worker in self.workers:
            worker.log.copy_to(log)

    def _fork(self) -> _Worker:
        self.start()  # again, if the server died: a fresh one
        assert self.server is not None
        jobs_r, jobs_w = os.pipe()
        messages_r, messages_w = os.pipe()
        worker = _Worker(os.fdopen(jobs_w, "wb"), os.fdopen(messages_r, "rb", buffering=0), _Log())
        try:
            self.server.fork(worker, [jobs_r, messages_w, worker.log.file.fileno()])
        finally:
            os.close(jobs_r)
            os.close(messages_w)
        self.workers.append(worker)
        return worker

    def submit(self, job: dict[str, Any]) -> None:
        idle = [w for w in self.workers if w.job is None]
        worker = idle[0] if idle else self._fork()
        worker.job = job
        worker.sent_at = time.monotonic()
        worker.started_at = None
        try:
            worker.jobs.write((json.dumps(job) + "\n").encode())
            worker.jobs.flush()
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
                selector.register(w.messages, selectors.EVENT_READ, w)
            if self.server is not None and self.server.alive:
                selector.register(self.server.control, selectors.EVENT_READ, None)
            for ready, _ in selector.select(timeout):
                worker: _Worker | None = ready.data
                if worker is None:
                    assert self.server is not None
                    self.server.read(block=False)
                    continue
                chunk = os.read(worker.messages.fileno(), 1 << 16)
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
        """The worker's stdout ended while it had a job: it died, or was never forked."""
        assert worker.job is not None
        code = None if worker.server is None else worker.server.exit_code(worker)
        key = worker.job["key"]
        self._drop(worker)
        remove_partials(self.runs_dir, key)
        if worker.server is None:
            error = "the worker could not be forked: the fork server had ended"
        elif code is None:
            error = "the worker died with the fork server (see workers.log)"
        elif code < 0:
            error = f"the worker died: {signal.Signals(-code).name}"
        else:
            error = f"the worker exited with code {code}"
        return Finished(key, crashed(error, time.monotonic() - worker.sent_at))

    def cancel(self, key: str) -> None:
        for worker in [w for w in self.workers if w.job is not None and w.job["key"] == key]:
            self._kill(worker)
            self._drop(worker)
        remove_partials(self.runs_dir, key)

    def close(self) -> None:
        """Stop every worker (idle ones at the end of their input, busy ones by SIGTERM,
        then SIGKILL after STOP_GRACE_S), then the server."""
        for worker in self.workers:
            with contextlib.suppress(BrokenPipeError):
                worker.jobs.close()  # an idle worker ends at the end of its input
        # A worker whose pid is not known yet was never forked, or its server is still
        # warming up: it goes with its server.
        told = [w for w in self.workers if w.server is not None and w.pid is not None]
        for worker in told:
            if worker.job is not None:
                self._signal(worker, signal.SIGTERM)
        deadline = time.monotonic() + STOP_GRACE_S
        for worker in told:
            assert worker.server is not None
            if worker.server.exit_code(worker, max(0.0, deadline - time.monotonic())) is None:
                self._kill(worker)
        for worker in list(self.workers):
            self._drop(worker)
        if self.server is not None:
            self.server.close(self.log)
            self.server = None
        remove_partials(self.runs_dir)

    def _signal(self, worker: _Worker, signum: int) -> None:
        assert worker.pid is not None
        with contextlib.suppress(ProcessLookupError):
            os.kill(worker.pid, signum)

    def _kill(self, worker: _Worker) -> None:
        """SIGKILL the worker and wait for its end. One that said `started` was forked:
        its server tells its pid at once. One whose server has ended has ended with it."""
        server = worker.server
        if server is None or not server.until(lambda: worker.pid is not None, TOLD_S):
            return
        if not server.alive:
            return
        self._signal(worker, signal.SIGKILL)
        server.exit_code(worker, TOLD_S)

    def _drop(self, worker: _Worker) -> None:
        """Forget the worker: its pipes closed, what it printed copied first."""
        for pipe in (worker.jobs, worker.messages):
            with contextlib.suppress(BrokenPipeError):
                pipe.close()
        worker.log.close(self.log)
        self.workers.remove(worker)
