"""Natural modes: published frequencies, residuals and the structure of
Lin & Parker (1999) as hypothesis invariants."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from survey.gears import modes, preset
from survey.gears.matrices import lumped_model
from survey.gears.modes import mean_stiffness


def test_system1_rotational_frequencies_match_paper(published):
    ref = published["natural_frequencies"]
    solution = modes(preset(ref["system"]))
    rotational = [
        f
        for f, kind in zip(solution.frequency, solution.types, strict=True)
        if kind == "rotational"
    ]
    assert rotational[:2] == pytest.approx(ref["rotational_hz"], rel=ref["rel_tol"])


def test_modes_are_mass_normalised_eigenvectors():
    solution = modes(preset("bahk2013-2"))
    m, k, v = solution.model.mass, solution.stiffness, solution.vectors
    residual = k @ v - m @ v * solution.omega**2
    assert np.max(np.abs(residual)) <= 1e-9 * np.max(np.abs(k @ v))
    assert np.allclose(v.T @ m @ v, np.eye(v.shape[1]), atol=1e-10)


def _groups(frequencies, rel=1e-7):
    """Runs of (nearly) equal frequencies: [(frequency, multiplicity, columns)]."""
    groups = []
    for i, f in enumerate(frequencies):
        if groups and abs(f - groups[-1][0]) <= rel * f:
            groups[-1][2].append(i)
        else:
            groups.append((f, None, [i]))
    return [(f, len(cols), cols) for f, _, cols in groups]


@st.composite
def systems(draw, equally_spaced=True):
    n = draw(st.integers(3, 6))
    if equally_spaced:
        angles = tuple(2 * math.pi * i / n for i in range(n))
    else:
        angles = tuple(
            sorted(
                draw(
                    st.lists(
                        st.floats(0.0, 2 * math.pi - 0.05), min_size=n, max_size=n, unique=True
                    )
                )
            )
        )
        if min(np.diff(angles), default=1.0) < 0.05:
            angles = tuple(2 * math.pi * i / n + 0.01 * i for i in range(n))
    free = draw(st.booleans())  # free central members held by bearings and springs
    value = st.floats(0.5, 2.0)
    base = preset("bahk2013-1")
    return base.replace(
        n_planets=n,
        planet_angles=angles,
        sun_mass=base.sun_mass * draw(value),
        planet_mass=base.planet_mass * draw(value),
        carrier_mass=base.carrier_mass * draw(value),
        ring_mass=5.0 * draw(value),
        sun_inertia=base.sun_inertia * draw(value),
        planet_inertia=base.planet_inertia * draw(value),
        ring_inertia=8.0 * draw(value),
        carrier_inertia=30.0 * draw(value),
        sun_bearing_stiffness=1e8 * draw(value),
        planet_bearing_stiffness=1e9 * draw(value),
        carrier_bearing_stiffness=1e9 * draw(value),
        ring_bearing_stiffness=1e9 * draw(value),
        sun_planet_stiffness=5e8 * draw(value),
        ring_planet_stiffness=5e8 * draw(value),
        ring_fixed=not free,
        carrier_rotation_fixed=not free,
        ring_torsional_stiffness=1e9 * draw(value) if free else 0.0,
        carrier_torsional_stiffness=1e9 * draw(value) if free else 0.0,
        sun_torsional_stiffness=1e7 * draw(value) if free else 0.0,
    )


@settings(max_examples=40, deadline=None)
@given(systems(equally_spaced=False))
def test_matrices_symmetric_and_stiffness_positive(system):
    lm = lumped_model(system)
    k = mean_stiffness(system, lm, "constant")
    assert np.array_equal(lm.mass, lm.mass.T)
    assert np.allclose(k, k.T, rtol=0, atol=1e-6 * np.abs(k).max())
    assert np.linalg.eigvalsh(k).min() > 0  # constrained or sprung: no rigid-body motion
    assert np.allclose(lm.gyroscopic, -lm.gyroscopic.T)
    # Without the bearings the meshes alone are only semi-definite: a rigid rotation of
    # the whole gear (u equal everywhere, planets still) strains no mesh.
    meshes = k - lm.bearing_stiffness
    assert np.linalg.eigvalsh(meshes).min() >= -1e-9 * np.abs(meshes).max()


@settings(max_examples=40, deadline=None)
@given(systems(equally_spaced=True))
def test_lin_parker_mode_structure(system):
    solution = modes(system)
    n = system.n_planets
    lm = solution.model
    central_xy = [
        i
        for i, lbl in enumerate(lm.labels)
        if lbl.split("_")[0] in ("carrier", "ring", "sun") and not lbl.endswith("_u")
    ]
    central = [
        i for i, lbl in enumerate(lm.labels) if lbl.split("_")[0] in ("carrier", "ring", "sun")
    ]
    scale = np.abs(solution.vectors).max()
    for f, multiplicity, cols in _groups(solution.frequency):
        kinds = {solution.types[c] for c in cols}
        assert len(kinds) == 1, f"{f:.1f} Hz mixes {kinds}"
        kind = kinds.pop()
        v = solution.vectors[:, cols]
        if kind == "rotational":
            assert multiplicity == 1
            assert np.abs(v[central_xy]).max() < 1e-6 * scale
        elif kind == "translational":
            assert multiplicity == 2
        else:
            assert kind == "planet" and n >= 4
            assert multiplicity == n - 3
            assert np.abs(v[central]).max() < 1e-6 * scale
    free_rotations = sum(not lbl.startswith("planet") and lbl.endswith("_u") for lbl in lm.labels)
    assert solution.types.count("rotational") == free_rotations + 3


@settings(max_examples=30, deadline=None)
@given(systems(equally_spaced=False), st.integers(0, 5))
def test_relabelling_planets_keeps_frequencies(system, first):
    k = first % system.n_planets
    angles = np.asarray(system.planet_angles)
    relabelled = tuple(sorted((angles - angles[k]) % (2 * math.pi)))
    other = system.replace(planet_angles=relabelled)
    assert modes(other).frequency == pytest.approx(modes(system).frequency, rel=1e-9)


def test_rigid_body_motion_is_reported():
    free_sun = preset("bahk2013-1").replace(ring_fixed=False, carrier_rotation_fixed=False)
    with pytest.raises(ValueError, match="rigid-body motion"):
        modes(free_sun)
