"""Opening a store through the reader (survey/engine/store/read.py): `open_store`
checks the metadata, the manifest, the block records and that every chunk of a
finished block is there, and each chunk's values against its block's checksum record
as it loads, so a misplaced chunk is never returned as numbers; its values are the
stored ones. The store package is the one room that opens zarr, and analysis reads
stores through the reader alone."""

from __future__ import annotations

import ast
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import zarr

import survey
from survey.engine.store.read import open_store
from survey.engine.store.verify import verify
from survey.errors import DamagedStore
from tests.engine_helpers import run_here, write

PACKAGE = Path(survey.__file__).parent

SMALL = """\
name = "small"
method = "perturbation"
system = "bahk2013-1"

[grid]
sun_planet_stiffness = { start = 4e8, stop = 8e8, num = 330 }  # 4 blocks
sun_tpm_amount = [0.0, 20e-6, 40e-6]
mode = [1, 2]
"""


@pytest.fixture(scope="module")
def intact(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("open")
    assert run_here(write(folder / "small.toml", SMALL), folder / "small.zarr") == 0
    return folder / "small.zarr"


def _copy(intact: Path, tmp_path: Path) -> Path:
    store = tmp_path / "small.zarr"
    shutil.copytree(intact, store)
    return store


def _chunks(store: Path, name: str) -> list[Path]:
    return sorted(p for p in (store / name / "c").rglob("*") if p.is_file())


def test_the_values_open_store_gives_are_the_stored_ones(intact):
    ds = open_store(intact).load()  # NaN equals NaN here: both sides read one store
    group = zarr.open_group(intact, mode="r")
    assert ds.attrs["n_blocks"] == 4  # the layout the damage cases below rely on
    for name in ds.data_vars:
        np.testing.assert_array_equal(ds[name].values, group[name][...], err_msg=name)


def test_a_chunk_copied_over_its_neighbour_is_found_as_it_loads(intact, tmp_path):
    store = _copy(intact, tmp_path)
    # a valid chunk (its CRC-32C intact) where the next block's belongs
    shutil.copy(_chunks(store, "sun_rotation_peak")[1], _chunks(store, "sun_rotation_peak")[2])
    damaged = sorted(verify(store).blocks)
    assert len(damaged) == 1
    ds = open_store(store)
    with pytest.raises(DamagedStore, match=r"block (\d+): sun_rotation_peak") as found:
        ds["sun_rotation_peak"].load()
    assert int(re.search(r"block (\d+)", str(found.value)).group(1)) == damaged[0]
    ds["planet_rotation_peak"].load()  # an intact array of the same blocks loads


def test_a_lost_chunk_of_a_finished_block_is_refused_at_open(intact, tmp_path):
    store = _copy(intact, tmp_path)
    _chunks(store, "planet_rotation_peak")[3].unlink()  # zarr would read it as NaN
    with pytest.raises(DamagedStore, match="planet_rotation_peak: missing chunk"):
        open_store(store)
    with pytest.raises(DamagedStore, match="missing chunk"):
        open_store(store, whole=True)


def _imports(path: Path) -> set[str]:
    """Dotted names of the modules `path` imports (relative ones resolved)."""
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = parts[: len(parts) - node.level] if node.level else []
            found.add(".".join(base + ([node.module] if node.module else [])))
    return found


def _opens_zarr(path: Path) -> bool:
    """Whether module `path` imports zarr or reads or writes zarr through xarray."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    calls = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)}
    return "zarr" in _imports(path) or bool(calls & {"open_zarr", "to_zarr"})


def test_only_the_store_package_opens_zarr():
    opening = {str(p.relative_to(PACKAGE)) for p in PACKAGE.rglob("*.py") if _opens_zarr(p)}
    assert "engine/store/write.py" in opening  # the check sees imports at all
    # run.py reads the names of a store's arrays itself (examine_store), its one zarr read
    outside = {p for p in opening if not p.startswith("engine/store/")} - {"engine/run.py"}
    assert outside == set()


def test_analysis_reads_stores_through_the_reader_alone():
    engine = {
        name
        for p in (PACKAGE / "analysis").rglob("*.py")
        for name in _imports(p)
        if name.startswith("survey.engine")
    }
    assert "survey.engine.store.read" in engine
    # the output schema is a declaration, as survey/gears/schema.py is
    assert engine <= {"survey.engine.store.read", "survey.engine.outputs"}
