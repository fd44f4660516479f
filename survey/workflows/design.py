"""`survey design`: the robust relief (sun, ring or both) of a spec's [design] table, against the
unmodified gear and the best point of an equivalent grid, with its near-optimal
band, checked by time-domain sweeps (engine surveys in the design store's group
`check`), written as design.md, figures and the store design.zarr in its own
folder (docs/spec.md).
"""

from __future__ import annotations

import contextlib
import itertools
import shutil
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr
import zarr

from ..engine.design import CHECK_DEFAULTS, DesignProblem, DesignTable, design_problem
from ..engine.lock import StoreLock
from ..engine.schedulers import check_scheduler
from ..engine.spec import Spec, SpecError, load_spec
from ..engine.store import (
    RESULTS_VERSION,
    StoreMismatch,
    parse_json,
    results_version,
    version_refusal,
)
from ..gears import PerturbationSolution
from ..gears.robust import RobustDesign, robust_relief
from ..gears.schema import PARAMETERS
from .design_check import (
    AGREEMENT_BAND,
    CHECK_GROUP,
    EVALUATION_GROUP,
    Evaluator,
    agreement_flags,
    check_dataset,
    check_executor,
    evaluation_specs,
    refine,
)

__all__ = [
    "DESIGN_STORE",
    "REFINE_GROUP",
    "DesignResult",
    "check_cases",
    "check_table",
    "default_folder",
    "design",
    "objective_store",
    "summary_table",
]

UM, DEG = 1e-6, np.pi / 180
DESIGN_STORE = "design.zarr"  # in the design folder, with the check in its group `check`
REFINE_GROUP = "refine"  # the design store's group of the time-domain refinement


@dataclass
class DesignResult:
    """A relief design: its problem; the perturbation optimum (robust; None when
    nothing is excited); the recommended relief ({GearSystem field: value}: the
    perturbation optimum, or the best design the time-domain refinement evaluated) and
    its perturbation worst case [m]; the relief length of each relieved gear [mesh
    cycles]; the per-(mode, order) peaks of the recommended and unmodified gear at each
    torque [m]; the time-domain check and refinement (None when not run) and the
    folder written (None when not written)."""

    spec: Spec
    problem: DesignProblem
    robust: RobustDesign | None
    relief_length: dict  # {relieved gear: [mesh cycles of contact]}
    mode_peaks: xr.Dataset | None
    check: xr.Dataset | None
    folder: Path | None
    recommended: dict = None
    recommended_worst: float = float("nan")
    refinement: xr.Dataset | None = None


def default_folder(spec: Spec) -> Path:
    """store/<name>.design, beside the default store store/<name>.zarr."""
    return Path("store") / f"{spec.name}.design"


def _folder(spec: Spec, out) -> Path:
    """The output folder; SpecError for a non-empty folder that is not a design's
    (one holding the design store or only its lease, left by a killed run)."""
    folder = Path(out) if out is not None else default_folder(spec)
    if folder.exists() and (
        not folder.is_dir()
        or (
            not all(p.name.startswith(DESIGN_STORE) for p in folder.iterdir())
            and not (folder / DESIGN_STORE).is_dir()
        )
    ):
        raise SpecError(
            f"--out {str(folder)!r} exists and is not a design folder: expected a new or "
            "empty folder, or one that `survey design` wrote"
        )
    return folder


def _relief(robust: RobustDesign, scale: float = 1.0) -> dict:
    """{GearSystem field: value} of the design, each relieved amount times `scale`."""
    out = {}
    for m in robust.meshes:
        out[f"{m}_tpm_amount"] = robust.amount[m] * scale
        out[f"{m}_tpm_start"] = robust.start[m]
    return out


def check_cases(robust: RobustDesign, table: DesignTable, recommended: dict | None = None) -> dict:
    """The designs of the time-domain check, {case name: {GearSystem field: value}}:
    the recommended relief (default the perturbation optimum), the perturbation
    optimum beside a `recommended` one (refined on the time domain; the same design
    when the refinement found none better), the unmodified gear (every relieved
    amount 0) and the neighbours with every designed amount of the recommendation
    scaled by -/+ `neighbour` percent [m, rad]."""
    percent = (table.check or CHECK_DEFAULTS)["neighbour"]
    optimum = _relief(robust)
    cases = {"recommended": optimum if recommended is None else recommended}
    if recommended is not None:
        cases["perturbation optimum"] = optimum
    cases["unmodified"] = {f"{m}_tpm_amount": 0.0 for m in robust.meshes}
    for sign in (-1, 1):
        cases[f"amount {sign * percent:+g} %"] = {
            **cases["recommended"],
            **{
                f"{m}_tpm_amount": cases["recommended"][f"{m}_tpm_amount"]
                * (1 + sign * percent / 100)
                for m in robust.meshes
            },
        }
    return cases


def perturbation_worst(problem: DesignProblem, fields: dict) -> float:
    """The worst weighted objective [m] of relief `fields` over the protected (mode,
    order) pairs, the torques, the amount tolerance ends of each relieved gear and the
    start tolerance ends and centre, each a perturbation peak (Eq. 29)."""
    t = problem.table
    worst = 0.0
    relieved = [m for m in t.meshes if fields.get(f"{m}_tpm_amount", 0.0) > 0]
    amount_ends = (-t.tolerance_amount, t.tolerance_amount) if t.tolerance_amount else (0.0,)
    start_ends = (-t.tolerance_start, 0.0, t.tolerance_start) if t.tolerance_start else (0.0,)
    for (mode, order), weight in zip(problem.targets, problem.weights, strict=True):
        for torque in problem.torques:
            solution = PerturbationSolution(
                problem.system.replace(torque=torque), problem.stiffness_model, mode, order
            )
            for da in itertools.product(amount_ends, repeat=len(relieved)):
                for ds in itertools.product(start_ends, repeat=len(relieved)):
                    relief = dict(fields)
                    for m, a, b in zip(relieved, da, ds, strict=True):
                        relief[f"{m}_tpm_amount"] = fields[f"{m}_tpm_amount"] + a
                        relief[f"{m}_tpm_start"] = fields[f"{m}_tpm_start"] + b
                    peak = float(solution.peaks(**relief)[t.objective])
                    worst = max(worst, weight * peak)
    return worst


def _mode_peaks(problem: DesignProblem, recommended: dict) -> xr.Dataset:
    """Objective of each protected (mode, order) and torque for the recommended design
    and the unmodified gear [m]."""
    objective = problem.table.objective
    cases = {
        "recommended": recommended,
        "unmodified": {f"{m}_tpm_amount": 0.0 for m in problem.table.meshes},
    }
    values = np.empty((2, len(problem.targets), len(problem.torques)))
    for j, (mode, order) in enumerate(problem.targets):
        for k, torque in enumerate(problem.torques):
            solution = PerturbationSolution(
                problem.system.replace(torque=torque), problem.stiffness_model, mode, order
            )
            for i, name in enumerate(cases):
                values[i, j, k] = float(solution.peaks(**cases[name])[objective])
    return xr.Dataset(
        {
            objective: (
                ("case", "target", "torque"),
                values,
                {"units": "m", "long_name": f"{objective} (perturbation, Eq. 29)"},
            )
        },
        coords={
            "case": list(cases),
            "mode": ("target", list(problem.modes), {"units": "1"}),
            "mesh_order": ("target", list(problem.mesh_orders), {"units": "1"}),
            "torque": ("torque", list(problem.torques), {"units": "N m"}),
        },
    )


def _judge(evaluator: Evaluator, problem: DesignProblem, robust: RobustDesign):
    """The time-domain judgement: the refinement (when asked), then the checked cases
    around the best design evaluated. Returns (recommended fields, {case: Evaluation},
    the refinement's evaluations)."""
    t = problem.table
    optimum = _relief(robust)
    found = refine(evaluator, optimum) if t.check["refine"] else [evaluator.evaluate(optimum)]
    if not t.check["refine"]:
        cases = check_cases(robust, t)
        return optimum, {n: evaluator.evaluate(f) for n, f in cases.items()}, found

    def score(e):  # a failed (NaN) evaluation is never the best
        return np.nan_to_num(e.worst, nan=np.inf)

    best = min(found, key=score)
    # The neighbours of the best design are checked too; a better one takes its place
    # (a few rounds at most), so the recommendation is the best of every design checked.
    for _ in range(4):
        cases = check_cases(robust, t, best.fields)
        judged = {n: evaluator.evaluate(f) for n, f in cases.items()}
        challenger = min(judged.values(), key=score)
        if score(challenger) >= score(best):
            break
        best = challenger
    return best.fields, judged, found


def _refinement(evaluator: Evaluator, problem: DesignProblem, found, optimum: dict):
    """The refinement's evaluations as a Dataset along `evaluation`."""
    meshes = problem.table.meshes
    largest = max(optimum[f"{m}_tpm_amount"] for m in meshes)
    scale = [
        max(e.fields[f"{m}_tpm_amount"] for m in meshes) / largest if largest > 0 else np.nan
        for e in found
    ]
    data = {
        "scale": ("evaluation", scale, {"units": "1", "long_name": "amounts / perturbation "
                                        "optimum's (the starts kept)"}),
        "timedomain_worst": ("evaluation", [e.worst for e in found],
                             {"units": "m", "long_name": "worst weighted time-domain peak"}),
        "group": ("evaluation", np.array([f"{EVALUATION_GROUP}/{e.index}" for e in found],
                                         dtype=object), {"units": "1",
                                                         "long_name": "its engine stores"}),
    }  # fmt: skip
    for m in meshes:
        name = f"{m}_tpm_amount"
        data[name] = ("evaluation", [e.fields[name] for e in found],
                      {"units": "m", "long_name": PARAMETERS[name].description})  # fmt: skip
    return xr.Dataset(data, coords={"evaluation": np.arange(len(found))})


def design(
    spec: Spec | str | Path,
    out=None,
    write: bool = True,
    check: bool | None = None,
    workers: int | None = None,
    scheduler: str = "auto",
    overwrite: bool = False,
    progress: bool = False,
    log=None,
) -> DesignResult:
    """The robust relief of the spec's [design] table, judged in the time domain.

    Parameters
    ----------
    spec : a Spec or the path of a spec file with a [design] table
    out : folder to write (default store/<name>.design)
    write : write design.md, figures and design.zarr (else the check runs in a
        temporary store)
    check : run the time-domain check (default: as the table says)
    workers, scheduler : where the check runs, as for `survey run` (default auto)
    overwrite : replace a design store made from another spec
    progress, log : progress bars and messages of the check (default stderr)

    Returns
    -------
    DesignResult. The perturbation design is recomputed on every call (about a
    second); an existing design.zarr of the same spec is kept and its evaluations
    resumed (only the unfinished segments run). Nothing excited: no relief is
    recommended and nothing is checked. SpecError (nothing written) for bad input,
    StoreMismatch for a design store of another spec without `overwrite`, StoreBusy
    while another run writes it.
    """
    log = sys.stderr if log is None else log
    spec_folder = None if isinstance(spec, Spec) else Path(spec).parent
    spec = spec if isinstance(spec, Spec) else load_spec(spec)
    if spec.design is None:
        raise SpecError(
            f"spec {spec.name!r} has no [design] table: expected one (docs/spec.md, [design])"
        )
    try:
        check_scheduler(scheduler, workers)
    except ValueError as err:
        raise SpecError(str(err)) from None
    folder = _folder(spec, out) if write else None
    problem = design_problem(spec)
    t = problem.table
    robust = None
    if problem.excited:
        robust = robust_relief(
            problem.system,
            problem.starts,
            modes=problem.modes,
            torque_range=problem.torques,
            tolerance_amount=t.tolerance_amount,
            tolerance_start=t.tolerance_start,
            weights=problem.weights,
            bounds={m: t.bounds(m) for m in t.meshes},
            band=t.band,
            objective=t.objective,
            stiffness_model=problem.stiffness_model,
            grid_step=t.grid_step,
            relief=t.relief,
            mesh_orders=problem.mesh_orders,
        )
    checking = robust is not None and bool(t.check) and check is not False
    result = DesignResult(
        spec=spec, problem=problem, robust=robust, relief_length={}, mode_peaks=None,
        check=None, folder=folder,
    )  # fmt: skip
    if robust is not None:
        _recommend(result, _relief(robust))
    first = evaluation_specs(problem, 0, _relief(robust), spec_folder) if checking else {}
    expected = (t.check["refine_evaluations"] + 3) if checking and t.check["refine"] else 4
    options = {"progress": progress, "log": log, "folder": spec_folder}
    with contextlib.ExitStack() as held, contextlib.ExitStack() as stack:
        # as `survey run`: the scheduler starts before anything is written, the lease
        # is taken before the store is examined and released after the scheduler closed
        executor = None
        if first:
            executor = stack.enter_context(
                check_executor(first, scheduler, workers, evaluations=expected)
            )
        if write:
            store = folder / DESIGN_STORE
            held.enter_context(StoreLock(store, log=log))  # released after the scheduler
            if _design_is_stored(store, spec, overwrite):
                print(f"{spec.name}: {store} holds this spec's design: kept", file=log)
            else:
                _clear(folder)
                _write_design(result, store)
        elif checking:
            import tempfile

            store = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="design-")))
        if checking:
            evaluator = Evaluator(problem, store, executor, scheduler, workers, **options)
            recommended, cases, found = _judge(evaluator, problem, robust)
            _recommend(result, recommended)
            result.check = check_dataset(problem, cases)
            result.check.attrs["runs"] = [r for e in evaluator.done for r in e.runs]
            result.refinement = _refinement(evaluator, problem, found, _relief(robust))
            if write:
                _write_recommendation(result, store)
                stored = result.check.drop_attrs(deep=False)
                stored.to_zarr(store, group=CHECK_GROUP, mode="w", consolidated=False)
                result.refinement.to_zarr(store, group=REFINE_GROUP, mode="w",
                                          consolidated=False)  # fmt: skip
        if write:
            with warnings.catch_warnings():  # not yet in the zarr 3 spec: zarr warns
                warnings.filterwarnings("ignore", message=".*[Cc]onsolidated metadata.*")
                zarr.consolidate_metadata(store)  # xr.open_zarr reads it without a warning
            _write_report(result, folder)
    return result


def _recommend(result: DesignResult, fields: dict) -> None:
    """Set the recommended relief of `result` with its worst case, lengths and peaks."""
    p = result.problem
    result.recommended = dict(fields)
    result.recommended_worst = perturbation_worst(p, fields)
    result.relief_length = {
        m: float(p.system.relief_length(m, fields[f"{m}_tpm_start"]))
        for m in p.table.meshes
        if fields[f"{m}_tpm_amount"] > 0
    }
    result.mode_peaks = _mode_peaks(p, fields)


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
    r, t, system = result.robust, result.problem.table, result.problem.system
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

    def row(name, amounts, starts, worst, bands=False):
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

    rec = result.recommended
    refined = rec != _relief(r)
    rows.append(
        row(
            "recommended (time-domain refined)" if refined else "recommended",
            {m: rec[f"{m}_tpm_amount"] for m in r.meshes},
            {m: rec.get(f"{m}_tpm_start", r.start[m]) for m in r.meshes},
            result.recommended_worst,
            bands=not refined,
        )
    )
    if refined:
        rows.append(row("perturbation optimum", r.amount, r.start, r.worst, bands=True))
    if np.isfinite(r.grid_worst):
        shape = (
            " x ".join(f"{r.starts[m].size} {m} starts" for m in r.meshes if len(r.meshes) == 1)
            or "the recommended starts"
        )
        rows.append(
            row(
                f"best of the equivalent grid ({t.grid_step / UM:g} um x {shape})",
                r.grid_amount,
                r.grid_start,
                r.grid_worst,
            )
        )
    rows.append(
        "| unmodified |" + " 0 | - | - |" * len(r.meshes) + f" {r.unmodified_worst / UM:.4g} | - |"
    )
    edges = []
    for m in r.meshes:
        for name, band, values in (
            ("start", r.start_band[m], r.starts[m]),
            ("amount", r.amount_band[m], np.array(t.bounds(m))),
        ):
            if np.isclose(band[0], values.min()) or np.isclose(band[1], values.max()):
                edges.append(f"{m} {name}")
    if edges:  # the band goes on beyond what was searched
        rows.append(
            "\n(grid edge: the " + " and ".join(edges) + " band reaches the end of the "
            "range searched; widen the starts or amount bounds of that gear to see all of it)"
        )
    return head + "\n\n" + "\n".join(rows)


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


def _markdown(result: DesignResult, figures: list[str]) -> str:
    p, t, r = result.problem, result.problem.table, result.robust
    modes = (
        ", ".join(
            f"{m} at order {o} ({f:.0f} Hz)"
            for (m, o), f in zip(p.targets, p.natural_frequencies, strict=True)
        )
        or "none excited"
    )
    lines = [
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
        "",
        summary_table(result),
        "",
    ]
    if r is None:
        return "\n".join(lines) + "\n"
    lines += [
        "The worst case of a design is over the protected (mode, order) pairs, the "
        "torques (their ends cover a range: the peak is affine in the load), the amount "
        "tolerance (exact) and the start tolerance (its ends and the nominal start). The "
        "equivalent grid is judged by the same worst case.",
        "",
        f"## {t.objective} of each protected mode and order at the recommended design [um]",
        "",
        "| mode | mesh order | torque [N m] | recommended | unmodified | reduction |",
        "|---|---|---|---|---|---|",
    ]
    peaks = result.mode_peaks[t.objective]
    for j in range(peaks.sizes["target"]):
        for torque in peaks["torque"].values:
            at = peaks.isel(target=j).sel(torque=torque)
            rec, unm = float(at.sel(case="recommended")), float(at.sel(case="unmodified"))
            lines.append(
                f"| {int(peaks['mode'][j])} | {int(peaks['mesh_order'][j])} | {torque:g} | "
                f"{rec / UM:.4g} | {unm / UM:.4g} | {_reduction(rec, unm)} |"
            )
    if result.check is not None:
        c = result.check
        refined = result.refinement
        lines += [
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
                f"Refined on the time-domain model: {refined.sizes['evaluation']} designs "
                "evaluated along the line that scales the perturbation optimum's amounts "
                "(golden section, bracket 0.5-1.5x, to "
                f"{t.check['refine_tolerance'] / UM:g} um or {t.check['refine_evaluations']} "
                "evaluations); the recommendation is the best design evaluated, group "
                f"`{DESIGN_STORE}/{REFINE_GROUP}`.",
            ]
        lines += [
            "",
            "The sweeps are engine surveys in this design's store, one per evaluated design "
            f"and protected (mode, order): `{DESIGN_STORE}/{EVALUATION_GROUP}/<k>/"
            "mode<N>_order<l>` (the variants along `system`; `survey status` and "
            "`survey verify` take them).",
        ]
    lines += ["", "## Figures", ""] + [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def _prefix(mesh: str) -> str:
    """Name prefix of a gear's design attrs, as for the [design] keys ("" for the sun)."""
    return "" if mesh == "sun" else f"{mesh}_"


def objective_store(result: DesignResult) -> xr.Dataset:
    """The robust objective over the start grid and along each amount (design.zarr):
    attrs `recommended_*` (the recommendation, `worst` its perturbation worst case) and
    `optimum_*` (the perturbation optimum, `optimum_worst`); with nothing excited only
    attrs, `excited` 0 and no relief recommended."""
    r, p = result.robust, result.problem
    attrs = {
        "spec_text": result.spec.text,
        "spec_hash": result.spec.hash,
        "results_version": RESULTS_VERSION,
        "relief": p.table.relief,
        "excited": int(p.excited),
        "protected_modes": list(p.modes),
        "protected_mesh_orders": list(p.mesh_orders),
        "unexcited_modes": list(p.unexcited_modes),
        "skipped": [f"mode {m} order {o}: {why}" for m, o, why in p.skipped],
    }
    if r is None:
        return xr.Dataset(attrs=attrs)
    attrs.update(
        worst=result.recommended_worst,
        optimum_worst=r.worst,
        unmodified_worst=r.unmodified_worst,
        grid_worst=r.grid_worst,
    )
    for m in r.meshes:
        attrs[f"recommended_{m}_tpm_amount"] = result.recommended[f"{m}_tpm_amount"]
        attrs[f"recommended_{m}_tpm_start"] = result.recommended[f"{m}_tpm_start"]
        attrs[f"optimum_{m}_tpm_amount"] = r.amount[m]
        attrs[f"optimum_{m}_tpm_start"] = r.start[m]
        attrs[f"grid_{m}_tpm_amount"] = r.grid_amount.get(m, float("nan"))
        attrs[f"grid_{m}_tpm_start"] = r.grid_start.get(m, float("nan"))
        attrs[f"{_prefix(m)}amount_band"] = list(r.amount_band[m])
        attrs[f"{_prefix(m)}start_band"] = list(r.start_band[m])
        attrs[f"{_prefix(m)}relief_length"] = result.relief_length.get(m, float("nan"))
    starts = tuple(f"{m}_tpm_start" for m in r.meshes)
    data = {
        "worst_case": (
            starts,
            r.worst_by_start,
            {"units": "m", "long_name": "worst weighted objective, minimax amounts"},
        )
    }
    for m in r.meshes:
        data[f"minimax_{m}_tpm_amount"] = (
            starts,
            r.amounts[m],
            {"units": "m", "long_name": f"{m} relief amount minimising the worst case"},
        )
        data["worst_case_by_amount" if m == "sun" else f"worst_case_by_{m}_amount"] = (
            f"{m}_tpm_amount",
            r.curve_worst[m],
            {
                "units": "m",
                "long_name": f"worst weighted objective along the {m} amount at the "
                "recommended starts (the other amount at its best)",
            },
        )
    coords = {f"{m}_tpm_start": r.starts[m] for m in r.meshes}
    coords.update({f"{m}_tpm_amount": r.curve_amounts[m] for m in r.meshes})
    return xr.Dataset(
        data,
        coords={  # units and meaning as the parameter schema declares them
            name: (
                name,
                values,
                {"units": PARAMETERS[name].unit, "long_name": PARAMETERS[name].description},
            )
            for name, values in coords.items()
        },  # fmt: skip
        attrs=attrs,
    )


# Root attrs a design store gets first (`objective_store`), before any of its data.
_DESIGN_ATTRS = {"spec_text", "relief", "worst"}


def _design_is_stored(store: Path, spec: Spec, overwrite: bool) -> bool:
    """Whether `store` holds this spec's design (kept, its check resumed). False when
    it must be written: absent, unfinished (no `spec_hash`, the attr written last) or
    `overwrite`; StoreMismatch when it holds another spec's design. Reads only."""
    try:
        attrs = dict(zarr.open_group(store, mode="r").attrs)
    except (FileNotFoundError, ValueError, zarr.errors.GroupNotFoundError):
        return False
    found = attrs.get("spec_hash")
    if found is None or overwrite:
        return False
    if found == spec.hash and results_version(attrs) != RESULTS_VERSION:
        # its check (time-domain sweeps) would resume from segments of other numbers
        raise StoreMismatch(version_refusal(f"--out {str(store.parent)!r}", attrs))
    if found != spec.hash:
        raise StoreMismatch(
            f"--out {str(store.parent)!r} holds the design of another spec (hash "
            f"{found[:12]}, this spec {spec.hash[:12]}): expected the same spec to resume "
            "its check, or --overwrite to replace it"
        )
    return True


def _clear(folder: Path) -> None:
    """Remove what `survey design` wrote into `folder` (the store, design.md, figures);
    StoreMismatch, with nothing removed, when `design.zarr` is not a design store that
    gear-survey wrote (its root attrs hold the spec and the relief) or is a symlink."""
    store = folder / DESIGN_STORE
    if store.is_symlink() or store.exists():
        attrs = (parse_json(store / "zarr.json") or {}).get("attributes")
        if store.is_symlink() or not isinstance(attrs, dict) or not _DESIGN_ATTRS <= set(attrs):
            raise StoreMismatch(
                f"--out {str(folder)!r} holds {DESIGN_STORE!r}, which is "
                + ("a symbolic link" if store.is_symlink() else "not a design gear-survey wrote")
                + " (it is not deleted, even with --overwrite): expected a new --out folder"
            )
        shutil.rmtree(store)
    for path in [folder / "design.md", *folder.glob("design_*.png")]:
        path.unlink(missing_ok=True)


def _write_design(result: DesignResult, store: Path) -> None:
    """The design store's root: the robust objective; `spec_hash` last, so that a
    store without it is an unfinished one."""
    data = objective_store(result)
    spec_hash = data.attrs.pop("spec_hash")
    data.to_zarr(store, mode="w", consolidated=False)
    zarr.open_group(store, mode="r+").attrs["spec_hash"] = spec_hash


def _write_recommendation(result: DesignResult, store: Path) -> None:
    """The root attrs of the recommendation after the time-domain judgement."""
    attrs = objective_store(result).attrs
    root = zarr.open_group(store, mode="r+")
    root.attrs.update({k: v for k, v in attrs.items() if k != "spec_hash"})


def _write_report(result: DesignResult, folder: Path) -> None:
    from ..analysis.design_figures import figures

    names = figures(result, folder)
    (folder / "design.md").write_text(_markdown(result, names), encoding="utf-8")
