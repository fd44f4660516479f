"""The store's template as written before `create_store` wrote it with zarr directly:
every metadata document (root and arrays, consolidated metadata included) and every
chunk file, for specs of every method and store shape, recorded from the code that
wrote the template with xarray's `to_zarr`.

`snapshot(store)` reads a template into the recorded form: each document normalised
only where it differs from run to run (the attrs that name the run and the path of
the source tree in the spec's text and the systems' origins), documents shared by
several templates stored once under their SHA-256, chunk files as the SHA-256 of
their bytes. `python -m tests.engine.template_reference` records them anew (only from
code whose templates are the contract, committed with the reason).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
REFERENCES = REPO / "tests" / "data" / "store_templates.json"
# root attrs that name the run or the machine, not the survey
RUN_ATTRS = ("created", "git_commit", "source_tree_modified", "dependency_versions")

# What no reduced pipeline holds: a sweep cut into segments (sweep_state), a duty
# cycle (load_case and its coordinates), recorded waveforms (time), the mesh frequency
# as a coordinate along the system and the input speed, the modes method.
EXTRA = {
    "sweep_cut": 'name = "sweep"\nmethod = "timedomain"\nsystem = "bahk2013-1"\n'
    "[parameters]\ncycles = 20\nrecord_cycles = 5\nsegment_points = 8\n"
    "[grid]\nmesh_frequency = { start = 2100.0, stop = 1500.0, num = 32 }\n",
    "duty_cycle": 'name = "duty"\nmethod = "timedomain"\nsystem = "bahk2013-1"\n'
    "[parameters]\ncycles = 12\nrecord_cycles = 4\nsteps_per_cycle = 64\n"
    '[grid]\nsun_tpm_amount = ["0 um", "25.4 um"]\n'
    '[duty_cycle]\ntorque = ["800 N*m", "1200 N*m"]\n'
    'input_speed = ["3000 rpm", "2000 rpm"]\nshare = [30, 70]\n',
    "history_timedomain": 'name = "history_td"\nmethod = "timedomain"\n'
    'system = "bahk2013-1"\n[parameters]\ncycles = 20\nrecord_cycles = 3\n'
    "steps_per_cycle = 64\nhistory = true\n[grid]\nmesh_frequency = [1850.0, 1750.0]\n",
    "history_static": 'name = "history_static"\nmethod = "static"\nsystem = "bahk2013-1"\n'
    '[parameters]\nhistory = true\n[grid]\nsun_tpm_amount = ["0 um", "60 um"]\n',
    "systems_input_speed": 'name = "speeds"\nmethod = "timedomain"\n'
    "[parameters]\ncycles = 20\nrecord_cycles = 5\n"
    '[grid]\nsystem = ["bahk2013-1", "bahk2013-2"]\n'
    'input_speed = ["2000 rpm", "3000 rpm"]\n',
    "modes_torque": 'name = "m"\nmethod = "modes"\nsystem = "bahk2013-1"\n'
    "[grid]\ntorque = [800, 1400]\n",
    "modes_ring_fixed": 'name = "r"\nmethod = "modes"\nsystem = "bahk2013-1"\n'
    "[grid]\nring_fixed = [true, false]\n",
}


def spec_texts() -> dict[str, str]:
    """name -> spec text: every shipped pipeline's reduced form (as the pipeline tests
    run it: reduced/<stem>) and EXTRA (extra/<name>)."""
    from tests.workflows.test_pipelines import SPECS, _reduced

    texts = {f"reduced/{p.stem}": _reduced(p) for p in SPECS}
    return texts | {f"extra/{n}": t for n, t in EXTRA.items()}


def write_template(text: str, folder: Path) -> Path:
    """The template `create_store` writes for the spec `text`, in `folder`."""
    from survey.engine.blocks import plan_blocks
    from survey.engine.methods import METHODS
    from survey.engine.store.write import create_store
    from survey.spec.model import load_spec

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "spec.toml"
    path.write_text(text)
    spec = load_spec(path)
    method = METHODS[spec.method]
    store = folder / "template.zarr"
    create_store(store, spec, method, plan_blocks(spec, method))
    return store


def _normalised(value, root: str):
    """`value` with the source tree's path as <repo> in every string."""
    if isinstance(value, str):
        return value.replace(root, "<repo>")
    if isinstance(value, list):
        return [_normalised(v, root) for v in value]
    if isinstance(value, dict):
        return {k: _normalised(v, root) for k, v in value.items()}
    return value


def _key(document: dict) -> str:
    return hashlib.sha256(json.dumps(document, sort_keys=True).encode()).hexdigest()


def snapshot(store: Path, table: dict) -> dict:
    """{"documents": {path: key}, "chunks": {path: sha256}} of the template `store`;
    each document (normalised) is added to `table` under its key. The root's
    consolidated metadata names each array's document by its key too."""
    documents, chunks = {}, {}
    for file in sorted(p for p in store.rglob("*") if p.is_file()):
        name = file.relative_to(store).as_posix()
        if file.name != "zarr.json":
            chunks[name] = hashlib.sha256(file.read_bytes()).hexdigest()
            continue
        document = _normalised(json.loads(file.read_text()), str(REPO))
        if name == "zarr.json":
            attrs = document["attributes"]
            attrs.update({k: "<run>" for k in RUN_ATTRS if k in attrs})
            consolidated = document.get("consolidated_metadata") or {}
            for array, meta in consolidated.get("metadata", {}).items():
                table[_key(meta)] = meta
                consolidated["metadata"][array] = _key(meta)
        table[_key(document)] = document
        documents[name] = _key(document)
    return {"documents": documents, "chunks": chunks}


def dataset_facts(store: Path, table: dict) -> dict:
    """What `xr.open_zarr` makes of the template `store`: per variable the key of its
    dims, dtype, attrs (normalised as the documents), encoding and the SHA-256 of its
    values (added to `table` under that key), and the names of the root attrs."""
    import numpy as np
    import xarray as xr

    facts = {}
    with xr.open_zarr(store) as ds:
        for name, variable in sorted(ds.variables.items()):
            values = np.asarray(variable.values)
            if values.dtype.kind in "OT":  # strings: their UTF-8 text
                values = np.array([str(v) for v in values.ravel()], dtype=str)
            head = f"{values.dtype.str}{values.shape}".encode()
            fact = {
                "dims": list(variable.dims),
                "dtype": str(variable.dtype),
                "attrs": _normalised(json.loads(json.dumps(variable.attrs)), str(REPO)),
                "encoding": {k: str(v) for k, v in sorted(variable.encoding.items())},
                "values": hashlib.sha256(head + values.tobytes()).hexdigest(),
            }
            table[_key(fact)] = fact
            facts[name] = _key(fact)
        root = dict(ds.attrs)
    facts["<attrs>"] = sorted(k for k in root if k not in RUN_ATTRS)
    return facts


def references() -> dict:
    return json.loads(REFERENCES.read_text())


def expand(key: str, recorded: dict) -> dict:
    """The recorded document `key` with its consolidated metadata written out."""
    document = json.loads(json.dumps(recorded["table"][key]))
    consolidated = document.get("consolidated_metadata") or {}
    for array, meta in consolidated.get("metadata", {}).items():
        consolidated["metadata"][array] = recorded["table"][meta]
    return document


def _record() -> None:
    import tempfile

    table, templates = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in spec_texts().items():
            store = write_template(text, Path(tmp) / name)
            templates[name] = snapshot(store, table) | {"dataset": dataset_facts(store, table)}
    out = {"templates": templates, "table": table}
    REFERENCES.write_text(json.dumps(out, indent=0, sort_keys=True) + "\n")
    print(f"recorded {len(templates)} templates in {REFERENCES}", file=sys.stderr)


if __name__ == "__main__":
    _record()
