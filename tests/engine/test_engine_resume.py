"""Survey engine: resume after kill -9, spec-mismatch refusal, failed points,
bad input (exit 2, nothing written) and `survey status` (docs/spec.md, docs/cli.md)."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from survey.cli import main
from survey.engine.run import prepare
from survey.engine.store.read import read_block_status
from survey.spec.model import parse_spec
from tests.engine_helpers import (
    OUTPUTS,
    assert_same_store,
    cli,
    run_here,
    small_spec,
    summary,
    write,
)

# 20 blocks of ~0.2-0.3 s each: sun_planet_stiffness is a per-system (group) axis,
# the relief start and amount are vectorised inside each group.
KILL_SPEC = """\
name = "killed"
method = "perturbation"
system = "bahk2013-1"

[grid]
sun_planet_stiffness = { start = 4e8, stop = 8e8, num = 3320 }
sun_tpm_start = ["28 deg", "30 deg", "32 deg", "35 deg"]
sun_tpm_amount = [0.0, 10e-6, 20e-6, 40e-6]
"""

# 3 blocks, ~0.8 s in one process.
SMALL_SPEC = small_spec(340)

# Each grid value is valid on its own with the fixed relief start (the spec check
# passes), but contact ratio 1.1 with a tip at 41 or 43 deg makes the relief
# longer than contact_ratio / 2: the GearSystem of those groups raises.
FAILING_SPEC = """\
name = "failing"
method = "perturbation"
system = "bahk2013-1"

[parameters]
sun_tpm_start = "33 deg"

[grid]
sun_contact_ratio = [1.1, 1.58]
sun_tip_roll_angle = ["41 deg", "43 deg"]
sun_tpm_amount = [0.0, 20e-6, 40e-6]
"""


def fingerprint(root: Path) -> dict:
    """Path -> (sha256 of bytes, mtime_ns) of every file and directory under root."""
    found = {}
    for path in sorted(root.rglob("*")):
        stat = path.stat()
        digest = hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else "dir"
        found[str(path.relative_to(root))] = (digest, stat.st_mtime_ns)
    return found


def group_alive(pgid: int) -> bool:
    """True while a live (non-zombie) process of process group `pgid` exists."""
    proc = Path("/proc")
    if not proc.is_dir():  # not Linux: signal 0 is the best we can do
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return False
        return True
    for stat in proc.glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        state, group = fields[0], int(fields[2])
        if group == pgid and state not in ("Z", "X"):
            return True
    return False


def count_done(status: np.ndarray) -> int:
    return int(np.isin(status, (1, 2)).sum())


# --------------------------------------------------------------------------------------
# 1. kill -9 in the middle of a local-cluster run, then resume


# nightly: three runs of 20 blocks on a local cluster, the heaviest check of the default run
# (over 4 minutes on 2 loaded cores); by default a killed run resumes bit for bit in
# test_store_integrity.py and a signalled local cluster leaves no worker behind in
# test_engine_schedulers.py
@pytest.mark.slow
def test_kill9_mid_run_resumes_bit_for_bit(tmp_path, capsys):
    spec = write(tmp_path / "killed.toml", KILL_SPEC)
    _, layout, _, _ = prepare(spec, store=tmp_path / "unused.zarr")
    n_blocks = layout.n_blocks
    assert n_blocks >= 20, f"KILL_SPEC plans only {n_blocks} blocks: enlarge its grid"

    killed = tmp_path / "killed.zarr"
    command = [
        sys.executable,
        "-m",
        "survey.cli",
        "run",
        str(spec),
        "--store",
        str(killed),
        "--scheduler",
        "local",
        "--workers",
        "2",
        "--no-progress",
    ]
    with open(tmp_path / "killed.log", "w") as log:
        proc = subprocess.Popen(
            command, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
    try:
        deadline = time.monotonic() + 90
        done = 0
        while time.monotonic() < deadline and proc.poll() is None:
            if (killed / "block_status").exists():
                try:
                    done = count_done(read_block_status(killed)[0])
                except Exception:  # noqa: BLE001 - a chunk being written: read again
                    done = 0
                if done >= 2:
                    break
            time.sleep(0.02)
        assert proc.poll() is None, (
            "the run ended before it could be killed:\n" + (tmp_path / "killed.log").read_text()
        )
        assert done >= 2, "no block finished in time:\n" + (tmp_path / "killed.log").read_text()
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 20
        while group_alive(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not group_alive(proc.pid), "worker processes survived kill -9 of their group"
    finally:
        if proc.poll() is None or group_alive(proc.pid):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL

    status, attrs = read_block_status(killed)
    done_at_kill = count_done(status)
    not_done_at_kill = n_blocks - done_at_kill
    assert status.size == n_blocks
    assert 0 < done_at_kill < n_blocks, "expected some but not all blocks done at kill time"
    assert json.loads(attrs["runs"]) == []  # the killed run never recorded itself

    # `survey status` sees the half-finished store.
    capsys.readouterr()
    assert main(["status", str(killed)]) == 0
    out = capsys.readouterr().out
    assert f"{n_blocks:,} total" in out
    assert f"incomplete: {not_done_at_kill:,} blocks to compute" in out

    # Resume: only the blocks that were not done are computed.
    resumed = cli(command[3:], cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert f"{done_at_kill:,} already done" in resumed.stderr
    assert summary(resumed.stderr) == (not_done_at_kill, done_at_kill)
    status, attrs = read_block_status(killed)
    assert np.all(status == 1)
    runs = json.loads(attrs["runs"])
    assert len(runs) == 1
    assert runs[-1]["computed_blocks"] == not_done_at_kill
    assert runs[-1]["failed_points"] == 0 and runs[-1]["lost_blocks"] == 0

    # An uninterrupted run of the same spec into another store, in this process: the
    # killed and resumed cluster run equals it bit for bit.
    reference = tmp_path / "reference.zarr"
    capsys.readouterr()
    assert run_here(spec, reference) == 0
    assert summary(capsys.readouterr().err) == (n_blocks, 0)

    assert_same_store(killed, reference)
    with xr.open_zarr(killed) as ds:  # not equal by being equally empty
        assert np.all(ds["point_status"].values == 1)
        for name in OUTPUTS:
            assert np.all(np.isfinite(ds[name].values)), name
        assert np.all(ds["sun_rotation_peak"].values > 0)


# --------------------------------------------------------------------------------------
# 3. a store from another spec is refused; --overwrite replaces it


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_spec_mismatch_refused_then_overwrite(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    first = write(tmp_path / "first.toml", SMALL_SPEC)
    store = tmp_path / "out.zarr"
    n_blocks = prepare(first, store=tmp_path / "unused.zarr")[1].n_blocks
    assert n_blocks >= 2
    assert run_here(first, store) == 0
    old_hash = read_block_status(store)[1]["spec_hash"]
    assert old_hash == parse_spec(SMALL_SPEC).hash

    # Same content, other comments and layout: the same spec, it resumes.
    same = write(tmp_path / "same.toml", "# a comment\n" + SMALL_SPEC.replace(" = ", "   =   "))
    capsys.readouterr()
    assert run_here(same, store) == 0
    assert summary(capsys.readouterr().err) == (0, n_blocks)

    other_text = SMALL_SPEC.replace("sun_planet_stiffness", "ring_planet_stiffness")
    other = write(tmp_path / "other.toml", other_text)
    before = fingerprint(store)
    capsys.readouterr()
    assert run_here(other, store) == 2
    err = capsys.readouterr().err
    assert str(store) in err
    assert "--overwrite" in err
    assert fingerprint(store) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "first.toml",
        "other.toml",
        "out.zarr",
        "same.toml",
    ]

    # The real exit code of the refusal.
    refused = cli(
        ["run", other, "--store", store, "--scheduler", "synchronous", "--no-progress"],
        cwd=tmp_path,
    )
    assert refused.returncode == 2, refused.stderr
    assert str(store) in refused.stderr and "--overwrite" in refused.stderr
    assert fingerprint(store) == before

    capsys.readouterr()
    assert run_here(other, store, "--overwrite") == 0
    assert summary(capsys.readouterr().err) == (n_blocks, 0)
    status, attrs = read_block_status(store)
    assert attrs["spec_hash"] == parse_spec(other_text).hash != old_hash
    assert attrs["spec_text"] == other_text
    assert len(json.loads(attrs["runs"])) == 1  # a new store, not the old one's history
    with xr.open_zarr(store) as ds:
        assert "ring_planet_stiffness" in ds.coords
        # no longer an axis: a resolved system quantity, 0-d
        assert "sun_planet_stiffness" not in ds.coords and ds.sun_planet_stiffness.ndim == 0
        assert np.all(ds["point_status"].values == 1)
        assert np.all(np.isfinite(ds["sun_rotation_peak"].values))


# --------------------------------------------------------------------------------------
# 4. a real invalid combination: NaN, a message, the rest complete, exit 1


def test_failing_points_are_nan_with_message_and_exit_1(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    spec = write(tmp_path / "failing.toml", FAILING_SPEC)
    store = tmp_path / "failing.zarr"
    proc = cli(
        ["run", spec, "--store", store, "--scheduler", "synchronous", "--no-progress"],
        cwd=tmp_path,
    )
    assert proc.returncode == 1, proc.stderr
    assert "6 of 12 points failed" in proc.stderr
    assert "sun_tpm_start" in proc.stderr

    with xr.open_zarr(store) as ds:
        bad = np.broadcast_to(
            (ds["sun_contact_ratio"].values == 1.1)[:, None, None], ds["point_status"].shape
        )
        assert bad.sum() == 6
        np.testing.assert_array_equal(ds["point_status"].values, np.where(bad, 2, 1))
        for name in OUTPUTS:
            values = ds[name].values
            assert np.all(np.isnan(values[bad])), name
            assert np.all(np.isfinite(values[~bad])), name
        assert np.all(ds["sun_rotation_peak"].values[~bad] > 0)
        errors = [str(e) for e in ds["block_error"].values]
        assert any("sun_tpm_start" in e and "sun_contact_ratio=1.1" in e for e in errors)
        assert int(ds["block_failed_points"].values.sum()) == 6
        block_status = ds["block_status"].values
        assert set(block_status.tolist()) <= {1, 2}
        partial = int((block_status == 2).sum())
        assert partial >= 1

    capsys.readouterr()
    assert main(["status", str(store)]) == 0
    out = capsys.readouterr().out
    assert "'failing'" in out
    assert f"{partial:,} done with failed points" in out
    assert f"{block_status.size - partial:,} done," in out
    assert "0 pending" in out
    assert "complete" in out and "incomplete" not in out


# --------------------------------------------------------------------------------------
# 6. bad input: exit 2, message names key and value, nothing written

BASE = 'name = "bad"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
GRID = "[grid]\nsun_tpm_amount = [0.0, 20e-6]\n"

BAD_SPECS = {
    "unknown parameter": (
        BASE + "[parameters]\nsun_tmp_amount = 1e-5\n" + GRID,
        ["'sun_tmp_amount'", "unknown"],
    ),
    "wrong type": (
        BASE + "[parameters]\nsun_tpm_amount = true\n[grid]\nmode = [1, 2]\n",
        ["'sun_tpm_amount'", "True", "wrong type"],
    ),
    "damping ratio out of range": (
        BASE + "[parameters]\ndamping_ratio = 1.5\n" + GRID,
        ["'damping_ratio'", "1.5", "out of range", "(0, 1)"],
    ),
    "relief of 75 m": (
        BASE + "[parameters]\nsun_tpm_amount = 75\n[grid]\nmode = [1, 2]\n",
        ["'sun_tpm_amount'", "75", "out of range"],
    ),
    "relief of 75 m in the grid": (
        BASE + "[grid]\nsun_tpm_amount = [0.0, 75]\n",
        ["'sun_tpm_amount'", "75", "out of range"],
    ),
    "unknown preset": (
        BASE.replace("bahk2013-1", "bahk2099") + GRID,
        ["key 'system'", "'bahk2099'", "bahk2013-1"],
    ),
    "unknown method": (
        BASE.replace('"perturbation"', '"fem"') + GRID,
        ["'method'", "'fem'", "perturbation"],
    ),
    "unknown stiffness model": (
        BASE + 'stiffness_model = "sinusoidal"\n' + GRID,
        ["'stiffness_model'", "'sinusoidal'", "fourier"],
    ),
    "grid without num": (
        BASE + "[grid]\nsun_tpm_amount = { start = 0.0, stop = 1e-5 }\n",
        ["sun_tpm_amount", "'stop': 1e-05", "num"],
    ),
    "mode 9": (BASE + "[parameters]\nmode = 9\n" + GRID, ["'mode'", "9", "out of range"]),
    "mode 9 in the grid": (BASE + "[grid]\nmode = [1, 9]\n", ["'mode'", "9", "out of range"]),
    "unit slip": (
        BASE + '[parameters]\nsun_tpm_start = "30 um"\n' + GRID,
        ["'sun_tpm_start'", "'30 um'", "deg"],
    ),
    "invalid TOML": (BASE + "[grid\nsun_tpm_amount = [0.0]\n", ["spec.toml", "TOML"]),
    # A fixed relief start that one value of the contact-ratio axis cannot hold is bad
    # input (each grid value is checked alone before the run), not a failed point.
    "relief too long for a grid value": (
        BASE + '[parameters]\nsun_tpm_start = "30 deg"\n'
        "[grid]\nsun_contact_ratio = [1.1, 1.58]\nsun_tpm_amount = [0.0, 20e-6]\n",
        ["sun_contact_ratio", "'sun_tpm_start' = 30 [deg]", "deg to 37.9 deg", "active profile"],
    ),
}


def assert_refused(tmp_path, capsys, argv, expected, before):
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    for text in expected:
        assert text in err, f"{text!r} not in {err!r}"
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert not (tmp_path / "store").exists()
    assert not (tmp_path / "out.zarr").exists()


@pytest.mark.parametrize("case", list(BAD_SPECS))
def test_bad_spec_exits_2_before_writing(case, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    text, expected = BAD_SPECS[case]
    write(tmp_path / "spec.toml", text)
    assert_refused(
        tmp_path,
        capsys,
        ["run", "spec.toml", "--scheduler", "synchronous", "--no-progress"],
        expected,
        ["spec.toml"],
    )
    assert_refused(
        tmp_path,
        capsys,
        ["run", "spec.toml", "--store", "out.zarr", "--no-progress"],
        expected,
        ["spec.toml"],
    )


@pytest.mark.parametrize(
    ("options", "expected"),
    [
        (["--scheduler", "mpi"], ["--scheduler", "'mpi'", "tcp://HOST:PORT"]),
        (["--scheduler", "tcp://127.0.0.1"], ["--scheduler", "'tcp://127.0.0.1'"]),
        (["--workers", "0"], ["--workers", "0", ">= 1"]),
        (["--workers", "-3", "--scheduler", "threads"], ["--workers", "-3"]),
    ],
)
def test_bad_option_exits_2_before_writing(options, expected, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "spec.toml", SMALL_SPEC)
    assert_refused(
        tmp_path, capsys, ["run", "spec.toml", *options, "--no-progress"], expected, ["spec.toml"]
    )
    assert_refused(
        tmp_path,
        capsys,
        ["run", "spec.toml", "--store", "out.zarr", *options, "--no-progress"],
        expected,
        ["spec.toml"],
    )


def test_missing_spec_file_exits_2(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert_refused(
        tmp_path,
        capsys,
        ["run", "nope.toml", "--scheduler", "synchronous"],
        ["'nope.toml'", "cannot be read"],
        [],
    )


def test_non_integer_workers_exits_2(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "spec.toml", SMALL_SPEC)
    with pytest.raises(SystemExit) as exit_info:
        main(["run", "spec.toml", "--workers", "two"])
    assert exit_info.value.code == 2
    assert "--workers" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]


def test_bad_input_real_exit_code(tmp_path):
    write(tmp_path / "spec.toml", BAD_SPECS["damping ratio out of range"][0])
    proc = cli(["run", "spec.toml", "--no-progress"], cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "'damping_ratio' = 1.5" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]


# --------------------------------------------------------------------------------------
# 7. survey status


def test_status_of_finished_store_and_missing_path(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "small.toml", SMALL_SPEC)
    n_blocks = prepare("small.toml", store=tmp_path / "unused.zarr")[1].n_blocks
    assert n_blocks >= 2
    assert main(["run", "small.toml", "--scheduler", "synchronous", "--no-progress"]) == 0
    store = tmp_path / "store" / "small.zarr"  # the default store/<name>.zarr
    assert store.is_dir()

    capsys.readouterr()
    assert main(["status", str(store)]) == 0
    out = capsys.readouterr().out
    assert "'small'" in out
    assert "perturbation" in out and "bahk2013-1" in out
    assert "points: 1,020" in out
    assert (
        f"blocks: {n_blocks} total, 0 pending, {n_blocks} done, 0 done with failed points, "
        "0 failed"
    ) in out
    assert out.rstrip().endswith("complete")

    assert main(["status", "store/small.zarr"]) == 0  # a path relative to the folder
    out = capsys.readouterr().out
    assert "'small'" in out and f"{n_blocks} done" in out

    missing = tmp_path / "nowhere.zarr"
    capsys.readouterr()
    assert main(["status", str(missing)]) == 2
    assert str(missing) in capsys.readouterr().err
    assert not missing.exists()
    proc = cli(["status", missing], cwd=tmp_path)
    assert proc.returncode == 2
    assert str(missing) in proc.stderr and "Traceback" not in proc.stderr

    not_a_store = tmp_path / "empty.zarr"
    not_a_store.mkdir()
    capsys.readouterr()
    assert main(["status", str(not_a_store)]) == 2
    assert str(not_a_store) in capsys.readouterr().err


# --------------------------------------------------------------------------------------
# resume follows the store's own block layout, whatever the cost model says today


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_resume_uses_the_stored_block_layout(tmp_path, monkeypatch):
    import zarr

    from survey.engine.methods import METHODS

    spec = write(tmp_path / "small.toml", SMALL_SPEC)
    reference, store = tmp_path / "reference.zarr", tmp_path / "store.zarr"
    assert run_here(spec, reference) == 0
    assert run_here(spec, store) == 0
    group = zarr.open_group(store, mode="r+")
    n_blocks = group["block_status"].shape[0]
    assert n_blocks >= 3
    # As if killed after the first block: the rest pending, their points empty.
    group["block_status"][1:] = 0
    chunk = group.attrs["block_chunks"][0]
    group["point_status"][chunk:] = 0
    group["sun_rotation_peak"][chunk:] = np.nan
    # The cost model changed since (a new release): a fresh plan would cut other blocks.
    method = METHODS["perturbation"]
    monkeypatch.setattr(method, "group_cost", method.group_cost * 7)
    assert prepare(spec)[1].n_blocks != n_blocks
    assert run_here(spec, store) == 0
    assert_same_store(store, reference)
    assert int(zarr.open_group(store)["point_status"][:].min()) == 1


def test_overwrite_never_deletes_a_folder_that_is_not_a_store(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    spec = write(tmp_path / "small.toml", SMALL_SPEC)
    folder = tmp_path / "thesis"
    folder.mkdir()
    (folder / "chapter1.tex").write_text("precious")
    assert run_here(spec, folder, "--overwrite") == 2
    assert "not a gear-survey store" in capsys.readouterr().err
    assert (folder / "chapter1.tex").read_text() == "precious"


def test_rigid_body_perturbation_spec_is_bad_input_and_keeps_the_old_store(tmp_path, capsys):
    tiny = SMALL_SPEC.replace("num = 340", "num = 2")  # a store to keep, of one block
    spec = write(tmp_path / "small.toml", tiny)
    store = tmp_path / "store.zarr"
    assert run_here(spec, store) == 0
    before = fingerprint(store)
    # A free ring needs no static solution for `modes` (0 Hz modes are reported), but the
    # perturbation solution does: refused, naming the free member.
    rigid = write(
        tmp_path / "rigid.toml", tiny.replace("[parameters]", "[parameters]\nring_fixed = false")
    )
    assert run_here(rigid, store, "--overwrite") == 2
    assert "rigid-body motion" in capsys.readouterr().err
    assert fingerprint(store) == before


def test_suite_checks_every_spec_before_running_any(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "a.toml", SMALL_SPEC.replace('name = "small"', 'name = "a"'))
    write(tmp_path / "b.toml", SMALL_SPEC.replace('name = "small"', 'name = "b"'))
    write(tmp_path / "suite.toml", 'suite = ["a.toml", "b.toml"]\n')
    # b's store exists from another spec: the suite must refuse before a runs
    other = write(
        tmp_path / "other.toml",
        SMALL_SPEC.replace('name = "small"', 'name = "b"').replace("num = 340", "num = 20"),
    )
    assert main(["run", str(other), "--scheduler", "synchronous", "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["run", "suite.toml", "--scheduler", "synchronous", "--no-progress"]) == 2
    assert "made from another spec" in capsys.readouterr().err
    assert not (tmp_path / "store" / "a.zarr").exists()


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_resume_refuses_a_store_missing_this_versions_outputs(tmp_path, capsys):
    import shutil

    spec = write(tmp_path / "small.toml", SMALL_SPEC)
    store = tmp_path / "store.zarr"
    assert run_here(spec, store) == 0
    shutil.rmtree(store / "planet_translation_peak")  # as if written by an older release
    assert run_here(spec, store) == 2
    err = capsys.readouterr().err
    assert "'planet_translation_peak'" in err and "--overwrite" in err
    assert run_here(spec, store, "--overwrite") == 0
