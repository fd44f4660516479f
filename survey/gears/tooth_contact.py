"""The contact path of a spur mesh and the no-load separation beyond its ends.

Frame: the line of action is the x axis, moving in +x at the base-circle speed.
The driver's base circle touches it at N_1 = (0, 0) from below (centre
(0, -r_b1)); an external driven gear touches it at N_2 = (L, 0) from above
(centre (L, r_b2), L = a sin alpha_w); an internal one (the ring) from below at
N_2 = (-L, 0) (centre (-L, -r_b2)). A contact at x = s has the driver's roll
distance s and the driven gear's L - s (external) or s + L (internal).

A flank point of roll w (distance from its base tangent point) of a gear whose
flank now touches the line at roll w_0 lies at
O + r_b (cos phi, sin phi) + w (sin phi, -cos phi), phi = phi_N + (w - w_0) / r_b
(phi_N the angle of the tangency point N about the centre O): the involute
unwound counter-clockwise, as every flank here is. As the contact moves in +x
the driver and the ring turn clockwise, an external driven gear counter-clockwise.

Beyond the path's ends the tip corner of one tooth (the driven gear's at the
entry, the driver's at the exit) leaves the line of action; the no-load
separation is the roll distance r_b Delta theta the mating gear must turn for
its actual flank (involute or fillet, `survey.gears.tooth_profile`) to reach
the corner.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from survey.errors import ToothGeometryError

from .tooth_profile import ToothProfile

__all__ = ["ContactPath", "contact_path"]


@dataclass(frozen=True)
class ContactPath:
    """Nominal contact path of one mesh (driver 1, driven 2).

    entry_roll, exit_roll : the driver's roll distance [m] at the path's ends;
    length_of_line : L = a sin alpha_w [m]; base_pitch p_b [m];
    contact_ratio : (exit - entry) / p_b.
    """

    driver: ToothProfile
    driven: ToothProfile
    length_of_line: float
    base_pitch: float
    entry_roll: float
    exit_roll: float

    @property
    def internal(self) -> bool:
        return self.driven.internal

    @property
    def contact_ratio(self) -> float:
        return (self.exit_roll - self.entry_roll) / self.base_pitch

    @property
    def pitch_age(self) -> float:
        """Age [mesh cycles] at which a pair's contact passes the pitch point.

        The pitch point lies r_b1 tan(alpha_w) = r_b1 L / (r_b2 +- r_b1) along
        the line from the driver's tangency point (+ external, - internal).
        """
        rb1, rb2 = self.driver.base_radius, self.driven.base_radius
        span = rb2 - rb1 if self.internal else rb1 + rb2
        return (rb1 * self.length_of_line / span - self.entry_roll) / self.base_pitch

    def driver_roll(self, age):
        """The driver's roll distance [m] of a pair at `age` [mesh cycles]."""
        return self.entry_roll + np.asarray(age, dtype=float) * self.base_pitch

    def driven_roll(self, driver_roll):
        """The driven gear's roll distance [m] at the same contact."""
        if self.internal:
            return driver_roll + self.length_of_line
        return self.length_of_line - driver_roll

    def _frame(self, gear: ToothProfile):
        """Centre and tangency angle of `gear` in the line-of-action frame."""
        if gear is self.driver:
            return np.array([0.0, -gear.base_radius]), math.pi / 2
        if self.internal:
            return np.array([-self.length_of_line, -gear.base_radius]), math.pi / 2
        return np.array([self.length_of_line, gear.base_radius]), -math.pi / 2

    def _flank_point(self, gear, roll_on_line, roll):
        centre, phi_n = self._frame(gear)
        phi = phi_n + (roll - roll_on_line) / gear.base_radius
        rb = gear.base_radius
        return (
            centre[0] + rb * np.cos(phi) + roll * np.sin(phi),
            centre[1] + rb * np.sin(phi) - roll * np.cos(phi),
        )

    def _corner_gap(self, corner_gear, flank_gear, corner_line_roll, flank_line_roll, flank_ref):
        """Separation [m] of corner_gear's tip corner from flank_gear's flank."""
        corner_roll = math.sqrt(corner_gear.tip_radius**2 - corner_gear.base_radius**2)
        tx, ty = self._flank_point(corner_gear, corner_line_roll, corner_roll)
        centre, _ = self._frame(flank_gear)
        rho = np.hypot(tx - centre[0], ty - centre[1])
        # The flank's polar angle at rho, from a reference point on its involute.
        rx, ry = self._flank_point(flank_gear, flank_line_roll, flank_ref)
        r_ref = np.hypot(rx - centre[0], ry - centre[1])
        # Counter-clockwise polar angles: an external tooth narrows outward and an
        # internal one widens, and both flanks' angles rise with the radius, so the
        # flank lies at theta_c + sigma psi (sigma = -1 external, +1 internal) from
        # the tooth's centre theta_c, and the tooth's material is on the -sigma side.
        sigma = 1.0 if flank_gear.internal else -1.0
        theta_ref = np.arctan2(ry - centre[1], rx - centre[0])
        theta_t = np.arctan2(ty - centre[1], tx - centre[0])
        lo, hi = flank_gear.radius[0], flank_gear.radius[-1]
        psi = flank_gear.half_angle_at(np.clip(rho, lo, hi))
        theta_flank = theta_ref + sigma * (psi - flank_gear.half_angle_at(r_ref))
        gap = np.angle(np.exp(1j * (theta_t - theta_flank)))
        separation = sigma * gap * flank_gear.base_radius
        return np.where((rho < lo) | (rho > hi), np.inf, separation)

    def separation(self, age):
        """No-load separation g(age) [m] of a pair: 0 on the path, > 0 beyond it.

        Before the entry (age < 0) the driven gear's tip corner against the
        driver's flank; after the exit (age > contact ratio) the driver's tip
        corner against the driven flank.
        """
        age = np.asarray(age, dtype=float)
        s = self.driver_roll(age)
        gap = np.zeros_like(s)
        before, after = age < 0, age > self.contact_ratio
        if np.any(before):
            sb = s[before]
            gap[before] = self._corner_gap(
                self.driven, self.driver, self.driven_roll(sb), sb, self.entry_roll
            )
        if np.any(after):
            sa = s[after]
            gap[after] = self._corner_gap(
                self.driver,
                self.driven,
                sa,
                self.driven_roll(sa),
                self.driven_roll(self.exit_roll),
            )
        return np.maximum(gap, 0.0)

    def contact_radii(self, age):
        """(driver, driven) radii [m] of the load points of a pair at `age`.

        On the path, the involute contact. Beyond it the tip corner and the
        mating flank at the corner's radius about that gear, kept on that
        flank's involute (the load's direction is the involute's normal).
        """
        age = np.asarray(age, dtype=float)
        s = self.driver_roll(age)
        s_in = np.clip(s, self.entry_roll, self.exit_roll)
        r1 = np.hypot(self.driver.base_radius, s_in)
        r2 = np.hypot(self.driven.base_radius, self.driven_roll(s_in))
        for beyond, corner, flank, line_roll, radii in (
            (s > self.exit_roll, self.driver, self.driven, s, r2),
            (s < self.entry_roll, self.driven, self.driver, self.driven_roll(s), r1),
        ):
            if np.any(beyond):
                corner_roll = math.sqrt(corner.tip_radius**2 - corner.base_radius**2)
                tx, ty = self._flank_point(corner, line_roll[beyond], corner_roll)
                centre, _ = self._frame(flank)
                rho = np.hypot(tx - centre[0], ty - centre[1])
                radii[beyond] = np.clip(rho, *_involute_span(flank))
        return r1, r2


def _involute_span(tooth: ToothProfile):
    """(lowest, highest) radius [m] of a tooth's involute flank."""
    if tooth.internal:
        return tooth.tip_radius, tooth.form_radius
    return max(tooth.form_radius, tooth.base_radius), tooth.tip_radius


def contact_path(
    driver: ToothProfile,
    driven: ToothProfile,
    teeth_driver: int,
    centre_distance,
    names=("sun", "planet"),
):
    """The nominal contact path of a mesh from its teeth and centre distance [m].

    The operating pressure angle is arccos((r_b2 +- r_b1) / a) (+ external,
    - internal); the path runs from the driven gear's tip to the driver's tip
    and must lie on both involutes (a tip reaching into the mating fillet, below
    its form circle, would cut into it).

    names : the gears' names (driver, driven) for error messages.
    """
    rb1, rb2 = driver.base_radius, driven.base_radius
    span = rb2 - rb1 if driven.internal else rb1 + rb2
    if not centre_distance > span:
        raise ToothGeometryError(
            "centre_distance",
            centre_distance,
            f"more than {span:.6g} m, the reach of the base circles [m]",
        )
    length = math.sqrt(centre_distance**2 - span**2)
    reach1 = math.sqrt(driver.tip_radius**2 - rb1**2)
    reach2 = math.sqrt(driven.tip_radius**2 - rb2**2)
    entry = reach2 - length if driven.internal else length - reach2
    pitch = 2 * math.pi * rb1 / teeth_driver
    path = ContactPath(driver, driven, length, pitch, entry, reach1)
    lowest_driver = math.hypot(rb1, entry)
    on_driven = math.hypot(rb2, path.driven_roll(reach1))
    low, high = _involute_span(driven)
    for tip_gear, flank_gear, radius, inside in (
        (
            names[1],
            names[0],
            lowest_driver,
            entry > 0 and lowest_driver >= _involute_span(driver)[0],
        ),
        (names[0], names[1], on_driven, low <= on_driven <= high),
    ):
        if not inside:
            raise ToothGeometryError(
                f"{tip_gear}_tip_diameter",
                2 * (driven.tip_radius if tip_gear == names[1] else driver.tip_radius),
                f"a tip that meets the {flank_gear}'s involute (it reaches its flank at "
                f"diameter {2 * radius:.6g} m, below the involute: a smaller tip diameter or "
                "rack_fillet_radius_coefficient, or a larger dedendum_coefficient)",
            )
    return path
