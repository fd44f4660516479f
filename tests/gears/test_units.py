"""Unit strings as engineers write them, and values that are the nearest doubles of
their exact decimals (a grid written "15 um" or {start, stop, num} is found by
`sel(sun_tpm_amount=15e-6)`)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from survey.cli import main
from survey.errors import SpecError
from survey.gears import units
from survey.gears.units import to_si
from survey.spec.model import load_spec, parse_spec

QUICKSTART = str(Path(__file__).parents[2] / "pipelines" / "quickstart.toml")
BASE = 'name = "units"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
PINT_TEXT = ("Cannot convert", "registry", "number_meter", "dimensionality", "Traceback")


@pytest.mark.parametrize(
    "value, unit, expected",
    [
        ("500 Nm", "N m", 500.0),
        ("0.5 kNm", "N m", 500.0),
        ("500 N.m", "N m", 500.0),
        ("500 N·m", "N m", 500.0),
        ("0.5 kN m", "N m", 500.0),
        ("0.5 kN*m", "N m", 500.0),
        ("500000 Nmm", "N m", 500.0),
        ("698 N/um", "N/m", 698e6),
        ("698 kN/mm", "N/m", 698e6),
        ("14 N/(mm um)", "N/m^2", 14e9),  # ISO 6336's c' per face width
        ("14 N/mm/um", "N/m^2", 14e9),
        ("14 N/(mm µm)", "N/m^2", 14e9),
        ("75 um", "m", 75e-6),
        ("82.8 mm", "m", 82.8e-3),
        ("3000 rpm", "Hz", 50.0),  # revolutions per second as a frequency
    ],
)
def test_spellings_of_torque_stiffness_length_and_frequency(value, unit, expected):
    """Exact: a decimal value times a decimal prefix is the nearest double of the product."""
    assert to_si(value, unit)[0] == expected


@pytest.mark.parametrize(
    "value", ["3000 rpm", "3000 RPM", "3000 r/min", "3000 rev/min", "3000 1/min", "3000 min^-1"]
)
def test_spellings_of_a_rotational_speed(value):
    """Every spelling is 3000 revolutions per minute, 100 pi rad/s (a plain rate counts
    revolutions, as DIN 1301 writes a speed n in 1/min)."""
    assert to_si(value, "rad/s")[0] == pytest.approx(100 * math.pi, rel=1e-15)


@pytest.mark.parametrize(
    "line, kind, example, found",
    [
        ('torque = "500 kg"', "a torque", "1.13 kN*m", "'kg' is a mass"),
        ('torque = "500 Nx"', "a torque", "1.13 kN*m", "'Nx' is not a unit"),
        ('input_speed = "3000 m"', "a rotational speed", "3000 rpm", "'m' is a length"),
        (
            'sun_planet_stiffness = "14 N/(mm um)"',
            "a stiffness (force per length)",
            "698e6 N/m",
            "'N/(mm um)' is a stiffness per face width",
        ),
        ('sun_tpm_amount = "15 N"', "a length", "75 um", "'N' is a force"),
    ],
)
def test_a_wrong_unit_names_the_parameter_value_and_what_is_expected(line, kind, example, found):
    text = BASE + "[parameters]\n" + line + "\n"
    if line.startswith("input_speed"):
        text = text.replace('"perturbation"', '"timedomain"')
    with pytest.raises(SpecError) as err:
        parse_spec(text)
    message = str(err.value)
    name, value = (part.strip().strip('"') for part in line.split("="))
    assert f"'{name}' = '{value}'" in message
    assert f"expected {kind}" in message and f"e.g. '{example}'" in message
    assert found in message
    assert not any(text in message for text in PINT_TEXT), message


def test_grid_values_are_the_nearest_doubles_of_their_decimals():
    """{start, stop, num} and unit strings: value v um is float(f"{v}e-6") exactly."""
    spec = load_spec(QUICKSTART)
    amounts = spec.grid["sun_tpm_amount"]
    assert amounts.size == 141
    assert all(amounts[v] == float(f"{v}e-6") for v in range(141))
    # the binary steps of np.linspace miss 37 of them: the check above can fail
    assert int((np.linspace(0, 140e-6, 141) != amounts).sum()) == 37
    listed = parse_spec(BASE + '[grid]\nsun_tpm_amount = ["15 um", "0.1 mm", 2.5e-5]\n')
    assert listed.grid["sun_tpm_amount"].tolist() == [15e-6, 1e-4, 2.5e-5]
    numbers = parse_spec(BASE + "[grid]\nsun_tpm_amount = { start = 0.0, stop = 3e-5, num = 4 }\n")
    assert numbers.grid["sun_tpm_amount"].tolist() == [0.0, 1e-5, 2e-5, 3e-5]


def test_sel_finds_15_um_on_the_quickstart_store(tmp_path):
    store = tmp_path / "quickstart.zarr"
    args = ["run", QUICKSTART, "--store", str(store)]
    assert main([*args, "--scheduler", "synchronous", "--no-progress"]) == 0
    ds = xr.open_zarr(store)
    peak = ds.sun_rotation_peak.sel(sun_tpm_amount=15e-6, mode=1)
    assert float(peak) > 0
    assert ds.sun_tpm_amount.values.tolist() == [float(f"{v}e-6") for v in range(141)]


def test_a_store_written_with_binary_grid_steps_is_refused_with_the_way_on(
    tmp_path, monkeypatch, capsys
):
    """A store written before grid values were exact has another spec hash: refused,
    and the message says how to continue (--reuse keeps the points, --overwrite)."""
    import survey.spec.parser as spec_module

    store = tmp_path / "quickstart.zarr"
    args = ["run", QUICKSTART, "--store", str(store), "--no-progress"]
    with monkeypatch.context() as before:  # the earlier rule: np.linspace in binary
        before.setattr(
            spec_module, "exact_grid", lambda a, b, n: np.linspace(float(a), float(b), n)
        )
        assert main([*args, "--scheduler", "synchronous"]) == 0
    capsys.readouterr()
    assert main([*args, "--scheduler", "synchronous"]) == 2
    err = capsys.readouterr().err
    assert "another spec" in err
    assert "--overwrite" in err and f"--reuse {store}" in err


@pytest.mark.parametrize("written, unit", sorted(units._SIZES))
@pytest.mark.parametrize("number", ["15", "-5", "0.5", ".5", "+2", "1e-3", "1.5E3", "2.50", "0"])
def test_table_of_common_units_is_pints_exact_size(written, unit, number, monkeypatch):
    """Every unit the table serves without pint converts to the same decimal (value and
    digits) as pint's registry gives, for numbers in every form a spec writes."""
    value = f"{number} {written}"
    served = units._convert(value, unit)
    monkeypatch.setattr(units, "_SIZES", {})
    by_pint = units._convert(value, unit)
    assert served == by_pint
    assert [str(x) for x in served] == [str(x) for x in by_pint]


def test_reading_the_shipped_systems_and_quickstart_needs_no_pint():
    """The quickstart and both shipped system files are read from the table alone."""
    code = (
        "import sys; from survey.spec.model import load_spec; "
        f"load_spec({QUICKSTART!r}); print('pint' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
