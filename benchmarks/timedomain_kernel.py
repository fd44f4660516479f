"""Time-domain kernel against scipy's solve_ivp on the same case, and its error
against steps per cycle with the stiffness jumps split at their instants or not.

Case: system 1, no relief, damping ratio 0.05, 1800 Hz (teeth separating), 30 mesh
cycles from the static state, RMS of sun rotation over the last 10. Accuracy is the
RMS error against DOP853 at rtol 1e-11; speed is per speed point (30 cycles).
Then a 200-point sweep through the engine on 2 cores.

Convergence: the 28/35/98 three-planet gear with rectangular stiffness at 1000 Hz
(tests/data/rectangular-3planet.toml) and system 1 with Fourier stiffness and TPM A
at 1800 Hz, each step count against a 4096-step run of the split kernel, all from one
settled state.

Against: this kernel and the one at a git revision (its survey/gears/timedomain.py),
one speed point of each in turn, as above; medians over the rounds in the thread's
CPU time (on a loaded machine the other processes' share falls out of it).

Run: python benchmarks/timedomain_kernel.py [solve_ivp | convergence] (default both)
     python benchmarks/timedomain_kernel.py against REVISION
"""

from __future__ import annotations

import importlib.util
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from _results import markdown_table, write_section  # noqa: E402

from survey.gears import load_system, preset  # noqa: E402
from survey.gears.reference import reference_trajectory  # noqa: E402
from survey.gears.timedomain import TimeDomainModel, sweep_outputs  # noqa: E402

FREQUENCY, CYCLES, SKIP = 1800.0, 30, 20


def kernel_model(steps, model=TimeDomainModel):
    """(model of the case, static state, zero velocity), the kernel compiled."""
    td = model(preset("bahk2013-1").replace(damping_ratio=0.05), steps=steps)
    x0, v0 = td.static_state(), np.zeros(len(td.labels))
    td.integrate(FREQUENCY, 1, x0.copy(), v0.copy())  # compile outside the timing
    return td, x0, v0


def point_run(td, x0, v0, clock=time.perf_counter, recorded=False):
    """(seconds by `clock`, trajectory) of one speed point from (x0, v0): every state
    kept, or (`recorded`) none kept and the statistics of the last CYCLES - SKIP
    cycles recorded, as a sweep does."""
    x, v = x0.copy(), v0.copy()
    start = clock()
    if recorded:
        td.integrate(FREQUENCY, CYCLES, x, v, record_from=SKIP)
        return clock() - start, None
    _, _, path = td.integrate(FREQUENCY, CYCLES, x, v, trajectory=True)
    return clock() - start, path


def kernel_run(steps):
    """(best of 5 seconds per speed point, sun-rotation RMS [m], the model)."""
    td, x0, v0 = kernel_model(steps)
    best = math.inf
    for _ in range(5):
        seconds, path = point_run(td, x0, v0)
        best = min(best, seconds)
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


THREE_PLANET = Path(__file__).parents[1] / "tests" / "data" / "rectangular-3planet.toml"
STEPS = (32, 64, 96, 128, 256, 512)
REFERENCE_STEPS = 4096
SETTLE, RECORD = 40, 10  # mesh cycles from the settled state, then recorded


def convergence_cases():
    """(label, system, stiffness model, mesh frequency [Hz]) of the convergence study."""
    three = load_system(THREE_PLANET).resolve().system
    one = preset("bahk2013-1").replace(damping_ratio=0.05)
    return [
        ("28/35/98, 3 planets, rectangular, no relief, 1000 Hz", three, "rectangular", 1000.0),
        (
            "system 1, Fourier, TPM A (25.4 um), 1800 Hz",
            one.replace(sun_tpm_amount=25.4e-6),
            "fourier",
            1800.0,
        ),
        ("system 1, Fourier, no relief, 1800 Hz (teeth separating)", one, "fourier", 1800.0),
    ]


def recorded(td, frequency, state):
    """(sun rotation RMS [m], complex sun-rotation orders 1-5 [m]) over RECORD cycles
    after SETTLE cycles of `td` from `state`."""
    x, v = state[0].copy(), state[1].copy()
    ok, record, _ = td.integrate(frequency, SETTLE + RECORD, x, v, record_from=SETTLE)
    assert ok, "diverged"
    sums = record.harmonics[0]
    orders = 2.0 / record.samples * (sums[:, 0] - 1j * sums[:, 1])
    return float(record.rms()[td.labels.index("sun_u")]), orders


def cycle_seconds(models, frequency, state, repeats=7):
    """Seconds per mesh cycle of each model over SETTLE + RECORD cycles, best of
    `repeats`, the models taking turns so that a change of the machine's load falls
    on all of them alike (compiled before)."""
    best = [math.inf] * len(models)
    for _ in range(repeats):
        for i, td in enumerate(models):
            x, v = state[0].copy(), state[1].copy()
            start = time.perf_counter()
            td.integrate(frequency, SETTLE + RECORD, x, v)
            best[i] = min(best[i], (time.perf_counter() - start) / (SETTLE + RECORD))
    return best


FIG4_KERNELS = ((128, False), (128, True), (96, True), (64, True))  # (steps, split)
FIG4_REFERENCE = 1024


def fig4_sweeps():
    """Rows of the Fig. 4 sweeps (system 1, damping 0.05, 2200 -> 1500 Hz by 10 Hz, 100
    cycles of which 20 recorded; no relief, TPM A, TPM B): median and largest relative
    error over the sweep of sun-rotation RMS and sun mesh force peak against the
    FIG4_REFERENCE-step split kernel, and the sweep's time."""
    frequencies = np.arange(2200.0, 1499.0, -10.0)
    names = ("sun_rotation_rms", "sun_mesh_force_peak")

    def run(system, steps, split):
        td = TimeDomainModel(system, steps=steps, split_at_jumps=split)
        start = time.perf_counter()
        out = sweep_outputs(td.sweep(frequencies, 100, 20))
        return out, time.perf_counter() - start

    rows = []
    for label, amount in (("none", 0.0), ("A", 25.4e-6), ("B", 50.8e-6)):
        system = preset("bahk2013-1").replace(damping_ratio=0.05, sun_tpm_amount=amount)
        reference, _ = run(system, FIG4_REFERENCE, True)
        for steps, split in FIG4_KERNELS:
            out, seconds = run(system, steps, split)
            cells = [label, f"{steps}, {'split' if split else 'on the grid'}"]
            for name in names:
                error = np.abs(out[name] / reference[name] - 1)
                cells += [f"{np.median(error):.1e}", f"{error.max():.1e}"]
            rows.append(cells + [f"{seconds:.1f}"])
    header = ["relief", "steps, jumps", "RMS error: median", "max"]
    header += ["mesh force peak error: median", "max", "sweep [s]"]
    return markdown_table(header, rows)


def convergence():
    load_before = os.getloadavg()[0]
    sections = []
    for label, system, model, frequency in convergence_cases():
        td = TimeDomainModel(system, model, steps=512)
        state = td.static_state(), np.zeros(len(td.labels))
        td.integrate(frequency, 300, *state)  # onto the periodic response
        reference = TimeDomainModel(system, model, steps=REFERENCE_STEPS)
        rms_ref, orders_ref = recorded(reference, frequency, state)
        symmetric = model == "rectangular"  # the three-planet gear: orders 1, 2, 4, 5 vanish
        rows = []
        for steps in STEPS:
            models = [
                TimeDomainModel(system, model, steps=steps, split_at_jumps=split)
                for split in (False, True)
            ]
            cells = [str(steps)]
            for td in models:
                rms, orders = recorded(td, frequency, state)
                error = np.abs(orders - orders_ref).max() / np.abs(orders_ref).max()
                cells += [f"{abs(rms - rms_ref) / rms_ref:.1e}", f"{error:.1e}"]
                if symmetric:
                    cells.append(f"{np.abs(orders[[0, 1, 3, 4]]).max() / abs(orders[2]):.1e}")
                cells.append(str(td.schedule.fractions.size))
            grid, split = cycle_seconds(models, frequency, state)
            rows.append(cells + [f"{grid * 1e6:.0f}", f"{split * 1e6:.0f}", f"{split / grid:.2f}"])
        header = ["steps/cycle"]
        for kernel in ("on the grid", "split"):
            header += [f"{kernel}: RMS error", "orders error"]
            header += ["orders 1,2,4,5 / 3"] if symmetric else []
            header.append("sub-steps per cycle")
        header += ["time per cycle, on the grid [us]", "split [us]", "split / on the grid"]
        sections.append(f"**{label}**\n\n" + markdown_table(header, rows))
    sweeps = fig4_sweeps()
    load = f"{load_before:.1f} -> {os.getloadavg()[0]:.1f}"
    body = f"""
Error of the kernel against steps per cycle, with the pair stiffness and relief jumps
on the step grid (the kernel before, `split_at_jumps=False`) and split at their
instants (`split_at_jumps=True`, the default), each against a {REFERENCE_STEPS}-step
run of the split kernel; every run starts from one state on the periodic response
(300 cycles of the 512-step kernel from the static state), settles {SETTLE} cycles
and records {RECORD}. RMS error: relative error of the sun-rotation RMS; orders error:
the largest |X_l - X_l,ref| over the complex sun-rotation mesh orders l = 1-5 relative
to the largest |X_l,ref|; RK4 sub-steps per mesh cycle; time per mesh cycle of the same
runs (one core, after compilation, best of 7, the two kernels taking turns). For the
three-planet gear orders 1, 2, 4, 5 vanish (Parker & Lin 2004, l z_s / N not an
integer); "orders 1,2,4,5 / 3" is their largest amplitude over order 3's, which
includes the aliasing of orders 123-132 onto them in the full-step
sampling at 128 steps (2.3e-4 in the reference's own states sampled so).

{(2 * chr(10)).join(sections)}

Fig. 4 sweeps of system 1 (71 mesh frequencies 2200 -> 1500 Hz, 100 cycles each, 20
recorded, each point from the previous end state) against the {FIG4_REFERENCE}-step
split kernel; sweep times on one core include the contact tables and compilation
cache loading:

{sweeps}

One-minute load average of the machine ({os.cpu_count()} cores) from start to end: {load}.
"""
    write_section("Time-domain kernel: jumps at their instants", body)


def module_at(revision, folder):
    """survey/gears/timedomain.py at git `revision` (None: this tree's file), imported
    from a copy in `folder` inside the survey.gears package (its relative imports are
    this tree's), so that the kernels compared are compiled and loaded alike."""
    source = Path(__file__).parents[1] / "survey" / "gears" / "timedomain.py"
    if revision is None:
        text = source.read_text()
    else:
        text = subprocess.run(
            ["git", "show", f"{revision}:survey/gears/timedomain.py"],
            cwd=source.parent,
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    name = f"timedomain_at_{'tree' if revision is None else 'revision'}"
    path = Path(folder) / f"{name}.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location(f"survey.gears.{name}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def against(revision, rounds=501, steps=128, instances=3):
    """This kernel's time per speed point against the one at `revision`: one point of
    each in turn (the order swapped every round), so that both see the same load,
    going round `instances` models of each (their arrays at different addresses)."""
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as folder:
        kernels = {revision: module_at(revision, folder), "this tree": module_at(None, folder)}
        cases = {
            name: [kernel_model(steps, module.TimeDomainModel) for _ in range(instances)]
            for name, module in kernels.items()
        }
        rows = []
        for recorded in (False, True):
            seconds = {name: [] for name in kernels}
            for round_ in range(rounds):
                for name in list(cases)[:: 1 if round_ % 2 else -1]:
                    case = cases[name][round_ % instances]
                    seconds[name].append(point_run(*case, time.thread_time, recorded)[0])
            old, new = (np.array(seconds[name]) for name in kernels)
            rows.append(
                [f"last {CYCLES - SKIP} cycles recorded" if recorded else "every state kept"]
                + [f"{np.median(old) * 1e3:.3f}", f"{np.median(new) * 1e3:.3f}"]
                + [f"{np.median(new) / np.median(old):.3f}", f"{np.median(new / old):.3f}"]
            )
    header = ["point", f"`{revision}` [ms]", "this tree [ms]", "ratio of the medians"]
    header.append("median of the rounds' ratios")
    body = f"""
Kernel time per speed point ({CYCLES} mesh cycles at {FREQUENCY:.0f} Hz from the static
state, system 1, {steps} steps per cycle) of this tree against revision `{revision}`, both
compiled from copies alike: {rounds} rounds of one point of each in turn (going round
{instances} models of each), in the thread's CPU time; medians over the rounds:

{markdown_table(header, rows)}

One-minute load average of the machine ({os.cpu_count()} cores) from start to end:
{load_before:.1f} -> {os.getloadavg()[0]:.1f}.
"""
    write_section("Time-domain kernel against an earlier revision", body)


if __name__ == "__main__":
    which = sys.argv[1] if len(sys.argv) > 1 else "both"
    if which == "against":
        against(sys.argv[2])
    if which in ("solve_ivp", "both"):
        main()
    if which in ("convergence", "both"):
        convergence()
