"""Static analyses: loaded STE and the full-system static deflection."""

import numpy as np
import pytest

from survey.gears import PerturbationSolution, preset
from survey.gears.contact import contact_tables
from survey.gears.matrices import lumped_model
from survey.gears.static import STATIC_SAMPLES, full_static_deflection, loaded_ste, static_summary
from survey.gears.stiffness import mesh_stiffness

UM = 1e-6


def test_unmodified_ste_follows_mesh_stiffness():
    s = preset("bahk2013-1")
    phases, ste = loaded_ste(s, "fourier")
    k = mesh_stiffness(s, "sun", "fourier", with_tpm=False).evaluate(phases)
    load = s.torque / (s.n_planets * s.sun_base_radius)
    assert ste * k == pytest.approx(np.full_like(ste, load), rel=1e-12)


def test_some_relief_lowers_ste_rms():
    s = preset("bahk2013-1")
    unmodified = static_summary(s, "fourier")["sun_ste_rms"]
    amounts = np.arange(2, 42, 4) * UM
    relieved = [
        static_summary(s.replace(sun_tpm_amount=a), "fourier")["sun_ste_rms"] for a in amounts
    ]
    assert min(relieved) < 0.5 * unmodified


@pytest.mark.parametrize("amount", [0.0, 25.4 * UM, 80 * UM])
def test_full_static_equilibrium_and_complementarity(amount):
    s = preset("bahk2013-2").replace(sun_tpm_amount=amount, ring_tpm_amount=amount / 2)
    phases, x, labels = full_static_deflection(s, "fourier")
    model = lumped_model(s)
    tables = contact_tables(s, model, "fourier", STATIC_SAMPLES)
    force = np.zeros(len(labels))
    force[labels.index("sun_u")] = s.torque / s.sun_base_radius
    b = tables.mesh_vectors
    for p in range(0, len(phases), 17):
        stretch = (b @ x[p])[:, None] - tables.relief[:, p, :]
        pair = tables.stiffness[:, p, :] * np.maximum(stretch, 0.0)
        residual = model.bearing_stiffness @ x[p] + b.T @ pair.sum(axis=1) - force
        assert np.abs(residual).max() < 1e-8 * np.abs(force).max()


def test_constant_stiffness_without_relief_has_no_static_fluctuation():
    summary = static_summary(preset("bahk2013-1"), "constant")
    assert summary["sun_rotation_rms"] < 1e-15 and summary["sun_ste_rms"] < 1e-15


def test_ste_and_dynamic_optima_differ():
    """Abstract / Section 5.2: static transmission error and dynamic response are
    minimised by different amounts of modification."""
    s = preset("bahk2013-1")
    amounts = np.arange(2, 142, 2) * UM
    ste = [static_summary(s.replace(sun_tpm_amount=a), "fourier")["sun_ste_rms"] for a in amounts]
    dynamic = PerturbationSolution(s, "fourier", 1).peaks(sun_tpm_amount=amounts)
    ste_best = amounts[np.argmin(ste)]
    dynamic_best = amounts[np.argmin(dynamic["sun_rotation_peak"])]
    assert dynamic_best - ste_best > 30 * UM
