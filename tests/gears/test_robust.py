"""Robust relief of the sun, the ring or both: its worst case over the tolerance box
and the torque range is no larger than that of any design of a dense grid, both
judged by one brute-force evaluation of the model at every torque, amount error and
start error; the joint minimiser agrees with a fine grid search; and designing both
reliefs is never worse than either alone."""

import numpy as np
import pytest

from survey.gears import PerturbationSolution, preset
from survey.gears.robust import robust_relief

UM = 1e-6
TORQUES = (800.0, 1400.0)
TOL_AMOUNT = 2 * UM
TOL_START = np.radians(0.2)
MODES = (1, 2)


@pytest.fixture(scope="module")
def system():
    return preset("bahk2013-1").replace(damping_ratio=0.05)


def _worst(system, amounts, starts):
    """Worst sun rotation peak [m] of each design (amounts x starts), by brute force:
    every mode, 5 torques across the range (a new solution each, so the load is not
    assumed to enter linearly), 5 amount errors and 5 start errors across the box."""
    a = np.asarray(amounts)[:, None, None, None]
    s = np.asarray(starts)[None, :, None, None]
    da = np.linspace(-TOL_AMOUNT, TOL_AMOUNT, 5)[None, None, :, None]
    ds = np.linspace(-TOL_START, TOL_START, 5)[None, None, None, :]
    worst = np.zeros((a.shape[0], s.shape[1]))
    for mode in MODES:
        for torque in np.linspace(*TORQUES, 5):
            solution = PerturbationSolution(system.replace(torque=torque), "fourier", mode)
            peak = solution.peaks(sun_tpm_amount=np.maximum(a + da, 0.0), sun_tpm_start=s + ds)
            worst = np.maximum(worst, np.nanmax(peak["sun_rotation_peak"], axis=(2, 3)))
    return worst


def test_robust_design_is_no_worse_than_any_dense_grid_design(system):
    starts = np.radians(np.linspace(28.5, 34.5, 61))
    design = _design(system, "sun", starts)
    robust = float(_worst(system, [design.amount["sun"]], [design.start["sun"]])[0, 0])
    grid = _worst(system, np.arange(0.0, 200.5 * UM, 0.5 * UM), starts)
    assert robust <= np.nanmin(grid) * (1 + 1e-9)
    # Its own account of the worst case is the brute-force one (torque and amount ends
    # exact; the start error sampled at its ends and centre, here at 5 points).
    assert design.worst == pytest.approx(robust, rel=1e-3)
    assert design.worst < design.unmodified_worst
    lo, hi = design.amount_band["sun"]
    assert lo <= design.amount["sun"] <= hi and design.start_band["sun"][0] <= design.start["sun"]


RING_STARTS = np.radians(np.linspace(24.9, 26.9, 5))  # inside the ring's active profile
SUN_STARTS = np.radians(np.linspace(28.5, 34.5, 5))


def _brute(system, relief, starts, errors=3):
    """Worst sun rotation peak [m] of each design, by brute force: `relief` =
    {field: array} broadcasting to the designs, every mode, 3 torques across the range
    (a fresh solution each), `errors` amount errors and 3 start errors across the
    tolerance of each relieved gear (amounts below 0 clipped: an unmodified part)."""
    da = np.linspace(-TOL_AMOUNT, TOL_AMOUNT, errors)
    ds = np.linspace(-TOL_START, TOL_START, 3)
    gears = [m for m in ("sun", "ring") if f"{m}_tpm_amount" in relief]
    shape = np.broadcast_shapes(*(np.shape(v) for v in relief.values()))
    worst = np.zeros(shape)
    for mode in MODES:
        for torque in np.linspace(*TORQUES, 3):
            solution = PerturbationSolution(system.replace(torque=torque), "fourier", mode)
            for shift in np.array(np.meshgrid(*[ds] * len(gears))).reshape(len(gears), -1).T:
                grid = np.array(np.meshgrid(*[da] * len(gears)))  # amount errors
                given = {}
                for i, m in enumerate(gears):
                    amount = np.asarray(relief[f"{m}_tpm_amount"])[..., None]
                    given[f"{m}_tpm_amount"] = np.maximum(amount + grid[i].ravel(), 0.0)
                    given[f"{m}_tpm_start"] = (
                        np.asarray(relief[f"{m}_tpm_start"])[..., None] + shift[i]
                    )
                peak = solution.peaks(**given)["sun_rotation_peak"]
                worst = np.maximum(
                    worst, np.nanmax(np.broadcast_to(peak, shape + peak.shape[-1:]), axis=-1)
                )
    return worst


def _design(system, relief, starts, **kw):
    return robust_relief(
        system,
        starts,
        modes=MODES,
        torque_range=TORQUES,
        tolerance_amount=TOL_AMOUNT,
        tolerance_start=TOL_START,
        relief=relief,
        **kw,
    )


def test_ring_relief_is_no_worse_than_any_dense_grid_design(system):
    design = _design(system, "ring", RING_STARTS)
    own = {"ring_tpm_amount": design.amount["ring"], "ring_tpm_start": design.start["ring"]}
    robust = float(_brute(system, own, None, errors=5))
    amounts = np.arange(0.0, 200.25 * UM, 0.25 * UM)[:, None]
    grid = _brute(system, {"ring_tpm_amount": amounts, "ring_tpm_start": RING_STARTS[None, :]},
                  None, errors=5)  # fmt: skip
    assert robust <= np.nanmin(grid) * (1 + 1e-9)
    assert design.worst == pytest.approx(robust, rel=1e-3)  # start error: 3 of 3 points here
    assert design.worst < design.unmodified_worst
    assert design.meshes == ("ring",) and set(design.amount) == {"ring"}


@pytest.fixture(scope="module")
def joint(system):
    box = {"sun": (0.0, 60 * UM), "ring": (0.0, 60 * UM)}
    return _design(system, "both", {"sun": SUN_STARTS, "ring": RING_STARTS}, bounds=box,
                   grid_step=1 * UM)  # fmt: skip


def test_joint_relief_is_no_worse_than_any_dense_2d_grid_design(system, joint):
    """Dense grid: 1 um in both amounts over the same box, times every pair of the
    design's sun and ring starts, each judged by brute force."""
    own = {f"{m}_tpm_{k}": getattr(joint, k)[m] for m in ("sun", "ring")
           for k in ("amount", "start")}  # fmt: skip
    robust = float(_brute(system, own, None))
    a = np.arange(0.0, 60.5 * UM, 1 * UM)
    best = np.inf
    for sun_start in SUN_STARTS:
        for ring_start in RING_STARTS:
            grid = _brute(system, {"sun_tpm_amount": a[:, None], "ring_tpm_amount": a[None, :],
                                   "sun_tpm_start": sun_start, "ring_tpm_start": ring_start},
                          None)  # fmt: skip
            best = min(best, float(np.nanmin(grid)))
    assert robust <= best * (1 + 1e-9)
    # its own account of its worst case is the brute-force one (the same error points)
    assert joint.worst == pytest.approx(robust, rel=1e-9)
    assert joint.worst <= joint.grid_worst


def test_joint_minimiser_agrees_with_a_fine_grid_search(system):
    """At one start pair, with the amount tolerance (the start tolerance 0) and both
    amounts bounded away from 0 (so both gears relieved), the golden-section and
    bisection minimiser is no worse than the best of a 0.1 um grid over the whole box,
    and that best is within one grid step's growth of it (the grid point nearest the
    minimiser is at most a step away in each amount). The valley floor is long and
    narrow (within 0.1 % of its minimum the sun amount spans 14.6 to 16.8 um), so the
    grid's own argmin may sit elsewhere on it: the minimiser is within one step of
    the grid points the grid cannot tell from it. The grid is judged by brute force."""
    starts = {"sun": [np.radians(30.0)], "ring": [np.radians(25.5)]}
    box = (3 * UM, 40 * UM)
    design = robust_relief(system, starts, modes=MODES, torque_range=TORQUES,
                           tolerance_amount=TOL_AMOUNT, relief="both",
                           bounds={"sun": box, "ring": box})  # fmt: skip
    step = 0.1 * UM
    a = np.arange(box[0], box[1] + step / 2, step)
    worst = np.zeros((a.size, a.size))
    for mode in MODES:
        for torque in TORQUES:  # the peak is affine in the load (Eq. 24): its ends cover it
            solution = PerturbationSolution(system.replace(torque=torque), "fourier", mode)
            for ds in (-TOL_AMOUNT, TOL_AMOUNT):
                for dr in (-TOL_AMOUNT, TOL_AMOUNT):
                    peak = solution.peaks(
                        sun_tpm_amount=a[:, None] + ds, ring_tpm_amount=a[None, :] + dr,
                        sun_tpm_start=starts["sun"][0], ring_tpm_start=starts["ring"][0],
                    )["sun_rotation_peak"]  # fmt: skip
                    worst = np.maximum(worst, peak)
    best = worst.min()
    assert design.worst <= best * (1 + 1e-9)
    # the largest growth of the worst case over one grid step [m], from the grid itself
    growth = max(np.abs(np.diff(worst, axis=axis)).max() for axis in (0, 1))
    assert best - design.worst <= growth
    tied = worst <= design.worst + growth
    distance = np.hypot(a[:, None] - design.amount["sun"], a[None, :] - design.amount["ring"])
    assert distance[tied].min() <= step
    assert box[0] < design.amount["sun"] < box[1] and box[0] < design.amount["ring"] < box[1]


def test_both_reliefs_are_never_worse_than_either_alone(system, joint):
    """Invariant: the joint design's domain holds each one-relief design (the other
    gear unmodified, as the system has it), on the same start grids and box."""
    bounds = {"sun": (0.0, 60 * UM), "ring": (0.0, 60 * UM)}
    sun = _design(system, "sun", SUN_STARTS, bounds=bounds)
    ring = _design(system, "ring", RING_STARTS, bounds=bounds)
    assert joint.worst <= min(sun.worst, ring.worst) * (1 + 1e-12)
    # here relieving both is strictly better than the better of the two alone
    assert joint.worst < 0.95 * min(sun.worst, ring.worst)
    # and its band holds the design
    for m in ("sun", "ring"):
        lo, hi = joint.amount_band[m]
        assert lo <= joint.amount[m] <= hi
