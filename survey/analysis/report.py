"""`survey report`: a folder of PNGs and a short markdown summary of a store."""

from __future__ import annotations

import itertools
import json
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import xarray as xr

from ..engine.store.read import (
    FINISHED,
    SAMPLE,
    WRITTEN,
    open_store,
    reading,
    with_written_units,
)
from ..gears.mesh_orders import NOT_EXCITED
from ..gears.names import RELIEF_AMOUNTS, RELIEF_STARTS, SPEED_AXES
from ..gears.schema import PARAMETERS
from .display import format_value
from .figures import plot_map, plot_response, plot_sensitivity, plot_sweep, save
from .optima import optimum
from .sensitivity import global_sensitivity
from .sweeps import contact_loss_bands, of_interest, sweep_axis, sweep_peaks

__all__ = [
    "RELIEF_AXES",
    "output_variables",
    "report",
]

RELIEF_AXES = (*RELIEF_AMOUNTS, *RELIEF_STARTS)  # the amounts first
# properties of the resonance, not responses to minimise or draw
_PROPERTIES = ("natural_frequency", "resonant_mesh_frequency", "phasing_cancelled", "excited")
_MAX_LINES = 8
_MAX_ROWS = 24
_MAX_FIGURES = 48  # per variable; further combinations are listed in summary.md


def output_variables(ds: xr.Dataset) -> list[str]:
    """Result variables (not the status and block bookkeeping)."""
    return [
        n
        for n, v in ds.data_vars.items()
        if "block" not in v.dims
        and n != "point_status"
        and v.dtype.kind == "f"
        and v.attrs.get("role") != "system"  # the resolved gear, not a result
    ]


def _fmt(value, units, name="", shown="") -> str:
    """An SI value as text in `shown` or the display unit of variable `name`."""
    return format_value(value, units, name, shown=shown)


def _cell(value, units) -> str:
    """A coordinate value for a table: numbers in display units (the unit its spec
    wrote, where it wrote one), names as they are."""
    if not np.issubdtype(value.dtype, np.number):
        return str(value.values)
    return _fmt(float(value), units, str(value.name), value.attrs.get(WRITTEN, ""))


def _plot_axes(da):
    """(x, hue, map_axes): the longest numeric axis along x and the next short axis as
    lines, or a map for two long numeric axes; every other axis is faceted."""
    axes = sorted(
        (d for d in da.dims if d not in (SAMPLE, "mode_index") and da.sizes[d] > 1),
        key=lambda d: -da.sizes[d],
    )
    numeric = [d for d in axes if np.issubdtype(da[d].dtype, np.number)]  # not `system`
    if len(numeric) >= 2 and da.sizes[numeric[1]] >= 10:
        return None, None, numeric[:2]
    x = numeric[0] if numeric else None
    hue = next((d for d in axes if d != x and da.sizes[d] <= _MAX_LINES), None)
    return x, hue, None


def _facets(da, keep):
    """(selection, part) for every combination of the axes of `da` not in `keep`, up
    to _MAX_FIGURES; the combinations left out are returned as well, to be listed."""
    rest = [d for d in da.dims if d not in keep and d != "mode_index"]
    combos = list(itertools.product(*(range(da.sizes[d]) for d in rest)))
    shown = [dict(zip(rest, c, strict=True)) for c in combos[:_MAX_FIGURES]]
    left = [dict(zip(rest, c, strict=True)) for c in combos[_MAX_FIGURES:]]
    return [(sel, da.isel(sel)) for sel in shown], left


def _value_text(coord) -> str:
    """`name = value unit` of a scalar coordinate, in display units."""
    value = coord.values
    if not np.issubdtype(value.dtype, np.number):
        return f"{coord.name} {value}" if coord.name == "system" else f"{coord.name} = {value}"
    return f"{coord.name} = {_fmt(float(value), coord.attrs.get('units', '1'), coord.name)}"


def _spec_parameter(ds, name):
    """A fixed value of the spec's [parameters] (or the schema default), or None."""
    try:
        raw = tomllib.loads(ds.attrs.get("spec_text", ""))
    except tomllib.TOMLDecodeError:
        return None
    value = raw.get("parameters", {}).get(name)
    if value is None and name in PARAMETERS:
        value = PARAMETERS[name].default
    return value if isinstance(value, int | float) else None


def _title(ds, part, plotted) -> str:
    """System, torque, damping, mode and the fixed value of every other axis of `part`
    (a facet: every axis not in `plotted` is a scalar coordinate)."""
    fixed = [d for d in part.coords if d in ds.dims and d not in plotted and part[d].ndim == 0]
    parts = []
    if "system" not in fixed and "system" not in plotted:
        parts.append(f"system {ds.attrs.get('system')}")
    for name in ("torque", "damping_ratio"):
        if name in fixed or name in plotted or name not in ds:
            continue
        value = ds[name]
        if "system" in value.dims:
            if "system" not in part.coords or part["system"].ndim != 0:
                continue
            value = value.sel(system=part["system"].values)
        if value.ndim:  # a [sample] bound: it varies along the rows, so give its bounds
            bounds = json.loads(ds.attrs.get("sampling", "{}")).get("bounds", {}).get(name)
            low, high = bounds or (float(value.min()), float(value.max()))
            unit = value.attrs.get("units", "1")
            low, high = _fmt(low, unit, name), _fmt(high, unit, name)
            parts.append(f"{name} sampled from {low} to {high}")
            continue
        parts.append(f"{name} = {_fmt(float(value), value.attrs.get('units', '1'), name)}")
    method = ds.attrs.get("method")
    if method == "perturbation" and "mode" not in fixed and "mode" not in plotted:
        parts.append(f"mode = {_spec_parameter(ds, 'mode')}")
    parts += [_value_text(part[d]) for d in fixed]
    if method == "perturbation" and "mesh_order" not in fixed and "mesh_order" not in plotted:
        parts.append(f"mesh order {_spec_parameter(ds, 'mesh_order')}")
    return textwrap.fill(", ".join(parts), 80, break_long_words=False)


def _suffix(part, selection) -> str:
    return "".join(f"_{d}{part[d].values}" for d in selection)


def _layout(ds, variable) -> tuple[str, list[str], str] | None:
    """How `variable` is drawn: (kind, the axes each figure keeps, what it shows), kind
    one of "sensitivity" (sampled rows), "sweep" (a time-domain sweep), "map" (two long
    numeric axes) and "response"; None without a numeric axis to draw along."""
    da = ds[variable]
    if SAMPLE in da.dims:
        return "sensitivity", [SAMPLE], f"global sensitivity of {variable}"
    axis = sweep_axis(da) if ds.attrs.get("method") == "timedomain" else None
    if axis is not None:
        hue = next((d for d in da.dims if d != axis and da.sizes[d] <= _MAX_LINES), None)
        twin = " (time domain and perturbation)" if f"perturbation_{variable}" in ds else ""
        what = f"{variable} against {axis.replace('_', ' ')}{twin}"
        return "sweep", [axis] + ([hue] if hue else []), what
    x, hue, map_axes = _plot_axes(da)
    if map_axes:
        return "map", map_axes, f"map of {variable} over {' and '.join(map_axes)}, minimum starred"
    if x is None:
        return None
    what = f"{variable} against {x}" + (f", one line per {hue}" if hue else "")
    return "response", [x] + ([hue] if hue else []), what


def _figure(ds, variable, kind, keep, selection, part):
    """(figure, file name) of the facet `part` (at `selection`) of a `_layout`."""
    suffix = _suffix(part, selection)
    hue = keep[1] if len(keep) > 1 else None
    if kind == "sensitivity":
        indices = global_sensitivity(ds.isel(selection), variable)
        return plot_sensitivity(indices), f"{variable}_sensitivity{suffix}.png"
    if kind == "sweep":
        twin = f"perturbation_{variable}"
        subset = ds[[variable, twin]] if twin in ds else ds[[variable]]
        fig = plot_sweep(subset.isel(selection), variable, hue)
    elif kind == "map":
        fig = plot_map(part, *keep)
    else:
        fig = plot_response(part, keep[0], hue)
    return fig, f"{variable}{suffix}.png"


def _caption(fig, ds, what, title) -> None:
    """What is drawn, then where (`title`); a partial store's note above."""
    heading = textwrap.fill(what, 64, break_long_words=False)
    fig.axes[0].set_title(f"{heading}\n{title}", fontsize="small")
    if "partial" in ds.attrs:  # never let a figure of a subset pass for the whole
        fig.suptitle(ds.attrs["partial"], color="tab:red")


def _not_drawn(da, variable, left) -> tuple[str, str, str]:
    """The entry listing the combinations beyond _MAX_FIGURES (no file, no title)."""
    listed = "; ".join(
        ", ".join(_value_text(da[d].isel({d: i})) for d, i in sel.items()) for sel in left
    )
    return ("", f"{variable}: {len(left)} more combinations not drawn: {listed}", "")


def _draw(ds, variable, out: Path) -> list[tuple[str, str, str]]:
    """The figures of one variable: every combination of the axes not drawn gets its
    own figure, titled with its values."""
    layout = _layout(ds, variable)
    if layout is None:
        return []
    kind, keep, what = layout
    facets, left = _facets(ds[variable], keep)
    made = []
    for selection, part in facets:
        fig, name = _figure(ds, variable, kind, keep, selection, part)
        title = _title(ds, part, keep)
        _caption(fig, ds, what, title)
        save(fig, out / name)
        made.append((name, what, title))
    if left:
        made.append(_not_drawn(ds[variable], variable, left))
    return made


def _figures(ds, out: Path) -> list[tuple[str, str, str]]:
    made = []
    grid = set(ds["point_status"].dims)
    for variable in output_variables(ds):
        if variable.startswith("perturbation_") or variable in _PROPERTIES:
            continue  # drawn with its time-domain twin / a property (the modes table)
        if ds.attrs.get("method") == "timedomain" and (
            not of_interest(ds, variable) or not set(ds[variable].dims) <= grid
        ):
            continue  # bookkeeping, zero, or per order / planet: those are in the tables
        made += _draw(ds, variable, out)
    return made


def _axes_section(ds) -> list[str]:
    """Every grid axis with every one of its values (a uniform axis as start, stop, step)."""
    lines = ["## Axes", ""]
    for d in ds["point_status"].dims:
        values = ds[d].values
        units = ds[d].attrs.get("units", "1")
        if d == SAMPLE:
            lines.append(f"- `{d}`: {values.size} sampled rows")
            continue
        if np.issubdtype(values.dtype, np.number) and values.size > 12:
            steps = np.diff(values.astype(float))
            if np.allclose(steps, steps[0], rtol=1e-9, atol=0):
                ends, written = (*values[[0, -1]], steps[0]), ds[d].attrs.get(WRITTEN, "")
                first, last, step = (_fmt(float(v), units, d, written) for v in ends)
                lines.append(
                    f"- `{d}`: {values.size} values from {first} to {last} in steps of {step}"
                )
                continue
        shown = ", ".join(_cell(ds[d][i], units) for i in range(values.size))
        lines.append(f"- `{d}` ({values.size}): {shown}")
    return lines + [""]


def _edge(ds, axis, value) -> bool:
    values = ds[axis].values
    return bool(np.isfinite(value)) and value in (float(values[0]), float(values[-1]))


def _increment(variable) -> bool:
    """A dynamic factor K_v: relief lowers its dynamic increment K_v - 1 (K_v = 1 is no
    dynamic load at all), so its reduction is of K_v - 1."""
    return str(variable).endswith("_dynamic_factor")


def _reduction(best, reference, increment: bool = False) -> str:
    """1 - best / reference, of K_v - 1 where `increment` (see `_increment`)."""
    if reference is None or not np.isfinite(reference):
        return "n/a"
    if increment:
        best, reference = best - 1.0, reference - 1.0
    if reference <= 0:
        return "n/a"
    return f"{100 * (1 - best / reference):.1f} %"


def _reduction_header(variable) -> str:
    return "reduction of K_v - 1" if _increment(variable) else "reduction"


def _unmodified(ds, variable, da=None):
    """The variable of the unmodified design over the other axes: `unmodified_R` for
    `optimal_R`; else every relief amount axis at 0 (a relief start does not matter
    without relief); None if the store does not hold it. `da`: a reduction of the
    variable (its peak over a sweep) to take it from instead."""
    name = str(variable)
    if name.startswith("optimal_") and f"unmodified_{name[8:]}" in ds:
        return ds[f"unmodified_{name[8:]}"]
    da = ds[variable] if da is None else da
    amounts = [a for a in RELIEF_AMOUNTS if a in da.dims]
    if not amounts or any(float(ds[a].min()) != 0.0 for a in amounts):
        return None
    ref = da.sel(dict.fromkeys(amounts, 0.0))
    return ref.isel({a: 0 for a in ("sun_tpm_start", "ring_tpm_start") if a in ref.dims})


def _not_excited(ds, variable):
    """Where `variable` is not excited (no optimum to offer), over its axes other than
    the relief axes, or None: the planet phasing cancels the order
    (`phasing_cancelled`), the exact optimum found it not excited (`excited` 0), or its
    values at zero relief and at both ends of every amount axis are below
    NOT_EXCITED of the store's largest unmodified value (docs/outputs.md)."""
    da = ds[variable]
    found = []
    if "phasing_cancelled" in ds:
        cancelled = ds["phasing_cancelled"] == 1
        found.append(cancelled.isel({a: 0 for a in RELIEF_AXES if a in cancelled.dims}))
    if "excited" in ds and str(variable).startswith("optimal_"):
        found.append(ds["excited"] == 0)
    amounts = [a for a in RELIEF_AMOUNTS if a in da.dims]
    reference = _unmodified(ds, variable)
    if amounts and reference is not None:
        ends = da.isel({a: [0, -1] for a in amounts})
        largest = abs(ends).max([*amounts, *(a for a in RELIEF_AXES[2:] if a in da.dims)])
        found.append(largest < NOT_EXCITED * float(abs(reference).max()))
    if not found:
        return None
    out = found[0]
    for other in found[1:]:
        out = out | other
    return out.compute()


def _quiet_at(quiet, row, rest) -> bool:
    """Whether the objective is not excited anywhere along the axes an optimum spans
    (relief starts) at `row` (`quiet`: `_not_excited`)."""
    if quiet is None:
        return False
    return bool(quiet.sel({d: row[d].values for d in quiet.dims if d in rest}).all())


def _optimum_cells(ds, row, axes) -> tuple[list[str], int]:
    """The optimal value of every axis of `axes` at `row`, a value on a grid edge
    flagged, and how many are."""
    cells, edges = [], 0
    for a in axes:
        value = float(row[f"optimal_{a}"])
        flag = a in ds.dims and _edge(ds, a, value)
        edges += flag
        text = _fmt(value, ds[a].attrs.get("units", "1") if a in ds else "m", a)
        cells.append(text + (" (grid edge)" if flag else ""))
    return cells, edges


def _reference_at(reference, row, rest, axes) -> float | None:
    """The unmodified design's value at `row` and its optimum's relief starts, or None
    (no unmodified design; NaN optimum: every point failed)."""
    if reference is None:
        return None
    at = {d: row[d].values for d in rest if d in reference.dims}
    located = {a: float(row[f"optimal_{a}"]) for a in axes if a in reference.dims}
    if not np.isfinite(list(located.values())).all():
        return None
    return float(reference.sel({**at, **located}))


def _table_notes(out: Path, variable, header, rows, edges, silent, unmodified) -> list[str]:
    """The rows beyond _MAX_ROWS (written to a CSV beside summary.md), the optima on a
    grid edge, the rows not excited and a missing unmodified design."""
    notes = []
    if len(rows) > _MAX_ROWS:
        csv = out / f"optima_{variable}.csv"
        _write_csv(csv, header, rows)
        notes.append(f"{len(rows) - _MAX_ROWS} more rows in [{csv.name}]({csv.name}).")
    if edges:
        notes.append(
            f"**{edges} optimum(s) on a grid edge**: the true optimum may lie beyond it; widen "
            "the axis or ask for the exact optimum (`optimise`, docs/spec.md)."
        )
    if silent:
        notes.append(
            f"**{silent} row(s) not excited**: the planet phasing cancels the mesh order, or "
            f"the objective stays below {NOT_EXCITED:g} of the largest unmodified one at zero "
            "relief and at both amount bounds; no optimum is offered for a value at round-off."
        )
    if not unmodified:
        notes.append("The store holds no unmodified design (relief amount 0) to compare with.")
    return notes


def _table(ds, variable, best, axes, out: Path) -> list[str]:
    """Rows of optimum, where it lies (edges flagged), the unmodified design and the
    reduction; a row whose objective is not excited gets no optimum. All rows, the ones
    beyond _MAX_ROWS in a CSV beside summary.md."""
    units = ds[variable].attrs.get("units", "1")
    reference = _unmodified(ds, variable)
    quiet = _not_excited(ds, variable)
    rest = list(best["value"].dims)
    header = rest + [f"optimal {a}" for a in axes] + [variable, "unmodified"]
    header.append(_reduction_header(variable))
    rows, edges, silent = [], 0, 0
    for combo in itertools.product(*(range(best.sizes[d]) for d in rest)):
        row = best.isel(dict(zip(rest, combo, strict=True)))
        cells = [_cell(row[d], ds[d].attrs.get("units", "1")) for d in rest]
        value = float(row["value"])
        if _quiet_at(quiet, row, rest):
            silent += 1  # a number at round-off: no optimum, no reduction
            cells += ["not excited"] * len(axes)
            rows.append(cells + [_fmt(value, units, variable), "-", "not excited"])
            continue
        located, flagged = _optimum_cells(ds, row, axes)
        edges += flagged
        ref = _reference_at(reference, row, rest, axes)
        cells += [*located, _fmt(value, units, variable)]
        cells.append(_fmt(ref, units, variable) if ref is not None else "n/a")
        cells.append(_reduction(value, ref, _increment(variable)))
        rows.append(cells)
    notes = _table_notes(out, variable, header, rows, edges, silent, reference is not None)
    return _markdown_table(header, rows) + ([""] + notes if notes else [])


def _optima_table(ds, variable, out: Path) -> list[str]:
    name = str(variable)
    if name.startswith("unmodified_") or name[8:] in RELIEF_AXES:
        return []  # the reference and the optimal amounts: columns of the tables below
    if ds.attrs.get("method") == "timedomain" and not of_interest(ds, name):
        return []  # bookkeeping (cycles used, contact loss) or zero everywhere
    exact = name.startswith("optimal_")
    axes = [a for a in RELIEF_AXES if a in ds[variable].dims]
    if not axes and not exact:
        return []
    if axes:
        best = optimum(ds[variable], axes)
        what = f"Optimum of `{variable}` over {', '.join(axes)}:"
    else:  # the exact optimum itself, at every point
        amounts = [a for a in RELIEF_AXES if f"optimal_{a}" in ds]
        best = xr.Dataset(
            {"value": ds[variable], **{f"optimal_{a}": ds[f"optimal_{a}"] for a in amounts}}
        )
        axes = amounts
        what = f"Exact optimum (`optimise`): `{variable}` at the optimal {', '.join(amounts)}:"
    return [what, "", *_table(ds, variable, best.compute(), axes, out), ""]


def _excitation_section(ds) -> list[str]:
    """Which (mode, mesh order) the planet phasing cancels, from `phasing_cancelled`."""
    if "phasing_cancelled" not in ds:
        return []
    flag = ds["phasing_cancelled"]
    flag = flag.isel({d: 0 for d in flag.dims if d in RELIEF_AXES or d == "damping_ratio"})
    mode = ds["mode"].values if "mode" in ds.dims else [_spec_parameter(ds, "mode")]
    order = ds["mesh_order"].values if "mesh_order" in ds.dims else [
        _spec_parameter(ds, "mesh_order")]  # fmt: skip
    cancelled = int((flag.values == 1).sum())
    lines = ["## Mesh-order excitation", ""]
    if not cancelled:
        return lines + [f"Modes {list(mode)} at mesh orders {list(order)}: all excited.", ""]
    rest = [d for d in flag.dims]
    lines += ["| " + " | ".join(rest) + " | phasing |", "|" + "---|" * (len(rest) + 1)]
    for combo in itertools.product(*(range(flag.sizes[d]) for d in rest)):
        cell = flag.isel(dict(zip(rest, combo, strict=True)))
        where = [str(cell[d].values) for d in rest]
        text = "cancelled (not excited)" if float(cell) == 1 else "excites"
        lines.append("| " + " | ".join(where + [text]) + " |")
    return lines + [""]


def _sensitivity_table(ds, variable) -> list[str]:
    da = ds[variable]
    if SAMPLE not in da.dims:
        return []
    selection = {d: 0 for d in da.dims if d != SAMPLE}
    result = global_sensitivity(ds.isel(selection), variable)
    keys = [k for k in result.data_vars]
    lines = ["| parameter | " + " | ".join(keys) + " |", "|" + "---|" * (len(keys) + 1)]
    for p in result.parameter.values:
        values = " | ".join(f"{float(result[k].sel(parameter=p)):.3f}" for k in keys)
        lines.append(f"| {p} | {values} |")
    where = ", ".join(f"{d} = {ds[d].values[0]}" for d in selection) or "all"
    return [
        f"Global sensitivity ({result.attrs['method']}) of `{variable}` ({where}):",
        "",
        *lines,
        "",
    ]


def _write_csv(path: Path, header, rows) -> None:
    path.write_text("\n".join(",".join(c) for c in [header, *rows]) + "\n")


def _markdown_table(header, rows, limit=_MAX_ROWS) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(cells) + " |" for cells in rows[:limit]]


def _sweep_table(ds, variable, out: Path) -> list[str]:
    """Each case's (every axis but the sweep's) peak of `variable` over the sweep, its
    mesh frequency (and input speed), the case's contact-loss band and the reduction
    against the unmodified case; all rows in peaks_<variable>.csv beside summary.md."""
    peaks = sweep_peaks(ds, variable)
    units = ds[variable].attrs.get("units", "1")
    bands = contact_loss_bands(ds)
    reference = _unmodified(ds, variable, peaks["peak"])
    rest = list(peaks["peak"].dims)
    speeds = [a for a in SPEED_AXES if a in peaks]
    header = rest + [f"peak {variable}"] + [f"at {a}" for a in speeds]
    header += ["contact loss band"] * (bands is not None)
    header += ["unmodified", _reduction_header(variable)]
    rows, ends = [], 0
    for combo in itertools.product(*(range(peaks.sizes[d]) for d in rest)):
        row = peaks.isel(dict(zip(rest, combo, strict=True)))
        cells = [_cell(row[d], ds[d].attrs.get("units", "1")) for d in rest]
        end = bool(row["at_end"])
        ends += end
        cells.append(_fmt(float(row["peak"]), units, variable) + (" (sweep end)" if end else ""))
        cells += [
            _fmt(float(row[a]), ds[a].attrs.get("units", "1"), a, ds[a].attrs.get(WRITTEN, ""))
            for a in speeds
        ]
        if bands is not None:
            cells.append(str(bands.sel({d: row[d].values for d in bands.dims}).values))
        ref, baseline = None, False
        if reference is not None:
            at = {d: row[d].values for d in reference.dims}
            ref = float(reference.sel(at))
            baseline = all(float(row[a]) == 0.0 for a in RELIEF_AXES[:2] if a in rest)
        cells.append(_fmt(ref, units, variable) if ref is not None else "n/a")
        # the unmodified case itself: nothing to compare with, not "0.0 %"
        cells.append(
            "-" if baseline else _reduction(float(row["peak"]), ref, _increment(variable))
        )
        rows.append(cells)
    csv = out / f"peaks_{variable}.csv"
    _write_csv(csv, header, rows)
    name = ds[variable].attrs.get("long_name", variable)
    lines = [f"## Peak of `{variable}` over the sweep", "", f"{name}.", ""]
    lines += _markdown_table(header, rows) + [
        "",
        f"All {len(rows)} rows in [{csv.name}]({csv.name}).",
    ]
    if ends:
        lines.append(
            f"**{ends} peak(s) at an end of the sweep**: the resonance may lie beyond it; "
            "widen the sweep."
        )
    return lines + [""]


def _modes_table(ds, out: Path) -> list[str]:
    """Natural frequencies [Hz] and mode types, one column per system / grid point (all
    of them in modes.csv, one row per point and mode)."""
    frequency, types = ds["natural_frequency"].compute(), ds["mode_type"].compute()
    grid = [d for d in frequency.dims if d != "mode_index"]
    points = list(itertools.product(*(range(frequency.sizes[d]) for d in grid)))
    names = [
        ", ".join(_value_text(frequency[d].isel({d: i})) for d, i in zip(grid, p, strict=True))
        or str(ds.attrs.get("system"))
        for p in points
    ]
    long = []
    columns = []
    for p, label in zip(points, names, strict=True):
        at = dict(zip(grid, p, strict=True))
        f, t = frequency.isel(at).values, types.isel(at).values
        kept = [i for i in range(f.size) if str(t[i])]  # padding of a smaller system
        columns.append({i: f"{f[i]:.6g} Hz {t[i]}" for i in kept})
        long += [[label, str(i + 1), f"{f[i]:.6g}", str(t[i])] for i in kept]
    _write_csv(out / "modes.csv", ["point", "mode", "natural frequency [Hz]", "mode type"],
               [[f'"{r[0]}"', *r[1:]] for r in long])  # fmt: skip
    shown = columns[:_MAX_LINES]
    header = ["mode"] + [f"{n}: natural frequency, type" for n in names[: len(shown)]]
    rows = [
        [str(i + 1)] + [c.get(i, "") for c in shown]
        for i in range(frequency.sizes["mode_index"])
        if any(i in c for c in shown)
    ]
    lines = ["## Natural frequencies and mode types", ""]
    lines += _markdown_table(header, rows, limit=None)  # every mode: a short table
    more = len(columns) - len(shown)
    lines += ["", f"Every point{f' ({more} more)' if more else ''} in [modes.csv](modes.csv).", ""]
    return lines


def report(store, out=None, partial: bool = False) -> Path:
    """Write PNGs and summary.md for `store` into `out` (default: <store>.report beside it).

    A store with pending points is refused (PartialStore) unless `partial`; then every
    table and figure says "partial: n of m points". Failed points are excluded from the
    optima and listed.
    """
    ds = open_store(store, partial, whole=True)  # every chunk checked before a figure
    out = Path(out) if out is not None else Path(str(store).rstrip("/") + ".report")
    out.mkdir(parents=True, exist_ok=True)
    with reading(store):  # the variables load as the figures and tables need them
        return _write_report(ds, out)


def _write_report(ds: xr.Dataset, out: Path) -> Path:
    ds = with_written_units(ds)  # axes in the spec's own units
    figures = _figures(ds, out)
    status = ds["block_status"].values
    failed_points = int(ds["block_failed_points"].values.sum())
    runs = json.loads(ds.attrs.get("runs", "[]"))
    lines = [
        f"# {ds.attrs.get('spec_name')}: {ds.attrs.get('method')} survey",
        "",
        f"System `{ds.attrs.get('system')}`, {ds.attrs.get('stiffness_model')} mesh stiffness; "
        f"{ds.attrs.get('n_points'):,} points in {status.size:,} blocks "
        f"({int(np.isin(status, FINISHED).sum()):,} done); "
        f"{failed_points:,} failed points; {len(runs)} run(s), package "
        f"{ds.attrs.get('package_version')}.",
        "",
    ]
    if "partial" in ds.attrs:
        lines += [f"**{ds.attrs['partial']}**: optima and figures cover only those.", ""]
    if failed_points:
        failed = [m for m in ds["block_error"].values if m]
        lines += [f"{failed_points:,} failed points (NaN, excluded from the optima):", ""]
        lines += [f"- {m[:300]}" for m in failed[:_MAX_ROWS]] + [""]
    lines += _axes_section(ds)
    lines += _excitation_section(ds)
    if ds.attrs.get("method") == "modes":
        lines += _modes_table(ds, out)
    for variable in output_variables(ds):
        if variable in _PROPERTIES:
            continue  # a property of the resonance, not a response to minimise
        if ds.attrs.get("method") == "timedomain" and sweep_axis(ds[variable]):
            lines += _sweep_table(ds, variable, out) if of_interest(ds, variable) else []
            continue  # a sweep: each case's peak, never an optimum per speed point
        lines += _optima_table(ds, variable, out) + _sensitivity_table(ds, variable)
    lines += ["## Figures", ""] + [
        f"- ![{what}]({name}) {what} ({title})" if name else f"- {what}"
        for name, what, title in figures
    ]
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    return out
