"""The empty store (template): every array declared once, as a plain record, and
written with zarr's asynchronous API in one pass through its event loop.

The coordinates and the systems' quantities are written with the template; the
outputs, the point status and the block records are created empty, chunked exactly
like the blocks, which fill them. The arrays are described to xarray as `to_zarr`
describes a Dataset's variables (CF conventions): a float array has NaN as its fill
value and as its `_FillValue` attr, a data variable names in its `coordinates` attr
the non-dimension coordinates along its dims, and each array's `dimension_names`
are its dims, so that `xr.open_zarr` reads the template as one Dataset.
"""

from __future__ import annotations

import asyncio
import base64
import json
import struct
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from zarr.api.asynchronous import create_group
from zarr.core.buffer import default_buffer_prototype
from zarr.core.group import ConsolidatedMetadata
from zarr.core.sync import sync
from zarr.dtype import parse_dtype
from zarr.storage import MemoryStore

from ...gears.names import SYSTEM_AXIS
from ...gears.schema import PARAMETERS
from ...spec.duty import LOAD_CASE
from ..blocks import BlockLayout
from ..systems import system_variables
from .format import (
    BLOCK_DONE,
    BLOCK_FAILED,
    BLOCK_MEANINGS,
    BLOCK_PARTIAL,
    BLOCK_PENDING,
    CHECKSUM,
    CODECS,
    POINT_FAILED,
    POINT_OK,
    POINT_PENDING,
    SAMPLE,
    array_facts,
    recorded_names,
)

__all__ = ["TemplateArray", "state_width", "template_arrays", "write_template"]

# Every array's chunks: Blosc lz4 with byte shuffle, 1.6x faster to write than zarr's
# default zstd and 28 % smaller on these float64 fields (benchmarks/RESULTS.md, Engine
# overhead), then the checksum (CODECS); the string arrays the blocks fill carry the
# checksum only.
_STRING_CODECS = (CHECKSUM,)
# A float array's `_FillValue` attr as xarray encodes it: NaN's little-endian float64
# bytes in base64.
_NAN_FILL = base64.standard_b64encode(struct.pack("<d", np.nan)).decode()
ROOT = "zarr.json"  # the root group's metadata document

_DIMENSION_ATTRS = {
    SAMPLE: {"units": "1", "long_name": "row of the sampled design (SALib order)"},
    SYSTEM_AXIS: {"units": "1", "long_name": "gear system (preset or system file name)"},
    "mode_index": {"units": "1", "long_name": "mode number, lowest natural frequency first"},
    "rotational_mode": {"units": "1", "long_name": "rotational mode number (1 = lowest)"},
    "planet": {"units": "1", "long_name": "planet number"},
    "mesh_order": {"units": "1", "long_name": "mesh order (multiple of the mesh frequency)"},
    "time": {
        "units": "1",
        "long_name": "recorded sample number (history_time gives it in seconds)",
    },
    "mesh_position": {"units": "1", "long_name": "mesh position over one mesh cycle [cycles]"},
    LOAD_CASE: {"units": "1", "long_name": "load case of the duty cycle"},
}


@dataclass(frozen=True)
class TemplateArray:
    """One array of the template.

    dims, shape: its dimension names and lengths; chunks: its chunk shape, or "auto"
    (zarr's choice from the shape, for values written with the template); dtype: a
    numpy dtype, `str` for variable-length strings; attrs: units, long_name and the
    like; values: written with the template (None: filled block by block);
    coordinate: a coordinate of the Dataset (else a data variable); linked: its attrs
    name the non-dimension coordinates along its dims (the string arrays the blocks
    fill never did); codecs: the compressors of its chunks.
    """

    dims: tuple[str, ...]
    shape: tuple[int, ...]
    dtype: object
    attrs: dict
    chunks: tuple[int, ...] | str = "auto"
    values: np.ndarray | None = None
    coordinate: bool = False
    linked: bool = True
    codecs: tuple = field(default=tuple(CODECS))

    @property
    def fill_value(self):
        """NaN for floats, else zarr's default for the dtype (0, false, "")."""
        return np.nan if np.dtype(self.dtype).kind == "f" else None


def _axis_attrs(name: str) -> dict:
    if name in _DIMENSION_ATTRS:
        return dict(_DIMENSION_ATTRS[name])
    p = PARAMETERS[name]
    return {"units": p.unit, "long_name": p.description}


def _known(dims, values, attrs: dict, coordinate: bool = False) -> TemplateArray:
    """An array written with the template: `values` along `dims` (strings as
    variable-length strings)."""
    values = np.asarray(values)
    dtype = str if values.dtype.kind in "OUT" else values.dtype
    dims = (dims,) if isinstance(dims, str) else tuple(dims)
    return TemplateArray(dims, values.shape, dtype, attrs, values=values, coordinate=coordinate)


def _coordinates(spec, method) -> dict[str, TemplateArray]:
    """The grid axes, the sampled parameters row by row and the method's coordinates."""
    coords = {a: _known(a, v, _axis_attrs(a), True) for a, v in spec.grid.items()}
    for name, values in spec.sample.items():  # the sampled parameters, row by row
        coords[name] = _known(SAMPLE, values, _axis_attrs(name), True)
    for dim, values in method.extra_coords(spec).items():
        coords[dim] = _known(dim, values, _axis_attrs(dim), True)
    for name, (dims, values, attrs) in method.coordinates(spec).items():
        coords[name] = _known(dims, values, attrs, True)
    return coords


def _system_data(spec, coords: dict) -> dict[str, TemplateArray]:
    """The resolved systems' quantities; a dimension of theirs that is no coordinate
    yet is added to `coords`, numbered from 1."""
    data = {}
    for name, (dims, values, attrs) in system_variables(spec).items():
        data[name] = _known(dims, values, attrs)
        for dim in dims:
            if dim not in coords:
                length = values.shape[dims.index(dim)]
                coords[dim] = _known(dim, np.arange(1, length + 1), _axis_attrs(dim), True)
    return data


def _output_data(spec, method, layout: BlockLayout) -> dict[str, TemplateArray]:
    """The method's outputs, empty, chunked exactly like the blocks."""
    extra, data = method.extra_coords(spec), {}
    for out in method.outputs_for(spec):
        lengths = tuple(len(extra[d]) for d in out.extra_dims)
        strings = out.dtype == "str"
        data[out.name] = TemplateArray(
            tuple(spec.grid) + tuple(out.extra_dims),
            spec.shape + lengths,
            str if strings else np.dtype(out.dtype),
            {"units": out.units, "long_name": out.long_name},
            chunks=layout.chunks + lengths,
            linked=not strings,
            codecs=_STRING_CODECS if strings else tuple(CODECS),
        )
    return data


def _per_block(n: int, attrs: dict, dtype=np.float64, width: int | None = None, dim=None):
    """An array along `block` (one chunk per block), with a second dim `dim` of
    length `width` in the same chunk if given."""
    if width is None:
        return TemplateArray(("block",), (n,), np.dtype(dtype), attrs, chunks=(1,))
    return TemplateArray(("block", dim), (n, width), np.dtype(dtype), attrs, chunks=(1, width))


def _status_data(spec, layout: BlockLayout) -> dict[str, TemplateArray]:
    """The status of each point and of each block, and each block's failed points."""
    n = layout.n_blocks
    point_status = {
        "units": "1",
        "long_name": "status of each design point",
        "flag_values": [POINT_PENDING, POINT_OK, POINT_FAILED],
        "flag_meanings": "pending ok failed",
    }
    block_status = {
        "units": "1",
        "long_name": "status of each block (task)",
        "flag_values": [BLOCK_PENDING, BLOCK_DONE, BLOCK_PARTIAL, BLOCK_FAILED],
        "flag_meanings": BLOCK_MEANINGS,
    }
    failed = {"units": "1", "long_name": "failed design points in each block"}
    return {
        "point_status": TemplateArray(
            tuple(spec.grid), spec.shape, np.dtype(np.int8), point_status, chunks=layout.chunks
        ),
        "block_status": _per_block(n, block_status, np.int8),
        "block_failed_points": _per_block(n, failed, np.int64),
    }


def _block_records(spec, method, layout: BlockLayout) -> dict[str, TemplateArray]:
    """Per block: the end state of a sweep segment (when a sweep is cut), the compute
    time, the lease generation, the error message and the checksum record."""
    n, data = layout.n_blocks, {}
    width = state_width(spec, method, layout)
    if width:
        state = {
            "units": "m, m/s",
            "long_name": "end state (x then v, free coordinates, NaN padded) of each "
            "sweep segment: the next segment starts from it",
        }
        data["sweep_state"] = _per_block(n, state, width=width, dim="state_component")
    data["block_seconds"] = _per_block(
        n, {"units": "s", "long_name": "compute time of each block"}
    )
    lease = {
        "units": "1",
        "long_name": "generation of the lease each block was written under "
        "(one of the store's lease_generations)",
    }
    data["block_lease"] = _per_block(n, lease, np.int64)
    data["block_error"] = TemplateArray(
        ("block",),
        (n,),
        str,
        {"units": "1", "long_name": "error message of each block"},
        chunks=(1,),
        linked=False,
        codecs=_STRING_CODECS,
    )
    recorded = recorded_names(method, spec, width)
    checksum = {
        "units": "1",
        "long_name": "CRC-32 of each chunk of the block with its array name, chunk key "
        "and the spec hash (arrays in the order of attr `arrays`)",
        "arrays": " ".join(recorded),
    }
    data["block_checksum"] = _per_block(n, checksum, np.uint32, len(recorded), "recorded_array")
    return data


def state_width(spec, method, layout: BlockLayout) -> int:
    """Length of a stored sweep state (0 when no sweep is cut into segments)."""
    cut = any(
        c < n
        for a, c, n in zip(layout.axes, layout.chunks, layout.shape, strict=True)
        if a in method.sequential_axes
    )
    if not cut:
        return 0
    return 2 * max(9 + 3 * spec.base_system(name).n_planets for name in spec.system_names)


def template_arrays(spec, method, layout: BlockLayout) -> tuple[dict[str, TemplateArray], str]:
    """Every array of the template of `spec`, with the attrs that describe it to
    xarray, and the root attr `coordinates` ("" unless a non-dimension coordinate lies
    along no data variable)."""
    arrays = _coordinates(spec, method)
    arrays |= _system_data(spec, arrays)
    arrays |= _output_data(spec, method, layout)
    arrays |= _status_data(spec, layout)
    arrays |= _block_records(spec, method, layout)
    return _described(arrays)


def _described(arrays: dict[str, TemplateArray]) -> tuple[dict[str, TemplateArray], str]:
    """`arrays` with the attrs `to_zarr` adds (xarray's CF rules): `coordinates` on
    each linked data variable, the non-dimension coordinates whose dims are among its
    own (in name order), then `_FillValue` on each float array; and the non-dimension
    coordinates on no data variable (the root's `coordinates`)."""
    free = {n: a for n, a in arrays.items() if a.coordinate and n not in a.dims}
    unplaced = set(free)
    out = {}
    for name, array in arrays.items():
        attrs = dict(array.attrs)
        if array.linked and not array.coordinate:
            along = sorted(c for c, a in free.items() if set(a.dims) <= set(array.dims))
            if along:
                attrs["coordinates"] = " ".join(along)
                unplaced -= set(along)
        if array.fill_value is not None:
            attrs["_FillValue"] = _NAN_FILL
        out[name] = replace(array, attrs={k: _json_value(v) for k, v in attrs.items()})
    return out, " ".join(sorted(unplaced))


def write_template(path, arrays: dict[str, TemplateArray], attrs: dict) -> None:
    """The template at `path` (a folder that does not exist or is empty).

    zarr makes every document and chunk of it in memory, in one pass of its event
    loop: the root group with `attrs` (whose `template_complete` is 0), every array
    with its values (every chunk, also one of the fill value only: see CHECKSUM), then
    the root again with `array_manifest`, `template_complete` 1 and the consolidated
    metadata of every array. They are then written to `path` in that order: a
    template interrupted on the way is known as unfinished by its root attrs, never
    taken for a foreign folder.
    """
    files: dict = {}  # zarr's key (a path below the store's folder) -> bytes
    attrs = {k: _json_value(v) for k, v in attrs.items()}
    unfinished = sync(_make(MemoryStore(files), arrays, attrs))
    _write_files(Path(path), files, unfinished)


async def _make(store: MemoryStore, arrays: dict[str, TemplateArray], attrs: dict):
    """Every document and chunk of the template in `store`; the root's first document."""
    root = await create_group(store=store, attributes=attrs, zarr_format=3)
    unfinished = await store.get(ROOT, default_buffer_prototype())
    # each dtype looked up once in zarr's registry (it tries every data type in turn)
    dtypes = {d: parse_dtype(d, zarr_format=3) for d in {a.dtype for a in arrays.values()}}
    made = await asyncio.gather(*(_array(root, n, a, dtypes[a.dtype]) for n, a in arrays.items()))
    metadata = dict(zip(arrays, (m.metadata for m in made), strict=True))
    manifest = {
        name: {**array_facts(metadata[name].to_dict()), "per_block": arrays[name].values is None}
        for name in sorted(metadata)
    }  # verify checks every array against it: names, dtypes, shapes and units
    done = {**attrs, "array_manifest": json.dumps(manifest), "template_complete": 1}
    consolidated = ConsolidatedMetadata(metadata=metadata)
    root = replace(
        root, metadata=replace(root.metadata, attributes=done, consolidated_metadata=consolidated)
    )
    await root._save_metadata()
    return unfinished


async def _array(root, name: str, array: TemplateArray, dtype):
    made = await root.create_array(
        name,
        shape=array.shape,
        dtype=dtype,
        chunks=array.chunks,
        fill_value=array.fill_value,
        compressors=list(array.codecs),
        attributes=array.attrs,
        dimension_names=array.dims,
        config={"write_empty_chunks": True},
    )
    if array.values is not None:
        await made.setitem(..., array.values)
    return made


def _write_files(folder: Path, files: dict, unfinished) -> None:
    """The root's first document, every array's document, their chunks, then the
    root's last document (written whole under a temporary name, then renamed). An
    array's folder holds its document before anything else, as `check_replaceable`
    expects of a store that may be replaced."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / ROOT).write_bytes(unfinished.to_bytes())
    for key in sorted(files.keys() - {ROOT}, key=lambda k: (not k.endswith(ROOT), k)):
        target = folder / key
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(files[key].to_bytes())
    partial = folder / f".{ROOT}.partial"
    partial.write_bytes(files[ROOT].to_bytes())
    partial.replace(folder / ROOT)


def _json_value(value):
    """An attr value as JSON holds it (numpy arrays as lists, numpy scalars as numbers)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value.item() if isinstance(value, np.generic) else value
