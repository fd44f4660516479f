"""Helpers shared by the engine tests: run the CLI, read its summary, compare stores."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import xarray as xr

SUMMARY = re.compile(r"([\d,]+) blocks computed, ([\d,]+) resumed")


def small_spec(stiffnesses: int) -> str:
    """A small perturbation survey: `stiffnesses` sun-planet stiffness values (a
    per-system axis, so its blocks are cut along it) x 3 relief amounts."""
    return f"""\
name = "small"
method = "perturbation"
system = "bahk2013-1"

[parameters]
damping_ratio = 0.03

[grid]
sun_planet_stiffness = {{ start = 4e8, stop = 8e8, num = {stiffnesses} }}
sun_tpm_amount = [0.0, 20e-6, 40e-6]
"""


# One time-domain sweep of 6 speed points, short cycles: a single block (one segment).
ONE_SWEEP = """
name = "sweep"
method = "timedomain"
system = "bahk2013-1"

[parameters]
cycles = 12
record_cycles = 4
steady_tolerance = 0.0
segment_points = 6

[grid]
mesh_frequency = { start = "1.5 kHz", stop = "1.75 kHz", num = 6 }
"""

OUTPUTS = (
    "natural_frequency",
    "sun_rotation_peak",
    "planet_rotation_peak",
    "planet_translation_peak",
)


def cli(args, cwd, timeout=120) -> subprocess.CompletedProcess:
    """`python -m survey.cli ARGS` as a real process."""
    return subprocess.run(
        [sys.executable, "-m", "survey.cli", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        check=False,
    )


def summary(stderr: str) -> tuple[int, int]:
    """(computed, resumed) from the CLI's last summary line."""
    found = SUMMARY.findall(stderr)
    assert found, f"no summary line in stderr:\n{stderr}"
    computed, resumed = found[-1]
    return int(computed.replace(",", "")), int(resumed.replace(",", ""))


def values_equal(a: np.ndarray, b: np.ndarray) -> bool:
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind in "fc":
        return np.array_equal(a, b, equal_nan=True)
    return np.array_equal(a, b)


def assert_same_store(path_a: Path, path_b: Path, skip=("block_seconds", "block_lease")) -> None:
    """Every data variable and coordinate equal bit for bit, except what differs from
    run to run by design: compute times and the generation of the lease of each block."""
    with xr.open_zarr(path_a) as a, xr.open_zarr(path_b) as b:
        assert set(a.data_vars) == set(b.data_vars)
        assert set(a.coords) == set(b.coords)
        assert dict(a.sizes) == dict(b.sizes)
        for name in a.coords:
            assert values_equal(a[name].values, b[name].values), f"coordinate {name} differs"
            assert a[name].attrs == b[name].attrs, f"coordinate {name} attrs differ"
        for name in a.data_vars:
            if name in skip:
                continue
            assert a[name].dims == b[name].dims, name
            assert values_equal(a[name].values, b[name].values), f"variable {name} differs"
            assert a[name].attrs == b[name].attrs, f"variable {name} attrs differ"
        assert a.attrs["spec_hash"] == b.attrs["spec_hash"]


def assert_complete(path: Path) -> None:
    """Every block done and every perturbation output finite."""
    with xr.open_zarr(path) as ds:
        assert np.all(ds["block_status"].values == 1)
        for name in OUTPUTS:
            assert np.all(np.isfinite(ds[name].values)), name


def write(path: Path, text: str) -> Path:
    """Write `text` to `path` and return the path."""
    path.write_text(text)
    return path


def run_here(spec, store, *extra) -> int:
    """`survey run SPEC --store STORE --scheduler synchronous` in this process."""
    from survey.cli import main

    argv = ["run", str(spec), "--store", str(store), "--scheduler", "synchronous"]
    return main([*argv, "--no-progress", *extra])


def start_run(spec, store, cwd, scheduler="synchronous") -> subprocess.Popen:
    """`survey run SPEC --store STORE --scheduler SCHEDULER` as a background process
    (stdout and stderr piped, text)."""
    return subprocess.Popen(
        [sys.executable, "-m", "survey.cli", "run", str(spec), "--store", str(store),
         "--scheduler", scheduler, "--no-progress"],
        cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def kill_after_blocks(run: subprocess.Popen, store: Path, blocks: int = 3, limit=240.0) -> None:
    """kill -9 `run` once `store` has `blocks` finished blocks (or after `limit` s, or
    when it ended by itself), and wait for it."""
    import time

    import zarr

    deadline = time.time() + limit
    while time.time() < deadline and run.poll() is None:
        try:
            done = int((zarr.open_group(store, mode="r")["block_status"][:] == 1).sum())
        except Exception:  # noqa: BLE001 - the store may not exist yet
            done = 0
        if done >= blocks:
            break
        time.sleep(0.05)
    run.kill()
    run.wait()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def dask_command() -> list[str]:
    found = Path(sys.executable).with_name("dask")
    if found.exists():
        return [str(found)]
    which = shutil.which("dask")
    if which is None:
        import pytest

        pytest.skip("the `dask` command is not installed")
    return [which]


def stop(proc: subprocess.Popen) -> None:
    """SIGTERM the process group of `proc`, SIGKILL after 10 s."""
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    except ProcessLookupError:
        pass


@contextlib.contextmanager
def dask_cluster_in(home: Path):
    """tcp://127.0.0.1:PORT of a `dask scheduler` with two single-threaded workers, all
    started in `home` (not the directory of the test's runs); stopped on exit."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask_cli = dask_command()
    procs = []
    logs = []

    def start(args, name):
        log = open(home / f"{name}.log", "w")  # noqa: SIM115 - closed in the finally
        logs.append(log)
        procs.append(
            subprocess.Popen(
                [*dask_cli, *args],
                cwd=home,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        )

    try:
        start(
            ["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
            "scheduler",
        )
        for i in range(2):
            start(
                [
                    "worker",
                    address,
                    "--nthreads",
                    "1",
                    "--no-dashboard",
                    "--local-directory",
                    str(home / f"worker{i}"),
                ],
                f"worker{i}",
            )
        import distributed

        with distributed.Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for proc in reversed(procs):
            stop(proc)
        for log in logs:
            log.close()
