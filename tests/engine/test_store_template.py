"""The store's template is the contract every later write, read, verify and reuse
relies on: `create_store` writes the same metadata documents (root and arrays, the
consolidated metadata among them), the same chunk files with the same bytes and so
the same Dataset for `xr.open_zarr` as the code recorded in tests/engine/
template_reference.py (xarray's `to_zarr`), for specs of every method and store shape.
"""

import pytest

from tests.engine.template_reference import (
    dataset_facts,
    expand,
    references,
    snapshot,
    spec_texts,
    write_template,
)

RECORDED = references()
TEXTS = spec_texts()
# In the default run, one spec of each kind of array the template holds: a scalar
# coordinate on every output (perturbation), sampled rows, a system axis of strings, a
# cut sweep's state (time domain), load-case coordinates, the modes method; every other
# recorded spec runs nightly (-m slow).
DEFAULT = {
    "reduced/quickstart",
    "reduced/sensitivity",
    "reduced/compare_systems",
    "extra/sweep_cut",
    "extra/duty_cycle",
    "extra/modes_ring_fixed",
}


def _differences(want: dict, have: dict, where: str = "") -> list[str]:
    """Where two documents differ: the key paths, with both values."""
    if isinstance(want, dict) and isinstance(have, dict):
        out = []
        for key in sorted(want.keys() | have.keys()):
            if key not in have or key not in want:
                side = "missing" if key not in have else "not recorded"
                out.append(f"{where}/{key}: {side}")
            else:
                out += _differences(want[key], have[key], f"{where}/{key}")
        return out
    return [] if want == have else [f"{where}: recorded {want!r}, written {have!r}"]


@pytest.fixture(
    scope="module",
    params=[
        name if name in DEFAULT else pytest.param(name, marks=pytest.mark.slow)
        for name in sorted(RECORDED["templates"])
    ],
)
def template(request, tmp_path_factory):
    name = request.param
    store = write_template(TEXTS[name], tmp_path_factory.mktemp("template"))
    table = {}
    written = snapshot(store, table)
    return name, store, written, table


def test_every_recorded_spec_is_still_a_spec():
    assert sorted(RECORDED["templates"]) == sorted(TEXTS)


def test_the_same_documents(template):
    name, _, written, table = template
    recorded = RECORDED["templates"][name]["documents"]
    assert sorted(written["documents"]) == sorted(recorded)
    have = {"table": table}
    differ = []
    for path, key in recorded.items():
        differ += _differences(
            expand(key, RECORDED), expand(written["documents"][path], have), path
        )
    assert differ == []


def test_the_same_chunk_files(template):
    name, _, written, _ = template
    assert written["chunks"] == RECORDED["templates"][name]["chunks"]


def test_the_same_dataset(template):
    name, store, _, _ = template
    table = {}
    facts = dataset_facts(store, table)
    recorded = RECORDED["templates"][name]["dataset"]
    assert sorted(facts) == sorted(recorded)
    assert facts.pop("<attrs>") == recorded["<attrs>"]  # the names of the root attrs
    differ = []
    for variable, key in facts.items():
        differ += _differences(RECORDED["table"][recorded[variable]], table[key], variable)
    assert differ == []


def test_a_coordinate_along_no_data_variable_is_named_by_the_root(tmp_path):
    """xarray's rule for what no spec makes yet (a non-dimension coordinate whose dims
    no data variable has), checked against xarray's own `to_zarr` of the same Dataset:
    the same documents and chunks, and the same Dataset read back."""
    import json

    import numpy as np
    import xarray as xr

    from survey.engine.store.format import CODECS
    from survey.engine.store.template import TemplateArray, _described, write_template

    x, lone, scalar = np.arange(3.0), np.array([4, 5]), np.array(2.0)
    arrays = {
        "x": TemplateArray(("x",), x.shape, x.dtype, {"units": "m"}, values=x, coordinate=True),
        "lone": TemplateArray(("y",), (2,), lone.dtype, {}, values=lone, coordinate=True),
        "scalar": TemplateArray((), (), scalar.dtype, {}, values=scalar, coordinate=True),
        "v": TemplateArray(("x",), x.shape, x.dtype, {"units": "s"}, values=2 * x),
    }
    described, root = _described(arrays)
    assert root == "lone"
    write_template(tmp_path / "new.zarr", described, {"coordinates": root, "template_complete": 0})
    ds = xr.Dataset(
        {"v": ("x", 2 * x, {"units": "s"})},
        coords={"x": ("x", x, {"units": "m"}), "lone": ("y", lone), "scalar": ((), scalar)},
    )
    encoding = {name: {"compressors": CODECS} for name in ds.variables}
    ds.to_zarr(tmp_path / "old.zarr", zarr_format=3, consolidated=False, encoding=encoding)
    for name in arrays:
        old, new = (
            json.loads((tmp_path / s / name / "zarr.json").read_text())
            for s in ("old.zarr", "new.zarr")
        )
        assert new == old, name
    chunks = {
        s: {
            f.relative_to(tmp_path / s): f.read_bytes()
            for f in (tmp_path / s).rglob("*")
            if f.is_file() and f.name != "zarr.json"
        }
        for s in ("old.zarr", "new.zarr")
    }
    assert len(chunks["old.zarr"]) == len(arrays)  # one chunk each
    assert chunks["new.zarr"] == chunks["old.zarr"]
    old_root = json.loads((tmp_path / "old.zarr" / "zarr.json").read_text())["attributes"]
    assert old_root == {"coordinates": "lone"}
    with (
        xr.open_zarr(tmp_path / "old.zarr", consolidated=False) as old,
        xr.open_zarr(tmp_path / "new.zarr") as new,
    ):
        xr.testing.assert_identical(new.drop_attrs(deep=False), old.drop_attrs(deep=False))


@pytest.mark.parametrize("files", [1, 30, 150], ids=lambda n: f"after {n} files")
def test_an_interrupted_template_is_written_again(tmp_path, monkeypatch, files):
    """A run killed while its template is written (here: between two of its files)
    leaves a store the next run replaces, never one it refuses as foreign."""
    from pathlib import Path

    from tests.engine_helpers import assert_complete, run_here, write

    spec = write(tmp_path / "s.toml", TEXTS["reduced/quickstart"])
    store = tmp_path / "s.zarr"
    made, mkdir = [], Path.mkdir

    def interrupted(self, *args, **kwargs):
        # a folder for each file of the store, the store's own before its first file
        if self.is_relative_to(store):
            if len(made) == files:
                raise KeyboardInterrupt  # as Ctrl-C between two files
            made.append(self)
        mkdir(self, *args, **kwargs)

    monkeypatch.setattr(Path, "mkdir", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_here(spec, store)
    monkeypatch.undo()
    written = [f for f in store.rglob("*") if f.is_file()]
    assert len(written) == files  # the root's first document and the files after it
    assert (store / "zarr.json").is_file()
    assert run_here(spec, store) == 0
    assert_complete(store)
