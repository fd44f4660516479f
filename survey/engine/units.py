"""Unit strings at the edges ("75 um", "30 deg", "1.8 kHz"): converted to SI once,
when a spec is read. Inside, everything is SI."""

from __future__ import annotations

import math
import re

__all__ = ["to_si"]

# SI unit of a parameter -> accepted unit spellings and their factor to SI.
_UNITS = {
    "m": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6, "nm": 1e-9},
    "rad": {"rad": 1.0, "deg": math.pi / 180, "°": math.pi / 180},
    "Hz": {"Hz": 1.0, "kHz": 1e3},
    "N/m": {"N/m": 1.0, "N/um": 1e6, "N/µm": 1e6, "N/mm": 1e3, "MN/m": 1e6, "GN/m": 1e9},
    "kg": {"kg": 1.0, "g": 1e-3},
    "N m": {"N m": 1.0, "Nm": 1.0, "N*m": 1.0, "N·m": 1.0, "kN m": 1e3},
    "1": {"": 1.0},
}
_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")


def to_si(value: str, unit: str) -> float:
    """Convert "<number> <unit>" to the SI unit `unit`; ValueError says what was expected."""
    match = _NUMBER.match(value)
    accepted = _UNITS.get(unit, {unit: 1.0})
    spelled = ", ".join(repr(u) for u in accepted if u) or "no unit"
    if match is None:
        raise ValueError(f"expected a number, optionally with a unit ({spelled})")
    number, suffix = match.groups()
    if suffix not in accepted:
        raise ValueError(f"unit {suffix!r} does not fit: expected {spelled}")
    return float(number) * accepted[suffix]
