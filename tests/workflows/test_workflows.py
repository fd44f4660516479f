"""The suite workflow, the plot preparation of analysis and the command line's one
mapping from the package's errors to exit codes, without running a survey."""

import numpy as np
import pytest
import xarray as xr

from survey.analysis.plot import plot_variable, selection
from survey.cli import main
from survey.engine.store_summary import status_lines, verify_lines
from survey.errors import (
    InputError,
    LockError,
    ReportError,
    SpecError,
    StoreError,
    SurveyError,
    SystemFileError,
)
from survey.workflows.suite import run_suite

SPEC = """name = "{name}"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_tpm_amount = {{ start = "0 um", stop = "140 um", num = 3 }}
"""


def _suite(folder, names):
    for name in names:
        (folder / f"{name}.toml").write_text(SPEC.format(name=name))
    entries = ", ".join(f'"{name}.toml"' for name in names)
    (folder / "suite.toml").write_text(f"suite = [{entries}]\n")
    return folder / "suite.toml"


def test_a_suite_runs_its_specs_in_order_once_all_are_checked(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    suite = _suite(tmp_path, ["b", "a", "c"])
    ran = []
    codes = run_suite(suite, lambda path: ran.append(path.stem) or len(ran))
    assert ran == ["b", "a", "c"] and codes == [1, 2, 3]
    assert not (tmp_path / "store").exists()  # checking writes nothing


def test_a_single_spec_is_not_a_suite(tmp_path):
    _suite(tmp_path, ["a"])
    assert run_suite(tmp_path / "a.toml", lambda path: pytest.fail("ran")) is None


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"reuse": "old.zarr"}, "--reuse does not apply to a suite"),
        ({"store": "x.zarr"}, "--store does not apply to a suite"),
    ],
)
def test_a_suite_refuses_one_store_before_anything_runs(tmp_path, options, message):
    suite = _suite(tmp_path, ["a", "b"])
    with pytest.raises(SpecError, match=message):
        run_suite(suite, lambda path: pytest.fail("ran"), **options)


def test_a_suite_with_reuse_exits_2_naming_the_option(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    suite = _suite(tmp_path, ["a", "b"])
    assert main(["run", str(suite), "--reuse", "old.zarr"]) == 2
    err = capsys.readouterr().err
    assert err == "survey: error: --reuse does not apply to a suite: expected one spec\n"
    assert not (tmp_path / "store").exists()


@pytest.mark.parametrize(
    "kind", [InputError, SystemFileError, StoreError, LockError, ReportError, SurveyError]
)
def test_every_error_of_the_package_exits_2_with_its_message(kind, tmp_path, monkeypatch, capsys):
    """Bad input, a store, a lease and a report refusal: the message, exit 2."""
    import survey.engine.store_summary

    def refuse(path):
        raise kind(f"STORE {path!r}: refused")

    monkeypatch.setattr(survey.engine.store_summary, "status_lines", refuse)
    (tmp_path / "x.zarr").mkdir()
    assert main(["status", str(tmp_path / "x.zarr")]) == 2
    assert (
        capsys.readouterr().err == f"survey: error: STORE {str(tmp_path / 'x.zarr')!r}: refused\n"
    )


def _store():
    amount = np.linspace(0, 1e-4, 3)
    data = np.arange(6.0).reshape(3, 2)
    return xr.Dataset(
        {"sun_rotation_peak": (("sun_tpm_amount", "mode"), data, {"units": "m"})},
        coords={"sun_tpm_amount": amount, "mode": [1, 2]},
    )


@pytest.mark.parametrize(
    ("keywords", "message"),
    [
        ({"variable": "ring_rotation_peak"}, "VARIABLE 'ring_rotation_peak' is not in"),
        ({"sel": ["torque=1"]}, "--sel 'torque=1' is invalid: expected AXIS=VALUE"),
        ({"sel": ["mode=one"]}, "expected a number \\(SI\\) or a number with a unit of '1'"),
        ({"x": "torque"}, "axis 'torque' is not a dimension of 'sun_rotation_peak'"),
        ({"x": "mode", "hue": "mode"}, "--x and --hue both name axis 'mode'"),
        ({"sel": ["sun_tpm_amount=0", "mode=1"]}, "has no axis with more than one value"),
    ],
)
def test_plot_refuses_what_the_store_does_not_have(keywords, message):
    keywords = {"variable": "sun_rotation_peak", **keywords}
    with pytest.raises(ReportError, match=message):
        plot_variable(_store(), **keywords)


def test_selection_takes_si_values():
    assert selection(_store(), "sun_rotation_peak", ["sun_tpm_amount=5e-5"]) == {
        "sun_tpm_amount": 5e-5
    }


def test_selection_takes_unit_strings_in_the_axis_unit():
    ds = _store()
    ds["sun_tpm_amount"].attrs["units"] = "m"
    assert selection(ds, "sun_rotation_peak", ["sun_tpm_amount=50 um"]) == {"sun_tpm_amount": 5e-5}
    with pytest.raises(ReportError, match="a number with a unit of 'm'"):
        selection(ds, "sun_rotation_peak", ["sun_tpm_amount=50 deg"])


def test_an_input_speed_sweep_drawn_against_another_axis_is_its_peak():
    """A time-domain sweep along input_speed drawn against the relief is the peak over
    the sweep, not its first speed point (which is zero here)."""
    amount = np.linspace(0, 1e-4, 3)
    data = np.array([[0.0, 0.0, 0.0], [1.0, 3.0, 2.0], [4.0, 1.0, 0.5]]) * 1e-6
    ds = xr.Dataset(
        {"sun_rotation_rms": (("input_speed", "sun_tpm_amount"), data, {"units": "m"})},
        coords={"input_speed": [100.0, 200.0, 300.0], "sun_tpm_amount": amount},
        attrs={"method": "timedomain"},
    )
    fig = plot_variable(ds, "sun_rotation_rms", x="sun_tpm_amount")
    (line,) = fig.axes[0].lines[:1]
    drawn = np.asarray(line.get_ydata(), dtype=float)
    np.testing.assert_allclose(drawn / drawn.max(), data.max(0) / data.max(0).max())


def test_status_and_verify_of_a_folder_that_is_no_store(tmp_path):
    (tmp_path / "x.zarr").mkdir()
    with pytest.raises(StoreError, match="cannot be read"):
        status_lines(str(tmp_path / "x.zarr"))
    with pytest.raises(StoreError, match="is not a gear-survey store"):
        verify_lines(str(tmp_path / "x.zarr"))
