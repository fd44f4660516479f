"""The base of the survey methods: a method's outputs, the axes it vectorises and
its cost model for sizing blocks; the group loop that computes a block; its result.

A block is computed group by group: a group fixes every axis the method cannot
vectorise (a new GearSystem each), and spans the vectorised axes in one numpy call.
A group that raises becomes NaN with status "failed" and its message; the other
groups go on. Each method (`modes`, `perturbation`, `timedomain`, `static`) names
its results in the store's words through the output schema (`survey.engine.outputs`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from ...gears.names import MESHES, SYSTEM_AXIS
from ...gears.schema import PARAMETERS, parameters_with_role
from ...gears.stiffness import mesh_stiffness
from ..outputs import Output
from ..store.format import POINT_FAILED, POINT_OK, POINT_PENDING, SAMPLE

__all__ = [
    "POINT_FAILED",
    "POINT_OK",
    "POINT_PENDING",
    "SYSTEM_PARAMETERS",
    "BlockResult",
    "Group",
    "Method",
    "check_stiffness",
    "check_sweepable",
    "groups",
    "pad_planets",
    "planet_numbers",
    "settings",
    "vector_arrays",
    "vectorised",
]

# Parameters of a gear system, stated in a spec or a system file.
SYSTEM_PARAMETERS = parameters_with_role("model", "drawing")


def settings(*names: str) -> dict:
    """Method settings with their schema defaults."""
    return {name: PARAMETERS[name].default for name in names}


def vectorised(method: str) -> frozenset:
    """The axes the schema marks as spanned by `method` in one numpy call."""
    return frozenset(name for name, p in PARAMETERS.items() if method in p.vectorised)


def check_sweepable(spec, method) -> None:
    """ValueError for a grid axis the schema marks as a setting, not a survey axis."""
    for name in method.parameters:
        if name in spec.grid and not PARAMETERS[name].sweepable:
            raise ValueError(
                f"parameter {name!r} cannot be a survey axis of method "
                f"{method.name!r}: expected it in [parameters]"
            )


def planet_numbers(spec) -> np.ndarray:
    """Planet numbers 1..N of the largest system of the spec (the `planet` dimension)."""
    return np.arange(1, max(spec.base_system(n).n_planets for n in spec.system_names) + 1)


def pad_planets(values: np.ndarray, planets: int, axis: int = -1) -> np.ndarray:
    """`values` with NaN after this system's planets along `axis`, up to `planets`
    (the `planet` dimension of the largest system of the spec)."""
    width = [(0, 0)] * values.ndim
    width[axis] = (0, planets - values.shape[axis])
    return np.pad(values, width, constant_values=np.nan)


@dataclass(kw_only=True)
class BlockResult:
    """Arrays of one block (block shape + extra dims), point status and messages;
    built with keywords."""

    outputs: dict
    status: np.ndarray
    messages: list
    state: np.ndarray | None = None  # end state of a sweep segment (the next one's start)

    @property
    def n_failed(self) -> int:
        return int((self.status == POINT_FAILED).sum())

    def fail(self, index: tuple, message: str) -> None:
        """Every point of `index` failed, for the reason `message`: missing values."""
        self.status[index] = POINT_FAILED
        self.messages.append(message)
        for target in self.targets(index).values():
            target[...] = _missing(target)

    def targets(self, index: tuple) -> dict:
        """Each output at `index` (a group's points): views to write the group into."""
        return {name: values[index + (Ellipsis,)] for name, values in self.outputs.items()}

    def fill(self, index: tuple, values: dict, shape: tuple, targets=None) -> int:
        """Write a group's `values` (store names; `_invalid`: a mask of points that
        failed) at `index`, each broadcast over the group's `shape`, into `targets`
        (default: `targets(index)`); a value that is its target (written in place)
        stays, an output without a value is missing. The number of invalid points is
        returned, their status set to failed."""
        targets = self.targets(index) if targets is None else targets
        bad = np.broadcast_to(values.pop("_invalid", False), shape)
        for name, value in values.items():
            target = targets[name]
            if value is not target:
                target[...] = np.broadcast_to(value, shape + target.shape[len(shape) :])
        for name in targets.keys() - values.keys():
            targets[name][...] = _missing(targets[name])
        invalid = int(np.count_nonzero(bad))
        if invalid:
            self.status[index] = np.where(bad, POINT_FAILED, self.status[index])
        return invalid


def _missing(values: np.ndarray):
    """The missing value of an output array: NaN, or "" for strings."""
    return "" if values.dtype == object else np.nan


@dataclass(frozen=True)
class Group:
    """One group of a block: where its points are in the block (an integer on each
    group axis, all of each vectorised axis) and the values it fixes (a sampled row
    fixes every sampled name)."""

    index: tuple
    fixed: dict

    @property
    def where(self) -> str:
        """The fixed values, as a message names the group ("" when nothing is fixed)."""
        return ", ".join(f"{k}={v!r}" for k, v in self.fixed.items())


def _scalar(v):
    return v.item() if isinstance(v, np.generic) else v


def groups(spec, values: dict, group_axes: list) -> Iterator[Group]:
    """The groups of a block, in C order of `group_axes`: `values` maps each grid
    axis of the block (in the block's order) to its values in the block."""
    axes = list(values)
    for combo in itertools.product(*(range(len(values[a])) for a in group_axes)):
        at = dict(zip(group_axes, combo, strict=True))
        fixed = {}
        for a, i in at.items():
            if a == SAMPLE:
                fixed.update({k: _scalar(v[values[a][i]]) for k, v in spec.sample.items()})
            else:
                fixed[a] = _scalar(values[a][i])
        yield Group(tuple(at.get(a, slice(None)) for a in axes), fixed)


def vector_arrays(spec, values: dict, vector_axes: list) -> dict:
    """The vectorised axes of a block as arrays broadcasting against each other (one
    dimension each, in the order of `vector_axes`); the sample axis gives each
    sampled name along its dimension."""
    arrays = {}
    for a in vector_axes:
        shape = [-1 if b == a else 1 for b in vector_axes]
        if a == SAMPLE:
            arrays.update({k: np.reshape(v[values[a]], shape) for k, v in spec.sample.items()})
        else:
            arrays[a] = np.reshape(values[a], shape)
    return arrays


class _Counted:
    """A progress callback that counts the points it passes on."""

    def __init__(self, progress):
        self.progress, self.points = progress, 0

    def __call__(self, points: int) -> None:
        self.points += points
        self.progress(points)


class Method:
    """Base class: subclasses set name, parameters, outputs, vector_axes and
    implement compute_group; costs are seconds on one core (measured, rounded)."""

    name = ""
    parameters: dict = {}
    outputs: tuple[Output, ...] = ()
    history_outputs: tuple[Output, ...] = ()  # waveforms, stored with `history = true`
    vector_axes: frozenset = frozenset()
    sequential_axes: frozenset = frozenset()  # vectorised and never split (a sweep)
    group_cost = 1e-3  # one GearSystem: modes and set-up [s]
    point_cost = 1e-7  # one point of the vectorised axes [s]
    invalid = "point(s) failed"  # what compute_group's "_invalid" mask means
    writes_in_place = False  # compute_group gets its group's output views as "_out"

    def is_vector(self, spec, axis: str) -> bool:
        """Whether `axis` is vectorised; the sample axis is when every sampled name is."""
        if axis == SAMPLE:
            return all(name in self.vector_axes for name in spec.sample)
        return axis in self.vector_axes

    def point_seconds(self, spec) -> float:
        """Cost of one point of the vectorised axes [s]."""
        return self.point_cost

    def extra_coords(self, spec) -> dict:
        """The extra dimensions of the outputs: name -> coordinate values."""
        return {}

    def coordinates(self, spec) -> dict:
        """Derived coordinates of the store: name -> (dims, values, attrs)."""
        return {}

    def outputs_for(self, spec) -> tuple[Output, ...]:
        """The outputs a store of `spec` holds (the waveforms only with `history`)."""
        if "history" in self.parameters and spec.method_value("history"):
            return self.outputs + self.history_outputs
        return self.outputs

    def check(self, spec) -> None:
        """Raise ValueError for a spec the method cannot run (beyond parameter rules)."""

    def cost(self, spec, chunks: dict) -> float:
        """Estimated seconds of a block with these chunk sizes per axis."""
        groups = math.prod(n for a, n in chunks.items() if not self.is_vector(spec, a))
        points = math.prod(n for a, n in chunks.items() if self.is_vector(spec, a))
        return groups * (self.group_cost + points * self.point_seconds(spec))

    def empty(self, spec, values: dict, point_status: int, missing: bool = True) -> BlockResult:
        """A block of missing values (NaN, "") with every point at `point_status`;
        with missing=False its outputs are left unwritten, for `compute` to write each
        point once."""
        shape = tuple(len(v) for v in values.values())
        extra = {d: len(c) for d, c in self.extra_coords(spec).items()}
        outputs = {}
        for out in self.outputs_for(spec):
            full = shape + tuple(extra[d] for d in out.extra_dims)
            dtype = object if out.dtype == "str" else out.dtype
            outputs[out.name] = np.empty(full, dtype=dtype)
            if missing:
                outputs[out.name][...] = _missing(outputs[out.name])
        status = np.full(shape, point_status, dtype=np.int8)
        return BlockResult(outputs=outputs, status=status, messages=[])

    def compute(self, spec, values: dict, state=None, progress=None) -> BlockResult:
        """Evaluate a block: `values` maps each grid axis to its values in the block.

        state: the end state of the previous segment of a chained sweep (a block of a
        segmented sweep holds a single group); the block's own end state is returned
        in BlockResult.state.
        progress: called with the number of points just finished, after each group (a
        sweep: after each of its points).

        The groups partition the block, so each point of every output is written once:
        by `fill`, by `fail`, or by compute_group itself into the views it gets as
        `_out` (a group spanning the whole block writes straight into the block)."""
        block = self.empty(spec, values, POINT_OK, missing=False)
        vector_axes = [a for a in values if self.is_vector(spec, a)]
        arrays = vector_arrays(spec, values, vector_axes)
        shape = tuple(len(values[a]) for a in vector_axes)
        for group in groups(spec, values, [a for a in values if a not in vector_axes]):
            targets = block.targets(group.index)
            result, error = self._group(
                spec, group, arrays, state, progress, math.prod(shape), targets
            )
            if error is not None:
                block.fail(group.index, f"{group.where or 'all points'}: {error}")
                continue
            block.state = result.pop("_end_state", None)
            bad = block.fill(group.index, result, shape, targets)
            if bad:
                where = group.where
                block.messages.append(f"{where + ': ' if where else ''}{bad} {self.invalid}")
        return block

    def _group(self, spec, group: Group, arrays: dict, state, progress, points: int, targets):
        """compute_group on one group's system and settings, with the group's output
        views `targets` as `_out` if it `writes_in_place`: (results, None), or (None,
        the error) when it raises; `progress` hears of all `points` in the end."""
        counted = None if progress is None else _Counted(progress)
        try:
            overrides = {k: v for k, v in group.fixed.items() if k in SYSTEM_PARAMETERS}
            system = spec.resolve(group.fixed.get(SYSTEM_AXIS), overrides).system
            method_values = {k: group.fixed.get(k, spec.method_value(k)) for k in self.parameters}
            if self.writes_in_place:
                method_values["_out"] = targets
            if state is not None:
                method_values["_state"] = state
            if counted is not None:
                method_values["_progress"] = counted
            return self.compute_group(spec, system, method_values, arrays), None
        except Exception as err:  # noqa: BLE001 - a failed point must not stop the survey
            return None, f"{type(err).__name__}: {err}"
        finally:
            if counted is not None:  # what the group did not report itself
                progress(max(0, points - counted.points))

    def compute_group(self, spec, system, method_values: dict, arrays: dict) -> dict:
        """The outputs of one group (store names, each broadcasting over the group's
        vectorised axes), `_invalid` (a mask of failed points) and, for a sweep,
        `_end_state`. A method that `writes_in_place` may write an output into its view
        in method_values["_out"] (store name -> the group's points of the block's array,
        vectorised axes in block order, then extra dims) and returned as that view."""
        raise NotImplementedError


def check_stiffness(spec) -> None:
    """ValueError when the spec's stiffness_model needs data a system lacks (e.g.
    `fourier` for a system without Fourier data): a system never borrows another's."""
    for name in spec.system_names:
        system = spec.base_system(name)
        for mesh in MESHES:
            try:
                mesh_stiffness(system, mesh, spec.stiffness_model, with_tpm=False)
            except ValueError as err:
                raise ValueError(f"system {name!r}: {err}") from None
