"""The resolved gear systems of a spec as store variables: every quantity of the
schema, named as its parameter, along `system` when the spec surveys several
systems (0-d otherwise), and the rotational natural frequencies.

A quantity that is also a grid axis (or sampled) stays a coordinate and is not
repeated here. Per-planet and per-mode dimensions are as long as the largest
system needs and padded with NaN.
"""

from __future__ import annotations

import numpy as np

from ..gears import modes
from ..gears.names import MESH_LABELS, SYSTEM_AXIS
from ..gears.schema import PARAMETERS
from ..gears.stiffness import system_model

__all__ = ["system_variables"]

_ROLES = ("model", "drawing", "derived")


def system_variables(spec) -> dict:
    """name -> (dims, values, attrs) of the resolved system quantities of `spec`."""
    names = spec.system_names
    resolved = [spec.resolve(n) for n in names]
    lead = (SYSTEM_AXIS,) if SYSTEM_AXIS in spec.grid else ()
    skip = set(spec.grid) | set(spec.sample) | set(spec.duty_cycle)

    def pick(values):
        values = np.asarray(values)
        return values if lead else np.array(values[0], dtype=values.dtype)

    out = {}
    for name, p in PARAMETERS.items():
        if p.role not in _ROLES or name in skip:
            continue
        attrs = {"units": p.unit, "long_name": p.description, "role": "system"}
        raw = [r.quantities.get(name, np.nan) for r in resolved]
        if p.kind == "angles":
            width = max(len(v) for v in raw)
            table = np.full((len(raw), width), np.nan)
            for i, v in enumerate(raw):
                table[i, : len(v)] = v
            out[name] = (lead + ("planet",), pick(table), attrs)
        elif p.kind == "bool":
            out[name] = (lead, pick(np.array(raw, dtype=bool)), attrs)
        elif p.kind == "int":
            out[name] = (lead, pick(np.array(raw, dtype=np.int64)), attrs)
        else:
            out[name] = (lead, pick(np.array(raw, dtype=float)), attrs)
    for mesh, label in MESH_LABELS.items():
        sources = [r.quantities[f"{mesh}_stiffness_source"] for r in resolved]
        used = [_model_used(spec, r.system, mesh) for r in resolved]
        out[f"{mesh}_stiffness_source"] = (
            lead,
            pick(np.array(sources, dtype=object)),
            {
                "units": "1",
                "role": "system",
                "long_name": f"source of the {label} mesh stiffness data "
                "(fourier, sampled, rectangular, geometry, iso6336 or constant)",
            },
        )
        out[f"{mesh}_stiffness_model"] = (
            lead,
            pick(np.array(used, dtype=object)),
            {
                "units": "1",
                "role": "system",
                "long_name": f"mesh stiffness model used for the {label} mesh "
                "(geometry, fourier, rectangular or constant)",
            },
        )
    frequencies = [_rotational(spec, r.system) for r in resolved]
    width = max(len(f) for f in frequencies)
    table = np.full((len(frequencies), max(width, 1)), np.nan)
    for i, f in enumerate(frequencies):
        table[i, : len(f)] = f
    out["rotational_natural_frequency"] = (
        lead + ("rotational_mode",),
        pick(table),
        {
            "units": "Hz",
            "role": "system",
            "long_name": "natural frequencies of the rotational modes (mean stiffness, "
            "the spec's fixed parameters)",
        },
    )
    return out


def _model_used(spec, system, mesh: str) -> str:
    return system_model(system, mesh) if spec.stiffness_model == "system" else spec.stiffness_model


def _rotational(spec, system) -> np.ndarray:
    try:
        solution = modes(system, spec.stiffness_model, rigid=True)
    except ValueError:
        return np.array([])  # no usable stiffness for this model: recorded by the method
    return np.array(
        [
            f
            for f, kind in zip(solution.frequency, solution.types, strict=True)
            if kind == "rotational"
        ]
    )
