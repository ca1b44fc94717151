"""report.html: one self-contained page (no network) with the 3D player, the metrics
table and the plots. three.js is inlined from the bundle `make setup` builds."""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any

from skitter.errors import ConfigError

__all__ = ["BUNDLE", "render_page"]

# Built by `make setup` from viewer.js and the pinned npm `three` (package-lock.json).
BUNDLE = Path(__file__).resolve().parents[3] / "build" / "viewer.bundle.js"

# Nothing may be fetched: the page works from disk, offline.
_POLICY = (
    "default-src 'none'; img-src data:; style-src 'unsafe-inline'; "
    "script-src 'unsafe-inline'; connect-src data:"
)
_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1000px; color: #222; }
#view { width: 100%; height: 480px; display: block; border: 1px solid #aab; }
.bar { display: flex; gap: 0.8em; align-items: center; margin: 0.4em 0 1.2em; }
.bar input { flex: 1; }
table { border-collapse: collapse; margin-bottom: 1.5em; }
td, th { border-bottom: 1px solid #ddd; padding: 0.2em 0.8em; text-align: left; }
td.v { font-family: ui-monospace, monospace; }
img { max-width: 100%; display: block; margin: 0.6em 0 1.4em; }
"""


def _rows(metrics: dict[str, Any], prefix: str = "", depth: int = 0) -> list[tuple[str, str]]:
    """The metrics as (dotted key, value) rows: numbers, strings and small tables."""
    rows = []
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if key in ("settings", "warnings", "null_reasons", "creatures", "engine"):
            continue
        if isinstance(value, dict) and depth < 2:
            rows += _rows(value, f"{name}.", depth + 1)
        elif isinstance(value, float):
            rows.append((name, f"{value:.4g}"))
        elif isinstance(value, (int, str)) or value is None:
            rows.append((name, str(value)))
        else:
            rows.append((name, json.dumps(value)[:200]))
    return rows


def render_page(metrics: dict[str, Any], glb: bytes, plots: dict[str, bytes], follow: str) -> str:
    """The page's HTML. `follow` is the node the camera follows."""
    if not BUNDLE.is_file():
        raise ConfigError(
            str(BUNDLE), "", "missing: the three.js bundle is built by `make setup` (npm ci)"
        )
    script = BUNDLE.read_text(encoding="utf-8").replace("</script", "<\\/script")
    table = "\n".join(
        f"<tr><th>{html.escape(k)}</th><td class=v>{html.escape(v)}</td></tr>"
        for k, v in _rows(metrics)
    )
    images = "\n".join(
        f'<h3>{name}</h3><img alt="{name} plot" id="plot-{name}" '
        f'src="data:image/png;base64,{base64.b64encode(png).decode()}">'
        for name, png in plots.items()
    )
    title = f"skitter: {metrics.get('scene', '')} ({metrics.get('creature', '')})"
    status = f"{metrics.get('status', '')} {metrics.get('reason', '')}".strip()
    data = base64.b64encode(glb).decode()
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="{_POLICY}">
<title>{html.escape(title)}</title><style>{_STYLE}</style></head>
<body>
<h1>{html.escape(title)}</h1>
<p>Status: <b>{html.escape(status)}</b>. The kinematic model, y up, in metres; drag to
orbit, scroll to zoom.</p>
<canvas id="view"></canvas>
<div class="bar"><button id="play">Pause</button>
<input id="scrub" type="range" min="0" max="1" step="0.001" value="0">
<span id="time">0.00 s</span></div>
<h2>Metrics</h2>
<table>{table}</table>
<h2>Plots</h2>
{images}
<script>{script}</script>
<script>
skitterPlayer(document.getElementById("view"), "{data}", {{
  play: document.getElementById("play"),
  scrub: document.getElementById("scrub"),
  time: document.getElementById("time"),
}}, {json.dumps(follow)});
</script>
</body></html>
"""
