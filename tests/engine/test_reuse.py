"""`survey run NEW --reuse OLD`: points whose complete inputs equal done points of OLD
are copied, only the rest is computed, and the store equals a fresh run bit for bit
(docs/cli.md, --reuse)."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import zarr

from survey.cli import main
from survey.engine.methods.perturbation import PerturbationMethod
from survey.engine.methods.timedomain import TimeDomainMethod
from survey.engine.run import run_survey
from survey.engine.store.format import POINT_FAILED
from tests.engine_helpers import assert_same_store, run_here, write

PERTURBATION = """\
name = "{name}"
method = "perturbation"
system = "bahk2013-1"
stiffness_model = "fourier"
[parameters]
damping_ratio = 0.03
[grid]
sun_tpm_start = {starts}
sun_tpm_amount = {{ start = "0 um", stop = "{stop} um", num = {num} }}
mode = [1, 2]
"""


def perturbation(tmp_path, name, stop=140, num=141, starts='["28 deg", "30 deg"]'):
    text = PERTURBATION.format(name=name, stop=stop, num=num, starts=starts)
    return write(tmp_path / f"{name}.toml", text)


@pytest.fixture
def counted(monkeypatch):
    """Points each method evaluates in this process: {method name: points}."""
    seen = {}
    for cls in (PerturbationMethod, TimeDomainMethod):
        original = cls.compute_group

        def compute_group(self, spec, system, method_values, arrays, original=original):
            shape = np.broadcast_shapes(*(np.shape(a) for a in arrays.values()))
            seen[self.name] = seen.get(self.name, 0) + int(np.prod(shape))
            return original(self, spec, system, method_values, arrays)

        monkeypatch.setattr(cls, "compute_group", compute_group)
    return seen


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """(folder, OLD store, FRESH store) of the 40 um, 5 amount survey, written once: OLD
    named "old", FRESH the same grid named "new" computed without reuse. A test that
    damages OLD copies it first (`copy_old`)."""
    folder = tmp_path_factory.mktemp("small")
    old, fresh = folder / "old.zarr", folder / "fresh.zarr"
    assert run_here(perturbation(folder, "old", 40, 5), old) == 0
    assert run_here(perturbation(folder, "new", 40, 5), fresh) == 0
    return folder, old, fresh


def copy_old(small, tmp_path):
    """A copy of the shared OLD store in this test's folder, free to damage."""
    shutil.copytree(small[1], tmp_path / "old.zarr")
    return tmp_path / "old.zarr"


def last_run(store) -> dict:
    return json.loads(zarr.open_group(store, mode="r").attrs["runs"])[-1]


def test_extending_the_amount_grid_computes_only_the_new_points(tmp_path, counted):
    old = tmp_path / "old.zarr"
    assert run_here(perturbation(tmp_path, "old"), old) == 0
    # New amounts (141-200 um) and a new start (35 deg) around the old 0-140 um grid.
    spec = perturbation(tmp_path, "new", 200, 201, '["28 deg", "30 deg", "35 deg"]')
    counted.clear()
    summary = run_survey(spec, tmp_path / "new.zarr", "synchronous", progress=False, reuse=old)
    reused, total = 141 * 2 * 2, 201 * 3 * 2
    assert summary.reused_points == reused
    assert counted["perturbation"] == total - reused, "only the new points are computed"
    assert last_run(tmp_path / "new.zarr")["reused"]["points"] == reused
    assert last_run(tmp_path / "new.zarr")["reused"]["store"] == str(old.resolve())
    counted.clear()
    assert run_here(spec, tmp_path / "fresh.zarr") == 0
    assert counted["perturbation"] == total
    assert_same_store(tmp_path / "new.zarr", tmp_path / "fresh.zarr")


def test_a_grid_axis_may_become_a_fixed_value_and_systems_match_by_content(tmp_path):
    """OLD surveys two torques over one system; NEW fixes one torque over two systems:
    the points of system 1 at that torque are copied, system 2 is computed."""
    old = write(
        tmp_path / "old.toml",
        PERTURBATION.format(name="old", stop=100, num=11, starts='["30 deg"]').replace(
            "mode = [1, 2]", "mode = [1, 2]\ntorque = [400.0, 500.0]"
        ),
    )
    assert run_here(old, tmp_path / "old.zarr") == 0
    text = (
        PERTURBATION.format(name="new", stop=100, num=11, starts='["30 deg"]')
        .replace('system = "bahk2013-1"\n', "")
        .replace("[grid]\n", '[grid]\nsystem = ["bahk2013-1", "bahk2013-2"]\n')
        .replace("damping_ratio = 0.03", "damping_ratio = 0.03\ntorque = 500.0")
    )
    new = write(tmp_path / "new.toml", text)
    summary = run_survey(
        new, tmp_path / "new.zarr", "synchronous", progress=False, reuse=tmp_path / "old.zarr"
    )
    assert summary.reused_points == 11 * 2  # system 1, torque 500: every amount and mode
    assert run_here(write(tmp_path / "fresh.toml", text), tmp_path / "fresh.zarr") == 0
    assert_same_store(tmp_path / "new.zarr", tmp_path / "fresh.zarr")


def _as_written(group, name: str) -> None:
    """Record the checksum of array `name` of a one-block store as its run would have,
    so that a value set here reads as written by the run, not as damage."""
    from survey.engine.store.format import chunk_checksum, chunk_key

    array, record = group[name], group["block_checksum"]
    key = chunk_key((slice(0, None),) * array.ndim, array.chunks, array.ndim)
    row = record[0]
    row[record.attrs["arrays"].split().index(name)] = chunk_checksum(
        name, key, group.attrs["spec_hash"], array[...]
    )
    record[0] = row


def test_points_not_done_in_the_old_store_are_computed(tmp_path, counted, small):
    """A failed point and a damaged chunk of OLD: those groups are computed again."""
    old = copy_old(small, tmp_path)
    group = zarr.open_group(old, mode="r+")
    status = group["point_status"]
    status[0, 2, 0] = POINT_FAILED  # start 28 deg, amount 20 um, mode 1
    _as_written(group, "point_status")
    spec = perturbation(tmp_path, "new", 40, 5)
    counted.clear()
    summary = run_survey(spec, tmp_path / "new.zarr", "synchronous", progress=False, reuse=old)
    # mode is the group axis: the group (mode 1) with a failed point is computed whole.
    assert summary.reused_points == 2 * 5
    assert counted["perturbation"] == 2 * 5
    assert_same_store(tmp_path / "new.zarr", small[2])
    # A damaged data chunk (its checksum fails): nothing is copied from it, it is computed.
    chunk = next(p for p in (old / "sun_rotation_peak" / "c").rglob("*") if p.is_file())
    chunk.write_bytes(bytes([chunk.read_bytes()[0] ^ 0xFF]) + chunk.read_bytes()[1:])
    summary = run_survey(
        spec, tmp_path / "again.zarr", "synchronous", progress=False, reuse=old, overwrite=True
    )
    assert summary.reused_points == 0 and summary.ok
    assert_same_store(tmp_path / "again.zarr", tmp_path / "new.zarr")


SWEEP = """\
name = "{name}"
method = "timedomain"
system = "bahk2013-1"
[parameters]
cycles = 10
record_cycles = 3
segment_points = 4
[grid]
damping_ratio = {damping}
mesh_frequency = {{ start = 2100.0, stop = 1700.0, num = {num} }}
"""


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_time_domain_sweeps_are_reused_whole_and_only_with_the_same_history(tmp_path, counted):
    old = tmp_path / "old.zarr"
    assert (
        run_here(
            write(tmp_path / "o.toml", SWEEP.format(name="o", damping=[0.04, 0.05], num=10)), old
        )
        == 0
    )
    new = write(tmp_path / "n.toml", SWEEP.format(name="n", damping=[0.05, 0.06], num=10))
    counted.clear()
    summary = run_survey(new, tmp_path / "n.zarr", "synchronous", progress=False, reuse=old)
    assert summary.reused_points == 10  # the 0.05 sweep, all three of its segments
    assert counted["timedomain"] == 10
    assert run_here(new, tmp_path / "fresh.zarr") == 0
    assert_same_store(tmp_path / "n.zarr", tmp_path / "fresh.zarr")
    # The same first frequencies in a sweep of another length: a different history.
    longer = write(tmp_path / "l.toml", SWEEP.format(name="l", damping=[0.05], num=11))
    summary = run_survey(longer, tmp_path / "l.zarr", "synchronous", progress=False, reuse=old)
    assert summary.reused_points == 0
    assert "no point has the same inputs" in last_run(tmp_path / "l.zarr")["reused"]["reason"]
    # Cut into other segments (one block per sweep): the same history, reused.
    uncut = SWEEP.format(name="u", damping=[0.05, 0.06], num=10).replace("= 4", "= 50")
    uncut = write(tmp_path / "u.toml", uncut)
    summary = run_survey(uncut, tmp_path / "u.zarr", "synchronous", progress=False, reuse=old)
    assert summary.reused_points == 10
    assert run_here(uncut, tmp_path / "u-fresh.zarr") == 0
    assert_same_store(tmp_path / "u.zarr", tmp_path / "u-fresh.zarr")


def test_reuse_on_the_local_dask_cluster(tmp_path, small):
    """The plan travels with each task to worker processes."""
    old = copy_old(small, tmp_path)
    spec = perturbation(tmp_path, "new", 80, 9)
    summary = run_survey(
        spec, tmp_path / "new.zarr", "local", workers=2, progress=False, reuse=old
    )
    assert summary.reused_points == 5 * 2 * 2 and summary.ok
    assert run_here(spec, tmp_path / "fresh.zarr") == 0
    assert_same_store(tmp_path / "new.zarr", tmp_path / "fresh.zarr")


@pytest.mark.parametrize(
    "target, expected",
    [
        ("missing.zarr", "does not exist: expected a store written by `survey run`"),
        ("folder", "is not a complete gear-survey store"),
        ("new.zarr", "is the store being written"),
    ],
)
def test_a_bad_reuse_store_exits_2_and_writes_nothing(tmp_path, capsys, target, expected):
    (tmp_path / "folder").mkdir()
    spec = perturbation(tmp_path, "new", 40, 5)
    assert run_here(spec, tmp_path / "new.zarr", "--reuse", str(tmp_path / target)) == 2
    assert expected in capsys.readouterr().err
    assert not (tmp_path / "new.zarr").exists()


def test_another_method_reuses_nothing_and_says_why(tmp_path, capsys):
    old = write(tmp_path / "m.toml", 'name = "m"\nmethod = "modes"\nsystem = "bahk2013-1"\n')
    assert run_here(old, tmp_path / "m.zarr") == 0
    spec = perturbation(tmp_path, "new", 40, 5)
    assert run_here(spec, tmp_path / "new.zarr", "--reuse", str(tmp_path / "m.zarr")) == 0
    err = capsys.readouterr().err
    assert "nothing reusable (its method is 'modes', here 'perturbation')" in err
    assert "0 points reused" in err


def test_survey_run_reuses_from_python(tmp_path, monkeypatch):
    """survey.run(dict, reuse=OLD): the same copy, and run_summary says how many."""
    import survey

    monkeypatch.chdir(tmp_path)

    def spec(num):
        amounts = {"start": "0 um", "stop": f"{5 * (num - 1)} um", "num": num}
        return {
            "name": f"api{num}",
            "method": "perturbation",
            "system": "bahk2013-1",
            "grid": {"sun_tpm_amount": amounts, "mode": [1, 2]},
        }

    survey.run(spec(29), progress=False)
    wider = survey.run(spec(41), reuse="store/api29.zarr", progress=False)
    assert json.loads(wider.attrs["run_summary"])["reused_points"] == 29 * 2
    fresh = survey.run(spec(41), store="fresh.zarr", progress=False)
    assert json.loads(fresh.attrs["run_summary"])["reused_points"] == 0
    assert_same_store(tmp_path / "store" / "api41.zarr", tmp_path / "fresh.zarr")


def test_a_zero_amount_matches_between_an_axis_and_a_fixed_or_default_value(tmp_path):
    """0.0 is a value like any other (its bytes are all zero)."""
    old = write(
        tmp_path / "old.toml", PERTURBATION.format(name="old", stop=20, num=2, starts='["30 deg"]')
    )
    assert run_here(old, tmp_path / "old.zarr") == 0
    fixed = (
        PERTURBATION.format(name="fixed", stop=20, num=2, starts='["30 deg"]')
        .replace('sun_tpm_amount = { start = "0 um", stop = "20 um", num = 2 }\n', "")
        .replace("damping_ratio = 0.03", 'damping_ratio = 0.03\nsun_tpm_amount = "0 um"')
    )
    fixed = write(tmp_path / "fixed.toml", fixed)
    summary = run_survey(
        fixed, tmp_path / "f.zarr", "synchronous", progress=False, reuse=tmp_path / "old.zarr"
    )
    assert summary.reused_points == 2  # amount 0 at both modes
    # and the other way round: an axis over a store whose amount was the default 0
    default = write(
        tmp_path / "default.toml",
        fixed.read_text().replace('\nsun_tpm_amount = "0 um"', "").replace('"fixed"', '"default"'),
    )
    assert run_here(default, tmp_path / "default.zarr") == 0
    summary = run_survey(
        old, tmp_path / "o2.zarr", "synchronous", progress=False, reuse=tmp_path / "default.zarr"
    )
    assert summary.reused_points == 2
    assert_same_store(tmp_path / "o2.zarr", tmp_path / "old.zarr")


def test_a_missing_chunk_of_the_old_store_is_computed_not_copied_as_nan(tmp_path, small):
    old = copy_old(small, tmp_path)
    shutil.rmtree(old / "sun_rotation_peak" / "c")  # zarr would read its fill value, NaN
    spec = perturbation(tmp_path, "new", 40, 5)
    summary = run_survey(spec, tmp_path / "new.zarr", "synchronous", progress=False, reuse=old)
    assert summary.reused_points == 0 and summary.ok
    assert_same_store(tmp_path / "new.zarr", small[2])


STIFFNESS = """\
name = "{name}"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_planet_stiffness = { start = 4e8, stop = 8e8, num = 200 }
sun_tpm_amount = [0.0, 20e-6]
"""


# nightly: two runs of 400 points in many blocks; by default a chunk whose checksum (of
# its key and values) fails is computed, not copied (test_points_not_done_...), and
# verify finds a chunk copied over its neighbour (test_store_verify.py)
@pytest.mark.slow
def test_a_chunk_of_the_old_store_in_the_wrong_place_is_computed_not_copied(tmp_path):
    old = tmp_path / "old.zarr"
    assert run_here(write(tmp_path / "old.toml", STIFFNESS.replace("{name}", "old")), old) == 0
    chunks = sorted(p for p in (old / "sun_rotation_peak" / "c").rglob("*") if p.is_file())
    assert len(chunks) >= 2  # blocks along the stiffness (a per-system axis)
    shutil.copy(chunks[0], chunks[1])  # a valid chunk, read as numbers of other points
    spec = write(tmp_path / "new.toml", STIFFNESS.replace("{name}", "new"))
    summary = run_survey(spec, tmp_path / "new.zarr", "synchronous", progress=False, reuse=old)
    chunk = zarr.open_group(old, mode="r").attrs["block_chunks"][0]
    in_block_1 = (min(2 * chunk, 200) - chunk) * 2  # stiffness values x amounts
    assert summary.reused_points == 400 - in_block_1 and summary.ok  # the intact blocks
    assert run_here(spec, tmp_path / "fresh.zarr") == 0
    assert_same_store(tmp_path / "new.zarr", tmp_path / "fresh.zarr")


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_segmented_sweeps_copy_only_from_the_same_segments_and_stay_verifiable(tmp_path):
    """Cut at other points, OLD has no end state for NEW's segments: computed. Cut at
    the same points with a damaged later segment in OLD: the first segments are copied
    with their end states and the damaged one continues from them."""
    old = tmp_path / "old.zarr"
    text = SWEEP.format(name="o", damping=[0.05], num=10)
    assert run_here(write(tmp_path / "o.toml", text), old) == 0
    other = write(tmp_path / "other.toml", text.replace("= 4", "= 3").replace('"o"', '"x"'))
    summary = run_survey(other, tmp_path / "x.zarr", "synchronous", progress=False, reuse=old)
    assert summary.reused_points == 0 and summary.ok
    assert run_here(other, tmp_path / "x-fresh.zarr") == 0
    assert_same_store(tmp_path / "x.zarr", tmp_path / "x-fresh.zarr")
    chunk = old / "sun_rotation_rms" / "c" / "0" / "2"  # the last of three segments
    chunk.write_bytes(bytes([chunk.read_bytes()[0] ^ 0xFF]) + chunk.read_bytes()[1:])
    same = write(tmp_path / "same.toml", text.replace('"o"', '"s"'))
    summary = run_survey(same, tmp_path / "s.zarr", "synchronous", progress=False, reuse=old)
    assert summary.reused_points == 8 and summary.ok
    assert run_here(same, tmp_path / "s-fresh.zarr") == 0
    assert_same_store(tmp_path / "s.zarr", tmp_path / "s-fresh.zarr")
    assert main(["verify", str(tmp_path / "s.zarr")]) == 0


def test_an_inline_system_matches_by_content_whatever_its_name(tmp_path):
    grid = (
        '[grid]\nsystem = ["bahk2013-1", {{ name = "{n}", base = "bahk2013-1", '
        'torque = "800 N*m" }}]\nsun_tpm_amount = ["0 um", "20 um"]\n'
    )
    head = 'name = "{name}"\nmethod = "perturbation"\nstiffness_model = "fourier"\n'
    old = write(tmp_path / "old.toml", head.format(name="old") + grid.format(n="light"))
    new = write(tmp_path / "new.toml", head.format(name="new") + grid.format(n="light2"))
    assert run_here(old, tmp_path / "old.zarr") == 0
    summary = run_survey(
        new, tmp_path / "new.zarr", "synchronous", progress=False, reuse=tmp_path / "old.zarr"
    )
    assert summary.reused_points == 4
    assert run_here(new, tmp_path / "fresh.zarr") == 0
    assert_same_store(tmp_path / "new.zarr", tmp_path / "fresh.zarr")
