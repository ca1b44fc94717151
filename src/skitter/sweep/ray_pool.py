"""Ray as the sweep's executor: on a running cluster (`--ray ADDRESS`) or on a local Ray
started for the sweep (`--ray`). Each job is a Ray task of one CPU that runs in a folder of
its own node and sends the run folder's files back, so the cluster needs no file system
shared with the machine the sweep runs on; the sweep publishes them (staged, whole) into
its own runs/ folder. Every node needs skitter installed, at the sweep's version.

Ray retries nothing itself (max_retries=0): the sweep retries a crashed run once, as with
the local pool, and a worker that dies under a task (SIGKILL, a segfault) is the task's
outcome, `crashed`."""

from __future__ import annotations

import os
import socket
import tempfile
import time
from pathlib import Path
from typing import Any

from skitter.errors import ConfigError
from skitter.sweep.executor import Finished, crashed

__all__ = ["RayPool", "check_ray", "run_on_node"]

REACH_TIMEOUT_S = 5.0  # for the cluster's address to answer at all


def run_on_node(job: dict[str, Any]) -> dict[str, Any]:
    """The Ray task: execute `job` in a temporary folder; its outcome and its run folder's
    files (name -> bytes; none when it published nothing)."""
    from skitter.sweep.job import execute_job

    with tempfile.TemporaryDirectory(prefix="skitter-sweep-") as tmp:
        folder = Path(tmp) / job["key"]
        outcome = execute_job(job, folder)
        files = {p.name: p.read_bytes() for p in folder.iterdir()} if folder.is_dir() else {}
    return {"outcome": outcome, "files": files}


def _publish(target: Path, files: dict[str, bytes]) -> None:
    """Write a run folder's files at `target`, staged and renamed into place whole."""
    from skitter.outputs import RUN_MARKER, staged_output

    with staged_output(target) as stage:
        for name, data in files.items():
            if name != RUN_MARKER and "/" not in name:
                (stage / name).write_bytes(data)


def check_ray(address: str | None) -> None:
    """Refuse, in one line and before anything is written, a machine without Ray, or an
    address where nothing listens: Ray itself would retry for minutes, printing as it
    goes."""
    import importlib.util

    if importlib.util.find_spec("ray") is None:
        raise ConfigError(
            "command line", "--ray", "Ray is not installed: pip install 'skitter[ray]'"
        )
    if not address or address == "auto":  # "auto": the cluster this machine is part of
        return
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit() or not host:
        raise ConfigError("command line", "--ray", f"expected HOST:PORT, got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=REACH_TIMEOUT_S).close()
    except OSError as exc:
        raise ConfigError(
            "command line", "--ray", f"no Ray cluster answers at {address}: {exc.strerror or exc}"
        ) from None


class RayPool:
    def __init__(self, runs_dir: Path, workers: int, address: str | None) -> None:
        # Ray's own C++ warnings would otherwise be printed on the sweep's stderr.
        os.environ.setdefault("RAY_BACKEND_LOG_LEVEL", "error")
        import ray

        self.ray = ray
        self.runs_dir = runs_dir
        options: dict[str, Any] = {"log_to_driver": False, "logging_level": "ERROR"}
        if address:
            ray.init(address=address, **options)
            self.capacity = max(1, int(ray.cluster_resources().get("CPU", 1)))
        else:
            # "local": a new Ray of its own, never one found running on this machine.
            ray.init(address="local", num_cpus=workers, include_dashboard=False, **options)
            self.capacity = workers
        self.task = ray.remote(num_cpus=1, max_retries=0)(run_on_node)
        self.refs: dict[str, tuple[Any, float]] = {}  # key -> (object ref, submitted at)

    def submit(self, job: dict[str, Any]) -> None:
        # No more are submitted than there are CPUs: a task starts when submitted.
        self.refs[job["key"]] = (self.task.remote(job), time.monotonic())

    def started(self) -> dict[str, float]:
        return {key: at for key, (_, at) in self.refs.items()}

    def wait(self, timeout: float) -> list[Finished]:
        if not self.refs:
            time.sleep(min(timeout, 0.05))
            return []
        by_ref = {ref: key for key, (ref, _) in self.refs.items()}
        ready, _ = self.ray.wait(list(by_ref), num_returns=1, timeout=timeout)
        if ready:  # and every other one finished by now
            ready, _ = self.ray.wait(list(by_ref), num_returns=len(by_ref), timeout=0)
        finished = []
        for ref in ready:
            key = by_ref[ref]
            _, submitted = self.refs.pop(key)
            try:
                payload = self.ray.get(ref)
            except self.ray.exceptions.RayError as exc:
                error = f"the Ray worker died: {type(exc).__name__}"
                finished.append(Finished(key, crashed(error, time.monotonic() - submitted)))
                continue
            if payload["files"]:
                _publish(self.runs_dir / key, payload["files"])
            finished.append(Finished(key, payload["outcome"]))
        return finished

    def cancel(self, key: str) -> None:
        ref, _ = self.refs.pop(key)
        self.ray.cancel(ref, force=True)

    def close(self) -> None:
        for ref, _ in self.refs.values():
            self.ray.cancel(ref, force=True)
        self.refs.clear()
        self.ray.shutdown()
