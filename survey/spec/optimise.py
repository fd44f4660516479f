"""The spec's `optimise`, `objective` and `optimise_bounds` keys (docs/spec.md): the
relief amounts optimised exactly on the perturbation solution instead of a grid.

Every problem raises SpecError naming the key, the value and what was expected.
"""

from __future__ import annotations

from ..errors import SpecError
from ..gears import PEAK_OUTPUTS
from ..gears.relief_optimum import OPTIMISABLE
from ..gears.schema import RELIEF_AMOUNT_LIMIT

__all__ = ["parse_optimise"]

_KEYS = ("optimise", "objective", "optimise_bounds")
_DEFAULT_OBJECTIVE = "sun_rotation_peak"


def parse_optimise(raw: dict, method: str, convert, parameters, grid, sample) -> tuple:
    """`optimise`, `objective`, `optimise_bounds` of the spec's TOML `raw` ->
    (names, objective, {name: (low, high)} [m]); ((), "", {}) when none is given.

    convert(name, value) -> SI value: the spec's own conversion and rule check of a
    parameter. parameters, grid, sample: the names already fixed, on an axis or
    sampled, which may not be optimised too.
    """
    given = [k for k in _KEYS if k in raw]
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
    objective = raw.get("objective", _DEFAULT_OBJECTIVE)
    if objective not in PEAK_OUTPUTS:
        raise SpecError(
            f"key 'objective' = {objective!r} is unknown: expected one of {list(PEAK_OUTPUTS)}"
        )
    return tuple(names), objective, _bounds(raw.get("optimise_bounds", {}), names, convert)


def _bounds(table, names: list, convert) -> dict:
    """[optimise_bounds]: name -> (low, high) [m], 0 to the relief limit by default."""
    if not isinstance(table, dict):
        raise SpecError(
            f"key 'optimise_bounds' = {table!r} is invalid: expected a table [optimise_bounds]"
        )
    bounds = {n: (0.0, RELIEF_AMOUNT_LIMIT) for n in names}
    for n, pair in table.items():
        where = f"[optimise_bounds] {n}"
        if n not in names:
            raise SpecError(f"{where} is not optimised: expected a name of 'optimise' {names}")
        if not isinstance(pair, list) or len(pair) != 2:
            raise SpecError(f"{where} = {pair!r} is invalid: expected [low, high]")
        lo, hi = (convert(n, v) for v in pair)
        if not lo < hi:
            raise SpecError(f"{where} = {pair!r} is invalid: expected low < high")
        bounds[n] = (lo, hi)
    return bounds
