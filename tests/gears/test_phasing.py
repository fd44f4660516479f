"""Sun-ring mesh phase and sun-planet entry from drawing data (survey.gears.phasing).

The closed form is checked against a brute-force kinematic simulation that rotates
sampled involute outlines of planet, sun and ring in the carrier frame and finds the
pitch-point passings and the first and last touch of each tooth pair numerically;
then against the two presets, whose gamma_sr comes from the FE stiffness of Table 2.
"""

import math

import numpy as np
import pytest

from survey.gears import preset
from survey.gears.geometry import external_contact_ratio, internal_contact_ratio
from survey.gears.phasing import (
    TimingInputs,
    contact_path,
    geometric_timing,
    pitch_point_delay,
    sun_contact_start_from_geometry,
    sun_ring_phase,
    tooth_thickness,
)

DEG = math.pi / 180
TWO_PI = 2 * math.pi


def cycles(gamma):
    """gamma [rad] as cycles in [-1/2, 1/2)."""
    return (gamma / TWO_PI + 0.5) % 1.0 - 0.5


def cycle_distance(a, b):
    """|a - b| on the circle of one mesh cycle [cycles]."""
    return abs((a - b + 0.5) % 1.0 - 0.5)


def drawing(zs, zp, zr, module, alpha, tips, centre, xp=0.0, **extra):
    """Keywords of sun_ring_phase for rack-cut gears at a centre distance [m]."""
    rb_s, rb_p, rb_r = (z * module * math.cos(alpha) / 2 for z in (zs, zp, zr))
    return dict(
        planet_teeth=zp,
        planet_base_radius=rb_p,
        planet_tip_radius=tips[1],
        sun_base_radius=rb_s,
        sun_tip_radius=tips[0],
        ring_base_radius=rb_r,
        ring_tip_radius=tips[2],
        sun_pressure_angle=math.acos((rb_s + rb_p) / centre),
        ring_pressure_angle=math.acos((rb_r - rb_p) / centre),
        module=module,
        pressure_angle=alpha,
        planet_profile_shift=xp,
        sun_teeth=zs,
        ring_teeth=zr,
        **extra,
    )


def standard(zs, zp, module, alpha, xp=0.0):
    """Standard-addendum gears (addendum m (1 + x_p) on the planet, m on sun and ring) at
    the standard centre distance, z_r = z_s + 2 z_p."""
    zr = zs + 2 * zp
    tips = (
        module * (zs / 2 + 1),
        module * (zp / 2 + 1 + xp),
        module * (zr / 2 - 1),
    )
    return drawing(zs, zp, zr, module, alpha, tips, module * (zs + zp) / 2, xp)


# -- brute force: rotate sampled involute outlines in the carrier frame --------------------
#
# Planet centre at the origin, sun and ring centre at (0, -a). Angles counter-clockwise.
# Sun driving: in the carrier frame the sun turns counter-clockwise, the planet and the
# ring clockwise; t in mesh cycles (the planet turns 2 pi / z_p per cycle). The sun pushes
# the planet teeth on their counter-clockwise flanks (trailing: the planet turns clockwise)
# and the planet pushes the ring with its clockwise flanks. Each loaded flank is an array
# of points from the parametric involute x = rb (cos u + u sin u), y = rb (sin u - u cos u).

N_SAMPLES = 6001


def unwound_angle(base, r):
    """Polar angle of the point at radius r of the involute x = rb (cos u + u sin u),
    y = rb (sin u - u cos u) (unwound counter-clockwise from polar angle 0)."""
    u = np.sqrt(np.asarray(r, dtype=float) ** 2 / base**2 - 1)
    return u - np.arctan(u)


def wrap(angle, period):
    return (angle + period / 2) % period - period / 2


def rotate(x, y, angle):
    c, s = math.cos(angle), math.sin(angle)
    return c * x - s * y, s * x + c * y


class Flank:
    """A loaded flank of tooth 0 of a gear in its body frame: polar angle
    offset + hand * unwound_angle(base, r) for r in [r_from, r_to]; the teeth repeat
    every 2 pi / teeth. hand -1: the counter-clockwise flank of an external tooth."""

    def __init__(self, base, hand, offset, r_from, r_to, teeth):
        self.base, self.hand, self.offset = base, hand, offset
        self.r_from, self.r_to, self.pitch = r_from, r_to, TWO_PI / teeth

    def angle_at(self, r):
        return self.offset + self.hand * unwound_angle(self.base, r)

    def contains(self, r):
        return self.r_from <= r <= self.r_to

    def corner(self, end):
        r = self.r_from if end == "from" else self.r_to
        return r, float(self.angle_at(r))

    def outline(self):
        """The flank as sampled Cartesian points of the parametric involute."""
        u = np.linspace(
            math.sqrt((self.r_from / self.base) ** 2 - 1),
            math.sqrt((self.r_to / self.base) ** 2 - 1),
            N_SAMPLES,
        )
        x = self.base * (np.cos(u) + u * np.sin(u))
        y = self.hand * self.base * (np.sin(u) - u * np.cos(u))
        return rotate(x, y, self.offset)


class Gear:
    """A gear turning about `centre` (x, y) with body angle offset + rate * t."""

    def __init__(self, centre, rate, offset=0.0):
        self.centre, self.rate, self.offset = centre, rate, offset

    def body_angle(self, t):
        return self.offset + self.rate * t

    def to_world(self, r, angle, t):
        x, y = r * math.cos(angle), r * math.sin(angle)
        x, y = rotate(x, y, self.body_angle(t))
        return x + self.centre[0], y + self.centre[1]

    def to_body(self, x, y, t):
        x, y = rotate(x - self.centre[0], y - self.centre[1], -self.body_angle(t))
        return math.hypot(x, y), math.atan2(y, x)


def passing_time(gear, flank, point, t_from, t_to):
    """Time in [t_from, t_to] at which the sampled outline of flank 0, rotated with the
    gear, crosses `point` (x, y): bisection on the angle between the outline (interpolated
    at the point's radius) and the point."""
    bx, by = flank.outline()
    radius = np.hypot(bx, by)

    def offset(t):
        x, y = rotate(bx, by, gear.body_angle(t))
        x, y = x + gear.centre[0], y + gear.centre[1]
        r_point = math.hypot(point[0] - gear.centre[0], point[1] - gear.centre[1])
        angles = np.unwrap(np.arctan2(y - gear.centre[1], x - gear.centre[0]))
        angle = np.interp(r_point, radius, angles)
        target = math.atan2(point[1] - gear.centre[1], point[0] - gear.centre[0])
        return wrap(angle - target, TWO_PI)

    grid = np.linspace(t_from, t_to, 401)
    values = np.array([offset(t) for t in grid])
    # a sign change through zero (not the jump by 2 pi where the wrap turns over)
    i = next(
        k
        for k in range(grid.size - 1)
        if values[k] * values[k + 1] <= 0 and abs(values[k] - values[k + 1]) < math.pi
    )
    lo, hi = grid[i], grid[i + 1]
    for _ in range(60):
        mid = (lo + hi) / 2
        if offset(lo) * offset(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return (lo + hi) / 2


def touch_time(gap, t_from, t_to):
    """Time of the touch (minimum, expected 0) of the gap [rad] of a tooth corner ahead of
    the mating loaded flanks: grid search, then golden section."""
    grid = np.linspace(t_from, t_to, 3001)
    values = np.array([gap(t) for t in grid])
    k = int(np.argmin(values))
    assert np.isfinite(values[k]), "the corner never reaches the mating flank"
    lo, hi = grid[max(k - 2, 0)], grid[min(k + 2, grid.size - 1)]
    g = (math.sqrt(5) - 1) / 2
    for _ in range(80):
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        if gap(a) < gap(b):
            hi = b
        else:
            lo = a
    t = (lo + hi) / 2
    # a touch, not a crossing: the gap opens on both sides
    return t, gap(t), min(gap(t - 1e-3), gap(t + 1e-3))


def brute_force_timing(d):
    """Mesh timing of `d` (keywords of sun_ring_phase, sun driving) by simulation.

    Returns sun and ring contact ratios, entries and double-contact centres [cycles] on
    a time axis with the sun-planet pitch passing of planet tooth 0 at t_s, and
    Delta = t_r - t_s, gamma = ring centre - sun centre [cycles].
    """
    zp, zs, zr, m, alpha = (
        d["planet_teeth"],
        d["sun_teeth"],
        d["ring_teeth"],
        d["module"],
        d["pressure_angle"],
    )
    rb_p, rb_s, rb_r = d["planet_base_radius"], d["sun_base_radius"], d["ring_base_radius"]
    ra_p, ra_s, ra_r = d["planet_tip_radius"], d["sun_tip_radius"], d["ring_tip_radius"]
    a_ws, a_wr = d["sun_pressure_angle"], d["ring_pressure_angle"]
    centre = (rb_s + rb_p) / math.cos(a_ws)
    assert centre == pytest.approx((rb_r - rb_p) / math.cos(a_wr), rel=1e-9)
    r_ws, r_wr = rb_p / math.cos(a_ws), rb_p / math.cos(a_wr)

    # Planet tooth 0 centred on body angle 0, its thickness set on the reference circle:
    # the counter-clockwise (trailing) flank narrows outwards, the clockwise one mirrors it.
    r_ref = zp * m / 2
    half = m * (math.pi / 2 + 2 * d["planet_profile_shift"] * math.tan(alpha)) / (2 * r_ref)
    b = half + float(unwound_angle(rb_p, r_ref))  # the flank passes +half at r_ref
    trailing = Flank(rb_p, -1, b, rb_p, ra_p, zp)
    leading = Flank(rb_p, +1, -b, rb_p, ra_p, zp)
    planet = Gear((0.0, 0.0), -TWO_PI / zp)

    # Pitch points: P_s towards the sun, P_r opposite. Pitch passings of tooth 0.
    p_s, p_r = (0.0, -r_ws), (0.0, r_wr)
    t_s = passing_time(planet, trailing, p_s, -0.5, zp + 0.5)
    t_r = passing_time(planet, leading, p_r, t_s, t_s + zp)

    # Sun: counter-clockwise flank of its tooth 0, placed to pass P_s at t_s (conjugacy).
    sun = Gear((0.0, -centre), TWO_PI / zs)
    sun_flank = Flank(rb_s, -1, 0.0, rb_s, ra_s, zs)
    r_ps, angle_ps = sun.to_body(p_s[0], p_s[1], t_s)
    sun.offset = float(wrap(angle_ps - sun_flank.angle_at(r_ps), TWO_PI))
    # Ring: the clockwise side of its tooth space 0 (ring material clockwise of it), from
    # the ring tip out to a root 2.5 modules deeper; placed to pass P_r at t_r.
    ring = Gear((0.0, -centre), -TWO_PI / zr)
    ring_flank = Flank(rb_r, +1, 0.0, ra_r, ra_r + 2.5 * m, zr)
    r_pr, angle_pr = ring.to_body(p_r[0], p_r[1], t_r)
    ring.offset = float(wrap(angle_pr - ring_flank.angle_at(r_pr), TWO_PI))

    def gap(corner_gear, corner, flank_gear, flank, sign):
        r0, a0 = corner

        def value(t):
            x, y = corner_gear.to_world(r0, a0, t)
            r, angle = flank_gear.to_body(x, y, t)
            if not flank.contains(r):
                return math.inf
            # ahead of the nearest loaded flank, in [-pitch / 4, 3 pitch / 4)
            ahead = sign * (angle - flank.angle_at(r)) + flank.pitch / 4
            return float(ahead % flank.pitch - flank.pitch / 4)

        return value

    events = {
        # sun mesh enters when the planet tip touches the sun flank, leaves at the sun tip
        "sun_in": gap(planet, trailing.corner("to"), sun, sun_flank, +1),
        "sun_out": gap(sun, sun_flank.corner("to"), planet, trailing, +1),
        # ring mesh enters when the ring tip touches the planet flank, leaves at the planet tip
        "ring_in": gap(ring, ring_flank.corner("from"), planet, leading, -1),
        "ring_out": gap(planet, leading.corner("to"), ring, ring_flank, +1),
    }
    times = {}
    for name, fn in events.items():
        around = t_s if name.startswith("sun") else t_r
        t, at_touch, beside = touch_time(fn, around - 1.6, around + 1.6)
        # conjugate involutes: the corner touches the mating flank and does not cut it
        assert abs(at_touch) < 1e-9, (name, at_touch)
        assert beside > 0, (name, beside)
        times[name] = t
    out = {"delta": t_r - t_s}
    for mesh, pitch_time in (("sun", t_s), ("ring", t_r)):
        t_in, t_out = times[f"{mesh}_in"], times[f"{mesh}_out"]
        ratio = 1 + (t_out - t_in) % 1.0  # pairs of 1 < contact ratio < 2
        out[f"{mesh}_contact_ratio"] = ratio
        out[f"{mesh}_entry"] = (t_in - t_s) % 1.0  # from the sun pitch passing
        out[f"{mesh}_centre"] = (t_in + (ratio - 1) / 2 - t_s) % 1.0
        out[f"{mesh}_approach"] = pitch_time - t_in  # this tooth's own entry to pitch
    out["gamma"] = (out["ring_centre"] - out["sun_centre"]) % 1.0
    return out


M1 = 25.4e-3 / 9  # system 1: diametral pitch 9 (presets.py)
TIPS1 = (82.8e-3 / 2, 103e-3 / 2, 267e-3 / 2)  # Table 1
M2 = 5.35e-3
TIPS2 = (225e-3 / 2, 187e-3 / 2, 557e-3 / 2)

BRUTE_FORCE_CASES = {
    "standard, even planet": standard(24, 30, 2e-3, 20 * DEG),
    "standard, odd planet": standard(24, 31, 2e-3, 20 * DEG),
    "shifted planet, even": standard(21, 28, 3e-3, 22.5 * DEG, xp=0.35),
    # system 2 of Table 1 (standard, odd planet)
    "bahk2013-2": drawing(40, 33, 106, M2, 25 * DEG, TIPS2, M2 * 73 / 2),
    # system 1 at the centre distance of its Fig. 2 contact (below): operating pressure
    # angles 25.8 / 23.8 deg, shifted planet, even planet
    "bahk2013-1 at 86.66 mm": drawing(27, 34, 96, M1, 25 * DEG, TIPS1, 86.6614e-3, xp=0.248),
}


@pytest.mark.parametrize("case", list(BRUTE_FORCE_CASES))
def test_closed_form_matches_the_rotating_outlines(case):
    d = BRUTE_FORCE_CASES[case]
    sim = brute_force_timing(d)
    geo = geometric_timing(TimingInputs(**d))
    tol = 5e-6  # cycles; measured agreement 1e-9 (pitch passings) to 6e-7 (touches)
    assert cycle_distance(geo.pitch_delay, sim["delta"]) < tol
    assert geo.sun_contact_ratio == pytest.approx(sim["sun_contact_ratio"], abs=tol)
    assert geo.ring_contact_ratio == pytest.approx(sim["ring_contact_ratio"], abs=tol)
    assert geo.approach == pytest.approx((sim["sun_approach"], sim["ring_approach"]), abs=tol)
    assert cycle_distance(geo.sun_contact_start, sim["sun_entry"]) < tol
    assert cycle_distance(geo.ring_contact_start, sim["ring_entry"]) < tol
    assert cycle_distance(geo.gamma_sr / TWO_PI, sim["gamma"]) < tol
    assert cycle_distance(sun_ring_phase(**d) / TWO_PI, sim["gamma"]) < tol
    assert cycle_distance(sun_contact_start_from_geometry(**d), sim["sun_entry"]) < tol


def test_contact_ratios_agree_with_geometry_module():
    d = BRUTE_FORCE_CASES["bahk2013-2"]
    geo = geometric_timing(TimingInputs(**d))
    rb_s, rb_p, rb_r = d["sun_base_radius"], d["planet_base_radius"], d["ring_base_radius"]
    ra_s, ra_p, ra_r = d["sun_tip_radius"], d["planet_tip_radius"], d["ring_tip_radius"]
    assert geo.sun_contact_ratio == pytest.approx(
        external_contact_ratio(rb_s, ra_s, rb_p, ra_p, 40, d["sun_pressure_angle"]), rel=1e-12
    )
    assert geo.ring_contact_ratio == pytest.approx(
        internal_contact_ratio(rb_p, ra_p, rb_r, ra_r, 106, d["ring_pressure_angle"]), rel=1e-12
    )
    s = preset("bahk2013-2")  # same involute geometry as the preset's contact ratios
    assert geo.sun_contact_ratio == pytest.approx(s.sun_contact_ratio, rel=1e-6)
    assert geo.ring_contact_ratio == pytest.approx(s.ring_contact_ratio, rel=1e-6)


# -- parity and whole pairs of teeth -----------------------------------------------------


def symmetric_paths(zp, module=2e-3, alpha=20 * DEG, addendum=1.0):
    """Standard teeth at standard centre distance with every tip chosen so that the path
    from each tip to the pitch point is the same length in both meshes (identical,
    symmetric paths): gamma_sr is then the pitch-point delay alone."""
    zs = 2 * zp  # any: the sun and ring tooth counts do not enter
    zr = zs + 2 * zp
    rb = {z: z * module * math.cos(alpha) / 2 for z in (zs, zp, zr)}
    ra_p = module * (zp / 2 + addendum)
    length = math.sqrt(ra_p**2 - rb[zp] ** 2) - rb[zp] * math.tan(alpha)
    ra_s = math.hypot(rb[zs], rb[zs] * math.tan(alpha) + length)
    ra_r = math.hypot(rb[zr], rb[zr] * math.tan(alpha) - length)
    return drawing(zs, zp, zr, module, alpha, (ra_s, ra_p, ra_r), module * (zs + zp) / 2)


@pytest.mark.parametrize("zp", range(17, 42))
def test_standard_teeth_and_identical_paths_give_half_a_cycle_for_even_planets(zp):
    geo = geometric_timing(TimingInputs(**symmetric_paths(zp)))
    assert geo.approach == pytest.approx(geo.recess, rel=1e-9)  # the paths are symmetric
    expected = 0.5 if zp % 2 == 0 else 0.0
    assert cycle_distance(geo.gamma_sr / TWO_PI, expected) < 1e-12
    assert cycle_distance(geo.pitch_delay, expected) < 1e-12


@pytest.mark.parametrize("zp", [22, 23])
def test_parity_by_brute_force(zp):
    """The half cycle comes from the outlines, not from the closed form."""
    sim = brute_force_timing(symmetric_paths(zp))
    expected = 0.5 if zp % 2 == 0 else 0.0
    assert cycle_distance(sim["delta"], expected) < 5e-6
    assert cycle_distance(sim["gamma"], expected) < 5e-6


def paths_in_cycles(zp, approach, recess, thickness, module=2e-3, operating=27 * DEG):
    """Drawing of a planet of zp teeth (25 deg rack) at one operating pressure angle in
    both meshes, with the given sun approach / recess and ring approach [cycles] and the
    planet thickness as fractions s / p of its pitch on the (common) pitch circle. The
    planet tip sets both the sun approach and the ring recess, equal at equal angles."""
    rb_p = zp * module * math.cos(25 * DEG) / 2
    pb = TWO_PI * rb_p / zp
    zs, zr = 2 * zp + 1, 4 * zp + 3
    rb_s, rb_r = rb_p * zs / zp, rb_p * zr / zp
    tan_w = math.tan(operating)
    pitch = TWO_PI * rb_p / math.cos(operating) / zp
    return dict(
        planet_teeth=zp,
        planet_base_radius=rb_p,
        planet_tip_radius=math.hypot(rb_p, rb_p * tan_w + approach[0] * pb),
        sun_base_radius=rb_s,
        sun_tip_radius=math.hypot(rb_s, rb_s * tan_w + recess * pb),
        ring_base_radius=rb_r,
        ring_tip_radius=math.hypot(rb_r, rb_r * tan_w - approach[1] * pb),
        sun_pressure_angle=operating,
        ring_pressure_angle=operating,
        planet_thickness_sun=thickness[0] * pitch,
        planet_thickness_ring=thickness[1] * pitch,
        sun_teeth=zs,
        ring_teeth=zr,
    )


@pytest.mark.parametrize("thickness", [(0.5, 0.5), (0.47, 0.52), (0.55, 0.41)])
def test_whole_pairs_of_teeth_leave_the_phase_unchanged(thickness):
    """Delta = z_p / 2 - (s_ws / p_ws + s_wr / p_wr) / 2: two more teeth at the same
    relative thickness s / p and the same paths in cycles change nothing; one more tooth
    moves the phase by half a cycle. (At a fixed profile shift s / p itself changes with
    z_p where alpha_w != alpha, so the invariance holds at fixed s / p.)"""
    phase = {}
    for zp in (30, 31, 32, 36, 50):
        geo = geometric_timing(TimingInputs(**paths_in_cycles(zp, (0.8, 0.6), 0.75, thickness)))
        assert geo.approach == pytest.approx((0.8, 0.6), rel=1e-9)
        assert geo.recess == pytest.approx((0.75, 0.8), rel=1e-9)
        phase[zp] = geo.gamma_sr / TWO_PI
    for zp in (32, 36, 50):
        assert cycle_distance(phase[zp], phase[30]) < 1e-12
    assert cycle_distance(phase[31], phase[30] + 0.5) < 1e-12


def test_pitch_point_delay_of_standard_teeth():
    for zp in range(15, 60):
        rb = zp * 2e-3 * math.cos(20 * DEG) / 2
        pitch = TWO_PI * rb / math.cos(20 * DEG) / zp
        delay = pitch_point_delay(
            zp,
            planet_base_radius=rb,
            sun_pressure_angle=20 * DEG,
            ring_pressure_angle=20 * DEG,
            planet_thickness_sun=pitch / 2,
            planet_thickness_ring=pitch / 2,
        )
        assert delay == pytest.approx((zp - 1) / 2 % 1.0, abs=1e-12)


# -- torque direction, stated contact ratios, validation ------------------------------------


@pytest.mark.parametrize("case", list(BRUTE_FORCE_CASES))
def test_reversed_torque_is_the_mirror_image_run_backwards(case):
    d = BRUTE_FORCE_CASES[case]
    forward = geometric_timing(TimingInputs(**d))
    backward = geometric_timing(TimingInputs(**d, sun_drives=False))
    assert cycle_distance(backward.gamma_sr / TWO_PI, -forward.gamma_sr / TWO_PI) < 1e-12
    assert backward.approach == pytest.approx(forward.recess, rel=1e-12)


def test_stated_contact_ratio_keeps_the_centres():
    d = BRUTE_FORCE_CASES["bahk2013-2"]
    geo = geometric_timing(TimingInputs(**d))
    stated = geometric_timing(TimingInputs(**d, sun_contact_ratio=1.4, ring_contact_ratio=1.7))
    assert stated.sun_contact_ratio == pytest.approx(1.4)
    assert stated.ring_contact_ratio == pytest.approx(1.7)
    assert stated.gamma_sr == pytest.approx(geo.gamma_sr, abs=1e-12)
    # shorter contact: the pair enters later by half the difference
    shift = (geo.sun_contact_ratio - 1.4) / 2
    assert cycle_distance(stated.sun_contact_start, geo.sun_contact_start + shift) < 1e-12


def test_thickness_moves_with_the_involute_function():
    # s(r) of a standard tooth at the reference circle is half the pitch ...
    z, m, alpha = 30, 2e-3, 20 * DEG
    assert tooth_thickness(z, m, alpha, 0.0, z * m / 2) == pytest.approx(math.pi * m / 2)
    # ... and vanishes at the pointed tip radius, where inv(alpha_r) = pi / 2z + inv(alpha)
    target = math.pi / (2 * z) + math.tan(alpha) - alpha
    lo, hi = 0.0, 1.5
    for _ in range(80):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if math.tan(mid) - mid < target else (lo, mid)
    pointed = z * m * math.cos(alpha) / 2 / math.cos(lo)
    assert tooth_thickness(z, m, alpha, 0.0, pointed) == pytest.approx(0.0, abs=1e-12)


def test_invalid_drawings_are_refused():
    d = BRUTE_FORCE_CASES["standard, even planet"]
    with pytest.raises(ValueError, match="contact ratio"):
        geometric_timing(
            TimingInputs(**{**d, "planet_tip_radius": d["planet_base_radius"] * 1.001})
        )
    with pytest.raises(ValueError, match="base radius"):
        geometric_timing(TimingInputs(**{**d, "sun_base_radius": d["sun_base_radius"] * 1.01}))
    with pytest.raises(ValueError, match="interference"):
        contact_path(
            "sun",
            planet_teeth=30,
            planet_base_radius=d["planet_base_radius"],
            planet_tip_radius=d["planet_base_radius"] * 1.6,
            mating_base_radius=d["sun_base_radius"],
            mating_tip_radius=d["sun_tip_radius"],
            pressure_angle=d["sun_pressure_angle"],
        )
    with pytest.raises(ValueError, match="thickness"):
        geometric_timing(
            TimingInputs(**d, planet_thickness_sun=1e-3)
        )  # one of the two thicknesses
    with pytest.raises(ValueError, match="circular pitch"):
        geometric_timing(TimingInputs(**d, planet_thickness_sun=7e-3, planet_thickness_ring=3e-3))


# -- the presets (Table 2, FE) ----------------------------------------------------------
#
# Tolerance 0.08 cycles on gamma_sr. The presets' gamma_sr is the difference of the
# double-contact centres that the first harmonics of the FE stiffness (Table 2) imply,
# under load: the loaded contact overruns the rigid one by about 0.1 cycle at its ends
# (Bahk & Parker 2013, Sec. 2.1: 0.765 -> 0.87), and the first-harmonic phase marks the
# centre of the double-contact zone only for a pair stiffness symmetric along the path.
# Measured: system 2 (40/33/106, standard, odd planet) -0.0701 cycles from the geometry
# against -0.0134 from Table 2, 0.057 apart (sun centre 0.524 vs 0.496 and ring centre
# 0.454 vs 0.483 cycles after the sun pitch passing); system 1 (below) 0.043 to 0.055
# apart. The presets do check the parity term (without z_p / 2 system 2 would be 0.44
# off, without the tooth thickness both about 0.5), but hardly the sense of motion: run
# backwards both would be 0.083 off. The sense is checked by the brute force above.
PRESET_TOLERANCE = 0.08


def fig2_centre_distance():
    """System 1: 27 + 2 x 34 = 95, not 96, so the centre distance is not standard, and
    Table 1 gives no profile shifts. The centre distance that gives the preset's sun-planet
    contact ratio (Fig. 2: 1.58) with the Table 1 tips: 86.66 mm (25.8 deg sun-planet,
    23.8 deg ring-planet). Table 1 taken literally (25 deg in both meshes, impossible with
    a common centre distance here) gives gamma_sr = -0.31 cycles, and the shifts of the
    system file (x_p 0.248, 87.64 mm, sun contact ratio 1.31 against Fig. 2's 1.58) -0.40:
    both contradict Fig. 2, whose contact this centre distance reproduces (next test)."""
    target = preset("bahk2013-1").sun_contact_ratio
    lo, hi = 86.1e-3, 87.4e-3  # between the two standard centre distances
    for _ in range(80):
        mid = (lo + hi) / 2
        ratio = geometric_timing(
            TimingInputs(**drawing(27, 34, 96, M1, 25 * DEG, TIPS1, mid))
        ).sun_contact_ratio
        lo, hi = (mid, hi) if ratio > target else (lo, mid)
    return (lo + hi) / 2


def test_bahk2013_2_phase_matches_table_2():
    s = preset("bahk2013-2")
    d = drawing(40, 33, 106, M2, 25 * DEG, TIPS2, M2 * 73 / 2)
    gamma = sun_ring_phase(**d)
    assert abs(cycles(gamma) - cycles(s.gamma_sr)) < PRESET_TOLERANCE
    assert abs(cycles(gamma) - (-0.0701)) < 5e-4  # the measured value quoted above
    # the preset's own contact ratios are these involute ones: the same phase with them
    assert sun_ring_phase(
        **d, sun_contact_ratio=s.sun_contact_ratio, ring_contact_ratio=s.ring_contact_ratio
    ) == pytest.approx(gamma, abs=1e-9)
    # pitch point at t = 0: the geometric entry 0.272 against 0.245 from Table 2
    assert cycle_distance(sun_contact_start_from_geometry(**d), s.sun_contact_start) < 0.03


def test_bahk2013_1_fig2_contact_starts_and_ends_as_the_involute_one():
    """With the Fig. 2 centre distance the rigid contact splits about the pitch point as
    Fig. 2 does (entry 0.815 cycles before the origin, exit 0.765 after): the origin of
    Fig. 2 is the sun-planet pitch passing, the origin of sun_contact_start_from_geometry."""
    a = fig2_centre_distance()
    assert a == pytest.approx(86.66e-3, abs=0.01e-3)
    d = drawing(27, 34, 96, M1, 25 * DEG, TIPS1, a)
    geo = geometric_timing(TimingInputs(**d))
    assert d["sun_pressure_angle"] / DEG == pytest.approx(25.82, abs=0.01)
    assert geo.sun_contact_start == pytest.approx(
        preset("bahk2013-1").sun_contact_start, abs=0.005
    )
    assert geo.recess[0] == pytest.approx(0.765, abs=0.005)


@pytest.mark.parametrize(
    "planet_shift, measured",
    [
        # no profile shift, as Table 1 states none (the rule used for system 2): 0.043 off
        (0.0, -0.0628),
        # the sun's shift from its tip diameter (0.169), the planet's from a sun-planet mesh
        # without backlash at 86.66 mm (x_s + x_p = 0.210): 0.055 off. The planet's tip
        # diameter alone would say x_p = 0.248, which at 86.66 mm leaves no room for the sun
        # (-0.136, 0.116 off): the planet's thickness is the weak point of this check.
        (0.0407, -0.0749),
    ],
)
def test_bahk2013_1_phase_matches_table_2(planet_shift, measured):
    s = preset("bahk2013-1")
    d = drawing(27, 34, 96, M1, 25 * DEG, TIPS1, fig2_centre_distance(), xp=planet_shift)
    gamma = sun_ring_phase(**d, sun_contact_ratio=s.sun_contact_ratio)
    assert abs(cycles(gamma) - measured) < 5e-4
    assert abs(cycles(gamma) - cycles(s.gamma_sr)) < PRESET_TOLERANCE
