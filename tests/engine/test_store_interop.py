"""Stores are interoperable: `ds.to_netcdf()` with xarray's default engine writes
every store this tool makes, and reading the file back gives every value, unit and
long_name (docs/store.md); the provenance names every runtime dependency."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import survey

REPO = Path(__file__).resolve().parents[2]
SYSTEM = {"system": "bahk2013-1"}
SPECS = {
    "modes": {"method": "modes"},
    "perturbation": {
        "method": "perturbation",
        "grid": {"sun_tpm_amount": ["0 um", "40 um", "80 um"], "mode": [1, 2]},
    },
    "perturbation-optimise": {
        "method": "perturbation",
        "optimise": ["sun_tpm_amount"],
        "grid": {"sun_tpm_start": ["29 deg", "31 deg"]},
    },
    "static": {"method": "static", "grid": {"sun_tpm_amount": ["0 um", "20 um"]}},
    "timedomain": {
        "method": "timedomain",
        "parameters": {"cycles": 20, "record_cycles": 5},
        "grid": {"mesh_frequency": ["1.6 kHz", "1.7 kHz"]},
    },
}


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    if a.shape != b.shape:
        return False
    if a.dtype.kind in "fc":
        return a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    if a.dtype.kind in "TUSO":  # strings: compared as Python str
        return a.astype(object).tolist() == b.astype(object).tolist()
    return np.array_equal(a, b)


@pytest.mark.parametrize("kind", list(SPECS))
def test_netcdf_round_trip_keeps_every_value_and_unit(kind, tmp_path):
    spec = {"name": kind, **SYSTEM, **SPECS[kind]}
    survey.run(spec, store=tmp_path / "s.zarr", progress=False)
    with xr.open_zarr(tmp_path / "s.zarr") as ds:
        ds.to_netcdf(tmp_path / "s.nc")  # the default engine
        with xr.open_dataset(tmp_path / "s.nc") as back:
            assert set(back.variables) == set(ds.variables)
            assert ds.attrs["Conventions"] == back.attrs["Conventions"] == "CF-1.10"
            for name, variable in ds.variables.items():
                assert back[name].dims == variable.dims, name
                assert _same(variable.values, back[name].values), f"{name} differs"
                for key in ("units", "long_name", "role"):
                    assert back[name].attrs.get(key) == variable.attrs.get(key), (name, key)
                assert "units" in back[name].attrs, name
            strings = [n for n, v in ds.variables.items() if v.dtype.kind in "TUSO"]
            assert strings, "a store holds string variables (block_error at least)"
            for key in ("spec_text", "spec_hash", "block_axes", "dependency_versions", "runs"):
                assert back.attrs[key] == ds.attrs[key], key


def test_provenance_lists_every_runtime_dependency(tmp_path):
    ds = survey.run({"name": "p", "method": "modes", **SYSTEM}, store=tmp_path / "p.zarr")
    declared = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["dependencies"]
    names = {re.split(r"[\s<>=!~;\[]", d, maxsplit=1)[0] for d in declared}
    versions = json.loads(ds.attrs["dependency_versions"])
    assert names <= set(versions) and all(versions[n] for n in names)
    assert ds.attrs["source_tree_modified"] in ("true", "false", "unknown")
