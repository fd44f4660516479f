"""The results version (survey/engine/store/format.py, RESULTS_VERSION): the same spec can
give other numbers after a change of the physics under its hash, so a store of
another results version is not resumed, `--reuse` copies nothing from it and a design
of another version is not resumed; `survey status` and `verify` show it."""

from __future__ import annotations

import pytest
import zarr

from survey.cli import main
from survey.engine.store.format import RESULTS_VERSION
from tests.engine_helpers import run_here, write

pytestmark = pytest.mark.filterwarnings("ignore:Consolidated metadata:UserWarning")

SPEC = """\
name = "v"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_tpm_amount = [0.0, 20e-6, 40e-6]
"""
DESIGN = """\
name = "d"
method = "perturbation"
system = "bahk2013-1"
[parameters]
damping_ratio = 0.05
[design]
modes = [1]
torque_range = ["800 N*m", "1400 N*m"]
tolerance = { amount = "2 um", start = "0.2 deg" }
starts = { start = "28 deg", stop = "34 deg", num = 7 }
grid_step = "1 um"
check = false
"""


def _as_version_1(store) -> None:
    """As written before the results version was recorded (it counts as 1)."""
    group = zarr.open_group(store, mode="r+", use_consolidated=False)
    del group.attrs["results_version"]
    zarr.consolidate_metadata(store)


def test_resume_refuses_another_results_version_and_says_how_to_continue(tmp_path, capsys):
    spec = write(tmp_path / "v.toml", SPEC)
    store = tmp_path / "v.zarr"
    assert run_here(spec, store) == 0
    assert zarr.open_group(store, mode="r").attrs["results_version"] == RESULTS_VERSION
    _as_version_1(store)
    before = (store / "zarr.json").read_bytes()
    capsys.readouterr()
    assert run_here(spec, store) == 2
    err = capsys.readouterr().err
    assert "results version 1" in err and f"computes version {RESULTS_VERSION}" in err
    assert "--overwrite" in err and "--reuse cannot copy from it either" in err
    assert "Traceback" not in err
    assert (store / "zarr.json").read_bytes() == before  # nothing written
    assert main(["status", str(store)]) == 0
    assert "results version 1 (this release computes 2" in capsys.readouterr().out
    assert main(["verify", str(store)]) == 0
    assert "results version 1" in capsys.readouterr().out
    assert run_here(spec, store, "--overwrite") == 0
    assert zarr.open_group(store, mode="r").attrs["results_version"] == RESULTS_VERSION


def test_resume_refuses_a_store_without_an_output_this_version_writes(tmp_path, capsys):
    """A store from a release that did not write an output yet is not resumed."""
    import shutil

    spec = write(tmp_path / "v.toml", SPEC)
    store = tmp_path / "v.zarr"
    assert run_here(spec, store) == 0
    shutil.rmtree(store / "sun_rotation_peak")
    before = (store / "zarr.json").read_bytes()
    capsys.readouterr()
    assert run_here(spec, store) == 2
    err = capsys.readouterr().err
    assert "without 'sun_rotation_peak', which this version writes" in err
    assert "--overwrite" in err and "Traceback" not in err
    assert (store / "zarr.json").read_bytes() == before  # nothing written
    assert run_here(spec, store, "--overwrite") == 0


def test_reuse_copies_nothing_from_another_results_version_and_says_why(tmp_path, capsys):
    spec = write(tmp_path / "v.toml", SPEC)
    old = tmp_path / "old.zarr"
    assert run_here(spec, old) == 0
    _as_version_1(old)
    capsys.readouterr()
    assert run_here(spec, tmp_path / "new.zarr", "--reuse", str(old)) == 0
    err = capsys.readouterr().err
    assert "results version 1" in err and "copies nothing from it" in err
    assert "0 points reused" in err


def test_the_design_workflow_refuses_to_resume_another_results_version(tmp_path, capsys):
    spec = write(tmp_path / "d.toml", DESIGN)
    out = tmp_path / "out"
    assert main(["design", str(spec), "--out", str(out)]) == 0
    _as_version_1(out / "design.zarr")
    capsys.readouterr()
    assert main(["design", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "results version 1" in err and "--overwrite" in err and "Traceback" not in err
    assert main(["design", str(spec), "--out", str(out), "--overwrite"]) == 0
    attrs = zarr.open_group(out / "design.zarr", mode="r").attrs
    assert attrs["results_version"] == RESULTS_VERSION
