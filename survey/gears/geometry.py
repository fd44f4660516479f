"""Involute spur-gear geometry used to fill in what Table 1 implies but does
not state: base radii, roll angles at the tip and contact ratios."""

from __future__ import annotations

import math

__all__ = [
    "base_radius",
    "double_contact_centre",
    "external_contact_ratio",
    "internal_contact_ratio",
    "roll_angle",
]


def base_radius(teeth: int, module: float, pressure_angle: float) -> float:
    """Base radius [m] of a standard gear: z m cos(alpha) / 2 (module [m], angle [rad])."""
    return teeth * module * math.cos(pressure_angle) / 2


def roll_angle(radius: float, base_radius: float) -> float:
    """Involute roll angle [rad] at `radius` [m]: sqrt(r^2 - r_b^2) / r_b."""
    if radius < base_radius:
        raise ValueError(f"radius {radius!r} m lies inside the base circle {base_radius!r} m")
    return math.sqrt(radius**2 - base_radius**2) / base_radius


def external_contact_ratio(rb1, ra1, rb2, ra2, teeth1, pressure_angle) -> float:
    """Contact ratio of an external pair at the operating pressure angle [rad].

    Length of action sqrt(ra1^2 - rb1^2) + sqrt(ra2^2 - rb2^2) - a sin(alpha),
    with a = (rb1 + rb2) / cos(alpha), divided by the base pitch 2 pi rb1 / z1.
    """
    centre = (rb1 + rb2) / math.cos(pressure_angle)
    length = (
        math.sqrt(ra1**2 - rb1**2) + math.sqrt(ra2**2 - rb2**2) - centre * math.sin(pressure_angle)
    )
    return length / (2 * math.pi * rb1 / teeth1)


def internal_contact_ratio(
    rb_planet, ra_planet, rb_ring, ra_ring, ring_teeth, pressure_angle
) -> float:
    """Contact ratio of a planet in an internal ring at the operating pressure angle [rad].

    Length of action sqrt(ra_p^2 - rb_p^2) - sqrt(ra_r^2 - rb_r^2) + a sin(alpha),
    with a = (rb_r - rb_p) / cos(alpha) (ra_r is the ring's inner tip radius).
    """
    centre = (rb_ring - rb_planet) / math.cos(pressure_angle)
    length = (
        math.sqrt(ra_planet**2 - rb_planet**2)
        - math.sqrt(ra_ring**2 - rb_ring**2)
        + centre * math.sin(pressure_angle)
    )
    return length / (2 * math.pi * rb_ring / ring_teeth)


def double_contact_centre(first_harmonic: complex) -> float:
    """Centre [mesh cycles, in [0, 1)] of the double-contact zone implied by the
    first harmonic c1 of k(t) = k_mean + c1 exp(j 2 pi t) + cc + ...

    The stiffness is highest in double contact, so the zone is centred at the
    maximum of 2 |c1| cos(2 pi t + arg c1), t = -arg(c1) / (2 pi).
    """
    return (-math.atan2(first_harmonic.imag, first_harmonic.real) / (2 * math.pi)) % 1.0
