"""The Python API: the README's example runs as written, `load` refuses bad input with the
command's error, `simulate` writes nothing without `out` and the folder `skitter run`
writes with it, and `import skitter` loads neither the engine nor numpy."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import skitter
from skitter.cli import run_scene

README = Path(__file__).resolve().parents[1] / "README.md"


def readme_example() -> str:
    """The first python block of the README's "Python API" section."""
    text = README.read_text(encoding="utf-8")
    section = text.split("\n## Python API\n", 1)[1].split("\n## ", 1)[0]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match is not None, "no python example in the README's Python API section"
    return match.group(1)


def test_the_readme_example_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    code = readme_example()
    assert len([line for line in code.splitlines() if line.strip()]) <= 10
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    exec(compile(code, "README.md", "exec"), namespace)
    printed = capsys.readouterr().out.splitlines()
    result = namespace["result"]
    assert isinstance(result, skitter.Result) and result.out is None
    assert result.status == "ok"
    assert result.arrays["t"].shape == (100,)  # 1 s at the scene's 100 Hz
    assert result.metrics["sim_seconds"] == pytest.approx(1.0, abs=0.011)
    assert result.metrics["distance_m"] > 0.005  # it walked its last half second (8 mm)
    assert printed[0].startswith(f"ok {result.metrics['distance_m']}")
    folder = tmp_path / "out" / "flat-api"
    on_disk = json.loads((folder / "metrics.json").read_text())
    assert on_disk["distance_m"] == result.metrics["distance_m"]
    assert "mass_scale = 1.5" in (folder / "creature.resolved.toml").read_text()
    assert printed[1].startswith("spider") and "mass_scale" in printed[1], printed


def test_load_refuses_bad_input_as_the_command_does(tmp_path: Path) -> None:
    with pytest.raises(skitter.ConfigError) as caught:
        skitter.load("bridge", overrides={"bridge.hinge_stiffnes": 0.1})
    assert caught.value.field == "bridge.hinge_stiffnes"
    assert "unknown key" in caught.value.reason
    with pytest.raises(skitter.ConfigError, match="no packaged scene"):
        skitter.load("no_such_scene")
    run = skitter.load("flat")
    with pytest.raises(skitter.ConfigError, match="give `out`"):
        skitter.simulate(run, 0.5, video=True)
    with pytest.raises(skitter.ConfigError) as caught:
        skitter.simulate(run, -1.0)
    assert (caught.value.source, caught.value.field) == ("simulate", "seconds")


def test_simulate_is_the_run_command(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    run = skitter.load("bridge", overrides={"creature.mass_scale": 1.5})
    alone = skitter.simulate(run, seconds=1.0)
    assert list(tmp_path.iterdir()) == []  # nothing written without `out`
    metrics = run_scene("bridge", seconds=1.0, out=tmp_path / "cli", video=False,
                        overrides={"creature.mass_scale": 1.5})  # fmt: skip
    skip = {"wall_seconds", "realtime_factor", "render_seconds"}
    assert {k: v for k, v in alone.metrics.items() if k not in skip} == {
        k: v for k, v in metrics.items() if k not in skip
    }
    with np.load(tmp_path / "cli" / "trajectory.npz") as saved:
        assert np.array_equal(saved["body_pos"], alone.arrays["body_pos"])
    assert run.seconds == 9.0 and run.creature.mass_scale == 1.5


def test_import_skitter_loads_nothing_heavy() -> None:
    probe = (
        "import sys, skitter; heavy = [m for m in ('mujoco', 'numpy', 'skitter.api') "
        "if m in sys.modules]; print(heavy); skitter.load; print('skitter.api' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["[]", "True"]
