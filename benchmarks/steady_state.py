"""Steady-state early stop against fixed cycles on the Fig. 4 pipeline.

pipelines/fig04.toml (system 1, three reliefs, 141 mesh frequencies swept down,
100 cycles per point, 20 recorded) run through `survey run` on one core
(synchronous scheduler), once with fixed cycles (steady_tolerance = 0) and once per
early-stop tolerance, side by side in this one run. Accuracy: every RMS output
against the fixed-cycle result, away from the jumps (a point whose fixed-cycle
neighbour along the sweep differs from it by more than 10 % is excluded and counted).
Goal: >= 2x faster, every RMS within 1 %. Run: python benchmarks/steady_state.py
"""

from __future__ import annotations

import io
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402
from _results import write_section  # noqa: E402

from survey.engine.run import run_survey  # noqa: E402
from survey.gears.schema import PARAMETERS  # noqa: E402

PIPELINE = Path(__file__).parents[1] / "pipelines" / "fig04.toml"
RMS = (
    "sun_rotation_rms",
    "planet_rotation_rms",
    "planet_translation_rms",
    "sun_mesh_force_rms",
    "ring_mesh_force_rms",
)
TOLERANCES = (3e-3, 1e-3, 3e-4, 1e-4)
JUMP = 0.10  # a relative step along the sweep this large marks a jump


def run(folder: Path, tolerance: float, label: str = ""):
    text = PIPELINE.read_text().replace(
        "[parameters]\n", f"[parameters]\nsteady_tolerance = {tolerance!r}\n", 1
    )
    spec = folder / f"fig04_{tolerance:g}{label}.toml"
    spec.write_text(text)
    start = time.perf_counter()
    summary = run_survey(
        spec,
        store=folder / f"{spec.stem}.zarr",
        scheduler="synchronous",
        progress=False,
        log=io.StringIO(),
    )
    seconds = time.perf_counter() - start
    assert summary.ok, summary.messages
    ds = xr.open_zarr(folder / f"{spec.stem}.zarr").load()
    return seconds, ds


def away_from_jumps(values: np.ndarray) -> np.ndarray:
    """True where both neighbours along the sweep (last axis) are within JUMP."""
    ok = np.ones(values.shape, dtype=bool)
    step = np.abs(np.diff(values, axis=-1)) > JUMP * np.abs(values[..., :-1])
    back = np.abs(np.diff(values, axis=-1)) > JUMP * np.abs(values[..., 1:])
    ok[..., :-1] &= ~step
    ok[..., 1:] &= ~back
    return ok


def main():
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        run(folder, 0.0, "_warm")  # compile the kernel and warm the caches outside the timing
        # best of two fresh runs each: the machine is shared
        fixed_seconds, fixed = min((run(folder, 0.0, f"_{k}") for k in "ab"),
                                   key=lambda r: r[0])  # fmt: skip
        rows = []
        for tolerance in TOLERANCES:
            seconds, early = min((run(folder, tolerance, f"_{k}") for k in "ab"),
                                 key=lambda r: r[0])  # fmt: skip
            worst, excluded, total = 0.0, 0, 0
            for name in RMS:
                reference = fixed[name].values
                keep = away_from_jumps(reference)
                error = np.abs(early[name].values - reference) / np.abs(reference)
                worst = max(worst, float(np.max(error[keep])))
                excluded += int((~keep).sum())
                total += keep.size
            used = early.cycles_used.values
            speed = fixed_seconds / seconds
            rows.append(
                f"| {tolerance:g} | {seconds:.1f} | {speed:.2f}x | {100 / used.mean():.2f}x "
                f"| {used.mean():.1f} "
                f"({used.min():.0f}-{used.max():.0f}) | {100 * worst:.3f} % | {excluded} of {total} "
                "|"
            )
    default = PARAMETERS["steady_tolerance"].default
    body = f"""
pipelines/fig04.toml through `survey run --scheduler synchronous` (one core, store
written; 3 reliefs x 141 mesh frequencies, at most 100 cycles per point, 20 recorded,
128 steps per cycle), fixed cycles: {fixed_seconds:.1f} s. Error: largest relative
difference of any RMS output ({", ".join(RMS)}) from the fixed-cycle run, over the
points away from the jumps (excluded: a fixed-cycle neighbour along the sweep more than
{100 * JUMP:.0f} % away; counted over all five outputs). Wall times are the best of two
runs each (the machine is shared); "fewer cycles" is 100 / the mean cycles used, the
ratio free of load. The default `steady_tolerance` is {default:g}.

| steady_tolerance | wall time [s] | speed-up | fewer cycles | cycles used, mean (range) | largest RMS error | excluded points |
|---|---|---|---|---|---|---|
{chr(10).join(rows)}
"""
    write_section("Steady-state early stop (Fig. 4 pipeline)", body)


if __name__ == "__main__":
    main()
