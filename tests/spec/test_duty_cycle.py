"""The [duty_cycle] table: load cases along `load_case` and the combined duty_<output>.

Checked against stores of each load case run on its own (torque and input speed in
[parameters]) and the combination rules of docs/spec.md computed by hand from them.
"""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
import xarray as xr

from survey.engine.run import run_survey
from survey.errors import SpecError
from survey.spec.duty import COMBINE
from survey.spec.model import parse_spec
from tests.engine_helpers import cli

BASE = """method = "timedomain"
system = "bahk2013-1"
[parameters]
cycles = 12
record_cycles = 4
steps_per_cycle = 64
{extra}
[grid]
sun_tpm_amount = ["0 um", "25.4 um"]
"""
CASES = [("800 N*m", "3000 rpm", 30), ("1200 N*m", "2000 rpm", 70)]
DUTY = """[duty_cycle]
torque = ["800 N*m", "1200 N*m"]
input_speed = ["3000 rpm", "2000 rpm"]
share = [30, 70]
"""


def _run(folder, name, text):
    path = folder / f"{name}.toml"
    path.write_text(f'name = "{name}"\n' + text)
    summary = run_survey(
        path, store=folder / f"{name}.zarr", scheduler="synchronous", progress=False,
        log=io.StringIO(),
    )  # fmt: skip
    assert summary.ok
    return xr.open_zarr(folder / f"{name}.zarr")


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    folder = tmp_path_factory.mktemp("duty")
    duty = _run(folder, "duty", BASE.format(extra="") + DUTY)
    single = [
        _run(folder, f"case{i}", BASE.format(extra=f'torque = "{t}"\ninput_speed = "{w}"'))
        for i, (t, w, _) in enumerate(CASES)
    ]
    return duty, single


def test_each_load_case_equals_its_own_survey(stores):
    duty, single = stores
    assert duty.load_case.values.tolist() == [1, 2]
    assert np.allclose(duty.load_case_share.values, [0.3, 0.7], rtol=1e-15)
    for i, case in enumerate(single):
        assert duty.load_case_torque.values[i] == case.torque.values
        assert duty.mesh_frequency.values[i] == case.mesh_frequency.values
        for name in ("sun_rotation_rms", "sun_mesh_force_peak", "load_sharing_factor"):
            got = duty[name].isel(load_case=i).values
            assert np.array_equal(got, case[name].values), name  # same kernel, same start


def test_duty_outputs_follow_the_stated_rules(stores):
    """By hand from the per-case stores, shares 30 and 70 normalised to 0.3 and 0.7."""
    duty, single = stores
    share = (0.3, 0.7)
    for name, rule in COMBINE.items():
        values = [case[name].values for case in single]
        if rule == "rms":
            expected = np.sqrt(share[0] * values[0] ** 2 + share[1] * values[1] ** 2)
        elif rule == "mean":
            expected = share[0] * values[0] + share[1] * values[1]
        else:
            expected = np.maximum(values[0], values[1])
        got = duty[f"duty_{name}"].values
        assert got.shape == expected.shape, name
        assert np.allclose(got, expected, rtol=1e-14, atol=0), name
        assert duty[f"duty_{name}"].attrs["units"] == duty[name].attrs["units"]
    assert math.isclose(
        float(duty.duty_sun_rotation_rms.isel(sun_tpm_amount=0)),
        math.sqrt(0.3 * float(single[0].sun_rotation_rms[0]) ** 2
                  + 0.7 * float(single[1].sun_rotation_rms[0]) ** 2),
        rel_tol=1e-14,
    )  # fmt: skip


@pytest.mark.parametrize(
    "table, match",
    [
        ("torque = [800.0]\ninput_speed = [300.0]\n", r"key 'share' is missing"),
        (
            "torque = [800.0, 900.0]\ninput_speed = [300.0]\nshare = [1, 1]\n",
            r"lengths .*'input_speed': 1.*equal length",
        ),
        ("torque = []\ninput_speed = []\nshare = []\n", r"torque = \[\] is invalid.*non-empty"),
        (
            "torque = [800.0]\ninput_speed = [300.0]\nshare = [0]\n",
            r"share = 0 is invalid: expected a number > 0",
        ),
        (
            "torque = [800.0]\ninput_speed = [300.0]\nshare = [true]\n",
            r"share = True is invalid",
        ),
        (
            "torque = [-5.0]\ninput_speed = [300.0]\nshare = [1]\n",
            r"'torque' = -5 .*out of range",
        ),
        (
            'torque = [800.0]\ninput_speed = ["3000 m"]\nshare = [1]\n',
            r"'input_speed' = '3000 m'.*rad/s",
        ),
        (
            "torque = [800.0]\ninput_speed = [300.0]\nshare = [1]\nspeed = [1]\n",
            r"key 'speed' is unknown",
        ),
    ],
)
def test_bad_duty_cycle_is_refused(table, match):
    with pytest.raises(SpecError, match=match):
        parse_spec('name = "t"\n' + BASE.format(extra="") + "[duty_cycle]\n" + table)


@pytest.mark.parametrize(
    "extra, match",
    [
        ('torque = "900 N*m"', r"'torque' is given with \[duty_cycle\]"),
        ("mesh_frequency = 1000.0", r"'mesh_frequency' is given with \[duty_cycle\]"),
        ("history = true", r"history = true is given with \[duty_cycle\]"),
    ],
)
def test_duty_cycle_conflicts_are_refused(extra, match):
    with pytest.raises(SpecError, match=match):
        parse_spec('name = "t"\n' + BASE.format(extra=extra) + DUTY)


def test_duty_cycle_needs_the_time_domain(tmp_path):
    """Exit 2 through the CLI, naming the key and the method expected, nothing written."""
    spec = tmp_path / "s.toml"
    text = BASE.format(extra="").replace('"timedomain"', '"static"') + DUTY
    spec.write_text('name = "s"\n' + text.replace("cycles = 12\nrecord_cycles = 4\n", "")
                    .replace("steps_per_cycle = 64\n", ""))  # fmt: skip
    done = cli(["run", spec, "--scheduler", "synchronous"], tmp_path)
    assert done.returncode == 2, done.stderr
    assert "[duty_cycle] does not apply to method 'static'" in done.stderr
    assert not (tmp_path / "store").exists()
