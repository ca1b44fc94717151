"""results.jsonl as the sweep's journal: one JSON line a finished run, appended with one
write and fsync'd, so that a sweep killed at any moment loses at most the line being
written, and a rerun knows every run that finished. A torn last line is dropped when it is
read; a key that appears twice keeps its last row."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from skitter.outputs import write_atomic

__all__ = ["Journal"]


class Journal:
    def __init__(self, path: Path) -> None:
        self.path = path

    def read(self) -> dict[str, dict[str, Any]]:
        """Key -> row of every run recorded; rewrites the file whole if a line was torn."""
        if not self.path.exists():
            return {}
        rows: dict[str, dict[str, Any]] = {}
        torn = False
        text = self.path.read_bytes().decode("utf-8", errors="replace")
        for line in text.splitlines(keepends=True):
            try:
                row = json.loads(line)
                if not line.endswith("\n") or not isinstance(row, dict) or "run" not in row:
                    raise ValueError
            except ValueError:
                torn = True
                continue
            rows[row["run"]] = row
        if torn:
            self.rewrite(list(rows.values()))
        return rows

    def append(self, row: dict[str, Any]) -> None:
        """Add `row` in one write, on disk before this returns."""
        line = (json.dumps(row, allow_nan=False) + "\n").encode("utf-8")
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            os.write(fd, line)
            os.fsync(fd)
        finally:
            os.close(fd)

    def rewrite(self, rows: list[dict[str, Any]]) -> None:
        """Replace the file with `rows`, atomically."""
        text = "".join(json.dumps(r, allow_nan=False) + "\n" for r in rows)
        write_atomic(self.path, text.encode("utf-8"))
