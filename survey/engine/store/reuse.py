"""Reusing the done points of an earlier store: `survey run NEW --reuse OLD`.

A point of NEW is copied from OLD when its complete inputs are equal: the same
method, stiffness model and release; the same system (its definition's content,
whatever its name); every parameter exactly equal in SI, whether it is a grid axis,
a fixed value or a default in either spec; and, for a time-domain sweep, the same
sweep history (the whole sweep axis identical, value by value and in order: a
point's response depends on every point swept before it). Matching is axis by axis,
so the points to copy are a product of matched values per axis, less the points
OLD has not finished; only the rest is computed, on sub-grids of each block. Points
are computed pointwise along the vectorised axes, so a block assembled from copied
and computed points is bit-identical to one computed whole (tests/engine/test_reuse.py).
"""

from __future__ import annotations

import contextlib
import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import zarr

from ... import __version__
from ...errors import SpecError, SystemFileError
from ...gears.names import SYSTEM_AXIS
from ...gears.schema import PARAMETERS
from ...gears.systemfile import load_system, system_definition
from ...spec.model import Spec, parse_spec
from ..blocks import BlockLayout
from ..methods import METHODS
from .format import (
    FINISHED,
    POINT_OK,
    POINT_PENDING,
    RESULTS_VERSION,
    SAMPLE,
    results_version,
    stored_names,
)
from .verify import damaged_metadata, verify

__all__ = ["ReusePlan", "compute_reusing", "describe", "plan_reuse"]

_FIXED = -2  # a NEW axis value equal to OLD's fixed value (OLD has no such axis)
# Settings of how the work is cut, not of what is computed: a sweep cut into segments
# equals the uncut sweep bit for bit (tests/engine/test_store_integrity.py).
_LAYOUT = {"segment_points"}


@dataclass(frozen=True)
class ReusePlan:
    """What NEW may copy from the store `store`.

    maps: NEW axis -> OLD index along the same-named OLD axis for each NEW value (-1:
    no match; _FIXED: equal to OLD's fixed value); fixed: OLD axis -> the index NEW's
    fixed value has along it; whole: NEW axes reused whole or not at all (sweeps);
    candidates: NEW points whose inputs match (before OLD's point status); reason: why
    nothing matches ("" otherwise).
    """

    store: str
    spec_name: str = ""
    spec_hash: str = ""
    old_axes: tuple = ()
    old_layout: BlockLayout | None = None  # OLD's blocks: its status and sweep states
    maps: dict = field(default_factory=dict)
    fixed: dict = field(default_factory=dict)
    whole: frozenset = frozenset()
    candidates: int = 0
    reason: str = ""
    damaged: frozenset = frozenset()  # OLD's blocks `survey verify` finds damaged


def plan_reuse(spec: Spec, old_path, new_store) -> ReusePlan:
    """The reuse plan of `spec` from the store at `old_path`.

    SpecError (exit 2, nothing written) when `old_path` is not a readable gear-survey
    store or is the store being written; a plan with candidates = 0 and a reason when
    the store is readable but nothing in it matches.
    """
    old_path = Path(old_path)
    group, attrs = _open_old(old_path, new_store)
    plan = ReusePlan(store=str(old_path.resolve()), spec_name=attrs.get("spec_name", ""))
    old = _old_spec(attrs, spec)
    if old is None:
        return _none(
            plan,
            "its spec cannot be rebuilt with the same system definitions (a system file "
            "changed or moved since it was written, or is named relative to another "
            "working directory)",
        )
    plan = ReusePlan(store=plan.store, spec_name=old.name, spec_hash=old.hash)
    reason = _same_setup(spec, old, attrs, group)
    if reason:
        return _none(plan, reason)
    try:
        maps, fixed, whole = _axis_maps(spec, old)
    except _NoMatch as err:
        return _none(plan, str(err))
    candidates = int(np.prod([int((m != -1).sum()) for m in maps.values()]))
    damage = verify(old_path)  # a misplaced chunk must not be copied as numbers
    if damage.arrays or damage.block_arrays:
        return _none(plan, f"it is damaged (`survey verify {old_path}` says what)")
    return ReusePlan(
        store=plan.store,
        spec_name=old.name,
        spec_hash=old.hash,
        old_axes=tuple(old.grid),
        old_layout=BlockLayout(tuple(old.grid), old.shape, tuple(attrs["block_chunks"])),
        maps=maps,
        fixed=fixed,
        whole=whole,
        candidates=candidates,
        reason="" if candidates else "no point has the same inputs",
        damaged=frozenset(damage.blocks),
    )


def _open_old(old_path: Path, new_store):
    """(group, root attrs) of the finished store `old_path`; SpecError when it is the
    store being written, absent, unfinished, not a gear-survey store or its metadata
    is damaged."""
    where = f"--reuse {str(old_path)!r}"
    if old_path.resolve() == Path(new_store).resolve():
        raise SpecError(
            f"{where} is the store being written (a store resumes by itself): expected "
            "another store"
        )
    if not old_path.is_dir():
        raise SpecError(f"{where} does not exist: expected a store written by `survey run`")
    group, attrs = None, {}
    with contextlib.suppress(FileNotFoundError, ValueError, zarr.errors.GroupNotFoundError):
        group = zarr.open_group(old_path, mode="r", use_consolidated=False)
        attrs = dict(group.attrs)
    if "spec_hash" not in attrs or not attrs.get("template_complete"):
        raise SpecError(f"{where} is not a complete gear-survey store: expected one")
    damaged = damaged_metadata(old_path)
    if damaged:
        raise SpecError(
            f"{where} has damaged metadata ({', '.join(damaged)}): expected "
            f"`survey verify {old_path} --repair` first"
        )
    return group, attrs


def _axis_maps(new: Spec, old: Spec):
    """(maps, fixed, whole), see ReusePlan: `_match`'s maps with a sweep axis matched
    only whole; _NoMatch when an input differs or OLD sweeps an axis NEW does not."""
    maps, fixed = _match(new, old)
    method = METHODS[new.method]
    whole = frozenset(a for a in new.grid if a in method.sequential_axes)
    for a in whole:  # a sweep's history: the whole axis, in order, or nothing
        if not (a in old.grid and _same(new.grid[a], old.grid[a])):
            maps[a] = np.full(len(new.grid[a]), -1)
    if any(a in method.sequential_axes and a not in whole for a in old.grid):
        raise _NoMatch("it sweeps an axis this spec does not (another sweep history)")
    return maps, fixed, whole


def _none(plan: ReusePlan, reason: str) -> ReusePlan:
    return ReusePlan(
        store=plan.store, spec_name=plan.spec_name, spec_hash=plan.spec_hash, reason=reason
    )


def _old_spec(attrs: dict, new: Spec) -> Spec | None:
    """OLD's spec with its own system definitions, confirmed by its stored hash: as
    its text names them (presets, inline tables, files from the working directory),
    else the definitions NEW has under the same names, else the files OLD names as
    origins."""
    origins = json.loads(attrs.get("system_origins", "{}"))
    attempts = [None]
    for prefer_new in (True, False):
        definitions = _definitions(origins, new, prefer_new)
        if len(definitions) == len(origins):
            attempts.append(definitions)
    for definitions in attempts:
        try:
            old = parse_spec(
                attrs["spec_text"], "--reuse store's spec", check_values=False, systems=definitions
            )
        except SpecError:
            continue
        if old.hash == attrs["spec_hash"]:
            return old
    return None


def _definitions(origins: dict, new: Spec, prefer_new: bool) -> dict:
    """The system definitions of OLD's `origins` (name -> "preset NAME" or a system
    file) that can be had: NEW's under the same name first when `prefer_new`."""
    definitions = {}
    for name, origin in origins.items():
        if prefer_new and name in new.systems:
            definitions[name] = new.systems[name]
            continue
        try:
            if origin.startswith("preset "):
                definitions[name] = system_definition(origin.removeprefix("preset "))
            elif origin.endswith(".toml"):
                definitions[name] = load_system(origin)
        except SystemFileError:
            pass
    return definitions


def _same_setup(new: Spec, old: Spec, attrs: dict, group) -> str:
    """Why no point of OLD can match (a different method, release, ...), or ""."""
    if results_version(attrs) != RESULTS_VERSION:
        return (
            f"it holds results version {results_version(attrs)}, this release computes "
            f"version {RESULTS_VERSION} (the same inputs now give other numbers), so --reuse "
            "copies nothing from it: every point is computed"
        )
    if attrs.get("package_version") != __version__:
        return (
            f"it was written by gear-survey {attrs.get('package_version')}, this is {__version__}"
        )
    for what in (
        "method",
        "stiffness_model",
        "optimise",
        "objective",
        "optimise_bounds",
        "duty_cycle",
    ):
        if _jsonable(getattr(new, what)) != _jsonable(getattr(old, what)):
            return f"its {what} is {getattr(old, what)!r}, here {getattr(new, what)!r}"
    if sorted(new.sample) != sorted(old.sample):
        return "it samples other parameters (or none) along `sample`"
    method = METHODS[new.method]
    missing = sorted(set(stored_names(method, new)) - set(group.keys()))
    if missing:
        return f"it has no {missing[0]!r}"
    for dim, values in method.extra_coords(new).items():
        if dim not in group or not _same(group[dim][:], values):
            return f"its {dim!r} coordinate differs"
    return ""


class _NoMatch(Exception):
    """No point can match; the message says which input differs."""


def _match(new: Spec, old: Spec):
    """(maps, fixed) per axis, see ReusePlan; _NoMatch when a fixed input differs."""
    maps, fixed = {}, {}
    names = (
        (set(new.parameters) | set(old.parameters) | set(new.grid) | set(old.grid) | {SYSTEM_AXIS})
        - set(new.sample)
        - {SAMPLE}
    )
    for name in sorted(names - _LAYOUT):
        here, there = _where(new, name), _where(old, name)
        if here[0] == "axis" and there[0] == "axis":
            maps[name] = _lookup(here[1], there[1])
        elif here[0] == "axis":
            equal = [k == _key(there[1]) for k in _keys(here[1])]  # not numpy's ==: it
            maps[name] = np.where(equal, _FIXED, -1)  # drops trailing NUL bytes (0.0)
        elif there[0] == "axis":
            found = np.flatnonzero([k == _key(here[1]) for k in _keys(there[1])])
            if not found.size:
                raise _NoMatch(f"its {name!r} axis does not hold this spec's value")
            fixed[name] = int(found[0])
        elif _key(here[1]) != _key(there[1]):
            raise _NoMatch(f"{name!r} differs (a fixed value or default)")
    if SAMPLE in new.grid:  # rows match on every sampled value at once
        names = sorted(new.sample)
        rows = [
            [
                b"|".join(_key(v) for v in row)
                for row in zip(*(s.sample[n] for n in names), strict=True)
            ]
            for s in (new, old)
        ]
        position = {r: i for i, r in reversed(list(enumerate(rows[1])))}
        maps[SAMPLE] = np.array([position.get(r, -1) for r in rows[0]], dtype=np.int64)
    return maps, fixed


def _where(spec: Spec, name: str):
    """('axis', values) or ('value', value) of a parameter (or the system) in `spec`."""
    if name == SYSTEM_AXIS:
        contents = [_content(d) for d in spec.systems.values()]
        return (
            ("axis", np.array(contents, dtype=object))
            if name in spec.grid
            else (
                "value",
                contents[0],
            )
        )
    if name in spec.grid:
        return "axis", spec.grid[name]
    if name in spec.parameters:
        return "value", spec.parameters[name]
    method = METHODS[spec.method]
    if name in method.parameters:
        return "value", method.parameters[name]
    # A system parameter left to the system: its own value, if every system agrees.
    if PARAMETERS[name].role == "drawing":  # stated or not changes what a drawing derives
        raise _NoMatch(f"{name!r} is stated in one spec only (drawing data)")
    values = {_key(getattr(spec.base_system(s), name)) for s in spec.system_names}
    if len(values) != 1:
        raise _NoMatch(f"{name!r} is stated in one spec only and its systems differ in it")
    return "value", getattr(spec.base_system(spec.system_names[0]), name)


def _content(definition) -> str:
    return json.dumps(definition.content(), sort_keys=True)


def _key(value) -> bytes:
    """Exact identity of a value: the bytes of its float64 (so -0.0 is not 0.0), else repr."""
    if isinstance(value, str):
        return value.encode()
    array = np.asarray(value)
    if array.dtype.kind in "biuf":
        return array.astype(np.float64).tobytes()
    return repr(value).encode()


def _keys(values) -> np.ndarray:
    return np.array([_key(v) for v in np.asarray(values, dtype=object).ravel()], dtype=object)


def _same(values, others) -> bool:
    return list(_keys(values)) == list(_keys(others))


def _lookup(values, old_values) -> np.ndarray:
    """Index of each value in `old_values` (the first of equal ones), -1 if absent."""
    position = {k: i for i, k in reversed(list(enumerate(_keys(old_values))))}
    return np.array([position.get(k, -1) for k in _keys(values)], dtype=np.int64)


def _jsonable(value):
    return json.dumps(value, sort_keys=True, default=lambda v: np.asarray(v).tolist())


def compute_reusing(plan: ReusePlan, spec, values: dict, region, chunks, state=None):
    """A block's BlockResult with the points of `plan` copied and only the rest
    computed; returns (result, points copied). region, chunks: the block's index
    slices and the layout's chunk sizes. Whatever cannot be read from OLD intact is
    computed: the copy is never less right than the computation."""
    method = METHODS[spec.method]
    axes = list(values)
    match = {a: plan.maps[a][s] for a, s in zip(axes, region, strict=True)}
    matched = {a: np.flatnonzero(match[a] != -1) for a in axes}
    if any(not m.size for m in matched.values()) or not _segments_align(plan, axes, chunks):
        return method.compute(spec, values, state), 0
    old = zarr.open_group(plan.store, mode="r")
    outputs = [o.name for o in method.outputs_for(spec)]
    try:
        ok = _read(old["point_status"], plan, axes, match, matched) == POINT_OK
        ok &= _intact_blocks(old, plan, axes, match, matched, ["point_status", *outputs])
    except Exception:  # noqa: BLE001 - a damaged chunk of OLD: compute instead
        return method.compute(spec, values, state), 0
    vector = [i for i, a in enumerate(axes) if method.is_vector(spec, a)]
    for i in vector:
        if axes[i] in plan.whole and len(values[axes[i]]) != len(plan.maps[axes[i]]):
            ok = ok & _whole_sweep_ok(old, plan, axes, match, matched, i)
    # A group (one point of the non-vectorised axes) is copied only where all its
    # matched points are done in OLD, so what is left to compute is a product set.
    group_ok = np.all(ok, axis=tuple(vector), keepdims=True)
    if not group_ok.any():
        return method.compute(spec, values, state), 0
    result = method.empty(spec, values, POINT_PENDING)
    try:
        _copy(result, old, plan, axes, match, matched, group_ok)
    except Exception:  # noqa: BLE001 - as above
        return method.compute(spec, values, state), 0
    if plan.whole & set(axes) and _segmented(plan, axes, chunks):
        # A segment copied whole carries OLD's end state for the next segment.
        result.state = _old_state(plan, old, axes, match, region)
        if result.state is None:
            return method.compute(spec, values, state), 0
    groups = [i for i in range(len(axes)) if i not in vector]
    for piece in _pieces(axes, values, matched, group_ok, groups):
        sub = method.compute(spec, {a: values[a][piece[a]] for a in axes}, state)
        _put(result, sub, np.ix_(*(piece[a] for a in axes)))
    return result, int(np.broadcast_to(group_ok, ok.shape).sum())


def _copy(result, old, plan: ReusePlan, axes, match, matched, group_ok) -> None:
    """OLD's outputs into `result` at the matched points of every group copied, and
    their status done."""
    index = np.ix_(*(matched[a] for a in axes))
    for name, target in result.outputs.items():
        copied = _read(old[name], plan, axes, match, matched)
        where = np.reshape(group_ok, group_ok.shape + (1,) * (copied.ndim - group_ok.ndim))
        target[index] = np.where(where, copied, target[index])
    result.status[index] = np.where(group_ok, POINT_OK, result.status[index])


def _put(result, sub, index) -> None:
    """The computed points `sub` into `result` at `index` (an open mesh)."""
    for name, target in result.outputs.items():
        target[index] = sub.outputs[name]
    result.status[index] = sub.status
    result.messages.extend(sub.messages)
    if sub.state is not None:
        result.state = sub.state


def _segmented(plan, axes, chunks) -> bool:
    """Whether this layout cuts a sweep into segments."""
    return any(chunks[i] < len(plan.maps[a]) for i, a in enumerate(axes) if a in plan.whole)


def _segments_align(plan, axes, chunks) -> bool:
    """A segmented sweep is copied only from a store that cut it at the same points
    (each copied segment then takes OLD's stored end state along)."""
    for i, a in enumerate(axes):
        if a in plan.whole and chunks[i] < len(plan.maps[a]):
            if plan.old_layout.chunks[plan.old_axes.index(a)] != chunks[i]:
                return False
    return True


def _old_blocks(plan, axes, match, matched) -> np.ndarray:
    """OLD's block number of each matched point, in NEW's axis order."""
    layout = plan.old_layout
    shape = tuple(len(matched[a]) for a in axes)
    position = []
    for name, chunk in zip(layout.axes, layout.chunks, strict=True):
        if name in plan.fixed:
            index = np.full(shape, plan.fixed[name])
        else:
            along = [1] * len(axes)
            along[axes.index(name)] = -1
            index = np.broadcast_to(match[name][matched[name]].reshape(along), shape)
        position.append(index // chunk)
    return np.ravel_multi_index(position, layout.counts)


def _intact_blocks(old, plan, axes, match, matched, names) -> np.ndarray:
    """True where a matched point lies in a block OLD finished and whose chunks of
    every array in `names` are on disk (zarr reads a missing chunk as its fill value,
    so a lost file would otherwise be copied as NaN) and that verify found intact."""
    number = _old_blocks(plan, axes, match, matched)
    touched = np.unique(number)
    status = np.asarray(old["block_status"].oindex[touched])
    trailing = {name: ["0"] * (old[name].ndim - len(plan.old_axes)) for name in names}
    intact = {}
    root = Path(plan.store)
    for block, block_status in zip(touched.tolist(), status.tolist(), strict=True):
        position = [str(p) for p in plan.old_layout.position(block)]
        intact[block] = (
            block_status in FINISHED
            and block not in plan.damaged
            and all(
                root.joinpath(name, "c", *position, *trailing[name]).exists() for name in names
            )
        )
    return np.vectorize(intact.__getitem__, otypes=[bool])(number)


def _pieces(axes, values, matched, group_ok, groups):
    """Index sets (a product each) covering the block less the copied points."""
    every = {a: np.arange(len(values[a])) for a in axes}
    if group_ok.all():  # the copied set is the product of the matched values
        for k, a in enumerate(axes):
            rest = np.setdiff1d(every[a], matched[a])
            if rest.size:
                piece = {b: matched[b] for b in axes[:k]}
                piece[a] = rest
                piece.update({b: every[b] for b in axes[k + 1 :]})
                yield piece
        return
    # Otherwise group by group: each group point copied (its matched vector points
    # only) or computed whole.
    ok = group_ok.reshape([group_ok.shape[i] for i in groups])
    inverse = {axes[i]: {int(p): j for j, p in enumerate(matched[axes[i]])} for i in groups}
    for combo in itertools.product(*(every[axes[i]] for i in groups)):
        positions = [inverse[axes[i]].get(int(c)) for i, c in zip(groups, combo, strict=True)]
        single = {axes[i]: np.array([c]) for i, c in zip(groups, combo, strict=True)}
        if None not in positions and ok[tuple(positions)]:
            for piece in _pieces(
                [a for a in axes if a not in single],
                values,
                matched,
                np.ones((1,), bool),
                [],
            ):
                yield {**single, **piece}
        else:
            yield {**single, **{a: every[a] for a in axes if a not in single}}


def _read(array, plan: ReusePlan, axes, match, matched) -> np.ndarray:
    """OLD's values at the matched points of a block, in NEW's axis order (then any
    trailing dimensions)."""
    selection, order = [], []
    inverse = {}
    for name in plan.old_axes:
        if name in plan.fixed:
            selection.append(int(plan.fixed[name]))
            continue
        wanted = match[name][matched[name]]
        unique, inverse[name] = np.unique(wanted, return_inverse=True)
        selection.append(unique)
        order.append(name)
    selection += [slice(None)] * (array.ndim - len(plan.old_axes))
    data = np.asarray(array.oindex[tuple(selection)])
    for k, name in enumerate(order):  # back to NEW's order of values along each axis
        data = np.take(data, inverse[name], axis=k)
    trailing = data.ndim - len(order)
    for name in axes:  # NEW axes matched against a fixed value of OLD: a new dimension
        if name not in order:
            order.append(name)
            data = np.expand_dims(data, len(order) - 1)
    data = np.moveaxis(data, range(len(order)), [axes.index(n) for n in order])
    shape = tuple(len(matched[a]) for a in axes) + data.shape[len(axes) : len(axes) + trailing]
    return np.broadcast_to(data, shape)


def _whole_sweep_ok(old, plan, axes, match, matched, i) -> np.ndarray:
    """OLD's point status done along the whole sweep axis `axes[i]` (a segmented NEW
    block holds part of it; every part is copied or none)."""
    name = axes[i]
    full = dict(match)
    full[name] = plan.maps[name]
    every = dict(matched)
    every[name] = np.arange(len(plan.maps[name]))
    status = _read(old["point_status"], plan, axes, full, every) == POINT_OK
    return np.all(status, axis=i, keepdims=True)


def _old_state(plan, old, axes, match, region):
    """The end state OLD stored for this very segment (OLD cut the sweep at the same
    points, `_segments_align`), or None when it has none (then it is computed)."""
    if "sweep_state" not in old:
        return None
    layout = plan.old_layout
    position = []
    for name, chunk in zip(layout.axes, layout.chunks, strict=True):
        if name in plan.fixed:
            position.append(plan.fixed[name] // chunk)
        elif name in plan.whole:
            position.append(region[axes.index(name)].start // chunk)
        else:  # a segmented block holds a single point of every other axis
            position.append(int(match[name][0]) // chunk)
    try:
        state = old["sweep_state"][int(np.ravel_multi_index(position, layout.counts))]
    except Exception:  # noqa: BLE001 - a damaged state chunk: compute the segment
        return None
    return None if np.isnan(state).all() else state


def describe(plan: ReusePlan | None) -> str:
    """One line for the run's log."""
    if plan is None:
        return ""
    if not plan.candidates:
        return f"--reuse {plan.store}: nothing reusable ({plan.reason})"
    return (
        f"--reuse {plan.store}: {plan.candidates:,} points have the same inputs as "
        f"points of {plan.spec_name!r}; those done and intact there are copied"
        + (
            " (a sweep cut into segments only where OLD cut it at the same points)"
            if plan.whole
            else ""
        )
    )
