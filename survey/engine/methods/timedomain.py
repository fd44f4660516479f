"""The time-domain method: a slow sweep of mesh frequency (or input speed) with every
tooth pair's contact (model 1), or each load case of a duty cycle; beside it the
perturbation solution's response along the same sweep (Eq. 28)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ...gears import PerturbationSolution, modes
from ...gears.kinematics import mesh_frequency, sun_torque
from ...gears.names import SPEED_AXES, SYSTEM_AXIS
from ...gears.schema import PARAMETERS
from ...gears.static import MESH_ORDERS
from ...spec.duty import COMBINE, LOAD_CASE, RULE_TEXT, combine, combined_name
from ..outputs import method_outputs, method_waveforms, store_values, with_dims
from .base import Method, check_sweepable, pad_planets, planet_numbers, settings, vectorised
from .history import check_history_size, history_values

__all__ = ["TimeDomainMethod", "perturbation_sweep"]

# The load-case coordinates of a duty cycle: name, units, long_name.
_LOAD_CASE_COORDINATES = (
    ("torque", "N m", "input torque of each load case (on the input member)"),
    ("input_speed", "rad/s", "speed of the input member in each load case"),
    ("share", "1", "share of the operating time of each load case (sum 1)"),
)


def perturbation_sweep(system, stiffness_model, frequencies) -> dict:
    """The perturbation solution's sweep response (Eq. 28) at each mesh frequency,
    from the rotational mode whose natural frequency is nearest; NaN if the
    frequencies are not monotone (no sweep to follow)."""
    names = ("sun_rotation", "planet_rotation", "planet_translation")
    out = {f"perturbation_{n}_rms": np.full(frequencies.size, np.nan) for n in names}
    steps = np.diff(frequencies)
    if np.any(steps > 0) and np.any(steps < 0):
        return out
    count = modes(system, stiffness_model).types.count("rotational")
    solutions = [PerturbationSolution(system, stiffness_model, m) for m in range(1, count + 1)]
    natural = np.array([s.natural_frequency for s in solutions])
    nearest = np.argmin(np.abs(frequencies[:, None] - natural[None, :]), axis=1)
    for m in np.unique(nearest):
        response = solutions[m].sweep(frequencies)
        chosen = nearest == m
        for n in names:
            out[f"perturbation_{n}_rms"][chosen] = response[f"{n}_rms"][chosen]
    return out


def _check_speed(spec) -> None:
    """ValueError unless exactly one of mesh_frequency and input_speed is given (or a
    duty cycle), neither of them sampled."""
    given = [a for a in SPEED_AXES if a in spec.grid or a in spec.parameters]
    for name in SPEED_AXES:
        if name in spec.sample:
            raise ValueError(
                f"[sample.bounds] {name} cannot be sampled for method "
                "'timedomain': expected it in [grid] (a sweep)"
            )
    if not given and not spec.duty_cycle:
        raise ValueError(
            "parameter 'mesh_frequency' is missing: expected it or 'input_speed' in "
            "[grid] (a sweep, run in the order given) or in [parameters]"
        )
    if len(given) > 1:
        raise ValueError(
            "parameters 'mesh_frequency' and 'input_speed' are both given: expected "
            "one of them (input_speed sets the mesh frequency)"
        )


def _check_members(spec) -> None:
    """ValueError for an input member that is held, or teeth swept beside an input
    speed (the mesh frequency of each speed follows from the teeth)."""
    members = {k: spec.method_value(k) for k in ("input_member", "fixed_member")}
    if members["input_member"] == members["fixed_member"]:
        raise ValueError(
            f"parameter 'input_member' = {members['input_member']!r} is invalid: "
            f"expected a member other than fixed_member ({members['fixed_member']!r})"
        )
    if "input_speed" in spec.grid or spec.duty_cycle:
        for name in ("sun_teeth", "ring_teeth"):
            if name in spec.grid:
                raise ValueError(
                    f"parameter {name!r} cannot be a survey axis with an input_speed "
                    "sweep (the mesh frequency of each speed follows from the teeth): "
                    "expected it in [parameters]"
                )


def _load_case_coordinates(spec) -> dict:
    """Each load case's torque, input speed and share along `load_case`."""
    return {
        f"load_case_{name}": (
            (LOAD_CASE,),
            spec.duty_cycle[name],
            {"units": units, "long_name": long_name},
        )
        for name, units, long_name in _LOAD_CASE_COORDINATES
    }


def _sweep_frequencies(system, method_values: dict, arrays: dict, axis) -> np.ndarray:
    """The mesh frequencies [Hz] of a group: its swept axis (`axis`, or None) or the
    setting, an input speed turned into mesh frequency (Willis)."""
    driven, held = method_values["input_member"], method_values["fixed_member"]
    if axis == "input_speed" or (axis is None and method_values["input_speed"] is not None):
        speed = np.ravel(arrays.get("input_speed", method_values["input_speed"]))
        return mesh_frequency(system, speed, driven, held)
    return np.ravel(arrays.get("mesh_frequency", method_values["mesh_frequency"]))


def _along_sweep(spec, system, method_values: dict, axis, frequencies) -> dict:
    """Eq. 28 along the whole sweep of the grid (its jumps depend on the path), cut to
    this segment's `frequencies`."""
    driven, held = method_values["input_member"], method_values["fixed_member"]
    whole = frequencies
    if axis == "input_speed":
        whole = mesh_frequency(system, np.ravel(spec.grid[axis]), driven, held)
    elif axis is not None:
        whole = np.ravel(spec.grid[axis])
    first = int(np.flatnonzero(whole == frequencies[0])[0])
    along = perturbation_sweep(system, spec.stiffness_model, whole)
    return {k: v[first : first + frequencies.size] for k, v in along.items()}


class TimeDomainMethod(Method):
    """Slow sweep of mesh frequency with every tooth pair's contact (model 1)."""

    name = "timedomain"
    parameters = settings(
        "mesh_frequency",
        "input_speed",
        "input_member",
        "fixed_member",
        "cycles",
        "record_cycles",
        "steps_per_cycle",
        "history",
        "segment_points",
        "steady_tolerance",
        "tpm_model",
    )
    outputs = method_outputs(name)
    history_outputs = method_waveforms(name)
    invalid = (
        "point(s) where the integration diverged (NaN; the next frequency restarts "
        "from the static equilibrium)"
    )
    vector_axes = vectorised(name)
    sequential_axes = vector_axes
    group_cost = 0.2  # modes, contact tables, static start state [s]
    step_cost = 1.6e-6  # one RK4 step of system 1 on one core [s] (benchmarks/RESULTS.md)

    def point_seconds(self, spec):
        cases = len(spec.duty_cycle.get("share", [None]))  # each load case integrates
        steps = spec.method_value("cycles") * spec.method_value("steps_per_cycle")
        return cases * steps * self.step_cost

    def outputs_for(self, spec):
        """With a duty cycle: every output along `load_case`, then the combined
        `duty_<output>` (docs/spec.md, Duty cycle)."""
        if not spec.duty_cycle:
            return super().outputs_for(spec)
        per_case = tuple(with_dims(o, (LOAD_CASE,)) for o in self.outputs)
        combined = tuple(
            replace(o, name=combined_name(o.name), long_name=f"{o.long_name}: {RULE_TEXT[o.duty]}")
            for o in self.outputs
            if o.duty is not None
        )
        return per_case + combined

    def extra_coords(self, spec):
        out = {"planet": planet_numbers(spec), "mesh_order": np.arange(1, MESH_ORDERS + 1)}
        if spec.duty_cycle:
            out[LOAD_CASE] = np.arange(1, spec.duty_cycle["share"].size + 1)
        if spec.method_value("history"):
            samples = spec.method_value("record_cycles") * spec.method_value("steps_per_cycle")
            out["time"] = np.arange(1, samples + 1)
        return out

    def coordinates(self, spec):
        """`mesh_frequency` beside an `input_speed` (along `system` too when present);
        with a duty cycle each load case's torque, input speed and share as well."""
        out = {}
        speed = spec.grid.get("input_speed", spec.parameters.get("input_speed"))
        lead = (SYSTEM_AXIS,) if SYSTEM_AXIS in spec.grid else ()
        dims = lead + (("input_speed",) if "input_speed" in spec.grid else ())
        if spec.duty_cycle:
            speed, dims = spec.duty_cycle["input_speed"], (*lead, LOAD_CASE)
            out.update(_load_case_coordinates(spec))
        if speed is None:
            return out
        members = spec.method_value("input_member"), spec.method_value("fixed_member")
        values = np.array(
            [mesh_frequency(spec.base_system(n), speed, *members) for n in spec.system_names]
        )
        p = PARAMETERS["mesh_frequency"]
        attrs = {
            "units": p.unit,
            "long_name": f"mesh frequency at the input speed ({members[0]} driven, "
            f"{members[1]} held; Willis)",
        }
        out["mesh_frequency"] = (dims, values if lead else values[0], attrs)
        return out

    def check(self, spec):
        _check_speed(spec)
        _check_members(spec)
        cycles, record = spec.method_value("cycles"), spec.method_value("record_cycles")
        check_sweepable(spec, self)
        if record > cycles:
            raise ValueError(
                f"parameter 'record_cycles' = {record!r} is out of range: "
                f"expected <= cycles ({cycles})"
            )
        check_history_size(spec, self)

    def compute_group(self, spec, system, method_values, arrays):
        if spec.duty_cycle:
            return self._duty_cycle(spec, system, method_values)
        return self._sweep(spec, system, method_values, arrays)

    def _duty_cycle(self, spec, system, method_values):
        """Each load case as one operating point from the static equilibrium, stacked
        along `load_case`, and the combined duty_<output>."""
        cases = spec.duty_cycle
        found = []
        for torque, speed in zip(cases["torque"], cases["input_speed"], strict=True):
            values = {**method_values, "input_speed": float(speed), "_state": None}
            values["_progress"] = None  # a load case is not a point of the grid
            found.append(self._sweep(spec, system.replace(torque=float(torque)), values, {}))
        out = {k: np.stack([f[k] for f in found]) for k in found[0] if not k.startswith("_")}
        out.update({combined_name(k): combine(k, out[k], cases["share"]) for k in COMBINE})
        out["_invalid"] = np.any([f["_invalid"] for f in found])
        return out

    def _sweep(self, spec, system, method_values, arrays):
        """One group's sweep in the order given, from the previous segment's end state
        (`_state`), its outputs shaped as the swept axis."""
        # numba compiles on import: only time-domain surveys pay for it
        from ...gears.timedomain import TimeDomainModel

        axis = next((a for a in SPEED_AXES if a in arrays), None)
        frequencies = _sweep_frequencies(system, method_values, arrays, axis)
        # The input torque acts on the input member; the model loads the meshes through
        # the sun with the equivalent sun torque.
        driven = method_values["input_member"]
        system = system.replace(torque=float(sun_torque(system, system.torque, driven)))
        model = TimeDomainModel(
            system,
            spec.stiffness_model,
            method_values["steps_per_cycle"],
            fixed_member=method_values["fixed_member"],
            tpm_model=method_values["tpm_model"],
        )
        progress = method_values.get("_progress")
        result = model.sweep(
            frequencies,
            method_values["cycles"],
            method_values["record_cycles"],
            history=method_values["history"],
            state=method_values.get("_state"),
            steady_tolerance=method_values["steady_tolerance"],
            on_point=None if progress is None else lambda: progress(1),
        )
        shape = np.shape(arrays[axis]) if axis is not None else ()
        out = self._sweep_values(spec, system, result)
        out.update(_along_sweep(spec, system, method_values, axis, frequencies))
        out = {k: v.reshape(shape + v.shape[1:]) for k, v in out.items()}
        out["_invalid"] = ~result.ok.reshape(shape)
        out["_end_state"] = result.end_state
        return out

    def _sweep_values(self, spec, system, result) -> dict:
        """The store's outputs of a sweep, one row per frequency: the waveforms (with
        `history`) and the summaries, per planet padded up to the largest system."""
        from ...gears.timedomain import sweep_outputs

        planets = len(planet_numbers(spec))
        out = {}
        if result.history is not None:
            out.update(history_values(result.history, system.n_planets, planets))
            out["history_time"] = result.history["time"]
        for k, v in store_values(self.outputs, sweep_outputs(result)).items():
            out[k] = pad_planets(v, planets) if k == "planet_load_share" else v
        return out
