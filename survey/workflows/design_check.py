"""The nonlinear model as the judge of a relief design, as engine work.

A design is evaluated by `timedomain` surveys, one per protected (mode i, mesh order
l): a slow downward sweep of the mesh frequency through the resonance l f_mesh = f_i
with the nonlinear model (every tooth pair's contact and separation, docs/model.md),
read at mesh order l. Its variants, along a `system` axis of inline systems, are the
design's worst case as the perturbation design scores it: both ends of the torque
range and both ends of the amount tolerance of each relieved gear (every corner).
A design's time-domain worst case is the largest weighted peak over its pairs and
variants. The engine runs each evaluation (chained segments, resumable, on the
design's scheduler) into the group evaluation/<k>/mode<N>_order<l> of the design
store; the evaluations are deterministic, so a killed design resumes each of them.

`refine` searches the recommended amounts on this worst case (a golden section along
the line that scales every designed amount, Kiefer 1953), and `check_dataset` sets the
checked designs side by side with the perturbation solution's prediction (Eq. 29) and
their agreement.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import tomllib
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from ..engine.methods import METHODS, SYSTEM_PARAMETERS
from ..engine.run import RunSummary, prepare, run_survey
from ..engine.schedulers import choose_scheduler, open_executor
from ..engine.store.read import open_written
from ..engine.store.write import create_groups
from ..errors import SpecError
from ..gears import PRESETS, PerturbationSolution
from ..gears.relief_optimum import RELIEF_FLOOR
from ..gears.schema import PARAMETERS
from ..spec.design import DesignProblem
from ..spec.model import Spec

__all__ = [
    "AGREEMENT_BAND",
    "CHECK_GROUP",
    "EVALUATION_GROUP",
    "Evaluation",
    "Evaluator",
    "agreement_flags",
    "check_dataset",
    "check_executor",
    "evaluation_specs",
    "group_path",
    "refine",
    "scaled",
    "variant_name",
    "variants",
]

CHECK_GROUP = "check"  # the design store's group of the checked designs side by side
EVALUATION_GROUP = "evaluation"  # its engine stores, evaluation/<k>/mode<N>_order<l>
AGREEMENT_BAND = (0.8, 1.25)  # time-domain / perturbation peak taken as agreeing [1]
AGREEMENT_FLOOR = 0.1  # below this fraction of the unmodified peak the ratio means nothing
_PHI = (math.sqrt(5) - 1) / 2
_RELIEF = ("sun_tpm_amount", "sun_tpm_start", "ring_tpm_amount", "ring_tpm_start")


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


def variants(problem: DesignProblem, fields: dict) -> dict:
    """{(torque [N m], amount errors [m] per designed gear): GearSystem fields} of a
    design (`fields`: its relief [m, rad]): each end of the torque range x each corner
    of the amount tolerance on the relieved gears (amount > 0; an unmodified gear has
    no tolerance, error 0)."""
    torques = sorted({min(problem.torques), max(problem.torques)})
    tolerance = problem.table.tolerance_amount
    meshes = problem.table.meshes
    ends = {
        m: (-tolerance, tolerance) if tolerance > 0 and fields[f"{m}_tpm_amount"] > 0 else (0.0,)
        for m in meshes
    }
    out = {}
    for torque in torques:
        for errors in itertools.product(*(ends[m] for m in meshes)):
            shifted = {**fields, "torque": torque}
            for m, e in zip(meshes, errors, strict=True):
                shifted[f"{m}_tpm_amount"] = fields[f"{m}_tpm_amount"] + e
            out[torque, errors] = shifted
    return out


def variant_name(problem: DesignProblem, key: tuple) -> str:
    """`800 N m, sun -2 um` for a variant key of `variants`."""
    torque, errors = key
    words = [f"{torque:g} N m"]
    words += [f"{m} {e / 1e-6:+g} um" for m, e in zip(problem.table.meshes, errors, strict=True)
              if e != 0]  # fmt: skip
    return ", ".join(words)


def evaluation_specs(
    problem: DesignProblem, index: int, fields: dict, folder=None
) -> dict[tuple, Spec]:
    """The time-domain spec of each protected (mode, order) of evaluation `index`.

    Specs named <design>.evaluation<k>.mode<N>.order<l>: the design spec's fixed system
    parameters (without the variants' fields), `cycles` and `record_cycles` fixed
    (`steady_tolerance` 0), `segment_points` when the check sets it; [grid] `system`:
    one inline system per variant, then `mesh_frequency`: `points` values downward over
    +/- `span` percent of the resonance f_i / l.
    """
    spec, settings = problem.spec, problem.table.check
    raw = tomllib.loads(spec.text)
    origin = next(iter(spec.systems.values())).origin
    cases = variants(problem, fields)
    named = {k for f in cases.values() for k in f}
    parameters = {
        k: v
        for k, v in raw.get("parameters", {}).items()
        if k in SYSTEM_PARAMETERS and k not in named
    }
    parameters.update(
        cycles=settings["cycles"],
        record_cycles=settings["record_cycles"],
        steady_tolerance=0.0,  # the check integrates `cycles` at every point, as it says
    )
    if settings.get("segment_points"):
        parameters["segment_points"] = settings["segment_points"]
    systems = [
        _case_system(raw["system"], origin, variant_name(problem, k), f) for k, f in cases.items()
    ]
    span = settings["span"] / 100
    specs = {}
    for (mode, order), natural in zip(problem.targets, problem.natural_frequencies, strict=True):
        resonance = natural / order
        content = {
            "name": f"{spec.name}.evaluation{index}.mode{mode}.order{order}",
            "method": "timedomain",
            "stiffness_model": spec.stiffness_model,
            "description": f"time-domain evaluation {index} of relief design {spec.name!r}, "
            f"mode {mode} at mesh order {order}",
            "parameters": parameters,
            "grid": {
                "system": systems,
                "mesh_frequency": {
                    "start": resonance * (1 + span),
                    "stop": resonance * (1 - span),
                    "num": settings["points"],
                },
            },
        }
        specs[mode, order] = Spec.from_dict(content, folder)
    return specs


def group_path(store, index: int, mode: int, order: int) -> Path:
    """The engine store of evaluation `index`, (mode, order), inside the design store."""
    return Path(store) / EVALUATION_GROUP / str(index) / f"mode{mode}_order{order}"


@dataclass
class Evaluation:
    """One design judged by the nonlinear model.

    index: its evaluation number (its store group); fields: its relief [m, rad];
    variants: {variant name: fields}; sweeps: {(mode, order): (mesh frequency [Hz]
    (point,), sun rotation amplitude at mesh order l [m] (variant, point))}; peak:
    {(mode, order): largest amplitude along the sweep per variant [m]}; predicted: the
    same from the perturbation solution (Eq. 29) [m]; worst: the largest weighted peak
    over pairs and variants [m]; runs: each survey's run record.
    """

    index: int
    fields: dict
    variants: dict
    sweeps: dict
    peak: dict
    predicted: dict
    worst: float
    runs: list


class Evaluator:
    """Runs and reads evaluations of designs of one problem, each design once.

    Parameters
    ----------
    problem : the design problem
    store : the design store (a temporary folder when None is given by the caller)
    executor : an Executor to run on (`check_executor`)
    scheduler, workers : recorded with each run, as for `survey run`
    folder : where a relative `base` of an inline [system] table starts
    progress, log : progress bars and messages
    """

    def __init__(self, problem, store, executor, scheduler="auto", workers=None, folder=None,
                 progress=False, log=None):  # fmt: skip
        self.problem, self.store, self.executor = problem, Path(store), executor
        self.scheduler, self.workers, self.folder = scheduler, workers, folder
        self.progress, self.log = progress, log
        self.done: list[Evaluation] = []

    def _key(self, fields):
        """The design's relief to 1e-12 (m, rad); None for a field the design leaves
        as the system has it."""
        return tuple(round(float(fields[k]), 12) if k in fields else None for k in _RELIEF)

    def evaluate(self, fields: dict) -> Evaluation:
        """The design of relief `fields` judged by the time-domain model (a stored
        evaluation when the same design was evaluated before in this run)."""
        for done in self.done:
            if self._key(done.fields) == self._key(fields):
                return done
        index = len(self.done)
        specs = evaluation_specs(self.problem, index, fields, self.folder)
        create_groups(self.store, EVALUATION_GROUP, f"{EVALUATION_GROUP}/{index}")
        for (mode, order), spec in specs.items():  # every refusal before anything runs
            prepare(spec, group_path(self.store, index, mode, order), self.scheduler,
                    self.workers)  # fmt: skip
        runs = []
        for (mode, order), spec in specs.items():
            summary = run_survey(
                spec, group_path(self.store, index, mode, order), self.scheduler,
                self.workers, progress=self.progress, log=self.log, executor=self.executor,
            )  # fmt: skip
            runs.append(_run_record(index, mode, order, summary))
        found = self._read(index, fields, specs, runs)
        self.done.append(found)
        return found

    def _read(self, index, fields, specs, runs) -> Evaluation:
        p = self.problem
        cases = variants(p, fields)
        sweeps, peak, predicted = {}, {}, {}
        for (mode, order), spec in specs.items():
            path = group_path(self.store, index, mode, order)
            with open_written(path) as ds:
                amplitude = ds["sun_rotation_orders"].sel(mesh_order=order).values
                frequency = ds["mesh_frequency"].values
            sweeps[mode, order] = (frequency, amplitude)
            with warnings.catch_warnings():  # a failed sweep is NaN: its peak too
                warnings.simplefilter("ignore", RuntimeWarning)
                peak[mode, order] = np.nanmax(amplitude, axis=-1)
            predicted[mode, order] = np.array([
                float(PerturbationSolution(spec.resolve(n).system, p.stiffness_model, mode,
                                           order).peaks()["sun_rotation_peak"])
                for n in spec.system_names
            ])  # fmt: skip
        weight = dict(zip(p.targets, p.weights, strict=True))
        worst = max(weight[t] * float(np.max(peak[t])) for t in p.targets)
        return Evaluation(index, dict(fields), cases, sweeps, peak, predicted, worst, runs)


def _run_record(index: int, mode: int, order: int, summary: RunSummary) -> dict:
    return {
        "evaluation": index,
        "mode": mode,
        "mesh_order": order,
        "store": str(summary.store),
        "computed_blocks": summary.computed_blocks,
        "resumed_blocks": summary.resumed_blocks,
        "failed_points": summary.store_failed_points,
        "ok": summary.ok,
        "messages": list(summary.messages),
    }


@contextlib.contextmanager
def check_executor(specs: dict, scheduler: str = "auto", workers: int | None = None,
                   evaluations: int = 1):  # fmt: skip
    """One executor for all the check's surveys: --scheduler auto chooses by their
    predicted cost together (`specs`: one evaluation's, times `evaluations`), as
    `survey run` does for one survey. SpecError when the scheduler cannot start."""
    timedomain = METHODS["timedomain"]
    predicted = evaluations * sum(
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


def scaled(problem: DesignProblem, fields: dict, scale: float) -> dict:
    """`fields` with every designed amount times `scale` (the starts kept)."""
    out = dict(fields)
    for m in problem.table.meshes:
        out[f"{m}_tpm_amount"] = fields[f"{m}_tpm_amount"] * scale
    return out


def _scale_limits(problem: DesignProblem, fields: dict) -> tuple[float, float]:
    """(low, high) of the scale that keeps every designed, relieved amount inside its
    bounds and above its tolerance (every made part relieved)."""
    t = problem.table
    lo, hi = 0.0, math.inf
    for m in t.meshes:
        amount = fields[f"{m}_tpm_amount"]
        if amount > 0:
            low, high = t.bounds(m)
            lo = max(lo, max(low, t.tolerance_amount + RELIEF_FLOOR) / amount)
            hi = min(hi, high / amount)
    return lo, hi


def refine(evaluator: Evaluator, optimum: dict) -> list[Evaluation]:
    """The golden-section search of the time-domain worst case along the line that
    scales every designed amount of the perturbation optimum `optimum` (its fields),
    the starts kept.

    The bracket is [0.5, 1.5] x the optimum (within the amount bounds); when the search
    converges on an end of it (a quarter of its width left, that end kept), the
    bracket is extended once by its width beyond that end. The search stops when the
    bracket is `refine_tolerance` of the largest amount wide or after
    `refine_evaluations` evaluations (the optimum itself the first).
    Returns the evaluations in order.
    """
    problem = evaluator.problem
    settings = problem.table.check
    largest = max(optimum[f"{m}_tpm_amount"] for m in problem.table.meshes)
    lowest, highest = _scale_limits(problem, optimum)
    tolerance = settings["refine_tolerance"] / largest
    budget = settings["refine_evaluations"]
    found = [evaluator.evaluate(optimum)]
    scores = {1.0: np.nan_to_num(found[0].worst, nan=np.inf)}

    def f(scale):
        if scale not in scores:  # a failed (NaN) evaluation is never the best
            found.append(evaluator.evaluate(scaled(problem, optimum, scale)))
            scores[scale] = np.nan_to_num(found[-1].worst, nan=np.inf)
        return scores[scale]

    lo0, hi0 = max(0.5, lowest), min(1.5, highest)
    if hi0 - lo0 <= tolerance:
        return found
    width, extended = hi0 - lo0, False
    lo, hi = lo0, hi0
    x1, x2 = hi - _PHI * (hi - lo), lo + _PHI * (hi - lo)
    f1, f2 = f(x1), f(x2)
    while hi - lo > tolerance and len(found) < budget:
        if not extended and hi - lo < width / 4 and (hi == hi0 or lo == lo0):
            # converging on an end of the bracket: the best may lie beyond it, so the
            # bracket is extended once by its width on that side, the rest kept
            extended = True
            wider = (lo, min(hi0 + width, highest)) if hi == hi0 else (
                max(lo0 - width, lowest), hi)  # fmt: skip
            if wider != (lo, hi) and len(found) + 2 <= budget:  # room, and within bounds
                lo, hi = wider
                x1, x2 = hi - _PHI * (hi - lo), lo + _PHI * (hi - lo)
                f1, f2 = f(x1), f(x2)
            continue
        if f1 <= f2:  # the minimiser lies in [lo, x2]
            hi, x2, f2 = x2, x1, f1
            x1 = hi - _PHI * (hi - lo)
            f1 = f(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + _PHI * (hi - lo)
            f2 = f(x2)
    return found


def _standard_variants(problem: DesignProblem) -> list:
    """The variant keys of a design that relieves every designed gear."""
    return list(variants(problem, {f"{m}_tpm_amount": 1.0 for m in problem.table.meshes}))


def check_dataset(problem: DesignProblem, cases: dict) -> xr.Dataset:
    """The checked designs side by side: {case name: Evaluation} as one Dataset.

    Returns
    -------
    Along `case`, `variant` (torque and amount error), `mode`, `mesh_order` (the
    protected orders; NaN where a mode is not protected at an order) and `point`:
    `mesh_frequency` [Hz] (mode, mesh_order, point): each downward sweep;
    `sun_rotation_order_amplitude` [m] (case, variant, mode, mesh_order, point): the
    sun rotation at mesh order l; `timedomain_order_peak` and `perturbation_order_peak`
    [m] (case, variant, mode, mesh_order): its largest value and Eq. 29's;
    `timedomain_peak` and `perturbation_peak` [m] (case, mode): the worst of those over
    the mode's orders and the variants; `agreement` [1] (case, mode): the ratio of the
    two worst values per order, the one farthest from 1 over the mode's orders;
    `timedomain_worst` and `perturbation_worst` [m] (case): the design's worst weighted
    peak; the relief of each case along `case`; attrs `torques`, `cycles`,
    `record_cycles`, `tolerance_amount`.
    """
    p = problem
    standard = _standard_variants(p)
    modes, orders = sorted(set(p.modes)), sorted(set(p.mesh_orders))
    frequency, amplitude, td, pert = _side_by_side(p, cases, standard, modes, orders)
    weight = dict(zip(p.targets, p.weights, strict=True))
    w = np.array([[weight.get((m, o), np.nan) for o in orders] for m in modes])
    worst = _worst_cases(td, pert, w)
    metres = {"units": "m"}
    relief = {
        name: ("case", [e.fields.get(name, getattr(p.system, name)) for e in cases.values()],
               {"units": PARAMETERS[name].unit, "long_name": PARAMETERS[name].description})
        for name in _RELIEF
    }  # fmt: skip
    dims4 = ("case", "variant", "mode", "mesh_order")
    data = {
        "sun_rotation_order_amplitude": (
            (*dims4, "point"), amplitude,
            {**metres, "long_name": "sun rotation amplitude at the mesh order (time domain)"},
        ),
        "timedomain_order_peak": (
            dims4, td, {**metres, "long_name": "largest of it along the sweep"},
        ),
        "perturbation_order_peak": (
            dims4, pert,
            {**metres, "long_name": "sun rotation peak, perturbation solution (Eq. 29)"},
        ),
    }  # fmt: skip
    data.update({name: (dims, values, {"units": units, "long_name": long_name})
                 for name, (dims, values, units, long_name) in worst.items()})  # fmt: skip
    return xr.Dataset(
        data,
        coords={
            "case": np.array(list(cases), dtype=object),
            "variant": np.array([variant_name(p, k) for k in standard], dtype=object),
            "mode": modes,
            "mesh_order": orders,
            "mesh_frequency": (
                ("mode", "mesh_order", "point"), frequency,
                {"units": "Hz", "long_name": "mesh frequency (downward sweep)"},
            ),
            **relief,
        },
        attrs={
            "torques": sorted({min(p.torques), max(p.torques)}),
            "cycles": int(p.table.check["cycles"]),
            "record_cycles": int(p.table.check["record_cycles"]),
            "tolerance_amount": float(p.table.tolerance_amount),
        },
    )  # fmt: skip


def _side_by_side(p: DesignProblem, cases: dict, standard: list, modes: list, orders: list):
    """(mesh frequency (mode, order, point), amplitude (case, variant, mode, order,
    point), time-domain and perturbation peaks (case, variant, mode, order)) of the
    checked designs, each variant at its place in `standard`; NaN where a mode is not
    protected at an order."""
    points = p.table.check["points"]
    shape = (len(cases), len(standard), len(modes), len(orders))
    amplitude = np.full(shape + (points,), np.nan)
    td, pert = np.full(shape, np.nan), np.full(shape, np.nan)
    frequency = np.full((len(modes), len(orders), points), np.nan)
    for c, evaluation in enumerate(cases.values()):
        own = list(evaluation.variants)
        relieved = [evaluation.fields[f"{m}_tpm_amount"] > 0 for m in p.table.meshes]
        for v, (torque, errors) in enumerate(standard):
            # the evaluation's variant of the same torque and amount errors (none on an
            # unmodified gear)
            key = (torque, tuple(e if r else 0.0 for e, r in zip(errors, relieved, strict=True)))
            match = own.index(key)
            for (mode, order), (f, a) in evaluation.sweeps.items():
                i, j = modes.index(mode), orders.index(order)
                frequency[i, j] = f
                amplitude[c, v, i, j] = a[match]
                td[c, v, i, j] = evaluation.peak[mode, order][match]
                pert[c, v, i, j] = evaluation.predicted[mode, order][match]
    return frequency, amplitude, td, pert


def _worst_cases(td: np.ndarray, pert: np.ndarray, w: np.ndarray) -> dict:
    """{name: (dims, values, units, long_name)} of the worst peaks per (case, mode) and per
    case (weighted by `w` (mode, order)) and the agreement of the two models, from the
    time-domain and perturbation peaks `td`, `pert` (case, variant, mode, order) [m]."""
    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        # a failed sweep is NaN, and so is every worst case over it alone
        warnings.simplefilter("ignore", RuntimeWarning)
        per_order = np.nanmax(td, axis=1) / np.nanmax(pert, axis=1)  # (case, mode, order)
        distance = np.where(np.isfinite(per_order), np.abs(np.log(per_order)), -1.0)
        pick = np.argmax(distance, axis=-1)
        agreement = np.take_along_axis(per_order, pick[..., None], -1)[..., 0]
        td_mode, pert_mode = np.nanmax(td, axis=(1, 3)), np.nanmax(pert, axis=(1, 3))
        td_worst = np.nanmax(np.nanmax(td, axis=1) * w, axis=(1, 2))
        pert_worst = np.nanmax(np.nanmax(pert, axis=1) * w, axis=(1, 2))
    by_mode = ("case", "mode")
    return {
        "timedomain_peak": (by_mode, td_mode, "m", "worst time-domain peak over the "
                            "mode's orders and the variants"),
        "perturbation_peak": (by_mode, pert_mode, "m", "worst perturbation peak (Eq. 29) "
                              "over the mode's orders and the variants"),
        "agreement": (by_mode, agreement, "1", "timedomain_peak / perturbation_peak of the "
                      "worst variant, the order farthest from 1"),
        "timedomain_worst": ("case", td_worst, "m",
                             "worst weighted time-domain peak of the design"),
        "perturbation_worst": ("case", pert_worst, "m",
                               "worst weighted perturbation peak of the design"),
    }  # fmt: skip


def agreement_flags(check: xr.Dataset) -> list[tuple]:
    """(case, mode, agreement) of every checked mode whose agreement lies outside
    AGREEMENT_BAND where its perturbation peak is above AGREEMENT_FLOOR of the
    unmodified gear's (near an optimum the first-order peak is small and higher-order
    terms dominate, so the ratio means nothing there)."""
    out = []
    reference = check["perturbation_peak"].sel(case="unmodified")
    lo, hi = AGREEMENT_BAND
    for case in check["case"].values:
        for mode in check["mode"].values:
            ratio = float(check["agreement"].sel(case=case, mode=mode))
            pert = float(check["perturbation_peak"].sel(case=case, mode=mode))
            if pert > AGREEMENT_FLOOR * float(reference.sel(mode=mode)) and not (
                lo <= ratio <= hi
            ):
                out.append((str(case), int(mode), ratio))
    return out
