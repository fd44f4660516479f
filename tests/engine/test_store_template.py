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


@pytest.fixture(scope="module", params=sorted(RECORDED["templates"]))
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
