"""The Python interface (docs/python.md): the same survey as `survey run`, from a dict,
TOML text or a path, and the same refusals with the command line's messages."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import survey
from survey.cli import main
from tests.engine_helpers import assert_same_store, cli

REPO = Path(__file__).resolve().parents[1]
QUICKSTART = REPO / "pipelines" / "quickstart.toml"


def test_run_dict_equals_the_cli_store(tmp_path):
    """The quickstart spec read as a dict by tomllib (not by the package) and run from
    Python gives the store `survey run` writes for the file, every value bit for bit."""
    by_cli = tmp_path / "cli.zarr"
    done = cli(["run", QUICKSTART, "--store", by_cli, "--no-progress"], tmp_path)
    assert done.returncode == 0, done.stderr
    content = tomllib.loads(QUICKSTART.read_text())
    ds = survey.run(content, store=tmp_path / "api.zarr", progress=False)
    assert_same_store(by_cli, tmp_path / "api.zarr")
    assert list(ds.sun_rotation_peak.dims) == ["sun_tpm_amount", "mode"]  # spec order
    summary = json.loads(ds.attrs["run_summary"])
    assert summary["ok"] and summary["computed_blocks"] == summary["n_blocks"]
    assert summary["n_points"] == ds.sizes["sun_tpm_amount"] * ds.sizes["mode"]
    again = survey.run(content, store=tmp_path / "api.zarr", progress=False)  # resumes
    assert json.loads(again.attrs["run_summary"])["computed_blocks"] == 0
    assert np.array_equal(again.sun_rotation_peak.values, ds.sun_rotation_peak.values)


def test_spec_from_text_path_and_dict_agree():
    """A spec file, its text and tomllib's dict of it normalise to one spec (one hash);
    to_toml round-trips."""
    text = QUICKSTART.read_text()
    from_path = survey.Spec.from_toml(text)
    from_dict = survey.Spec.from_dict(tomllib.loads(text))
    assert from_path.hash == from_dict.hash
    assert survey.Spec.from_toml(from_dict.to_toml()).hash == from_dict.hash
    assert list(from_dict.grid) == ["sun_tpm_amount", "mode"]


BAD_SPECS = [
    # (TOML as a user writes it, the same spec as a dict)
    (
        'name = "x"\nmethod = "perturbaton"\nsystem = "bahk2013-1"\n',
        {"name": "x", "method": "perturbaton", "system": "bahk2013-1"},
    ),
    (
        'name = "x"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
        "[parameters]\ndamping_ratio = -0.1\n",
        {
            "name": "x",
            "method": "perturbation",
            "system": "bahk2013-1",
            "parameters": {"damping_ratio": -0.1},
        },
    ),
    (
        'name = "x"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
        '[grid]\nsun_tpm_amount = { start = "0 um", stop = "140 kg", num = 3 }\n',
        {
            "name": "x",
            "method": "perturbation",
            "system": "bahk2013-1",
            "grid": {"sun_tpm_amount": {"start": "0 um", "stop": "140 kg", "num": 3}},
        },
    ),
    (
        'name = "x"\nmethod = "modes"\nsystem = "no-such-gear"\n',
        {"name": "x", "method": "modes", "system": "no-such-gear"},
    ),
]


@pytest.mark.parametrize(("text", "content"), BAD_SPECS)
def test_bad_spec_raises_spec_error_with_the_cli_message(text, content, tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["run", str(path), "--store", str(tmp_path / "cli.zarr")]) == 2
    printed = capsys.readouterr().err.strip()
    with pytest.raises(survey.SpecError) as raised:
        survey.run(content, store=tmp_path / "api.zarr", progress=False)
    assert printed == f"survey: error: {raised.value}"
    assert not (tmp_path / "cli.zarr").exists() and not (tmp_path / "api.zarr").exists()


def test_store_of_another_spec_raises_store_mismatch(tmp_path, capsys):
    store = tmp_path / "s.zarr"
    spec = {"name": "a", "method": "modes", "system": "bahk2013-1"}
    survey.run(spec, store=store, progress=False)
    capsys.readouterr()  # the first run's log
    other = tmp_path / "other.toml"
    other.write_text('name = "a"\nmethod = "modes"\nsystem = "bahk2013-2"\n')
    assert main(["run", str(other), "--store", str(store)]) == 2
    printed = capsys.readouterr().err.strip()
    with pytest.raises(survey.StoreMismatch) as raised:
        survey.run(other, store=store, progress=False)  # a path this time
    assert printed == f"survey: error: {raised.value}"


def test_relative_system_file_of_a_dict_spec_is_relative_to_the_working_directory(
    tmp_path, monkeypatch
):
    monkeypatch.chdir(REPO / "pipelines")
    spec = {"name": "mine", "method": "modes", "system": "systems/example-4planet.toml"}
    ds = survey.run(spec, store=tmp_path / "mine.zarr", progress=False)
    assert int(ds.n_planets) == 4  # the example file's planets, not a preset's 3


def test_open_store_names_a_missing_store(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        survey.open_store(tmp_path / "none.zarr")


def test_import_survey_is_light():
    """`import survey` loads none of the heavy libraries; they come with first use."""
    code = (
        "import sys, survey; heavy = [m for m in ('numpy', 'xarray', 'dask', 'zarr', 'scipy') "
        "if m in sys.modules]; print(heavy); survey.Spec; print('numpy' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split("\n")
    assert out[0] == "[]"
    assert out[1] == "True"  # the first use of a name imports its module


def test_version_option_prints_the_package_version(capsys):
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out.strip() == f"gear-survey {survey.__version__}"


# The local cluster's worker processes are spawned: they import the main module again.
PLAIN_SCRIPT = """\
import survey

ds = survey.run(
    {
        "name": "plain",
        "method": "perturbation",
        "system": "bahk2013-1",
        "grid": {"sun_planet_stiffness": {"start": 4e8, "stop": 8e8, "num": 700}},
    },
    scheduler="local",
    progress=False,
)
print("points", ds.sizes["sun_planet_stiffness"], bool((ds.sun_rotation_peak > 0).all()))
"""


def test_a_plain_script_without_a_main_guard_runs_on_a_local_cluster(tmp_path):
    """No `if __name__ == "__main__":`: the spawned workers must not run the script
    again (it failed with a bootstrapping error, then "Nanny failed to start")."""
    script = tmp_path / "plain.py"
    script.write_text(PLAIN_SCRIPT)
    done = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
        env={**os.environ, "PYTHONPATH": str(REPO)},
    )
    assert done.returncode == 0, done.stderr
    assert "running on local Dask cluster" in done.stderr
    assert "points 700 True" in done.stdout
    assert "bootstrapping" not in done.stderr and "Traceback" not in done.stderr
