"""Perturbation solution (Section 4): the paper's claims and independent checks."""

import math

import numpy as np
import pytest
import scipy.linalg

from survey.gears import PerturbationSolution, preset
from survey.gears.matrices import lumped_model
from survey.gears.stiffness import mesh_stiffness, mesh_timing, planet_delays
from survey.gears.tpm import excitation_harmonics

UM = 1e-6


@pytest.fixture(scope="module")
def system1():
    return preset("bahk2013-1")


def test_fig11_optimum_sun_relief_first_mode(published, system1):
    ref = published["fig11_optimum"]
    solution = PerturbationSolution(system1, "fourier", ref["mode"])
    amounts = np.linspace(1 * UM, 140 * UM, 1391)
    peak = solution.peaks(sun_tpm_amount=amounts)["sun_rotation_peak"]
    best = amounts[np.argmin(peak)] / UM
    assert ref["low_um"] <= best <= ref["high_um"]
    # a real minimum inside the range, not an end point
    assert peak.min() < 0.5 * peak[0] and peak.min() < 0.5 * peak[-1]


def test_section42_tpm_aa_versus_a_reverses_between_modes(published, system1):
    cases = published["tpm_cases"]
    aa, a = cases["aa_um"] * UM, cases["a_um"] * UM
    first = PerturbationSolution(system1, "fourier", 1).peaks(sun_tpm_amount=np.array([aa, a]))
    second = PerturbationSolution(system1, "fourier", 2).peaks(sun_tpm_amount=np.array([aa, a]))
    for name in ("sun_rotation_peak", "planet_translation_peak"):  # Fig. 10 (a) and (b)
        assert first[name][0] > first[name][1], f"mode 1 {name}: AA should exceed A"
        assert second[name][1] > second[name][0], f"mode 2 {name}: A should exceed AA"


def _direct_xi3(s, model, mode, sun_amount, ring_amount):
    """Xi_3 = v^T (dK1 x_s - E1) assembled directly (docs/model.md), no affine shortcut."""
    solution = PerturbationSolution(s, model, mode)
    lm = solution.modal.model
    v = solution.modal.vectors[:, solution.column]
    force = np.zeros(len(lm.labels))
    force[lm.index("sun_u")] = s.torque / s.sun_base_radius
    b = {"sun": lm.sun_mesh, "ring": lm.ring_mesh}
    amount = {"sun": sun_amount, "ring": ring_amount}
    dk1 = np.zeros_like(lm.mass, dtype=complex)
    e0 = np.zeros(len(lm.labels))
    e1 = np.zeros(len(lm.labels), dtype=complex)
    for mesh in ("sun", "ring"):
        with_tpm = amount[mesh] > 0
        k = mesh_stiffness(s, mesh, model, with_tpm)
        cr, entry = mesh_timing(s, mesh)
        f0, f1 = excitation_harmonics(k, cr, entry, s.relief_length(mesh), n_harmonics=1)
        for n, delay in enumerate(planet_delays(s, mesh)):
            bn = b[mesh][n]
            dk1 += k.harmonics(1)[0] * np.exp(-2j * np.pi * delay) * np.outer(bn, bn)
            e0 += amount[mesh] * f0 * bn
            e1 += amount[mesh] * f1[0] * np.exp(-2j * np.pi * delay) * bn
    x_s = np.linalg.solve(solution.modal.stiffness, force + e0)
    return v @ (dk1 @ x_s - e1), solution


@pytest.mark.parametrize("system", ["bahk2013-1", "bahk2013-2"])
@pytest.mark.parametrize("model", ["fourier", "rectangular"])
@pytest.mark.parametrize(
    "amounts", [(0.0, 0.0), (40 * UM, 0.0), (0.0, 30 * UM), (25 * UM, 60 * UM)]
)
def test_xi3_identity_against_direct_assembly(system, model, amounts):
    s = preset(system)
    if model == "rectangular":
        s = s.replace(sun_contact_ratio=1.5, ring_contact_ratio=1.7)
    expected, solution = _direct_xi3(s, model, 1, *amounts)
    got = solution.xi3(sun_tpm_amount=amounts[0], ring_tpm_amount=amounts[1])
    assert got == pytest.approx(expected, rel=1e-9, abs=1e-12 * abs(expected))


def test_peak_is_exactly_affine_in_amount(system1):
    solution = PerturbationSolution(system1, "fourier", 1)
    a = np.array([10, 20, 30]) * UM
    xi = solution.xi3(sun_tpm_amount=a)
    assert xi[2] - xi[1] == pytest.approx(xi[1] - xi[0], rel=1e-12)


def test_optimum_does_not_depend_on_damping(system1):
    solution = PerturbationSolution(system1, "fourier", 1)
    amounts = np.linspace(1, 140, 140) * UM
    best = [
        amounts[np.argmin(solution.peaks(zeta, sun_tpm_amount=amounts)["sun_rotation_peak"])]
        for zeta in (0.01, 0.03, 0.08)
    ]
    assert best[0] == best[1] == best[2]
    ratio = (
        solution.peaks(0.01, sun_tpm_amount=50 * UM)["sun_rotation_peak"]
        / solution.peaks(0.03, sun_tpm_amount=50 * UM)["sun_rotation_peak"]
    )
    assert ratio == pytest.approx(3.0)  # Eq. 29: a = |Xi_3| / (w^2 zeta)


def test_relief_start_axis_matches_one_at_a_time(system1):
    solution = PerturbationSolution(system1, "fourier", 1)
    starts = np.deg2rad([28.0, 30.0, 32.5, 35.0])
    together = solution.xi3(sun_tpm_amount=76.2 * UM, sun_tpm_start=starts)
    one_by_one = [
        PerturbationSolution(system1.replace(sun_tpm_start=float(x)), "fourier", 1).xi3(
            sun_tpm_amount=76.2 * UM
        )
        for x in starts
    ]
    assert together == pytest.approx(np.array(one_by_one), rel=1e-12)


def test_invalid_relief_shape_gives_nan(system1):
    solution = PerturbationSolution(system1, "fourier", 1)
    xi = solution.xi3(sun_tpm_amount=50 * UM, sun_tpm_start=np.deg2rad([30.0, 20.0]))
    assert math.isfinite(abs(xi[0])) and math.isnan(abs(xi[1]))


def test_rotational_mode_reports_identical_planets(system1):
    solution = PerturbationSolution(system1, "fourier", 1)
    v = solution.modal.vectors[:, solution.column]
    lm = solution.modal.model
    us = [v[lm.index(f"planet{n}_u")] for n in (1, 2, 3)]
    assert solution.coordinates["planet_rotation_peak"] == pytest.approx(abs(us[0]))
    assert us == pytest.approx([us[0]] * 3)


def test_frequency_response_linear_limit_matches_forced_oscillator(system1):
    """With TPM B there is no separation: the Eq. 28 curve must be the linear resonance
    curve; check it against the exact steady state of the forced modal oscillator."""
    solution = PerturbationSolution(system1, "fourier", 1)
    relief = {"sun_tpm_amount": 50.8 * UM}
    zeta = system1.damping_ratio
    a_peak = float(solution.peak_modal_amplitude(**relief))
    a = np.linspace(0.4, 0.99, 12) * a_peak
    curve = solution.frequency_response(a, **relief)
    assert np.all(curve["contact_loss"] == 0)
    q = abs(complex(solution.xi3(**relief)))
    wi = solution.omega
    for branch in ("lower", "upper"):
        w = 2 * np.pi * curve[branch]
        exact = 2 * q / np.sqrt((wi**2 - w**2) ** 2 + (2 * zeta * wi * w) ** 2)
        # first-order perturbation: error O(zeta) relative to the amplitude
        assert exact == pytest.approx(a, rel=3 * zeta)


def test_fig4_tpm_reduces_softening_and_contact_loss(published, system1):
    """Section 3 / Fig. 4: without TPM the first mode softens with contact loss and jumps
    down near 1650 Hz (FE); TPM A shortens the contact-loss range, TPM B removes it; the
    FE peak falls by 30 % (A) and 58 % (B)."""
    cases = published["tpm_cases"]
    solution = PerturbationSolution(system1, "fourier", 1)
    at_peak = {}
    for label, amount in (("none", 0.0), ("A", cases["a_um"] * UM), ("B", cases["b_um"] * UM)):
        a_peak = float(solution.peak_modal_amplitude(sun_tpm_amount=amount))
        at_peak[label] = solution.frequency_response(np.array([a_peak]), sun_tpm_amount=amount)
    jump = at_peak["none"]["backbone"][0]
    # 3 %: the jump frequency depends on the damping the paper does not state (0.03 here)
    assert jump == pytest.approx(1650.0, rel=0.03)
    assert jump < at_peak["A"]["backbone"][0] < at_peak["B"]["backbone"][0]
    assert at_peak["B"]["backbone"][0] == pytest.approx(solution.natural_frequency)
    loss = {k: v["contact_loss"][0] for k, v in at_peak.items()}
    assert loss["none"] > loss["A"] > loss["B"] == 0
    peak = {k: v["sun_rotation_peak"][0] for k, v in at_peak.items()}
    fig4 = published["fig4"]  # the tolerance of the data file: model 1 against the FE
    assert 1 - peak["A"] / peak["none"] == pytest.approx(
        fig4["reduction_a"], abs=fig4["reduction_tol"]
    )
    assert peak["B"] < peak["A"]


@pytest.mark.xfail(
    strict=True,
    reason="recorded deviation (README): the perturbation solution at damping 0.03 lowers the "
    "TPM B peak by 68 %, 10.3 points above the FE's 58 % and just beyond the data file's "
    "10-point tolerance (the time-domain model 1 gives 61 %, within it)",
)
def test_fig4_tpm_b_reduction_of_the_perturbation_solution(published, system1):
    solution = PerturbationSolution(system1, "fourier", 1)
    peaks = []
    for amount in (0.0, published["tpm_cases"]["b_um"] * UM):
        a_peak = float(solution.peak_modal_amplitude(sun_tpm_amount=amount))
        response = solution.frequency_response(np.array([a_peak]), sun_tpm_amount=amount)
        peaks.append(response["sun_rotation_peak"][0])
    fig4 = published["fig4"]
    assert 1 - peaks[1] / peaks[0] == pytest.approx(fig4["reduction_b"], abs=fig4["reduction_tol"])


def test_start_axis_before_amount_axis_matches_one_at_a_time(system1):
    # starts along the first axis, amounts along the second (as a grid in that order)
    solution = PerturbationSolution(system1, "fourier", 1)
    starts = np.deg2rad([29.0, 31.0, 33.0])[:, None]
    amounts = np.array([20, 50, 80, 110]) * UM
    grid = solution.xi3(sun_tpm_amount=amounts[None, :], sun_tpm_start=starts)
    for i, start in enumerate(starts[:, 0]):
        for j, amount in enumerate(amounts):
            assert grid[i, j] == pytest.approx(
                solution.xi3(sun_tpm_amount=amount, sun_tpm_start=start), rel=1e-12
            )


def test_unequally_spaced_planets_say_why_there_is_no_rotational_mode():
    s = preset("bahk2013-1").replace(planet_angles=tuple(np.deg2rad([0.0, 100.0, 230.0])))
    with pytest.raises(ValueError, match="no rotational mode.*planet_angles"):
        PerturbationSolution(s, "fourier", 1)


def _first_harmonic_steady_state(s, model, amounts, omega):
    """Steady first harmonic of the linearised model at mesh frequency omega [rad/s],
    solved directly over every coordinate (no modes): (K0 - w^2 M + j w C) Y = Q1,
    Q1 = E1 - dK1 x_s, C modal damping as in the time-domain model. Returns per mesh
    the mean force P_n, the first-harmonic mesh force 2 |k0 b_n.Y + c1_n b_n.x_s -
    A F1_n|, its parametric part 2 |c1_n b_n.x_s - A F1_n| and the pieces the
    tolerance needs (K0, M, Q1, b, k0)."""
    lm = lumped_model(s)
    k0 = {m: mesh_stiffness(s, m, model, False).mean for m in ("sun", "ring")}
    stiffness = lm.stiffness(k0["sun"], k0["ring"])
    b = {"sun": lm.sun_mesh, "ring": lm.ring_mesh}
    amount = {"sun": amounts[0], "ring": amounts[1]}
    force = np.zeros(len(lm.labels))
    force[lm.index("sun_u")] = s.torque / s.sun_base_radius
    dk1 = np.zeros_like(lm.mass, dtype=complex)
    e0 = np.zeros(len(lm.labels))
    e1 = np.zeros(len(lm.labels), dtype=complex)
    c1, f1, f0 = {}, {}, {}
    for mesh in ("sun", "ring"):
        k = mesh_stiffness(s, mesh, model, amount[mesh] > 0)
        cr, entry = mesh_timing(s, mesh)
        f0[mesh], harmonic = excitation_harmonics(
            k, cr, entry, s.relief_length(mesh), n_harmonics=1
        )
        phase = np.exp(-2j * np.pi * planet_delays(s, mesh))
        c1[mesh] = k.harmonics(1)[0] * phase
        f1[mesh] = amount[mesh] * harmonic[0] * phase
        dk1 += (b[mesh].T * c1[mesh]) @ b[mesh]
        e0 += amount[mesh] * f0[mesh] * b[mesh].sum(axis=0)
        e1 += b[mesh].T @ f1[mesh]
    x_s = np.linalg.solve(stiffness, force + e0)
    q1 = e1 - dk1 @ x_s
    w2, v = scipy.linalg.eigh(stiffness, lm.mass)
    damping = lm.mass @ v @ np.diag(2 * s.damping_ratio * np.sqrt(w2)) @ v.T @ lm.mass
    y = np.linalg.solve(stiffness - omega**2 * lm.mass + 1j * omega * damping, q1)
    out = {"w2": w2, "v": v, "q1": q1, "b": b, "k0": k0}
    for mesh in ("sun", "ring"):
        parametric = c1[mesh] * (b[mesh] @ x_s) - f1[mesh]
        out[mesh] = {
            "mean": k0[mesh] * (b[mesh] @ x_s) - amount[mesh] * f0[mesh],
            "first_harmonic": 2 * np.abs(k0[mesh] * (b[mesh] @ y) + parametric),
            "parametric": 2 * np.abs(parametric),
        }
    return out


@pytest.mark.parametrize("mode", [1, 2])
@pytest.mark.parametrize("amounts", [(0.0, 0.0), (20 * UM, 0.0), (0.0, 20 * UM)])
def test_mesh_force_amplitude_against_direct_steady_state(system1, mode, amounts):
    """The first-order mesh force amplitude and K_v at resonance against the first
    harmonic of the mesh force of the linearised model solved directly at w = w_i.

    The estimate keeps the resonant mode only. The tolerance is derived, before the
    comparison, from what it leaves out: (a) the other modes' response at w_i, at most
    sum_{j != i} 2 |v_j^T Q1| k0 |b_n . v_j| / |w_j^2 - w_i^2| (damping dropped, which
    only enlarges it); (b) the parametric part of the force's first harmonic,
    2 |c1_n b_n . x_s - A F1_n|. Both stay while the resonant part grows as 1 / zeta,
    so the check runs at a light damping ratio, 0.005, where the bound is informative.
    The mean forces must balance the torque exactly.
    """
    system1 = system1.replace(damping_ratio=0.005)
    solution = PerturbationSolution(system1, "fourier", mode)
    relief = {"sun_tpm_amount": amounts[0], "ring_tpm_amount": amounts[1]}
    wi = solution.omega
    direct = _first_harmonic_steady_state(system1, "fourier", amounts, wi)
    resonant = np.argmin(np.abs(np.sqrt(direct["w2"]) - wi))
    others = np.arange(direct["w2"].size) != resonant
    projection = np.abs(direct["v"].T @ direct["q1"])  # |v_j^T Q1|
    got = solution.mesh_forces(**relief)
    torque_load = system1.torque / (system1.n_planets * system1.sun_base_radius)
    for mesh in ("sun", "ring"):
        d = direct[mesh]
        reach = np.abs(direct["b"][mesh] @ direct["v"])  # (N, modes) |b_n . v_j|
        neglected = (
            2
            * direct["k0"][mesh]
            * (reach[:, others] * projection[others] / np.abs(direct["w2"][others] - wi**2)).sum(
                axis=1
            )
        )
        tolerance = (neglected + d["parametric"]).max()
        amplitude = float(got[f"{mesh}_mesh_force_amplitude"])
        assert tolerance < 0.3 * amplitude  # the check says something
        assert abs(amplitude - d["first_harmonic"].max()) <= tolerance
        mean = solution.mean_mesh_forces(**relief)[mesh]
        assert mean == pytest.approx(d["mean"], rel=1e-9)
        assert mean == pytest.approx(torque_load, rel=1e-9)  # equally spaced: T / (N r_s)
        factor = (d["mean"] + d["first_harmonic"]).max() / d["mean"].max()
        assert float(got[f"{mesh}_dynamic_factor"]) == pytest.approx(
            factor, abs=tolerance / d["mean"].max()
        )
