"""Unit strings at the edges ("75 um", "30 deg", "500 Nm", "3000 rpm", "9 1/in"),
converted to SI once, when a spec or a system file is read. Inside, everything is SI.

pint does the parsing and conversion (it knows every unit a gear drawing uses), in
decimal arithmetic: a value is the nearest double of its exact value, so "15 um" is
1.5e-05, the same double as the literal 15e-6 (binary arithmetic, 15 * 1e-06, gives
1.4999999999999999e-05, which `ds.sel(sun_tpm_amount=15e-6)` does not find). pint is
imported on first use only, so specs written in SI numbers never load it.

Spellings of the shop floor that pint reads otherwise or not at all are rewritten
first: "Nm", "kNm", "Nmm" (newton metres, not a pint name), "RPM", "r/min",
"rev/min", "U/min" (revolutions per minute), "min-1", the micro sign and the
middle dot. A rate counts revolutions where the one side has an angle and the
other not, as DIN 1301 reads a rotational speed n: "3000 1/min", "3000 min^-1" and
"50 Hz" are 3000 rpm as a speed in rad/s, and "3000 rpm" is 50 Hz as a frequency.

Importing pint and building its registry costs about half a second, more than the
rest of reading a spec. The units of gear drawings and system files ("75 um",
"20 deg", "2.2 kg", "698e6 N/m", ...) are therefore looked up in `_SIZES`, the exact
decimal sizes pint gives them (tests/gears/test_units.py checks every entry against pint);
anything else, and every message, goes through pint.
"""

from __future__ import annotations

import decimal
import functools
import re
from decimal import Decimal

__all__ = ["exact", "scale", "to_si"]

_SPELLINGS = {"μ": "u", "µ": "u", "·": "*", "⋅": "*", "°": " deg"}
_SHOP_FLOOR = (
    # newton metres in one word (with a prefix on N, or N mm); lower-case "nm" stays nm
    (re.compile(r"(?<![A-Za-z])([kMm]?)Nm(m?)(?![A-Za-z])"), r"\1N*m\2"),
    (re.compile(r"(?<![A-Za-z])(?:RPM|r/min|rev/min|U/min)(?![A-Za-z/])"), "rpm"),
    (re.compile(r"(?<![A-Za-z])(?:rev/s|r/s)(?![A-Za-z/])"), "rps"),
    (re.compile(r"(?<![A-Za-z])(min|s)-1(?!\d)"), r"\1^-1"),  # min-1: min^-1
)
_NUMBER = re.compile(r"^\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
# Enough digits that rounding the decimal result to a double is the only rounding.
_CONTEXT = decimal.Context(prec=40)
# A number `_SIZES` may serve: pint reads an integer part with a leading zero ("007")
# otherwise, so such numbers go to pint.
_PLAIN_NUMBER = re.compile(r"^\s*[-+]?(?:(?:0|[1-9]\d*)(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?")
# (unit as written after the rewrites, SI unit) -> its exact size in SI, as pint's
# decimal registry gives it (the digits of pint's pi included).
_SIZES = {
    (written, unit): Decimal(size)
    for unit, sizes in {
        "m": {
            **{"m": "1", "mm": "0.001", "um": "0.000001", "cm": "0.01", "nm": "1E-9"},
            "in": "0.02540000000000000000000000000",
        },
        "rad": {"rad": "1", "deg": "0.01745329251994329576923690768", "mrad": "0.001"},
        "kg": {"kg": "1", "g": "0.001"},
        "N/m": {"N/m": "1", "N/mm": "1E+3", "N/um": "1E+6"},
        "Pa": {"Pa": "1", "MPa": "1E+6", "GPa": "1E+9", "N/mm^2": "1E+6"},
        "N m": {"N m": "1", "N*m": "1", "kN*m": "1E+3", "N*mm": "0.001"},
        "1/m": {"1/m": "1", "1/mm": "1E+3", "1/in": "39.37007874015748031496062990"},
        "kg/m^3": {"kg/m^3": "1", "g/cm^3": "1E+3"},
        "Hz": {"Hz": "1", "kHz": "1E+3", "rpm": "0.01666666666666666666666666666666666666667"},
        "rad/s": {
            "rad/s": "1",
            "rpm": "0.1047197551196597746154214461",
            "Hz": "6.283185307179586476925286766",
        },
    }.items()
    for written, size in sizes.items()
}

# What a quantity of each dimension is, in the words of the message; the first unit
# of each kind is the example.
_KINDS = {
    "m": ("a length", "75 um"),
    "rad": ("an angle", "30 deg"),
    "Hz": ("a frequency", "1.8 kHz"),
    "rad/s": ("a rotational speed", "3000 rpm"),
    "N m": ("a torque", "1.13 kN*m"),
    "N": ("a force", "2.5 kN"),
    "N/m": ("a stiffness (force per length)", "698e6 N/m"),
    "N/m^2": ("a stiffness per face width", "14 N/(mm um)"),
    "kg": ("a mass", "2.2 kg"),
    "kg/m^3": ("a density", "7850 kg/m^3"),
    "1/m": ("a reciprocal length", "9 1/in"),
    "s": ("a time", "2 ms"),
}


@functools.cache
def _registry():
    import pint

    return pint.UnitRegistry(non_int_type=Decimal)


def exact(value, unit: str) -> Decimal:
    """The exact decimal value in SI of a spec number (as written: its shortest repr)
    or of a unit string ("<number> <unit>", see `to_si`)."""
    if isinstance(value, str):
        return _convert(value, unit)[0]
    return Decimal(repr(value))


def to_si(value: str, unit: str) -> tuple[float, tuple[str, float]]:
    """Convert "<number> <unit>" to the SI unit `unit` ("m", "rad", "N m", "1", ...).

    Returns (value in SI, the nearest double of its exact value; (unit as written,
    its size in SI)) so that messages can speak the user's unit. ValueError says
    what was expected: the kind of quantity, its SI unit and an example.
    """
    si, written, size = _convert(value, unit)
    return float(si), (written, float(size))


def _convert(value: str, unit: str) -> tuple[Decimal, str, Decimal]:
    text = value
    for spelled, plain in _SPELLINGS.items():
        text = text.replace(spelled, plain)
    for pattern, plain in _SHOP_FLOOR:
        text = pattern.sub(plain, text)
    if _NUMBER.match(text) is None:
        raise ValueError(_expected(unit, value, "it does not start with a number"))
    written = _NUMBER.sub("", text).strip() or unit
    size = _SIZES.get((written, unit))
    number = _PLAIN_NUMBER.match(text)
    if size is not None and number is not None and number.end() == _NUMBER.match(text).end():
        with decimal.localcontext(_CONTEXT):
            return Decimal(number.group().strip()) * size, written, size
    ureg = _registry()
    target = ureg.Unit("dimensionless" if unit == "1" else unit)
    try:
        quantity = ureg.Quantity(text)
    except Exception:  # noqa: BLE001 - pint raises many kinds; all mean "not a unit"
        raise ValueError(_expected(unit, value, f"{written!r} is not a unit")) from None
    size = _size(ureg, quantity.units, target)
    if size is None:
        found = _kind(ureg, quantity.units)
        hint = ""
        if found == _KINDS["N/m^2"][0] and _kind(ureg, target) == _KINDS["N/m"][0]:
            hint = "; a mesh stiffness is that times the face width"
        raise ValueError(_expected(unit, value, f"{written!r} is {found}{hint}"))
    with decimal.localcontext(_CONTEXT):
        si = Decimal(quantity.magnitude) * size
    return si, written, size


def _size(ureg, units, target) -> Decimal | None:
    """The SI size of one `units` in `target`, or None for another dimension. A rate
    between an angle and none counts revolutions (the module's docstring)."""
    import pint

    try:
        size = ureg.Quantity(Decimal(1), units).to(target).magnitude
    except pint.DimensionalityError:
        return None
    # rad is dimensionless to pint: "rad/s", "1/min" and "Hz" are one dimension
    if target.dimensionality == ureg.Unit("Hz").dimensionality:
        turn = ureg.Quantity(Decimal(1), "turn").to("radian").magnitude
        with decimal.localcontext(_CONTEXT):
            if _angular(ureg, target) and not _angular(ureg, units):
                size *= turn
            elif _angular(ureg, units) and not _angular(ureg, target):
                size /= turn
    return Decimal(size)


def _angular(ureg, units) -> bool:
    """Whether `units` hold an angle (rad, deg, turn, rpm, ...)."""
    return "radian" in dict(ureg.Quantity(Decimal(1), units).to_base_units().unit_items())


def _kind(ureg, units) -> str:
    dimensionality = ureg.Quantity(Decimal(1), units).dimensionality
    if not dimensionality:
        return "a plain number or an angle"
    for name, (kind, _) in _KINDS.items():
        if name not in ("rad", "rad/s") and ureg.Unit(name).dimensionality == dimensionality:
            return kind
    words = " ".join(
        f"{d.strip('[]')}^{p:g}" if p != 1 else d.strip("[]") for d, p in dimensionality.items()
    )
    return f"a quantity of dimension {words}"


def _expected(unit: str, value: str, why: str) -> str:
    if unit == "1":
        return f"a plain number (no unit), not {value!r} ({why})"
    kind, example = _KINDS.get(unit, ("a quantity", f"1 {unit}"))
    return f"{kind}: a quantity in {unit!r} (e.g. '{example}'), not {value!r} ({why})"


@functools.cache
def scale(unit: str, target: str) -> float:
    """The factor that turns a value in `unit` into `target` ("m" -> "um": 1e6,
    "rad/s" -> "rpm", "N" -> "kN"), from pint; a rate between an angle and none counts
    revolutions as `to_si` does. ValueError when the two are not one kind of quantity."""
    ureg = _registry()
    units = [ureg.Unit("dimensionless" if u == "1" else u) for u in (unit, target)]
    size = _size(ureg, *units)
    if size is None:
        raise ValueError(f"unit {unit!r} cannot be shown in {target!r}: another quantity")
    return float(size)
