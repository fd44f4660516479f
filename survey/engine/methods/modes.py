"""The modes method: natural frequencies and mode types of the mean-stiffness model
(Eq. 17), one GearSystem per point."""

from __future__ import annotations

import numpy as np

from ...gears import modes
from ...gears.matrices import dof_labels, lumped_model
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
        """`mode_index` 1..the free coordinates of the largest system: its model's
        coordinates, or all 9 + 3N when a grid axis fixes or frees the ring or the
        carrier's rotation (the count then differs between points; fewer are NaN)."""
        constrained = {"ring_fixed", "carrier_rotation_fixed"} & set(spec.grid)
        systems = [spec.base_system(n) for n in spec.system_names]
        counts = [
            len(dof_labels(s.n_planets)) if constrained else len(lumped_model(s).labels)
            for s in systems
        ]
        return {"mode_index": np.arange(1, max(counts) + 1)}

    _counted = (None, 0)  # (the spec last counted, its mode_index length)

    def _mode_count(self, spec) -> int:
        """len(mode_index), counted once per spec, not per point: building the
        lumped models to count took about a fifth of a point's time."""
        counted = self._counted
        if counted[0] is not spec:  # one atomic swap: threads at worst count twice
            counted = self._counted = (spec, len(self.extra_coords(spec)["mode_index"]))
        return counted[1]

    def compute_group(self, spec, system, method_values, arrays):
        solution = modes(system, spec.stiffness_model, rigid=True)
        n = self._mode_count(spec)
        return {
            "natural_frequency": _pad(solution.frequency, np.nan, n),
            "mode_type": _pad(np.array(solution.types, dtype=object), "", n),
        }
