"""A mesh's tooth-pair stiffness from the drawing, fitted to the gear system.

`survey.gears.tooth_stiffness` computes one tooth pair's stiffness along its
contact from the tooth geometry (potential energy method). This module puts it
on the system's terms: computed once per drawing and load (the curve is the same
for every survey point of a system and torque), its ages rescaled to the
system's contact ratio when that is stated, and its level to a stated mean
mesh stiffness; and the summaries the other stiffness models read (the mean,
and the single- and double-contact means of the rectangular model).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from .stiffness import MeshStiffness, curve_mean
from .tooth_stiffness import MESH_GEARS, mesh_pair_stiffness

__all__ = [
    "contact_means",
    "curve_mean",
    "fit_pair_curves",
    "geometry_pair_stiffness",
    "mesh_drawing",
    "mesh_pair_arguments",
]

# Phase samples per cycle of the single- and double-contact means.
_MEAN_SAMPLES = 2048


def mesh_drawing(quantities: dict, mesh: str) -> dict:
    """The `mesh_contact_path` keywords of `mesh` ("sun": sun-planet, "ring": ring-planet)
    from drawing quantities (SI, the schema's names): teeth, profile shifts and tip radii
    of (driver, driven), module, pressure angle, centre distance and the cutting tools.

    The driver comes first: the sun drives its planet, the planet the ring (carrier frame).
    """
    q = quantities
    gears = MESH_GEARS[mesh == "ring"]
    return dict(
        teeth=tuple(q[f"{g}_teeth"] for g in gears),
        module=q["module"],
        pressure_angle=q["pressure_angle"],
        profile_shifts=tuple(q[f"{g}_profile_shift"] for g in gears),
        tip_radii=tuple(q[f"{g}_tip_diameter"] / 2 for g in gears),
        centre_distance=q["centre_distance"],
        internal=mesh == "ring",
        dedendum_coefficient=q["dedendum_coefficient"],
        rack_fillet_radius_coefficient=q["rack_fillet_radius_coefficient"],
        ring_cutter_teeth=q["ring_cutter_teeth"],
    )


def mesh_pair_arguments(
    quantities: dict, mesh: str, *, face_width: float, load: float, inner_radii: tuple
) -> dict:
    """The `mesh_pair_stiffness` keywords of `mesh`: `mesh_drawing` and each gear's
    Young's modulus [Pa] and Poisson's ratio [1] from the quantities, with the face width
    [m], the mesh's normal load [N] and the bore radii (driver, driven) [m] (the ring's
    None)."""
    gears = MESH_GEARS[mesh == "ring"]
    return dict(
        mesh_drawing(quantities, mesh),
        face_width=face_width,
        youngs_moduli=tuple(quantities[f"{g}_youngs_modulus"] for g in gears),
        poisson_ratios=tuple(quantities[f"{g}_poisson_ratio"] for g in gears),
        load=load,
        inner_radii=inner_radii,
    )


def geometry_pair_stiffness(**arguments):
    """(without relief, with relief) PairStiffness of one mesh from its `mesh_pair_stiffness`
    keywords in SI (`mesh_pair_arguments`); cached on the drawing and load."""
    frozen = tuple(
        sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in arguments.items())
    )
    return _cached(frozen)


@functools.lru_cache(maxsize=256)
def _cached(frozen: tuple):
    return mesh_pair_stiffness(**dict(frozen))


def fit_pair_curves(pairs, contact_ratio: float, mean: float | None = None):
    """The (without, with relief) curves on the system's nominal contact ratio (ages
    scaled by contact_ratio / the geometry's) and, when given, scaled to the mean mesh
    stiffness `mean` [N/m] of the curve without relief."""
    plain, relieved = pairs
    stretch = contact_ratio / plain.contact_ratio
    if abs(stretch - 1.0) < 1e-9:  # the system's own involute contact, to round-off
        stretch = 1.0
    level = 1.0 if mean is None else mean / (curve_mean(plain) * stretch)
    if stretch == 1.0 and level == 1.0:
        return plain, relieved
    return tuple(
        dataclasses.replace(
            p,
            ages=p.ages * stretch,
            stiffness=p.stiffness * level,
            contact_ratio=contact_ratio,
            start=p.start * stretch,
            end=p.end * stretch,
        )
        for p in (plain, relieved)
    )


def contact_means(pair) -> tuple[float, float]:
    """(single-contact mean, double-contact mean) [N/m] of the mesh the curve makes, over
    the nominal zones (double contact the first contact_ratio - 1 cycles after a pair
    enters); NaN for a contact ratio above 2 (no such two zones). Of the curve cut at
    the nominal path, the zones hold one and two pairs exactly."""
    cr = pair.contact_ratio
    if cr > 2:
        return math.nan, math.nan
    tau = (np.arange(_MEAN_SAMPLES) + 0.5) / _MEAN_SAMPLES
    total = MeshStiffness(mean=curve_mean(pair), pair=pair, entry=0.0).evaluate(tau)
    double = tau < cr - 1
    return float(total[~double].mean()), float(total[double].mean())
