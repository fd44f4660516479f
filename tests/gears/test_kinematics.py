"""Operating conditions in user units: input speed in rpm -> mesh frequency (Willis)
for every choice of input and fixed member, and the time-domain sweep along it."""

import itertools
import math

import numpy as np
import pytest

from survey.engine.methods import METHODS
from survey.errors import SpecError
from survey.gears import preset
from survey.gears.kinematics import (
    MEMBERS,
    carrier_speed,
    input_speed,
    member_speeds,
    mesh_frequency,
    sun_torque,
)
from survey.gears.units import to_si
from survey.spec.model import parse_spec

PAIRS = [(i, f) for i, f in itertools.permutations(MEMBERS, 2)]


@pytest.mark.parametrize("system_name", ["bahk2013-1", "bahk2013-2"])
@pytest.mark.parametrize("driven, held", PAIRS)
def test_rpm_round_trip_and_willis(system_name, driven, held):
    """'3000 rpm' -> rad/s -> mesh frequency -> input speed within 1e-12 relative, and
    the speeds obey what defines them: the held member at rest, the input at its speed,
    Willis' ratio (w_s - w_c) / (w_r - w_c) = -z_r / z_s, and the mesh frequency equal to
    both tooth passing rates in the carrier frame."""
    s = preset(system_name)
    rpm = np.array([300.0, 3000.0, 12345.6])
    speed = np.array([to_si(f"{n} rpm", "rad/s")[0] for n in rpm])
    assert speed == pytest.approx(rpm * 2 * math.pi / 60, rel=1e-15)
    f = mesh_frequency(s, speed, driven, held)
    back = input_speed(s, f, driven, held)
    assert np.all(np.abs(back - speed) <= 1e-12 * speed)
    assert np.all(np.abs(back * 60 / (2 * math.pi) - rpm) <= 1e-12 * rpm)
    w = member_speeds(s, speed, driven, held)
    assert np.all(w[held] == 0) and np.all(w[driven] == speed)
    relative_sun, relative_ring = w["sun"] - w["carrier"], w["ring"] - w["carrier"]
    assert relative_sun == pytest.approx(-s.ring_teeth / s.sun_teeth * relative_ring, rel=1e-12)
    assert f == pytest.approx(s.sun_teeth * np.abs(relative_sun) / (2 * math.pi), rel=1e-12)
    assert f == pytest.approx(s.ring_teeth * np.abs(relative_ring) / (2 * math.pi), rel=1e-12)
    # the rotating-frame terms use the carrier speed of the same kinematics
    assert carrier_speed(s, f, held) == pytest.approx(np.abs(w["carrier"]), rel=1e-12, abs=0)


def test_textbook_ratio_sun_input_ring_held():
    """Sun driven, ring held: f_mesh = z_s z_r / (z_s + z_r) n / 60 (n in rpm)."""
    s = preset("bahk2013-1")
    expected = s.sun_teeth * s.ring_teeth / (s.sun_teeth + s.ring_teeth) * 3000 / 60
    assert mesh_frequency(s, 3000 * 2 * math.pi / 60) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize("driven, held", PAIRS)
def test_input_torque_does_no_net_work(driven, held):
    """The sun torque equivalent to the input torque: with torques z_s : z_r : -(z_s + z_r)
    scaled so the input member carries the input torque, the power sums to zero (Willis)
    and the held member is the only other reaction with the output."""
    s = preset("bahk2013-1")
    t_sun = float(sun_torque(s, 100.0, driven))
    torques = {
        "sun": t_sun,
        "ring": t_sun * s.ring_teeth / s.sun_teeth,
        "carrier": -t_sun * (s.sun_teeth + s.ring_teeth) / s.sun_teeth,
    }
    assert abs(torques[driven]) == pytest.approx(100.0, rel=1e-14)
    w = member_speeds(s, 10.0, driven, held)
    assert sum(torques[m] * w[m] for m in MEMBERS) == pytest.approx(0.0, abs=1e-9)


SPEC = """name = "t"
method = "timedomain"
system = "bahk2013-1"
[parameters]
cycles = 6
record_cycles = 2
steps_per_cycle = 32
"""


def test_input_speed_sweep_equals_mesh_frequency_sweep():
    """A sweep of input speed computes exactly what the sweep of the mesh frequencies it
    maps to computes (same kernel, same order), and the coordinate says which."""
    by_speed = parse_spec(SPEC + '[grid]\ninput_speed = ["3000 rpm", "2900 rpm"]\n')
    method = METHODS["timedomain"]
    method.check(by_speed)
    coords = method.coordinates(by_speed)
    dims, frequencies, attrs = coords["mesh_frequency"]
    assert dims == ("input_speed",) and attrs["units"] == "Hz"
    by_frequency = parse_spec(
        SPEC + f"[grid]\nmesh_frequency = {[float(f) for f in frequencies]!r}\n"
    )
    a = method.compute(by_speed, {"input_speed": by_speed.grid["input_speed"]})
    b = method.compute(by_frequency, {"mesh_frequency": by_frequency.grid["mesh_frequency"]})
    for name in ("sun_rotation_rms", "sun_mesh_force_peak", "sun_dte_orders"):
        assert np.array_equal(a.outputs[name], b.outputs[name], equal_nan=True)


@pytest.mark.parametrize(
    "extra, match",
    [
        ('input_speed = "3000 m"\n', r"'input_speed' = '3000 m'.*'rad/s'"),
        ("[grid]\ninput_speed = [-1.0]\n", r"'input_speed' = -1 \[rad/s\] is out of range.*> 0"),
        ('fixed_member = "planet"\n', r"'fixed_member' = 'planet'.*sun, carrier, ring"),
        ("input_member = 3\n", r"'input_member' = 3 has the wrong type"),
    ],
)
def test_bad_operating_conditions_are_refused(extra, match):
    with pytest.raises(SpecError, match=match):
        parse_spec(SPEC + extra)


@pytest.mark.parametrize(
    "extra, match",
    [
        ('input_speed = "3000 rpm"\nfixed_member = "sun"\ninput_member = "sun"\n', "other"),
        ('input_speed = "3000 rpm"\nmesh_frequency = 1000.0\n', "both given"),
        ("", "'mesh_frequency' is missing"),
    ],
)
def test_inconsistent_operating_conditions_are_refused(extra, match):
    spec = parse_spec(SPEC + extra)
    with pytest.raises(ValueError, match=match):
        METHODS["timedomain"].check(spec)
