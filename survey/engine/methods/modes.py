"""The modes method: natural frequencies and mode types of the mean-stiffness model
(Eq. 17), one GearSystem per point."""

from __future__ import annotations

import numpy as np

from ...gears import modes
from ...gears.matrices import dof_labels
from ..outputs import method_outputs
from .base import Method

__all__ = ["ModesMethod"]


def _pad(values: np.ndarray, fill, n: int) -> np.ndarray:
    """`values` followed by `fill` up to length n (fewer free coordinates)."""
    out = np.full(n, fill, dtype=values.dtype)
    out[: len(values)] = values
    return out


class ModesMethod(Method):
    """Natural frequencies and mode types of the mean-stiffness model (Eq. 17)."""

    name = "modes"
    parameters = {}
    outputs = method_outputs(name)
    group_cost = 3e-4

    def extra_coords(self, spec):
        """`mode_index` 1..the coordinates of the largest system (9 + 3N)."""
        counts = [len(dof_labels(spec.base_system(n).n_planets)) for n in spec.system_names]
        return {"mode_index": np.arange(1, max(counts) + 1)}

    def compute_group(self, spec, system, method_values, arrays):
        solution = modes(system, spec.stiffness_model, rigid=True)
        n = len(self.extra_coords(spec)["mode_index"])
        return {
            "natural_frequency": _pad(solution.frequency, np.nan, n),
            "mode_type": _pad(np.array(solution.types, dtype=object), "", n),
        }
