"""Time-domain kernel against scipy's solve_ivp on the same case.

Case: system 1, no relief, damping ratio 0.05, 1800 Hz (teeth separating), 30 mesh
cycles from the static state, RMS of sun rotation over the last 10. Accuracy is the
RMS error against DOP853 at rtol 1e-11; speed is per speed point (30 cycles).
Then a 200-point sweep through the engine on 2 cores. Run: python benchmarks/timedomain_kernel.py
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _results import write_section  # noqa: E402

from survey.gears import preset  # noqa: E402
from survey.gears.reference import reference_trajectory  # noqa: E402
from survey.gears.timedomain import TimeDomainModel  # noqa: E402

FREQUENCY, CYCLES, SKIP = 1800.0, 30, 20


def kernel_run(steps):
    td = TimeDomainModel(preset("bahk2013-1").replace(damping_ratio=0.05), steps=steps)
    x0, v0 = td.static_state(), np.zeros(len(td.labels))
    td.integrate(FREQUENCY, 1, x0.copy(), v0.copy())  # compile outside the timing
    best = math.inf
    for _ in range(5):
        start = time.perf_counter()
        _, _, path = td.integrate(FREQUENCY, CYCLES, x0.copy(), v0.copy(), trajectory=True)
        best = min(best, time.perf_counter() - start)
    return best, path[SKIP * steps :, td.labels.index("sun_u")].std(), td


def ivp_run(td, method, rtol, atol):
    x0, v0 = td.static_state(), np.zeros(len(td.labels))
    start = time.perf_counter()
    states, nfev = reference_trajectory(
        td, FREQUENCY, CYCLES, x0, v0, td.steps, method=method, rtol=rtol, atol=atol
    )
    seconds = time.perf_counter() - start
    return seconds, states[SKIP * td.steps :, td.labels.index("sun_u")].std(), nfev


def engine_sweep(points, designs, workers):
    spec = f"""
name = "bench-sweep"
method = "timedomain"
system = "bahk2013-1"
[parameters]
damping_ratio = 0.05
cycles = 100
record_cycles = 20
[grid]
sun_tpm_amount = {[round(25.4e-6 * i, 10) for i in range(designs)]}
mesh_frequency = {{ start = 2200.0, stop = 1500.0, num = {points} }}
"""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sweep.toml"
        path.write_text(spec)
        start = time.perf_counter()
        subprocess.run(
            [
                sys.executable,
                "-m",
                "survey.cli",
                "run",
                str(path),
                "--store",
                str(Path(tmp) / "s.zarr"),
                "--workers",
                str(workers),
                "--no-progress",
            ],
            check=True,
            capture_output=True,
        )
        return time.perf_counter() - start


def main():
    kernel = {steps: kernel_run(steps) for steps in (64, 128, 256, 512)}
    td = kernel[128][2]
    _, rms_ref, _ = ivp_run(td, "DOP853", 1e-11, 1e-15)
    ivp = {rtol: ivp_run(td, "RK45", rtol, rtol * 1e-6) for rtol in (1e-3, 1e-4, 1e-5, 1e-6)}

    def error(rms):
        return abs(rms - rms_ref) / rms_ref

    rows = []
    for steps, (seconds, rms, _) in kernel.items():
        matched = [(t, rtol) for rtol, (t, r, _) in ivp.items() if error(r) <= error(rms)]
        cheapest = min(matched) if matched else None
        rows.append(
            f"| kernel RK4, {steps} steps/cycle | {seconds:.4f} | {error(rms):.1e} | "
            f"{ivp[1e-6][0] / seconds:.0f}x | "
            + (
                f"{cheapest[0] / seconds:.0f}x (RK45 rtol {cheapest[1]:.0e})"
                if cheapest
                else "none as accurate"
            )
            + " |"
        )
    for rtol, (seconds, rms, nfev) in ivp.items():
        rows.append(
            f"| solve_ivp RK45, rtol {rtol:.0e} ({nfev} evaluations) | {seconds:.3f} | "
            f"{error(rms):.1e} | | |"
        )
    one = engine_sweep(200, 1, 2)
    four = engine_sweep(200, 4, 2)
    table = "\n".join(rows)
    body = f"""
Per speed point ({CYCLES} mesh cycles at {FREQUENCY:.0f} Hz, system 1, no relief, teeth
separating); relative RMS error of sun rotation over the last {CYCLES - SKIP} cycles against
DOP853 at rtol 1e-11; kernel times are the best of 5 after compilation; solve_ivp
evaluates the same model with exact pair functions (survey/gears/reference.py).
"Matched" compares with the cheapest RK45 run whose error is no larger.

| solver | time per point [s] | RMS error | speed-up vs RK45 rtol 1e-6 | speed-up at matched error |
|---|---|---|---|---|
{table}

Engine, `survey run` on a local cluster of 2 workers (wall time including start-up
and compilation; 100 cycles per point, 20 recorded, 128 steps per cycle):

| survey | points | wall time [s] |
|---|---|---|
| one sweep of 200 mesh frequencies (sequential by nature: one block, one core) | 200 | {one:.1f} |
| 4 relief amounts x 200 frequencies (4 blocks over 2 workers) | 800 | {four:.1f} |
"""
    write_section("Time-domain kernel", body)


if __name__ == "__main__":
    main()
