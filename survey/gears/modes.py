"""Natural modes of the mean-stiffness model (Eq. 17) and their classification
(Lin & Parker 1999: rotational, translational and planet modes)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .matrices import LumpedModel, lumped_model
from .parameters import GearSystem
from .stiffness import mesh_stiffness

__all__ = ["MODE_TYPES", "ModalSolution", "classify_modes", "mean_stiffness", "modes"]

MODE_TYPES = ("rotational", "translational", "planet", "coupled")
# Fraction of modal kinetic energy below which a group of coordinates is "still".
_STILL = 1e-8


@dataclass(frozen=True)
class ModalSolution:
    """Modes of K0 v = w^2 M v, mass-normalised (V^T M V = I).

    frequency [Hz], omega [rad/s], vectors (n_free, n_modes) [kg^-1/2],
    types: one of MODE_TYPES per mode, model: the LumpedModel used, and
    stiffness: K0 [N/m].
    """

    frequency: np.ndarray
    omega: np.ndarray
    vectors: np.ndarray
    types: tuple[str, ...]
    model: LumpedModel
    stiffness: np.ndarray

    def rotational(self, number: int) -> int:
        """Column of the `number`-th rotational mode (1 = lowest)."""
        found = [i for i, kind in enumerate(self.types) if kind == "rotational"]
        if not found:
            raise ValueError(
                "the system has no rotational mode: its planet spacing couples rotation "
                "and translation in every mode (Lin & Parker), and the perturbation "
                "solution needs a non-degenerate rotational mode; expected equally spaced "
                "or diametrically opposed planets (planet_angles)"
            )
        if not 1 <= number <= len(found):
            raise ValueError(
                f"parameter 'mode' = {number!r} is invalid: expected 1 to "
                f"{len(found)} (the system has {len(found)} rotational modes)"
            )
        return found[number - 1]


def mean_stiffness(system: GearSystem, model: LumpedModel, stiffness_model: str) -> np.ndarray:
    """K0 [N/m]: bearings plus every mesh at its mean stiffness (no TPM)."""
    k_sun = mesh_stiffness(system, "sun", stiffness_model, with_tpm=False).mean
    k_ring = mesh_stiffness(system, "ring", stiffness_model, with_tpm=False).mean
    return model.stiffness(k_sun, k_ring)


def modes(system: GearSystem, stiffness_model: str = "fourier") -> ModalSolution:
    """Mass-normalised modes of the mean-stiffness model, lowest first.

    Raises ValueError if the constrained system has a rigid-body motion.
    """
    model = lumped_model(system)
    k0 = mean_stiffness(system, model, stiffness_model)
    eigenvalues, vectors = scipy.linalg.eigh(k0, model.mass)
    if eigenvalues[0] <= 1e-9 * eigenvalues[-1]:
        raise ValueError(
            "the system has a rigid-body motion (zero natural frequency): "
            "expected ring_fixed, carrier_rotation_fixed or torsional "
            "stiffness that hold every rotation"
        )
    omega = np.sqrt(eigenvalues)
    return ModalSolution(
        frequency=omega / (2 * np.pi),
        omega=omega,
        vectors=vectors,
        types=classify_modes(model, vectors),
        model=model,
        stiffness=k0,
    )


def classify_modes(model: LumpedModel, vectors: np.ndarray) -> tuple[str, ...]:
    """Mode type from where the kinetic energy sits.

    planet: no central-member motion; rotational: central members rotate
    without translating; translational: central members translate without
    rotating; coupled: both (unequal planet spacing can break the structure).
    """
    energy = np.diag(model.mass)[:, None] * vectors**2
    energy /= energy.sum(axis=0)
    central = np.array([lbl.split("_")[0] in ("carrier", "ring", "sun") for lbl in model.labels])
    rotation = np.array([lbl.endswith("_u") for lbl in model.labels])
    translation_energy = energy[central & ~rotation].sum(axis=0)
    rotation_energy = energy[central & rotation].sum(axis=0)
    types = []
    for tr, rot in zip(translation_energy, rotation_energy, strict=True):
        if tr < _STILL and rot < _STILL:
            types.append("planet")
        elif tr < _STILL:
            types.append("rotational")
        elif rot < _STILL:
            types.append("translational")
        else:
            types.append("coupled")
    return tuple(types)
