"""Steady-state early stop of the time-domain sweep (`steady_tolerance`).

Invariants, not numbers of the code: a point that never settles is integrated exactly
as with fixed cycles (the kernel carries no state between calls but (x, v)); a sweep
cut into chained segments equals the whole sweep bit for bit with the early stop on;
cycles_used stays within its bounds. Accuracy against fixed cycles on the Fig. 4
pipeline: benchmarks/steady_state.py (benchmarks/RESULTS.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from survey.engine.methods import METHODS
from survey.errors import SpecError
from survey.gears import preset
from survey.gears.timedomain import STEADY_CYCLES, TimeDomainModel, sweep_outputs
from survey.spec.model import parse_spec

FREQUENCIES = np.linspace(2200.0, 1900.0, 8)
CYCLES, RECORD = 40, 6


@pytest.fixture(scope="module")
def model():
    system = preset("bahk2013-1").replace(damping_ratio=0.05, sun_tpm_amount=25.4e-6)
    return TimeDomainModel(system, "fourier", steps=64)


def _same(a, b):
    for name, value in sweep_outputs(a).items():
        assert np.array_equal(value, sweep_outputs(b)[name], equal_nan=True), name
    assert np.array_equal(a.end_state, b.end_state)


def test_a_point_that_never_settles_equals_fixed_cycles(model):
    fixed = model.sweep(FREQUENCIES, CYCLES, RECORD)
    never = model.sweep(FREQUENCIES, CYCLES, RECORD, steady_tolerance=1e-300)
    assert np.all(never.cycles_used == CYCLES)
    _same(fixed, never)


def test_chained_segments_equal_the_whole_sweep_with_early_stop(model):
    whole = model.sweep(FREQUENCIES, CYCLES, RECORD, steady_tolerance=3e-4)
    first = model.sweep(FREQUENCIES[:3], CYCLES, RECORD, steady_tolerance=3e-4)
    second = model.sweep(
        FREQUENCIES[3:], CYCLES, RECORD, state=first.end_state, steady_tolerance=3e-4
    )
    joined = np.concatenate([first.rms, second.rms])
    assert np.array_equal(whole.rms, joined)
    assert np.array_equal(
        whole.cycles_used, np.concatenate([first.cycles_used, second.cycles_used])
    )
    assert np.array_equal(whole.end_state, second.end_state)


def test_cycles_used_is_bounded_and_the_early_stop_saves_cycles(model):
    early = model.sweep(FREQUENCIES, CYCLES, RECORD, steady_tolerance=1e-2)
    assert np.all(early.cycles_used >= STEADY_CYCLES + 1 + RECORD)
    assert np.all(early.cycles_used <= CYCLES)
    assert early.cycles_used.sum() < FREQUENCIES.size * CYCLES


@pytest.mark.parametrize("value", ["-1e-3", "1.0", '"x"'])
def test_bad_steady_tolerance_is_refused(value):
    with pytest.raises(SpecError, match="steady_tolerance"):
        parse_spec(
            'name = "t"\nmethod = "timedomain"\nsystem = "bahk2013-1"\n'
            f"[parameters]\nsteady_tolerance = {value}\nmesh_frequency = 1000.0\n"
        )


def test_steady_tolerance_is_not_an_axis():
    spec = parse_spec(
        'name = "t"\nmethod = "timedomain"\nsystem = "bahk2013-1"\n'
        "[parameters]\nmesh_frequency = 1000.0\n[grid]\nsteady_tolerance = [0.0, 1e-3]\n"
    )
    with pytest.raises(ValueError, match="'steady_tolerance' cannot be a survey axis"):
        METHODS["timedomain"].check(spec)
