"""The [design] spec table (docs/spec.md): normalised to SI, the protected modes found
from a mesh-frequency range against the modal solution, and every bad value refused
with its key, the value and what was expected."""

import re
from pathlib import Path

import numpy as np
import pytest

from survey.errors import SpecError
from survey.gears import preset
from survey.gears.modes import modes
from survey.spec.design import design_problem
from survey.spec.model import parse_spec

BASE = """
name = "d"
method = "perturbation"
system = "bahk2013-1"
[parameters]
damping_ratio = 0.05
[design]
"""


def test_units_are_normalised_and_defaults_documented():
    spec = parse_spec(
        BASE
        + 'modes = [1, 2]\ntorque_range = ["0.8 kN*m", "1400 N*m"]\n'
        + 'tolerance = { amount = "2 um", start = "0.2 deg" }\nband = 3\n'
        + 'amount_bounds = ["0 um", "150 um"]\ngrid_step = "0.5 um"\n'
    )
    d = spec.design
    assert d.modes == (1, 2) and d.torques == (800.0, 1400.0)
    assert d.tolerance_amount == pytest.approx(2e-6)
    assert d.tolerance_start == pytest.approx(np.radians(0.2))
    assert d.band == pytest.approx(0.03)
    assert d.amount_bounds == pytest.approx((0.0, 150e-6))
    assert d.grid_step == pytest.approx(0.5e-6)
    # every key of the table and of its check is documented in the contract
    doc = Path(__file__).parents[2].joinpath("docs", "spec.md").read_text()
    check = ["cycles", "span", "neighbour", "segment_points"]
    for key in [*d.content(), "torque_range", "tolerance", *check]:
        if key not in ("torques", "tolerance_amount", "tolerance_start"):
            assert re.search(rf"`{key}\b", doc), key


def _resonating(rotational, lo, hi):
    """(mode, order) pairs with l x mesh frequency = natural frequency in [lo, hi] [Hz],
    orders 1-5; system 1 (27 sun teeth, 3 planets) lets every order excite them."""
    return tuple(
        (i + 1, order)
        for i, f in enumerate(rotational)
        for order in range(1, 6)
        if lo <= f / order <= hi
    )


def test_modes_from_mesh_frequency_range_are_those_resonating_in_it():
    """The protected (mode, order) pairs are those whose resonance (l x mesh frequency =
    natural frequency, orders 1-5) lies in the range, rebuilt here from the modal
    solution."""
    solution = modes(preset("bahk2013-1"), "system")
    rotational = [
        f for f, t in zip(solution.frequency, solution.types, strict=True) if t == "rotational"
    ]
    lo, hi = 1000.0, 6000.0
    expected = _resonating(rotational, lo, hi)
    assert (1, 1) in expected and (2, 1) in expected  # 1.8 and 4.9 kHz at order 1
    spec = parse_spec(BASE + 'mesh_frequency = ["1 kHz", "6 kHz"]\n')
    problem = design_problem(spec)
    assert problem.targets == expected and problem.skipped == ()
    assert problem.natural_frequencies == pytest.approx([rotational[m - 1] for m, _ in expected])
    assert problem.torques == (preset("bahk2013-1").torque,)
    # default start grid: inside the sun's active profile, ends excluded
    lo_start, hi_start = preset("bahk2013-1").relief_start_range("sun")
    assert set(problem.starts) == {"sun"}
    assert lo_start < problem.starts["sun"].min() and problem.starts["sun"].max() < hi_start


def test_ring_and_joint_relief_keys_are_normalised_with_ring_start_defaults():
    """relief = "both" designs both gears: ring bounds and starts in SI, and the default
    ring start grid inside the ring's active profile (an internal gear: its relief
    starts above its tip roll angle), computed here from the system."""
    spec = parse_spec(
        BASE + 'modes = [1, 2]\nrelief = "both"\nring_amount_bounds = ["1 um", "80 um"]\n'
        'tolerance = { start = "0.1 deg" }\n'
    )
    d = spec.design
    assert d.meshes == ("sun", "ring")
    assert d.ring_amount_bounds == pytest.approx((1e-6, 80e-6))
    assert d.bounds("sun") == pytest.approx((0.0, 200e-6))
    problem = design_problem(spec)
    lo, hi = preset("bahk2013-1").relief_start_range("ring")
    ring = problem.starts["ring"]
    assert lo + np.radians(0.1) <= ring.min() and ring.max() <= hi - np.radians(0.1) + 1e-12
    assert ring.size == 61 and problem.starts["sun"].size == 61
    one = parse_spec(BASE + 'modes = [1]\nrelief = "ring"\nring_starts = ["25 deg", "26 deg"]\n')
    assert design_problem(one).starts["ring"] == pytest.approx(np.radians([25.0, 26.0]))
    assert set(design_problem(one).starts) == {"ring"}


@pytest.mark.parametrize(
    "extra, match",
    [
        ("", r"\[design\] modes = None is missing.*mesh_frequency"),
        ('modes = [1]\nmesh_frequency = ["1 kHz", "2 kHz"]\n', r"both given"),
        ("modes = [0]\n", r"\[design\] modes = \[0\] is invalid.*>= 1"),
        ("modes = [1, 1]\n", r"distinct"),
        ('mesh_frequency = ["2 kHz", "1 kHz"]\n', r"mesh_frequency.*low < high \[Hz\]"),
        ('mesh_frequency = ["1 m", "2 kHz"]\n', r"mesh_frequency = '1 m' is invalid.*Hz"),
        ('modes = [1]\ntorque_range = ["1 kN*m"]\n', r"torque_range.*\[low, high\]"),
        ("modes = [1]\ntorques = [800, -1]\n", r"torques = \[800, -1\].*> 0"),
        ("modes = [1]\ntorques = [800]\ntorque_range = [1, 2]\n", r"not both"),
        ('modes = [1]\ntolerance = { amount = "-1 um" }\n', r"tolerance.amount.*>= 0"),
        ("modes = [1]\ntolerance = { angle = 1 }\n", r"tolerance = .*amount.*start"),
        ("modes = [1, 2]\nweights = [1]\n", r"weights = \[1\].*one weight per mode"),
        ("modes = [1]\nweights = [0]\n", r"weights = \[0\].*> 0"),
        ("modes = [1]\nband = 0\n", r"band = 0 is invalid.*percentage"),
        ("modes = [1]\nband = 150\n", r"band = 150.*<= 100"),
        (
            'modes = [1]\nrelief = "planet"\n',
            r"relief = 'planet' is invalid.*'sun', 'ring', 'both'",
        ),
        ("modes = [1]\nrelief = 1\n", r"relief = 1 is invalid"),
        (
            'modes = [1]\nring_amount_bounds = ["0 um", "50 um"]\n',
            r"ring_amount_bounds = .* does not apply to relief = 'sun'.*'both' or 'ring'",
        ),
        (
            'modes = [1]\nrelief = "ring"\nstarts = ["30 deg"]\n',
            r"starts = \['30 deg'\] does not apply to relief = 'ring'.*'both' or 'sun'",
        ),
        (
            'modes = [1]\nrelief = "ring"\namount_bounds = ["0 um", "50 um"]\n',
            r"amount_bounds = .* does not apply to relief = 'ring'",
        ),
        (
            'modes = [1]\nrelief = "both"\nring_amount_bounds = ["0 um", "2 mm"]\n',
            r"ring_amount_bounds.*<= 1000 um",
        ),
        (
            'modes = [1]\nrelief = "both"\ntolerance = { amount = "5 um" }\n'
            'ring_amount_bounds = ["0 um", "4 um"]\n',
            r"ring_amount_bounds = .*above the amount tolerance",
        ),
        ('modes = [1]\nrelief = "ring"\nring_starts = 3\n', r"ring_starts = 3 is invalid"),
        (
            'modes = [1]\nrelief = "both"\nring_amount_bounds = ["0 um", "5 um"]\n'
            'grid_step = "10 um"\n',
            r"grid_step = '10 um'.*within the amount bounds",
        ),
        ('modes = [1]\nobjective = "noise"\n', r"objective = 'noise' is unknown"),
        ('modes = [1]\namount_bounds = ["0 um", "2 mm"]\n', r"amount_bounds.*<= 1000 um"),
        ('modes = [1]\ngrid_step = "0 um"\n', r"grid_step = '0 um'.*> 0"),
        ("modes = [1]\ncolour = 1\n", r"\[design\] colour = 1 is unknown"),
        ("modes = [1]\n[design.check]\ncycles = 10\nrecord_cycles = 20\n", r"record_cycles"),
        ("modes = [1]\n[design.check]\npoints = 2\n", r"check.points = 2.*>= 3"),
        ("modes = [1]\n[design.check]\nwidth = 2\n", r"check.width = 2 is unknown"),
        ("modes = [1]\n[design.check]\nsegment_points = 0\n", r"check.segment_points = 0.*>= 1"),
        ("modes = [1]\nmesh_orders = [0]\n", r"mesh_orders = \[0\] is invalid.*orders 1 to 5"),
        ("modes = [1]\nmesh_orders = [2, 2]\n", r"mesh_orders = \[2, 2\].*distinct"),
        ("modes = [1]\nmesh_orders = [6]\n", r"mesh_orders = \[6\].*1 to 5"),
        ('modes = [1]\n[design.check]\nrefine = "yes"\n', r"check.refine = 'yes'.*true or false"),
        ('modes = [1]\n[design.check]\nrefine_tolerance = "0 um"\n', r"refine_tolerance.*> 0"),
        ("modes = [1]\n[design.check]\nrefine_evaluations = 2\n", r"refine_evaluations.*>= 3"),
    ],
)
def test_bad_design_values_name_key_value_and_expectation(extra, match):
    with pytest.raises(SpecError, match=match):
        parse_spec(BASE + extra)


@pytest.mark.parametrize(
    "extra, match",
    [
        ("modes = [9]\n", r"modes = \[9\] is out of range: expected mode numbers 1 to \d"),
        ('mesh_frequency = ["100 Hz", "200 Hz"]\n', r"holds no rotational mode.*Hz"),
        ('modes = [1]\nstarts = ["10 deg"]\n', r"starts = '10 deg' is off the profile"),
        (
            'modes = [1]\nrelief = "ring"\nring_starts = ["30 deg"]\n',
            r"ring_starts = '30 deg' is off the profile.*ring relief starts",
        ),
    ],
)
def test_design_against_the_system(extra, match):
    with pytest.raises(SpecError, match=match):
        design_problem(parse_spec(BASE + extra))


@pytest.mark.parametrize(
    "text, match",
    [
        (BASE.replace("perturbation", "modes") + "modes = [1]\n", r"method 'perturbation'"),
        (
            BASE.replace("[design]", "[grid]\nmode = [1, 2]\n[design]") + "modes = [1]\n",
            r"\[design\] is given with 'grid'",
        ),
    ],
)
def test_design_spec_shape(text, match):
    with pytest.raises(SpecError, match=match):
        parse_spec(text)


def test_design_changes_the_hash_and_plain_specs_keep_theirs():
    plain = parse_spec(BASE.replace("[design]\n", ""))
    one = parse_spec(BASE + "modes = [1]\n")
    two = parse_spec(BASE + "modes = [1, 2]\n")
    assert len({plain.hash, one.hash, two.hash}) == 3
    assert plain.design is None
    # segment_points enters the check settings (and the hash) only when given
    assert "segment_points" not in one.design.check
    cut = parse_spec(BASE + "modes = [1]\n[design.check]\nsegment_points = 5\n")
    assert cut.design.check["segment_points"] == 5 and cut.hash != one.hash


def test_modes_from_an_input_speed_range_follow_the_planetary_kinematics():
    """An input-speed range picks the (mode, order) pairs whose resonance lies in the
    mesh frequencies those speeds give: for system 1 (sun driven, ring held) the mesh
    frequency is z_s z_r / (z_s + z_r) times the sun speed in rev/s (Willis), so
    4000-6000 rpm span 1405-2107 Hz and hold the first rotational mode (1815 Hz) at
    order 1 and the second (4.9 kHz) at order 3."""
    ratio = 27 * 96 / (27 + 96)  # mesh cycles per sun revolution, computed here by hand
    window = (4000 / 60 * ratio, 6000 / 60 * ratio)
    solution = modes(preset("bahk2013-1"), "system")
    rotational = [
        f for f, t in zip(solution.frequency, solution.types, strict=True) if t == "rotational"
    ]
    expected = _resonating(rotational, *window)
    assert expected[:2] == ((1, 1), (2, 3))
    spec = parse_spec(BASE + 'input_speed = ["4000 rpm", "6000 rpm"]\n')
    assert spec.design.input_speed == pytest.approx((4000 * np.pi / 30, 6000 * np.pi / 30))
    assert design_problem(spec).targets == expected


@pytest.mark.parametrize(
    "extra, match",
    [
        (
            'input_speed = ["4000 rpm", "6000 rpm"]\nmodes = [1]\n',
            r"modes = \[1\] and input_speed are both given",
        ),
        (
            'input_speed = ["4000 rpm", "6000 rpm"]\ninput_member = "planet"\n',
            "input_member = 'planet'",
        ),
        (
            'input_speed = ["4000 rpm", "6000 rpm"]\nfixed_member = "sun"\ninput_member = "sun"\n',
            "fixed_member = 'sun'",
        ),
        ('input_speed = ["10 rpm", "20 rpm"]\n', "input_speed = .* holds no rotational mode"),
    ],
)
def test_bad_input_speed_ranges_are_refused(extra, match):
    with pytest.raises(SpecError, match=match):
        design_problem(parse_spec(BASE + extra))
