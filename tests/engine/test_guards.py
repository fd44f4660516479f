"""The checks before anything is written (survey/engine/guards.py), called directly on
hand-built cases: the point limit at its boundary, the disk guard against a stated free
space, the size estimate's lower bounds and its growth with the grid, and every store
path the guard refuses, each refusal naming the path and what was expected. The
estimate against a store's real disk usage is in tests/engine/test_input_guards.py."""

from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import pytest

from survey.engine import guards
from survey.engine.blocks import plan_blocks
from survey.engine.guards import SizeLimits, check_size, check_store_path, estimate_bytes
from survey.engine.methods import METHODS
from survey.errors import SpecError
from survey.spec.model import parse_spec


def spec_of(points: int):
    """A perturbation survey of `points` planet-mesh stiffnesses (one system each)."""
    spec = parse_spec(
        'name = "g"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n[grid]\n'
        f"sun_planet_stiffness = {{ start = 4e8, stop = 8e8, num = {points} }}\n"
    )
    return spec, METHODS[spec.method]


@pytest.fixture(scope="module")
def small():
    return spec_of(12)


def test_the_point_limit_admits_its_own_size_and_refuses_one_more(small, tmp_path):
    spec, method = small
    check_size(spec, method, tmp_path / "s.zarr", SizeLimits(max_points=spec.size))
    with pytest.raises(SpecError) as err:
        check_size(spec, method, tmp_path / "s.zarr", SizeLimits(max_points=spec.size - 1))
    message = str(err.value)
    assert f"{spec.size:,} points" in message and f"limit of {spec.size - 1:,}" in message
    assert "--max-points" in message and "--allow-large" in message


def test_allow_large_skips_both_guards(small, tmp_path, monkeypatch):
    spec, method = small
    monkeypatch.setattr(
        guards.shutil, "disk_usage", lambda path: SimpleNamespace(total=0, used=0, free=0)
    )
    check_size(spec, method, tmp_path / "s.zarr", SizeLimits(max_points=1, allow_large=True))
    with pytest.raises(SpecError, match="would need about"):
        check_size(spec, method, tmp_path / "s.zarr", SizeLimits())


def test_the_disk_guard_compares_the_estimate_with_the_free_space(small, tmp_path, monkeypatch):
    spec, method = small
    store = tmp_path / "new" / "s.zarr"  # not there yet: its nearest folder is asked
    unit = os.statvfs(tmp_path).f_frsize
    need = estimate_bytes(spec, method, block_size=unit)
    asked = []

    def disk(free):
        def usage(path):
            asked.append(path)
            return SimpleNamespace(total=2 * need, used=2 * need - free, free=free)

        return usage

    monkeypatch.setattr(guards.shutil, "disk_usage", disk(need))
    check_size(spec, method, store, SizeLimits())
    assert asked == [tmp_path]
    monkeypatch.setattr(guards.shutil, "disk_usage", disk(need - 1))
    with pytest.raises(SpecError) as err:
        check_size(spec, method, store, SizeLimits())
    assert repr(str(store)) in str(err.value) and "--store" in str(err.value)


def test_the_estimate_holds_at_least_every_chunk_in_whole_allocation_units(small):
    spec, method = small
    layout = plan_blocks(spec, method)
    outputs = method.outputs_for(spec)
    for unit in (512, 4096, 65536):
        # each output, point_status and five per-block arrays: one chunk file a block
        floor = layout.n_blocks * (len(outputs) + 6) * unit
        assert estimate_bytes(spec, method, block_size=unit) >= floor


def test_the_estimate_covers_the_raw_values_and_grows_with_the_grid():
    estimates = []
    for points in (10, 100, 1000):
        spec, method = spec_of(points)
        raw = 8 * spec.size * len(method.outputs_for(spec))  # float64 values, uncompressed
        estimate = estimate_bytes(spec, method, block_size=512)
        assert estimate >= raw
        estimates.append(estimate)
    assert estimates == sorted(estimates) and len(set(estimates)) == 3


def test_a_larger_allocation_unit_never_shrinks_the_estimate(small):
    spec, method = small
    sizes = [estimate_bytes(spec, method, block_size=u) for u in (512, 1024, 4096, 16384)]
    assert sizes == sorted(sizes)


# -- store paths -----------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["", ".", "..", "store/.."])
def test_a_path_that_names_no_folder_is_refused(name):
    with pytest.raises(SpecError, match="names the store's folder"):
        check_store_path(Path(name))


def test_the_store_name_may_be_as_long_as_its_lease_allows(tmp_path):
    limit = guards._NAME_BYTES - len(guards._LEASE_SUFFIX)
    check_store_path(tmp_path / ("s" * limit))
    with pytest.raises(SpecError) as err:
        check_store_path(tmp_path / ("s" * (limit + 1)))
    assert f"{limit + 1} bytes" in str(err.value) and f"at most {limit}" in str(err.value)
    assert guards._LEASE_SUFFIX in str(err.value)


def test_a_folder_name_may_take_the_whole_name_length(tmp_path):
    check_store_path(tmp_path / ("f" * guards._NAME_BYTES) / "s.zarr")
    with pytest.raises(SpecError, match="per path component"):
        check_store_path(tmp_path / ("f" * (guards._NAME_BYTES + 1)) / "s.zarr")


def test_name_lengths_are_counted_in_bytes(tmp_path):
    # "ü" is two bytes in UTF-8: half as many fit
    limit = guards._NAME_BYTES - len(guards._LEASE_SUFFIX)
    check_store_path(tmp_path / ("ü" * (limit // 2)))
    with pytest.raises(SpecError, match=f"{2 * (limit // 2 + 1)} bytes"):
        check_store_path(tmp_path / ("ü" * (limit // 2 + 1)))


@pytest.mark.parametrize("suffix", [".lock", ".lock.json"])
def test_a_folder_where_the_lease_goes_is_refused(tmp_path, suffix):
    (tmp_path / f"s.zarr{suffix}").mkdir()
    with pytest.raises(SpecError, match="lease path .* is a folder"):
        check_store_path(tmp_path / "s.zarr")


def test_a_store_under_a_file_is_refused(tmp_path):
    (tmp_path / "plain").write_text("not a folder")
    with pytest.raises(SpecError, match="which is a file"):
        check_store_path(tmp_path / "plain" / "deeper" / "s.zarr")


@pytest.mark.skipif(
    not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root may write any folder"
)
def test_a_folder_that_cannot_be_written_is_refused(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    try:
        with pytest.raises(SpecError, match="is not writable"):
            check_store_path(locked / "s.zarr")
    finally:
        locked.chmod(0o700)


def test_a_folder_that_cannot_be_written_is_refused_as_access_says(tmp_path, monkeypatch):
    # the guard asks os.access; as root every folder is writable, so ask for a refusal
    monkeypatch.setattr(guards.os, "access", lambda path, mode: False)
    with pytest.raises(SpecError, match="is not writable"):
        check_store_path(tmp_path / "s.zarr")
