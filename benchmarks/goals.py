"""The engine's cost goals, each a ratio measured side by side in one run: what a
survey costs beyond its compute, on one machine.

1. a 1e7-point perturbation survey on 2 workers / the bare kernel in one process;
2. the fixed start-up and shut-down of a multi-worker survey beyond `import survey.cli`;
3. 1 -> 2 workers on worker_scaling's 8 x 40 time-domain load, against the bare
   compute of the same blocks in 1 and in 2 processes (the cores' own speed-up);
4. the quickstart / `python -c "import survey.cli"`;
5. one worker: a block's wall time / max(its compute, its write).

Every figure is measured REPEATS times, the repeats interleaved so that load from
other processes hits all alike; the table gives medians. Commands are fresh
processes writing fresh stores.

Run: cd benchmarks && python goals.py (about 5 minutes on 2 cores).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core per process, as a worker has

import pickle  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from _engine import OVERHEAD_SPEC, TINY_SPEC, OtherLoad, survey_run  # noqa: E402
from _results import markdown_table, write_section  # noqa: E402
from engine_overhead import KERNEL, kernel_step, summed_over_blocks  # noqa: E402
from worker_scaling import timedomain_spec  # noqa: E402

from survey.engine.blocks import plan_blocks  # noqa: E402
from survey.engine.methods import METHODS  # noqa: E402
from survey.spec.model import parse_spec  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
QUICKSTART = REPO / "pipelines" / "quickstart.toml"
REPEATS = 3
# 5. 2000 relief starts x 10000 amounts: 16 blocks of 1.25e6 points, whose compute and
# write are alike (65 B per point), so that they overlap or add up visibly.
WRITE_SPEC = OVERHEAD_SPEC.replace("bench-overhead", "bench-writes").replace(
    ", ".join(f'"{x:.6f} deg"' for x in np.linspace(28.0, 35.0, 1000)),
    ", ".join(f'"{x:.6f} deg"' for x in np.linspace(28.0, 35.0, 2000)),
)

# The bare compute of some blocks of a spec in a fresh process: Method.compute only,
# after a first block computed untimed (imports, compiled-kernel cache loads).
BARE = """
import os, sys, time
os.environ["OMP_NUM_THREADS"] = "1"
from survey.engine.blocks import plan_blocks
from survey.engine.methods import METHODS
from survey.spec.model import parse_spec
spec = parse_spec(open(sys.argv[1]).read())
method = METHODS[spec.method]
layout = plan_blocks(spec, method)
blocks = [int(b) for b in sys.argv[2].split(",")]
def compute(block):
    values = {a: v[s] for (a, v), s in zip(spec.grid.items(), layout.region(block))}
    method.compute(spec, values)
compute(blocks[0])
start = time.perf_counter()
for block in blocks:
    compute(block)
print(time.perf_counter() - start)
"""


def wall(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, cwd=REPO)
    return time.perf_counter() - start


def survey_command(spec: Path, store: Path, *options: str) -> list[str]:
    return [sys.executable, "-m", "survey.cli", "run", str(spec), "--no-progress"] + [
        "--store",
        str(store),
        *options,
    ]


def bare_processes(spec_path: Path, n_blocks: int, processes: int) -> float:
    """Wall time [s] of the bare compute of every block, split over `processes`
    concurrent fresh processes (each's compute timed inside it; the slowest counts)."""
    shares = [",".join(str(b) for b in range(p, n_blocks, processes)) for p in range(processes)]
    running = [
        subprocess.Popen(
            [sys.executable, "-c", BARE, str(spec_path), share],
            stdout=subprocess.PIPE,
            text=True,
            cwd=REPO,
        )
        for share in shares
    ]
    return max(float(p.communicate()[0].strip().splitlines()[-1]) for p in running)


def one_worker(spec_text: str, tmp: Path) -> dict:
    """5: the blocks of `spec_text` on one thread of the pool (writes beside compute)
    and one after another (synchronous), in this process: wall per block, and the
    compute (block_seconds) and write (write_block alone) per block [s]."""
    from survey.engine.run import run_block, warm_up
    from survey.engine.schedulers import open_executor
    from survey.engine.store.format import BLOCK_DONE
    from survey.engine.store.write import create_store, write_block

    spec = parse_spec(spec_text)
    method = METHODS[spec.method]
    layout = plan_blocks(spec, method)
    systems = pickle.dumps(spec.systems)
    out = {"blocks": layout.n_blocks}
    warm_up(spec.text, systems)  # both executors find this process warm
    for scheduler in ("synchronous", "threads"):
        store = tmp / f"{scheduler}.zarr"
        create_store(store, spec, method, layout)
        tasks = [
            (str(store), spec.text, systems, layout.chunks, b, None, None, None)
            for b in range(layout.n_blocks)
        ]
        with open_executor(scheduler, 1) as executor:
            start = time.perf_counter()
            for _ in executor.results(run_block, tasks):
                pass
            out[scheduler] = (time.perf_counter() - start) / layout.n_blocks
        if scheduler == "threads":
            import zarr

            out["compute"] = float(np.median(zarr.open_group(store)["block_seconds"][:]))
        shutil.rmtree(store)
    store = tmp / "writes.zarr"
    create_store(store, spec, method, layout)
    values = {a: v[s] for (a, v), s in zip(spec.grid.items(), layout.region(0), strict=True)}
    result = method.compute(spec, values)
    writes = []
    for block in range(layout.n_blocks):
        start = time.perf_counter()
        write_block(store, layout, block, result, BLOCK_DONE, "", 0.0)
        writes.append(time.perf_counter() - start)
    out["write"] = float(np.median(writes))
    shutil.rmtree(store)
    return out


def measure(tmp: Path) -> dict:
    specs = {}
    for name, text in {
        "overhead": OVERHEAD_SPEC,
        "tiny": TINY_SPEC,
        "scaling": timedomain_spec(8),
    }.items():
        specs[name] = tmp / f"{name}.toml"
        specs[name].write_text(text)
    overhead = parse_spec(OVERHEAD_SPEC)
    overhead_layout = plan_blocks(overhead, METHODS[overhead.method])
    scaling_blocks = plan_blocks(parse_spec(timedomain_spec(8)), METHODS["timedomain"]).n_blocks
    runs: dict[str, list] = {}

    def add(key, value):
        runs.setdefault(key, []).append(value)

    for i in range(REPEATS):  # interleaved: load on the machine hits every figure alike
        add("import", wall([sys.executable, "-c", "import survey.cli"]))
        add("quickstart", wall(survey_command(QUICKSTART, tmp / f"q{i}.zarr")))
        for scheduler in ("threads", "local"):
            add(f"tiny {scheduler}", survey_run(TINY_SPEC, 2, scheduler)["wall"])
            add(f"1e7 {scheduler}", survey_run(OVERHEAD_SPEC, 2, scheduler))
        add(
            "kernel",
            sum(
                summed_over_blocks(
                    overhead, overhead_layout, kernel_step(overhead.base_system(), c), 1
                )
                for c in KERNEL
            ),
        )
        for w in (1, 2):
            add(f"scaling {w}", survey_run(timedomain_spec(8), w, "threads"))
            add(f"bare {w}", bare_processes(specs["scaling"], scaling_blocks, w))
        add("one worker", one_worker(WRITE_SPEC, tmp))
    return runs


def median(values, key=None):
    return statistics.median(v[key] if key else v for v in values)


def report(runs: dict, load: OtherLoad) -> str:
    imported, kernel = median(runs["import"]), median(runs["kernel"])
    engine = {s: median(runs[f"1e7 {s}"], "wall") for s in ("threads", "local")}
    fixed = {s: median(runs[f"tiny {s}"]) - imported for s in ("threads", "local")}
    scaling = {w: median(runs[f"scaling {w}"], "wall") for w in (1, 2)}
    blocks = {w: median(runs[f"scaling {w}"], "block_seconds") for w in (1, 2)}
    bare = {w: median(runs[f"bare {w}"]) for w in (1, 2)}
    speedup, bare_speedup = scaling[1] / scaling[2], bare[1] / bare[2]
    one = runs["one worker"]
    per_block = {k: median(one, k) for k in ("threads", "synchronous", "compute", "write")}
    overlap = per_block["threads"] / max(per_block["compute"], per_block["write"])
    added = per_block["synchronous"] / max(per_block["compute"], per_block["write"])
    quickstart = median(runs["quickstart"]) / imported
    rows = [
        [
            "1e7-point perturbation survey on 2 workers / bare kernel in one process",
            f"{engine['threads'] / kernel:.1f}x ({engine['threads']:.2f} s / {kernel:.2f} s); "
            f"local cluster {engine['local'] / kernel:.1f}x",
            "<= 3x",
        ],
        [
            "fixed start-up and shut-down of a 2-worker survey beyond the import of survey.cli",
            f"{fixed['threads']:.2f} s (threads); local cluster {fixed['local']:.2f} s",
            "<= 0.3 s",
        ],
        [
            "1 -> 2 workers, wall clock, worker_scaling's 8 x 40 load (threads)",
            f"{speedup:.2f}x = {speedup / bare_speedup:.2f} x the bare compute's "
            f"{bare_speedup:.2f}x in 2 processes ({bare[1]:.2f} -> {bare[2]:.2f} s); "
            f"sum of block_seconds {blocks[1]:.2f} -> {blocks[2]:.2f} s",
            ">= 0.95 x the bare compute's",
        ],
        [
            "quickstart / import of survey.cli",
            f"{quickstart:.2f}x ({median(runs['quickstart']):.2f} s / {imported:.2f} s)",
            "<= 1.3x",
        ],
        [
            "one worker: a block's wall time / max(its compute, its write)",
            f"{overlap:.2f} (threads, writes beside compute); {added:.2f} one after another "
            f"(compute {per_block['compute']:.3f} s, write {per_block['write']:.3f} s "
            f"per block, {one[0]['blocks']} blocks)",
            "<= 1.1",
        ],
    ]
    return f"""
Medians of {REPEATS} interleaved repeats; OMP_NUM_THREADS={os.environ["OMP_NUM_THREADS"]};
other processes meanwhile: {load} (the machine was shared: the ratios, measured side
by side, are what to compare). 2 workers: `--scheduler threads --workers 2`
(what auto opens for a survey over 2 s of one core), beside `--scheduler local`.

{markdown_table(["figure", "measured", "goal"], rows)}

Raw medians [s]: import {imported:.2f}, quickstart {median(runs["quickstart"]):.2f},
1-block survey threads {median(runs["tiny threads"]):.2f} / local
{median(runs["tiny local"]):.2f}, 8 x 40 time-domain load on 1 / 2 threads
{scaling[1]:.2f} / {scaling[2]:.2f}.
"""


def main() -> None:
    with tempfile.TemporaryDirectory() as folder, OtherLoad() as load:
        runs = measure(Path(folder))
    write_section("Cost goals", report(runs, load))


if __name__ == "__main__":
    main()
