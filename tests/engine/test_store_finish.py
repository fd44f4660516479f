"""`finish_store` writes the root document zarr's own consolidation writes: the run
appended to `runs`, `finished`, and the consolidated metadata of every array as its
file holds it, checked byte for byte against `zarr.consolidate_metadata` after the
same attrs are set through zarr (a store of arrays only, and one with a group)."""

import json
import shutil
import warnings

import pytest
import zarr

from survey.engine.blocks import plan_blocks
from survey.engine.methods import METHODS
from survey.engine.store.write import create_store, finish_store, record_lease
from survey.spec.model import parse_spec

SPEC = 'name = "f"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n[grid]\nmode = [1, 2]\n'
RUNS = [{"finished": "2026-01-01T00:00:00+00:00", "seconds": 1.5}, {"finished": "later"}]


def _by_zarr(path, run_record):
    """What finish_store did through zarr: the attrs one by one, then consolidate."""
    group = zarr.open_group(path, mode="r+")
    runs = json.loads(group.attrs.get("runs", "[]"))
    group.attrs["runs"] = json.dumps([*runs, run_record])
    group.attrs["finished"] = run_record.get("finished", "")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*[Cc]onsolidated metadata.*")
        zarr.consolidate_metadata(path)


@pytest.fixture(scope="module")
def template(tmp_path_factory):
    spec = parse_spec(SPEC)
    method = METHODS[spec.method]
    path = tmp_path_factory.mktemp("finish") / "template.zarr"
    create_store(path, spec, method, plan_blocks(spec, method))
    record_lease(path, 7)  # as a run does: the root then lacks consolidated metadata
    return path


@pytest.mark.parametrize("with_group", [False, True], ids=["arrays", "a group too"])
def test_the_root_zarr_consolidation_writes(template, tmp_path, with_group):
    ours, theirs = tmp_path / "ours.zarr", tmp_path / "theirs.zarr"
    shutil.copytree(template, ours)
    if with_group:
        zarr.open_group(ours / "extra", mode="w", attributes={"a": 1})
    shutil.copytree(ours, theirs)
    assert "consolidated_metadata" not in json.loads((ours / "zarr.json").read_text())
    for record in RUNS:  # a resumed store: a second run appended to the first
        finish_store(ours, record)
        _by_zarr(theirs, record)
        assert (ours / "zarr.json").read_bytes() == (theirs / "zarr.json").read_bytes()
    root = json.loads((ours / "zarr.json").read_text())
    assert [r["finished"] for r in json.loads(root["attributes"]["runs"])] == [
        "2026-01-01T00:00:00+00:00",
        "later",
    ]
    assert ("extra" in root["consolidated_metadata"]["metadata"]) == with_group
    assert "point_status" in root["consolidated_metadata"]["metadata"]
