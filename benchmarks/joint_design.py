"""The joint (sun and ring) robust relief against a grid search of both amounts, on one core.

A design point is one pair of relief start roll angles (sun, ring) of system 1: the
worst weighted sun rotation peak over modes 1 and 2, torques 800 and 1400 N m, the
amount tolerance +/- 2 um and the start tolerance +/- 0.2 deg (144 pieces). The exact
method (survey/gears/robust.py: golden section over the ring amount of the exact
partial minimum over the sun amount) and a grid search of both amounts in steps of
0.1 um over the same box evaluate the same pieces, side by side; the pieces are built
once and not timed. Printed: start pairs per second of each, their ratio, and how much
higher the grid's best worst case is than the exact one.
Run: python benchmarks/joint_design.py (a few seconds).
"""

from __future__ import annotations

import itertools
import math
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, as a survey worker has

import numpy as np  # noqa: E402
from _results import markdown_table, write_section  # noqa: E402

from survey.gears import PerturbationSolution, preset  # noqa: E402

# The minimax internals, so that both methods see exactly the same pieces.
from survey.gears.robust import _minimax_box, _pieces  # noqa: E402

STEP = 0.1e-6  # grid step [m]
BOX = (2.2e-6, 40e-6)  # each amount [m]: above the tolerance, beyond both optima
PAIRS = 12  # start pairs (sun x ring)
REPEATS = 3  # the exact method: best of REPEATS (timeit's rule)
UM = 1e-6


def pieces(pairs):
    system = preset("bahk2013-1").replace(damping_ratio=0.05)
    solutions = [
        (PerturbationSolution(system.replace(torque=t), "system", m), system.damping_ratio)
        for m, t in itertools.product((1, 2), (800.0, 1400.0))
    ]
    starts = {"sun": pairs[:, 0], "ring": pairs[:, 1]}
    z, u = _pieces(solutions, [1.0] * 4, "sun_rotation_peak", starts, 2 * UM, math.radians(0.2))
    return z, u["sun"], u["ring"]


def grid_search(z, u, v, amounts):
    """Best worst case over the amount grid (sun x ring) per start pair."""
    best = np.full(z.shape[0], np.inf)
    for b in amounts:  # one ring amount at a time: len(amounts) x K values per pair
        w = z + b * v
        worst = np.max(np.abs(w[:, None, :] + amounts[None, :, None] * u[:, None, :]), axis=-1)
        best = np.minimum(best, worst.min(axis=-1))
    return best


def main():
    pairs = np.array(
        list(
            itertools.product(
                np.radians(np.linspace(28.2, 30.0, PAIRS // 2)), np.radians([25.3, 25.7])
            )
        )
    )
    z, u, v = pieces(pairs)
    amounts = np.arange(BOX[0], BOX[1] + STEP / 2, STEP)
    exact_s = math.inf
    for _ in range(REPEATS):
        start = time.perf_counter()
        a, b, exact = _minimax_box(z, u, v, BOX, BOX)
        exact_s = min(exact_s, time.perf_counter() - start)
    start = time.perf_counter()
    grid = grid_search(z, u, v, amounts)
    grid_s = time.perf_counter() - start
    excess = (grid - exact) / exact
    rows = [
        [
            f"exact (golden section x bisection, best of {REPEATS})",
            f"{exact_s:.3g}",
            f"{pairs.shape[0] / exact_s:.3g}",
            "",
        ],
        [
            f"grid, {STEP / UM:g} um steps ({amounts.size} x {amounts.size} amounts)",
            f"{grid_s:.3g}",
            f"{pairs.shape[0] / grid_s:.3g}",
            f"{excess.min():.2e} to {excess.max():.2e}",
        ],
    ]
    body = (
        f"System 1, modes 1 and 2, torques 800 and 1400 N m, tolerance +/- 2 um and +/- 0.2 deg "
        f"({z.shape[-1]} pieces), {pairs.shape[0]} start pairs (sun 28.2-30 deg x ring 25.3 and "
        f"25.7 deg), both amounts in {BOX[0] / UM:g}-{BOX[1] / UM:g} um; one core.\n\n"
        + markdown_table(
            ["method", "time [s]", "start pairs per second", "grid best above exact [1]"], rows
        )
        + f"\n\nRatio exact / grid in start pairs per second: {grid_s / exact_s:.3g}x. "
        f"Exact optima: sun {a.min() / UM:.2f}-{a.max() / UM:.2f} um, ring "
        f"{b.min() / UM:.2f}-{b.max() / UM:.2f} um; worst case {exact.min() / UM:.3f}-"
        f"{exact.max() / UM:.3f} um."
    )
    write_section("Joint robust relief against grid search", body)


if __name__ == "__main__":
    main()
