"""Where the blocks run: an embedded local Dask cluster (default), threads, a
plain loop for debugging, a running `dask scheduler`, or Slurm/PBS through
dask-jobqueue. Every executor yields (item, result or exception) as tasks
finish, so progress and failures are handled in one place."""

from __future__ import annotations

import contextlib
import re
from collections.abc import Callable, Iterable, Iterator

import dask.config

__all__ = ["SCHEDULERS", "Executor", "check_scheduler", "jobqueue_cluster", "open_executor"]

SCHEDULERS = ("local", "threads", "synchronous", "slurm", "pbs")
_TCP = re.compile(r"^tcp://[^\s:/]+:\d+$")
DEFAULT_WORKERS = 2
LIFETIME_MARGIN = 300  # s: a jobqueue worker retires this long before its walltime ends


def check_scheduler(scheduler: str, workers: int | None) -> None:
    """ValueError naming the option when --scheduler or --workers is not usable."""
    if scheduler not in SCHEDULERS and not _TCP.match(scheduler):
        raise ValueError(
            f"--scheduler {scheduler!r} is unknown: expected one of "
            f"{', '.join(SCHEDULERS)} or tcp://HOST:PORT"
        )
    if workers is not None and workers < 1:
        raise ValueError(f"--workers {workers!r} is invalid: expected an integer >= 1")


class Executor:
    """Runs fn over items; `results` yields (item, result | BaseException)."""

    dashboard: str | None = None
    description = ""

    def results(self, fn: Callable, items: Iterable) -> Iterator:
        raise NotImplementedError


class _Synchronous(Executor):
    description = "synchronous (one process, no Dask)"

    def results(self, fn, items):
        for item in items:
            try:
                yield item, fn(item)
            except Exception as err:  # noqa: BLE001 - reported per block by the caller
                yield item, err


class _Distributed(Executor):
    def __init__(self, client, description):
        self.client = client
        self.description = description
        self.dashboard = getattr(client, "dashboard_link", None)

    def results(self, fn, items):
        from distributed import as_completed

        items = list(items)
        futures = self.client.map(fn, items, pure=False)
        item_of = {f.key: item for f, item in zip(futures, items, strict=True)}
        for future in as_completed(futures):
            item = item_of.pop(future.key)
            if future.status == "error":
                yield item, future.exception()
            else:
                yield item, future.result()
            future.release()


def jobqueue_cluster(kind: str, workers: int | None):
    """A dask-jobqueue cluster configured from the standard dask config files
    (jobqueue.slurm.* / jobqueue.pbs.*), with worker lifetimes inside the
    walltime so that a walltime kill never lands in the middle of a block."""
    try:
        import dask_jobqueue
    except ImportError:
        raise ValueError(
            f"--scheduler {kind!r} needs dask-jobqueue: expected "
            "`pip install 'gear-survey[cluster]'`"
        ) from None
    cls = {"slurm": dask_jobqueue.SLURMCluster, "pbs": dask_jobqueue.PBSCluster}[kind]
    walltime = dask.config.get(f"jobqueue.{kind}.walltime", None) or "01:00:00"
    lifetime = max(60, _seconds(walltime) - LIFETIME_MARGIN)
    cluster = cls(
        walltime=walltime,
        worker_extra_args=[
            "--lifetime",
            f"{lifetime}s",
            "--lifetime-stagger",
            f"{min(120, lifetime // 10)}s",
        ],
    )
    cluster.adapt(minimum_jobs=1, maximum_jobs=workers or DEFAULT_WORKERS)
    return cluster


def _seconds(walltime: str) -> int:
    parts = [int(p) for p in walltime.split(":")]
    while len(parts) < 3:
        parts.insert(0, 0)
    hours, minutes, seconds = parts[-3:]
    return hours * 3600 + minutes * 60 + seconds


@contextlib.contextmanager
def open_executor(scheduler: str, workers: int | None) -> Iterator[Executor]:
    """The executor for --scheduler (see check_scheduler), closed on exit."""
    check_scheduler(scheduler, workers)
    if scheduler == "synchronous":
        yield _Synchronous()
        return
    from distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        if scheduler.startswith("tcp://"):
            client = stack.enter_context(Client(scheduler))
            description = f"Dask scheduler at {scheduler}"
        else:
            if scheduler == "local":
                n = workers or DEFAULT_WORKERS
                cluster = LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0"
                )
                description = f"local Dask cluster, {n} single-threaded worker processes"
            elif scheduler == "threads":
                n = workers or DEFAULT_WORKERS
                cluster = LocalCluster(
                    n_workers=1, threads_per_worker=n, processes=False, dashboard_address=":0"
                )
                description = f"Dask threads, {n} threads in one process"
            else:
                cluster = jobqueue_cluster(scheduler, workers)
                description = f"{scheduler} cluster through dask-jobqueue"
            stack.enter_context(cluster)
            client = stack.enter_context(Client(cluster))
        yield _Distributed(client, description)
