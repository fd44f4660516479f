"""Where the blocks run: in this process, one block after another or on a pool of
threads, chosen by the predicted cost (auto, the default), on an embedded local
Dask cluster of processes, a running `dask scheduler`, or Slurm/PBS through
dask-jobqueue. Every executor yields (item, result or exception) as tasks finish,
so progress and failures are handled in one place."""

from __future__ import annotations

import contextlib
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from numbers import Integral

__all__ = [
    "AUTO_SECONDS",
    "SCHEDULERS",
    "Executor",
    "WorkerRetired",
    "check_scheduler",
    "choose_scheduler",
    "jobqueue_cluster",
    "open_executor",
    "release_core",
    "worker_closing",
]

SCHEDULERS = ("auto", "local", "threads", "synchronous", "slurm", "pbs")
# auto: a survey the cost model puts under this many seconds of one core runs in this
# process one block after another; a longer one on a pool of threads, one per core.
# The kernels release the GIL (the time-domain kernel is compiled nogil, numpy's large
# array operations release it), so threads share the compiled kernels and the parsed
# spec, and start in milliseconds where a local cluster of processes takes seconds.
AUTO_SECONDS = 2.0
_TCP = re.compile(r"^tcp://[^\s:/]+:\d+$")
DEFAULT_WORKERS = 2
LIFETIME_MARGIN = 300  # s: a jobqueue worker retires this long before its walltime ends
# s to wait, when a run stops early, for the tasks its workers already execute (a block
# takes about 0.5 s, a sweep segment about 5 s): the lease is held until they are done,
# and no worker process is killed mid-block (its semaphores would leak)
DRAIN_SECONDS = 60.0


def check_scheduler(scheduler: str, workers: int | None) -> None:
    """ValueError naming the option when --scheduler or --workers is not usable."""
    if not isinstance(scheduler, str):
        raise ValueError(
            f"--scheduler {scheduler!r} is invalid: expected a string, one of "
            f"{', '.join(SCHEDULERS)} or tcp://HOST:PORT"
        )
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, Integral)):
        raise ValueError(f"--workers {workers!r} is invalid: expected an integer >= 1")
    if scheduler not in SCHEDULERS and not _TCP.match(scheduler):
        raise ValueError(
            f"--scheduler {scheduler!r} is unknown: expected one of "
            f"{', '.join(SCHEDULERS)} or tcp://HOST:PORT"
        )
    if workers is not None and workers < 1:
        raise ValueError(f"--workers {workers!r} is invalid: expected an integer >= 1")


def choose_scheduler(scheduler: str, predicted_seconds: float) -> str:
    """The scheduler to open: "auto" becomes "synchronous" (in this process) when the
    survey is predicted to take under AUTO_SECONDS of one core, "threads" otherwise."""
    if scheduler != "auto":
        return scheduler
    return "synchronous" if predicted_seconds < AUTO_SECONDS else "threads"


class Executor:
    """Runs fn over items; `results` yields (item, result | BaseException)."""

    dashboard: str | None = None
    description = ""
    job_ids: Sequence[str] = ()  # batch jobs submitted so far (slurm, pbs), as submitted

    def results(self, fn: Callable, items: Iterable, after: dict | None = None) -> Iterator:
        """Yield (item, result | exception) as tasks finish. after: position of an item
        -> position of the item it must wait for (a sweep's previous segment); `fn`
        then gets that item's result as a second argument it may ignore."""
        raise NotImplementedError

    def warm(self, fn: Callable, *args) -> None:
        """Start `fn(*args)` on every worker there is now, before any block: it loads
        what each block needs (`run.warm_up`). Blocks may start before it ends."""


class _Synchronous(Executor):
    description = "synchronous (one process, no Dask)"

    def results(self, fn, items, after=None):
        for item in items:  # in order: a predecessor always comes first
            try:
                yield item, fn(item)
            except Exception as err:  # noqa: BLE001 - reported per block by the caller
                yield item, err


class _Threads(Executor):
    """A pool of threads in this process (no Dask): the blocks share the imported
    modules, the compiled kernels and the parsed spec. At most `n` blocks compute at
    once (one per core); a block that has computed writes its chunks while the next
    one computes (`release_core`), so the pool has a writer thread per core too."""

    def __init__(self, n: int):
        self.n = n
        self.description = f"{n} threads in this process (no Dask), writes beside compute"

    def warm(self, fn, *args):
        # one warm process: a thread warms it while the main thread writes the template
        self.warming = threading.Thread(target=fn, args=args, daemon=True)
        self.warming.start()

    def results(self, fn, items, after=None):
        from concurrent.futures import ThreadPoolExecutor

        if getattr(self, "warming", None) is not None:  # the first blocks find it warm
            self.warming.join()

        items, after = list(items), after or {}
        computing = threading.BoundedSemaphore(self.n)
        stopped = threading.Event()
        pool = ThreadPoolExecutor(2 * self.n, thread_name_prefix="survey-block")
        running = {}  # future -> position

        def task(item, *previous):
            computing.acquire()
            _core.release = computing.release
            try:
                if stopped.is_set():  # the run ended while this task waited for a core
                    raise CancelledError("the run stopped before this block started")
                return fn(item, *previous)
            finally:
                release_core()

        def submit(i, *previous):
            running[pool.submit(task, items[i], *previous)] = i

        try:
            for i in range(len(items)):
                if i not in after:
                    submit(i)
            for i, outcome in _finished(running, _followers(after), submit):
                yield items[i], outcome
        finally:  # stopped early (a signal, an error): the blocks computing finish first
            stopped.set()
            pool.shutdown(wait=True, cancel_futures=True)


def _followers(after: dict[int, int]) -> dict[int, list[int]]:
    """position -> the positions chained after it (the inverse of `after`)."""
    waiting: dict[int, list[int]] = {}
    for i, j in after.items():
        waiting.setdefault(j, []).append(i)
    return waiting


def _finished(running: dict, waiting: dict, submit: Callable) -> Iterator:
    """Yield (position, result | exception) as the futures of `running` finish; each
    finished item's followers are submitted with its result, or fail with its error
    (as in Dask: a task chained after a failed one fails)."""
    from concurrent.futures import FIRST_COMPLETED, wait

    while running:
        done, _ = wait(running, return_when=FIRST_COMPLETED)
        for future in done:
            error = future.exception()
            outcome = future.result() if error is None else error
            finished = [(running.pop(future), outcome, error)]
            while finished:
                i, outcome, error = finished.pop()
                yield i, outcome
                for k in waiting.pop(i, ()):
                    if error is None:
                        submit(k, outcome)
                    else:
                        finished.append((k, error, error))


class CancelledError(RuntimeError):
    """A block not run because its run had stopped."""


class WorkerRetired(RuntimeError):
    """A block computed on a Dask worker that closed before it was written."""


_core = threading.local()  # .release: how the task on this thread gives up its core


def release_core() -> None:
    """Let the next block compute on this core while the calling task goes on (writing
    what it computed): a thread of `_Threads` gives back its core, a task on a Dask
    worker secedes from the worker's thread pool. Elsewhere (one process, one block
    after another) nothing happens. The task's result still arrives when it returns."""
    release = getattr(_core, "release", None)
    if release is not None:
        _core.release = None
        release()
    else:
        _secede_unless_closing()


def _secede_unless_closing() -> None:
    """Secede from the Dask worker's thread pool, unless the worker is closing.

    A closing worker (retired at its lifetime, scaled down, stopped) shuts its pool
    down holding distributed's `threads_lock` while it joins the pool's threads, and
    `secede` takes that lock: a task seceding then would wait for the join's timeout,
    and the job be killed meanwhile (a retiring batch job ended CANCELLED, not
    COMPLETED). A task on a closing worker stays in the pool and returns."""
    worker = _dask_worker()
    if worker is not None and not _closing(worker):
        from distributed import secede

        secede()


def worker_closing() -> bool:
    """True in a task on a Dask worker that is retiring or closing. The scheduler
    has already handed that worker's tasks to others (a retired worker's running
    tasks are recomputed elsewhere, its results dropped), so such a task must not
    write: its chunks would have two writers, and the batch job may be cancelled
    mid-write. False anywhere else."""
    worker = _dask_worker()
    return worker is not None and _closing(worker)


def _dask_worker():
    """The Dask worker this task runs on, or None."""
    if "distributed" not in sys.modules:  # not imported: not in a Dask worker
        return None
    from distributed import get_worker

    try:
        return get_worker()
    except ValueError:
        return None


def _closing(worker) -> bool:
    from distributed.core import Status

    pool = worker.executors.get("default")
    closing = (Status.closing_gracefully, Status.closing, Status.closed, Status.failed)
    return worker.status in closing or getattr(pool, "_shutdown", False)


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class _Distributed(Executor):
    def __init__(self, client, description, fresh=False):
        self.client = client
        self.description = description
        self.fresh = fresh  # workers started for this executor (the local cluster)
        services = client.scheduler_info().get("services", {})
        self.dashboard = client.dashboard_link if "dashboard" in services else None

    def warm(self, fn, *args):
        # Only the workers of a local cluster are fresh: those of a running scheduler
        # (tcp://) are shared and long-lived, a batch cluster has none yet.
        if not self.fresh:
            return
        workers = self.client.scheduler_info().get("workers", {})
        self.warming = [  # submitted first: each worker runs its own before any block
            self.client.submit(fn, *args, workers=[w], allow_other_workers=False, pure=False)
            for w in workers
        ]

    def results(self, fn, items, after=None):
        from distributed import as_completed

        items, after = list(items), after or {}
        if after:  # chained tasks: each waits for its predecessor's future
            futures = []
            for i, item in enumerate(items):
                previous = futures[after[i]] if i in after else None
                futures.append(self.client.submit(fn, item, previous, pure=False))
        else:
            futures = self.client.map(fn, items, pure=False)
        item_of = {f.key: item for f, item in zip(futures, items, strict=True)}
        try:
            for future in as_completed(futures):
                item = item_of.pop(future.key)
                if future.status == "error":
                    yield item, future.exception()
                else:
                    yield item, future.result()
                future.release()
        finally:  # stopped early (a signal, an error): nothing of this run may go on writing
            self.drain([f for f in futures if f.key in item_of])

    def drain(self, futures, limit: float = DRAIN_SECONDS) -> None:
        """Cancel `futures` and wait (up to `limit` s) until no worker still executes one:
        a cancelled task that already runs is not stopped by Dask, and the lease of the
        run must outlast it (its writes are fenced in any case)."""
        if not futures:
            return
        keys = {f.key for f in futures}
        with contextlib.suppress(Exception):
            self.client.cancel(futures, force=True)
        deadline = time.monotonic() + limit
        while time.monotonic() < deadline:
            try:
                busy = self.client.run(_executing, keys, on_error="ignore")
            except Exception:  # noqa: BLE001 - the cluster is gone: nothing runs there
                return
            if not any(busy.values()):
                return
            time.sleep(0.2)


def _executing(keys, dask_worker=None) -> list:
    """Which of `keys` the worker this runs on is executing now (run by `Client.run`)."""
    state = dask_worker.state
    return [ts.key for ts in (*state.executing, *state.long_running) if ts.key in keys]


def jobqueue_cluster(kind: str, workers: int | None):
    """A dask-jobqueue cluster configured from the standard dask config files
    (jobqueue.slurm.* / jobqueue.pbs.*), with worker lifetimes inside the
    walltime so that a walltime kill never lands in the middle of a block."""
    import dask.config

    try:
        import dask_jobqueue
    except ImportError:
        raise ValueError(
            f"--scheduler {kind!r} needs dask-jobqueue: expected "
            "`pip install 'gear-survey[cluster]'`"
        ) from None
    # Importing dask_jobqueue makes Ctrl-C call sys.exit() (exit 0, no summary): restore it.
    handler = signal.getsignal(signal.SIGINT)
    is_main = threading.current_thread() is threading.main_thread()
    if getattr(handler, "__module__", "") == "dask_jobqueue.runner" and is_main:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    cls = {"slurm": dask_jobqueue.SLURMCluster, "pbs": dask_jobqueue.PBSCluster}[kind]
    submitted: list[str] = []
    walltime = str(dask.config.get(f"jobqueue.{kind}.walltime", None) or "01:00:00")
    total = walltime_seconds(walltime, kind)
    # Retire before the walltime: margin up to LIFETIME_MARGIN, stagger within it, so a
    # batch kill never lands mid-block; the adaptive cluster submits fresh jobs.
    margin = min(LIFETIME_MARGIN, total // 5)
    lifetime = ["--lifetime", f"{total - margin}s", "--lifetime-stagger", f"{margin // 2}s"]
    configured = list(dask.config.get(f"jobqueue.{kind}.worker-extra-args", None) or [])
    try:
        cluster = cls(
            job_cls=_reporting(cls.job_cls, kind, submitted),
            walltime=walltime,
            worker_extra_args=configured + lifetime,
        )
    except ValueError as err:  # e.g. jobqueue.slurm.cores or .memory not configured
        raise ValueError(
            f"--scheduler {kind!r}: dask-jobqueue refused the configuration "
            f"(dask config jobqueue.{kind}.*): {err}"
        ) from None
    cluster.submitted_job_ids = submitted
    cluster.adapt(minimum_jobs=1, maximum_jobs=workers or DEFAULT_WORKERS)
    return cluster


def _reporting(job_cls, kind: str, submitted: list):
    """job_cls that prints each batch job id as it is submitted (first jobs, replacements
    after a walltime retirement or a lost job), and appends it to `submitted`."""

    from tqdm.auto import tqdm

    class Reporting(job_cls):
        async def start(self):
            await super().start()  # sbatch / qsub returned: self.job_id is known
            submitted.append(self.job_id)
            tqdm.write(
                f"{kind}: submitted batch job {self.job_id} (dask worker {self.name})",
                file=sys.stderr,
            )

    Reporting.__name__ = Reporting.__qualname__ = job_cls.__name__
    return Reporting


def walltime_seconds(walltime: str, kind: str) -> int:
    """Seconds in a batch walltime.

    Slurm: minutes, minutes:seconds, hours:minutes:seconds, days-hours,
    days-hours:minutes, days-hours:minutes:seconds. PBS: [[hours:]minutes:]seconds.
    """
    try:
        days, _, clock = walltime.rpartition("-")
        parts = [int(p) for p in clock.split(":")]
        if days:
            parts += [0] * (3 - len(parts))  # days-hours[:minutes[:seconds]]
            return int(days) * 86400 + parts[0] * 3600 + parts[1] * 60 + parts[2]
        if kind == "slurm" and len(parts) < 3:
            parts = parts + [0] if len(parts) == 1 else parts  # minutes[:seconds]
            return parts[0] * 60 + parts[1]
        hours, minutes, seconds = ([0] * (3 - len(parts)) + parts)[-3:]
        return hours * 3600 + minutes * 60 + seconds
    except (ValueError, IndexError):
        raise ValueError(
            f"jobqueue.{kind}.walltime {walltime!r} is not a walltime: expected e.g. '02:00:00'"
        ) from None


@contextlib.contextmanager
def _main_not_rerun() -> Iterator[None]:
    """Keep spawned worker processes from running the main script again.

    Dask starts local workers with multiprocessing's "spawn" method
    (distributed.worker.multiprocessing-method), which runs the main module in every
    child, as a script (`__main__.__file__`) or by name (`python -m`), unless its body
    is guarded by `if __name__ == "__main__":`. A plain script calling `survey.run`
    would then start a cluster inside each worker ("Nanny failed to start"). The
    workers need nothing from the main module (their tasks are survey functions), so
    while the cluster lives the main module carries neither, as in a notebook, where
    spawn runs nothing.
    """
    main = sys.modules.get("__main__")
    if main is None:
        yield
        return
    saved = {k: vars(main)[k] for k in ("__file__", "__spec__") if k in vars(main)}
    vars(main).pop("__file__", None)
    main.__spec__ = None
    try:
        yield
    finally:
        vars(main).update(saved)


@contextlib.contextmanager
def open_executor(scheduler: str, workers: int | None) -> Iterator[Executor]:
    """The executor for --scheduler (see check_scheduler), closed on exit."""
    check_scheduler(scheduler, workers)
    if scheduler == "auto":
        raise ValueError("--scheduler 'auto' is resolved by choose_scheduler before opening")
    if scheduler == "synchronous":
        yield _Synchronous()
        return
    if scheduler == "threads":
        yield _Threads(workers or cores())
        return
    from distributed import Client, LocalCluster

    with contextlib.ExitStack() as stack:
        job_ids: Sequence[str] = ()
        if scheduler.startswith("tcp://"):
            client = stack.enter_context(Client(scheduler))
            description = f"Dask scheduler at {scheduler}"
        else:
            if scheduler == "local":
                n = workers or DEFAULT_WORKERS
                stack.enter_context(_main_not_rerun())
                cluster = LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0"
                )
                description = f"local Dask cluster, {n} single-threaded worker processes"
            else:
                cluster = jobqueue_cluster(scheduler, workers)
                job_ids = cluster.submitted_job_ids  # grows as the cluster submits jobs
                description = (
                    f"{scheduler} cluster through dask-jobqueue, up to "
                    f"{workers or DEFAULT_WORKERS} batch jobs (ids printed as submitted)"
                )
            stack.enter_context(cluster)
            client = stack.enter_context(Client(cluster))
        executor = _Distributed(client, description, fresh=scheduler == "local")
        executor.job_ids = job_ids
        yield executor
