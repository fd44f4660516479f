"""Reports that fit the method: a time-domain store gives each case's peak over the
sweep (never an optimum per speed point, never of a bookkeeping or zero output), a
modes store its natural frequencies and mode types; the unmodified row shows no
reduction, a dynamic factor's reduction is of K_v - 1; design titles fit."""

import csv

import matplotlib.pyplot as plt
import numpy as np
import pytest
import xarray as xr

from survey.analysis.report import output_variables, report
from survey.cli import main
from survey.workflows.design_report import check_table

# System 1 through its first rotational mode (1815 Hz): without relief the teeth
# separate near the resonance (Fig. 4), with TPM B (50.8 um) they do not.
TIMEDOMAIN = """
name = "td_small"
method = "timedomain"
system = "bahk2013-1"
stiffness_model = "fourier"
[parameters]
damping_ratio = 0.05
cycles = 40
record_cycles = 10
[grid]
sun_tpm_amount = ["0 um", "50.8 um"]
mesh_frequency = { start = "1900 Hz", stop = "1700 Hz", num = 5 }
"""


def _run(tmp_path, text, name):
    spec = tmp_path / f"{name}.toml"
    spec.write_text(text)
    store = tmp_path / f"{name}.zarr"
    args = ["run", str(spec), "--store", str(store), "--scheduler", "synchronous"]
    assert main([*args, "--no-progress"]) == 0
    return store


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


@pytest.fixture(scope="module")
def timedomain_report(tmp_path_factory):
    tmp_path = tmp_path_factory.mktemp("td")
    store = _run(tmp_path, TIMEDOMAIN, "td_small")
    return xr.open_zarr(store).compute(), report(store)


def test_timedomain_report_gives_each_case_its_peak_over_the_sweep(timedomain_report):
    ds, out = timedomain_report
    summary = (out / "summary.md").read_text()
    assert not list(out.glob("optima_*"))  # no optimum per speed point
    header, *rows = _rows(out / "peaks_sun_rotation_rms.csv")
    assert len(rows) == ds.sizes["sun_tpm_amount"]  # one row per case
    rms = ds.sun_rotation_rms
    for row, amount in zip(rows, ds.sun_tpm_amount.values, strict=True):
        line = rms.sel(sun_tpm_amount=amount)
        peak = float(line.max("mesh_frequency"))  # the peak and where it lies, read directly
        where = float(line.idxmax("mesh_frequency"))
        assert row[header.index("peak sun_rotation_rms")].startswith(f"{peak * 1e6:.4g} um")
        assert row[header.index("at mesh_frequency")] == f"{where:.4g} Hz"
        # the band: first to last swept frequency with contact loss, or none
        lost = ds.mesh_frequency.values[ds.contact_loss.sel(sun_tpm_amount=amount).values > 0]
        band = f"{lost[0]:.6g}-{lost[-1]:.6g} Hz" if lost.size > 1 else "none"
        assert row[header.index("contact loss band")] == band
    # the case that separates (Fig. 4 without relief) and the one that does not (TPM B)
    assert rows[0][header.index("contact loss band")] != "none"
    assert rows[1][header.index("contact loss band")] == "none"
    assert "## Peak of `sun_rotation_rms` over the sweep" in summary


def test_timedomain_report_never_tables_bookkeeping_or_zero_outputs(timedomain_report):
    ds, out = timedomain_report
    tabled = {p.name[len("peaks_") : -len(".csv")] for p in out.glob("peaks_*.csv")}
    zero = {v for v in output_variables(ds) if not np.any(np.nan_to_num(ds[v].values))}
    for name in ("cycles_used", "contact_loss", "pair_contact_loss", *zero):
        assert name not in tabled, name
        assert not (out / f"{name}.png").exists(), name
        assert f"`{name}` over" not in (out / "summary.md").read_text(), name
    # one table per output of interest and a figure of its sweep curves, nothing per point
    assert "sun_rotation_rms" in tabled and (out / "sun_rotation_rms.png").exists()
    assert len(list(out.iterdir())) <= 2 * len(tabled) + 1


def test_baseline_row_has_no_reduction_and_kv_reduction_is_of_the_increment(timedomain_report):
    ds, out = timedomain_report
    header, *rows = _rows(out / "peaks_sun_dynamic_factor.csv")
    column = header.index("reduction of K_v - 1")
    assert rows[0][column] == "-"  # the unmodified case itself, not "0.0 %"
    kv = ds.sun_dynamic_factor.max("mesh_frequency").values
    expected = 100 * (1 - (kv[1] - 1) / (kv[0] - 1))
    assert rows[1][column] == f"{expected:.1f} %"
    assert f"{100 * (1 - kv[1] / kv[0]):.1f} %" != rows[1][column]  # not of K_v itself
    header, *rows = _rows(out / "peaks_sun_rotation_rms.csv")
    rms = ds.sun_rotation_rms.max("mesh_frequency").values
    assert rows[0][header.index("reduction")] == "-"
    assert rows[1][header.index("reduction")] == f"{100 * (1 - rms[1] / rms[0]):.1f} %"


def test_modes_report_lists_natural_frequencies_and_mode_types(tmp_path, published):
    spec = 'name = "m"\nmethod = "modes"\nsystem = "bahk2013-1"\n[grid]\ntorque = [800, 1400]\n'
    store = _run(tmp_path, spec, "m")
    out = report(store)
    summary = (out / "summary.md").read_text()
    ds = xr.open_zarr(store).compute()
    assert "## Natural frequencies and mode types" in summary
    header, *rows = _rows(out / "modes.csv")
    assert header == ["point", "mode", "natural frequency [Hz]", "mode type"]
    assert len(rows) == ds.natural_frequency.size  # every mode of every grid point
    first = ds.isel(torque=0)
    for f, t in zip(first.natural_frequency.values, first.mode_type.values, strict=True):
        assert f"| {f:.6g} Hz {t} |" in summary
    # the first rotational mode of system 1 at its published frequency (Section 3)
    rotational = [float(r[2]) for r in rows if r[3] == "rotational"]
    ref = published["natural_frequencies"]
    np.testing.assert_allclose(rotational[0], ref["rotational_hz"][0], rtol=ref["rel_tol"])


def test_design_check_table_shows_no_reduction_for_the_unmodified_design():
    cases = ["recommended", "unmodified"]
    curve = np.array([[[1.0, 3.0, 2.0]], [[2.0, 4.0, 3.0]]]) * 1e-6
    check = xr.Dataset(
        {
            "timedomain_peak": (("case", "mode"), [[3e-6], [4e-6]]),
            "perturbation_peak": (("case", "mode"), [[3.1e-6], [4.2e-6]]),
            "sun_rotation_order_amplitude": (("case", "mode", "point"), curve),
            "agreement": (("case", "mode"), [[0.97], [0.95]]),
            "timedomain_worst": (("case",), [3e-6, 4e-6]),
            "perturbation_worst": (("case",), [3.1e-6, 4.2e-6]),
            "sun_tpm_amount": (("case",), [50e-6, 0.0]),
            "ring_tpm_amount": (("case",), [0.0, 0.0]),
        },
        coords={"case": cases, "mode": [1]},
    )
    first = check_table(check).split("\n\n")[0]  # the per-mode table
    rows = {line.split(" | ")[1]: line for line in first.splitlines()[2:]}
    assert rows["unmodified"].endswith("| - |")
    assert rows["recommended"].endswith("| 25.0 % lower |")


def test_design_figure_title_fits_the_figure():
    from types import SimpleNamespace

    from survey.analysis.design_figures import _title

    problem = SimpleNamespace(
        system=SimpleNamespace(damping_ratio=0.05),
        table=SimpleNamespace(relief="both"),
        modes=[1, 2],
        targets=[(1, 1), (2, 1)],
        torques=[500.0, 800.0, 1130.0, 1400.0, 1700.0],
    )
    result = SimpleNamespace(problem=problem, spec=SimpleNamespace(system="bahk2013-1"))
    fig, ax = plt.subplots(figsize=(7.0, 4.4))  # as design_figures draws them
    title = ax.set_title(
        _title(result, "time-domain check, mode 2 (torque 1130 N m)"), fontsize="medium"
    )
    fig.canvas.draw()
    extent = title.get_window_extent()
    assert extent.x0 >= 0 and extent.x1 <= fig.bbox.width, (extent, fig.bbox.width)
    plt.close(fig)


def _sweep_dataset():
    f = np.linspace(2200.0, 1500.0, 15)
    amounts = np.array([0.0, 25.4e-6])
    y = 1e-5 / (1 + ((f[None, :] - 1800.0) / 100.0) ** 2) * (1 - 8e3 * amounts[:, None])
    coords = {
        "sun_tpm_amount": ("sun_tpm_amount", amounts, {"units": "m", "long_name": "amount"}),
        "mesh_frequency": ("mesh_frequency", f, {"units": "Hz", "long_name": "mesh frequency"}),
    }
    attrs = {"units": "m", "long_name": "RMS of sun rotation"}
    return xr.Dataset({"sun_rotation_rms": (tuple(coords), y, attrs)}, coords)


def test_every_figure_has_a_title_and_axes_labelled_with_units():
    from survey.analysis.figures import plot_map, plot_response, plot_ste_vs_dynamic, plot_sweep

    ds = _sweep_dataset()
    da = ds.sun_rotation_rms
    at = da.drop_vars("mesh_frequency").isel
    static = xr.Dataset(
        {
            "ste_rms": at(mesh_frequency=0).assign_attrs(units="m"),
            "sun_static_rms": at(mesh_frequency=1).assign_attrs(units="m"),
        }
    )
    figures = {
        "response": plot_response(da, "mesh_frequency", hue="sun_tpm_amount"),
        "map": plot_map(da, "mesh_frequency", "sun_tpm_amount"),
        "sweep": plot_sweep(ds, "sun_rotation_rms", "sun_tpm_amount"),
        "static and dynamic": plot_ste_vs_dynamic(static, at(mesh_frequency=2)),
    }
    for what, fig in figures.items():
        ax = fig.axes[0]
        assert ax.get_title().strip(), what
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            assert label.rstrip().endswith("]"), (what, label)  # "name [unit]"
        plt.close(fig)


def test_sweep_peaks_and_bands_along_an_input_speed_sweep():
    from survey.analysis.sweeps import contact_loss_bands, sweep_peaks

    speed = np.linspace(100.0, 200.0, 11)  # [rad/s]
    frequency = 10.0 * speed  # [Hz], as the Willis relation gives one per speed
    curve = 1.0 / (1 + ((speed - 150.0) / 10.0) ** 2)  # closed form: peak 1 at 150 rad/s
    loss = np.zeros((2, 11))
    loss[0, [2, 3, 7]] = 0.1  # two separate bands in the first case, none in the second
    ds = xr.Dataset(
        {
            "sun_rotation_rms": (("case", "input_speed"), np.stack([curve, 2 * curve])),
            "contact_loss": (("case", "input_speed"), loss),
        },
        coords={
            "case": [0, 1],
            "input_speed": ("input_speed", speed, {"units": "rad/s"}),
            "mesh_frequency": ("input_speed", frequency, {"units": "Hz"}),
        },
    )
    peaks = sweep_peaks(ds, "sun_rotation_rms")
    np.testing.assert_array_equal(peaks["peak"].values, [1.0, 2.0])
    np.testing.assert_array_equal(peaks["input_speed"].values, [150.0, 150.0])
    np.testing.assert_array_equal(peaks["mesh_frequency"].values, [1500.0, 1500.0])
    assert not peaks["at_end"].any()
    bands = contact_loss_bands(ds)
    assert list(bands.values) == ["1200-1300 Hz, 1700 Hz", "none"]
