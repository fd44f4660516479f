"""The perturbation method's block: each group's peaks and mesh forces written in place
at the group's points, a failed group and invalid relief shapes missing, the
scalars of a group broadcast over its points."""

from __future__ import annotations

import numpy as np

from survey.engine.methods import METHODS, POINT_FAILED, POINT_OK
from survey.gears import PerturbationSolution
from survey.gears.perturbation import RESONANCE_OUTPUTS
from survey.spec.model import parse_spec

SPEC = """
name = "in-place"
method = "perturbation"
[grid]
system = ["bahk2013-1", "bahk2013-2"]
mode = [1, 2]
sun_tpm_start = ["20 deg", "30 deg", "33 deg"]
sun_tpm_amount = [0.0, 20e-6, 60e-6, 120e-6]
"""


def _unchecked(text):
    """The spec as a worker reads it: values unchecked, so that the 20 deg start (off
    the active profile, refused before a run) reaches the kernel as an invalid shape."""
    return parse_spec(text, check_values=False)


def test_each_group_is_its_kernel_at_its_points():
    spec = _unchecked(SPEC)
    method = METHODS[spec.method]
    block = method.compute(spec, spec.grid)
    starts = spec.grid["sun_tpm_start"][:, None]
    amounts = spec.grid["sun_tpm_amount"][None, :]
    for i, name in enumerate(spec.grid["system"]):
        for j, mode in enumerate(spec.grid["mode"]):
            solution = PerturbationSolution(spec.base_system(name), spec.stiffness_model, mode)
            expected = solution.resonance(sun_tpm_start=starts, sun_tpm_amount=amounts)
            for output in RESONANCE_OUTPUTS:
                got = block.outputs[output][i, j]
                assert got.tobytes() == expected[output].tobytes(), (name, mode, output)
            assert np.all(block.outputs["natural_frequency"][i, j] == solution.natural_frequency)
            invalid = np.isnan(expected["sun_rotation_peak"])
            assert invalid.any() and not invalid.all()  # both kinds of point in each group
            assert np.array_equal(block.status[i, j], np.where(invalid, POINT_FAILED, POINT_OK))
    assert len(block.messages) == 4 and all("invalid relief shape" in m for m in block.messages)


def test_a_failed_group_is_missing_and_the_others_are_written():
    # both systems have 4 rotational modes: their groups of mode 5 raise (the check
    # that refuses it before a run is the method's, not compute's)
    spec = _unchecked(SPEC.replace("mode = [1, 2]", "mode = [1, 5]"))
    block = METHODS[spec.method].compute(spec, spec.grid)
    failed = [m for m in block.messages if "invalid relief shape" not in m]
    assert [m.split(":")[0] for m in failed] == [
        "system='bahk2013-1', mode=5",
        "system='bahk2013-2', mode=5",
    ]
    for output in block.outputs.values():
        assert np.isnan(output[:, 1]).all()  # the failed groups: every point missing
        assert not np.isnan(output[:, 0, 1:]).any()  # mode 1, valid starts: all written
    assert np.all(block.status[:, 1] == POINT_FAILED)
