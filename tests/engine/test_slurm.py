"""`survey run --scheduler slurm` on a real one-node Slurm (scripts/slurm-node.sh):
results bit-identical to the synchronous run, a cancelled worker job, walltimes
shorter than the survey, and a killed `survey run`.

The cluster tests are marked `slurm` (out of the default run): `python -m pytest -m
slurm`. The fixture uses a running node, or starts one (installing Debian's slurm-wlm
and munge only as root with CI or GEAR_SURVEY_INSTALL_SLURM=1 set), and skips with
the reason elsewhere. The unmarked tests at the end need no Slurm."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import dask.config
import numpy as np
import pytest
import xarray as xr
import yaml

from survey.engine.store.format import BLOCK_DONE, POINT_OK
from survey.engine.store.read import read_block_status
from tests.engine_helpers import assert_same_store, cli, summary
from tests.slurm_fixtures import (
    REPO,
    SCRIPT,
    WORKER_CONFIG,
    job_log,
    start_node,
    stop_node,
    submitted_jobs,
    write_dask_config,
)

distributed = pytest.importorskip("distributed")
_sigint = signal.getsignal(signal.SIGINT)
pytest.importorskip("dask_jobqueue")
# Importing dask_jobqueue (its runner module) makes Ctrl-C call sys.exit(): keep pytest's
# KeyboardInterrupt, so that an interrupted session still tears down (scancel, stop).
signal.signal(signal.SIGINT, _sigint)

slurm = pytest.mark.slurm

# 8 blocks (one sweep of 200 mesh frequencies per relief amount) of about 2.2 s on one
# core: 20 s synchronous, about 15 s on two worker jobs.
CHECK_SPEC = """\
name = "slurm_check"
method = "timedomain"
system = "bahk2013-1"

[parameters]
damping_ratio = 0.05
cycles = 60
record_cycles = 10
steady_tolerance = 0.0  # fixed cycles: the block times below must not shrink

[grid]
sun_tpm_amount = ["0 um", "5 um", "10 um", "15 um", "20 um", "25 um", "30 um", "35 um"]
mesh_frequency = { start = "2200 Hz", stop = "1500 Hz", num = 200 }
"""

# 64 such blocks: about 140 s on one worker job, longer than a worker's lifetime under
# a 2-minute walltime (96 s +- 12 s), so its job retires mid-survey and another takes over.
WALLTIME_SPEC = CHECK_SPEC.replace('"slurm_check"', '"slurm_walltime"').replace(
    'sun_tpm_amount = ["0 um", "5 um", "10 um", "15 um", "20 um", "25 um", "30 um", "35 um"]',
    'sun_tpm_amount = { start = "0 um", stop = "63 um", num = 64 }',
)
WALLTIME = "00:02:00"  # Slurm counts whole minutes

# After kill -9 of `survey run` its scheduler is gone: every worker job ends by itself
# (the worker closes on the lost scheduler connection, at the latest after the
# jobqueue death-timeout of 60 s); none may outlive this.
JOBS_GONE_AFTER_CRASH = 90  # s

RUN_TIMEOUT = 600  # s: one `survey run` here (other tests may share the 2 cores)


@pytest.fixture(scope="module")
def slurm_node():
    """The one-node Slurm, SLURM_CONF set for sbatch/squeue/scancel; stopped at the
    end only when this module started it and no other test session still uses it."""
    node = start_node()
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SLURM_CONF", str(node.conf))
        try:
            yield node
        finally:
            stop_node(node)


@pytest.fixture
def slurm_run(slurm_node, tmp_path, request, monkeypatch):
    """The test's own job name and dask config (DASK_CONFIG, in tmp_path); every job of
    the test is cancelled at teardown."""
    test = re.sub(r"[^a-z0-9]+", "-", request.node.name.removeprefix("test_").lower())
    job_name = f"gs-{test[:20].strip('-')}-{os.getpid()}"  # e.g. gs-walltime-shorter-tha-4242
    runs = []

    class Run:
        node = slurm_node
        name = job_name

        @staticmethod
        def configure(**overrides):
            monkeypatch.setenv(
                "DASK_CONFIG", str(write_dask_config(tmp_path, job_name, **overrides))
            )

        @staticmethod
        def args(spec: Path, store: Path, workers: int = 2) -> list[str]:
            return [
                "run", spec, "--store", store, "--scheduler", "slurm",
                "--workers", str(workers), "--no-progress",
            ]  # fmt: skip

        @staticmethod
        def start(args, log: Path) -> subprocess.Popen:
            """`survey run ARGS` in the background, stdout and stderr to `log`."""
            with log.open("w") as out:
                proc = subprocess.Popen(
                    [sys.executable, "-m", "survey.cli", *map(str, args)],
                    cwd=tmp_path,
                    stdout=out,
                    stderr=subprocess.STDOUT,
                )
            runs.append(proc)
            return proc

        @staticmethod
        def logs(job_ids) -> str:
            return "\n".join(
                f"--- job {i}:\n{job_log(tmp_path, job_name, i)[-3000:]}" for i in job_ids
            )

    Run.configure()
    try:
        yield Run
    finally:
        for proc in runs:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=30)
        slurm_node.cancel(job_name)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """CHECK_SPEC run with --scheduler synchronous: (spec, store, blocks)."""
    home = tmp_path_factory.mktemp("slurm-reference")
    spec = home / "slurm_check.toml"
    spec.write_text(CHECK_SPEC)
    store = home / "synchronous.zarr"
    proc = cli(
        ["run", spec, "--store", store, "--scheduler", "synchronous", "--no-progress"],
        cwd=home,
        timeout=RUN_TIMEOUT,
    )
    assert proc.returncode == 0, proc.stderr
    return spec, store, summary(proc.stderr)[0]


def wait_for(condition, timeout: float, what: str, proc: subprocess.Popen | None = None):
    """Poll `condition()` until it returns a true value; fail naming `what`."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        if proc is not None and proc.poll() is not None:
            pytest.fail(f"`survey run` ended (exit {proc.returncode}) before {what}")
        time.sleep(0.25)
    pytest.fail(f"timed out after {timeout:.0f} s waiting for {what}")


def blocks_done(store: Path) -> int:
    try:
        return int((read_block_status(store)[0] > 0).sum())
    except Exception:  # noqa: BLE001 - not written yet
        return 0


def assert_all_done(store: Path) -> None:
    with xr.open_zarr(store) as ds:
        assert np.all(ds["block_status"].values == BLOCK_DONE)
        assert np.all(ds["point_status"].values == POINT_OK)
        for name in ("sun_rotation_rms", "planet_rotation_rms", "planet_translation_rms"):
            assert np.all(np.isfinite(ds[name].values)), name


def running_jobs(run, n: int) -> dict | None:
    """The test's jobs when exactly `n` are queued and all of them run, else None."""
    jobs = run.node.jobs(run.name)
    return jobs if len(jobs) == n and set(jobs.values()) == {"RUNNING"} else None


def scheduler_of(job_id: str) -> str:
    """tcp://... of the survey's scheduler, from the job's batch script."""
    script = subprocess.run(
        ["scontrol", "write", "batch_script", job_id, "-"],
        capture_output=True,
        text=True,
        timeout=30,
        check=True,
    ).stdout
    return re.search(r"tcp://[\d.]+:\d+", script).group(0)


# --------------------------------------------------------------------------------------
# on the one-node Slurm


@slurm
def test_slurm_survey_matches_synchronous(slurm_run, reference, tmp_path):
    spec, synchronous, n_blocks = reference
    store = tmp_path / "slurm.zarr"
    proc = cli(slurm_run.args(spec, store), cwd=tmp_path, timeout=RUN_TIMEOUT)
    jobs = submitted_jobs(proc.stderr)
    assert proc.returncode == 0, proc.stderr + slurm_run.logs(jobs)
    assert "slurm cluster through dask-jobqueue, up to 2 batch jobs" in proc.stderr
    assert summary(proc.stderr) == (n_blocks, 0)
    assert "0 lost" in proc.stderr
    # The printed ids are jobs of this Slurm whose dask workers joined the survey...
    assert 1 <= len(jobs) <= 2, proc.stderr
    for job_id in jobs:
        assert "Registered to:" in job_log(tmp_path, slurm_run.name, job_id), job_id
    assert_same_store(store, synchronous)
    assert_all_done(store)
    # ...and none outlives the survey (the cluster cancels its jobs on close).
    wait_for(lambda: not slurm_run.node.jobs(slurm_run.name), 60, "the jobs to end")
    ended = slurm_run.node.finished(jobs, name=slurm_run.name)
    assert set(ended) == set(jobs)


@slurm
def test_scancel_of_a_busy_worker_job_loses_nothing(slurm_run, reference, tmp_path):
    spec, synchronous, n_blocks = reference
    store = tmp_path / "slurm.zarr"
    log = tmp_path / "run.log"
    run = slurm_run.start(slurm_run.args(spec, store), log)
    running = wait_for(
        lambda: blocks_done(store) >= 1 and running_jobs(slurm_run, 2),
        240,
        "two running worker jobs and a first block done",
        run,
    )
    assert blocks_done(store) < n_blocks
    # The job to cancel is one whose worker is computing a block right now.
    with distributed.Client(scheduler_of(next(iter(running))), timeout=30) as client:
        busy = wait_for(
            lambda: [w for w, keys in client.processing().items() if keys],
            60,
            "a busy worker",
            run,
        )[0]
        victim = client.run(lambda: os.environ["SLURM_JOB_ID"], workers=[busy])[busy]
        in_flight = client.processing()[busy]
    assert victim in running
    assert in_flight, "the worker to cancel has a block in flight"
    subprocess.run(["scancel", victim], timeout=30, check=True)

    run.wait(timeout=RUN_TIMEOUT)
    output = log.read_text()
    assert run.returncode == 0, output + slurm_run.logs(submitted_jobs(output))
    assert victim in submitted_jobs(output)
    # Every block computed once in this run (the cancelled one again elsewhere), none lost.
    assert summary(output) == (n_blocks, 0)
    assert "0 failed, 0 lost" in output
    assert slurm_run.node.finished([victim])[victim]["JobState"] == "CANCELLED"
    assert_same_store(store, synchronous)
    assert_all_done(store)


@slurm
def test_walltime_shorter_than_the_survey(slurm_run, tmp_path):
    """Under a 2-minute walltime a worker retires before its job is killed (lifetime
    margin); the adaptive cluster submits a new job, which finishes the survey."""
    slurm_run.configure(walltime=WALLTIME)
    spec = tmp_path / "slurm_walltime.toml"
    spec.write_text(WALLTIME_SPEC)
    store = tmp_path / "slurm.zarr"
    # The synchronous reference runs meanwhile on the other core.
    reference = tmp_path / "synchronous.zarr"
    with (tmp_path / "synchronous.log").open("w") as out:
        synchronous = subprocess.Popen(
            [sys.executable, "-m", "survey.cli", "run", str(spec), "--store", str(reference),
             "--scheduler", "synchronous", "--no-progress"],
            cwd=tmp_path, stdout=out, stderr=subprocess.STDOUT,
        )  # fmt: skip
    try:
        log = tmp_path / "run.log"
        run = slurm_run.start(slurm_run.args(spec, store, workers=1), log)
        first = wait_for(
            lambda: list(slurm_run.node.jobs(slurm_run.name)), 120, "the first job", run
        )[0]
        # The first job ends while the survey still has blocks to do.
        wait_for(lambda: slurm_run.node.finished([first]), 240, f"job {first} to end", run)
        done_when_retired = blocks_done(store)
        # Loaded by other tests, the survey takes longer and more generations of jobs.
        run.wait(timeout=1.5 * RUN_TIMEOUT)
        synchronous.wait(timeout=1.5 * RUN_TIMEOUT)
    finally:
        if synchronous.poll() is None:
            synchronous.kill()
            synchronous.wait()
    output = log.read_text()
    jobs = submitted_jobs(output)
    assert run.returncode == 0, output + slurm_run.logs(jobs)
    assert synchronous.returncode == 0, (tmp_path / "synchronous.log").read_text()
    n_blocks = 64
    assert summary(output) == (n_blocks, 0)
    assert "0 failed, 0 lost" in output
    assert done_when_retired < n_blocks
    assert len(jobs) >= 2, output  # a new job took over
    wait_for(lambda: not slurm_run.node.jobs(slurm_run.name), 60, "the jobs to end")
    ended = slurm_run.node.finished(jobs)
    assert set(ended) == set(jobs)
    retired = [i for i in jobs if i != list(jobs)[-1]]
    for job_id in retired:
        fields = ended[job_id]
        # Not killed at the walltime: the worker retired (exit 0) inside it.
        assert fields["JobState"] == "COMPLETED", (
            f"job {job_id} {fields['JobState']} ({fields['StartTime']} - {fields['EndTime']}):\n"
            + job_log(tmp_path, slurm_run.name, job_id)[-3000:]
        )
        assert fields["TimeLimit"] == "2", fields
        assert "worker-lifetime-reached" in job_log(tmp_path, slurm_run.name, job_id)
    assert all(fields["JobState"] != "TIMEOUT" for fields in ended.values()), ended
    assert_same_store(store, reference)
    assert_all_done(store)


@slurm
def test_kill_9_of_survey_run_leaves_no_job_and_resumes(slurm_run, reference, tmp_path):
    spec, synchronous, n_blocks = reference
    store = tmp_path / "slurm.zarr"
    log = tmp_path / "run.log"
    run = slurm_run.start(slurm_run.args(spec, store), log)
    wait_for(
        lambda: blocks_done(store) >= 1 and running_jobs(slurm_run, 2),
        240,
        "two running worker jobs and a first block done",
        run,
    )
    assert blocks_done(store) < n_blocks
    os.kill(run.pid, signal.SIGKILL)
    run.wait(timeout=30)
    killed_at = time.monotonic()
    jobs = submitted_jobs(log.read_text())
    assert len(jobs) == 2
    # No job outlives the crashed run by more than JOBS_GONE_AFTER_CRASH.
    still = slurm_run.node.jobs(slurm_run.name)
    while still and time.monotonic() - killed_at < JOBS_GONE_AFTER_CRASH:
        time.sleep(0.25)
        still = slurm_run.node.jobs(slurm_run.name)
    gone_after = time.monotonic() - killed_at
    assert not still, f"jobs {still} still there {JOBS_GONE_AFTER_CRASH} s after kill -9"
    print(f"worker jobs gone {gone_after:.1f} s after kill -9 of `survey run`")
    assert set(slurm_run.node.finished(jobs)) == set(jobs)
    kept = blocks_done(store)

    # The same command again resumes: only the blocks not done, the same result.
    proc = cli(slurm_run.args(spec, store), cwd=tmp_path, timeout=RUN_TIMEOUT)
    assert proc.returncode == 0, proc.stderr + slurm_run.logs(submitted_jobs(proc.stderr))
    computed, resumed = summary(proc.stderr)
    assert resumed >= kept >= 1
    assert computed + resumed == n_blocks
    assert_same_store(store, synchronous)
    assert_all_done(store)


# --------------------------------------------------------------------------------------
# without Slurm: the job ids printed, the documented configuration, the script


FAKE_SBATCH = """#!/bin/sh
echo "Submitted batch job 4242"
"""


def test_job_ids_printed_as_submitted(tmp_path, monkeypatch, capsys):
    from survey.engine.schedulers import jobqueue_cluster

    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for name, text in (("sbatch", FAKE_SBATCH), ("scancel", "#!/bin/sh\n")):
        (bin_dir / name).write_text(text)
        (bin_dir / name).chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    config = {f"jobqueue.slurm.{k}": v for k, v in WORKER_CONFIG.items()}
    config["jobqueue.slurm.scheduler-options"] = {"dashboard_address": ":0"}
    with dask.config.set(config):
        cluster = jobqueue_cluster("slurm", 2)
        try:
            deadline = time.monotonic() + 30
            while not cluster.submitted_job_ids and time.monotonic() < deadline:
                time.sleep(0.1)
            assert cluster.submitted_job_ids == ["4242"]  # minimum_jobs=1
        finally:
            cluster.close()
    assert submitted_jobs(capsys.readouterr().err) == {"4242": "SLURMCluster-0"}


def documented_configs() -> dict[str, dict]:
    """{file: jobqueue.slurm} of every ```yaml block with a jobqueue.slurm table in the
    README and docs/cluster.md."""
    found = {}
    for name in ("README.md", "docs/cluster.md"):
        for block in re.findall(r"```yaml\n(.*?)```", (REPO / name).read_text(), re.S):
            slurm = (yaml.safe_load(block) or {}).get("jobqueue", {}).get("slurm")
            if slurm:
                found[name] = slurm
    return found


def test_docs_give_the_tested_configuration():
    documented = documented_configs()
    assert "docs/cluster.md" in documented, "docs/cluster.md has no jobqueue.slurm yaml block"
    for name, config in documented.items():
        for key, value in WORKER_CONFIG.items():
            if key != "walltime":  # the tests set their own walltimes
                assert config.get(key) == value, f"{name}: jobqueue.slurm.{key}"
        assert {"walltime", "local-directory", "log-directory"} <= set(config), name


@pytest.mark.parametrize(
    ("installed", "root", "env", "expected"),
    [
        (True, True, {}, None),
        (False, True, {"CI": "true"}, None),
        (False, True, {"GEAR_SURVEY_INSTALL_SLURM": "1"}, None),
        (False, True, {}, "GEAR_SURVEY_INSTALL_SLURM=1"),
        (False, True, {"CI": "false"}, "GEAR_SURVEY_INSTALL_SLURM=1"),
        (False, False, {"CI": "true"}, "needs root"),
        (True, False, {}, "needs root"),
    ],
)
def test_node_is_installed_only_where_allowed(installed, root, env, expected, monkeypatch):
    from tests import slurm_fixtures

    monkeypatch.setattr(slurm_fixtures, "_installed", lambda: installed)
    monkeypatch.setattr(os, "geteuid", lambda: 0 if root else 1000)
    monkeypatch.setattr(slurm_fixtures.shutil, "which", lambda name, **kw: f"/usr/bin/{name}")
    for name in ("CI", "GEAR_SURVEY_INSTALL_SLURM"):
        monkeypatch.delenv(name, raising=False)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    reason = slurm_fixtures.why_not_startable()
    if expected is None:
        assert reason is None
    else:
        assert expected in reason


def test_node_script_usage():
    proc = subprocess.run(
        ["bash", str(SCRIPT)], capture_output=True, text=True, timeout=30, check=False
    )
    assert proc.returncode == 2
    assert "start|stop|status" in proc.stderr
