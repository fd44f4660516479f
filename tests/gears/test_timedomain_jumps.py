"""Stiffness and relief jumps at their exact instants in the time-domain kernel.

The case: tests/data/rectangular-3planet.toml, 28/35/98 teeth, three equally spaced
planets, rectangular stiffness on both meshes, no relief, 1000 Hz. The planets mesh
z_s / N = 28 / 3 cycles apart, so (Parker & Lin 2004) sun rotation moves at mesh
order l only where l z_s / N is an integer: orders 1, 2, 4 and 5 vanish, order 3
does not. A kernel that moves each jump to a step of its own grid breaks that
symmetry (at 128 steps per cycle orders 1, 2, 4, 5 reached 1-8 % of order 3).
"""

from pathlib import Path

import numpy as np
import pytest

from survey.gears import load_system, preset
from survey.gears.contact import LIMIT, contact_tables_at, jump_instants, mesh_jump_instants
from survey.gears.matrices import lumped_model
from survey.gears.steps import step_schedule
from survey.gears.timedomain import TimeDomainModel
from survey.gears.tpm_model2 import relief_excitation_tables_at

SYSTEM = Path(__file__).parents[1] / "data" / "rectangular-3planet.toml"
FREQUENCY = 1000.0  # Hz, below the first mode (1653 Hz): a periodic response
REFERENCE_STEPS = 4096
SETTLE, RECORD = 30, 4  # mesh cycles from the settled state, then recorded
ASYMMETRIC = [0, 1, 3, 4]  # orders 1, 2, 4, 5 (l z_s / N not an integer)


@pytest.fixture(scope="module")
def system():
    return load_system(SYSTEM).resolve().system


@pytest.fixture(scope="module")
def settled(system):
    """A state on the periodic response: 300 cycles of the 128-step kernel from the
    static state (the slowest mode decays by exp(-2 pi zeta f_1 / f_mesh) = 0.73 a
    cycle, so the start's transient is down to 1e-41 of itself)."""
    td = TimeDomainModel(system, "rectangular", steps=128)
    x, v = td.static_state(), np.zeros(len(td.labels))
    ok, _, _ = td.integrate(FREQUENCY, 300, x, v)
    assert ok
    return x, v


def _sun_harmonics(system, settled, steps, split=True, trajectory=False):
    """Complex amplitudes of sun-rotation mesh orders 1-5 [m] over RECORD cycles after
    SETTLE cycles from the settled state (the other kernel's steady state differs by
    its error, about 3e-3, whose transient SETTLE cycles cut to 1e-4 of that)."""
    td = TimeDomainModel(system, "rectangular", steps=steps, split_at_jumps=split)
    x, v = (a.copy() for a in settled)
    ok, record, path = td.integrate(
        FREQUENCY, SETTLE + RECORD, x, v, record_from=SETTLE, trajectory=trajectory
    )
    assert ok
    sums = record.harmonics[0]
    return 2.0 / record.samples * (sums[:, 0] - 1j * sums[:, 1]), td, path


@pytest.fixture(scope="module")
def reference(system, settled):
    """The 4096-step run: its order amplitudes, and those of its states sampled at the
    full steps of a 128-step kernel (every 32nd state)."""
    orders, td, path = _sun_harmonics(system, settled, REFERENCE_STEPS, trajectory=True)
    u = path[SETTLE * REFERENCE_STEPS :, td.labels.index("sun_u")]
    coarse = u[REFERENCE_STEPS // 128 - 1 :: REFERENCE_STEPS // 128]
    order = np.arange(1, 6)
    # sample i is the state at (i + 1) / 128 cycles: shift the FFT's phase origin
    spectrum = np.fft.fft(coarse)[RECORD * order] * np.exp(-2j * np.pi * order / 128)
    sampled = 2 * spectrum / coarse.size
    return orders, sampled


@pytest.mark.parametrize("steps", [256, 512])
def test_asymmetric_sun_orders_vanish(system, settled, steps):
    """Orders 1, 2, 4 and 5 below 1e-4 of order 3 (before the split: up to 2.5e-2 at 256)."""
    orders, _, _ = _sun_harmonics(system, settled, steps)
    assert np.abs(orders[ASYMMETRIC]).max() < 1e-4 * abs(orders[2])


def test_asymmetric_sun_orders_at_128_steps_are_the_sampling_of_the_exact_response(
    system, settled, reference
):
    """At 128 samples a cycle, orders 123, 126, 129 and 132 of the response (2-3e-4 of
    order 3: the jumps make the acceleration jump) alias onto orders 5, 2, 1 and 4 in
    any full-step sampling: the 4096-step run sampled at 128 steps shows the same.
    The kernel's own part, its difference from that sampling, stays below 1e-4 of
    order 3 (before the split: 1-8e-2)."""
    orders, _, _ = _sun_harmonics(system, settled, 128)
    _, sampled = reference
    assert np.abs(sampled[ASYMMETRIC]).max() > 1e-4 * abs(sampled[2])  # the aliasing is real
    assert np.abs(orders - sampled)[ASYMMETRIC].max() < 1e-4 * abs(orders[2])


def test_order_3_converges_at_fourth_order(system, settled, reference):
    """Order 3 against the 4096-step run: at 128 steps its error is the kernel's own,
    the Richardson estimate (A_128 - A_256) 16 / 15 of a fourth-order method, within
    20 % (the estimate's next-order terms); with the jumps on the step grid it is
    first order and misses the estimate by half."""
    exact = abs(reference[0][2])
    a128, a256 = (abs(_sun_harmonics(system, settled, s)[0][2]) for s in (128, 256))
    assert a128 - exact == pytest.approx((a128 - a256) * 16 / 15, rel=0.2)
    assert abs(a128 - exact) < 1e-3 * exact


def test_unsplit_kernel_breaks_the_symmetry(system, settled):
    """The check above can fail: integrated across the jumps (split_at_jumps=False),
    orders 1, 2, 4 and 5 reach over 1e-3 of order 3 at 256 steps."""
    orders, _, _ = _sun_harmonics(system, settled, 256, split=False)
    assert np.abs(orders[ASYMMETRIC]).max() > 1e-3 * abs(orders[2])


@pytest.mark.parametrize(
    "name, stiffness_model, amount",
    [("bahk2013-1", "fourier", 25.4e-6), ("rectangular-3planet", "rectangular", 0.0)],
)
def test_one_sided_limits_at_the_jumps(system, name, stiffness_model, amount):
    """At every jump instant the left and right limits are the values just before and
    after it (1e-6 cycles away: Fourier stiffness and relief change by < 1e-4 there),
    and at each mesh's own instants one pair enters or leaves."""
    s = preset(name) if name.startswith("bahk") else system
    s = s.replace(sun_tpm_amount=amount)
    model = lumped_model(s)
    instants = mesh_jump_instants(s)
    near = 1e-6
    for side in (-1, 1):
        limit = contact_tables_at(s, model, stiffness_model, instants, side)
        beside = contact_tables_at(s, model, stiffness_model, instants + side * near)
        scale = np.abs(beside.stiffness).max()
        assert np.abs(limit.stiffness - beside.stiffness).max() < 1e-4 * scale
        assert np.abs(limit.relief - beside.relief).max() <= 1e-4 * max(amount, 1e-12)
    left = contact_tables_at(s, model, stiffness_model, instants, -1)
    right = contact_tables_at(s, model, stiffness_model, instants, 1)
    pairs = (right.stiffness > 0).sum(axis=2) - (left.stiffness > 0).sum(axis=2)
    assert np.all(np.abs(pairs).sum(axis=0) >= 1)  # every instant is some mesh's jump
    assert set(np.unique(pairs)) <= {-1, 0, 1}
    own = jump_instants(s, "sun") % 1.0  # planet 1's sun mesh, row 0
    at_own = np.isin(instants, own)
    assert np.all(np.abs(pairs[0, at_own]) == 1)
    assert np.all(pairs[0, ~at_own] == 0)
    assert LIMIT < near


def test_model_2_jumps_at_the_same_instants():
    """TPM model 2's e(t) (system 1, TPM A; k(t) = sum_b k_b is continuous with Fourier
    stiffness) jumps at model 1's instants: the one-sided limits there are the values
    1e-6 cycles to each side, and between two instants k and e are continuous (the
    largest change over 1e-6 cycles is < 1e-4)."""
    s = preset("bahk2013-1").replace(sun_tpm_amount=25.4e-6)
    model = lumped_model(s)
    instants = mesh_jump_instants(s)
    near = 1e-6
    jumps = []
    for side in (-1, 1):
        limit = relief_excitation_tables_at(s, model, "fourier", instants, side)
        beside = relief_excitation_tables_at(s, model, "fourier", instants + side * near)
        assert np.abs(limit.stiffness - beside.stiffness).max() < 1e-4 * limit.stiffness.max()
        assert np.abs(limit.relief - beside.relief).max() < 1e-4 * 25.4e-6
        jumps.append(limit)
    # the relieved sun meshes jump at their own instants (the planets mesh in phase,
    # z_s / N = 9), the unrelieved ring meshes not at all (e = 0)
    step = np.abs(jumps[1].relief - jumps[0].relief)[..., 0].max(axis=0)
    sun = np.isin(instants, jump_instants(s, "sun"))
    assert np.all(step[sun] > 0.1 * 25.4e-6)
    assert np.all(step[~sun] < 1e-6 * 25.4e-6)
    after = np.roll(instants, -1) + np.r_[np.zeros(instants.size - 1), 1.0]  # next instant
    between = (instants + after) / 2
    a = relief_excitation_tables_at(s, model, "fourier", between)
    b = relief_excitation_tables_at(s, model, "fourier", between + near)
    assert np.abs(a.stiffness - b.stiffness).max() < 1e-4 * a.stiffness.max()
    assert np.abs(a.relief - b.relief).max() < 1e-4 * 25.4e-6


def test_schedule_splits_each_step_at_its_jumps(system):
    """The sub-steps of a cycle tile it; every jump is a sub-step boundary, read as the
    left limit before it and the right limit after it; a step without jumps is the
    unsplit step on the rows 2 s, 2 s + 1, 2 s + 2."""
    steps = 128
    instants = mesh_jump_instants(system)
    schedule = step_schedule(steps, instants)
    assert schedule.fractions.sum() == pytest.approx(steps, rel=1e-14)
    assert np.all(schedule.fractions > 0)
    starts = np.concatenate([[0.0], np.cumsum(schedule.fractions)[:-1]])
    phases, sides = schedule.phases, schedule.sides
    first, mid, end = schedule.rows.T
    assert phases[first] * steps == pytest.approx(starts, abs=1e-9)
    ends = (starts + schedule.fractions) % steps  # the cycle's last step ends at phase 0
    assert phases[end] * steps % steps == pytest.approx(ends, abs=1e-9)
    assert phases[mid] * steps == pytest.approx(starts + schedule.fractions / 2, abs=1e-9)
    assert np.all(sides[mid] == 0)
    boundaries = starts[1:][sides[first[1:]] == 1] / steps
    assert np.sort(boundaries) == pytest.approx(np.sort(instants), abs=1e-12)
    assert np.all(sides[end[:-1]][sides[first[1:]] == 1] == -1)
    whole = np.diff(schedule.offsets) == 1
    assert whole.sum() == steps - np.unique(np.floor(instants * steps)).size
    s = np.flatnonzero(whole)
    assert np.array_equal(
        schedule.rows[schedule.offsets[s]],
        np.stack([2 * s, 2 * s + 1, (2 * s + 2) % (2 * steps)], 1),
    )
