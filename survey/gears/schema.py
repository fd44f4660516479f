"""The parameter schema: every parameter of a gear system, of its drawing data and
of the survey methods, declared once with its SI unit, meaning, rule and default.

Everything else is derived from this table: the fields of `GearSystem`, the
spec checks, the store attrs, the system files, `survey parameters` and the
parameter reference in docs/parameters.md.

Roles:
- "model": a field of the validated `GearSystem` the physics reads;
- "drawing": drawing data a system is derived from (module, tip diameters,
  profile shifts, face width, ...), read by `survey.gears.systems`;
- "derived": a quantity derived from the drawing and stored with the results,
  never an input (centre distance, base radii of planet and ring, HPSTC roll
  angles, ...);
- "method": a setting of a survey method (mode, mesh frequency, cycles, ...).

Defaults: a value; DERIVED (derived from the drawing data unless stated);
REQUIRED (must be stated); or None for a method setting that has none.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .tooth_profile import RING_CUTTER_TEETH  # the shaper cutter's size, and why

__all__ = [
    "DERIVED",
    "PARAMETERS",
    "RELIEF_AMOUNT_LIMIT",
    "REQUIRED",
    "UNIT_SLIPS",
    "Parameter",
    "did_you_mean",
    "display_unit_of",
    "parameters_with_role",
]

DERIVED = "derived"
REQUIRED = "required"


@dataclass(frozen=True)
class Parameter:
    """One parameter: name, SI unit, kind, meaning, rule (text and check), default.

    kind is "float", "int", "bool", "angles" (a list of angles [rad]) or "str".
    plausible: (low, high) SI bounds of a physically plausible value, or None; `check`
    and `rule` include them (a value outside is refused with the parameter named).
    display: the unit a person reads the value in (`survey parameters`, figures,
    reports): a gear engineer's unit of the quantity (um of relief, mm of a drawing,
    deg, rpm, N/um); the store and the physics stay in `unit`.
    sweepable: whether the parameter may be a survey axis ([grid] or [sample]); a
    setting of how a method runs (cycles, history, ...) is not.
    vectorised: the methods that span this axis in one numpy call (no new gear system
    per value).
    """

    name: str
    unit: str
    kind: str
    description: str
    rule: str
    check: Callable[[object], bool] | None = None
    default: object = REQUIRED
    role: str = "model"
    plausible: tuple[float, float] | None = None
    display: str = ""
    sweepable: bool = True
    vectorised: tuple[str, ...] = ()

    @property
    def display_unit(self) -> str:
        return self.display or self.unit


def _positive(v):
    return v > 0


def _nonnegative(v):
    return v >= 0


def _open_right_angle(v):
    return (v > 0) & (v < math.pi / 2)


def _within(low, high, closed=(False, False)):
    """low < v < high (or <= where closed), elementwise: checks run on whole axes."""

    def check(v):
        above = (v >= low) if closed[0] else (v > low)
        below = (v <= high) if closed[1] else (v < high)
        return above & below

    return check


def _finite(v):
    return np.isfinite(v)


def _at_least(n):
    return lambda v: v >= n


def _member(v):
    return v in ("sun", "carrier", "ring")


# Relief is micrometres; a value above 1 mm is almost surely a unit slip [m].
RELIEF_AMOUNT_LIMIT = 1e-3
_relief_amount = _within(0.0, RELIEF_AMOUNT_LIMIT, (True, True))


def _p(
    name,
    unit,
    kind,
    description,
    rule,
    check=None,
    default=REQUIRED,
    role="model",
    plausible=None,
    display=None,
    sweepable=True,
    vectorised=(),
):
    display = _DISPLAY.get(unit, unit) if display is None else display
    if plausible is not None:
        low, high = plausible
        rule = f"{rule}, within the plausible {low:g} to {high:g}" + (f" {unit}" * (unit != "1"))
        check = _both(check, _within(low, high, (True, True)))
    return Parameter(
        name, unit, kind, description, rule, check, default, role, plausible, display,
        sweepable, vectorised,
    )  # fmt: skip


# The unit a gear engineer reads a quantity of each SI unit in (lengths of a drawing in
# mm, angles in deg, stiffnesses in N/um, moduli in GPa); a parameter may name its own
# (relief amounts in um, the load per face width in N/mm).
_DISPLAY = {
    "m": "mm",
    "rad": "deg",
    "N/m": "N/um",
    "Pa": "GPa",
    "1/m": "1/in",
    "rad/s": "rpm",
}
_RELIEF = "um"  # relief amounts are micrometres (and so are deflections)
_PERTURBATION = ("perturbation",)  # relief and damping: one numpy call per gear system
_SETTING = {"sweepable": False}  # how a method runs, never a survey axis


def _both(first, second):
    """Elementwise `first(v) & second(v)` (checks run on whole axes)."""
    return second if first is None else (lambda v: first(v) & second(v))


# Physically plausible ranges [SI]. Values outside them are unit slips or typos, not gears;
# several also break the numerics silently (a vanishing damping ratio makes the resonant
# peak of Eq. 29 infinite with status ok, a 1e-300 kg mass makes the eigensolver fail).
# Modal damping ratio: below 1e-4 the resonant amplification 1 / (2 zeta) exceeds 5000,
# which no geared system with lubricated contacts reaches; above 0.5 the resonances the
# survey is about are gone and the perturbation solution's light-damping premise fails.
_DAMPING = (1e-4, 0.5)
# Sun torque: from 1 mN m (instrument and watch gear trains) to 1e7 N m, the carrier torque
# of a 10 MW wind-turbine main gearbox (P / omega = 1e7 W / about 1 rad/s); a sun carries
# less than its carrier.
_TORQUE = (1e-3, 1e7)
# Masses and inertias I / r^2: from 1 mg (a module-0.1 mm pinion of 2 mm diameter and 1 mm
# face weighs about 0.03 g) to 1000 t (beyond the largest mill and kiln ring gears).
_MASS = (1e-6, 1e6)
# Mesh stiffness: ISO 6336-1 gives about 20 N/(mm um) per face width for steel
# (survey/gears/iso6336.py), 2e7 N/m per mm; 1e5 N/m covers a 0.5 mm plastic face (about
# 1/70 of steel's modulus), 1e11 N/m a 5 m steel face.
_MESH_STIFFNESS = (1e5, 1e11)
# Bearing and torsional stiffness: above 1e12 N/m a support is rigid for any gear heavier
# than 1 g (its natural frequency exceeds 5 MHz, far above any mesh frequency); 0 is a
# floating member where the rule allows it. Stated supports are at least 1e4 N/m (a soft
# elastomer mount).
_SUPPORT = (1e4, 1e12)
_SUPPORT_OR_FLOATING = (0.0, 1e12)
# Module: 0.1 mm (fine-pitch instrument gears) to 100 mm (the coarsest mill and kiln
# gears); the diametral pitch P = 1 / module over the same range.
_MODULE = (1e-4, 0.1)
_DIAMETRAL_PITCH = (10.0, 1e4)
# Face width: 0.1 mm (instrument gears) to 2 m (wider than marine and mill gear faces).
_FACE_WIDTH = (1e-4, 2.0)

# Units a plausible value is often written in by mistake as an SI number: a value outside
# its plausible range that fits when read in one of these gets "did you mean '3 mm'?".
UNIT_SLIPS = {
    "m": (("mm", 1e-3), ("um", 1e-6)),
    "1/m": (("1/in", 1 / 0.0254), ("1/mm", 1e3)),
    "kg": (("g", 1e-3), ("t", 1e3)),
    "N m": (("kN m", 1e3), ("N mm", 1e-3)),
    "N/m": (("N/um", 1e6), ("N/mm", 1e3)),
    "rad": (("deg", math.pi / 180),),
}


_FLOAT, _INT, _BOOL = "float", "int", "bool"
GEARS = ("sun", "planet", "ring")  # the members with teeth, each with its own material
_POS = "> 0"
_UNUSED_WHEN_RING_FIXED = "> 0 (may be left out when the ring is fixed: it does not enter)"

# fmt: off
_LIST = [
    # -- planets --------------------------------------------------------------------------
    _p("n_planets", "1", _INT, "number of planets N", "an integer >= 1", _at_least(1)),
    _p(
        "planet_angles",
        "rad",
        "angles",
        "circumferential planet positions psi_n (default: equally spaced, 2 pi n / N)",
        "N strictly increasing angles in [0, 2 pi) that can be assembled",
        default=DERIVED,
    ),
    # -- masses and inertias --------------------------------------------------------------
    _p("sun_mass", "kg", _FLOAT, "sun mass", _POS, _positive, DERIVED, plausible=_MASS),
    _p("ring_mass", "kg", _FLOAT, "ring mass", _UNUSED_WHEN_RING_FIXED, _positive, DERIVED,
       plausible=_MASS),
    _p("carrier_mass", "kg", _FLOAT, "carrier mass", _POS, _positive, plausible=_MASS),
    _p("planet_mass", "kg", _FLOAT, "planet mass", _POS, _positive, DERIVED, plausible=_MASS),
    _p(
        "sun_inertia", "kg", _FLOAT, "sun inertia I_s / r_s^2 (r_s base radius)", _POS, _positive,
        DERIVED,
        plausible=_MASS,
    ),
    _p(
        "ring_inertia", "kg", _FLOAT, "ring inertia I_r / r_r^2 (r_r base radius)",
        _UNUSED_WHEN_RING_FIXED, _positive, DERIVED,
        plausible=_MASS,
    ),
    _p(
        "carrier_inertia", "kg", _FLOAT,
        "carrier inertia I_c / r_c^2 (r_c radius of planet centres)",
        "> 0 (may be left out when the carrier rotation is fixed)", _positive, DERIVED,
        plausible=_MASS,
    ),
    _p(
        "planet_inertia", "kg", _FLOAT, "planet inertia I_p / r_p^2 (r_p base radius)", _POS,
        _positive, DERIVED,
        plausible=_MASS,
    ),
    # -- bearings and supports ------------------------------------------------------------
    _p(
        "sun_bearing_stiffness", "N/m", _FLOAT,
        "sun translational bearing stiffness (0: a floating sun)", ">= 0", _nonnegative,
        plausible=_SUPPORT_OR_FLOATING,
    ),
    _p(
        "ring_bearing_stiffness", "N/m", _FLOAT,
        "ring translational bearing stiffness (0: a floating ring)",
        ">= 0 (may be left out when the ring is fixed)", _nonnegative, DERIVED,
        plausible=_SUPPORT_OR_FLOATING,
    ),
    _p(
        "carrier_bearing_stiffness", "N/m", _FLOAT, "carrier translational bearing stiffness",
        _POS, _positive,
        plausible=_SUPPORT,
    ),
    _p(
        "planet_bearing_stiffness", "N/m", _FLOAT,
        "planet bearing stiffness (radial and tangential)", _POS, _positive,
        plausible=_SUPPORT,
    ),
    _p(
        "sun_torsional_stiffness", "N/m", _FLOAT, "sun torsional stiffness on u_s", ">= 0",
        _nonnegative, 0.0,
        plausible=_SUPPORT_OR_FLOATING,
    ),
    _p(
        "ring_torsional_stiffness", "N/m", _FLOAT, "ring torsional stiffness on u_r", ">= 0",
        _nonnegative, 0.0,
        plausible=_SUPPORT_OR_FLOATING,
    ),
    _p(
        "carrier_torsional_stiffness", "N/m", _FLOAT, "carrier torsional stiffness on u_c",
        ">= 0", _nonnegative, 0.0,
        plausible=_SUPPORT_OR_FLOATING,
    ),
    _p(
        "ring_fixed", "1", _BOOL, "ring held: its x, y, u are removed", "true or false",
        default=True,
    ),
    _p(
        "carrier_rotation_fixed", "1", _BOOL,
        "carrier rotational deviation held at zero: u_c removed", "true or false", default=True,
    ),
    # -- meshes ---------------------------------------------------------------------------
    _p(
        "sun_pressure_angle", "rad", _FLOAT,
        "sun-planet operating pressure angle alpha_s (default: from the profile shifts)",
        "in (0, pi/2)", _open_right_angle, DERIVED,
    ),
    _p(
        "ring_pressure_angle", "rad", _FLOAT,
        "ring-planet operating pressure angle alpha_r (default: from the centre distance)",
        "in (0, pi/2)", _open_right_angle, DERIVED,
    ),
    _p(
        "sun_planet_stiffness", "N/m", _FLOAT,
        "mean sun-planet mesh stiffness k_sp (default: from the mesh stiffness source)", _POS,
        _positive, DERIVED,
        plausible=_MESH_STIFFNESS,
    ),
    _p(
        "ring_planet_stiffness", "N/m", _FLOAT,
        "mean ring-planet mesh stiffness k_rp (default: from the mesh stiffness source)", _POS,
        _positive, DERIVED,
        plausible=_MESH_STIFFNESS,
    ),
    _p(
        "sun_stiffness_max", "N/m", _FLOAT,
        "sun-planet stiffness in double contact (rectangular model; default ISO 6336-1)", _POS,
        _positive, DERIVED,
        plausible=_MESH_STIFFNESS,
    ),
    _p(
        "sun_stiffness_min", "N/m", _FLOAT,
        "sun-planet stiffness in single contact (rectangular model; default ISO 6336-1)",
        "> 0 and <= sun_stiffness_max", _positive, DERIVED,
        plausible=_MESH_STIFFNESS,
    ),
    _p(
        "sun_contact_ratio", "1", _FLOAT, "sun-planet contact ratio (default: involute geometry)",
        "in (1, 3)", _within(1, 3), DERIVED,
    ),
    _p(
        "ring_stiffness_max", "N/m", _FLOAT,
        "ring-planet stiffness in double contact (rectangular model; default ISO 6336-1)",
        _POS, _positive, DERIVED,
        plausible=_MESH_STIFFNESS,
    ),
    _p(
        "ring_stiffness_min", "N/m", _FLOAT,
        "ring-planet stiffness in single contact (rectangular model; default ISO 6336-1)",
        "> 0 and <= ring_stiffness_max", _positive, DERIVED,
        plausible=_MESH_STIFFNESS,
    ),
    _p(
        "ring_contact_ratio", "1", _FLOAT,
        "ring-planet contact ratio (default: involute geometry)", "in (1, 3)",
        _within(1, 3), DERIVED,
    ),
    _p(
        "gamma_sr", "rad", _FLOAT,
        "ring-planet mesh phase relative to sun-planet (centre of the double-contact zones; "
        "2 pi = one mesh cycle; default: from the stiffness data or the tooth geometry)",
        "finite", _finite, DERIVED,
    ),
    # -- relief (tooth profile modification) ----------------------------------------------
    _p(
        "sun_tpm_amount", "m", _FLOAT, "sun tip and root relief amount (linear relief)",
        "in [0, 1e-3] m (relief is micrometres)", _relief_amount, 0.0,
        display=_RELIEF, vectorised=_PERTURBATION,
    ),
    _p(
        "sun_tpm_start", "rad", _FLOAT,
        "sun roll angle where tip relief starts (root relief mirrors it; default HPSTC)",
        "on the active profile: between the sun tip roll angle minus half the contact length "
        "and the tip",
        default=math.nan, vectorised=_PERTURBATION,
    ),
    _p(
        "ring_tpm_amount", "m", _FLOAT, "ring tip and root relief amount (linear relief)",
        "in [0, 1e-3] m (relief is micrometres)", _relief_amount, 0.0,
        display=_RELIEF, vectorised=_PERTURBATION,
    ),
    _p(
        "ring_tpm_start", "rad", _FLOAT,
        "ring roll angle where tip relief starts (root relief mirrors it; default HPSTC)",
        "on the active profile: between the ring tip roll angle and the tip plus half the "
        "contact length",
        default=math.nan, vectorised=_PERTURBATION,
    ),
    # -- load and damping -----------------------------------------------------------------
    _p("torque", "N m", _FLOAT, "input torque on the sun", "> 0 (the meshes need load)",
       _positive, plausible=_TORQUE),
    _p(
        "damping_ratio", "1", _FLOAT, "modal damping ratio zeta", "in (0, 1)",
        _within(0, 1), 0.03,
        plausible=_DAMPING, vectorised=_PERTURBATION,
    ),
    # -- tooth geometry the physics reads ---------------------------------------------------
    _p("sun_teeth", "1", _INT, "number of sun teeth z_s", "an integer >= 5", _at_least(5)),
    _p("planet_teeth", "1", _INT, "number of planet teeth z_p", "an integer >= 5", _at_least(5)),
    _p("ring_teeth", "1", _INT, "number of ring teeth z_r", "an integer >= 5", _at_least(5)),
    _p(
        "sun_base_radius", "m", _FLOAT, "sun base radius r_s (torque to mesh force)", _POS,
        _positive, DERIVED,
    ),
    _p(
        "sun_tip_roll_angle", "rad", _FLOAT, "sun roll angle at the tooth tip", _POS, _positive,
        DERIVED,
    ),
    _p(
        "ring_tip_roll_angle", "rad", _FLOAT, "ring roll angle at the tooth tip", _POS,
        _positive, DERIVED,
    ),
    _p(
        "sun_contact_start", "1", _FLOAT,
        "time of entry of a new sun-planet tooth pair (start of double contact) in mesh "
        "cycles from the time origin (default: from the stiffness data, else a pair at the "
        "pitch point at t = 0)",
        "in [0, 1)", _within(0, 1, (True, False)), DERIVED,
    ),
    # -- drawing data -------------------------------------------------------------------------
    _p("module", "m", _FLOAT, "normal module m (or give diametral_pitch)", _POS, _positive,
       DERIVED, "drawing", plausible=_MODULE),
    _p(
        "diametral_pitch", "1/m", _FLOAT,
        "diametral pitch P = 1 / module (e.g. '9 1/in'), instead of module", _POS, _positive,
        None, "drawing",
        plausible=_DIAMETRAL_PITCH,
    ),
    _p(
        "pressure_angle", "rad", _FLOAT, "reference (generating) pressure angle alpha_0",
        "in (0, pi/2)", _open_right_angle, math.radians(20), "drawing",
    ),
    _p("sun_profile_shift", "1", _FLOAT, "sun profile shift coefficient x_s", "in [-1, 1.5]",
       _within(-1, 1.5, (True, True)), 0.0, "drawing"),
    _p("planet_profile_shift", "1", _FLOAT, "planet profile shift coefficient x_p",
       "in [-1, 1.5]", _within(-1, 1.5, (True, True)), 0.0, "drawing"),
    _p(
        "ring_profile_shift", "1", _FLOAT,
        "ring profile shift coefficient x_r (positive: the ring's profile moved away from its "
        "centre, which widens the ring-planet centre distance)",
        "in [-1, 1.5]", _within(-1, 1.5, (True, True)), 0.0, "drawing",
    ),
    _p("addendum_coefficient", "1", _FLOAT, "addendum coefficient h_a* of all three gears",
       "in (0, 2)", _within(0, 2), 1.0, "drawing"),
    _p("dedendum_coefficient", "1", _FLOAT,
       "dedendum coefficient h_f* of the basic rack (ISO 6336-1 C_B)", "in (0, 2)",
       _within(0, 2), 1.25, "drawing"),
    _p("sun_tip_diameter", "m", _FLOAT, "sun tip diameter d_a,s (default: from the addendum)",
       _POS, _positive, DERIVED, "drawing"),
    _p("planet_tip_diameter", "m", _FLOAT,
       "planet tip diameter d_a,p (default: from the addendum)", _POS, _positive, DERIVED,
       "drawing"),
    _p("ring_tip_diameter", "m", _FLOAT,
       "ring (internal) tip diameter d_a,r (default: from the addendum)", _POS, _positive,
       DERIVED, "drawing"),
    _p("face_width", "m", _FLOAT, "face width b of the meshes", _POS, _positive, None,
       "drawing", plausible=_FACE_WIDTH),
    _p("sun_bore_diameter", "m", _FLOAT, "sun bore diameter (masses from geometry)", ">= 0",
       _nonnegative, 0.0, "drawing"),
    _p("planet_bore_diameter", "m", _FLOAT, "planet bore diameter (masses from geometry)",
       ">= 0", _nonnegative, 0.0, "drawing"),
    _p("ring_outer_diameter", "m", _FLOAT, "ring rim outer diameter (ring mass from geometry)",
       _POS, _positive, None, "drawing"),
    _p("density", "kg/m^3", _FLOAT, "material density (masses from geometry)", _POS, _positive,
       7850.0, "drawing"),
    # -- tooth geometry and material of the `geometry` mesh stiffness source ------------------
    _p("rack_fillet_radius_coefficient", "1", _FLOAT,
       "root fillet radius rho_fP / m of the basic rack that generates sun and planets "
       "(ISO 53 profile A: 0.38)", "in [0, 0.6)", lambda v: 0 <= v < 0.6, 0.38, "drawing"),
    _p("ring_cutter_teeth", "1", _INT,
       "tooth count of the pinion-type (shaper) cutter that generates the ring's fillet",
       "an integer >= 10", _at_least(10), RING_CUTTER_TEETH, "drawing"),
    _p("youngs_modulus", "Pa", _FLOAT, "Young's modulus of the gears (steel: 206 GPa)", _POS,
       _positive, 206e9, "drawing"),
    _p("poisson_ratio", "1", _FLOAT, "Poisson's ratio of the gears (steel: 0.3)",
       "in (0, 0.5)", _within(0, 0.5), 0.3, "drawing"),
    *(
        _p(f"{gear}_youngs_modulus", "Pa", _FLOAT,
           f"Young's modulus of the {gear} (default: youngs_modulus)", _POS, _positive,
           DERIVED, "drawing")
        for gear in GEARS
    ),
    *(
        _p(f"{gear}_poisson_ratio", "1", _FLOAT,
           f"Poisson's ratio of the {gear} (default: poisson_ratio)", "in (0, 0.5)",
           _within(0, 0.5), DERIVED, "drawing")
        for gear in GEARS
    ),
    _p(
        "stiffness_load", "N/m", _FLOAT,
        "tangential load per face width F_t / b at which the mesh stiffness is estimated "
        "(ISO 6336-1 and geometry sources; default: the sun-planet load T / (N r_s b))",
        _POS, _positive, DERIVED, "drawing", display="N/mm",
    ),
    # -- derived, stored with the results ---------------------------------------------------
    _p("centre_distance", "m", _FLOAT, "operating centre distance sun-planet = ring-planet",
       "derived, not an input", role="derived", default=DERIVED),
    _p("planet_base_radius", "m", _FLOAT, "planet base radius", "derived, not an input",
       role="derived", default=DERIVED),
    _p("ring_base_radius", "m", _FLOAT, "ring base radius", "derived, not an input",
       role="derived", default=DERIVED),
    _p("sun_hpstc_roll_angle", "rad", _FLOAT,
       "sun roll angle at the highest point of single tooth contact",
       "derived, not an input", role="derived", default=DERIVED),
    _p("sun_lpstc_roll_angle", "rad", _FLOAT,
       "sun roll angle at the lowest point of single tooth contact",
       "derived, not an input", role="derived", default=DERIVED),
    _p("ring_hpstc_roll_angle", "rad", _FLOAT,
       "ring roll angle at the highest point of single tooth contact (near the ring tip)",
       "derived, not an input", role="derived", default=DERIVED),
    _p("ring_lpstc_roll_angle", "rad", _FLOAT,
       "ring roll angle at the lowest point of single tooth contact",
       "derived, not an input", role="derived", default=DERIVED),
    # -- survey method settings ---------------------------------------------------------------
    _p("mode", "1", _INT, "rotational mode number (1 = lowest)", "an integer >= 1",
       _at_least(1), 1, "method"),
    _p("mesh_order", "1", _INT,
       "mesh order l of the resonance (l x mesh frequency = natural frequency), driven by "
       "the l-th harmonics of the mesh stiffness and relief excitation",
       "an integer 1 to 5", _within(1, 5, (True, True)), 1, "method"),
    _p("mesh_frequency", "Hz", _FLOAT, "mesh frequency", _POS, _positive, None, "method",
       vectorised=("timedomain",)),
    _p("input_speed", "rad/s", _FLOAT,
       "speed of the input member (e.g. '3000 rpm'), instead of mesh_frequency", _POS,
       _positive, None, "method", vectorised=("timedomain",)),
    _p("input_member", "1", "str", "member driven at input_speed, carrying the input torque",
       "one of sun, carrier, ring (not fixed_member)", _member, "sun", "method", **_SETTING),
    _p("fixed_member", "1", "str", "member held at rest (sets the kinematics)",
       "one of sun, carrier, ring (not input_member)", _member, "ring", "method", **_SETTING),
    _p("cycles", "1", _INT, "mesh cycles simulated per speed point (settle + record)",
       "an integer >= 1", _at_least(1), 150, "method", **_SETTING),
    _p("steps_per_cycle", "1", _INT,
       "fixed Runge-Kutta steps per mesh cycle of the time-domain kernel", "an integer >= 16",
       _at_least(16), 128, "method", **_SETTING),
    _p("segment_points", "1", _INT,
       "speed points per checkpointed segment of a sweep (none: about 5 s of one core)",
       "an integer >= 1", _at_least(1), None, "method", **_SETTING),
    _p("history", "1", _BOOL,
       "store the waveforms (time domain: the recorded cycles along `time`; static: one "
       "mesh cycle along `mesh_position`)", "true or false", default=False, role="method",
       **_SETTING),
    _p("steady_tolerance", "1", _FLOAT,
       "steady-state early stop of a time-domain point: settle until the per-cycle RMS "
       "changes by less than this fraction of its largest coordinate 3 cycles in a row, "
       "then record record_cycles (cycles: the upper bound; 0: always all cycles)",
       ">= 0 and < 1", lambda v: 0 <= v < 1, 3e-4, "method", **_SETTING),
    _p("tpm_model", "1", _INT,
       "time-domain relief model: 1 every tooth pair's contact, 2 mesh stiffness with the "
       "relief as the STE difference of the decoupled pairs (Section 2.2)", "1 or 2",
       lambda v: v in (1, 2), 1, "method"),
    _p("record_cycles", "1", _INT, "mesh cycles recorded at the end of each point",
       "an integer >= 1 and <= cycles", _at_least(1), 30, "method", **_SETTING),
]
# fmt: on

PARAMETERS: dict[str, Parameter] = {p.name: p for p in _LIST}


def did_you_mean(name: str, choices) -> str:
    """' (did you mean 'x'?)' for a near-miss name among `choices`, else ''."""
    close = difflib.get_close_matches(name, sorted(choices), n=1, cutoff=0.75)
    return f" (did you mean {close[0]!r}?)" if close else ""


def display_unit_of(unit: str) -> str:
    """The display unit of a quantity in SI `unit` that declares none of its own."""
    return _DISPLAY.get(unit, unit)


def parameters_with_role(*roles: str) -> dict[str, Parameter]:
    """The schema's parameters of the given roles, in declaration order."""
    return {name: p for name, p in PARAMETERS.items() if p.role in roles}
