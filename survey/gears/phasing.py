"""Mesh timing of planet 1 from drawing data alone (rigid involute teeth, no FE data).

After Parker & Lin (2004), "Mesh phasing relationships in planetary and epicyclic
gears", J. Mech. Des. 126:365-370, derived here from first principles in the
conventions of `stiffness.mesh_timing`:

- time t in mesh cycles: one cycle is a turn of 2 pi / z_p of the planet relative to
  the carrier, i.e. one base pitch p_b = 2 pi r_bp / z_p of travel along the line of
  action of either of its meshes;
- a tooth pair is in contact for contact_ratio cycles after it enters, and the
  double-contact zone of a mesh is centred (contact_ratio - 1) / 2 after an entry;
- gamma_sr [rad, 2 pi = one mesh cycle, in [0, 2 pi)] is the shift of the
  ring-planet double-contact centre behind the sun-planet one;
- the sun drives (input torque on the sun), the ring is fixed: in the carrier frame
  the sun drives the planet and the planet drives the ring.

Derivation
----------
Planet in the carrier frame, centre O. The sun-planet pitch point P_s lies on the
line of centres towards the sun at the planet's operating pitch radius
r_ws = r_bp / cos(alpha_ws); the ring-planet pitch point P_r lies on the same line
on the far side, at r_wr = r_bp / cos(alpha_wr): half a planet turn from P_s.
Measure angles about O in the planet's sense of rotation, P_s at 0 and P_r at pi.
A tooth centre then moves as theta_c = theta_0 + 2 pi (t + k) / z_p, and its flanks
at radius r lie at theta_c +/- psi(r), psi = s(r) / (2 r) (s the arc tooth
thickness). The sun, driving, pushes each planet tooth from behind, on its
trailing flank (theta_c - psi); the planet pushes the ring with the leading flank
(theta_c + psi), the opposite flank. So

    trailing flank at P_s:  t_s = z_p (psi_s - theta_0) / (2 pi)        (mod 1)
    leading flank at P_r:   t_r = z_p (pi - psi_r - theta_0) / (2 pi)   (mod 1)
    Delta = t_r - t_s = z_p / 2 - (s_ws / p_ws + s_wr / p_wr) / 2       (mod 1)

with p_w = 2 pi r_w / z_p the planet's circular pitch on that pitch circle
(`pitch_point_delay`). Standard teeth (s / p = 1/2 on both circles) give
Delta = (z_p - 1) / 2: half a cycle for an even planet, zero for an odd one, and
Delta does not change when a pair of teeth is added at equal s / p.

Along the line of action the sun's contact runs sun root -> sun tip, so a pair
enters where the planet tip circle cuts the line of action, A_s (approach) before
P_s, and leaves R_s (recess) after it at the sun tip circle. The ring's contact
runs planet root -> planet tip: a pair enters at the ring tip circle, A_r before
P_r, and leaves at the planet tip, R_r after it (`contact_path`). A pair is at
its pitch point A cycles after its entry, so its mesh's double-contact centre lies
(cr - 1) / 2 - A = (R - A) / 2 - 1/2 cycles after that pitch passing, and

    gamma_sr / (2 pi) = Delta + [(R_r - A_r) - (R_s - A_s)] / 2         (mod 1).

With the torque reversed (sun_drives=False: ring and carrier drive the sun) the
loaded flanks swap and each contact runs the other way: the mirror image of the
forward case run backwards in time, so gamma_sr becomes -gamma_sr.

Time origin of `sun_contact_start_from_geometry`: t = 0 when a tooth pair of
planet 1's sun-planet mesh is at the operating pitch point P_s; the entry of that
pair is then -A_s, and of the next one 1 - A_s (mod 1).

A stated contact ratio (from FE or measurement) replaces the involute one by
shortening, or lengthening, the path equally at both ends: the double-contact
centres, hence gamma_sr, stay the involute ones and the entry moves by half the
difference, which matches `mesh_timing` (entry = centre - (cr - 1) / 2).

Every length is in m, every angle in rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .names import MESHES

__all__ = [
    "GeometricTiming",
    "TimingInputs",
    "contact_path",
    "geometric_timing",
    "involute",
    "pitch_point_delay",
    "sun_contact_start_from_geometry",
    "sun_ring_phase",
    "tooth_thickness",
]

# Relative mismatch allowed between radii that must agree (base pitch of the meshing gears,
# base radius against module and pressure angle): rounding of stated data, not a design.
_RADIUS_TOLERANCE = 1e-6


def involute(angle: float) -> float:
    """inv(angle) = tan(angle) - angle [rad]."""
    return math.tan(angle) - angle


def tooth_thickness(
    teeth: int, module: float, pressure_angle: float, profile_shift: float, radius: float
) -> float:
    """Arc tooth thickness [m] at `radius` [m] of an external gear cut by a standard rack.

    At the reference circle r = z m / 2 the thickness is s = m (pi/2 + 2 x tan(alpha));
    along the involute the half tooth angle falls by the involute function:
    s(r) = 2 r [s / (2 r_ref) + inv(alpha) - inv(alpha_r)], cos(alpha_r) = r_b / r.
    (pressure_angle: the generating, i.e. rack, pressure angle alpha.)
    """
    reference = teeth * module / 2
    base = reference * math.cos(pressure_angle)
    if radius < base:
        raise ValueError(f"radius {radius!r} m lies inside the base circle {base!r} m")
    s_ref = module * (math.pi / 2 + 2 * profile_shift * math.tan(pressure_angle))
    half_angle = (
        s_ref / (2 * reference) + involute(pressure_angle) - involute(math.acos(base / radius))
    )
    return 2 * radius * half_angle


def contact_path(
    mesh: str,
    *,
    planet_teeth: int,
    planet_base_radius: float,
    planet_tip_radius: float,
    mating_base_radius: float,
    mating_tip_radius: float,
    pressure_angle: float,
    sun_drives: bool = True,
) -> tuple[float, float]:
    """(approach, recess) [mesh cycles] of planet 1's `mesh` ("sun" or "ring").

    approach: from the entry of a pair to the operating pitch point; recess: from
    the pitch point to its exit; contact ratio = approach + recess. The mating gear
    is the sun (external) or the ring (internal, tip radius = its inner tip circle);
    pressure_angle is the mesh's operating pressure angle. Sun driving: the sun mesh
    enters at the planet tip, the ring mesh at the ring tip (reversed otherwise).
    A negative value means the contact does not reach the pitch point on that side.
    """
    rb_p, ra_p = planet_base_radius, planet_tip_radius
    rb_m, ra_m = mating_base_radius, mating_tip_radius
    _check_circles(mesh, rb_p, ra_p, rb_m, ra_m)
    if not 0 < pressure_angle < math.pi / 2:
        raise ValueError(
            f"{mesh} operating pressure angle {pressure_angle!r} rad is invalid: "
            "expected 0 < angle < pi / 2"
        )
    base_pitch = 2 * math.pi * rb_p / planet_teeth
    tan_w = math.tan(pressure_angle)
    planet_part = math.sqrt(ra_p**2 - rb_p**2) - rb_p * tan_w  # planet tip to pitch point
    if mesh == "sun":
        mating_part = math.sqrt(ra_m**2 - rb_m**2) - rb_m * tan_w  # sun tip to pitch point
        # Involute interference: each tip must meet the line of action before the mating
        # gear's base-circle tangency point.
        limits = (("planet", planet_part, rb_m * tan_w), ("sun", mating_part, rb_p * tan_w))
        driven_first = (planet_part, mating_part)  # sun drives: enters at the planet tip
    elif mesh == "ring":
        # The ring tip cuts the line of action between the pitch point and the planet's
        # tangency point (both base-circle tangency points lie on that side).
        mating_part = rb_m * tan_w - math.sqrt(ra_m**2 - rb_m**2)
        limits = (("ring", mating_part, rb_p * tan_w),)
        driven_first = (mating_part, planet_part)  # planet drives: enters at the ring tip
    else:
        raise ValueError(f"mesh {mesh!r} is unknown: expected one of {MESHES}")
    for gear, reach, limit in limits:
        if reach > limit:
            raise ValueError(
                f"{mesh}-planet mesh: the {gear} tip reaches past the mating gear's base "
                f"circle (involute interference, {reach!r} m > {limit!r} m)"
            )
    approach, recess = driven_first if sun_drives else driven_first[::-1]
    return approach / base_pitch, recess / base_pitch


def pitch_point_delay(
    planet_teeth: int,
    *,
    planet_base_radius: float,
    sun_pressure_angle: float,
    ring_pressure_angle: float,
    planet_thickness_sun: float,
    planet_thickness_ring: float,
    sun_drives: bool = True,
) -> float:
    """Delta [mesh cycles, in [0, 1)]: a ring-planet pair passes the ring pitch point
    Delta cycles after a sun-planet pair passes the sun pitch point (planet 1).

    planet_thickness_sun / _ring: the planet's arc tooth thickness [m] at its operating
    pitch circles r_b / cos(alpha_w) of the sun and of the ring mesh.
    Delta = z_p / 2 - sign (s_ws / p_ws + s_wr / p_wr) / 2, sign = +1 when the sun drives
    (sun on the trailing flank, ring on the leading one), -1 with the torque reversed.
    """
    sign = 1.0 if sun_drives else -1.0
    fractions = []
    for mesh, angle, thickness in (
        ("sun", sun_pressure_angle, planet_thickness_sun),
        ("ring", ring_pressure_angle, planet_thickness_ring),
    ):
        if not 0 < angle < math.pi / 2:
            raise ValueError(
                f"{mesh} operating pressure angle {angle!r} rad is invalid: "
                "expected 0 < angle < pi / 2"
            )
        pitch = 2 * math.pi * planet_base_radius / math.cos(angle) / planet_teeth
        if not 0 < thickness < pitch:
            raise ValueError(
                f"planet tooth thickness {thickness!r} m at the {mesh}-mesh pitch circle is "
                f"invalid: expected 0 < s < the circular pitch {pitch!r} m there"
            )
        fractions.append(thickness / pitch)
    return _cycle(planet_teeth / 2 - sign * sum(fractions) / 2)


@dataclass(frozen=True)
class GeometricTiming:
    """Planet 1's mesh timing from the involute geometry (see the module notes).

    Times in mesh cycles from a sun-planet pair at the sun pitch point; gamma_sr in rad.
    approach / recess: (sun, ring) in cycles, after any stated contact ratio.
    """

    sun_contact_ratio: float
    ring_contact_ratio: float
    sun_contact_start: float
    ring_contact_start: float
    pitch_delay: float
    gamma_sr: float
    approach: tuple[float, float]
    recess: tuple[float, float]


@dataclass(frozen=True)
class TimingInputs:
    """Drawing data of planet 1's two meshes, the inputs of `geometric_timing` (SI).

    Attributes
    ----------
    planet_teeth : z_p
    planet_base_radius, sun_base_radius, ring_base_radius : [m]
    planet_tip_radius, sun_tip_radius : [m]; ring_tip_radius: the ring's inner tip [m]
    sun_pressure_angle, ring_pressure_angle : operating pressure angles of the meshes [rad];
        with the base radii they place the pitch points (r_w = r_b / cos alpha_w)
    module, pressure_angle, planet_profile_shift : module [m], rack pressure angle [rad]
        and profile shift [1] of the planet, for its tooth thickness (`tooth_thickness`)
    planet_thickness_sun, planet_thickness_ring : instead of module / pressure_angle /
        shift, the planet's arc tooth thickness [m] at the two operating pitch circles
        (e.g. thinned for backlash)
    sun_contact_ratio, ring_contact_ratio : stated contact ratios (None: the involute ones)
    sun_teeth, ring_teeth : if given, checked to share the planet's base pitch
    sun_drives : True (sun input torque); False with the torque reversed
    """

    planet_teeth: int
    planet_base_radius: float
    planet_tip_radius: float
    sun_base_radius: float
    sun_tip_radius: float
    ring_base_radius: float
    ring_tip_radius: float
    sun_pressure_angle: float
    ring_pressure_angle: float
    module: float | None = None
    pressure_angle: float | None = None
    planet_profile_shift: float = 0.0
    planet_thickness_sun: float | None = None
    planet_thickness_ring: float | None = None
    sun_contact_ratio: float | None = None
    ring_contact_ratio: float | None = None
    sun_teeth: int | None = None
    ring_teeth: int | None = None
    sun_drives: bool = True

    def mesh(self, mesh: str) -> tuple[float, float, float, float | None]:
        """(base radius [m], tip radius [m], operating pressure angle [rad], stated contact
        ratio or None) of the mating gear of `mesh` ("sun" or "ring")."""
        return (
            getattr(self, f"{mesh}_base_radius"),
            getattr(self, f"{mesh}_tip_radius"),
            getattr(self, f"{mesh}_pressure_angle"),
            getattr(self, f"{mesh}_contact_ratio"),
        )


def geometric_timing(inputs: TimingInputs) -> GeometricTiming:
    """Planet 1's mesh timing from drawing data (`TimingInputs`).

    gamma_sr / 2 pi = Delta + [(R_r - A_r) - (R_s - A_s)] / 2 (mod 1), with Delta the
    pitch-point delay and A, R the approach and recess of each mesh (module notes).
    """
    _check_base_pitch(inputs)
    thickness = _planet_thickness(inputs)
    delay = pitch_point_delay(
        inputs.planet_teeth,
        planet_base_radius=inputs.planet_base_radius,
        sun_pressure_angle=inputs.sun_pressure_angle,
        ring_pressure_angle=inputs.ring_pressure_angle,
        planet_thickness_sun=thickness[0],
        planet_thickness_ring=thickness[1],
        sun_drives=inputs.sun_drives,
    )
    (a_s, r_s), (a_r, r_r) = (_stated_path(inputs, mesh) for mesh in MESHES)
    phase = _cycle(delay + ((r_r - a_r) - (r_s - a_s)) / 2)
    return GeometricTiming(
        sun_contact_ratio=a_s + r_s,
        ring_contact_ratio=a_r + r_r,
        sun_contact_start=_cycle(-a_s),
        ring_contact_start=_cycle(delay - a_r),
        pitch_delay=delay,
        gamma_sr=2 * math.pi * phase,
        approach=(a_s, a_r),
        recess=(r_s, r_r),
    )


def _check_base_pitch(inputs: TimingInputs) -> None:
    """Refuse a sun or ring whose stated tooth count does not share the planet's base pitch
    2 pi r_b / z (meshing involutes must)."""
    rb_p, z_p = inputs.planet_base_radius, inputs.planet_teeth
    for name, teeth, base in (
        ("sun", inputs.sun_teeth, inputs.sun_base_radius),
        ("ring", inputs.ring_teeth, inputs.ring_base_radius),
    ):
        if teeth is not None and not math.isclose(
            base / teeth, rb_p / z_p, rel_tol=_RADIUS_TOLERANCE
        ):
            raise ValueError(
                f"{name} base radius {base!r} m with {teeth} teeth does not share the planet's "
                f"base pitch (planet: {rb_p!r} m, {z_p} teeth): they cannot mesh"
            )


def _planet_thickness(inputs: TimingInputs) -> list[float]:
    """The planet's arc tooth thickness [m] at its sun- and ring-mesh operating pitch circles
    r_w = r_b / cos(alpha_w): stated, or of the rack-cut tooth (`tooth_thickness`)."""
    stated = (inputs.planet_thickness_sun, inputs.planet_thickness_ring)
    if stated[0] is not None and stated[1] is not None:
        return list(stated)
    if stated != (None, None):
        raise ValueError("give both planet_thickness_sun and planet_thickness_ring, or neither")
    z_p, module, alpha, rb_p = (
        inputs.planet_teeth,
        inputs.module,
        inputs.pressure_angle,
        inputs.planet_base_radius,
    )
    if module is None or alpha is None:
        raise ValueError(
            "the planet tooth thickness needs module and pressure_angle (with "
            "planet_profile_shift), or planet_thickness_sun and planet_thickness_ring"
        )
    reference_base = z_p * module * math.cos(alpha) / 2
    if not math.isclose(reference_base, rb_p, rel_tol=_RADIUS_TOLERANCE):
        raise ValueError(
            f"planet base radius {rb_p!r} m differs from z_p m cos(alpha) / 2 = "
            f"{reference_base!r} m of module {module!r} m and pressure angle "
            f"{alpha!r} rad"
        )
    pitch_radii = (
        rb_p / math.cos(inputs.sun_pressure_angle),
        rb_p / math.cos(inputs.ring_pressure_angle),
    )
    return [
        tooth_thickness(z_p, module, alpha, inputs.planet_profile_shift, r) for r in pitch_radii
    ]


def _stated_path(inputs: TimingInputs, mesh: str) -> tuple[float, float]:
    """(approach, recess) [mesh cycles] of `mesh`: the involute ones (`contact_path`), trimmed
    equally at both ends to a stated contact ratio so the double-contact centre stays."""
    base, tip, angle, stated = inputs.mesh(mesh)
    approach, recess = contact_path(
        mesh,
        planet_teeth=inputs.planet_teeth,
        planet_base_radius=inputs.planet_base_radius,
        planet_tip_radius=inputs.planet_tip_radius,
        mating_base_radius=base,
        mating_tip_radius=tip,
        pressure_angle=angle,
        sun_drives=inputs.sun_drives,
    )
    ratio = approach + recess
    if ratio <= 1:
        raise ValueError(
            f"{mesh}-planet involute contact ratio {ratio!r} is invalid: expected > 1 "
            "(no double contact, so no double-contact centre)"
        )
    if stated is None:
        return approach, recess
    if not stated > 1:
        raise ValueError(f"{mesh}_contact_ratio {stated!r} is invalid: expected > 1")
    trim = (ratio - stated) / 2  # equal at both ends: the centre stays
    return approach - trim, recess - trim


def sun_ring_phase(planet_teeth: int, **drawing) -> float:
    """gamma_sr [rad, 2 pi = one mesh cycle, in [0, 2 pi)] from drawing data: the shift of
    the ring-planet double-contact centre behind the sun-planet one (`mesh_timing`).

    Keywords as `TimingInputs`: base, tip radii and operating pressure angles of both
    meshes, the planet tooth thickness (module, pressure_angle, planet_profile_shift, or the
    thicknesses at the two pitch circles), optional stated contact ratios and tooth counts,
    sun_drives. gamma_sr / 2 pi = Delta + [(R_r - A_r) - (R_s - A_s)] / 2 (module notes).
    """
    return geometric_timing(TimingInputs(planet_teeth, **drawing)).gamma_sr


def sun_contact_start_from_geometry(planet_teeth: int, **drawing) -> float:
    """Entry time [mesh cycles, in [0, 1)] of a new sun-planet pair of planet 1.

    Time origin: t = 0 when a tooth pair of planet 1's sun-planet mesh is at the
    operating pitch point; the entry is then 1 - A_s (mod 1), A_s the approach in cycles
    (after any stated sun_contact_ratio, which trims both ends equally). Keywords as
    `TimingInputs` (the ring data are checked as well, so both take one drawing).
    """
    return geometric_timing(TimingInputs(planet_teeth, **drawing)).sun_contact_start


def _check_circles(mesh, rb_p, ra_p, rb_m, ra_m):
    for gear, base, tip in (("planet", rb_p, ra_p), (mesh, rb_m, ra_m)):
        if not 0 < base < tip:
            raise ValueError(
                f"{gear} tip radius {tip!r} m and base radius {base!r} m are invalid: "
                "expected 0 < base radius < tip radius"
            )


def _cycle(value: float) -> float:
    """value mod 1 in [0, 1), with round-off just below 1 snapped to 0."""
    out = value % 1.0
    return 0.0 if math.isclose(out, 1.0, abs_tol=1e-12) else out
