"""The survey spec as checked (docs/spec.md): `Spec`, all values SI, its hash, and the
entry points that make one from a spec file, TOML text or a dict.

The key-by-key checks are in `survey.spec.parser`, which returns the fields of a
`Spec` and never builds one, so that this module can use it without a circle.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..engine.methods import METHODS, SYSTEM_PARAMETERS
from ..gears import GearSystem
from ..gears.drawing import Resolved
from ..gears.systemfile import SystemDefinition
from . import parser
from .design import DesignTable

__all__ = ["Spec", "load_spec", "load_suite", "parse_spec"]


@dataclass(frozen=True)
class Spec:
    """A checked survey spec, all values SI.

    parameters: fixed values by name; grid: axis name -> 1-D values, spec order
    (a `system` axis holds system names); systems: name -> SystemDefinition, in
    axis order (one entry for a single-system spec).
    """

    name: str
    method: str
    system: str
    stiffness_model: str
    parameters: dict
    grid: dict
    text: str = field(repr=False)
    description: str = ""
    sample: dict = field(default_factory=dict)  # sampled name -> values along `sample`
    sampling: dict = field(default_factory=dict)  # method, n, seed, bounds (SI)
    systems: dict = field(default_factory=dict, repr=False)
    units: dict = field(default_factory=dict, repr=False)  # name -> unit as written
    optimise: tuple = ()  # relief amounts optimised exactly (not grid axes)
    objective: str = ""  # the output they minimise
    optimise_bounds: dict = field(default_factory=dict)  # name -> (low, high) [m]
    design: DesignTable | None = None  # the [design] table (survey design)
    duty_cycle: dict = field(default_factory=dict)  # torque, input_speed, share per load case

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.grid.values())

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    @property
    def hash(self) -> str:
        """sha256 of the normalised content, system files resolved (comments and layout
        do not count; an edited system file does)."""
        content = {
            "name": self.name,
            "method": self.method,
            "system": self.system,
            "stiffness_model": self.stiffness_model,
            "parameters": {k: _jsonable(v) for k, v in sorted(self.parameters.items())},
            "grid": [[k, _jsonable(v)] for k, v in self.grid.items()],
            "systems": {n: d.content() for n, d in self.systems.items()},
        }
        if self.optimise:  # only then: the hash of every other spec stays as it was
            content["optimise"] = {
                "names": list(self.optimise),
                "objective": self.objective,
                "bounds": {k: _jsonable(list(v)) for k, v in self.optimise_bounds.items()},
            }
        if self.design is not None:  # only then, as for optimise
            content["design"] = {k: _jsonable(v) for k, v in self.design.content().items()}
        if self.duty_cycle:  # only then, as for optimise
            content["duty_cycle"] = {k: _jsonable(v) for k, v in self.duty_cycle.items()}
        if self.sampling:
            content["sample"] = {k: _jsonable(v) for k, v in sorted(self.sampling.items())}
        return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()

    @property
    def system_names(self) -> tuple[str, ...]:
        return tuple(self.systems)

    @classmethod
    def from_dict(cls, content: dict, folder: str | Path | None = None) -> Spec:
        """Check a spec given as a dict with the keys of a spec file (docs/spec.md).

        folder: where relative system-file paths start (default the working directory).
        The dict is written as TOML first: the store keeps it as `spec_text`, exactly
        as for a spec file.
        """
        return parse_spec(parser.dict_to_toml(content), "spec dict", folder=_folder(folder))

    @classmethod
    def from_toml(cls, text: str, folder: str | Path | None = None) -> Spec:
        """Check a spec given as TOML text (system files relative to `folder`, default
        the working directory)."""
        return parse_spec(text, "spec text", folder=_folder(folder))

    def to_toml(self) -> str:
        """The spec as TOML text (as written, or as converted from a dict)."""
        return self.text

    def method_value(self, name: str):
        """Fixed value of a method parameter (its default when not given)."""
        return self.parameters.get(name, METHODS[self.method].parameters[name])

    def resolve(self, system: str | None = None, overrides: dict | None = None) -> Resolved:
        """The named system (the only one by default) with the spec's fixed system
        parameters and `overrides` applied, every quantity derived."""
        definition = self.systems[system or self.system_names[0]]
        fixed = {k: v for k, v in self.parameters.items() if k in SYSTEM_PARAMETERS}
        return _resolve(definition, {**fixed, **(overrides or {})})

    def base_system(self, system: str | None = None) -> GearSystem:
        """The system with the fixed system parameters applied."""
        return self.resolve(system).system


def parse_spec(
    text: str,
    source: str = "<spec>",
    check_values: bool = True,
    folder: Path | None = None,
    systems: dict | None = None,
) -> Spec:
    """Check a spec's TOML text and normalise it (see docs/spec.md).

    folder: where relative system-file paths start (the spec's folder).
    systems: the system definitions already read (name -> SystemDefinition), for
    workers that re-read a spec without the files at hand.
    check_values=False skips resolving a system for every grid value: for workers
    re-reading a spec that `survey run` has already checked.
    """
    spec = Spec(text=text, **parser.spec_fields(text, source, folder, systems))
    if check_values:
        parser.check_systems(spec)
    return spec


def load_spec(path: str | Path) -> Spec:
    """Read and check the spec file at `path` (system files relative to it)."""
    path = Path(path)
    return parse_spec(parser.read_spec_file(path), source=str(path), folder=path.parent)


def load_suite(path: str | Path) -> list[Path] | None:
    """The specs of a suite file (a TOML with only `suite = [paths]`, relative to
    it), or None if `path` is an ordinary spec."""
    path = Path(path)
    specs = parser.suite_entries(path)
    for spec in specs or ():
        parser.check_suite_entry(path, spec)
        load_spec(spec)  # every spec is checked before the first one runs
    return specs


def _folder(folder) -> Path:
    return Path.cwd() if folder is None else Path(folder)


_CACHE_SIZE = 4096


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _resolve_cached(definition: SystemDefinition, key: tuple) -> Resolved:
    return definition.resolve(dict(key))


def _resolve(definition: SystemDefinition, overrides: dict) -> Resolved:
    key = tuple(sorted((k, _hashable(v)) for k, v in overrides.items()))
    return _resolve_cached(definition, key)


def _hashable(value):
    return tuple(value) if isinstance(value, list | np.ndarray) else value


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    if isinstance(value, float):
        return repr(value)  # exact, and NaN-safe
    return value
