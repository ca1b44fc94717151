"""A sweep spec (TOML): which scenes and creatures, which keys to vary and how, seeds and
repeats, and the metrics to tabulate. Read and checked whole before anything runs; bad
input is a ConfigError naming the spec file, the field and the reason."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from skitter.config.load import read_toml  # the scene files' reader: UTF-8, sizes, BOMs
from skitter.errors import ConfigError

__all__ = ["AXIS_KINDS", "MAX_RUNS", "Axis", "SweepSpec", "load_spec"]

MAX_RUNS = 100_000  # runs in one sweep (each is a folder and a row)
MAX_REPEATS = 1_000
AXIS_KINDS = ("values", "uniform", "choice")
_TOP_KEYS = frozenset(
    {
        "scene",
        "scenes",
        "creature",
        "creatures",
        "seconds",
        "metrics",
        "set",
        "axes",
        "samples",
        "seed",
        "seeds",
        "seed_keys",
        "repeats",
    }
)


@dataclass(frozen=True)
class Axis:
    """One key varied: over a grid (`values`), or drawn at random per sample (`uniform`
    between two numbers, `choice` among values)."""

    key: str
    kind: str  # one of AXIS_KINDS
    values: tuple[Any, ...]  # the grid's values, the choices, or uniform's (low, high)

    @property
    def random(self) -> bool:
        return self.kind != "values"


@dataclass(frozen=True)
class SweepSpec:
    source: str  # the spec file, as errors name it
    folder: Path  # paths in the spec are relative to it
    scenes: tuple[str, ...]
    creatures: tuple[str | None, ...]  # None: the scene's own
    seconds: float | None  # None: each scene's own
    metrics: tuple[str, ...]  # dotted keys into metrics.json
    fixed: dict[str, Any]  # [set]: overrides every run gets
    axes: tuple[Axis, ...]
    samples: int  # random draws (of every random axis together); 0 without random axes
    seed: int  # seeds the random draws
    seeds: tuple[int, ...]  # each run once per seed, written into every seed key
    seed_keys: tuple[str, ...]
    repeats: int


def load_spec(path: Path) -> SweepSpec:
    """Read and check the sweep spec at `path`."""
    source = str(path)
    if Path(path).is_dir():
        raise ConfigError(source, "", "is a folder, not a file")
    if not Path(path).is_file():
        raise ConfigError(source, "", "file not found")
    data = read_toml(Path(path))
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        known = ", ".join(sorted(_TOP_KEYS))
        raise ConfigError(source, unknown[0], f"unknown key (known: {known})")
    scenes = _names(data, "scene", "scenes", source, required=True)
    creatures: tuple[str | None, ...] = _names(data, "creature", "creatures", source) or (None,)
    seconds = data.get("seconds")
    if seconds is not None:
        _number(seconds, source, "seconds")
        if not 0 < seconds <= 3600:
            raise ConfigError(source, "seconds", f"must be in (0, 3600], got {seconds}")
        seconds = float(seconds)
    metrics = tuple(_strings(data.get("metrics", []), source, "metrics"))
    for i, metric in enumerate(metrics):
        _dotted(metric, source, f"metrics[{i}]")
    fixed = _fixed(data.get("set", {}), source)
    axes = _axes(data.get("axes", []), source)
    random = any(a.random for a in axes)
    samples = data.get("samples", 0 if not random else None)
    if samples is None:
        raise ConfigError(source, "samples", "a `uniform` or `choice` axis needs `samples`")
    _integer(samples, source, "samples", 0 if not random else 1, MAX_RUNS)
    if samples and not random:
        raise ConfigError(source, "samples", "no axis is drawn at random (`uniform`, `choice`)")
    seed = data.get("seed", 0)
    _integer(seed, source, "seed", 0, 2**63 - 1)
    seeds = data.get("seeds", [0])
    if not isinstance(seeds, list) or not seeds:
        raise ConfigError(source, "seeds", "expected a non-empty list of integers")
    for i, s in enumerate(seeds):
        _integer(s, source, f"seeds[{i}]", 0, 2**63 - 1)
    if len(set(seeds)) != len(seeds):
        raise ConfigError(source, "seeds", "a seed is listed twice")
    seed_keys = tuple(_strings(data.get("seed_keys", []), source, "seed_keys"))
    for i, key in enumerate(seed_keys):
        _dotted(key, source, f"seed_keys[{i}]")
    if "seeds" in data and not seed_keys:
        raise ConfigError(
            source, "seeds", 'name the keys each run\'s seed is written to: seed_keys = ["..."]'
        )
    repeats = data.get("repeats", 1)
    _integer(repeats, source, "repeats", 1, MAX_REPEATS)
    _check_keys_apart(axes, fixed, seed_keys, source)
    grid = math.prod(len(a.values) for a in axes if not a.random)
    total = len(scenes) * len(creatures) * grid * max(samples, 1) * len(seeds) * repeats
    if total > MAX_RUNS:
        raise ConfigError(source, "axes", f"{total} runs; a sweep runs at most {MAX_RUNS}")
    return SweepSpec(
        source=source,
        folder=Path(path).parent,
        scenes=scenes,
        creatures=creatures,
        seconds=seconds,
        metrics=metrics,
        fixed=fixed,
        axes=axes,
        samples=samples,
        seed=seed,
        seeds=tuple(seeds),
        seed_keys=seed_keys,
        repeats=repeats,
    )


def _names(
    data: dict[str, Any], one: str, many: str, source: str, required: bool = False
) -> tuple[str, ...]:
    if one in data and many in data:
        raise ConfigError(source, many, f"give `{one}` or `{many}`, not both")
    if one in data:
        return (_string(data[one], source, one),)
    if many in data:
        names = tuple(_strings(data[many], source, many))
        if not names:
            raise ConfigError(source, many, "an empty list")
        if len(set(names)) != len(names):
            raise ConfigError(source, many, "a name is listed twice")
        return names
    if required:
        raise ConfigError(source, one, f'missing: name a scene (`{one} = "bridge"`)')
    return ()


def _axes(raw: Any, source: str) -> tuple[Axis, ...]:
    if not isinstance(raw, list) or not all(isinstance(a, dict) for a in raw):
        raise ConfigError(source, "axes", "expected [[axes]] tables")
    axes = []
    for i, entry in enumerate(raw):
        where = f"axes[{i}]"
        unknown = sorted(set(entry) - {"key", *AXIS_KINDS})
        if unknown:
            raise ConfigError(source, f"{where}.{unknown[0]}", "unknown key (known: key, "
                              + ", ".join(AXIS_KINDS) + ")")  # fmt: skip
        if "key" not in entry:
            raise ConfigError(source, f"{where}.key", "missing: the dotted key to vary")
        key = _string(entry["key"], source, f"{where}.key")
        _dotted(key, source, f"{where}.key")
        kinds = [k for k in AXIS_KINDS if k in entry]
        if len(kinds) != 1:
            raise ConfigError(
                source, where, "give exactly one of values = [...], uniform = [low, high], "
                "choice = [...]"
            )  # fmt: skip
        kind = kinds[0]
        values = entry[kind]
        field = f"{where}.{kind}"
        if not isinstance(values, list) or not values:
            raise ConfigError(source, field, "expected a non-empty list")
        if kind == "uniform":
            if len(values) != 2:
                raise ConfigError(source, field, f"expected [low, high], got {len(values)} values")
            for j, v in enumerate(values):
                _number(v, source, f"{field}[{j}]")
            if not values[0] < values[1]:
                raise ConfigError(source, field, f"low must be below high, got {values}")
            values = [float(v) for v in values]
        elif len({_canonical(v) for v in values}) != len(values):
            raise ConfigError(source, field, "a value is listed twice")
        axes.append(Axis(key, kind, tuple(values)))
    return tuple(axes)


def _fixed(raw: Any, source: str) -> dict[str, Any]:
    """[set]: dotted keys to values. TOML nests `a.b = 1` into tables; they are flattened
    back, so `sim.control_hz = 50` and `"sim.control_hz" = 50` mean the same."""
    if not isinstance(raw, dict):
        raise ConfigError(source, "set", "expected a table of dotted keys and values")
    out: dict[str, Any] = {}

    def walk(node: dict[str, Any], prefix: str) -> None:
        for k, v in node.items():
            key = f"{prefix}.{k}" if prefix else k
            if isinstance(v, dict):
                walk(v, key)
            else:
                _dotted(key, source, f"set.{key}")
                out[key] = v

    walk(raw, "")
    return out


def _check_keys_apart(
    axes: tuple[Axis, ...], fixed: dict[str, Any], seed_keys: tuple[str, ...], source: str
) -> None:
    """A key is set in one place only: an axis, [set] or seed_keys."""
    owner: dict[str, str] = {}
    places = [(a.key, f"axes[{i}].key") for i, a in enumerate(axes)]
    places += [(k, f"set.{k}") for k in fixed]
    places += [(k, f"seed_keys[{i}]") for i, k in enumerate(seed_keys)]
    for key, where in places:
        if key in owner:
            raise ConfigError(source, where, f"{key!r} is already set by {owner[key]}")
        owner[key] = where


def _canonical(value: Any) -> str:
    return repr(value)


def _dotted(key: str, source: str, field: str) -> None:
    if not key or any(not part.strip() for part in key.split(".")):
        raise ConfigError(
            source, field, f"expected a dotted key such as sim.control_hz, got {key!r}"
        )


def _string(value: Any, source: str, field: str) -> str:
    if not isinstance(value, str) or not value.strip():
        raise ConfigError(source, field, f"expected a non-empty string, got {value!r}")
    return value


def _strings(value: Any, source: str, field: str) -> list[str]:
    if not isinstance(value, list):
        raise ConfigError(source, field, f"expected a list of strings, got {value!r}")
    return [_string(v, source, f"{field}[{i}]") for i, v in enumerate(value)]


def _number(value: Any, source: str, field: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(source, field, f"expected a finite number, got {value!r}")


def _integer(value: Any, source: str, field: str, low: int, high: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(source, field, f"expected an integer, got {value!r}")
    if not low <= value <= high:
        raise ConfigError(source, field, f"must be in [{low}, {high}], got {value}")
