"""The survey spec contract (docs/spec.md): names, units, errors."""

import math
import re

import numpy as np
import pytest

from survey.engine.methods import METHODS
from survey.errors import SpecError
from survey.gears.schema import PARAMETERS
from survey.gears.units import to_si
from survey.spec.model import parse_spec

# The contract's original parameter names (docs/spec.md): none may be renamed.
SPEC_NAMES = """n_planets planet_angles sun_mass ring_mass carrier_mass planet_mass sun_inertia
ring_inertia carrier_inertia planet_inertia sun_bearing_stiffness ring_bearing_stiffness
carrier_bearing_stiffness planet_bearing_stiffness sun_torsional_stiffness
ring_torsional_stiffness carrier_torsional_stiffness ring_fixed carrier_rotation_fixed
sun_pressure_angle ring_pressure_angle sun_planet_stiffness ring_planet_stiffness
sun_stiffness_max sun_stiffness_min sun_contact_ratio ring_stiffness_max ring_stiffness_min
ring_contact_ratio gamma_sr sun_tpm_amount sun_tpm_start ring_tpm_amount ring_tpm_start torque
damping_ratio mode mesh_frequency cycles record_cycles""".split()

BASE = """
name = "t"
method = "perturbation"
system = "bahk2013-1"
"""


def test_every_spec_name_exists_and_is_documented():
    known = PARAMETERS
    assert set(SPEC_NAMES) <= set(known)
    for name, p in known.items():
        assert p.unit and p.description and p.rule, name


def test_grid_and_units_are_normalised_to_si():
    spec = parse_spec(
        BASE
        + """
[parameters]
sun_tpm_start = "30 deg"
[grid]
sun_tpm_amount = { start = "0 um", stop = "140 um", num = 141 }
mode = [1, 2]
"""
    )
    assert list(spec.grid) == ["sun_tpm_amount", "mode"]
    assert spec.grid["sun_tpm_amount"][-1] == pytest.approx(140e-6)
    assert spec.grid["sun_tpm_amount"][75] == pytest.approx(75e-6)
    assert spec.parameters["sun_tpm_start"] == pytest.approx(math.radians(30))
    assert spec.shape == (141, 2) and spec.size == 282
    assert np.issubdtype(spec.grid["mode"].dtype, np.integer)


def test_hash_ignores_comments_but_not_values():
    a = parse_spec(BASE + "[grid]\nmode = [1, 2]\n")
    b = parse_spec("# a comment\n" + BASE + "[grid]\nmode = [1,   2]  # modes\n")
    c = parse_spec(BASE + "[grid]\nmode = [1]\n")
    assert a.hash == b.hash != c.hash


@pytest.mark.parametrize(
    "value, unit, expected",
    [
        ("75 um", "m", 75e-6),
        ("75µm", "m", 75e-6),
        ("0.1 mm", "m", 1e-4),
        ("30 deg", "rad", math.pi / 6),
        ("1.8 kHz", "Hz", 1800.0),
        ("698e6 N/m", "N/m", 698e6),
        ("1130 N m", "N m", 1130.0),
    ],
)
def test_unit_strings(value, unit, expected):
    assert to_si(value, unit)[0] == pytest.approx(expected)


@pytest.mark.parametrize(
    "extra, match",
    [
        ("[parameters]\nsun_tpm_amont = 1e-5\n", r"'sun_tpm_amont' is unknown"),
        ("[parameters]\nsun_tpm_amount = true\n", r"'sun_tpm_amount' = True has the wrong type"),
        (
            "[parameters]\nsun_tpm_amount = 75\n",
            r"'sun_tpm_amount' = 75 \[m\] is out of range.*1e-3",
        ),
        ("[parameters]\ntorque = 0.0\n", r"'torque' = 0 \[N m\] is out of range.*> 0"),
        (
            "[parameters]\ndamping_ratio = 1.5\n",
            r"'damping_ratio' = 1.5 is out of range.*\(0, 1\)",
        ),
        (
            '[parameters]\nsun_tpm_start = "30 Hz"\n',
            r"'sun_tpm_start'.*a quantity in 'rad' \(e.g. '30 deg'\).*'30 Hz'",
        ),
        (
            "[parameters]\nmesh_frequency = 1800.0\n",
            r"'mesh_frequency' does not apply.*"
            "'perturbation'",
        ),
        ("[grid]\nsun_tpm_amount = { start = 0.0, stop = 1e-4 }\n", r"start, stop, num"),
        ("[grid]\nsun_tpm_amount = []\n", r"non-empty list"),
        ("[grid]\nmode = [1, 1]\n", r"distinct"),
        ("[grid]\nn_planets = [3, 4]\n", r"'n_planets' cannot be a survey axis"),
        ("[grid]\nsun_contact_ratio = [1.5, 3.5]\n", r"'sun_contact_ratio' = 3.5 .*\(1, 3\)"),
        (
            "[parameters]\nsun_stiffness_min = 9e8\n",
            r"'sun_stiffness_min' = 9e\+08 .*<= sun_stiff",
        ),
        ("[parameters]\nplanet_angles = [0.0, 1.0]\n", r"'planet_angles'.*3 angles"),
    ],
)
def test_bad_values_name_key_value_and_expectation(extra, match):
    with pytest.raises(SpecError, match=match):
        parse_spec(BASE + extra)


@pytest.mark.parametrize(
    "text, match",
    [
        ('name = "t"\nmethod = "fem"\nsystem = "bahk2013-1"\n', r"'method' = 'fem' is unknown"),
        (
            'name = "t"\nmethod = "modes"\nsystem = "bahk2099"\n',
            r"key 'system': system 'bahk2099' is unknown",
        ),
        (
            'name = "t"\nmethod = "modes"\nsystem = "bahk2013-1"\nstiffness_model = "sine"\n',
            r"'stiffness_model' = 'sine'",
        ),
        ('method = "modes"\nsystem = "bahk2013-1"\n', r"'name' is missing"),
        ('name = "a/b"\nmethod = "modes"\nsystem = "bahk2013-1"\n', r"'name' = 'a/b'"),
        (
            'name = "t"\nmethod = "modes"\nsystem = "bahk2013-1"\ncolour = 1\n',
            r"'colour' is unknown",
        ),
        ('name = "t"\nmethod = \n', r"not valid TOML"),
    ],
)
def test_bad_top_level(text, match):
    with pytest.raises(SpecError, match=match):
        parse_spec(text)


def test_mode_beyond_rotational_count_is_refused():
    spec = parse_spec(BASE + "[grid]\nmode = [1, 9]\n")
    with pytest.raises(ValueError, match=re.escape("'mode' = 9 is out of range")):
        METHODS[spec.method].check(spec)


@pytest.mark.parametrize(
    "extra, suggestion",
    [
        ("[parameters]\ndampng_ratio = 0.05\n", "'damping_ratio'"),
        ("[grid]\nsun_tpm_amont = [0.0, 1e-5]\n", "'sun_tpm_amount'"),
        ("sytem_file = 1\n", None),
    ],
)
def test_near_miss_names_get_a_suggestion(extra, suggestion):
    with pytest.raises(SpecError) as found:
        parse_spec(BASE + extra)
    message = str(found.value)
    if suggestion is None:
        assert "did you mean" not in message  # nothing close: no guess
    else:
        assert f"(did you mean {suggestion}?)" in message
