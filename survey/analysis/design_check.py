"""The time-domain check of a relief design, as engine work: for each protected mode
one `timedomain` survey, a slow downward sweep of the mesh frequency through the
mode with the nonlinear model (every tooth pair's contact and separation,
docs/model.md) and the checked designs along a `system` axis of inline systems.
The engine runs them (chained segments, resumable, on the design's scheduler) into
the groups check/mode<N> of the design store; the prediction of the perturbation
solution (Eq. 29) is set beside them.

The measure is the sun rotation's amplitude at mesh order 1 (the component the
perturbation solution predicts), its largest value along the sweep.
"""

from __future__ import annotations

import contextlib
import tomllib
from pathlib import Path

import numpy as np
import xarray as xr

from ..engine.design import DesignProblem
from ..engine.methods import METHODS, SYSTEM_PARAMETERS
from ..engine.run import RunSummary, prepare, run_survey
from ..engine.schedulers import choose_scheduler, open_executor
from ..engine.spec import Spec, SpecError
from ..gears import PRESETS, PerturbationSolution
from ..gears.schema import PARAMETERS

__all__ = [
    "CHECK_GROUP",
    "check_designs",
    "check_executor",
    "check_specs",
    "check_torque",
    "group_path",
    "predictions",
    "read_check",
]

CHECK_GROUP = "check"  # the group of the design store that holds the check


def check_torque(problem: DesignProblem) -> float:
    """Torque of the check [N m]: the system's when the design covers it, else the
    middle of the design's torques."""
    lo, hi = min(problem.torques), max(problem.torques)
    torque = float(problem.system.torque)
    return torque if lo <= torque <= hi else (lo + hi) / 2


def _plain(value):
    return value.item() if isinstance(value, np.generic) else value


def _case_system(raw_system, origin: str, name: str, fields: dict) -> dict:
    """An inline system table: the design's own system with the case's fields stated."""
    stated = {k: _plain(v) for k, v in fields.items()}
    if isinstance(raw_system, dict):  # an inline [system] table: carried over as written
        return {**{k: v for k, v in raw_system.items() if k != "name"}, "name": name, **stated}
    # A system file by its absolute path, so that the check spec reads it from anywhere.
    base = raw_system if raw_system in PRESETS else str(Path(origin).resolve())
    return {"name": name, "base": base, **stated}


def check_specs(problem: DesignProblem, cases: dict, folder=None) -> dict[int, Spec]:
    """The check's time-domain spec of each protected mode (mode -> Spec).

    Parameters
    ----------
    problem : the design problem (its spec, system, modes and check settings)
    cases : {case name: {GearSystem field: value (SI)}}, each case the design's system
        with those fields stated
    folder : where a relative `base` of an inline [system] table starts (default the
        working directory, as for a spec given from Python)

    Returns
    -------
    Specs named <design>.check.mode<N>: the design spec's fixed system parameters
    (without the cases' fields), the check torque, `cycles` and `record_cycles` fixed
    (`steady_tolerance` 0), `segment_points` when the check sets it; [grid] `system`:
    one inline system per case, then `mesh_frequency`: `points` values downward over
    +/- `span` percent of the mode's natural frequency.
    """
    spec, settings = problem.spec, problem.table.check
    raw = tomllib.loads(spec.text)
    origin = next(iter(spec.systems.values())).origin
    named = {k for fields in cases.values() for k in fields}
    parameters = {
        k: v
        for k, v in raw.get("parameters", {}).items()
        if k in SYSTEM_PARAMETERS and k not in named
    }
    parameters.update(
        torque=check_torque(problem),
        cycles=settings["cycles"],
        record_cycles=settings["record_cycles"],
        steady_tolerance=0.0,  # the check integrates `cycles` at every point, as it says
    )
    if settings.get("segment_points"):
        parameters["segment_points"] = settings["segment_points"]
    systems = [_case_system(raw["system"], origin, n, f) for n, f in cases.items()]
    span = settings["span"] / 100
    specs = {}
    for mode, natural in zip(problem.modes, problem.natural_frequencies, strict=True):
        content = {
            "name": f"{spec.name}.check.mode{mode}",
            "method": "timedomain",
            "stiffness_model": spec.stiffness_model,
            "description": f"time-domain check of relief design {spec.name!r}, mode {mode}",
            "parameters": parameters,
            "grid": {
                "system": systems,
                "mesh_frequency": {
                    "start": natural * (1 + span),
                    "stop": natural * (1 - span),
                    "num": settings["points"],
                },
            },
        }
        specs[mode] = Spec.from_dict(content, folder)
    return specs


def group_path(store, mode: int) -> Path:
    """The engine store of mode `mode`'s check inside the design store."""
    return Path(store) / CHECK_GROUP / f"mode{mode}"


def check_designs(
    problem: DesignProblem,
    cases: dict,
    workers: int | None = None,
    scheduler: str | None = None,
    store=None,
    folder=None,
    progress: bool = False,
    log=None,
    executor=None,
) -> xr.Dataset:
    """Time-domain sweeps of each case through each protected mode, run by the engine.

    Parameters
    ----------
    problem : the design problem (its spec, system, modes and check settings)
    cases : {case name: {GearSystem field: value (SI)}}, e.g. {"recommended":
        {"sun_tpm_amount": a, "sun_tpm_start": s}, "unmodified": {"sun_tpm_amount": 0.0}}
    workers, scheduler : as for `survey run` (default auto: in this process when the
        check is predicted under 2 s of one core, else a local Dask cluster); one
        scheduler runs every mode's survey
    store : the design store; each mode's survey is its group check/mode<N>, resumed
        when there (only unfinished segments run). Default: a temporary folder
    folder : see `check_specs`
    progress, log : progress bar and messages (default stderr)
    executor : an Executor already opened (`check_executor`) to run on instead

    Returns
    -------
    The check read back from the store (`read_check`), with attrs `runs`: each mode's
    run summary (blocks computed and resumed, failed points, ok). SpecError,
    StoreMismatch (a check store of another spec) or StoreBusy before anything runs.
    """
    specs = check_specs(problem, cases, folder)
    with contextlib.ExitStack() as stack:
        if store is None:
            import tempfile

            store = stack.enter_context(tempfile.TemporaryDirectory(prefix="design-check-"))
        scheduler = scheduler or "auto"
        if executor is None:
            executor = stack.enter_context(check_executor(specs, scheduler, workers))
        for mode, spec in specs.items():  # every refusal before anything runs
            prepare(spec, group_path(store, mode), scheduler, workers)
        summaries = {
            mode: run_survey(
                spec,
                group_path(store, mode),
                scheduler,
                workers,
                progress=progress,
                log=log,
                executor=executor,
            )
            for mode, spec in specs.items()
        }
        check = read_check(store, problem.modes, predictions(problem, specs)).load()
    check.attrs["runs"] = [_run_record(mode, s) for mode, s in summaries.items()]
    return check


@contextlib.contextmanager
def check_executor(specs: dict, scheduler: str = "auto", workers: int | None = None):
    """One executor for all the check's surveys: --scheduler auto chooses by their
    predicted cost together, as `survey run` does for one survey. SpecError when the
    scheduler cannot start."""
    timedomain = METHODS["timedomain"]
    predicted = sum(
        timedomain.cost(s, dict(zip(s.grid, s.shape, strict=True))) for s in specs.values()
    )
    opened = choose_scheduler(scheduler, predicted)
    with contextlib.ExitStack() as stack:
        try:
            executor = stack.enter_context(open_executor(opened, workers))
        except (ValueError, OSError, TimeoutError) as err:
            raise SpecError(f"--scheduler {scheduler!r} could not be started: {err}") from None
        if opened != scheduler:
            executor.description += f" (--scheduler auto: predicted {predicted:.2g} s of one core)"
        yield executor


def _run_record(mode: int, summary: RunSummary) -> dict:
    return {
        "mode": mode,
        "store": str(summary.store),
        "computed_blocks": summary.computed_blocks,
        "resumed_blocks": summary.resumed_blocks,
        "failed_points": summary.store_failed_points,
        "ok": summary.ok,
        "messages": list(summary.messages),
    }


def predictions(problem: DesignProblem, specs: dict) -> xr.DataArray:
    """The sun rotation peak of Eq. 29 [m] of each case (a system of the check specs)
    and mode, at the check torque."""
    first = next(iter(specs.values()))
    names = list(first.system_names)
    values = [
        [
            float(
                PerturbationSolution(
                    first.resolve(n).system, problem.stiffness_model, mode
                ).peaks()["sun_rotation_peak"]
            )
            for mode in problem.modes
        ]
        for n in names
    ]
    return xr.DataArray(
        values,
        dims=("case", "mode"),
        coords={"case": np.array(names, dtype=object), "mode": list(problem.modes)},
        attrs={"units": "m", "long_name": "sun rotation peak, perturbation solution (Eq. 29)"},
    )


def read_check(store, modes, predicted: xr.DataArray) -> xr.Dataset:
    """The check of the design store: each mode's group check/mode<N> (an engine store)
    as one Dataset along (case, mode, point), with the prediction beside it.

    Returns
    -------
    `mesh_frequency` [Hz] (mode, point): each mode's downward sweep;
    `sun_rotation_first_order` [m] and `contact_loss` [1] along (case, mode, point);
    `timedomain_peak` [m] (case, mode): the largest first-order amplitude along the
    sweep; `perturbation_peak` [m] (case, mode): `predicted`; `sun_tpm_amount`,
    `sun_tpm_start`, `ring_tpm_amount`, `ring_tpm_start` [m, rad] along `case`: the
    reliefs each case ran with; attrs
    `torque` [N m], `cycles`, `record_cycles` (of the check surveys) and
    `sun_tpm_start` [rad] (of the first case).
    """
    opened = [xr.open_zarr(group_path(store, m), consolidated=False) for m in modes]
    sweeps = [
        ds[["sun_rotation_orders", "contact_loss"]]
        .drop_vars("mesh_frequency")
        .rename({"system": "case", "mesh_frequency": "point"})
        for ds in opened
    ]
    stacked = xr.concat(sweeps, dim="mode").assign_coords(mode=list(modes))
    first = stacked["sun_rotation_orders"].sel(mesh_order=1, drop=True)
    first = first.transpose("case", "mode", "point").assign_attrs(
        units="m", long_name="sun rotation amplitude at mesh order 1 (time domain)"
    )
    ds = opened[0]
    case = np.array(ds["system"].values, dtype=object)  # variable-length strings in zarr
    settings = tomllib.loads(ds.attrs["spec_text"])["parameters"]
    relief = {
        name: ("case", ds[name].values, {"units": PARAMETERS[name].unit,
                                         "long_name": PARAMETERS[name].description})
        for name in ("sun_tpm_amount", "sun_tpm_start", "ring_tpm_amount", "ring_tpm_start")
    }  # fmt: skip
    return xr.Dataset(
        {
            "sun_rotation_first_order": first,
            "contact_loss": stacked["contact_loss"].transpose("case", "mode", "point"),
            "timedomain_peak": first.max("point").assign_attrs(
                units="m", long_name="largest sun rotation mesh-order-1 amplitude"
            ),
            "perturbation_peak": predicted.reindex(case=case),
        },
        coords={
            "case": case,
            "mode": list(modes),
            "mesh_frequency": (
                ("mode", "point"),
                np.array([d["mesh_frequency"].values for d in opened]),
                {"units": "Hz", "long_name": "mesh frequency (downward sweep)"},
            ),
            **relief,
        },
        attrs={
            "torque": float(ds["torque"].values[0]),
            "cycles": int(settings["cycles"]),
            "record_cycles": int(settings["record_cycles"]),
            "sun_tpm_start": float(ds["sun_tpm_start"].values[0]),
        },
    )
