"""Turn parsed TOML into frozen, typed dataclasses, rejecting bad data with file+field+reason.

A config class is a frozen dataclass. Each field's type annotation says what it accepts;
`bound(...)` in a field's metadata adds a range or a set of choices. Unknown keys, wrong
types and out-of-range values raise `ConfigError` naming the dotted field path.
"""

from __future__ import annotations

import dataclasses
import functools
import re
import types
import typing
from typing import Any, TypeVar

from skitter.errors import ConfigError

__all__ = ["MAX_NAME_LENGTH", "NAME_RULE", "bound", "check_name", "from_dict", "spec"]

T = TypeVar("T")

MAX_NAME_LENGTH = 64
# Names become output folders and engine element names: nothing that could walk a path,
# escape into XML or need quoting.
_NAME = re.compile(rf"[A-Za-z0-9_-]{{1,{MAX_NAME_LENGTH}}}")
NAME_RULE = f"1 to {MAX_NAME_LENGTH} letters, digits, '_' or '-'"


def check_name(value: str, source: str, path: str) -> None:
    """Raise ConfigError unless `value` follows NAME_RULE."""
    if not _NAME.fullmatch(value):
        raise ConfigError(source, path, f"a name must be {NAME_RULE}, got {value!r}")


def bound(
    *,
    gt: float | None = None,
    ge: float | None = None,
    le: float | None = None,
    lt: float | None = None,
    choices: tuple[str, ...] | None = None,
    length: int | None = None,
    min_length: int | None = None,
    max_length: int | None = None,
    name: bool = False,
) -> dict[str, Any]:
    """Field metadata: numeric bounds (applied to every element of a list or table), list
    lengths, and `name`: the string is a name (see NAME_RULE)."""
    return {
        "gt": gt,
        "ge": ge,
        "le": le,
        "lt": lt,
        "choices": choices,
        "length": length,
        "min_length": min_length,
        "max_length": max_length,
        "name": name,
    }


def spec(default: Any = dataclasses.MISSING, **bounds: Any) -> Any:
    """A dataclass field with a default (or none: required) and `bound` metadata."""
    meta = bound(**bounds)
    if isinstance(default, (list, dict)):
        value = default
        return dataclasses.field(default_factory=lambda: type(value)(value), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin in (list, tuple):
        args = typing.get_args(tp)
        return f"a list of {_type_name(args[0])}" if args else "a list"
    if origin is dict:
        return "a table"
    if dataclasses.is_dataclass(tp):
        return "a table"
    return {float: "a number", int: "an integer", bool: "true or false", str: "a string"}.get(
        tp, str(tp)
    )


def _convert(value: Any, tp: Any, path: str, source: str) -> Any:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _convert(value, args[0], path, source)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(source, path, f"expected a table, got {value!r}")
        return from_dict(tp, value, source, path)
    if origin in (list, tuple):
        if not isinstance(value, list):
            raise ConfigError(source, path, f"expected {_type_name(tp)}, got {value!r}")
        (item_tp,) = typing.get_args(tp)[:1]
        items = [_convert(v, item_tp, f"{path}[{i}]", source) for i, v in enumerate(value)]
        return tuple(items)
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(source, path, f"expected a table, got {value!r}")
        _, val_tp = typing.get_args(tp)
        return {str(k): _convert(v, val_tp, f"{path}.{k}", source) for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(source, path, f"expected a number, got {value!r}")
        if value != value or value in (float("inf"), float("-inf")):
            raise ConfigError(source, path, f"expected a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(source, path, f"expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, path, f"expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(source, path, f"expected a string, got {value!r}")
        return value
    raise TypeError(f"unsupported config type {tp!r} at {path}")


def _check_bounds(value: Any, meta: Any, path: str, source: str) -> None:
    if not meta:
        return
    if isinstance(value, dict):
        if meta.get("max_length") is not None and len(value) > meta["max_length"]:
            raise ConfigError(
                source, path, f"expected at most {meta['max_length']} entries, got {len(value)}"
            )
        for k, v in value.items():
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                _check_number(v, meta, f"{path}.{k}", source)
        return
    if isinstance(value, tuple):
        if meta.get("length") is not None and len(value) != meta["length"]:
            raise ConfigError(source, path, f"expected {meta['length']} values, got {len(value)}")
        if meta.get("min_length") is not None and len(value) < meta["min_length"]:
            raise ConfigError(
                source, path, f"expected at least {meta['min_length']} entries, got {len(value)}"
            )
        if meta.get("max_length") is not None and len(value) > meta["max_length"]:
            raise ConfigError(
                source, path, f"expected at most {meta['max_length']} entries, got {len(value)}"
            )
        for i, v in enumerate(value):
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                _check_number(v, meta, f"{path}[{i}]", source)
        return
    if meta.get("name") and isinstance(value, str):
        check_name(value, source, path)
    if meta.get("choices") is not None and value not in meta["choices"]:
        raise ConfigError(
            source, path, f"{value!r} is not one of {', '.join(map(repr, meta['choices']))}"
        )
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        _check_number(value, meta, path, source)


def _check_number(v: float, meta: Any, path: str, source: str) -> None:
    if meta.get("gt") is not None and not v > meta["gt"]:
        raise ConfigError(source, path, f"must be greater than {meta['gt']}, got {v}")
    if meta.get("ge") is not None and not v >= meta["ge"]:
        raise ConfigError(source, path, f"must be at least {meta['ge']}, got {v}")
    if meta.get("lt") is not None and not v < meta["lt"]:
        raise ConfigError(source, path, f"must be less than {meta['lt']}, got {v}")
    if meta.get("le") is not None and not v <= meta["le"]:
        raise ConfigError(source, path, f"must be at most {meta['le']}, got {v}")


@functools.cache
def _fields_and_hints(cls: Any) -> tuple[dict[str, dataclasses.Field[Any]], dict[str, Any]]:
    """A config class's fields and resolved type hints: fixed for the class, and resolving
    the hints (typing.get_type_hints) is most of the cost of reading a small table."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    return fields, typing.get_type_hints(cls)


def from_dict(cls: type[T], data: dict[str, Any], source: str, prefix: str = "") -> T:
    """Build config class `cls` from a parsed table; `source` names the file in errors."""
    fields, hints = _fields_and_hints(typing.cast(type, cls))
    for key in data:
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ConfigError(source, _join(prefix, key), f"unknown key (known keys: {known})")
    kwargs = {}
    for name, f in fields.items():
        path = _join(prefix, name)
        if name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(source, path, "required key is missing")
            continue
        value = _convert(data[name], hints[name], path, source)
        _check_bounds(value, f.metadata, path, source)
        kwargs[name] = value
    return cls(**kwargs)


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key
