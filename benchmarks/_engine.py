"""What the engine benchmarks share: the load on the machine while they run, and
`survey run` in a fresh process and store, timed as a whole command.

Import after setting OMP_NUM_THREADS (the scripts do), so numpy starts on one core.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPEATS = 3  # engine runs: best of REPEATS (timeit's rule)

# 1000 relief starts x 10000 relief amounts = 1e7 points (the overhead survey).
OVERHEAD_SPEC = """
name = "bench-overhead"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_tpm_start = [{starts}]
sun_tpm_amount = {{ start = 1e-6, stop = 140e-6, num = 10000 }}
""".format(starts=", ".join(f'"{x:.6f} deg"' for x in np.linspace(28.0, 35.0, 1000)))

# One block of 10 points: what a survey costs before and after its blocks.
TINY_SPEC = """
name = "bench-tiny"
method = "perturbation"
system = "bahk2013-1"
[grid]
sun_tpm_amount = { start = 1e-6, stop = 140e-6, num = 10 }
"""


def _busy_seconds():
    """CPU seconds the whole machine has been busy, and this process tree's share
    (itself and every waited-for descendant: the survey runs and their workers)."""
    import psutil

    machine = psutil.cpu_times()
    own = os.times()
    busy = sum(machine) - machine.idle - getattr(machine, "iowait", 0.0)
    return busy, own.user + own.system + own.children_user + own.children_system


class OtherLoad:
    """CPU seconds used by other processes (not this benchmark) while a part ran."""

    def __enter__(self):
        self.start = _busy_seconds()
        self.clock = time.perf_counter()
        return self

    def __exit__(self, *exc):
        busy, own = _busy_seconds()
        self.wall = time.perf_counter() - self.clock
        self.seconds = max(0.0, (busy - self.start[0]) - (own - self.start[1]))

    @property
    def share(self):
        """The fraction of the machine's CPU time other processes took."""
        return self.seconds / (self.wall * (os.cpu_count() or 1))

    def __str__(self):
        return (
            f"{self.seconds:.0f} CPU s of other processes in {self.wall:.0f} s ({self.share:.0%})"
        )


def wait_for_quiet(limit=600.0, threshold=20.0):
    """Wait (up to `limit` s) until the machine is below `threshold` % CPU for 3 s;
    (the CPU % seen last, seconds waited)."""
    import psutil

    start = time.perf_counter()
    while True:
        percent = psutil.cpu_percent(interval=3.0)
        if percent < threshold or time.perf_counter() - start > limit:
            return percent, time.perf_counter() - start


def quietly(measure, attempts=3, share=0.15):
    """Wait for a quiet machine, then run `measure()`; again (up to `attempts` runs in
    all) while other processes took more than `share` of the machine meanwhile. The
    run they disturbed least: (its result, a sentence saying the load before and
    during it, how long it took and how many runs were made)."""
    runs = []
    for _ in range(attempts):
        quiet, waited = wait_for_quiet()
        with OtherLoad() as load:
            result = measure()
        runs.append((load.share, result, quiet, waited, load))
        if load.share <= share:
            break
    _, result, quiet, waited, load = min(runs, key=lambda run: run[0])
    conditions = (
        f"Whole benchmark: {load.wall / 60:.1f} min, started once the machine was at "
        f"{quiet:.0f} % CPU (waited {waited:.0f} s); other load meanwhile: {load}; "
        f"the least disturbed of {len(runs)} run(s)."
    )
    return result, conditions


def codec_name(codec) -> str:
    """Short description of a zarr codec, e.g. 'BloscCodec(lz4, clevel 5, shuffle)'."""
    if hasattr(codec, "cname"):
        return f"BloscCodec({codec.cname.value}, clevel {codec.clevel}, {codec.shuffle.value})"
    return type(codec).__name__


def survey_run(text, workers, scheduler="local"):
    """`survey run` of spec `text` in a fresh process and store: its wall time [s], the
    run's own seconds and the block_seconds (sum, max) recorded in the store [s]."""
    import zarr

    from survey.engine.methods import METHODS

    with tempfile.TemporaryDirectory() as tmp:
        spec_path, store = Path(tmp) / "spec.toml", Path(tmp) / "s.zarr"
        spec_path.write_text(text)
        command = [sys.executable, "-m", "survey.cli", "run", str(spec_path), "--store"]
        command += [str(store), "--scheduler", scheduler, "--workers", str(workers)]
        start = time.perf_counter()
        subprocess.run(command + ["--no-progress"], check=True, capture_output=True)
        wall = time.perf_counter() - start
        group = zarr.open_group(store, mode="r")
        block_seconds = group["block_seconds"][:]
        run = json.loads(group.attrs["runs"])[-1]
        codecs = group[METHODS[group.attrs["method"]].outputs[0].name].compressors
    return {
        "wall": wall,
        "run_seconds": run["seconds"],
        "block_seconds": float(block_seconds.sum()),
        "block_max": float(block_seconds.max()),
        "codec": ", ".join(codec_name(c) for c in codecs),
    }


def best_run(text, workers, scheduler="local", repeats=REPEATS):
    """The fastest (by wall time) of `repeats` survey_run's."""
    return min(
        (survey_run(text, workers, scheduler) for _ in range(repeats)), key=lambda r: r["wall"]
    )


def best_seconds(fn, repeats=3) -> float:
    """Seconds of the fastest of `repeats` calls of `fn` (timeit's rule)."""
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - start)
    return best
