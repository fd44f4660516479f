"""1 -> 2 worker scaling of `survey run` on time-domain blocks of about 0.8 s each.

Two loads (8 and 24 relief amounts x 40 mesh frequencies, one block per relief
amount), each run with 1 and 2 local workers; "net" subtracts the fixed start-up of
a 1-block survey with the same worker count, measured in the same run.

Run: cd benchmarks && python worker_scaling.py (about 2 minutes on 2 cores, plus the
wait for a quiet machine; run again, up to three times in all, while other processes
take more than 15 % of the machine).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core per process, as a worker has

from _engine import REPEATS, TINY_SPEC, best_run, quietly, survey_run  # noqa: E402
from _results import markdown_table, write_section  # noqa: E402

from survey.engine.blocks import plan_blocks  # noqa: E402
from survey.engine.methods import METHODS  # noqa: E402
from survey.spec.model import parse_spec  # noqa: E402

WORKERS = (1, 2)
LOADS = ((8, 2), (24, 1))  # (relief amounts = blocks, repeats)
CYCLES, RECORD, FREQUENCIES = 100, 20, 40


def timedomain_spec(designs, frequencies=FREQUENCIES, cycles=CYCLES, record=RECORD):
    """A time-domain sweep 2200 -> 1500 Hz for `designs` relief amounts, 10 um apart,
    every point run for all its cycles (no early stop), so a block lasts about 0.8 s."""
    amounts = ", ".join(repr(round(10e-6 * i, 10)) for i in range(designs))
    return f"""
name = "bench-scaling"
method = "timedomain"
system = "bahk2013-1"
[parameters]
damping_ratio = 0.05
steady_tolerance = 0.0
cycles = {cycles}
record_cycles = {record}
[grid]
sun_tpm_amount = [{amounts}]
mesh_frequency = {{ start = 2200.0, stop = 1500.0, num = {frequencies} }}
"""


def measure():
    survey_run(timedomain_spec(1, frequencies=2, cycles=2, record=1), 1)  # warm numba cache
    startup = {w: best_run(TINY_SPEC, w) for w in WORKERS}
    loads = []
    for designs, repeats in LOADS:
        text = timedomain_spec(designs)
        spec = parse_spec(text)
        layout = plan_blocks(spec, METHODS[spec.method])
        runs = {w: best_run(text, w, repeats=repeats) for w in WORKERS}
        loads.append((designs, repeats, spec, layout, runs))
    return startup, loads


def report(startup, loads, conditions):
    rows = []
    for designs, repeats, spec, layout, runs in loads:
        one, two = runs[1], runs[2]
        net = (one["wall"] - startup[1]["wall"]) / (two["wall"] - startup[2]["wall"])
        rows.append(
            [
                f"{designs} x {spec.shape[1]} ({layout.n_blocks} blocks, "
                f"{one['block_seconds'] / layout.n_blocks:.2f} s each; best of {repeats})",
                f"{one['wall']:.1f}",
                f"{two['wall']:.1f}",
                f"{one['wall'] / two['wall']:.2f}x",
                f"{net:.2f}x",
                f"{one['block_seconds']:.1f} / {two['block_seconds']:.1f}",
            ]
        )
    table = markdown_table(
        [
            "load",
            "1 worker [s]",
            "2 workers [s]",
            "speed-up",
            "net speed-up",
            "sum block_seconds 1 / 2 workers [s]",
        ],
        rows,
    )
    return f"""
{conditions}

`survey run` in a fresh process and store each time, wall time of the command;
`--scheduler local`, single-threaded worker processes;
OMP_NUM_THREADS={os.environ["OMP_NUM_THREADS"]}.

Time-domain, system 1, damping 0.05, fixed {CYCLES} cycles (steady_tolerance = 0), {RECORD}
recorded, 128 steps/cycle;
mesh_frequency 2200 -> 1500 Hz; numba cache warmed by a tiny survey first, so no
compilation is timed. Fixed start-up (1-block perturbation survey, best of {REPEATS}):
{startup[1]["wall"]:.2f} s with 1 worker, {startup[2]["wall"]:.2f} s with 2; "net" subtracts it
from both wall times. block_seconds is the compute inside tasks.

{table}
"""


def main():
    (startup, loads), conditions = quietly(measure)
    write_section("Worker scaling, 1 -> 2 workers", report(startup, loads, conditions))


if __name__ == "__main__":
    main()
