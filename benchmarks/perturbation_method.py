"""The perturbation method's work beyond its kernel, and what two threads cost each other.

On the blocks of the 1e7-point overhead survey (OVERHEAD_SPEC: 8 blocks of 125 relief
starts x 10000 relief amounts), side by side in one run, each the best of REPEATS
rounds, the rounds interleaved so that other load hits every figure alike:

- the bare kernel (PerturbationSolution.peaks + .mesh_forces over each block) and
  Method.compute (the same outputs as the store gets them) in one thread;
- both with the 8 blocks shared by 2 threads of one process (a pool like the
  engine's `--scheduler threads`), and by 2 processes, for comparison.

The method's overhead is compute / kernel on one thread; the threads' contention is
the speed-up of 2 threads over 1 (2.0 when they do not slow each other), beside that
of 2 processes.

Run: cd benchmarks && python perturbation_method.py (about a minute on 2 cores, plus the
wait for a quiet machine; run again, up to three times in all, while other processes
take more than 15 % of the machine).
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core per thread, as a worker has

import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor  # noqa: E402

from _engine import OVERHEAD_SPEC, quietly  # noqa: E402
from _results import markdown_table, write_section  # noqa: E402
from engine_overhead import KERNEL, block_values  # noqa: E402

from survey.engine.blocks import plan_blocks  # noqa: E402
from survey.engine.methods import METHODS  # noqa: E402
from survey.gears import PerturbationSolution  # noqa: E402
from survey.spec.model import parse_spec  # noqa: E402

REPEATS = 3
WORKERS = 2

_SPEC = parse_spec(OVERHEAD_SPEC)
_METHOD = METHODS[_SPEC.method]
_LAYOUT = plan_blocks(_SPEC, _METHOD)


def kernel(block: int) -> float:
    """The bare kernel on block `block`: the PerturbationSolution calls behind the
    method's outputs, on a solution of its own (as each group builds one); the CPU
    seconds of its thread."""
    values = block_values(_SPEC, _LAYOUT, block)
    start = time.thread_time()
    solution = PerturbationSolution(_SPEC.base_system(), "fourier", 1)
    for call in KERNEL:
        getattr(solution, call)(
            sun_tpm_start=values["sun_tpm_start"][:, None],
            sun_tpm_amount=values["sun_tpm_amount"][None, :],
        )
    return time.thread_time() - start


def compute(block: int) -> float:
    """Method.compute on block `block` (its result dropped, as the kernel's is); the
    CPU seconds of its thread."""
    values = block_values(_SPEC, _LAYOUT, block)
    start = time.thread_time()
    _METHOD.compute(_SPEC, values)
    return time.thread_time() - start


STEPS = {"kernel": kernel, "Method.compute": compute}


def one_thread(step) -> tuple[float, float]:
    """(wall, CPU) seconds of `step` over every block in turn, in this thread."""
    start = time.perf_counter()
    cpu = sum(step(block) for block in range(_LAYOUT.n_blocks))
    return time.perf_counter() - start, cpu


def pooled(pool, step) -> tuple[float, float]:
    """(wall, CPU summed over the workers) seconds of `step` over every block, shared
    by the workers of `pool`."""
    start = time.perf_counter()
    cpu = sum(pool.map(step, range(_LAYOUT.n_blocks)))
    return time.perf_counter() - start, cpu


def measure():
    """{(step, how): best (wall, CPU) seconds over every block, the fastest by wall}."""
    best = {}
    with ThreadPoolExecutor(WORKERS) as threads, ProcessPoolExecutor(WORKERS) as processes:
        for step in STEPS.values():  # warm every worker: imports, caches
            one_thread(step)
            pooled(threads, step)
            pooled(processes, step)
        for _ in range(REPEATS):
            for name, step in STEPS.items():
                for how, seconds in (
                    ("1 thread", lambda s=step: one_thread(s)),
                    (f"{WORKERS} threads", lambda s=step: pooled(threads, s)),
                    (f"{WORKERS} processes", lambda s=step: pooled(processes, s)),
                ):
                    t = seconds()
                    best[name, how] = min(best.get((name, how), t), t)  # by wall time
    return best


def report(best, conditions) -> str:
    hows = ("1 thread", f"{WORKERS} threads", f"{WORKERS} processes")
    wall = {key: seconds[0] for key, seconds in best.items()}
    cpu = {key: seconds[1] for key, seconds in best.items()}
    rows = [
        [name] + [f"{wall[name, how]:.3f} ({cpu[name, how]:.3f})" for how in hows]
        for name in STEPS
    ]
    rows.append(
        ["Method.compute / kernel"]
        + [
            f"{wall['Method.compute', how] / wall['kernel', how]:.2f} "
            f"({cpu['Method.compute', how] / cpu['kernel', how]:.2f})"
            for how in hows
        ]
    )
    speedups = [
        [name]
        + [
            f"{wall[name, '1 thread'] / wall[name, how]:.2f} "
            f"({cpu[name, how] / cpu[name, '1 thread']:.2f})"
            for how in hows[1:]
        ]
        for name in STEPS
    ]
    n = _SPEC.size
    return f"""
OVERHEAD_SPEC: {n:.0e} points in {_LAYOUT.n_blocks} blocks of
{" x ".join(map(str, _LAYOUT.chunks))}; kernel = PerturbationSolution.{" + .".join(KERNEL)}
per block; Method.compute = the method's block (every output as the store gets it).
Seconds over all {_LAYOUT.n_blocks} blocks: wall time (in brackets the CPU time of the
threads computing, summed), the best by wall time of {REPEATS} interleaved rounds after a
warm-up round; OMP_NUM_THREADS={os.environ["OMP_NUM_THREADS"]}. {conditions}

{markdown_table(["step [s]", *hows], rows)}

Speed-up of the wall time over 1 thread ({WORKERS}.00: the workers do not slow each
other) and, in brackets, the CPU time over that of 1 thread (1.00: no contention for
memory or caches; waiting for the GIL is not CPU time):

{markdown_table(["step", *hows[1:]], speedups)}
"""


def main():
    best, conditions = quietly(measure)
    write_section("Perturbation method: overhead and thread contention", report(best, conditions))


if __name__ == "__main__":
    main()
