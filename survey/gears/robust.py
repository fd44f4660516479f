"""Robust tip and root relief of the sun, the ring or both: the amounts and start roll
angles minimising the worst weighted peak over modes, a torque range and a
manufacturing tolerance box.

For fixed starts the peak of mode i at torque T is g_i |p_i(T) + A_s s_i + A_r r_i|
(Eq. 29, g_i = weight x coordinate / (w_i^2 zeta)); each is convex in the amounts,
so their maximum is convex and, with p_i affine in T (x_s is linear in the load,
Eq. 24), its worst torque is an end of the range and its worst amount error a
corner of the tolerance box (each relieved amount +/- the tolerance). The start
tolerance is covered by the nominal start and its two tolerance ends on each
relieved gear (the shape enters non-linearly, so not exactly), and the starts
themselves by a fine grid (sun starts x ring starts when both are relieved).

One relief (sun or ring, the other gear as the system has it): the minimax over
the amount is exact. By the optimality condition of a convex minimax in one
variable (0 in the convex hull of the active subgradients; Caratheodory's theorem
in R^1 needs at most two of them, see Boyd & Vandenberghe, Convex Optimization,
2004, Sec. 4.4.2 and 6.1.1), the optimum is a minimiser of one piece, a crossing
of two pieces (a quadratic in A) or a bound; every such candidate is evaluated and
the best kept. With K pieces that is O(K^3) work per start.

Both reliefs: F(a, b) = max_k |z_k + a u_k + b v_k| is jointly convex, so its
partial minimum f(b) = min_a F(a, b) over the interval of a is convex in b
(Boyd & Vandenberghe 2004, Sec. 3.2.5). f is minimised by a golden-section search
over b (Kiefer 1953: on a unimodal function each evaluation keeps 0.618 of the
bracket), to a bracket of TOLERANCE times the width of b's interval, and the
inner minimum over a by bisection on a subgradient (that of the largest piece; a
positive one puts the minimiser below), to (high - low) 2^-HALVINGS. The
enumeration of the one-relief case would cost O(K^3) for each of the
GOLDEN_STEPS inner problems, with K up to 144 pieces (2 modes x 2 torques x 3 x 3
start errors x 4 amount corners); the bisection costs O(K) per halving, so a
grid of n_s x n_r starts costs about GOLDEN_STEPS x HALVINGS x n_s n_r K complex
multiply-adds (61 x 61 starts with 144 pieces: 1.3e9). The reported worst case
is that of the design returned, evaluated on every piece, so it is exact for that
design; its distance to the true minimum is within the brackets.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from .parameters import GearSystem, ParameterError
from .perturbation import PEAK_OUTPUTS, PerturbationSolution
from .relief_optimum import RELIEF_FLOOR
from .stiffness import MESHES

__all__ = ["RELIEFS", "RobustDesign", "robust_relief"]

# The relieved gears of each relief choice.
RELIEFS = {"sun": ("sun",), "ring": ("ring",), "both": ("sun", "ring")}
DEFAULT_BOUNDS = (0.0, 200e-6)  # nominal amount searched [m]
_AMOUNT_STEP = 1e-8  # sampling of the band along each amount [m]
HALVINGS = 48  # inner bisection: the minimiser to 2^-48 of its interval
TOLERANCE = 1e-10  # outer golden section: the minimiser to this fraction of its interval
_PHI = (math.sqrt(5) - 1) / 2
GOLDEN_STEPS = math.ceil(math.log(TOLERANCE) / math.log(_PHI))


@dataclass(frozen=True)
class RobustDesign:
    """The robust relief of the gears of `relief` and its near-optimal band.

    Every dict is keyed by relieved gear ("sun", "ring"). amount [m], start [rad]:
    the recommended design; worst [m]: its worst weighted objective over the box;
    unmodified_worst [m]: the same with the relieved amounts 0; starts [rad]: the
    start grid of each gear; amounts [m], worst_by_start [m]: the minimax amounts
    and their worst case at each start of the grid (one axis per relieved gear, in
    the order of RELIEFS[relief]); amount_band: (low, high) of each amount at the
    recommended starts, start_band: of each start, whose worst case (the other
    variables at their minimax values) is within `band` of the best [m], [rad];
    curve_amounts, curve_worst: that worst case along each amount at the
    recommended starts [m]; grid_*: the best design of the equivalent grid
    (amounts at `grid_step`: for one relief times the start grid, for both a 2-D
    grid of amounts at the recommended starts) judged by the same worst case
    (empty and NaN without a grid_step).
    """

    relief: str
    amount: dict
    start: dict
    worst: float
    unmodified_worst: float
    starts: dict
    amounts: dict
    worst_by_start: np.ndarray
    amount_band: dict
    start_band: dict
    curve_amounts: dict = field(default_factory=dict)
    curve_worst: dict = field(default_factory=dict)
    grid_amount: dict = field(default_factory=dict)  # best point of the equivalent grid [m]
    grid_start: dict = field(default_factory=dict)  # [rad]
    grid_worst: float = float("nan")  # its worst case [m]

    @property
    def meshes(self) -> tuple:
        """The relieved gears, in grid-axis order."""
        return RELIEFS[self.relief]


def _ends(tolerance: float, centre: bool) -> tuple:
    """The errors covering +/- tolerance: its ends (and 0 when `centre`); (0,) for none."""
    if tolerance == 0:
        return (0.0,)
    return (-tolerance, 0.0, tolerance) if centre else (-tolerance, tolerance)


def _pieces(solutions, weights, objective, starts, tolerance_amount, tolerance_start, held=None):
    """(z, {gear: u}) [m, 1]: the worst-case pieces |z + sum_g A_g u_g| along a last
    axis, for the relieved gears of `starts` ({gear: start grid [rad]}, grids that
    broadcast together); the other gear keeps the system's relief, or the amount
    [m] `held` gives it."""
    held = held or {}
    designed = [m for m in MESHES if m in starts]
    zs, us = [], {m: [] for m in designed}
    for (solution, zeta), weight in zip(solutions, weights, strict=True):
        system = solution.system
        g = weight * solution.coordinates[objective] / (solution.omega**2 * zeta)
        fixed = {
            m: held.get(m, getattr(system, f"{m}_tpm_amount")) for m in MESHES if m not in starts
        }
        # a relieved gear keeps the "with TPM" stiffness (every made amount is > 0)
        flags = [m in starts or fixed[m] > 0 for m in MESHES]
        shifts = [_ends(tolerance_start, True) if m in starts else (0.0,) for m in MESHES]
        for shift in itertools.product(*shifts):
            shapes = {
                m: solution.shape_excitation(
                    (starts[m] if m in starts else getattr(system, f"{m}_tpm_start")) + d, m
                )
                for m, d in zip(MESHES, shift, strict=True)
            }
            p, slopes = solution.affine(*flags, shapes)
            q = p + sum(fixed[m] * slopes[m] for m in fixed)
            for errors in itertools.product(_ends(tolerance_amount, False), repeat=len(designed)):
                zs.append(
                    g * (q + sum(e * slopes[m] for e, m in zip(errors, designed, strict=True)))
                )
                for m in designed:
                    us[m].append(g * slopes[m])
    n = len(zs)
    arrays = np.broadcast_arrays(*zs, *(x for m in designed for x in us[m]))
    z = np.stack(arrays[:n], -1)
    return z, {m: np.stack(arrays[n * (i + 1) : n * (i + 2)], -1) for i, m in enumerate(designed)}


def _worst(z, u, a):
    """max_k |z_k + a u_k| for candidate amounts a (last axis of a: candidates)."""
    return np.max(np.abs(z[..., None, :] + a[..., :, None] * u[..., None, :]), axis=-1)


def _minimax(z, u, lo, hi):
    """Exact argmin over a in [lo, hi] of max_k |z_k + a u_k| per leading index."""
    uu = np.abs(u) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        own = np.clip(-np.real(z * np.conj(u)) / uu, lo, hi)
    candidates = [own, np.full(z.shape[:-1] + (2,), [lo, hi])]
    k = z.shape[-1]
    i, j = np.triu_indices(k, 1)
    # |z_i + a u_i|^2 = |z_j + a u_j|^2: (uu_i - uu_j) a^2 + 2 b a + c = 0.
    qa = uu[..., i] - uu[..., j]
    qb = np.real(z[..., i] * np.conj(u[..., i])) - np.real(z[..., j] * np.conj(u[..., j]))
    qc = np.abs(z[..., i]) ** 2 - np.abs(z[..., j]) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        root = np.sqrt(np.maximum(qb**2 - qa * qc, 0.0))
        linear = np.abs(qa) < 1e-12 * np.maximum(uu[..., i], uu[..., j])
        for sign in (-1.0, 1.0):
            a = np.where(linear, -qc / (2 * qb), (-qb + sign * root) / qa)
            candidates.append(np.clip(np.nan_to_num(a, nan=lo), lo, hi))
    a = np.concatenate(candidates, axis=-1)
    worst = _worst(z, u, a)
    worst = np.where(np.isnan(worst), np.inf, worst)
    best = np.argmin(worst, axis=-1)
    pick = np.take_along_axis(a, best[..., None], -1)[..., 0]
    value = np.take_along_axis(worst, best[..., None], -1)[..., 0]
    return pick, np.where(np.isinf(value), np.nan, value)


def _bisect(w, u, lo, hi):
    """argmin over x in [lo, hi] of max_k |w_k + x u_k| per leading index, and that
    minimum: bisection on a subgradient (the derivative of the largest piece,
    Re(r conj u) / |r|, positive when the minimiser lies below x) to (hi - lo)
    2^-HALVINGS."""
    u = np.broadcast_to(u, w.shape)
    low = np.full(w.shape[:-1], float(lo))
    high = np.full(w.shape[:-1], float(hi))
    for _ in range(HALVINGS):
        x = (low + high) / 2
        r = w + x[..., None] * u
        k = np.argmax(r.real**2 + r.imag**2, axis=-1)[..., None]
        slope = np.real(np.take_along_axis(r, k, -1) * np.conj(np.take_along_axis(u, k, -1)))
        rising = slope[..., 0] > 0
        high = np.where(rising, x, high)
        low = np.where(rising, low, x)
    x = (low + high) / 2
    return x, np.max(np.abs(w + x[..., None] * u), axis=-1)


def _minimax_box(z, u, v, box_u, box_v):
    """argmin (a, b) over box_u x box_v of max_k |z_k + a u_k + b v_k| per leading
    index, and that minimum: golden section over b of the partial minimum over a
    (convex, see the module notes), to TOLERANCE of box_v's width."""
    lo = np.full(z.shape[:-1], float(box_v[0]))
    hi = np.full(z.shape[:-1], float(box_v[1]))

    def inner(b):
        return _bisect(z + b[..., None] * v, u, *box_u)

    x1, x2 = hi - _PHI * (hi - lo), lo + _PHI * (hi - lo)
    (a1, f1), (a2, f2) = inner(x1), inner(x2)
    for _ in range(GOLDEN_STEPS):
        left = f1 <= f2  # the minimiser lies in [lo, x2]: x1 becomes the new x2
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
        kept = np.where(left, x1, x2), np.where(left, a1, a2), np.where(left, f1, f2)
        new = np.where(left, hi - _PHI * (hi - lo), lo + _PHI * (hi - lo))
        a_new, f_new = inner(new)
        x1, a1, f1 = (np.where(left, n, k) for n, k in zip((new, a_new, f_new), kept, strict=True))
        x2, a2, f2 = (np.where(left, k, n) for n, k in zip((new, a_new, f_new), kept, strict=True))
    first = ~(f2 < f1)
    return np.where(first, a1, a2), np.where(first, x1, x2), np.where(first, f1, f2)


def _grid(lo, hi, step, floor):
    """The equivalent grid's amounts lo + k step within [lo, hi] that are >= floor [m]."""
    ladder = lo + step * np.arange(int(np.floor((hi - lo) / step * (1 + 1e-12))) + 1)
    return ladder[ladder >= floor]


def _band(values, inside, design):
    """(low, high) of the values inside the band, the design's own value included."""
    chosen = np.append(values[inside], design)
    return float(chosen.min()), float(chosen.max())


def robust_relief(
    system: GearSystem,
    starts,
    modes=(1, 2),
    torque_range=None,
    tolerance_amount: float = 0.0,
    tolerance_start: float = 0.0,
    weights=None,
    bounds=None,
    band: float = 0.05,
    objective: str = "sun_rotation_peak",
    stiffness_model: str = "fourier",
    grid_step: float | None = None,
    relief: str = "sun",
    mesh_orders=None,
) -> RobustDesign:
    """The relief minimising the worst weighted peak over modes, torques and tolerances.

    Parameters
    ----------
    system : the gear system (damping, torque and the relief of a gear not designed
        as given)
    starts : {gear: relief start roll angles [rad]} for each relieved gear (a fine
        grid each), or one array when one gear is relieved
    modes : rotational modes to protect (a mode may repeat, at another order)
    torque_range : (low, high) input torque [N m] (default: the system's torque)
    tolerance_amount : manufacturing tolerance +/- on each relieved amount [m]
    tolerance_start : manufacturing tolerance +/- on each relieved start [rad]
    weights : weight of each mode [1] (default 1)
    bounds : {gear: (low, high)} of the nominal amounts [m] (default 0 to 200 um)
    band : fraction above the best worst case that counts as near-optimal [1]
    objective : one of PEAK_OUTPUTS
    stiffness_model : "system", "fourier", "rectangular" or "constant"
    grid_step : amount step [m] of an equivalent grid (amounts low + k step that keep
        every made part relieved) whose best point is also reported
    relief : "sun", "ring" or "both" (RELIEFS)
    mesh_orders : the mesh order of each of `modes` (default 1 each): mode i is
        protected at its resonance l f_mesh = f_i, forced by the l-th harmonics

    Returns
    -------
    RobustDesign; the unmodified gear's worst case is over modes and torques.

    Notes
    -----
    Peaks of Eq. 29 with Xi_3 affine in the amounts (Eqs. 24-29); the minimax
    methods and their tolerances are in the module notes.
    """
    meshes, grids = _start_grids(relief, objective, starts)
    bounds = {m: tuple((bounds or {}).get(m, DEFAULT_BOUNDS)) for m in meshes}
    solutions, per = _mode_solutions(
        system, modes, torque_range, weights, mesh_orders, stiffness_model
    )
    axes = {m: grids[m].reshape(_axis_shape(i, len(meshes))) for i, m in enumerate(meshes)}
    pieces = _PieceSource(solutions, per, objective, tolerance_amount, tolerance_start)
    z, u = pieces(axes)
    # Every manufactured amount stays relieved: the "with TPM" stiffness holds throughout.
    box = {m: (max(bounds[m][0], tolerance_amount + RELIEF_FLOOR), bounds[m][1]) for m in meshes}
    amounts, worst, faces = _best_amounts(meshes, z, u, box, bounds, axes, pieces)
    k, level, design, start, start_band = _recommended(meshes, grids, amounts, worst, band)
    zk, uk = z[k], {m: u[m][k] for m in meshes}
    curve_amounts, curve_worst, amount_band = _amount_curves(
        meshes, zk, uk, box, faces, (worst.shape, k), (level, design)
    )
    grid = _best_on_grid(grid_step, bounds, box, (z, u), (zk, uk), grids, start, worst.shape)
    return RobustDesign(
        relief=relief,
        amount=design,
        start=start,
        worst=float(worst[k]),
        unmodified_worst=_unmodified_worst(solutions, per, objective, meshes),
        starts=grids,
        amounts=amounts,
        worst_by_start=worst,
        amount_band=amount_band,
        start_band=start_band,
        curve_amounts=curve_amounts,
        curve_worst=curve_worst,
        **grid,
    )


def _axis_shape(i, count):
    """Shape putting relieved gear i's start grid on axis i of `count` grid axes."""
    return [-1 if j == i else 1 for j in range(count)]


def _recommended(meshes, grids, amounts, worst, band):
    """(index k of the best start, band level, amounts [m] and starts [rad] there, and
    {gear: (low, high)} of the starts whose worst case is within the band)."""
    k = np.unravel_index(np.nanargmin(worst), worst.shape)
    level = worst[k] * (1 + band)
    near = worst <= level
    design = {m: float(amounts[m][k]) for m in meshes}
    start = {m: float(grids[m][k[i]]) for i, m in enumerate(meshes)}
    start_band = {
        m: _band(grids[m], np.any(near, axis=tuple(j for j in range(near.ndim) if j != i)),
                 start[m])
        for i, m in enumerate(meshes)
    }  # fmt: skip
    return k, level, design, start, start_band


def _unmodified_worst(solutions, per, objective, meshes):
    """Worst weighted peak of the unmodified gears over modes and torques (Eq. 29)."""
    zero = {f"{m}_tpm_amount": 0.0 for m in meshes}
    return max(
        float(s.peaks(zeta, **zero)[objective]) * w
        for (s, zeta), w in zip(solutions, per, strict=True)
    )


def _start_grids(relief, objective, starts):
    """(relieved gears, {gear: flat start roll angles [rad]}) of a checked relief choice."""
    if relief not in RELIEFS:
        raise ParameterError(f"relief = {relief!r} is unknown: expected one of {list(RELIEFS)}")
    if objective not in PEAK_OUTPUTS:
        raise ParameterError(
            f"objective = {objective!r} is unknown: expected one of {list(PEAK_OUTPUTS)}"
        )
    meshes = RELIEFS[relief]
    if not isinstance(starts, dict):
        if len(meshes) != 1:
            raise ParameterError(
                f"starts for relief = {relief!r}: expected {{gear: roll angles}} for "
                f"each of {list(meshes)}"
            )
        starts = {meshes[0]: starts}
    if set(starts) != set(meshes):
        raise ParameterError(
            f"starts for {sorted(starts)}: expected start roll angles for {list(meshes)}"
        )
    return meshes, {m: np.asarray(starts[m], dtype=float).ravel() for m in meshes}


def _mode_solutions(system, modes, torque_range, weights, mesh_orders, stiffness_model):
    """The perturbation solution (Eqs. 24-29) and damping ratio of each protected mode at
    each end of the torque range, and the weight of each, in one order."""
    torques = tuple(torque_range) if torque_range is not None else (system.torque,)
    weights = tuple(weights) if weights is not None else (1.0,) * len(modes)
    orders = tuple(mesh_orders) if mesh_orders is not None else (1,) * len(modes)
    if len(orders) != len(modes):
        raise ValueError(
            f"mesh_orders = {list(orders)!r} is invalid: expected one order per mode of "
            f"{list(modes)}"
        )
    solutions = [
        (
            PerturbationSolution(system.replace(torque=t), stiffness_model, m, order),
            system.damping_ratio,
        )
        for (m, order), t in itertools.product(zip(modes, orders, strict=True), torques)
    ]
    per = [w for w, _ in itertools.product(weights, torques)]
    return solutions, per


@dataclass(frozen=True)
class _PieceSource:
    """`_pieces` of one problem (solutions, weights, objective, tolerances) at given start
    axes, with any gear held at a fixed amount."""

    solutions: list
    per: list
    objective: str
    tolerance_amount: float
    tolerance_start: float

    def __call__(self, axes, held=None):
        return _pieces(
            self.solutions, self.per, self.objective, axes, self.tolerance_amount,
            self.tolerance_start, held=held,
        )  # fmt: skip


def _best_amounts(meshes, z, u, box, bounds, axes, pieces):
    """(amounts {gear: per start}, worst case per start, faces) of the minimax over the
    amounts at every start (exact for one relief, nested search for both; module notes).

    faces: {gear left unmodified: its pieces (z, {other gear: u})}, for a gear whose
    bounds start at 0 when both are relieved.
    """
    faces = {}
    if len(meshes) == 1:
        (mesh,) = meshes
        found, worst = _minimax(z, u[mesh], *box[mesh])
        return {mesh: found}, worst, faces
    a, b, worst = _minimax_box(z, u["sun"], u["ring"], box["sun"], box["ring"])
    amounts = {"sun": a, "ring": b}
    # A gear whose bounds start at 0 may also stay unmodified (amount 0, the stiffness
    # without relief, no tolerance): the best one-relief design of the other gear,
    # at each of its starts, competes, so "both" is never worse than either alone.
    for m, other in (("sun", "ring"), ("ring", "sun")):
        if bounds[m][0] > 0:
            continue
        face = pieces({other: axes[other]}, held={m: 0.0})
        found, alone = _minimax(face[0], face[1][other], *box[other])
        faces[m] = face
        better = (alone < worst) | (np.isnan(worst) & ~np.isnan(alone))
        worst = np.where(better, alone, worst)
        amounts[m] = np.where(better, 0.0, amounts[m])
        amounts[other] = np.where(better, found, amounts[other])
    return amounts, worst, faces


def _amount_curves(meshes, zk, uk, box, faces, at, band):
    """({gear: amounts [m]}, {gear: worst case}, {gear: (low, high) of the amounts within
    the band}) along each relieved amount at the recommended starts (index k of a grid of
    `shape`, at = (shape, k)), the other amount at its best; band = (level, design).

    There the worst case is convex in the amounts, so the band of each amount (its
    sublevel set) is an interval, found on a 0.01 um sampling.
    """
    (shape, k), (level, design) = at, band
    curve_amounts, curve_worst, amount_band = {}, {}, {}
    for m in meshes:
        fine = np.arange(box[m][0], box[m][1] + _AMOUNT_STEP / 2, _AMOUNT_STEP)
        others = [o for o in meshes if o != m]
        if others:
            (o,) = others
            _, curve = _bisect(zk + fine[:, None] * uk[m], uk[o], *box[o])
            if o in faces:  # the other gear unmodified
                zf, uf = (np.broadcast_to(x, shape + x.shape[-1:])[k] for x in
                          (faces[o][0], faces[o][1][m]))  # fmt: skip
                curve = np.fmin(curve, _worst(zf, uf, fine))
        else:
            curve = _worst(zk, uk[m], fine)
        curve_amounts[m], curve_worst[m] = fine, curve
        amount_band[m] = _band(fine, curve <= level, design[m])
    return curve_amounts, curve_worst, amount_band


def _best_on_grid(grid_step, bounds, box, pieces, pieces_k, grids, start, shape):
    """The best point of the equivalent amount grid of `grid_step` [m] (none if None): over
    every start for one relief, a 2-D grid of amounts at the recommended starts for both.

    pieces: (z, u) at every start, pieces_k: (z, u) at the recommended one.
    """
    if grid_step is None:
        return {}
    (z, u), (zk, uk) = pieces, pieces_k
    meshes = tuple(grids)
    ladders = {m: _grid(*bounds[m], grid_step, box[m][0]) for m in meshes}
    if len(meshes) == 1:
        (mesh,) = meshes
        ladder = ladders[mesh]
        on_grid = _worst(z, u[mesh], np.broadcast_to(ladder, shape + ladder.shape))
        i, j = np.unravel_index(np.nanargmin(on_grid), on_grid.shape)
        return {
            "grid_amount": {mesh: float(ladder[j])},
            "grid_start": {mesh: float(grids[mesh][i])},
            "grid_worst": float(on_grid[i, j]),
        }
    sun, ring = ladders["sun"], ladders["ring"]
    w = zk + ring[:, None] * uk["ring"]  # (ring amounts, pieces)
    on_grid = _worst(w, np.broadcast_to(uk["sun"], w.shape),
                     np.broadcast_to(sun, (ring.size, sun.size)))  # fmt: skip
    i, j = np.unravel_index(np.nanargmin(on_grid), on_grid.shape)
    return {
        "grid_amount": {"sun": float(sun[j]), "ring": float(ring[i])},
        "grid_start": dict(start),
        "grid_worst": float(on_grid[i, j]),
    }
