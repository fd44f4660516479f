"""A reference solution of the time-domain model with scipy's solve_ivp.

It evaluates every pair's stiffness and relief from the stiffness model and
the relief profile at the exact time (no phase tables, no compiled code) and
lets an adaptive Runge-Kutta control the error: an independent check of the
fixed-step kernel (tests) and the baseline of its speed benchmark.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from .names import MESHES
from .stiffness import mesh_stiffness, mesh_timing, planet_delays
from .timedomain import TimeDomainModel
from .tpm import relief_profile

__all__ = ["reference_trajectory"]


def _pair_functions(td: TimeDomainModel):
    s = td.system
    meshes = []
    for mesh in MESHES:
        amount = getattr(s, f"{mesh}_tpm_amount")
        k = mesh_stiffness(s, mesh, td.stiffness_model, with_tpm=amount > 0)
        cr, entry = mesh_timing(s, mesh)
        for delay in planet_delays(s, mesh):
            meshes.append((k, cr, entry, delay, amount, s.relief_length(mesh)))

    def mesh_forces(phase, deflection):
        forces = np.empty(len(meshes))
        for i, (k, cr, entry, delay, amount, length) in enumerate(meshes):
            ages, kb = k.pairs(phase - delay, cr, entry)
            stretch = deflection[i] - amount * relief_profile(ages, cr, length)
            forces[i] = np.sum(kb * np.maximum(stretch, 0.0))
        return forces

    return mesh_forces


def reference_trajectory(
    td: TimeDomainModel,
    mesh_frequency: float,
    cycles: int,
    x0,
    v0,
    samples_per_cycle: int,
    method: str = "RK45",
    rtol: float = 1e-9,
    atol: float = 1e-13,
):
    """States at samples_per_cycle points per mesh cycle [m, m/s], shape (samples, 2n).

    The samples are at the ends of the kernel's steps when samples_per_cycle
    equals its steps per cycle, so the two can be compared point by point.
    Returns (states, number of right-hand-side evaluations).
    """
    cmat, kmat = td.matrices(mesh_frequency)
    b = td.tables.mesh_vectors
    mesh_forces = _pair_functions(td)
    minv, force = td.inverse_mass, td.force
    n = minv.size

    def rhs(t, y):
        x, v = y[:n], y[n:]
        g = mesh_forces(mesh_frequency * t, b @ x)
        return np.concatenate([v, minv * (force - cmat @ v - kmat @ x - b.T @ g)])

    period = 1.0 / mesh_frequency
    times = np.arange(1, cycles * samples_per_cycle + 1) * period / samples_per_cycle
    solution = solve_ivp(
        rhs,
        (0.0, times[-1]),
        np.concatenate([x0, v0]),
        method=method,
        t_eval=times,
        rtol=rtol,
        atol=atol,
    )
    if not solution.success:
        raise RuntimeError(f"solve_ivp failed: {solution.message}")
    return solution.y.T, solution.nfev
