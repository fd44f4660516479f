"""`survey verify`: find what is damaged in a store, and repair what can be.

Checked (docs/store.md, What verify checks): every metadata file parses; every
array the store was made with exists with its dtype, shape and units (the
`array_manifest` written with the template); every chunk of the coordinates and
system quantities exists as a file and decodes with its CRC-32C; and for every
finished block, every chunk it wrote exists as a file, decodes, and matches the
block's checksum record, which binds the chunk's values to its array, its chunk
key and the spec hash (a chunk moved, copied from another store, replaced, or
missing and so read as NaN, no longer matches), and the block was written under
one of the store's own leases. Pending blocks are pending, not damage.

Repair restores damaged or missing array metadata from the copy consolidated in
the root metadata and marks damaged blocks pending, so that the next `survey run`
recomputes exactly those; what no block writes (coordinates, system quantities,
the root metadata) it cannot recompute.
"""

from __future__ import annotations

import itertools
import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zarr

from survey.errors import DamagedStore

from ..blocks import BlockLayout
from .format import (
    BLOCK_ARRAYS,
    BLOCK_PENDING,
    FINISHED,
    array_facts,
    block_axes,
    chunk_checksum,
    chunk_key,
    parse_json,
    require_attrs,
    results_version,
)

__all__ = ["Damage", "damaged_metadata", "refuse_damaged", "repair", "verify"]


@dataclass
class Damage:
    """What verify found: damaged metadata files, damaged blocks (block -> reasons),
    damaged arrays outside blocks (coordinates, system quantities) and arrays every
    block writes (`block_arrays`: repaired by recomputing every block), with the
    finished blocks checked, the pending blocks, the store's results version and
    whether its template was finished."""

    metadata: list = field(default_factory=list)
    blocks: dict = field(default_factory=dict)
    arrays: list = field(default_factory=list)
    block_arrays: list = field(default_factory=list)
    checked_blocks: int = 0
    pending_blocks: int = 0
    results_version: int | None = None
    template_complete: bool = True

    @property
    def ok(self) -> bool:
        return not (self.metadata or self.blocks or self.arrays or self.block_arrays)


def damaged_metadata(path) -> list[str]:
    """Names of the metadata documents that do not parse ("" is the root group)."""
    path = Path(path)
    bad = [] if parse_json(path / "zarr.json") is not None else [""]
    for folder in sorted(p for p in path.iterdir() if p.is_dir()):
        if parse_json(folder / "zarr.json") is None:
            bad.append(folder.name)
    return bad


def _chunk_files(folder: Path, meta: dict, region: tuple) -> list[Path]:
    """Files of the chunks of array `folder` that hold `region` (leading dims)."""
    shape = meta["shape"]
    if not shape:
        return [folder / "c"]
    chunks = meta["chunk_grid"]["configuration"]["chunk_shape"]
    ranges = []
    for i, (n, c) in enumerate(zip(shape, chunks, strict=True)):
        s = region[i] if i < len(region) else slice(0, n)
        ranges.append(range(s.start // c, (max(s.stop, s.start + 1) - 1) // c + 1))
    return [folder.joinpath("c", *map(str, key)) for key in itertools.product(*ranges)]


def _read(array, region) -> tuple[np.ndarray | None, str | None]:
    """(values of `region`, None) or (None, why they cannot be read)."""
    try:
        if not region:
            return array[...], None
        return array[region + (slice(None),) * (array.ndim - len(region))], None
    except Exception as err:  # noqa: BLE001 - any decoding failure is damage to report
        return None, f"{type(err).__name__}: {str(err)[:120]}"


_WHOLE_BYTES = 256 * 2**20  # arrays up to this size are read at once, not block by block


class _Arrays(dict):
    """The arrays of a zarr group by name, each opened when first asked for (opening
    one reads its metadata)."""

    def __init__(self, group):
        super().__init__()
        self.group = group

    def __missing__(self, name: str):
        self[name] = self.group[name]
        return self[name]


class _Reader:
    """Chunks of a store's arrays, checked as files first, then read: each array at
    once when it is small enough and decodes whole (zarr reads its chunks
    concurrently), else region by region, which also tells which chunk is damaged."""

    def __init__(self, path: Path, group, metas: dict):
        self.path, self.metas = path, metas
        self.arrays = _Arrays(group)
        self._whole: dict = {}

    def present(self, name: str, region: tuple) -> str | None:
        """What is wrong with the files of the chunks of `region` of array `name`."""
        files = _chunk_files(self.path / name, self.metas[name], region)
        if not all(f.exists() for f in files):
            return "missing chunk"
        if not all(f.is_file() for f in files):
            return "a chunk is not a file"
        return None

    def read(self, name: str, region: tuple) -> tuple[np.ndarray | None, str | None]:
        """(values of `region` of array `name`, None) or (None, what is wrong)."""
        problem = self.present(name, region)
        if problem:
            return None, problem
        array = self.arrays[name]
        region = region + (slice(None),) * (array.ndim - len(region))
        if name not in self._whole:
            small = array.nbytes <= _WHOLE_BYTES and array.dtype.kind not in "OT"
            self._whole[name] = _read(array, ())[0] if small else None
        whole = self._whole[name]
        if whole is not None:
            return whole[region], None
        return _read(array, region)


def _manifest_problems(attrs: dict, metas: dict) -> list[tuple[str, bool, str]]:
    """(array, written by every block, problem) for every array of the store's manifest
    that is missing or differs in dtype, shape or units."""
    problems = []
    for name, expected in json.loads(attrs.get("array_manifest") or "{}").items():
        if name not in metas:
            problems.append((name, expected["per_block"], "missing array"))
            continue
        for what, actual in array_facts(metas[name]).items():
            if actual != expected[what]:
                problem = f"{what} {actual!r}, expected {expected[what]!r}"
                problems.append((name, expected["per_block"], problem))
    return problems


def verify(path, chunks: bool = True) -> Damage:
    """Check the store at `path` (metadata, arrays, then every finished block).

    chunks: False leaves the values of the chunks of the grid arrays (outputs, point
    status), the coordinates and the system quantities unread: their files are
    checked to be there, their CRC-32C as they are read, and `read.open_store`
    checks each chunk of a grid array against its block's record as it is loaded.
    """
    path = Path(path)
    damage = Damage(metadata=damaged_metadata(path))
    if damage.metadata:
        return damage  # chunks cannot be read without their metadata: repair that first
    group = zarr.open_group(path, mode="r", use_consolidated=False)
    attrs = dict(group.attrs)
    # The template writes the root attrs with its first byte: a store without them is
    # damaged beyond what verify can judge (nothing says which spec it holds).
    require_attrs(path, attrs)
    damage.results_version = results_version(attrs)
    if not attrs.get("template_complete"):
        damage.template_complete = False  # a plain rerun writes it again
        return damage
    metas = {}
    for folder in path.iterdir():
        meta = parse_json(folder / "zarr.json") if folder.is_dir() else None
        if meta is not None and meta.get("node_type") == "array":
            metas[folder.name] = meta
    for name, per_block, problem in _manifest_problems(attrs, metas):
        (damage.block_arrays if per_block else damage.arrays).append(f"{name}: {problem}")
        metas.pop(name, None)  # not read below: its chunks cannot be judged
    if "block_status" not in metas or "block_checksum" in {
        a.split(":")[0] for a in damage.block_arrays
    }:
        return damage  # no block can be judged without them
    reader = _Reader(path, group, metas)
    layout = _layout(group)
    axes = list(layout.axes)
    grid = [
        n for n, m in metas.items() if axes and m.get("dimension_names", [])[: len(axes)] == axes
    ]
    for name in sorted(set(metas) - set(grid) - set(BLOCK_ARRAYS) - {"sweep_state"}):
        shape = metas[name]["shape"]  # coordinates and system quantities, of the template
        region = (slice(0, shape[0]),) if shape else ()
        # unread, their CRC-32C checks them as they are read (no record binds them)
        problem = reader.read(name, region)[1] if chunks else reader.present(name, region)
        if problem:
            damage.arrays.append(f"{name}: {problem}")
    _check_blocks(reader, attrs, layout, (grid, chunks), damage)
    return damage


def _check_blocks(reader, attrs, layout, grid, damage) -> None:
    """Judge every block: pending ones are counted, finished ones checked (their
    entries, their chunks of the grid arrays, their checksum record and lease).
    grid: (the grid arrays, whether their chunks are read or only found)."""
    recorded = (
        reader.arrays["block_checksum"].attrs["arrays"].split()
        if "block_checksum" in reader.metas
        else []
    )
    binding = (
        recorded,
        attrs["spec_hash"],
        {int(g) for g in str(attrs.get("lease_generations", "")).split()},
    )
    per_block = [n for n in (*BLOCK_ARRAYS, "sweep_state") if n in reader.metas]
    for block in range(layout.n_blocks):
        values, reasons = _block_entries(reader, block, per_block)
        status = values["block_status"]
        if status is None:  # its commit mark does not decode: judged damaged
            damage.blocks[block] = reasons
            continue
        if status[0] not in FINISHED:
            damage.pending_blocks += 1  # not written yet: a plain rerun computes it
            continue
        damage.checked_blocks += 1
        reasons += _grid_problems(reader, layout.region(block), values, *grid)
        if not reasons:
            reasons = _binding_problems(reader.arrays, block, layout, values, binding)
        if reasons:
            damage.blocks[block] = reasons


def _grid_problems(reader, region, values: dict, grid, chunks: bool) -> list[str]:
    """What is wrong with a finished block's chunks of the grid arrays: with `chunks`,
    their values are read into `values` (then compared with the block's record), else
    only their files are found."""
    problems = []
    for name in grid:
        if chunks:
            values[name], problem = reader.read(name, region)
        else:
            problem = reader.present(name, region)
        if problem:
            problems.append(f"{name}: {problem}")
    return problems


def _block_entries(reader, block: int, names) -> tuple[dict, list]:
    """(values, problems) of block `block`'s entries of the arrays along `block`."""
    entry = (slice(block, block + 1),)
    values, reasons = {}, []
    for name in names:
        values[name], problem = reader.read(name, entry)
        if name == "block_status" and problem == "missing chunk":
            # never committed (or its commit mark lost): pending, a rerun computes it
            values[name], problem = np.zeros(1, np.int8), None
        if problem:
            reasons.append(f"{name}: {problem}")
    return values, reasons


def _binding_problems(arrays, block, layout, values, binding) -> list[str]:
    """How a finished block's readable chunks differ from its checksum record, or
    else how its lease differs from the store's; binding: (recorded arrays, spec
    hash, lease generations)."""
    recorded, spec_hash, generations = binding
    if recorded:
        problems = _record_problems(arrays, block, layout, recorded, values, spec_hash)
        if problems:
            return problems
    if generations and "block_lease" in values:
        written = int(values["block_lease"][0])
        if written not in generations:
            return [
                f"written under lease generation {written}, not one of this store's "
                "(a task of another run wrote it after the store was taken over)"
            ]
    return []


def _record_problems(arrays, block, layout, recorded, values, spec_hash) -> list[str]:
    """How the block's chunks differ from its checksum record."""
    record = values["block_checksum"][0]
    if not record.any():
        return ["block_checksum: no checksum record for a finished block"]
    problems = []
    region = layout.region(block)
    for name, expected in zip(recorded, record, strict=True):
        if name not in values:
            continue  # a lost array, reported as such
        array = arrays[name]
        where = (slice(block, block + 1),) if "block" in _dims(array) else region
        where = where + (slice(None),) * (array.ndim - len(where))
        key = chunk_key(where, array.chunks, array.ndim)
        found = values[name]
        if chunk_checksum(name, key, spec_hash, found) != int(expected):
            nan = int(np.isnan(found).sum()) if found.dtype.kind == "f" else 0
            problems.append(
                f"{name}: chunk {key} does not match its checksum record (moved, copied from "
                "another store, replaced or altered"
                + (f"; {nan:,} NaN values at done points" if nan else "")
                + ")"
            )
    return problems


def _dims(array) -> list:
    return list(array.metadata.dimension_names or ())


def refuse_damaged(path, chunks: bool = True) -> None:
    """Raise DamagedStore, naming the first problems, when verify finds `path` damaged
    (chunks: as for `verify`)."""
    try:
        damage = verify(path, chunks)
    except (KeyError, TypeError, ValueError, OSError, zarr.errors.BaseZarrError) as err:
        raise DamagedStore(
            f"STORE {str(path)!r} cannot be checked ({type(err).__name__}: {err}): expected "
            "a store written by `survey run`"
        ) from None
    if damage.ok:
        return
    found = [f"metadata of {n or 'the root group'}" for n in damage.metadata]
    found += damage.arrays + damage.block_arrays
    found += [f"block {b}: {'; '.join(r)}" for b, r in sorted(damage.blocks.items())]
    more = f" and {len(found) - 3:,} more" if len(found) > 3 else ""
    raise DamagedStore(
        f"STORE {str(path)!r} is damaged ({'; '.join(found[:3])}{more}): expected an intact "
        f"store; `survey verify {path} --repair`, then `survey run` with the same spec, "
        "recomputes the damaged blocks"
    )


def repair(path, damage: Damage) -> Damage:
    """Restore damaged or missing array metadata from the consolidated copy, then mark
    damaged blocks pending (every block when an array every block writes was lost),
    removing what stands where their chunks belong. Returns what is left (verify again)."""
    path = Path(path)
    lost = [a.split(":")[0] for a in damage.block_arrays]
    if damage.metadata or lost:
        root = parse_json(path / "zarr.json")
        if root is None:
            return damage  # the root holds the spec: only --overwrite can rebuild it
        consolidated = (root.get("consolidated_metadata") or {}).get("metadata", {})
        for name in [*damage.metadata, *lost]:
            if name and name in consolidated:
                (path / name).mkdir(exist_ok=True)
                (path / name / "zarr.json").write_text(json.dumps(consolidated[name], indent=2))
        left = verify(path)
        if lost and not (left.metadata or left.block_arrays):
            left.blocks = {b: ["an array was lost"] for b in range(_n_blocks(path))}
        damage = left
    if damage.blocks:
        group = zarr.open_group(path, mode="r+", use_consolidated=False)
        metas = {n: parse_json(path / n / "zarr.json") for n in group.array_keys()}
        layout = _layout(group)
        with zarr.config.set({"array.write_empty_chunks": True}):
            for block in damage.blocks:
                _clear_folders(path, metas, layout, block)
                group["block_status"][block : block + 1] = np.int8(BLOCK_PENDING)
    return verify(path)


def _n_blocks(path: Path) -> int:
    return int(zarr.open_group(path, mode="r", use_consolidated=False).attrs["n_blocks"])


def _layout(group) -> BlockLayout:
    axes = block_axes(group.attrs)
    shape = tuple(group[a].shape[0] for a in axes)
    return BlockLayout(tuple(axes), shape, tuple(group.attrs["block_chunks"]))


def _clear_folders(path: Path, metas: dict, layout: BlockLayout, block: int) -> None:
    """Remove folders standing where block `block`'s chunks belong: the rerun writes
    its chunks there."""
    for name, meta in metas.items():
        dims = meta.get("dimension_names") or []
        if dims[:1] == ["block"]:
            region = (slice(block, block + 1),)
        elif layout.axes and tuple(dims[: len(layout.axes)]) == layout.axes:
            region = layout.region(block)
        else:
            continue
        for chunk in _chunk_files(path / name, meta, region):
            if chunk.is_dir():
                shutil.rmtree(chunk)
