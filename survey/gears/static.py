"""Static analyses (model 1): loaded static transmission error (STE) of the
isolated sun-planet pair, and the static deflection of the whole planetary
gear over one mesh cycle. Both solve sum_b k_b max(delta - h_b, 0) = load
exactly (piecewise-linear contact, active sets), no dynamics."""

from __future__ import annotations

import numpy as np

from .contact import contact_tables
from .matrices import lumped_model
from .parameters import GearSystem

__all__ = ["STATIC_SAMPLES", "full_static_deflection", "loaded_ste", "static_summary"]

STATIC_SAMPLES = 360  # mesh positions per cycle
_MAX_ITERATIONS = 100


def loaded_ste(system: GearSystem, stiffness_model: str, samples: int = STATIC_SAMPLES):
    """STE [m] of the isolated sun-planet pair under torque T / N at each mesh phase.

    Returns (phases [cycles], ste [m]): the mesh deflection delta along the line
    of action with sum_b k_b max(delta - h_b, 0) = W, W = T / (N r_s) [N].

    Notes
    -----
    Sorting the pairs by relief, delta = (W + sum_{b<=c} k_b h_b) / sum_{b<=c} k_b
    for the first c pairs in contact; the consistent c has h_c < delta <= h_{c+1}.
    """
    tables = contact_tables(system, lumped_model(system), stiffness_model, samples)
    k, h = tables.stiffness[0], tables.relief[0]  # planet 1's sun mesh
    load = system.torque / (system.n_planets * system.sun_base_radius)
    h = np.where(k > 0, h, np.inf)
    order = np.argsort(h, axis=1)
    k_sorted = np.take_along_axis(k, order, axis=1)
    h_sorted = np.take_along_axis(h, order, axis=1)
    finite_h = np.where(np.isfinite(h_sorted), h_sorted, 0.0)
    stiff = np.cumsum(k_sorted, axis=1)
    delta = (load + np.cumsum(k_sorted * finite_h, axis=1)) / np.where(stiff > 0, stiff, np.nan)
    upper = np.concatenate([h_sorted[:, 1:], np.full((samples, 1), np.inf)], axis=1)
    valid = (k_sorted > 0) & (delta > h_sorted) & (delta <= upper)
    if not np.all(valid.any(axis=1)):
        raise RuntimeError("no consistent contact state for the loaded STE")
    return tables.phases, delta[np.arange(samples), np.argmax(valid, axis=1)]


def full_static_deflection(
    system: GearSystem, stiffness_model: str, samples: int = STATIC_SAMPLES
):
    """Static deflection x [m] of the whole gear under the sun torque at each mesh phase.

    Returns (phases [cycles], x (samples, n) [m], labels). Solves
    K_b x + sum k_b max(b . x - h_b, 0) b = F by an active-set iteration
    (each phase starts from the previous phase's contact set).
    """
    model = lumped_model(system)
    tables = contact_tables(system, model, stiffness_model, samples)
    b = tables.mesh_vectors
    force = np.zeros(len(model.labels))
    force[model.index("sun_u")] = system.torque / system.sun_base_radius
    deflections = np.empty((samples, len(model.labels)))
    active = tables.stiffness[:, 0, :] > 0
    for p in range(samples):
        k, h = tables.stiffness[:, p, :], tables.relief[:, p, :]
        active &= k > 0
        active |= (k > 0) & ~active.any(axis=1, keepdims=True)
        for _ in range(_MAX_ITERATIONS):
            kk = np.where(active, k, 0.0)
            mesh_k = kk.sum(axis=1)
            matrix = model.bearing_stiffness + (b.T * mesh_k) @ b
            x = np.linalg.solve(matrix, force + b.T @ (kk * h).sum(axis=1))
            stretch = (b @ x)[:, None] - h
            now = (k > 0) & (stretch > 0)
            if np.array_equal(now, active):
                break
            active = now
        else:
            raise RuntimeError(f"static contact iteration did not settle at phase {p}")
        deflections[p] = x
    return tables.phases, deflections, model.labels


def _rms_ptp(values):
    return float(np.sqrt(np.mean((values - values.mean()) ** 2))), float(np.ptp(values))


def static_summary(system: GearSystem, stiffness_model: str) -> dict[str, float]:
    """ste_rms, ste_peak_to_peak, sun_static_rms, sun_static_peak_to_peak [m]
    (RMS with the mean removed, over one mesh cycle)."""
    _, ste = loaded_ste(system, stiffness_model)
    _, x, labels = full_static_deflection(system, stiffness_model)
    ste_rms, ste_ptp = _rms_ptp(ste)
    sun_rms, sun_ptp = _rms_ptp(x[:, labels.index("sun_u")])
    return {
        "ste_rms": ste_rms,
        "ste_peak_to_peak": ste_ptp,
        "sun_static_rms": sun_rms,
        "sun_static_peak_to_peak": sun_ptp,
    }
