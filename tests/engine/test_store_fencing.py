"""The lease covers every write, and no task writes once its run's lease is gone
(survey/engine/run.py, lock.py, schedulers.py): the run is recorded before the lease
is released, a second writer that starts the moment the lease file disappears finds
a finished store, and the tasks of a killed `tcp://` client that are still running
never write into the store another run took over."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import zarr

from survey.cli import main
from survey.engine import run as run_module
from tests.engine_helpers import (
    assert_same_store,
    dask_cluster_in,
    run_here,
    start_run,
    write,
)

SMALL = """\
name = "{name}"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_planet_stiffness = {{ start = 4e8, stop = 8e8, num = 330 }}
sun_tpm_amount = [0.0, {amount}, 40e-6]
"""


def test_the_lease_is_held_until_the_cluster_closed_and_the_run_is_recorded(tmp_path, monkeypatch):
    spec = write(tmp_path / "a.toml", SMALL.format(name="a", amount="20e-6"))
    store = tmp_path / "a.zarr"
    lease = tmp_path / "a.zarr.lock"
    held = {}
    opened = run_module.open_executor
    finish = run_module.finish_store

    def open_executor(*args):  # as the real one, noting whether the lease outlives it
        with opened(*args) as executor:
            yield executor
        held["when the executor closed"] = lease.exists()

    def finish_store(*args):
        held["when the run was recorded"] = lease.exists()
        finish(*args)

    import contextlib

    monkeypatch.setattr(run_module, "open_executor", contextlib.contextmanager(open_executor))
    monkeypatch.setattr(run_module, "finish_store", finish_store)
    assert run_here(spec, store) == 0
    assert held == {"when the executor closed": True, "when the run was recorded": True}
    assert not lease.exists()  # released at the very end


# A second writer that waits, imports done, for the first run's lease file to go, then
# overwrites the store with another spec at once.
_SECOND = """\
import sys, time
from pathlib import Path
from survey.cli import main
lease = Path(sys.argv[1])
while not lease.exists():
    time.sleep(0.005)
while lease.exists():
    time.sleep(0.005)
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.slow  # a local cluster start and three runs: about 40 s on 2 loaded cores
def test_a_second_writer_starting_when_the_lease_goes_finds_a_finished_store(tmp_path):
    a = write(tmp_path / "a.toml", SMALL.format(name="a", amount="20e-6"))
    b = write(tmp_path / "b.toml", SMALL.format(name="b", amount="30e-6"))
    store = tmp_path / "shared.zarr"
    second = subprocess.Popen(
        [sys.executable, "-c", _SECOND, f"{store}.lock", "run", str(b), "--store", str(store),
         "--scheduler", "synchronous", "--overwrite", "--no-progress"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    first = start_run(a, store, tmp_path, scheduler="local")
    (_, err_a), (_, err_b) = first.communicate(timeout=600), second.communicate(timeout=600)
    # the first run was recorded before it let go (before: KeyError 'block_status', or
    # the second run's OSError "Directory not empty")
    assert first.returncode == 0, err_a
    assert second.returncode == 0, err_b
    assert "Traceback" not in err_a + err_b
    assert main(["verify", str(store)]) == 0
    runs = json.loads(zarr.open_group(store, mode="r").attrs["runs"])
    assert len(runs) == 1  # B's own (before: A recorded its run in B's store, or failed)
    alone = tmp_path / "alone.zarr"
    assert run_here(b, alone) == 0
    assert_same_store(store, alone)


# Two sweeps (one per worker) cut into segments: a segment of A (about 25 s) takes longer
# than the whole of B (about 15 s; `cycles` sets the work, not the outputs), so A's
# orphaned segments end after B has finished.
SWEEPS = """\
name = "{name}"
method = "timedomain"
system = "bahk2013-1"
[parameters]
damping_ratio = 0.05
cycles = {cycles}
record_cycles = 5
steady_tolerance = 0
segment_points = 6
[grid]
sun_tpm_amount = [0.0, 20e-6]
mesh_frequency = {{ start = 2100.0, stop = 1500.0, num = 24 }}
"""


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with dask_cluster_in(tmp_path_factory.mktemp("dask-cluster")) as address:
        yield address


def _executing(address: str) -> int:
    """Tasks the cluster's workers execute now."""
    import distributed

    def executing(dask_worker=None):
        return len(dask_worker.state.executing) + len(dask_worker.state.long_running)

    with distributed.Client(address, timeout=30) as client:
        return sum(client.run(executing).values())


def _wait(condition, limit: float = 240.0) -> None:
    deadline = time.time() + limit
    while time.time() < deadline and not condition():
        time.sleep(0.2)


@pytest.mark.slow  # a cluster start, a killed run and two runs: about two minutes
def test_a_killed_tcp_clients_tasks_never_write_into_a_store_taken_over(tmp_path, cluster):
    a = write(tmp_path / "a.toml", SWEEPS.format(name="a", cycles=12000))
    b = write(tmp_path / "b.toml", SWEEPS.format(name="b", cycles=20))
    store = tmp_path / "shared.zarr"
    first = start_run(a, store, tmp_path, scheduler=cluster)
    _wait(lambda: _executing(cluster) == 2)  # a segment of each sweep on each worker
    first.kill()  # kill -9 the client mid-block: its two tasks run on
    first.communicate()
    assert _executing(cluster) == 2, "the kill must land while both blocks run"
    # the dead client's lease is taken over at once and its store replaced by B's
    assert run_here(b, store, "--overwrite") == 0
    assert _executing(cluster) > 0, "A's orphaned blocks must outlast B's run"
    _wait(lambda: _executing(cluster) == 0)  # they ended, fenced: nothing written
    assert main(["verify", str(store)]) == 0
    alone = tmp_path / "alone.zarr"
    assert run_here(b, alone) == 0
    assert_same_store(store, alone)  # (before: A's blocks over B's)
    generations = zarr.open_group(store, mode="r").attrs["lease_generations"].split()
    written = zarr.open_group(store, mode="r")["block_lease"][:]
    assert {str(g) for g in written} == {generations[-1]}  # every block B's own


# 10 blocks of about 0.6 s each (a per-system axis): a signal lands while blocks run.
MANY = """\
name = "many"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_planet_stiffness = { start = 4e8, stop = 8e8, num = 1600 }
sun_tpm_amount = [0.0, 20e-6]
"""


def _status(store):
    """block_status of `store`, or None while it cannot be read (being written)."""
    try:
        return zarr.open_group(store, mode="r")["block_status"][:]
    except Exception:  # noqa: BLE001 - the template or a chunk may be half written
        return None


@pytest.mark.slow  # a local cluster start per signal: about 30 s each on 2 loaded cores
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_after_a_signal_no_block_is_committed_once_the_lease_is_gone(tmp_path, signum):
    spec = write(tmp_path / "a.toml", MANY)
    store, lease = tmp_path / "a.zarr", tmp_path / "a.zarr.lock"
    run = start_run(spec, store, tmp_path, scheduler="local")
    deadline = time.time() + 300
    while time.time() < deadline and run.poll() is None:
        status = _status(store)
        if status is not None and (status == 1).sum() >= 1:
            break
        time.sleep(0.02)
    run.send_signal(signum)  # blocks are in flight on both workers
    at_release = None
    while run.poll() is None:
        if at_release is None and not lease.exists():
            at_release = _status(store)  # (before: gone at once, blocks committed later)
        time.sleep(0.005)
    run.communicate()
    final = _status(store)
    assert at_release is None or np.array_equal(at_release, final)
    assert not lease.exists()
    assert 0 < int((final == 1).sum()) < final.size, "the signal must land inside the run"
