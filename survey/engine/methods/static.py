"""The static method: loaded STE of the sun-planet and ring-planet pairs, static
deflection, mesh forces and planet bearing loads of the whole gear over one mesh
cycle, one GearSystem per point."""

from __future__ import annotations

import numpy as np

from ...gears.static import MESH_ORDERS, STATIC_SAMPLES, static_summary, static_waveforms
from ..outputs import method_outputs, method_waveforms, store_values
from .base import Method, check_sweepable, pad_planets, planet_numbers, settings
from .history import check_history_size, history_values

__all__ = ["StaticMethod"]


class StaticMethod(Method):
    """Loaded STE of the sun-planet and ring-planet pairs, static deflection, mesh
    forces and planet bearing loads of the whole gear over one mesh cycle."""

    name = "static"
    parameters = settings("history")
    outputs = method_outputs(name)
    history_outputs = method_waveforms(name)
    group_cost = 0.03

    def extra_coords(self, spec):
        out = {"planet": planet_numbers(spec), "mesh_order": np.arange(1, MESH_ORDERS + 1)}
        if spec.method_value("history"):
            out["mesh_position"] = np.arange(STATIC_SAMPLES) / STATIC_SAMPLES
        return out

    def check(self, spec):
        check_sweepable(spec, self)
        check_history_size(spec, self)

    def compute_group(self, spec, system, method_values, arrays):
        planets = len(planet_numbers(spec))
        out = store_values(self.outputs, static_summary(system, spec.stiffness_model))
        for name, value in out.items():
            if name.startswith(("planet_", "static_planet_")):  # NaN beyond this system's planets
                out[name] = pad_planets(value, planets)
        if method_values["history"]:
            waves = static_waveforms(system, spec.stiffness_model)
            out.update(history_values(waves, system.n_planets, planets))
        return out
