"""Running a survey: check everything, write the template (or resume), run the
blocks that are not done on the chosen scheduler with progress, and record
the run. Bad input raises before anything is written."""

from __future__ import annotations

import contextlib
import datetime as _dt
import functools
import logging
import os
import pickle
import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm  # a widget in Jupyter, text elsewhere

from ..errors import SpecError, StoreMismatch
from ..spec.model import Spec, load_spec, parse_spec
from .blocks import BlockLayout, plan_blocks
from .guards import SizeLimits, check_size, check_store_path
from .lock import StoreLock, check_lease
from .methods import METHODS, check_stiffness
from .progress import Progress, new_topic, reporter
from .schedulers import (
    AUTO_SECONDS,
    WorkerRetired,
    check_scheduler,
    choose_scheduler,
    open_executor,
    release_core,
    worker_closing,
)
from .store.format import (
    BLOCK_DONE,
    BLOCK_FAILED,
    BLOCK_PARTIAL,
    FINISHED,
    POINT_FAILED,
    stored_names,
)
from .store.read import array_names, failure_totals, read_block_status, read_state
from .store.reuse import compute_reusing, describe, plan_reuse
from .store.write import (
    create_store,
    finish_store,
    open_store_for,
    record_lease,
    state_width,
    write_block,
)

__all__ = [
    "RunSummary",
    "check_inputs",
    "default_store",
    "examine_store",
    "prepare",
    "run_block",
    "run_survey",
]


@dataclass
class RunSummary:
    """What a run did: block and point counts, failures with messages, time [s]."""

    store: Path
    n_blocks: int
    n_points: int
    computed_blocks: int = 0
    resumed_blocks: int = 0
    failed_blocks: int = 0
    failed_points: int = 0
    lost_blocks: int = 0
    store_failed_blocks: int = 0  # in the whole store, this run and earlier ones
    store_failed_points: int = 0
    store_unfinished_blocks: int = 0
    reused_points: int = 0  # copied from the --reuse store
    seconds: float = 0.0
    messages: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Nothing failed or was lost, in this run or in the blocks it resumed."""
        return (
            self.store_failed_blocks == 0
            and self.store_failed_points == 0
            and self.store_unfinished_blocks == 0
            and self.lost_blocks == 0
        )


def default_store(spec: Spec) -> Path:
    """store/<name>.zarr in the working directory (docs/spec.md)."""
    return Path("store") / f"{spec.name}.zarr"


def check_inputs(spec_path, store=None, scheduler="auto", workers=None, limits=None):
    """Check spec, method, scheduler, size and the store path; raise SpecError before
    anything is written. Returns (spec, store path). spec_path: a spec file or a Spec."""
    spec = spec_path if isinstance(spec_path, Spec) else load_spec(spec_path)
    method = METHODS[spec.method]
    try:
        check_stiffness(spec)
        method.check(spec)
        check_scheduler(scheduler, workers)
    except ValueError as err:
        raise SpecError(str(err)) from None
    if store is not None and (not isinstance(store, str | os.PathLike) or not str(store)):
        raise SpecError(
            f"--store {store!r} is invalid: expected the path of the store's folder "
            "(a str or os.PathLike), e.g. store/survey.zarr"
        )
    store = Path(store) if store is not None else default_store(spec)
    check_store_path(store)
    check_size(spec, method, store, limits or SizeLimits())
    return spec, store


def examine_store(spec, store, overwrite=False):
    """(layout, resume) for `spec` on `store`; StoreMismatch if the store cannot be
    resumed (another spec, an older release, damaged metadata). Reads only."""
    method = METHODS[spec.method]
    resume = open_store_for(store, spec, overwrite)
    layout = plan_blocks(spec, method)
    if resume:  # the store's chunks are the truth: the cost model may have changed since
        _, attrs = read_block_status(store)
        missing = sorted(set(stored_names(method, spec)) - array_names(store))
        if missing:
            raise StoreMismatch(
                f"--store {str(store)!r} was written by gear-survey "
                f"{attrs.get('package_version')} without {missing[0]!r}, which this version "
                "writes: expected --overwrite to recompute it"
            )
        layout = BlockLayout(tuple(spec.grid), spec.shape, tuple(attrs["block_chunks"]))
        if layout.n_blocks != attrs["n_blocks"]:
            raise StoreMismatch(
                f"--store {str(store)!r} has an inconsistent block layout "
                f"({attrs['n_blocks']} blocks for chunks {attrs['block_chunks']}):"
                " expected --overwrite to rebuild it"
            )
    return layout, resume


def prepare(spec_path, store=None, scheduler="auto", workers=None, overwrite=False, limits=None):
    """Every check of `survey run` without running: (spec, layout, store, resume)."""
    spec, store = check_inputs(spec_path, store, scheduler, workers, limits)
    layout, resume = examine_store(spec, store, overwrite)
    return spec, layout, store, resume


@functools.lru_cache(maxsize=8)
def _spec(text: str, systems: bytes) -> Spec:
    # Checked by `survey run` already; the systems travel with the task, so a worker
    # needs no system file (another host, another working directory).
    return parse_spec(text, check_values=False, systems=pickle.loads(systems))


def warm_up(text: str, systems: bytes) -> None:
    """Compute one point of the survey and drop it, so that the blocks of a fresh
    worker find its imports done, its compiled kernels loaded and its spec parsed
    (the first block of a cold worker took about 1 s longer). Runs on a worker."""
    spec = _spec(text, systems)
    values = {a: v[:1] for a, v in spec.grid.items()}
    with contextlib.suppress(Exception):  # a point that fails fails again in its block
        METHODS[spec.method].compute(spec, values)


def run_block(task, previous=None) -> tuple[int, int, int, str, int]:
    """Compute and write one block; runs on a worker.

    task = (store, spec_text, pickled systems, chunks, block, progress topic or None,
    reuse plan or None, fence (`StoreLock.fence`) or None). Returns (block, status,
    failed points, message, points copied by the plan); the points are reported to the
    run's progress bar as they finish. An exception inside the method is recorded as a failed
    block with NaN outputs, never raised; LeaseLost is raised, with nothing written,
    once the run's lease is no longer the store's. A segment of a chained sweep starts
    from the end state its previous segment stored (`previous` is that task's result,
    passed only to order the tasks).
    """
    store, text, systems, chunks, block, topic, plan, fence = task
    if fence is not None:  # a task of a run that has ended computes nothing
        check_lease(*fence[:2])
    spec = _spec(text, systems)
    layout = BlockLayout(tuple(spec.grid), spec.shape, tuple(chunks))
    values = {a: v[s] for (a, v), s in zip(spec.grid.items(), layout.region(block), strict=True)}
    method = METHODS[spec.method]
    start = time.perf_counter()
    state, before = None, None
    if state_width(spec, method, layout):
        axis = next(a for a in layout.axes if a in method.sequential_axes)
        before = layout.previous_segment(block, axis)
        state = None if before is None else read_state(store, before)
    copied = 0
    try:
        if state is not None and np.isnan(state).all():
            # The previous segment holds no end state (it failed, or --reuse copied it):
            # starting from rest instead would be silently wrong.
            state = None
            if plan is None or not plan.candidates:
                raise RuntimeError(_NO_STATE.format(before=before))
        if plan is not None and plan.candidates:
            result, copied = compute_reusing(
                plan, spec, values, layout.region(block), layout.chunks, state
            )
            if before is not None and state is None and copied < layout.size(block):
                raise RuntimeError(_NO_STATE.format(before=before))
        else:
            result = method.compute(spec, values, state, _stopping(reporter(topic, block)))
        status = BLOCK_PARTIAL if result.n_failed else BLOCK_DONE
        message = "; ".join(result.messages)
    except WorkerRetired:
        raise  # nothing to record: another worker computes this block
    except Exception as err:  # noqa: BLE001 - recorded in the store, the survey goes on
        result = method.empty(spec, values, POINT_FAILED)
        status, message = BLOCK_FAILED, f"{type(err).__name__}: {err}"
        copied = 0
    seconds = time.perf_counter() - start
    release_core()  # the next block computes while this one writes
    if worker_closing():
        raise WorkerRetired(_RETIRED)
    write_block(store, layout, block, result, status, message, seconds, lease=fence)
    return block, status, result.n_failed, message, copied


_RETIRED = "the worker closed before the block was written: another worker computes it"


def _stopping(report):
    """The progress callback of a block, which also stops it (WorkerRetired) once its
    Dask worker is closing: a worker retiring at its lifetime then exits within a
    point, not a whole block, so its batch job ends inside its walltime margin."""

    def report_or_stop(points: int) -> None:
        if worker_closing():
            raise WorkerRetired(_RETIRED)
        if report is not None:
            report(points)

    return report_or_stop


_NO_STATE = (
    "the previous segment of this sweep (block {before}) holds no end state (it failed, "
    "or --reuse copied it): expected `survey run` again (with the same --reuse)"
)


def run_survey(
    spec_path,
    store=None,
    scheduler="auto",
    workers=None,
    overwrite=False,
    progress=True,
    log=None,
    limits=None,
    reuse=None,
    executor=None,
) -> RunSummary:
    """Run (or resume) the survey of `spec_path` (a spec file or a Spec); see docs/spec.md.

    reuse: an earlier store whose points with the same complete inputs are copied
    instead of computed (docs/cli.md, --reuse).
    executor: an Executor already opened (`open_executor`) to run on, so that several
    surveys share one scheduler; the caller closes it. `scheduler` is then only recorded.
    """
    log = sys.stderr if log is None else log
    spec, store = check_inputs(spec_path, store, scheduler, workers, limits)
    plan = plan_reuse(spec, reuse, store) if reuse is not None else None
    method = METHODS[spec.method]
    predicted = method.cost(spec, dict(zip(spec.grid, spec.shape, strict=True)))
    opened = choose_scheduler(scheduler, predicted) if executor is None else scheduler
    started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    clock = time.perf_counter()
    # The lease covers every write: taken before the store is examined or written,
    # released only after the cluster has closed (nothing of this run can write any
    # more), the totals are counted and the run is recorded (`finish_store`).
    with contextlib.ExitStack() as held:
        with contextlib.ExitStack() as stack:
            stack.enter_context(_terminate_as_interrupt())
            # The scheduler starts before anything is written: a cluster that cannot
            # start (unreachable address, missing jobqueue settings) is bad input.
            if executor is None:
                try:
                    executor = stack.enter_context(open_executor(opened, workers))
                except (ValueError, OSError, TimeoutError) as err:
                    raise SpecError(
                        f"--scheduler {scheduler!r} could not be started: {err}"
                    ) from None
            # The workers warm up while the store is examined and its template written.
            executor.warm(warm_up, spec.text, pickle.dumps(spec.systems))
            lease = held.enter_context(StoreLock(store, job_ids=lambda: executor.job_ids, log=log))
            layout, resume = examine_store(spec, store, overwrite)
            if not resume:
                create_store(store, spec, method, layout)
            record_lease(store, lease.generation)
            if opened != scheduler:
                executor.description += (
                    f" (--scheduler auto: predicted {predicted:.2g} s of one core, "
                    f"{'under' if opened == 'synchronous' else 'at least'} {AUTO_SECONDS:g} s)"
                )
            summary = _run_blocks(
                spec, method, store, layout, plan, executor, lease, progress, log
            )
        summary.seconds = time.perf_counter() - clock
        (
            summary.store_failed_blocks,
            summary.store_failed_points,
            summary.store_unfinished_blocks,
        ) = failure_totals(store)
        finish_store(store, _run_record(summary, started, scheduler, executor, workers, plan))
    return summary


@contextlib.contextmanager
def _terminate_as_interrupt():
    """SIGTERM (a batch system's or a service manager's stop) ends the run as
    SystemExit(143) (128 + 15, the shell's code for it), unwinding as Ctrl-C does: the
    tasks not started are cancelled, those running finish (`DRAIN_SECONDS`), the
    cluster's workers shut down (none killed mid-block, whose semaphores would leak)
    and only then is the lease released. A second SIGTERM kills at once. Only the main
    thread may set signal handlers."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminate(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        # a block outlasting the drain has its worker killed: expected here
        logging.getLogger("distributed.nanny").setLevel(logging.ERROR)
        print(
            "survey: terminated (SIGTERM): the blocks being computed finish, then the "
            "workers stop; finished blocks are kept and the same command resumes",
            file=sys.stderr,
        )
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run_blocks(spec, method, store, layout, plan, executor, lease, progress, log) -> RunSummary:
    """Run the blocks of `store` not yet done on `executor`, each fenced by `lease`."""
    status, _ = read_block_status(store)
    pending = [b for b in range(layout.n_blocks) if status[b] not in FINISHED]
    summary = RunSummary(
        store=store,
        n_blocks=layout.n_blocks,
        n_points=spec.size,
        resumed_blocks=layout.n_blocks - len(pending),
    )
    axes = " x ".join(f"{a} {n}" for a, n in zip(spec.grid, spec.shape, strict=True))
    print(
        f"{spec.name}: {spec.method} over {spec.size:,} points ({axes}) in "
        f"{layout.n_blocks:,} blocks; {summary.resumed_blocks:,} already done; store {store}",
        file=log,
    )
    if plan is not None:
        print(describe(plan), file=log)
    print(
        f"running on {executor.description}"
        + (f"; dashboard {executor.dashboard}" if executor.dashboard else ""),
        file=log,
    )
    # Workers may run elsewhere (another working directory, another host with a
    # shared file system): they get the absolute paths.
    systems = pickle.dumps(spec.systems)
    topic = new_topic() if progress else None
    tasks = [
        (str(store.resolve()), spec.text, systems, layout.chunks, b, topic, plan, lease.fence)
        for b in pending
    ]
    sizes = {b: layout.size(b) for b in pending}
    bar = tqdm(
        total=spec.size,
        initial=spec.size - sum(sizes.values()),
        unit="pt",
        unit_scale=True,
        disable=not progress,
        file=log,
        smoothing=0.1,
        desc=spec.name,
    )
    points = Progress(bar, sizes)
    # A segment of a chained sweep waits for its previous segment when both run now.
    axis = next((a for a in layout.axes if a in method.sequential_axes), None)
    position = {b: i for i, b in enumerate(pending)}
    after = {}
    if axis is not None and state_width(spec, method, layout):
        for i, b in enumerate(pending):
            before = layout.previous_segment(b, axis)
            if before in position:
                after[i] = position[before]
    with contextlib.ExitStack() as listening:
        if topic is not None:
            listening.enter_context(points.listening(topic, getattr(executor, "client", None)))
        for task, outcome in executor.results(run_block, tasks, after):
            block = task[4]
            points.finish(block)
            if isinstance(outcome, BaseException):  # worker lost beyond retries
                summary.lost_blocks += 1
                summary.messages.append(f"block {block}: lost: {outcome!r}")
                continue
            _, block_status, failed_points, message, copied = outcome
            summary.computed_blocks += 1
            summary.reused_points += copied
            summary.failed_points += failed_points
            if block_status == BLOCK_FAILED:
                summary.failed_blocks += 1
            if message:
                summary.messages.append(f"block {block}: {message}")
    bar.close()
    return summary


def _run_record(summary, started, scheduler, executor, workers, plan) -> dict:
    """The run's record in the store's `runs`."""
    record = {
        "started": started,
        "finished": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "scheduler": scheduler,
        "executor": executor.description,
        "workers": workers,
        "computed_blocks": summary.computed_blocks,
        "failed_blocks": summary.failed_blocks,
        "failed_points": summary.failed_points,
        "lost_blocks": summary.lost_blocks,
        "seconds": summary.seconds,
    }
    if plan is not None:
        record["reused"] = {
            "store": plan.store,
            "spec_name": plan.spec_name,
            "spec_hash": plan.spec_hash,
            "points": summary.reused_points,
            "reason": plan.reason,
        }
    return record
