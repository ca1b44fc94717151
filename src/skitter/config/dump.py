"""Write a config dataclass back out as TOML that loads to an equal config.

Only what the config classes hold: strings, booleans, integers, finite floats, lists,
tables of numbers, nested config classes and lists of them. An unset optional field (None)
is left out, so it loads as its default again. Floats are written by `repr`, which reads
back as the same float.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any

__all__ = ["dump_toml"]

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def dump_toml(config: Any, header: str = "") -> str:
    """`config` (a config dataclass) as a TOML document; `header` lines become comments.
    Its top-level fields named by its `dump_omit`, if it has one, are left out (a scene
    with `[[creatures]]` gives no top-level creature or command)."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    _table(config, "", lines, tuple(getattr(config, "dump_omit", ())))
    return "\n".join(lines).strip("\n") + "\n"


def _is_table(value: Any) -> bool:
    return dataclasses.is_dataclass(value) and not isinstance(value, type)


def _table(obj: Any, path: str, lines: list[str], omit: tuple[str, ...] = ()) -> None:
    """The plain keys of `obj` first, then its sub-tables and arrays of tables: TOML puts a
    table's keys before the headers of the tables inside it."""
    tables: list[tuple[str, Any]] = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if value is None or f.name in omit:
            continue
        if _is_table(value) or (
            isinstance(value, tuple) and value and all(_is_table(v) for v in value)
        ):
            tables.append((f.name, value))
        else:
            lines.append(f"{_key(f.name)} = {_value(value)}")
    for name, value in tables:
        full = f"{path}.{_key(name)}" if path else _key(name)
        if isinstance(value, tuple):
            for item in value:
                lines += ["", f"[[{full}]]"]
                _table(item, full, lines)
        else:
            lines += ["", f"[{full}]"]
            _table(value, full, lines)


def _key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else _string(key)


def _value(value: Any) -> str:
    if isinstance(value, bool):  # before int: a bool is an int
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value != value or value in (float("inf"), float("-inf")):
            raise ValueError(f"no finite TOML float for {value}")
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        items = ", ".join(f"{_key(str(k))} = {_value(v)}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    if _is_table(value):
        items = ", ".join(
            f"{_key(f.name)} = {_value(getattr(value, f.name))}"
            for f in dataclasses.fields(value)
            if getattr(value, f.name) is not None
        )
        return "{ " + items + " }" if items else "{}"
    raise TypeError(f"cannot write {type(value).__name__} as TOML")


def _string(text: str) -> str:
    """A TOML basic string: quotes and backslashes escaped, control characters as \\uXXXX
    (TOML allows none of them raw, DEL included)."""
    out = []
    for ch in text:
        if ch in ('"', "\\"):
            out.append("\\" + ch)
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'
