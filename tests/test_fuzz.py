"""Fuzzing the command line: whatever it is given, skitter either refuses it in one line or
runs to a truthful end, and writes nothing but the `--out` folder it was given.

Three strategies, each a property test run in-process through `skitter.cli.main`:

- `--set key=value` overrides: keys drawn from the real dotted keys of the scene and
  creature schemas (list entries by index) and junk keys; values drawn from TOML literals at
  their extremes (huge, tiny, negative, zero, inf, nan, -0.0), strings (quotes, unicode,
  paths), booleans, arrays, inline tables, deep nesting and text that is not TOML at all;
- mutated files: a packaged scene or creature with lines deleted, duplicated or swapped,
  truncated, bytes flipped or inserted (Latin-1, NUL, invalid UTF-8), re-encoded (UTF-16,
  a BOM, Latin-1) and numbers replaced by extreme literals;
- paths: `--out` at a file, under a file, at a folder of the user's, at '' and '.', long
  names, NUL; scene and creature paths that are folders, missing, empty, binary or special.

Each input must exit 2 with exactly one line `skitter: error: ...` (and change nothing), or
exit 0 (status ok or arrived) or 1 (fell, diverged or penetrated) with a valid
metrics.json (no NaN) whose status agrees with the exit code. Exit 3 is a bug, and so is an
input that has not ended after HANG_SECONDS. Runs are kept short (`--seconds 0.05`, settling
capped before the fuzzed overrides), so the 5,000 inputs take about a minute on an idle
2-core machine (the budget is 3 minutes).

Reproducible: a fixed seed and a stored example database (tests/fuzz_db, read-only; set
SKITTER_FUZZ_RECORD=1 to let a local run record its failures there). With
SKITTER_FUZZ_REPORT=path, the outcome counts are written to that path as JSON;
SKITTER_FUZZ_SCALE=10 runs ten times the examples (a deeper local search).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import signal
import tempfile
import tomllib
import types
import typing
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, example, given, seed, settings
from hypothesis import strategies as st
from hypothesis.database import DirectoryBasedExampleDatabase, ReadOnlyDatabase

from skitter.cli import main
from skitter.config.creature import CreatureConfig
from skitter.config.scene import MAX_BOARDS, MAX_PHYSICS_HZ, MAX_SETTLE_SECONDS, SceneConfig
from skitter.outputs import RUN_MARKER

ROOT = Path(__file__).resolve().parents[1]
ASSETS = ROOT / "src" / "skitter" / "assets"
FUZZ_DB = ROOT / "tests" / "fuzz_db"
SEED = 20240808

# Scenes that run fast when accepted (grass and hammock take seconds to build or settle).
CHEAP_SCENES = (
    "flat",
    "slope",
    "bridge",
    "pole",
    "steps",
    "wall",
    "ceiling",
    "branch",
    "thread",
    "square",
)
# Examples per strategy; 1,000 and more in all.
N_SET, N_SCENE_FILE, N_CREATURE_FILE, N_PATHS = 2400, 1200, 800, 600
N_CROWD_FILE = 150  # a scene of two creatures: dearer to build, so fewer
FAIL_STATUSES = ("fell", "diverged", "penetrated")
# Before the fuzzed overrides: a short settle keeps accepted runs fast (a later --set wins).
BASE = ["--no-video", "--seconds", "0.05", "--set", "sim.settle_seconds=0.1"]

OUTCOMES: dict[str, Counter[str]] = {}


def fuzz_settings(examples: int) -> settings:
    db = DirectoryBasedExampleDatabase(FUZZ_DB)
    scale = float(os.environ.get("SKITTER_FUZZ_SCALE", "1"))  # more examples, locally
    return settings(
        max_examples=max(1, round(examples * scale)),
        deadline=None,
        database=db if os.environ.get("SKITTER_FUZZ_RECORD") else ReadOnlyDatabase(db),
        suppress_health_check=[
            HealthCheck.function_scoped_fixture,
            HealthCheck.too_slow,
            HealthCheck.data_too_large,
            HealthCheck.filter_too_much,
            HealthCheck.large_base_example,
        ],
        print_blob=True,
    )


# -- the keys of the schema --------------------------------------------------------------


def _unwrap(tp: Any) -> Any:
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return next(a for a in typing.get_args(tp) if a is not type(None))
    return tp


def dotted_keys(cls: type, prefix: str = "") -> Iterator[str]:
    """Every dotted key of a config class, list entries by index (0, 1 and one past)."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = f"{prefix}{f.name}"
        yield key
        tp = _unwrap(hints[f.name])
        origin = typing.get_origin(tp)
        if dataclasses.is_dataclass(tp):
            yield from dotted_keys(tp, f"{key}.")
        elif origin in (list, tuple):
            item = _unwrap(typing.get_args(tp)[0])
            for i in (0, 1, 9):
                if dataclasses.is_dataclass(item):
                    yield from dotted_keys(item, f"{key}.{i}.")
                else:
                    yield f"{key}.{i}"
            if typing.get_origin(item) in (list, tuple):
                yield f"{key}.0.1"
        elif origin is dict:
            yield from (f"{key}.L1", f"{key}.R4", f"{key}.X9")


SCENE_KEYS = sorted(set(dotted_keys(SceneConfig)))
CREATURE_KEYS = sorted({f"creature.{k}" for k in dotted_keys(CreatureConfig)})
LEAF_NAMES = sorted({k.rsplit(".", 1)[-1] for k in SCENE_KEYS + CREATURE_KEYS} - set("0123456789"))
JUNK_KEYS = [
    "x",
    "sim.x",
    "creature.x",
    "creature.",
    ".",
    "..",
    "a..b",
    "sim.",
    " sim.physics_hz",
    "sim .physics_hz",
    "creature.legs.-1.name",
    "creature.legs.99999999999999999999.name",
    "creature.legs.².name",
    "creature.legs.٣.name",
    "creature.legs.０.name",
    "creature.legs.0x1.name",
    "creature.legs." + "9" * 5000 + ".name",
    "terrain.0.name",
    "name.x",
    "sim.gravity.0.0",
    "start.position.5",
    "creature.gait.phase_offsets.L1.x",
    "creature.body.0.size.0.0",
    "a" * 300,
    "sim." * 200 + "x",
    "créature.scale",
    "sim.\udcffphysics",
    "\x00",
]
KEY_PART = st.text(
    st.characters(codec="utf-8", exclude_characters="=") | st.sampled_from("._0123456789"),
    max_size=12,
)
junk_keys = st.sampled_from(JUNK_KEYS) | st.lists(KEY_PART, min_size=1, max_size=4).map(".".join)
keys = (
    st.sampled_from(SCENE_KEYS)
    | st.sampled_from(CREATURE_KEYS)
    | st.sampled_from(LEAF_NAMES)
    | junk_keys
)

# -- TOML literals -------------------------------------------------------------------------

EXTREME_NUMBERS = [
    "0",
    "-0",
    "+0",
    "1",
    "-1",
    "2",
    "3",
    "7",
    "100",
    "1000",
    "100000",
    "2147483648",
    "9223372036854775807",
    "-9223372036854775808",
    "99999999999999999999999999",
    "0x7fffffff",
    "0o777",
    "0b101",
    "1_000",
    "0.0",
    "-0.0",
    "+0.0",
    "0.5",
    "1.5",
    "-1.5",
    "0.03",
    "10.0",
    "1e-9",
    "1e-300",
    "5e-324",
    "-5e-324",
    "1e300",
    "-1e300",
    "1e308",
    "1.7976931348623157e308",
    "inf",
    "+inf",
    "-inf",
    "nan",
    "+nan",
    "-nan",
    "1e9",
    "-1e9",
    "3.14159",
]
STRINGS = [
    '""',
    "''",
    '" "',
    '"../x"',
    '"../../etc/passwd"',
    '"/tmp/abs"',
    '"/"',
    '"."',
    '"a\\"b"',
    '"<b>&amp;"',
    "'single'",
    '"spider"',
    '"flat"',
    '"bridge"',
    '"ground"',
    '"creature"',
    '"board0"',
    '"cephalothorax"',
    '"abdomen"',
    '"L1"',
    '"1"',
    '"ü名前"',
    '"\\u0000"',
    '"x\\ny"',
    '"\\t"',
    '"\\r\\n"',
    '"\\u2028"',
    '"\\U0010FFFF"',
    '"' + "a" * 65 + '"',
    '"' + "a" * 10_000 + '"',
    '"feet"',
    '"all"',
    '"tip"',
    '"one"',
    '"both"',
    '"edges"',
    '"corners"',
    '"ids"',
    '"Newton"',
    '"CG"',
    '"PGS"',
    '"box"',
    '"cylinder"',
    '"sphere"',
    '"capsule"',
    '"ellipsoid"',
    '"spider.toml"',
    '"/dev/null"',
    '"/proc/self/mem"',
    '"""multi\nline"""',
    "'''raw\\n'''",
]
RAW_TEXT = [
    "",
    " ",
    "\t",
    "[",
    "]",
    "{",
    "}",
    "[1,",
    "{a=}",
    "{a = 1,}",
    "1 2",
    "= 1",
    "'''",
    '"',
    "tru",
    "True",
    "NaN",
    "Infinity",
    "1e",
    "0x",
    "1.",
    ".5",
    "1__0",
    "00",
    "+",
    "a=b",
    "1\nfoo = 2",
    "1\n[sim]\nphysics_hz = 1e9",
    '"flat"\nname = "x"',
    "1 # a comment",
    "1979-05-27T07:32:00Z",
    "07:32:00",
    "1979-05-27",
    "[" * 100 + "]" * 100,
    "[" * 2000 + "]" * 2000,
    "{a = " * 300 + "1" + "}" * 300,
    "{a = " * 2000 + "1" + "}" * 2000,
    "[" + ", ".join(["1.0"] * 5000) + "]",
    "\udcff\udcfe",
    "\x00",
    "x\x00y",
    "\x1b[31mred",
    "\u2028",
]


def toml_string(s: str) -> str:
    return json.dumps(s, ensure_ascii=False)  # JSON's escapes are TOML basic-string escapes


numbers = (
    st.sampled_from(EXTREME_NUMBERS)
    | st.integers(-(10**6), 10**6).map(str)
    | st.integers().map(str)
    | st.floats().map(repr)
    | st.floats(-3.0, 3.0).map(repr)
)
strings = (
    st.sampled_from(STRINGS)
    | st.text(max_size=12).map(toml_string)
    | st.from_regex(r"[A-Za-z0-9_-]{1,70}", fullmatch=True).map(toml_string)
)
scalars = numbers | strings | st.sampled_from(["true", "false"])
table_keys = st.sampled_from(LEAF_NAMES) | st.sampled_from(["x", "0", '"quoted key"', "a.b", "''"])


def _arrays(children: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    return st.lists(children, max_size=6).map(lambda xs: "[" + ", ".join(xs) + "]")


def _tables(children: st.SearchStrategy[str]) -> st.SearchStrategy[str]:
    return st.dictionaries(table_keys, children, max_size=4).map(
        lambda d: "{" + ", ".join(f"{k} = {v}" for k, v in d.items()) + "}"
    )


vectors = st.lists(st.floats(-2.0, 2.0).map(repr), min_size=0, max_size=5).map(
    lambda xs: "[" + ", ".join(xs) + "]"
)
values = (
    scalars
    | st.recursive(scalars, lambda c: _arrays(c) | _tables(c), max_leaves=10)
    | vectors
    | st.sampled_from(RAW_TEXT)
    | st.text(max_size=30)
)

# Fields that cost run time when valid and large: a valid value is clamped to a cheap one
# (an out-of-range one is kept: its refusal is what is being tested).
_COSTLY = {  # key: (cap, the schema's upper bound)
    "sim.settle_seconds": (0.3, MAX_SETTLE_SECONDS),
    "sim.physics_hz": (4000, MAX_PHYSICS_HZ),
    "sim.iterations": (200, 1000),
    "bridge.boards": (24, MAX_BOARDS),
}


def _cheap(key: str, value: str) -> str:
    if key not in _COSTLY:
        return value
    cap, top = _COSTLY[key]
    try:
        v = tomllib.loads(f"v = {value}")["v"]
    except Exception:
        return value
    number = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
    return repr(cap) if number and cap < v <= top else value


# -- values typed by the schema: mostly in range, some on or just past a bound ---------------

# Valid values are drawn below these caps, to keep accepted runs fast (what lies between the
# cap and the schema's bound costs time, not coverage: its refusal edge is drawn still).
COST_CAPS = {
    "sim.settle_seconds": 0.3,
    "sim.physics_hz": 4000.0,
    "sim.iterations": 200,
    "bridge.boards": 24,
    "grass.count": 4,
    "cloth.count": 8,
    "rods.segments": 12,
}


def _template(key: str) -> str:
    """'rods.0.segments' -> 'rods.segments': the cap's key."""
    return ".".join(p for p in key.split(".") if not p.isdigit())


def _float_text(x: float) -> str:
    return repr(float(x))


def typed_number(meta: Any, is_int: bool, key: str) -> st.SearchStrategy[str]:
    lo = meta.get("ge") if meta.get("ge") is not None else meta.get("gt")
    hi = meta.get("le") if meta.get("le") is not None else meta.get("lt")
    cap = COST_CAPS.get(_template(key))
    top = hi if cap is None or hi is None else min(hi, cap)
    edges = [0, 1, -1]
    if lo is not None:
        edges += [lo, lo - 1] if is_int else [lo, lo - 1e-9 * max(1.0, abs(lo))]
    if hi is not None:
        edges += [hi + 1] if is_int else [hi * (1 + 1e-9) + 1e-12]
    if top is not None:
        edges.append(top)
    if is_int:
        low = int(lo) if lo is not None else -5
        high = int(top) if top is not None else low + 20
        return st.integers(low, max(low, high)).map(str) | st.sampled_from(edges).map(
            lambda v: str(int(v))
        )
    if lo is not None and top is not None:
        inside = st.floats(lo, top, exclude_min=meta.get("gt") is not None)
    elif lo is not None:
        inside = st.floats(-4, 3).map(lambda e, lo=lo: lo + 10**e)
    elif top is not None:
        inside = st.floats(-4, 3).map(lambda e, top=top: top - 10**e)
    else:
        inside = st.floats(-3.0, 3.0)
    return (inside | st.sampled_from(edges)).map(_float_text)


def typed_value(tp: Any, meta: Any, key: str) -> st.SearchStrategy[str]:
    """TOML text for a field of type `tp` with bounds `meta`, mostly valid."""
    tp = _unwrap(tp)
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        return typed_table(tp, key)
    if origin in (list, tuple):
        item = _unwrap(typing.get_args(tp)[0])
        if dataclasses.is_dataclass(item):
            inner = typed_table(item, key)
            return st.lists(inner, min_size=meta.get("min_length") or 0, max_size=2).map(
                lambda xs: "[" + ", ".join(xs) + "]"
            )
        if typing.get_origin(item) in (list, tuple):
            row = st.lists(typed_number({}, False, key), min_size=2, max_size=3)
            return st.lists(row, min_size=1, max_size=4).map(
                lambda rows: "[" + ", ".join("[" + ", ".join(r) + "]" for r in rows) + "]"
            )
        n_lo = meta.get("length") or meta.get("min_length") or 0
        n_hi = meta.get("length") or min(meta.get("max_length") or 5, 5)
        elems = typed_value(item, meta, key)
        sizes = st.integers(n_lo, max(n_lo, n_hi)) | st.sampled_from([0, n_lo + 1, n_hi + 1])
        return sizes.flatmap(lambda n: st.lists(elems, min_size=n, max_size=n)).map(
            lambda xs: "[" + ", ".join(xs) + "]"
        )
    if origin is dict:
        legs = st.sampled_from([f"{side}{i}" for side in "LR" for i in range(1, 5)])
        return st.dictionaries(legs, typed_number(meta, False, key), max_size=8).map(
            lambda d: "{" + ", ".join(f"{k} = {v}" for k, v in d.items()) + "}"
        )
    if tp is bool:
        return st.sampled_from(["true", "false"])
    if tp is int:
        return typed_number(meta, True, key)
    if tp is float:
        return typed_number(meta, False, key)
    if meta.get("choices"):
        return st.sampled_from([toml_string(c) for c in meta["choices"]] + ['"nope"'])
    if meta.get("name"):
        return st.from_regex(r"[A-Za-z0-9_-]{1,12}", fullmatch=True).map(toml_string) | strings
    if key.endswith("creature"):
        return st.sampled_from(['"spider"', '"./spider.toml"', '"crab"', '""'])
    return strings


def typed_table(cls: type, key: str) -> st.SearchStrategy[str]:
    """An inline table of `cls`: its required fields and some of the others."""
    hints = typing.get_type_hints(cls)
    required: dict[str, st.SearchStrategy[str]] = {}
    optional: dict[str, st.SearchStrategy[str]] = {}
    for f in dataclasses.fields(cls):
        sub = typed_value(hints[f.name], f.metadata, f"{key}.{f.name}")
        has_default = (
            f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
        )
        (optional if has_default else required)[f.name] = sub
    return st.fixed_dictionaries(required, optional=optional).map(
        lambda d: "{" + ", ".join(f"{k} = {v}" for k, v in d.items()) + "}"
    )


def typed_keys(cls: type, prefix: str = "") -> Iterator[tuple[str, Any, Any]]:
    """(dotted key, type, bounds) for every field, list entries by index."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        key = f"{prefix}{f.name}"
        tp = _unwrap(hints[f.name])
        yield key, tp, f.metadata
        origin = typing.get_origin(tp)
        if dataclasses.is_dataclass(tp):
            yield from typed_keys(tp, f"{key}.")
        elif origin in (list, tuple):
            item = _unwrap(typing.get_args(tp)[0])
            for i in (0, 1):
                if dataclasses.is_dataclass(item):
                    yield f"{key}.{i}", item, {}
                    yield from typed_keys(item, f"{key}.{i}.")
                elif typing.get_origin(item) not in (list, tuple):
                    yield f"{key}.{i}", item, f.metadata
        elif origin is dict:
            for leg in ("L1", "R2", "L4"):
                yield f"{key}.{leg}", float, f.metadata


TYPED = [
    (k, tp, meta)
    for k, tp, meta in (
        *typed_keys(SceneConfig),
        *((f"creature.{k}", tp, meta) for k, tp, meta in typed_keys(CreatureConfig)),
    )
    # Grass blades and cloth are slow to build and settle even when small.
    if not k.startswith(("grass", "cloth"))
]
typed_pairs = st.sampled_from(TYPED).flatmap(
    lambda kt: st.tuples(st.just(kt[0]), typed_value(kt[1], kt[2], kt[0]))
)
overrides = st.lists(
    typed_pairs | typed_pairs | typed_pairs | st.tuples(keys, values), min_size=1, max_size=3
).map(lambda kv: [f"{k}={_cheap(k, v)}" for k, v in kv])
seconds_args = (
    st.just([])
    | st.just([])
    | st.just([])
    | st.sampled_from(
        [
            ["--seconds", "nan"],
            ["--seconds", "-1"],
            ["--seconds", "0"],
            ["--seconds", "-0.0"],
            ["--seconds", "1e-9"],
            ["--seconds", "0.001"],
            ["--seconds", "inf"],
            ["--seconds", "1e400"],
            ["--seconds", "abc"],
            ["--seconds", ""],
            ["--seconds", "0x10"],
            ["--overlay", "ghost,nope"],
            ["--overlay", ""],
            ["--creature", ""],
            ["--creature", "spider"],
            ["--creature", "crab"],
        ]
    )
)

# -- running one input and judging its end -------------------------------------------------


HANG_SECONDS = 30.0  # one input's run is a fraction of a second; far longer is a hang


class Hang(BaseException):
    """Raised by the watchdog; a BaseException, so that main() does not report it as exit 3."""


def _hang(signum: int, frame: object) -> None:
    raise Hang


def _refuse_constant(token: str) -> Any:
    raise AssertionError(f"bare {token} in metrics.json")


def snapshot(root: Path) -> dict[str, Any]:
    """Every entry under `root`: file bytes, link targets, folders, special files."""
    entries: dict[str, Any] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath, name)
            rel = os.path.relpath(p, root)
            if p.is_symlink():
                entries[rel] = ("link", os.readlink(p))
            elif p.is_dir():
                entries[rel] = ("dir",)
            elif p.is_file():
                entries[rel] = ("file", p.read_bytes())
            else:
                entries[rel] = ("special",)
    return entries


def _under(rel: str, top: str) -> bool:
    return rel == top or rel.startswith(top + os.sep)


def _out_inside(work: Path, out: str | None) -> str | None:
    """`out` relative to the work folder, if it names a folder strictly inside it."""
    if out is None or "\x00" in out:
        return None
    norm = os.path.normpath(os.path.join(work, out))
    if norm == str(work) or not norm.startswith(str(work) + os.sep):
        return None
    return os.path.relpath(norm, work)


def judge(
    capfd: pytest.CaptureFixture[str],
    strategy: str,
    args: list[str],
    work: Path,
    out: str | None,
    may_replace: bool = True,
    crowd: bool = False,
) -> str:
    """Run `skitter <args>` in `work` (the cwd); assert a truthful end; return the outcome.
    `crowd`: the scene has [[creatures]], whose run folder holds one resolved file per
    creature file."""
    before = snapshot(work)
    capfd.readouterr()
    cwd = os.getcwd()
    os.chdir(work)
    previous = signal.signal(signal.SIGALRM, _hang)
    signal.setitimer(signal.ITIMER_REAL, HANG_SECONDS)
    try:
        code = main(args)
    except Hang:
        pytest.fail(f"no end within {HANG_SECONDS} s: args={args!r}")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        os.chdir(cwd)
    captured = capfd.readouterr()
    err = captured.err.splitlines()
    after = snapshot(work)
    shown = f"args={args!r}\nexit {code}\nstdout={captured.out!r}\nstderr={captured.err!r}"
    assert "Traceback" not in captured.err + captured.out, shown
    assert code in (0, 1, 2), shown
    if code == 2:
        assert len(err) == 1, shown
        assert err[0].startswith("skitter: error: "), shown
        assert after == before, f"a refused run changed files\n{shown}"
        outcome = "exit 2"
    else:
        top = _out_inside(work, out)
        assert top is not None, f"a run was accepted with --out {out!r}\n{shown}"
        assert may_replace, f"a run replaced a folder it may not\n{shown}"
        for rel, entry in before.items():
            if not _under(rel, top):
                assert after.get(rel) == entry, f"{rel} changed\n{shown}"
        for rel in after.keys() - before.keys():
            # Inside --out, or a parent folder made to hold it.
            parent = _under(top, rel) and after[rel] == ("dir",)
            assert _under(rel, top) or parent, f"{rel} was created outside --out\n{shown}"
        folder = work / top
        names = sorted(p.name for p in folder.iterdir())
        creature_files = ["creature.resolved.toml"]
        if crowd:
            creature_files = [n for n in names if re.fullmatch(r"creature\..+\.resolved\.toml", n)]
            assert creature_files, shown
        assert names == sorted(
            [RUN_MARKER, "metrics.json", "trajectory.npz", "scene.resolved.toml", *creature_files]
        ), shown
        metrics = json.loads((folder / "metrics.json").read_text(), parse_constant=_refuse_constant)
        status = metrics["status"]
        assert captured.out.splitlines()[-1].startswith(f"{status}: "), shown
        if code == 0:
            assert status in ("ok", "arrived"), shown
            assert err == [], shown
        else:
            assert status in FAIL_STATUSES, shown
            assert metrics["reason"], shown
            assert err == [f"run ended early: {metrics['reason']}"], shown
        outcome = status
    assert not (work / "MUJOCO_LOG.TXT").exists()
    OUTCOMES.setdefault(strategy, Counter())[outcome] += 1
    return outcome


@pytest.fixture(scope="module", autouse=True)
def _report() -> Iterator[None]:
    """With SKITTER_FUZZ_REPORT set, write the outcome counts there as JSON at the end."""
    yield
    assert not (ROOT / "MUJOCO_LOG.TXT").exists()
    path = os.environ.get("SKITTER_FUZZ_REPORT")
    if path:
        total: Counter[str] = Counter()
        for counts in OUTCOMES.values():
            total.update(counts)
        report = {
            "by_strategy": {k: dict(sorted(v.items())) for k, v in sorted(OUTCOMES.items())},
            "total": dict(sorted(total.items())),
            "inputs": sum(total.values()),
        }
        Path(path).write_text(json.dumps(report, indent=2) + "\n")


# -- strategy 1: --set overrides -----------------------------------------------------------


@fuzz_settings(N_SET)
@seed(SEED)
@given(scene=st.sampled_from(CHEAP_SCENES), items=overrides, extra=seconds_args)
@example(scene="flat", items=["creature.legs.².name=x"], extra=[])
@example(scene="flat", items=["creature.legs." + "9" * 5000 + ".name=x"], extra=[])
@example(scene="flat", items=["seconds=1\nfoo = 2"], extra=[])
@example(scene="flat", items=["creature.gait.period=5e-324"], extra=[])
@example(scene="branch", items=["rods.0.length=5e-324"], extra=[])
@example(scene="square", items=["sim.control_hz=10.0"], extra=[])
@example(scene="flat", items=["creature.gait.duty_factor=5e-324"], extra=["--seconds", "1e-9"])
def test_fuzz_set_overrides(
    capfd: pytest.CaptureFixture[str], scene: str, items: list[str], extra: list[str]
) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "keep.txt").write_text("the user's\n")
        sets = [a for item in items for a in ("--set", item)]
        judge(capfd, "set", ["run", scene, *BASE, *extra, *sets, "--out", "o"], work, "o")


# -- strategy 2: mutated files -------------------------------------------------------------

_NUMBER = re.compile(rb"(?<![A-Za-z_\"])[-+]?\d+(\.\d+)?([eE][-+]?\d+)?")
ENCODINGS = ("utf-16", "utf-16-le", "utf-16-be", "utf-8-sig", "utf-32", "latin-1", "cp1252")
INSERTS = [
    b"\xe9",
    b"\x00",
    b"\xff",
    b"\xfe\xff",
    b"\xc3",
    b"\x80",
    b"\xed\xa0\x80",
    b"\r",
    b"\x1b",
]


@st.composite
def mutated(draw: st.DrawFn, text: bytes) -> bytes:
    data = text
    for _ in range(draw(st.integers(1, 4))):
        op = draw(
            st.sampled_from(
                [
                    "delete",
                    "duplicate",
                    "swap",
                    "truncate",
                    "flip",
                    "insert",
                    "number",
                    "number",
                    "number",
                    "encode",
                ]
            )
        )
        lines = data.splitlines(keepends=True)
        if op in ("delete", "duplicate", "swap") and lines:
            i = draw(st.integers(0, len(lines) - 1))
            if op == "delete":
                del lines[i]
            elif op == "duplicate":
                lines.insert(i, lines[i])
            else:
                j = draw(st.integers(0, len(lines) - 1))
                lines[i], lines[j] = lines[j], lines[i]
            data = b"".join(lines)
        elif op == "truncate":
            data = data[: draw(st.integers(0, len(data)))]
        elif op == "flip" and data:
            i = draw(st.integers(0, len(data) - 1))
            data = data[:i] + bytes([data[i] ^ draw(st.integers(1, 255))]) + data[i + 1 :]
        elif op == "insert":
            i = draw(st.integers(0, len(data)))
            blob = draw(st.sampled_from(INSERTS) | st.binary(min_size=1, max_size=4))
            data = data[:i] + blob + data[i:]
        elif op == "number":
            found = list(_NUMBER.finditer(data))
            if found:
                m = draw(st.sampled_from(found))
                new = draw(st.sampled_from(EXTREME_NUMBERS) | numbers).encode()
                data = data[: m.start()] + new + data[m.end() :]
        elif op == "encode":
            encoding = draw(st.sampled_from(ENCODINGS))
            data = data.decode("utf-8", "replace").encode(encoding, "replace")
    return data


def _asset(kind: str, name: str) -> bytes:
    return (ASSETS / kind / f"{name}.toml").read_bytes()


SCENE_BYTES = {name: _asset("scenes", name) for name in CHEAP_SCENES}
SPIDER = _asset("creatures", "spider")
# Mutated too: files with appendages and a walking heading (scorpion, crab) and a named
# gait pattern (ant), whose fields the spider's file does not have.
CREATURE_BYTES = [SPIDER, *(_asset("creatures", name) for name in ("scorpion", "crab", "ant"))]


@fuzz_settings(N_SCENE_FILE)
@seed(SEED + 1)
@given(
    scene_and_data=st.sampled_from(CHEAP_SCENES).flatmap(
        lambda name: st.tuples(st.just(name), mutated(SCENE_BYTES[name]))
    )
)
def test_fuzz_mutated_scene_files(
    capfd: pytest.CaptureFixture[str], scene_and_data: tuple[str, bytes]
) -> None:
    name, data = scene_and_data
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / f"{name}.toml").write_bytes(data)
        judge(capfd, "scene file", ["run", f"{name}.toml", *BASE, "--out", "o"], work, "o")


PAIR = (ROOT / "tests" / "data" / "pair.toml").read_bytes()


@fuzz_settings(N_CROWD_FILE)
@seed(SEED + 5)
@given(data=mutated(PAIR))
def test_fuzz_mutated_crowd_scene_files(capfd: pytest.CaptureFixture[str], data: bytes) -> None:
    """A scene of two creatures ([[creatures]]), mutated as the scene files above."""
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "pair.toml").write_bytes(data)
        args = ["run", "pair.toml", *BASE, "--out", "o"]
        judge(capfd, "crowd scene file", args, work, "o", crowd=True)


@fuzz_settings(N_CREATURE_FILE)
@seed(SEED + 2)
@given(
    data=st.sampled_from(CREATURE_BYTES).flatmap(mutated),
    scene=st.sampled_from(("flat", "bridge", "pole", "slope")),
)
def test_fuzz_mutated_creature_files(
    capfd: pytest.CaptureFixture[str], data: bytes, scene: str
) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "spider.toml").write_bytes(data)
        args = ["run", scene, "--creature", "./spider.toml", *BASE, "--out", "o"]
        judge(capfd, "creature file", args, work, "o")


# -- strategy 3: paths ---------------------------------------------------------------------

OUT_KINDS = (
    "new",
    "nested new",
    "empty folder",
    "run folder",
    "long run folder",
    "user folder",
    "user folder with run files",
    "regular file",
    "under a regular file",
    "under a user folder",
    "symlink",
    "empty string",
    "dot",
    "dot slash",
    "dotdot",
    "dotdot back in",
    "trailing slash",
    "long name",
    "long nested name",
    "very long path",
    "nul",
    "unicode",
    "surrogate",
    "dash",
    "absolute",
)
SCENE_KINDS = (
    "packaged",
    "copy",
    "folder",
    "folder.toml",
    "missing",
    "missing in folder",
    "empty file",
    "comment only",
    "binary",
    "fifo",
    "dev null",
    "symlink",
    "dangling symlink",
    "long name",
    "long bare name",
    "bare text",
    "nul",
    "no suffix",
    "unicode name",
)


def _make_out(work: Path, kind: str, name: str) -> tuple[str, bool]:
    """Arrange `kind` of --out in `work`; return the argument and whether a run may replace
    what is there."""
    user = work / "mine"
    if kind in ("user folder", "user folder with run files", "under a user folder"):
        user.mkdir()
        (user / "thesis.tex").write_text("years of work\n")
        if kind == "user folder with run files":
            (user / "metrics.json").write_text("{}\n")
    if kind == "new":
        return name, True
    if kind == "nested new":
        return f"{name}/a/b", True
    if kind == "empty folder":
        (work / name).mkdir()
        return name, True
    if kind == "run folder":
        (work / name).mkdir()
        (work / name / RUN_MARKER).write_text("a skitter run folder\n")
        (work / name / "metrics.json").write_text("{}\n")
        (work / name / "old.txt").write_text("an earlier run's file\n")
        return name, True
    if kind == "long run folder":  # replaced by a rename through a longer temporary name
        long = name + "r" * (250 - len(name))
        (work / long).mkdir()
        (work / long / RUN_MARKER).write_text("a skitter run folder\n")
        return long, True
    if kind in ("user folder", "user folder with run files"):
        return "mine", False
    if kind == "under a user folder":
        return f"mine/{name}", True
    if kind == "regular file":
        (work / name).write_text("notes\n")
        return name, False
    if kind == "under a regular file":
        (work / name).write_text("notes\n")
        return f"{name}/sub", False
    if kind == "symlink":
        (work / "target").mkdir()
        (work / name).symlink_to("target")
        return name, False
    if kind == "empty string":
        return "", False
    if kind == "dot":
        return ".", False
    if kind == "dot slash":
        return "./", False
    if kind == "dotdot":
        return "..", False
    if kind == "dotdot back in":
        return f"../{work.name}/{name}", True
    if kind == "trailing slash":
        return f"{name}/", True
    if kind == "long name":
        return "n" * (100 + len(name) * 20), True
    if kind == "long nested name":
        return f"{name}/" + "n" * 300, True
    if kind == "very long path":
        return "/".join(["d" * 200] * 25), True
    if kind == "nul":
        return f"{name}\x00x", False
    if kind == "unicode":
        return f"ü名前 {name}", True
    if kind == "surrogate":
        return f"\udcff{name}", True
    if kind == "dash":
        return f"-{name}", True
    if kind == "absolute":
        return str(work / name), True
    raise AssertionError(kind)


def _make_scene(work: Path, kind: str, data: bytes) -> str:
    """Arrange `kind` of scene path in `work`; return the argument."""
    flat = SCENE_BYTES["flat"]
    if kind == "packaged":
        return "flat"
    if kind == "copy":
        (work / "s.toml").write_bytes(flat)
        return "s.toml"
    if kind == "folder":
        (work / "dir").mkdir()
        return "dir/"
    if kind == "folder.toml":
        (work / "dir.toml").mkdir()
        return "dir.toml"
    if kind == "missing":
        return "missing.toml"
    if kind == "missing in folder":
        return "nowhere/missing.toml"
    if kind == "empty file":
        (work / "s.toml").write_bytes(b"")
        return "s.toml"
    if kind == "comment only":
        (work / "s.toml").write_bytes(b"# nothing here\n\n   \n")
        return "s.toml"
    if kind == "binary":
        (work / "s.toml").write_bytes(data)
        return "s.toml"
    if kind == "fifo":
        os.mkfifo(work / "s.toml")
        return "s.toml"
    if kind == "dev null":
        return "/dev/null"
    if kind == "symlink":
        (work / "s.toml").symlink_to(ASSETS / "scenes" / "flat.toml")
        return "s.toml"
    if kind == "dangling symlink":
        (work / "s.toml").symlink_to(work / "gone.toml")
        return "s.toml"
    if kind == "long name":
        return "s" * 300 + ".toml"
    if kind == "long bare name":  # looks like a packaged name
        return "s" * 300
    if kind == "bare text":
        return data.decode("utf-8", "surrogateescape") or "x"
    if kind == "nul":
        return "s\x00.toml"
    if kind == "no suffix":
        (work / "s").write_bytes(flat)
        return "./s"
    if kind == "unicode name":
        (work / "ü名前 \udcff.toml").write_bytes(flat)
        return "ü名前 \udcff.toml"
    raise AssertionError(kind)


@fuzz_settings(N_PATHS)
@seed(SEED + 3)
@given(
    out_kind=st.sampled_from(OUT_KINDS),
    scene_kind=st.sampled_from(SCENE_KINDS),
    as_creature=st.booleans(),
    name=st.from_regex(r"[A-Za-z0-9_.-]{1,8}", fullmatch=True).filter(
        lambda s: s not in (".", "..")
    ),
    data=st.binary(max_size=64),
)
@example(out_kind="nul", scene_kind="packaged", as_creature=False, name="o", data=b"")
@example(out_kind="new", scene_kind="long bare name", as_creature=True, name="o", data=b"")
@example(out_kind="new", scene_kind="dev null", as_creature=False, name="o", data=b"")
@example(out_kind="dot", scene_kind="packaged", as_creature=False, name="o", data=b"")
@example(out_kind="long name", scene_kind="packaged", as_creature=False, name="o" * 8, data=b"")
@example(out_kind="long nested name", scene_kind="copy", as_creature=False, name="o", data=b"")
@example(out_kind="long run folder", scene_kind="packaged", as_creature=False, name="o", data=b"")
def test_fuzz_paths(
    capfd: pytest.CaptureFixture[str],
    out_kind: str,
    scene_kind: str,
    as_creature: bool,
    name: str,
    data: bytes,
) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "keep.txt").write_text("the user's\n")
        out, may_replace = _make_out(work, out_kind, name)
        path = _make_scene(work, scene_kind, data)
        if as_creature:
            if scene_kind == "packaged":
                path = "spider"
            elif scene_kind == "copy":
                (work / "s.toml").write_bytes(SPIDER)
            args = ["run", "flat", "--creature", path]
        else:
            args = ["run", path]
        judge(capfd, "paths", [*args, *BASE, "--out", out], work, out, may_replace)
        if out_kind in ("user folder", "user folder with run files", "under a user folder"):
            assert (work / "mine" / "thesis.tex").read_text() == "years of work\n"
        if out_kind == "run folder" and (work / name / "old.txt").exists():
            # Refused: the earlier run is untouched. Accepted: replaced whole.
            assert (work / name / "metrics.json").read_text() == "{}\n"


def test_fuzz_ran_enough_inputs() -> None:
    """The strategies above ran at least 1,000 inputs in all (when all of them ran)."""
    if set(OUTCOMES) != {"set", "scene file", "crowd scene file", "creature file", "paths"}:
        pytest.skip("only part of the fuzz ran")
    assert sum(sum(c.values()) for c in OUTCOMES.values()) >= 1000, OUTCOMES
