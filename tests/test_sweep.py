"""`skitter sweep`: the issue's minimal spec, draws reproducible from their seed, two sweeps
of one spec giving the same rows, resume after a SIGKILL and after a SIGINT (no duplicate
row, no run done twice, no worker left), a run that raises, a worker killed or crashing, a
run over its time limit, Ray against the local pool, and bad specs in one line.

Every sweep runs as the command does (`python -m skitter sweep`), on 2 workers, with short
runs of `flat` (1 s: 0.5 s standing, 0.5 s walking) or the minimal spec's 2 s bridge."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import psutil
import pytest

from skitter.cli import main
from skitter.sweep.plan import plan_runs
from skitter.sweep.progress import SweepProgress
from skitter.sweep.spec import load_spec

SKITTER = [sys.executable, "-m", "skitter"]
# Differ from run to run (machine load), and only these: left out when rows are compared.
WALL = {"wall_s"}
WALL_METRICS = {"wall_seconds", "realtime_factor", "render_seconds"}

MINIMAL_SPEC = """\
scene = "bridge"
seconds = 2.0
metrics = ["support_sag_m.loaded_max", "weight_support_ratio", "foot_slip_m.median"]
[[axes]]
key = "creature.mass_scale"
values = [1.0, 2.0]
[[axes]]
key = "bridge.hinge_stiffness"
values = [0.04, 0.16]
"""

# Four runs: two random speeds drawn from seed 11, at two masses.
FOUR_FLAT = """\
scene = "flat"
seconds = 1.0
metrics = ["distance_m", "foot_slip_m.median"]
samples = 2
seed = 11
[[axes]]
key = "command.forward"
uniform = [0.03, 0.12]
[[axes]]
key = "creature.mass_scale"
values = [1.0, 1.5]
"""

EIGHT_FLAT = """\
scene = "flat"
seconds = 1.0
metrics = ["distance_m"]
[[axes]]
key = "command.forward"
values = [0.02, 0.04, 0.06, 0.08, 0.10, 0.12, 0.14, 0.15]
"""


def spec_file(folder: Path, text: str, name: str = "spec.toml") -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def sweep(
    spec: Path, out: Path, *args: str, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    command = [*SKITTER, "sweep", str(spec), "--out", str(out), "--workers", "2", *args]
    return subprocess.run(
        command, capture_output=True, text=True, env={**os.environ, **(env or {})}, timeout=600
    )


def start_sweep(spec: Path, out: Path, *args: str) -> subprocess.Popen[str]:
    """A sweep in a session of its own (its process group is its and its workers')."""
    command = [*SKITTER, "sweep", str(spec), "--out", str(out), "--workers", "2", *args]
    return subprocess.Popen(
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )


def journal(out: Path) -> list[dict[str, Any]]:
    path = out / "results.jsonl"
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.endswith("}")]


def comparable(row: dict[str, Any]) -> dict[str, Any]:
    """A row without its wall times."""
    kept = {k: v for k, v in row.items() if k not in WALL}
    kept["metrics"] = {k: v for k, v in row["metrics"].items() if k not in WALL_METRICS}
    return kept


def wait_for_rows(out: Path, process: subprocess.Popen[str], count: int) -> None:
    deadline = time.monotonic() + 300
    while len(journal(out)) < count:
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "the sweep wrote too few rows"
        time.sleep(0.05)


def pool_of(out: Path) -> list[psutil.Process]:
    """Live processes of the local pool of the sweep into `out`: its fork server and the
    workers forked from it (their command line, the server's, names its runs/)."""
    runs = str(out / "runs")
    alive = []
    for p in psutil.process_iter(["cmdline", "status"]):
        cmdline = p.info["cmdline"] or []
        if runs in cmdline and p.info["status"] != psutil.STATUS_ZOMBIE:
            alive.append(p)
    return alive


def workers_of(out: Path) -> list[psutil.Process]:
    """The pool's workers alone: the processes of pool_of whose parent is of it too."""
    pool = pool_of(out)
    pids = {p.pid for p in pool}
    workers = []
    for p in pool:
        with contextlib.suppress(psutil.NoSuchProcess):
            if p.ppid() in pids:
                workers.append(p)
    return workers


def run_files(out: Path) -> dict[str, int]:
    """Run folder -> its metrics.json's modification time (ns). Staging folders (hidden:
    `.<key>.*.partial`, left by a worker killed while writing) are not run folders."""
    found = (out / "runs").glob("*/metrics.json")
    return {p.parent.name: p.stat().st_mtime_ns for p in found if not p.parent.name.startswith(".")}


def assert_no_partials(out: Path) -> None:
    assert not list((out / "runs").glob(".*")), list((out / "runs").glob(".*"))


def assert_unique_rows(out: Path, planned: int) -> list[dict[str, Any]]:
    rows = journal(out)
    keys = [r["run"] for r in rows]
    assert len(keys) == len(set(keys)) == planned, keys
    lines = (out / "results.csv").read_text().splitlines()
    assert len(lines) == planned + 1
    return rows


def test_minimal_spec_runs_and_tabulates(tmp_path: Path) -> None:
    import skitter

    spec = spec_file(tmp_path, MINIMAL_SPEC)
    out = tmp_path / "sweep"
    done = sweep(spec, out)
    assert done.returncode == 0, done.stderr
    assert done.stderr == "", done.stderr  # no progress bar off a terminal, nothing else
    rows = assert_unique_rows(out, 4)
    assert [r["status"] for r in rows] == ["ok"] * 4
    assert [(r["overrides"]["creature.mass_scale"], r["overrides"]["bridge.hinge_stiffness"])
            for r in rows] == [(1.0, 0.04), (1.0, 0.16), (2.0, 0.04), (2.0, 0.16)]  # fmt: skip
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    for column in ("creature.mass_scale", "bridge.hinge_stiffness", "status", "wall_s",
                   "folder", "support_sag_m.loaded_max", "weight_support_ratio",
                   "foot_slip_m.median", "distance_m", "stance_fraction.L1"):  # fmt: skip
        assert column in header, column
    for r in rows:
        folder = out / r["folder"]
        metrics = json.loads((folder / "metrics.json").read_text())
        assert r["metrics"]["support_sag_m.loaded_max"] == metrics["support_sag_m"]["loaded_max"]
        assert r["metrics"]["foot_slip_m.median"] == metrics["foot_slip_m"]["median"]
        resolved = (folder / "creature.resolved.toml").read_text()
        assert f"mass_scale = {r['overrides']['creature.mass_scale']}" in resolved
        assert 0.9 < r["metrics"]["weight_support_ratio"] < 1.1
        assert r["wall_s"] > 0
    sag = {(r["overrides"]["creature.mass_scale"], r["overrides"]["bridge.hinge_stiffness"]):
           r["metrics"]["support_sag_m.loaded_max"] for r in rows}  # fmt: skip
    for stiffness in (0.04, 0.16):  # twice the spider sags the bridge more (measured: 5-7 mm)
        assert sag[2.0, stiffness] > sag[1.0, stiffness] + 0.002
    for axis in ("creature.mass_scale", "bridge.hinge_stiffness"):
        png = (out / f"plot_{axis}.png").read_bytes()
        assert png.startswith(b"\x89PNG") and len(png) > 10_000
    assert "creature.mass_scale:" in done.stdout and "4 ok" in done.stdout
    # The sweep's run is the API's run: same numbers, to the last bit.
    run = skitter.load("bridge", overrides={"creature.mass_scale": 2.0,
                                            "bridge.hinge_stiffness": 0.16})  # fmt: skip
    alone = skitter.simulate(run, seconds=2.0)
    assert (
        rows[3]["metrics"]["support_sag_m.loaded_max"]
        == alone.metrics["support_sag_m"]["loaded_max"]
    )
    assert rows[3]["metrics"]["distance_m"] == alone.metrics["distance_m"]


def test_draws_are_reproducible_from_their_seed(tmp_path: Path) -> None:
    text = """\
scene = "flat"
seconds = 1.0
samples = 5
seed = 3
[[axes]]
key = "command.forward"
uniform = [0.02, 0.1]
[[axes]]
key = "creature.friction"
choice = [0.8, 1.0, 1.2]
[[axes]]
key = "creature.mass_scale"
values = [1.0, 2.0]
"""
    first = plan_runs(load_spec(spec_file(tmp_path, text)))
    again = plan_runs(load_spec(spec_file(tmp_path, text, "again.toml")))
    other = plan_runs(
        load_spec(spec_file(tmp_path, text.replace("seed = 3", "seed = 4"), "o.toml"))
    )
    assert len(first) == 2 * 5  # grid × samples
    assert [r.key for r in first] == [r.key for r in again]
    assert [r.overrides for r in first] == [r.overrides for r in again]
    speeds = [r.overrides["command.forward"] for r in first]
    assert all(0.02 <= s <= 0.1 for s in speeds)
    assert {r.overrides["creature.friction"] for r in first} <= {0.8, 1.0, 1.2}
    assert len(set(speeds)) == 5  # one draw per sample, the same at every grid point
    for mass in (1.0, 2.0):
        at = [
            r.overrides["command.forward"]
            for r in first
            if r.overrides["creature.mass_scale"] == mass
        ]
        assert at == speeds[:5]
    assert [r.overrides["command.forward"] for r in other] != speeds
    # Seeds: each run once per seed, the seed written into its keys (here the grass's jitter).
    seeded = 'scene = "grass"\nseeds = [1, 2]\nseed_keys = ["grass.seed"]\nrepeats = 2\n'
    runs = plan_runs(load_spec(spec_file(tmp_path, seeded, "seeded.toml")))
    assert [(r.seed, r.repeat, r.overrides) for r in runs] == [
        (1, 0, {"grass.seed": 1}), (1, 1, {"grass.seed": 1}),
        (2, 0, {"grass.seed": 2}), (2, 1, {"grass.seed": 2}),
    ]  # fmt: skip
    assert len({r.key for r in runs}) == 4


@pytest.fixture(scope="module")
def four_flat(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict[str, Any]]]:
    """The four-run flat spec, swept once on the local pool: (spec, rows)."""
    folder = tmp_path_factory.mktemp("four")
    spec = spec_file(folder, FOUR_FLAT)
    done = sweep(spec, folder / "sweep")
    assert done.returncode == 0, done.stderr
    return spec, assert_unique_rows(folder / "sweep", 4)


def test_two_sweeps_of_one_spec_give_the_same_rows(
    four_flat: tuple[Path, list[dict[str, Any]]], tmp_path: Path
) -> None:
    spec, rows = four_flat
    done = sweep(spec, tmp_path / "again")
    assert done.returncode == 0, done.stderr
    again = assert_unique_rows(tmp_path / "again", 4)
    assert [comparable(r) for r in again] == [comparable(r) for r in rows]
    # Not identical by accident: the runs differ, and walked.
    distances = [r["metrics"]["distance_m"] for r in rows]
    assert len(set(distances)) >= 2 and min(distances) > 0.002, distances
    assert {r["status"] for r in rows} == {"ok"}


def test_resume_after_sigkill_redoes_nothing(tmp_path: Path) -> None:
    spec = spec_file(tmp_path, EIGHT_FLAT)
    out = tmp_path / "sweep"
    process = start_sweep(spec, out)
    wait_for_rows(out, process, 3)
    process.kill()  # the sweep alone: its workers die with it
    process.communicate()
    deadline = time.monotonic() + 10
    while pool_of(out) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert pool_of(out) == []
    # Read what was left only once the workers are gone: one may publish the run it was
    # finishing in the moment between the sweep's death and its own.
    before = {r["run"]: r for r in journal(out)}
    published = run_files(out)
    assert 3 <= len(before) < 8 and set(before) <= set(published)
    done = sweep(spec, out)
    assert done.returncode == 0, done.stderr
    rows = assert_unique_rows(out, 8)
    assert {r["status"] for r in rows} == {"ok"}
    # No finished run ran again: its folder is the one written before the kill.
    now = run_files(out)
    for key, mtime in published.items():
        assert now[key] == mtime, key
    ran = 8 - len(published)
    assert f"; {ran} run now, {len(published)} finished before" in done.stdout, done.stdout
    for r in rows:
        if r["run"] in before:
            assert comparable(r) == comparable(before[r["run"]])
    assert_no_partials(out)
    # A third time: nothing left to do.
    third = sweep(spec, out)
    assert "; 0 run now, 8 finished before" in third.stdout and run_files(out) == now


def test_sigint_stops_cleanly_and_a_rerun_resumes(tmp_path: Path) -> None:
    spec = spec_file(tmp_path, EIGHT_FLAT)
    out = tmp_path / "sweep"
    process = start_sweep(spec, out)
    wait_for_rows(out, process, 2)
    assert len(workers_of(out)) == 2 and len(pool_of(out)) == 3  # forked from one server
    os.killpg(process.pid, signal.SIGINT)  # as Ctrl-C: the whole foreground group
    _, err = process.communicate(timeout=30)
    assert process.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("skitter: interrupted"), err
    assert pool_of(out) == []
    left = [p.pid for p in psutil.process_iter() if _session(p) == process.pid]
    assert left == [], left
    assert_no_partials(out)
    before = journal(out)
    assert 2 <= len(before) < 8 and len({r["run"] for r in before}) == len(before)
    published = run_files(out)
    done = sweep(spec, out)
    assert done.returncode == 0, done.stderr
    rows = assert_unique_rows(out, 8)
    now = run_files(out)
    assert all(now[k] == t for k, t in published.items())
    assert f"{len(published)} finished before" in done.stdout
    assert {r["status"] for r in rows} == {"ok"}


def test_a_fork_server_killed_mid_sweep_is_replaced_and_its_runs_retried(
    tmp_path: Path,
) -> None:
    spec = spec_file(tmp_path, EIGHT_FLAT)
    out = tmp_path / "sweep"
    process = start_sweep(spec, out)
    wait_for_rows(out, process, 2)
    workers = workers_of(out)
    servers = [p for p in pool_of(out) if p not in workers]
    assert len(servers) == 1 and len(workers) == 2
    servers[0].kill()  # its workers die with it, their runs unfinished
    _, err = process.communicate(timeout=300)
    assert process.returncode == 0, err
    rows = assert_unique_rows(out, 8)
    assert {r["status"] for r in rows} == {"ok"}
    retried = [r for r in rows if r["attempts"] == 2]
    assert 1 <= len(retried) <= 2, [r["attempts"] for r in rows]
    for r in retried:
        assert r["error"].startswith("the worker died"), r["error"]
    assert pool_of(out) == []
    assert_no_partials(out)


def _session(p: psutil.Process) -> int | None:
    try:
        return os.getsid(p.pid)
    except OSError:
        return None


def test_faults_are_rows_and_the_other_runs_go_on(tmp_path: Path) -> None:
    spec = spec_file(tmp_path, EIGHT_FLAT)
    out = tmp_path / "sweep"
    faults = {"0": "raise", "1": "sigkill-once", "2": "segfault", "3": "hang", "4": "raise-once"}
    done = sweep(spec, out, "--run-timeout", "4", env={"SKITTER_SWEEP_FAULTS": json.dumps(faults)})
    assert done.returncode == 1, done.stderr  # some runs crashed or timed out
    rows = assert_unique_rows(out, 8)
    by_index = {r["index"]: r for r in rows}
    raised = by_index[0]
    assert raised["status"] == "crashed" and raised["attempts"] == 2
    assert raised["error"].count("RuntimeError: injected fault") == 2
    assert raised["folder"] == "" and not (out / "runs" / raised["run"]).exists()
    killed = by_index[1]  # died once, then ran
    assert killed["status"] == "ok" and killed["attempts"] == 2
    assert "SIGKILL" in killed["error"] and (out / killed["folder"] / "metrics.json").is_file()
    segfault = by_index[2]
    assert segfault["status"] == "crashed" and segfault["attempts"] == 2
    assert segfault["error"].count("SIGSEGV") == 2
    hung = by_index[3]
    assert hung["status"] == "timeout" and hung["attempts"] == 1 and hung["wall_s"] >= 4
    assert "--run-timeout 4" in hung["error"]
    assert by_index[4]["status"] == "ok" and by_index[4]["attempts"] == 2
    for i in (5, 6, 7):
        assert by_index[i]["status"] == "ok" and by_index[i]["attempts"] == 1
        assert by_index[i]["error"] == ""
    assert "Segmentation fault" in (out / "workers.log").read_text()
    assert_no_partials(out)
    assert pool_of(out) == []
    assert "2 crashed" in done.stdout and "1 timeout" in done.stdout


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start_head(temp: Path, port: int) -> tuple[subprocess.Popen[bytes], str]:
    """`ray start --head` in `temp` on `port`, blocking, in a session of its own: the
    process and, once its raylet writes its log, "" (else why it did not start)."""
    ray = Path(sys.executable).with_name("ray")
    log = temp.with_name(temp.name + ".log")
    with log.open("wb") as out:
        head = subprocess.Popen(
            [
                str(ray),
                "start",
                "--head",
                f"--port={port}",
                "--num-cpus=2",
                "--include-dashboard=false",
                f"--temp-dir={temp}",
                "--object-store-memory=100000000",
                "--block",
            ],
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    deadline = time.monotonic() + 120
    while not list(temp.glob("session_*/logs/raylet.out")):
        if head.poll() is not None:
            said = log.read_text(errors="replace").strip().splitlines()
            return head, f"ray start exited {head.returncode}: {said[-1] if said else ''}"
        if time.monotonic() > deadline:
            return head, "the Ray head did not start in 120 s"
        time.sleep(0.5)
    return head, ""


def _stop_head(head: subprocess.Popen[bytes], temp: Path) -> None:
    """The head stopped, and every process of its session (by id), and its folder gone."""
    head.terminate()
    try:
        head.wait(30)
    except subprocess.TimeoutExpired:
        head.kill()
    for p in psutil.process_iter():
        if _session(p) == head.pid:
            with contextlib.suppress(psutil.Error):
                p.kill()
    shutil.rmtree(temp, ignore_errors=True)
    temp.with_name(temp.name + ".log").unlink(missing_ok=True)


@pytest.fixture
def ray_head() -> Iterator[str]:
    """A local Ray head of 2 CPUs on a free port, started here, in a session of its own;
    stopped (the processes of that session, by id) at the end. Its folder is short: Ray's
    sockets live in it, and a socket's path has at most 107 bytes. A start that fails is
    tried again, twice, on another port: on a loaded host `ray start` can give up waiting
    for its own servers (a CI run on this 2-core machine saw it exit 1 once)."""
    failures = []
    for _ in range(3):
        temp = Path(tempfile.mkdtemp(prefix="skray-", dir="/tmp"))
        port = _free_port()
        head, failed = _start_head(temp, port)
        if not failed:
            break
        failures.append(failed)
        _stop_head(head, temp)
    else:
        pytest.fail("the Ray head did not start: " + "; ".join(failures))
    try:
        yield f"127.0.0.1:{port}"
    finally:
        _stop_head(head, temp)


def test_ray_gives_the_rows_of_the_process_pool(
    four_flat: tuple[Path, list[dict[str, Any]]], ray_head: str, tmp_path: Path
) -> None:
    spec, rows = four_flat
    out = tmp_path / "ray"
    done = sweep(spec, out, "--ray", ray_head)
    assert done.returncode == 0, done.stderr
    on_ray = assert_unique_rows(out, 4)
    assert [comparable(r) for r in on_ray] == [comparable(r) for r in rows]
    for r in on_ray:  # the folders came back from the cluster whole
        folder = out / r["folder"]
        assert {"metrics.json", "trajectory.npz", "scene.resolved.toml", ".skitter-run"} <= {
            p.name for p in folder.iterdir()
        }


def _ray_processes(since: float) -> list[psutil.Process]:
    """Ray's own processes (its raylet, GCS server, workers) started after `since`."""
    found = []
    for p in psutil.process_iter(["name", "cmdline", "create_time"]):
        with contextlib.suppress(psutil.Error):
            text = " ".join([p.info["name"] or "", *(p.info["cmdline"] or [])]).lower()
            if p.info["create_time"] >= since and ("raylet" in text or "gcs_server" in text):
                found.append(p)
    return found


def test_a_local_ray_started_for_the_sweep_gives_the_pools_rows_and_goes(
    four_flat: tuple[Path, list[dict[str, Any]]], tmp_path: Path
) -> None:
    """`--ray` with no address: the sweep starts a Ray of its own, gets the process pool's
    rows, and stops that Ray when it ends: none of Ray's processes outlive it."""
    spec, rows = four_flat
    out = tmp_path / "local_ray"
    since = time.time() - 1.0
    done = sweep(spec, out, "--ray")
    assert done.returncode == 0, done.stderr
    on_ray = assert_unique_rows(out, 4)
    assert [comparable(r) for r in on_ray] == [comparable(r) for r in rows]
    deadline = time.monotonic() + 30.0
    while _ray_processes(since) and time.monotonic() < deadline:
        time.sleep(0.5)
    assert not _ray_processes(since), [p.info["cmdline"] for p in _ray_processes(since)]


MASS_AXIS = 'scene = "flat"\n[[axes]]\nkey = "creature.mass_scale"\n'
RANDOM_MASS_AXIS = 'scene = "flat"\nsamples = 3\n[[axes]]\nkey = "creature.mass_scale"\n'


@pytest.mark.parametrize(
    ("text", "field", "needle"),
    [
        ('scene = "flat"\nscens = 1\n', "scens", "unknown key"),
        ("seconds = 1.0\n", "scene", "missing"),
        (MASS_AXIS + "values = [1.0]\nuniform = [0, 1]\n", "axes[0]", "exactly one of"),
        (RANDOM_MASS_AXIS + "uniform = [2.0, 1.0]\n", "axes[0].uniform", "low must be below high"),
        (RANDOM_MASS_AXIS + "values = [1.0, 2.0]\n", "samples", "no axis is drawn at random"),
        (MASS_AXIS + "values = [1.0, 500.0]\n", "runs[1]", "creature.mass_scale = 500.0"),
        ('scene = "flat"\n[[axes]]\nkey = "bridge.nope"\nvalues = [1, 2]\n', "runs[0]", "nope"),
        ('scene = "flat"\nseeds = [1, 2]\n', "seeds", "seed_keys"),
        ('scene = "flat"\n[[axes]\n', "", "malformed TOML"),
    ],
)  # fmt: skip
def test_a_bad_spec_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, field: str, needle: str
) -> None:
    spec = spec_file(tmp_path, text)
    out = tmp_path / "sweep"
    code = main(["sweep", str(spec), "--out", str(out)])
    err = capsys.readouterr().err.splitlines()
    assert code == 2, err
    assert len(err) == 1, err
    where = f"{spec}: {field}: " if field else f"{spec}: "
    assert err[0].startswith(f"skitter: error: {where}"), err[0]
    assert needle in err[0], err[0]
    assert not out.exists()  # nothing written


def test_a_folder_of_other_files_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    spec = spec_file(tmp_path, MINIMAL_SPEC)
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep me")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "mine")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "--out" in err[0] and "not a sweep folder" in err[0], err
    assert [p.name for p in (tmp_path / "mine").iterdir()] == ["notes.txt"]
    assert main(["sweep", str(spec), "--out", str(tmp_path / "s"), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err


def test_an_unreachable_ray_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = spec_file(tmp_path, MINIMAL_SPEC)
    port = _free_port()  # closed again: nothing listens there
    out = tmp_path / "sweep"
    assert main(["sweep", str(spec), "--out", str(out), "--ray", f"127.0.0.1:{port}"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [
        f"skitter: error: command line: --ray: no Ray cluster answers at 127.0.0.1:{port}: "
        "Connection refused"
    ]
    assert not out.exists()


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_progress_bar_counts_by_status_on_a_terminal_only() -> None:
    screen = _Terminal()
    bar = SweepProgress(total=10, skipped=2, stream=screen)
    bar.start -= 6.0  # six seconds in, four runs done by this sweep
    bar.update(Counter({"ok": 4, "crashed": 1, "timeout": 1}), running=2, final=True)
    line = screen.getvalue()
    assert line.startswith("\rsweep [") and line.endswith("\n")
    assert "6/10 crashed 1 ok 4 timeout 1 | 2 running | ETA 0m06s" in line  # 1.5 s a run
    quiet = io.StringIO()  # not a terminal: nothing
    SweepProgress(total=10, skipped=0, stream=quiet).update(Counter({"ok": 1}), 1, final=True)
    assert quiet.getvalue() == ""


@contextlib.contextmanager
def _hung_worker(tmp_path: Path) -> Iterator[tuple[Any, int]]:
    """A one-worker local pool whose worker runs a job that hangs, started; and the
    worker's pid. The pool is closed after."""
    import skitter.sweep.local_pool as local_pool

    runs = tmp_path / "runs"
    runs.mkdir()
    pool = local_pool.LocalPool(runs, 1)
    pool.start()
    try:
        job = {"index": 0, "key": "k", "scene": "flat", "creature": None, "overrides": {},
               "seconds": 1.0, "attempt": 1, "fault": "hang"}  # fmt: skip
        pool.submit(job)
        deadline = time.monotonic() + 120
        while not pool.started():
            assert time.monotonic() < deadline, "the job never started"
            pool.wait(0.1)
        worker = pool.workers[0]
        assert pool.server is not None and pool.server.until(lambda: worker.pid is not None)
        assert worker.pid is not None
        yield pool, worker.pid
    finally:
        pool.close()


def test_the_pool_kills_a_worker_deaf_to_sigterm_after_its_grace(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import skitter.sweep.local_pool as local_pool

    monkeypatch.setattr(local_pool, "STOP_GRACE_S", 1.0)
    with _hung_worker(tmp_path) as (_, pid):
        os.kill(pid, signal.SIGSTOP)  # deaf to SIGTERM, as a worker stuck in C
        start = time.monotonic()
    assert 0.9 <= time.monotonic() - start < 10.0
    time.sleep(0.2)
    with pytest.raises(ProcessLookupError):
        os.kill(pid, 0)


def test_a_worker_dead_while_the_pool_was_busy_is_reported_not_waited_on(
    tmp_path: Path,
) -> None:
    """A worker that dies while the pool is not looking (a busy sweep on a loaded machine):
    its stdout's end and the server's word of its exit both wait for the next `wait`, in
    that order. Reading its exit code takes the server's message; the selector's word that
    the server has spoken must then not block the pool. (It hung CI: the sweep stuck in a
    socket read for good, and so its hung job never timed out.)"""
    with _hung_worker(tmp_path) as (pool, pid):
        os.kill(pid, signal.SIGKILL)
        time.sleep(1.0)  # the pool does not look; the server tells of the death meanwhile
        finished = _wait_or_fail(pool)
    assert [f.key for f in finished] == ["k"]
    assert finished[0].outcome["status"] == "crashed"
    assert "SIGKILL" in finished[0].outcome["error"]


def _wait_or_fail(pool: Any) -> list[Any]:
    """`pool.wait` once, failing the test rather than hanging it if it blocks."""
    import threading

    got: list[Any] = []
    thread = threading.Thread(target=lambda: got.extend(pool.wait(1.0)), daemon=True)
    thread.start()
    thread.join(20)
    assert not thread.is_alive(), "the pool blocked in wait()"
    return got
