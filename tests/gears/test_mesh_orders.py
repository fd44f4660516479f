"""Mesh orders of the perturbation solution: the order-l modal forcing against an
independent sampled Fourier integral of the time-varying forcing, the planet phasing
rule (Parker 2000; Parker & Lin 2004) against the computed phase sums for N = 3, 4, 5,
cancelled orders at round-off, an order beyond a Fourier table refused, and the
store's `mesh_order` axis, `phasing_cancelled` and not-excited optima."""

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from survey.cli import main
from survey.errors import ParameterError
from survey.gears import PerturbationSolution, load_system, preset
from survey.gears.mesh_orders import exciting_orders
from survey.gears.perturbation import excited_by_rule
from survey.gears.stiffness import MESHES, mesh_stiffness, mesh_timing, planet_delays
from survey.gears.tpm import pair_relief, pairs_in_contact

DATA = Path(__file__).parents[1] / "data"
UM = 1e-6


def _gear(name: str, **changes):
    """Gear A or B of tests/data (ISO 6336-1 stiffness), with `changes` to its drawing."""
    return load_system(DATA / f"gear_{name}.toml").resolve(changes).system


# N = 3, 4, 5 with z_s / N not an integer: (z_s, z_p, z_r, N), assembled ((z_s + z_r) / N
# an integer) and the planets clear of each other.
GEARS = {
    "N=3, 20/34/88": dict(sun_teeth=20, planet_teeth=34, ring_teeth=88, n_planets=3),
    "N=4, 21/33/87 (gear A)": {},
    "N=5, 33/22/77": dict(sun_teeth=33, planet_teeth=22, ring_teeth=77, n_planets=5),
}


def _sampled_xi3(solution: PerturbationSolution, amount: float, samples: int = 1 << 15):
    """Xi_3 of order l from the forcing -(K(t) - K0) x_s + E(t) sampled over one mesh
    cycle and integrated by the midpoint rule: K(t) from each planet's delayed
    stiffness, E(t) = sum_n A k_b(t - gamma_n) sum_b h_b b_n (k_b = k / n(t))."""
    s, lm, l_ = solution.system, solution.modal.model, solution.mesh_order
    t = (np.arange(samples) + 0.5) / samples
    v = solution._v
    x_s = solution.static_deflection(sun_tpm_amount=amount)
    forcing = np.zeros(samples, dtype=complex)
    b = {"sun": lm.sun_mesh, "ring": lm.ring_mesh}
    for m in MESHES:
        relieved = m == "sun" and amount > 0
        k = mesh_stiffness(s, m, solution.stiffness_model, relieved)
        cr, entry = mesh_timing(s, m)
        length = float(s.relief_length(m, s.relief_start(m)))
        for n, delay in enumerate(planet_delays(s, m)):
            tau = t - delay
            k_n = k.evaluate(tau)
            d, w = v @ b[m][n], b[m][n] @ x_s
            forcing += d * (k_n - k.mean) * w
            if relieved:
                share = k_n / pairs_in_contact(tau, cr, entry)
                forcing -= d * amount * share * pair_relief(tau, cr, entry, length)
    return np.mean(forcing * np.exp(-2j * np.pi * l_ * t))


@pytest.mark.parametrize("order", [1, 2, 3, 4, 5])
def test_order_l_forcing_equals_the_sampled_fourier_integral(order):
    """Gear B (all orders excite its rotational modes), sun relief 20 um: the closed
    form of Xi_3 at order l against a 2^15-point midpoint integral of the forcing. The
    stiffness and relief jump a few times a cycle, so the midpoint rule errs by about
    (jumps / samples) of the magnitudes integrated, about 3e-4 of the stiffness and
    relief terms' sum: the tolerance is 1e-3 of that sum (the two terms nearly cancel
    at some orders, so not of |Xi_3|)."""
    system = _gear("B")
    for mode in (1, 2):
        solution = PerturbationSolution(system, "system", mode, order)
        exact = complex(solution.xi3(sun_tpm_amount=20 * UM))
        stiffness_term = complex(solution.xi3(sun_tpm_amount=0.0))
        scale = abs(stiffness_term) + abs(exact - stiffness_term)
        sampled = _sampled_xi3(solution, 20 * UM)
        assert abs(exact) > 1e-3 * scale
        assert abs(exact - sampled) <= 1e-3 * scale, (mode, order, exact, sampled)


@pytest.mark.parametrize("name", list(GEARS))
def test_phasing_rule_matches_the_computed_phase_sums(name):
    """For equally spaced planets the rule decides; the computed phase sums (what
    decides for unequal spacing) must agree with it at every order and mode, and a
    cancelled order's peak is round-off (below 1e-9 of the exciting orders')."""
    system = _gear("A", **GEARS[name])
    n, z_s = system.n_planets, system.sun_teeth
    assert z_s % n != 0  # order 1 is cancelled for the rotational modes
    for mode in (1, 2):
        peaks = {}
        for order in range(1, 6):
            solution = PerturbationSolution(system, "system", mode, order)
            rule = excited_by_rule(z_s, n, order)["rotational"]
            assert rule == ((order * z_s) % n == 0)
            assert solution.phasing_excites() == rule
            assert solution.computed_excites() == rule, (name, mode, order)
            peaks[order] = float(solution.peaks(sun_tpm_amount=20 * UM)["sun_rotation_peak"])
        excited = [o for o in peaks if (o * z_s) % n == 0]
        assert excited == exciting_orders(system, "system", mode)
        largest = max(peaks[o] for o in excited)
        assert all(peaks[o] < 1e-9 * largest for o in peaks if o not in excited)


def test_rule_for_translational_and_planet_modes():
    """Parker 2000: l z_s = +/-1 (mod N) translational, other non-zero residues planet
    modes (N >= 4), 0 rotational; exactly one family per order."""
    for n in (3, 4, 5, 6):
        for z_s in range(17, 30):
            for order in range(1, 6):
                found = excited_by_rule(z_s, n, order)
                assert sum(found.values()) == 1 or (n == 3 and not found["planet"])
                residue = (order * z_s) % n
                assert found["translational"] == (residue in (1, n - 1))
    assert excited_by_rule(21, 4, 2) == {
        "rotational": False,
        "translational": False,
        "planet": True,
    }


def test_unequal_spacing_is_decided_from_the_computed_forcing():
    """Gear A with the planets in diametrically opposed pairs at 0, 80, 180, 260 deg
    (rotational modes remain; Lin & Parker 1999): the rule of equal spacing no longer
    applies. z_s = 21 is odd, so each pair's meshes are half a cycle apart and every odd
    order cancels, while the even orders, which equal spacing cancels at 2, excite."""
    system = _gear("A")
    moved = system.replace(planet_angles=tuple(np.radians([0.0, 80.0, 180.0, 260.0])))
    peaks = {}
    for order in range(1, 6):
        solution = PerturbationSolution(moved, "system", 1, order)
        assert solution.phasing_excites() == (order % 2 == 0), order
        peaks[order] = float(solution.peaks(sun_tpm_amount=0.0)["sun_rotation_peak"])
    assert not PerturbationSolution(system, "system", 1, 2).phasing_excites()
    largest = max(peaks[2], peaks[4])
    assert peaks[2] > 1e-3 * largest
    assert max(peaks[1], peaks[3], peaks[5]) < 1e-9 * largest


def test_an_order_beyond_a_fourier_table_is_refused():
    system = preset("bahk2013-1")
    short = system.replace(
        sun_harmonics=system.sun_harmonics[:3], sun_harmonics_tpm=system.sun_harmonics_tpm[:3]
    )
    PerturbationSolution(short, "fourier", 1, 3)
    with pytest.raises(
        ParameterError, match=r"'mesh_order' = 4 is invalid: expected 1 to 3, the last"
    ):
        PerturbationSolution(short, "fourier", 1, 4)


def test_mesh_order_axis_in_the_store_and_no_optimum_at_round_off(tmp_path, capsys):
    """`survey run` over mode x mesh_order of gear A with the exact optimum: the store
    says which orders the phasing cancels, gives no optimum where not excited, and
    `survey report` prints none for them."""
    spec = tmp_path / "a.toml"
    spec.write_text(
        'name = "a"\nmethod = "perturbation"\n'
        f'system = "{DATA / "gear_A.toml"}"\noptimise = ["sun_tpm_amount"]\n'
        "[grid]\nmode = [1, 2]\nmesh_order = [1, 2, 3, 4, 5]\n"
    )
    store = tmp_path / "a.zarr"
    assert main(["run", str(spec), "--store", str(store), "--no-progress"]) == 0
    ds = xr.open_zarr(store)
    cancelled = ds["phasing_cancelled"].values
    np.testing.assert_array_equal(cancelled, [[1, 1, 1, 0, 1]] * 2)
    np.testing.assert_array_equal(ds["excited"].values, 1 - cancelled)
    assert np.all(np.isnan(ds["optimal_sun_tpm_amount"].values[cancelled == 1]))
    assert np.all(np.isfinite(ds["optimal_sun_tpm_amount"].values[cancelled == 0]))
    np.testing.assert_allclose(
        ds["resonant_mesh_frequency"].values,
        ds["natural_frequency"].values / ds["mesh_order"].values,
        rtol=1e-12,
    )
    capsys.readouterr()
    assert main(["report", str(store)]) == 0
    text = (tmp_path / "a.zarr.report" / "summary.md").read_text()
    assert "| 1 | 1 | cancelled (not excited) |" in text
    assert "| 1 | 1 | not excited |" in text and "| 1 | 4 | not excited |" not in text


def test_mesh_order_out_of_range_exits_2(tmp_path, capsys):
    spec = tmp_path / "b.toml"
    spec.write_text(
        'name = "b"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
        "[grid]\nmesh_order = [1, 6]\nsun_tpm_amount = [0.0]\n"
    )
    assert main(["run", str(spec), "--store", str(tmp_path / "b.zarr")]) == 2
    assert "mesh_order" in capsys.readouterr().err
    assert not (tmp_path / "b.zarr").exists()
