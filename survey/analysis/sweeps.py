"""What a time-domain sweep tells a reader: each case's peak over the sweep, the mesh
frequency (and speed) where it lies, and the mesh-frequency band with contact loss."""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..gears.names import SPEED_AXES

__all__ = ["BOOKKEEPING", "contact_loss_bands", "of_interest", "sweep_axis", "sweep_peaks"]

# Outputs that describe the run or the contact, not a response to lower: never optimised,
# never a peak table (contact loss appears as the band of each case instead).
BOOKKEEPING = ("cycles_used", "contact_loss", "pair_contact_loss", "point_status")


def sweep_axis(da: xr.DataArray) -> str | None:
    """The sweep axis of `da` (`mesh_frequency` or `input_speed`), or None."""
    return next((a for a in SPEED_AXES if a in da.dims), None)


def of_interest(ds: xr.Dataset, variable: str) -> bool:
    """True for a response worth a peak table: not bookkeeping, not the perturbation
    twin of a time-domain output (drawn beside it) and not identically zero or NaN."""
    if variable in BOOKKEEPING or variable.startswith("perturbation_"):
        return False
    values = ds[variable].values
    return bool(np.any(np.nan_to_num(values) != 0))


def sweep_peaks(ds: xr.Dataset, variable: str) -> xr.Dataset:
    """The largest value of `variable` over the sweep and where it lies.

    Returns
    -------
    Dataset over every other axis of `variable` (the cases) with "peak" (units of
    `variable`), "mesh_frequency" of the peak [Hz], "input_speed" [rad/s] where the sweep
    is along the input speed, and "at_end" (True where the peak lies on the first or last
    point of the sweep: the resonance may lie beyond it). NaN where every point is NaN.
    """
    da = ds[variable].compute()
    axis = sweep_axis(da)
    if axis is None:
        raise ValueError(f"variable {variable!r} has no sweep axis: expected one of {SPEED_AXES}")
    empty = da.isnull().all(axis)
    index = da.fillna(-np.inf).argmax(axis)
    out = {"peak": da.max(axis, skipna=True).where(~empty)}
    out["peak"].attrs = dict(da.attrs)
    out["at_end"] = index.isin([0, da.sizes[axis] - 1]) & ~empty
    sweep = ds[axis].isel({axis: index}).where(~empty)
    out[axis] = sweep.drop_vars(axis, errors="ignore").assign_attrs(ds[axis].attrs)
    if axis != "mesh_frequency" and "mesh_frequency" in ds:
        f = ds["mesh_frequency"].isel({axis: index}).where(~empty)
        out["mesh_frequency"] = f.drop_vars(axis, errors="ignore").assign_attrs(
            ds["mesh_frequency"].attrs
        )
    return xr.Dataset(out)


def contact_loss_bands(ds: xr.Dataset) -> xr.DataArray | None:
    """Per case, the mesh-frequency ranges [Hz] where `contact_loss` > 0, as text
    ("1935-1675 Hz", several joined by ", ") or "none"; None without `contact_loss`.

    The ranges are in the order of the sweep (a downward sweep gives the upper end
    first), each from its first to its last point with contact loss.
    """
    if "contact_loss" not in ds or sweep_axis(ds["contact_loss"]) is None:
        return None
    loss = ds["contact_loss"].compute()
    axis = sweep_axis(loss)
    frequency = ds["mesh_frequency"].broadcast_like(loss).transpose(*loss.dims)
    frequency = np.moveaxis(frequency.values, loss.dims.index(axis), -1)
    lost = np.moveaxis(loss.values > 0, loss.dims.index(axis), -1)
    text = np.empty(lost.shape[:-1], dtype=object)
    for case in np.ndindex(text.shape):
        runs, edges = [], np.flatnonzero(np.diff(np.r_[0, lost[case].astype(int), 0]))
        for start, stop in zip(edges[::2], edges[1::2] - 1, strict=True):
            f0, f1 = frequency[case][start], frequency[case][stop]
            runs.append(f"{f0:.6g} Hz" if start == stop else f"{f0:.6g}-{f1:.6g} Hz")
        text[case] = ", ".join(runs) or "none"
    dims = [d for d in loss.dims if d != axis]
    return xr.DataArray(text, dims=dims, coords={d: loss[d] for d in dims})
