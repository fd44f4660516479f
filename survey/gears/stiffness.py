"""Mesh stiffness models, mesh timing and planet mesh phasing.

Time t is in mesh cycles from the origin of Fig. 2 of Bahk & Parker (2013);
k(t) = k_mean + sum_l [c_l exp(j 2 pi l t) + cc] (Eq. 13). Planet n's mesh
lags planet 1's by a delay gamma_n (cycles): k_n(t) = k_1(t - gamma_n).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .names import MESHES
from .parameters import GearSystem

__all__ = [
    "STIFFNESS_MODELS",
    "MeshStiffness",
    "curve_mean",
    "curve_transform",
    "mesh_stiffness",
    "mesh_timing",
    "pair_transform",
    "planet_delays",
    "system_model",
]

# "system": each mesh as its system declares (its pair stiffness curve where the geometry
# source gave one, fourier where it has Fourier or sampled data, rectangular where it has
# single/double-contact stiffnesses, else constant).
STIFFNESS_MODELS = ("system", "fourier", "rectangular", "constant")


@dataclass(frozen=True)
class MeshStiffness:
    """Periodic mesh stiffness of planet 1's mesh.

    mean [N/m]; one of: a Fourier table (harmonics l = 1..L [N/m]); a
    rectangular wave (k_min, k_max [N/m], double-contact width [cycles] and
    centre [cycles]); or one tooth pair's stiffness curve k_b(age) (`pair`, a
    `survey.gears.tooth_stiffness.PairStiffness`, ages in cycles since the pair's
    nominal entry) with the entry time of planet 1's pairs [cycles], the mesh being
    the sum of the pairs in contact. The last two have harmonics to any order in
    closed form.
    """

    mean: float
    table: tuple[complex, ...] = ()
    k_min: float = math.nan
    k_max: float = math.nan
    width: float = math.nan
    centre: float = math.nan
    pair: object = None
    entry: float = math.nan

    @property
    def is_rectangular(self) -> bool:
        return not math.isnan(self.width)

    @property
    def is_pair_curve(self) -> bool:
        return self.pair is not None

    def harmonics(self, n_harmonics: int) -> np.ndarray:
        """Complex c_l [N/m] for l = 1..n_harmonics (zero beyond a table's end).

        A pair curve's mesh, a new pair entering every cycle at t = entry (+ any integer),
        unfolds one cycle of k onto the whole age axis, so
        c_l = exp(-j 2 pi l entry) int k_b(a) exp(-j 2 pi l a) da, exactly for the
        piecewise-linear k_b (`pair_transform`; its mean is `curve_mean`).
        """
        l_ = np.arange(1, n_harmonics + 1)
        if self.is_pair_curve:
            return pair_transform(self.pair, l_) * np.exp(-2j * np.pi * l_ * self.entry)
        if self.is_rectangular:
            # c_l = dk / T int_{zone} exp(-j 2 pi l t) dt over a zone of `width` cycles.
            dk = self.k_max - self.k_min
            return (
                dk
                * np.sin(np.pi * l_ * self.width)
                / (np.pi * l_)
                * np.exp(-2j * np.pi * l_ * self.centre)
            )
        out = np.zeros(n_harmonics, dtype=complex)
        m = min(n_harmonics, len(self.table))
        out[:m] = self.table[:m]
        return out

    def evaluate(self, t, delay=0.0, n_harmonics: int | None = None) -> np.ndarray:
        """k(t - delay) [N/m] at times t [cycles].

        The rectangular wave is evaluated exactly unless n_harmonics is given;
        a Fourier table is summed over its length (or n_harmonics terms).
        """
        tau = np.asarray(t, dtype=float) - delay
        if self.is_pair_curve and n_harmonics is None:
            return self.pairs(tau, self.pair.contact_ratio, self.entry)[1].sum(axis=-1)
        if self.is_rectangular and n_harmonics is None:
            phase = (tau - self.centre + 0.5) % 1.0 - 0.5
            return np.where(np.abs(phase) < self.width / 2, self.k_max, self.k_min)
        n = len(self.table) if n_harmonics is None else n_harmonics
        c = self.harmonics(n)
        l_ = np.arange(1, n + 1)
        wave = np.exp(2j * np.pi * np.multiply.outer(tau, l_)) @ c
        return self.mean + 2 * wave.real

    def slots(self, contact_ratio: float) -> int:
        """Tooth pairs that may be in contact at once (the slots of `pairs`)."""
        if self.is_pair_curve:
            return math.ceil(self.pair.end) - math.floor(self.pair.start)
        return math.ceil(contact_ratio)

    def pairs(self, t, contact_ratio: float, entry: float) -> tuple[np.ndarray, np.ndarray]:
        """Ages [cycles since nominal entry] and stiffness k_b [N/m] of every tooth pair
        that may be in contact at times t [cycles], shape t.shape + (slots,).

        A pair curve gives each pair its own k_b(age), zero outside its loaded contact
        (which may start before age 0 and end after the contact ratio). The other
        models know only the mesh total, which the pairs in contact share equally,
        k_b = k / n (docs/model.md); a pair is in contact for ages in [0, contact_ratio).
        """
        t = np.asarray(t, dtype=float)
        first = ((t - entry) % 1.0)[..., None]
        if self.is_pair_curve:
            ages = first + np.arange(self.slots(contact_ratio)) + math.floor(self.pair.start)
            return ages, self.pair(ages)
        ages = first + np.arange(self.slots(contact_ratio))
        inside = ages < contact_ratio
        share = self.evaluate(t) / np.maximum(inside.sum(axis=-1), 1)
        return ages, np.where(inside, share[..., None], 0.0)


def curve_transform(ages, values, orders) -> np.ndarray:
    """int k(tau) exp(-j 2 pi l tau) dtau [N/m cycles] of the piecewise-linear curve
    through (ages, values), zero outside, exactly, for each order l (l = 0: its area)."""
    ages, values = np.asarray(ages, dtype=float), np.asarray(values, dtype=float)
    a, width = ages[:-1], np.diff(ages)
    orders = np.asarray(orders, dtype=float)[:, None]
    theta = -2 * np.pi * orders * width  # z = j theta over a segment, (orders, segments)
    # int_0^1 (1 - s) exp(z s) ds and int_0^1 s exp(z s) ds: closed forms, and their series
    # where theta is small (a steep segment: the closed forms lose every digit there)
    small = np.abs(theta) < 1e-2
    th = np.where(small, 1.0, theta)
    ez = np.cos(th) + 1j * np.sin(th)
    right = (ez * (1 - 1j * th) - 1) / (th * th)
    left = (1 + 1j * th - ez) / (th * th)
    z = 1j * theta[small]
    right[small] = 1 / 2 + z / 3 + z * z / 8 + z * z * z / 30
    left[small] = 1 / 2 + z / 6 + z * z / 24 + z * z * z / 120
    angle = -2 * np.pi * orders * a
    phase = np.cos(angle) + 1j * np.sin(angle)
    return (width * phase * (values[:-1] * left + values[1:] * right)).sum(axis=-1)


def pair_transform(pair, orders) -> np.ndarray:
    """int k_b(a) exp(-j 2 pi l a) da [N/m cycles] of a pair curve over its contact
    [start, end] (zero outside, as the curve evaluates), exactly, for each order l."""
    inside = pair.ages[(pair.ages > pair.start) & (pair.ages < pair.end)]
    knots = np.concatenate([[pair.start], inside, [pair.end]])
    return curve_transform(knots, np.interp(knots, pair.ages, pair.stiffness), orders)


def curve_mean(pair) -> float:
    """Mean mesh stiffness [N/m] of pairs entering once a cycle: the curve's area."""
    return float(pair_transform(pair, [0])[0].real)


def mesh_timing(s: GearSystem, mesh: str) -> tuple[float, float]:
    """(contact_ratio, entry time [cycles]) of planet 1's `mesh` ("sun" or "ring").

    A tooth pair is in contact for contact_ratio cycles after it enters; a new
    pair enters every cycle at entry + integer, which starts a double-contact
    zone of (contact_ratio - 1) cycles. The ring zone's centre lies gamma_sr /
    (2 pi) cycles after the sun zone's centre.
    """
    sun_cr = s.sun_contact_ratio
    if mesh == "sun":
        return sun_cr, s.sun_contact_start
    centre = s.sun_contact_start + (sun_cr - 1) / 2 + s.gamma_sr / (2 * math.pi)
    return s.ring_contact_ratio, (centre - (s.ring_contact_ratio - 1) / 2) % 1.0


def planet_delays(s: GearSystem, mesh: str) -> np.ndarray:
    """Mesh delay gamma_n [cycles, in [0, 1)] of each planet's `mesh` behind planet 1.

    Parker & Lin (2004): the sun teeth reach planet n after z_s psi_n / (2 pi)
    mesh cycles; the ring teeth, moving the other way in the carrier frame,
    reach it -z_r psi_n / (2 pi) cycles later. With (z_s + z_r) psi_n / (2 pi)
    an integer both meshes of a planet share the delay.
    """
    psi = np.asarray(s.planet_angles)
    teeth = s.sun_teeth if mesh == "sun" else -s.ring_teeth
    delay = (teeth * psi / (2 * np.pi)) % 1.0
    # Snap round-off (e.g. 0.9999999999) so in-phase planets are exactly in phase.
    delay[np.isclose(delay, 1.0, atol=1e-9) | np.isclose(delay, 0.0, atol=1e-9)] = 0.0
    return delay


def system_model(s: GearSystem, mesh: str) -> str:
    """The stiffness model a mesh's own data supports best (the "system" model)."""
    if getattr(s, f"{mesh}_pair_stiffness") is not None:
        return "geometry"
    if getattr(s, f"{mesh}_harmonics"):
        return "fourier"
    if not math.isnan(getattr(s, f"{mesh}_stiffness_max")):
        return "rectangular"
    return "constant"


def mesh_stiffness(s: GearSystem, mesh: str, model: str, with_tpm: bool) -> MeshStiffness:
    """Planet 1's mesh stiffness under `model`.

    fourier: the system's harmonic table ("with TPM" table when with_tpm) around the
    mean (Table 2 for the presets). rectangular (Section 5.4): k_max over
    (contact_ratio - 1) cycles centred on the double-contact centre, k_min
    elsewhere; its mean replaces the stated one. constant: the mean only.
    system: per mesh, what `system_model` says.
    """
    if mesh not in MESHES:
        raise ValueError(f"mesh {mesh!r} is unknown: expected one of {MESHES}")
    if model == "system":
        model = system_model(s, mesh)
    if model not in _MODEL_BUILDERS:
        raise ValueError(
            f"stiffness_model {model!r} is unknown: expected one of {STIFFNESS_MODELS}"
        )
    return _MODEL_BUILDERS[model](s, mesh, with_tpm)


def _constant_stiffness(s: GearSystem, mesh: str, with_tpm: bool) -> MeshStiffness:
    """The stated mean mesh stiffness only."""
    return MeshStiffness(mean=getattr(s, f"{mesh}_planet_stiffness"))


def _geometry_stiffness(s: GearSystem, mesh: str, with_tpm: bool) -> MeshStiffness:
    """The sum of the tooth-geometry pair curve over the pairs, entering at the mesh
    timing's entry."""
    pair = getattr(s, f"{mesh}_pair_stiffness{'_tpm' if with_tpm else ''}")
    if pair is None:
        raise ValueError(
            f"stiffness model 'geometry' needs the {mesh}-planet pair stiffness from the "
            "tooth geometry, which this system does not have"
        )
    return MeshStiffness(mean=curve_mean(pair), pair=pair, entry=mesh_timing(s, mesh)[1])


def _fourier_stiffness(s: GearSystem, mesh: str, with_tpm: bool) -> MeshStiffness:
    """The system's harmonic table around the stated mean (Table 2 for the presets)."""
    table = getattr(s, f"{mesh}_harmonics_tpm" if with_tpm else f"{mesh}_harmonics")
    if not table:
        raise ValueError(
            f"stiffness_model 'fourier' needs Fourier data of the {mesh}-planet mesh, "
            "which this system does not have: expected [" + mesh + "_mesh_stiffness] "
            "harmonics or samples in its system file, or another stiffness_model"
        )
    return MeshStiffness(mean=getattr(s, f"{mesh}_planet_stiffness"), table=tuple(table))


def _rectangular_stiffness(s: GearSystem, mesh: str, with_tpm: bool) -> MeshStiffness:
    """k_max over (contact_ratio - 1) cycles centred on the double-contact centre, k_min
    elsewhere (Section 5.4); its mean replaces the stated one."""
    cr, entry = mesh_timing(s, mesh)
    k_min, k_max = getattr(s, f"{mesh}_stiffness_min"), getattr(s, f"{mesh}_stiffness_max")
    if math.isnan(k_max) or math.isnan(k_min):
        raise ValueError(
            f"stiffness_model 'rectangular' needs {mesh}_stiffness_max and "
            f"{mesh}_stiffness_min, which this system does not have: expected them "
            "(or face_width for the ISO 6336-1 estimate) in the system"
        )
    width = cr - 1
    if width > 1:
        raise ValueError(
            f"parameter '{mesh}_contact_ratio' = {cr!r} is invalid for the "
            "rectangular model: expected <= 2 (one double-contact zone)"
        )
    return MeshStiffness(
        mean=k_min + (k_max - k_min) * width,
        k_min=k_min,
        k_max=k_max,
        width=width,
        centre=(entry + width / 2) % 1.0,
    )


# The builder of each stiffness model but "system" (a choice among these per mesh).
_MODEL_BUILDERS = {
    "constant": _constant_stiffness,
    "geometry": _geometry_stiffness,
    "fourier": _fourier_stiffness,
    "rectangular": _rectangular_stiffness,
}
