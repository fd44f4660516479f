"""Bit-for-bit references of the shipped pipelines' stores, recorded before a redesign.

`digest(store)` is one SHA-256 per stored array (values, dtype and shape), leaving out
only what differs from run to run by design: the wall-clock seconds, the lease
generation and the attributes that name the run. A redesign that keeps behaviour keeps
every digest; `python -m tests.store_references` records them anew (only ever from code
whose results are trusted, and committed with the reason).
"""

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import zarr

REFERENCES = Path(__file__).parent / "data" / "store_references.json"
# differ between two runs of the same code by design
RUN_DEPENDENT = {"block_seconds", "block_lease"}


def digest(path: str | Path) -> dict[str, str]:
    """SHA-256 of every array of the store (all groups), keyed by its path."""
    root = zarr.open_group(str(path), mode="r")
    out = {}
    for name, array in sorted(root.arrays(), key=lambda item: item[0]):
        if name in RUN_DEPENDENT:
            continue
        values = np.asarray(array[...])
        if values.dtype.kind in "OT":  # strings: their UTF-8 text
            values = np.array([str(v) for v in values.ravel()], dtype=str)
        head = f"{values.dtype.str}{values.shape}".encode()
        out[name] = hashlib.sha256(head + np.ascontiguousarray(values).tobytes()).hexdigest()
    for name in sorted(root.group_keys()):
        out |= {f"{name}/{k}": v for k, v in digest(Path(path) / name).items()}
    return out


# Small specs of what no shipped pipeline runs (the modes method, a constrained axis),
# their stores recorded from the same code as the pipelines'
EXTRA = {
    "modes_torque": 'name = "m"\nmethod = "modes"\nsystem = "bahk2013-1"\n'
    "[grid]\ntorque = [800, 1400]\n",
    "modes_ring_fixed": 'name = "r"\nmethod = "modes"\nsystem = "bahk2013-1"\n'
    "[grid]\nring_fixed = [true, false]\n",
}


def run_extra(name: str, folder: Path) -> Path:
    """The store of EXTRA[name], run in this process."""
    from survey.cli import main

    spec = folder / f"{name}.toml"
    spec.write_text(EXTRA[name])
    store = folder / f"{name}.zarr"
    argv = ["run", str(spec), "--store", str(store), "--scheduler", "synchronous"]
    assert main([*argv, "--no-progress"]) == 0, name
    return store


def reference(key: str) -> dict[str, str]:
    return json.loads(REFERENCES.read_text())[key]


def differences(key: str, path: str | Path) -> list[str]:
    """The arrays whose digest differs from the recorded one (or is missing on a side)."""
    want, have = reference(key), digest(path)
    return sorted(k for k in want.keys() | have.keys() if want.get(k) != have.get(k))


def _record() -> None:
    """Run every shipped pipeline's reduced form and record its digests and spec hashes."""
    import tempfile

    from survey.cli import main
    from survey.spec.model import load_spec
    from tests.workflows.test_pipelines import DESIGNS, PIPELINES, SPECS, _reduced

    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for path in SPECS:
            spec = Path(tmp) / path.name
            spec.write_text(_reduced(path))
            store = Path(tmp) / f"{path.stem}.zarr"
            argv = ["run", str(spec), "--store", str(store), "--scheduler", "synchronous"]
            assert main([*argv, "--no-progress"]) == 0, path
            out[f"reduced/{path.stem}"] = digest(store)
        for path in DESIGNS:
            folder = Path(tmp) / path.stem
            assert main(["design", str(path), "--out", str(folder), "--no-check"]) == 0
            out[f"design/{path.stem}"] = digest(folder / "design.zarr")
        out |= {f"extra/{n}": digest(run_extra(n, Path(tmp))) for n in EXTRA}
    out["spec_hash"] = {
        p.stem: load_spec(p).hash for p in sorted(PIPELINES.glob("*.toml")) if p in SPECS
    }
    REFERENCES.write_text(json.dumps(out, indent=1, sort_keys=True) + "\n")
    print(f"recorded {len(out) - 1} stores in {REFERENCES}", file=sys.stderr)


if __name__ == "__main__":
    _record()
