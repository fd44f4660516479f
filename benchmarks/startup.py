"""Start-up cost of a small survey: `survey run pipelines/quickstart.toml` end to end
against `python -c "import survey.cli"`, side by side in one run, and where the time
of the run goes (imports, spec parsing, store writes, compute).

Each command is a fresh process writing a fresh store; the table gives the median
of REPEATS runs. The breakdown runs the engine's own steps one by one in a fresh
process (survey/engine/run.py does the same, with the lease and progress around).
Run: python benchmarks/startup.py
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _results import write_section

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "pipelines" / "quickstart.toml"
REPEATS = 5

PHASES = """
import json, sys, time
t0 = time.perf_counter()
import survey.cli  # what `survey run` imports before it reads the spec
from survey.engine.blocks import plan_blocks
from survey.engine.methods import METHODS
from survey.engine.run import check_inputs
from survey.engine.store.write import create_store, finish_store, write_block
t1 = time.perf_counter()
spec, store = check_inputs(sys.argv[1], sys.argv[2])
method = METHODS[spec.method]
layout = plan_blocks(spec, method)
t2 = time.perf_counter()
create_store(store, spec, method, layout)
t3 = time.perf_counter()
results = []
for block in range(layout.n_blocks):
    values = {a: v[s] for (a, v), s in zip(spec.grid.items(), layout.region(block))}
    results.append((block, method.compute(spec, values, None)))
t4 = time.perf_counter()
for block, result in results:
    write_block(store, layout, block, result, 1, "", 0.0)
finish_store(store, {})
t5 = time.perf_counter()
print(json.dumps({"imports": t1 - t0, "spec parsing": t2 - t1,
                  "store writes": (t3 - t2) + (t5 - t4), "compute": t4 - t3}))
"""


def wall(args: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(args, check=True, capture_output=True, cwd=REPO)
    return time.perf_counter() - start


def main() -> None:
    env_python = [sys.executable]
    rows, phases = {}, []
    commands = {
        '`python -c "import survey.cli"`': lambda d, i: env_python + ["-c", "import survey.cli"],
        "`survey run pipelines/quickstart.toml` (default: auto, here in-process)": lambda d, i: (
            env_python
            + ["-m", "survey.cli", "run", str(SPEC), "--no-progress", "--store", f"{d}/a{i}.zarr"]
        ),
        "`survey run ... --scheduler local` (local Dask cluster, the old default)": lambda d, i: (
            env_python
            + ["-m", "survey.cli", "run", str(SPEC), "--no-progress", "--scheduler", "local"]
            + ["--store", f"{d}/l{i}.zarr"]
        ),
    }
    with tempfile.TemporaryDirectory() as folder:
        for i in range(REPEATS):  # interleaved, so load on the machine hits all alike
            for label, command in commands.items():
                rows.setdefault(label, []).append(wall(command(folder, i)))
            out = subprocess.run(
                env_python + ["-c", PHASES, str(SPEC), f"{folder}/p{i}.zarr"],
                check=True,
                capture_output=True,
                text=True,
                cwd=REPO,
            ).stdout
            phases.append(json.loads(out.strip().splitlines()[-1]))
    base = statistics.median(rows['`python -c "import survey.cli"`'])
    table = ["| command | wall time [s] (median of 5) | ratio to the import |", "|---|---|---|"]
    for label, times in rows.items():
        median = statistics.median(times)
        table.append(f"| {label} | {median:.2f} | {median / base:.2f} |")
    split = ["| phase (one process, in order) | seconds (median of 5) |", "|---|---|"]
    for name in phases[0]:
        split.append(f"| {name} | {statistics.median(p[name] for p in phases):.3f} |")
    body = f"""
System 1, 141 relief amounts x 2 modes (282 points, one block), each command a fresh
process writing a fresh store; OMP_NUM_THREADS={os.environ.get("OMP_NUM_THREADS", "unset")}.

{chr(10).join(table)}

Where a run's time goes (the engine's steps one by one; "spec parsing" includes the
method's checks, which compute the modes of the system):

{chr(10).join(split)}
"""
    write_section("Start-up of a small survey", body)


if __name__ == "__main__":
    main()
