"""The local pool's fork server: `python -m skitter.sweep.fork_server RUNS_DIR FD`, started by
the pool (local_pool.py) with FD, its end of a Unix socket pair (one message a packet),
as the control channel.

It loads the engine and the compiled kernels once (over a second), then forks a warm worker
(worker.py) for each request: so N workers cost one warm-up, not N warm-ups fighting for the
cores, and a worker that died is replaced at once. A request is the message `spawn` with
three descriptors: the worker's stdin, its stdout and its log. The server answers each, in
order, with `{"pid": P}`, and tells of every worker that ends with `{"exited": P, "code": C}`
(C as subprocess gives it: negative, the signal that killed it).

It dies with the sweep (the kernel sends it SIGKILL when the sweep goes), and its workers
die with it. The pool ends it (SIGKILL: it holds nothing) once its workers have gone; it
also ends by itself when the pool's end of the socket closes."""

from __future__ import annotations

import json
import os
import selectors
import signal
import socket
import sys
from pathlib import Path

from skitter.sweep.worker import die_with_parent, serve, warm_up

__all__ = ["main"]

SPAWN = b"spawn"
MAX_MESSAGE = 256


def _exit_code(status: int) -> int:
    return -os.WTERMSIG(status) if os.WIFSIGNALED(status) else os.WEXITSTATUS(status)


def _worker(runs_dir: Path, fds: list[int], server: int) -> None:
    """In the forked child: become a worker on the descriptors sent; never returns."""
    code = 1
    try:
        for target, fd in enumerate(fds):  # stdin, stdout, stderr
            os.dup2(fd, target)
            os.close(fd)
        die_with_parent(server)
        code = serve(runs_dir)
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        # Skip the interpreter's teardown: it is the server's (shared pages), and a
        # worker has nothing left to clean up once its last run is published.
        os._exit(code)


def main(argv: list[str]) -> int:
    runs_dir, control = Path(argv[0]), socket.socket(fileno=int(argv[1]))
    die_with_parent(int(os.environ.get("SKITTER_SWEEP_PARENT", os.getppid())))
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the sweep's to handle
    warm_up()
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    signal.signal(signal.SIGCHLD, lambda signum, frame: None)  # wakes the selector
    selector = selectors.DefaultSelector()
    selector.register(control, selectors.EVENT_READ)
    selector.register(wake_r, selectors.EVENT_READ)
    server = os.getpid()
    while True:
        for key, _ in selector.select():
            if key.fileobj == wake_r:
                os.read(wake_r, 512)
                _reap(control)
                continue
            message, fds, _, _ = socket.recv_fds(control, MAX_MESSAGE, 3)
            if not message:
                return 0  # the pool closed its end: the sweep is done
            sys.stdout.flush()
            sys.stderr.flush()
            pid = os.fork()
            if pid == 0:
                selector.close()
                control.close()
                signal.set_wakeup_fd(-1)
                signal.signal(signal.SIGCHLD, signal.SIG_DFL)
                os.close(wake_r)
                os.close(wake_w)
                _worker(runs_dir, fds, server)
            for fd in fds:
                os.close(fd)
            control.send(json.dumps({"pid": pid}).encode())


def _reap(control: socket.socket) -> None:
    """Tell the pool of every worker that has ended."""
    while True:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        control.send(json.dumps({"exited": pid, "code": _exit_code(status)}).encode())


if __name__ == "__main__":
    code = main(sys.argv[1:])
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # skip the engine's and the kernels' finalisers: nothing to clean up
