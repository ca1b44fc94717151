"""A minute of the soak (`scripts/soak.py`; `make soak` runs ten): the spider walks `flat`
on a schedule that turns in place and reverses; it does not fall, its body height in the
last 15 s is within 5 mm of the first 15 s, its peak memory grows by under 10% after the
first 15 s, and it stays near its start (every leg of the schedule is walked back)."""

from __future__ import annotations

from repo_scripts import load_script


def test_a_minute_of_turning_and_reversing_does_not_drift() -> None:
    soak = load_script("soak")
    table = soak.schedule(60.0, 0.5)
    assert {s["forward"] for s in table} == {0.1, 0.0, -0.1}
    assert {s["yaw_rate"] for s in table} == {0.5, 0.0, -0.5}
    figures = soak.soak(60.0, window=15.0)
    assert soak.failures(figures) == [], figures
    assert figures["seconds"] > 59.99
    assert 0.04 < figures["height_first_m"] < 0.08  # it stands at its body height
    assert figures["end_offset_m"] < 0.5
