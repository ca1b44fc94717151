"""Push survival (`scripts/push_survival.py`, through `skitter sweep`): 100 seeded random
horizontal pushes of one impulse, stated in multiples of the spider's momentum at walking
speed, on the spider walking the bridge's boards; at least 95 end ok. Every run's push is
the impulse stated, horizontal, at a time inside the window, and the headings cover the
circle; and the pushes bite: the body's largest distance from the kinematic body, averaged
over the runs, is over 1.5 times the unpushed walk's. (README "Robustness" tables the rate
against impulse; `make soak` measures it.)"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from repo_scripts import load_script
from skitter.config.load import load_run, parse_overrides
from skitter.metrics import compute_metrics
from skitter.simulation import Simulation

MULTIPLE = 8.0  # the impulse, × m·v: 1.6 m/s to the whole spider


def test_the_spider_survives_95_of_100_random_pushes(tmp_path: Path) -> None:
    survival = load_script("push_survival")
    mass, speed, momentum = survival.walking_momentum()
    assert abs(mass - 0.298) < 1e-9 and abs(speed - 0.2) < 1e-9  # the spider's nominal speed
    impulse = MULTIPLE * momentum
    rows = survival.run_sweep(survival.sweep_spec(impulse, 100), tmp_path, workers=2)
    assert len(rows) == 100
    ok = sum(row["status"] == "ok" for row in rows)
    assert ok >= 95, [row["reason"] for row in rows if row["status"] != "ok"]
    headings = []
    for row in rows:
        metrics = json.loads((tmp_path / "sweep" / row["folder"] / "metrics.json").read_text())
        (event,) = metrics["events"]
        push = np.array(event["impulse"])
        assert abs(np.linalg.norm(push) - impulse) < 1e-12 and push[2] == 0.0
        assert survival.WINDOW[0] - 0.01 <= event["t"] <= survival.WINDOW[1] + 0.01
        headings.append(math.floor(event["heading_deg"] / 90.0))
    assert all(headings.count(q) >= 10 for q in range(4)), headings
    start = survival.START.replace(" ", "")
    calm = Simulation(load_run(survival.SCENE, overrides=parse_overrides([start])))
    result = calm.execute(survival.SECONDS)
    unpushed = compute_metrics(result.arrays, result.info)["kin_dyn_divergence_m"]["max"]
    pushed = np.mean([row["metrics"]["kin_dyn_divergence_m.max"] for row in rows])
    assert pushed > 1.5 * unpushed, (pushed, unpushed)
