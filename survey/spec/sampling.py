"""Sampled designs for global sensitivity (SALib): a spec's [sample] table becomes
rows along a `sample` dimension, kept in SALib's order so that its analysers can
read the outputs back."""

from __future__ import annotations

import numpy as np

__all__ = ["SAMPLE", "SAMPLERS", "analyse", "draw_sample", "problem"]

SAMPLE = "sample"
SAMPLERS = ("sobol", "morris")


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
    if method == "sobol":
        result = sobol.analyze(p, y, calc_second_order=False, seed=seed)
        keys = ("S1", "S1_conf", "ST", "ST_conf")
    else:
        x = np.column_stack([inputs[name] for name in p["names"]])
        result = morris.analyze(p, x, y, num_levels=4, seed=seed)
        keys = ("mu", "mu_star", "sigma", "mu_star_conf")
    return {k: np.asarray(result[k], dtype=float) for k in keys}
