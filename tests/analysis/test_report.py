"""`survey report` does not mislead: every value of every axis is shown or drawn, an
optimum on a grid edge is flagged, the unmodified design is the reference."""

import numpy as np
import xarray as xr

from survey.analysis.report import report
from survey.cli import main

SPEC = """
name = "three_axes"
method = "perturbation"
system = "bahk2013-1"
stiffness_model = "rectangular"

[parameters]
sun_stiffness_max = 800e6
sun_contact_ratio = 1.5
ring_stiffness_max = 800e6
ring_stiffness_min = 600e6
ring_contact_ratio = 1.7
gamma_sr = 0.0
damping_ratio = 0.05

[grid]
sun_stiffness_min = [600e6, 700e6]
mode = [1, 2]
sun_tpm_amount = { start = "0 um", stop = "20 um", num = 5 }
"""


def test_report_of_a_three_axis_store_shows_every_value_and_flags_edges(tmp_path):
    spec = tmp_path / "three_axes.toml"
    spec.write_text(SPEC)
    store = tmp_path / "three_axes.zarr"
    args = ["run", str(spec), "--store", str(store), "--scheduler", "synchronous"]
    assert main([*args, "--no-progress"]) == 0
    out = report(store)
    summary = (out / "summary.md").read_text()
    ds = xr.open_zarr(store)
    for value in ("600 N/um", "700 N/um", "0 um", "5 um", "10 um", "15 um", "20 um"):
        assert value in summary, value
    # Amount along x, one short axis as lines, the other faceted: one figure per value.
    for variable in ("sun_rotation_peak", "planet_rotation_peak"):
        drawn = sorted(p.name for p in out.glob(f"{variable}_*.png"))
        assert drawn == [f"{variable}_mode1.png", f"{variable}_mode2.png"]
    assert "mode = 1" in summary and "mode = 2" in summary
    assert "torque = 1130 N m" in summary and "damping_ratio = 0.05" in summary
    # Edge flags where the store's own argmin is on the first or last amount, and only there.
    peak = ds.sun_rotation_peak.transpose("sun_stiffness_min", "mode", "sun_tpm_amount").values
    where = np.argmin(peak, axis=-1)
    on_edge = int(np.isin(where, [0, peak.shape[-1] - 1]).sum())
    assert on_edge > 0  # the first mode's optima (33 and 39 um, Fig. 19) lie beyond 20 um
    table = summary.split("Optimum of `sun_rotation_peak`")[1].split("\n\n")[1]
    assert table.count("(grid edge)") == on_edge
    # The reduction against the unmodified design (amount 0 on the grid) in every row.
    rows = [r for r in table.splitlines() if r.startswith("| ") and "%" in r]
    assert len(rows) == peak.shape[0] * peak.shape[1]
    best = peak.min(axis=-1)[0, 0]
    expected = 100 * (1 - best / peak[0, 0, 0])
    assert f"{expected:.1f} %" in rows[0]


SAMPLED_LOAD = """
name = "sampled_load"
method = "perturbation"
system = "bahk2013-1"

[parameters]
mode = 1

[sample]
method = "sobol"
n = 8
seed = 1

[sample.bounds]
torque = ["800 N*m", "1400 N*m"]
damping_ratio = [0.02, 0.05]
"""


def test_report_of_a_sample_over_torque_and_damping_ratio(tmp_path, capsys):
    """torque and damping_ratio sampled: no single value to put in a title (it crashed
    with "only 0-dimensional arrays can be converted"); their bounds are given instead."""
    spec = tmp_path / "sampled_load.toml"
    spec.write_text(SAMPLED_LOAD)
    store = tmp_path / "sampled_load.zarr"
    args = ["run", str(spec), "--store", str(store), "--scheduler", "synchronous"]
    assert main([*args, "--no-progress"]) == 0
    assert main(["report", str(store)]) == 0
    out = tmp_path / "sampled_load.zarr.report"
    assert (out / "sun_rotation_peak_sensitivity.png").is_file()
    summary = " ".join((out / "summary.md").read_text().split())  # titles are wrapped
    assert "torque sampled from 800 N m to 1400 N m" in summary
    assert "damping_ratio sampled from 0.02 to 0.05" in summary
    assert "| torque |" in summary and "| damping_ratio |" in summary
