"""The methods' base on hand-built cases: the group loop's grouping of a block's
points (one GearSystem per system, the vectorised axes in one call), a failing group
and invalid points, progress, and the waveforms' expansion into per-mesh outputs."""

from __future__ import annotations

import numpy as np
import pytest

from survey.engine.methods import POINT_FAILED, POINT_OK, Method
from survey.engine.methods.base import Group, groups, pad_planets, vector_arrays
from survey.engine.methods.history import history_values
from survey.engine.outputs import Output
from survey.spec.model import parse_spec

SPEC = """
name = "probe"
method = "perturbation"
[grid]
system = ["bahk2013-1", "bahk2013-2"]
sun_tpm_amount = [0.0, 1e-6, 2e-6]
damping_ratio = [0.02, 0.05]
"""
PLANETS = {"bahk2013-1": 3, "bahk2013-2": 6}  # n_planets of the two system files


class Probe(Method):
    """A method that says what each group got: its system's planets, the spec's
    mode setting and the vectorised arrays; a group of 6 planets raises."""

    name = "probe"
    parameters = {"mode": 1}
    outputs = (
        Output("n_planets", "1", "planets of the group's system"),
        Output("amount", "m", "the group's sun relief"),
        Output("damping", "1", "the group's damping ratio"),
    )
    vector_axes = frozenset({"damping_ratio"})
    invalid = "point(s) rejected"

    def __init__(self, raise_for: int | None = None):
        self.raise_for, self.calls = raise_for, []

    def compute_group(self, spec, system, method_values, arrays):
        self.calls.append((system.n_planets, system.sun_tpm_amount, method_values))
        if system.n_planets == self.raise_for:
            raise RuntimeError("no solution")
        return {
            "n_planets": float(system.n_planets),
            "amount": system.sun_tpm_amount,
            "damping": arrays["damping_ratio"],
            "_invalid": arrays["damping_ratio"] > 0.03,
        }


@pytest.fixture(scope="module")
def spec():
    return parse_spec(SPEC)


def test_groups_fix_every_group_axis_in_c_order():
    values = {"a": np.array([1, 2]), "v": np.array([0.1, 0.2, 0.3]), "b": np.array([5])}
    found = list(groups(None, values, ["a", "b"]))
    assert found == [
        Group((0, slice(None), 0), {"a": 1, "b": 5}),
        Group((1, slice(None), 0), {"a": 2, "b": 5}),
    ]
    assert all(type(v) is int for g in found for v in g.fixed.values())  # numpy scalars unwrapped
    assert found[0].where == "a=1, b=5"
    assert [g.fixed for g in groups(None, values, [])] == [{}]  # one group: all points


def test_vector_arrays_broadcast_one_dimension_each():
    values = {"x": np.array([1.0, 2.0]), "y": np.array([3.0, 4.0, 5.0])}
    arrays = vector_arrays(None, values, ["x", "y"])
    assert arrays["x"].shape == (2, 1) and arrays["y"].shape == (1, 3)
    assert np.broadcast_shapes(*(a.shape for a in arrays.values())) == (2, 3)


def test_each_group_gets_its_own_system_and_the_vectorised_axis_whole(spec):
    probe = Probe()
    result = probe.compute(spec, spec.grid)
    # one call per (system, relief) pair: the damping axis is spanned in each call
    assert len(probe.calls) == 2 * 3
    assert [c[:2] for c in probe.calls] == [
        (planets, amount) for planets in PLANETS.values() for amount in spec.grid["sun_tpm_amount"]
    ]
    assert all(c[2] == {"mode": spec.method_value("mode")} for c in probe.calls)
    expected = np.array(list(PLANETS.values()), dtype=float)[:, None, None]
    assert np.array_equal(result.outputs["n_planets"], np.broadcast_to(expected, (2, 3, 2)))
    assert np.array_equal(result.outputs["amount"][1, :, 0], spec.grid["sun_tpm_amount"])
    assert np.array_equal(result.outputs["damping"][0, 2], spec.grid["damping_ratio"])


def test_invalid_points_fail_alone_with_one_message_per_group(spec):
    result = Probe().compute(spec, spec.grid)
    assert np.array_equal(result.status[..., 0], np.full((2, 3), POINT_OK))
    assert np.array_equal(result.status[..., 1], np.full((2, 3), POINT_FAILED))
    assert result.n_failed == 6
    assert len(result.messages) == 6
    assert result.messages[0] == "system='bahk2013-1', sun_tpm_amount=0.0: 1 point(s) rejected"


def test_a_group_that_raises_is_missing_and_the_others_go_on(spec):
    seen = []
    result = Probe(raise_for=6).compute(spec, spec.grid, progress=seen.append)
    assert np.all(result.status[1] == POINT_FAILED)
    assert np.all(np.isnan(result.outputs["n_planets"][1]))
    assert np.all(result.outputs["n_planets"][0] == 3.0)
    raised = [m for m in result.messages if "RuntimeError" in m]
    assert raised[0] == "system='bahk2013-2', sun_tpm_amount=0.0: RuntimeError: no solution"
    assert len(raised) == 3
    assert sum(seen) == spec.size  # progress hears of every point, failed ones too


def test_pad_planets_fills_nan_beyond_the_system():
    padded = pad_planets(np.ones((2, 3, 4)), 5, axis=-2)
    assert padded.shape == (2, 5, 4)
    assert np.all(padded[:, :3] == 1.0) and np.all(np.isnan(padded[:, 3:]))


def test_history_splits_mesh_rows_into_sun_and_ring_meshes():
    # two planets in a store of three: mesh rows are sun meshes 1-2 then ring meshes 1-2
    time = 4
    rows = np.arange(4.0)[:, None] + np.zeros(time)  # row r holds the value r
    waves = {
        "sun_rotation": np.full(time, 7.0),
        "mesh_deflection": rows * 1e-6,
        "mesh_force": rows * 10.0,
        "bearing_load": np.array([[1.0] * time, [2.0] * time]),
    }
    out = history_values(waves, n_planets=2, planets=3)
    nan = np.full(time, np.nan)
    assert np.array_equal(out["sun_rotation_history"], waves["sun_rotation"])
    expected = {
        "sun_mesh_deflection_history": [0.0, 1e-6],
        "ring_mesh_deflection_history": [2e-6, 3e-6],
        "sun_mesh_force_history": [0.0, 10.0],
        "ring_mesh_force_history": [20.0, 30.0],
        "planet_bearing_load_history": [1.0, 2.0],
    }
    for name, per_planet in expected.items():
        want = np.array([np.full(time, v) for v in per_planet] + [nan])
        assert np.array_equal(out[name], want, equal_nan=True), name
