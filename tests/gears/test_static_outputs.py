"""Static outputs in a gear engineer's terms: planet bearing loads and load sharing
(Fig. 7 of the paper, system 2) and the mesh-order spectrum of the loaded STE."""

import numpy as np
import pytest

from survey.gears import preset
from survey.gears.static import loaded_ste, mesh_orders, static_loads, static_summary
from survey.gears.stiffness import mesh_stiffness

UM = 1e-6
TPM_C, TPM_D = 27.94 * UM, 38.1 * UM  # Fig. 7 of the paper (1.1 and 1.5 mil)


def _asymmetry(stiffness):
    """min over t0 of max_t |k(t0 + t) - k(t0 - t)| / ptp(k): 0 for a waveform that is
    even about some instant (whose response would mirror exactly)."""
    t = np.arange(720) / 720
    return min(
        np.abs(stiffness.evaluate(t0 + t) - stiffness.evaluate(t0 - t)).max()
        for t0 in np.arange(720) / 1440
    ) / np.ptp(stiffness.evaluate(t))


def test_fig7_bearing_loads_without_relief():
    """Fig. 7: without relief the bearing loads of planets 1 and 4 fluctuate most,
    planets 2/5 and 3/6 mirror each other, and the cycle-averaged shares are equal."""
    system = preset("bahk2013-2")
    _, loads = static_loads(system, "fourier")
    ptp = np.ptp(loads, axis=0)
    # psi_n + pi: planets n and n + 3 mesh in phase and carry the same load (to rounding)
    assert loads[:, :3] == pytest.approx(loads[:, 3:], rel=1e-9)
    assert ptp[0] > 1.2 * ptp[1:3].max()  # planets 1 and 4 fluctuate most
    # psi_3 = pi - psi_2: planet 3 sees planet 2's mesh sequence reversed in time. It
    # mirrors exactly if k(t) is even about some instant; the first-order response
    # inherits the odd part of each mesh's stiffness, so the mirror may be off by at most
    # (a_sun + a_ring) ptp(P_2), a the asymmetry of Table 2's waveform.
    a = sum(_asymmetry(mesh_stiffness(system, m, "fourier", False)) for m in ("sun", "ring"))
    reversed_3 = loads[::-1, 2]
    mismatch = min(np.abs(loads[:, 1] - np.roll(reversed_3, k)).max() for k in range(360))
    assert mismatch <= a * ptp[1]
    assert a < 0.1  # the bound says something: under a tenth of the fluctuation
    # Cycle-averaged shares equal: the mean load departs from the mean-stiffness
    # (equal share) solution only at second order in the stiffness fluctuation,
    # eps^2 with eps = RMS(k - k_mean) / k_mean of the sun mesh (Table 2: 0.18).
    k = mesh_stiffness(system, "sun", "fourier", False)
    t = np.arange(720) / 720
    eps = np.std(k.evaluate(t)) / k.mean
    share = static_summary(system, "fourier")["planet_load_share"]
    assert share * system.n_planets == pytest.approx(np.ones(6), abs=eps**2)


@pytest.mark.parametrize("amount", [TPM_C, TPM_D], ids=["TPM C", "TPM D"])
@pytest.mark.parametrize("meshes", [("sun",), ("sun", "ring")], ids=["sun", "sun+ring"])
def test_fig7_relief_reduces_bearing_load_fluctuation(amount, meshes):
    """TPM C and D reduce the planet bearing load fluctuation. The paper does not say
    which meshes carry the relief (Table 2 gives "with TPM" data for both): the claim
    is checked with relief on the sun meshes alone and on both."""
    system = preset("bahk2013-2")
    none = static_summary(system, "fourier")
    relieved = static_summary(
        system.replace(**{f"{m}_tpm_amount": amount for m in meshes}), "fourier"
    )
    assert (
        relieved["planet_bearing_load_peak_to_peak"].max()
        < none["planet_bearing_load_peak_to_peak"].max()
    )
    assert relieved["load_sharing_factor"] < none["load_sharing_factor"]


def test_ste_mesh_order_one_against_first_order_estimate():
    """Unmodified system 1 sun-planet pair: the pairs share one deflection, so the STE
    is W / k(t) exactly. With eps = (k - k_mean) / k_mean and d_s = W / k_mean,
    W / k = d_s (1 - eps + eps^2 - eps^3 + eps^4 / (1 + eps)): order 1 is
    2 |c_1| / k_mean d_s to first order. The neglected terms' order-1 amplitude is at
    most 2 d_s (|[eps^2]_1| + |[eps^3]_1| + max|eps|^4 / (1 - max|eps|)), [eps^p]_1 the
    order-1 Fourier coefficient of eps^p (convolutions of Table 2's harmonics); the
    bound is fixed from the stiffness data alone, before the STE is solved."""
    system = preset("bahk2013-1")
    k = mesh_stiffness(system, "sun", "fourier", False)
    c = k.harmonics(len(k.table)) / k.mean
    d_s = system.torque / (system.n_planets * system.sun_base_radius) / k.mean
    estimate = 2 * abs(c[0]) * d_s
    eps = np.concatenate([np.conj(c[::-1]), [0.0], c])  # coefficients of orders -L..L
    square = np.convolve(eps, eps)  # orders -2L..2L
    cube = np.convolve(square, eps)  # orders -3L..3L
    order_one = [p[(p.size - 1) // 2 + 1] for p in (square, cube)]
    t = np.arange(720) / 720
    e_max = np.abs(k.evaluate(t) / k.mean - 1).max()
    tol = 2 * d_s * (sum(abs(v) for v in order_one) + e_max**4 / (1 - e_max))
    assert tol < 0.5 * estimate  # the first-order estimate is a real check
    _, ste = loaded_ste(system, "fourier")
    order1 = mesh_orders(ste)[0]
    assert order1 == pytest.approx(estimate, abs=tol)
    assert static_summary(system, "fourier")["sun_ste_orders"][0] == pytest.approx(order1)
