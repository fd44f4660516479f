"""Blocks of 1e8-point specs and the memory a scheduler needs to hold that many tasks.

plan_blocks of three 1e8-point specs; then, per task count (theirs and MAX_BLOCKS), a
fresh process with a LocalCluster of 1 worker and client.map of trivial tasks shaped
like the engine's (store path, spec text, chunks, block), all held pending: the
scheduler's RSS before and after, the time to submit, and the time to cancel (until
the scheduler holds no task). The real kernel is not run.

Run: cd benchmarks && python large_graphs.py (about 2.5 minutes on 2 cores, plus the
wait for a quiet machine; run again, up to three times in all, while other processes
take more than 15 % of the machine).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core per process, as a worker has

from _engine import OVERHEAD_SPEC, quietly  # noqa: E402
from _results import markdown_table, write_section  # noqa: E402

from survey.engine.blocks import MAX_BLOCKS, plan_blocks  # noqa: E402
from survey.engine.methods import METHODS  # noqa: E402
from survey.spec.model import parse_spec  # noqa: E402


def grid_spec(name, method, first, second):
    """A spec of two grid axes, each given as its TOML value."""
    return f"""
name = "{name}"
method = "{method}"
system = "bahk2013-1"
[grid]
{first}
{second}
"""


STARTS = 'sun_tpm_start = { start = "28 deg", stop = "35 deg", num = 10000 }'
AMOUNTS = "sun_tpm_amount = { start = 1e-6, stop = 140e-6, num = 10000 }"
SUN_STIFFNESS = "sun_planet_stiffness = { start = 3e8, stop = 8e8, num = 10000 }"
RING_STIFFNESS = "ring_planet_stiffness = { start = 3e8, stop = 8e8, num = 10000 }"
BIG_SPECS = {
    "perturbation, sun_tpm_start 1e4 x sun_tpm_amount 1e4": grid_spec(
        "bench-1e8", "perturbation", STARTS, AMOUNTS
    ),
    "perturbation, sun_planet_stiffness 1e4 x sun_tpm_amount 1e4": grid_spec(
        "bench-1e8-groups", "perturbation", SUN_STIFFNESS, AMOUNTS
    ),
    "modes, sun_planet_stiffness 1e4 x ring_planet_stiffness 1e4": grid_spec(
        "bench-1e8-modes", "modes", SUN_STIFFNESS, RING_STIFFNESS
    ),
}
GO = "bench-large-graphs-go"  # the distributed Event the held tasks wait for


def _hold(task):
    """A trivial task that waits, so the whole graph stays pending on the scheduler."""
    from distributed import Event

    Event(GO).wait(timeout=600)
    return task[-1]


def _scheduler_tasks(dask_scheduler):
    return len(dask_scheduler.tasks)


def _rss():
    import psutil

    return psutil.Process().memory_info().rss


def hold_tasks(n, text, chunks, cancel=True):
    """In this (fresh) process: a LocalCluster of 1 worker, n tasks shaped like the
    engine's (store, spec text, chunks, block); scheduler RSS before/after [B], submit
    seconds, then cancel (seconds until the scheduler holds none) or, if not `cancel`,
    just close."""
    import gc

    import dask.config
    from distributed import Client, Event, LocalCluster

    # Cancelling tens of thousands of tasks keeps the scheduler's event loop busy for
    # tens of seconds; polling it must not time out meanwhile.
    dask.config.set({"distributed.comm.timeouts.connect": "600s"})
    dask.config.set({"distributed.comm.timeouts.tcp": "600s"})
    with (
        LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as cluster,
        Client(cluster) as client,
    ):
        same_process = client.run_on_scheduler(os.getpid) == os.getpid()
        gc.collect()
        before = client.run_on_scheduler(_rss)
        tasks = [("/tmp/bench.zarr", text, chunks, b) for b in range(n)]
        start = time.perf_counter()
        futures = client.map(_hold, tasks, pure=False)
        while client.run_on_scheduler(_scheduler_tasks) < n:
            time.sleep(0.02)
        submit = time.perf_counter() - start
        after = client.run_on_scheduler(_rss)
        start = time.perf_counter()
        if cancel:
            client.cancel(futures)
            while client.run_on_scheduler(_scheduler_tasks) > 0:
                time.sleep(0.5)
        cancel = time.perf_counter() - start if cancel else None
        Event(GO).set()
    return {
        "same_process": same_process,
        "before": before,
        "after": after,
        "submit": submit,
        "cancel": cancel,
    }


def measure():
    plans = []
    for label, text in BIG_SPECS.items():
        spec = parse_spec(text)
        plans.append((label, spec, plan_blocks(spec, METHODS[spec.method])))
    counts = sorted({layout.n_blocks for _, _, layout in plans} | {MAX_BLOCKS})
    text, chunks = next(iter(BIG_SPECS.values())), plans[0][2].chunks
    # The last run holds MAX_BLOCKS tasks carrying the long 1e7-point spec text.
    runs = [(n, text, True) for n in counts] + [(MAX_BLOCKS, OVERHEAD_SPEC, False)]
    held = []
    for n, spec_text, cancel in runs:
        out = subprocess.run(
            [sys.executable, __file__, "--hold-tasks", str(n)],
            input=json.dumps({"text": spec_text, "chunks": chunks, "cancel": cancel}),
            capture_output=True,
            text=True,
            check=False,
        )
        if out.returncode != 0:
            sys.exit(f"--hold-tasks {n} failed:\n{out.stderr[-3000:]}")
        held.append((n, len(spec_text), json.loads(out.stdout.strip().splitlines()[-1])))
    return plans, held


def report(plans, held, conditions):
    plan_table = markdown_table(
        ["spec", "points", "block shape", "blocks (tasks)"],
        [
            [
                label,
                f"{spec.size:.0e}",
                " x ".join(map(str, layout.chunks)),
                f"{layout.n_blocks:,}",
            ]
            for label, spec, layout in plans
        ],
    )
    rows = []
    for n, chars, h in held:
        added = h["after"] - h["before"]
        rows.append(
            [
                f"{n:,}{' (MAX_BLOCKS)' if n == MAX_BLOCKS else ''}",
                f"{chars:,}",
                f"{h['before'] / 1e6:.0f}",
                f"{h['after'] / 1e6:.0f}",
                f"{added / 1e6:.1f}",
                f"{added / n / 1e3:.1f}",
                f"{h['submit']:.2f}",
                "not timed" if h["cancel"] is None else f"{h['cancel']:.1f}",
            ]
        )
    memory_table = markdown_table(
        [
            "tasks",
            "spec text [chars]",
            "RSS before [MB]",
            "RSS after [MB]",
            "added [MB]",
            "per task [kB]",
            "submit [s]",
            "cancel [s]",
        ],
        rows,
    )
    where = (
        "runs in the client process with a LocalCluster"
        if all(h["same_process"] for _, _, h in held)
        else "is its own process"
    )
    return f"""
{conditions}

plan_blocks of 1e8-point specs (MAX_BLOCKS = {MAX_BLOCKS:,}):

{plan_table}

Memory to hold that many tasks: a LocalCluster (1 worker process) and client.map of
trivial tasks shaped like the engine's (store path, spec text, chunks, block), all
pending; RSS of the scheduler, which {where} (so it includes the client's futures);
then cancel (time until the scheduler holds none). The last row's tasks carry the
{len(OVERHEAD_SPEC):,}-character spec of the 1e7-point overhead survey.

{memory_table}
"""


def main():
    (plans, held), conditions = quietly(measure)
    write_section("Large graphs (1e8 points)", report(plans, held, conditions))


if __name__ == "__main__":
    if sys.argv[1:2] == ["--hold-tasks"]:
        args = json.loads(sys.stdin.read())
        n, chunks = int(sys.argv[2]), tuple(args["chunks"])
        print(json.dumps(hold_tasks(n, args["text"], chunks, args["cancel"])))
    else:
        main()
