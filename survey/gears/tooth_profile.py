"""Spur tooth shapes as generated: the involute flank and the trochoidal fillet.

The sun and the planets are cut by the basic rack (a hob or a rack cutter), the
internal ring by a pinion-type (shaper) cutter. Either way the tooth is the
envelope of the tool's profile in the generating motion: a tool point with unit
normal n cuts the gear where n passes through the pitch point of the tool and
the gear (Litvin & Fuentes 2004, Gear Geometry and Applied Theory, 2nd ed.,
Ch. 6, the equation of meshing). The tool's straight (rack) or involute
(cutter) flank generates the involute, its tip round the trochoidal fillet;
nothing is assumed about the fillet's shape.

Tools (Litvin & Fuentes, Ch. 10 and 11; ISO 53:1998 for the basic rack):

- basic rack: pressure angle alpha_0, dedendum h_fP = dedendum_coefficient m
  (the rack's addendum, which cuts the gear's dedendum), tip round radius
  rho_fP = rack_fillet_radius_coefficient m (0.38 m: ISO 53 profile A), its
  reference line shifted x m away from the gear centre (profile shift x);
- shaper cutter: an unshifted external involute gear of `cutter_teeth` teeth,
  module m, pressure angle alpha_0, tooth thickness pi m / 2 on its reference
  circle, with the basic rack's addendum and tip round (addendum h_fP, tip
  round rho_fP), so that it becomes the basic rack as its teeth grow without
  bound. The ring is cut at the generating centre distance of zero backlash
  for its shift x_r (inv alpha_wc = inv alpha_0 + 2 tan alpha_0 x_r / (z_r - z_c),
  the drawing's internal-gear convention), so its root radius is that centre
  distance plus the cutter's tip radius.

Tip radii are given (the drawing's tip diameters). The profile of one flank is
returned as polar points: radius r and half-angle psi(r), the angle from the
tooth's centreline to the flank; the tooth is symmetric.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from survey.errors import ToothGeometryError

__all__ = [
    "RING_CUTTER_TEETH",
    "ToothProfile",
    "involute",
    "rack_generated_tooth",
    "shaper_generated_ring_tooth",
]

#: Default teeth z_c of the ring's shaper cutter. Disc-type shaper cutters are
#: sized by pitch diameter, commonly about 75-100 mm (3-4 in); 40 teeth is a
#: 100 mm cutter at module 2.5 mm and a 4.4 in one at diametral pitch 9. No
#: published table of standard cutter sizes could be retrieved to cite, so the
#: value is a representative choice, not a standard's. A larger cutter (more
#: teeth) leaves the internal tooth a longer involute (a lower fillet) and
#: tolerates a larger tip round; it must stay well below the ring's teeth.
RING_CUTTER_TEETH = 40

# Points per generated flank piece (tool round, tool flank): four times as many change
# the pair stiffness by less than 1e-4 (tests/gears/test_tooth_stiffness.py).
_POINTS = 600


def involute(angle):
    """inv(alpha) = tan(alpha) - alpha [rad]."""
    return np.tan(angle) - angle


@dataclass(frozen=True)
class ToothProfile:
    """One flank of a generated spur tooth, in polar form about the gear centre.

    radius : increasing radii r [m] from the root circle to the tip (external)
        or from the tip circle to the root circle (internal);
    half_angle : psi(r) [rad], from the tooth centreline to the flank;
    base_radius, root_radius, tip_radius, form_radius [m]: the form radius is
        where the involute meets the fillet;
    internal : True for the ring (the tooth's root is outward);
    base_half_angle : psi_b [rad] of the involute, psi = psi_b - inv(alpha_r)
        (external) or psi_b + inv(alpha_r) (internal), alpha_r = arccos(r_b / r).
    """

    radius: np.ndarray
    half_angle: np.ndarray
    base_radius: float
    root_radius: float
    tip_radius: float
    form_radius: float
    internal: bool
    base_half_angle: float

    def involute_half_angle(self, radius):
        """psi [rad] of the tooth's involute at radii [m] (its base-circle value inside)."""
        alpha = np.arccos(np.minimum(self.base_radius / np.asarray(radius, dtype=float), 1.0))
        sign = 1.0 if self.internal else -1.0
        return self.base_half_angle + sign * involute(alpha)

    def half_angle_at(self, radius):
        """psi(r) [rad] at radii within [radius[0], radius[-1]].

        The involute in closed form plus the generated profile's departure from it
        (zero on the flank, the fillet below it) interpolated linearly, so that a
        flank point is exact and not a chord of the polyline.
        """
        departure = self.half_angle - self.involute_half_angle(self.radius)
        return self.involute_half_angle(radius) + np.interp(radius, self.radius, departure)

    def cartesian(self):
        """(x, y) [m] of the flank with the tooth centreline on +y, from root to tip.

        x is the half-thickness of the tooth's section at height y.
        """
        order = slice(None, None, -1) if self.internal else slice(None)
        r, psi = self.radius[order], self.half_angle[order]
        return r * np.sin(psi), r * np.cos(psi)


def _cut_at(radius, half_angle, limit, keep_below: bool):
    """The polar curve cut at `limit` [m], with the crossing point interpolated."""
    inside = radius <= limit if keep_below else radius >= limit
    r, psi = radius[inside], half_angle[inside]
    edge = np.interp(limit, radius, half_angle)
    if keep_below:
        return np.append(r, limit), np.append(psi, edge)
    return np.insert(r, 0, limit), np.insert(psi, 0, edge)


def _check_monotonic(radius, gear: str, teeth: int):
    if np.any(np.diff(radius) <= 0):
        raise ToothGeometryError(
            f"{gear}_teeth",
            teeth,
            "a tooth without undercut (the generated fillet turns back on itself: "
            "more profile shift or a smaller rack fillet radius)",
        )


def _check_tool(dedendum, fillet, gear: str):
    if not 0 < dedendum < 2:
        raise ToothGeometryError("dedendum_coefficient", dedendum, "a number in (0, 2)")
    if not 0 <= fillet < dedendum:
        raise ToothGeometryError(
            "rack_fillet_radius_coefficient",
            fillet,
            f"a number in [0, dedendum_coefficient = {dedendum}) for the {gear}",
        )


def rack_generated_tooth(
    teeth: int,
    module: float,
    pressure_angle: float,
    profile_shift: float,
    tip_radius: float,
    dedendum_coefficient: float = 1.25,
    rack_fillet_radius_coefficient: float = 0.38,
    gear: str = "sun",
) -> ToothProfile:
    """The flank of an external spur tooth generated by the basic rack.

    Parameters
    ----------
    teeth : z [1]
    module : m [m]
    pressure_angle : rack pressure angle alpha_0 [rad]
    profile_shift : x [1] (the rack's reference line x m away from the gear centre)
    tip_radius : r_a [m] (the drawing's tip diameter / 2)
    dedendum_coefficient : h_fP / m [1]
    rack_fillet_radius_coefficient : rho_fP / m [1]
    gear : the gear's name for error messages ("sun", "planet")

    Returns
    -------
    ToothProfile from the root circle r_f = r - (h_fP/m - x) m to the tip.

    Notes
    -----
    Rack frame (xi along the pitch line, eta outward from the gear, 0 on the
    rolling line = the gear's reference circle r = z m / 2). The rack's space
    centred on xi = 0 forms the gear's tooth; its right flank is the line
    xi = pi m / 4 + (x m - eta) tan alpha_0, its tip the line
    eta_t = x m - h_fP, joined by a round of radius rho_fP centred at
    (xi_c, eta_t + rho_fP). The gear turns by phi while the rack moves r phi; a
    rack point with normal (n_xi, n_eta) cuts when its normal passes through
    the pitch point, phi = (xi - eta n_xi / n_eta) / r (equation of meshing).
    """
    _check_tool(dedendum_coefficient, rack_fillet_radius_coefficient, gear)
    m, a0, x = module, pressure_angle, profile_shift
    r = teeth * m / 2
    rb = r * math.cos(a0)
    rho = rack_fillet_radius_coefficient * m
    eta_tip = x * m - dedendum_coefficient * m
    root = r + eta_tip
    if tip_radius <= max(root, rb):
        raise ToothGeometryError(
            f"{gear}_tip_diameter",
            2 * tip_radius,
            "a tip circle outside the root and base circles",
        )
    offset, xi_c, eta_c = _rack_round(
        m, a0, x, dedendum_coefficient, rack_fillet_radius_coefficient
    )
    radius, half_angle = _rack_generated_flank(
        r, m, a0, (offset, xi_c, eta_c, rho), tip_radius - r + m
    )
    _check_monotonic(radius, gear, teeth)
    radius, half_angle = _cut_at(radius, half_angle, tip_radius, keep_below=True)
    # The involute starts where the rack's round meets its flank: at depth
    # d = h_fP - x m - rho_fP (1 - sin alpha_0) below the rolling line, i.e.
    # d / sin(alpha_0) from the pitch point along the line of action.
    depth = -eta_c + rho * math.sin(a0)
    form = math.hypot(rb, r * math.sin(a0) - depth / math.sin(a0))
    # psi_b = s / (2 r) + inv(alpha_0), s = pi m / 2 + 2 x m tan(alpha_0) (ISO 21771).
    base_half_angle = (math.pi / 2 + 2 * x * math.tan(a0)) / teeth + float(involute(a0))
    return ToothProfile(
        radius,
        half_angle,
        rb,
        root,
        tip_radius,
        form,
        internal=False,
        base_half_angle=base_half_angle,
    )


def _rack_round(m, a0, x, dedendum_coefficient, rack_fillet_radius_coefficient):
    """(flank offset xi at eta = 0, round centre xi_c, eta_c) [m] of the basic rack's tip
    round in the rack frame of `rack_generated_tooth`; refuses overlapping rounds."""
    rho = rack_fillet_radius_coefficient * m
    offset = math.pi * m / 4 + x * m * math.tan(a0)
    eta_c = x * m - dedendum_coefficient * m + rho
    xi_c = offset - eta_c * math.tan(a0) + rho / math.cos(a0)
    if xi_c > math.pi * m / 2:  # past the rack tooth's middle: the two rounds overlap
        limit = (
            (math.pi / 4 - dedendum_coefficient * math.tan(a0)) * math.cos(a0) / (1 - math.sin(a0))
        )
        raise ToothGeometryError(
            "rack_fillet_radius_coefficient",
            rack_fillet_radius_coefficient,
            f"at most {limit:.4g} for a basic rack of pressure angle "
            f"{math.degrees(a0):.4g} deg and dedendum {dedendum_coefficient} m (its tip "
            "rounds would overlap)",
        )
    return offset, xi_c, eta_c


def _rack_generated_flank(r, m, a0, tool, eta_top):
    """(radius [m], half angle [rad]) of the gear points cut by the rack's round and flank
    (tool = (offset, xi_c, eta_c, rho) [m], flank up to eta_top [m]), through the
    equation of meshing phi = (xi - eta n_xi / n_eta) / r of `rack_generated_tooth`."""
    offset, xi_c, eta_c, rho = tool
    # Tool round: outward normal angle from straight down (-pi/2) to the flank's
    # normal (-pi + alpha_0); then the flank up to well beyond the tip.
    theta = np.linspace(-math.pi / 2, -math.pi + a0, _POINTS)
    normals = np.stack([np.cos(theta), np.sin(theta)])
    round_points = np.array([xi_c, eta_c])[:, None] + rho * normals
    eta_flank = np.linspace(eta_c - rho * math.sin(a0), eta_top, _POINTS)[1:]
    flank_points = np.stack([offset - eta_flank * math.tan(a0), eta_flank])
    flank_normals = np.repeat([[-math.cos(a0)], [-math.sin(a0)]], eta_flank.size, axis=1)
    xi, eta = np.concatenate([round_points, flank_points], axis=1)
    n_xi, n_eta = np.concatenate([normals, flank_normals], axis=1)
    phi = (xi - eta * n_xi / n_eta) / r
    # Fixed frame (gear centre at 0, pitch point at (0, r)) to the gear's frame.
    fx, fy = xi - r * phi, r + eta
    gx = fx * np.cos(phi) + fy * np.sin(phi)
    gy = -fx * np.sin(phi) + fy * np.cos(phi)
    return np.hypot(gx, gy), np.arctan2(gx, gy)


def _cutter_tooth(cutter_teeth, module, pressure_angle, addendum, rho, lowest_roll):
    """Points (x, y), outward normals and the round's roll angle of a cutter tooth.

    The cutter tooth is centred on +y; its right side from the top of its tip
    round (normal +y) down the round and its involute flank to the roll angle
    `lowest_roll`. Also returned: the roll angle u_t where the round meets the
    involute.
    """
    rc = cutter_teeth * module / 2
    rb = rc * math.cos(pressure_angle)
    ra = rc + addendum
    psi_base = math.pi / (2 * cutter_teeth) + float(involute(pressure_angle))
    # Round tangent to the tip circle (centre at ra - rho) and to the involute:
    # the involute offset inward by rho is the point B + (rb u - rho) t of the
    # involute's tangent line, at radius sqrt(rb^2 + (rb u - rho)^2).
    if ra - rho <= rb:
        raise ToothGeometryError(
            "ring_cutter_teeth",
            cutter_teeth,
            "a shaper cutter whose tip round lies outside its base circle (more teeth)",
        )
    u_t = (math.sqrt((ra - rho) ** 2 - rb**2) + rho) / rb
    centre_angle = psi_base - u_t + math.atan(u_t - rho / rb)
    if centre_angle <= 0:
        raise ToothGeometryError(
            "ring_cutter_teeth",
            cutter_teeth,
            "a shaper cutter with a tip land (its tip rounds overlap: more teeth or a "
            "smaller rack_fillet_radius_coefficient)",
        )
    centre = (ra - rho) * np.array([math.sin(centre_angle), math.cos(centre_angle)])
    # Outward normal at the involute tangent point: away from the base tangent point.
    psi_t = psi_base - (u_t - math.atan(u_t))
    point_t = rb * math.hypot(1, u_t) * np.array([math.sin(psi_t), math.cos(psi_t)])
    start = math.atan2(*(point_t - centre)[::-1])
    top = math.atan2(*(centre / np.linalg.norm(centre))[::-1])
    theta = np.linspace(top, start, _POINTS)
    normals = np.stack([np.cos(theta), np.sin(theta)])
    round_points = centre[:, None] + rho * normals
    u = np.linspace(u_t, lowest_roll, _POINTS)[1:]
    psi = psi_base - (u - np.arctan(u))
    radius = rb * np.hypot(1, u)
    flank = np.stack([radius * np.sin(psi), radius * np.cos(psi)])
    tangent_angle = psi_base - u  # polar angle (from +y, clockwise) of the base tangent point
    base_point = rb * np.stack([np.sin(tangent_angle), np.cos(tangent_angle)])
    flank_normals = (flank - base_point) / np.linalg.norm(flank - base_point, axis=0)
    points = np.concatenate([round_points, flank], axis=1)
    return points, np.concatenate([normals, flank_normals], axis=1), u_t


def _cutter_setting(ring_teeth, cutter_teeth, module, pressure_angle, profile_shift):
    """(base radii r_b,c and r_b,r [m] of cutter and ring, centre distance a_c [m],
    operating pressure angle alpha_wc [rad]) of the shaper cutter cutting the ring at zero
    backlash: inv(alpha_wc) = inv(alpha_0) + 2 tan(alpha_0) x_r / (z_r - z_c),
    a_c = (r_b,r - r_b,c) / cos(alpha_wc); refuses a cutter that does not fit the ring."""
    zr, zc, m, a0 = ring_teeth, cutter_teeth, module, pressure_angle
    if isinstance(zc, bool) or not isinstance(zc, (int, np.integer)) or zc < 8 or zc > zr - 8:
        raise ToothGeometryError(
            "ring_cutter_teeth",
            cutter_teeth,
            f"an integer in [8, ring_teeth - 8 = {zr - 8}] (a cutter that fits the ring)",
        )
    rbc, rbr = zc * m / 2 * math.cos(a0), zr * m / 2 * math.cos(a0)
    inv_w = float(involute(a0)) + 2 * math.tan(a0) * profile_shift / (zr - zc)
    alpha_wc = brentq(lambda a: float(involute(a)) - inv_w, 1e-6, math.pi / 2 - 1e-6)
    return rbc, rbr, (rbr - rbc) / math.cos(alpha_wc), alpha_wc


def _cutter_generated_flank(points, normals, a_c, r_wc, zc, zr):
    """(radius [m], half angle [rad]) of the ring points cut by the cutter's `points` with
    outward `normals`, outward from the tip: the cutting condition
    cross(p, n) + r_wc cos(beta + phi_c) = 0 of `shaper_generated_ring_tooth`, solved for
    the cutter turn phi_c nearest 0, and the ring turned by phi_c z_c / z_r."""
    cross = points[0] * normals[1] - points[1] * normals[0]
    beta = np.arctan2(normals[1], normals[0])
    c = np.clip(-cross / r_wc, -1.0, 1.0)
    candidates = np.stack([np.arccos(c) - beta, -np.arccos(c) - beta])
    candidates = (candidates + math.pi) % (2 * math.pi) - math.pi
    phi_c = np.take_along_axis(candidates, np.argmin(np.abs(candidates), axis=0)[None], 0)[0]
    cos_c, sin_c = np.cos(phi_c), np.sin(phi_c)
    fx = cos_c * points[0] - sin_c * points[1]
    fy = a_c + sin_c * points[0] + cos_c * points[1]
    phi_r = phi_c * zc / zr
    gx = fx * np.cos(phi_r) + fy * np.sin(phi_r)
    gy = -fx * np.sin(phi_r) + fy * np.cos(phi_r)
    return np.hypot(gx, gy)[::-1], (math.pi / zr - np.arctan2(gx, gy))[::-1]


def shaper_generated_ring_tooth(
    teeth: int,
    module: float,
    pressure_angle: float,
    profile_shift: float,
    tip_radius: float,
    dedendum_coefficient: float = 1.25,
    rack_fillet_radius_coefficient: float = 0.38,
    cutter_teeth: int = RING_CUTTER_TEETH,
) -> ToothProfile:
    """The flank of an internal (ring) spur tooth generated by a shaper cutter.

    Parameters
    ----------
    teeth : z_r [1]
    module : m [m]
    pressure_angle : alpha_0 [rad]
    profile_shift : x_r [1] (positive: the profile moved away from the centre)
    tip_radius : the ring's (inner) tip radius r_a,r [m]
    dedendum_coefficient : h_fP / m [1], the cutter's addendum in modules
    rack_fillet_radius_coefficient : rho_fP / m [1], the cutter's tip round
    cutter_teeth : z_c [1] of the shaper cutter (default `RING_CUTTER_TEETH`)

    Returns
    -------
    ToothProfile from the tip circle to the root circle (internal = True).

    Notes
    -----
    Ring centre at 0, cutter centre at (0, a_c), pitch point I = (0, r_wr) with
    r_wc = a_c z_c / (z_r - z_c) and r_wr = a_c z_r / (z_r - z_c); the cutter
    turns by phi_c and the ring by phi_c z_c / z_r, the same way. A cutter point
    p with normal n (angle beta) cuts when the normal passes through I:
    cross(p, n) + r_wc cos(beta + phi_c) = 0. The cutter tooth centred on the
    ring's y axis cuts the ring's space; the ring tooth's half-angle is
    pi / z_r minus the space's.
    """
    _check_tool(dedendum_coefficient, rack_fillet_radius_coefficient, "ring")
    zr, zc = teeth, cutter_teeth
    m, a0 = module, pressure_angle
    rbc, rbr, a_c, alpha_wc = _cutter_setting(zr, zc, m, a0, profile_shift)
    r_wc = rbc / math.cos(alpha_wc)
    root = a_c + zc * m / 2 + dedendum_coefficient * m
    if tip_radius >= root or tip_radius <= rbr:
        raise ToothGeometryError(
            "ring_tip_diameter",
            2 * tip_radius,
            f"a ring tip circle between the ring's base circle ({2 * rbr:.6g} m) and its "
            f"root circle ({2 * root:.6g} m)",
        )
    # The cutter's flank down to where it cuts a little inside the ring's tip circle
    # (ring roll = cutter roll + a_c sin alpha_wc along the generating line).
    ring_roll = math.sqrt(tip_radius**2 - rbr**2) - 0.1 * m
    lowest = max(ring_roll - a_c * math.sin(alpha_wc), 0.05 * m) / rbc
    points, normals, u_t = _cutter_tooth(
        zc, m, a0, dedendum_coefficient * m, rack_fillet_radius_coefficient * m, lowest
    )
    radius, half_angle = _cutter_generated_flank(points, normals, a_c, r_wc, zc, zr)
    _check_monotonic(radius, "ring", zr)
    radius, half_angle = _cut_at(radius, half_angle, tip_radius, keep_below=False)
    # The involute ends (outward) where the cutter's round meets its flank.
    form = math.hypot(rbr, rbc * u_t + a_c * math.sin(alpha_wc))
    # The ring tooth is pi m / 2 - 2 x_r m tan(alpha_0) thick on its reference circle
    # (the zero-backlash generating condition above): psi_b = that / (2 r) - inv(alpha_0).
    base_half_angle = (math.pi / 2 - 2 * profile_shift * math.tan(a0)) / zr - float(involute(a0))
    return ToothProfile(
        radius,
        half_angle,
        rbr,
        root,
        tip_radius,
        form,
        internal=True,
        base_half_angle=base_half_angle,
    )
