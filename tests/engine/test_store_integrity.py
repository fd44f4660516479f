"""A store that cannot be silently wrong: one writer per store, checksums and
complete chunks found by `survey verify`, repair that restores a bit-identical
store, size guards, and bad input that exits 2 with nothing written."""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import zarr

from survey.cli import main
from tests.engine_helpers import (
    assert_same_store,
    cli,
    kill_after_blocks,
    run_here,
    start_run,
    values_equal,
    write,
)

# Blocks of about 1.5 s per 800 values (sun_planet_stiffness is a per-system axis). The
# concurrent-runs test takes 4800 values (about 15 s): far longer than the few seconds
# by which two processes started together may reach the lock apart on a loaded machine.
SLOW = """\
name = "{name}"
method = "perturbation"
system = "bahk2013-1"

[grid]
sun_planet_stiffness = {{ start = 4e8, stop = 8e8, num = {num} }}
sun_tpm_amount = [0.0, {amount}]
"""
SMALL = """\
name = "small"
method = "perturbation"
system = "bahk2013-1"

[grid]
sun_planet_stiffness = { start = 4e8, stop = 8e8, num = 400 }
sun_tpm_amount = [0.0, 20e-6, 40e-6]
mode = [1, 2]
"""


# -- one writer per store -------------------------------------------------------------------
@pytest.mark.slow  # nightly: the lease's hand-over is checked in tests/engine/test_lock.py
@pytest.mark.parametrize(
    "same",
    [
        False,
        # about 35 s; the lease race is the same for both, so the default run keeps one
        # and the nightly run (-m slow) both
        pytest.param(True, marks=pytest.mark.slow),
    ],
    ids=["different specs", "same spec"],
)
def test_two_runs_started_together_exactly_one_runs(tmp_path, same):
    a = write(tmp_path / "a.toml", SLOW.format(name="a", amount="20e-6", num=4800))
    b = write(
        tmp_path / "b.toml", SLOW.format(name="a" if same else "b", amount="30e-6", num=4800)
    )
    if same:
        b = a
    store = tmp_path / "shared.zarr"
    runs = [start_run(a, store, tmp_path), start_run(b, store, tmp_path)]
    outcomes = [(p.wait(timeout=300), p.stderr.read()) for p in runs]
    for p in runs:
        p.stdout.close()
        p.stderr.close()
    codes = sorted(code for code, _ in outcomes)
    assert codes == [0, 2], outcomes
    refused = next(err for code, err in outcomes if code == 2)
    assert "in use by another run" in refused and "PID" in refused
    assert "Traceback" not in refused
    winner = [a, b][[code for code, _ in outcomes].index(0)]
    alone = tmp_path / "alone.zarr"
    assert run_here(winner, alone) == 0
    assert_same_store(store, alone)
    assert not (tmp_path / "shared.zarr.lock").exists()  # released at the end


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_a_stale_lock_of_a_killed_run_is_taken_over_with_a_message(tmp_path):
    spec = write(tmp_path / "a.toml", SLOW.format(name="a", amount="20e-6", num=1600))
    store = tmp_path / "a.zarr"
    run = start_run(spec, store, tmp_path)
    deadline = time.time() + 120
    while not (tmp_path / "a.zarr.lock").exists() and time.time() < deadline:
        time.sleep(0.1)
    assert main(["status", str(store)]) in (0, 2)  # may still be the template
    run.kill()
    run.wait()
    run.stdout.close()
    run.stderr.close()
    result = cli(
        ["run", spec, "--store", store, "--scheduler", "synchronous", "--no-progress"],
        tmp_path,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    assert "taking over the stale lock" in result.stderr
    fresh = tmp_path / "fresh.zarr"
    assert run_here(spec, fresh) == 0
    assert_same_store(store, fresh)


# -- damage is found and repaired -----------------------------------------------------------
def _chunk(store: Path, name: str) -> Path:
    return next(p for p in sorted((store / name / "c").rglob("*")) if p.is_file())


DAMAGE = {
    "deleted data chunk": lambda s: _chunk(s, "sun_rotation_peak").unlink(),
    "truncated data chunk": lambda s: _chunk(s, "planet_rotation_peak").write_bytes(
        _chunk(s, "planet_rotation_peak").read_bytes()[:-7]
    ),
    "flipped byte in a data chunk": lambda s: _flip(_chunk(s, "natural_frequency")),
    "truncated array zarr.json": lambda s: (s / "sun_rotation_peak" / "zarr.json").write_text(
        (s / "sun_rotation_peak" / "zarr.json").read_text()[:80]
    ),
    "deleted point_status chunk": lambda s: _chunk(s, "point_status").unlink(),
    "flipped byte in a block_status chunk": lambda s: _flip(_chunk(s, "block_status")),
}


def _flip(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    path.write_bytes(bytes(data))


@pytest.fixture(scope="module")
def intact(tmp_path_factory):
    folder = tmp_path_factory.mktemp("intact")
    spec = write(folder / "small.toml", SMALL)
    store = folder / "small.zarr"
    assert run_here(spec, store) == 0
    return spec, store


@pytest.mark.parametrize("case", list(DAMAGE))
def test_damage_is_found_and_repair_restores_the_store(tmp_path, capsys, intact, case):
    spec, reference = intact
    store = tmp_path / "small.zarr"
    shutil.copytree(reference, store)
    assert main(["verify", str(store)]) == 0
    DAMAGE[case](store)
    capsys.readouterr()
    assert main(["verify", str(store)]) == 1
    assert "damaged" in capsys.readouterr().out
    if "zarr.json" in case:  # a run refuses damaged metadata and says how to recover
        assert run_here(spec, store) == 2
        assert "survey verify" in capsys.readouterr().err
    assert main(["verify", str(store), "--repair"]) == 0
    assert run_here(spec, store) == 0
    assert main(["verify", str(store)]) == 0
    assert_same_store(store, reference)


def test_a_lost_commit_mark_makes_its_block_pending_and_a_rerun_restores_it(
    tmp_path, capsys, intact
):
    spec, reference = intact
    store = tmp_path / "small.zarr"
    shutil.copytree(reference, store)
    _chunk(store, "block_status").unlink()  # as if never committed: the block is pending
    capsys.readouterr()
    assert main(["verify", str(store)]) == 0
    assert "1 blocks pending" in capsys.readouterr().out
    assert run_here(spec, store) == 0
    assert main(["verify", str(store)]) == 0
    assert_same_store(store, reference)


def test_damaged_root_metadata_is_recognised_but_never_deleted(tmp_path, intact, capsys):
    # Without its root attrs nothing says that gear-survey wrote the folder (one can
    # look like a store), so even --overwrite keeps it and says why.
    spec, reference = intact
    store = tmp_path / "small.zarr"
    shutil.copytree(reference, store)
    (store / "zarr.json").write_text("{")
    before = sorted(p.relative_to(store) for p in store.rglob("*"))
    for extra in ([], ["--overwrite"]):
        capsys.readouterr()
        assert run_here(spec, store, *extra) == 2
        assert "root metadata (zarr.json) is damaged" in capsys.readouterr().err
    assert sorted(p.relative_to(store) for p in store.rglob("*")) == before


# -- size guards and bad input --------------------------------------------------------------
HUGE = """\
name = "huge"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_tpm_amount = { start = 0.0, stop = 1e-4, num = 100000 }
sun_tpm_start = { start = "29 deg", stop = "37 deg", num = 100000 }
"""
ONE_BAD_VALUE = (
    'name = "bad"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
    "[parameters]\ndamping_ratio = 2.0\n"
)


def test_a_1e10_point_spec_is_refused_about_as_fast_as_one_bad_value(
    tmp_path, capsys, monkeypatch
):
    huge, bad = write(tmp_path / "huge.toml", HUGE), write(tmp_path / "bad.toml", ONE_BAD_VALUE)
    monkeypatch.chdir(tmp_path)  # restored after the test: later tests read relative paths
    timings = {}
    for name, spec in (("bad", bad), ("huge", huge), ("bad2", bad), ("huge2", huge)):
        clock = time.perf_counter()
        assert main(["run", str(spec), "--no-progress"]) == 2
        timings[name] = time.perf_counter() - clock
    err = capsys.readouterr().err
    assert "10,000,000,000 points" in err and "--max-points" in err
    assert not (tmp_path / "store").exists()
    # Both are refused after reading the spec; the two 1e5-value axes are checked in array
    # operations. Ratio of the faster of two runs each (this machine: about 2.5).
    ratio = min(timings["huge"], timings["huge2"]) / min(timings["bad"], timings["bad2"])
    assert ratio < 20, timings


BAD_INPUTS = {
    "a name too long for the file system": (
        f'name = "{"n" * 300}"\nmethod = "modes"\nsystem = "bahk2013-1"\n',
        "'name'",
    ),
    "NaN relief start": (
        'name = "t"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
        "[parameters]\nsun_tpm_start = nan\n",
        "not NaN",
    ),
    "NaN in a grid": (
        'name = "t"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
        "[grid]\nring_tpm_start = [nan, 0.3]\n",
        "not NaN",
    ),
    "an axis of 1e12 values": (
        'name = "t"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
        "[grid]\nsun_tpm_amount = { start = 0.0, stop = 1e-4, num = 1000000000000 }\n",
        "too large",
    ),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_exits_2_with_nothing_written(tmp_path, monkeypatch, capsys, case):
    # in this process: the exit code of a real process is checked in test_engine_resume.py
    monkeypatch.chdir(tmp_path)
    text, expected = BAD_INPUTS[case]
    spec = write(tmp_path / "spec.toml", text)
    assert main(["run", str(spec), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert expected in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]


def test_non_utf8_spec_and_store_under_a_file_are_bad_input(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "latin1.toml").write_bytes('name = "caf\xe9"\n'.encode("latin-1"))
    assert main(["run", "latin1.toml"]) == 2
    assert "UTF-8" in capsys.readouterr().err
    write(tmp_path / "small.toml", SMALL)
    write(tmp_path / "afile", "x")
    assert main(["run", "small.toml", "--store", "afile/sub/x.zarr"]) == 2
    err = capsys.readouterr().err
    assert "is a file" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "latin1.toml", "small.toml"]


def test_suite_with_two_specs_of_one_name_is_refused_before_anything_runs(
    tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "a.toml", SMALL)
    write(tmp_path / "b.toml", SMALL.replace("num = 400", "num = 40"))
    write(tmp_path / "suite.toml", 'suite = ["a.toml", "b.toml"]\n')
    for extra in ([], ["--overwrite"]):
        assert main(["run", "suite.toml", "--scheduler", "synchronous", *extra]) == 2
        assert "distinct names" in capsys.readouterr().err
        assert not (tmp_path / "store").exists()


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
# -- partial stores -------------------------------------------------------------------------
def test_report_refuses_a_partial_store_unless_asked(tmp_path, capsys):
    # a store of its own, 8 stiffnesses: the report draws every facet, so keep it small
    spec = write(tmp_path / "small.toml", SMALL.replace("num = 400", "num = 8"))
    store = tmp_path / "small.zarr"
    assert run_here(spec, store) == 0
    group = zarr.open_group(store, mode="r+", use_consolidated=False)
    with zarr.config.set({"array.write_empty_chunks": True}):
        group["block_status"][0:1] = np.int8(0)
        status = group["point_status"][:]
        status[: status.shape[0] // 2] = 0
        group["point_status"][:] = status
    pending = int((status == 0).sum())
    capsys.readouterr()
    assert main(["report", str(store)]) == 2
    assert f"{pending:,} pending points" in capsys.readouterr().err
    assert main(["report", str(store), "--partial"]) == 0
    summary = (Path(str(store) + ".report") / "summary.md").read_text()
    assert f"partial: {status.size - pending:,} of {status.size:,} points" in summary


# -- long sweeps checkpoint -----------------------------------------------------------------
SWEEP = """\
name = "sweep"
method = "timedomain"
system = "bahk2013-1"
[parameters]
damping_ratio = 0.05
cycles = 20
record_cycles = 5
segment_points = {segment}
[grid]
mesh_frequency = {{ start = 2100.0, stop = 1500.0, num = 200 }}
"""


def test_killed_single_sweep_resumes_only_its_unfinished_segments(tmp_path):
    spec = write(tmp_path / "sweep.toml", SWEEP.format(segment=10))
    store = tmp_path / "sweep.zarr"
    run = start_run(spec, store, tmp_path)
    kill_after_blocks(run, store)
    run.stdout.close()
    run.stderr.close()
    status = zarr.open_group(store, mode="r")["block_status"][:]
    finished = int((status == 1).sum())
    assert 3 <= finished < status.size, "the kill must land inside the sweep"
    result = cli(
        ["run", spec, "--store", store, "--scheduler", "synchronous", "--no-progress"],
        tmp_path,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    assert f"{status.size - finished} blocks computed, {finished} resumed" in result.stderr
    # against one uninterrupted sweep in a single block: the chain is exact
    whole = write(tmp_path / "whole.toml", SWEEP.format(segment=200))
    assert run_here(whole, tmp_path / "whole.zarr") == 0
    with xr.open_zarr(store) as a, xr.open_zarr(tmp_path / "whole.zarr") as b:
        assert a.sizes["block"] == 20 and b.sizes["block"] == 1
        for name in a.data_vars:
            if "block" not in a[name].dims:
                assert values_equal(a[name].values, b[name].values), name
