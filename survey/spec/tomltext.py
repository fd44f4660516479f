"""Writing a spec given as a dict as TOML text, key order kept.

The order of `[grid]` is the order of the survey's axes, so every table's entries
are written inline in the dict's order (a general TOML writer moves nested tables
after plain values, which would reorder the axes).
"""

from __future__ import annotations

import json
import math
import re

import numpy as np

__all__ = ["dumps"]

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def dumps(content: dict) -> str:
    """TOML text of `content`: plain values first, then one [table] per dict value.

    Numpy scalars and arrays are written as their Python values. Raises TypeError for a
    value TOML cannot hold (None, objects).
    """
    lines = [f"{_key(k)} = {_value(v)}" for k, v in content.items() if not isinstance(v, dict)]
    for key, table in content.items():
        if isinstance(table, dict):
            lines += ["", f"[{_key(key)}]"]
            lines += [f"{_key(k)} = {_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _key(key) -> str:
    if not isinstance(key, str):
        raise TypeError(f"key {key!r} is not a string")
    return key if _BARE.match(key) else json.dumps(key)


def _value(value) -> str:
    if isinstance(value, np.generic | np.ndarray):  # a numpy scalar or array: its Python value
        return _value(value.tolist())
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
        # A JSON string is a TOML basic string, written in UTF-8 as it is: TOML has no
        # surrogate-pair escapes for characters beyond the BMP (an emoji), and DEL must
        # be escaped.
        return json.dumps(value, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"{value!r} ({type(value).__name__}) has no TOML form")
