"""Engine overhead of a 1e7-point perturbation survey.

`survey run` (1 and 2 local workers) against the bare kernel over the same points and
blocks in this process; the time outside the kernel broken down (start-up, compute
wrapping, spec parsing, zarr writes); and the write cost of a few zarr codecs on
scratch arrays chunked like the store.

Run: cd benchmarks && python engine_overhead.py (about 2 minutes on 2 cores, plus the
wait for a quiet machine; run again, up to three times in all, while other processes
take more than 15 % of the machine).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core per process, as a worker has

import numpy as np  # noqa: E402
from _engine import OVERHEAD_SPEC, REPEATS, TINY_SPEC, best_run, best_seconds, quietly  # noqa: E402
from _results import markdown_table, write_section  # noqa: E402

from survey.engine.blocks import plan_blocks  # noqa: E402
from survey.engine.methods import METHODS  # noqa: E402
from survey.gears import PerturbationSolution  # noqa: E402
from survey.spec.model import parse_spec  # noqa: E402

WORKERS = (1, 2)


def block_values(spec, layout, block):
    """The grid values of block `block`, axis by axis."""
    return {a: v[s] for (a, v), s in zip(spec.grid.items(), layout.region(block), strict=True)}


def summed_over_blocks(spec, layout, step, repeats=3):
    """Seconds of `step(values)` summed over every block, best total of `repeats`
    (the values are sliced outside the timing)."""
    best = np.inf
    for _ in range(repeats):
        total = 0.0
        for block in range(layout.n_blocks):
            values = block_values(spec, layout, block)
            start = time.perf_counter()
            step(values)
            total += time.perf_counter() - start
        best = min(best, total)
    return best


KERNEL = ("peaks", "mesh_forces")  # the PerturbationSolution calls behind the outputs


def kernel_step(system, call):
    """The bare kernel on one block: PerturbationSolution.<call> over its grid."""

    def step(values):
        getattr(PerturbationSolution(system, "fourier", 1), call)(
            sun_tpm_start=values["sun_tpm_start"][:, None],
            sun_tpm_amount=values["sun_tpm_amount"][None, :],
        )

    return step


def write_seconds(spec, method, layout, tmp):
    """Seconds of write_block for one block (best of 3 blocks) into a template made by
    create_store, and the block's result."""
    from survey.engine.store.format import BLOCK_DONE
    from survey.engine.store.write import create_store, write_block

    store = Path(tmp) / "template.zarr"
    create_store(store, spec, method, layout)
    result = method.compute(spec, block_values(spec, layout, 0))
    best = np.inf
    for block in range(min(3, layout.n_blocks)):
        start = time.perf_counter()
        write_block(store, layout, block, result, BLOCK_DONE, "", 0.0)
        best = min(best, time.perf_counter() - start)
    shutil.rmtree(store)
    return best, result


def codec_rows(spec, layout, result, tmp):
    """Write one block's arrays (outputs + point_status) into scratch arrays chunked
    like the store, per codec: (label, best seconds per block, MB per block)."""
    import numcodecs.blosc
    import zarr
    from zarr.codecs import BloscCodec, ZstdCodec

    from survey.engine.store.format import CODECS

    numcodecs.blosc.use_threads = False  # as on a worker: one thread
    codecs = [
        ("zstd level 0 = zstd default 3 (zarr 3's default)", "auto"),
        ("zstd level 1", ZstdCodec(level=1)),
        ("blosc lz4 clevel 5, byte shuffle", BloscCodec(cname="lz4", clevel=5, shuffle="shuffle")),
        ("blosc lz4 clevel 5, byte shuffle + crc32c (the store's codecs)", CODECS),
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
        best = np.inf
        for block in range(layout.n_blocks):
            start = time.perf_counter()
            for name, values in arrays.items():
                targets[name][layout.region(block)] = values
            best = min(best, time.perf_counter() - start)
        chunks = [f for name in arrays for f in (path / name / "c").rglob("*") if f.is_file()]
        size = sum(f.stat().st_size for f in chunks) / layout.n_blocks
        rows.append((label, best, size / 1e6))
        shutil.rmtree(path)
    return rows


def measure(tmp):
    spec = parse_spec(OVERHEAD_SPEC)
    method = METHODS[spec.method]
    layout = plan_blocks(spec, method)
    m = {"spec": spec, "layout": layout}
    m["kernel_calls"] = {
        call: summed_over_blocks(spec, layout, kernel_step(spec.base_system(), call))
        for call in KERNEL
    }
    m["kernel"] = sum(m["kernel_calls"].values())
    m["compute"] = summed_over_blocks(spec, layout, lambda v: method.compute(spec, v))
    m["write"], result = write_seconds(spec, method, layout, tmp)
    arrays = [*result.outputs.values(), result.status]
    m["point_bytes"] = sum(a.dtype.itemsize for a in arrays)
    m["outputs"] = len(result.outputs)
    m["codecs"] = codec_rows(spec, layout, result, tmp)
    m["engine"] = {w: best_run(OVERHEAD_SPEC, w) for w in WORKERS}
    m["startup"] = {w: best_run(TINY_SPEC, w) for w in WORKERS}
    m["synchronous"] = best_run(TINY_SPEC, 1, "synchronous")
    m["import"] = best_seconds(
        lambda: subprocess.run([sys.executable, "-c", "import survey.cli"], check=True)
    )
    m["parse"] = best_seconds(lambda: parse_spec(OVERHEAD_SPEC))
    m["unchecked"] = best_seconds(lambda: parse_spec(OVERHEAD_SPEC, check_values=False))
    return m


def breakdown(m):
    """Where the wall time goes: rows of (part, seconds with 1 worker, with 2 workers);
    per-worker shares divide by the worker count."""
    kernel, compute, engine = m["kernel"], m["compute"], m["engine"]
    writes = m["write"] * m["layout"].n_blocks
    parse = m["parse"] + m["unchecked"]
    parts = [
        (
            "fixed start-up and shut-down (1-block survey, same command)",
            {w: m["startup"][w]["wall"] for w in WORKERS},
        ),
        ("kernel (bare, one process) / workers", {w: kernel / w for w in WORKERS}),
        (
            "Method.compute beyond the kernel, warm in one process / workers",
            {w: (compute - kernel) / w for w in WORKERS},
        ),
        (
            "first-call warm-up in the workers (sum block_seconds - warm compute) / workers",
            {w: (engine[w]["block_seconds"] - compute) / w for w in WORKERS},
        ),
        (
            "spec parse: checked in the CLI, unchecked in each worker before its first "
            "block (outside block_seconds)",
            dict.fromkeys(WORKERS, parse),
        ),
        (
            "zarr writes (write_block per block x blocks) / workers",
            {w: writes / w for w in WORKERS},
        ),
    ]
    rest = {w: engine[w]["wall"] - sum(p[w] for _, p in parts) for w in WORKERS}
    of_startup = [
        ("  of which a fresh interpreter importing survey.cli", m["import"]),
        (
            "  of which the same 1-block survey without a cluster (synchronous)",
            m["synchronous"]["wall"],
        ),
    ]
    rows = [[parts[0][0]] + [f"{parts[0][1][w]:.2f}" for w in WORKERS]]
    rows += [[label] + [f"{t:.2f}"] * len(WORKERS) for label, t in of_startup]
    rows += [[label] + [f"{p[w]:.2f}" for w in WORKERS] for label, p in parts[1:]]
    rows.append(
        ["rest (scheduling, result handling, imbalance, start-up jitter)"]
        + [f"{rest[w]:.2f}" for w in WORKERS]
    )
    return rows


def report(m, conditions):
    spec, layout, kernel, compute = m["spec"], m["layout"], m["kernel"], m["compute"]
    engine, startup, write = m["engine"], m["startup"], m["write"]
    n, blocks, workers = spec.size, layout.n_blocks, WORKERS[-1]
    header = [""] + [f"{w} worker{'s' * (w > 1)}" for w in WORKERS]
    marginal = {w: engine[w]["wall"] - startup[w]["wall"] for w in WORKERS}
    runs = [
        ["engine wall [s]"] + [f"{engine[w]['wall']:.2f}" for w in WORKERS],
        ["engine / kernel"] + [f"{engine[w]['wall'] / kernel:.1f}" for w in WORKERS],
        ["engine minus fixed start-up [s]"] + [f"{marginal[w]:.2f}" for w in WORKERS],
        ["(engine minus start-up) / kernel"] + [f"{marginal[w] / kernel:.1f}" for w in WORKERS],
        ["time inside run_survey (cluster up to closed) [s]"]
        + [f"{engine[w]['run_seconds']:.2f}" for w in WORKERS],
        ["sum of block_seconds (compute inside tasks) [s]"]
        + [f"{engine[w]['block_seconds']:.2f}" for w in WORKERS],
    ]
    codecs = m["codecs"]
    calls = " + ".join(f"{t:.2f} s" for t in m["kernel_calls"].values())
    default = codecs[0][1]
    store = next(s for label, s, _ in codecs if "the store's" in label)
    ratios = [
        ["fixed start-up with 2 workers / kernel", f"{startup[workers]['wall'] / kernel:.1f}"],
        [
            "write_block of one block / kernel of one block "
            f"({write:.3f} s / {kernel / blocks:.3f} s)",
            f"{write * blocks / kernel:.1f}",
        ],
        ["Method.compute beyond the kernel / kernel", f"{(compute - kernel) / kernel:.1f}"],
        [
            f"(Method.compute + writes) / {workers} workers / kernel, start-up left out",
            f"{(compute + write * blocks) / workers / kernel:.1f}",
        ],
        [
            "the same with zarr's default zstd in place of the store's codecs",
            f"{(compute + (write - store + default) * blocks) / workers / kernel:.1f}",
        ],
    ]
    codec_table = markdown_table(
        [
            "codec",
            "write per block [s]",
            f"write per survey on {workers} workers [s]",
            "written [points/s]",
            "size per block [MB]",
        ],
        [
            [
                label,
                f"{s:.3f}",
                f"{s * blocks / workers:.2f}",
                f"{n / blocks / s:.3g}",
                f"{mb:.1f}",
            ]
            for label, s, mb in codecs
        ],
    )
    return f"""
{conditions}

`survey run` in a fresh process and store each time, wall time of the command
(best of {REPEATS}); `--scheduler local`, single-threaded worker processes;
OMP_NUM_THREADS={os.environ["OMP_NUM_THREADS"]}.

Perturbation, system 1, mode 1: sun_tpm_start 1000 (28-35 deg) x sun_tpm_amount 10000 =
{n:.0e} points in {blocks} blocks of {" x ".join(map(str, layout.chunks))}. Bare kernel
(PerturbationSolution.{" and .".join(KERNEL)} over the same blocks, one process, best of 3
each): {calls} = {kernel:.2f} s = {n / kernel:.3g} points/s; output {m["point_bytes"]} B per point ({m["outputs"]} outputs + point
status), {m["point_bytes"] * n / kernel / 1e9:.1f} GB/s at the kernel's rate.
Store codecs: {engine[workers]["codec"]}. Spec parse: {m["parse"]:.2f} s checked (the CLI,
{sum(spec.shape):,} grid values), {m["unchecked"]:.2f} s unchecked (each worker).

{markdown_table(header, runs)}

Where the wall time goes [s] (per-worker shares divide by the worker count):

{markdown_table(["part"] + header[1:], breakdown(m))}

Ratios to the bare kernel's {kernel:.2f} s:

{markdown_table(["ratio", "value"], ratios)}

Write cost of one block (the same arrays and chunks, scratch zarr 3 arrays, one thread):

{codec_table}
"""


def main():
    with tempfile.TemporaryDirectory() as tmp:
        m, conditions = quietly(lambda: measure(tmp))
    write_section("Engine overhead", report(m, conditions))


if __name__ == "__main__":
    main()
