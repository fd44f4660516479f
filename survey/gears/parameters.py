"""The validated planetary gear: every model parameter of the schema
(`survey.gears.schema`) in SI units, with its validity rules.

All values are SI inside (m, kg, N/m, rad, s, Hz). "Inertia" parameters are
I / r_b^2 in kg (Table 1 of Bahk & Parker 2013); rotations are u = r_b * theta.
The fields of `GearSystem` are generated from the schema, so a parameter is
declared in one place only.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from survey.errors import InputError

from .schema import PARAMETERS, UNIT_SLIPS, Parameter, parameters_with_role

__all__ = ["MODEL_PARAMETERS", "PARAMETERS", "GearSystem", "Parameter", "ParameterError"]

MODEL_PARAMETERS = parameters_with_role("model")

# Values that may be NaN: "not known, and not needed" (a member held fixed, a rectangular
# stiffness nobody gave) or "at its default" (a relief start at HPSTC).
_UNUSED_IF_RING_FIXED = (
    "ring_mass",
    "ring_inertia",
    "ring_bearing_stiffness",
)
_UNKNOWN_ALLOWED = (
    "sun_stiffness_max",
    "sun_stiffness_min",
    "ring_stiffness_max",
    "ring_stiffness_min",
    "sun_tpm_start",
    "ring_tpm_start",
)


class ParameterError(InputError):
    """A parameter value breaks its rule.

    The message names the parameter, the value and the rule. Numbers of the rule
    that are in the parameter's unit are kept apart (`quantities`, SI) so that an
    outer layer can show them in the unit the user wrote (`display`: unit name and
    its size in SI units).
    """

    problem = "is invalid"  # "is out of range" where a spec gives the value

    def __init__(self, name: str, value, expected: str, quantities=()):
        self.name, self.value, self.expected = name, value, expected
        self.quantities = tuple(quantities)
        self.display: tuple[str, float] | None = None
        super().__init__(name)

    def message(self) -> str:
        unit, size = self.display or (PARAMETERS[self.name].unit, 1.0)

        def show(v):
            if isinstance(v, list | tuple):
                return "[" + ", ".join(show(x) for x in v) + "]"
            if isinstance(v, bool) or not isinstance(v, int | float | np.number):
                return repr(v)
            return f"{float(v) / size:.6g}"

        expected = self.expected.format(*(f"{show(q)} {unit}" for q in self.quantities))
        shown = show(self.value) + (f" [{unit}]" if unit != "1" else "")
        return (
            f"parameter {self.name!r} = {shown} {self.problem}: expected {expected}"
            + _unit_slip(PARAMETERS[self.name], self.value, size)
        )


def _unit_slip(p: Parameter, value, size: float) -> str:
    """' (did you mean '3 mm'?)' when a value outside the plausible range fits it read
    in a unit often confused with the one written (`size`: that unit in SI), else ''."""
    if p.plausible is None or isinstance(value, bool) or not isinstance(value, int | float):
        return ""
    low, high = p.plausible
    if low <= value <= high or not math.isfinite(value):
        return ""
    written = value / size
    for unit, unit_size in UNIT_SLIPS.get(p.unit, ()):
        if low <= written * unit_size <= high:
            return f" (did you mean '{written:.6g} {unit}'?)"
    return ""


def _may_be_nan(system, name: str) -> bool:
    if name in _UNKNOWN_ALLOWED:
        return True
    if name in _UNUSED_IF_RING_FIXED:
        return bool(system.ring_fixed)
    return name == "carrier_inertia" and bool(system.carrier_rotation_fixed)


def _fail(name, value, rule, *quantities):
    raise ParameterError(name, value, rule, quantities)


class _GearSystemChecks:
    """Validation and derived geometry of `GearSystem` (its fields come from the schema)."""

    def __post_init__(self):
        for name, p in MODEL_PARAMETERS.items():
            self._check_field(name, p)
        self._check_planets()
        for mesh in ("sun", "ring"):
            self._check_mesh(mesh)

    def _check_field(self, name, p):
        """ParameterError unless field `name` meets its schema rule (`p`); a NaN passes
        where `_may_be_nan` allows it, planet angles are checked by `_check_planets`."""
        value = getattr(self, name)
        if p.kind == "angles":
            return
        if p.kind == "bool":
            if not isinstance(value, bool | np.bool_):
                _fail(name, value, p.rule)
            return
        if p.kind == "int" and (isinstance(value, bool) or int(value) != value):
            _fail(name, value, p.rule)
        if isinstance(value, float) and math.isnan(value) and _may_be_nan(self, name):
            return
        if not math.isfinite(float(value)) or (p.check is not None and not p.check(value)):
            _fail(name, value, p.rule)

    def _check_mesh(self, mesh):
        """ParameterError for a stiffness range with k_min > k_max or a relief start off
        the active profile of `mesh`."""
        kmax = getattr(self, f"{mesh}_stiffness_max")
        kmin = getattr(self, f"{mesh}_stiffness_min")
        if kmin > kmax:
            _fail(f"{mesh}_stiffness_min", kmin, f"<= {mesh}_stiffness_max ({kmax:g} N/m)")
        if getattr(self, f"{mesh}_tpm_amount") == 0 and math.isnan(
            getattr(self, f"{mesh}_tpm_start")
        ):
            return  # no relief at its default start: no shape to check (e.g. cr > 2)
        self.check_relief_starts(mesh, np.array([getattr(self, f"{mesh}_tpm_start")]))

    def check_relief_starts(self, mesh: str, starts) -> None:
        """ParameterError for the first relief start [rad] of `starts` (NaN: HPSTC) that
        does not lie on the active profile of `mesh`; one array operation."""
        starts = np.asarray(starts, dtype=float)
        bad = ~relief_length_valid(
            self.relief_length(mesh, starts), self.relief_length_limit(mesh)
        )
        if np.any(bad):
            low, high = self.relief_start_range(mesh)
            _fail(
                f"{mesh}_tpm_start",
                float(starts.flat[np.argmax(bad)]),
                "a relief start on the active profile, from {0} to {1} (the "
                f"{mesh} tip roll angle and half the contact length from it, where tip "
                "and root reliefs would meet)",
                low,
                high,
            )

    def _check_planets(self):
        angles = np.asarray(self.planet_angles, dtype=float)
        if angles.ndim != 1 or angles.size != self.n_planets:
            _fail(
                "planet_angles",
                list(self.planet_angles),
                f"{self.n_planets} angles (one per planet, n_planets = {self.n_planets})",
            )
        if np.any(np.diff(angles) <= 0) or angles[0] < 0 or angles[-1] >= 2 * math.pi:
            _fail("planet_angles", list(self.planet_angles), PARAMETERS["planet_angles"].rule)

    # -- derived geometry -------------------------------------------------------------
    def mesh_cycle_roll(self, mesh: str) -> float:
        """Roll angle [rad] of the gear `mesh` ("sun" or "ring") per mesh cycle: 2 pi / z."""
        return 2 * math.pi / getattr(self, f"{mesh}_teeth")

    def hpstc_roll(self, mesh: str) -> float:
        """Roll angle [rad] where the relief of `mesh` starts by default.

        The sun is the driver: its contact runs from root to tip and HPSTC
        lies (contact_ratio - 1) cycles of roll below the tip. The ring is
        driven: its internal tip has the smaller roll angle and its contact
        runs from tip to root, so its HPSTC lies (contact_ratio - 1) cycles
        above the tip roll angle.
        """
        cr = getattr(self, f"{mesh}_contact_ratio")
        tip = getattr(self, f"{mesh}_tip_roll_angle")
        sign = -1.0 if mesh == "sun" else 1.0
        return tip + sign * (cr - 1) * self.mesh_cycle_roll(mesh)

    def relief_start(self, mesh: str) -> float:
        """Start roll angle [rad] of the tip relief of `mesh` (HPSTC when unset)."""
        start = getattr(self, f"{mesh}_tpm_start")
        return self.hpstc_roll(mesh) if math.isnan(start) else start

    def relief_length(self, mesh: str, start=None):
        """Length of tip (and of root) relief in mesh cycles of contact, for the
        system's start or the start roll angle(s) `start` [rad] (NaN: HPSTC).

        Signed: the sun's relief starts below its tip roll angle, the ring's (an
        internal gear) above it; a start on the wrong side gives a length <= 0.
        """
        if start is None:
            start = self.relief_start(mesh)
        start = np.where(np.isnan(start), self.hpstc_roll(mesh), start)
        tip = getattr(self, f"{mesh}_tip_roll_angle")
        sign = 1.0 if mesh == "sun" else -1.0
        length = sign * (tip - start) / self.mesh_cycle_roll(mesh)
        return float(length) if np.ndim(length) == 0 else length

    def relief_length_limit(self, mesh: str) -> float:
        """Longest relief [mesh cycles]: half the contact, where tip and root reliefs meet."""
        return getattr(self, f"{mesh}_contact_ratio") / 2

    def relief_start_range(self, mesh: str) -> tuple[float, float]:
        """(low, high) roll angles [rad] between which the relief of `mesh` may start."""
        tip = getattr(self, f"{mesh}_tip_roll_angle")
        reach = self.relief_length_limit(mesh) * self.mesh_cycle_roll(mesh)
        return (tip - reach, tip) if mesh == "sun" else (tip, tip + reach)

    def replace(self, **changes) -> GearSystem:
        """A copy with some parameters changed (validated again, nothing re-derived)."""
        return dataclasses.replace(self, **changes)


def _field(name: str, p: Parameter):
    kind = {"float": float, "int": int, "bool": bool, "angles": tuple, "str": str}[p.kind]
    return name, kind


_EXTRA_FIELDS = [
    # Fourier tables of the mesh stiffness: complex harmonic l = 1, 2, ... of k(t) - k_mean
    # [N/m] for planet 1, time in mesh cycles from the system's time origin; the "_tpm"
    # tables apply to a mesh with relief (amount > 0). Empty: no Fourier data.
    *(
        (f"{mesh}_harmonics{tpm}", tuple, dataclasses.field(default=(), repr=False))
        for mesh in ("sun", "ring")
        for tpm in ("", "_tpm")
    ),
    # One tooth pair's stiffness along its contact, without / with relief (the geometry
    # source: survey.gears.tooth_stiffness.PairStiffness); None for the other sources.
    *(
        (f"{mesh}_pair_stiffness{tpm}", object, dataclasses.field(default=None, repr=False))
        for mesh in ("sun", "ring")
        for tpm in ("", "_tpm")
    ),
    # Where each mesh's stiffness data came from: fourier, sampled, rectangular, iso6336,
    # geometry or constant.
    ("sun_stiffness_source", str, dataclasses.field(default="")),
    ("ring_stiffness_source", str, dataclasses.field(default="")),
]

GearSystem = dataclasses.make_dataclass(
    "GearSystem",
    [_field(n, p) for n, p in MODEL_PARAMETERS.items()] + _EXTRA_FIELDS,
    bases=(_GearSystemChecks,),
    frozen=True,
)
GearSystem.__module__ = __name__  # pickled by workers: found here by name
GearSystem.__doc__ = """A validated planetary gear: every model parameter of the schema in SI
units (see `survey.gears.schema`), the Fourier tables of the mesh stiffness and the
stiffness source of each mesh. A relief start equal to NaN means "at HPSTC": the relief
spans the double-contact zones exactly."""


def relief_length_valid(length, limit):
    """Relief lengths [cycles] that fit: 0 < L <= limit (contact_ratio / 2), elementwise."""
    return (length > 0) & (length <= limit + 1e-12)
