"""Optima of a survey variable over chosen axes, the other axes kept."""

from __future__ import annotations

import numpy as np
import xarray as xr

__all__ = ["optimum"]


def optimum(da: xr.DataArray, over, kind: str = "min") -> xr.Dataset:
    """The minimum (or maximum) of `da` over the axes `over`, and where it lies.

    Parameters
    ----------
    da : a survey variable (NaN points are ignored)
    over : axis name or list of axis names to optimise over
    kind : "min" or "max"

    Returns
    -------
    Dataset with "value" (units of `da`) and "optimal_<axis>" for each axis in
    `over` (units of that axis), over the remaining axes. Where every point is
    NaN the value and the location are NaN.
    """
    over = [over] if isinstance(over, str) else list(over)
    missing = [a for a in over if a not in da.dims]
    if missing:
        raise ValueError(
            f"axis {missing[0]!r} is not a dimension of {da.name!r}: expected one "
            f"of {list(da.dims)}"
        )
    if kind not in ("min", "max"):
        raise ValueError(f"kind {kind!r} is unknown: expected 'min' or 'max'")
    da = da.compute()
    stacked = da.stack(__point__=over)
    fill = np.inf if kind == "min" else -np.inf
    filled = stacked.fillna(fill)
    index = filled.argmin("__point__") if kind == "min" else filled.argmax("__point__")
    empty = stacked.isnull().all("__point__")
    value = stacked.isel(__point__=index).where(~empty)
    out = {"value": value.drop_vars(["__point__", *over], errors="ignore")}
    out["value"].attrs = dict(da.attrs)
    for axis in over:
        location = stacked[axis].isel(__point__=index).where(~empty)
        location = location.drop_vars(["__point__", *over], errors="ignore")
        location.attrs = dict(da[axis].attrs)
        out[f"optimal_{axis}"] = location
    return xr.Dataset(out, attrs={"variable": str(da.name), "kind": kind, "over": over})
