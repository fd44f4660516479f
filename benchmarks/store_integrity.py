"""What binding chunks to their place costs: a block written with its checksum
records and lease fences (`write_block` now) against the same arrays written with
plain zarr writes (the block's writes without records and fences, as before), and
`survey verify` of a whole store against reading every value of it once
(`xarray.open_zarr(...).load()`), side by side in one run on the same store.

The store is a perturbation survey of system 1 over 8 mesh stiffnesses of 5 blocks
(the engine's own layout). Run: python benchmarks/store_integrity.py
"""

from __future__ import annotations

import io
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr
import zarr
from _results import write_section

from survey.engine.lock import StoreLock
from survey.engine.methods import METHODS
from survey.engine.run import prepare, run_survey
from survey.engine.store.format import BLOCK_DONE
from survey.engine.store.verify import verify
from survey.engine.store.write import write_block
from survey.spec.model import Spec

REPEATS = 5
SPEC = {
    "name": "bench",
    "method": "perturbation",
    "system": "bahk2013-1",
    "grid": {
        "sun_planet_stiffness": {"start": 4e8, "stop": 8e8, "num": 400},
        "sun_tpm_amount": [0.0, 20e-6, 40e-6],
        "mode": [1, 2],
    },
}


def plain_write(store, layout, block, result, status, message, seconds) -> None:
    """The block's writes without checksum records and fences (the write path before)."""
    with zarr.config.set({"array.write_empty_chunks": True}):
        group = zarr.open_group(store, mode="r+")
        region = layout.region(block)
        for name, values in result.outputs.items():
            target = group[name]
            target[region + (slice(None),) * (target.ndim - len(region))] = values
        group["point_status"][region] = result.status
        group["block_failed_points"][block : block + 1] = result.n_failed
        group["block_error"][block : block + 1] = np.array([message], dtype=object)
        group["block_seconds"][block : block + 1] = seconds
        group["block_status"][block : block + 1] = status


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main() -> None:
    spec = Spec.from_dict(SPEC)
    method = METHODS[spec.method]
    with tempfile.TemporaryDirectory() as tmp:
        store = Path(tmp) / "bench.zarr"
        run_survey(spec, store, "synchronous", progress=False, log=io.StringIO())
        layout = prepare(spec, store)[1]
        values = {a: v[s] for (a, v), s in zip(spec.grid.items(), layout.region(0), strict=True)}
        result = method.compute(spec, values)
        fenced, plain, checked, loaded = [], [], [], []
        with StoreLock(store) as lease:
            for _ in range(REPEATS):  # interleaved: both see the same machine state
                fenced.append(
                    timed(
                        lambda: write_block(
                            store, layout, 0, result, BLOCK_DONE, "", 0.0, lease=lease.fence
                        )
                    )
                )
                plain.append(timed(lambda: plain_write(store, layout, 0, result, 1, "", 0.0)))
        for _ in range(REPEATS):
            checked.append(timed(lambda: verify(store)))
            loaded.append(timed(lambda: xr.open_zarr(store).load()))
        shutil.rmtree(store)
    w, p = statistics.median(fenced), statistics.median(plain)
    v, r = statistics.median(checked), statistics.median(loaded)
    body = "\n".join(
        [
            f"A perturbation store of {spec.size:,} points in {layout.n_blocks} blocks "
            f"({len(method.outputs_for(spec))} outputs); median of {REPEATS} interleaved runs.",
            "",
            "| what | now [s] | before / reference [s] | ratio |",
            "|---|---|---|---|",
            f"| write one block: records + fences / plain zarr writes | {w:.3f} | {p:.3f} | "
            f"{w / p:.2f} |",
            f"| verify the store / read every value once (xarray load) | {v:.3f} | {r:.3f} | "
            f"{v / r:.2f} |",
        ]
    )
    write_section("Store integrity: chunk records, fences and verify", body)


if __name__ == "__main__":
    main()
