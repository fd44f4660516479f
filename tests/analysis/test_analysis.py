"""Analysis API on synthetic Datasets with known answers, and the figures' artists."""

import json
import math

import matplotlib
import numpy as np
import pytest
import xarray as xr

from survey.analysis import elasticities, global_sensitivity, optimum, ste_vs_dynamic
from survey.analysis.figures import plot_map, plot_response, plot_ste_vs_dynamic, plot_sweep
from survey.engine.store.format import SAMPLE
from survey.spec.sampling import draw_sample

matplotlib.use("Agg")
UM = 1e-6


def _bowl():
    """f = (a - a*(k))^2 + (s - 0.55)^2 + k with a* = 70 um + 5 um k: known optima."""
    a = np.linspace(0, 140, 141) * UM
    s = np.deg2rad(np.linspace(28, 35, 71))
    k = np.array([0.0, 1.0, 2.0])
    best = (70 + 5 * k) * UM
    f = (
        ((a[:, None, None] - best[None, None, :]) / UM) ** 2
        + (s[None, :, None] - 0.55) ** 2
        + k[None, None, :]
    )
    coords = {
        "sun_tpm_amount": ("sun_tpm_amount", a, {"units": "m", "long_name": "amount"}),
        "sun_tpm_start": ("sun_tpm_start", s, {"units": "rad", "long_name": "start"}),
        "mode": ("mode", k, {"units": "1"}),
    }
    return xr.DataArray(
        f,
        dims=list(coords),
        coords=coords,
        name="sun_rotation_peak",
        attrs={"units": "m", "long_name": "peak"},
    )


def test_optimum_finds_known_minimum_and_keeps_other_axes():
    da = _bowl()
    best = optimum(da, ["sun_tpm_amount", "sun_tpm_start"])
    assert best["value"].dims == ("mode",)
    np.testing.assert_allclose(best["optimal_sun_tpm_amount"], [70e-6, 75e-6, 80e-6])
    nearest = da.sun_tpm_start.values[np.argmin(np.abs(da.sun_tpm_start.values - 0.55))]
    np.testing.assert_allclose(best["optimal_sun_tpm_start"], nearest)
    assert best["optimal_sun_tpm_amount"].attrs["units"] == "m"
    worst = optimum(da, "sun_tpm_amount", kind="max")
    # mode 2: the bowl's bottom is at 80 um, so 0 um is the farthest point
    assert float(worst["optimal_sun_tpm_amount"].isel(sun_tpm_start=0, mode=2)) == 0.0


def test_optimum_ignores_nan_and_reports_all_nan():
    da = _bowl()
    da[70, :, 0] = np.nan  # the true minimum failed: the next best is found
    da[:, :, 2] = np.nan
    best = optimum(da, "sun_tpm_amount").isel(sun_tpm_start=0)
    assert float(best["optimal_sun_tpm_amount"][0]) in (69e-6, 71e-6)
    assert math.isnan(float(best["value"][2]))
    with pytest.raises(ValueError, match="'ring_tpm_amount' is not a dimension"):
        optimum(da, "ring_tpm_amount")


def test_elasticities_of_a_power_law_are_exact():
    x = np.linspace(10, 100, 19) * UM
    y = np.linspace(1, 3, 5)
    da = xr.DataArray(
        2.0 * x[:, None] ** 1.5 * y[None, :] ** -0.5, dims=("a", "b"), coords={"a": x, "b": y}
    )
    result = elasticities(da, {"a": 50 * UM, "b": 2.0})
    assert float(result["elasticity_a"]) == pytest.approx(1.5, rel=1e-12)
    assert float(result["elasticity_b"]) == pytest.approx(-0.5, rel=1e-12)


def _sampled(method, n, seed, bounds, rows, y) -> xr.Dataset:
    """A store-like Dataset of outputs `y` on the sampled design `rows`."""
    settings = {
        "method": method,
        "n": n,
        "seed": seed,
        "bounds": {k: list(v) for k, v in bounds.items()},
    }
    return xr.Dataset(
        {"f": (SAMPLE, y)},
        coords={SAMPLE: np.arange(y.size), **{k: (SAMPLE, v) for k, v in rows.items()}},
        attrs={"sampling": json.dumps(settings)},
    )


def test_sobol_indices_of_ishigami_match_published_values():
    """Ishigami (a = 7, b = 0.1) first and total order indices, analytic values from
    Saltelli et al. (2008, Global Sensitivity Analysis: The Primer): S1 = 0.3139, 0.4424,
    0; ST = 0.5576, 0.4424, 0.2437. Tolerance 0.03: Saltelli estimator at N = 4096."""
    bounds = {name: (-math.pi, math.pi) for name in ("x1", "x2", "x3")}
    rows = draw_sample("sobol", 4096, 1, bounds)
    y = (
        np.sin(rows["x1"])
        + 7 * np.sin(rows["x2"]) ** 2
        + 0.1 * rows["x3"] ** 4 * np.sin(rows["x1"])
    )
    ds = _sampled("sobol", 4096, 1, bounds, rows, y)
    result = global_sensitivity(ds, "f")
    np.testing.assert_allclose(result["S1"], [0.3139, 0.4424, 0.0], atol=0.03)
    np.testing.assert_allclose(result["ST"], [0.5576, 0.4424, 0.2437], atol=0.03)


@pytest.mark.parametrize("method", ["sobol", "morris"])
def test_confidence_intervals_repeat_with_the_seed(method):
    """The bootstrap confidence intervals are a function of the seed, seed 0 included."""
    bounds = {"a": (0.0, 1.0), "b": (0.0, 1.0)}
    rows = draw_sample(method, 64, 0, bounds)
    y = rows["a"] + 0.5 * rows["b"] ** 2
    ds = _sampled(method, 64, 0, bounds, rows, y)
    conf = "S1_conf" if method == "sobol" else "mu_star_conf"
    first, again = global_sensitivity(ds, "f", seed=0), global_sensitivity(ds, "f", seed=0)
    np.testing.assert_array_equal(first[conf].values, again[conf].values)
    assert not np.array_equal(first[conf].values, global_sensitivity(ds, "f", seed=1)[conf])


def test_morris_ranks_inputs_of_a_linear_function():
    bounds = {"a": (0.0, 1.0), "b": (0.0, 1.0), "c": (0.0, 1.0)}
    rows = draw_sample("morris", 40, 3, bounds)
    y = 5 * rows["a"] + 1 * rows["b"] + 0 * rows["c"]
    ds = _sampled("morris", 40, 3, bounds, rows, y)
    mu_star = global_sensitivity(ds, "f")["mu_star"].values
    np.testing.assert_allclose(mu_star, [5.0, 1.0, 0.0], atol=1e-9)  # exact for linear f


def test_ste_vs_dynamic_reports_each_criterion():
    a = np.linspace(0, 100, 101) * UM
    coords = {"sun_tpm_amount": ("sun_tpm_amount", a, {"units": "m"})}
    static = xr.Dataset(
        {
            "ste_rms": ("sun_tpm_amount", (a - 12 * UM) ** 2),
            "sun_static_rms": ("sun_tpm_amount", (a - 22 * UM) ** 2),
        },
        coords,
    )
    dynamic = xr.Dataset({"sun_rotation_peak": ("sun_tpm_amount", np.abs(a - 72 * UM))}, coords)
    table = ste_vs_dynamic(static, dynamic)
    np.testing.assert_allclose(table["optimal_sun_tpm_amount"], [12e-6, 22e-6, 72e-6])
    assert list(table.criterion.values) == ["ste_rms", "sun_static_rms", "sun_rotation_peak"]


def test_plot_response_axes_and_markers():
    fig = plot_response(_bowl().isel(sun_tpm_start=0), "sun_tpm_amount", hue="mode")
    ax = fig.axes[0]
    # short labels in display units: the name in words, never the long_name sentence
    assert ax.get_xlabel() == "sun tpm amount [um]"
    assert ax.get_ylabel() == "sun rotation peak [um]"
    lines, markers = ax.lines[0::2], ax.lines[1::2]
    assert len(lines) == 3 and len(ax.get_legend().get_texts()) == 3
    assert lines[0].get_xdata()[-1] == pytest.approx(140.0)  # displayed in um
    assert markers[1].get_xdata()[0] == pytest.approx(75.0)  # the mode-1 minimum marked


def test_plot_map_marks_the_optimum():
    fig = plot_map(_bowl().isel(mode=0), "sun_tpm_amount", "sun_tpm_start")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "sun tpm amount [um]" and ax.get_ylabel() == "sun tpm start [deg]"
    star = [line for line in ax.lines if line.get_marker() == "*"][0]
    assert star.get_xdata()[0] == pytest.approx(70.0)
    assert star.get_ydata()[0] == pytest.approx(np.rad2deg(0.55), abs=0.1)
    assert len(fig.axes) == 2  # the colour bar


def test_plot_sweep_draws_both_solutions():
    f = np.linspace(2200, 1500, 36)
    coords = {
        "mesh_frequency": ("mesh_frequency", f, {"units": "Hz", "long_name": "mesh frequency"}),
        "sun_tpm_amount": ("sun_tpm_amount", [0.0, 25.4e-6], {"units": "m"}),
    }
    ds = xr.Dataset(
        {
            "sun_rotation_rms": (
                ("sun_tpm_amount", "mesh_frequency"),
                np.ones((2, 36)) * 1e-5,
                {"units": "m"},
            ),
            "perturbation_sun_rotation_rms": (
                ("sun_tpm_amount", "mesh_frequency"),
                np.ones((2, 36)) * 2e-5,
                {"units": "m"},
            ),
        },
        coords,
    )
    ax = plot_sweep(ds, "sun_rotation_rms", hue="sun_tpm_amount").axes[0]
    assert ax.get_xlabel() == "mesh frequency [Hz]"
    dashed = [ln for ln in ax.lines if ln.get_linestyle() == "--" and len(ln.get_xdata())]
    assert len(dashed) == 2 and dashed[0].get_ydata()[0] == pytest.approx(20.0)
    assert "perturbation (Eq. 28)" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_plot_ste_vs_dynamic_twin_axes():
    a = np.linspace(0, 100, 51) * UM
    coords = {"sun_tpm_amount": ("sun_tpm_amount", a, {"units": "m", "long_name": "amount"})}
    static = xr.Dataset(
        {
            "ste_rms": ("sun_tpm_amount", (a + 1e-6) * 0.1, {"units": "m"}),
            "sun_static_rms": ("sun_tpm_amount", (a + 2e-6) * 0.2, {"units": "m"}),
        },
        coords,
    )
    dynamic = xr.DataArray(
        np.abs(a - 70e-6),
        dims="sun_tpm_amount",
        coords=coords,
        name="sun_rotation_peak",
        attrs={"units": "m", "long_name": "peak"},
    )
    fig = plot_ste_vs_dynamic(static, dynamic)
    left, right = fig.axes
    assert left.get_xlabel() == "sun tpm amount [um]"
    assert right.get_ylabel() == "sun rotation peak [um]"
    drawn = [line for line in left.lines if len(line.get_xdata())]  # not the legend's key
    assert len(drawn) == 4 and len(right.lines) == 2


def test_plot_sensitivity_bars():
    from survey.analysis.figures import plot_sensitivity

    indices = xr.Dataset(
        {
            "S1": ("parameter", [0.3, 0.4, 0.0]),
            "S1_conf": ("parameter", [0.01, 0.01, 0.01]),
            "ST": ("parameter", [0.55, 0.44, 0.24]),
            "ST_conf": ("parameter", [0.02, 0.02, 0.02]),
        },
        coords={"parameter": ["x1", "x2", "x3"]},
        attrs={"method": "sobol", "variable": "f"},
    )
    ax = plot_sensitivity(indices).axes[0]
    heights = [p.get_height() for p in ax.patches]
    assert heights == pytest.approx([0.3, 0.4, 0.0, 0.55, 0.44, 0.24])
    assert [t.get_text() for t in ax.get_xticklabels()] == ["x1", "x2", "x3"]
    assert ax.get_ylabel() == "Sobol index" and ax.get_xlabel() == "sampled parameter"
