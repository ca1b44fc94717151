"""The sweep's progress bar on stderr (on a terminal only): runs done of all, counts by
status, runs running, and the time left at the pace so far."""

from __future__ import annotations

import sys
import time
from collections import Counter
from typing import TextIO

__all__ = ["SweepProgress", "format_eta"]


def format_eta(seconds: float) -> str:
    seconds = max(0, round(seconds))
    hours, rest = divmod(seconds, 3600)
    minutes, secs = divmod(rest, 60)
    return f"{hours}h{minutes:02d}m" if hours else f"{minutes}m{secs:02d}s"


class SweepProgress:
    def __init__(self, total: int, skipped: int, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = self.stream.isatty()
        self.total = total
        self.skipped = skipped  # finished by an earlier sweep: not part of the pace
        self.counts: Counter[str] = Counter()
        self.start = time.monotonic()
        self.last = 0.0

    def update(self, counts: Counter[str], running: int, final: bool = False) -> None:
        now = time.monotonic()
        if not self.enabled or (now - self.last < 0.5 and not final):
            return
        self.last = now
        done = sum(counts.values())
        fresh = done - self.skipped
        left = self.total - done
        eta = f"ETA {format_eta((now - self.start) / fresh * left)}" if fresh > 0 else "ETA ?"
        filled = int(24 * done / self.total) if self.total else 24
        bar = "#" * filled + "-" * (24 - filled)
        by_status = " ".join(f"{s} {n}" for s, n in sorted(counts.items()))
        line = f"\rsweep [{bar}] {done}/{self.total} {by_status} | {running} running | {eta}"
        self.stream.write(line.ljust(100)[:160])
        if final:
            self.stream.write("\n")
        self.stream.flush()
