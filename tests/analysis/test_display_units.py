"""What a person reads is in a gear engineer's units: `survey parameters`, figure axes
(the spec's own unit of an axis first) and unit strings in the analysis helpers.

The conversion factors below are closed forms (1 um = 1e-6 m, 1 deg = pi/180 rad,
1 rpm = 2 pi / 60 rad/s), independent of pint, which the package uses."""

import math
import re

import matplotlib
import numpy as np
import pytest
import xarray as xr

from survey.analysis import elasticities
from survey.analysis.figures import (
    plot_map,
    plot_response,
    plot_sensitivity,
    plot_ste_vs_dynamic,
    plot_sweep,
)
from survey.cli import main
from survey.engine.store.read import with_written_units
from survey.errors import InputError
from survey.gears import system_definition

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

UM, DEG, RPM = 1e-6, math.pi / 180, 2 * math.pi / 60


def _listing(capsys, *args) -> dict[str, tuple[str, str]]:
    assert main(["parameters", *args]) == 0
    rows = {}
    for line in capsys.readouterr().out.splitlines()[1:]:
        name, unit, value = re.split(r"\s{2,}", line)[:3]  # columns: two spaces or more
        rows[name] = (unit, value)
    return rows


def test_survey_parameters_lists_values_in_display_units(capsys):
    q = system_definition("bahk2013-1").resolve().quantities
    rows = _listing(capsys, "--system", "bahk2013-1")
    expected = {
        "sun_planet_stiffness": ("N/um", q["sun_planet_stiffness"] / 1e6),
        "sun_pressure_angle": ("deg", q["sun_pressure_angle"] / DEG),
        "sun_base_radius": ("mm", q["sun_base_radius"] / 1e-3),
        "torque": ("N m", q["torque"]),
        "sun_mass": ("kg", q["sun_mass"]),
    }
    for name, (unit, value) in expected.items():
        assert rows[name][0] == unit, name
        assert float(rows[name][1]) == pytest.approx(value, rel=1e-5), name  # 6 digits shown
    defaults = _listing(capsys)
    assert defaults["sun_tpm_amount"][0] == "um" and defaults["input_speed"][0] == "rpm"
    assert float(defaults["pressure_angle"][1]) == pytest.approx(20.0)  # 20 deg, not 0.349


def _power_law():
    x = np.linspace(10, 100, 19) * UM
    y = np.linspace(1, 3, 5)
    return xr.DataArray(
        2.0 * x[:, None] ** 1.5 * y[None, :] ** -0.5,
        dims=("sun_tpm_amount", "damping_ratio"),
        coords={
            "sun_tpm_amount": ("sun_tpm_amount", x, {"units": "m"}),
            "damping_ratio": ("damping_ratio", y, {"units": "1"}),
        },
        name="sun_rotation_peak",
    )


def test_elasticities_accept_unit_strings():
    da = _power_law()
    given = elasticities(da, {"sun_tpm_amount": "50 um", "damping_ratio": 2.0})
    # 50 um is the 9th grid point: the power law's exponent 1.5 there
    assert float(given["elasticity_sun_tpm_amount"]) == pytest.approx(1.5, rel=1e-12)
    assert float(given["elasticity_damping_ratio"]) == pytest.approx(-0.5, rel=1e-12)


def test_elasticities_refuse_a_unit_of_the_wrong_kind_naming_the_key():
    with pytest.raises(InputError, match=r"'sun_tpm_amount' = '50 deg'.*'m'"):
        elasticities(_power_law(), {"sun_tpm_amount": "50 deg", "damping_ratio": 2.0})


def _speed_sweep(written: str) -> xr.Dataset:
    """A time-domain store along input_speed whose spec wrote the speeds `written`."""
    rpm = np.linspace(3000.0, 2400.0, 7)
    coords = {
        "input_speed": ("input_speed", rpm * RPM, {"units": "rad/s"}),
        "mesh_frequency": ("input_speed", rpm / 60 * 20, {"units": "Hz"}),
    }
    y = 1e-5 / (1 + ((rpm - 2700) / 100) ** 2)
    ds = xr.Dataset(
        {
            "sun_rotation_rms": ("input_speed", y, {"units": "m"}),
            "perturbation_sun_rotation_rms": ("input_speed", y * 1.1, {"units": "m"}),
        },
        coords,
    )
    ds.attrs["spec_text"] = f'[grid]\ninput_speed = ["3000 {written}", "2400 {written}"]\n'
    return ds


def test_a_sweep_written_in_rpm_is_plotted_in_rpm():
    ax = plot_sweep(with_written_units(_speed_sweep("rpm")), "sun_rotation_rms").axes[0]
    assert ax.get_xlabel() == "input speed [rpm]"
    assert ax.lines[0].get_xdata()[0] == pytest.approx(3000.0)
    assert ax.get_ylabel() == "sun rotation rms [um]"
    assert ax.get_title()
    plt.close(ax.figure)
    # without a unit written, the schema's display unit of a speed: rpm as well
    ax = plot_sweep(_speed_sweep("rpm"), "sun_rotation_rms").axes[0]
    assert ax.get_xlabel() == "input speed [rpm]"
    plt.close(ax.figure)


def test_minima_on_the_grid_edge_get_one_legend_entry_and_no_loose_text():
    a = np.linspace(0, 100, 11) * UM
    da = xr.DataArray(
        np.array([a + k * UM for k in range(3)]),
        dims=("mode", "sun_tpm_amount"),
        coords={"mode": [1, 2, 3], "sun_tpm_amount": ("sun_tpm_amount", a, {"units": "m"})},
        name="sun_rotation_peak",
        attrs={"units": "m"},
    )
    ax = plot_response(da, "sun_tpm_amount", hue="mode").axes[0]
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts.count("minimum on grid edge (hollow)") == 1
    assert len(ax.texts) == 0  # no annotation that could overlap or leave the axes
    plt.close(ax.figure)


def test_every_figure_function_gives_a_title_and_labelled_axes():
    a = np.linspace(0, 100, 21) * UM
    s = np.linspace(28, 35, 8) * DEG
    coords = {
        "sun_tpm_amount": ("sun_tpm_amount", a, {"units": "m"}),
        "sun_tpm_start": ("sun_tpm_start", s, {"units": "rad"}),
    }
    bowl = xr.DataArray(
        (a[:, None] - 40 * UM) ** 2 + (s[None, :] - 0.55) ** 2 * 1e-9,
        dims=tuple(coords),
        coords=coords,
        name="sun_rotation_peak",
        attrs={"units": "m"},
    )
    line = bowl.isel(sun_tpm_start=0)
    static = xr.Dataset({"ste_rms": line, "sun_static_rms": line * 2})
    indices = xr.Dataset(
        {"mu_star": ("parameter", [2e-6, 1e-6]), "sigma": ("parameter", [1e-6, 0.5e-6])},
        coords={"parameter": ["torque", "damping_ratio"]},
        attrs={"method": "morris", "variable": "sun_rotation_peak", "units": "m"},
    )
    figures = {
        "response": plot_response(line, "sun_tpm_amount"),
        "map": plot_map(bowl, "sun_tpm_amount", "sun_tpm_start"),
        "sweep": plot_sweep(with_written_units(_speed_sweep("1/min")), "sun_rotation_rms"),
        "static and dynamic": plot_ste_vs_dynamic(static, line),
        "sensitivity": plot_sensitivity(indices),
    }
    for what, fig in figures.items():
        ax = fig.axes[0]
        assert ax.get_title().strip(), what
        assert ax.get_xlabel().strip() and ax.get_ylabel().strip(), what
        plt.close(fig)
    assert figures["map"].axes[0].get_ylabel() == "sun tpm start [deg]"
    assert figures["sweep"].axes[0].get_xlabel() == "input speed [1/min]"
    assert figures["sensitivity"].axes[0].get_ylabel() == "Morris index [um]"
    bars = [p.get_height() for p in figures["sensitivity"].axes[0].patches]
    assert bars[:2] == pytest.approx([2.0, 1.0])  # mu* in um


def test_a_label_attr_names_a_derived_quantity_in_its_variables_unit():
    a = np.linspace(0, 100, 11) * UM
    peak = xr.DataArray(
        (a - 40 * UM) ** 2 / UM,
        dims="sun_tpm_amount",
        coords={"sun_tpm_amount": ("sun_tpm_amount", a, {"units": "m"})},
        name="sun_rotation_rms",
        attrs={"units": "m", "label": "peak sun_rotation_rms"},  # e.g. the peak over a sweep
    )
    ax = plot_response(peak, "sun_tpm_amount").axes[0]
    assert ax.get_ylabel() == "peak sun rotation rms [um]"
    assert ax.get_title().startswith("peak sun rotation rms against")
    plt.close(ax.figure)
