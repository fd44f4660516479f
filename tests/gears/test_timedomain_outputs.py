"""Time-domain outputs in a gear engineer's terms: mesh forces, dynamic factor, load
sharing, DTE and its mesh orders, each rebuilt independently or against the static
method in the quasi-static limit."""

import numpy as np
import pytest

from survey.gears import modes, preset
from survey.gears.static import full_static_deflection
from survey.gears.timedomain import MESH_ORDERS, TimeDomainModel, sweep_outputs

UM = 1e-6


def _pair_forces(td, states, phase_index):
    """sum over tooth pairs of k_b max(delta - h_b, 0) per mesh, written out from the
    contact tables: (samples, meshes) [N]."""
    b = td.tables.mesh_vectors
    forces = np.zeros((len(states), b.shape[0]))
    for r, (x, p) in enumerate(zip(states, phase_index, strict=True)):
        for i in range(b.shape[0]):
            delta = b[i] @ x
            for k, h in zip(td.tables.stiffness[i, p], td.tables.relief[i, p], strict=True):
                if k > 0 and delta > h:
                    forces[r, i] += k * (delta - h)
    return forces


def _bearing_loads(system, labels, states):
    """Planet bearing loads k_p |carrier - planet| along (zeta_n, eta_n) written out
    from the coordinates (Lin & Parker 1999): (samples, planets) [N]."""
    col = {lbl: states[:, i] for i, lbl in enumerate(labels)}
    zero = np.zeros(len(states))
    xc, yc, uc = (col.get(f"carrier_{c}", zero) for c in "xyu")
    loads = []
    for n, psi in enumerate(system.planet_angles, start=1):
        radial = xc * np.cos(psi) + yc * np.sin(psi) - col[f"planet{n}_zeta"]
        tangential = -xc * np.sin(psi) + yc * np.cos(psi) + uc - col[f"planet{n}_eta"]
        loads.append(system.planet_bearing_stiffness * np.hypot(radial, tangential))
    return np.array(loads).T


def test_kernel_statistics_equal_an_independent_rebuild():
    """Mesh force peak and RMS, DTE peak-to-peak, bearing loads and mesh orders from the
    kernel's running sums equal the same quantities rebuilt from the full trajectory.

    System 1 with sun relief at 1800 Hz: pairs enter and leave contact, so the
    max(delta - h_b, 0) of every pair matters. Both sides add the same M = 4 x 128
    samples in another order: rounding differs by at most M eps = 1.1e-13 relative,
    so rel 1e-10 leaves margin and still catches any wrong pair, phase or sample.
    """
    system = preset("bahk2013-1").replace(sun_tpm_amount=25.4 * UM, damping_ratio=0.05)
    td = TimeDomainModel(system)
    cycles, record_from = 12, 8
    x, v = td.static_state(), np.zeros(len(td.labels))
    ok, record, path = td.integrate(1800.0, cycles, x, v, record_from, trajectory=True)
    assert ok
    n, steps = len(td.labels), td.steps
    states = path[record_from * steps :, :n]
    rows = np.arange(record_from * steps, cycles * steps)
    phase = (2 * (rows + 1)) % (2 * steps)  # state after step r sits at table phase 2(r+1)
    forces = _pair_forces(td, states, phase)
    assert np.ptp(forces[:, 0]) > 0.2 * forces[:, 0].mean(), "case should load the teeth"
    assert record.mesh_stats[:, 0] == pytest.approx(forces.max(axis=0), rel=1e-10)
    rms = np.sqrt(record.mesh_stats[:, 2] / record.samples)
    assert rms == pytest.approx(np.sqrt((forces**2).mean(axis=0)), rel=1e-10)
    dte = states @ td.tables.mesh_vectors.T
    assert record.mesh_stats[:, 4] - record.mesh_stats[:, 3] == pytest.approx(
        np.ptp(dte, axis=0), rel=1e-10
    )
    loads = _bearing_loads(system, td.labels, states)
    assert record.loads[:, 0] == pytest.approx(loads.max(axis=0), rel=1e-10)
    assert record.loads[:, 1] / record.samples == pytest.approx(loads.mean(axis=0), rel=1e-10)
    # mesh order l is FFT bin 4 l of 4 recorded cycles; amplitude 2 |X| / M
    signals = np.column_stack([states[:, td.labels.index("sun_u")], dte])
    spectrum = 2 * np.abs(np.fft.rfft(signals, axis=0)) / len(states)
    expected = spectrum[4 * np.arange(1, MESH_ORDERS + 1)].T
    assert record.order_amplitudes() == pytest.approx(expected, rel=1e-9, abs=1e-12 * UM)


@pytest.fixture(scope="module")
def quasi_static():
    """System 2 (six unequally spaced planets, meshes out of phase, no relief) at a mesh
    frequency far below its first mode, and the static method at the same positions."""
    system = preset("bahk2013-2").replace(damping_ratio=0.05)
    first_mode = modes(system, "fourier").frequency[0]
    highest = modes(system, "fourier").frequency[-1]
    frequency = 12.0
    # RK4 is stable for omega h < 2.78; the highest mode at 12 Hz needs > 3200 steps
    # per mesh cycle: 8192 give omega h = 1.09.
    steps = 8192
    assert 2 * np.pi * highest / (frequency * steps) < 1.2
    td = TimeDomainModel(system, "fourier", steps=steps)
    x, v = td.static_state(), np.zeros(len(td.labels))
    cycles, record_from = 4, 2
    ok, record, path = td.integrate(frequency, cycles, x, v, record_from, trajectory=True)
    assert ok
    n = len(td.labels)
    rows = np.arange(record_from * steps, cycles * steps)
    phase = (2 * (rows + 1)) % (2 * steps)
    dynamic = _pair_forces_fast(td, path[rows, :n], phase)
    _, static_x, _ = full_static_deflection(system, "fourier", samples=2 * steps)
    static = _pair_forces_fast(td, static_x[phase], phase)
    return system, td, frequency, first_mode, record, dynamic, static


def _pair_forces_fast(td, states, phase):
    stretch = (states @ td.tables.mesh_vectors.T)[:, :, None] - td.tables.relief[
        :, phase
    ].transpose(1, 0, 2)
    k = td.tables.stiffness[:, phase].transpose(1, 0, 2)
    return (k * np.maximum(stretch, 0.0)).sum(axis=2)


def _quasi_static_tolerance(static, frequency, first_mode, zeta):
    """Largest deviation of each mesh force from its static value allowed [N].

    Far below resonance every mode responds to a force harmonic at l f_mesh as
    H(r) / H(0) = 1 / (1 - r^2 + 2 j zeta r), r = l f_mesh / f_i <= l f_mesh / f_1, so
    that harmonic is off by |H / H(0) - 1| <= e_l = sqrt(r^4 + 4 zeta^2 r^2) / (1 - r^2).
    The mean force is exact. Summed over the static force's harmonics |F_l|, l = 1..10
    (Table 2 stiffness to order 5, and the products of stiffness and deflection to 10),
    and doubled for the stiffness fluctuation the response error feeds back through
    (k stays within 20 % of its mean: 1 / (1 - 0.2) < 2).
    """
    order = np.arange(1, 11)
    r = order * frequency / first_mode
    error = np.sqrt(r**4 + 4 * zeta**2 * r**2) / (1 - r**2)
    spectrum = 2 * np.abs(np.fft.rfft(static, axis=0)) / len(static)  # 2 whole cycles
    return 2 * (error[:, None] * spectrum[2 * order]).sum(axis=0)


def test_quasi_static_limit_mesh_forces_follow_static(quasi_static):
    system, td, frequency, first_mode, _, dynamic, static = quasi_static
    tol = _quasi_static_tolerance(static, frequency, first_mode, system.damping_ratio)
    deviation = np.abs(dynamic - static).max(axis=0)
    # every planet's sun and ring mesh (12 meshes), each within its own bound
    assert np.all(deviation <= tol), (deviation, tol)
    # the bound is tight enough to matter: 1-2 % of each force's own fluctuation
    assert np.all(tol < 0.02 * np.ptp(static, axis=0))
    # and the meshes really are out of phase: planets n and n + 3 sit opposite (psi
    # differs by pi) and mesh in phase, the three pairs peak at three positions
    assert len(set(np.argmax(static[:, :6], axis=0))) == 3


def test_quasi_static_limit_dynamic_factor_tends_to_one(quasi_static):
    """K_v = max dynamic / max static mesh force -> 1 (its static value); the largest
    force may move by at most the largest force deviation bound."""
    system, td, frequency, first_mode, record, dynamic, static = quasi_static
    tol = _quasi_static_tolerance(static, frequency, first_mode, system.damping_ratio)
    n = system.n_planets
    for rows in (slice(0, n), slice(n, None)):
        static_peak = static[:, rows].max()
        k_v = record.mesh_stats[rows, 0].max() / static_peak
        assert k_v == pytest.approx(1.0, abs=tol[rows].max() / static_peak)


def test_sweep_outputs_load_sharing_and_dynamic_factor():
    """System 2 near its first rotational mode: K_v > 1 and K_gamma >= 1, shares sum
    to one; K_v is the stated ratio of the outputs."""
    system = preset("bahk2013-2").replace(damping_ratio=0.05)
    out = sweep_outputs(TimeDomainModel(system).sweep(np.array([3900.0, 3800.0]), 40, 10))
    for mesh in ("sun", "ring"):
        assert out[f"{mesh}_dynamic_factor"] == pytest.approx(
            out[f"{mesh}_mesh_force_peak"] / out[f"{mesh}_static_mesh_force_peak"], rel=1e-15
        )
        assert np.all(out[f"{mesh}_dynamic_factor"] > 1)
        assert np.all(out[f"{mesh}_mesh_force_rms"] <= out[f"{mesh}_mesh_force_peak"])
    assert out["planet_load_share"].shape == (2, 6)
    assert out["planet_load_share"].sum(axis=1) == pytest.approx(1.0, rel=1e-12)
    assert np.all(out["load_sharing_factor"] >= 1.0)
    assert out["sun_rotation_orders"].shape == (2, MESH_ORDERS)
    assert np.all(out["cycles_used"] == 40)
