"""Leases that recover (survey/engine/lock.py): a dead holder on this host is taken over
at once, a holder on another host once its heartbeat is older than the timeout
whatever the file's format, an empty or unreadable lease file once it is 30 s old;
`survey status` tells an active run from a dead one; every task write is fenced."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time

import pytest

from survey.cli import main
from survey.engine import lock
from survey.engine.lock import (
    STALE_AFTER,
    UNREADABLE_AFTER,
    LeaseLost,
    StoreLock,
    check_lease,
    read_lease,
)
from survey.errors import StoreBusy


def _dead_pid() -> int:
    """The PID of a process of this host that has exited."""
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _lease_file(store, text: str, age: float = 0.0):
    """Write the lease file of `store` with `text`, its mtime `age` seconds ago."""
    path = store.with_name(store.name + ".lock")
    path.write_text(text)
    then = time.time() - age
    os.utime(path, (then, then))
    return path


def _record(host: str, pid: int, heartbeat: float) -> str:
    return json.dumps({"host": host, "pid": pid, "token": "t" * 32, "heartbeat": heartbeat})


# filelock's lease marker (filelock 4.6), as earlier versions of gear-survey wrote it
def _filelock_marker(host: str, pid: int) -> str:
    lines = [f"pid={pid}", f"host={host}", "mode=lease", f"token={'a' * 32}", "duration=120.0"]
    return "\n".join(["filelock/2", *lines]) + "\n"


def test_a_dead_holder_on_this_host_is_taken_over_at_once(tmp_path, capsys):
    store = tmp_path / "s.zarr"
    _lease_file(store, _record(socket.gethostname(), _dead_pid(), time.time()))
    with StoreLock(store, log=sys.stderr) as held:
        check_lease(held.lease_path, held.token)
    assert "no longer exists" in capsys.readouterr().err
    assert not held.lease_path.exists()  # released


def test_a_live_holder_on_this_host_is_refused_naming_it(tmp_path):
    store = tmp_path / "s.zarr"
    with StoreLock(store), pytest.raises(StoreBusy, match=r"PID \d+"):
        StoreLock(store).__enter__()


@pytest.mark.parametrize(
    "text",
    [
        lambda age: _record("another-host", 4242, time.time() - age),
        lambda age: _filelock_marker("another-host", 4242),
    ],
    ids=["this version's record", "filelock marker"],
)
def test_another_hosts_lease_is_taken_over_once_its_heartbeat_is_older_than_the_timeout(
    tmp_path, text
):
    store = tmp_path / "s.zarr"
    _lease_file(store, text(STALE_AFTER - 30), age=STALE_AFTER - 30)
    with pytest.raises(StoreBusy, match="another-host"):
        StoreLock(store).__enter__()
    _lease_file(store, text(STALE_AFTER + 5), age=STALE_AFTER + 5)
    with StoreLock(store) as held:  # taken over on the first try, not after watching it
        assert json.loads(held.lease_path.read_text())["token"] == held.token


@pytest.mark.parametrize("text", ["", "\x00garbage{", "{}"], ids=["empty", "garbage", "no holder"])
def test_an_empty_or_unreadable_lease_is_stale_once_30_s_old(tmp_path, text):
    store = tmp_path / "s.zarr"
    _lease_file(store, text, age=1.0)  # as if its writer were still filling it in
    with pytest.raises(StoreBusy, match="unreadable"):
        StoreLock(store).__enter__()
    _lease_file(store, text, age=UNREADABLE_AFTER + 1)
    with StoreLock(store):
        pass


def test_status_tells_an_active_run_from_a_dead_one(tmp_path, capsys):
    from tests.engine_helpers import run_here, write

    spec = write(
        tmp_path / "s.toml",
        'name = "s"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
        "[grid]\nsun_tpm_amount = [0.0, 20e-6]\n",
    )
    store = tmp_path / "s.zarr"
    assert run_here(spec, store) == 0
    capsys.readouterr()
    with StoreLock(store):
        assert main(["status", str(store)]) == 0
        assert "run active: host" in capsys.readouterr().out
    _lease_file(store, _record(socket.gethostname(), _dead_pid(), time.time()))
    assert read_lease(store)["state"] == "dead"
    assert main(["status", str(store)]) == 0
    out = capsys.readouterr().out
    assert "no run active" in out and "dead" in out and "no longer exists" in out
    # verify --repair takes the dead run's lease over at once, it does not refuse
    assert main(["verify", str(store), "--repair"]) == 0


def test_a_write_is_fenced_once_the_lease_changed_hands(tmp_path, monkeypatch):
    store = tmp_path / "s.zarr"
    first = StoreLock(store).__enter__()
    fence = first.fence
    check_lease(*fence[:2])
    # the first run is judged dead (as after kill -9) and a second run takes over
    monkeypatch.setattr(lock, "_process_start", lambda pid: None)
    with StoreLock(store) as second:
        assert second.generation > first.generation
        with pytest.raises(LeaseLost, match="nothing written"):
            check_lease(*fence[:2])
        first.__exit__(None, None, None)  # the displaced run ends: it leaves the lease be
        check_lease(second.lease_path, second.token)
