"""Closed-form perturbation solution near a primary resonance (Section 4 of
Bahk & Parker 2013, Eqs. 17-29), vectorised over relief amounts and shapes.

Mode i resonates at mesh order l where l f_mesh = f_i; there the modal forcing is
that of the l-th harmonics (Eq. 23 with the l-th terms of Eqs. 13 and 16 in place
of the first; docs/model.md)

    Xi_3 = v_i^T (dK^(l) x_s - E^(l)),

dK^(l) = sum_n c_s^(l) e_sn b_sn b_sn^T + c_r^(l) e_rn b_rn b_rn^T with the planet
phases e_n = exp(-2 pi j l gamma_n), x_s the static deflection under torque plus
mean TPM excitation (K0 x_s = F + E^(0)), and E^(l) = sum_n F_s^(l) e_sn b_sn +
F_r^(l) e_rn b_rn. For a fixed relief shape every term is affine in the relief
amounts A_s, A_r:

    Xi_3 = p + A_s (alpha_s F_s^(0) + beta_s F_s^(l)) + (s -> r),

with p, alpha, beta complex constants of the system, mode and order and F^(0),
F^(l) the unit-amount excitation mean and l-th harmonic of planet 1's mesh.
The peak modal amplitude is a_i = |Xi_3| / (w_i^2 zeta_i) (Eq. 29). The paper's
solution is order l = 1.

The planet phases may cancel an order's forcing of a mode altogether (Parker 2000;
Parker & Lin 2004); `phasing_excites` says whether they do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .modes import ModalSolution, modes
from .parameters import GearSystem, ParameterError, relief_length_valid
from .slabs import piece, piece_shape, slabs
from .stiffness import MESHES, mesh_stiffness, mesh_timing, planet_delays
from .tpm import excitation_harmonics

__all__ = [
    "EXCITATION_TOLERANCE",
    "MESH_FORCE_OUTPUTS",
    "PEAK_OUTPUTS",
    "RESONANCE_OUTPUTS",
    "PerturbationSolution",
    "equally_spaced",
    "excited_by_rule",
    "response_coordinates",
]

# Relative size of a phase sum below which the planet phasing cancels an order: the
# sums of exactly cancelling phases are round-off, about 1e-16 of their terms.
EXCITATION_TOLERANCE = 1e-9
PEAK_OUTPUTS = ("sun_rotation_peak", "planet_rotation_peak", "planet_translation_peak")
_FORCE_QUANTITIES = ("mesh_force_amplitude", "dynamic_factor")
MESH_FORCE_OUTPUTS = tuple(f"{m}_{q}" for m in MESHES for q in _FORCE_QUANTITIES)
RESONANCE_OUTPUTS = PEAK_OUTPUTS + MESH_FORCE_OUTPUTS


def response_coordinates(solution: ModalSolution, column: int) -> dict[str, float]:
    """Physical amplitude per unit modal amplitude of the reported coordinates [m].

    sun rotation |v[u_s]|; planet rotation max_n |v[u_n]|; planet translation
    max_n sqrt(v[zeta_n]^2 + v[eta_n]^2) (a real mode moves zeta and eta in phase).
    """
    v = solution.vectors[:, column]
    lm = solution.model
    n_planets = lm.sun_mesh.shape[0]
    planet_u = [abs(v[lm.index(f"planet{n}_u")]) for n in range(1, n_planets + 1)]
    planet_xy = [
        np.hypot(v[lm.index(f"planet{n}_zeta")], v[lm.index(f"planet{n}_eta")])
        for n in range(1, n_planets + 1)
    ]
    return {
        "sun_rotation_peak": abs(v[lm.index("sun_u")]),
        "planet_rotation_peak": max(planet_u),
        "planet_translation_peak": max(planet_xy),
    }


def equally_spaced(system: GearSystem) -> bool:
    """Whether the planets sit at psi_n = 2 pi (n - 1) / N."""
    n = system.n_planets
    psi = np.asarray(system.planet_angles, dtype=float)
    return bool(np.allclose(psi, 2 * np.pi * np.arange(n) / n, atol=1e-9))


def excited_by_rule(sun_teeth: int, n_planets: int, mesh_order: int) -> dict[str, bool]:
    """Which mode types mesh order l excites for equally spaced planets, by the
    phasing rule of Parker (2000) and Parker & Lin (2004): rotational modes only when
    l z_s = 0 (mod N), translational modes when l z_s = +/-1 (mod N), planet modes
    (N >= 4) at the other non-zero residues. {mode type: excited}."""
    residue = (mesh_order * sun_teeth) % n_planets
    translational = n_planets > 1 and residue in (1, n_planets - 1)
    return {
        "rotational": residue == 0,
        "translational": translational,
        "planet": n_planets >= 4 and residue != 0 and not translational,
    }


def _check_order(system: GearSystem, stiffness_model: str, mesh_order) -> int:
    """`mesh_order` as an int; ParameterError for one that is not an integer >= 1 or
    lies beyond the last harmonic of a mesh's Fourier table (no zero padding)."""
    if isinstance(mesh_order, bool) or int(mesh_order) != mesh_order or mesh_order < 1:
        raise ParameterError("mesh_order", mesh_order, "an integer >= 1")
    for m in MESHES:
        for with_tpm in (False, True):
            k = mesh_stiffness(system, m, stiffness_model, with_tpm)
            if k.table and not k.is_rectangular and mesh_order > len(k.table):
                raise ParameterError(
                    "mesh_order",
                    int(mesh_order),
                    f"1 to {len(k.table)}, the last harmonic of the {m}-planet mesh's "
                    "Fourier table",
                )
    return int(mesh_order)


@dataclass(frozen=True)
class _Coefficients:
    p: complex  # torque-only Xi_3 [N / kg^1/2]
    alpha: dict  # mesh -> coefficient of F^(0) [kg^-1/2]
    beta: dict  # mesh -> coefficient of F^(1) [kg^-1/2]


@dataclass(frozen=True)
class _Prepared:
    """The per-shape work of one call over relief arguments, broadcasting over `shape`."""

    amounts: dict  # mesh -> A [m]
    mean_excitation: dict  # mesh -> F^(0) [N/m] per metre of relief
    variants: list  # (points that use it, p, {mesh: slope s_m}) of each variant used
    shape: tuple  # the broadcast shape of Xi_3


class PerturbationSolution:
    """Perturbation solution of one system, stiffness model, rotational mode and
    mesh order.

    Parameters
    ----------
    system : the gear system; its relief amounts and starts are the defaults
    stiffness_model : "fourier", "rectangular" or "constant"
    mode : rotational mode number, 1 = lowest
    mesh_order : l, the resonance at mesh frequency f_i / l (ParameterError beyond a
        Fourier table's last harmonic)

    Notes
    -----
    The "with TPM" stiffness of a mesh applies when its relief amount is > 0
    (docs/model.md), so the coefficients exist in four variants, chosen per point.
    """

    def __init__(
        self,
        system: GearSystem,
        stiffness_model: str = "fourier",
        mode: int = 1,
        mesh_order: int = 1,
    ):
        self.system = system
        self.stiffness_model = stiffness_model
        self.mesh_order = _check_order(system, stiffness_model, mesh_order)
        self.modal = modes(system, stiffness_model)
        self.column = self.modal.rotational(mode)
        self.omega = float(self.modal.omega[self.column])
        self.natural_frequency = float(self.modal.frequency[self.column])
        # the mesh frequency of the resonance, l f_mesh = f_i [Hz]
        self.resonant_mesh_frequency = self.natural_frequency / self.mesh_order
        self.coordinates = response_coordinates(self.modal, self.column)
        lm = self.modal.model
        v = self.modal.vectors[:, self.column]
        k0 = self.modal.stiffness
        force = np.zeros(len(lm.labels))
        force[lm.index("sun_u")] = system.torque / system.sun_base_radius
        self._x_torque = np.linalg.solve(k0, force)
        self._phase = {
            m: np.exp(-2j * np.pi * self.mesh_order * planet_delays(system, m)) for m in MESHES
        }
        self._b = {"sun": lm.sun_mesh, "ring": lm.ring_mesh}
        self._x_unit = {m: np.linalg.solve(k0, self._b[m].sum(axis=0)) for m in MESHES}
        self._beta = {m: -complex(v @ (self._phase[m] @ self._b[m])) for m in MESHES}
        self._v = v
        self._k0 = {m: mesh_stiffness(system, m, stiffness_model, False).mean for m in MESHES}
        # per planet of each mesh: the mean force under torque [N], under the mean
        # excitation of a unit A F^(0) of each mesh [1], and the force amplitude per
        # unit modal amplitude, k_0 |b_n . v_i| [N kg^-1/2 m^-1]
        self._torque_loads = {m: self._k0[m] * (self._b[m] @ self._x_torque) for m in MESHES}
        self._unit_loads = {
            m: {e: self._k0[m] * (self._b[m] @ self._x_unit[e]) for e in MESHES} for m in MESHES
        }
        self._swing = {m: self._k0[m] * np.abs(self._b[m] @ self._v) for m in MESHES}
        self._coefficients = {}

    def _relief(
        self, sun_tpm_amount=None, sun_tpm_start=None, ring_tpm_amount=None, ring_tpm_start=None
    ) -> dict:
        """{mesh: (amount [m], start [rad])}, the system's own where not given."""
        s = self.system
        given = {"sun": (sun_tpm_amount, sun_tpm_start), "ring": (ring_tpm_amount, ring_tpm_start)}
        return {
            m: (
                getattr(s, f"{m}_tpm_amount") if amount is None else amount,
                getattr(s, f"{m}_tpm_start") if start is None else start,
            )
            for m, (amount, start) in given.items()
        }

    def _mesh_cl(self, mesh: str, with_tpm: bool) -> np.ndarray:
        """c^(l) e_n of every planet's `mesh` [N/m] (Eq. 13, the l-th harmonic)."""
        k = mesh_stiffness(self.system, mesh, self.stiffness_model, with_tpm)
        return k.harmonics(self.mesh_order)[-1] * self._phase[mesh]

    def phasing_excites(self) -> bool:
        """Whether the planet phasing lets this order force this mode at all: for
        equally spaced planets by the rule of `excited_by_rule`, otherwise
        `computed_excites`."""
        if equally_spaced(self.system):
            return excited_by_rule(self.system.sun_teeth, self.system.n_planets, self.mesh_order)[
                "rotational"
            ]
        return self.computed_excites()

    def computed_excites(self) -> bool:
        """Whether the computed phase sums of Xi_3 leave this order any forcing.

        Each term of Xi_3 is a sum over the planets of e_n (v . b_n) w_n, with w_n = 1
        (relief harmonic) or b_n . x of the static deflection under torque or under unit
        mean relief of either mesh (stiffness harmonic; left out where that deflection
        does not load the mesh, below 1e-12 of its largest mesh load); the order is
        cancelled when every such sum is below EXCITATION_TOLERANCE of the sum of its
        terms' magnitudes, on both meshes.
        """
        statics = [self._x_torque, *self._x_unit.values()]
        # a static deflection that does not load a mesh at all (round-off there) is no
        # term of that mesh
        loads = {m: [self._b[m] @ x for x in statics] for m in MESHES}
        scale = [max(np.abs(loads[m][i]).max() for m in MESHES) for i in range(len(statics))]
        for m in MESHES:
            d = self._b[m] @ self._v
            weights = [np.ones_like(d)] + [
                w for w, top in zip(loads[m], scale, strict=True) if np.abs(w).max() > 1e-12 * top
            ]
            for w in weights:
                terms = self._phase[m] * d * w
                if abs(terms.sum()) > EXCITATION_TOLERANCE * np.abs(terms).sum():
                    return True
        return False

    def coefficients(self, sun_tpm: bool, ring_tpm: bool) -> _Coefficients:
        """p, alpha, beta with the "with TPM" stiffness on the flagged meshes."""
        key = (bool(sun_tpm), bool(ring_tpm))
        if key not in self._coefficients:
            lm = self.modal.model
            dk1 = lm.stiffness(self._mesh_cl("sun", key[0]), self._mesh_cl("ring", key[1]))
            dk1 -= lm.bearing_stiffness
            vdk = self._v @ dk1
            self._coefficients[key] = _Coefficients(
                p=complex(vdk @ self._x_torque),
                alpha={m: complex(vdk @ self._x_unit[m]) for m in MESHES},
                beta=self._beta,
            )
        return self._coefficients[key]

    def unit_excitation(self, mesh: str, start) -> tuple[np.ndarray, np.ndarray]:
        """(F^(0), F^(l)) [N/m] of planet 1's `mesh` per metre of relief (Eq. 16), for
        relief start roll angle(s) `start` [rad] (NaN: HPSTC)."""
        s = self.system
        length = np.asarray(s.relief_length(mesh, np.asarray(start, dtype=float)))
        cr, entry = mesh_timing(s, mesh)
        bad = ~relief_length_valid(length, cr / 2)
        stiffness = mesh_stiffness(s, mesh, self.stiffness_model, with_tpm=True)
        f0, fl = excitation_harmonics(
            stiffness, cr, entry, np.where(bad, cr / 4, length), n_harmonics=self.mesh_order
        )
        return np.where(bad, np.nan, f0), np.where(bad, np.nan, fl[..., -1])

    def shape_excitation(self, start, mesh: str) -> tuple[np.ndarray, np.ndarray]:
        """unit_excitation of `mesh` for each of `start`, each distinct start computed once."""
        values = np.asarray(start, dtype=float)
        unique, inverse = np.unique(values, return_inverse=True)
        inverse = inverse.reshape(values.shape)  # numpy < 2 returns it flat
        f0, f1 = self.unit_excitation(mesh, unique)
        return f0[inverse], f1[inverse]

    def affine(self, sun_tpm: bool, ring_tpm: bool, shapes: dict) -> tuple[complex, dict]:
        """(p, {mesh: s_m}) with Xi_3 = p + A_s s_s + A_r s_r [N kg^-1/2, N kg^-1/2 m^-1].

        Exact for amounts whose positivity matches the flags (`sun_tpm`, `ring_tpm`:
        the "with TPM" stiffness on that mesh); s_m = alpha_m F_m^(0) + beta_m F_m^(1)
        with `shapes` = {mesh: (F^(0), F^(1))} from `shape_excitation` (NaN where the
        relief shape is invalid).
        """
        c = self.coefficients(sun_tpm, ring_tpm)
        slopes = {m: c.alpha[m] * shapes[m][0] + c.beta[m] * shapes[m][1] for m in MESHES}
        return c.p, slopes

    def _prepare(self, relief: dict) -> _Prepared:
        """The per-shape work of a call over `relief` (the `_relief` arguments): amounts,
        unit excitations (once per distinct start) and the variants of the coefficients
        that some point uses."""
        given = self._relief(**relief)
        amounts = {m: np.asarray(given[m][0], dtype=float) for m in MESHES}
        shapes = {m: self.shape_excitation(given[m][1], m) for m in MESHES}
        positive = {m: amounts[m] > 0 for m in MESHES}
        variants = []
        for sun_tpm in (False, True):
            for ring_tpm in (False, True):
                chosen = (positive["sun"] == sun_tpm) & (positive["ring"] == ring_tpm)
                if np.any(chosen):
                    p, slopes = self.affine(sun_tpm, ring_tpm, shapes)
                    variants.append((np.asarray(chosen), p, slopes))
        shape = np.broadcast_shapes(
            *(np.shape(x) for m in MESHES for x in (amounts[m], *shapes[m]))
        )
        return _Prepared(amounts, {m: shapes[m][0] for m in MESHES}, variants, shape)

    def _xi3_slab(self, prepared: _Prepared, index: tuple, ndim: int, out: np.ndarray) -> None:
        """Xi_3 (Eq. 23) of slab `index` of an ndim-axis shape into `out` [N kg^-1/2]:
        p + sum_m A_m s_m in the variant each point's amounts choose, in that order of
        operations."""
        amounts = {m: piece(prepared.amounts[m], index, ndim) for m in MESHES}
        first, *rest = MESHES
        for chosen, p, slopes in prepared.variants:
            chosen = piece(chosen, index, ndim)
            if not np.any(chosen):
                continue
            # Most points share one variant (amounts > 0): it is written in place.
            whole = bool(np.all(chosen))
            value = out if whole else np.empty_like(out)
            np.multiply(amounts[first], piece(slopes[first], index, ndim), out=value)
            value += 0  # as a sum from 0: a -0.0 term becomes +0.0
            for m in rest:
                value += amounts[m] * piece(slopes[m], index, ndim)
            value += p
            if not whole:
                np.copyto(out, value, where=np.broadcast_to(chosen, out.shape))

    def xi3(
        self, sun_tpm_amount=None, sun_tpm_start=None, ring_tpm_amount=None, ring_tpm_start=None
    ) -> np.ndarray:
        """Xi_3 [N kg^-1/2] broadcast over the arguments.

        Amounts [m] and starts [rad] default to the system's own values. The
        relief-shape work is done once per distinct start, the amounts are a
        multiply-add (Xi_3 is affine in them), slab by slab (`survey.gears.slabs`).
        Shapes out of range give NaN.
        """
        prepared = self._prepare(
            {
                "sun_tpm_amount": sun_tpm_amount,
                "sun_tpm_start": sun_tpm_start,
                "ring_tpm_amount": ring_tpm_amount,
                "ring_tpm_start": ring_tpm_start,
            }
        )
        shape = prepared.shape
        out = np.empty(shape, dtype=complex)
        for index in slabs(shape):
            self._xi3_slab(prepared, index, len(shape), out[(*index, Ellipsis)])
        return out

    def static_deflection(
        self, sun_tpm_amount=None, sun_tpm_start=None, ring_tpm_amount=None, ring_tpm_start=None
    ) -> np.ndarray:
        """x_s [m]: K0 x_s = F + E^(0) for scalar relief (defaults: the system's own)."""
        relief = self._relief(sun_tpm_amount, sun_tpm_start, ring_tpm_amount, ring_tpm_start)
        x = self._x_torque.copy()
        for m, (amount, start) in relief.items():
            if amount > 0:
                x += amount * float(self.unit_excitation(m, start)[0]) * self._x_unit[m]
        return x

    def frequency_response(self, amplitude, damping_ratio=None, **relief) -> dict:
        """Amplitude-frequency curve of Eq. (28) near the resonance, with tooth separation.

        Parameters
        ----------
        amplitude : modal amplitudes a [kg^1/2 m], 0 < a <= the peak (Eq. 29)
        damping_ratio : zeta [1] (default: the system's)
        relief : scalar sun/ring TPM amount [m] and start [rad] (defaults: the system's)

        Returns
        -------
        dict with "lower" and "upper" mesh frequency [Hz] of the two branches,
        "backbone" [Hz], "contact_loss" (largest fraction of a mesh cycle with
        a mesh out of contact) [1], and PEAK_OUTPUTS-named physical amplitudes [m].

        Notes
        -----
        Steady state of Eq. (26): w = w_i + [chi_1 +/- sqrt(|Xi_3|^2 - (w_i^2 a zeta)^2)]
        / (w_i a). The separation terms (Xi_1 a / 2 + Xi_2 = chi_1, Eq. 27-28) use the
        closed form of the tooth separation function in phase with the mesh
        deflection, as in ref. [30]: mesh n carries mean force P_n and oscillates
        by k_n d_n a cos(phi), d_n = b_n . v_i; it separates where the force
        would be negative, over the phase interval |phi - pi| < beta_n,
        cos(beta_n) = P_n / (k_n |d_n| a). The first harmonic of the lost force
        gives chi_1 = -a sum_n k_n d_n^2 (beta_n - sin(beta_n) cos(beta_n)) / (2 pi),
        a softening backbone; without separation the curve is the linear one.
        """
        s = self.system
        zeta = s.damping_ratio if damping_ratio is None else damping_ratio
        a = np.asarray(amplitude, dtype=float)
        given = self._relief(**relief)
        xi3 = abs(complex(self.xi3(**relief)))
        x_s = self.static_deflection(**relief)
        stiffness_loss = np.zeros_like(a)
        contact_loss = np.zeros_like(a)
        for m in MESHES:
            amount, start = given[m]
            k = mesh_stiffness(self.system, m, self.stiffness_model, amount > 0).mean
            f0 = float(self.unit_excitation(m, start)[0]) if amount > 0 else 0.0
            for b in self._b[m]:
                mean_force = k * (b @ x_s) - amount * f0
                d = abs(b @ self._v)
                ratio = np.clip(mean_force / np.maximum(k * d * a, 1e-300), -1.0, 1.0)
                beta = np.arccos(ratio)
                stiffness_loss += k * d**2 * (beta - np.sin(beta) * np.cos(beta)) / np.pi
                contact_loss = np.maximum(contact_loss, beta / np.pi)
        backbone = self.omega - stiffness_loss / (2 * self.omega)
        spread = np.sqrt(np.clip(xi3**2 - (self.omega**2 * a * zeta) ** 2, 0.0, None))
        spread = spread / (self.omega * a)
        to_mesh = 2 * np.pi * self.mesh_order  # response at w = l x mesh frequency
        out = {
            "lower": (backbone - spread) / to_mesh,
            "upper": (backbone + spread) / to_mesh,
            "backbone": backbone / to_mesh,
            "contact_loss": contact_loss,
        }
        out.update({name: a * self.coordinates[name] for name in PEAK_OUTPUTS})
        return out

    def sweep(self, frequencies, damping_ratio=None, points: int = 4000, **relief) -> dict:
        """Response along a slow, monotone sweep of mesh frequency [Hz], in the order given.

        The Eq. (28) curve is walked as one path: the upper branch from small
        amplitude up to the peak, then the lower branch back down. A downward
        sweep follows the path forward and an upward sweep backward; where the
        path folds back (softening with tooth separation) the first crossing
        further along is the jump. Returns PEAK_OUTPUTS renamed *_rms (RMS of a
        sinusoid, a / sqrt 2) [m], "modal_amplitude" [kg^1/2 m] and "contact_loss" [1].
        """
        f = np.asarray(frequencies, dtype=float)
        steps = np.diff(f)
        if np.any(steps > 0) and np.any(steps < 0):
            raise ValueError("mesh_frequency must be monotone for a sweep (up or down)")
        a_peak = float(self.peak_modal_amplitude(damping_ratio, **relief))
        a = a_peak * np.linspace(1e-4, 1.0, points)
        curve = self.frequency_response(a, damping_ratio, **relief)
        path_f = np.concatenate([curve["upper"], curve["lower"][::-1]])
        path_a = np.concatenate([a, a[::-1]])
        path_loss = np.concatenate([curve["contact_loss"], curve["contact_loss"][::-1]])
        upward = f.size > 1 and f[-1] > f[0]
        if upward:  # walk the same path from its other end
            path_f, path_a, path_loss = -path_f[::-1], path_a[::-1], path_loss[::-1]
        target = -f if upward else f
        amplitude, loss = np.empty(f.size), np.empty(f.size)
        i = 0
        for k, value in enumerate(target):
            while i + 1 < path_f.size and path_f[i + 1] >= value:
                i += 1
            if path_f[i] < value:  # before the path starts: far from resonance
                amplitude[k], loss[k] = path_a[i], path_loss[i]
                continue
            j = min(i + 1, path_f.size - 1)
            span = path_f[i] - path_f[j]
            w = 0.0 if span <= 0 else (path_f[i] - value) / span
            amplitude[k] = path_a[i] + w * (path_a[j] - path_a[i])
            loss[k] = path_loss[i] + w * (path_loss[j] - path_loss[i])
        out = {
            name.replace("_peak", "_rms"): amplitude / np.sqrt(2) * self.coordinates[name]
            for name in PEAK_OUTPUTS
        }
        out.update({"modal_amplitude": amplitude, "contact_loss": loss})
        return out

    def peak_modal_amplitude(self, damping_ratio=None, **relief) -> np.ndarray:
        """a_i = |Xi_3| / (w_i^2 zeta_i) [kg^1/2 m] (Eq. 29)."""
        return self.resonance(damping_ratio, names=("modal_amplitude",), **relief)[
            "modal_amplitude"
        ]

    def mean_mesh_forces(self, **relief) -> dict[str, np.ndarray]:
        """Mean mesh force P_n of every planet's mesh [N], {mesh: (..., N)} broadcast
        over the relief arguments (defaults: the system's own).

        P_n = k_0 b_n . x_s - A F^(0), x_s the static deflection of K0 x_s = F + E^(0)
        and k_0 the mean stiffness in K0, so the sun meshes balance the input torque.
        """
        prepared = self._prepare(relief)
        excited = self._excited(prepared.amounts, prepared.mean_excitation)
        return {
            m: np.stack([self._mean_force(m, n, excited) for n in range(len(self._b[m]))], -1)
            for m in MESHES
        }

    @staticmethod
    def _excited(amounts: dict, mean_excitation: dict) -> dict[str, np.ndarray]:
        """A_e F_e^(0) of each mesh type e [N] from amounts [m] and F_e^(0) [N/m]."""
        return {e: amounts[e] * mean_excitation[e] for e in MESHES}

    def _mean_force(self, mesh: str, n: int, excited: dict, out=None) -> np.ndarray:
        """P_n of planet n's `mesh` mesh [N] from `_excited`, into `out` if given:
        k_0 b_n . x_torque + sum_e A_e F_e^(0) k_0 b_n . x_e - A F^(0), summed in
        that order (the sum over e from 0) for the same bits at any slab."""
        if out is None:
            out = np.empty(np.broadcast_shapes(*(np.shape(excited[e]) for e in MESHES)))
        unit = self._unit_loads[mesh]
        first, *rest = MESHES
        np.multiply(excited[first], unit[first][n], out=out)
        out += 0  # as a sum from 0: a -0.0 term becomes +0.0
        for e in rest:
            out += excited[e] * unit[e][n]
        out += self._torque_loads[mesh][n]
        out -= excited[mesh]
        return out

    def mesh_forces(self, damping_ratio=None, **relief) -> dict[str, np.ndarray]:
        """First-order mesh forces at resonance, per mesh type ("sun", "ring").

        Returns `<mesh>_mesh_force_amplitude` [N], the largest over the planets of
        the resonant mesh force amplitude k_0 |b_n . v_i| a_i, and
        `<mesh>_dynamic_factor` [1], K_v = max_n (P_n + k_0 |b_n . v_i| a_i) /
        max_n P_n, broadcast over the arguments.

        Notes
        -----
        a_i is the peak modal amplitude of Eq. (29) and P_n the mean mesh force
        (`mean_mesh_forces`). Left out, as in Eq. (29): the other modes, the
        parametric part of the mesh force's first harmonic (c_1 b_n . x_s - A F^(1),
        smaller by a factor of order zeta) and tooth separation, which caps the force
        swing below at zero but leaves the peak P_n + amplitude.
        """
        return self.resonance(damping_ratio, names=MESH_FORCE_OUTPUTS, **relief)

    def peaks(self, damping_ratio=None, **relief) -> dict[str, np.ndarray]:
        """Peak physical amplitudes [m] of PEAK_OUTPUTS at resonance (Eq. 29)."""
        return self.resonance(damping_ratio, names=PEAK_OUTPUTS, **relief)

    def resonance(
        self, damping_ratio=None, names=RESONANCE_OUTPUTS, out=None, **relief
    ) -> dict[str, np.ndarray]:
        """The resonant response quantities `names` (of "modal_amplitude", PEAK_OUTPUTS
        and MESH_FORCE_OUTPUTS: `peak_modal_amplitude`, `peaks`, `mesh_forces`) in one
        pass over the points, Xi_3 computed once, broadcast over the arguments.

        Parameters
        ----------
        damping_ratio : zeta [1] (default: the system's)
        names : the quantities wanted
        out : {name: array} to write them into, each of the arguments' broadcast shape
            (or one they broadcast to); the arrays are returned as they are
        relief : sun/ring TPM amounts [m] and starts [rad] (defaults: the system's)

        Notes
        -----
        The points are evaluated a slab at a time (`survey.gears.slabs`): every
        intermediate stays the size of a slab, and each point's arithmetic is that of
        the whole-array formulas, bit for bit.
        """
        zeta = self.system.damping_ratio if damping_ratio is None else damping_ratio
        divisor = self.omega**2 * np.asarray(zeta)
        prepared = self._prepare(relief)
        given = out or {}
        shape = np.broadcast_shapes(
            prepared.shape, divisor.shape, *(np.shape(given[n]) for n in given)
        )
        if any(np.shape(given[n]) != shape for n in given):
            raise ValueError(f"out arrays must all have the shape {shape} of the points")
        results = {n: given[n] if n in given else np.empty(shape) for n in names}
        forces = [m for m in MESHES if {f"{m}_{q}" for q in _FORCE_QUANTITIES} & set(names)]
        for index in slabs(shape):
            at = (*index, Ellipsis)
            xi = np.empty(piece_shape(prepared.shape, index, len(shape)), dtype=complex)
            self._xi3_slab(prepared, index, len(shape), xi)
            a = np.divide(np.abs(xi), piece(divisor, index, len(shape)))  # Eq. (29)
            if "modal_amplitude" in results:
                results["modal_amplitude"][at] = a
            for name in PEAK_OUTPUTS:
                if name in results:
                    np.multiply(a, self.coordinates[name], out=results[name][at])
            if forces:
                self._mesh_forces_slab(prepared, index, len(shape), a, forces, results)
        return results if out is not None or shape else {n: v[()] for n, v in results.items()}

    def _mesh_forces_slab(self, prepared, index, ndim, a, meshes, results) -> None:
        """The MESH_FORCE_OUTPUTS of `meshes` in `results` at slab `index` from the modal
        amplitude `a` of the slab (`mesh_forces`)."""
        at = (*index, Ellipsis)
        excited = self._excited(
            {e: piece(prepared.amounts[e], index, ndim) for e in MESHES},
            {e: piece(prepared.mean_excitation[e], index, ndim) for e in MESHES},
        )
        mean = np.empty(np.broadcast_shapes(*(np.shape(excited[e]) for e in MESHES)))
        mean_peak, peak, swung = np.empty_like(mean), np.empty_like(a), np.empty_like(a)
        for m in meshes:
            swing = self._swing[m]  # (N,) per unit modal amplitude
            if f"{m}_mesh_force_amplitude" in results:
                np.multiply(a, swing.max(), out=results[f"{m}_mesh_force_amplitude"][at])
            if f"{m}_dynamic_factor" not in results:
                continue
            for n in range(swing.size):
                self._mean_force(m, n, excited, out=mean)
                np.multiply(a, swing[n], out=swung)
                swung += mean
                # the maxima over the planets start from -inf: a NaN point stays NaN
                np.maximum(peak if n else -np.inf, swung, out=peak)
                np.maximum(mean_peak if n else -np.inf, mean, out=mean_peak)
            np.divide(peak, mean_peak, out=results[f"{m}_dynamic_factor"][at])
