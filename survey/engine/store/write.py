"""The survey store: a zarr 3 group that `xarray.open_zarr` reads.

A template is written first (template.py: coordinates, attrs, empty variables chunked
exactly like the blocks); each task then writes its own chunk-aligned region
and, last, its entry of `block_status`, so a block is done only once all of
its data is on disk. Writes are idempotent: a task that runs twice writes the
same bytes twice.
"""

from __future__ import annotations

import asyncio
import contextlib
import datetime as _dt
import importlib.metadata
import json
import platform
import re
import shutil
import subprocess
import tomllib
import warnings
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import zarr
from zarr.api.asynchronous import open_group
from zarr.core.group import ConsolidatedMetadata
from zarr.core.metadata.v3 import ArrayV3Metadata
from zarr.core.sync import sync

from survey.errors import StoreMismatch

if TYPE_CHECKING:  # write_dataset's argument; the template and the blocks need no xarray
    import xarray as xr

from ... import __version__
from ..blocks import BlockLayout
from ..lock import check_lease
from ..methods import BlockResult
from .format import (
    RESULTS_VERSION,
    chunk_checksum,
    chunk_key,
    parse_json,
    results_version,
)
from .read import is_store_folder
from .template import state_width, template_arrays, write_template
from .verify import damaged_metadata

__all__ = [
    "check_replaceable",
    "consolidate",
    "create_groups",
    "create_store",
    "finish_store",
    "open_store_for",
    "record_lease",
    "set_attrs",
    "state_width",
    "version_refusal",
    "write_block",
    "write_dataset",
]

# always listed; the package's declared runtime dependencies are added to them
_DEPENDENCIES = ("numpy", "scipy", "dask", "distributed", "xarray", "zarr")


@contextlib.contextmanager
def _quiet():
    """Consolidated metadata is not yet in the zarr 3 spec; zarr warns on every write."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*[Cc]onsolidated metadata.*")
        yield


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).parent,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""


def _source_modified() -> str:
    """ "true" if the package's git work tree has uncommitted changes, "false" if not,
    "unknown" outside a git work tree (an installed release)."""
    try:
        out = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", "."],
            capture_output=True,
            text=True,
            cwd=Path(__file__).parents[1],
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    if out.returncode != 0:
        return "unknown"
    return "true" if out.stdout.strip() else "false"


def _dependencies() -> list[str]:
    """The runtime dependencies (no extras) of the running code: those of the source
    tree's pyproject.toml when run from one (installed metadata may be older), else
    those the installed package declares."""
    pyproject = Path(__file__).parents[2] / "pyproject.toml"
    try:
        declared = tomllib.loads(pyproject.read_text())["project"]["dependencies"]
    except (OSError, KeyError, tomllib.TOMLDecodeError):
        try:
            declared = importlib.metadata.requires("gear-survey") or []
        except importlib.metadata.PackageNotFoundError:
            declared = []
    names = [re.split(r"[\s<>=!~;\[]", r, maxsplit=1)[0] for r in declared if "extra ==" not in r]
    return sorted(set(names) | set(_DEPENDENCIES), key=str.lower)


def _versions() -> dict:
    return {"python": platform.python_version()} | {n: _version(n) for n in _dependencies()}


def _version(name: str) -> str:
    """The installed version of the distribution `name` ("" if it is not installed),
    read from the header of its metadata file: `importlib.metadata.version` parses the
    whole file (long description and all) with the email package, 15x slower in a
    fresh process."""
    try:
        found = importlib.metadata.distribution(name)
    except importlib.metadata.PackageNotFoundError:
        return ""
    for line in (found.read_text("METADATA") or found.read_text("PKG-INFO") or "").splitlines():
        if not line:
            break  # the header ends at the first empty line
        field, _, value = line.partition(":")
        if field.strip().lower() == "version":
            return value.strip()
    return found.version


def _root_attrs(spec, layout: BlockLayout) -> dict:
    """What the store holds and who wrote it: the spec, the release, the layout."""
    return {
        "title": f"gear-survey {spec.name}",
        "Conventions": "CF-1.10",  # units and long_name per variable, flag_values/meanings
        "spec_name": spec.name,
        "spec_text": spec.text,
        "spec_hash": spec.hash,
        "method": spec.method,
        "system": spec.system,
        "system_origins": json.dumps({n: d.origin for n, d in spec.systems.items()}),
        "stiffness_model": spec.stiffness_model,
        "package_version": __version__,
        "git_commit": _git_commit(),
        "source_tree_modified": _source_modified(),
        "dependency_versions": json.dumps(_versions()),
        "created": _now(),
        "block_axes": " ".join(spec.grid),  # a string: netCDF holds no lists of strings
        "block_chunks": list(layout.chunks),
        "n_points": spec.size,
        "sampling": json.dumps(spec.sampling),
        "n_blocks": layout.n_blocks,
        "runs": "[]",
        "results_version": RESULTS_VERSION,
        "lease_generations": "",  # of every run that wrote blocks (record_lease)
        "template_complete": 0,  # 0 / 1: netCDF has no boolean attributes
    }


def record_lease(path, generation: int) -> None:
    """Add the lease `generation` to the store's own (before the run writes a block)."""
    with _quiet():
        group = zarr.open_group(path, mode="r+", use_consolidated=False)
        known = str(group.attrs.get("lease_generations", "")).split()
        group.attrs["lease_generations"] = " ".join([*known, str(generation)])


def create_store(path, spec, method, layout: BlockLayout) -> None:
    """Write the empty store (template) at `path`, replacing anything there."""
    path = Path(path)
    # anything that can fail, before deleting
    arrays, coordinates = template_arrays(spec, method, layout)
    attrs = _root_attrs(spec, layout)
    if coordinates:  # non-dimension coordinates along no data variable (xarray's rule)
        attrs["coordinates"] = coordinates
    if path.exists():
        shutil.rmtree(path)
    write_template(path, arrays, attrs)


def open_store_for(path, spec, overwrite: bool) -> bool:
    """Check an existing store against `spec`.

    Returns True if the store can be resumed, False if it must be created
    (absent, an unfinished template, or --overwrite). Raises StoreMismatch if
    it was made from another spec and overwrite is False; nothing is touched.
    """
    path = Path(path)
    resume = _resumable(path, spec, overwrite)
    if not resume and (path.exists() or path.is_symlink()):
        check_replaceable(path)
    return resume


def _resumable(path: Path, spec, overwrite: bool) -> bool:
    if not path.exists():
        return False
    try:
        attrs = zarr.open_group(path, mode="r").attrs
    except (FileNotFoundError, ValueError, zarr.errors.GroupNotFoundError):
        attrs = None
    if attrs is None or "spec_hash" not in attrs:
        return _not_a_store(path)
    if attrs["spec_hash"] != spec.hash:
        if overwrite:
            return False
        raise StoreMismatch(
            f"--store {str(path)!r} holds survey {attrs.get('spec_name')!r} made from another "
            f"spec (hash {attrs['spec_hash'][:12]}, this spec {spec.hash[:12]}): expected the "
            "same spec to resume, --overwrite to recompute it, or a new --store with "
            f"`--reuse {path}` to copy every point of it whose inputs match"
        )
    if overwrite or not attrs.get("template_complete"):
        return False
    _check_resumable(path, attrs)
    return True


def _not_a_store(path: Path) -> bool:
    """False (write the store) for an empty folder; StoreMismatch for anything else
    without a spec in its root attrs, which is never deleted."""
    if path.is_dir() and not any(path.iterdir()):
        return False  # an empty folder: nothing to lose
    if is_store_folder(path):  # a store whose root metadata is damaged
        # Nothing then says that gear-survey wrote it (a folder can look like a
        # store), so it is never deleted here.
        raise StoreMismatch(
            f"--store {str(path)!r} looks like a gear-survey store, but its root "
            "metadata (zarr.json) is damaged, so neither its spec nor its writer is "
            "known (it is not deleted, even with --overwrite): expected a new path, or "
            "the folder removed by hand if it is a store you no longer need"
        )
    # Never delete what this tool did not write, --overwrite or not.
    raise StoreMismatch(
        f"--store {str(path)!r} exists and is not a gear-survey store (it is not deleted, "
        "even with --overwrite): expected a new path or an existing store"
    )


def _check_resumable(path: Path, attrs) -> None:
    """StoreMismatch when a finished template of this spec cannot be resumed: another
    results version, or damaged metadata."""
    if results_version(attrs) != RESULTS_VERSION:
        raise StoreMismatch(version_refusal(f"--store {str(path)!r}", attrs))
    damaged = damaged_metadata(path)
    if damaged:
        raise StoreMismatch(
            f"--store {str(path)!r} has damaged metadata ({', '.join(damaged)}): expected "
            f"`survey verify {str(path)} --repair` first (or --overwrite to compute it again)"
        )


def check_replaceable(path: Path) -> None:
    """StoreMismatch unless the folder `path` may be deleted to write a store there:
    empty, or a store whose root attrs say gear-survey wrote it and that holds nothing
    but its own metadata and array folders. A symbolic link is never followed to delete
    what it points to."""
    if path.is_symlink():
        raise StoreMismatch(
            f"--store {str(path)!r} is a symbolic link (to {str(path.readlink())!r}): it is "
            "not followed to delete what it points to; expected the store's own path"
        )
    entries = list(path.iterdir())
    if not entries:
        return
    attrs = (parse_json(path / "zarr.json") or {}).get("attributes")
    ours = (
        isinstance(attrs, dict)
        and str(attrs.get("title", "")).startswith("gear-survey ")
        and "spec_hash" in attrs
    )
    foreign = sorted(
        e.name
        for e in entries
        if not (e.name == "zarr.json" or (e.is_dir() and (e / "zarr.json").is_file()))
    )
    if not ours or foreign:
        reason = (
            f"it holds {foreign[0]!r}, which gear-survey does not write"
            if ours
            else "its root attrs do not say gear-survey wrote it"
        )
        raise StoreMismatch(
            f"--store {str(path)!r} is not deleted, even with --overwrite: {reason}; "
            "expected a new path, or a store that only gear-survey wrote"
        )


def version_refusal(where: str, attrs: dict) -> str:
    """Why a store of another results version is not resumed, and what to do."""
    return (
        f"{where} holds results version {results_version(attrs)} (gear-survey "
        f"{attrs.get('package_version')}); this release computes version {RESULTS_VERSION}, "
        "which gives other numbers for the same spec, so its blocks cannot be resumed: "
        "expected --overwrite to compute it again (--reuse cannot copy from it either)"
    )


def write_block(
    path,
    layout: BlockLayout,
    block: int,
    result: BlockResult,
    status: int,
    message: str,
    seconds: float,
    lease: tuple | None = None,
) -> None:
    """Write block `block`'s region, its checksum records, then its status entry (the
    commit mark).

    lease: (lease file, token, generation) of the run: every write is fenced by
    `check_lease` (LeaseLost once another run took the store over) and the block
    records the generation in `block_lease`.
    """
    lease_file, token, generation = lease or (None, None, 0)
    if lease_file is not None:
        check_lease(lease_file, token)
    # each step in one pass of zarr's event loop, its writes at once
    commit = sync(
        _write_records(str(path), layout, block, result, (status, message, seconds, generation))
    )
    if lease_file is not None:
        check_lease(lease_file, token)  # last fence before the commit
    sync(commit.setitem(slice(block, block + 1), status))


async def _write_records(path, layout, block, result, entries):
    """Every write of block `block` but its status entry: its region and its entries
    (`entries`: status, message, seconds, lease generation), then its checksum record
    and compute time. Returns `block_status`, to commit the block with."""
    status, message, seconds, generation = entries
    group = await open_group(store=path, mode="r+")
    spec_hash = group.attrs["spec_hash"]
    region = layout.region(block)
    entry = (slice(block, block + 1),)
    writes = [(name, region, values) for name, values in result.outputs.items()]
    writes.append(("point_status", region, result.status))
    has_state, has_record = await asyncio.gather(
        group.contains("sweep_state"), group.contains("block_checksum")
    )
    writes += [
        ("block_failed_points", entry, np.array([result.n_failed])),
        ("block_error", entry, np.array([message[:2000]], dtype=object)),
        ("block_lease", entry, np.array([generation])),
    ]
    names = [name for name, _, _ in writes] + ["block_status", "block_seconds"]
    names += (["sweep_state"] if has_state else []) + (["block_checksum"] if has_record else [])
    # every chunk is written, also one of the fill value only (see CHECKSUM); set per
    # array, not by `zarr.config.set`, whose global setting blocks written at once in
    # threads of one process would undo for each other
    opened = await asyncio.gather(*(group.getitem(name) for name in names))
    config = {"write_empty_chunks": True}
    arrays = {n: a.with_config(config) for n, a in zip(names, opened, strict=True)}
    if has_state:  # NaN without an end state (a failed segment)
        row = np.full(arrays["sweep_state"].shape[1], np.nan)
        if result.state is not None:
            row[: result.state.size] = result.state
        writes.append(("sweep_state", entry, row[None, :]))
    stored, checksums = [], {}
    for name, where, values in [*writes, ("block_status", entry, np.array([status]))]:
        target = arrays[name]
        where = where + (slice(None),) * (target.ndim - len(where))
        shape = tuple(len(range(*s.indices(n))) for s, n in zip(where, target.shape, strict=True))
        values = np.broadcast_to(np.asarray(values, dtype=_stored_dtype(target)), shape)
        key = chunk_key(where, target.chunks, target.ndim)
        checksums[name] = chunk_checksum(name, key, spec_hash, values)
        stored.append((target, where, values))
    # the commit mark (block_status, last in `stored`) goes last
    await asyncio.gather(*(target.setitem(where, values) for target, where, values in stored[:-1]))
    last = [arrays["block_seconds"].setitem(slice(block, block + 1), seconds)]
    if has_record:
        record = arrays["block_checksum"]
        sums = [checksums.get(n, 0) for n in record.attrs["arrays"].split()]
        last.append(record.setitem(block, np.array(sums, dtype=np.uint32)))
    await asyncio.gather(*last)
    return arrays["block_status"]


def _stored_dtype(array):
    """The dtype values of `array` read back as (strings as Python objects)."""
    return object if array.dtype.kind in "OUT" else array.dtype


def finish_store(path, run_record: dict) -> None:
    """Append a run record to attrs and refresh the consolidated metadata, the root
    written once. The arrays' metadata documents are read from their files and parsed
    as zarr parses them (its `consolidate_metadata` makes an array object of each
    through the store: twice as slow); a store with a group below its root is left to
    zarr."""
    path = Path(path)
    arrays = _array_metadata(path)
    if arrays is None:
        with _quiet():
            group = zarr.open_group(path, mode="r+")
            group.attrs.update(_with_run(group.attrs, run_record))
            zarr.consolidate_metadata(path)
        return
    sync(_finish(str(path), run_record, arrays))


def _with_run(attrs, run_record: dict) -> dict:
    """The root attrs `runs` and `finished` once `run_record` is appended."""
    runs = json.loads(attrs.get("runs", "[]"))
    runs.append(run_record)
    return {"runs": json.dumps(runs), "finished": run_record.get("finished", "")}


def _array_metadata(path: Path) -> dict | None:
    """name -> metadata of every array below the root (None if a group is among them)."""
    found = {}
    for entry in path.iterdir():
        document = entry / "zarr.json"
        if entry.is_dir() and document.is_file():
            found[entry.name] = json.loads(document.read_bytes())
    if any(d.get("node_type") != "array" for d in found.values()):
        return None
    return {name: ArrayV3Metadata.from_dict(d) for name, d in found.items()}


async def _finish(path: str, run_record: dict, arrays: dict) -> None:
    group = await open_group(store=path, mode="r+", use_consolidated=False)
    attrs = {**group.attrs, **_with_run(group.attrs, run_record)}
    consolidated = ConsolidatedMetadata(metadata=arrays)
    metadata = replace(group.metadata, attributes=attrs, consolidated_metadata=consolidated)
    await replace(group, metadata=metadata)._save_metadata()


def consolidate(path) -> None:
    """Consolidated metadata, so that `xr.open_zarr` reads the store without a warning."""
    with _quiet():
        zarr.consolidate_metadata(path)


def set_attrs(path, attrs: dict) -> None:
    """Set root attrs of the store (or group) at `path`."""
    zarr.open_group(path, mode="r+").attrs.update(attrs)


def create_groups(path, *levels: str) -> None:
    """The groups `levels` (paths below `path`) of a zarr hierarchy, where absent."""
    for level in levels:
        zarr.open_group(Path(path) / level, mode="a")


def write_dataset(data: xr.Dataset, path, group: str | None = None) -> None:
    """`data` as the store (or its `group`) at `path`, replacing what was there (a
    store of the workflows, such as the design store, written whole)."""
    data.to_zarr(path, group=group, mode="w", consolidated=False)
