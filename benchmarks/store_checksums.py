"""What the store's integrity costs: writing and reading survey blocks with the
CRC-32C codec (and every chunk written, fill-only ones included) against the
compressor alone, side by side in one run on the same data.

The data are perturbation outputs of system 1 over relief amount x start roll
angle (smooth fields, as real surveys store), written as the engine writes
them: chunk by chunk into a zarr 3 array. Run: python benchmarks/store_checksums.py
"""

from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import zarr
from _results import write_section

from survey.engine.store.format import CHECKSUM, COMPRESSOR
from survey.gears import PerturbationSolution, preset

CHUNK = 200_000  # points per block, the size the cost model gives perturbation blocks
BLOCKS = 20
REPEATS = 5


def survey_field() -> np.ndarray:
    """A realistic output field: sun rotation peak [m] over amount x start."""
    solution = PerturbationSolution(preset("bahk2013-1"), "fourier", 1)
    amounts = np.linspace(0, 140e-6, 2000)[:, None]
    starts = np.radians(np.linspace(28.0, 37.0, BLOCKS * CHUNK // 2000))[None, :]
    peaks = solution.peaks(sun_tpm_amount=amounts, sun_tpm_start=starts)
    return np.ascontiguousarray(peaks["sun_rotation_peak"]).ravel()


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def run(codecs, data, folder: Path, empty: bool) -> tuple[float, float, int]:
    """(write s, read s, bytes on disk) of BLOCKS chunks, plus one fill-only chunk."""
    path = folder / "a.zarr"
    shutil.rmtree(path, ignore_errors=True)
    array = zarr.create_array(
        path,
        shape=(data.size + CHUNK,),
        chunks=(CHUNK,),
        dtype="f8",
        fill_value=np.nan,
        compressors=codecs,
        config={"write_empty_chunks": empty},
    )

    def write():
        for b in range(BLOCKS):
            array[b * CHUNK : (b + 1) * CHUNK] = data[b * CHUNK : (b + 1) * CHUNK]
        array[data.size :] = np.nan  # a block of failed points: fill only

    def read():
        zarr.open_array(path, mode="r")[:]

    w, r = timed(write), timed(read)
    size = sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return w, r, size


def main() -> None:
    data = survey_field()
    variants = {
        "blosc lz4 (before)": ([COMPRESSOR], False),
        "blosc lz4 + crc32c, every chunk written (now)": ([COMPRESSOR, CHECKSUM], True),
    }
    results = {name: [] for name in variants}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(REPEATS):  # interleaved pairs: both see the same machine state
            for name, (codecs, empty) in variants.items():
                results[name].append(run(codecs, data, Path(tmp), empty))
    rows = []
    base_w = statistics.median(r[0] for r in results["blosc lz4 (before)"])
    base_r = statistics.median(r[1] for r in results["blosc lz4 (before)"])
    for name, runs in results.items():
        w = statistics.median(r[0] for r in runs)
        rd = statistics.median(r[1] for r in runs)
        size = runs[0][2]
        mb = data.nbytes / 1e6
        rows.append(
            f"| {name} | {mb / w:,.0f} | {mb / rd:,.0f} | {w / base_w:.2f} | "
            f"{rd / base_r:.2f} | {size / 1e6:.1f} |"
        )
    points = data.size
    body = "\n".join(
        [
            f"{points:,} float64 survey values in {BLOCKS} chunks of {CHUNK:,} plus one "
            f"fill-only chunk; median of {REPEATS} interleaved runs.",
            "",
            "| codecs | write MB/s | read MB/s | write time ratio | read time ratio | "
            "on disk MB |",
            "|---|---|---|---|---|---|",
            *rows,
        ]
    )
    write_section("Store checksums", body)


if __name__ == "__main__":
    main()
