"""ISO 6336-1:2019 method B estimate of spur-gear tooth stiffness.

The single stiffness c' of one tooth pair and the mesh stiffness c_gamma_alpha
(both per unit face width) of ISO 6336-1, clause 9 ("Tooth stiffness
parameters c' and c_gamma"), method B (9.3), and a rectangular mesh-stiffness
wave built from them for the lumped model.

Units are SI throughout: a stiffness per unit face width is in N/m per m of
face width, i.e. N/m^2. ISO 6336 prints it in N/(mm um); 1 N/(mm um) = 1e9
N/m^2 (`ISO_STIFFNESS_UNIT`). Its flexibility q' is in mm um / N = 1e-9 m^2/N.
Angles are in radians, loads per face width in N/m.

What was confirmed, and where (public sources, read through the search tool):

* The nine constants C1..C9 of q' (`Q_PRIME_CONSTANTS`) are, digit for digit,
  those of two independent open implementations: the Python library
  efirvida/python-gearbox (gearbox/standards/iso.py, function ``__c__``) and the
  MATLAB code gfsReboucas/Drivetrain (Gear_Set.m, ``get.cprime_th``, which
  cites ISO 6336-1). Both also use C_M = 0.8, C_R = 1 for solid blanks,
  C_B = [1 + 0.5 (1.2 - h_fP/m)] [1 - 0.02 (20 deg - alpha_Pn)] and
  c_gamma_alpha = c' (0.75 eps_alpha + 0.25).
  (The Drivetrain code has C9 x1^2 where the ISO term is C9 x2^2, a typo
  there; python-gearbox has C9 x2^2, as here.)
* The validity range of the q' regression, x1 >= x2 and -0.5 <= x1 + x2 <= 2,
  is the check python-gearbox makes before using it. Outside it this module
  warns (`ValidityRangeWarning`) but still evaluates the formula.
* A worked example: gfsReboucas/Drivetrain (MATISO_6336.m, ``example_01``)
  lists the reference values of ISO/TR 6336-30:2017 example 1 (z = 17/103,
  m_n = 8 mm, alpha_n = 20 deg, beta = 15.8 deg, x = 0.145/0, basic rack D with
  h_fP = 1.4 m_n): c'_th = 17.85584 and c' = 12.37047 N/(mm um). This module
  reproduces both to all the printed digits (tests/gears/test_iso6336.py).

Not confirmed from a retrievable source (taken from ISO 6336-1 as recalled,
and flagged as such in the docstrings):

* the rule for internal gears, z_n2 = infinity in q' (`single_stiffness`,
  ``internal=True``): no public text or code that states it could be found.
  gfsReboucas/Drivetrain instead puts the ring's tooth count into q' with a
  negative sign (the DIN 3960 convention for internal gears it uses
  throughout), which makes a planet-ring pair some 5 % stiffer still; that
  is not adopted here;
* the load correction of c' below F_t K_A / b = 100 N/mm by the factor
  ((F_t K_A / b) / 100 N/mm)^0.25: neither open implementation applies it;
* the clause numbers cited in the Notes (ISO 6336-1, 9.3.x) follow the layout
  of the standard's method B section as recalled; equation numbers are not
  cited because the 2019 text itself could not be consulted.
"""

from __future__ import annotations

import math
import numbers
import warnings

__all__ = [
    "CORRECTION_FACTOR",
    "GEAR_BLANK_FACTOR",
    "ISO_STIFFNESS_UNIT",
    "LOAD_CORRECTION_LIMIT",
    "Q_PRIME_CONSTANTS",
    "ValidityRangeWarning",
    "basic_rack_factor",
    "mesh_stiffness",
    "rectangular_stiffness",
    "single_stiffness",
    "theoretical_single_stiffness",
]

#: 1 N/(mm um), the stiffness unit ISO 6336 prints, in N/m^2.
ISO_STIFFNESS_UNIT = 1e9

#: C1..C9 of q' [mm um / N] (ISO 6336-1, 9.3.2, method B).
Q_PRIME_CONSTANTS = (
    0.04723,
    0.15551,
    0.25791,
    -0.00635,
    -0.11654,
    -0.00193,
    -0.24188,
    0.00529,
    0.00182,
)

#: C_M, correction factor from theory to measurement (ISO 6336-1, 9.3.3).
CORRECTION_FACTOR = 0.8

#: C_R, gear blank factor of solid disc gears (ISO 6336-1, 9.3.4).
GEAR_BLANK_FACTOR = 1.0

#: Load per face width F_t K_A / b [N/m] (100 N/mm) below which c' is reduced.
LOAD_CORRECTION_LIMIT = 1e5

_MIN_TEETH = 5
_MAX_PRESSURE_ANGLE = math.pi / 4
_MAX_DEDENDUM = 2.0
_MAX_MESH_CONTACT_RATIO = 3.0  # the project's contact-ratio rule (parameters.py)


class ValidityRangeWarning(UserWarning):
    """The inputs lie outside the range in which the ISO regression was fitted."""


def _fail(name, value, expected):
    raise ValueError(f"parameter {name!r} = {value!r} is invalid: expected {expected}")


def _teeth(name, value):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        _fail(name, value, f"an integer >= {_MIN_TEETH} (a number of teeth)")
    if value < _MIN_TEETH:
        _fail(name, value, f"an integer >= {_MIN_TEETH} (a number of teeth)")
    return int(value)


def _real(name, value, expected="a finite real number"):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        _fail(name, value, expected)
    value = float(value)
    if not math.isfinite(value):
        _fail(name, value, expected)
    return value


def _positive(name, value, unit):
    expected = f"a finite number > 0 [{unit}]"
    value = _real(name, value, expected)
    if value <= 0:
        _fail(name, value, expected)
    return value


def _virtual_teeth(name, value, allow_infinite):
    expected = f"a real number >= {_MIN_TEETH} (virtual number of teeth z_n)"
    if allow_infinite:
        expected += " or math.inf (internal gear)"
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        _fail(name, value, expected)
    value = float(value)
    if math.isnan(value) or value < _MIN_TEETH or (math.isinf(value) and not allow_infinite):
        _fail(name, value, expected)
    return value


def _pressure_angle(value):
    expected = (
        "an angle in radians in (0, pi/4), i.e. 0 to 45 deg "
        "(a value above 1 is probably in degrees: pass math.radians(...))"
    )
    value = _real("pressure_angle", value, expected)
    if not 0 < value < _MAX_PRESSURE_ANGLE:
        _fail("pressure_angle", value, expected)
    return value


def _check_fit_range(x1, x2):
    """Warn, at the public caller's caller, if (x1, x2) lie outside the q' fit."""
    if x1 < x2 or not -0.5 <= x1 + x2 <= 2.0:
        warnings.warn(
            f"profile shifts x1 = {x1!r}, x2 = {x2!r} lie outside the range of the ISO 6336-1 "
            "q' regression (x1 >= x2, -0.5 <= x1 + x2 <= 2); the result is an extrapolation",
            ValidityRangeWarning,
            stacklevel=3,
        )


def _theoretical(z1, z2, x1, x2):
    """c'_th [N/m^2] from validated z_n1, z_n2 (may be inf), x1, x2."""
    c1, c2, c3, c4, c5, c6, c7, c8, c9 = Q_PRIME_CONSTANTS
    q_prime = (
        c1
        + c2 / z1
        + c3 / z2
        + c4 * x1
        + c5 * x1 / z1
        + c6 * x2
        + c7 * x2 / z2
        + c8 * x1**2
        + c9 * x2**2
    )
    if q_prime <= 0:  # only for profile shifts far outside any real gear
        _fail("profile_shift_1", x1, "profile shifts for which q' > 0")
    return ISO_STIFFNESS_UNIT / q_prime


def theoretical_single_stiffness(
    virtual_teeth_1: float,
    virtual_teeth_2: float,
    profile_shift_1: float = 0.0,
    profile_shift_2: float = 0.0,
) -> float:
    """Theoretical single stiffness c'_th = 1/q' of a tooth pair [N/m^2].

    Parameters
    ----------
    virtual_teeth_1 : float
        Virtual number of teeth z_n1 [1] of gear 1 (the pinion); z for a
        spur gear, z / (cos^2(beta_b) cos(beta)) for a helical one. >= 5.
    virtual_teeth_2 : float
        Virtual number of teeth z_n2 [1] of gear 2 (the wheel), >= 5, or
        ``math.inf`` for an internal gear (see `single_stiffness`).
    profile_shift_1, profile_shift_2 : float
        Profile shift coefficients x1, x2 [1].

    Returns
    -------
    float
        c'_th [N/m^2] (N/m per m of face width).

    Raises
    ------
    ValueError
        Naming the parameter if an input is out of its domain.

    Warns
    -----
    ValidityRangeWarning
        If x1 < x2 or x1 + x2 lies outside [-0.5, 2], the range of the fit.

    Notes
    -----
    ISO 6336-1:2019, 9.3.2 (method B, theoretical single stiffness):

        q' = C1 + C2/z_n1 + C3/z_n2 + C4 x1 + C5 x1/z_n1 + C6 x2 + C7 x2/z_n2
             + C8 x1^2 + C9 x2^2          [mm um / N]

        c'_th = 1 / q'                    [N/(mm um)]

    with C1..C9 = `Q_PRIME_CONSTANTS`. q' is the minimum flexibility of a
    tooth pair of solid spur gears with the ISO basic rack. The result is
    converted to SI by `ISO_STIFFNESS_UNIT`.
    """
    z1 = _virtual_teeth("virtual_teeth_1", virtual_teeth_1, allow_infinite=False)
    z2 = _virtual_teeth("virtual_teeth_2", virtual_teeth_2, allow_infinite=True)
    x1 = _real("profile_shift_1", profile_shift_1)
    x2 = _real("profile_shift_2", profile_shift_2)
    _check_fit_range(x1, x2)
    return _theoretical(z1, z2, x1, x2)


def basic_rack_factor(
    dedendum_coefficient: float = 1.25, pressure_angle: float = math.radians(20)
) -> float:
    """Basic rack factor C_B [1] of ISO 6336-1 method B.

    Parameters
    ----------
    dedendum_coefficient : float
        Dedendum of the basic rack in modules, h_fP / m [1], in (0, 2]
        (1.25 for ISO 53 profiles A and B, 1.4 for profile D).
    pressure_angle : float
        Normal pressure angle of the basic rack alpha_Pn [rad], in (0, pi/4).

    Returns
    -------
    float
        C_B [1].

    Notes
    -----
    ISO 6336-1:2019, 9.3.5 (basic rack factor), with alpha_Pn in degrees:

        C_B = [1 + 0.5 (1.2 - h_fP/m)] [1 - 0.02 (20 deg - alpha_Pn)]

    For pinion and wheel cut with different racks ISO takes the mean of the
    two; here both gears share one rack.
    """
    expected = f"a number in (0, {_MAX_DEDENDUM}] [modules] (h_fP / m, e.g. 1.25)"
    h = _real("dedendum_coefficient", dedendum_coefficient, expected)
    if not 0 < h <= _MAX_DEDENDUM:
        _fail("dedendum_coefficient", h, expected)
    alpha_deg = math.degrees(_pressure_angle(pressure_angle))
    return (1 + 0.5 * (1.2 - h)) * (1 - 0.02 * (20 - alpha_deg))


def single_stiffness(
    teeth_1: int,
    teeth_2: int,
    profile_shift_1: float = 0.0,
    profile_shift_2: float = 0.0,
    pressure_angle: float = math.radians(20),
    dedendum_coefficient: float = 1.25,
    load_per_face_width: float | None = None,
    internal: bool = False,
) -> float:
    """Single stiffness c' of one spur tooth pair per unit face width [N/m^2].

    Parameters
    ----------
    teeth_1 : int
        Number of teeth z1 [1] of gear 1 (pinion, or the planet of a
        planet-ring pair), >= 5.
    teeth_2 : int
        Number of teeth z2 [1] of gear 2, >= 5; the internal gear when
        ``internal`` is true (then z2 > z1).
    profile_shift_1, profile_shift_2 : float
        Profile shift coefficients x1, x2 [1].
    pressure_angle : float
        Normal pressure angle of the basic rack [rad], in (0, pi/4).
    dedendum_coefficient : float
        Basic rack dedendum h_fP / m [1], in (0, 2].
    load_per_face_width : float or None
        F_t K_A / b [N/m]. Below 1e5 N/m (100 N/mm) c' is reduced; None means
        "at or above 100 N/mm" (no correction).
    internal : bool
        True for an internal pair (gear 2 internal).

    Returns
    -------
    float
        c' [N/m^2] (N/m per m of face width). Multiply by ISO's 1e-9 to
        read it in N/(mm um).

    Raises
    ------
    ValueError
        Naming the parameter if an input is out of its domain.

    Warns
    -----
    ValidityRangeWarning
        Profile shifts outside the range of the q' fit.

    Notes
    -----
    ISO 6336-1:2019, 9.3.1 (method B, single stiffness), spur gears
    (beta = 0, so cos(beta) = 1 and z_n = z):

        c' = c'_th C_M C_R C_B cos(beta)                    F_t K_A/b >= 100 N/mm
        c' = c'_th C_M C_R C_B cos(beta) [(F_t K_A/b) / 100 N/mm]^0.25   below

    c'_th from `theoretical_single_stiffness` (9.3.2), C_M = 0.8 (9.3.3),
    C_R = 1 for solid blanks (9.3.4), C_B from `basic_rack_factor` (9.3.5).
    The sources of each factor are in the module docstring; the load
    correction is the form of ISO 6336-1 as recalled, not checked against
    a public implementation.

    Internal gears: q' is evaluated with z_n2 = infinity, i.e. the terms
    C3/z_n2 and C7 x2/z_n2 vanish and the internal gear's flexibility is that
    of a rack. This is ISO 6336-1's instruction for internal gears as
    recalled (9.3.2); no public text or implementation stating it could be
    found to confirm it. x2 keeps its ISO 21771 sign for the internal gear.
    """
    z1, z2 = _pair_teeth(teeth_1, teeth_2, internal)
    load_factor = _load_factor(load_per_face_width)
    c_b = basic_rack_factor(dedendum_coefficient, pressure_angle)
    x1 = _real("profile_shift_1", profile_shift_1)
    x2 = _real("profile_shift_2", profile_shift_2)
    _check_fit_range(x1, x2)
    c_th = _theoretical(float(z1), math.inf if internal else float(z2), x1, x2)
    return c_th * CORRECTION_FACTOR * GEAR_BLANK_FACTOR * c_b * load_factor


def _pair_teeth(teeth_1, teeth_2, internal):
    """(z1, z2) [1] of a checked pair: an internal gear 2 has more teeth than gear 1."""
    z1 = _teeth("teeth_1", teeth_1)
    z2 = _teeth("teeth_2", teeth_2)
    if not isinstance(internal, bool):
        _fail("internal", internal, "True or False")
    if internal and z2 <= z1:
        _fail("teeth_2", z2, f"more teeth than teeth_1 = {z1} for an internal gear")
    return z1, z2


def _load_factor(load_per_face_width):
    """[(F_t K_A / b) / 100 N/mm]^0.25 below 100 N/mm, else 1 (ISO 6336-1, 9.3.1)."""
    if load_per_face_width is None:
        return 1.0
    load = _positive("load_per_face_width", load_per_face_width, "N/m")
    return min(load / LOAD_CORRECTION_LIMIT, 1.0) ** 0.25


def mesh_stiffness(single: float, contact_ratio: float) -> float:
    """Mean mesh stiffness c_gamma_alpha per unit face width [N/m^2].

    Parameters
    ----------
    single : float
        Single stiffness c' [N/m^2] (from `single_stiffness`), > 0.
    contact_ratio : float
        Transverse contact ratio eps_alpha [1], in (1, 3).

    Returns
    -------
    float
        c_gamma_alpha [N/m^2].

    Notes
    -----
    ISO 6336-1:2019, 9.3 (method B, mesh stiffness), for spur gears:

        c_gamma_alpha = c' (0.75 eps_alpha + 0.25)

    For spur gears with eps_alpha < 1.2 ISO 6336-1 allows a value up to 10 %
    lower (as recalled; python-gearbox multiplies by 0.9 there); that
    reduction is not applied here.
    """
    c = _positive("single", single, "N/m^2")
    expected = f"a number in (1, {_MAX_MESH_CONTACT_RATIO}) [1]"
    eps = _real("contact_ratio", contact_ratio, expected)
    if not 1 < eps < _MAX_MESH_CONTACT_RATIO:
        _fail("contact_ratio", eps, expected)
    return c * (0.75 * eps + 0.25)


def rectangular_stiffness(
    single: float, contact_ratio: float, face_width: float
) -> tuple[float, float]:
    """(k_min, k_max) [N/m] of a rectangular mesh-stiffness wave.

    Parameters
    ----------
    single : float
        Single stiffness c' [N/m^2], > 0.
    contact_ratio : float
        Contact ratio eps [1], in (1, 2] (one or two tooth pairs in contact).
    face_width : float
        Face width b [m], > 0.

    Returns
    -------
    tuple of float
        k_min = c' b, the single-contact stiffness [N/m], and k_max = 1.75 c' b,
        the double-contact stiffness [N/m].

    Raises
    ------
    ValueError
        Naming the parameter if contact_ratio is not in (1, 2]
        or face_width <= 0 (or single is not a positive number).

    Notes
    -----
    Over one mesh cycle two pairs are in contact for a fraction eps - 1 and
    one pair for 2 - eps, so the mean of the wave is

        k_mean = k_min + (k_max - k_min) (eps - 1).

    Requiring k_min = c' b and k_mean = c_gamma_alpha b = c' b (0.75 eps + 0.25)
    (ISO 6336-1, 9.3, `mesh_stiffness`) gives

        (k_max - k_min) (eps - 1) = c' b (0.75 eps + 0.25 - 1) = 0.75 c' b (eps - 1)

    hence k_max - k_min = 0.75 c' b and k_max = 1.75 c' b, for every eps in
    (1, 2]: the second pair adds three quarters of a single pair's stiffness.
    """
    c = _positive("single", single, "N/m^2")
    expected = "a number in (1, 2] [1] (one or two pairs in contact)"
    eps = _real("contact_ratio", contact_ratio, expected)
    if not 1 < eps <= 2:
        _fail("contact_ratio", eps, expected)
    b = _positive("face_width", face_width, "m")
    k_min = c * b
    k_max = 1.75 * c * b
    return k_min, k_max
