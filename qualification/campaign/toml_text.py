"""TOML text of a mission table (the subset mission files use): :func:`dumps`, read back by ``tomllib``.

Tables become ``[a.b]`` headers (scalars and arrays first, sub-tables after), floats are written with
``repr`` (the shortest text that reads back to the same double), strings as JSON strings (valid TOML
basic strings), arrays inline, a table inside an array as an inline table.
"""

from __future__ import annotations

import json
import math
import re

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def _key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else json.dumps(key)


def _value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + " }"
    raise ValueError(f"cannot write {value!r} ({type(value).__name__}) as TOML")


def _table(lines: list, path: tuple, table: dict) -> None:
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
    tables = {k: v for k, v in table.items() if isinstance(v, dict)}
    if path and (scalars or not tables):
        lines.append(("\n" if lines else "") + "[" + ".".join(_key(k) for k in path) + "]")
    lines += [f"{_key(k)} = {_value(v)}" for k, v in scalars.items()]
    for key, sub in tables.items():
        _table(lines, path + (key,), sub)


def dumps(data: dict) -> str:
    """The TOML text of ``data`` (nested dicts of numbers, strings, booleans and arrays)."""
    lines: list[str] = []
    _table(lines, (), data)
    return "\n".join(lines) + "\n"
