"""ISO 6336-1 method B tooth stiffness (survey.gears.iso6336)."""

import math

import pytest

from survey.gears.iso6336 import (
    ValidityRangeWarning,
    basic_rack_factor,
    mesh_stiffness,
    rectangular_stiffness,
    single_stiffness,
    theoretical_single_stiffness,
)

ISO = 1e9  # 1 N/(mm um) in N/m^2
DEG = math.pi / 180

# The nine constants of q' [mm um / N], typed here from ISO 6336-1 as printed in
# efirvida/python-gearbox (gearbox/standards/iso.py), independently of the module.
C = [0.04723, 0.15551, 0.25791, -0.00635, -0.11654, -0.00193, -0.24188, 0.00529, 0.00182]


def q_prime_by_hand(zn1, zn2, x1, x2):
    """q' [mm um / N] of ISO 6336-1 method B, written out term by term."""
    return (
        C[0]
        + C[1] / zn1
        + C[2] / zn2
        + C[3] * x1
        + C[4] * x1 / zn1
        + C[5] * x2
        + C[6] * x2 / zn2
        + C[7] * x1 * x1
        + C[8] * x2 * x2
    )


def test_iso_tr_6336_30_example_1_reproduced_to_printed_digits():
    # Source: ISO/TR 6336-30:2017 calculation example 1, reference values as listed in
    # gfsReboucas/Drivetrain (MATISO_6336.m, example_01): z = 17/103, m_n = 8 mm,
    # alpha_n = 20 deg, beta = 15.8 deg, x = 0.145/0, basic rack D (h_fP = 1.4 m_n),
    # solid blanks; c'_th = 17.85584 and c' = 12.37047 N/(mm um).
    beta, alpha_n = 15.8 * DEG, 20 * DEG
    beta_b = math.asin(math.sin(beta) * math.cos(alpha_n))
    # virtual numbers of teeth z_n = z / (cos^2 beta_b cos beta) (ISO 21771); the
    # example prints them rounded as 18.905 and 114.543
    zn1, zn2 = (z / (math.cos(beta_b) ** 2 * math.cos(beta)) for z in (17, 103))
    assert zn1 == pytest.approx(18.905, abs=5e-4)
    assert zn2 == pytest.approx(114.543, abs=5e-4)

    c_th = theoretical_single_stiffness(zn1, zn2, 0.145, 0.0)
    # tolerance: half a unit of the last printed digit (5 decimals of N/(mm um))
    assert c_th / ISO == pytest.approx(17.85584, abs=5e-6)

    # c' = c'_th C_M C_R C_B cos(beta); the helix factor cos(beta) is applied here
    # because single_stiffness is for spur gears (beta = 0) only.
    c_b = basic_rack_factor(dedendum_coefficient=1.4, pressure_angle=alpha_n)
    assert c_b == pytest.approx(0.9, rel=1e-15)  # [1 + 0.5 (1.2 - 1.4)] * 1
    c_single = c_th * 0.8 * 1.0 * c_b * math.cos(beta)
    assert c_single / ISO == pytest.approx(12.37047, abs=5e-6)  # same tolerance


@pytest.mark.parametrize(
    ("z1", "z2", "x1", "x2", "alpha_deg", "h_fp"),
    [
        (23, 71, 0.3, -0.1, 20.0, 1.25),
        (17, 17, 0.5, 0.2, 20.0, 1.4),
        (27, 34, 0.0, 0.0, 25.0, 1.25),
        (40, 113, 0.1, 0.1, 14.5, 1.167),
    ],
)
def test_single_stiffness_equals_hand_computation(z1, z2, x1, x2, alpha_deg, h_fp):
    # Hand computation written independently of the module: q' inline, c'_th = 1/q',
    # C_M = 0.8, C_R = 1, C_B = [1 + 0.5 (1.2 - h_fP/m)] [1 - 0.02 (20 - alpha_deg)].
    # Tolerance 1e-12 relative: the same arithmetic in another order (rounding only).
    c_b = (1 + 0.5 * (1.2 - h_fp)) * (1 - 0.02 * (20 - alpha_deg))
    expected = ISO / q_prime_by_hand(z1, z2, x1, x2) * 0.8 * 1.0 * c_b
    got = single_stiffness(
        z1, z2, x1, x2, pressure_angle=alpha_deg * DEG, dedendum_coefficient=h_fp
    )
    assert got == pytest.approx(expected, rel=1e-12)


def test_large_teeth_limit_and_the_familiar_14():
    # z1, z2 -> infinity, x = 0: q' -> C1, so c' -> C_M C_B / C1 = 0.8 * 0.975 / 0.04723
    # = 16.515 N/(mm um) for the standard 20 deg rack with h_fP = 1.25 m (C_B = 0.975);
    # 1/C1 = 21.2 times C_M = 0.8 would give 16.9 only for C_B = 1 (h_fP = 1.2 m).
    limit = 0.8 * 0.975 / 0.04723 * ISO
    assert limit / ISO == pytest.approx(16.515, abs=5e-4)
    # tolerance 1e-6 relative: the neglected terms 0.41/z / C1 are 9e-8 at z = 1e8
    assert single_stiffness(10**8, 10**8) == pytest.approx(limit, rel=1e-6)
    # c' rises monotonically towards that limit with the numbers of teeth ...
    values = [single_stiffness(z, z) for z in (17, 25, 50, 100, 1000, 10**6)]
    assert values == sorted(values)
    assert values[-1] < limit
    # ... so ISO's well-known "about 14 N/(mm um)" is the value of mid-size gears
    # (here z1 = z2 = 50 gives 14.05), not the large-teeth limit; tolerance 0.1 N/(mm um)
    assert single_stiffness(50, 50) / ISO == pytest.approx(14.0, abs=0.1)


def test_load_correction_below_100_n_per_mm():
    full = single_stiffness(30, 60)
    # at or above 100 N/mm (1e5 N/m): no correction, exactly as for None
    assert single_stiffness(30, 60, load_per_face_width=1e5) == full
    assert single_stiffness(30, 60, load_per_face_width=3e5) == full
    # below: c' ((F_t/b) / 100 N/mm)^0.25; 50 N/mm gives 0.5^0.25 (rounding tolerance)
    reduced = single_stiffness(30, 60, load_per_face_width=5e4)
    assert reduced == pytest.approx(full * 0.5**0.25, rel=1e-14)


def test_internal_gear_uses_infinite_virtual_teeth():
    # Internal pair (gear 2 internal): q' with z_n2 = infinity, so C3/z_n2 and
    # C7 x2/z_n2 drop out (hand computation; rounding tolerance 1e-12).
    x1, x2 = 0.2, 0.1
    expected = ISO / q_prime_by_hand(34, math.inf, x1, x2) * 0.8 * 0.975
    got = single_stiffness(34, 96, x1, x2, internal=True)
    assert got == pytest.approx(expected, rel=1e-12)
    # it is stiffer than an external pair with the same tooth counts ...
    assert got > single_stiffness(34, 96, x1, x2)
    # ... and is the limit of an external pair whose wheel grows without bound
    # (neglected terms ~ 0.26/1e9 / 0.05: 5e-9 relative, tolerance 1e-8)
    assert single_stiffness(34, 10**9, x1, x2) == pytest.approx(got, rel=1e-8)
    # the internal gear's tooth count does not enter
    assert single_stiffness(34, 200, x1, x2, internal=True) == got


@pytest.mark.parametrize("load", [None, 4e4])
def test_rectangular_wave_scales_with_face_width_and_has_the_iso_mean(load):
    c_single = single_stiffness(27, 34, pressure_angle=25 * DEG, load_per_face_width=load)
    eps = 1.58
    b = 0.03
    k_min, k_max = rectangular_stiffness(c_single, eps, b)
    # linear in b, exactly: scaling by powers of two is exact in binary floating point
    for factor in (0.25, 0.5, 2.0, 8.0):
        assert rectangular_stiffness(c_single, eps, factor * b) == (factor * k_min, factor * k_max)
    # the single-contact level is c' b and k_max = 1.75 c' b (rounding tolerance)
    assert k_min == pytest.approx(c_single * b, rel=1e-15)
    assert k_max == pytest.approx(1.75 * c_single * b, rel=1e-15)
    # mean over a mesh cycle equals c_gamma_alpha b; tolerance 1e-12 relative (brief)
    mean = k_min + (k_max - k_min) * (eps - 1)
    assert mean == pytest.approx(mesh_stiffness(c_single, eps) * b, rel=1e-12)


def test_mesh_stiffness_formula():
    # c_gamma_alpha = c' (0.75 eps + 0.25), ISO 6336-1 method B (rounding tolerance)
    assert mesh_stiffness(14e9, 1.6) == pytest.approx(14e9 * 1.45, rel=1e-15)


@pytest.mark.parametrize(
    ("x_sun", "x_planet"),
    [(0.0, 0.0), (0.17, 0.25)],
)
def test_bahk_parker_system1_face_width(capsys, x_sun, x_planet):
    # Bahk & Parker (2013), system 1 sun-planet mesh: sun 27, planet 34 teeth, 25 deg
    # pressure angle, module 25.4/9 mm (method B's c' per unit face width does not
    # depend on the module), contact ratio 1.58, mean stiffness 698e6 N/m (Table 1).
    # Basic rack dedendum 1.25 m assumed (the paper does not give it).
    k_mean = 698e6
    if x_sun < x_planet:  # outside the q' fit (x1 >= x2): the module says so
        with pytest.warns(ValidityRangeWarning, match="x1 >= x2"):
            c_single = single_stiffness(27, 34, x_sun, x_planet, pressure_angle=25 * DEG)
    else:
        c_single = single_stiffness(27, 34, x_sun, x_planet, pressure_angle=25 * DEG)
    c_gamma = mesh_stiffness(c_single, 1.58)
    b = k_mean / c_gamma
    with capsys.disabled():
        print(
            f"\nBahk & Parker system 1 sun-planet, x_sun = {x_sun}, x_planet = {x_planet}: "
            f"c' = {c_single / ISO:.3f} N/(mm um), c_gamma_alpha = {c_gamma / ISO:.3f} "
            f"N/(mm um), face width for 698e6 N/m: b = {b * 1e3:.2f} mm"
        )
    # a plausible face width for a 3 in pitch-diameter sun (brief: 25 to 45 mm)
    assert 25e-3 < b < 45e-3
    # and the rectangular wave of that face width has the paper's mean (1e-12 relative)
    k_min, k_max = rectangular_stiffness(c_single, 1.58, b)
    assert k_min + (k_max - k_min) * 0.58 == pytest.approx(k_mean, rel=1e-12)


def test_profile_shifts_outside_the_fit_warn():
    with pytest.warns(ValidityRangeWarning, match="x1 >= x2"):
        single_stiffness(20, 40, 1.5, 1.0)  # x1 + x2 = 2.5 > 2


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: single_stiffness(2, 40), "teeth_1"),
        (lambda: single_stiffness(20.5, 40), "teeth_1"),
        (lambda: single_stiffness(True, 40), "teeth_1"),
        (lambda: single_stiffness(20, 4), "teeth_2"),
        (lambda: single_stiffness(40, 30, internal=True), "teeth_2"),
        (lambda: single_stiffness(20, 40, profile_shift_1=math.nan), "profile_shift_1"),
        (lambda: single_stiffness(20, 40, profile_shift_2="0.1"), "profile_shift_2"),
        (lambda: single_stiffness(20, 40, pressure_angle=20), "pressure_angle"),
        (lambda: single_stiffness(20, 40, pressure_angle=0.0), "pressure_angle"),
        (lambda: single_stiffness(20, 40, dedendum_coefficient=0.0), "dedendum_coefficient"),
        (lambda: single_stiffness(20, 40, load_per_face_width=-1.0), "load_per_face_width"),
        (lambda: single_stiffness(20, 40, load_per_face_width=0.0), "load_per_face_width"),
        (lambda: single_stiffness(20, 40, internal="yes"), "internal"),
        (lambda: theoretical_single_stiffness(math.inf, 40), "virtual_teeth_1"),
        (lambda: theoretical_single_stiffness(20, 3.5), "virtual_teeth_2"),
        (lambda: mesh_stiffness(-1.0, 1.5), "single"),
        (lambda: mesh_stiffness(14e9, 1.0), "contact_ratio"),
        (lambda: mesh_stiffness(14e9, math.inf), "contact_ratio"),
        (lambda: rectangular_stiffness(14e9, 1.0, 0.03), "contact_ratio"),
        (lambda: rectangular_stiffness(14e9, 2.1, 0.03), "contact_ratio"),
        (lambda: rectangular_stiffness(14e9, 1.5, 0.0), "face_width"),
        (lambda: rectangular_stiffness(14e9, 1.5, -0.03), "face_width"),
        (lambda: rectangular_stiffness(math.nan, 1.5, 0.03), "single"),
    ],
)
def test_bad_inputs_raise_value_error_naming_the_parameter(call, name):
    with pytest.raises(ValueError, match=rf"parameter '{name}' = .* is invalid: expected"):
        call()
