"""Checks before anything is allocated or written: the survey's size against
stated limits and the free disk, and a store path that can be written."""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from ..errors import SpecError
from .blocks import BlockLayout, plan_blocks
from .systems import system_variables

__all__ = ["MAX_POINTS", "SizeLimits", "check_size", "check_store_path", "estimate_bytes"]

MAX_POINTS = 1_000_000_000  # default limit on the design points of one survey
_NAME_BYTES = 255  # the longest file name common file systems allow
# The longest name the lease adds to the store's (survey/engine/lock.py writes its run
# record as <store>.lock.json.<pid>.tmp first; 4194304 is Linux's largest PID).
_LEASE_SUFFIX = ".lock.json.4194304.tmp"
_CRC_BYTES = 4  # the CRC-32C of every chunk
_STATE_VALUES = 64  # values of a stored sweep state and other small per-block chunks, at most
# Measured on the quickstart store: an array's zarr.json is about 0.9 KB and its entry in
# the consolidated root metadata about 1.2 KB.
_ARRAY_METADATA_BYTES = 1024
_CONSOLIDATED_BYTES = 1536


@dataclass(frozen=True)
class SizeLimits:
    """max_points: refuse surveys with more points; allow_large: skip both guards."""

    max_points: int = MAX_POINTS
    allow_large: bool = False


def estimate_bytes(spec, method, layout: BlockLayout | None = None, block_size=4096) -> int:
    """Disk space the store will take [bytes].

    Every chunk file at its uncompressed size plus its CRC-32C, rounded up to the file
    system's allocation `block_size` [bytes] (a store of many small blocks is mostly
    such files); one folder per array and its chunk folder, and one per chunk row of a
    multi-dimensional array; each array's zarr.json and its copy in the consolidated
    root metadata.
    """
    layout = layout or plan_blocks(spec, method)
    blocks, points = layout.n_blocks, math.prod(layout.chunks)
    extra = {d: len(v) for d, v in method.extra_coords(spec).items()}

    def files(count: int, size: int) -> int:
        return count * block_size * max(1, math.ceil((size + _CRC_BYTES) / block_size))

    need, arrays = 0, 0
    for out in method.outputs_for(spec):
        width = math.prod(extra[d] for d in out.extra_dims)
        need += files(blocks, points * width * (16 if out.dtype == "str" else 8))
        if len(spec.grid) + len(out.extra_dims) > 1:
            need += blocks * block_size  # the chunk rows' folders
        arrays += 1
    # point_status (1 byte a point); block_status, block_failed_points, block_seconds,
    # block_error and sweep_state: one small chunk per block each
    need += files(blocks, points) + 5 * files(blocks, 16 * _STATE_VALUES)
    arrays += 6
    # coordinates and the resolved systems' quantities: one chunk each
    small = len(spec.grid) + len(extra) + len(spec.sample) + len(system_variables(spec))
    need += files(small, 8 * max(len(spec.system_names), _STATE_VALUES))
    arrays += small
    need += arrays * (2 * block_size + files(1, _ARRAY_METADATA_BYTES))  # folders, zarr.json
    need += files(1, arrays * _CONSOLIDATED_BYTES + 4 * len(spec.text))  # root zarr.json
    return need


def check_size(spec, method, store: Path, limits: SizeLimits) -> None:
    """SpecError with the estimate when the survey exceeds the point limit or the
    free disk under the store."""
    if limits.allow_large:
        return
    if spec.size > limits.max_points:
        raise SpecError(
            f"the survey has {spec.size:,} points ({' x '.join(map(str, spec.shape))}), more "
            f"than the limit of {limits.max_points:,}: expected a smaller grid, or "
            "--max-points N / --allow-large to run it anyway"
        )
    ancestor = _existing_ancestor(store)
    need = estimate_bytes(spec, method, block_size=_allocation_unit(ancestor))
    free = shutil.disk_usage(ancestor).free
    if need > free:
        raise SpecError(
            f"the store would need about {_size(need)} (uncompressed, with its files' "
            f"metadata), more than the {_size(free)} free under {str(store)!r}: expected a "
            "smaller grid, another --store, or --allow-large"
        )


def _allocation_unit(folder: Path) -> int:
    """The file system's allocation unit under `folder` [bytes] (4096 where unknown)."""
    try:
        return os.statvfs(folder).f_frsize or 4096
    except (AttributeError, OSError):  # no statvfs (Windows)
        return 4096


def _size(n: int) -> str:
    return f"{n / 1e9:,.1f} GB" if n >= 1e8 else f"{n / 1e6:,.2f} MB"


def _existing_ancestor(path: Path) -> Path:
    path = path.absolute()
    while not path.exists():
        path = path.parent
    return path


def check_store_path(store: Path) -> None:
    """SpecError if the store could not be created or written at `store`, or if its
    lease could not be kept beside it."""
    if store.name in ("", ".", ".."):
        raise SpecError(
            f"--store {str(store)!r} is invalid: expected a path that names the store's "
            "folder, e.g. store/survey.zarr"
        )
    parts = store.absolute().parts
    for part in parts:
        limit = _NAME_BYTES - (len(_LEASE_SUFFIX) if part == parts[-1] else 0)
        if len(part.encode()) > limit:
            raise SpecError(
                f"--store {str(store)!r} has a name of {len(part.encode())} bytes: expected at "
                f"most {limit}"
                + (
                    f" for the store (its lease beside it adds {_LEASE_SUFFIX!r})"
                    if part == parts[-1]
                    else " per path component"
                )
            )
    for suffix in (".lock", ".lock.json"):
        lease = store.with_name(store.name + suffix)
        if lease.is_dir():
            raise SpecError(
                f"--store {str(store)!r}: its lease path {str(lease)!r} is a folder: expected "
                "no such folder there (the run keeps its lease file at that path)"
            )
    ancestor = _existing_ancestor(store)
    if not ancestor.is_dir():
        raise SpecError(
            f"--store {str(store)!r} lies under {str(ancestor)!r}, which is a file: expected "
            "a path inside a folder"
        )
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise SpecError(
            f"--store {str(store)!r}: the folder {str(ancestor)!r} is not writable: expected "
            "a folder you can write to"
        )
