"""The `[design]` spec table (docs/spec.md): what a robust relief design protects and
tolerates, checked and normalised to SI.

Every problem raises SpecError naming the key, the value and what was expected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import ParameterError, SpecError
from ..gears import PEAK_OUTPUTS, GearSystem, PerturbationSolution
from ..gears.kinematics import mesh_frequency
from ..gears.mesh_orders import (
    HIGHEST_ORDER,
    available_orders,
    design_excited,
    exciting_orders,
    largest_unmodified,
)
from ..gears.modes import modes as modal_solution
from ..gears.parameters import relief_length_valid
from ..gears.robust import DEFAULT_BOUNDS, RELIEFS
from ..gears.schema import RELIEF_AMOUNT_LIMIT
from ..gears.units import to_si

__all__ = ["CHECK_DEFAULTS", "DesignProblem", "DesignTable", "design_problem", "parse_design"]

_KEYS = {
    "modes",
    "mesh_orders",
    "mesh_frequency",
    "input_speed",
    "input_member",
    "fixed_member",
    "torque_range",
    "torques",
    "tolerance",
    "weights",
    "band",
    "relief",
    "objective",
    "amount_bounds",
    "ring_amount_bounds",
    "starts",
    "ring_starts",
    "grid_step",
    "check",
}
# The time-domain check: a sweep of `points` mesh frequencies over +/- `span` percent
# around each protected resonance f_i / l, `cycles` per point of which the last
# `record_cycles` are recorded; neighbours at +/- `neighbour` percent of the
# recommended amount; `segment_points` (only when given: the spec hash of other designs
# stays) cuts each sweep into checkpointed segments of that many points (default: about
# 5 s of one core). `refine`: the recommended amount refined on the time-domain model,
# a golden-section search to `refine_tolerance` [m] of amount or `refine_evaluations`.
CHECK_DEFAULTS = {
    "cycles": 60,
    "record_cycles": 20,
    "points": 61,
    "span": 15.0,
    "neighbour": 20.0,
    "refine": True,
    "refine_tolerance": 1e-7,
    "refine_evaluations": 15,
}
_START_POINTS = 61  # default start grid: this many roll angles across the active profile
# The keys of each relieved gear's amount bounds and start grid.
_GEAR_KEYS = {"sun": ("amount_bounds", "starts"), "ring": ("ring_amount_bounds", "ring_starts")}


@dataclass(frozen=True)
class DesignTable:
    """A checked [design] table, all values SI.

    modes: protected rotational modes, or () when chosen by `mesh_frequency`
    (low, high) [Hz] (every exciting order's resonance l f_mesh = f_i in the range) or
    by `input_speed` (low, high) [rad/s] of `input_member` with `fixed_member` held;
    mesh_orders: the orders protected (() = each mode's lowest exciting order, or every
    exciting order 1-5 resonating in the range); torques [N m]: the
    torques to cover (() = the system's); tolerance_amount [m], tolerance_start
    [rad]; weights [1] per mode (() = 1); band [1] (a fraction); relief: "sun",
    "ring" or "both" (the relieved gears); amount_bounds, ring_amount_bounds
    (low, high) [m] of the sun and ring amounts; starts, ring_starts [rad] of the sun
    and ring (() = across the gear's active profile); grid_step [m]: amount step of
    the equivalent grid; check: the time-domain check settings, or {} for none.
    """

    modes: tuple = ()
    mesh_orders: tuple = ()
    mesh_frequency: tuple = ()
    input_speed: tuple = ()
    input_member: str = "sun"
    fixed_member: str = "ring"
    torques: tuple = ()
    tolerance_amount: float = 0.0
    tolerance_start: float = 0.0
    weights: tuple = ()
    band: float = 0.05
    relief: str = "sun"
    objective: str = "sun_rotation_peak"
    amount_bounds: tuple = DEFAULT_BOUNDS
    starts: tuple = ()
    ring_amount_bounds: tuple = DEFAULT_BOUNDS
    ring_starts: tuple = ()
    grid_step: float = 1e-6
    check: dict = field(default_factory=lambda: dict(CHECK_DEFAULTS))

    @property
    def meshes(self) -> tuple:
        """The relieved gears."""
        return RELIEFS[self.relief]

    def bounds(self, mesh: str) -> tuple:
        """(low, high) of the nominal amount of `mesh` [m]."""
        return self.amount_bounds if mesh == "sun" else self.ring_amount_bounds

    def start_grid(self, mesh: str) -> tuple:
        """The start roll angles [rad] given for `mesh` (() = the default grid)."""
        return self.starts if mesh == "sun" else self.ring_starts

    def content(self) -> dict:
        """Plain values for the spec hash and the design store's attrs."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


def _error(key, value, expected, problem="is invalid"):
    return SpecError(f"[design] {key} = {value!r} {problem}: expected {expected}")


def _quantity(key, value, unit):
    """A number [unit] or a string with a unit, in SI."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise _error(key, value, f"a number [{unit}] or a string such as '1 {unit}'")
    if isinstance(value, str):
        try:
            number = to_si(value, unit)[0]
        except ValueError as err:
            raise _error(key, value, str(err)) from None
    else:
        number = float(value)
    if not math.isfinite(number):
        raise _error(key, value, f"a finite number [{unit}]")
    return number


def _pair(key, value, unit, low="0 <="):
    """[low, high] with low < high and `low` (">= 0", "> 0" or "") on the low end."""
    if not isinstance(value, list) or len(value) != 2:
        raise _error(key, value, f"[low, high] in {unit!r}")
    lo, hi = (_quantity(key, v, unit) for v in value)
    ok = {"0 <=": lo >= 0, "0 <": lo > 0, "": True}[low]
    if not (ok and lo < hi):
        raise _error(key, value, f"[low, high] with {low} low < high [{unit}]".replace("  ", " "))
    return lo, hi


def _positive_list(key, value, unit):
    if not isinstance(value, list) or not value:
        raise _error(key, value, f"a non-empty list of values > 0 [{unit}]")
    values = tuple(_quantity(key, v, unit) for v in value)
    if any(v <= 0 for v in values) or len(set(values)) != len(values):
        raise _error(key, value, f"a non-empty list of distinct values > 0 [{unit}]")
    return values


def _percent(key, value, high=100.0):
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0 < value <= high:
        raise _error(key, value, f"a percentage, a number > 0 and <= {high:g}")
    return float(value)


def _count(key, value, low):
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise _error(key, value, f"an integer >= {low}")
    return value


def _flag(key, value):
    if not isinstance(value, bool):
        raise _error(key, value, "true or false")
    return value


def _positive_length(key, value):
    length = _quantity(key, value, "m")
    if length <= 0:
        raise _error(key, value, "a length > 0 [m]")
    return length


# The [design.check] keys and the check of each value (key, value) -> value, in the
# order they are checked: the cycles first, since record_cycles <= cycles is checked
# before the others.
_CYCLE_RULES = {
    "cycles": lambda key, value: _count(key, value, 1),
    "record_cycles": lambda key, value: _count(key, value, 1),
}
_CHECK_RULES = {
    "points": lambda key, value: _count(key, value, 3),
    "segment_points": lambda key, value: _count(key, value, 1),
    "refine": _flag,
    "refine_tolerance": _positive_length,
    "refine_evaluations": lambda key, value: _count(key, value, 3),
    "span": lambda key, value: _percent(key, value, 90.0),
    "neighbour": lambda key, value: _percent(key, value, 90.0),
}


def _checked(table: dict, rules: dict) -> dict:
    """The values of `table` that `rules` check, each checked."""
    return {key: rule(f"check.{key}", table[key]) for key, rule in rules.items() if key in table}


def _check(value):
    """[design.check]: true (the defaults), false ({}: no check) or a table."""
    if value is False:
        return {}
    if value is True:
        return dict(CHECK_DEFAULTS)
    if not isinstance(value, dict):
        raise _error("check", value, "true, false or a table [design.check]")
    keys = {**_CYCLE_RULES, **_CHECK_RULES}
    unknown = sorted(set(value) - set(keys))
    if unknown:
        raise _error(
            f"check.{unknown[0]}",
            value[unknown[0]],
            f"keys among {sorted(keys)}",
            "is unknown",
        )
    out = {**CHECK_DEFAULTS, **_checked(value, _CYCLE_RULES)}
    if out["record_cycles"] > out["cycles"]:
        raise _error("check.record_cycles", out["record_cycles"], f"<= cycles ({out['cycles']})")
    return {**out, **_checked(value, _CHECK_RULES)}


def _modes(table):
    """(modes, mesh_frequency range, input_speed range): exactly one of the three."""
    given = [k for k in ("modes", "mesh_frequency", "input_speed") if k in table]
    if len(given) != 1:
        raise _error(
            given[0] if given else "modes",
            table.get(given[0]) if given else None,
            "one of 'modes' (a list of rotational mode numbers), 'mesh_frequency' or "
            "'input_speed' ([low, high]: every rotational mode whose primary resonance lies "
            "in it)",
            f"and {given[1]} are both given" if len(given) > 1 else "is missing",
        )
    if "mesh_frequency" in table:
        return (), _pair("mesh_frequency", table["mesh_frequency"], "Hz", low="0 <"), ()
    if "input_speed" in table:
        return (), (), _pair("input_speed", table["input_speed"], "rad/s", low="0 <")
    modes = table["modes"]
    if (
        not isinstance(modes, list)
        or not modes
        or any(isinstance(m, bool) or not isinstance(m, int) or m < 1 for m in modes)
        or len(set(modes)) != len(modes)
    ):
        raise _error("modes", modes, "a non-empty list of distinct rotational mode numbers >= 1")
    return tuple(modes), (), ()


def _mesh_orders(table) -> tuple:
    """The orders of `mesh_orders` (() when absent): distinct integers 1 to 5."""
    if "mesh_orders" not in table:
        return ()
    orders = table["mesh_orders"]
    if (
        not isinstance(orders, list)
        or not orders
        or any(isinstance(o, bool) or not isinstance(o, int) for o in orders)
        or any(not 1 <= o <= HIGHEST_ORDER for o in orders)
        or len(set(orders)) != len(orders)
    ):
        raise _error(
            "mesh_orders", orders, f"a non-empty list of distinct mesh orders 1 to {HIGHEST_ORDER}"
        )
    return tuple(orders)


def _amount_bounds(table, key, tolerance):
    """(low, high) [m] of `key` (default 0 to 200 um), above the amount tolerance."""
    bounds = DEFAULT_BOUNDS
    if key in table:
        bounds = _pair(key, table[key], "m")
        if bounds[1] > RELIEF_AMOUNT_LIMIT:
            raise _error(key, table[key], f"amounts <= {RELIEF_AMOUNT_LIMIT * 1e6:g} um")
    if bounds[1] <= tolerance + 1e-7:
        raise _error(
            key,
            table.get(key, ["0 um", "200 um"]),
            "an upper bound above the amount tolerance (every made part stays relieved)",
        )
    return bounds


def _start_list(table, key):
    """The start roll angles [rad] of `key`: a list or {start, stop, num} (() if absent)."""
    if key not in table:
        return ()
    value = table[key]
    if isinstance(value, dict) and set(value) == {"start", "stop", "num"}:
        lo, hi = _pair(key, [value["start"], value["stop"]], "rad", low="")
        return tuple(np.linspace(lo, hi, _count(f"{key}.num", value["num"], 1)))
    if isinstance(value, list) and value:
        return tuple(_quantity(key, v, "rad") for v in value)
    raise _error(key, value, "a non-empty list of roll angles or {start, stop, num}")


def parse_design(table, method: str, raw: dict) -> DesignTable | None:
    """Check the [design] table of a spec's TOML `raw` (None when there is none)."""
    if table is None:
        return None
    _check_applies(table, method, raw)
    modes, frequency, speeds = _modes(table)
    members = _members(table)
    torques = _torques(table)
    tolerances = _tolerances(table)
    weights = _weights(table, modes)
    relief = table.get("relief", "sun")
    if not isinstance(relief, str) or relief not in RELIEFS:
        raise _error("relief", relief, f"one of {list(RELIEFS)} (the relieved gears)")
    objective = table.get("objective", "sun_rotation_peak")
    if objective not in PEAK_OUTPUTS:
        raise _error("objective", objective, f"one of {list(PEAK_OUTPUTS)}", "is unknown")
    gear = _gears(table, relief, tolerances["amount"])
    grid_step = _grid_step(table, gear, relief)
    return DesignTable(
        modes=modes,
        mesh_orders=_mesh_orders(table),
        mesh_frequency=frequency,
        input_speed=speeds,
        **members,
        torques=torques,
        tolerance_amount=tolerances["amount"],
        tolerance_start=tolerances["start"],
        weights=weights,
        band=_percent("band", table.get("band", 5.0)) / 100,
        relief=relief,
        objective=objective,
        **gear,
        grid_step=grid_step,
        check=_check(table.get("check", True)),
    )


def _check_applies(table, method: str, raw: dict) -> None:
    """[design] is a table of known keys, in a perturbation spec without a grid."""
    if not isinstance(table, dict):
        raise SpecError(f"key 'design' = {table!r} is invalid: expected a table [design]")
    if method != "perturbation":
        raise SpecError(
            f"[design] does not apply to method {method!r}: expected method 'perturbation' "
            "(the design is made with the perturbation solution)"
        )
    clash = [k for k in ("grid", "sample", "optimise") if raw.get(k)]
    if clash:
        raise SpecError(
            f"[design] is given with {clash[0]!r}: expected a design spec without [grid], "
            "[sample] or optimise (the design searches amount and start itself)"
        )
    unknown = sorted(set(table) - _KEYS)
    if unknown:
        raise _error(unknown[0], table[unknown[0]], f"keys among {sorted(_KEYS)}", "is unknown")


def _members(table) -> dict:
    """input_member and fixed_member: two different members of the gear."""
    members = {}
    for key, default in (("input_member", "sun"), ("fixed_member", "ring")):
        members[key] = table.get(key, default)
        if members[key] not in ("sun", "carrier", "ring"):
            raise _error(key, members[key], "one of 'sun', 'carrier', 'ring'")
    if members["input_member"] == members["fixed_member"]:
        raise _error("fixed_member", members["fixed_member"], "a member other than input_member")
    return members


def _torques(table) -> tuple:
    """`torque_range` (low, high) or `torques` [N m], not both (() = the system's)."""
    if "torque_range" in table and "torques" in table:
        raise _error(
            "torques",
            table["torques"],
            "'torque_range' or 'torques', not both",
            "is given with torque_range",
        )
    if "torque_range" in table:
        return _pair("torque_range", table["torque_range"], "N m", low="0 <")
    if "torques" in table:
        return _positive_list("torques", table["torques"], "N m")
    return ()


def _tolerances(table) -> dict:
    """{"amount": [m], "start": [rad]}: the manufacturing tolerances, 0 when not given."""
    tolerance = table.get("tolerance", {})
    if not isinstance(tolerance, dict) or set(tolerance) - {"amount", "start"}:
        raise _error("tolerance", tolerance, "a table { amount = '2 um', start = '0.2 deg' }")
    tolerances = {}
    for key, unit in (("amount", "m"), ("start", "rad")):
        value = _quantity(f"tolerance.{key}", tolerance.get(key, 0.0), unit)
        if value < 0:
            raise _error(f"tolerance.{key}", tolerance[key], f"a tolerance >= 0 [{unit}]")
        tolerances[key] = value
    return tolerances


def _weights(table, modes: tuple) -> tuple:
    """One weight > 0 per mode of `modes` (() when not given: each 1)."""
    if "weights" not in table:
        return ()
    weights = table["weights"]
    if not modes or not isinstance(weights, list) or len(weights) != len(modes):
        raise _error("weights", weights, "one weight per mode of 'modes' (a list)")
    if any(isinstance(w, bool) or not isinstance(w, int | float) or w <= 0 for w in weights):
        raise _error("weights", weights, "numbers > 0")
    return tuple(float(w) for w in weights)


def _gears(table, relief: str, tolerance: float) -> dict:
    """The amount bounds and start grid of each relieved gear, by their keys; a key of
    a gear the relief leaves alone is refused."""
    gear = {}
    for mesh, (bounds_key, starts_key) in _GEAR_KEYS.items():
        if mesh in RELIEFS[relief]:
            gear[bounds_key] = _amount_bounds(table, bounds_key, tolerance)
            gear[starts_key] = _start_list(table, starts_key)
            continue
        for key in (bounds_key, starts_key):
            if key in table:
                raise _error(
                    key,
                    table[key],
                    f"a relief that designs the {mesh} (relief = 'both' or '{mesh}')",
                    f"does not apply to relief = {relief!r}",
                )
    return gear


def _grid_step(table, gear: dict, relief: str) -> float:
    """The amount step [m] of the equivalent grid, within each relieved gear's bounds."""
    if "grid_step" not in table:
        return DesignTable.grid_step
    grid_step = _quantity("grid_step", table["grid_step"], "m")
    width = min(gear[_GEAR_KEYS[m][0]][1] - gear[_GEAR_KEYS[m][0]][0] for m in RELIEFS[relief])
    if not 0 < grid_step <= width:
        raise _error("grid_step", table["grid_step"], "a step > 0 within the amount bounds")
    return grid_step


@dataclass(frozen=True)
class DesignProblem:
    """A design table made concrete for its system: the protected (mode, mesh order)
    pairs, one entry each in `modes`, `mesh_orders`, `natural_frequencies` [Hz] and
    `weights` [1]; the torques [N m], the start grid [rad] of each relieved gear
    ({gear: roll angles}) and the spec. `skipped`: the (mode, order, reason) considered
    and not protected ("cancelled by the planet phasing" or "not excited");
    `unexcited_modes`: the modes asked for (or resonating in the range) that no order
    excites. No protected pair at all: nothing to design (`excited` False)."""

    system: GearSystem
    stiffness_model: str
    table: DesignTable
    modes: tuple
    natural_frequencies: tuple
    weights: tuple
    torques: tuple
    starts: dict
    spec: object = None  # the spec it was made from: the check carries its system over
    mesh_orders: tuple = ()
    skipped: tuple = ()
    unexcited_modes: tuple = ()

    @property
    def excited(self) -> bool:
        return bool(self.modes)

    @property
    def targets(self) -> tuple:
        """The protected (mode, mesh order) pairs."""
        return tuple(zip(self.modes, self.mesh_orders, strict=True))


def _candidates(system, model, table, rotational, window) -> list:
    """(mode, order) pairs to consider: every order (of `mesh_orders`, else 1-5) whose
    resonance f_i / l lies in the window; without one, `mesh_orders` of each mode, else
    its lowest order that the phasing lets excite it (none: the mode alone, order 0)."""
    orders = list(table.mesh_orders or available_orders(system, model))
    last = available_orders(system, model)[-1]
    if max(orders) > last:
        raise _error(
            "mesh_orders",
            list(table.mesh_orders),
            f"orders 1 to {last} (the last harmonic of the system's Fourier stiffness table)",
            "is out of range",
        )
    if window:
        lo, hi = window
        return [
            (i + 1, order)
            for i, f in enumerate(rotational)
            for order in orders
            if lo <= f / order <= hi
        ]
    if table.mesh_orders:
        return [(mode, order) for mode in table.modes for order in orders]
    found = []
    for mode in table.modes:
        exciting = exciting_orders(system, model, mode)
        found.append((mode, exciting[0] if exciting else 0))
    return found


def design_problem(spec) -> DesignProblem:
    """The spec's [design] for its system; SpecError when no resonance lies in the
    range, a mode number is beyond the system's rotational modes, an order beyond its
    Fourier table or a start is off the active profile."""
    table = spec.design
    system = spec.base_system()
    rotational = _rotational_frequencies(system, spec.stiffness_model)
    candidates = _considered(system, spec, rotational, _window(system, table))
    starts = {m: _problem_starts(system, table, m) for m in table.meshes}
    torques = table.torques or (float(system.torque),)
    weight_of = dict(zip(table.modes, table.weights or (1.0,) * len(table.modes), strict=True))
    protected, skipped = _screen(system, spec.stiffness_model, table, candidates, starts, torques)
    asked = dict.fromkeys(m for m, _ in candidates)
    return DesignProblem(
        system=system,
        stiffness_model=spec.stiffness_model,
        table=table,
        modes=tuple(m for m, _ in protected),
        natural_frequencies=tuple(rotational[m - 1] for m, _ in protected),
        weights=tuple(weight_of.get(m, 1.0) for m, _ in protected),
        torques=torques,
        starts=starts,
        spec=spec,
        mesh_orders=tuple(o for _, o in protected),
        skipped=tuple(skipped),
        unexcited_modes=tuple(m for m in asked if m not in {p for p, _ in protected}),
    )


def _rotational_frequencies(system: GearSystem, model: str) -> list[float]:
    """The natural frequencies [Hz] of the rotational modes, in mode order (Eq. 17)."""
    try:
        solution = modal_solution(system, model)
    except ParameterError as err:  # the system's own error, met here
        err.within("[parameters] ")
        raise
    return [
        float(f)
        for f, kind in zip(solution.frequency, solution.types, strict=True)
        if kind == "rotational"
    ]


def _window(system: GearSystem, table: DesignTable) -> tuple:
    """The (low, high) mesh frequency [Hz] of the design's range, () for named modes:
    `mesh_frequency` as given, or the mesh frequencies `input_speed` gives (Willis)."""
    if not table.input_speed:
        return table.mesh_frequency
    speeds = np.array(table.input_speed)
    frequencies = mesh_frequency(system, speeds, table.input_member, table.fixed_member)
    return tuple(sorted(float(f) for f in frequencies))


def _considered(system: GearSystem, spec, rotational: list, window: tuple) -> list:
    """The (mode, order) pairs to consider (`_candidates`); SpecError for a mode beyond
    the system's rotational modes or a range without a resonance."""
    table = spec.design
    beyond = [m for m in table.modes if m > len(rotational)]
    if not window and beyond:
        raise _error(
            "modes",
            list(table.modes),
            f"mode numbers 1 to {len(rotational)} (rotational modes of {spec.system!r})",
            "is out of range",
        )
    candidates = _candidates(system, spec.stiffness_model, table, rotational, window)
    if window and not candidates:
        lo, hi = window
        found = ", ".join(f"{f:.0f}" for f in rotational) or "none"
        raise _error(
            "input_speed" if table.input_speed else "mesh_frequency",
            list(table.input_speed or window),
            f"a range holding a resonance l f_mesh = f_i of a rotational mode (mesh orders "
            f"{list(table.mesh_orders or range(1, HIGHEST_ORDER + 1))}; here {lo:.0f} to "
            f"{hi:.0f} Hz of mesh frequency) of {spec.system!r}: natural frequencies "
            f"{found} Hz",
            "holds no rotational mode",
        )
    return candidates


def _screen(system, model, table, candidates, starts, torques) -> tuple[list, list]:
    """(protected (mode, order) pairs, skipped (mode, order, reason)): a pair is
    protected when the planet phasing lets its order excite the mode and its objective
    somewhere in the design's bounds, starts and torques reaches the not-excited share of
    the largest unmodified peak (`design_excited`)."""
    reference = largest_unmodified(system, model, table.objective, table.meshes, torques)
    bounds = {m: table.bounds(m) for m in table.meshes}
    protected, skipped = [], []
    for mode, order in candidates:
        if order == 0:
            skipped.append((mode, 0, "no mesh order 1-5 excites it (planet phasing)"))
        elif not PerturbationSolution(system, model, mode, order).phasing_excites():
            skipped.append((mode, order, "cancelled by the planet phasing"))
        elif not design_excited(
            system, model, mode, order, table.objective, bounds, starts, torques, reference
        ):
            skipped.append((mode, order, "not excited"))
        else:
            protected.append((mode, order))
    return protected, skipped


def _problem_starts(system: GearSystem, table: DesignTable, mesh: str) -> np.ndarray:
    """The start grid of `mesh` [rad]: as given, or across its active profile without
    its ends (a relief of length 0 or c/2) and the start tolerance; SpecError for a
    start off the profile."""
    key = _GEAR_KEYS[mesh][1]
    lo, hi = system.relief_start_range(mesh)
    if table.start_grid(mesh):
        starts = np.asarray(table.start_grid(mesh))
    else:
        tol = table.tolerance_start  # every made start on the profile too
        starts = np.linspace(lo + tol, hi - tol, _START_POINTS + 2)[1:-1]
    bad = ~relief_length_valid(
        system.relief_length(mesh, starts), system.relief_length_limit(mesh)
    )
    if np.any(bad):
        raise _error(
            key,
            f"{np.degrees(starts[np.argmax(bad)]):.4g} deg",
            f"{mesh} relief starts on the active profile, between {np.degrees(lo):.4g} and "
            f"{np.degrees(hi):.4g} deg (ends excluded)",
            "is off the profile",
        )
    return starts
