"""Reading a store: `open_store` gives it as an xarray Dataset once its metadata,
arrays and block records are intact, each chunk of values checked as it loads, and
refuses a partial one unless asked; the guarded reads around it turn what
breaks while a command reads a store (truncated or missing metadata, a missing
array or attribute, a chunk that fails its checksum) into `UnreadableStore`, whose
message names the store and, where it can be known, the damaged file, array or key.
Never a traceback.

What is damaged, block by block, is `survey verify`'s to find (verify.py). The names
analysis needs of the format (the sample dimension, the status codes) are read from
here, so that analysis imports nothing else of the engine.
"""

from __future__ import annotations

import contextlib
import json
import tomllib
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import zarr

if TYPE_CHECKING:  # xarray (with pandas, 0.5 s) is imported by the readers that use it
    import xarray as xr

from survey.errors import DamagedStore, PartialStore, SurveyError, UnreadableStore

from ...gears.schema import PARAMETERS
from ...gears.units import scale, to_si
from ..blocks import BlockLayout
from .format import (
    BLOCK_FAILED,
    FINISHED,
    POINT_PENDING,
    SAMPLE,
    block_axes,
    chunk_checksum,
    require_attrs,
)
from .verify import damaged_metadata, refuse_damaged

__all__ = [
    "FINISHED",
    "POINT_PENDING",
    "SAMPLE",
    "WRITTEN",
    "array_names",
    "check_metadata",
    "failure_totals",
    "is_store_folder",
    "open_store",
    "open_written",
    "read_attrs",
    "read_block_status",
    "read_state",
    "reading",
    "with_written_units",
    "written_units",
]

WRITTEN = "display_units"  # attr of a coordinate: the unit its spec wrote it in


def _advice(paths) -> str:
    return f"expected an intact store (`survey verify {paths[0]}` lists the damage)"


@contextlib.contextmanager
def reading(*stores):
    """Turn the errors of reading `stores` (paths) into UnreadableStore naming them; an
    error of the package itself (a partial or damaged store, bad input) passes unchanged."""
    paths = [str(s) for s in stores]
    named = " or ".join(repr(p) for p in paths)
    try:
        yield
    except SurveyError:
        raise
    except json.JSONDecodeError:
        damaged = [f for p in paths if Path(p).is_dir() for f in _damaged_files(p)]
        where = ", ".join(repr(d) for d in damaged) or "a metadata file"
        raise UnreadableStore(
            f"STORE {named} cannot be read: {where} does not parse: {_advice(paths)}"
        ) from None
    except KeyError as err:
        raise UnreadableStore(
            f"STORE {named} cannot be read: {err.args[0]!r} is missing: {_advice(paths)}"
        ) from None
    except (zarr.errors.BaseZarrError, OSError) as err:
        raise UnreadableStore(f"STORE {named} cannot be read: {err}: {_advice(paths)}") from None
    except ValueError as err:
        if "checksum" not in str(err):  # zarr's CRC-32C codec: "... checksum do not match"
            raise
        raise UnreadableStore(
            f"STORE {named} cannot be read: a chunk fails its checksum (damaged data): "
            f"{_advice(paths)}"
        ) from None


def _damaged_files(store) -> list[str]:
    return [f"{store}/{name + '/' if name else ''}zarr.json" for name in damaged_metadata(store)]


def check_metadata(store) -> None:
    """UnreadableStore naming every metadata file of `store` that does not parse.

    Checked before zarr reads the store: zarr reads the metadata concurrently, and one
    document that fails leaves the others' reads pending, which Python reports at exit.
    """
    damaged = _damaged_files(store)
    if damaged:
        raise UnreadableStore(
            f"STORE {str(store)!r} cannot be read: {', '.join(repr(d) for d in damaged)} "
            f"does not parse: {_advice([store])}"
        )


def open_store(path, partial: bool = False, whole: bool = False) -> xr.Dataset:
    """The store as a Dataset (what `xarray.open_zarr` gives).

    A store whose metadata, attrs or point status cannot be read raises UnreadableStore;
    one that `survey verify` finds damaged raises DamagedStore (missing data would
    read as NaN, a misplaced chunk as numbers). What verify checks is checked here
    too, but the values of the outputs' chunks: each is checked against its block's
    checksum record as it is loaded (DamagedStore then), so that opening a store
    costs no read of it; `whole` checks every chunk before returning (the commands:
    they write nothing from a damaged store). A store with pending points raises
    PartialStore unless `partial`; then its attrs get "partial" = "partial: n of m
    points", which reports and figures show. A coordinate the spec wrote in a unit
    ("3000 rpm") carries that unit (WRITTEN), the unit its figures show.
    """
    if not Path(path).exists():
        raise FileNotFoundError(
            f"STORE {str(path)!r} does not exist: expected a store written by `survey run`"
        )
    with reading(path):
        check_metadata(path)
    refuse_damaged(path, chunks=whole)  # DamagedStore names what verify found
    with reading(path):
        import xarray as xr

        ds = xr.open_zarr(path)
        require_attrs(path, ds.attrs)
        if not whole:
            ds = _checked_on_load(path, ds)
        status = ds["point_status"].values
    pending = int((status == POINT_PENDING).sum())
    if pending:
        note = f"partial: {status.size - pending:,} of {status.size:,} points"
        if not partial:
            raise PartialStore(
                f"STORE {str(path)!r} has {pending:,} pending points ({note}): expected a "
                "complete store (re-run `survey run` to finish it), or --partial to analyse "
                "what is there"
            )
        ds.attrs["partial"] = note
    return with_written_units(ds)


def _checked_on_load(path, ds: xr.Dataset) -> xr.Dataset:
    """`ds` with every chunk of its grid arrays checked, when it is loaded, against
    the checksum record of its block (`verify` checks the same, reading them all)."""
    import dask.array as da

    axes = tuple(block_axes(ds.attrs))
    record = ds["block_checksum"]
    context = {
        "store": str(path),
        "spec_hash": ds.attrs["spec_hash"],
        "status": ds["block_status"].values,
        "records": record.values,
        "counts": BlockLayout(
            axes, tuple(ds.sizes[a] for a in axes), tuple(ds.attrs["block_chunks"])
        ).counts,
    }
    checked = {}
    for column, name in enumerate(record.attrs["arrays"].split()):
        if axes and name in ds and ds[name].dims[: len(axes)] == axes:
            array = ds[name].data
            meta = np.empty((0,) * array.ndim, dtype=array.dtype)  # not found by a trial call
            data = da.map_blocks(_check_chunk, array, name, column, context, meta=meta)
            checked[name] = ds[name].copy(data=data)
    return ds.assign(checked)


def _check_chunk(values, name: str, column: int, context: dict, block_id=None):
    """`values`, one chunk of array `name` (at `block_id` in the chunk grid), once it
    matches its block's record (a pending block has none: its values are the
    template's)."""
    location = block_id
    block = int(np.ravel_multi_index(location[: len(context["counts"])], context["counts"]))
    if context["status"][block] in FINISHED:
        key = "/".join(map(str, location))
        if chunk_checksum(name, key, context["spec_hash"], values) != int(
            context["records"][block, column]
        ):
            raise DamagedStore(
                f"STORE {context['store']!r} is damaged (block {block}: {name}: chunk {key} "
                "does not match its checksum record): expected an intact store; `survey "
                f"verify {context['store']} --repair`, then `survey run` with the same spec, "
                "recomputes the damaged blocks"
            )
    return values


def written_units(ds: xr.Dataset) -> dict[str, str]:
    """The unit the spec of store `ds` wrote each of its axes and parameters in
    (name -> unit, e.g. {"input_speed": "rpm"}), from its `spec_text`."""
    try:
        raw = tomllib.loads(ds.attrs.get("spec_text", ""))
    except tomllib.TOMLDecodeError:
        return {}
    out = {}
    for table in ("parameters", "grid"):
        for name, value in raw.get(table, {}).items():
            if name not in PARAMETERS:
                continue
            entries = list(value.values()) if isinstance(value, dict) else value
            entries = entries if isinstance(entries, list) else [entries]
            text = next((v for v in entries if isinstance(v, str)), None)
            if text is None:
                continue
            try:
                unit = to_si(text, PARAMETERS[name].unit)[1][0]
                scale(PARAMETERS[name].unit, unit)
            except ValueError:
                continue
            out[name] = unit
    return out


def with_written_units(ds: xr.Dataset) -> xr.Dataset:
    """`ds` with each coordinate the spec wrote in a unit marked with that unit (the
    WRITTEN attr), so that figures speak the spec's units."""
    units = {k: v for k, v in written_units(ds).items() if k in ds.coords}
    if not units:
        return ds
    return ds.assign_coords({k: ds[k].assign_attrs({WRITTEN: v}) for k, v in units.items()})


def read_attrs(path) -> dict | None:
    """The root attrs of the store (or group) at `path`, reading nothing else; None
    when no zarr group is there."""
    try:
        return dict(zarr.open_group(path, mode="r").attrs)
    except (FileNotFoundError, ValueError, zarr.errors.GroupNotFoundError):
        return None


def open_written(path) -> xr.Dataset:
    """The store (or group) at `path` that this run has just written, as a lazy
    Dataset, without the checks of `open_store` (use as a context manager)."""
    import xarray as xr

    return xr.open_zarr(path, consolidated=False)


def read_block_status(path) -> tuple[np.ndarray, dict]:
    """block_status and the store's attrs, reading nothing else."""
    group = zarr.open_group(path, mode="r")
    return group["block_status"][:], dict(group.attrs)


def array_names(path) -> set[str]:
    """The names of the arrays in the store at `path` (its own metadata, not the
    consolidated copy, which a resumed run may not have rewritten yet)."""
    return set(zarr.open_group(path, mode="r", use_consolidated=False).array_keys())


def read_state(path, block: int) -> np.ndarray:
    """The stored end state of block `block` (NaN if it has none)."""
    return zarr.open_group(path, mode="r")["sweep_state"][block]


def failure_totals(path) -> tuple[int, int, int]:
    """(failed blocks, failed points, blocks not finished) recorded in the store."""
    group = zarr.open_group(path, mode="r")
    status = group["block_status"][:]
    return (
        int((status == BLOCK_FAILED).sum()),
        int(group["block_failed_points"][:].sum()),
        int((~np.isin(status, FINISHED)).sum()),
    )


def is_store_folder(path: Path) -> bool:
    """Recognisably a gear-survey store, even with its root metadata damaged."""
    return all((Path(path) / name).is_dir() for name in ("block_status", "point_status"))
