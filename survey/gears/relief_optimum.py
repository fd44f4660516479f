"""Exact optimum of the relief amounts for fixed relief shapes (perturbation solution).

For fixed relief start roll angles the first-harmonic modal forcing is affine in
the relief amounts (Section 4 of Bahk & Parker 2013, Eqs. 24-29; docs/model.md):

    Xi_3 = p + A_s s_s + A_r s_r,

and every peak output of one mode is |Xi_3| / (w_i^2 zeta_i) times a constant
(Eq. 29), so all of them are minimised by the same amounts. Minimising |Xi_3|^2
is a convex quadratic in (A_s, A_r): over an interval its minimum is the
stationary point clipped to the interval, over a box it is the interior
stationary point or the best of the four edges' clipped minima.

The "with TPM" stiffness applies on a mesh whose relief amount is > 0, so p and
s come in four variants (which meshes are relieved); each variant is minimised
over its own region and every candidate is evaluated with the true model
(each point with the variant its amounts select), the smallest wins. An amount of exactly 0 is the
unmodified mesh. Because the switch is a step, the infimum of a relieved variant
may lie at an amount -> 0+, which no design attains; a relieved mesh is
therefore given at least RELIEF_FLOOR (0.1 um, below what grinding can hold),
a design that exists and is within 0.1 um of that infimum.
"""

from __future__ import annotations

import itertools

import numpy as np

from .names import MESHES, RELIEF_AMOUNTS, RELIEF_PARAMETERS
from .perturbation import PerturbationSolution

__all__ = ["OPTIMISABLE", "RELIEF_FLOOR", "optimal_amounts"]

OPTIMISABLE = RELIEF_AMOUNTS
RELIEF_FLOOR = 1e-7  # smallest amount of a relieved mesh [m]
_RELIEF = RELIEF_PARAMETERS


def _clipped(z, s, lo, hi):
    """argmin over A in [lo, hi] of |z + A s| [m]: -Re(z conj s) / |s|^2 clipped."""
    norm = np.abs(s) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        a = np.where(norm > 0, -np.real(z * np.conj(s)) / norm, lo)
    return np.clip(a, lo, hi)


def _box(z, u, v, bounds_u, bounds_v):
    """argmin over the box of |z + a u + b v|: the interior stationary point if it is
    inside, else the best of the four edges (each a clipped 1-D minimum)."""
    (lo_u, hi_u), (lo_v, hi_v) = bounds_u, bounds_v
    candidates = []
    # Stationary point of the 2x2 normal equations; det = Im(u conj v)^2.
    uu, vv, uv = np.abs(u) ** 2, np.abs(v) ** 2, np.real(u * np.conj(v))
    zu, zv = np.real(z * np.conj(u)), np.real(z * np.conj(v))
    det = uu * vv - uv**2
    with np.errstate(invalid="ignore", divide="ignore"):
        a0 = np.where(det > 0, (-zu * vv + zv * uv) / det, np.nan)
        b0 = np.where(det > 0, (-zv * uu + zu * uv) / det, np.nan)
    inside = (a0 >= lo_u) & (a0 <= hi_u) & (b0 >= lo_v) & (b0 <= hi_v)
    candidates.append((np.where(inside, a0, np.nan), np.where(inside, b0, np.nan)))
    for a_edge in (lo_u, hi_u):
        a = np.broadcast_to(a_edge, np.shape(z))
        candidates.append((a, _clipped(z + a * u, v, lo_v, hi_v)))
    for b_edge in (lo_v, hi_v):
        b = np.broadcast_to(b_edge, np.shape(z))
        candidates.append((_clipped(z + b * v, u, lo_u, hi_u), b))
    values = np.stack([np.abs(z + a * u + b * v) for a, b in candidates])
    values = np.where(np.isnan(values), np.inf, values)
    best = np.argmin(values, axis=0)
    a = np.choose(best, [np.broadcast_to(c[0], best.shape) for c in candidates])
    b = np.choose(best, [np.broadcast_to(c[1], best.shape) for c in candidates])
    return a, b


def optimal_amounts(
    solution: PerturbationSolution, optimise, bounds: dict, **relief
) -> dict[str, np.ndarray]:
    """Relief amounts minimising |Xi_3| (so every peak output of the mode, Eq. 29).

    Parameters
    ----------
    solution : the perturbation solution of one system, stiffness model and mode
    optimise : the amounts to optimise, a subset of OPTIMISABLE
    bounds : {amount name: (low, high)} [m], 0 <= low < high
    relief : the other relief values, arrays that broadcast together: starts [rad]
        and the amount not optimised [m] (defaults: the system's own)

    Returns
    -------
    dict with each optimised amount [m] and "xi3" [N kg^-1/2] at the optimum,
    broadcast over `relief`; NaN where the relief shape is invalid.
    """
    optimise = tuple(optimise)
    meshes = [m for m in MESHES if f"{m}_tpm_amount" in optimise]
    given = {k: relief.get(k, getattr(solution.system, k)) for k in _RELIEF}
    shapes = {m: solution.shape_excitation(given[f"{m}_tpm_start"], m) for m in MESHES}
    variants = {
        flags: solution.affine(*flags, shapes)
        for flags in itertools.product((False, True), repeat=2)
    }
    fixed = {
        m: np.asarray(given[f"{m}_tpm_amount"], dtype=float) for m in MESHES if m not in meshes
    }
    results = []
    for flags, (p, slopes) in variants.items():
        relieved = dict(zip(MESHES, flags, strict=True))
        if any(bounds[f"{m}_tpm_amount"][0] > 0 and not relieved[m] for m in meshes):
            continue  # this mesh may not stay unmodified
        z = p + sum(
            np.where((fixed[m] > 0) == relieved[m], fixed[m], np.nan) * slopes[m] for m in fixed
        )
        z = z + 0 * sum(slopes[m] for m in meshes)  # NaN where a shape is invalid
        free = [m for m in meshes if relieved[m]]
        box = {}
        for m in free:
            lo, hi = bounds[f"{m}_tpm_amount"]
            box[m] = (max(lo, RELIEF_FLOOR), max(hi, RELIEF_FLOOR))
        amounts = {m: np.zeros(np.shape(z)) for m in meshes}
        if len(free) == 1:
            amounts[free[0]] = _clipped(z, slopes[free[0]], *box[free[0]])
        elif len(free) == 2:
            amounts["sun"], amounts["ring"] = _box(
                z, slopes["sun"], slopes["ring"], box["sun"], box["ring"]
            )
        design = {**fixed, **amounts}
        results.append((amounts, np.where(np.isnan(z), np.nan, _true_xi3(variants, design))))
    values = np.stack([np.abs(x) for x in np.broadcast_arrays(*[x for _, x in results])])
    invalid = np.all(np.isnan(values), axis=0)
    best = np.argmin(np.where(np.isnan(values), np.inf, values), axis=0)
    out = {}
    for m in meshes:
        choice = np.choose(best, [np.broadcast_to(a[m], best.shape) for a, _ in results])
        out[f"{m}_tpm_amount"] = np.where(invalid, np.nan, choice)
    out["xi3"] = np.choose(best, [np.broadcast_to(x, best.shape) for _, x in results])
    return out


def _true_xi3(variants: dict, amounts: dict) -> np.ndarray:
    """Xi_3 of the design: each point with the variant its positive amounts select."""
    out = 0
    for flags, (p, slopes) in variants.items():
        sun, ring = ((amounts[m] > 0) == flag for m, flag in zip(MESHES, flags, strict=True))
        chosen = sun & ring
        value = p + sum(amounts[m] * slopes[m] for m in MESHES)
        out = np.where(chosen, value, out)
    return out
