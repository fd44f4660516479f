"""The perturbation method: peak resonant response from the perturbation solution
(Eqs. 28-29), vectorised over relief and damping; with `optimise`, the relief that
minimises an objective and the peaks with and without it."""

from __future__ import annotations

import numpy as np

from ...gears import PEAK_OUTPUTS, PerturbationSolution, modes
from ...gears.mesh_orders import available_orders, largest_unmodified, not_excited
from ...gears.names import RELIEF_PARAMETERS
from ...gears.perturbation import RESONANCE_OUTPUTS
from ...gears.relief_optimum import optimal_amounts
from ...gears.schema import PARAMETERS
from ..outputs import method_outputs, optimum_outputs
from .base import Method, settings, vectorised

__all__ = ["PerturbationMethod"]


def _check_mode(spec) -> None:
    """ValueError for a mode that no system of the spec has; a system without the
    requested mode gets NaN and a point status (compute_group raises for it)."""
    available = {}
    for name in spec.system_names:
        solution = modes(spec.base_system(name), spec.stiffness_model)
        available[name] = solution.types.count("rotational")
    if max(available.values()) == 0:
        solution.rotational(1)  # raises, saying why there is no rotational mode
    for m in spec.grid.get("mode", [spec.method_value("mode")]):
        if m > max(available.values()):
            raise ValueError(
                f"parameter 'mode' = {int(m)!r} is out of range: expected 1 to "
                f"{max(available.values())} (rotational modes of {spec.system!r})"
            )


def _check_mesh_order(spec) -> None:
    """ValueError for a mesh order beyond a Fourier table (never padded)."""
    orders = spec.grid.get("mesh_order", [spec.method_value("mesh_order")])
    for name in spec.system_names:
        last = available_orders(spec.base_system(name), spec.stiffness_model)[-1]
        for order in orders:
            if order > last:
                raise ValueError(
                    f"parameter 'mesh_order' = {int(order)!r} is out of range: expected "
                    f"1 to {last}, the last harmonic of the Fourier stiffness table of "
                    f"system {name!r}"
                )


def _optimum(spec, system, solution, damping, relief: dict) -> dict:
    """The optimum of `spec.optimise` (NaN where the objective is not excited), the
    peaks there and without relief on the optimised meshes."""
    best = optimal_amounts(solution, spec.optimise, spec.optimise_bounds, **relief)
    design = {**relief, **{name: best[name] for name in spec.optimise}}
    optimal = solution.peaks(damping, **design)
    unmodified = solution.peaks(damping, **{**relief, **dict.fromkeys(spec.optimise, 0.0)})
    at_bounds = [
        solution.peaks(damping, **{**relief, **{n: spec.optimise_bounds[n][i]
                                                for n in spec.optimise}})[spec.objective]
        for i in (0, 1)
    ]  # fmt: skip
    # every peak is proportional to 1 / zeta (Eq. 29): the system's damping scaled
    zeta = system.damping_ratio if damping is None else damping
    reference = largest_unmodified(
        system, spec.stiffness_model, spec.objective,
        [n.removesuffix("_tpm_amount") for n in spec.optimise],
    ) * (system.damping_ratio / np.asarray(zeta))  # fmt: skip
    quiet = not_excited(
        np.stack(np.broadcast_arrays(unmodified[spec.objective], *at_bounds), -1),
        reference[..., None] if np.ndim(reference) else reference,
    )
    result = {"excited": np.where(quiet, 0.0, 1.0)}
    for name in spec.optimise:
        result[f"optimal_{name}"] = np.where(quiet, np.nan, best[name])
    for name in PEAK_OUTPUTS:
        result[f"optimal_{name}"] = optimal[name]
        result[f"unmodified_{name}"] = unmodified[name]
    result["_invalid"] = np.isnan(optimal["sun_rotation_peak"])
    return result


class PerturbationMethod(Method):
    """Peak resonant response from the perturbation solution (Eqs. 28-29)."""

    name = "perturbation"
    parameters = settings("mode", "mesh_order")
    outputs = method_outputs(name)
    invalid = "point(s) with an invalid relief shape (relief length outside (0, contact_ratio/2])"
    vector_axes = vectorised(name)
    writes_in_place = True
    group_cost = 3e-3
    point_cost = 1e-7

    def check(self, spec):
        _check_mode(spec)
        _check_mesh_order(spec)

    def coordinates(self, spec):
        """The mesh order as a scalar coordinate when it is not a grid axis: every
        output says which order's resonance it is."""
        if "mesh_order" in spec.grid:
            return {}
        p = PARAMETERS["mesh_order"]
        attrs = {"units": p.unit, "long_name": p.description}
        return {"mesh_order": ((), np.int64(spec.method_value("mesh_order")), attrs)}

    def outputs_for(self, spec):
        """Every peak and mesh force; with `optimise` the resonance and the optimum."""
        if not spec.optimise:
            return self.outputs
        kept = ("natural_frequency", "resonant_mesh_frequency", "phasing_cancelled")
        by_name = {o.name: o for o in self.outputs}
        return tuple(by_name[n] for n in kept) + optimum_outputs(spec.objective, spec.optimise)

    def compute_group(self, spec, system, method_values, arrays):
        solution = PerturbationSolution(
            system, spec.stiffness_model, method_values["mode"], method_values["mesh_order"]
        )
        relief = {k: arrays[k] for k in RELIEF_PARAMETERS if k in arrays}
        damping = arrays.get("damping_ratio")
        result = {
            "natural_frequency": solution.natural_frequency,
            "resonant_mesh_frequency": solution.resonant_mesh_frequency,
            "phasing_cancelled": float(not solution.phasing_excites()),
        }
        if spec.optimise:
            return result | _optimum(spec, system, solution, damping, relief)
        # the peaks and mesh forces in one pass, straight into the block's arrays
        targets = method_values.get("_out") or {}
        out = {name: targets[name] for name in RESONANCE_OUTPUTS if name in targets}
        result.update(solution.resonance(damping, out=out or None, **relief))
        result["_invalid"] = np.isnan(result["sun_rotation_peak"])
        return result
