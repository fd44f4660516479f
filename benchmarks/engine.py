"""Engine overhead, worker scaling and a 1e8-point graph (issue 3).

1. A 1e7-point perturbation survey through `survey run` (1 and 2 local workers)
   against the bare kernel over the same points and blocks in this process, with
   the time outside the kernel broken down (start-up, compute wrapping, zarr
   writes) and the write cost of a few zarr codecs on a scratch array.
2. 1 -> 2 worker scaling on time-domain blocks of about 1 s each.
3. Blocks of 1e8-point specs and the memory the client + scheduler process needs
   to hold that many tasks (trivial tasks, the real kernel is not run).

Run: cd benchmarks && python engine.py (about 5 minutes on 2 cores).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core per process, as a worker has

import numpy as np  # noqa: E402
from _results import write_section  # noqa: E402

from survey.engine.blocks import MAX_BLOCKS, plan_blocks  # noqa: E402
from survey.engine.methods import METHODS  # noqa: E402
from survey.engine.spec import parse_spec  # noqa: E402
from survey.gears import PerturbationSolution  # noqa: E402

REPEATS = 2  # engine runs: best of REPEATS (timeit's rule)

OVERHEAD_SPEC = """
name = "bench-overhead"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_tpm_start = [{starts}]
sun_tpm_amount = {{ start = 1e-6, stop = 140e-6, num = 10000 }}
""".format(starts=", ".join(f'"{x:.6f} deg"' for x in np.linspace(28.0, 35.0, 1000)))

TINY_SPEC = """
name = "bench-tiny"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_tpm_amount = { start = 1e-6, stop = 140e-6, num = 10 }
"""


def timedomain_spec(designs, frequencies=40, cycles=100, record=20):
    amounts = ", ".join(repr(round(10e-6 * i, 10)) for i in range(designs))
    return f"""
name = "bench-scaling"
method = "timedomain"
system = "bahk2013-1"
[parameters]
damping_ratio = 0.05
cycles = {cycles}
record_cycles = {record}
[grid]
sun_tpm_amount = [{amounts}]
mesh_frequency = {{ start = 2200.0, stop = 1500.0, num = {frequencies} }}
"""


BIG_SPECS = {
    "perturbation, sun_tpm_start 1e4 x sun_tpm_amount 1e4": """
name = "bench-1e8"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_tpm_start = { start = "28 deg", stop = "35 deg", num = 10000 }
sun_tpm_amount = { start = 1e-6, stop = 140e-6, num = 10000 }
""",
    "perturbation, sun_planet_stiffness 1e4 x sun_tpm_amount 1e4": """
name = "bench-1e8-groups"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_planet_stiffness = { start = 3e8, stop = 8e8, num = 10000 }
sun_tpm_amount = { start = 1e-6, stop = 140e-6, num = 10000 }
""",
    "modes, sun_planet_stiffness 1e4 x ring_planet_stiffness 1e4": """
name = "bench-1e8-modes"
method = "modes"
system = "bahk2013-1"
[grid]
sun_planet_stiffness = { start = 3e8, stop = 8e8, num = 10000 }
ring_planet_stiffness = { start = 3e8, stop = 8e8, num = 10000 }
""",
}


# ---------------------------------------------------------------------------
# helpers


def block_values(spec, layout, block):
    return {a: v[s] for (a, v), s in zip(spec.grid.items(), layout.region(block), strict=True)}


def survey_run(text, workers, scheduler="local"):
    """Wall time of `survey run` in a fresh process and store; (wall, store attrs, seconds)."""
    with tempfile.TemporaryDirectory() as tmp:
        spec_path, store = Path(tmp) / "spec.toml", Path(tmp) / "s.zarr"
        spec_path.write_text(text)
        command = [sys.executable, "-m", "survey.cli", "run", str(spec_path), "--store"]
        command += [str(store), "--scheduler", scheduler, "--workers", str(workers)]
        start = time.perf_counter()
        subprocess.run(command + ["--no-progress"], check=True, capture_output=True)
        wall = time.perf_counter() - start
        import zarr

        group = zarr.open_group(store, mode="r")
        block_seconds = group["block_seconds"][:]
        run = json.loads(group.attrs["runs"])[-1]
        codec = group[METHODS[group.attrs["method"]].outputs[0].name].compressors
    return {
        "wall": wall,
        "run_seconds": run["seconds"],
        "block_seconds": float(block_seconds.sum()),
        "block_max": float(block_seconds.max()),
        "codec": str(codec),
    }


def best_run(text, workers, scheduler="local", repeats=REPEATS):
    return min(
        (survey_run(text, workers, scheduler) for _ in range(repeats)), key=lambda r: r["wall"]
    )


# ---------------------------------------------------------------------------
# 1. engine overhead


def kernel_seconds(spec, layout, repeats=3):
    """The bare kernel over the engine's blocks, one process: best total of `repeats`."""
    system = spec.base_system()
    best = math.inf
    for _ in range(repeats):
        total = 0.0
        for block in range(layout.n_blocks):
            values = block_values(spec, layout, block)
            start = time.perf_counter()
            solution = PerturbationSolution(system, "fourier", 1)
            solution.peaks(
                sun_tpm_start=values["sun_tpm_start"][:, None],
                sun_tpm_amount=values["sun_tpm_amount"][None, :],
            )
            total += time.perf_counter() - start
        best = min(best, total)
    return best


def write_seconds(spec, method, layout, tmp):
    """Seconds of write_block for one block, into a template made by create_store."""
    from survey.engine.store import BLOCK_DONE, create_store, write_block

    store = Path(tmp) / "template.zarr"
    create_store(store, spec, method, layout)
    result = method.compute(spec, block_values(spec, layout, 0))
    best = math.inf
    for block in range(min(3, layout.n_blocks)):
        start = time.perf_counter()
        write_block(store, layout, block, result, BLOCK_DONE, "", 0.0)
        best = min(best, time.perf_counter() - start)
    shutil.rmtree(store)
    return best, result


def codec_table(spec, layout, result, tmp):
    """Write one block's arrays (outputs + point_status) into scratch arrays chunked
    like the store, per codec: (label, seconds per block, MB per block)."""
    import numcodecs.blosc
    import zarr
    from zarr.codecs import BloscCodec, ZstdCodec

    numcodecs.blosc.use_threads = False  # as on a worker: one thread
    codecs = [
        ("zstd level 0 = zstd default 3 (zarr 3 default, the store's now)", "auto"),
        ("zstd level 1", ZstdCodec(level=1)),
        ("blosc lz4 clevel 5, byte shuffle", BloscCodec(cname="lz4", clevel=5, shuffle="shuffle")),
        (
            "blosc zstd clevel 1, byte shuffle",
            BloscCodec(cname="zstd", clevel=1, shuffle="shuffle"),
        ),
        ("no compression", None),
    ]
    arrays = dict(result.outputs, point_status=result.status)
    rows = []
    for label, compressors in codecs:
        path = Path(tmp) / "codec.zarr"
        group = zarr.open_group(path, mode="w", zarr_format=3)
        targets = {
            name: group.create_array(
                name,
                shape=spec.shape,
                chunks=layout.chunks,
                dtype=values.dtype,
                fill_value=0 if values.dtype == np.int8 else np.nan,
                compressors=compressors,
            )
            for name, values in arrays.items()
        }
        best = math.inf
        blocks = range(min(3, layout.n_blocks))
        for block in blocks:
            start = time.perf_counter()
            for name, values in arrays.items():
                targets[name][layout.region(block)] = values
            best = min(best, time.perf_counter() - start)
        size = sum(f.stat().st_size for f in path.rglob("c/*") if f.is_file()) / len(blocks)
        rows.append((label, best, size / 1e6))
        shutil.rmtree(path)
    return rows


def overhead(tmp):
    spec = parse_spec(OVERHEAD_SPEC)
    method = METHODS[spec.method]
    layout = plan_blocks(spec, method)
    assert spec.size >= 10_000_000, spec.size
    kernel = kernel_seconds(spec, layout)
    write, result = write_seconds(spec, method, layout, tmp)
    codecs = codec_table(spec, layout, result, tmp)
    engine = {w: best_run(OVERHEAD_SPEC, w) for w in (1, 2)}
    tiny = {w: best_run(TINY_SPEC, w) for w in (1, 2)}
    tiny_sync = best_run(TINY_SPEC, 1, "synchronous")
    return spec, layout, kernel, write, codecs, engine, tiny, tiny_sync


# ---------------------------------------------------------------------------
# 2. scaling


def scaling():
    survey_run(timedomain_spec(1, frequencies=2, cycles=2, record=1), 1)  # warm numba cache
    loads = {}
    for designs, repeats in ((8, REPEATS), (24, 1)):
        text = timedomain_spec(designs)
        spec = parse_spec(text)
        layout = plan_blocks(spec, METHODS[spec.method])
        runs = {w: best_run(text, w, repeats=repeats) for w in (1, 2)}
        loads[designs] = (spec, layout, runs)
    return loads


# ---------------------------------------------------------------------------
# 3. a 1e8-point graph


def _hold(task):
    """A trivial task that waits, so the whole graph stays pending on the scheduler."""
    from distributed import Event

    Event("bench-engine-go").wait(timeout=600)
    return task[-1]


def _scheduler_tasks(dask_scheduler):
    return len(dask_scheduler.tasks)


def _rss():
    import psutil

    return psutil.Process().memory_info().rss


def hold_tasks(n, text, chunks):
    """In this (fresh) process: a LocalCluster of 1 worker, n tasks shaped like the
    engine's (store, spec text, chunks, block); memory before/after, then cancel."""
    import gc

    from distributed import Client, Event, LocalCluster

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
        client.cancel(futures)
        while client.run_on_scheduler(_scheduler_tasks) > 0:
            time.sleep(0.05)
        cancel = time.perf_counter() - start
        Event("bench-engine-go").set()
    return {
        "same_process": same_process,
        "before": before,
        "after": after,
        "submit": submit,
        "cancel": cancel,
    }


def big_graphs():
    rows = []
    measured = {}
    for label, text in BIG_SPECS.items():
        spec = parse_spec(text)
        layout = plan_blocks(spec, METHODS[spec.method])
        rows.append((label, spec, layout))
    counts = sorted({layout.n_blocks for _, _, layout in rows} | {MAX_BLOCKS})
    text = next(iter(BIG_SPECS.values()))
    chunks = rows[0][2].chunks
    for n in counts:
        out = subprocess.run(
            [sys.executable, __file__, "--hold-tasks", str(n)],
            input=json.dumps({"text": text, "chunks": chunks}),
            capture_output=True,
            text=True,
            check=True,
        )
        measured[n] = json.loads(out.stdout.strip().splitlines()[-1])
    return rows, measured


# ---------------------------------------------------------------------------


def main():
    clock = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        spec, layout, kernel, write, codecs, engine, tiny, tiny_sync = overhead(tmp)
    loads = scaling()
    rows, measured = big_graphs()
    total = time.perf_counter() - clock

    n, blocks = spec.size, layout.n_blocks
    # Engine worker time: compute inside tasks (block_seconds) + writes, summed over workers.
    e1, e2 = engine[1], engine[2]
    wrap = e2["block_seconds"] - kernel
    breakdown = [
        (
            "fixed start-up and shut-down (1-block survey, same command)",
            tiny[1]["wall"],
            tiny[2]["wall"],
        ),
        (
            "  of which interpreter, imports, spec, store (1-block survey, synchronous)",
            tiny_sync["wall"],
            tiny_sync["wall"],
        ),
        ("kernel (bare, one process) / workers", kernel, kernel / 2),
        (
            "compute inside tasks beyond the kernel (sum block_seconds - kernel) / workers",
            e1["block_seconds"] - kernel,
            wrap / 2,
        ),
        (
            "zarr writes (write_block per block x blocks) / workers",
            write * blocks,
            write * blocks / 2,
        ),
    ]
    accounted = {w: sum(r[w] for r in breakdown if not r[0].startswith("  ")) for w in (1, 2)}
    rest = {w: engine[w]["wall"] - accounted[w] for w in (1, 2)}
    table1 = (
        "\n".join(f"| {label} | {one:.2f} | {two:.2f} |" for label, one, two in breakdown)
        + f"\n| rest (scheduling, imbalance, first-call warm-up) | {rest[1]:.2f} | {rest[2]:.2f} |"
    )
    codec_rows = "\n".join(
        f"| {label} | {s:.3f} | {s * blocks / 2:.2f} | {n / blocks / s:.3g} | {mb:.1f} |"
        for label, s, mb in codecs
    )
    marginal = {w: engine[w]["wall"] - tiny[w]["wall"] for w in (1, 2)}

    scaling_rows = []
    for designs, (tspec, tlayout, runs) in loads.items():
        r1, r2 = runs[1], runs[2]
        net = (r1["wall"] - tiny[1]["wall"]) / (r2["wall"] - tiny[2]["wall"])
        scaling_rows.append(
            f"| {designs} x {tspec.shape[1]} ({tlayout.n_blocks} blocks, "
            f"{r1['block_seconds'] / tlayout.n_blocks:.2f} s each) | {r1['wall']:.1f} | "
            f"{r2['wall']:.1f} | {r1['wall'] / r2['wall']:.2f}x | {net:.2f}x | "
            f"{r1['block_seconds']:.1f} / {r2['block_seconds']:.1f} |"
        )
    table2 = "\n".join(scaling_rows)

    big_rows = "\n".join(
        f"| {label} | {bspec.size:.0e} | {' x '.join(map(str, bl.chunks))} | {bl.n_blocks:,} |"
        for label, bspec, bl in rows
    )
    same = all(m["same_process"] for m in measured.values())
    mem_rows = "\n".join(
        f"| {k:,}{' (MAX_BLOCKS)' if k == MAX_BLOCKS else ''} | {m['before'] / 1e6:.0f} | "
        f"{m['after'] / 1e6:.0f} | {(m['after'] - m['before']) / 1e6:.1f} | "
        f"{(m['after'] - m['before']) / k / 1e3:.1f} | {m['submit']:.2f} | {m['cancel']:.1f} |"
        for k, m in sorted(measured.items())
    )

    body = f"""
Whole benchmark: {total / 60:.1f} min. `survey run` in a fresh process and store each
time, wall time of the command (best of {REPEATS}); local Dask cluster, single-threaded
worker processes; OMP_NUM_THREADS=1.

**1. Engine overhead.** Perturbation, system 1, mode 1: sun_tpm_start 1000 (28-35 deg) x
sun_tpm_amount 10000 = {n:.0e} points in {blocks} blocks of {" x ".join(map(str, layout.chunks))}.
Bare kernel (PerturbationSolution.peaks over the same blocks, one process, best of 3):
{kernel:.2f} s = {n / kernel:.3g} points/s.

| | 1 worker | 2 workers |
|---|---|---|
| engine wall [s] | {e1["wall"]:.2f} | {e2["wall"]:.2f} |
| engine / kernel | {e1["wall"] / kernel:.1f} | {e2["wall"] / kernel:.1f} |
| engine minus fixed start-up [s] | {marginal[1]:.2f} | {marginal[2]:.2f} |
| (engine minus start-up) / kernel | {marginal[1] / kernel:.1f} | {marginal[2] / kernel:.1f} |
| time inside run_survey (cluster up to closed) [s] | {e1["run_seconds"]:.2f} | {e2["run_seconds"]:.2f} |
| sum of block_seconds (compute inside tasks) [s] | {e1["block_seconds"]:.2f} | {e2["block_seconds"]:.2f} |

Where the wall time goes [s] (per-worker shares divide by the worker count):

| part | 1 worker | 2 workers |
|---|---|---|
{table1}

The goal (engine adds under 10 %) is missed by far: the kernel needs only {kernel:.2f} s for
{n:.0e} points, while the fixed start-up of a local cluster alone is {tiny[2]["wall"]:.1f} s.
Even without start-up, each block costs {write:.3f} s to write ({n / blocks / write:.3g}
points/s: 4 float64 outputs + int8 status = 33 B per point, compressed by the store's codec
{e2["codec"]}) against {kernel / blocks:.3f} s of kernel, so writing alone is
{write * blocks / kernel:.1f}x the kernel. At 3e7 points/s the kernel produces about 1 GB/s
of output; 10 % overhead would need a survey of well over 1e9 points and a writer faster than
the kernel.

Write cost of one block (the same arrays and chunks, scratch zarr 3 arrays, one thread):

| codec | s per block | s per survey on 2 workers | points/s | MB per block |
|---|---|---|---|---|
{codec_rows}

**2. Scaling, 1 -> 2 workers** (time-domain, system 1, damping 0.05, 100 cycles, 20
recorded, 128 steps/cycle; mesh_frequency 2200 -> 1500 Hz; numba cache warmed by a tiny
survey first, so no compilation is timed). "Net" subtracts the fixed start-up of part 1
(1-block survey, same worker count); block_seconds is the compute inside tasks.

| load | 1 worker [s] | 2 workers [s] | speed-up | net speed-up | sum block_seconds 1 / 2 workers [s] |
|---|---|---|---|---|---|
{table2}

**3. 1e8-point specs**: plan_blocks (goal < 1e5 tasks; MAX_BLOCKS = {MAX_BLOCKS:,}):

| spec | points | block shape | blocks (tasks) |
|---|---|---|---|
{big_rows}

Memory to hold that many tasks: a LocalCluster (1 worker process) and client.map of
trivial tasks shaped like the engine's (store path, spec text, chunks, block), all pending;
RSS of the scheduler, which {"runs in the client process with --scheduler local" if same else "is its own process"}
(so it includes the client's futures); then cancel (time until the scheduler holds none).

| tasks | RSS before [MB] | RSS after [MB] | added [MB] | per task [kB] | submit [s] | cancel [s] |
|---|---|---|---|---|---|---|
{mem_rows}
"""
    write_section("Engine (issue 3)", body)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--hold-tasks"]:
        args = json.loads(sys.stdin.read())
        print(json.dumps(hold_tasks(int(sys.argv[2]), args["text"], tuple(args["chunks"]))))
    else:
        main()
