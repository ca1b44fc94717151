"""Trust: the status tells the truth, nothing earlier is lost, bad input is one line.

Every example of the trust issue has its regression test here; the fuzz test covers the
classes they stand for.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from skitter.cli import main
from skitter.config.load import load_run
from skitter.outputs import RUN_MARKER, write_metrics
from skitter.recorder import Recorder
from skitter.simulation import Simulation

ASSETS = Path(__file__).resolve().parents[1] / "src" / "skitter" / "assets"


def cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, list[str], list[str]]:
    code = main(list(args))
    captured = capsys.readouterr()
    return code, captured.out.splitlines(), captured.err.splitlines()


def assert_one_line(err: list[str], code: int, *needles: str) -> None:
    assert code == 2, err
    assert len(err) == 1, err
    assert err[0].startswith("skitter: error: "), err
    for needle in needles:
        assert needle in err[0], err[0]


def _scene_with(tmp_path: Path, name: str, edit) -> Path:
    text = (ASSETS / "scenes" / f"{name}.toml").read_bytes()
    path = tmp_path / f"{name}_edited.toml"
    path.write_bytes(edit(text))
    return path


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        # class 2: names that would become paths outside out/
        (["run", "flat", "--set", 'name=""'], ["name", "a name must be"]),
        (["run", "flat", "--set", 'name="../x"'], ["name", "'../x'"]),
        (["run", "flat", "--set", 'name="/tmp/abs"'], ["name", "'/tmp/abs'"]),
        # class 3: what used to be tracebacks
        (["run", "flat", "--set", 'creature.body.1.name="cephalothorax"'], ["body[1].name"]),
        (
            ["run", "flat", "--set", 'terrain=[{name="ground", pos=[1, 1, 0], size=[1, 1, 1]}]'],
            ["terrain[0].name", "'ground'"],
        ),
        (["run", "flat", "--set", 'terrain=[{name="a\\"b", pos=[1, 1, 0], size=[1, 1, 1]}]'], []),
        (["run", "flat", "--set", 'creature.name="x\\"y"'], ["spider", "name"]),
        (["run", "flat", "--seconds", "inf"], ["--seconds", "3600"]),
        (["run", "flat", "--seconds", "1e7"], ["--seconds"]),
        (["run", "flat", "--set", "sim.settle_seconds=1e9"], ["sim.settle_seconds", "at most"]),
        # class 4: one line, and the real reason
        (["run", "flat", "--set", "creature.gait.stride_length=1e300"], ["gait.stride_length"]),
        (["run", "bridge", "--set", "bridge.board_size=[1e3, 1e3, 1e3]"], ["bridge.board_size"]),
        (["run", "flat", "--set", "sim.gravity=[0, 0, 0]"], ["sim.gravity", "gravity"]),
        # class 5: accepted when it should have been refused
        (["run", "flat", "--set", "creature.gait.phase_offsets.L1=1e300"], ["phase_offsets.L1"]),
        (["run", "flat", "--set", "start.direction=[0, 0, 1]"], ["start.direction", "parallel"]),
        (["run", "flat", "--set", "sim.physics_hz=1e9"], ["sim.physics_hz", "at most"]),
        (["run", "bridge", "--set", "bridge.boards=100000"], ["bridge.boards", "at most"]),
        (["run", "grass", "--set", "grass.count=[3000, 3000]"], ["grass.count"]),
        (["run", "grass", "--set", "grass.count=[60, 60]"], ["grass.count", "blades"]),
        (["run", "flat", "--creature", ""], ["creature", "empty"]),
        (["run", "", "--no-video"], ["scene", "empty"]),
        (["run", "flat", "--set", "creature.joint_pid.ki=[1e300, 1e300, 1e300, 1e300]"], ["ki"]),
        (["run", "flat", "--set", "sim.physics_hz=20000", "--seconds", "3600"], ["physics steps"]),
    ],
)
def test_bad_input_is_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, args: list[str], needles: list[str]
) -> None:
    code, _, err = cli(capsys, *args, "--no-video", "--out", str(tmp_path / "o"))
    assert_one_line(err, code, *needles)
    assert not (tmp_path / "o").exists()


def test_a_latin1_byte_is_named(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    scene = _scene_with(tmp_path, "flat", lambda t: t.replace(b"# ", b"# caf\xe9 ", 1))
    code, _, err = cli(capsys, "run", str(scene), "--out", str(tmp_path / "o"))
    assert_one_line(err, code, str(scene), "UTF-8", "0xe9", "line 1")


def test_numeric_warnings_are_not_printed(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """An overflow while checking the stride is held back; only the error line shows."""
    code, _, err = cli(
        capsys,
        "run",
        "flat",
        "--set",
        "creature.gait.stride_length=9.9",
        "--set",
        "creature.posture.body_height=9.9",
        "--out",
        str(tmp_path / "o"),
    )
    assert_one_line(err, code)


def test_a_root_off_the_footprint_is_named(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """A creature whose root part sits far in front of its legs (a head listed first) is told
    what skitter requires, not that some stride is out of reach."""
    text = (ASSETS / "creatures" / "spider.toml").read_text()
    shifted = text.replace("attach = [0.020,", "attach = [-0.180,")
    shifted = shifted.replace("attach = [0.007,", "attach = [-0.193,")
    shifted = shifted.replace("attach = [-0.007,", "attach = [-0.207,")
    shifted = shifted.replace("attach = [-0.020,", "attach = [-0.220,")
    path = tmp_path / "headfirst.toml"
    path.write_text(shifted)
    code, _, err = cli(capsys, "run", "flat", "--creature", str(path), "--out", str(tmp_path / "o"))
    assert_one_line(err, code, "body[0]", "footprint", "centre of the feet")


# -- outputs: nothing earlier is lost --------------------------------------------------------


def _quick_run(capsys, out: Path, *extra: str) -> tuple[int, list[str], list[str]]:
    return cli(capsys, "run", "flat", "--seconds", "0.3", "--no-video", "--out", str(out), *extra)


def test_out_may_not_be_a_file_or_under_one(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    notes = tmp_path / "notes.txt"
    notes.write_text("mine\n")
    code, _, err = _quick_run(capsys, notes)
    assert_one_line(err, code, "--out", "is a file")
    code, _, err = _quick_run(capsys, notes / "sub")
    assert_one_line(err, code, "--out", "is a file")
    assert notes.read_text() == "mine\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]


def test_out_replaces_only_empty_or_run_folders(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    keep = tmp_path / "keep"
    keep.mkdir()
    (keep / "thesis.tex").write_text("years of work\n")
    code, _, err = _quick_run(capsys, keep)
    assert_one_line(err, code, "--out", "not a skitter run folder")
    assert (keep / "thesis.tex").read_text() == "years of work\n"

    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = _quick_run(capsys, empty)
    assert code == 0, err
    assert (empty / RUN_MARKER).is_file() and (empty / "metrics.json").is_file()
    first = json.loads((empty / "metrics.json").read_text())
    code, _, err = _quick_run(capsys, empty, "--set", "creature.mass_scale=2")
    assert code == 0, err  # an earlier run folder is replaced whole
    second = json.loads((empty / "metrics.json").read_text())
    assert second["creature_mass_kg"] == pytest.approx(2 * first["creature_mass_kg"], rel=1e-9)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "keep"]


def test_default_out_and_nothing_else_is_written(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With no --out the run goes to out/<scene name>; no other file appears (MuJoCo's
    warning log included), even when the engine warns."""
    monkeypatch.chdir(tmp_path)
    code = main(["run", "flat", "--seconds", "0.2", "--no-video"])
    assert code == 0
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == [
        "out",
        "out/flat",
        f"out/flat/{RUN_MARKER}",
        "out/flat/creature.resolved.toml",
        "out/flat/metrics.json",
        "out/flat/scene.resolved.toml",
        "out/flat/trajectory.npz",
    ]


@pytest.mark.parametrize(
    ("signum", "code", "line", "blocked_in_parent"),
    [
        (signal.SIGTERM, 143, "skitter: terminated; earlier outputs are untouched", False),
        (signal.SIGTERM, 143, "skitter: terminated; earlier outputs are untouched", True),
        (signal.SIGINT, 130, "skitter: interrupted; earlier outputs are untouched", False),
    ],
    ids=["sigterm", "sigterm-blocked-by-parent", "sigint"],
)
def test_a_signal_mid_run_keeps_the_earlier_run(
    tmp_path: Path, signum: int, code: int, line: str, blocked_in_parent: bool
) -> None:
    """A signal mid-run: its exit code, one line, the earlier run intact, no hidden leftovers;
    also when the parent started skitter with the signal blocked (masks are inherited)."""
    out = tmp_path / "run"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    first = [sys.executable, "-m", "skitter", "run", "flat", "--no-video", "--out", str(out)]
    done = subprocess.run([*first, "--seconds", "0.3"], capture_output=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    before = (out / "metrics.json").read_bytes()
    mask = signal.pthread_sigmask(signal.SIG_BLOCK, [signum] if blocked_in_parent else [])
    try:
        proc = subprocess.Popen(
            [*first, "--seconds", "600"], stderr=subprocess.PIPE, text=True, env=env
        )
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    deadline = time.monotonic() + 120
    while not any(p.name.endswith(".partial") for p in tmp_path.iterdir()):
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.1)
    time.sleep(0.5)
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        pytest.fail(f"still running 60 s after signal {signum}; stderr: {err[-2000:]}")
    assert proc.returncode == code, err
    assert err.strip().splitlines() == [line]
    assert (out / "metrics.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_a_signal_swallowed_by_a_finaliser_still_ends_the_run(tmp_path: Path) -> None:
    """An exception raised while Python runs a finaliser is swallowed, so the handler's record
    is checked again before every control tick: the run ends there, its stage removed."""
    from skitter.cli import _Signals, _Terminated, run_scene

    signals = _Signals()
    signals.check()  # nothing received: no raise
    ticks = []

    def watch() -> None:
        ticks.append(1)
        if len(ticks) == 5:
            signals.received = signal.SIGTERM  # as if the handler's raise had been swallowed
        signals.check()

    with pytest.raises(_Terminated):
        run_scene("flat", seconds=2.0, out=tmp_path / "run", video=False, watch=watch)
    assert len(ticks) == 5
    assert list(tmp_path.iterdir()) == []


# -- truthful status ----------------------------------------------------------------------


def test_any_engine_instability_warning_is_diverged(capfd: pytest.CaptureFixture[str]) -> None:
    """A huge control value (MuJoCo's BADCTRL, which used to pass as ok) ends the run
    'diverged', naming it; the engine prints nothing."""
    sim = Simulation(load_run("flat", overrides={"sim.settle_seconds": 0.0}))
    _, tick, _ = sim.control_tick()
    sim.backend.set_joint_targets(np.full((sim.chains.n_legs, sim.chains.n_joints), 1e300))
    status, reason = sim.physics_steps(tick)
    assert status == "diverged"
    assert "CTRL" in reason and "(L1_j" in reason
    assert capfd.readouterr().err == ""
    assert not Path("MUJOCO_LOG.TXT").exists()


def test_metrics_are_valid_json_with_null_reasons(tmp_path: Path) -> None:
    write_metrics(tmp_path, {"status": "diverged", "foot_slip_m": {"median": float("nan")}})

    def refuse(token: str) -> None:
        raise AssertionError(f"bare {token} in metrics.json")

    metrics = json.loads((tmp_path / "metrics.json").read_text(), parse_constant=refuse)
    assert metrics["foot_slip_m"]["median"] is None
    assert "foot_slip_m.median" in metrics["null_reasons"]


def test_the_recorder_grows_past_its_first_chunk() -> None:
    """Long runs are recorded by growing; what was recorded before a growth is kept."""
    from types import SimpleNamespace

    rec = Recorder(ticks=10**7, legs=2, supports=1)
    assert rec.capacity < 10_000  # nothing preallocated for the whole run
    for i in range(3000):
        state = SimpleNamespace(
            time=0.01 * i,
            root_pos=np.full(3, i),
            root_quat=np.array([1.0, 0, 0, 0]),
            foot_pos=np.zeros((2, 3)),
            support_pos=np.zeros((1, 3)),
        )
        tick = SimpleNamespace(
            kin_root_pos=np.zeros(3),
            kin_feet=np.zeros((2, 3)),
            planted=np.array([True, False]),
            surface=np.array([0, -1]),
            anchors=np.zeros((2, 3)),
            root_force=np.zeros(3),
            grip_torque=np.zeros(3),
            command=np.zeros(3),
            kin_root_rot=np.eye(3),
        )
        rec.add(state, tick, np.full(3, float(i)), True)
    arrays = rec.arrays(np.zeros(3), 1.0, np.array([0, 0, -9.81]), 0.01)
    assert len(arrays["t"]) == 3000
    assert np.array_equal(arrays["body_pos"][:, 0], np.arange(3000))
    assert np.allclose(arrays["t"], 0.01 * np.arange(3000))


def test_a_run_too_large_for_memory_is_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr("skitter.simulation.available_memory", lambda: 64 * 2**20)
    code, _, err = cli(capsys, "run", "flat", "--seconds", "3000", "--out", str(tmp_path / "o"))
    assert_one_line(err, code, "--seconds", "GiB")


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_inside_a_compiled_kernel_is_still_that_signal(
    signum: int, code: int, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A signal whose handler runs inside a callback from C (a compiled kernel boxing its
    result) surfaces as a SystemError, not as the handler's exception: the run still ends
    as that signal, in one line, its stage removed, not as an internal error."""
    from skitter.cli import main
    from skitter.control import controller

    real = controller.Tick  # made every tick

    def caught_in_c(*args: object) -> object:
        try:
            signal.raise_signal(signum)  # the handler raises here, as it would in C
        except BaseException as exc:
            raise SystemError("<kernel> returned a result with an exception set") from exc
        return real(*args)  # type: ignore[arg-type]

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(controller, "Tick", caught_in_c)
        out = tmp_path / "run"
        assert main(["run", "flat", "--seconds", "1", "--no-video", "--out", str(out)]) == code
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].endswith("earlier outputs are untouched"), err
    assert list(tmp_path.iterdir()) == []
