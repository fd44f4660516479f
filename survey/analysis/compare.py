"""Static versus dynamic design rules: where STE, static deflection and the
dynamic response are smallest over the same relief axis."""

from __future__ import annotations

import xarray as xr

from survey.errors import ReportError

from .optima import optimum

__all__ = ["compare_stores", "ste_vs_dynamic"]


def ste_vs_dynamic(
    static: xr.Dataset,
    dynamic: xr.Dataset,
    axis: str = "sun_tpm_amount",
    dynamic_variable: str = "sun_rotation_peak",
) -> xr.Dataset:
    """Optimal relief by three criteria, side by side.

    Parameters
    ----------
    static : a `static` survey (ste_rms, sun_static_rms) over `axis`
    dynamic : a `perturbation` or `timedomain` survey over the same `axis`
    axis : the relief axis, e.g. "sun_tpm_amount" [m]
    dynamic_variable : the dynamic response to minimise

    Returns
    -------
    Dataset with a "criterion" dimension (ste_rms, sun_static_rms and the
    dynamic variable): "optimal_<axis>" and "value" (their own units in attrs
    of the inputs); the other axes of each input are kept.
    """
    rows = [
        optimum(static["ste_rms"], axis),
        optimum(static["sun_static_rms"], axis),
        optimum(dynamic[dynamic_variable], axis),
    ]
    names = ["ste_rms", "sun_static_rms", dynamic_variable]
    # Keep only what the three rows share: each store carries its own system quantities.
    combined = xr.concat(
        [r.drop_attrs() for r in rows],
        dim="criterion",
        join="outer",
        coords="minimal",
        compat="override",
    )
    combined = combined.assign_coords(criterion=names)
    combined[f"optimal_{axis}"].attrs = dict(static[axis].attrs)
    return combined


def compare_stores(
    static: xr.Dataset,
    dynamic: xr.Dataset,
    axis: str = "sun_tpm_amount",
    variable: str = "sun_rotation_peak",
) -> tuple[xr.Dataset, xr.DataArray, xr.Dataset]:
    """`ste_vs_dynamic` of two stores as `survey compare` draws it.

    The dynamic response of a sweep (mesh frequency or input speed) is its peak over
    the sweep; every other axis but `axis` is taken at its first value. Returns (the
    static store, the response, the `ste_vs_dynamic` table) along `axis`; ReportError
    when a store lacks `ste_rms`, `variable` or `axis`.
    """
    problems = [
        f"{label} store has no {name!r}"
        for label, ds, name in (
            ("static", static, "ste_rms"),
            ("dynamic", dynamic, variable),
            ("static", static, axis),
            ("dynamic", dynamic, axis),
        )
        if name not in ds.variables
    ]
    if problems:
        raise ReportError(
            f"{problems[0]}: expected a static store and a dynamic store over --axis {axis!r}"
        )
    response = dynamic[variable]
    for sweep in ("mesh_frequency", "input_speed"):  # a sweep: its peak is the response
        if sweep in response.dims:
            response = response.max(sweep).assign_attrs(response.attrs)
    static = static.isel({d: 0 for d in static.dims if d != axis and d != "block"})
    response = response.isel({d: 0 for d in response.dims if d != axis})
    table = ste_vs_dynamic(static, response.to_dataset(name=variable), axis, variable)
    return static, response, table
