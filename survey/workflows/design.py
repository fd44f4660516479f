"""`survey design`: the robust relief (sun, ring or both) of a spec's [design] table, against the
unmodified gear and the best point of an equivalent grid, with its near-optimal
band, checked by time-domain sweeps (engine surveys in the design store's group
`check`), written as design.md, figures and the store design.zarr in its own
folder (docs/spec.md).
"""

from __future__ import annotations

import contextlib
import itertools
import sys
import tempfile
from pathlib import Path

import numpy as np
import xarray as xr

from ..engine.lock import StoreLock
from ..engine.schedulers import check_scheduler
from ..engine.store.write import consolidate
from ..errors import SpecError
from ..gears import PerturbationSolution
from ..gears.robust import RobustDesign, robust_relief
from ..gears.schema import PARAMETERS
from ..spec.design import CHECK_DEFAULTS, DesignProblem, DesignTable, design_problem
from ..spec.model import Spec, load_spec
from .design_check import (
    EVALUATION_GROUP,
    Evaluator,
    check_dataset,
    check_executor,
    evaluation_specs,
    refine,
)
from .design_report import write_report
from .design_result import DESIGN_STORE, DesignResult, relief_fields
from .design_store import clear, design_is_stored, write_check, write_design

__all__ = ["check_cases", "default_folder", "design", "perturbation_worst"]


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


def check_cases(robust: RobustDesign, table: DesignTable, recommended: dict | None = None) -> dict:
    """The designs of the time-domain check, {case name: {GearSystem field: value}}:
    the recommended relief (default the perturbation optimum), the perturbation
    optimum beside a `recommended` one (refined on the time domain; the same design
    when the refinement found none better), the unmodified gear (every relieved
    amount 0) and the neighbours with every designed amount of the recommendation
    scaled by -/+ `neighbour` percent [m, rad]."""
    percent = (table.check or CHECK_DEFAULTS)["neighbour"]
    optimum = relief_fields(robust)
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
    optimum = relief_fields(robust)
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
    _refuse(spec, scheduler, workers)
    folder = _folder(spec, out) if write else None
    problem = design_problem(spec)
    robust = _robust(problem) if problem.excited else None
    result = DesignResult(
        spec=spec, problem=problem, robust=robust, relief_length={}, mode_peaks=None,
        check=None, folder=folder,
    )  # fmt: skip
    if robust is not None:
        _recommend(result, relief_fields(robust))
    checking = robust is not None and bool(problem.table.check) and check is not False
    with contextlib.ExitStack() as held, contextlib.ExitStack() as stack:
        # as `survey run`: the scheduler starts before anything is written, the lease
        # is taken before the store is examined and released after the scheduler closed
        executor = None
        if checking:
            executor = stack.enter_context(_executor(result, spec_folder, scheduler, workers))
        if write:
            store = folder / DESIGN_STORE
            held.enter_context(StoreLock(store, log=log))  # released after the scheduler
            _start_store(result, store, overwrite, log)
        elif checking:
            store = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="design-")))
        if checking:
            options = {"progress": progress, "log": log, "folder": spec_folder}
            _check(result, Evaluator(problem, store, executor, scheduler, workers, **options))
            if write:
                write_check(result, store)
        if write:
            consolidate(store)
            write_report(result, folder)
    return result


def _refuse(spec: Spec, scheduler: str, workers: int | None) -> None:
    """SpecError for a spec without a [design] table or a scheduler that cannot be."""
    if spec.design is None:
        raise SpecError(
            f"spec {spec.name!r} has no [design] table: expected one (docs/spec.md, [design])"
        )
    try:
        check_scheduler(scheduler, workers)
    except ValueError as err:
        raise SpecError(str(err)) from None


def _robust(problem: DesignProblem) -> RobustDesign:
    """The perturbation design: the robust relief of the problem's [design] table."""
    t = problem.table
    return robust_relief(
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


def _executor(result: DesignResult, spec_folder, scheduler: str, workers: int | None):
    """The check's executor, chosen (--scheduler auto) by the predicted cost of the
    evaluations the check will run: the refinement's budget and three cases, or four."""
    t = result.problem.table
    first = evaluation_specs(result.problem, 0, relief_fields(result.robust), spec_folder)
    expected = (t.check["refine_evaluations"] + 3) if t.check["refine"] else 4
    return check_executor(first, scheduler, workers, evaluations=expected)


def _start_store(result: DesignResult, store: Path, overwrite: bool, log) -> None:
    """Keep a design store of this spec (its check resumes), else write it afresh."""
    if design_is_stored(store, result.spec, overwrite):
        print(f"{result.spec.name}: {store} holds this spec's design: kept", file=log)
    else:
        clear(store.parent)
        write_design(result, store)


def _check(result: DesignResult, evaluator: Evaluator) -> None:
    """The time-domain judgement into `result`: its recommendation, check and refinement."""
    problem, robust = result.problem, result.robust
    recommended, cases, found = _judge(evaluator, problem, robust)
    _recommend(result, recommended)
    result.check = check_dataset(problem, cases)
    result.check.attrs["runs"] = [r for e in evaluator.done for r in e.runs]
    result.refinement = _refinement(evaluator, problem, found, relief_fields(robust))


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
