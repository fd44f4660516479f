"""What a person reads: store values (SI) in the display unit the parameter and output
schemas declare, short axis labels, and parameter values given as unit strings.

The unit of a variable is, in order: the unit the spec wrote for that axis (a spec
that sweeps "3000 rpm" is plotted in rpm), the display unit of the parameter or the
output in its schema, and the variable's own SI unit. pint gives the factors
(`survey.gears.units.scale`).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..engine.outputs import output_display_unit
from ..engine.store.read import WRITTEN
from ..errors import InputError
from ..gears.schema import PARAMETERS, display_unit_of
from ..gears.units import scale, to_si

__all__ = [
    "LABEL",
    "display",
    "display_units",
    "display_value",
    "format_value",
    "short_label",
    "si_value",
    "unit_of",
]


def unit_of(name: str, units: str | None = None) -> str:
    """The display unit of variable `name` stored in SI `units` (the schema's; an
    `optimal_<parameter>` is shown as the parameter)."""
    units = units or "1"
    for key in (name, name.removeprefix("optimal_")):
        p = PARAMETERS.get(key)
        if p is not None and p.unit == units:
            return p.display_unit
    declared = output_display_unit(name)
    if declared is not None and declared[0] == units:
        return declared[1]
    return display_unit_of(units)


def display_units(da: xr.DataArray) -> tuple[str, str]:
    """(SI unit, display unit) of `da`: its spec's written unit first."""
    units = da.attrs.get("units", "1")
    return units, da.attrs.get(WRITTEN) or unit_of(str(da.name), units)


LABEL = "label"  # attr of a variable: its short name where it is not the store's


def display(da: xr.DataArray) -> tuple[np.ndarray, str]:
    """Values of `da` in its display unit, and the short label "name [unit]" (the
    LABEL attr, e.g. "peak sun_rotation_rms", instead of the name where given)."""
    units, shown = display_units(da)
    values = np.asarray(da.values, dtype=float) * scale(units, shown)
    return values, short_label(da.attrs.get(LABEL) or str(da.name), shown)


def display_value(value: float, units: str, name: str = "", shown: str = "") -> tuple[float, str]:
    """(value in `shown` or else the display unit of `name`, that unit) of an SI `value`."""
    shown = shown or unit_of(name, units)
    return float(value) * scale(units, shown), shown


def format_value(value, units: str, name: str = "", digits: int = 4, shown: str = "") -> str:
    """`value` (SI) as text in `shown` or else the display unit of `name`, e.g. "15 um";
    "NaN"."""
    if value is None or not np.isfinite(value):
        return "NaN"
    shown, unit = display_value(value, units, name, shown)
    return f"{shown:.{digits}g} {'' if unit == '1' else unit}".rstrip()


def short_label(name: str, unit: str) -> str:
    """ "name [unit]" with the name in words (no unit for a plain number)."""
    words = name.replace("_", " ")
    return words if unit in ("1", "") else f"{words} [{unit}]"


def si_value(key: str, value, units: str | None = None) -> float:
    """A parameter value of an analysis call in SI: a number as it is (SI), a string
    with a unit ("50 um", "3000 rpm") converted. InputError names the key, the value
    and the unit expected."""
    if not isinstance(value, str):
        return value
    units = units or (PARAMETERS[key].unit if key in PARAMETERS else "1")
    try:
        return to_si(value, units)[0]
    except ValueError as err:
        raise InputError(f"{key!r} = {value!r} is invalid: expected {err}") from None
