"""The two example systems of Bahk & Parker (2013), Table 1 and Table 2.

Every value carries its source. Where the paper is silent the assumption is
stated: the ring is fixed and the carrier's rotational deviation is zero
(Section 3: "The ring gear is fixed ... its rotational deviation from nominal
kinematics is constrained to be zero"), so ring mass, inertia and bearing and
carrier inertia do not enter and get placeholder values; central members have
no torsional springs (the sun is free in rotation and takes the input torque).
"""

from __future__ import annotations

import math

from .geometry import (
    base_radius,
    double_contact_centre,
    external_contact_ratio,
    internal_contact_ratio,
    roll_angle,
)
from .parameters import GearSystem

__all__ = ["PRESETS", "preset"]

DEG = math.pi / 180
PRESSURE_ANGLE = 25 * DEG  # Table 1, both systems, both meshes

# Table 2, harmonics l = 1..5 of k(t) - k_mean [N/m], time from the origin of Fig. 2.
# The second block of Table 2 (printed again as c_sn) is the ring-planet mesh (SPEC 1).
_TABLE2 = {
    "bahk2013-1": {
        "sun": [-68.91 - 12.06j, -28.74 - 9.660j, -4.494 - 1.988j, 7.627 + 5.854j, 7.092 + 7.330j],
        "sun_tpm": [
            -84.40 - 13.74j,
            -10.31 - 2.927j,
            22.81 + 11.86j,
            14.47 + 10.03j,
            -5.803 - 6.242j,
        ],
        "ring": [-76.03 - 22.21j, 3.789 + 8.179j, 2.856 + 9.019j, -0.796 + 2.751j, 1.546 - 0.572j],
        "ring_tpm": [
            -30.14 - 3.379j,
            12.31 + 43.86j,
            19.87 - 36.34j,
            -27.70 + 7.617j,
            14.73 + 8.313j,
        ],
    },
    "bahk2013-2": {
        "sun": [-81.76 - 1.876j, -26.07 - 1.612j, 6.001 + 0.123j, 14.04 + 1.426j, 6.885 + 1.137j],
        "sun_tpm": [
            -92.65 + 2.998j,
            4.178 + 0.365j,
            31.66 - 3.006j,
            1.500 - 0.665j,
            -19.18 + 2.883j,
        ],
        "ring": [
            -70.38 - 7.587j,
            -37.21 - 1.363j,
            -14.71 + 0.500j,
            -2.650 + 0.883j,
            -1.187 + 0.210j,
        ],
        "ring_tpm": [
            -108.8 - 13.89j,
            -9.660 + 0.74j,
            35.19 + 12.54j,
            16.26 + 5.680j,
            -14.55 - 9.790j,
        ],
    },
}


def _harmonics(name, key):
    return tuple(c * 1e6 for c in _TABLE2[name][key])


def _geometry(teeth_s, teeth_p, teeth_r, module, tip_dia_s, tip_dia_p, tip_dia_r):
    """Base radii, tip roll angles and contact ratios from Table 1 tooth data."""
    rb_s, rb_p, rb_r = (
        base_radius(z, module, PRESSURE_ANGLE) for z in (teeth_s, teeth_p, teeth_r)
    )
    ra_s, ra_p, ra_r = tip_dia_s / 2, tip_dia_p / 2, tip_dia_r / 2
    return {
        "sun_base_radius": rb_s,
        "sun_tip_roll_angle": roll_angle(ra_s, rb_s),
        "ring_tip_roll_angle": roll_angle(ra_r, rb_r),
        "sun_contact_ratio": external_contact_ratio(
            rb_s, ra_s, rb_p, ra_p, teeth_s, PRESSURE_ANGLE
        ),
        "ring_contact_ratio": internal_contact_ratio(
            rb_p, ra_p, rb_r, ra_r, teeth_r, PRESSURE_ANGLE
        ),
    }


def _system1() -> GearSystem:
    # Module: the sun tip roll angle 37.9 deg (SPEC 1) with the 82.8 mm tip diameter and
    # 25 deg pressure angle gives a 76.2 mm (3 in) pitch diameter: diametral pitch 9,
    # module 25.4/9 mm. The ring contact ratio (1.51) follows from that involute
    # geometry; the sun-planet one is the paper's 1.58 (Fig. 2), not the 1.75 that the
    # nominal tip diameters would give (the paper's FE contact is shorter).
    geo = _geometry(27, 34, 96, 25.4e-3 / 9, 82.8e-3, 103e-3, 267e-3)
    table = _TABLE2["bahk2013-1"]
    sun_contact_start = 0.185  # Fig. 2: a new pair enters (double contact starts) at 0.185
    sun_contact_ratio = 1.58  # SPEC 1 / Fig. 2: double contact 0.185 to 0.765
    sun_centre = sun_contact_start + (sun_contact_ratio - 1) / 2
    return GearSystem(
        n_planets=3,
        planet_angles=tuple(2 * math.pi * n / 3 for n in range(3)),  # Table 1
        sun_mass=2.27,
        planet_mass=1.39,
        carrier_mass=43.7,  # Table 1 [kg]
        ring_mass=10.0,  # not in Table 1; ring fixed, does not enter
        sun_inertia=1.76,
        planet_inertia=2.90,  # Table 1, I / r^2 [kg]
        ring_inertia=10.0,
        carrier_inertia=50.0,  # not in Table 1; fixed dofs, do not enter
        sun_bearing_stiffness=2e9,
        planet_bearing_stiffness=2e9,  # Table 1 [N/m]
        carrier_bearing_stiffness=2e9,  # Table 1 [N/m]
        ring_bearing_stiffness=2e9,  # not in Table 1; ring fixed, does not enter
        sun_torsional_stiffness=0.0,
        ring_torsional_stiffness=0.0,
        carrier_torsional_stiffness=0.0,  # no torsional springs: sun free in rotation
        ring_fixed=True,
        carrier_rotation_fixed=True,  # Section 3
        sun_pressure_angle=PRESSURE_ANGLE,
        ring_pressure_angle=PRESSURE_ANGLE,
        sun_planet_stiffness=698e6,
        ring_planet_stiffness=691e6,  # Table 1 [N/m]
        # Section 5.4 rectangular study: sun 800e6 / 600e6 (or 700e6), ring 800e6 / 600e6
        sun_stiffness_max=800e6,
        sun_stiffness_min=600e6,
        ring_stiffness_max=800e6,
        ring_stiffness_min=600e6,
        sun_contact_ratio=sun_contact_ratio,
        ring_contact_ratio=geo["ring_contact_ratio"],
        # Ring double-contact centre from the Table 2 ring first harmonic, relative to sun's.
        gamma_sr=2 * math.pi * (double_contact_centre(table["ring"][0]) - sun_centre),
        sun_tpm_amount=0.0,
        ring_tpm_amount=0.0,
        sun_tpm_start=math.nan,
        ring_tpm_start=math.nan,  # HPSTC (Section 3)
        torque=1130.0,  # Table 1 [N m]
        damping_ratio=0.03,  # not stated by the paper; SPEC 1 default
        sun_teeth=27,
        planet_teeth=34,
        ring_teeth=96,  # Table 1
        sun_base_radius=geo["sun_base_radius"],
        sun_tip_roll_angle=37.9 * DEG,  # SPEC 1 (the geometry above gives 37.9 deg too)
        ring_tip_roll_angle=geo["ring_tip_roll_angle"],
        sun_contact_start=sun_contact_start,
        sun_harmonics=_harmonics("bahk2013-1", "sun"),
        sun_harmonics_tpm=_harmonics("bahk2013-1", "sun_tpm"),
        ring_harmonics=_harmonics("bahk2013-1", "ring"),
        ring_harmonics_tpm=_harmonics("bahk2013-1", "ring_tpm"),
    )


def _system2() -> GearSystem:
    # Module 5.35 mm: the mean of what the three tip diameters give for standard
    # addenda (225/42, 187/35, 557/104 mm); z_r = z_s + 2 z_p holds. Contact ratios and
    # roll angles from that involute geometry. Timing: the sun double-contact zone is
    # centred where the Table 2 first harmonic puts it (the method Fig. 2 confirms for
    # system 1), and likewise the ring's.
    geo = _geometry(40, 33, 106, 5.35e-3, 225e-3, 187e-3, 557e-3)
    table = _TABLE2["bahk2013-2"]
    sun_centre = double_contact_centre(table["sun"][0])
    ring_centre = double_contact_centre(table["ring"][0])
    return GearSystem(
        n_planets=6,
        # Table 1: psi_n = [0, 24, 49, 73, 97, 122] pi / 73
        planet_angles=tuple(k * math.pi / 73 for k in (0, 24, 49, 73, 97, 122)),
        sun_mass=8.30,
        planet_mass=3.65,
        carrier_mass=90.5,  # Table 1 [kg]
        ring_mass=30.0,  # not in Table 1; ring fixed, does not enter
        sun_inertia=0.478,
        planet_inertia=0.330,  # Table 1, I / r^2 [kg]
        ring_inertia=30.0,
        carrier_inertia=100.0,  # not in Table 1; fixed dofs
        sun_bearing_stiffness=23.3e6,
        planet_bearing_stiffness=2.49e9,  # Table 1 [N/m]
        carrier_bearing_stiffness=11.1e9,  # Table 1 [N/m]
        ring_bearing_stiffness=2e9,  # not in Table 1; ring fixed, does not enter
        sun_torsional_stiffness=0.0,
        ring_torsional_stiffness=0.0,
        carrier_torsional_stiffness=0.0,
        ring_fixed=True,
        carrier_rotation_fixed=True,  # Section 3
        sun_pressure_angle=PRESSURE_ANGLE,
        ring_pressure_angle=PRESSURE_ANGLE,
        sun_planet_stiffness=683e6,
        ring_planet_stiffness=842e6,  # Table 1 [N/m]
        # No rectangular study for system 2 in the paper: +/- 15 % of the Table 1 means.
        sun_stiffness_max=683e6 * 1.15,
        sun_stiffness_min=683e6 * 0.85,
        ring_stiffness_max=842e6 * 1.15,
        ring_stiffness_min=842e6 * 0.85,
        sun_contact_ratio=geo["sun_contact_ratio"],
        ring_contact_ratio=geo["ring_contact_ratio"],
        gamma_sr=2 * math.pi * (ring_centre - sun_centre),
        sun_tpm_amount=0.0,
        ring_tpm_amount=0.0,
        sun_tpm_start=math.nan,
        ring_tpm_start=math.nan,  # HPSTC (Section 3)
        torque=11300.0,  # Table 1 [N m]
        damping_ratio=0.03,  # not stated by the paper; SPEC 1 default
        sun_teeth=40,
        planet_teeth=33,
        ring_teeth=106,  # Table 1
        sun_base_radius=geo["sun_base_radius"],
        sun_tip_roll_angle=geo["sun_tip_roll_angle"],
        ring_tip_roll_angle=geo["ring_tip_roll_angle"],
        sun_contact_start=(sun_centre - (geo["sun_contact_ratio"] - 1) / 2) % 1.0,
        sun_harmonics=_harmonics("bahk2013-2", "sun"),
        sun_harmonics_tpm=_harmonics("bahk2013-2", "sun_tpm"),
        ring_harmonics=_harmonics("bahk2013-2", "ring"),
        ring_harmonics_tpm=_harmonics("bahk2013-2", "ring_tpm"),
    )


PRESETS = {"bahk2013-1": _system1, "bahk2013-2": _system2}


def preset(name: str) -> GearSystem:
    """The named example system ("bahk2013-1" or "bahk2013-2") as a GearSystem."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise KeyError(
            f"system {name!r} is not a preset: expected one of {sorted(PRESETS)}"
        ) from None
