"""Survey methods: what each computes on a block of the grid, its outputs with
units, which axes it vectorises, and a cost model for sizing blocks.

A block is computed group by group: a group fixes every axis the method
cannot vectorise (a new GearSystem each), and spans the vectorised axes in
one numpy call. A group that raises becomes NaN with status "failed" and its
message; the other groups go on.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, replace

import numpy as np

from ..gears import PEAK_OUTPUTS, PerturbationSolution, modes
from ..gears.kinematics import mesh_frequency, sun_torque
from ..gears.matrices import lumped_model
from ..gears.mesh_orders import available_orders, largest_unmodified, not_excited
from ..gears.names import MESHES, RELIEF_PARAMETERS, SPEED_AXES, SYSTEM_AXIS
from ..gears.relief_optimum import optimal_amounts
from ..gears.schema import PARAMETERS, parameters_with_role
from ..gears.static import MESH_ORDERS, STATIC_SAMPLES, static_summary, static_waveforms
from ..gears.stiffness import mesh_stiffness
from ..spec.duty import COMBINE, LOAD_CASE, RULE_TEXT, combine, combined_name
from .outputs import Output, method_outputs, method_waveforms, store_values, with_dims
from .store.format import POINT_FAILED, POINT_OK, SAMPLE

__all__ = [
    "METHODS",
    "SYSTEM_PARAMETERS",
    "BlockResult",
    "Method",
    "Output",
    "check_stiffness",
]

# Parameters of a gear system, stated in a spec or a system file.
SYSTEM_PARAMETERS = parameters_with_role("model", "drawing")


def _settings(*names: str) -> dict:
    """Method settings with their schema defaults."""
    return {name: PARAMETERS[name].default for name in names}


def _vectorised(method: str) -> frozenset:
    """The axes the schema marks as spanned by `method` in one numpy call."""
    return frozenset(name for name, p in PARAMETERS.items() if method in p.vectorised)


def check_sweepable(spec, method) -> None:
    """ValueError for a grid axis the schema marks as a setting, not a survey axis."""
    for name in method.parameters:
        if name in spec.grid and not PARAMETERS[name].sweepable:
            raise ValueError(
                f"parameter {name!r} cannot be a survey axis of method "
                f"{method.name!r}: expected it in [parameters]"
            )


@dataclass
class BlockResult:
    """Arrays of one block (block shape + extra dims), point status and messages."""

    outputs: dict
    status: np.ndarray
    messages: list
    state: np.ndarray | None = None  # end state of a sweep segment (the next one's start)

    @property
    def n_failed(self) -> int:
        return int((self.status == POINT_FAILED).sum())


class Method:
    """Base class: subclasses set name, parameters, outputs, vector_axes and
    implement compute_group; costs are seconds on one core (measured, rounded)."""

    name = ""
    parameters: dict = {}
    outputs: tuple[Output, ...] = ()
    vector_axes: frozenset = frozenset()
    sequential_axes: frozenset = frozenset()  # vectorised and never split (a sweep)
    group_cost = 1e-3  # one GearSystem: modes and set-up [s]
    point_cost = 1e-7  # one point of the vectorised axes [s]
    invalid = "point(s) failed"  # what compute_group's "_invalid" mask means

    def is_vector(self, spec, axis: str) -> bool:
        """Whether `axis` is vectorised; the sample axis is when every sampled name is."""
        if axis == SAMPLE:
            return all(name in self.vector_axes for name in spec.sample)
        return axis in self.vector_axes

    def point_seconds(self, spec) -> float:
        """Cost of one point of the vectorised axes [s]."""
        return self.point_cost

    def extra_coords(self, spec) -> dict:
        return {}

    def coordinates(self, spec) -> dict:
        """Derived coordinates of the store: name -> (dims, values, attrs)."""
        return {}

    history_outputs: tuple[Output, ...] = ()  # waveforms, stored with `history = true`

    def outputs_for(self, spec) -> tuple[Output, ...]:
        """The outputs a store of `spec` holds (the waveforms only with `history`)."""
        if "history" in self.parameters and spec.method_value("history"):
            return self.outputs + self.history_outputs
        return self.outputs

    def check(self, spec) -> None:
        """Raise ValueError for a spec the method cannot run (beyond parameter rules)."""

    def cost(self, spec, chunks: dict) -> float:
        """Estimated seconds of a block with these chunk sizes per axis."""
        groups = math.prod(n for a, n in chunks.items() if not self.is_vector(spec, a))
        points = math.prod(n for a, n in chunks.items() if self.is_vector(spec, a))
        return groups * (self.group_cost + points * self.point_seconds(spec))

    def empty(self, spec, values: dict, point_status: int) -> BlockResult:
        """A block of missing values (NaN, "") with every point at `point_status`."""
        shape = tuple(len(v) for v in values.values())
        extra = {d: len(c) for d, c in self.extra_coords(spec).items()}
        outputs = {}
        for out in self.outputs_for(spec):
            full = shape + tuple(extra[d] for d in out.extra_dims)
            outputs[out.name] = np.full(
                full,
                "" if out.dtype == "str" else np.nan,
                dtype=object if out.dtype == "str" else out.dtype,
            )
        return BlockResult(outputs, np.full(shape, point_status, dtype=np.int8), [])

    def compute(self, spec, values: dict, state=None, progress=None) -> BlockResult:
        """Evaluate a block: `values` maps each grid axis to its values in the block.

        state: the end state of the previous segment of a chained sweep (a block of a
        segmented sweep holds a single group); the block's own end state is returned
        in BlockResult.state.
        progress: called with the number of points just finished, after each group (a
        sweep: after each of its points)."""
        axes = list(values)
        result_block = self.empty(spec, values, POINT_OK)
        outputs, status, messages = (
            result_block.outputs,
            result_block.status,
            result_block.messages,
        )
        group_axes = [a for a in axes if not self.is_vector(spec, a)]
        vec_axes = [a for a in axes if self.is_vector(spec, a)]
        sub_shape = tuple(len(values[a]) for a in vec_axes)
        arrays = {}
        for a in vec_axes:
            shape = [-1 if b == a else 1 for b in vec_axes]
            if a == SAMPLE:  # rows: each sampled name varies along the sample axis
                arrays.update({k: np.reshape(v[values[a]], shape) for k, v in spec.sample.items()})
            else:
                arrays[a] = np.reshape(values[a], shape)
        for combo in itertools.product(*(range(len(values[a])) for a in group_axes)):
            index = tuple(
                combo[group_axes.index(a)] if a in group_axes else slice(None) for a in axes
            )
            fixed = {}
            for a, i in zip(group_axes, combo, strict=True):
                if a == SAMPLE:
                    fixed.update({k: _scalar(v[values[a][i]]) for k, v in spec.sample.items()})
                else:
                    fixed[a] = _scalar(values[a][i])
            counted = None if progress is None else _Counted(progress)
            try:
                overrides = {k: v for k, v in fixed.items() if k in SYSTEM_PARAMETERS}
                system = spec.resolve(fixed.get(SYSTEM_AXIS), overrides).system
                method_values = {k: fixed.get(k, spec.method_value(k)) for k in self.parameters}
                if state is not None:
                    method_values["_state"] = state
                if counted is not None:
                    method_values["_progress"] = counted
                result = self.compute_group(spec, system, method_values, arrays)
            except Exception as err:  # noqa: BLE001 - a failed point must not stop the survey
                status[index] = POINT_FAILED
                where = ", ".join(f"{k}={v!r}" for k, v in fixed.items()) or "all points"
                messages.append(f"{where}: {type(err).__name__}: {err}")
                continue
            finally:
                if counted is not None:  # what the group did not report itself
                    progress(max(0, math.prod(sub_shape) - counted.points))
            result_block.state = result.pop("_end_state", None)
            bad = np.broadcast_to(result.pop("_invalid", False), sub_shape)
            for name, value in result.items():
                target = outputs[name][index + (Ellipsis,)]
                target[...] = np.broadcast_to(value, sub_shape + target.shape[len(sub_shape) :])
            if np.any(bad):
                status[index] = np.where(bad, POINT_FAILED, status[index])
                where = ", ".join(f"{k}={v!r}" for k, v in fixed.items())
                messages.append(f"{where + ': ' if where else ''}{int(bad.sum())} {self.invalid}")
        return result_block

    def compute_group(self, spec, system, method_values: dict, arrays: dict) -> dict:
        raise NotImplementedError


class _Counted:
    """A progress callback that counts the points it passes on."""

    def __init__(self, progress):
        self.progress, self.points = progress, 0

    def __call__(self, points: int) -> None:
        self.points += points
        self.progress(points)


def check_stiffness(spec) -> None:
    """ValueError when the spec's stiffness_model needs data a system lacks (e.g.
    `fourier` for a system without Fourier data): a system never borrows another's."""
    for name in spec.system_names:
        system = spec.base_system(name)
        for mesh in MESHES:
            try:
                mesh_stiffness(system, mesh, spec.stiffness_model, with_tpm=False)
            except ValueError as err:
                raise ValueError(f"system {name!r}: {err}") from None


def _scalar(v):
    return v.item() if isinstance(v, np.generic) else v


class ModesMethod(Method):
    """Natural frequencies and mode types of the mean-stiffness model (Eq. 17)."""

    name = "modes"
    parameters = {}
    outputs = method_outputs(name)
    group_cost = 3e-4

    def extra_coords(self, spec):
        constrained = {"ring_fixed", "carrier_rotation_fixed"} & set(spec.grid)
        counts = [
            9 + 3 * system.n_planets if constrained else len(lumped_model(system).labels)
            for system in (spec.base_system(n) for n in spec.system_names)
        ]
        return {"mode_index": np.arange(1, max(counts) + 1)}

    def compute_group(self, spec, system, method_values, arrays):
        solution = modes(system, spec.stiffness_model, rigid=True)
        n = len(self.extra_coords(spec)["mode_index"])
        return {
            "natural_frequency": _pad(solution.frequency, np.nan, n),
            "mode_type": _pad(np.array(solution.types, dtype=object), "", n),
        }


def _pad(values, fill, n):
    """`values` followed by `fill` up to length n (fewer free coordinates)."""
    out = np.full(n, fill, dtype=values.dtype)
    out[: len(values)] = values
    return out


class PerturbationMethod(Method):
    """Peak resonant response from the perturbation solution (Eqs. 28-29)."""

    name = "perturbation"
    parameters = _settings("mode", "mesh_order")
    outputs = method_outputs(name)
    invalid = "point(s) with an invalid relief shape (relief length outside (0, contact_ratio/2])"
    vector_axes = _vectorised(name)
    group_cost = 3e-3
    point_cost = 1e-7

    def check(self, spec):
        # A system without the requested mode gets NaN and a point status (compute_group
        # raises for it); only a mode that no system of the spec has is bad input.
        available = {}
        for name in spec.system_names:
            solution = modes(spec.base_system(name), spec.stiffness_model)
            available[name] = solution.types.count("rotational")
        if max(available.values()) == 0:
            solution.rotational(1)  # raises, saying why there is no rotational mode
        wanted = spec.grid.get("mode", [spec.method_value("mode")])
        for m in wanted:
            if m > max(available.values()):
                raise ValueError(
                    f"parameter 'mode' = {int(m)!r} is out of range: expected 1 to "
                    f"{max(available.values())} (rotational modes of {spec.system!r})"
                )
        orders = spec.grid.get("mesh_order", [spec.method_value("mesh_order")])
        for name in spec.system_names:  # never padded beyond a Fourier table
            last = available_orders(spec.base_system(name), spec.stiffness_model)[-1]
            for order in orders:
                if order > last:
                    raise ValueError(
                        f"parameter 'mesh_order' = {int(order)!r} is out of range: expected "
                        f"1 to {last}, the last harmonic of the Fourier stiffness table of "
                        f"system {name!r}"
                    )

    def coordinates(self, spec):
        """The mesh order as a scalar coordinate when it is not a grid axis: every
        output says which order's resonance it is."""
        if "mesh_order" in spec.grid:
            return {}
        p = PARAMETERS["mesh_order"]
        attrs = {"units": p.unit, "long_name": p.description}
        return {"mesh_order": ((), np.int64(spec.method_value("mesh_order")), attrs)}

    def outputs_for(self, spec):
        if not spec.optimise:
            return self.outputs
        by_name = {o.name: o for o in self.outputs}
        found = [by_name[n] for n in ("natural_frequency", "resonant_mesh_frequency",
                                      "phasing_cancelled")]  # fmt: skip
        found.append(
            Output(
                "excited",
                "1",
                f"1 where {spec.objective} is excited, 0 where it is below 1e-6 of the "
                "gear's largest unmodified value (rotational modes, mesh orders 1-5) at "
                "zero relief and at both bounds: no optimum (optimal amounts NaN)",
            )
        )
        for name in spec.optimise:
            found.append(
                Output(
                    f"optimal_{name}",
                    "m",
                    f"{PARAMETERS[name].description} minimising {spec.objective} "
                    "(exact, perturbation solution)",
                )
            )
        for name in PEAK_OUTPUTS:
            long_name = by_name[name].long_name
            found.append(Output(f"optimal_{name}", "m", f"{long_name}, optimal relief"))
            found.append(
                Output(
                    f"unmodified_{name}",
                    "m",
                    f"{long_name}, no relief on the optimised meshes ("
                    + ", ".join(spec.optimise)
                    + " = 0)",
                )
            )
        return tuple(found)

    def compute_group(self, spec, system, method_values, arrays):
        solution = PerturbationSolution(
            system, spec.stiffness_model, method_values["mode"], method_values["mesh_order"]
        )
        relief = {k: arrays[k] for k in RELIEF_PARAMETERS if k in arrays}
        damping = arrays.get("damping_ratio")
        peaks = solution.peaks(damping, **relief)
        result = {
            "natural_frequency": solution.natural_frequency,
            "resonant_mesh_frequency": solution.resonant_mesh_frequency,
            "phasing_cancelled": float(not solution.phasing_excites()),
        }
        if not spec.optimise:
            result.update({name: peaks[name] for name in PEAK_OUTPUTS})
            result.update(solution.mesh_forces(damping, **relief))
            result["_invalid"] = np.isnan(peaks["sun_rotation_peak"])
            return result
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
        result["excited"] = np.where(quiet, 0.0, 1.0)
        for name in spec.optimise:
            result[f"optimal_{name}"] = np.where(quiet, np.nan, best[name])
        for name in PEAK_OUTPUTS:
            result[f"optimal_{name}"] = optimal[name]
            result[f"unmodified_{name}"] = unmodified[name]
        result["_invalid"] = np.isnan(optimal["sun_rotation_peak"])
        return result


def _planet_numbers(spec) -> np.ndarray:
    """Planet numbers 1..N of the largest system of the spec (the `planet` dimension)."""
    return np.arange(1, max(spec.base_system(n).n_planets for n in spec.system_names) + 1)


HISTORY_LIMIT = 2_000_000_000  # bytes of waveforms a store may hold (uncompressed)


def _history_values(waves: dict, n_planets: int, planets: int) -> dict:
    """Method outputs from waveforms (mesh rows: sun meshes then ring meshes), the
    per-planet ones padded with NaN up to `planets`; leading axes kept."""

    def pad(v):
        width = [(0, 0)] * v.ndim
        width[-2] = (0, planets - v.shape[-2])
        return np.pad(v, width, constant_values=np.nan)

    deflection, force = waves["mesh_deflection"], waves["mesh_force"]
    return {
        "sun_rotation_history": waves["sun_rotation"],
        "sun_mesh_deflection_history": pad(deflection[..., :n_planets, :]),
        "ring_mesh_deflection_history": pad(deflection[..., n_planets:, :]),
        "sun_mesh_force_history": pad(force[..., :n_planets, :]),
        "ring_mesh_force_history": pad(force[..., n_planets:, :]),
        "planet_bearing_load_history": pad(waves["bearing_load"]),
    }


def check_history_size(spec, method) -> None:
    """ValueError when the waveforms of `history = true` would pass HISTORY_LIMIT."""
    if not spec.method_value("history"):
        return
    extra = {d: len(v) for d, v in method.extra_coords(spec).items()}
    size = spec.size * sum(
        8 * math.prod(extra[d] for d in o.extra_dims) for o in method.history_outputs
    )
    if size > HISTORY_LIMIT:
        raise ValueError(
            f"parameter 'history' = true would store {size / 1e9:,.2f} GB of waveforms "
            f"({spec.size:,} points): expected at most {HISTORY_LIMIT / 1e9:,.0f} GB; "
            "record fewer points or fewer record_cycles"
        )


class TimeDomainMethod(Method):
    """Slow sweep of mesh frequency with every tooth pair's contact (model 1)."""

    name = "timedomain"
    parameters = _settings(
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
    vector_axes = _vectorised(name)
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
        out = {"planet": _planet_numbers(spec), "mesh_order": np.arange(1, MESH_ORDERS + 1)}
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
            for name, units, long_name in (
                ("torque", "N m", "input torque of each load case (on the input member)"),
                ("input_speed", "rad/s", "speed of the input member in each load case"),
                ("share", "1", "share of the operating time of each load case (sum 1)"),
            ):
                attrs = {"units": units, "long_name": long_name}
                out[f"load_case_{name}"] = ((LOAD_CASE,), spec.duty_cycle[name], attrs)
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
        # numba compiles on import: only time-domain surveys pay for it
        from ..gears.timedomain import TimeDomainModel, sweep_outputs

        driven, held = method_values["input_member"], method_values["fixed_member"]
        axis = next((a for a in SPEED_AXES if a in arrays), None)
        if axis == "input_speed" or (axis is None and method_values["input_speed"] is not None):
            speed = np.ravel(arrays.get("input_speed", method_values["input_speed"]))
            frequencies = mesh_frequency(system, speed, driven, held)
        else:
            frequencies = np.ravel(arrays.get("mesh_frequency", method_values["mesh_frequency"]))
        # The input torque acts on the input member; the model loads the meshes through
        # the sun with the equivalent sun torque.
        system = system.replace(torque=float(sun_torque(system, system.torque, driven)))
        model = TimeDomainModel(
            system,
            spec.stiffness_model,
            method_values["steps_per_cycle"],
            fixed_member=held,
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
        planets = len(_planet_numbers(spec))
        out = {}
        if result.history is not None:
            waves = _history_values(result.history, system.n_planets, planets)
            waves["history_time"] = result.history["time"]
            out.update({k: v.reshape(shape + v.shape[1:]) for k, v in waves.items()})
        for k, v in store_values(self.outputs, sweep_outputs(result)).items():
            if k == "planet_load_share":  # padded with NaN up to the largest system
                v = np.pad(v, ((0, 0), (0, planets - v.shape[1])), constant_values=np.nan)
            out[k] = v.reshape(shape + v.shape[1:])
        # Eq. 28 follows the whole sweep (its jumps depend on the path), then this segment
        whole = frequencies
        if axis == "input_speed":
            whole = mesh_frequency(system, np.ravel(spec.grid[axis]), driven, held)
        elif axis is not None:
            whole = np.ravel(spec.grid[axis])
        first = int(np.flatnonzero(whole == frequencies[0])[0])
        along = perturbation_sweep(system, spec.stiffness_model, whole)
        out.update(
            {k: v[first : first + frequencies.size].reshape(shape) for k, v in along.items()}
        )
        out["_invalid"] = ~result.ok.reshape(shape)
        out["_end_state"] = result.end_state
        return out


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


class StaticMethod(Method):
    """Loaded STE of the sun-planet and ring-planet pairs, static deflection, mesh
    forces and planet bearing loads of the whole gear over one mesh cycle."""

    name = "static"
    parameters = _settings("history")
    outputs = method_outputs(name)
    history_outputs = method_waveforms(name)
    group_cost = 0.03

    def extra_coords(self, spec):
        out = {"planet": _planet_numbers(spec), "mesh_order": np.arange(1, MESH_ORDERS + 1)}
        if spec.method_value("history"):
            out["mesh_position"] = np.arange(STATIC_SAMPLES) / STATIC_SAMPLES
        return out

    def check(self, spec):
        check_sweepable(spec, self)
        check_history_size(spec, self)

    def compute_group(self, spec, system, method_values, arrays):
        planets = len(_planet_numbers(spec))
        out = store_values(self.outputs, static_summary(system, spec.stiffness_model))
        if method_values["history"]:
            waves = static_waveforms(system, spec.stiffness_model)
            history = _history_values(waves, system.n_planets, planets)
        for name, value in out.items():
            if name.startswith(("planet_", "static_planet_")):  # NaN beyond this system's planets
                out[name] = np.pad(value, (0, planets - value.size), constant_values=np.nan)
        if method_values["history"]:
            out.update(history)
        return out


METHODS: dict[str, Method] = {
    m.name: m for m in (ModesMethod(), PerturbationMethod(), TimeDomainMethod(), StaticMethod())
}
