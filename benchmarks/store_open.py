"""What opening a store costs: `open_store` as the Python API opens one (the metadata,
the array manifest, the block records and leases and the chunk files checked at
once; each chunk's values against its block's checksum record as it loads) against
opening it after a whole `survey verify` (as the commands do, and as `open_store` did
before), and against `xarray.open_zarr` alone; alone and with every value loaded,
side by side in one run on the same store.

The store is the perturbation survey of benchmarks/store_integrity.py (system 1 over
400 mesh stiffnesses, 3 sun reliefs and 2 modes; the engine's own layout).
Run: python benchmarks/store_open.py
"""

from __future__ import annotations

import io
import statistics
import tempfile
import time
from pathlib import Path

import xarray as xr
from _results import markdown_table, write_section
from store_integrity import SPEC

from survey.engine.run import run_survey
from survey.engine.store.read import open_store
from survey.spec.model import Spec

REPEATS = 7
WAYS = {
    "open_store": lambda s: open_store(s),
    "open_store after a whole verify": lambda s: open_store(s, whole=True),
    "xarray.open_zarr": lambda s: xr.open_zarr(s),
    "open_store, every value loaded": lambda s: open_store(s).load(),
    "open_store after a whole verify, every value loaded": lambda s: open_store(
        s, whole=True
    ).load(),
    "xarray.open_zarr, every value loaded": lambda s: xr.open_zarr(s).load(),
}


def timed(fn, store) -> float:
    start = time.perf_counter()
    fn(store)
    return time.perf_counter() - start


def main() -> None:
    spec = Spec.from_dict(SPEC)
    with tempfile.TemporaryDirectory() as tmp:
        store = Path(tmp) / "bench.zarr"
        run_survey(spec, store, "synchronous", progress=False, log=io.StringIO())
        times = {way: [] for way in WAYS}
        for _ in range(REPEATS):  # interleaved: every way sees the same machine state
            for way, fn in WAYS.items():
                times[way].append(timed(fn, store))
    median = {way: statistics.median(t) for way, t in times.items()}
    rows = []
    for way in WAYS:
        if "whole verify" in way or "open_zarr" in way:
            continue
        loaded = ", every value loaded" if "loaded" in way else ""
        before = median[f"open_store after a whole verify{loaded}"]
        plain = median[f"xarray.open_zarr{loaded}"]
        rows.append(
            [
                way,
                f"{median[way]:.3f}",
                f"{before:.3f}",
                f"{median[way] / before:.2f}",
                f"{plain:.3f}",
                f"{median[way] / plain:.2f}",
            ]
        )
    header = ["what", "now [s]", "after a whole verify (before) [s]", "ratio",
              "xarray.open_zarr [s]", "ratio"]  # fmt: skip
    body = (
        f"A perturbation store of {spec.size:,} points; median of {REPEATS} interleaved "
        "runs.\n\n" + markdown_table(header, rows)
    )
    write_section("Opening a store: checks at once and as the values load", body)


if __name__ == "__main__":
    main()
