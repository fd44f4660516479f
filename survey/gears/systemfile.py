"""Gear system files (TOML): a planetary gear from its drawing data.

A system file holds flat parameters of the schema (values in SI or as unit
strings such as "82.8 mm"), an optional `[documented]` table and optional
`[sun_mesh_stiffness]` / `[ring_mesh_stiffness]` tables::

    name = "my-gearbox"
    sun_teeth = 30
    planet_teeth = 33
    ring_teeth = 96
    module = "2 mm"
    ...
    [documented]              # values measured for this drawing (FE, test rig)
    sun_contact_ratio = 1.58

    [sun_mesh_stiffness]
    source = "fourier"        # or "sampled"; or "geometry" / "iso6336" (estimates, no data)
    harmonics = [[-68.91e6, -12.06e6], ...]     # c_l = [re, im] [N/m], l = 1, 2, ...
    harmonics_with_tpm = [[...], ...]           # optional: with relief
    # source = "sampled": samples = [...] [N/m] over one mesh cycle (t = j / n), or
    # file = "sun_mesh.csv" (one value per line); samples_with_tpm / file_with_tpm

Values in `[documented]` and the mesh stiffness data hold for this file's own
drawing: a spec that changes the drawing (teeth, module, pressure angle,
profile shifts, tip diameters, face width) drops them, and they are derived
again from the new drawing. Every other stated value is kept.

The two presets of Bahk & Parker (2013) ship in this format (package data in
`survey/gears/systems/`).
"""

from __future__ import annotations

import csv
import functools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from survey.errors import InputError, SystemFileError

from .drawing import ESTIMATES, MeshData, Resolved, resolve_system
from .parameters import ParameterError
from .schema import PARAMETERS, Parameter, did_you_mean
from .units import to_si

__all__ = [
    "GEOMETRY",
    "PRESETS",
    "PRESET_DIR",
    "SystemDefinition",
    "load_system",
    "parse_system",
    "system_definition",
]

PRESET_DIR = Path(__file__).parent / "systems"
PRESETS = tuple(sorted(p.stem for p in PRESET_DIR.glob("*.toml")))
# Drawing data: changing any of these makes documented values and stiffness data stale.
GEOMETRY = frozenset(
    {
        "sun_teeth",
        "planet_teeth",
        "ring_teeth",
        "module",
        "diametral_pitch",
        "pressure_angle",
        "sun_profile_shift",
        "planet_profile_shift",
        "ring_profile_shift",
        "addendum_coefficient",
        "sun_tip_diameter",
        "planet_tip_diameter",
        "ring_tip_diameter",
        "face_width",
    }
)
STATED_ROLES = ("model", "drawing")
_MESH_KEYS = {
    "fourier": {"source", "harmonics", "harmonics_with_tpm"},
    "sampled": {"source", "samples", "samples_with_tpm", "file", "file_with_tpm"},
    # estimates from the drawing, no data: the choice holds for any drawing
    **{estimate: {"source"} for estimate in ESTIMATES},
}


@dataclass(frozen=True, eq=False)  # compared and hashed by identity: a cache key
class SystemDefinition:
    """A gear system as stated: values (SI), documented values, mesh data, units.

    resolve() derives the full system, with a spec's overrides on top.
    """

    name: str
    stated: dict
    documented: dict = field(default_factory=dict)
    meshes: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)  # name -> (unit as written, size in SI)
    origin: str = ""
    description: str = ""

    def merged(self, overrides: dict | None = None) -> tuple[dict, dict]:
        """(stated values, mesh data) with `overrides` applied: documented values and
        mesh data are dropped when the overrides change the drawing."""
        overrides = overrides or {}
        changed = any(
            name in GEOMETRY and self.stated.get(name) != value
            for name, value in overrides.items()
        )
        if changed:
            return {**self.stated, **overrides}, _estimates(self.meshes)
        return {**self.stated, **self.documented, **overrides}, dict(self.meshes)

    def resolve(self, overrides: dict | None = None) -> Resolved:
        """The derived system; ParameterError says which rule fails, in the user's unit."""
        stated, meshes = self.merged(overrides)
        try:
            return resolve_system(stated, meshes)
        except ParameterError as err:
            err.display = self.units.get(err.name)
            raise

    def content(self) -> dict:
        """Everything that determines the system, JSON-able (for the spec hash)."""
        return {
            "stated": _jsonable(self.stated),
            "documented": _jsonable(self.documented),
            "meshes": {
                mesh: {
                    "source": d.source,
                    "harmonics": _jsonable(d.harmonics),
                    "harmonics_tpm": _jsonable(d.harmonics_tpm),
                    "mean": _jsonable(d.mean),
                }
                for mesh, d in sorted(self.meshes.items())
            },
        }


def _estimates(meshes: dict) -> dict:
    """The meshes whose source is an estimate from the drawing (kept for a new drawing)."""
    return {mesh: d for mesh, d in meshes.items() if d.source in ESTIMATES}


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in sorted(value.items())}
    if isinstance(value, tuple | list):
        return [_jsonable(v) for v in value]
    if isinstance(value, complex):
        return [repr(value.real), repr(value.imag)]
    if isinstance(value, float):
        return repr(value)  # exact, and NaN-safe
    return value


def system_definition(
    name: str, folder: Path | None = None, chain: tuple[Path, ...] = ()
) -> SystemDefinition:
    """A preset by name, or a system file by path (relative to `folder`).

    chain: the files whose `base` led here (a file met again is a cycle)."""
    if name in PRESETS:
        return load_system(PRESET_DIR / f"{name}.toml", origin=f"preset {name}", chain=chain)
    path = Path(name)
    if path.suffix != ".toml":
        raise SystemFileError(
            f"system {name!r} is unknown: expected a preset ({', '.join(PRESETS)}) or the "
            "path of a system file ending in .toml"
        )
    if folder is not None and not path.is_absolute():
        path = folder / path
    return load_system(path, chain=chain)


def load_system(
    path: str | Path, origin: str | None = None, chain: tuple[Path, ...] = ()
) -> SystemDefinition:
    """Read and check the system file at `path` (chain: as for `system_definition`)."""
    path = Path(path)
    if path.resolve() in chain:
        cycle = " -> ".join(repr(str(p)) for p in (*chain, path.resolve()))
        raise SystemFileError(
            f"system file {str(chain[-1])!r}: key 'base' = {str(path)!r} closes a cycle of "
            f"bases ({cycle}): expected a chain of bases that ends in a preset or in a file "
            "without 'base'"
        )
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        reason = getattr(err, "strerror", None) or str(err)
        raise SystemFileError(f"system file {str(path)!r} cannot be read: {reason}") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SystemFileError(f"system file {str(path)!r} is not valid TOML: {err}") from None
    raw.setdefault("name", path.stem)
    # An absolute origin: a store's provenance names the file from any working directory
    # (`survey run --reuse` rebuilds an old spec's systems from it).
    return parse_system(
        raw,
        where=f"system file {str(path)!r}",
        folder=path.parent,
        origin=origin or str(path.resolve()),
        chain=(*chain, path.resolve()),
    )


def parse_system(
    raw: dict,
    where: str,
    folder: Path | None = None,
    origin: str = "",
    chain: tuple[Path, ...] = (),
) -> SystemDefinition:
    """Check a system table (from a file, or a spec's inline [system] table).

    `base = "<preset or file>"` starts from another system: its values are kept
    unless this table states them (or changes the drawing, see `SystemDefinition`).
    chain: the files read so far along `base` (the table's own file last), so that a
    cycle of bases is refused, not followed for ever.
    """
    raw = dict(raw)
    name = raw.pop("name", "system")
    description = str(raw.pop("description", ""))
    base = raw.pop("base", None)
    if not isinstance(name, str) or not name:
        raise SystemFileError(f"{where}: key 'name' = {name!r} is invalid: expected a string")
    units: dict = {}
    documented = _values(raw.pop("documented", {}), f"{where} [documented]", units)
    meshes = {}
    for mesh in ("sun", "ring"):
        table = raw.pop(f"{mesh}_mesh_stiffness", None)
        if table is not None:
            meshes[mesh] = _mesh_data(table, f"{where} [{mesh}_mesh_stiffness]", folder)
    stated = _values(raw, where, units)
    if base is not None:
        if not isinstance(base, str):
            raise SystemFileError(f"{where}: key 'base' = {base!r} is invalid: expected a name")
        parent = system_definition(base, folder, chain)
        changed = any(k in GEOMETRY and parent.stated.get(k) != v for k, v in stated.items())
        kept = {} if changed else {k: v for k, v in parent.documented.items() if k not in stated}
        documented = {**kept, **documented}
        meshes = {**(_estimates(parent.meshes) if changed else parent.meshes), **meshes}
        stated = {**parent.stated, **stated}
        units = {**parent.units, **units}
        description = description or parent.description
    return SystemDefinition(
        name=name,
        stated=stated,
        documented=documented,
        meshes=meshes,
        units=units,
        origin=origin,
        description=description,
    )


def _values(table, where: str, units: dict) -> dict:
    if not isinstance(table, dict):
        raise SystemFileError(f"{where} = {table!r} is invalid: expected a table")
    out = {}
    for key, value in table.items():
        p = PARAMETERS.get(key)
        if p is None or p.role not in STATED_ROLES:
            hint = (
                "it is derived, not an input"
                if p is not None and p.role == "derived"
                else "a survey setting belongs in the spec"
                if p is not None
                else "see `survey parameters`"
            )
            near = did_you_mean(key, [n for n, q in PARAMETERS.items() if q.role in STATED_ROLES])
            raise SystemFileError(
                f"{where}: parameter {key!r} is not a gear-system parameter{near} ({hint}): "
                "expected one of the model or drawing parameters"
            )
        out[key] = convert(p, value, f"{where}: ", units)
        err = rule_error(p, out[key], units)
        if err is not None:
            raise SystemFileError(f"{where}: {err}")
    return out


def rule_error(
    p: Parameter, value, units: dict, problem: str = ParameterError.problem
) -> ParameterError | None:
    """The ParameterError of a converted value that breaks its schema rule (shown in the
    unit the user wrote, `problem` the words for what is wrong), or None."""
    if p.check is None or p.kind == "angles" or p.check(value):
        return None
    err = ParameterError(p.name, value, p.rule)
    err.display = units.get(p.name)
    err.problem = problem
    return err


def convert(
    p: Parameter,
    value,
    where: str,
    units: dict | None = None,
    error: type[InputError] = SystemFileError,
):
    """A spec or system-file value of parameter `p` in SI; `units` records the unit
    the user wrote. `error` (SystemFileError, or SpecError for a spec's value) names the
    parameter, the value and the expectation, after `where` (the words naming the
    table, with their punctuation: "system file 'a.toml': ", "[parameters] ")."""
    refuse = functools.partial(_refusal, p, value, where, error)
    if p.kind == "bool":
        if not isinstance(value, bool):
            raise refuse("true or false")
        return value
    if p.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise refuse("an integer")
        return value
    if p.kind == "str":
        if not isinstance(value, str):
            raise refuse(f"a string ({p.rule})")
        return value
    if p.kind == "angles":
        if not isinstance(value, list) or not value:
            raise refuse(f"a list of angles [{p.unit}]")
        return tuple(_number(p, v, refuse, units) for v in value)
    return _number(p, value, refuse, units)


def _refusal(p: Parameter, value, where: str, error, expected: str, problem="has the wrong type"):
    """The error for a value of `p` that cannot be converted (see `convert`)."""
    return error(f"parameter {p.name!r} = {value!r} {problem}: expected {expected}").within(where)


def _number(p: Parameter, value, refuse, units):
    if isinstance(value, bool):
        raise refuse(f"a number [{p.unit}]")
    if isinstance(value, int | float):
        number = float(value)
    elif isinstance(value, str):
        try:
            number, display = to_si(value, p.unit)
        except ValueError as err:
            raise refuse(str(err), "is invalid") from None
        if units is not None:
            units[p.name] = display
    else:
        raise refuse(f"a number [{p.unit}] or a string such as '75 um'")
    if math.isnan(number):
        raise refuse("a number, not NaN", "is invalid")
    return number


def _mesh_data(table, where: str, folder: Path | None) -> MeshData:
    if not isinstance(table, dict):
        raise SystemFileError(f"{where} = {table!r} is invalid: expected a table")
    source = table.get("source")
    if source not in _MESH_KEYS:
        raise SystemFileError(
            f"{where}: source = {source!r} is invalid: expected one of {sorted(_MESH_KEYS)} "
            "(a rectangular stiffness is given by <mesh>_stiffness_max / _min)"
        )
    unknown = sorted(set(table) - _MESH_KEYS[source])
    if unknown:
        raise SystemFileError(
            f"{where}: key {unknown[0]!r} is unknown for source {source!r}: expected "
            f"{sorted(_MESH_KEYS[source])}"
        )
    if source in ESTIMATES:
        return MeshData(source, (), ())
    if source == "fourier":
        harmonics = _harmonics(table.get("harmonics"), f"{where} harmonics")
        with_tpm = table.get("harmonics_with_tpm")
        tpm = (
            harmonics if with_tpm is None else _harmonics(with_tpm, f"{where} harmonics_with_tpm")
        )
        return MeshData("fourier", harmonics, tpm)
    samples = _samples(table, "", where, folder)
    if samples is None:
        raise SystemFileError(f"{where}: expected samples = [...] or file = 'curve.csv'")
    return MeshData.from_samples(samples, _samples(table, "_with_tpm", where, folder))


def _harmonics(value, where: str) -> tuple[complex, ...]:
    ok = (
        isinstance(value, list)
        and value
        and all(
            isinstance(c, list)
            and len(c) == 2
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in c)
            for c in value
        )
    )
    if not ok:
        raise SystemFileError(
            f"{where} = {value!r} is invalid: expected a list of [real, imaginary] pairs "
            "[N/m], one per harmonic l = 1, 2, ..."
        )
    return tuple(complex(float(re), float(im)) for re, im in value)


def _samples(table, suffix: str, where: str, folder: Path | None):
    inline, file = table.get(f"samples{suffix}"), table.get(f"file{suffix}")
    if inline is not None and file is not None:
        raise SystemFileError(f"{where}: samples{suffix} and file{suffix}: expected one of them")
    source = f"samples{suffix}"
    if file is not None:
        path = Path(str(file))
        path = folder / path if folder is not None and not path.is_absolute() else path
        source = f"file{suffix} {str(path)!r}"
        inline = _sample_file(path, f"{where}: {source}")
    if inline is None:
        return None
    if (
        not isinstance(inline, list)
        or len(inline) < 8
        or not all(isinstance(x, int | float) and math.isfinite(x) and x > 0 for x in inline)
    ):
        raise SystemFileError(
            f"{where}: {source} is invalid: expected 8 or more positive stiffness "
            "values [N/m], equally spaced over one mesh cycle"
        )
    return inline


def _sample_file(path: Path, where: str) -> list[float]:
    """The stiffness values [N/m] of a sampled-stiffness file: the last column of each
    row, '#' comments and one header row (the first) left out; a row whose value is not
    a number is refused with its line."""
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            rows = [
                (line, r)
                for line, r in enumerate(csv.reader(handle), start=1)
                if r and not r[0].lstrip().startswith("#")
            ]
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise SystemFileError(f"{where} cannot be read: {err}") from None
    if rows and not _is_number(rows[0][1][-1]):
        rows = rows[1:]  # a header
    for line, row in rows:
        if not _is_number(row[-1]):
            raise SystemFileError(
                f"{where} line {line}: {row[-1]!r} is not a number: expected one stiffness "
                "value [N/m] per row (the last column), after at most one header row"
            )
    return [float(row[-1]) for _, row in rows]


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
