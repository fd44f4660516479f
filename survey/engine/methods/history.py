"""Waveforms of `history = true` (the time-domain and static methods): the store's
per-mesh outputs from the physics layer's mesh rows, and the size limit."""

from __future__ import annotations

import math

from .base import pad_planets

__all__ = ["HISTORY_LIMIT", "check_history_size", "history_values"]

HISTORY_LIMIT = 2_000_000_000  # bytes of waveforms a store may hold (uncompressed)


def history_values(waves: dict, n_planets: int, planets: int) -> dict:
    """Method outputs from waveforms, leading axes kept.

    Parameters
    ----------
    waves : the physics layer's waveforms along a last (time or mesh position) axis:
        `sun_rotation` [m] (the rotational coordinate), `mesh_deflection` [m] and
        `mesh_force` [N] with mesh rows of the sun meshes then the ring meshes,
        `bearing_load` [N] with a row per planet
    n_planets : the planets of this system
    planets : the `planet` dimension of the store (the largest system's planets);
        the per-planet outputs are padded with NaN up to it
    """
    deflection, force = waves["mesh_deflection"], waves["mesh_force"]

    def planet_rows(v):
        return pad_planets(v, planets, axis=-2)

    return {
        "sun_rotation_history": waves["sun_rotation"],
        "sun_mesh_deflection_history": planet_rows(deflection[..., :n_planets, :]),
        "ring_mesh_deflection_history": planet_rows(deflection[..., n_planets:, :]),
        "sun_mesh_force_history": planet_rows(force[..., :n_planets, :]),
        "ring_mesh_force_history": planet_rows(force[..., n_planets:, :]),
        "planet_bearing_load_history": planet_rows(waves["bearing_load"]),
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
