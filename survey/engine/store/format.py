"""The store's format: what every module that writes, reads, verifies or reuses a
store agrees on. The status codes of points and blocks, the sample dimension, the
root attrs every store has, the results version, the codecs of its chunks, the
arrays it holds and the checksum that binds a chunk to its place.

Arrays are written and read elsewhere (write.py, read.py); here at most one
metadata document is parsed.
"""

from __future__ import annotations

import json
import zlib
from pathlib import Path

import numpy as np
from zarr.codecs import BloscCodec, Crc32cCodec

from survey.errors import UnreadableStore

__all__ = [
    "BLOCK_ARRAYS",
    "BLOCK_DONE",
    "BLOCK_FAILED",
    "BLOCK_MEANINGS",
    "BLOCK_PARTIAL",
    "BLOCK_PENDING",
    "CHECKSUM",
    "CODECS",
    "COMPRESSOR",
    "FINISHED",
    "POINT_FAILED",
    "POINT_OK",
    "POINT_PENDING",
    "REQUIRED_ATTRS",
    "RESULTS_VERSION",
    "SAMPLE",
    "array_facts",
    "block_axes",
    "chunk_checksum",
    "chunk_key",
    "parse_json",
    "recorded_names",
    "require_attrs",
    "results_version",
    "stored_names",
]

# Bump whenever the same spec gives different numbers (the spec hash covers only what
# the spec states: a change of the physics under it leaves the hash as it was). A store
# of another results version is not resumed, and --reuse copies nothing from it. Stores
# without the attr are version 1. 2: the mesh stiffness source and TPM model 2 changed.
RESULTS_VERSION = 2

POINT_PENDING, POINT_OK, POINT_FAILED = 0, 1, 2
BLOCK_PENDING, BLOCK_DONE, BLOCK_PARTIAL, BLOCK_FAILED = 0, 1, 2, 3
BLOCK_MEANINGS = "pending done done_with_failed_points failed"
FINISHED = (BLOCK_DONE, BLOCK_PARTIAL)  # not computed again on resume
# The dimension of a sampled design's rows (SALib order), in place of grid axes.
SAMPLE = "sample"

COMPRESSOR = BloscCodec(cname="lz4", clevel=5, shuffle="shuffle")
# Every chunk carries a CRC-32C of its bytes: damage is found on read, never returned
# as numbers. Chunks are written even when they hold only the fill value (zarr skips
# those by default), so a missing chunk of a finished block is always damage.
CHECKSUM = Crc32cCodec()
CODECS = [COMPRESSOR, CHECKSUM]

# Root attrs every gear-survey store has and the commands read.
REQUIRED_ATTRS = ("spec_name", "spec_hash", "spec_text", "method", "n_points", "n_blocks")
# The arrays along `block` (one entry per block) every store holds.
BLOCK_ARRAYS = (
    "block_status",
    "block_failed_points",
    "block_error",
    "block_seconds",
    "block_lease",
    "block_checksum",
)
# Per block, what is bound to the block by a checksum record (see chunk_checksum): all
# it writes but its compute time, its lease generation (both differ from run to run)
# and the records themselves.
_UNRECORDED = ("block_seconds", "block_checksum", "block_lease")


def block_axes(attrs: dict) -> list[str]:
    """The store's block axes (a space-separated string; a list in older stores)."""
    axes = attrs["block_axes"]
    return axes.split() if isinstance(axes, str) else list(axes)


def results_version(attrs: dict) -> int:
    """The results version of a store (1 for stores written before it was recorded)."""
    return int(attrs.get("results_version", 1))


def require_attrs(store, attrs) -> None:
    """UnreadableStore naming the first root attr of REQUIRED_ATTRS that `attrs` lacks."""
    missing = [key for key in REQUIRED_ATTRS if key not in attrs]
    if missing:
        raise UnreadableStore(
            f"STORE {str(store)!r} cannot be read: its root attrs lack {missing[0]!r}: "
            "expected a store written by `survey run`"
        )


def stored_names(method, spec) -> list[str]:
    """Arrays a store of `method` and `spec` holds besides the coordinates."""
    return [o.name for o in method.outputs_for(spec)] + [
        "point_status",
        "block_status",
        "block_failed_points",
        "block_seconds",
        "block_error",
        "block_lease",
        "block_checksum",
    ]


def recorded_names(method, spec, width: int) -> list[str]:
    """The arrays whose chunks of each block are bound to it by a checksum record."""
    names = [n for n in stored_names(method, spec) if n not in _UNRECORDED]
    return sorted(names + (["sweep_state"] if width else []))


def chunk_key(region: tuple, chunks: tuple, ndim: int) -> str:
    """The zarr chunk key ("0/3/0") of the chunk that starts `region` (leading dims)."""
    starts = [s.start or 0 for s in region] + [0] * (ndim - len(region))
    return "/".join(str(i // c) for i, c in zip(starts, chunks, strict=True))


def chunk_checksum(name: str, key: str, spec_hash: str, values) -> int:
    """CRC-32 binding a chunk's values to their array, chunk key and spec: a chunk that
    is moved, copied from another store or replaced no longer matches its record."""
    values = np.asarray(values)
    head = f"{name}\0{key}\0{spec_hash}\0{values.shape}\0"
    if values.dtype.kind in "OUT":  # strings: StringDType, object or fixed width
        head, data = head + "str\0", "\0".join(map(str, values.ravel())).encode()
    else:
        head, data = head + values.dtype.str + "\0", np.ascontiguousarray(values).tobytes()
    return zlib.crc32(data, zlib.crc32(head.encode()))


def array_facts(meta: dict) -> dict:
    """dtype, shape and units of an array from its metadata document (zarr.json)."""
    return {
        "dtype": meta.get("data_type"),
        "shape": meta.get("shape"),
        "units": (meta.get("attributes") or {}).get("units"),
    }


def parse_json(path: Path) -> dict | None:
    """The metadata document at `path`, or None when it is missing or does not parse."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError, UnicodeDecodeError):
        return None
