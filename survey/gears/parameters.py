"""The planetary-gear parameter set: every flat name of the survey spec, its
SI unit, its meaning and its validity rule, plus the validated container.

All values are SI inside (m, kg, N/m, rad, s, Hz). "Inertia" parameters are
I / r_b^2 in kg (Table 1 of Bahk & Parker 2013); rotations are u = r_b * theta.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

__all__ = ["PARAMETERS", "SYSTEM_FIELDS", "GearSystem", "Parameter", "ParameterError"]


class ParameterError(ValueError):
    """A parameter value breaks its rule; the message names parameter, value and rule."""


@dataclass(frozen=True)
class Parameter:
    """Description of one flat survey parameter.

    kind is "float", "int", "bool" or "angles" (a list of angles [rad]).
    """

    name: str
    unit: str
    kind: str
    description: str
    rule: str = ""
    check: Callable[[object], bool] | None = None


def _positive(v):
    return v > 0


def _nonnegative(v):
    return v >= 0


def _open_right_angle(v):
    return 0 < v < math.pi / 2


def _contact_ratio(v):
    return 1 < v < 3


def _relief_amount(v):
    # Relief is micrometres; a value above 1 mm is almost surely a unit slip.
    return 0 <= v <= 1e-3


_P = Parameter
_PARAMETER_LIST = [
    _P("n_planets", "1", "int", "number of planets N", "an integer >= 1", lambda v: v >= 1),
    _P(
        "planet_angles",
        "rad",
        "angles",
        "circumferential planet positions psi_n",
        "N strictly increasing angles in [0, 2 pi)",
    ),
    _P("sun_mass", "kg", "float", "sun mass", "> 0", _positive),
    _P("ring_mass", "kg", "float", "ring mass", "> 0", _positive),
    _P("carrier_mass", "kg", "float", "carrier mass", "> 0", _positive),
    _P("planet_mass", "kg", "float", "planet mass", "> 0", _positive),
    _P(
        "sun_inertia", "kg", "float", "sun inertia I_s / r_s^2 (r_s base radius)", "> 0", _positive
    ),
    _P(
        "ring_inertia",
        "kg",
        "float",
        "ring inertia I_r / r_r^2 (r_r base radius)",
        "> 0",
        _positive,
    ),
    _P(
        "carrier_inertia",
        "kg",
        "float",
        "carrier inertia I_c / r_c^2 (r_c radius of planet centres)",
        "> 0",
        _positive,
    ),
    _P(
        "planet_inertia",
        "kg",
        "float",
        "planet inertia I_p / r_p^2 (r_p base radius)",
        "> 0",
        _positive,
    ),
    _P(
        "sun_bearing_stiffness",
        "N/m",
        "float",
        "sun translational bearing stiffness",
        "> 0",
        _positive,
    ),
    _P(
        "ring_bearing_stiffness",
        "N/m",
        "float",
        "ring translational bearing stiffness",
        "> 0",
        _positive,
    ),
    _P(
        "carrier_bearing_stiffness",
        "N/m",
        "float",
        "carrier translational bearing stiffness",
        "> 0",
        _positive,
    ),
    _P(
        "planet_bearing_stiffness",
        "N/m",
        "float",
        "planet bearing stiffness (radial and tangential)",
        "> 0",
        _positive,
    ),
    _P(
        "sun_torsional_stiffness",
        "N/m",
        "float",
        "sun torsional stiffness on u_s",
        ">= 0",
        _nonnegative,
    ),
    _P(
        "ring_torsional_stiffness",
        "N/m",
        "float",
        "ring torsional stiffness on u_r",
        ">= 0",
        _nonnegative,
    ),
    _P(
        "carrier_torsional_stiffness",
        "N/m",
        "float",
        "carrier torsional stiffness on u_c",
        ">= 0",
        _nonnegative,
    ),
    _P("ring_fixed", "1", "bool", "ring held: its x, y, u are removed", "true or false"),
    _P(
        "carrier_rotation_fixed",
        "1",
        "bool",
        "carrier rotational deviation held at zero: u_c removed",
        "true or false",
    ),
    _P(
        "sun_pressure_angle",
        "rad",
        "float",
        "sun-planet operating pressure angle alpha_s",
        "in (0, pi/2)",
        _open_right_angle,
    ),
    _P(
        "ring_pressure_angle",
        "rad",
        "float",
        "ring-planet operating pressure angle alpha_r",
        "in (0, pi/2)",
        _open_right_angle,
    ),
    _P(
        "sun_planet_stiffness",
        "N/m",
        "float",
        "mean sun-planet mesh stiffness k_sp",
        "> 0",
        _positive,
    ),
    _P(
        "ring_planet_stiffness",
        "N/m",
        "float",
        "mean ring-planet mesh stiffness k_rp",
        "> 0",
        _positive,
    ),
    _P(
        "sun_stiffness_max",
        "N/m",
        "float",
        "sun-planet stiffness in double contact (rectangular model)",
        "> 0",
        _positive,
    ),
    _P(
        "sun_stiffness_min",
        "N/m",
        "float",
        "sun-planet stiffness in single contact (rectangular model)",
        "> 0 and <= sun_stiffness_max",
        _positive,
    ),
    _P("sun_contact_ratio", "1", "float", "sun-planet contact ratio", "in (1, 3)", _contact_ratio),
    _P(
        "ring_stiffness_max",
        "N/m",
        "float",
        "ring-planet stiffness in double contact (rectangular model)",
        "> 0",
        _positive,
    ),
    _P(
        "ring_stiffness_min",
        "N/m",
        "float",
        "ring-planet stiffness in single contact (rectangular model)",
        "> 0 and <= ring_stiffness_max",
        _positive,
    ),
    _P(
        "ring_contact_ratio",
        "1",
        "float",
        "ring-planet contact ratio",
        "in (1, 3)",
        _contact_ratio,
    ),
    _P(
        "gamma_sr",
        "rad",
        "float",
        "ring-planet mesh phase relative to sun-planet (centre of the double-contact zones; "
        "2 pi = one mesh cycle)",
        "finite",
        math.isfinite,
    ),
    _P(
        "sun_tpm_amount",
        "m",
        "float",
        "sun tip and root relief amount (linear relief)",
        "in [0, 1e-3] m (relief is micrometres)",
        _relief_amount,
    ),
    _P(
        "sun_tpm_start",
        "rad",
        "float",
        "sun roll angle where tip relief starts (root relief mirrors it)",
        "between the sun tip roll angle minus half the contact length and the tip",
    ),
    _P(
        "ring_tpm_amount",
        "m",
        "float",
        "ring tip and root relief amount (linear relief)",
        "in [0, 1e-3] m (relief is micrometres)",
        _relief_amount,
    ),
    _P(
        "ring_tpm_start",
        "rad",
        "float",
        "ring roll angle where tip relief starts (root relief mirrors it)",
        "between the ring tip roll angle and the tip plus half the contact length",
    ),
    _P(
        "torque",
        "N m",
        "float",
        "input torque on the sun",
        "> 0 (the meshes need load)",
        _positive,
    ),
    _P(
        "damping_ratio", "1", "float", "modal damping ratio zeta", "in (0, 1)", lambda v: 0 < v < 1
    ),
    # Geometry the paper states in Table 1 or Fig. 2 (added names, SPEC section 2 allows it).
    _P("sun_teeth", "1", "int", "number of sun teeth", "an integer >= 3", lambda v: v >= 3),
    _P("planet_teeth", "1", "int", "number of planet teeth", "an integer >= 3", lambda v: v >= 3),
    _P("ring_teeth", "1", "int", "number of ring teeth", "an integer >= 3", lambda v: v >= 3),
    _P(
        "sun_base_radius",
        "m",
        "float",
        "sun base radius r_s (torque to mesh force)",
        "> 0",
        _positive,
    ),
    _P("sun_tip_roll_angle", "rad", "float", "sun roll angle at the tooth tip", "> 0", _positive),
    _P(
        "ring_tip_roll_angle", "rad", "float", "ring roll angle at the tooth tip", "> 0", _positive
    ),
    _P(
        "sun_contact_start",
        "1",
        "float",
        "time of entry of a new sun-planet tooth pair (start of double contact) in mesh "
        "cycles from the origin of Fig. 2",
        "in [0, 1)",
        lambda v: 0 <= v < 1,
    ),
]
PARAMETERS: dict[str, Parameter] = {p.name: p for p in _PARAMETER_LIST}
SYSTEM_FIELDS = tuple(PARAMETERS)


@dataclass(frozen=True)
class GearSystem:
    """A validated planetary gear: every field of `PARAMETERS` in SI units.

    Fourier tables of the mesh stiffness (Table 2) are held beside the flat
    parameters: complex harmonic l = 1, 2, ... of k(t) - k_mean [N/m] for
    planet 1, time in mesh cycles from the origin of Fig. 2. ``sun_tpm_start``
    or ``ring_tpm_start`` equal to NaN means "at HPSTC": the relief spans the
    double-contact zones exactly.
    """

    n_planets: int
    planet_angles: tuple[float, ...]
    sun_mass: float
    ring_mass: float
    carrier_mass: float
    planet_mass: float
    sun_inertia: float
    ring_inertia: float
    carrier_inertia: float
    planet_inertia: float
    sun_bearing_stiffness: float
    ring_bearing_stiffness: float
    carrier_bearing_stiffness: float
    planet_bearing_stiffness: float
    sun_torsional_stiffness: float
    ring_torsional_stiffness: float
    carrier_torsional_stiffness: float
    ring_fixed: bool
    carrier_rotation_fixed: bool
    sun_pressure_angle: float
    ring_pressure_angle: float
    sun_planet_stiffness: float
    ring_planet_stiffness: float
    sun_stiffness_max: float
    sun_stiffness_min: float
    sun_contact_ratio: float
    ring_stiffness_max: float
    ring_stiffness_min: float
    ring_contact_ratio: float
    gamma_sr: float
    sun_tpm_amount: float
    sun_tpm_start: float
    ring_tpm_amount: float
    ring_tpm_start: float
    torque: float
    damping_ratio: float
    sun_teeth: int
    planet_teeth: int
    ring_teeth: int
    sun_base_radius: float
    sun_tip_roll_angle: float
    ring_tip_roll_angle: float
    sun_contact_start: float
    sun_harmonics: tuple[complex, ...] = field(default=(), repr=False)
    sun_harmonics_tpm: tuple[complex, ...] = field(default=(), repr=False)
    ring_harmonics: tuple[complex, ...] = field(default=(), repr=False)
    ring_harmonics_tpm: tuple[complex, ...] = field(default=(), repr=False)

    def __post_init__(self):
        for name, p in PARAMETERS.items():
            value = getattr(self, name)
            if p.kind == "angles":
                continue
            if name.endswith("_tpm_start") and isinstance(value, float) and math.isnan(value):
                continue
            if p.kind == "bool":
                if not isinstance(value, bool | np.bool_):
                    _fail(name, value, p.rule)
                continue
            if p.kind == "int" and (isinstance(value, bool) or int(value) != value):
                _fail(name, value, p.rule)
            if not math.isfinite(float(value)) or (p.check is not None and not p.check(value)):
                _fail(name, value, p.rule)
        self._check_planets()
        for mesh in ("sun", "ring"):
            kmax = getattr(self, f"{mesh}_stiffness_max")
            kmin = getattr(self, f"{mesh}_stiffness_min")
            if kmin > kmax:
                _fail(f"{mesh}_stiffness_min", kmin, f"<= {mesh}_stiffness_max ({kmax:g} N/m)")
            if getattr(self, f"{mesh}_tpm_amount") == 0 and math.isnan(
                getattr(self, f"{mesh}_tpm_start")
            ):
                continue  # no relief at its default start: no shape to check (e.g. cr > 2)
            length = self.relief_length(mesh)
            cr = getattr(self, f"{mesh}_contact_ratio")
            if not relief_length_valid(length, cr):
                start = getattr(self, f"{mesh}_tpm_start")
                _fail(
                    f"{mesh}_tpm_start",
                    start,
                    f"a relief length in (0, {mesh}_contact_ratio/2 = {cr / 2:.3f}] mesh cycles "
                    f"(got {length:.3f} cycles: the relief must start between the tip and "
                    "the point where tip and root reliefs would overlap)",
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

    def replace(self, **changes) -> GearSystem:
        """A copy with some parameters changed (validated again)."""
        return dataclasses.replace(self, **changes)


def relief_length_valid(length, contact_ratio):
    """Relief lengths [cycles] that fit: 0 < L <= contact_ratio / 2 (elementwise)."""
    return (length > 0) & (length <= contact_ratio / 2 + 1e-12)


def _fail(name, value, rule):
    unit = PARAMETERS[name].unit
    shown = f"{value!r} [{unit}]" if unit != "1" else repr(value)
    raise ParameterError(f"parameter {name!r} = {shown} is invalid: expected {rule}")
