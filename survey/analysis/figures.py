"""Figures of survey results (matplotlib), with axes in the units people read: the
display units of the parameter and output schemas (um for deflections and relief, deg
for angles, Hz for frequencies, rpm for speeds, kN for forces), or the unit the spec
wrote an axis in. Labels are short ("sun rotation peak [um]"); every figure has a title.

Every function returns the Figure; `save` writes a PNG.
"""

from __future__ import annotations

import textwrap

import matplotlib

matplotlib.use("Agg")  # files, no screen: surveys run on servers and in CI

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from ..gears.units import scale  # noqa: E402
from .display import LABEL, display, display_units, short_label  # noqa: E402
from .optima import optimum  # noqa: E402
from .sweeps import sweep_axis  # noqa: E402

__all__ = [
    "display",
    "plot_map",
    "plot_response",
    "plot_sensitivity",
    "plot_ste_vs_dynamic",
    "plot_sweep",
    "save",
]


def _short(label: str, width: int = 60) -> str:
    """`label` wrapped onto lines of about `width` characters, never cut: the unit
    "[...]" stays whole on the last line."""
    name, bracket, unit = label.rpartition(" [")
    if not bracket:
        name, unit = label, ""
    lines = textwrap.wrap(name, width, break_long_words=False) or [""]
    if unit:
        tail = f"[{unit}"
        if len(lines[-1]) + 1 + len(tail) <= width:
            lines[-1] += " " + tail
        else:
            lines.append(tail)
    return "\n".join(lines)


def _name(da: xr.DataArray) -> str:
    return str(da.attrs.get(LABEL) or da.name).replace("_", " ")


def _title(ax, text: str) -> None:
    """`text` as the title, wrapped to the axes, unless the caller gave one already
    (the report's names the fixed values as well)."""
    if not ax.get_title():
        ax.set_title(textwrap.fill(text, 70, break_long_words=False), fontsize="medium")


def _mark_minimum(ax, xs, ys, color, edge: bool, **style) -> bool:
    """The minimum as a filled marker, or hollow where it lies on the grid's edge (the
    true minimum may lie beyond it); True for a hollow one (`_edge_legend` says so)."""
    i = int(np.nanargmin(ys))
    on_edge = edge and i in (0, len(xs) - 1)
    ax.plot(xs[i], ys[i], color=color, mfc="none" if on_edge else color, clip_on=False, **style)
    return on_edge


_EDGE = "minimum on grid edge (hollow)"


def _edge_legend(ax, on_edge: bool, **style) -> None:
    """One legend entry for every hollow minimum of `ax` (a label per marker would
    overlap its neighbours and run outside the axes)."""
    if on_edge:
        ax.plot([], [], color="gray", mfc="none", ls="none", label=_EDGE, **style)


def _hue_label(da: xr.DataArray, value) -> str:
    if not np.issubdtype(np.asarray(value).dtype, np.number):
        return f"{da.name} = {value}"
    units, shown = display_units(da)
    text = f"{float(value) * scale(units, shown):g}"
    return f"{da.name} = {text} {'' if shown == '1' else shown}".rstrip()


def plot_response(
    da: xr.DataArray, x: str, hue: str | None = None, ax=None, mark_minimum: bool = True
):
    """Response against one axis, one line per value of `hue`; minima marked."""
    fig, ax = _axes(ax)
    lines = [da] if hue is None else [da.sel({hue: v}) for v in da[hue].values]
    edge = False
    for line in lines:
        line = line.compute().squeeze()
        xs, xlabel = display(line[x])
        ys, ylabel = display(line)
        label = None if hue is None else _hue_label(da[hue], line[hue].values)
        (artist,) = ax.plot(xs, ys, label=label)
        if mark_minimum and np.isfinite(ys).any():
            edge |= _mark_minimum(ax, xs, ys, artist.get_color(), True, marker="o", ms=5)
    ax.set_ylabel(_short(ylabel))
    _edge_legend(ax, edge, marker="o", ms=5)
    if hue is not None or edge:
        ax.legend(fontsize="small", loc="best")
    ax.set_xlabel(_short(xlabel, 70))
    ax.grid(alpha=0.3)
    _title(ax, f"{_name(da)} against {x.replace('_', ' ')}")
    return fig


def plot_map(da: xr.DataArray, x: str, y: str, ax=None, levels: int = 20):
    """Filled contours of `da` over (x, y) with its minimum marked."""
    fig, ax = _axes(ax)
    da = da.compute().transpose(y, x)
    xs, xlabel = display(da[x])
    ys, ylabel = display(da[y])
    zs, zlabel = display(da)
    contour = ax.contourf(xs, ys, zs, levels=levels, cmap="viridis")
    fig.colorbar(contour, ax=ax, label=_short(zlabel, 45))
    best = optimum(da, [x, y])
    bx, _ = display(best[f"optimal_{x}"])
    by, _ = display(best[f"optimal_{y}"])
    on_edge = any(
        float(best[f"optimal_{a}"]) in (float(da[a][0]), float(da[a][-1])) for a in (x, y)
    )
    label = "minimum (on grid edge)" if on_edge else "minimum"
    # unclipped: a minimum in a corner of the grid stays whole
    ax.plot(bx, by, marker="*", color="red", ms=14, ls="none", label=label, clip_on=False)
    ax.legend(fontsize="small", loc="best")
    ax.set_xlabel(_short(xlabel, 70))
    ax.set_ylabel(_short(ylabel))
    _title(ax, f"{_name(da)} over {x.replace('_', ' ')} and {y.replace('_', ' ')}")
    return fig


def plot_sweep(
    ds: xr.Dataset, variable: str = "sun_rotation_rms", hue: str | None = None, ax=None
):
    """Time-domain sweep (markers) and the perturbation solution along the same sweep
    (dashed), against the sweep's axis: mesh frequency, or input speed in the unit
    the spec wrote it in."""
    fig, ax = _axes(ax)
    da = ds[variable]
    x = sweep_axis(da) or "mesh_frequency"
    prediction = ds.get(f"perturbation_{variable}")
    keys = [None] if hue is None else list(da[hue].values)
    for key in keys:
        line = da if key is None else da.sel({hue: key})
        xs, xlabel = display(line[x])
        ys, ylabel = display(line.compute())
        label = "time domain" if key is None else _hue_label(da[hue], key)
        (artist,) = ax.plot(xs, ys, ".-", ms=3, lw=0.8, label=label)
        if prediction is not None:
            p = prediction if key is None else prediction.sel({hue: key})
            ps, _ = display(p.compute())
            ax.plot(
                xs,
                ps,
                "--",
                color=artist.get_color(),
                lw=1.2,
                label=None if key is not None else "perturbation (Eq. 28)",
            )
    if prediction is not None and hue is not None:  # say once what the line styles mean
        ax.plot([], [], ".-", color="gray", label="time domain")
        ax.plot([], [], "--", color="gray", label="perturbation (Eq. 28)")
    ax.set_xlabel(_short(xlabel, 70))
    ax.set_ylabel(_short(ylabel))
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    _title(ax, f"{_name(da)} in a sweep of {x.replace('_', ' ')}")
    return fig


def plot_ste_vs_dynamic(static: xr.Dataset, dynamic: xr.DataArray, axis: str = "sun_tpm_amount"):
    """STE RMS and static sun deflection (left axis) and a dynamic response (right
    axis) against the same relief axis, each minimum marked."""
    fig, left = _axes(None)
    right = left.twinx()
    edge = False
    for name, style in (("ste_rms", "-"), ("sun_static_rms", "-.")):
        da = static[name].compute()
        xs, xlabel = display(da[axis])
        ys, _ = display(da)
        (artist,) = left.plot(xs, ys, style, color="tab:blue", label=name.replace("_", " "))
        edge |= _mark_minimum(left, xs, ys, artist.get_color(), True, marker="o")
    static_unit = display_units(static["ste_rms"])[1]
    da = dynamic.compute()
    xs, _ = display(da[axis])
    ys, dlabel = display(da)
    right.plot(xs, ys, "--", color="tab:red", label=str(da.name).replace("_", " "))
    edge |= _mark_minimum(right, xs, ys, "tab:red", True, marker="o")
    _edge_legend(left, edge, marker="o")
    left.set_xlabel(_short(xlabel, 70))
    left.set_ylabel(short_label("static RMS", static_unit), color="tab:blue")
    right.set_ylabel(_short(dlabel, 45), color="tab:red")
    handles = left.get_legend_handles_labels()
    more = right.get_legend_handles_labels()
    left.legend(handles[0] + more[0], handles[1] + more[1], fontsize="small")
    left.grid(alpha=0.3)
    _title(left, f"static criteria and {_name(da)} against {axis.replace('_', ' ')}")
    return fig


def plot_sensitivity(indices: xr.Dataset, ax=None):
    """Bars of Sobol S1 and ST (with confidence) or Morris mu* and sigma per parameter."""
    fig, ax = _axes(ax)
    pairs = ("S1", "ST") if "S1" in indices else ("mu_star", "sigma")
    # Morris indices have the variable's unit: shown in its display unit (Sobol's are 1)
    variable, units = indices.attrs.get("variable", ""), indices.attrs.get("units", "1")
    unit = display_units(xr.DataArray(0.0, name=variable, attrs={"units": units}))[1]
    factor = 1.0 if pairs[0] == "S1" else scale(units, unit)
    names = [str(p) for p in indices.parameter.values]
    x = np.arange(len(names))
    for k, key in enumerate(pairs):
        conf = indices.get(f"{key}_conf")
        ax.bar(
            x + (k - 0.5) * 0.38,
            indices[key].values * factor,
            0.38,
            label=key,
            yerr=None if conf is None else conf.values * factor,
            capsize=3,
        )
    ax.set_xticks(x, names, rotation=20, ha="right")
    ax.set_xlabel("sampled parameter")
    ax.set_ylabel("Sobol index" if pairs[0] == "S1" else short_label("Morris index", unit))
    ax.set_title(
        f"{indices.attrs.get('method', '')}: {indices.attrs.get('variable', '')}",
        fontsize="medium",
    )
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3, axis="y")
    return fig


def save(fig, path) -> None:
    """Write `fig` as a PNG and close it."""
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def _axes(ax):
    if ax is not None:
        return ax.figure, ax
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    return fig, ax
