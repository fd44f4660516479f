"""Chunks bound to their place (survey/engine/store/verify.py): a valid chunk moved, copied
from a store of another spec, replaced by a folder or by NaN, a lost array, an array
of another dtype or units and a block written under a foreign lease are damage that
verify finds and repair recomputes bit for bit; pending blocks are pending; the NaN
padding of a smaller system is not damage; report, open_store and the Python API
refuse a damaged store."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import zarr

import survey
from survey.cli import main
from survey.engine.store.verify import verify
from survey.errors import DamagedStore
from tests.engine_helpers import assert_same_store, run_here, write

SMALL = """\
name = "small"
method = "perturbation"
system = "bahk2013-1"

[grid]
sun_planet_stiffness = {{ start = 4e8, stop = 8e8, num = 330 }}  # 4 blocks
sun_tpm_amount = [0.0, {amount}, 40e-6]
mode = [1, 2]
"""
# Two systems of 3 and 6 planets: the per-planet outputs of system 1 are NaN for planets
# 4-6 at points whose status is ok.
PADDED = """\
name = "padded"
method = "static"

[grid]
system = ["bahk2013-1", "bahk2013-2"]
torque = ["500 N m", "1000 N m"]
"""


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    """(spec, intact store)."""
    folder = tmp_path_factory.mktemp("verify")
    spec = write(folder / "small.toml", SMALL.format(amount="20e-6"))
    assert run_here(spec, folder / "small.zarr") == 0
    return spec, folder / "small.zarr"


@pytest.fixture(scope="module")
def other(tmp_path_factory):
    """A store of another spec with the same layout."""
    folder = tmp_path_factory.mktemp("other")
    spec = write(folder / "other.toml", SMALL.format(amount="30e-6"))
    assert run_here(spec, folder / "other.zarr") == 0
    return folder / "other.zarr"


def _copy(stores, tmp_path) -> Path:
    store = tmp_path / "small.zarr"
    shutil.copytree(stores[1], store)
    return store


def _chunks(store: Path, name: str) -> list[Path]:
    return sorted(p for p in (store / name / "c").rglob("*") if p.is_file())


def _nan_region(store: Path) -> None:
    # through zarr: a valid chunk with an intact CRC-32C, holding NaN at done points
    array = zarr.open_array(store / "sun_rotation_peak", mode="r+")
    array[0:10] = np.nan


def _folder(chunk: Path) -> None:
    chunk.unlink()
    chunk.mkdir()


def _units(store: Path) -> None:
    meta = json.loads((store / "natural_frequency" / "zarr.json").read_text())
    meta["attributes"]["units"] = "rad/s"
    (store / "natural_frequency" / "zarr.json").write_text(json.dumps(meta))


# Each case takes 5-12 s on a loaded machine: the nightly run (-m slow) runs all of
# them, the default run the first.
_NIGHTLY = pytest.mark.slow
DAMAGE = {
    # verify said "intact" for each of them before chunks were bound to their place
    "chunk copied over its neighbour": lambda s, o: shutil.copy(
        _chunks(s, "sun_rotation_peak")[1], _chunks(s, "sun_rotation_peak")[2]
    ),
    "chunk pasted from a store of another spec": lambda s, o: shutil.copy(
        _chunks(o, "planet_rotation_peak")[1], _chunks(s, "planet_rotation_peak")[1]
    ),
    "chunk replaced by a folder": lambda s, o: _folder(_chunks(s, "natural_frequency")[3]),
    "whole array folder deleted": lambda s, o: shutil.rmtree(s / "planet_translation_peak"),
    "NaN written at done points with a valid CRC": lambda s, o: _nan_region(s),
    "units changed": lambda s, o: _units(s),
}


@pytest.mark.parametrize(
    "case",
    [
        c
        if c in ("chunk copied over its neighbour", "whole array folder deleted")
        else pytest.param(c, marks=_NIGHTLY)
        for c in DAMAGE
    ],
)
def test_misplaced_or_missing_data_is_found_and_repaired_bit_for_bit(
    tmp_path, capsys, request, stores, case
):
    spec, reference = stores
    store = _copy(stores, tmp_path)
    DAMAGE[case](store, request.getfixturevalue("other") if "another spec" in case else None)
    capsys.readouterr()
    assert main(["verify", str(store)]) == 1
    out = capsys.readouterr().out
    assert "damaged" in out and "intact" not in out, out
    with pytest.raises(DamagedStore, match="survey verify"):
        survey.open_store(store).load()  # a misplaced chunk is found as it is read
    assert main(["report", str(store), "--out", str(tmp_path / "report")]) == 2
    assert "is damaged" in capsys.readouterr().err
    assert main(["verify", str(store), "--repair"]) == 0
    assert run_here(spec, store) == 0
    assert main(["verify", str(store)]) == 0
    assert_same_store(store, reference)


SWEEP = """\
name = "sweep"
method = "timedomain"
system = "bahk2013-1"
[parameters]
damping_ratio = 0.05
cycles = 20
record_cycles = 5
segment_points = 8
[grid]
mesh_frequency = { start = 2100.0, stop = 1500.0, num = 32 }
"""


def test_a_swapped_sweep_state_and_a_bit_flip_repair_into_the_uninterrupted_sweep(tmp_path):
    spec = write(tmp_path / "sweep.toml", SWEEP)
    reference, store = tmp_path / "reference.zarr", tmp_path / "sweep.zarr"
    assert run_here(spec, reference) == 0
    shutil.copytree(reference, store)
    # the end state of segment 1 where segment 2's belongs, and a flipped byte in
    # segment 3: before, only segment 3 was recomputed, from the wrong state
    states = _chunks(store, "sweep_state")
    shutil.copy(states[1], states[2])
    cycles = _chunks(store, "cycles_used")[3]
    data = bytearray(cycles.read_bytes())
    data[len(data) // 2] ^= 0xFF
    cycles.write_bytes(bytes(data))
    assert sorted(verify(store).blocks) == [2, 3]
    assert main(["verify", str(store), "--repair"]) == 0
    assert run_here(spec, store) == 0
    assert_same_store(store, reference)


def test_a_block_written_under_a_foreign_lease_is_found(tmp_path, stores):
    from survey.engine.blocks import BlockLayout
    from survey.engine.lock import StoreLock
    from survey.engine.methods import METHODS
    from survey.engine.store.format import BLOCK_DONE
    from survey.engine.store.write import write_block
    from survey.spec.model import load_spec

    spec = load_spec(stores[0])
    store = _copy(stores, tmp_path)
    attrs = zarr.open_group(store, mode="r").attrs
    layout = BlockLayout(tuple(spec.grid), spec.shape, tuple(attrs["block_chunks"]))
    values = {a: v[s] for (a, v), s in zip(spec.grid.items(), layout.region(1), strict=True)}
    result = METHODS[spec.method].compute(spec, values, None)
    # a task of another run whose fence passed just before this store was taken over
    with StoreLock(store) as orphan:
        assert str(orphan.generation) not in attrs["lease_generations"].split()
        write_block(store, layout, 1, result, BLOCK_DONE, "", 0.1, lease=orphan.fence)
    damage = verify(store)
    assert list(damage.blocks) == [1]
    assert "not one of this store's" in damage.blocks[1][0]


def test_pending_blocks_are_pending_and_a_plain_rerun_is_advised(tmp_path, capsys, stores):
    spec, reference = stores
    store = _copy(stores, tmp_path)
    group = zarr.open_group(store, mode="r+")
    group["block_status"][2:] = np.int8(0)  # as if interrupted after two blocks
    for name in ("sun_rotation_peak", "block_error", "block_checksum"):
        for chunk in _chunks(store, name)[2:]:
            chunk.unlink()  # never written by the interrupted run
    capsys.readouterr()
    assert main(["verify", str(store)]) == 0
    out = capsys.readouterr().out
    assert "intact: 2 finished blocks checked; 2 blocks pending" in out, out
    assert "--overwrite" not in out and "damaged" not in out
    assert main(["verify", str(store), "--repair"]) == 0
    assert "--overwrite" not in capsys.readouterr().out
    assert run_here(spec, store) == 0
    assert_same_store(store, reference)


def test_the_nan_padding_of_a_smaller_system_is_not_damage(tmp_path, capsys):
    spec = write(tmp_path / "padded.toml", PADDED)
    store = tmp_path / "padded.zarr"
    assert run_here(spec, store) == 0
    ds = survey.open_store(store)
    padded = ds["planet_bearing_load_mean"].sel(system="bahk2013-1")
    assert (ds["point_status"] == 1).all()
    assert np.isnan(padded.sel(planet=[4, 5, 6])).all()  # the padding is there...
    assert np.isfinite(padded.sel(planet=[1, 2, 3])).all()
    capsys.readouterr()
    assert main(["verify", str(store)]) == 0  # ...and it is not damage
    assert "intact" in capsys.readouterr().out
