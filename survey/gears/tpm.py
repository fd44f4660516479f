"""Tooth-pair timing and linear tip/root relief (model 1 of Bahk & Parker 2013).

A pair is in contact for contact_ratio mesh cycles after it enters. Along
its contact the relief of the entering flank falls linearly from the amount
to zero over `length` cycles, and that of the leaving flank rises from zero
to the amount over the last `length` cycles (Fig. 3: the sun's root relief
enters first, its tip relief leaves last). Where only the total stiffness is
known, the pairs in contact share it equally, k_b = k / n(t) (SPEC 1), and
the TPM excitation is F(t) = sum_b k_b h_b (Eq. 16).
"""

from __future__ import annotations

import numpy as np

from .stiffness import MeshStiffness

__all__ = ["excitation_harmonics", "pair_relief", "pairs_in_contact", "relief_profile"]

GRID = 4096  # samples per mesh cycle for the excitation's Fourier coefficients


def relief_profile(tau, contact_ratio: float, length) -> np.ndarray:
    """Relief h [per unit amount] of a pair `tau` cycles after it entered.

    Zero outside [0, contact_ratio); `length` [cycles] may be an array that
    broadcasts against tau (relief shapes along a leading axis).
    """
    tau = np.asarray(tau, dtype=float)
    length = np.asarray(length, dtype=float)
    entering = np.clip(1.0 - tau / length, 0.0, None)
    leaving = np.clip(1.0 - (contact_ratio - tau) / length, 0.0, None)
    inside = (tau >= 0) & (tau < contact_ratio)
    return np.where(inside, entering + leaving, 0.0)


def _pair_ages(t, contact_ratio: float, entry: float):
    """Time since entry [cycles] of each pair that may be in contact at t."""
    first = (np.asarray(t, dtype=float) - entry) % 1.0
    return [first + m for m in range(int(np.ceil(contact_ratio)))]


def pairs_in_contact(t, contact_ratio: float, entry: float) -> np.ndarray:
    """Number of tooth pairs n(t) in contact at times t [cycles]."""
    return sum((age < contact_ratio).astype(int) for age in _pair_ages(t, contact_ratio, entry))


def pair_relief(t, contact_ratio: float, entry: float, length) -> np.ndarray:
    """Sum over the pairs in contact of h_b(t) [per unit amount]; length broadcasts
    as a leading axis against t."""
    length = np.asarray(length, dtype=float)[..., None]
    return sum(relief_profile(age, contact_ratio, length)
               for age in _pair_ages(t, contact_ratio, entry))


def excitation_harmonics(stiffness: MeshStiffness, contact_ratio: float, entry: float,
                         length, n_harmonics: int = 1, grid: int = GRID):
    """Mean and harmonics of F(t) = sum_b k_b h_b for a unit relief amount.

    Parameters
    ----------
    stiffness : planet 1's mesh stiffness (the "with TPM" one) [N/m]
    contact_ratio : [1]
    entry : entry time of a new pair [mesh cycles]
    length : relief length(s) [mesh cycles], scalar or array of shapes
    n_harmonics : number L of harmonics
    grid : midpoint samples per mesh cycle

    Returns
    -------
    mean : F^(0) per metre of relief [N/m], shape of `length`
    harmonics : F^(l), l = 1..L [N/m], shape length.shape + (L,); F(t) =
        F^(0) + sum_l [F^(l) exp(j 2 pi l t) + cc]  (Eq. 16)

    Notes
    -----
    Everything is linear in the amount, so F for amount A is A times this.
    """
    t = (np.arange(grid) + 0.5) / grid
    share = stiffness.evaluate(t) / pairs_in_contact(t, contact_ratio, entry)
    l_ = np.arange(n_harmonics + 1)
    weights = share[:, None] * np.exp(-2j * np.pi * np.outer(t, l_)) / grid  # (G, L+1)
    coeffs = pair_relief(t, contact_ratio, entry, length) @ weights
    return coeffs[..., 0].real, coeffs[..., 1:]
