"""The lumped model's matrices (survey.gears.matrices) against Lin & Parker (1999).

Second method: the sub-matrices of Lin & Parker (1999), J. Vib. Acoust. 121:316-321,
Appendix (sun-planet K_s1, K_s2, K_s3; ring-planet K_r1, K_r2, K_r3; carrier-planet
K_c1, K_c2, K_c3), written out here entry by entry, where the module assembles
k b b^T from connection vectors. Invariants: symmetric positive (semi)definite mass
and stiffness, a skew gyroscopic matrix, and the rigid-body motions of the unsupported
gear, which stretch no spring. Tolerances: round-off of sums of 1e9 N/m terms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from survey.gears import preset
from survey.gears.matrices import dof_labels, lumped_model
from survey.gears.stiffness import mesh_stiffness

SYSTEMS = ("bahk2013-1", "bahk2013-2")
ROUND_OFF = 1e-12  # relative to the largest entry


def mean_stiffnesses(s):
    """(k_sp, k_rp) [N/m]: each mesh's stiffness at its mean (without relief)."""
    return tuple(
        mesh_stiffness(s, mesh, "system", with_tpm=False).mean for mesh in ("sun", "ring")
    )


def lin_parker_stiffness(s, k_s, k_r):
    """K_b + K_m of Lin & Parker (1999), Appendix, on all 9 + 3N coordinates [N/m]."""
    n_planets = s.n_planets
    size = 9 + 3 * n_planets
    k = np.zeros((size, size))
    carrier, ring, sun = slice(0, 3), slice(3, 6), slice(6, 9)
    for block, member in ((carrier, "carrier"), (ring, "ring"), (sun, "sun")):
        bearing = getattr(s, f"{member}_bearing_stiffness")
        k[block, block] += np.diag([bearing, bearing, getattr(s, f"{member}_torsional_stiffness")])
    a_s, a_r, k_p = s.sun_pressure_angle, s.ring_pressure_angle, s.planet_bearing_stiffness
    for n, psi in enumerate(s.planet_angles):
        planet = slice(9 + 3 * n, 12 + 3 * n)
        ps, pr = psi - a_s, psi + a_r
        ss, cs, sa, ca = math.sin(ps), math.cos(ps), math.sin(a_s), math.cos(a_s)
        k_s1 = [[ss**2, -ss * cs, -ss], [-ss * cs, cs**2, cs], [-ss, cs, 1]]
        k_s2 = [[ss * sa, ss * ca, -ss], [-cs * sa, -cs * ca, cs], [-sa, -ca, 1]]
        k_s3 = [[sa**2, sa * ca, -sa], [sa * ca, ca**2, -ca], [-sa, -ca, 1]]
        sr, cr, sb, cb = math.sin(pr), math.cos(pr), math.sin(a_r), math.cos(a_r)
        k_r1 = [[sr**2, -sr * cr, -sr], [-sr * cr, cr**2, cr], [-sr, cr, 1]]
        k_r2 = [[-sr * sb, sr * cb, sr], [cr * sb, -cr * cb, -cr], [sb, -cb, -1]]
        k_r3 = [[sb**2, -sb * cb, -sb], [-sb * cb, cb**2, cb], [-sb, cb, 1]]
        sp, cp = math.sin(psi), math.cos(psi)
        k_c1 = [[1, 0, -sp], [0, 1, cp], [-sp, cp, 1]]
        k_c2 = [[-cp, sp, 0], [-sp, -cp, 0], [0, -1, 0]]
        k_c3 = np.diag([1.0, 1.0, 0.0])
        for rows, cols, sub, stiffness in (
            (sun, sun, k_s1, k_s),
            (sun, planet, k_s2, k_s),
            (planet, planet, k_s3, k_s),
            (ring, ring, k_r1, k_r),
            (ring, planet, k_r2, k_r),
            (planet, planet, k_r3, k_r),
            (carrier, carrier, k_c1, k_p),
            (carrier, planet, k_c2, k_p),
            (planet, planet, k_c3, k_p),
        ):
            k[rows, cols] += stiffness * np.asarray(sub, dtype=float)
            if rows != cols:
                k[cols, rows] += stiffness * np.asarray(sub, dtype=float).T
    return k


@pytest.mark.parametrize("name", SYSTEMS)
def test_stiffness_at_the_mean_mesh_stiffness_is_lin_and_parkers(name):
    s = preset(name)
    model = lumped_model(s)
    k_s, k_r = mean_stiffnesses(s)
    expected = lin_parker_stiffness(s, k_s, k_r)[np.ix_(model.free, model.free)]
    np.testing.assert_allclose(
        model.stiffness(k_s, k_r), expected, rtol=0, atol=ROUND_OFF * np.abs(expected).max()
    )


@pytest.mark.parametrize("name", SYSTEMS)
def test_mass_is_lin_and_parkers_diagonal_and_positive_definite(name):
    # M = diag(m_c, m_c, I_c / r_c^2, m_r, m_r, I_r / r_r^2, m_s, ..., m_p, m_p, I_p / r_p^2);
    # the schema's inertias are already I / r^2 [kg].
    s = preset(name)
    model = lumped_model(s)
    full = [s.carrier_mass] * 2 + [s.carrier_inertia] + [s.ring_mass] * 2 + [s.ring_inertia]
    full += [s.sun_mass] * 2 + [s.sun_inertia]
    full += [s.planet_mass, s.planet_mass, s.planet_inertia] * s.n_planets
    np.testing.assert_array_equal(model.mass, np.diag(np.array(full)[model.free]))
    assert np.all(np.linalg.eigvalsh(model.mass) > 0)


@pytest.mark.parametrize("name", SYSTEMS)
def test_stiffness_is_symmetric_positive_definite_on_the_supported_gear(name):
    s = preset(name)
    model = lumped_model(s)
    k = model.stiffness(*mean_stiffnesses(s))
    np.testing.assert_allclose(k, k.T, rtol=0, atol=ROUND_OFF * np.abs(k).max())
    eigenvalues = np.linalg.eigvalsh(k)
    assert eigenvalues.min() > 1e-6 * eigenvalues.max()  # bearings hold every motion
    # the meshes' part sum_n k_sn b_sn b_sn^T + k_rn b_rn b_rn^T: positive semidefinite of
    # rank 2N, one independent spring per mesh
    meshes = k - model.stiffness(0.0, 0.0)
    mesh_eigenvalues = np.linalg.eigvalsh(meshes)
    assert mesh_eigenvalues.min() >= -ROUND_OFF * mesh_eigenvalues.max()
    assert np.sum(mesh_eigenvalues > 1e-9 * mesh_eigenvalues.max()) == 2 * s.n_planets


@pytest.mark.parametrize("name", SYSTEMS)
def test_gyroscopic_is_skew_and_centripetal_the_translational_masses(name):
    # Cooley & Parker (2012) form of Lin & Parker's speed terms: G skew with entries
    # -/+ 2 m on each member's (x, y) pair, K_Omega = diag(m, m, 0) per member.
    s = preset(name)
    model = lumped_model(s)
    np.testing.assert_array_equal(model.gyroscopic, -model.gyroscopic.T)
    rotations = np.char.endswith(np.array(model.labels), "_u")
    translational = np.where(rotations, 0.0, np.diag(model.mass))
    np.testing.assert_array_equal(model.centripetal, np.diag(translational))
    for i in np.flatnonzero(np.char.endswith(np.array(model.labels), "_x")):
        assert model.gyroscopic[i, i + 1] == -2 * translational[i]  # the member's y follows


def unsupported_stiffness(model, s):
    """The stiffness without the central members' bearings and torsional springs: meshes
    and planet bearings only (Lin & Parker's K_m with the carrier-planet blocks)."""
    k_s, k_r = mean_stiffnesses(s)
    radial, tangential = model.bearing_radial, model.bearing_tangential
    planets = s.planet_bearing_stiffness * (radial.T @ radial + tangential.T @ tangential)
    return model.stiffness(k_s, k_r) - model.bearing_stiffness + planets


def rigid_motion(s, labels, translation=(0.0, 0.0), carrier=0.0, sun=0.0):
    """Coordinates [m] of a motion that stretches no spring of the unsupported gear.

    translation (X, Y) of the whole gear: every member moves by it, a planet's
    (zeta_n, eta_n) = (X cos psi_n + Y sin psi_n, -X sin psi_n + Y cos psi_n). Rotation
    (u_c, u_s): the carrier turns the planet centres, eta_n = u_c; the sun mesh then
    gives u_p = cos(alpha_s) u_c - u_s and the ring mesh u_r = cos(alpha_r) u_c + u_p
    (the two kinematic freedoms of a gear train with sun, ring and carrier free).
    """
    x, y = translation
    u_p = math.cos(s.sun_pressure_angle) * carrier - sun
    values = {"carrier_u": carrier, "sun_u": sun}
    values["ring_u"] = math.cos(s.ring_pressure_angle) * carrier + u_p
    for member in ("carrier", "ring", "sun"):
        values[f"{member}_x"], values[f"{member}_y"] = x, y
    for n, psi in enumerate(s.planet_angles, start=1):
        values[f"planet{n}_zeta"] = x * math.cos(psi) + y * math.sin(psi)
        values[f"planet{n}_eta"] = -x * math.sin(psi) + y * math.cos(psi) + carrier
        values[f"planet{n}_u"] = u_p
    return np.array([values[label] for label in labels])


@pytest.mark.parametrize("name", SYSTEMS)
@pytest.mark.parametrize(
    "motion",
    [
        {"translation": (1.0, 0.0)},
        {"translation": (0.0, 1.0)},
        {"carrier": 1.0},
        {"sun": 1.0},
    ],
)
def test_rigid_motions_of_the_unsupported_gear_stretch_no_spring(name, motion):
    s = preset(name).replace(ring_fixed=False, carrier_rotation_fixed=False)
    model = lumped_model(s)
    assert model.labels == tuple(dof_labels(s.n_planets))  # every coordinate free
    k = unsupported_stiffness(model, s)
    v = rigid_motion(s, model.labels, **motion)
    assert np.linalg.norm(k @ v) <= ROUND_OFF * np.abs(k).max() * np.linalg.norm(v)


@pytest.mark.parametrize("name", SYSTEMS)
def test_the_carrier_free_gear_has_one_rigid_body_mode_the_gear_trains_rotation(name):
    # Ring fixed, carrier rotation free, no torsional spring on sun or carrier (both
    # presets): one zero eigenvalue, the train turning as a whole. Its sun-to-carrier
    # ratio u_s / u_c = cos(alpha_s) + cos(alpha_r) is the ring-fixed speed ratio
    # theta_s / theta_c = 1 + z_r / z_s in the u = r theta coordinates
    # (r_c cos(alpha_s) = r_bs + r_bp, r_c cos(alpha_r) = r_br - r_bp).
    s = preset(name).replace(carrier_rotation_fixed=False)
    assert s.sun_torsional_stiffness == 0 and s.carrier_torsional_stiffness == 0
    model = lumped_model(s)
    eigenvalues, vectors = np.linalg.eigh(model.stiffness(*mean_stiffnesses(s)))
    assert abs(eigenvalues[0]) <= ROUND_OFF * eigenvalues[-1]
    assert eigenvalues[1] > 1e-6 * eigenvalues[-1]
    sun_ratio = math.cos(s.sun_pressure_angle) + math.cos(s.ring_pressure_angle)
    full = rigid_motion(s, dof_labels(s.n_planets), carrier=1.0, sun=sun_ratio)
    assert full[dof_labels(s.n_planets).index("ring_u")] == pytest.approx(0.0, abs=1e-15)
    expected = full[model.free]  # the fixed ring's coordinates dropped
    mode = vectors[:, 0] / vectors[model.index("carrier_u"), 0]
    np.testing.assert_allclose(mode, expected, rtol=0, atol=1e-9)
