"""Static analyses (model 1): loaded static transmission error (STE) of the
isolated sun-planet pair, and the static deflection of the whole planetary
gear over one mesh cycle. Both solve sum_b k_b max(delta - h_b, 0) = load
exactly (piecewise-linear contact, active sets), no dynamics."""

from __future__ import annotations

import numpy as np

from .contact import contact_tables, mesh_forces
from .matrices import lumped_model
from .names import MESHES
from .parameters import GearSystem

__all__ = [
    "STATIC_SAMPLES",
    "full_static_deflection",
    "loaded_ste",
    "mesh_orders",
    "pair_load",
    "pair_ste",
    "static_loads",
    "static_states",
    "static_summary",
    "static_waveforms",
]

STATIC_SAMPLES = 360  # mesh positions per cycle
MESH_ORDERS = 5  # mesh orders 1..5 reported
_MAX_ITERATIONS = 100


def loaded_ste(
    system: GearSystem, stiffness_model: str, samples: int = STATIC_SAMPLES, mesh: str = "sun"
):
    """STE [m] of the isolated sun-planet (or ring-planet, `mesh="ring"`) pair under
    torque T / N at each mesh phase.

    Returns (phases [cycles], ste [m]): the mesh deflection delta along the line
    of action with sum_b k_b max(delta - h_b, 0) = W, W = T / (N r_s) [N] (the
    planet's moment balance puts the same W on its ring mesh).

    Notes
    -----
    Sorting the pairs by relief, delta = (W + sum_{b<=c} k_b h_b) / sum_{b<=c} k_b
    for the first c pairs in contact; the consistent c has h_c < delta <= h_{c+1}.
    """
    tables = contact_tables(system, lumped_model(system), stiffness_model, samples)
    row = 0 if mesh == "sun" else system.n_planets  # planet 1's mesh of that type
    return tables.phases, pair_ste(tables, pair_load(system))[row]


def pair_load(system: GearSystem) -> float:
    """Mean mesh load of one planet's mesh, W = T / (N r_s) [N]."""
    return system.torque / (system.n_planets * system.sun_base_radius)


def pair_ste(tables, load: float) -> np.ndarray:
    """Loaded STE (meshes, phases) [m] of every mesh of `tables` decoupled from the
    gear: delta with sum_b k_b max(delta - h_b, 0) = load [N] (see `loaded_ste`)."""
    k, h = tables.stiffness, tables.relief
    h = np.where(k > 0, h, np.inf)
    order = np.argsort(h, axis=-1)
    k_sorted = np.take_along_axis(k, order, axis=-1)
    h_sorted = np.take_along_axis(h, order, axis=-1)
    finite_h = np.where(np.isfinite(h_sorted), h_sorted, 0.0)
    stiff = np.cumsum(k_sorted, axis=-1)
    delta = (load + np.cumsum(k_sorted * finite_h, axis=-1)) / np.where(stiff > 0, stiff, np.nan)
    upper = np.concatenate([h_sorted[..., 1:], np.full(k.shape[:-1] + (1,), np.inf)], axis=-1)
    valid = (k_sorted > 0) & (delta > h_sorted) & (delta <= upper)
    if not np.all(valid.any(axis=-1)):
        raise RuntimeError("no consistent contact state for the loaded STE")
    return np.take_along_axis(delta, np.argmax(valid, axis=-1)[..., None], axis=-1)[..., 0]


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
    return tables.phases, static_states(system, model, tables), model.labels


def static_states(system: GearSystem, model, tables) -> np.ndarray:
    """Static deflection (phases, n) [m] at each phase of the contact `tables`
    (the active-set solve of `full_static_deflection`)."""
    samples = tables.phases.size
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
    return deflections


def _rms_ptp(values):
    return float(np.sqrt(np.mean((values - values.mean()) ** 2))), float(np.ptp(values))


def mesh_orders(values, orders: int = MESH_ORDERS) -> np.ndarray:
    """Amplitudes of mesh orders 1..orders of values sampled evenly over one mesh
    cycle (last axis): 2 |mean of y exp(-j 2 pi l t)| [units of values]."""
    spectrum = np.fft.rfft(values, axis=-1) / values.shape[-1]
    return 2 * np.abs(spectrum[..., 1 : orders + 1])


def static_loads(system: GearSystem, stiffness_model: str, samples: int = STATIC_SAMPLES):
    """Mesh forces (samples, 2N) [N] (sun meshes of planets 1..N, then ring meshes)
    and planet bearing loads (samples, N) [N] of the whole gear over one mesh cycle."""
    model = lumped_model(system)
    tables = contact_tables(system, model, stiffness_model, samples)
    x = static_states(system, model, tables)
    return mesh_forces(tables, x), model.planet_bearing_loads(x, system.planet_bearing_stiffness)


def static_waveforms(
    system: GearSystem, stiffness_model: str, samples: int = STATIC_SAMPLES
) -> dict[str, np.ndarray]:
    """Waveforms of the whole gear over one mesh cycle: mesh_position (samples,)
    [mesh cycles]; sun_rotation (samples,) [m]; mesh_deflection and mesh_force
    (2N, samples) [m, N] (sun meshes of planets 1..N, then ring meshes);
    bearing_load (N, samples) [N]."""
    model = lumped_model(system)
    tables = contact_tables(system, model, stiffness_model, samples)
    x = static_states(system, model, tables)
    return {
        "mesh_position": tables.phases,
        "sun_rotation": x[:, model.index("sun_u")],
        "mesh_deflection": (x @ tables.mesh_vectors.T).T,
        "mesh_force": mesh_forces(tables, x).T,
        "bearing_load": model.planet_bearing_loads(x, system.planet_bearing_stiffness).T,
    }


def static_summary(system: GearSystem, stiffness_model: str) -> dict:
    """Static outputs over one mesh cycle (docs/spec.md, method static).

    Keys (physics names; the output schema maps them to the store's):
    `<mesh>_ste_rms`, `<mesh>_ste_peak_to_peak` [m] and `<mesh>_ste_orders` (mesh
    orders 1-5) [m] of the STE of the isolated sun-planet and ring-planet pairs (RMS
    with the mean removed); `sun_rotation_rms` and `sun_rotation_peak_to_peak` [m] of
    the static sun rotation; `<mesh>_mesh_force_peak` and
    `planet_<mesh>_mesh_force_peak` [N], the largest static mesh force and each
    planet's; `planet_bearing_load_mean` and `planet_bearing_load_peak_to_peak` [N]
    per planet, `planet_load_share` [1] and `load_sharing_factor` max_n max P_n /
    mean P [1]. Per-planet arrays have length N.
    """
    out = {}
    for mesh in MESHES:
        _, ste = loaded_ste(system, stiffness_model, mesh=mesh)
        out[f"{mesh}_ste_rms"], out[f"{mesh}_ste_peak_to_peak"] = _rms_ptp(ste)
        out[f"{mesh}_ste_orders"] = mesh_orders(ste)
    _, x, labels = full_static_deflection(system, stiffness_model)
    sun = x[:, labels.index("sun_u")]
    out["sun_rotation_rms"], out["sun_rotation_peak_to_peak"] = _rms_ptp(sun)
    forces, loads = static_loads(system, stiffness_model)
    n = system.n_planets
    for mesh, rows in (("sun", slice(0, n)), ("ring", slice(n, None))):
        out[f"{mesh}_mesh_force_peak"] = float(forces[:, rows].max())
        out[f"planet_{mesh}_mesh_force_peak"] = forces[:, rows].max(axis=0)
    mean = loads.mean(axis=0)
    out["planet_bearing_load_mean"] = mean
    out["planet_bearing_load_peak_to_peak"] = np.ptp(loads, axis=0)
    out["planet_load_share"] = mean / mean.sum()
    out["load_sharing_factor"] = float(loads.max() / mean.mean())
    return out
