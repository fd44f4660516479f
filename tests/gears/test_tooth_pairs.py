"""The geometry mesh stiffness source in the model: pair stiffness curves in the
stiffness models, the relief excitation, system files and the derived system.

The curve's physics (tooth geometry, potential energy) is tested in
tests/gears/test_tooth_stiffness.py; here every check is against an independent
computation: the rectangular wave's closed forms, a direct quadrature, the ISO 6336
estimate, or an invariant of the derivation.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from survey.gears import iso6336
from survey.gears.stiffness import MeshStiffness, curve_transform, mesh_stiffness
from survey.gears.systemfile import load_system, parse_system
from survey.gears.tooth_pairs import contact_means, curve_mean
from survey.gears.tpm import excitation_harmonics, relief_profile

DATA = Path(__file__).parents[1] / "data"
DRAWING = DATA / "bahk2013-1-drawing.toml"


@dataclass(frozen=True, eq=False)
class Curve:
    """A piecewise-linear pair curve with the PairStiffness interface."""

    ages: np.ndarray
    stiffness: np.ndarray
    contact_ratio: float
    start: float
    end: float

    def __call__(self, age):
        return np.interp(age, self.ages, self.stiffness, left=0.0, right=0.0)


def _constant_pair(k, cr):
    eps = 1e-12
    return Curve(np.array([-eps, 0.0, cr - eps, cr]), np.array([0.0, k, k, 0.0]), cr, 0.0, cr)


def _shaped_pair(cr, extension=0.1):
    """A smooth pair curve with a loaded extension that tapers to zero at both ends."""
    ages = np.linspace(-extension, cr + extension, 801)
    inner = 4e8 * (1 - 0.3 * ((ages - cr / 2) / (cr / 2)) ** 2)
    taper = np.clip(np.minimum(ages + extension, cr + extension - ages) / extension, 0, 1)
    k = np.where((ages >= 0) & (ages <= cr), inner, inner * taper)
    return Curve(ages, k, cr, -extension, cr + extension)


def test_a_constant_pair_curve_is_the_rectangular_wave():
    # k_b = K over [0, cr): the mesh is K in single and 2K in double contact, a
    # rectangular wave whose harmonics, values and pair shares are closed-form.
    k, cr, entry = 3e8, 1.6, 0.23
    curve = MeshStiffness(
        mean=curve_mean(_constant_pair(k, cr)), pair=_constant_pair(k, cr), entry=entry
    )
    rect = MeshStiffness(
        mean=k * 1.6, k_min=k, k_max=2 * k, width=cr - 1, centre=entry + (cr - 1) / 2
    )
    assert curve.mean == pytest.approx(rect.mean, rel=1e-9)
    np.testing.assert_allclose(curve.harmonics(7), rect.harmonics(7), atol=1e-7 * k)
    t = np.linspace(0, 1, 13, endpoint=False) + 0.01
    np.testing.assert_allclose(curve.evaluate(t), rect.evaluate(t), rtol=1e-12)
    np.testing.assert_allclose(
        curve.pairs(t, cr, entry)[1].sum(-1), rect.pairs(t, cr, entry)[1].sum(-1), rtol=1e-12
    )
    lengths = np.array([0.15, 0.3, 0.5, 0.8])
    for a, b in zip(
        excitation_harmonics(curve, cr, entry, lengths, 4),
        excitation_harmonics(rect, cr, entry, lengths, 4),
        strict=True,
    ):
        # 1e-6 K: the trapezoid grid's error on the jumps at the contact ends
        np.testing.assert_allclose(a, b, atol=1e-6 * k)


def test_curve_transform_is_the_quadrature_of_the_curve():
    pair = _shaped_pair(1.7)
    tau = np.linspace(pair.start, pair.end, 200001)
    for order in (0, 1, 3):
        direct = np.trapezoid(pair(tau) * np.exp(-2j * np.pi * order * tau), tau)
        assert curve_transform(pair.ages, pair.stiffness, [order])[0] == pytest.approx(
            direct, rel=1e-8, abs=1e-6 * abs(curve_mean(pair))
        )


@pytest.mark.parametrize("cr", [1.45, 1.7, 2.3])
def test_relief_excitation_of_a_pair_curve_is_its_direct_fourier_series(cr):
    # F(t) = sum_b k_b(age) h_b(age) sampled over a cycle and transformed with the FFT:
    # an independent computation of what excitation_harmonics forms from running integrals.
    pair, entry = _shaped_pair(cr), 0.37
    stiffness = MeshStiffness(mean=curve_mean(pair), pair=pair, entry=entry)
    lengths = np.array([0.2, cr / 2])
    mean, harmonics = excitation_harmonics(stiffness, cr, entry, lengths, 5)
    n = 1 << 16
    t = np.arange(n) / n
    ages, kb = stiffness.pairs(t, cr, entry)
    for i, length in enumerate(lengths):
        force = (kb * relief_profile(ages, cr, length)).sum(axis=-1)
        spectrum = np.fft.fft(force) / n
        assert mean[i] == pytest.approx(spectrum[0].real, rel=1e-4)
        np.testing.assert_allclose(harmonics[i], spectrum[1:6], atol=1e-4 * abs(spectrum[0]))


def test_contact_means_of_a_constant_pair_are_one_and_two_pairs():
    assert contact_means(_constant_pair(3e8, 1.6)) == pytest.approx((3e8, 6e8), rel=1e-3)


def _resolve(extra: str = ""):
    text = DRAWING.read_text() + extra
    import tomllib

    return parse_system(tomllib.loads(text), where="test system").resolve()


def test_a_drawing_without_stiffness_data_gets_the_geometry_source():
    resolved = _resolve()
    s = resolved.system
    assert (s.sun_stiffness_source, s.ring_stiffness_source) == ("geometry", "geometry")
    for mesh in ("sun", "ring"):
        k = mesh_stiffness(s, mesh, "system", with_tpm=False)
        assert k.is_pair_curve
        assert getattr(s, f"{mesh}_planet_stiffness") == pytest.approx(k.mean, rel=1e-12)
        # the fourier model of a geometry mesh is the curve's own harmonic series
        table = mesh_stiffness(s, mesh, "fourier", with_tpm=False)
        np.testing.assert_allclose(table.harmonics(5), k.harmonics(5), rtol=1e-12)
        # the rectangular model uses the single- and double-contact means of the nominal
        # contact (the cut curve: the loaded extension blurs the zones)
        kmin, kmax = contact_means(getattr(s, f"{mesh}_pair_stiffness_tpm"))
        assert (getattr(s, f"{mesh}_stiffness_min"), getattr(s, f"{mesh}_stiffness_max")) == (
            pytest.approx(kmin),
            pytest.approx(kmax),
        )
        relieved = mesh_stiffness(s, mesh, "system", with_tpm=True).pair
        assert (relieved.start, relieved.end) == (0.0, pytest.approx(relieved.contact_ratio))


def test_source_iso6336_keeps_the_iso_estimate():
    extra = (
        '\n[sun_mesh_stiffness]\nsource = "iso6336"\n[ring_mesh_stiffness]\nsource = "iso6336"\n'
    )
    resolved = _resolve(extra)
    s, q = resolved.system, resolved.quantities
    assert s.sun_stiffness_source == "iso6336" and s.sun_pair_stiffness is None
    single = iso6336.single_stiffness(
        27,
        34,
        q["sun_profile_shift"],
        q["planet_profile_shift"],
        pressure_angle=q["pressure_angle"],
        dedendum_coefficient=q["dedendum_coefficient"],
        load_per_face_width=q["stiffness_load"],
    )
    kmin, kmax = iso6336.rectangular_stiffness(single, s.sun_contact_ratio, 0.0332)
    assert (s.sun_stiffness_min, s.sun_stiffness_max) == (kmin, kmax)


def test_a_stated_mean_scales_the_curve_and_a_stated_contact_ratio_stretches_it():
    plain = _resolve().system
    scaled = _resolve('sun_planet_stiffness = "800e6 N/m"\n').system
    assert mesh_stiffness(scaled, "sun", "system", False).mean == pytest.approx(800e6, rel=1e-9)
    np.testing.assert_allclose(
        scaled.sun_pair_stiffness.stiffness,
        plain.sun_pair_stiffness.stiffness * 800e6 / plain.sun_planet_stiffness,
        rtol=1e-12,
    )
    stretched = _resolve("sun_contact_ratio = 1.7\n").system.sun_pair_stiffness
    assert stretched.contact_ratio == 1.7
    assert stretched.end / stretched.contact_ratio == pytest.approx(
        plain.sun_pair_stiffness.end / plain.sun_pair_stiffness.contact_ratio
    )


def test_the_estimate_choice_survives_a_new_drawing():
    text = DRAWING.read_text() + '\n[sun_mesh_stiffness]\nsource = "iso6336"\n'
    import tomllib

    definition = parse_system(tomllib.loads(text), where="test system")
    wider = definition.resolve({"face_width": 0.04}).system
    assert (wider.sun_stiffness_source, wider.ring_stiffness_source) == ("iso6336", "geometry")


def test_the_curve_follows_the_torque():
    definition = load_system(DRAWING)
    light = definition.resolve({"torque": 300.0}).system.sun_pair_stiffness
    heavy = definition.resolve({"torque": 3000.0}).system.sun_pair_stiffness
    # more load, more deflection: the loaded contact reaches further past the path's end
    assert heavy.end > light.end > light.contact_ratio
    assert definition.resolve({"torque": 300.0}).system.sun_pair_stiffness is light  # cached


def test_geometry_without_face_width_names_the_key():
    with pytest.raises(ValueError, match="face_width"):
        _resolve_without_face()


def _resolve_without_face():
    import tomllib

    raw = tomllib.loads(DRAWING.read_text())
    raw.pop("face_width")
    raw["sun_mesh_stiffness"] = {"source": "geometry"}
    return parse_system(raw, where="test system").resolve()


@pytest.fixture(scope="module")
def drawing_system():
    return load_system(DRAWING).resolve().system


@pytest.mark.slow
@pytest.mark.parametrize("amount, frequency", [(0.0, 1900.0), (40e-6, 1900.0)])
def test_time_domain_kernel_on_pair_curves_matches_solve_ivp(drawing_system, amount, frequency):
    """Two solvers on the geometry meshes (the loaded extension without relief, the cut
    curve with it): RMS of sun rotation within 1 %, the accuracy asked of the kernel
    (tests/gears/test_timedomain.py)."""
    from survey.gears.reference import reference_trajectory
    from survey.gears.timedomain import TimeDomainModel

    td = TimeDomainModel(drawing_system.replace(sun_tpm_amount=amount), "system")
    x0, v0 = td.static_state(), np.zeros(len(td.labels))
    cycles, skip = 10, 4
    _, _, path = td.integrate(frequency, cycles, x0.copy(), v0.copy(), trajectory=True)
    reference, _ = reference_trajectory(td, frequency, cycles, x0, v0, td.steps)
    i = td.labels.index("sun_u")
    assert path[skip * td.steps :, i].std() == pytest.approx(
        reference[skip * td.steps :, i].std(), rel=0.01
    )


@pytest.mark.parametrize("amount", [0.0, 40e-6])
def test_kernel_tables_on_pair_curves_are_the_pair_functions(drawing_system, amount):
    # The kernel's tables (each slot's k_b, h_b at the step phases) against the solve_ivp
    # reference's pair forces, evaluated from the curves at the exact time.
    from survey.gears.contact import mesh_forces
    from survey.gears.reference import _pair_functions
    from survey.gears.timedomain import TimeDomainModel

    td = TimeDomainModel(drawing_system.replace(sun_tpm_amount=amount), "system")
    exact = _pair_functions(td)
    rng = np.random.default_rng(3)
    phases = td.tables.phases
    x = rng.normal(scale=4e-6, size=(phases.size, len(td.labels)))
    kernel = mesh_forces(td.tables, x)
    for i in range(0, phases.size, 3):
        deflection = td.tables.mesh_vectors @ x[i]
        np.testing.assert_allclose(kernel[i], exact(phases[i], deflection), rtol=1e-9, atol=1e-6)


def test_static_pair_deflection_on_the_loaded_curve_solves_the_load(drawing_system):
    # Without relief each pair carries k_b delta: the static STE of the decoupled pair is
    # W / sum_b k_b(t), the pair curve's own mesh stiffness.
    from survey.gears.static import loaded_ste, pair_load

    phases, ste = loaded_ste(drawing_system, "system", 360)
    k = mesh_stiffness(drawing_system, "sun", "system", with_tpm=False)
    np.testing.assert_allclose(ste, pair_load(drawing_system) / k.evaluate(phases), rtol=1e-9)


def _ste_peak_to_peak(system, model, amounts):
    from survey.gears.static import loaded_ste

    out = []
    for amount in amounts:
        _, ste = loaded_ste(system.replace(sun_tpm_amount=amount), model, 360)
        out.append(ste.max() - ste.min())
    return out


@pytest.mark.parametrize(
    "source",
    [
        "geometry",
        pytest.param(
            "table2",
            marks=pytest.mark.xfail(
                strict=True,
                reason="Table 2's five harmonics: TPM A raises the STE peak-to-peak (7.5 -> "
                "12.5 um); the truncated 'with TPM' series rings at the pair transitions "
                "(README, Where the model departs from the paper)",
            ),
        ),
    ],
)
def test_fig8_tpm_a_lowers_and_tpm_b_raises_the_ste_peak_to_peak(
    published, drawing_system, source
):
    from survey.gears import preset

    cases = published["tpm_cases"]
    system = drawing_system if source == "geometry" else preset(published["fig8"]["system"])
    model = "system" if source == "geometry" else "fourier"
    none, a, b = _ste_peak_to_peak(
        system, model, [0.0, cases["a_um"] * 1e-6, cases["b_um"] * 1e-6]
    )
    assert a < none < b
