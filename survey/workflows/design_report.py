"""The design's report: the designer's summary table, the time-domain check table
and design.md with its figures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from .design_check import AGREEMENT_BAND, EVALUATION_GROUP, agreement_flags
from .design_result import DEG, DESIGN_STORE, REFINE_GROUP, UM, DesignResult, relief_fields

__all__ = ["check_table", "design_markdown", "summary_table", "write_report"]


def _reduction(value, reference) -> str:
    if not reference > 0:
        return "-"
    change = 100 * (1 - value / reference)
    return f"{abs(change):.1f} % {'lower' if change >= 0 else 'higher'}"


def _excitation_lines(result: DesignResult) -> list[str]:
    """What is protected at which mesh order, what is not excited and why."""
    p = result.problem
    lines = []
    if p.targets:
        lines.append(
            "Protected: "
            + ", ".join(
                f"mode {m} at mesh order {o} ({f:.0f} Hz / {o} = {f / o:.0f} Hz of mesh frequency)"
                for (m, o), f in zip(p.targets, p.natural_frequencies, strict=True)
            )
            + "."
        )
    for mode, order, reason in p.skipped:
        where = f"mode {mode}" + (f" at mesh order {order}" if order else "")
        lines.append(f"Not protected: {where}: {reason}.")
    if p.unexcited_modes:
        lines.append(
            "**Not excited**: mode(s) "
            + ", ".join(map(str, p.unexcited_modes))
            + ": no mesh order 1-5 excites them (the planet phasing cancels it, or the "
            "objective stays below 1e-6 of the gear's largest unmodified one); they need "
            "no relief and none was designed for them."
        )
    if not p.excited:
        lines.append(
            "**Nothing is excited**: no relief is recommended (the unmodified gear is the design)."
        )
    return lines


def summary_table(result: DesignResult) -> str:
    """The designer's table: recommended, the perturbation optimum when refined, the
    equivalent grid's best, unmodified (markdown); amount, start roll angle and relief
    length of each relieved gear; preceded by what is protected at which order."""
    head = "\n".join(_excitation_lines(result))
    r, t = result.robust, result.problem.table
    if r is None:
        return head
    header = "| design |"
    for m in r.meshes:
        header += (
            f" {m} relief amount [um] | {m} start roll angle [deg] | {m} relief length "
            "[mesh cycles] |"
        )
    header += " worst case [um] | reduction vs unmodified |"
    rows = [header, "|---" * (3 + 3 * len(r.meshes)) + "|"]
    rec = result.recommended
    refined = rec != relief_fields(r)
    rows.append(
        _design_row(
            result,
            "recommended (time-domain refined)" if refined else "recommended",
            {m: rec[f"{m}_tpm_amount"] for m in r.meshes},
            {m: rec.get(f"{m}_tpm_start", r.start[m]) for m in r.meshes},
            result.recommended_worst,
            bands=not refined,
        )
    )
    if refined:
        rows.append(
            _design_row(result, "perturbation optimum", r.amount, r.start, r.worst, bands=True)
        )
    if np.isfinite(r.grid_worst):
        shape = (
            " x ".join(f"{r.starts[m].size} {m} starts" for m in r.meshes if len(r.meshes) == 1)
            or "the recommended starts"
        )
        name = f"best of the equivalent grid ({t.grid_step / UM:g} um x {shape})"
        rows.append(_design_row(result, name, r.grid_amount, r.grid_start, r.grid_worst))
    rows.append(
        "| unmodified |" + " 0 | - | - |" * len(r.meshes) + f" {r.unmodified_worst / UM:.4g} | - |"
    )
    edges = _band_edges(result)
    if edges:  # the band goes on beyond what was searched
        rows.append(
            "\n(grid edge: the " + " and ".join(edges) + " band reaches the end of the "
            "range searched; widen the starts or amount bounds of that gear to see all of it)"
        )
    return head + "\n\n" + "\n".join(rows)


def _design_row(result: DesignResult, name, amounts, starts, worst, bands=False) -> str:
    """One design of the summary table: per relieved gear its amount and start (with
    their bands when `bands`) and relief length, then its worst case [m] and reduction."""
    r, system = result.robust, result.problem.system
    cells = [name]
    for m in r.meshes:
        if amounts[m] == 0:
            cells += ["0 (unmodified)", "-", "-"]
            continue
        a, s = f"{amounts[m] / UM:.2f}", f"{starts[m] / DEG:.3f}"
        if bands:
            (lo, hi), (s_lo, s_hi) = r.amount_band[m], r.start_band[m]
            a += f" (band {lo / UM:.2f} to {hi / UM:.2f})"
            s += f" (band {s_lo / DEG:.3f} to {s_hi / DEG:.3f})"
        cells += [a, s, f"{float(system.relief_length(m, starts[m])):.3f}"]
    marked = " (worse than unmodified)" if worst > r.unmodified_worst else ""
    cells += [f"{worst / UM:.4g}{marked}", _reduction(worst, r.unmodified_worst)]
    return "| " + " | ".join(cells) + " |"


def _band_edges(result: DesignResult) -> list[str]:
    """`<gear> start` or `<gear> amount` for each band that reaches an end of the range
    searched."""
    r, t = result.robust, result.problem.table
    edges = []
    for m in r.meshes:
        for name, band, values in (
            ("start", r.start_band[m], r.starts[m]),
            ("amount", r.amount_band[m], np.array(t.bounds(m))),
        ):
            if np.isclose(band[0], values.min()) or np.isclose(band[1], values.max()):
                edges.append(f"{m} {name}")
    return edges


def check_table(check: xr.Dataset) -> str:
    """Time-domain against perturbation peaks per case and mode (markdown), each the
    worst over the mode's protected orders and the variants, with their agreement;
    then the flagged disagreements."""
    rows = [
        "| mode | design | sun relief amount [um] | ring relief amount [um] | "
        "perturbation peak [um] | time-domain peak [um] | agreement | time-domain "
        "reduction vs unmodified |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for mode in check["mode"].values:
        td = check["timedomain_peak"].sel(mode=mode)
        pert = check["perturbation_peak"].sel(mode=mode)
        reference = float(td.sel(case="unmodified"))
        for case in check["case"].values:
            curves = check["sun_rotation_order_amplitude"].sel(mode=mode, case=case)
            worst = curves.max("point")
            pick = worst.fillna(-np.inf).argmax(...)
            curve = curves.isel(pick).values
            where = int(np.nanargmax(curve)) if np.any(np.isfinite(curve)) else 0
            # a largest value at an end of the sweep is off-resonance response, which
            # the perturbation peak (resonant part only) does not include
            end = " (sweep end)" if where in (0, curve.size - 1) else ""
            # the unmodified design is the reference: no reduction of its own
            peak = float(td.sel(case=case))
            change = "-" if case == "unmodified" else _reduction(peak, reference)
            rows.append(
                f"| {mode} | {case} | {float(check['sun_tpm_amount'].sel(case=case)) / UM:.2f} "
                f"| {float(check['ring_tpm_amount'].sel(case=case)) / UM:.2f} "
                f"| {float(pert.sel(case=case)) / UM:.4g} "
                f"| {peak / UM:.4g}{end} "
                f"| {float(check['agreement'].sel(case=case, mode=mode)):.2f} "
                f"| {change} |"
            )
    rows += ["", "| design | worst weighted time-domain peak [um] | worst weighted "
             "perturbation peak [um] |", "|---|---|---|"]  # fmt: skip
    unmodified = float(check["timedomain_worst"].sel(case="unmodified"))
    for case in check["case"].values:
        value = float(check["timedomain_worst"].sel(case=case))
        marked = " (worse than unmodified)" if value > unmodified else ""
        rows.append(
            f"| {case} | {value / UM:.4g}{marked} | "
            f"{float(check['perturbation_worst'].sel(case=case)) / UM:.4g} |"
        )
    flags = agreement_flags(check)
    if flags:
        lo, hi = AGREEMENT_BAND
        rows += ["", f"**The perturbation solution disagrees with the time domain** (ratio "
                 f"outside [{lo:g}, {hi:g}] where the perturbation peak is above 10 % of the "
                 "unmodified one):"]  # fmt: skip
        rows += [f"- {case}, mode {mode}: time domain / perturbation = {ratio:.2f}"
                 for case, mode, ratio in flags]  # fmt: skip
    return "\n".join(rows)


_RELIEF_WORDS = {
    "sun": "the sun relief (the ring as the system has it)",
    "ring": "the ring relief (the sun as the system has it)",
    "both": "the sun and ring reliefs together (either may stay unmodified)",
}


def design_markdown(result: DesignResult, figures: list[str]) -> str:
    """design.md: the problem, the summary table, each protected mode's peaks, the
    time-domain check (when run) and the figures (`figures`: their file names)."""
    lines = [*_problem_lines(result), "", summary_table(result), ""]
    if result.robust is None:
        return "\n".join(lines) + "\n"
    lines += _mode_peak_lines(result)
    if result.check is not None:
        lines += _check_lines(result)
    lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def _problem_lines(result: DesignResult) -> list[str]:
    """The title and what was designed: system, objective, modes, torques, tolerances,
    the relief searched and its band."""
    p, t, r = result.problem, result.problem.table, result.robust
    modes = (
        ", ".join(
            f"{m} at order {o} ({f:.0f} Hz)"
            for (m, o), f in zip(p.targets, p.natural_frequencies, strict=True)
        )
        or "none excited"
    )
    return [
        f"# Relief design: {result.spec.name}",
        "",
        f"System {result.spec.system!r}, {p.stiffness_model} stiffness, damping ratio "
        f"{p.system.damping_ratio:g}. Objective: worst weighted {t.objective} (Eq. 29) over "
        f"modes {modes} (weights {', '.join(f'{w:g}' for w in p.weights)}), torques "
        f"{', '.join(f'{x:g}' for x in p.torques)} N m, amount tolerance +/- "
        f"{t.tolerance_amount / UM:g} um, start tolerance +/- {t.tolerance_start / DEG:g} deg. "
        f"Relief designed: {_RELIEF_WORDS[t.relief]}"
        + (
            "; "
            + "; ".join(
                f"{m} amounts {t.bounds(m)[0] / UM:g} to {t.bounds(m)[1] / UM:g} um, "
                f"{r.starts[m].size} start roll angles {r.starts[m].min() / DEG:.3f} to "
                f"{r.starts[m].max() / DEG:.3f} deg"
                for m in r.meshes
            )
            + f". Band: within {100 * t.band:g} % of the best worst case (each variable's "
            "interval, the others at their best)."
            if r is not None
            else "."
        ),
    ]


def _mode_peak_lines(result: DesignResult) -> list[str]:
    """What the worst case covers, then the objective of each protected (mode, order)
    and torque at the recommended and the unmodified design."""
    objective = result.problem.table.objective
    lines = [
        "The worst case of a design is over the protected (mode, order) pairs, the "
        "torques (their ends cover a range: the peak is affine in the load), the amount "
        "tolerance (exact) and the start tolerance (its ends and the nominal start). The "
        "equivalent grid is judged by the same worst case.",
        "",
        f"## {objective} of each protected mode and order at the recommended design [um]",
        "",
        "| mode | mesh order | torque [N m] | recommended | unmodified | reduction |",
        "|---|---|---|---|---|---|",
    ]
    peaks = result.mode_peaks[objective]
    for j in range(peaks.sizes["target"]):
        for torque in peaks["torque"].values:
            at = peaks.isel(target=j).sel(torque=torque)
            rec, unm = float(at.sel(case="recommended")), float(at.sel(case="unmodified"))
            lines.append(
                f"| {int(peaks['mode'][j])} | {int(peaks['mesh_order'][j])} | {torque:g} | "
                f"{rec / UM:.4g} | {unm / UM:.4g} | {_reduction(rec, unm)} |"
            )
    return lines


def _check_lines(result: DesignResult) -> list[str]:
    """The time-domain check section: how the sweeps were run, the check table, the
    refinement (when run) and where the sweeps are stored."""
    c, t = result.check, result.problem.table
    lines = [
        "",
        "## Time-domain check",
        "",
        f"Nonlinear model (tooth contact and separation), torques "
        f"{', '.join(f'{x:g}' for x in c.attrs['torques'])} N m and amount errors +/- "
        f"{c.attrs['tolerance_amount'] / UM:g} um on each relieved gear (the design's "
        f"worst case), downward sweeps of {c.sizes['point']} mesh frequencies over +/- "
        f"{t.check['span']:g} % of each resonance f_i / l, {c.attrs['cycles']} mesh cycles "
        f"per point ({c.attrs['record_cycles']} recorded); peak: the largest sun rotation "
        "amplitude at the resonance's mesh order along the sweep, worst over the "
        "variants and the mode's orders ('sweep end': largest at an end of the sweep, "
        "off-resonance response that the perturbation peak does not include); "
        "agreement: time domain / perturbation.",
        "",
        check_table(c),
    ]
    if t.check["refine"]:
        lines += [
            "",
            f"Refined on the time-domain model: {result.refinement.sizes['evaluation']} "
            "designs evaluated along the line that scales the perturbation optimum's amounts "
            "(golden section, bracket 0.5-1.5x, to "
            f"{t.check['refine_tolerance'] / UM:g} um or {t.check['refine_evaluations']} "
            "evaluations); the recommendation is the best design evaluated, group "
            f"`{DESIGN_STORE}/{REFINE_GROUP}`.",
        ]
    return lines + [
        "",
        "The sweeps are engine surveys in this design's store, one per evaluated design "
        f"and protected (mode, order): `{DESIGN_STORE}/{EVALUATION_GROUP}/<k>/"
        "mode<N>_order<l>` (the variants along `system`; `survey status` and "
        "`survey verify` take them).",
    ]


def write_report(result: DesignResult, folder: Path) -> None:
    """design.md and its figures in `folder`."""
    from ..analysis.design_figures import figures

    names = figures(result, folder)
    (folder / "design.md").write_text(design_markdown(result, names), encoding="utf-8")
