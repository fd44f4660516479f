"""The cost of the time-domain refinement of `survey design pipelines/design_system1.toml`.

The shipped design (system 1, modes 1 and 2 at mesh order 1, 800-1400 N m, +-2 um and
+-0.2 deg) is judged by the nonlinear model twice, side by side in one run on the local
Dask cluster with 2 workers: with `refine = false` (the check alone: the perturbation
optimum, the unmodified gear and the +-20 % neighbours) and with the default `refine =
true` (the golden-section refinement, then the checked cases around the best design).
Printed: wall time, evaluations, time-domain sweeps (an evaluation sweeps each
protected (mode, order) at both torque ends and both amount tolerance ends), the
core-seconds the workers spent on them (the stores' `block_seconds`), the ratio of the
two runs, and the two recommendations.
Run: python benchmarks/design_refinement.py (about 10-20 minutes on 2 cores).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import xarray as xr
from _results import markdown_table, write_section

from survey.spec.model import load_spec
from survey.workflows.design import design

SPEC = Path(__file__).parents[1] / "pipelines" / "design_system1.toml"
UM = 1e-6


def run(refine: bool, folder: Path) -> dict:
    text = SPEC.read_text()
    if not refine:
        text += "\n[design.check]\nrefine = false\n"
    path = folder / f"design_system1_{'refined' if refine else 'checked'}.toml"
    path.write_text(text.replace('name = "design_system1"', f'name = "{path.stem}"'))
    spec = load_spec(path)
    clock, cpu = time.perf_counter(), time.process_time()
    result = design(spec, out=folder / path.stem, scheduler="local", workers=2)
    wall = time.perf_counter() - clock
    runs = result.check.attrs["runs"]
    evaluations = len({r["evaluation"] for r in runs})
    sweeps, compute = 0, 0.0
    for r in runs:  # every evaluation's engine store: its sweeps and their block times
        ds = xr.open_zarr(r["store"])
        sweeps += ds.sizes["system"]
        compute += float(ds["block_seconds"].sum())
    return {
        "compute": compute,
        "wall": wall,
        "driver_cpu": time.process_time() - cpu,
        "evaluations": evaluations,
        "sweeps": sweeps,
        "amount": result.recommended["sun_tpm_amount"],
        "start": result.recommended["sun_tpm_start"],
        "worst": result.recommended_worst,
        "td": float(result.check["timedomain_worst"].sel(case="recommended")),
        "td_optimum": float(
            result.check["timedomain_worst"].sel(
                case="perturbation optimum" if refine else "recommended"
            )
        ),
    }


def main():
    with tempfile.TemporaryDirectory() as tmp:
        found = {name: run(name == "refined", Path(tmp)) for name in ("checked", "refined")}
    rows = []
    for name, f in found.items():
        rows.append(
            [
                "check only (refine = false)" if name == "checked" else "refine = true",
                f"{f['wall']:.0f}",
                str(f["evaluations"]),
                str(f["sweeps"]),
                f"{f['compute']:.0f}",
                f"{f['compute'] / f['sweeps']:.2f}",
                f"{f['amount'] / UM:.2f}",
                f"{f['worst'] / UM:.2f}",
                f"{f['td'] / UM:.2f}",
                f"{f['td_optimum'] / UM:.2f}",
            ]
        )
    ratio = found["refined"]["wall"] / found["checked"]["wall"]
    table = markdown_table(
        [
            "run",
            "wall time [s]",
            "evaluations",
            "sweeps",
            "sweep compute [core-s]",
            "per sweep [core-s]",
            "recommended sun amount [um]",
            "its perturbation worst case [um]",
            "its time-domain worst case [um]",
            "perturbation optimum's time-domain worst case [um]",
        ],
        rows,
    )
    body = (
        "`survey design pipelines/design_system1.toml` (system 1, modes 1 and 2 at mesh "
        "order 1, 800-1400 N m, +-2 um, +-0.2 deg; 61 points x 60 cycles per sweep) on "
        "the local Dask cluster, 2 workers, with and without the time-domain refinement, "
        f"side by side.\n\n{table}\n\nRatio refine / check only in wall time: {ratio:.1f}x."
    )
    print(body)
    write_section("Time-domain refinement of a relief design", body)


if __name__ == "__main__":
    main()
