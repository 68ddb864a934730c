"""Typed parameter dataclasses with YAML overlay and validation.

Defaults live once, in the frozen dataclasses beside each part; YAML only overrides.
An unknown key, a wrong type or a value out of range raises ``ConfigError`` naming the key.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import field
from typing import Any


class ConfigError(ValueError):
    """A configuration value is wrong; the message names the key and what was expected."""


def bounded(default: Any, lo: float | None = None, hi: float | None = None,
            lo_open: bool = False) -> Any:
    """A dataclass field whose numeric value must lie in [lo, hi] (or (lo, hi] if lo_open)."""
    return field(default=default, metadata={"lo": lo, "hi": hi, "lo_open": lo_open})


MAX_MAGNITUDE = 1e9  # larger than any physical value here: beyond it, input is a typo


def positive(default: Any) -> Any:
    """A dataclass field that must be a number in (0, 1e9]."""
    return bounded(default, lo=0.0, hi=MAX_MAGNITUDE, lo_open=True)


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", str(tp))


def _coerce(value: Any, tp: Any, key: str) -> Any:
    origin = typing.get_origin(tp)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"config key {key!r}: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ConfigError(f"config key {key!r}: expected a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"config key {key!r}: expected a whole number, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"config key {key!r}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"config key {key!r}: expected a string, got {value!r}")
        return value
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"config key {key!r}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"config key {key!r}: expected a list of {len(args)}, got {value!r}")
        return tuple(_coerce(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if origin is typing.Union or str(origin) == "<class 'types.UnionType'>":
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(value, args[0], key)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"config key {key!r}: expected a mapping, got {value!r}")
        return overlay(tp(), value, key)
    raise ConfigError(f"config key {key!r}: unsupported type {_type_name(tp)}")


def _check_range(value: Any, meta: typing.Mapping[str, Any], key: str) -> None:
    lo, hi = meta.get("lo"), meta.get("hi")
    values = value if isinstance(value, tuple) else (value,)
    for v in values:
        if not isinstance(v, (int, float)):
            continue
        too_low = lo is not None and (v <= lo if meta.get("lo_open") else v < lo)
        if too_low or (hi is not None and v > hi):
            lo_s = "" if lo is None else (f"> {lo}" if meta.get("lo_open") else f">= {lo}")
            hi_s = "" if hi is None else f"<= {hi}"
            want = " and ".join(s for s in (lo_s, hi_s) if s)
            raise ConfigError(f"config key {key!r}: expected a value {want}, got {value!r}")


def overlay(base: Any, data: typing.Mapping[str, Any] | None, prefix: str = "") -> Any:
    """Return ``base`` with the values of ``data`` applied, every key and value checked."""
    if data is None:
        return base
    if not isinstance(data, dict):
        raise ConfigError(f"config key {prefix or '<root>'!r}: expected a mapping, got {data!r}")
    hints = typing.get_type_hints(type(base))
    fields = {f.name: f for f in dataclasses.fields(base)}
    changes = {}
    for name, value in data.items():
        key = f"{prefix}.{name}" if prefix else str(name)
        if name not in fields:
            raise ConfigError(
                f"config key {key!r}: unknown; choices: {', '.join(sorted(fields))}"
            )
        tp = hints[name]
        if dataclasses.is_dataclass(tp) and isinstance(value, dict):
            changes[name] = overlay(getattr(base, name), value, key)
            continue
        coerced = _coerce(value, tp, key)
        _check_range(coerced, fields[name].metadata, key)
        changes[name] = coerced
    result = dataclasses.replace(base, **changes)
    check = getattr(result, "check", None)
    if check is not None:
        check(prefix)
    return result


def to_dict(obj: Any) -> dict[str, Any]:
    """A plain, YAML-safe dict of a parameter dataclass (tuples become lists)."""

    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, tuple):
            return [plain(x) for x in v]
        return v

    return plain(obj)
