"""One writer per store: a lease beside the store, taken before the first byte of
the store is written and released after the last.

The lease is the file `<store>.lock`, created whole by a hard link from a file
already written (atomic, and safe on NFS and other shared cluster file systems,
unlike flock). It holds the run's record as JSON: host, PID and the PID's start
time, the lease's random `token` and its `generation`, start, heartbeat and the
job ids of its batch workers. A heartbeat thread refreshes it every HEARTBEAT
seconds (its mtime, and its content when the job ids change).

Every write into the store is fenced: a task writes only while the lease file
holds its run's token (`check_lease`), and each block records the generation it
was written under, so that `survey verify` finds a block written under a lease
that is not one of the store's own, however the check raced.

A lease is taken over (docs/store.md, Leases):
- at once when its holder ran on this host and its PID is gone (or now belongs to
  a process started later);
- from any host once its heartbeat is older than STALE_AFTER seconds (the newer of
  the recorded heartbeat and the file's mtime), whatever the file's format;
- once its mtime is UNREADABLE_AFTER seconds old when it is empty or unreadable
  (a lease written by something else, or cut short by a crash).
"""

from __future__ import annotations

import datetime as _dt
import json
import os
import secrets
import socket
import threading
import time
from pathlib import Path

from survey.errors import StoreBusy

__all__ = [
    "HEARTBEAT",
    "STALE_AFTER",
    "UNREADABLE_AFTER",
    "LeaseLost",
    "StoreLock",
    "check_lease",
    "describe_holder",
    "read_lease",
]

HEARTBEAT = 15.0  # s between refreshes of the lease
STALE_AFTER = 120.0  # s without a refresh before another host may take the lease over
# s before an empty or unreadable lease file is stale: such a file is never written by a
# live run of this version (it creates the file whole), so this only has to outlast a
# slow file system's view of a file another writer is still filling in.
UNREADABLE_AFTER = 30.0
_TAKE_OVER_ATTEMPTS = 5


class LeaseLost(RuntimeError):
    """The lease this task was started under is no longer the store's: it must not write."""


def _path(store: Path) -> Path:
    return store.with_name(store.name + ".lock")


def _parse(text: str) -> dict | None:
    """The holder named by a lease file: JSON (this version), or the `key=value` lines
    of filelock's lease marker (earlier versions); None when it names nobody."""
    try:
        found = json.loads(text)
    except ValueError:
        found = dict(line.partition("=")[::2] for line in text.splitlines() if "=" in line)
    if not isinstance(found, dict) or "host" not in found or "pid" not in found:
        return None
    try:
        found["pid"] = int(found["pid"])
        found["heartbeat"] = float(found.get("heartbeat", 0.0))
    except (TypeError, ValueError):
        return None
    return found


def _process_start(pid: int) -> float | None:
    """When process `pid` of this host started [s since the epoch], None if there is none."""
    import psutil  # a dependency of distributed

    try:
        return psutil.Process(pid).create_time()
    except (psutil.NoSuchProcess, psutil.ZombieProcess):
        return None
    except psutil.Error:  # exists, not ours to inspect
        return float("nan")


def _judge(found: dict | None, mtime: float, now: float) -> tuple[str, float, str]:
    """(state, age [s], why) of a lease: state "active", "dead" (its holder is gone)
    or "stale" (no heartbeat for too long, or unreadable for too long)."""
    if found is None:
        age = now - mtime
        if age >= UNREADABLE_AFTER:
            return "stale", age, f"empty or unreadable for {age:.0f} s"
        return "active", age, f"empty or unreadable for {age:.0f} s (being written?)"
    age = now - max(found["heartbeat"], mtime)
    if found["host"] == socket.gethostname():
        started = _process_start(found["pid"])
        recorded = found.get("pid_started")
        if started is None:
            return "dead", age, f"PID {found['pid']} no longer exists"
        if isinstance(recorded, int | float) and started > float(recorded) + 1.0:
            return "dead", age, f"PID {found['pid']} now belongs to another process"
    if age >= STALE_AFTER:
        return "stale", age, f"no heartbeat for {age:.0f} s (timeout {STALE_AFTER:.0f} s)"
    return "active", age, ""


def _inspect(lease: Path) -> tuple[dict | None, os.stat_result] | None:
    """(holder record or None, the file's stat) of the lease file; None if absent."""
    try:
        stat = lease.lstat()
    except FileNotFoundError:
        return None
    try:
        text = lease.read_text(errors="replace")
    except OSError:  # gone since, a folder, not ours to read: judged as unreadable
        text = ""
    return _parse(text), stat


def read_lease(store) -> dict | None:
    """The record of the lease on `store` (host, pid, started, heartbeat, job_ids,
    generation) with `age` [s] since its last heartbeat, `state` ("active", "dead",
    "stale"), `why` and `active`; None when no lease file exists."""
    seen = _inspect(_path(Path(store)))
    if seen is None:
        return None
    found, stat = seen
    state, age, why = _judge(found, stat.st_mtime, time.time())
    record = dict(found) if found is not None else {"host": None, "pid": None}
    record.update(age=age, state=state, why=why, active=state == "active")
    return record


def describe_holder(found: dict) -> str:
    if found.get("pid") is None:
        return f"an unreadable lease file, {found['why']}"
    jobs = found.get("job_ids") or []
    return (
        f"host {found.get('host')!r}, PID {found.get('pid')}, "
        + (f"since {found['started']}, " if found.get("started") else "")
        + f"last heartbeat {found['age']:.0f} s ago"
        + (f", worker jobs {', '.join(map(str, jobs))}" if jobs else "")
    )


def check_lease(lease_file, token: str) -> None:
    """Raise LeaseLost unless the lease file `lease_file` (`StoreLock.lease_path`) holds
    `token`: the fence before each write of a task (one small file read)."""
    try:
        found = _parse(Path(lease_file).read_text())
    except OSError:
        found = None
    if found is None or found.get("token") != token:
        raise LeaseLost(
            f"the lease {str(lease_file)!r} that this task was started under has ended "
            "(the run stopped, or another run took the store over): nothing written"
        )


class StoreLock:
    """The lease of one store for one run (a context manager).

    job_ids: a callable returning the batch job ids of the run's workers, written to
    the lease with every heartbeat that sees them change (empty for local runs).
    option: how messages name the store (the command line's option or argument).
    After entering, `token` and `generation` identify this lease (`check_lease`).
    """

    def __init__(self, store, job_ids=None, log=None, option="--store"):
        self.store = Path(store)
        self.option = option
        self.lease_path = _path(self.store)
        self.job_ids = job_ids or (lambda: ())
        self.log = log
        self.token = secrets.token_hex(16)
        self.generation = 0
        self._record: dict = {}
        self._stop = threading.Event()
        self._thread = None

    @property
    def fence(self) -> tuple[str, str, int]:
        """(absolute lease file, token, generation): what a task needs to fence its
        writes (`check_lease`) and record the generation it wrote under."""
        return os.path.abspath(self.lease_path), self.token, self.generation

    def __enter__(self) -> StoreLock:
        self.lease_path.parent.mkdir(parents=True, exist_ok=True)
        if self.lease_path.is_dir():
            raise StoreBusy(
                f"{self.option} {str(self.store)!r}: its lease path {str(self.lease_path)!r} is a "
                "folder: expected no such folder (remove it)"
            )
        previous = 0
        for _ in range(_TAKE_OVER_ATTEMPTS):
            self._record = self._new_record(previous)
            if self._create():
                break
            seen = _inspect(self.lease_path)
            if seen is None:
                continue  # released in between: try again
            found, stat = seen
            state, age, why = _judge(found, stat.st_mtime, time.time())
            holder = dict(found or {"host": None, "pid": None}, age=age, why=why)
            if state == "active":
                raise StoreBusy(
                    f"{self.option} {str(self.store)!r} is in use by another run "
                    f"({describe_holder(holder)}): expected one run per store; wait for it "
                    "to finish (`survey status` shows it)"
                )
            if self._break(stat):
                previous = int((found or {}).get("generation", 0) or 0)
                if self.log is not None:
                    print(
                        f"taking over the stale lock of {str(self.store)!r} "
                        f"({describe_holder(holder)}: {why})",
                        file=self.log,
                    )
        else:
            raise StoreBusy(
                f"{self.option} {str(self.store)!r}: its lease changed hands "
                f"{_TAKE_OVER_ATTEMPTS} times while taking it over: expected one run per store; "
                "try again"
            )
        self.generation = self._record["generation"]
        self._thread = threading.Thread(target=self._beat, daemon=True, name="store-lease")
        self._thread.start()
        return self

    def _new_record(self, previous: int) -> dict:
        return {
            "host": socket.gethostname(),
            "pid": os.getpid(),
            "pid_started": _process_start(os.getpid()),
            "token": self.token,
            # unique and increasing: microseconds since the epoch, after any lease taken over
            "generation": max(time.time_ns() // 1000, previous + 1),
            "started": _now(),
            "heartbeat": time.time(),
            "job_ids": [str(j) for j in self.job_ids()],
        }

    def _tmp(self) -> Path:
        return self.lease_path.with_name(f"{self.lease_path.name}.{self.token}.tmp")

    def _create(self) -> bool:
        """Create the lease file whole (written, then hard-linked into place)."""
        tmp = self._tmp()
        tmp.write_text(json.dumps(self._record))
        try:
            os.link(tmp, self.lease_path)
            return True
        except FileExistsError:
            return False
        finally:
            tmp.unlink(missing_ok=True)

    def _break(self, judged: os.stat_result) -> bool:
        """Remove the stale lease file judged by `judged`, not one that replaced it."""
        aside = self.lease_path.with_name(f"{self.lease_path.name}.break.{self.token}")
        try:
            os.rename(self.lease_path, aside)
        except FileNotFoundError:
            return False  # another contender broke it first
        moved = aside.stat()
        if (moved.st_dev, moved.st_ino) != (judged.st_dev, judged.st_ino):
            # a new lease replaced the stale one since it was judged: put it back
            try:
                os.link(aside, self.lease_path)
            except FileExistsError:
                pass  # a third run took it meanwhile: the displaced holder is fenced off
            aside.unlink(missing_ok=True)
            return False
        aside.unlink(missing_ok=True)
        return True

    def _beat(self) -> None:
        while not self._stop.wait(HEARTBEAT):
            try:
                check_lease(self.lease_path, self.token)
            except LeaseLost:
                return  # taken over: every further write of this run is fenced off
            jobs = [str(j) for j in self.job_ids()]
            self._record["heartbeat"] = time.time()
            try:
                if jobs != self._record["job_ids"]:
                    self._record["job_ids"] = jobs
                    tmp = self._tmp()
                    tmp.write_text(json.dumps(self._record))
                    os.replace(tmp, self.lease_path)
                else:
                    os.utime(self.lease_path)
            except OSError:
                pass  # a transient file-system error: the next beat tries again

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        try:
            check_lease(self.lease_path, self.token)
        except LeaseLost:
            return  # taken over: the file is another run's now
        self.lease_path.unlink(missing_ok=True)


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
