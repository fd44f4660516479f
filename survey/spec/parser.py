"""The checks of a survey spec (TOML, docs/spec.md): every key, read and normalised
to SI, as the fields of a `survey.spec.model.Spec`.

Every problem raises SpecError with the key, the value and what was expected;
the CLI turns it into exit code 2 before anything is written. The [design],
[duty_cycle], [sample] and optimise tables are checked in their own modules.
"""

from __future__ import annotations

import re
import tomllib
from decimal import Decimal
from pathlib import Path

import numpy as np

from ..engine.methods import METHODS, SYSTEM_PARAMETERS
from ..engine.store.format import SAMPLE
from ..errors import ParameterError, SpecError, SystemFileError
from ..gears import STIFFNESS_MODELS
from ..gears.names import SYSTEM_AXIS
from ..gears.schema import PARAMETERS, did_you_mean
from ..gears.systemfile import convert, parse_system, rule_error, system_definition
from ..gears.units import exact
from . import tomltext
from .design import parse_design
from .duty import LOAD_CASE, parse_duty_cycle
from .optimise import parse_optimise
from .sampling import parse_sample

__all__ = [
    "check_suite_entry",
    "check_systems",
    "dict_to_toml",
    "exact_grid",
    "read_spec_file",
    "spec_fields",
    "suite_entries",
]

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

_TOO_DEEP = (
    "{} is nested too deeply to read: expected the tables and lists of a spec "
    "(docs/spec.md), a few levels deep"
)


def dict_to_toml(content) -> str:
    """A spec given as a dict, written as TOML text in the dict's key order."""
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


def read_spec_file(path: Path) -> str:
    """The text of the spec file at `path`."""
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise SpecError(
            f"spec file {str(path)!r} is not UTF-8 text: expected a TOML file"
        ) from None
    except OSError as err:
        raise SpecError(f"spec file {str(path)!r} cannot be read: {err.strerror}") from None


def suite_entries(path: Path) -> list[Path] | None:
    """The spec paths a suite file (only `suite = [paths]`, relative to it) lists, or
    None if `path` is an ordinary spec."""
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
    return [path.parent / str(e) for e in entries]


def check_suite_entry(suite: Path, spec: Path) -> None:
    """SpecError unless the spec file `spec` that `suite` names exists."""
    if not spec.is_file():
        raise SpecError(
            f"suite {str(suite)!r} names {str(spec)!r}, which does not exist: expected a spec file"
        )


def spec_fields(text: str, source: str, folder: Path | None, systems: dict | None) -> dict:
    """The checked fields of a `Spec` from its TOML text, all but `text` itself
    (`survey.spec.model.parse_spec` gives the meaning of the arguments)."""
    raw = _toml(text, source)
    name = _name(raw)
    method = _choice(raw, "method", None, sorted(METHODS))
    stiffness_model = _choice(raw, "stiffness_model", "system", list(STIFFNESS_MODELS))
    accepted = set(SYSTEM_PARAMETERS) | set(METHODS[method].parameters)
    units: dict = {}

    def value(where, record=True):  # the converter of one table's values
        return lambda key, v: _value(key, v, accepted, method, where, units if record else {})

    parameters = {}
    for key, v in _table(raw, "parameters").items():
        parameters[key] = value("[parameters]")(key, v)
    grid_table = dict(_table(raw, "grid"))
    system_axis = grid_table.pop(SYSTEM_AXIS, None)
    definitions = systems if systems is not None else _systems(raw, system_axis, folder)
    if system_axis is not None:
        grid_table = {SYSTEM_AXIS: None, **_table(raw, "grid")}
    grid = _grid(grid_table, parameters, definitions, accepted, method, units)
    sampling, sample = parse_sample(
        _table(raw, "sample"), value("[sample.bounds]", record=False), parameters, grid
    )
    if sample:
        grid = {SAMPLE: np.arange(len(next(iter(sample.values())))), **grid}
    optimise, objective, bounds = parse_optimise(
        raw, method, value("[optimise_bounds]", record=False), parameters, grid, sample
    )
    design = parse_design(raw.get("design"), method, raw)
    duty_cycle = parse_duty_cycle(raw.get("duty_cycle"), method, value("[duty_cycle]"))
    if duty_cycle:
        _check_duty_cycle(parameters, grid, sample)
    return {
        "name": name,
        "method": method,
        "system": ", ".join(definitions),
        "stiffness_model": stiffness_model,
        "parameters": parameters,
        "grid": grid,
        "description": str(raw.get("description", "")),
        "sample": sample,
        "sampling": sampling,
        "systems": definitions,
        "units": units,
        "optimise": optimise,
        "objective": objective,
        "optimise_bounds": bounds,
        "design": design,
        "duty_cycle": duty_cycle,
    }


def _toml(text: str, source: str) -> dict:
    """The spec's TOML as a dict, its top-level keys known."""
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
    return raw


def _name(raw: dict) -> str:
    name = _required_str(raw, "name")
    if not _NAME.match(name) or len(name) > _NAME_LIMIT:
        raise SpecError(
            f"key 'name' = {name!r} is invalid: expected up to {_NAME_LIMIT} letters, digits, "
            "'_', '.' or '-' (it names the store)"
        )
    return name


def _grid(table: dict, parameters, definitions, accepted, method, units) -> dict:
    """[grid]: axis name -> values, in the table's order (`system` holds names)."""
    grid = {}
    for key, value in table.items():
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
    return grid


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
    except SystemFileError as err:  # the system file's own error, met here
        err.within("[grid] system: " if axis is not None else "key 'system': ")
        raise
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
    converted = convert(p, value, f"{where} ", units, error=SpecError)
    err = rule_error(p, converted, units, problem="is out of range")
    if err is not None:
        raise SpecError(f"{where} {err}")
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


_RELIEF_STARTS = {"sun_tpm_start": "sun", "ring_tpm_start": "ring"}
# Axes that never change the resolved system (they enter the physics point by point).
_POINTWISE = {"sun_tpm_amount", "ring_tpm_amount", "damping_ratio"}
_RESOLVED_VALUES = 1000  # axis values resolved one by one; longer axes are sampled


def check_systems(spec) -> None:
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
            err.within(f"[parameters] {label}")
            raise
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
                err.within(f"[grid] {axis}: {label}")
                raise


def _representatives(values: np.ndarray) -> np.ndarray:
    if values.size <= _RESOLVED_VALUES:
        return values
    picks = np.unique(np.linspace(0, values.size - 1, _RESOLVED_VALUES).astype(int))
    return values[picks]


def _show_in_user_unit(err: ParameterError, spec) -> None:
    if err.name in spec.units:
        err.display = spec.units[err.name]
