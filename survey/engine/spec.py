"""The survey spec (TOML, docs/spec.md): read, check, normalise to SI.

Every problem raises SpecError with the key, the value and what was expected;
the CLI turns it into exit code 2 before anything is written.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path

import numpy as np

from survey.errors import InputError

from ..gears import PEAK_OUTPUTS, STIFFNESS_MODELS, GearSystem, ParameterError
from ..gears.drawing import Resolved
from ..gears.names import SYSTEM_AXIS
from ..gears.relief_optimum import OPTIMISABLE
from ..gears.schema import PARAMETERS, RELIEF_AMOUNT_LIMIT, did_you_mean
from ..gears.systemfile import (
    SystemDefinition,
    SystemFileError,
    convert,
    parse_system,
    rule_error,
    system_definition,
)
from ..gears.units import exact
from . import tomltext
from .design import DesignTable, parse_design
from .duty import LOAD_CASE, parse_duty_cycle
from .methods import METHODS, SYSTEM_PARAMETERS
from .sampling import SAMPLE, SAMPLERS, draw_sample

__all__ = ["Spec", "SpecError", "load_spec", "load_suite", "parse_spec"]


class SpecError(InputError):
    """The spec is not valid; the message names key, value and expectation."""


_TOP_KEYS = {
    "name",
    "method",
    "system",
    "stiffness_model",
    "parameters",
    "grid",
    "sample",
    "description",
    "optimise",
    "objective",
    "optimise_bounds",
    "design",
    "duty_cycle",
}
_NOT_AXES = {"n_planets", "planet_angles"}  # they change the model's size
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_NAME_LIMIT = 120  # the store's folder name, with ".zarr", stays well inside 255 bytes
MAX_AXIS_VALUES = 10_000_000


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
        return parse_spec(_dict_to_toml(content), "spec dict", folder=_folder(folder))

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


_TOO_DEEP = (
    "{} is nested too deeply to read: expected the tables and lists of a spec "
    "(docs/spec.md), a few levels deep"
)


def _folder(folder) -> Path:
    return Path.cwd() if folder is None else Path(folder)


def _dict_to_toml(content) -> str:
    if not isinstance(content, dict):
        raise SpecError(f"spec {content!r} is invalid: expected a dict of spec keys")
    try:
        return tomltext.dumps(content)
    except TypeError as err:  # None, objects: not TOML
        raise SpecError(
            f"spec dict cannot be written as TOML ({err}): expected strings, numbers, "
            "booleans, lists and tables"
        ) from None
    except RecursionError:
        raise SpecError(_TOO_DEEP.format("spec dict")) from None


def load_spec(path: str | Path) -> Spec:
    """Read and check the spec file at `path` (system files relative to it)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise SpecError(
            f"spec file {str(path)!r} is not UTF-8 text: expected a TOML file"
        ) from None
    except OSError as err:
        raise SpecError(f"spec file {str(path)!r} cannot be read: {err.strerror}") from None
    return parse_spec(text, source=str(path), folder=path.parent)


def load_suite(path: str | Path) -> list[Path] | None:
    """The specs of a suite file (a TOML with only `suite = [paths]`, relative to
    it), or None if `path` is an ordinary spec."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return None  # load_spec reports it with the right message
    if "suite" not in raw:
        return None
    entries = raw["suite"]
    extra = sorted(set(raw) - {"suite", "description"})
    if extra or not isinstance(entries, list) or not entries:
        raise SpecError(
            f"suite {str(path)!r} is invalid: expected only suite = [spec paths]"
            + (f" (unknown key {extra[0]!r})" if extra else "")
        )
    specs = [path.parent / str(e) for e in entries]
    for spec in specs:
        if not spec.is_file():
            raise SpecError(
                f"suite {str(path)!r} names {str(spec)!r}, which does not exist: "
                "expected a spec file"
            )
        load_spec(spec)  # every spec is checked before the first one runs
    return specs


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
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SpecError(f"{source} is not valid TOML: {err}") from None
    except RecursionError:
        raise SpecError(_TOO_DEEP.format(source)) from None
    unknown = sorted(set(raw) - _TOP_KEYS)
    if unknown:
        raise SpecError(
            f"key {unknown[0]!r} is unknown{did_you_mean(unknown[0], _TOP_KEYS)}: expected "
            f"keys among {sorted(_TOP_KEYS)}"
        )
    name = _required_str(raw, "name")
    if not _NAME.match(name) or len(name) > _NAME_LIMIT:
        raise SpecError(
            f"key 'name' = {name!r} is invalid: expected up to {_NAME_LIMIT} letters, digits, "
            "'_', '.' or '-' (it names the store)"
        )
    method = _choice(raw, "method", None, sorted(METHODS))
    stiffness_model = _choice(raw, "stiffness_model", "system", list(STIFFNESS_MODELS))
    accepted = set(SYSTEM_PARAMETERS) | set(METHODS[method].parameters)
    units: dict = {}
    parameters = {}
    for key, value in _table(raw, "parameters").items():
        parameters[key] = _value(key, value, accepted, method, "[parameters]", units)
    grid_table = dict(_table(raw, "grid"))
    system_axis = grid_table.pop(SYSTEM_AXIS, None)
    definitions = systems if systems is not None else _systems(raw, system_axis, folder)
    if system_axis is not None:
        grid_table = {SYSTEM_AXIS: None, **_table(raw, "grid")}
    grid = {}
    for key, value in grid_table.items():
        if key == SYSTEM_AXIS:
            grid[key] = np.array(list(definitions), dtype=object)
            continue
        if key in parameters:
            raise SpecError(f"[grid] {key!r} is also in [parameters]: expected it in one place")
        if key in _NOT_AXES:
            raise SpecError(
                f"[grid] {key!r} cannot be a survey axis (it changes the model "
                "size): expected it in [parameters]"
            )
        grid[key] = _axis(key, value, accepted, method, units)
    sampling, sample = _sampling(_table(raw, "sample"), accepted, method, parameters, grid)
    if sample:
        grid = {SAMPLE: np.arange(len(next(iter(sample.values())))), **grid}
    optimise, objective, bounds = _optimisation(raw, method, accepted, parameters, grid, sample)
    design = parse_design(raw.get("design"), method, raw)
    duty_cycle = parse_duty_cycle(
        raw.get("duty_cycle"),
        method,
        lambda key, v: _value(key, v, accepted, method, "[duty_cycle]", units),
    )
    if duty_cycle:
        _check_duty_cycle(parameters, grid, sample)
    spec = Spec(
        name=name,
        method=method,
        system=", ".join(definitions),
        stiffness_model=stiffness_model,
        parameters=parameters,
        grid=grid,
        text=text,
        description=str(raw.get("description", "")),
        sample=sample,
        sampling=sampling,
        systems=definitions,
        units=units,
        optimise=optimise,
        objective=objective,
        optimise_bounds=bounds,
        design=design,
        duty_cycle=duty_cycle,
    )
    if check_values:
        _check_system(spec)
    return spec


def _systems(raw: dict, axis, folder: Path | None) -> dict:
    """The spec's gear systems: `system = NAME | PATH`, an inline [system] table, or
    `[grid] system = [...]`; name -> SystemDefinition in order."""
    given = raw.get("system")
    try:
        if axis is not None:
            if given is not None:
                raise SpecError(
                    "key 'system' is given and [grid] system too: expected it in one place"
                )
            if (
                not isinstance(axis, list)
                or not axis
                or not all(isinstance(a, str | dict) for a in axis)
            ):
                raise SpecError(
                    f"[grid] system = {axis!r} is invalid: expected a non-empty list of "
                    "preset names, system-file paths or inline system tables"
                )
            found = [
                parse_system(a, f"inline table {i + 1}", folder, origin="inline [grid] system")
                if isinstance(a, dict)
                else system_definition(a, folder)
                for i, a in enumerate(axis)
            ]
        elif isinstance(given, dict):
            found = [parse_system(given, "[system]", folder, origin="inline [system]")]
        elif isinstance(given, str):
            found = [system_definition(given, folder)]
        elif given is None:
            raise SpecError(
                "key 'system' is missing: expected a preset name, a system file (.toml), "
                "an inline [system] table or [grid] system = [...]"
            )
        else:
            raise SpecError(
                f"key 'system' = {given!r} is invalid: expected a preset name, a system "
                "file path or a [system] table"
            )
    except SystemFileError as err:
        where = "[grid] system" if axis is not None else "key 'system'"
        raise SpecError(f"{where}: {err}") from None
    names = [d.name for d in found]
    duplicate = next((n for n in names if names.count(n) > 1), None)
    if duplicate is not None:
        raise SpecError(
            f"[grid] system names {duplicate!r} twice: expected distinct systems "
            "(a system file's or inline table's `name`, or a file's name, labels it)"
        )
    return dict(zip(names, found, strict=True))


def _required_str(raw, key):
    if key not in raw:
        raise SpecError(f"key {key!r} is missing: expected a string")
    value = raw[key]
    if not isinstance(value, str):
        raise SpecError(f"key {key!r} = {value!r} is invalid: expected a string")
    return value


def _choice(raw, key, default, options):
    value = raw.get(key, default) if default is not None else _required_str(raw, key)
    if value not in options:
        raise SpecError(f"key {key!r} = {value!r} is unknown: expected one of {options}")
    return value


def _table(raw, key):
    value = raw.get(key, {})
    if not isinstance(value, dict):
        raise SpecError(f"key {key!r} = {value!r} is invalid: expected a table [{key}]")
    return value


def _value(name, value, accepted, method, where, units):
    if name not in accepted:
        p = PARAMETERS.get(name)
        if p is not None and p.role == "method":
            raise SpecError(
                f"{where} parameter {name!r} does not apply to method {method!r}: "
                f"expected one of its parameters or a system parameter"
            )
        if p is not None and p.role == "derived":
            raise SpecError(
                f"{where} parameter {name!r} is derived from the drawing data, not an input: "
                "expected the drawing data it follows from (see `survey parameters`)"
            )
        raise SpecError(
            f"{where} parameter {name!r} is unknown{did_you_mean(name, accepted)}: expected "
            f"a parameter of method {method!r} or of the gear system (`survey parameters`, "
            "docs/parameters.md)"
        )
    p = PARAMETERS[name]
    try:
        converted = convert(p, value, where, units)
    except SystemFileError as err:
        raise SpecError(str(err).replace(f"{where}: ", f"{where} ", 1)) from None
    err = rule_error(p, converted, units)
    if err is not None:
        raise SpecError(f"{where} {err}".replace("is invalid", "is out of range"))
    return converted


def _axis(name, value, accepted, method, units):
    where = f"[grid] {name}"
    if isinstance(value, dict):
        if set(value) != {"start", "stop", "num"}:
            raise SpecError(
                f"{where} = {value!r} is invalid: expected a list or {{start, stop, num}}"
            )
        num = value["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise SpecError(f"{where}.num = {num!r} is invalid: expected an integer >= 1")
        if name not in accepted:
            _value(name, value["start"], accepted, method, "[grid]", units)  # raises
        p = PARAMETERS[name]
        if p.kind != "float":
            raise SpecError(
                f"{where} = {value!r} is invalid: {{start, stop, num}} needs a "
                f"real-valued parameter; expected a list for a {p.kind} parameter"
            )
        if num > MAX_AXIS_VALUES:
            raise SpecError(
                f"{where}.num = {num!r} is too large: expected at most {MAX_AXIS_VALUES:,} "
                "values on one axis"
            )
        start = _value(name, value["start"], accepted, method, "[grid]", units)
        stop = _value(name, value["stop"], accepted, method, "[grid]", units)
        if num > 1 and start == stop:
            raise SpecError(f"{where} = {value!r} is invalid: expected distinct values")
        return exact_grid(exact(value["start"], p.unit), exact(value["stop"], p.unit), num)
    elif isinstance(value, list) and value:
        values = np.array([_value(name, v, accepted, method, "[grid]", units) for v in value])
    else:
        raise SpecError(
            f"{where} = {value!r} is invalid: expected a non-empty list or {{start, stop, num}}"
        )
    if len(np.unique(values)) != len(values):
        raise SpecError(f"{where} = {value!r} is invalid: expected distinct values")
    return values


def exact_grid(start: Decimal, stop: Decimal, num: int) -> np.ndarray:
    """The values of a `{start, stop, num}` axis: value i is the nearest double of the
    exact start + i (stop - start) / (num - 1) (np.linspace steps in binary: 37 of its
    141 values over 0-140 um miss their decimal, 15 um among them)."""
    if num == 1:
        return np.array([float(start)])
    if not (start.is_finite() and stop.is_finite()):
        return np.linspace(float(start), float(stop), num)  # refused by the rules
    # value i = (a (num - 1 - i) + b i) / q with integers a, b, q
    start, stop = start.normalize(), stop.normalize()  # 400000000.0 -> 4E+8
    exponent = min(start.as_tuple().exponent, stop.as_tuple().exponent, 0)
    a, b = (int(x.scaleb(-exponent)) for x in (start, stop))
    q = (num - 1) * 10**-exponent
    if max(abs(a), abs(b)) * (num - 1) < 2**53 and q < 2**53:
        # numerators and q exact in float64: one IEEE division rounds the exact quotient
        i = np.arange(num, dtype=np.int64)
        return (a * (num - 1) + i * (b - a)).astype(float) / float(q)
    # Python's int / int rounds the exact quotient too
    return np.array([(a * (num - 1 - i) + b * i) / q for i in range(num)])


def _sampling(table, accepted, method, parameters, grid):
    """[sample]: method, n, seed and {name: [low, high]} bounds -> (settings, rows)."""
    if not table:
        return {}, {}
    unknown = sorted(set(table) - {"method", "n", "seed", "bounds"})
    if unknown:
        raise SpecError(
            f"[sample] key {unknown[0]!r} is unknown: expected method, n, seed, bounds"
        )
    kind = table.get("method", "sobol")
    if kind not in SAMPLERS:
        raise SpecError(f"[sample] method = {kind!r} is unknown: expected one of {SAMPLERS}")
    n, seed = table.get("n", 64), table.get("seed", 0)
    for key, value in (("n", n), ("seed", seed)):
        if (
            isinstance(value, bool)
            or not isinstance(value, int)
            or value < (1 if key == "n" else 0)
        ):
            raise SpecError(
                f"[sample] {key} = {value!r} is invalid: expected an integer "
                f"{'>= 1' if key == 'n' else '>= 0'}"
            )
    bounds = {}
    raw_bounds = table.get("bounds", {})
    if not isinstance(raw_bounds, dict) or not raw_bounds:
        raise SpecError("[sample.bounds] is missing or empty: expected name = [low, high]")
    for name, pair in raw_bounds.items():
        where = f"[sample.bounds] {name}"
        if name in parameters or name in grid or name == SAMPLE:
            raise SpecError(f"{where} is also in [parameters] or [grid]: expected one place")
        if not isinstance(pair, list) or len(pair) != 2:
            raise SpecError(f"{where} = {pair!r} is invalid: expected [low, high]")
        lo, hi = (_value(name, v, accepted, method, "[sample.bounds]", {}) for v in pair)
        if PARAMETERS[name].kind != "float" or not lo < hi:
            raise SpecError(
                f"{where} = {pair!r} is invalid: expected a real-valued parameter with low < high"
            )
        bounds[name] = (lo, hi)
    settings = {
        "method": kind,
        "n": n,
        "seed": seed,
        "bounds": {k: list(v) for k, v in bounds.items()},
    }
    return settings, draw_sample(kind, n, seed, bounds)


def _check_duty_cycle(parameters, grid, sample) -> None:
    """A duty cycle sets torque and speed per load case: nowhere else, and no waveforms."""
    for name in ("torque", "input_speed", "mesh_frequency", LOAD_CASE):
        if name in parameters or name in grid or name in sample:
            raise SpecError(
                f"parameter {name!r} is given with [duty_cycle]: expected the load cases' "
                "torque and input_speed only in [duty_cycle]"
            )
    if parameters.get("history"):
        raise SpecError(
            "[parameters] history = true is given with [duty_cycle]: expected history = "
            "false (waveforms are stored for a sweep, not per load case)"
        )


def _optimisation(raw, method, accepted, parameters, grid, sample):
    """`optimise`, `objective`, `optimise_bounds` -> (names, objective, {name: (low, high)})."""
    given = [k for k in ("optimise", "objective", "optimise_bounds") if k in raw]
    if not given:
        return (), "", {}
    if "optimise" not in raw:
        raise SpecError(f"key {given[0]!r} is given without 'optimise': expected both")
    names = raw["optimise"]
    if method != "perturbation":
        raise SpecError(
            f"key 'optimise' does not apply to method {method!r}: expected method "
            "'perturbation' (the exact optimum is of the perturbation solution)"
        )
    if (
        not isinstance(names, list)
        or not names
        or any(n not in OPTIMISABLE for n in names)
        or len(set(names)) != len(names)
    ):
        raise SpecError(
            f"key 'optimise' = {names!r} is invalid: expected a non-empty list of distinct "
            f"names among {list(OPTIMISABLE)}"
        )
    for n in names:
        if n in parameters or n in grid or n in sample:
            raise SpecError(
                f"key 'optimise' names {n!r}, which is also in [parameters], [grid] or "
                "[sample]: expected an optimised amount only in 'optimise'"
            )
    objective = raw.get("objective", "sun_rotation_peak")
    if objective not in PEAK_OUTPUTS:
        raise SpecError(
            f"key 'objective' = {objective!r} is unknown: expected one of {list(PEAK_OUTPUTS)}"
        )
    table = _table(raw, "optimise_bounds")
    bounds = {n: (0.0, RELIEF_AMOUNT_LIMIT) for n in names}
    for n, pair in table.items():
        where = f"[optimise_bounds] {n}"
        if n not in names:
            raise SpecError(f"{where} is not optimised: expected a name of 'optimise' {names}")
        if not isinstance(pair, list) or len(pair) != 2:
            raise SpecError(f"{where} = {pair!r} is invalid: expected [low, high]")
        lo, hi = (_value(n, v, accepted, method, "[optimise_bounds]", {}) for v in pair)
        if not lo < hi:
            raise SpecError(f"{where} = {pair!r} is invalid: expected low < high")
        bounds[n] = (lo, hi)
    return tuple(names), objective, bounds


_RELIEF_STARTS = {"sun_tpm_start": "sun", "ring_tpm_start": "ring"}
# Axes that never change the resolved system (they enter the physics point by point).
_POINTWISE = {"sun_tpm_amount", "ring_tpm_amount", "damping_ratio"}
_RESOLVED_VALUES = 1000  # axis values resolved one by one; longer axes are sampled


def _check_system(spec: Spec) -> None:
    """Each system with the fixed values, and each grid value on its own, must give a
    valid system; the message names the system and speaks the user's unit.

    Vectorised: relief starts are checked against each system's active profile in one
    array operation, relief amounts and damping need no system at all, and an axis of
    more than _RESOLVED_VALUES other values is resolved at its ends and at
    _RESOLVED_VALUES points between (its interval rules were checked on the ends
    already; a value that fails a system rule between them fails as a point).
    """
    axes = {k: np.asarray(v) for k, v in spec.grid.items() if k in SYSTEM_PARAMETERS}
    axes.update({k: np.array(v) for k, v in spec.sampling.get("bounds", {}).items()})
    for name in spec.systems:
        label = f"system {name!r}: " if len(spec.systems) > 1 else ""
        try:
            base = spec.resolve(name).system
        except ParameterError as err:
            _show_in_user_unit(err, spec)
            raise SpecError(f"[parameters] {label}{err}") from None
        for axis, values in axes.items():
            if axis in _POINTWISE:
                continue
            try:
                if axis in _RELIEF_STARTS:
                    base.check_relief_starts(_RELIEF_STARTS[axis], values)
                    continue
                for v in _representatives(values):
                    value = bool(v) if PARAMETERS[axis].kind == "bool" else v.item()
                    spec.resolve(name, {axis: value})
            except ParameterError as err:
                _show_in_user_unit(err, spec)
                raise SpecError(f"[grid] {axis}: {label}{err}") from None


def _representatives(values: np.ndarray) -> np.ndarray:
    if values.size <= _RESOLVED_VALUES:
        return values
    picks = np.unique(np.linspace(0, values.size - 1, _RESOLVED_VALUES).astype(int))
    return values[picks]


def _show_in_user_unit(err: ParameterError, spec: Spec) -> None:
    if err.name in spec.units:
        err.display = spec.units[err.name]
