"""Gear systems from drawing data: presets as system files, a user's gear, the
`system` survey axis, mesh stiffness sources, the rules a gear must meet, free
members in `modes` and the parameter schema."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from survey.cli import main
from survey.engine.reference import parameters_markdown
from survey.errors import SpecError
from survey.gears import load_system, modes, preset, system_definition
from survey.gears.drawing import MeshData
from survey.gears.geometry import double_contact_centre
from survey.gears.schema import PARAMETERS
from survey.spec.model import parse_spec
from tests.engine_helpers import run_here as run
from tests.engine_helpers import values_equal, write

ROOT = Path(__file__).parents[2]
DATA = Path(__file__).parents[1] / "data"
USER_SYSTEM = ROOT / "pipelines" / "systems" / "example-4planet.toml"
RUN_RECORDS = {"block_seconds", "block_error"}  # timings and messages, not results


# -- the presets, now system files ---------------------------------------------------------
@pytest.mark.parametrize("name", ["bahk2013-1", "bahk2013-2"])
def test_presets_from_system_files_keep_the_values_of_the_hand_written_presets(name):
    before = json.loads((DATA / "presets_before_system_files.json").read_text())["systems"][name]
    system = preset(name)
    for key, value in before.items():
        if key == "natural_frequencies_hz":
            now = modes(system, "fourier").frequency
        elif key.endswith(("_harmonics", "_harmonics_tpm")):
            now = [[c.real, c.imag] for c in getattr(system, key)]
        else:
            now = getattr(system, key)
        # 1e-12 relative: the same gear, only read from another place (the bound)
        np.testing.assert_allclose(
            np.asarray(now, float), np.asarray(value, float), rtol=1e-12, err_msg=key
        )


def test_system_1_rotational_modes_from_its_file_match_the_paper(published):
    ref = published["natural_frequencies"]
    solution = modes(preset("bahk2013-1"), "fourier")
    found = [
        f for f, t in zip(solution.frequency, solution.types, strict=True) if t == "rotational"
    ]
    np.testing.assert_allclose(found[:2], ref["rotational_hz"], rtol=ref["rel_tol"])


def test_presets_ship_as_package_data_and_document_their_inferences():
    text = (ROOT / "survey" / "gears" / "systems" / "bahk2013-1.toml").read_text()
    assert "[documented]" in text and "27 + 2 x 34 = 95" in text
    assert system_definition("bahk2013-1").origin == "preset bahk2013-1"


def test_changing_the_drawing_drops_documented_values_and_stiffness_data():
    """A preset with another face width is another gear: no Table 2, no Fig. 2 timing."""
    definition = system_definition("bahk2013-1")
    same = definition.resolve()
    other = definition.resolve({"face_width": 0.03})
    assert same.system.sun_harmonics and not other.system.sun_harmonics
    # the file's stated Section 5.4 stiffnesses remain (stated values are kept)
    assert other.quantities["sun_stiffness_source"] == "rectangular"
    # the documented 1.58 is gone; the shifts the file infers give it back from geometry
    assert "sun_contact_ratio" not in definition.stated
    assert other.system.sun_contact_ratio == pytest.approx(1.58, abs=1e-3)
    # a value that is not drawing data keeps them
    assert definition.resolve({"torque": 500.0}).system.sun_harmonics == same.system.sun_harmonics


# -- ISO 6336-1 default stiffness -----------------------------------------------------------
def _iso(definition):
    """The system with source = "iso6336" on both meshes."""
    return dataclasses.replace(
        definition, meshes={m: MeshData("iso6336", (), ()) for m in ("sun", "ring")}
    )


def test_iso_stiffness_is_proportional_to_face_width_at_a_fixed_load():
    definition = _iso(load_system(USER_SYSTEM))
    means = []
    for width in (0.02, 0.03, 0.045):
        q = definition.resolve({"face_width": width, "stiffness_load": 2e5}).quantities
        assert q["sun_stiffness_source"] == "iso6336"
        means.append([q["sun_planet_stiffness"] / width, q["ring_planet_stiffness"] / width])
    np.testing.assert_allclose(means, [means[0]] * 3, rtol=1e-12)


def test_face_width_that_gives_system_1_its_mean_mesh_stiffness():
    """System 1's drawing with ISO 6336-1 stiffness: the face width whose mean sun-planet
    stiffness is Table 1's 698e6 N/m. Stated in the README: 33.2 mm; the issue asks for a
    value between 25 and 45 mm (the paper does not give the face width)."""
    preset_file = system_definition("bahk2013-1")
    # without the file's stated Section 5.4 stiffnesses, so that ISO 6336-1 applies
    stated = {k: v for k, v in preset_file.stated.items() if "_stiffness_m" not in k}
    definition = _iso(dataclasses.replace(preset_file, stated=stated))
    per_metre = definition.resolve({"face_width": 1.0, "stiffness_load": 3e5}).quantities
    width = 698e6 / per_metre["sun_planet_stiffness"]
    q = definition.resolve({"face_width": width}).quantities
    assert q["stiffness_load"] > 1e5  # above 100 N/mm: no load correction, linear in width
    assert q["sun_planet_stiffness"] == pytest.approx(698e6, rel=1e-9)
    assert 25e-3 < width < 45e-3
    assert round(width * 1e3, 1) == 33.2


# -- several systems in one store -----------------------------------------------------------
MULTI = """
name = "{name}"
method = "{method}"
{system}
[parameters]
damping_ratio = 0.05
[grid]
{grid}sun_tpm_amount = [0.0, 20e-6, 40e-6, 60e-6]
"""


def _spec(path, name, method, system, grid=""):
    return write(
        path / f"{name}.toml", MULTI.format(name=name, method=method, system=system, grid=grid)
    )


def assert_slice_equals(multi: xr.Dataset, single: xr.Dataset, system: str):
    """The system's slice of the multi-system store equals its own store bit for bit;
    padding beyond the system's own size is NaN."""
    part = multi.sel(system=system)
    for name in single.variables:
        if name in RUN_RECORDS or "block" in single[name].dims:
            continue
        a = part[name]
        trim = {d: slice(0, single.sizes[d]) for d in a.dims if a.sizes[d] != single.sizes[d]}
        assert values_equal(a.isel(trim).values, single[name].values), f"{system}: {name}"
        for dim, kept in trim.items():
            rest = a.isel({dim: slice(kept.stop, None)}).values
            assert rest.dtype.kind != "f" or np.all(np.isnan(rest)), f"{name} padding"


@pytest.mark.parametrize("method", ["perturbation", "modes"])
def test_each_slice_of_a_system_axis_equals_its_single_system_run(tmp_path, method):
    user = str(USER_SYSTEM)
    names = {"bahk2013-1": "bahk2013-1", "bahk2013-2": "bahk2013-2", user: "example-4planet"}
    grid = "system = [" + ", ".join(f'"{s}"' for s in names) + "]\n"
    multi_spec = _spec(tmp_path, "multi", method, "", grid)
    assert run(multi_spec, tmp_path / "multi.zarr") == 0
    with xr.open_zarr(tmp_path / "multi.zarr") as multi:
        assert list(multi.system.values) == list(names.values())
        np.testing.assert_array_equal(multi.n_planets.values, [3, 6, 4])
        assert multi.planet.size == 6 and np.isnan(multi.planet_angles.values[0, 3:]).all()
        for source, label in names.items():
            single_spec = _spec(tmp_path, label, method, f'system = "{source}"')
            assert run(single_spec, tmp_path / f"{label}.zarr") == 0
            with xr.open_zarr(tmp_path / f"{label}.zarr") as single:
                assert single.sun_contact_ratio.ndim == 0  # 0-d in a single-system store
                assert_slice_equals(multi, single, label)


def test_inline_systems_on_a_system_axis_equal_their_own_runs(tmp_path, capsys):
    """`[grid] system` may hold inline tables (with `base`): each slice equals the run of
    that table as the spec's inline [system]."""
    light = '{ name = "light", base = "bahk2013-1", torque = "800 N*m" }'
    grid = f'system = [{light}, "bahk2013-2"]\n'
    assert run(_spec(tmp_path, "inline", "perturbation", "", grid), tmp_path / "i.zarr") == 0
    single = _spec(
        tmp_path, "light", "perturbation", '[system]\nbase = "bahk2013-1"\ntorque = "800 N*m"'
    )
    assert run(single, tmp_path / "light.zarr") == 0
    with xr.open_zarr(tmp_path / "i.zarr") as multi, xr.open_zarr(tmp_path / "light.zarr") as one:
        assert list(multi.system.values) == ["light", "bahk2013-2"]
        assert float(multi.torque.sel(system="light")) == 800.0
        assert_slice_equals(multi, one, "light")
    capsys.readouterr()
    bad = _spec(tmp_path, "bad", "perturbation", "", 'system = ["bahk2013-1", { teeth = 3 }]\n')
    assert run(bad, tmp_path / "bad.zarr") == 2
    assert "[grid] system: inline table 2: parameter 'teeth'" in capsys.readouterr().err
    assert not (tmp_path / "bad.zarr").exists()


def test_mode_missing_in_one_system_is_nan_with_a_point_status(tmp_path):
    """Unequally spaced planets couple rotation and translation in every mode (Lin &
    Parker 1999): that system has no rotational mode, system 1 has four."""
    uneven = (
        USER_SYSTEM.read_text()
        .replace(
            "n_planets = 4",
            'n_planets = 4\nplanet_angles = ["0 deg", "90 deg", "180 deg", "267 deg"]',
        )
        .replace('name = "example-4planet"', 'name = "uneven"')
    )
    write(tmp_path / "uneven.toml", uneven)
    spec = _spec(
        tmp_path,
        "modes",
        "perturbation",
        "",
        'system = ["bahk2013-1", "uneven.toml"]\nmode = [1, 2]\n',
    )
    assert run(spec, tmp_path / "m.zarr") == 1  # points failed, the survey went on
    with xr.open_zarr(tmp_path / "m.zarr") as ds:
        assert (ds.point_status.sel(system="uneven") == 2).all()
        assert (ds.point_status.sel(system="bahk2013-1") == 1).all()
        assert np.isnan(ds.sun_rotation_peak.sel(system="uneven")).all()
        assert np.isfinite(ds.sun_rotation_peak.sel(system="bahk2013-1")).all()
        assert "no rotational mode" in " ".join(ds.block_error.values)


def test_an_edited_system_file_is_another_spec(tmp_path):
    user = write(tmp_path / "mine.toml", USER_SYSTEM.read_text())
    spec = _spec(tmp_path, "edited", "perturbation", 'system = "mine.toml"')
    assert run(spec, tmp_path / "e.zarr") == 0
    write(user, USER_SYSTEM.read_text().replace('torque = "400 N m"', 'torque = "410 N m"'))
    assert run(spec, tmp_path / "e.zarr") == 2  # refused: the store holds the old gear
    write(user, "# a comment\n" + USER_SYSTEM.read_text())
    assert run(spec, tmp_path / "e.zarr") == 0  # comments do not count


# -- mesh stiffness sources -----------------------------------------------------------------
def test_sampled_curve_gives_its_harmonics_and_timing(tmp_path):
    """A curve sampled at 64 points: its harmonics are the ones it was built from (exact
    for a trigonometric polynomial), its mean is the stated mean, and the sun timing
    follows its first harmonic as for the presets."""
    c1, c2 = -70e6 - 12e6j, 9e6 + 4e6j
    t = np.arange(64) / 64
    curve = 700e6 + 2 * (c1 * np.exp(2j * np.pi * t) + c2 * np.exp(4j * np.pi * t)).real
    (tmp_path / "sun.csv").write_text(
        "mesh_position,stiffness\n"
        + "\n".join(f"{a},{float(k)!r}" for a, k in zip(t, curve, strict=True))
    )
    text = USER_SYSTEM.read_text() + (
        '\n[sun_mesh_stiffness]\nsource = "sampled"\nfile = "sun.csv"\n'
    )
    q = load_system(write(tmp_path / "mine.toml", text)).resolve().quantities
    system = load_system(tmp_path / "mine.toml").resolve().system
    np.testing.assert_allclose(system.sun_harmonics[:2], [c1, c2], rtol=1e-12)
    assert abs(system.sun_harmonics[2]) < 1e-3  # N/m, round-off only
    assert q["sun_planet_stiffness"] == pytest.approx(700e6, rel=1e-14)
    centre = double_contact_centre(c1)
    expected = (centre - (q["sun_contact_ratio"] - 1) / 2) % 1.0
    assert q["sun_contact_start"] == pytest.approx(expected, abs=1e-12)
    assert q["sun_stiffness_source"] == "sampled"
    assert q["ring_stiffness_source"] == "geometry"


def test_fourier_model_on_a_system_without_fourier_data_is_bad_input(tmp_path, capsys):
    # ISO 6336-1 gives a rectangular wave, no Fourier table (the geometry source gives one)
    user = write(
        tmp_path / "example-4planet.toml",
        USER_SYSTEM.read_text()
        + '\n[sun_mesh_stiffness]\nsource = "iso6336"\n'
        + '[ring_mesh_stiffness]\nsource = "iso6336"\n',
    )
    spec = _spec(
        tmp_path,
        "nofourier",
        "perturbation",
        f'system = "{user}"\nstiffness_model = "fourier"',
    )
    assert run(spec, tmp_path / "f.zarr") == 2
    err = capsys.readouterr().err
    assert "example-4planet" in err and "Fourier data" in err
    assert not (tmp_path / "f.zarr").exists()


def test_store_says_which_source_and_model_each_mesh_used(tmp_path):
    spec = _spec(
        tmp_path, "sources", "perturbation", "", f'system = ["bahk2013-1", "{USER_SYSTEM}"]\n'
    )
    assert run(spec, tmp_path / "s.zarr") == 0
    with xr.open_zarr(tmp_path / "s.zarr") as ds:
        assert list(ds.sun_stiffness_source.values) == ["fourier", "geometry"]
        assert list(ds.sun_stiffness_model.values) == ["fourier", "geometry"]
        assert ds.sun_planet_stiffness.attrs["units"] == "N/m"


# -- geometry that can exist ----------------------------------------------------------------
BAD_GEARS = {
    "ring does not fit (no shift)": (
        "sun_teeth = 30\nplanet_teeth = 34\nring_teeth = 96\n",
        "fits sun and planets",
    ),
    "ring does not fit (profile shift)": ("ring_profile_shift = 0.3\n", "fits sun and planets"),
    "cannot be assembled (equal spacing)": (
        "sun_teeth = 30\nplanet_teeth = 33\nring_teeth = 96\nn_planets = 4\n",
        "assembled",
    ),
    "cannot be assembled (stated angles)": (
        'planet_angles = ["0 deg", "100 deg", "190 deg", "270 deg"]\n',
        "assembled",
    ),
    "planet tips overlap": ("n_planets = 6\n", "tip circles clear each other"),
    "contact ratio <= 1": ("addendum_coefficient = 0.35\n", "contact ratio > 1"),
    "stated contact ratio <= 1": ("sun_contact_ratio = 0.9\n", "in (1, 3)"),
    "tip inside the base circle": ('sun_tip_diameter = "44 mm"\n', "outside the base circle"),
    "involute interference": ('planet_tip_diameter = "90 mm"\n', "interference"),
    "ring smaller than a planet": ("ring_teeth = 37\n", "internal ring"),
    "sun relief start outside the active profile": (
        'sun_tpm_amount = "20 um"\nsun_tpm_start = "45 deg"\n',
        "active profile",
    ),
    "ring relief start outside the active profile": (
        'ring_tpm_amount = "20 um"\nring_tpm_start = "5 deg"\n',
        "active profile",
    ),
}


@pytest.mark.parametrize("case", list(BAD_GEARS))
def test_gears_that_cannot_exist_are_refused(tmp_path, capsys, case):
    change, rule = BAD_GEARS[case]
    base = USER_SYSTEM.read_text()
    for line in change.splitlines():  # replace stated keys, add the others
        key = line.split("=")[0].strip()
        base = "\n".join(r for r in base.splitlines() if not r.startswith(f"{key} "))
    write(tmp_path / "gear.toml", base + "\n" + change)
    spec = _spec(tmp_path, "bad", "perturbation", 'system = "gear.toml"')
    assert run(spec, tmp_path / "store" / "bad.zarr") == 2
    err = capsys.readouterr().err
    assert rule in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "store").exists()  # nothing written


def test_ring_that_fits_only_with_profile_shift_is_accepted():
    """27 + 2 x 34 != 96: system 1's drawing fits with the profile shifts its file infers,
    and without them it does not."""
    definition = system_definition("bahk2013-1")
    assert definition.resolve().quantities["centre_distance"] == pytest.approx(86.66e-3, abs=1e-5)
    with pytest.raises(ValueError, match="fits sun and planets"):
        definition.resolve(
            {"sun_profile_shift": 0.0, "planet_profile_shift": 0.0, "ring_profile_shift": 0.0}
        )


def test_ranges_are_stated_in_the_users_unit():
    with pytest.raises(SpecError, match=r"= 45 \[deg\].*from 27.3667 deg to 37.9 deg"):
        parse_spec(
            'name = "t"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
            '[parameters]\nsun_tpm_amount = 1e-5\nsun_tpm_start = "45 deg"\n'
        )


# -- free members in modes ------------------------------------------------------------------
@pytest.mark.parametrize(
    "free, zero",
    [
        # Willis: sun, ring and carrier rotations are tied by one kinematic relation, so a
        # planetary gear has two rotational degrees of freedom; each held member removes one.
        ({"ring_fixed": False, "carrier_rotation_fixed": False}, 2),
        ({"ring_fixed": False}, 1),
        ({"carrier_rotation_fixed": False}, 1),
        ({"ring_fixed": False, "ring_torsional_stiffness": 1e8}, 0),
        ({}, 0),
    ],
)
def test_free_members_give_the_right_number_of_zero_frequency_modes(free, zero):
    system = system_definition("bahk2013-1").resolve(free).system
    solution = modes(system, "fourier", rigid=True)
    assert solution.types.count("rigid") == zero
    assert np.all(solution.frequency[:zero] == 0) and np.all(solution.frequency[zero:] > 100)
    if zero:
        with pytest.raises(ValueError, match="rigid-body motion.*free in rotation"):
            modes(system, "fourier")


def test_modes_survey_of_a_free_gear_reports_rigid_modes(tmp_path):
    spec = write(
        tmp_path / "free.toml",
        'name = "free"\nmethod = "modes"\nsystem = "bahk2013-1"\n'
        "[parameters]\nring_fixed = false\ncarrier_rotation_fixed = false\n",
    )
    assert run(spec, tmp_path / "free.zarr") == 0
    with xr.open_zarr(tmp_path / "free.zarr") as ds:
        assert list(ds.mode_type.values[:2]) == ["rigid", "rigid"]
        assert ds.natural_frequency.values[0] == 0.0


# -- one parameter schema -------------------------------------------------------------------
def test_every_parameter_has_unit_description_rule_and_role():
    for name, p in PARAMETERS.items():
        assert p.unit and p.description and p.rule, name
        assert p.role in ("model", "drawing", "derived", "method"), name


def test_survey_parameters_lists_every_parameter(capsys):
    assert main(["parameters"]) == 0
    listed = {line.split()[0] for line in capsys.readouterr().out.splitlines()[1:]}
    assert listed == set(PARAMETERS)
    assert main(["parameters", "--system", str(USER_SYSTEM)]) == 0
    out = capsys.readouterr().out
    assert "iso6336" not in out and "sun_contact_ratio" in out


def test_parameter_reference_page_is_current():
    page = (ROOT / "docs" / "parameters.md").read_text()
    assert page == parameters_markdown(), "run `survey parameters --markdown > docs/parameters.md`"
    for name in PARAMETERS:
        assert f"`{name}`" in page


def test_every_system_file_key_is_a_schema_parameter(tmp_path):
    text = USER_SYSTEM.read_text() + "\nsun_colour = 1\n"
    with pytest.raises(ValueError, match="'sun_colour' is not a gear-system parameter"):
        load_system(write(tmp_path / "x.toml", text))
    with pytest.raises(ValueError, match="'centre_distance'.*derived"):
        load_system(
            write(tmp_path / "y.toml", USER_SYSTEM.read_text() + "centre_distance = 0.06\n")
        )


def test_unit_strings_in_system_files_convert_through_pint():
    q = load_system(USER_SYSTEM).resolve().quantities
    assert q["module"] == pytest.approx(2e-3) and q["face_width"] == pytest.approx(0.03)
    assert q["pressure_angle"] == pytest.approx(math.radians(20))
    assert q["torque"] == pytest.approx(400.0)


def test_a_misspelled_system_file_key_gets_a_suggestion(tmp_path):
    text = USER_SYSTEM.read_text().replace("face_width =", "face_widht =")
    with pytest.raises(ValueError, match=r"'face_widht' .*did you mean 'face_width'\?"):
        load_system(write(tmp_path / "x.toml", text))
