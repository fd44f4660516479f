"""Contact tables of every tooth pair (survey.gears.contact) against a pair schedule
counted by hand.

The system: Bahk & Parker's system 1 (27 / 96 teeth, three planets 120 deg apart) with
its mesh timing set to round numbers, so the schedule can be counted on paper:

- sun-planet mesh: contact ratio 1.6, a pair enters at t = 0.1 (+ any integer) and stays
  1.6 cycles, so two pairs are in contact for t in [0.1, 0.7) and one otherwise;
- ring-planet mesh: contact ratio 1.5, double-contact centre gamma_sr / 2 pi = 0.35
  cycles behind the sun's (0.1 + 0.3 = 0.4), at 0.75: entry 0.75 - 0.25 = 0.5, two pairs
  for t in [0.5, 1) and one in [0, 0.5);
- planet delays: z_s psi_n / 2 pi = 27 n / 3 = 9 n and z_r psi_n / 2 pi = 32 n, integers,
  so the three planets mesh in phase.

The constant model shares the mean mesh stiffness equally among the pairs in contact.
Phases are sampled at (j + 1/2) / 20, off every entry and exit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from survey.gears import preset
from survey.gears.contact import (
    contact_tables_at,
    jump_instants,
    mesh_forces,
    mesh_jump_instants,
    pair_values,
)
from survey.gears.matrices import lumped_model

SYSTEM = preset("bahk2013-1").replace(
    sun_contact_ratio=1.6,
    sun_contact_start=0.1,
    ring_contact_ratio=1.5,
    gamma_sr=2 * math.pi * 0.35,
)
PHASES = (np.arange(20) + 0.5) / 20
# pairs in contact at PHASES, counted from the schedule in the module notes
SUN_PAIRS = [1, 1] + [2] * 12 + [1] * 6  # 0.025, 0.075 | 0.125 .. 0.675 | 0.725 ..
RING_PAIRS = [1] * 10 + [2] * 10  # 0.025 .. 0.475 | 0.525 .. 0.975
MEAN = {"sun": SYSTEM.sun_planet_stiffness, "ring": SYSTEM.ring_planet_stiffness}


@pytest.fixture(scope="module")
def tables():
    return contact_tables_at(SYSTEM, lumped_model(SYSTEM), "constant", PHASES)


def test_pairs_in_contact_follow_the_hand_counted_schedule(tables):
    n = SYSTEM.n_planets
    assert tables.stiffness.shape == (2 * n, PHASES.size, 2)  # at most two pairs at once
    for rows, pairs, mesh in (
        (slice(0, n), SUN_PAIRS, "sun"),
        (slice(n, 2 * n), RING_PAIRS, "ring"),
    ):
        in_contact = (tables.stiffness[rows] > 0).sum(axis=2)
        np.testing.assert_array_equal(in_contact, np.broadcast_to(pairs, in_contact.shape))
        # the pairs in contact share the mean mesh stiffness equally
        share = MEAN[mesh] / np.array(pairs, dtype=float)
        for planet in tables.stiffness[rows]:
            np.testing.assert_allclose(planet.max(axis=1), share, rtol=1e-15)
            np.testing.assert_allclose(planet.sum(axis=1), MEAN[mesh], rtol=1e-15)


def test_without_relief_no_pair_has_one(tables):
    assert SYSTEM.sun_tpm_amount == 0 and SYSTEM.ring_tpm_amount == 0
    assert np.all(tables.relief == 0)


def test_mesh_vectors_are_planet_ns_sun_then_ring_connection_vectors(tables):
    model = lumped_model(SYSTEM)
    np.testing.assert_array_equal(
        tables.mesh_vectors, np.vstack([model.sun_mesh, model.ring_mesh])
    )


def test_entries_and_exits_are_the_jump_instants():
    # sun: entry 0.1, exit 0.1 + 1.6 = 1.7 -> 0.7; ring: entry 0.5, exit 2.0 -> 0.0
    np.testing.assert_allclose(jump_instants(SYSTEM, "sun"), [0.1, 0.7], atol=1e-12)
    np.testing.assert_allclose(jump_instants(SYSTEM, "ring"), [0.0, 0.5], atol=1e-12)
    # planets in phase: no further instants
    np.testing.assert_allclose(mesh_jump_instants(SYSTEM), [0.0, 0.1, 0.5, 0.7], atol=1e-12)


@pytest.mark.parametrize(
    ("mesh", "instant", "before", "after"),
    [("sun", 0.1, 1, 2), ("sun", 0.7, 2, 1), ("ring", 0.5, 1, 2)],
)
def test_one_sided_limits_at_a_jump_count_the_pairs_on_each_side(mesh, instant, before, after):
    # the left limit (side -1) still has the pair that leaves, the right (+1) the one
    # that enters: `contact.LIMIT` cycles to that side
    k, _ = pair_values(SYSTEM, mesh, "constant", np.array([instant, instant]), 2, side=[-1, 1])
    assert list((k > 0).sum(axis=1)) == [before, after]


def test_mesh_force_is_the_mesh_stiffness_times_the_stretch_and_zero_when_it_opens(tables):
    # Without relief sum_b k_b max(b . x, 0) = k_mean max(b . x, 0): the shares add up to
    # the mesh stiffness, and a mesh whose stretch is negative has lost contact.
    rng = np.random.default_rng(7)
    x = rng.normal(scale=1e-6, size=(PHASES.size, tables.mesh_vectors.shape[1]))
    stretch = x @ tables.mesh_vectors.T
    n = SYSTEM.n_planets
    mean = np.array([MEAN["sun"]] * n + [MEAN["ring"]] * n)
    expected = mean * np.maximum(stretch, 0.0)
    assert np.any(stretch < 0) and np.any(stretch > 0)
    np.testing.assert_allclose(
        mesh_forces(tables, x), expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max()
    )
