"""The `[duty_cycle]` spec table (docs/spec.md): load cases of torque and input speed
with their shares of the operating time, and how outputs combine over them.

Every problem raises SpecError naming the key, the value and what was expected.
"""

from __future__ import annotations

import math

import numpy as np

from ..engine.outputs import DUTY_RULES
from ..errors import SpecError

__all__ = ["COMBINE", "LOAD_CASE", "combine", "combined_name", "parse_duty_cycle"]

LOAD_CASE = "load_case"
_KEYS = ("torque", "input_speed", "share")
MAX_LOAD_CASES = 1000  # each load case is a time-domain integration of every point


def parse_duty_cycle(table, method: str, convert) -> dict:
    """[duty_cycle] -> {"torque" [N m], "input_speed" [rad/s], "share" [1]} arrays along
    `load_case`, shares normalised to sum to 1 ({} without the table).

    convert(name, value) -> SI value: the spec's own conversion and rule check of a
    parameter (raises SpecError naming it).
    """
    if table is None:
        return {}
    if not isinstance(table, dict):
        raise SpecError(f"key 'duty_cycle' = {table!r} is invalid: expected a table [duty_cycle]")
    if method != "timedomain":
        raise SpecError(
            f"[duty_cycle] does not apply to method {method!r}: expected method "
            "'timedomain' (a load case is an operating point: torque and input speed)"
        )
    _check_lists(table)
    out = {
        key: np.array([convert(key, v) for v in table[key]], dtype=float)
        for key in ("torque", "input_speed")
    }
    out["share"] = _shares(table["share"])
    return out


def _check_lists(table: dict) -> None:
    """Exactly the keys torque, input_speed and share, lists of one length (the load
    cases), at most MAX_LOAD_CASES."""
    unknown = sorted(set(table) - set(_KEYS))
    if unknown:
        raise SpecError(f"[duty_cycle] key {unknown[0]!r} is unknown: expected {list(_KEYS)}")
    for key in _KEYS:
        if key not in table:
            raise SpecError(f"[duty_cycle] key {key!r} is missing: expected a list per load case")
        value = table[key]
        if not isinstance(value, list) or not value:
            raise SpecError(
                f"[duty_cycle] {key} = {value!r} is invalid: expected a non-empty list "
                "(one value per load case)"
            )
    lengths = {key: len(table[key]) for key in _KEYS}
    if len(set(lengths.values())) > 1:
        raise SpecError(
            f"[duty_cycle] lists have lengths {lengths}: expected torque, input_speed and "
            "share of equal length (one entry per load case)"
        )
    if lengths["share"] > MAX_LOAD_CASES:
        raise SpecError(
            f"[duty_cycle] has {lengths['share']} load cases: expected at most {MAX_LOAD_CASES}"
        )


def _shares(values: list) -> np.ndarray:
    """The shares of the operating time, normalised to sum to 1."""
    for v in values:
        if (
            isinstance(v, bool)
            or not isinstance(v, int | float)
            or not (math.isfinite(v) and v > 0)
        ):
            raise SpecError(
                f"[duty_cycle] share = {v!r} is invalid: expected a number > 0 (a share of "
                "the operating time: fractions, percent or hours; normalised to sum to 1)"
            )
    shares = [float(v) for v in values]
    return np.array(shares) / math.fsum(shares)


# How each output combines over the load cases (docs/spec.md, Duty cycle), declared in
# the output schema: "rms": sqrt(sum_i s_i x_i^2); "max": max_i x_i; "mean": sum_i s_i x_i.
COMBINE = DUTY_RULES
RULE_TEXT = {
    "rms": "root of the share-weighted mean square over the load cases",
    "max": "largest over the load cases",
    "mean": "share-weighted mean over the load cases",
}


def combined_name(name: str) -> str:
    return f"duty_{name}"


def combine(name: str, values: np.ndarray, share: np.ndarray) -> np.ndarray:
    """The duty-cycle value of output `name` from `values` with load cases along axis 0
    and `share` (load cases,) summing to 1; NaN where any load case is NaN."""
    rule = COMBINE[name]
    weights = np.reshape(share, (-1,) + (1,) * (values.ndim - 1))
    if rule == "max":
        return np.max(values, axis=0)
    if rule == "mean":
        return np.sum(weights * values, axis=0)
    return np.sqrt(np.sum(weights * values**2, axis=0))
