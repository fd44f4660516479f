"""A tooth pair's stiffness along the mesh cycle from the tooth geometry.

For one mesh (sun-planet external, driver the sun; ring-planet internal, driver
the planet, which drives the ring in the carrier's frame) each tooth pair's
stiffness k_b(age), age in mesh cycles since the pair enters nominal (no-load)
contact, from the generated teeth (`tooth_profile`), the potential energy
method (`tooth_deflection`) and the contact path (`tooth_contact`):

    1/k_b = 1/k_h + sum over both teeth (1/k_bending + 1/k_shear + 1/k_axial + 1/k_f)

(Tian 2004; Wu, Zuo & Parey 2008). The ring's body has no
fillet-foundation term: the Sainsot et al. (2004) fit is for external gear
bodies and no published internal-rim foundation model is used here, so the
ring-planet pair is stiffer than it would be by the ring's foundation.

As in Bahk & Parker (2013), Section 2.1, a pair's stiffness does not depend on
the relief. Without relief the loaded contact extends past the nominal path
(their Fig. 2: to 0.87 of the cycle instead of 0.765 on system 1 at 1130 N m):
the mesh's static deflection delta(t) under the mesh load W solves
W = sum_b k_b max(delta - g_b, 0) with g_b the pair's no-load separation
(`tooth_contact`; 0 on the path), the pair force of their Eqs. (3)-(4) with the
separation in the place of the relief h_b, and a pair beyond the path carries
k_b (delta - g_b), i.e. the effective stiffness k_b (1 - g_b / delta). With
relief the contact stops at the nominal path.

The ring's foundation left out and the plane-stress sections (E, not
E / (1 - nu^2)) follow the sources; on system 1 the result lies above the
paper's FE means (README, Where the model departs from the paper).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from survey.errors import ToothGeometryError

from .tooth_contact import ContactPath, contact_path
from .tooth_deflection import fillet_foundation_compliance, hertz_stiffness, tooth_compliance
from .tooth_profile import (
    RING_CUTTER_TEETH,
    rack_generated_tooth,
    shaper_generated_ring_tooth,
)

__all__ = [
    "MESH_GEARS",
    "PairStiffness",
    "mesh_contact_path",
    "mesh_pair_stiffness",
    "pair_stiffness_on_path",
]

#: (driver, driven) of the external (False) and internal (True) mesh.
MESH_GEARS = {False: ("sun", "planet"), True: ("planet", "ring")}

# Ages sampled on the nominal path (and as many per cycle beyond it).
_SAMPLES_PER_CYCLE = 400
# Beyond the path's ends the separation is sought up to this many cycles.
_LONGEST_EXTENSION = 0.5


@dataclass(frozen=True, eq=False)  # holds arrays: compared and hashed by identity
class PairStiffness:
    """One tooth pair's stiffness k_b(age) [N/m] on a grid of ages [mesh cycles].

    Age 0 is the pair's nominal entry; it leaves nominal contact at age =
    contact_ratio. Zero outside the contact (ages below 0 / above
    contact_ratio hold the loaded extension, if any).
    """

    ages: np.ndarray
    stiffness: np.ndarray
    contact_ratio: float
    start: float
    end: float

    def __call__(self, age) -> np.ndarray:
        """k_b [N/m] at arbitrary ages (linear interpolation, 0 outside [start, end])."""
        age = np.asarray(age, dtype=float)
        inside = (age >= self.start) & (age <= self.end)
        return np.where(inside, np.interp(age, self.ages, self.stiffness), 0.0)


def pair_stiffness_on_path(path: ContactPath, ages, materials, face_width, inner_radii):
    """k_b [N/m] of the pair at `ages` (the load points of `ContactPath.contact_radii`).

    materials : ((E_1, nu_1), (E_2, nu_2)) [Pa, 1] of driver and driven;
    inner_radii : (r_int,1, r_int,2) [m] of the external bodies (the ring's unused).
    """
    r1, r2 = path.contact_radii(ages)
    (e1, n1), (e2, n2) = materials
    compliance = 1 / hertz_stiffness((e1, e2), (n1, n2), face_width)
    for tooth, radius, (e, nu), inner in (
        (path.driver, r1, materials[0], inner_radii[0]),
        (path.driven, r2, materials[1], inner_radii[1]),
    ):
        compliance = compliance + tooth_compliance(tooth, radius, e, nu, face_width)
        if not tooth.internal:
            compliance = compliance + fillet_foundation_compliance(
                tooth, radius, inner, e, face_width
            )
    return 1 / compliance


def _static_deflection(stiffness, separation, load):
    """delta [m] solving W = sum_b k_b max(delta - g_b, 0) for each row (pairs on axis 1).

    Newton's method on the convex, piecewise-linear left side from above (the
    pairs on the path alone give a delta no smaller than the solution): each
    step solves the linear equation of the pairs the current delta reaches, so
    it never undershoots and is exact after at most as many steps as pairs.
    """
    active = separation == 0
    delta = load / np.sum(np.where(active, stiffness, 0.0), axis=1)
    for _ in range(stiffness.shape[1]):
        active = separation < delta[:, None]
        k = np.where(active, stiffness, 0.0)
        delta = (load + np.sum(k * np.where(active, separation, 0.0), axis=1)) / np.sum(k, axis=1)
    return delta


def _loaded_curve(path, k_of, load):
    """Ages, effective stiffness and the contact's ends under `load` [N]."""
    cr = path.contact_ratio
    step = 1 / _SAMPLES_PER_CYCLE
    ages = np.arange(-_LONGEST_EXTENSION, cr + _LONGEST_EXTENSION + step / 2, step)
    ages = np.union1d(ages, [0.0, cr])
    separation = path.separation(ages)
    stiffness = k_of(ages)
    # All pairs in mesh at the same time as each age: ages + j for integer j.
    shifts = np.arange(-math.ceil(cr + _LONGEST_EXTENSION), math.ceil(cr + _LONGEST_EXTENSION) + 1)
    others = ages[:, None] + shifts[None, :]
    g_others = np.interp(others, ages, separation, left=np.inf, right=np.inf)
    k_others = np.interp(others, ages, stiffness, left=0.0, right=0.0)
    delta = _static_deflection(k_others, g_others, load)
    share = np.clip(1 - separation / delta, 0.0, 1.0)
    effective = stiffness * share
    touching = np.flatnonzero(share > 0)
    if touching[0] == 0 or touching[-1] == ages.size - 1:
        raise ToothGeometryError(
            "load",
            load,
            f"a mesh load [N] under which the contact ends within {_LONGEST_EXTENSION} mesh "
            "cycles of the nominal path (the loaded contact is followed that far)",
        )
    return ages, effective, float(ages[touching[0]]), float(ages[touching[-1]])


def _check_positive(name, value, unit):
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not value > 0:
        raise ToothGeometryError(name, value, f"a finite number > 0 [{unit}]")
    if not math.isfinite(value):
        raise ToothGeometryError(name, value, f"a finite number > 0 [{unit}]")


def _check_materials(names, youngs_moduli, poisson_ratios):
    for gear, e, nu in zip(names, youngs_moduli, poisson_ratios, strict=True):
        _check_positive(f"{gear}_youngs_modulus", e, "Pa")
        if isinstance(nu, bool) or not isinstance(nu, numbers.Real) or not 0 <= nu < 0.5:
            raise ToothGeometryError(f"{gear}_poisson_ratio", nu, "a number in [0, 0.5)")


def _check_bores(names, path, inner_radii):
    """Refuse an external gear body whose bore radius [m] is not inside its root circle:
    the Sainsot foundation is clamped at the bore."""
    for gear, tooth, inner in zip(names, (path.driver, path.driven), inner_radii, strict=True):
        if not tooth.internal and not (
            isinstance(inner, numbers.Real) and 0 < inner < tooth.root_radius
        ):
            raise ToothGeometryError(
                f"{gear}_bore_diameter",
                None if inner is None else 2 * inner,
                f"a bore diameter in (0, the root diameter {2 * tooth.root_radius:.6g} m) [m]: "
                "the gear body's foundation is clamped there (a solid gear: its shaft's)",
            )


def mesh_contact_path(
    teeth: tuple[int, int],
    module: float,
    pressure_angle: float,
    profile_shifts: tuple[float, float],
    tip_radii: tuple[float, float],
    centre_distance: float,
    internal: bool = False,
    dedendum_coefficient: float = 1.25,
    rack_fillet_radius_coefficient: float = 0.38,
    ring_cutter_teeth: int = RING_CUTTER_TEETH,
) -> ContactPath:
    """The generated teeth of one mesh and its nominal contact path.

    Arguments as `mesh_pair_stiffness`. Raises ToothGeometryError naming the
    parameter where a tool cannot exist, a tooth is undercut or a mating tip
    reaches into a fillet.
    """
    z1, z2 = teeth
    tools = (dedendum_coefficient, rack_fillet_radius_coefficient)
    names = MESH_GEARS[internal]
    driver = rack_generated_tooth(
        z1, module, pressure_angle, profile_shifts[0], tip_radii[0], *tools, gear=names[0]
    )
    if internal:
        driven = shaper_generated_ring_tooth(
            z2, module, pressure_angle, profile_shifts[1], tip_radii[1], *tools, ring_cutter_teeth
        )
    else:
        driven = rack_generated_tooth(
            z2, module, pressure_angle, profile_shifts[1], tip_radii[1], *tools, gear=names[1]
        )
    return contact_path(driver, driven, z1, centre_distance, names)


def mesh_pair_stiffness(
    teeth: tuple[int, int],
    module: float,
    pressure_angle: float,
    profile_shifts: tuple[float, float],
    tip_radii: tuple[float, float],
    centre_distance: float,
    face_width: float,
    youngs_moduli: tuple[float, float],
    poisson_ratios: tuple[float, float],
    load: float,
    inner_radii: tuple[float, float | None],
    internal: bool = False,
    dedendum_coefficient: float = 1.25,
    rack_fillet_radius_coefficient: float = 0.38,
    ring_cutter_teeth: int = RING_CUTTER_TEETH,
) -> tuple[PairStiffness, PairStiffness]:
    """(without TPM, with TPM) pair stiffness of one mesh; plain numbers in SI.

    Parameters
    ----------
    teeth : (z_1, z_2) of driver and driven: (sun, planet) or, internal,
        (planet, ring)
    module : m [m]
    pressure_angle : the basic rack's alpha_0 [rad]
    profile_shifts : (x_1, x_2) [1] (the ring's as in `survey.gears.drawing`)
    tip_radii : (r_a1, r_a2) [m] (the ring's inner tip radius)
    centre_distance : a [m]
    face_width : b [m]
    youngs_moduli, poisson_ratios : per gear (E_1, E_2) [Pa], (nu_1, nu_2) [1]
    load : the mesh's normal load W [N] (T / (N r_b,sun) on both meshes)
    inner_radii : bore radii (r_int,1, r_int,2) [m] of the external gear
        bodies, where the Sainsot foundation is clamped (a gear cut on its
        shaft: the shaft's radius); the ring's is not used (None)
    internal : True for the ring-planet mesh
    dedendum_coefficient : h_fP / m [1] of the tools
    rack_fillet_radius_coefficient : rho_fP / m [1] of the tools' tip rounds
    ring_cutter_teeth : teeth of the ring's shaper cutter (internal mesh)

    Returns
    -------
    (PairStiffness without relief, with its loaded extension; PairStiffness
    with relief, truncated at ages 0 and contact_ratio).

    Raises
    ------
    ToothGeometryError (a ValueError) naming the parameter, its value and what
    was expected.
    """
    names = MESH_GEARS[internal]
    _check_positive("face_width", face_width, "m")
    _check_positive("load", load, "N, the mesh's normal load")
    _check_materials(names, youngs_moduli, poisson_ratios)
    path = mesh_contact_path(
        teeth,
        module,
        pressure_angle,
        profile_shifts,
        tip_radii,
        centre_distance,
        internal,
        dedendum_coefficient,
        rack_fillet_radius_coefficient,
        ring_cutter_teeth,
    )
    _check_bores(names, path, inner_radii)
    materials = tuple(zip(youngs_moduli, poisson_ratios, strict=True))

    def k_of(ages):
        return pair_stiffness_on_path(path, ages, materials, face_width, inner_radii)

    ages, effective, start, end = _loaded_curve(path, k_of, load)
    cr = path.contact_ratio
    loaded = PairStiffness(ages, effective, cr, start, end)
    on_path = np.linspace(0.0, cr, int(cr * _SAMPLES_PER_CYCLE) + 1)
    relieved = PairStiffness(on_path, k_of(on_path), cr, 0.0, cr)
    return loaded, relieved
