"""Tooth-pair mesh stiffness from the tooth geometry (survey.gears.tooth_*).

Reference values and their sources: tests/data/tooth_stiffness.toml.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

from survey.errors import ToothGeometryError
from survey.gears import iso6336, system_definition
from survey.gears.drawing import MeshData
from survey.gears.geometry import external_contact_ratio, internal_contact_ratio
from survey.gears.stiffness import MeshStiffness, curve_mean
from survey.gears.tooth_deflection import (
    beam_compliance,
    hertz_stiffness,
    load_on_flank,
    tooth_compliance,
)
from survey.gears.tooth_pairs import mesh_drawing, mesh_pair_arguments
from survey.gears.tooth_profile import (
    involute,
    rack_generated_tooth,
    shaper_generated_ring_tooth,
)
from survey.gears.tooth_stiffness import (
    PairStiffness,
    mesh_contact_path,
    mesh_pair_stiffness,
)

DATA = tomllib.loads((Path(__file__).parents[1] / "data" / "tooth_stiffness.toml").read_text())
S1 = DATA["system1"]


@pytest.fixture(scope="module")
def drawing():
    """System 1's drawing quantities without its stiffness data (ISO would apply)."""
    preset_file = system_definition("bahk2013-1")
    stated = {k: v for k, v in preset_file.stated.items() if "_stiffness_m" not in k}
    # the quantities of the drawing only: the stiffness estimate is not what is tested
    iso = {m: MeshData("iso6336", (), ()) for m in ("sun", "ring")}
    definition = dataclasses.replace(preset_file, stated=stated, meshes=iso)
    return definition.resolve({"face_width": S1["face_width"]}).quantities


def system_1(q):
    """System 1's drawing quantities with the tools and materials of
    tests/data/tooth_stiffness.toml (not in the paper)."""
    tools = ("dedendum_coefficient", "rack_fillet_radius_coefficient", "ring_cutter_teeth")
    materials = {
        f"{g}_{prop}": S1[prop]
        for g in ("sun", "planet", "ring")
        for prop in ("youngs_modulus", "poisson_ratio")
    }
    return q | {name: S1[name] for name in tools} | materials


def geometry(q, internal):
    """The mesh_contact_path arguments of system 1's sun-planet or ring-planet mesh."""
    return mesh_drawing(system_1(q), "ring" if internal else "sun")


def mesh_load(q):
    """W = T / (N r_b,sun) [N]."""
    return q["torque"] / (q["n_planets"] * q["sun_base_radius"])


def pair_curves(q, internal, face_width=None, load=None):
    bores = (
        (S1["planet_bore_radius"], None)
        if internal
        else (S1["sun_bore_radius"], S1["planet_bore_radius"])
    )
    arguments = mesh_pair_arguments(
        system_1(q),
        "ring" if internal else "sun",
        face_width=face_width or S1["face_width"],
        load=load or mesh_load(q),
        inner_radii=bores,
    )
    return mesh_pair_stiffness(**arguments)


@pytest.fixture(scope="module")
def sun_curves(drawing):
    return pair_curves(drawing, internal=False)


@pytest.fixture(scope="module")
def ring_curves(drawing):
    return pair_curves(drawing, internal=True)


# -- tooth shapes ---------------------------------------------------------------------------
M, ALPHA = 0.0254 / 9, math.radians(25)


def involute_nodes(profile):
    """The generated points on the involute part of a flank (not the interpolated edges)."""
    r = profile.radius[1:-1]
    lo, hi = (
        (profile.tip_radius, profile.form_radius)
        if profile.internal
        else (profile.form_radius, profile.tip_radius)
    )
    keep = (r > lo * (1 + 1e-6)) & (r < hi * (1 - 1e-6))
    return r[keep], profile.half_angle[1:-1][keep]


@pytest.mark.parametrize(("teeth", "shift"), [(27, 0.169), (34, 0.041), (17, 0.3)])
def test_rack_cut_flank_is_the_involute_with_the_shifted_tooth_thickness(teeth, shift):
    # Closed form (ISO 21771): half-angle psi(r) = s / (2 r_ref) + inv(alpha_0) - inv(alpha_r)
    # with s = pi m / 2 + 2 x m tan(alpha_0) on the reference circle. Tolerance 1e-12 rad:
    # the envelope's points are exact up to rounding.
    r_ref = teeth * M / 2
    tooth = rack_generated_tooth(teeth, M, ALPHA, shift, r_ref + M * (1 + shift), 1.25, 0.2)
    r, psi = involute_nodes(tooth)
    assert r.size > 100
    s = math.pi * M / 2 + 2 * shift * M * math.tan(ALPHA)
    expected = s / (2 * r_ref) + involute(ALPHA) - involute(np.arccos(tooth.base_radius / r))
    np.testing.assert_allclose(psi, expected, rtol=0, atol=1e-12)


def test_shaper_cut_ring_flank_is_the_involute_with_the_shifted_tooth_thickness():
    # Closed form: a ring tooth of shift x_r (positive away from the centre) is
    # pi m / 2 - 2 x_r m tan(alpha_0) thick on its reference circle and widens outward,
    # psi(r) = s / (2 r_ref) - inv(alpha_0) + inv(alpha_r). Tolerance 1e-12 rad as above.
    for shift in (-0.246, 0.0, 0.2):
        r_ref = 96 * M / 2
        ring = shaper_generated_ring_tooth(96, M, ALPHA, shift, r_ref - M * (1 - shift), 1.25, 0.1)
        r, psi = involute_nodes(ring)
        assert r.size > 100
        s = math.pi * M / 2 - 2 * shift * M * math.tan(ALPHA)
        expected = s / (2 * r_ref) - involute(ALPHA) + involute(np.arccos(ring.base_radius / r))
        np.testing.assert_allclose(psi, expected, rtol=0, atol=1e-12)


def test_rack_cut_fillet_is_the_envelope_of_the_tool_round():
    # Second method: the round's centre moves on a trochoid, C(phi) = R(-phi) (xi_c - r phi,
    # r + eta_c) in the gear's frame; the fillet is the curve at distance rho from it.
    # Tolerance 1e-4 rho: the trochoid sampled at 20001 angles.
    z, x, h, rho_c = 27, 0.169, 1.25, 0.3
    r = z * M / 2
    tooth = rack_generated_tooth(z, M, ALPHA, x, r + M * (1 + x), h, rho_c)
    rho = rho_c * M
    eta_c = (x - h + rho_c) * M
    xi_c = math.pi * M / 4 + (h - rho_c) * M * math.tan(ALPHA) + rho / math.cos(ALPHA)
    phi = np.linspace(-0.1, 0.6, 20001)
    cx, cy = xi_c - r * phi, r + eta_c
    centre = np.stack([cx * np.cos(phi) + cy * np.sin(phi), -cx * np.sin(phi) + cy * np.cos(phi)])
    fillet = tooth.radius < tooth.form_radius
    points = np.stack(
        [tooth.radius * np.sin(tooth.half_angle), tooth.radius * np.cos(tooth.half_angle)]
    )
    points = points[:, fillet][:, ::4]  # every fourth generated point: enough to check
    distance = np.linalg.norm(points[:, :, None] - centre[:, None, :], axis=0).min(axis=1)
    assert points.shape[1] > 100
    np.testing.assert_allclose(distance, rho, rtol=1e-4)
    # it starts on the root circle r - (h - x) m, tangentially, at the trochoid's lowest point
    assert tooth.radius[0] == pytest.approx(r - (h - x) * M, rel=1e-12)
    assert tooth.half_angle[0] == pytest.approx(xi_c / r, rel=1e-12)


def test_ring_root_circle_is_where_the_cutter_tip_reaches():
    # The cutter (z_c teeth, addendum h m) at the zero-backlash generating centre distance
    # a_c = (r_b,r - r_b,c) / cos(alpha_wc), inv(alpha_wc) = inv(alpha_0) + 2 tan(alpha_0)
    # x_r / (z_r - z_c): the ring's root radius is a_c + r_c + h m (rounding only).
    from scipy.optimize import brentq

    zr, zc, x = 96, 40, -0.246
    ring = shaper_generated_ring_tooth(zr, M, ALPHA, x, 0.1335, 1.25, 0.1, zc)
    inv_w = involute(ALPHA) + 2 * math.tan(ALPHA) * x / (zr - zc)
    alpha_w = brentq(lambda a: involute(a) - inv_w, 0.1, 1.2, xtol=1e-15)
    a_c = (zr - zc) * M / 2 * math.cos(ALPHA) / math.cos(alpha_w)
    assert ring.radius[-1] == pytest.approx(a_c + zc * M / 2 + 1.25 * M, rel=1e-12)
    assert ring.root_radius == pytest.approx(ring.radius[-1], rel=1e-15)


# -- the potential energy method ----------------------------------------------------------
E, NU, B = 206e9, 0.3, 0.02


@pytest.mark.parametrize("angle_deg", [0.0, 20.0, 35.0])
def test_uniform_cantilever_energies_match_the_closed_forms(angle_deg):
    # A rectangular tooth of constant thickness t and height h loaded at (offset x_L, u_L = h)
    # by a unit force at angle a to the normal of its centreline: M(u) = F_x (h - u) - F_y x_L,
    # so 1/k_b = (12 / (E b t^3)) [c0^2 h - c0 F_x h^2 + F_x^2 h^3 / 3] with c0 = F_x h - F_y x_L
    # (at a = 0, x_L = 0: 4 h^3 / (E b t^3)), 1/k_s = 1.2 F_x^2 h / (G b t),
    # 1/k_a = F_y^2 h / (E b t). Tolerance 1e-7: the trapezoidal rule on 4001 nodes errs by
    # at most h^3 max|f''| / (12 n^2) relative to the quadratic bending integrand (< 2e-8).
    t, h, offset = 4e-3, 6e-3, 1.5e-3
    u = np.linspace(0.0, h, 4001)
    a = math.radians(angle_deg)
    fx, fy = math.cos(a), math.sin(a)
    bending, shear, axial = beam_compliance(
        u, np.full_like(u, t / 2), np.array(h), np.array(offset), fx, fy, E, NU, B
    )
    c0 = fx * h - fy * offset
    g = E / (2 * (1 + NU))
    assert bending == pytest.approx(
        12 / (E * B * t**3) * (c0**2 * h - c0 * fx * h**2 + fx**2 * h**3 / 3), rel=1e-7
    )
    assert shear == pytest.approx(1.2 * fx**2 * h / (g * B * t), rel=1e-12)
    assert axial == pytest.approx(fy**2 * h / (E * B * t), rel=1e-12)
    if angle_deg == 0.0:
        centred = beam_compliance(
            u, np.full_like(u, t / 2), np.array(h), np.array(0.0), 1.0, 0.0, E, NU, B
        )
        assert centred[0] == pytest.approx(4 * h**3 / (E * B * t**3), rel=1e-7)


def test_internal_and_external_teeth_become_the_same_rack_tooth():
    # Limiting case: as the teeth grow without bound an internal tooth (root outward, cut
    # by a shaper of half its teeth) and an external one (root inward, cut by the rack)
    # both become the basic rack's tooth, loaded the same way at the same depth. Their
    # compliances differ by O(1/z): the difference falls fourfold from z = 2000 to 8000
    # (within 10 %) and is below 0.5 % at 8000.
    m, alpha = 2e-3, math.radians(20)
    differences = []
    for z in (2000, 8000):
        r = z * m / 2
        external = rack_generated_tooth(z, m, alpha, 0.0, r + m, 1.25, 0.3)
        internal = shaper_generated_ring_tooth(z, m, alpha, 0.0, r - m, 1.25, 0.3, z // 2)
        c_ext = tooth_compliance(external, np.array(r + 0.5 * m), E, NU, B)
        c_int = tooth_compliance(internal, np.array(r - 0.5 * m), E, NU, B)
        differences.append(c_int / c_ext - 1)
    assert differences[0] / differences[1] == pytest.approx(4, rel=0.1)
    assert abs(differences[1]) < 5e-3


def test_load_on_an_involute_flank_is_along_the_base_circle_tangent():
    # The load's line through the contact point must touch the base circle: its distance
    # from the gear centre is r_b (independent of the load-angle formula alpha_r - psi).
    tooth = rack_generated_tooth(27, M, ALPHA, 0.169, 0.0414, 1.25, 0.2)
    radius = np.linspace(tooth.form_radius * 1.001, tooth.tip_radius * 0.999, 7)
    u, x, fx, fy, _ = load_on_flank(tooth, radius)
    y = u + tooth.cartesian()[1][0]
    # force direction (-fx, -fy) in the tooth frame (across towards the centreline, down)
    distance = np.abs(x * (-fy) - y * (-fx))
    np.testing.assert_allclose(distance, tooth.base_radius, rtol=1e-6)  # 1e-6: interpolated psi


def test_pair_stiffness_is_proportional_to_face_width(drawing):
    # Every energy term and the Hertz and foundation stiffnesses scale with b (plane
    # sections): k_b / b is the same at any width. Tolerance: rounding.
    narrow = pair_curves(drawing, internal=False, face_width=0.02)[1]
    wide = pair_curves(drawing, internal=False, face_width=0.05)[1]
    np.testing.assert_allclose(narrow.stiffness / 0.02, wide.stiffness / 0.05, rtol=1e-12)


def test_hertz_stiffness_of_one_material_is_the_literature_form():
    # pi E b / (4 (1 - nu^2)) (Yang & Lin 1987; Tian 2004) for equal materials.
    assert hertz_stiffness((E, E), (NU, NU), B) == pytest.approx(
        math.pi * E * B / (4 * (1 - NU**2)), rel=1e-15
    )


# -- the contact path -----------------------------------------------------------------------
def test_nominal_contact_ratio_is_the_geometry_modules(drawing):
    q = drawing
    sun = mesh_contact_path(**geometry(q, internal=False))
    ring = mesh_contact_path(**geometry(q, internal=True))
    r = {g: q[f"{g}_tip_diameter"] / 2 for g in ("sun", "planet", "ring")}
    rb = {g: q[f"{g}_teeth"] * q["module"] * math.cos(q["pressure_angle"]) / 2 for g in r}
    expected_sun = external_contact_ratio(
        rb["sun"], r["sun"], rb["planet"], r["planet"], q["sun_teeth"], q["sun_pressure_angle"]
    )
    expected_ring = internal_contact_ratio(
        rb["planet"], r["planet"], rb["ring"], r["ring"], q["ring_teeth"], q["ring_pressure_angle"]
    )
    assert sun.contact_ratio == pytest.approx(expected_sun, abs=1e-9)
    assert ring.contact_ratio == pytest.approx(expected_ring, abs=1e-9)
    # and the pitch point splits the sun-planet path 0.816 / 0.764 (bahk2013-1.toml)
    assert sun.pitch_age == pytest.approx(0.816, abs=5e-4)


@pytest.mark.parametrize("internal", [False, True])
def test_separation_beyond_the_path_is_the_hertzian_gap_of_the_two_flanks(drawing, internal):
    # Limiting case: just beyond an end of the path the corner sits a distance l along its
    # own (extended) involute from where the conjugate contact would be, l = w e p_b / r_b
    # for a corner of roll distance w (the involute's arc length between rolls w and
    # w + e p_b is (2 w e p_b + (e p_b)^2) / (2 r_b)), and two surfaces of curvature
    # radii R_1, R_2 touching there part by l^2 / 2 (1/R_1 +- 1/R_2) (+ external, - for
    # the concave ring). The ratio tends to 1 as e -> 0 with a first-order error in e:
    # tolerance 1 % at e = 1e-3 cycles (the error halves from 2e-3 to 1e-3).
    path = mesh_contact_path(**geometry(drawing, internal))
    e = 1e-3
    d = e * path.base_pitch
    rb1, rb2 = path.driver.base_radius, path.driven.base_radius
    entry, exit_ = path.entry_roll, path.exit_roll
    sign = -1 if internal else 1
    # exit: the driver's tip corner (roll exit_) on the driven flank (radius of curvature
    # |driven roll| at the end contact)
    r_driven_exit = abs(path.driven_roll(exit_))
    gap_exit = (exit_ * d / rb1) ** 2 / 2 * (1 / exit_ + sign / r_driven_exit)
    # entry: the driven tip corner on the driver's flank (radius of curvature `entry`)
    w2 = abs(path.driven_roll(entry))
    gap_entry = (w2 * d / rb2) ** 2 / 2 * (1 / entry + sign / w2)
    got = path.separation(np.array([-e, path.contact_ratio + e]))
    np.testing.assert_allclose(got, [gap_entry, gap_exit], rtol=0.01)
    # zero on the path, growing beyond it
    ages = np.linspace(0, path.contact_ratio, 11)
    assert np.all(path.separation(ages) == 0)
    beyond = path.separation(path.contact_ratio + np.linspace(0, 0.3, 31))
    before = path.separation(-np.linspace(0, 0.3, 31))
    assert np.all(np.diff(beyond) > 0) and np.all(np.diff(before) > 0)


# -- the pair's stiffness along the mesh cycle -----------------------------------------------
def test_loaded_contact_of_system_1_extends_to_fig_2s_087(drawing, sun_curves):
    ref = DATA["fig2_extension"]
    assert drawing["torque"] == ref["torque"] and drawing["n_planets"] == ref["n_planets"]
    loaded, relieved = sun_curves
    path = mesh_contact_path(**geometry(drawing, internal=False))
    assert loaded.end - path.pitch_age == pytest.approx(
        ref["end_from_pitch"], abs=ref["tol_cycles"]
    )
    # with relief the contact stops at the nominal path
    assert (relieved.start, relieved.end) == (0.0, relieved.contact_ratio)
    assert loaded.start < 0 < relieved.contact_ratio < loaded.end


@pytest.mark.parametrize("internal", [False, True])
def test_the_loaded_extension_vanishes_with_the_load_and_grows_with_it(drawing, internal):
    # Limiting case: as W -> 0 the static deflection, and with it the extension, vanishes
    # (the separation grows from 0 at the path's ends), so the contact tends to the
    # nominal path; a larger load reaches further. Tolerance: one age step (1/400 cycle).
    step = 1 / 400
    spans = []
    for load in (1e-3, 1e3, 1e4, 3e4):
        loaded = pair_curves(drawing, internal, load=load)[0]
        spans.append((loaded.start, loaded.end - loaded.contact_ratio))
    assert spans[0][0] == pytest.approx(0, abs=step) and spans[0][1] == pytest.approx(0, abs=step)
    starts, ends = np.array(spans).T
    assert np.all(np.diff(starts) < 0) and np.all(np.diff(ends) > 0)


@pytest.mark.parametrize("internal", [False, True])
def test_the_pairs_carry_the_mesh_load_at_every_position(
    drawing, sun_curves, ring_curves, internal
):
    # Invariant: at every mesh position the loaded pairs carry W. With delta solved here
    # independently (brentq on sum_b k_b max(delta - g_b, 0) = W over the pairs' own
    # stiffness and separation), sum_b k_b,eff delta = sum_b k_b (delta - g_b) = W.
    # Tolerance 1e-9 of W (brentq's xtol 1e-15 m on delta ~ 1e-5 m).
    from scipy.optimize import brentq

    from survey.gears.tooth_stiffness import pair_stiffness_on_path

    q = drawing
    loaded, relieved = ring_curves if internal else sun_curves
    path = mesh_contact_path(**geometry(q, internal))
    bores = (
        (S1["planet_bore_radius"], None)
        if internal
        else (S1["sun_bore_radius"], S1["planet_bore_radius"])
    )
    materials = ((S1["youngs_modulus"], S1["poisson_ratio"]),) * 2
    load = mesh_load(q)
    for t in loaded.ages[(loaded.ages >= 0) & (loaded.ages < 1)][::31]:
        ages = t + np.arange(-2, 4)  # on the curve's nodes: no interpolation
        k = pair_stiffness_on_path(path, ages, materials, S1["face_width"], bores)
        g = path.separation(ages)

        def excess(d, k=k, g=g):
            return np.sum(k * np.clip(d - g, 0, None)) - load

        delta = brentq(excess, 0, 1e-3, xtol=1e-15)
        assert np.sum(loaded(ages)) * delta == pytest.approx(load, rel=1e-9)
    # on the path the loaded pair is the pair itself; beyond it, less
    on_path = loaded.ages[(loaded.ages >= 0) & (loaded.ages <= loaded.contact_ratio)]
    own = pair_stiffness_on_path(path, on_path, materials, S1["face_width"], bores)
    np.testing.assert_allclose(loaded(on_path), own, rtol=1e-12)
    beyond = loaded.ages[(loaded.ages > loaded.contact_ratio) | (loaded.ages < 0)]
    full = pair_stiffness_on_path(path, beyond, materials, S1["face_width"], bores)
    assert np.all(loaded(beyond) < full) and np.all(loaded(beyond) >= 0)
    assert loaded(loaded.start - 1e-9) == 0 and loaded(loaded.end + 1e-9) == 0


def test_harmonics_of_a_constant_pair_are_the_rectangular_wave(drawing):
    # Closed form (survey/gears/stiffness.py): pairs of constant k over [0, cr) give a
    # rectangular wave k_min = k, k_max = 2 k over the double-contact zone [0, cr - 1),
    # centred at (cr - 1) / 2 + entry. Tolerance: rounding.
    k, cr, entry = 4e8, 1.6, 0.185
    pair = PairStiffness(np.array([0.0, cr]), np.array([k, k]), cr, 0.0, cr)
    mesh = MeshStiffness(curve_mean(pair), pair=pair, entry=entry)
    mean, c = mesh.mean, mesh.harmonics(7)
    wave = MeshStiffness(k * cr, k_min=k, k_max=2 * k, width=cr - 1, centre=entry + (cr - 1) / 2)
    assert mean == pytest.approx(k * cr, rel=1e-14)
    np.testing.assert_allclose(c, wave.harmonics(7), rtol=0, atol=1e-9 * k)


def test_exact_harmonics_agree_with_a_sampled_cycle(sun_curves):
    # Second method: the rectangle rule over 2^16 samples of k(t); the sampled sum errs by
    # about (jump) / n for each jump of the relieved curve: tolerance 1e-4 of the mean.
    for pair in sun_curves:
        mesh = MeshStiffness(curve_mean(pair), pair=pair, entry=0.2)
        mean, c = mesh.mean, mesh.harmonics(5)
        t = np.arange(2**16) / 2**16
        k = mesh.evaluate(t)
        sampled = np.fft.fft(k)[1:6] / t.size
        assert k.mean() == pytest.approx(mean, rel=1e-4)
        np.testing.assert_allclose(c, sampled, rtol=0, atol=1e-4 * mean)


def test_single_pair_stiffness_is_iso_6336s_order_of_magnitude(drawing, sun_curves):
    ref = DATA["iso6336_order_of_magnitude"]
    q = drawing
    single = iso6336.single_stiffness(
        q["sun_teeth"],
        q["planet_teeth"],
        q["sun_profile_shift"],
        q["planet_profile_shift"],
        pressure_angle=q["pressure_angle"],
        dedendum_coefficient=S1["dedendum_coefficient"],
    )
    geometric = sun_curves[1].stiffness.max() / S1["face_width"]
    assert 1 / ref["factor"] < geometric / single < ref["factor"]


@pytest.mark.parametrize(("z1", "z2"), [(20, 40), (30, 60)])
def test_standard_gears_single_pair_stiffness_is_iso_6336s_order_of_magnitude(z1, z2):
    # Standard 20 deg gears, ISO 53 profile A tools, no shift: the basis of ISO's q'
    # regression. Bores at half the root radius (r_f / r_int = 2, inside the fit's range).
    # Tolerance: the factor 1.5 of tests/data/tooth_stiffness.toml.
    ref = DATA["iso6336_order_of_magnitude"]
    m, alpha, width = 3e-3, math.radians(20), 0.02
    r1, r2 = z1 * m / 2, z2 * m / 2
    relieved = mesh_pair_stiffness(
        teeth=(z1, z2),
        module=m,
        pressure_angle=alpha,
        profile_shifts=(0.0, 0.0),
        tip_radii=(r1 + m, r2 + m),
        centre_distance=r1 + r2,
        face_width=width,
        youngs_moduli=(E, E),
        poisson_ratios=(NU, NU),
        load=2e4,
        inner_radii=((r1 - 1.25 * m) / 2, (r2 - 1.25 * m) / 2),
    )[1]
    single = iso6336.single_stiffness(z1, z2, pressure_angle=alpha)
    assert 1 / ref["factor"] < relieved.stiffness.max() / width / single < ref["factor"]


@pytest.mark.xfail(
    strict=True,
    reason="geometry model above the paper's FE mean at the ISO-calibrated 33.2 mm face width "
    "(sun-planet 794e6 / 751e6 N/m without / with relief against 698e6; ring-planet 1007e6 / "
    "839e6 against 691e6, the ring's foundation left out); the face width is not published",
)
@pytest.mark.parametrize("mesh", ["sun_planet", "ring_planet"])
def test_system_1_mean_stiffness_matches_table_1(sun_curves, ring_curves, mesh):
    ref = DATA["table1_mean"]
    curves = sun_curves if mesh == "sun_planet" else ring_curves
    means = [curve_mean(pair) for pair in curves]
    for mean in means:
        assert mean == pytest.approx(ref[mesh], abs=ref["tol"])


def test_pair_stiffness_has_converged_in_the_profile_points(drawing, sun_curves, monkeypatch):
    # Numerical convergence: four times the generated points (so a quarter of the
    # trapezoid spacing) change the pair stiffness by less than 1e-4.
    import survey.gears.tooth_profile as tooth_profile

    monkeypatch.setattr(tooth_profile, "_POINTS", 4 * tooth_profile._POINTS)
    finer = pair_curves(drawing, internal=False)[1]
    np.testing.assert_allclose(finer.stiffness, sun_curves[1].stiffness, rtol=1e-4)


# -- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("change", "name"),
    [
        ({"rack_fillet_radius_coefficient": 0.38}, "rack_fillet_radius_coefficient"),
        ({"ring_cutter_teeth": 5}, "ring_cutter_teeth"),
        ({"rack_fillet_radius_coefficient": 0.25}, "ring_cutter_teeth"),
        ({"ring_cutter_teeth": 90}, "ring_cutter_teeth"),
        ({"rack_fillet_radius_coefficient": 0.2}, "planet_tip_diameter"),
        ({"dedendum_coefficient": 2.5}, "dedendum_coefficient"),
        ({"centre_distance": 0.05}, "centre_distance"),
    ],
)
def test_tools_and_gears_that_cannot_exist_are_refused_naming_the_parameter(drawing, change, name):
    arguments = geometry(drawing, internal=True) | change
    with pytest.raises(ToothGeometryError) as error:
        mesh_contact_path(**arguments)
    assert error.value.name == name and f"parameter {name!r}" in str(error.value)


def test_an_undercut_tooth_is_refused_naming_its_teeth():
    # 12 teeth at 20 deg without shift: the rack's tip cuts below the base circle's
    # involute (fewer than 2 / sin^2(20 deg) = 17 teeth undercut, ISO 21771).
    r = 12 * M / 2
    with pytest.raises(ToothGeometryError) as error:
        rack_generated_tooth(12, M, math.radians(20), 0.0, r + M, 1.25, 0.38, gear="sun")
    assert error.value.name == "sun_teeth" and error.value.value == 12


@pytest.mark.parametrize(
    ("change", "name"),
    [
        ({"face_width": -0.01}, "face_width"),
        ({"load": 0.0}, "load"),
        ({"load": 1e7}, "load"),  # 1000 times system 1's: contact far beyond the path
        ({"youngs_moduli": (206e9, -1.0)}, "planet_youngs_modulus"),
        ({"poisson_ratios": (0.6, 0.3)}, "sun_poisson_ratio"),
        ({"inner_radii": (0.0, 0.02)}, "sun_bore_diameter"),
        ({"inner_radii": (0.019, 0.05)}, "planet_bore_diameter"),
    ],
)
def test_bad_material_load_and_bores_are_refused_naming_the_parameter(drawing, change, name):
    arguments = mesh_pair_arguments(
        system_1(drawing),
        "sun",
        face_width=S1["face_width"],
        load=1e4,
        inner_radii=(S1["sun_bore_radius"], S1["planet_bore_radius"]),
    )
    with pytest.raises(ToothGeometryError) as error:
        mesh_pair_stiffness(**(arguments | change))
    assert error.value.name == name
