"""A relief design's result, as the design workflow returns it and its store and
report record it."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from ..gears.robust import RobustDesign
from ..spec.design import DesignProblem
from ..spec.model import Spec

__all__ = ["DEG", "DESIGN_STORE", "REFINE_GROUP", "UM", "DesignResult", "relief_fields"]

UM, DEG = 1e-6, np.pi / 180
DESIGN_STORE = "design.zarr"  # in the design folder, with the check in its group `check`
REFINE_GROUP = "refine"  # the design store's group of the time-domain refinement


@dataclass
class DesignResult:
    """A relief design: its problem; the perturbation optimum (robust; None when
    nothing is excited); the recommended relief ({GearSystem field: value}: the
    perturbation optimum, or the best design the time-domain refinement evaluated) and
    its perturbation worst case [m]; the relief length of each relieved gear [mesh
    cycles]; the per-(mode, order) peaks of the recommended and unmodified gear at each
    torque [m]; the time-domain check and refinement (None when not run) and the
    folder written (None when not written)."""

    spec: Spec
    problem: DesignProblem
    robust: RobustDesign | None
    relief_length: dict  # {relieved gear: [mesh cycles of contact]}
    mode_peaks: xr.Dataset | None
    check: xr.Dataset | None
    folder: Path | None
    recommended: dict = None
    recommended_worst: float = float("nan")
    refinement: xr.Dataset | None = None


def relief_fields(robust: RobustDesign, scale: float = 1.0) -> dict:
    """{GearSystem field: value} of the design, each relieved amount times `scale`."""
    out = {}
    for m in robust.meshes:
        out[f"{m}_tpm_amount"] = robust.amount[m] * scale
        out[f"{m}_tpm_start"] = robust.start[m]
    return out
