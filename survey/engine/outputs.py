"""The output schema: every output variable a survey store holds, declared once
beside the parameter schema (`survey/gears/schema.py`).

Each declaration gives the store name, the SI unit of the stored values, the display
unit a person reads it in (figures, reports), the long_name, the methods that
produce it, its extra trailing dimensions, its duty-cycle combination and whether it
is declared per mesh type. A name with "{mesh}" is expanded to one output per mesh
type of `survey.gears.names.MESHES` ("{label}" becomes the mesh's label, e.g.
"sun-planet"). Where two methods store one name with a different shape or wording,
`extra_dims` and `long_name` map each method to its own.

The physics layer (`survey.gears`) names its results in its own words ("sun_ste_rms",
"planet_load_share"); `source` gives that name where it is not the store's, and
`store_values` maps a method's physics results to store names.

Everything else is derived from this table: the methods' outputs, the duty-cycle
rules, the display units of the figures and docs/outputs.md.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ..gears import MODE_TYPES, PEAK_OUTPUTS
from ..gears.names import MESH_LABELS, MESHES
from ..gears.schema import PARAMETERS

__all__ = [
    "DUTY_RULES",
    "OUTPUTS",
    "Output",
    "duty_rules",
    "method_waveforms",
    "method_outputs",
    "optimum_outputs",
    "output_display_unit",
    "store_values",
    "with_dims",
]


@dataclass(frozen=True)
class Output:
    """One output variable of one method: name, SI units, long_name, extra trailing
    dims, dtype; its display unit and its duty-cycle rule ("rms", "max", "mean" or
    None: not combined over load cases)."""

    name: str
    units: str
    long_name: str
    extra_dims: tuple[str, ...] = ()
    dtype: str = "float64"
    display: str = ""
    duty: str | None = None
    source: str = ""  # the physics layer's name of the quantity (default: `name`)

    @property
    def display_unit(self) -> str:
        return self.display or self.units

    @property
    def physics(self) -> str:
        return self.source or self.name


@dataclass(frozen=True)
class _Declared:
    """One declaration of the table (before expansion per mesh and method)."""

    name: str
    units: str
    display: str
    long_name: str | dict
    methods: tuple[str, ...]
    extra_dims: tuple[str, ...] | dict = ()
    duty: str | None = None
    dtype: str = "float64"
    history: bool = False  # a waveform, stored with `history = true`
    source: str | dict = ""  # the physics layer's name (per method), when not `name`

    def output(self, method: str, mesh: str | None = None) -> Output:
        def pick(value):
            return value[method] if isinstance(value, dict) else value

        words = {"mesh": mesh, "label": MESH_LABELS.get(mesh, "")}
        dims = tuple(d.format(**words) for d in pick(self.extra_dims))
        return Output(
            self.name.format(**words),
            self.units,
            pick(self.long_name).format(**words),
            dims,
            self.dtype,
            self.display,
            self.duty,
            pick(self.source).format(**words),
        )

    def expand(self, method: str) -> tuple[Output, ...]:
        if "{mesh}" in self.name:
            return tuple(self.output(method, mesh) for mesh in MESHES)
        return (self.output(method),)


_MO, _PT, _TD, _ST = "modes", "perturbation", "timedomain", "static"
# Waveforms: along time over the recorded cycles (time domain) or along the mesh
# position over one mesh cycle (static).
_ALONG = {_TD: "time", _ST: "mesh_position"}
_WHERE = {_TD: "over the recorded cycles", _ST: "over one mesh cycle"}


def _waves(text: str) -> dict:
    return {m: text.format(where=w, mesh="{mesh}", label="{label}") for m, w in _WHERE.items()}


_TABLE = (
    # -- modes and resonances -------------------------------------------------------------
    _Declared(
        "natural_frequency", "Hz", "Hz",
        {_MO: "natural frequency", _PT: "natural frequency of the resonant mode"},
        (_MO, _PT), {_MO: ("mode_index",), _PT: ()},
    ),
    _Declared(
        "mode_type", "1", "1", "mode type (" + ", ".join(MODE_TYPES) + ")", (_MO,),
        ("mode_index",), dtype="str",
    ),
    _Declared(
        "resonant_mesh_frequency", "Hz", "Hz",
        "mesh frequency of the resonance at mesh_order l (natural frequency / l)", (_PT,),
    ),
    _Declared(
        "phasing_cancelled", "1", "1",
        "1 where the planet phasing cancels mesh_order l's forcing of the mode "
        "(equally spaced planets: unless l z_s is divisible by N), else 0",
        (_PT,),
    ),
    _Declared(
        "sun_rotation_peak", "m", "um", "peak sun rotational deflection u_s at resonance",
        (_PT,),
    ),
    _Declared(
        "planet_rotation_peak", "m", "um", "peak planet rotational deflection u_n at resonance",
        (_PT,),
    ),
    _Declared(
        "planet_translation_peak", "m", "um",
        "peak planet translational deflection at resonance", (_PT,),
    ),
    _Declared(
        "{mesh}_mesh_force_amplitude", "N", "kN",
        "dynamic {label} mesh force amplitude at resonance, first-order estimate "
        "k_mean |b_n . v| a (largest over the planets)",
        (_PT,),
    ),
    # -- time-domain deflections ----------------------------------------------------------
    _Declared(
        "sun_rotation_rms", "m", "um", "RMS (mean removed) of sun rotational deflection u_s",
        (_TD,), duty="rms",
    ),
    _Declared(
        "planet_rotation_rms", "m", "um",
        "largest RMS (mean removed) of planet rotational deflection u_n", (_TD,), duty="rms",
    ),
    _Declared(
        "planet_translation_rms", "m", "um",
        "largest RMS (mean removed) of planet translational deflection", (_TD,), duty="rms",
    ),
    _Declared(
        "contact_loss", "1", "1",
        "fraction of the recorded time with a mesh out of contact (tooth separation)",
        (_TD,), duty="mean",
    ),
    *(
        _Declared(
            f"perturbation_{name}_rms", "m", "um",
            f"{name.replace('_', ' ')} RMS from the perturbation solution (Eq. 28) along "
            "the same sweep, nearest rotational mode",
            (_TD,), duty="rms",
        )
        for name in ("sun_rotation", "planet_rotation", "planet_translation")
    ),
    _Declared(
        "pair_contact_loss", "1", "1",
        "fraction of the recorded time with any tooth pair out of contact "
        "(includes separation designed in by relief)",
        (_TD,), duty="mean",
    ),
    # -- mesh forces, dynamic factor, DTE (per mesh type) ---------------------------------
    _Declared(
        "{mesh}_mesh_force_peak", "N", "kN",
        "largest dynamic {label} mesh force (sum over tooth pairs of k_b max(delta - h_b, 0)) "
        "over the recorded cycles and the planets",
        (_TD,), duty="max",
    ),
    _Declared(
        "{mesh}_mesh_force_rms", "N", "kN",
        "largest RMS (mean included) of the dynamic {label} mesh force over the planets",
        (_TD,), duty="rms",
    ),
    _Declared(
        "{mesh}_static_mesh_force_peak", "N", "kN",
        {
            _TD: "largest static {label} mesh force over one mesh cycle and the planets "
            "(the reference of the dynamic factor)",
            _ST: "largest static {label} mesh force over one mesh cycle and the planets",
        },
        (_TD, _ST), duty="max", source={_TD: "", _ST: "{mesh}_mesh_force_peak"},
    ),
    _Declared(
        "{mesh}_dynamic_factor", "1", "1",
        {
            _PT: "dynamic factor K_v of the {label} mesh at resonance, first-order estimate: "
            "(mean mesh force + amplitude) / mean mesh force",
            _TD: "dynamic factor K_v of the {label} mesh: {mesh}_mesh_force_peak / "
            "{mesh}_static_mesh_force_peak",
        },
        (_PT, _TD), duty="max",
    ),
    _Declared(
        "{mesh}_dte_peak_to_peak", "m", "um",
        "largest peak-to-peak dynamic transmission error (mesh deflection along the line of "
        "action) of the {label} meshes",
        (_TD,), duty="max",
    ),
    _Declared(
        "{mesh}_dte_orders", "m", "um",
        "largest amplitude over the planets of mesh orders 1-5 of the {label} dynamic "
        "transmission error",
        (_TD,), ("mesh_order",), duty="rms",
    ),
    # -- load sharing ---------------------------------------------------------------------
    _Declared(
        "load_sharing_factor", "1", "1",
        "planet load sharing factor K_gamma: largest recorded-peak planet bearing load / "
        "mean planet bearing load",
        (_TD,), duty="max",
    ),
    _Declared(
        "planet_load_share", "1", "1",
        "share of the total planet bearing load carried by each planet, averaged over the "
        "recorded cycles (1/N each when shared equally)",
        (_TD,), ("planet",),
    ),
    _Declared(
        "sun_rotation_orders", "m", "um",
        "amplitude of mesh orders 1-5 of the sun rotational deflection u_s",
        (_TD,), ("mesh_order",), duty="rms",
    ),
    _Declared("cycles_used", "1", "1", "mesh cycles integrated at the point", (_TD,)),
    # -- static transmission error and deflection -----------------------------------------
    _Declared(
        "ste_rms", "m", "um",
        "RMS (mean removed) of the loaded static transmission error of the isolated "
        "sun-planet pair under T/N",
        (_ST,), source="sun_ste_rms",
    ),
    _Declared(
        "ste_peak_to_peak", "m", "um", "peak-to-peak loaded static transmission error", (_ST,),
        source="sun_ste_peak_to_peak",
    ),
    _Declared(
        "sun_static_rms", "m", "um",
        "RMS (mean removed) of static sun rotational deflection over a mesh cycle", (_ST,),
        source="sun_rotation_rms",
    ),
    _Declared(
        "sun_static_peak_to_peak", "m", "um",
        "peak-to-peak static sun rotational deflection over a mesh cycle", (_ST,),
        source="sun_rotation_peak_to_peak",
    ),
    _Declared(
        "ste_orders", "m", "um",
        "amplitude of mesh orders 1-5 of the sun-planet loaded static transmission error",
        (_ST,), ("mesh_order",), source="sun_ste_orders",
    ),
    _Declared(
        "ring_ste_rms", "m", "um",
        "RMS (mean removed) of the loaded static transmission error of the isolated "
        "ring-planet pair under T/N",
        (_ST,),
    ),
    _Declared(
        "ring_ste_peak_to_peak", "m", "um",
        "peak-to-peak loaded static transmission error of the ring-planet pair", (_ST,),
    ),
    _Declared(
        "ring_ste_orders", "m", "um",
        "amplitude of mesh orders 1-5 of the ring-planet loaded static transmission error",
        (_ST,), ("mesh_order",),
    ),
    # -- static forces and bearing loads --------------------------------------------------
    _Declared(
        "planet_{mesh}_mesh_force_peak", "N", "kN",
        "largest static {label} mesh force of each planet over one mesh cycle",
        (_ST,), ("planet",),
    ),
    _Declared(
        "planet_bearing_load_mean", "N", "kN",
        "static planet bearing load of each planet, mean over one mesh cycle",
        (_ST,), ("planet",),
    ),
    _Declared(
        "planet_bearing_load_peak_to_peak", "N", "kN",
        "peak-to-peak fluctuation of each planet's static bearing load over one mesh cycle",
        (_ST,), ("planet",),
    ),
    _Declared(
        "static_planet_load_share", "1", "1",
        "share of the total static planet bearing load carried by each planet, mean over "
        "one mesh cycle (1/N each when shared equally)",
        (_ST,), ("planet",), source="planet_load_share",
    ),
    _Declared(
        "static_load_sharing_factor", "1", "1",
        "static load sharing factor: largest planet bearing load over one mesh cycle / mean "
        "planet bearing load",
        (_ST,), source="load_sharing_factor",
    ),
    # -- waveforms (history = true) -------------------------------------------------------
    _Declared(
        "sun_rotation_history", "m", "um", _waves("sun rotational deflection u_s {where}"),
        (_TD, _ST), {m: (a,) for m, a in _ALONG.items()}, history=True,
    ),
    _Declared(
        "{mesh}_mesh_deflection_history", "m", "um",
        _waves(
            "{label} mesh deflection delta_n along the line of action (transmission error) "
            "of each planet {where}"
        ),
        (_TD, _ST), {m: ("planet", a) for m, a in _ALONG.items()}, history=True,
    ),
    _Declared(
        "{mesh}_mesh_force_history", "N", "kN",
        _waves(
            "{label} mesh force (sum over tooth pairs of k_b max(delta - h_b, 0)) of each "
            "planet {where}"
        ),
        (_TD, _ST), {m: ("planet", a) for m, a in _ALONG.items()}, history=True,
    ),
    _Declared(
        "planet_bearing_load_history", "N", "kN",
        _waves("planet bearing load of each planet {where}"),
        (_TD, _ST), {m: ("planet", a) for m, a in _ALONG.items()}, history=True,
    ),
    _Declared(
        "history_time", "s", "ms",
        "time of each recorded sample (a full Runge-Kutta step) from the start of the "
        "recording",
        (_TD,), ("time",), history=True,
    ),
)  # fmt: skip


def _outputs(method: str, history: bool) -> tuple[Output, ...]:
    return tuple(
        out
        for d in _TABLE
        if method in d.methods and d.history == history
        for out in d.expand(method)
    )


def method_outputs(method: str) -> tuple[Output, ...]:
    """The outputs every store of `method` holds, in declaration order."""
    return _outputs(method, history=False)


def method_waveforms(method: str) -> tuple[Output, ...]:
    """The waveforms a store of `method` holds with `history = true`."""
    return _outputs(method, history=True)


# name -> its declaration for every method that stores it (the display unit and SI unit
# are one per name: a test keeps it so)
OUTPUTS: dict[str, Output] = {
    out.name: out for d in _TABLE for m in d.methods for out in d.expand(m)
}


def store_values(outputs, physics: dict) -> dict:
    """The physics results `physics` (physics names) under the store names of
    `outputs` (those the physics gave)."""
    return {o.name: physics[o.physics] for o in outputs if o.physics in physics}


def duty_rules() -> dict[str, str]:
    """Output name -> how it combines over the load cases of a duty cycle."""
    return {name: out.duty for name, out in OUTPUTS.items() if out.duty is not None}


DUTY_RULES = duty_rules()

# Outputs derived from a declared one by a prefix: the duty-cycle combination and the
# exact relief optimum (their unit and display unit are the declared output's).
_DERIVED_PREFIXES = ("duty_", "optimal_", "unmodified_")


def optimum_outputs(objective: str, optimised: tuple[str, ...]) -> tuple[Output, ...]:
    """The outputs of an exact relief optimum (method perturbation with `optimise`):
    whether `objective` is excited, the optimal amount of each of `optimised`, and
    each peak output at the optimum (`optimal_<peak>`) and with the optimised amounts
    0 (`unmodified_<peak>`), in the peak's units."""
    found = [
        Output(
            "excited",
            "1",
            f"1 where {objective} is excited, 0 where it is below 1e-6 of the "
            "gear's largest unmodified value (rotational modes, mesh orders 1-5) at "
            "zero relief and at both bounds: no optimum (optimal amounts NaN)",
        )
    ]
    for name in optimised:
        found.append(
            Output(
                f"optimal_{name}",
                PARAMETERS[name].unit,
                f"{PARAMETERS[name].description} minimising {objective} "
                "(exact, perturbation solution)",
            )
        )
    zero = ", ".join(optimised)
    for name in PEAK_OUTPUTS:
        peak = OUTPUTS[name]
        found.append(Output(f"optimal_{name}", peak.units, f"{peak.long_name}, optimal relief"))
        found.append(
            Output(
                f"unmodified_{name}",
                peak.units,
                f"{peak.long_name}, no relief on the optimised meshes ({zero} = 0)",
            )
        )
    return tuple(found)


def output_display_unit(name: str) -> tuple[str, str] | None:
    """(SI unit, display unit) of a stored output (also `duty_`, `optimal_` and
    `unmodified_` forms of one), or None for a name the schema does not declare."""
    for prefix in ("", *_DERIVED_PREFIXES):
        out = OUTPUTS.get(name.removeprefix(prefix)) if name.startswith(prefix) else None
        if out is not None:
            return out.units, out.display_unit
    return None


def with_dims(out: Output, lead: tuple[str, ...]) -> Output:
    """`out` with the dimensions `lead` before its extra dims (e.g. `load_case`)."""
    return replace(out, extra_dims=(*lead, *out.extra_dims))
