"""Waveforms on request (`history = true`): the stored mesh forces of the time domain
and of the static method rebuilt independently from the stored mesh deflections, and
the size guard."""

import numpy as np
import pytest
import xarray as xr

from survey.engine.methods import HISTORY_LIMIT, METHODS
from survey.gears import preset
from survey.gears.stiffness import mesh_stiffness, mesh_timing, planet_delays
from survey.spec.model import parse_spec
from tests.engine_helpers import run_here

UM = 1e-6
SPECS = {
    "timedomain": """name = "history_td"
method = "timedomain"
system = "bahk2013-1"
[parameters]
sun_tpm_amount = "30 um"
ring_tpm_amount = "10 um"
cycles = 20
record_cycles = 3
steps_per_cycle = 64
history = true
[grid]
mesh_frequency = [1850.0, 1750.0]
""",
    "static": """name = "history_static"
method = "static"
system = "bahk2013-1"
[parameters]
ring_tpm_amount = "10 um"
history = true
[grid]
sun_tpm_amount = ["0 um", "60 um"]
""",
}


def _rebuilt_force(system, mesh, amount, phase, deflection):
    """sum over the pairs in contact of k_b max(delta - h_b, 0) [N] from the definitions:
    a pair is in contact for contact_ratio cycles after its entry, the pairs share the
    mesh stiffness equally, linear relief over `length` cycles at entry and at exit.
    Also returns whether some pair within its contact interval is out of contact."""
    k = mesh_stiffness(system, mesh, "fourier", amount > 0)
    cr, entry = mesh_timing(system, mesh)
    length = system.relief_length(mesh)
    forces, separated = [], False
    for n, delay in enumerate(planet_delays(system, mesh)):
        local = phase - delay
        ages = ((local - entry) % 1.0)[:, None] + np.arange(int(np.ceil(cr)))[None, :]
        inside = ages < cr
        share = k.evaluate(local) / inside.sum(axis=1)
        relief = amount * (
            np.maximum(0.0, 1 - ages / length) + np.maximum(0.0, 1 - (cr - ages) / length)
        )
        stretch = deflection[n][:, None] - relief
        separated |= bool(np.any(inside & (stretch < 0)))
        forces.append(np.where(inside, share[:, None] * np.maximum(stretch, 0.0), 0.0).sum(1))
    return np.array(forces), separated


@pytest.mark.parametrize("method", ["timedomain", "static"])
def test_mesh_forces_rebuilt_from_stored_histories(tmp_path, method):
    spec = tmp_path / f"{method}.toml"
    spec.write_text(SPECS[method])
    store = tmp_path / "out.zarr"
    assert run_here(spec, store) == 0
    system = preset("bahk2013-1")
    separated_anywhere = False
    with xr.open_zarr(store) as ds:
        axis = "mesh_frequency" if method == "timedomain" else "sun_tpm_amount"
        for i, value in enumerate(ds[axis].values):
            point = ds.isel({axis: i})
            if method == "timedomain":  # samples lie on full steps from a whole cycle
                steps = 64
                phase = np.round(point.history_time.values * value * steps) / steps
                amounts = {"sun": 30 * UM, "ring": 10 * UM}
            else:
                phase = ds.mesh_position.values
                amounts = {"sun": value, "ring": 10 * UM}
            for mesh in ("sun", "ring"):
                stored = point[f"{mesh}_mesh_force_history"].values
                deflection = point[f"{mesh}_mesh_deflection_history"].values
                rebuilt, separated = _rebuilt_force(
                    system.replace(**{f"{mesh}_tpm_amount": amounts[mesh]}),
                    mesh,
                    amounts[mesh],
                    phase,
                    deflection,
                )
                separated_anywhere |= separated
                assert stored == pytest.approx(rebuilt, rel=1e-9, abs=1e-9 * rebuilt.max())
            # and the summary outputs are the waveforms' own peaks
            peak = float(point.sun_mesh_force_history.values.max())
            name = (
                "sun_mesh_force_peak" if method == "timedomain" else "sun_static_mesh_force_peak"
            )
            assert float(point[name].values) == pytest.approx(peak, rel=1e-12)
    assert separated_anywhere  # the max(., 0) of relieved pairs is exercised


@pytest.mark.parametrize("method", ["timedomain", "static"])
def test_history_past_the_size_limit_is_refused(tmp_path, capsys, method):
    """Waveforms past HISTORY_LIMIT bytes: exit 2, the parameter named, nothing written."""
    text = SPECS[method]
    if method == "timedomain":
        text = text.replace(
            "mesh_frequency = [1850.0, 1750.0]",
            "mesh_frequency = { start = 1850.0, stop = 1000.0, num = 15000 }",
        ).replace("record_cycles = 3", "record_cycles = 20")
    else:
        text = text.replace(
            'sun_tpm_amount = ["0 um", "60 um"]',
            "sun_tpm_amount = { start = 0.0, stop = 5e-5, num = 400000 }",
        )
    spec = parse_spec(text)
    with pytest.raises(ValueError, match=r"'history' = true would store .* GB.*expected at most"):
        METHODS[method].check(spec)
    path = tmp_path / "big.toml"
    path.write_text(text)
    store = tmp_path / "big.zarr"
    assert run_here(path, store) == 2
    err = capsys.readouterr().err
    assert "'history'" in err and "Traceback" not in err
    assert not store.exists()
    assert HISTORY_LIMIT == 2_000_000_000  # the limit docs/spec.md states
