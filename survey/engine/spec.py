"""The survey spec (TOML, SPEC section 2): read, check, normalise to SI.

Every problem raises SpecError with the key, the value and what was expected;
the CLI turns it into exit code 2 before anything is written.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..gears import PARAMETERS, PRESETS, STIFFNESS_MODELS, GearSystem, ParameterError, preset
from ..gears.parameters import Parameter
from .methods import METHOD_PARAMETERS, METHODS, describe
from .sampling import SAMPLE, SAMPLERS, draw_sample
from .units import to_si

__all__ = ["Spec", "SpecError", "load_spec", "load_suite", "parse_spec"]


class SpecError(ValueError):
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
}
_NOT_AXES = {"n_planets", "planet_angles"}  # they change the model's size
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class Spec:
    """A checked survey spec, all values SI.

    parameters: fixed values by name; grid: axis name -> 1-D values, spec order.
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

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.grid.values())

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    @property
    def hash(self) -> str:
        """sha256 of the normalised content (comments and layout do not count)."""
        content = {
            "name": self.name,
            "method": self.method,
            "system": self.system,
            "stiffness_model": self.stiffness_model,
            "parameters": {k: _jsonable(v) for k, v in sorted(self.parameters.items())},
            "grid": [[k, _jsonable(v)] for k, v in self.grid.items()],
        }
        if self.sampling:
            content["sample"] = {k: _jsonable(v) for k, v in sorted(self.sampling.items())}
        return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()

    def method_value(self, name: str):
        """Fixed value of a method parameter (its default when not given)."""
        return self.parameters.get(name, METHODS[self.method].parameters[name])

    def base_system(self) -> GearSystem:
        """The preset with the fixed system parameters applied."""
        system = {k: v for k, v in self.parameters.items() if k in PARAMETERS}
        return preset(self.system).replace(**system)


def _jsonable(value):
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    if isinstance(value, float):
        return repr(value)  # exact, and NaN-safe
    return value


def load_spec(path: str | Path) -> Spec:
    """Read and check the spec file at `path`."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise SpecError(f"spec file {str(path)!r} cannot be read: {err.strerror}") from None
    return parse_spec(text, source=str(path))


def load_suite(path: str | Path) -> list[Path] | None:
    """The specs of a suite file (a TOML with only `suite = [paths]`, relative to
    it), or None if `path` is an ordinary spec."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError):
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


def parse_spec(text: str, source: str = "<spec>", check_values: bool = True) -> Spec:
    """Check a spec's TOML text and normalise it (see SPEC section 2).

    check_values=False skips building a system for every grid value: for workers
    re-reading a spec that `survey run` has already checked.
    """
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SpecError(f"{source} is not valid TOML: {err}") from None
    unknown = sorted(set(raw) - _TOP_KEYS)
    if unknown:
        raise SpecError(f"key {unknown[0]!r} is unknown: expected keys among {sorted(_TOP_KEYS)}")
    name = _required_str(raw, "name")
    if not _NAME.match(name):
        raise SpecError(
            f"key 'name' = {name!r} is invalid: expected letters, digits, '_', "
            "'.' or '-' (it names the store)"
        )
    method = _choice(raw, "method", None, sorted(METHODS))
    system = _choice(raw, "system", None, sorted(PRESETS))
    stiffness_model = _choice(raw, "stiffness_model", "fourier", list(STIFFNESS_MODELS))
    accepted = set(PARAMETERS) | set(METHODS[method].parameters)
    parameters = {}
    for key, value in _table(raw, "parameters").items():
        parameters[key] = _value(key, value, accepted, method, where="[parameters]")
    grid = {}
    for key, value in _table(raw, "grid").items():
        if key in parameters:
            raise SpecError(f"[grid] {key!r} is also in [parameters]: expected it in one place")
        if key in _NOT_AXES:
            raise SpecError(
                f"[grid] {key!r} cannot be a survey axis (it changes the model "
                "size): expected it in [parameters]"
            )
        grid[key] = _axis(key, value, accepted, method)
    sampling, sample = _sampling(_table(raw, "sample"), accepted, method, parameters, grid)
    if sample:
        grid = {SAMPLE: np.arange(len(next(iter(sample.values())))), **grid}
    spec = Spec(
        name=name,
        method=method,
        system=system,
        stiffness_model=stiffness_model,
        parameters=parameters,
        grid=grid,
        text=text,
        description=str(raw.get("description", "")),
        sample=sample,
        sampling=sampling,
    )
    if check_values:
        _check_system(spec)
    return spec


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


def _value(name, value, accepted, method, where):
    if name not in accepted:
        if name in METHOD_PARAMETERS:
            raise SpecError(
                f"{where} parameter {name!r} does not apply to method {method!r}: "
                f"expected one of its parameters or a system parameter"
            )
        raise SpecError(
            f"{where} parameter {name!r} is unknown: expected a name from SPEC "
            f"section 2 (e.g. {', '.join(sorted(accepted)[:6])}, ...)"
        )
    p = describe(name)
    converted = _convert(p, value, where)
    if p.check is not None and not p.check(converted):
        raise SpecError(
            f"{where} parameter {name!r} = {value!r} is out of range: expected {p.rule}"
        )
    return converted


def _convert(p: Parameter, value, where):
    bad = f"{where} parameter {p.name!r} = {value!r} has the wrong type: expected "
    if p.kind == "bool":
        if not isinstance(value, bool):
            raise SpecError(bad + "true or false")
        return value
    if p.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise SpecError(bad + "an integer")
        return value
    if p.kind == "angles":
        if not isinstance(value, list) or not value:
            raise SpecError(bad + f"a list of angles [{p.unit}]")
        return tuple(_number(p, v, bad) for v in value)
    return _number(p, value, bad)


def _number(p: Parameter, value, bad):
    if isinstance(value, bool):
        raise SpecError(bad + f"a number [{p.unit}]")
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, str):
        try:
            return to_si(value, p.unit)
        except ValueError as err:
            raise SpecError(bad.replace("has the wrong type", "is invalid") + str(err)) from None
    raise SpecError(bad + f"a number [{p.unit}] or a string such as '75 um'")


def _axis(name, value, accepted, method):
    where = f"[grid] {name}"
    if isinstance(value, dict):
        if set(value) != {"start", "stop", "num"}:
            raise SpecError(
                f"{where} = {value!r} is invalid: expected a list or {{start, stop, num}}"
            )
        num = value["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise SpecError(f"{where}.num = {num!r} is invalid: expected an integer >= 1")
        p = describe(name) if name in accepted else None
        if p is None:
            _value(name, value["start"], accepted, method, "[grid]")  # raises: unknown name
        if p.kind != "float":
            raise SpecError(
                f"{where} = {value!r} is invalid: {{start, stop, num}} needs a "
                f"real-valued parameter; expected a list for a {p.kind} parameter"
            )
        start = _value(name, value["start"], accepted, method, "[grid]")
        stop = _value(name, value["stop"], accepted, method, "[grid]")
        values = np.linspace(start, stop, num)
    elif isinstance(value, list) and value:
        values = np.array([_value(name, v, accepted, method, "[grid]") for v in value])
    else:
        raise SpecError(
            f"{where} = {value!r} is invalid: expected a non-empty list or {{start, stop, num}}"
        )
    if len(np.unique(values)) != len(values):
        raise SpecError(f"{where} = {value!r} is invalid: expected distinct values")
    return values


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
        lo, hi = (_value(name, v, accepted, method, "[sample.bounds]") for v in pair)
        if describe(name).kind != "float" or not lo < hi:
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


def _check_system(spec: Spec) -> None:
    """Each fixed value and each grid value on its own must give a valid system."""
    try:
        base = spec.base_system()
    except ParameterError as err:
        raise SpecError(f"[parameters] {err}") from None
    axes = dict(spec.grid)
    axes.update({k: np.array(v) for k, v in spec.sampling.get("bounds", {}).items()})
    for name, values in axes.items():
        if name not in PARAMETERS:
            continue
        for v in values:
            value = bool(v) if PARAMETERS[name].kind == "bool" else v.item()
            try:
                base.replace(**{name: value})
            except ParameterError as err:
                raise SpecError(f"[grid] {name}: {err}") from None
