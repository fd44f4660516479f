"""Mesh stiffness, mesh timing, planet phasing and the TPM excitation."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from survey.gears import preset
from survey.gears.geometry import double_contact_centre
from survey.gears.stiffness import mesh_stiffness, mesh_timing, planet_delays
from survey.gears.tpm import excitation_harmonics, pair_relief, pairs_in_contact

DEG = math.pi / 180


def test_table2_phase_puts_double_contact_where_fig2_has_it(published):
    ref = published["fig2_double_contact"]
    s = preset(ref["system"])
    centre = double_contact_centre(s.sun_harmonics[0])
    half = (s.sun_contact_ratio - 1) / 2
    assert centre - half == pytest.approx(ref["start_cycles"], abs=ref["tol_cycles"])
    assert centre + half == pytest.approx(ref["end_cycles"], abs=ref["tol_cycles"])
    # and the tooth-pair timing used for the relief agrees with that zone
    cr, entry = mesh_timing(s, "sun")
    t = np.linspace(0, 1, 2001)
    double = pairs_in_contact(t, cr, entry) == 2
    assert t[double].min() == pytest.approx(ref["start_cycles"], abs=1e-3)
    assert t[double].max() == pytest.approx(ref["end_cycles"], abs=1e-3)


def test_sun_roll_angles_match_paper(published):
    ref = published["sun_roll_angles"]
    s = preset("bahk2013-1")
    assert s.sun_tip_roll_angle / DEG == pytest.approx(ref["tip_deg"], abs=ref["tol_deg"])
    assert s.hpstc_roll("sun") / DEG == pytest.approx(ref["hpstc_deg"], abs=ref["tol_deg"])


def test_preset_geometry_gives_the_stated_tip_roll_angle(published):
    # The module inferred for system 1 must reproduce the 37.9 deg tip roll angle.
    from survey.gears.geometry import base_radius, roll_angle

    rb = base_radius(27, 25.4e-3 / 9, 25 * DEG)
    assert roll_angle(82.8e-3 / 2, rb) / DEG == pytest.approx(
        published["sun_roll_angles"]["tip_deg"], abs=0.05
    )


@pytest.mark.parametrize("mesh", ["sun", "ring"])
def test_rectangular_wave_and_its_harmonics_agree(mesh):
    s = preset("bahk2013-1").replace(
        sun_contact_ratio=1.5, ring_contact_ratio=1.7, gamma_sr=math.pi / 2
    )
    k = mesh_stiffness(s, mesh, "rectangular", with_tpm=False)
    t = (np.arange(20000) + 0.5) / 20000
    exact = k.evaluate(t)
    assert exact.mean() == pytest.approx(k.mean, rel=1e-4)
    assert set(np.unique(exact)) == {k.k_min, k.k_max}
    # The Fourier series with many terms converges to the wave away from its steps.
    series = k.evaluate(t, n_harmonics=400)
    cr, entry = mesh_timing(s, mesh)
    near_step = (
        np.minimum.reduce([np.abs(((t - e) + 0.5) % 1 - 0.5) for e in (entry, entry + cr - 1)])
        < 0.01
    )
    assert np.max(np.abs(series - exact)[~near_step]) < 0.02 * (k.k_max - k.k_min)
    # The k_max zone is the double-contact zone of the tooth-pair timing.
    assert np.array_equal(exact == k.k_max, pairs_in_contact(t, cr, entry) == 2)


def test_gamma_sr_shifts_ring_zone_by_its_phase():
    base = preset("bahk2013-1").replace(sun_contact_ratio=1.5, ring_contact_ratio=1.7)
    c0 = mesh_stiffness(base.replace(gamma_sr=0.0), "ring", "rectangular", False).harmonics(1)
    c1 = mesh_stiffness(
        base.replace(gamma_sr=math.pi / 2), "ring", "rectangular", False
    ).harmonics(1)
    # a quarter-cycle delay multiplies the first harmonic by exp(-j pi/2)
    assert c1[0] == pytest.approx(c0[0] * np.exp(-0.5j * np.pi))


def test_planet_phases():
    s1 = preset("bahk2013-1")
    assert np.all(planet_delays(s1, "sun") == 0) and np.all(planet_delays(s1, "ring") == 0)
    s2 = preset("bahk2013-2")
    # (z_s + z_r) psi_n / 2 pi is an integer for system 2, so both meshes share the delay
    assert planet_delays(s2, "sun") == pytest.approx(planet_delays(s2, "ring"), abs=1e-9)
    assert planet_delays(s2, "sun")[1] == pytest.approx((40 * 24 / 146) % 1)


@settings(max_examples=30, deadline=None)
@given(
    model=st.sampled_from(["fourier", "rectangular", "constant"]),
    mesh=st.sampled_from(["sun", "ring"]),
    fraction=st.floats(0.05, 1.0),
    system=st.sampled_from(["bahk2013-1", "bahk2013-2"]),
)
def test_closed_form_excitation_matches_sampled_sum(model, mesh, fraction, system):
    """Independent computation: midpoint-sampled F(t) = k(t)/n(t) sum_b h_b and its DFT."""
    s = preset(system)
    if model == "rectangular":
        s = s.replace(sun_contact_ratio=1.5, ring_contact_ratio=1.7)
    cr, entry = mesh_timing(s, mesh)
    k = mesh_stiffness(s, mesh, model, with_tpm=True)
    length = fraction * cr / 2
    f0, fl = excitation_harmonics(k, cr, entry, length, n_harmonics=3)
    grid = 16384
    t = (np.arange(grid) + 0.5) / grid
    sampled = k.evaluate(t) / pairs_in_contact(t, cr, entry) * pair_relief(t, cr, entry, length)
    scale = abs(sampled).max()
    assert f0 == pytest.approx(sampled.mean(), abs=1e-3 * scale)
    for l_ in (1, 2, 3):
        dft = (sampled * np.exp(-2j * np.pi * l_ * t)).mean()
        assert abs(fl[l_ - 1] - dft) < 1e-3 * scale


def test_default_relief_spans_double_contact_exactly():
    s = preset("bahk2013-1")
    cr, entry = mesh_timing(s, "sun")
    t = (np.arange(4000) + 0.5) / 4000
    relief = pair_relief(t, cr, entry, s.relief_length("sun"))
    double = pairs_in_contact(t, cr, entry) == 2
    assert np.all(relief[~double] == 0) and np.all(relief[double] > 0)
    # one pair enters with full root relief as the other leaves with full tip relief
    assert relief.max() == pytest.approx(1.0, abs=1e-3)


def test_relief_start_changes_both_lengths_equally():
    s = preset("bahk2013-1")
    longer = s.replace(sun_tpm_start=28 * DEG)
    assert longer.relief_length("sun") == pytest.approx((37.9 - 28) / (360 / 27))
    with pytest.raises(ValueError, match="sun_tpm_start"):
        s.replace(sun_tpm_start=26 * DEG)  # tip and root reliefs would overlap


@pytest.mark.parametrize("mesh, degrees", [("sun", 40.8), ("sun", 45.0), ("ring", 20.0)])
def test_relief_start_beyond_the_tip_is_refused(mesh, degrees):
    s = preset("bahk2013-1")
    with pytest.raises(ValueError, match=f"'{mesh}_tpm_start'.*on the active profile, from"):
        s.replace(**{f"{mesh}_tpm_start": degrees * DEG, f"{mesh}_tpm_amount": 1e-5})
