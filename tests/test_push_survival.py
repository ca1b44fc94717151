"""Push survival (`scripts/push_survival.py`, through `skitter sweep`): 100 seeded random
horizontal pushes of one impulse, stated in multiples of the spider's momentum at walking
speed, on the spider walking the bridge's boards; at least 95 end ok. Every run's push is
the impulse stated, horizontal, at a time inside the window, and the headings cover the
circle. (README "Robustness" tables the rate against impulse, `make soak` measures it.)"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from repo_scripts import load_script

MULTIPLE = 1.0  # the impulse, × m·v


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
