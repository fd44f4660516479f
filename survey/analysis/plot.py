"""One figure of a store variable, as `survey plot` draws it: the variable at fixed
values of some axes, against one axis (lines per value of a second) or as a map over
two (docs/cli.md)."""

from __future__ import annotations

import xarray as xr

from survey.errors import ReportError

from .display import si_value
from .figures import plot_map, plot_response, plot_sweep
from .sweeps import sweep_axis

__all__ = ["plot_variable", "selection"]


def selection(ds: xr.Dataset, variable: str, items: list[str]) -> dict[str, float]:
    """{axis: value [SI]} of `items` "AXIS=VALUE", the value a number in SI or a number
    with a unit ("15 um", "3000 rpm"); ReportError naming a bad item."""
    out = {}
    for item in items:
        axis, _, value = item.partition("=")
        if axis not in ds.dims or not value:
            raise ReportError(
                f"--sel {item!r} is invalid: expected AXIS=VALUE with AXIS "
                f"one of {list(ds[variable].dims)}"
            )
        try:
            out[axis] = float(value)
        except ValueError:
            out[axis] = _with_unit(ds, item, axis, value)
    return out


def _with_unit(ds: xr.Dataset, item: str, axis: str, value: str) -> float:
    units = ds[axis].attrs.get("units", "1")
    try:
        return si_value(axis, value, units)
    except ValueError:
        raise ReportError(
            f"--sel {item!r} is invalid: expected a number (SI) or a number with a unit "
            f"of {units!r} after '='"
        ) from None


def _axes(da: xr.DataArray, variable: str, x, y, hue) -> str:
    """The horizontal axis (`x`, else the first long axis not `hue`); ReportError for an
    axis `da` does not have, one named twice or nothing to plot against."""
    for name in (x, y, hue):
        if name is not None and name not in da.dims:
            raise ReportError(
                f"axis {name!r} is not a dimension of {variable!r}: "
                f"expected one of {list(da.dims)}"
            )
    x = x or next((d for d in da.dims if da.sizes[d] > 1 and d != hue), None)
    named = [(o, a) for o, a in (("--x", x), ("--y", y), ("--hue", hue)) if a]
    for i, (option, axis) in enumerate(named):
        other = next((o for o, a in named[:i] if a == axis), None)
        if other is not None:
            raise ReportError(
                f"{other} and {option} both name axis {axis!r}: expected distinct axes"
            )
    if x is None:
        raise ReportError(
            f"{variable!r} has no axis with more than one value: "
            "expected a survey with a grid axis to plot against"
        )
    return x


def plot_variable(ds: xr.Dataset, variable: str, x=None, y=None, hue=None, sel=()):
    """The figure of `variable` of store `ds`.

    Parameters
    ----------
    ds : a survey store
    variable : the output to draw
    x, y, hue : the horizontal axis (default: the first axis of more than one value),
        a second axis for a contour map, an axis with one line per value
    sel : "AXIS=VALUE" items fixing axes at their nearest value (SI, or with a unit)

    Returns
    -------
    The matplotlib figure. The axes not drawn are taken at their first value; a sweep
    output drawn against another axis is its peak over the sweep; a time-domain RMS
    along the sweep is drawn beside its perturbation twin when the store has it.
    ReportError for a variable, axis or selection the store does not have.
    """
    if variable not in ds:
        raise ReportError(
            f"VARIABLE {variable!r} is not in the store: expected one of "
            f"{sorted(v for v in ds.data_vars if 'block' not in ds[v].dims)}"
        )
    chosen = selection(ds, variable, sel)
    da = ds[variable].sel(chosen, method="nearest") if chosen else ds[variable]
    x = _axes(da, variable, x, y, hue)
    keep = [d for d in (x, y, hue) if d]
    # a time-domain output runs along its speed sweep (mesh frequency or input speed)
    sweep = sweep_axis(da) if ds.attrs.get("method") == "timedomain" else None
    if sweep is not None and sweep not in keep:
        # a sweep output drawn against another axis is its peak over the sweep (a
        # dynamic Harris map), never the sweep's first point
        long_name = "peak over the sweep of " + da.attrs.get("long_name", variable)
        label = f"peak {variable}"  # the figure's short name
        da = da.max(sweep).assign_attrs(da.attrs, long_name=long_name, label=label)
    da = da.isel({d: 0 for d in da.dims if d not in keep})
    twin = f"perturbation_{variable}"
    if variable.endswith("_rms") and twin in ds and x == sweep:
        both = ds[[variable, twin]]
        both = both.sel(chosen, method="nearest") if chosen else both
        both = both.isel({d: 0 for d in both[variable].dims if d not in keep})
        return plot_sweep(both, variable, hue)
    if y:
        return plot_map(da, x, y)
    return plot_response(da, x, hue)
