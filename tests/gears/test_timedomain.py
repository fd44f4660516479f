"""Time-domain kernel: against solve_ivp, energy, and the paper's Fig. 4 / Fig. 10 claims."""

import numpy as np
import pytest

from survey.gears import PerturbationSolution, preset
from survey.gears.reference import reference_trajectory
from survey.gears.timedomain import TimeDomainModel, sweep_outputs

UM = 1e-6


@pytest.mark.parametrize(
    "amount, frequency",
    # nightly: the default run checks the kernel's tables against the reference's pair
    # forces (tests/gears/test_tooth_pairs.py) and its jumps (tests/gears/test_timedomain_jumps.py)
    [
        pytest.param(0.0, 1900.0, marks=pytest.mark.slow),
        pytest.param(25.4 * UM, 1800.0, marks=pytest.mark.slow),
    ],
)
def test_kernel_matches_solve_ivp(amount, frequency):
    """RMS of sun rotation within 1 % (the accuracy asked of the kernel) of RK45 at rtol
    1e-9 from the same state; both cases have teeth separating."""
    td = TimeDomainModel(preset("bahk2013-1").replace(sun_tpm_amount=amount))
    x0, v0 = td.static_state(), np.zeros(len(td.labels))
    cycles, skip = 24, 8
    _, _, path = td.integrate(frequency, cycles, x0.copy(), v0.copy(), trajectory=True)
    reference, _ = reference_trajectory(td, frequency, cycles, x0, v0, td.steps)
    i = td.labels.index("sun_u")
    kernel_rms = path[skip * td.steps :, i].std()
    reference_rms = reference[skip * td.steps :, i].std()
    assert kernel_rms == pytest.approx(reference_rms, rel=0.01)
    b = td.tables.mesh_vectors
    assert ((reference[:, : len(td.labels)] @ b.T) < 0).any(), "case should separate"


def _energy_drift(steps, kick):
    td = TimeDomainModel(preset("bahk2013-1"), "constant", steps=steps, carrier_speed_terms=False)
    td.damping[:] = 0.0
    x0 = td.static_state()
    v0 = np.zeros_like(x0)
    v0[td.labels.index("sun_u")] = kick
    _, _, path = td.integrate(1800.0, 40, x0.copy(), v0.copy(), trajectory=True)
    n = x0.size
    b = td.tables.mesh_vectors
    k = td.tables.stiffness[:, 0, :].sum(axis=1)  # constant model: the mesh stiffness

    def energy(x, v):
        kinetic = 0.5 * np.einsum("ti,ij,tj->t", v, td.model.mass, v)
        bearings = 0.5 * np.einsum("ti,ij,tj->t", x, td.model.bearing_stiffness, x)
        meshes = 0.5 * (k * np.maximum(x @ b.T, 0.0) ** 2).sum(axis=1)
        return kinetic + bearings + meshes - x @ td.force

    e = energy(path[:, :n], path[:, n:])
    e0 = energy(x0[None], v0[None])[0]
    separated = ((path[:, :n] @ b.T) < 0).any(axis=1).mean()
    return np.abs(e - e0).max() / (0.5 * v0 @ td.model.mass @ v0), separated


def test_energy_conserved_without_damping_smooth_contact():
    # No separation: RK4 damps a mode of y = w h by about y^6 / 144 per step; the top
    # mode (8227 Hz) at 1800 Hz and 128 steps has y = 0.22, 5120 steps lose <= 0.45 %
    # of its energy. Halving the step must cut the drift by well over 8 (ideal 32).
    coarse, separated = _energy_drift(128, 0.3)
    fine, _ = _energy_drift(256, 0.3)
    assert separated == 0
    assert coarse < 5e-3
    assert fine < coarse / 8


def test_energy_conserved_without_damping_with_separation():
    # Teeth separating most of the time: the kinks are not located, the drift is
    # first order in the step; it stays below 1 % of the energy put in and falls.
    coarse, separated = _energy_drift(128, 3.0)
    fine, _ = _energy_drift(512, 3.0)
    assert separated > 0.5
    assert coarse < 0.01
    assert fine < coarse / 2


@pytest.fixture(scope="module")
def fig4(published):
    ref = published["fig4"]
    system = preset("bahk2013-1").replace(damping_ratio=ref["damping_ratio"])
    cases = published["tpm_cases"]
    frequencies = np.arange(2200.0, 1499.0, -10.0)  # decreasing, as in the paper
    out = {}
    for label, amount in (("none", 0.0), ("A", cases["a_um"] * UM), ("B", cases["b_um"] * UM)):
        td = TimeDomainModel(system.replace(sun_tpm_amount=amount))
        out[label] = sweep_outputs(td.sweep(frequencies, 100, 20))
    return frequencies, out, ref


def test_fig4_softening_resonance_with_contact_loss(fig4):
    f, out, ref = fig4
    none = out["none"]
    peak = np.argmax(none["sun_rotation_rms"])
    assert f[peak] < 1815.0  # softening: the peak sits below the linear natural frequency
    # a jump down just below the peak: one 10 Hz step loses over 20 %, five times more
    # than any of the ten steps climbing to the peak
    rms = none["sun_rotation_rms"]
    drop = rms[peak] - rms[peak + 1]
    assert drop > 0.2 * rms[peak]
    assert drop > 5 * np.abs(np.diff(rms[peak - 10 : peak + 1])).max()
    assert f[peak] == pytest.approx(ref["jump_hz"], rel=0.05)
    assert none["contact_loss"][peak] > 0
    assert none["sun_rotation_rms"][peak] / UM == pytest.approx(
        ref["no_tpm_peak_rms_um"], rel=0.15
    )


def test_fig4_tpm_lowers_peak_and_contact_loss(fig4):
    f, out, ref = fig4
    peak = {k: v["sun_rotation_rms"].max() for k, v in out.items()}
    assert 1 - peak["A"] / peak["none"] == pytest.approx(
        ref["reduction_a"], abs=ref["reduction_tol"]
    )
    assert 1 - peak["B"] / peak["none"] == pytest.approx(
        ref["reduction_b"], abs=ref["reduction_tol"]
    )
    # range of mesh frequency with contact loss near the first mode shrinks, then vanishes
    near = (f > 1550) & (f < 2100)
    spans = {k: np.count_nonzero(v["contact_loss"][near] > 0) for k, v in out.items()}
    assert spans["none"] > spans["A"] > spans["B"] == 0


@pytest.mark.parametrize(
    "mode, frequencies",
    [(1, np.arange(2100.0, 1500.0, -5.0)), (2, np.arange(5600.0, 4200.0, -10.0))],
)
def test_fig10_time_domain_peak_agrees_with_perturbation(published, mode, frequencies):
    """Section 4.2: at TPM A and AA, numerical and perturbation peaks agree within 20 %
    (the accepted model-to-model gap), for sun rotation and planet translation (Fig. 10 a, b)."""
    system = preset("bahk2013-1").replace(damping_ratio=published["fig4"]["damping_ratio"])
    solution = PerturbationSolution(system, "fourier", mode)
    for case in ("aa_um", "a_um"):
        amount = published["tpm_cases"][case] * UM
        sweep = sweep_outputs(
            TimeDomainModel(system.replace(sun_tpm_amount=amount)).sweep(frequencies, 100, 20)
        )
        peaks = solution.peaks(sun_tpm_amount=amount)
        for name in ("sun_rotation", "planet_translation"):
            rms_perturbation = float(peaks[f"{name}_peak"]) / np.sqrt(2)  # sinusoid
            assert np.nanmax(sweep[f"{name}_rms"]) == pytest.approx(rms_perturbation, rel=0.2)
