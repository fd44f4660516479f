"""Survey engine schedulers: a real `dask scheduler` with two `dask worker`
processes, and the Slurm/PBS job scripts of dask-jobqueue (no batch system
here: fake sbatch/qsub commands record what would have been submitted)."""

from __future__ import annotations

import os
import re
import signal
import threading
import time
from pathlib import Path

import dask.config
import numpy as np
import pytest
import xarray as xr

from survey.cli import main
from survey.engine.schedulers import jobqueue_cluster
from survey.engine.store.read import read_block_status
from tests.engine_helpers import (
    ONE_SWEEP,
    assert_complete,
    assert_same_store,
    cli,
    dask_cluster_in,
    start_run,
    summary,
)

distributed = pytest.importorskip("distributed")

# 4 blocks of ~0.25 s (sun_planet_stiffness is a per-system axis).
TCP_SPEC = """\
name = "remote"
method = "perturbation"
system = "bahk2013-1"

[grid]
sun_planet_stiffness = { start = 4e8, stop = 8e8, num = 600 }
sun_tpm_start = ["30 deg", "34 deg"]
sun_tpm_amount = [0.0, 20e-6, 40e-6]
"""


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """tcp://127.0.0.1:PORT of a `dask scheduler` with two single-threaded workers."""
    with dask_cluster_in(tmp_path_factory.mktemp("dask-cluster")) as address:
        yield address


def spec_calls(address: str, reset: bool) -> int:
    """Total calls of the worker-side spec cache (one per block run) on the cluster."""

    def calls():
        from survey.engine import run

        info = run._spec.cache_info()
        if reset:
            run._spec.cache_clear()
        return info.hits + info.misses

    with distributed.Client(address, timeout=30) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        return sum(client.run(calls).values())


# --------------------------------------------------------------------------------------
# 2. a running dask scheduler with two workers


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_tcp_scheduler_matches_synchronous(dask_cluster, tmp_path):
    spec = tmp_path / "remote.toml"
    spec.write_text(TCP_SPEC)
    spec_calls(dask_cluster, reset=True)

    remote = tmp_path / "remote.zarr"  # absolute: the workers run elsewhere
    proc = cli(
        ["run", spec, "--store", remote, "--scheduler", dask_cluster, "--no-progress"],
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert f"Dask scheduler at {dask_cluster}" in proc.stderr
    n_blocks = summary(proc.stderr)[0]
    assert n_blocks >= 3
    # Every block ran on the cluster's workers, not in the client.
    assert spec_calls(dask_cluster, reset=True) == n_blocks

    local = tmp_path / "synchronous.zarr"
    proc = cli(
        ["run", spec, "--store", local, "--scheduler", "synchronous", "--no-progress"],
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert summary(proc.stderr)[0] == n_blocks
    assert_same_store(remote, local)
    assert_complete(remote)


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_tcp_scheduler_with_default_relative_store(dask_cluster, tmp_path):
    (tmp_path / "remote.toml").write_text(TCP_SPEC)
    proc = cli(["run", "remote.toml", "--scheduler", dask_cluster, "--no-progress"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "0 lost" in proc.stderr
    with xr.open_zarr(tmp_path / "store" / "remote.zarr") as ds:
        assert np.all(ds["block_status"].values == 1)
        assert np.all(np.isfinite(ds["sun_rotation_peak"].values))


# --------------------------------------------------------------------------------------
# 5. Slurm and PBS through dask-jobqueue: job scripts and cluster settings

FAKE_SUBMIT = """#!/bin/sh
# fake {name}: keep the job script, answer like the real command
cat "$1" >> "$(dirname "$0")/submitted.txt"
echo '----' >> "$(dirname "$0")/submitted.txt"
echo "{answer}"
"""
FAKE_CANCEL = """#!/bin/sh
echo "$(basename "$0") $@" >> "$(dirname "$0")/cancelled.txt"
"""
KINDS = {
    "slurm": {
        "walltime_line": "#SBATCH -t {walltime}",
        "submit": "sbatch",
        "cancel": "scancel",
        "answer": "Submitted batch job 4242",
    },
    "pbs": {
        "walltime_line": "#PBS -l walltime={walltime}",
        "submit": "qsub",
        "cancel": "qdel",
        "answer": "4242.pbs-server",
    },
}


@pytest.fixture
def batch_system(tmp_path, monkeypatch):
    """Fake sbatch/scancel/qsub/qdel first on PATH; returns their directory."""
    pytest.importorskip("dask_jobqueue")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for kind in KINDS.values():
        submit = bin_dir / kind["submit"]
        submit.write_text(FAKE_SUBMIT.format(name=kind["submit"], answer=kind["answer"]))
        cancel = bin_dir / kind["cancel"]
        cancel.write_text(FAKE_CANCEL)
        for path in (submit, cancel):
            path.chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    return bin_dir


def jobqueue_config(kind, walltime, **extra):
    config = {
        f"jobqueue.{kind}.walltime": walltime,
        f"jobqueue.{kind}.cores": 1,
        f"jobqueue.{kind}.memory": "4GB",
        # no fixed dashboard port 8787 for the cluster's scheduler
        f"jobqueue.{kind}.scheduler-options": {"dashboard_address": ":0"},
    }
    config.update({f"jobqueue.{kind}.{k}": v for k, v in extra.items()})
    return config


def lifetime_of(script: str) -> tuple[int, int]:
    """(--lifetime, --lifetime-stagger) in seconds from a job script."""
    lifetime = re.search(r"--lifetime[ =](\d+)s\b", script)
    stagger = re.search(r"--lifetime-stagger[ =](\d+)s\b", script)
    assert lifetime, script
    return int(lifetime.group(1)), int(stagger.group(1)) if stagger else 0


def wait_for_submission(bin_dir: Path, timeout=20.0) -> str:
    path = bin_dir / "submitted.txt"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and "----" in path.read_text():
            return path.read_text()
        time.sleep(0.1)
    raise AssertionError("the adaptive cluster submitted no job (minimum_jobs=1)")


@pytest.mark.parametrize("kind", ["slurm", "pbs"])
def test_jobqueue_cluster_job_script(kind, batch_system):
    with dask.config.set(jobqueue_config(kind, "02:00:00")):
        cluster = jobqueue_cluster(kind, 3)
        try:
            script = cluster.job_script()
            assert KINDS[kind]["walltime_line"].format(walltime="02:00:00") in script
            lifetime, stagger = lifetime_of(script)
            # The worker retires (even with the stagger) before the walltime kill...
            assert lifetime + stagger < 2 * 3600
            # ...but not absurdly early.
            assert lifetime >= 3600
            assert "--nthreads 1" in script
            adaptive = cluster._adaptive
            assert adaptive is not None, "jobqueue_cluster should make the cluster adaptive"
            assert (adaptive.minimum, adaptive.maximum) == (1, 3)
            # The adaptive cluster submits its first job with that very script.
            submitted = wait_for_submission(batch_system)
            assert KINDS[kind]["walltime_line"].format(walltime="02:00:00") in submitted
            assert lifetime_of(submitted) == (lifetime, stagger)
        finally:
            cluster.close()
    assert (batch_system / "cancelled.txt").read_text().split() == [KINDS[kind]["cancel"], "4242"]


def job_script(kind: str, walltime: str, **config) -> str:
    """The job script jobqueue_cluster builds under that walltime (and extra config)."""
    with dask.config.set(jobqueue_config(kind, walltime, **config)):
        cluster = jobqueue_cluster(kind, 2)
        try:
            return cluster.job_script()
        finally:
            cluster.close()


@pytest.mark.parametrize(
    ("walltime", "seconds"), [("00:30:00", 1800), ("12:00:00", 43200), ("45:00", 2700)]
)
def test_jobqueue_lifetime_follows_walltime(walltime, seconds, batch_system):
    lifetime, stagger = lifetime_of(job_script("pbs", walltime))
    assert seconds / 2 < lifetime < lifetime + stagger < seconds


def test_slurm_walltime_with_days(batch_system):
    script = job_script("slurm", "1-00:00:00")
    assert "#SBATCH -t 1-00:00:00" in script
    lifetime, stagger = lifetime_of(script)
    assert 23 * 3600 < lifetime < lifetime + stagger < 24 * 3600


def test_slurm_walltime_in_minutes(batch_system):
    lifetime, stagger = lifetime_of(job_script("slurm", "90"))
    assert 3600 < lifetime < lifetime + stagger < 90 * 60


def test_jobqueue_keeps_configured_worker_extra_args(batch_system):
    script = job_script("slurm", "02:00:00", **{"worker-extra-args": ["--resources", "GPU=1"]})
    assert "--lifetime" in script
    assert "--resources GPU=1" in script


def test_slurm_without_cluster_config_is_bad_input(batch_system, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "remote.toml").write_text(TCP_SPEC)
    config = {"jobqueue.slurm.cores": None, "jobqueue.slurm.memory": None}
    try:
        with dask.config.set(config):
            code = main(["run", "remote.toml", "--scheduler", "slurm", "--no-progress"])
    finally:
        stored = (tmp_path / "store").exists()
    assert code == 2
    assert "cores" in capsys.readouterr().err
    assert not stored


# --------------------------------------------------------------------------------------
# a worker lost mid-task costs only that block (runs last: it restarts a worker)

LOST_SPEC = TCP_SPEC.replace("num = 600", "num = 2400").replace('"remote"', '"lost"')


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_worker_killed_mid_task_costs_only_that_block(dask_cluster, tmp_path):
    spec = tmp_path / "lost.toml"
    spec.write_text(LOST_SPEC)
    store = tmp_path / "lost.zarr"
    run = start_run(spec, store, tmp_path, scheduler=dask_cluster)
    killed = None
    with distributed.Client(dask_cluster, timeout=30) as client:
        deadline = time.monotonic() + 90
        while killed is None and time.monotonic() < deadline and run.poll() is None:
            busy = [w for w, tasks in client.processing().items() if tasks]
            done = (
                store.exists()
                and (store / "block_status").exists()
                and int((read_block_status(store)[0] > 0).sum()) > 0
            )
            if busy and done:
                pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
                os.kill(pid, signal.SIGKILL)  # the nanny restarts it; its task is retried
                killed = busy[0]
            time.sleep(0.05)
        stdout, stderr = run.communicate(timeout=180)
        client.wait_for_workers(2, timeout=60)
    assert killed is not None, "the run ended before a worker could be killed"
    assert run.returncode == 0, stderr
    status, attrs = read_block_status(store)
    assert np.all(status == 1)
    assert summary(stderr)[0] == status.size  # every block once, none lost
    reference = tmp_path / "reference.zarr"
    proc = cli(
        ["run", spec, "--store", reference, "--scheduler", "synchronous", "--no-progress"],
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert_same_store(store, reference)
    assert_complete(store)


TERM_SPEC = TCP_SPEC.replace("num = 600", "num = 6000").replace('"remote"', '"term"')


def test_sigterm_shuts_the_local_cluster_down_without_leaks(tmp_path, capsys):
    """SIGTERM mid-run: exit 143 after the workers are shut down, no "leaked semaphore
    objects" from multiprocessing's resource tracker, the lease released, the finished
    blocks kept (the run was killed outright before, leaving the workers' semaphores)."""
    spec = tmp_path / "term.toml"
    spec.write_text(TERM_SPEC)
    store = tmp_path / "term.zarr"
    run = start_run(spec, store, tmp_path, scheduler="local")
    deadline = time.time() + 240
    done = 0
    while time.time() < deadline and run.poll() is None and done == 0:
        time.sleep(0.1)
        try:
            done = int((read_block_status(store)[0] == 1).sum())
        except Exception:  # noqa: BLE001 - the store may not exist yet
            done = 0
    assert run.poll() is None, "the run ended before it could be terminated"
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=120)  # until the resource tracker has exited too
    assert run.returncode == 128 + signal.SIGTERM, err
    assert "terminated (SIGTERM)" in err
    assert "leaked semaphore" not in err and "Traceback" not in err, err
    assert main(["status", str(store)]) == 0
    assert "no run active" in capsys.readouterr().out
    assert int((read_block_status(store)[0] == 1).sum()) >= done


# A task that gives its core back (release_core) on a worker that is closing: the
# pool's shutdown holds distributed's threads_lock while it joins the pool's threads
# (for up to the close's timeout, 30 s), so seceding then blocks the close until that
# timeout (a retiring Slurm job was cancelled 15 s into it, mid-write, not COMPLETED).
_go = threading.Event()
_stayed = []  # whether the task was still one of its pool's threads after release_core


def _computed_then_released() -> int:
    from distributed import get_worker

    from survey.engine.schedulers import release_core, worker_closing

    _go.wait(60)
    release_core()
    pool = get_worker().executors["default"]
    _stayed.append((threading.current_thread() in pool._threads, worker_closing()))
    return 1


def test_a_block_finishing_on_a_closing_worker_stays_in_its_pool():
    import asyncio

    from distributed import Client, Scheduler, Worker

    async def scenario():
        async with Scheduler(dashboard_address=":0") as scheduler:
            worker = await Worker(scheduler.address, nthreads=1)
            async with Client(scheduler.address, asynchronous=True) as client:
                client.submit(_computed_then_released, pure=False)
                while not worker.state.executing:
                    await asyncio.sleep(0.01)
                closing = asyncio.ensure_future(worker.close_gracefully(reason="test"))
                pool = worker.executors["default"]
                while not pool._shutdown:  # the pool now joins its threads
                    await asyncio.sleep(0.01)
                _go.set()  # the block computed: it gives its core back while closing
                await closing

    _go.clear()
    _stayed.clear()
    asyncio.run(scenario())
    # It did not secede (which would have waited for the close's timeout), so the
    # close joined it when it returned; and it knew its worker was closing.
    assert _stayed == [(True, True)]


def test_a_block_whose_worker_closes_stops_within_a_point_and_writes_nothing(
    tmp_path, monkeypatch
):
    """The scheduler gives a retiring worker's running blocks to other workers: such
    a block stops at its next point, and neither its values nor its status are
    written (its chunks would have two writers)."""
    import pickle

    from survey.engine import run
    from survey.engine.blocks import plan_blocks
    from survey.engine.methods import METHODS
    from survey.engine.schedulers import WorkerRetired, worker_closing
    from survey.engine.store.write import create_store
    from survey.spec.model import parse_spec

    assert not worker_closing()  # not on a Dask worker
    spec = parse_spec(ONE_SWEEP)
    method = METHODS[spec.method]
    layout = plan_blocks(spec, method)
    store = tmp_path / "closing.zarr"
    create_store(store, spec, method, layout)
    before = read_block_status(store)[0].copy()
    asked = []

    def closing_after_the_first_point() -> bool:
        asked.append(1)
        return len(asked) > 1

    monkeypatch.setattr(run, "worker_closing", closing_after_the_first_point)
    task = (str(store), spec.text, pickle.dumps(spec.systems), layout.chunks, 0, None, None, None)
    with pytest.raises(WorkerRetired):
        run.run_block(task)
    # Asked after each point: the second stopped it (asked once more as its group
    # ended); running to the end would have asked once per point of the sweep.
    assert layout.size(0) == 6 and len(asked) == 3
    np.testing.assert_array_equal(read_block_status(store)[0], before)
    with xr.open_zarr(store) as ds:
        assert np.isnan(ds["sun_rotation_rms"].values).all()
