"""TPM model 2 (Section 2.2): mesh stiffness on the left-hand side, relief as the
loaded STE difference of the decoupled pairs with and without relief.

Properties that must hold whatever the numbers: without relief the excitation is
zero and k(t) max(delta, 0) = sum_b k_b max(delta, 0), so both models integrate the
same equations (equal up to rounding; the pairs share the mesh stiffness equally,
so the sums agree exactly here); both STEs are taken on the left-hand side's
stiffness, so the decoupled pair of model 2 under the mean mesh load deflects the
relieved STE and carries W (Eqs. 9-10).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from survey.engine.methods import METHODS
from survey.errors import SpecError
from survey.gears import preset
from survey.gears.contact import contact_tables
from survey.gears.matrices import lumped_model
from survey.gears.static import pair_load, pair_ste
from survey.gears.timedomain import TimeDomainModel, sweep_outputs
from survey.gears.tpm_model2 import relief_excitation_tables_at
from survey.spec.model import parse_spec

FREQUENCIES = np.linspace(2000.0, 1700.0, 4)
UM = 1e-6


def test_without_relief_both_models_are_the_same_equations():
    system = preset("bahk2013-1").replace(damping_ratio=0.05)
    out = [
        sweep_outputs(
            TimeDomainModel(system, "fourier", 64, tpm_model=m).sweep(FREQUENCIES, 30, 8)
        )
        for m in (1, 2)
    ]
    for name in ("sun_rotation_rms", "sun_mesh_force_peak", "ring_dte_peak_to_peak"):
        assert np.allclose(out[0][name], out[1][name], rtol=1e-12, atol=0), name


def test_excitation_is_the_ste_difference_on_the_left_hand_side_stiffness():
    system = preset("bahk2013-1").replace(sun_tpm_amount=25.4e-6)
    model = lumped_model(system)
    tables = relief_excitation_tables_at(system, model, "fourier", np.arange(128) / 128)
    load = pair_load(system)
    relieved_tables = contact_tables(system, model, "fourier", 128)
    relieved = pair_ste(relieved_tables, load)
    # Eq. (8) on the same ("with TPM") pair stiffness, relief removed
    plain = pair_ste(replace(relieved_tables, relief=np.zeros_like(relieved_tables.relief)), load)
    n = system.n_planets
    assert np.allclose(tables.relief[:, :, 0], relieved - plain, rtol=0, atol=1e-18)
    assert np.all(tables.relief[n:, :, 0] == 0.0)  # no ring relief: no ring excitation
    assert np.max(tables.relief[:n]) > 1e-6  # the sun relief excites the sun meshes


# Eqs. (9)-(10): under the nominal mesh force W the decoupled pair of model 2,
# k(t) max(delta - e(t), 0) = W, deflects exactly the relieved STE. Tolerance 1e-9
# relative: both sides are closed-form active-set solves, exact to rounding (~1e-15).
@pytest.mark.parametrize(
    "name, amounts",
    [
        ("bahk2013-1", {"sun_tpm_amount": 25.4e-6}),  # TPM A
        ("bahk2013-1", {"sun_tpm_amount": 50.8e-6, "ring_tpm_amount": 10e-6}),
        ("bahk2013-2", {"sun_tpm_amount": 27.94e-6}),  # TPM C
    ],
)
def test_decoupled_pair_deflects_the_relieved_ste(name, amounts):
    system = preset(name).replace(**amounts)
    model = lumped_model(system)
    load = pair_load(system)
    relieved_ste = pair_ste(contact_tables(system, model, "fourier", 180), load)
    tables = relief_excitation_tables_at(system, model, "fourier", np.arange(180) / 180)
    k, e = tables.stiffness[:, :, 0], tables.relief[:, :, 0]
    deflection = pair_ste(tables, load)  # k max(delta - e, 0) = W solved for delta
    np.testing.assert_allclose(deflection, relieved_ste, rtol=1e-9, atol=0)
    # and the mesh force at the relieved STE is the nominal one, W (Eq. 9)
    force = k * np.maximum(relieved_ste - e, 0.0)
    np.testing.assert_allclose(force, load, rtol=1e-9, atol=0)


@pytest.fixture(scope="module")
def fig4_model2(published):
    """Fig. 4's decreasing sweeps (10 Hz steps) under model 2: none, TPM A, TPM B."""
    system = preset("bahk2013-1").replace(damping_ratio=published["fig4"]["damping_ratio"])
    cases = published["tpm_cases"]
    frequencies = np.arange(2200.0, 1499.0, -10.0)
    out = {}
    for label, amount in (("none", 0.0), ("A", cases["a_um"] * UM), ("B", cases["b_um"] * UM)):
        td = TimeDomainModel(system.replace(sun_tpm_amount=amount), tpm_model=2)
        out[label] = sweep_outputs(td.sweep(frequencies, 100, 20))
    return frequencies, out


def test_fig4_model2_peak_reductions(fig4_model2, published):
    # the paper's FE reductions with the data file's tolerance (Section 3: both models
    # "match the FE solution reasonably well")
    _, out = fig4_model2
    ref = published["fig4"]
    peak = {k: v["sun_rotation_rms"].max() for k, v in out.items()}
    for case in ("a", "b"):
        assert 1 - peak[case.upper()] / peak["none"] == pytest.approx(
            ref[f"reduction_{case}"], abs=ref["reduction_tol"]
        ), case


@pytest.mark.xfail(
    strict=True,
    reason="model 2 separates the sun meshes briefly with TPM B (up to 2.3 % of the time "
    "at 1560-1610 Hz, below the resonance), where the paper's FE and model 1 show no "
    "contact loss",
)
def test_fig4_model2_tpm_b_removes_contact_loss(fig4_model2):
    f, out = fig4_model2
    near = (f > 1550) & (f < 2100)
    spans = {k: np.count_nonzero(v["contact_loss"][near] > 0) for k, v in out.items()}
    assert spans["none"] > spans["A"] > spans["B"] == 0


def test_tpm_model_may_be_a_grid_axis():
    spec = parse_spec(
        'name = "t"\nmethod = "timedomain"\nsystem = "bahk2013-1"\n[parameters]\n'
        'cycles = 6\nrecord_cycles = 2\nsteps_per_cycle = 32\nsun_tpm_amount = "25.4 um"\n'
        "[grid]\ntpm_model = [1, 2]\nmesh_frequency = [1900.0, 1800.0]\n"
    )
    method = METHODS["timedomain"]
    method.check(spec)
    result = method.compute(spec, dict(spec.grid))
    rms = result.outputs["sun_rotation_rms"]
    assert rms.shape == (2, 2) and np.all(np.isfinite(rms))
    assert not np.array_equal(rms[0], rms[1])  # with relief the models differ


@pytest.mark.parametrize("value", ["3", "0", '"two"'])
def test_bad_tpm_model_is_refused(value):
    with pytest.raises(SpecError, match="tpm_model"):
        parse_spec(
            'name = "t"\nmethod = "timedomain"\nsystem = "bahk2013-1"\n'
            f"[parameters]\ntpm_model = {value}\nmesh_frequency = 1000.0\n"
        )
