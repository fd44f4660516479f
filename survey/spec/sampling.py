"""Sampled designs for global sensitivity (SALib): a spec's [sample] table
(docs/spec.md) becomes rows along a `sample` dimension, kept in SALib's order so that
its analysers can read the outputs back.

Every problem of the table raises SpecError naming the key, the value and what was
expected.
"""

from __future__ import annotations

import numpy as np

from ..engine.store.format import SAMPLE
from ..errors import SpecError
from ..gears.schema import PARAMETERS

__all__ = ["SAMPLERS", "analyse", "draw_sample", "parse_sample", "problem"]

SAMPLERS = ("sobol", "morris")
_KEYS = ("method", "n", "seed", "bounds")
_LOWEST = {"n": 1, "seed": 0}  # the least value of each integer setting


def parse_sample(table: dict, convert, parameters: dict, grid: dict) -> tuple[dict, dict]:
    """[sample]: method, n, seed and {name: [low, high]} bounds -> (settings, rows).

    convert(name, value) -> SI value: the spec's own conversion and rule check of a
    parameter (raises SpecError naming it). parameters, grid: the names already
    fixed or on an axis, which may not be sampled too. ({}, {}) without a table.
    """
    if not table:
        return {}, {}
    unknown = sorted(set(table) - set(_KEYS))
    if unknown:
        raise SpecError(f"[sample] key {unknown[0]!r} is unknown: expected {', '.join(_KEYS)}")
    kind = table.get("method", "sobol")
    if kind not in SAMPLERS:
        raise SpecError(f"[sample] method = {kind!r} is unknown: expected one of {SAMPLERS}")
    n, seed = table.get("n", 64), table.get("seed", 0)
    for key, value in (("n", n), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int) or value < _LOWEST[key]:
            raise SpecError(
                f"[sample] {key} = {value!r} is invalid: expected an integer >= {_LOWEST[key]}"
            )
    bounds = _bounds(table.get("bounds", {}), convert, parameters, grid)
    settings = {
        "method": kind,
        "n": n,
        "seed": seed,
        "bounds": {k: list(v) for k, v in bounds.items()},
    }
    return settings, draw_sample(kind, n, seed, bounds)


def _bounds(table, convert, parameters: dict, grid: dict) -> dict:
    """[sample.bounds]: name -> (low, high) in SI, each a real-valued parameter."""
    if not isinstance(table, dict) or not table:
        raise SpecError("[sample.bounds] is missing or empty: expected name = [low, high]")
    bounds = {}
    for name, pair in table.items():
        where = f"[sample.bounds] {name}"
        if name in parameters or name in grid or name == SAMPLE:
            raise SpecError(f"{where} is also in [parameters] or [grid]: expected one place")
        if not isinstance(pair, list) or len(pair) != 2:
            raise SpecError(f"{where} = {pair!r} is invalid: expected [low, high]")
        lo, hi = (convert(name, v) for v in pair)
        if PARAMETERS[name].kind != "float" or not lo < hi:
            raise SpecError(
                f"{where} = {pair!r} is invalid: expected a real-valued parameter with low < high"
            )
        bounds[name] = (lo, hi)
    return bounds


def problem(bounds: dict) -> dict:
    """SALib problem from {name: (low, high)} in SI."""
    return {
        "num_vars": len(bounds),
        "names": list(bounds),
        "bounds": [[float(lo), float(hi)] for lo, hi in bounds.values()],
    }


def draw_sample(method: str, n: int, seed: int, bounds: dict) -> dict[str, np.ndarray]:
    """Rows of the design: Sobol (Saltelli, first and total order, n (D + 2) rows) or
    Morris (n trajectories, 4 levels, n (D + 1) rows); {name: values}."""
    from SALib.sample import morris, sobol

    p = problem(bounds)
    if method == "sobol":
        rows = sobol.sample(p, n, calc_second_order=False, seed=seed)
    else:
        rows = morris.sample(p, n, num_levels=4, seed=seed)
    return {name: rows[:, i].copy() for i, name in enumerate(p["names"])}


def analyse(method: str, bounds: dict, inputs: dict, outputs: np.ndarray, seed: int = 0):
    """SALib indices of `outputs` (rows in sample order): Sobol S1, ST (with
    confidence) or Morris mu_star, sigma; a dict of arrays by parameter."""
    from SALib.analyze import morris, sobol

    p = problem(bounds)
    y = np.asarray(outputs, dtype=float)
    # A Generator, not the int: SALib's Sobol analysis takes seed 0 (falsy) for no seed
    # at all, and its bootstrap confidence intervals then differ from call to call.
    rng = np.random.default_rng(seed)
    if method == "sobol":
        result = sobol.analyze(p, y, calc_second_order=False, seed=rng)
        keys = ("S1", "S1_conf", "ST", "ST_conf")
    else:
        x = np.column_stack([inputs[name] for name in p["names"]])
        result = morris.analyze(p, x, y, num_levels=4, seed=rng)
        keys = ("mu", "mu_star", "sigma", "mu_star_conf")
    return {k: np.asarray(result[k], dtype=float) for k in keys}
