"""A spec dict written as TOML text (survey/spec/tomltext.py), read back by the standard
library's parser (tomllib, an independent reader): the same values, the grid's axes in
the dict's order, and a clear TypeError for what TOML cannot hold."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from survey.spec.tomltext import dumps


def test_a_spec_reads_back_as_written():
    content = {
        "name": "round trip",
        "method": "perturbation",
        "history": False,
        "parameters": {"damping_ratio": 0.03, "torque": "1400 N*m", "cycles": 40},
        "grid": {
            "sun_tpm_amount": {"start": "0 um", "stop": "40 um", "num": 5},
            "mode": [1, 2],
        },
    }
    assert tomllib.loads(dumps(content)) == content


def test_the_grid_keeps_the_order_of_its_axes():
    axes = ["torque", "mode", "sun_tpm_start", "damping_ratio", "ring_tpm_amount"]
    grid = {name: [float(i), float(i) + 1] for i, name in enumerate(reversed(axes))}
    grid = {name: grid[name] for name in axes}
    assert list(tomllib.loads(dumps({"grid": grid}))["grid"]) == axes


def test_numpy_values_are_written_as_their_python_values():
    content = {"grid": {"a": np.linspace(0.0, 1e-5, 3), "b": np.int64(7), "c": np.float32(0.5)}}
    back = tomllib.loads(dumps(content))["grid"]
    assert back["a"] == [0.0, 5e-6, 1e-5] and back["b"] == 7 and back["c"] == 0.5


def test_floats_keep_every_bit_and_the_non_finite_values():
    values = [0.1, 1 / 3, 5e-324, 1.7976931348623157e308, -0.0, math.inf, -math.inf]
    back = tomllib.loads(dumps({"v": values, "n": math.nan}))
    assert [float(v).hex() for v in back["v"]] == [v.hex() for v in values]
    assert math.isnan(back["n"])


@pytest.mark.parametrize(
    "text", ["µm and °", 'a "quote" and a \\ backslash', "tab\tnewline\n", "del\x7f", "🙂"]
)
def test_any_string_reads_back_unchanged(text):
    assert tomllib.loads(dumps({"name": text, "t": {"key with space": text}})) == {
        "name": text,
        "t": {"key with space": text},
    }


@pytest.mark.parametrize(
    ("content", "needle"),
    [({"a": None}, "None (NoneType) has no TOML form"), ({1: "x"}, "key 1 is not a string")],
)
def test_what_toml_cannot_hold_is_a_type_error_naming_it(content, needle):
    with pytest.raises(TypeError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        dumps(content)
