"""Local sensitivity (elasticities on the grid) and global sensitivity (SALib
indices of a sampled design)."""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from ..engine.store.read import SAMPLE
from ..spec.sampling import analyse
from .display import si_value

__all__ = ["elasticities", "global_sensitivity"]


def elasticities(da: xr.DataArray, at: dict, axes=None) -> xr.Dataset:
    """Elasticities (x / y) dy/dx of `da` at the grid point nearest `at`.

    Parameters
    ----------
    da : a survey variable
    at : {axis: value} of the point: a number (SI) or a string with a unit ("50 um",
        "3000 rpm"); axes not given must have length 1 or be in `axes`' complement
        only through `at`. InputError for a unit of the wrong kind, naming the axis.
    axes : axes to differentiate along (default: every numeric axis of length >= 3)

    Returns
    -------
    Dataset with "elasticity_<axis>" [1] for each axis: central differences of
    ln y against ln x between the neighbours of the point (one-sided at an
    edge), exact for a power law; with non-positive values, the linear
    difference (dy/dx) x / y.
    """
    at = {k: si_value(k, v, da[k].attrs.get("units") if k in da.coords else None)
          for k, v in at.items()}  # fmt: skip
    if axes is None:
        axes = [d for d in da.dims if da.sizes[d] >= 3 and np.issubdtype(da[d].dtype, np.number)]
    point = da.sel({k: v for k, v in at.items() if k in da.dims}, method="nearest")
    out = {}
    for axis in axes:
        coordinate = da[axis].values
        i = int(np.argmin(np.abs(coordinate - float(point[axis]))))
        lo, hi = max(i - 1, 0), min(i + 1, coordinate.size - 1)
        other = {k: v for k, v in at.items() if k in da.dims and k != axis}
        line = da.sel(other, method="nearest").compute()
        y_lo, y_hi, y0 = (float(line.isel({axis: j})) for j in (lo, hi, i))
        x_lo, x_hi, x0 = coordinate[lo], coordinate[hi], coordinate[i]
        if min(y_lo, y_hi, x_lo, x_hi) > 0:
            value = (np.log(y_hi) - np.log(y_lo)) / (np.log(x_hi) - np.log(x_lo))
        else:
            value = (y_hi - y_lo) / (x_hi - x_lo) * x0 / y0
        out[f"elasticity_{axis}"] = xr.DataArray(
            value, attrs={"units": "1", "long_name": f"elasticity to {axis}"}
        )
    return xr.Dataset(
        out,
        attrs={"variable": str(da.name), "at": json.dumps({k: float(v) for k, v in at.items()})},
    )


def global_sensitivity(ds: xr.Dataset, variable: str, seed: int = 0) -> xr.Dataset:
    """SALib indices of `variable` over the store's sampled design.

    `ds` must come from a spec with a [sample] table and `ds[variable]` must
    have the `sample` dimension only (select other axes first, e.g.
    ``ds.sel(mode=1)``). Returns S1, S1_conf, ST, ST_conf (Sobol) or mu,
    mu_star, sigma, mu_star_conf (Morris) along a "parameter" dimension.
    """
    settings = json.loads(ds.attrs.get("sampling", "{}") or "{}")
    if not settings:
        raise ValueError("the store has no sampled design: expected a spec with [sample]")
    da = ds[variable]
    if da.dims != (SAMPLE,):
        raise ValueError(
            f"{variable!r} has dims {da.dims}: expected only {SAMPLE!r} "
            "(select the other axes first)"
        )
    names = list(settings["bounds"])
    inputs = {name: ds[name].values for name in names}
    indices = analyse(settings["method"], settings["bounds"], inputs, da.values, seed=seed)
    return xr.Dataset(
        {k: ("parameter", v) for k, v in indices.items()},
        coords={"parameter": names},
        attrs={
            "variable": variable,
            "method": settings["method"],
            "units": da.attrs.get("units", "1"),
        },
    )
