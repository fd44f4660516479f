"""Nightly: the whole paper suite at full size (`python -m pytest -m slow`, ~3 min)."""

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from survey.analysis import optimum
from survey.cli import main

PIPELINES = Path(__file__).parents[2] / "pipelines"
UM = 1e-6


@pytest.mark.slow
def test_paper_suite_full_size(tmp_path, monkeypatch, published):
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(PIPELINES / "paper.toml"), "--no-progress"]) == 0

    def store(name):
        return xr.open_zarr(tmp_path / "store" / f"{name}.zarr")

    ref = published["fig11_optimum"]
    best = float(
        optimum(store("fig11").sun_rotation_peak, "sun_tpm_amount")["optimal_sun_tpm_amount"]
    )
    assert ref["low_um"] <= best / UM <= ref["high_um"]
    # Fig. 14: STE, static deflection and dynamic response are minimised by different reliefs
    static = store("fig14_static")
    amounts = [
        float(optimum(static[v], "sun_tpm_amount")["optimal_sun_tpm_amount"])
        for v in ("ste_rms", "sun_static_rms")
    ]
    dynamic = float(
        optimum(store("fig14_dynamic").sun_rotation_peak, "sun_tpm_amount")[
            "optimal_sun_tpm_amount"
        ]
    )
    assert amounts[0] < amounts[1] < dynamic
    # Fig. 16: the joint optimum is not the individual optima combined
    joint = optimum(store("fig16").sun_rotation_peak, ["sun_tpm_amount", "ring_tpm_amount"])
    assert abs(float(joint["optimal_sun_tpm_amount"]) - best) > 10 * UM
    # Fig. 4 at full resolution: TPM B removes tooth separation near the first mode
    fig04 = store("fig04")
    near = (fig04.mesh_frequency > 1550) & (fig04.mesh_frequency < 2100)
    loss = fig04.contact_loss.where(near).max("mesh_frequency").values
    assert loss[0] > loss[1] > loss[2] == 0
    # Fig. 10: time domain and perturbation agree at both resonances (20 %: the accepted
    # model-to-model gap)
    fig10 = store("fig10")
    for band in ((1600, 2000), (4500, 5200)):
        window = (fig10.mesh_frequency > band[0]) & (fig10.mesh_frequency < band[1])
        td = fig10.sun_rotation_rms.where(window).max("mesh_frequency").values
        pert = fig10.perturbation_sun_rotation_rms.where(window).max("mesh_frequency").values
        np.testing.assert_allclose(td, pert, rtol=0.2)
