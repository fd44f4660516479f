"""A planetary gear from its drawing data: every quantity the model needs that
the user did not state is derived from teeth, module, pressure angle, profile
shifts, tip diameters, face width and the mesh stiffness data.

A value the user states always wins over the derived one. The rules that a
gear must meet to exist (the ring fits sun and planets, the planets can be
assembled, neighbouring planets clear each other, the contact ratios exceed 1,
no involute interference) raise ParameterError naming the rule.

Conventions (SI): external gears (sun, planets) have tip radius
r + m (h_a* + x); the internal ring r_r - m (h_a* - x_r), so a positive ring
shift moves its profile away from its centre and widens the ring-planet centre
distance (inv alpha_w = inv alpha_0 + 2 tan alpha_0 (x_r - x_p) / (z_r - z_p)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from survey.errors import ToothGeometryError

from . import iso6336
from .geometry import (
    double_contact_centre,
    external_contact_ratio,
    internal_contact_ratio,
    roll_angle,
)
from .names import MESHES
from .parameters import MODEL_PARAMETERS, GearSystem, ParameterError
from .phasing import sun_contact_start_from_geometry, sun_ring_phase
from .schema import DERIVED, GEARS, PARAMETERS, REQUIRED
from .stiffness import mesh_stiffness
from .tooth_pairs import (
    contact_means,
    curve_mean,
    fit_pair_curves,
    geometry_pair_stiffness,
    mesh_pair_arguments,
)
from .tooth_stiffness import MESH_GEARS

__all__ = [
    "ASSEMBLY_TOLERANCE",
    "CURVE_HARMONICS",
    "ESTIMATES",
    "CENTRE_DISTANCE_TOLERANCE",
    "MeshData",
    "Resolved",
    "iso_estimate",
    "resolve_system",
]

# The ring fits when the centre distances of both meshes, each from its profile shifts,
# agree within this fraction of the module (about a 0.01 error in a shift coefficient).
CENTRE_DISTANCE_TOLERANCE = 0.01
# Planets can be assembled when (z_s + z_r) psi_n / (2 pi) is an integer within this
# (a fraction of one tooth pitch: angles written to 0.01 deg pass on common gears).
ASSEMBLY_TOLERANCE = 0.05
# Mesh stiffness estimated from the drawing, chosen by `[<mesh>_mesh_stiffness] source`.
ESTIMATES = ("geometry", "iso6336")
# Harmonics of a geometry mesh's Fourier table (as many as a sampled curve keeps).
CURVE_HARMONICS = 25


@dataclass(frozen=True)
class MeshData:
    """Measured or computed mesh stiffness of planet 1's mesh over one mesh cycle.

    source: "fourier" (harmonics given) or "sampled" (a curve, turned into harmonics);
    harmonics, harmonics_tpm: complex c_l, l = 1..L [N/m] without / with relief;
    mean: the curve's mean [N/m] (sampled) or None (the mean is stated apart).
    """

    source: str
    harmonics: tuple[complex, ...]
    harmonics_tpm: tuple[complex, ...]
    mean: float | None = None

    @classmethod
    def from_samples(cls, samples, samples_tpm=None, max_harmonics: int = 25) -> MeshData:
        """Harmonics of a stiffness curve sampled at t = j / n, j = 0..n-1 [N/m]."""
        curves = [np.asarray(samples, dtype=float)]
        if samples_tpm is not None:
            curves.append(np.asarray(samples_tpm, dtype=float))
        tables = []
        for curve in curves:
            n = curve.size
            count = min((n - 1) // 2, max_harmonics)
            tables.append(tuple(np.fft.fft(curve)[1 : count + 1] / n))
        return cls("sampled", tables[0], tables[-1], float(curves[0].mean()))


@dataclass(frozen=True)
class Resolved:
    """A resolved gear system: the validated model and every quantity of the schema.

    quantities: name -> SI value of every model, drawing and derived parameter
    (NaN where a quantity is unknown and not needed).
    """

    system: GearSystem
    quantities: dict = field(repr=False)


def resolve_system(stated: dict, meshes: dict | None = None) -> Resolved:
    """Derive the gear system from stated values (SI, schema names) and mesh data.

    Parameters
    ----------
    stated : parameter name -> SI value; anything not stated is derived or defaulted
    meshes : "sun" / "ring" -> MeshData, the mesh stiffness data (optional)

    Raises
    ------
    ParameterError naming the parameter and the rule that fails.
    """
    return _Derivation(stated, meshes or {}).run()


def iso_estimate(
    quantities: dict, mesh: str, face_width: float, load_per_face_width: float | None = None
) -> tuple[float, float]:
    """(k_min, k_max) [N/m] of `mesh`'s rectangular wave estimated by ISO 6336-1 method B
    (`iso6336.single_stiffness`, `iso6336.rectangular_stiffness`) from drawing quantities
    (SI, the schema's names), over `face_width` [m] at F_t / b = `load_per_face_width`
    [N/m] (None: at or above 100 N/mm)."""
    q = quantities
    driver, driven = MESH_GEARS[mesh == "ring"]
    single = iso6336.single_stiffness(
        q[f"{driver}_teeth"],
        q[f"{driven}_teeth"],
        q[f"{driver}_profile_shift"],
        q[f"{driven}_profile_shift"],
        pressure_angle=q["pressure_angle"],
        dedendum_coefficient=q["dedendum_coefficient"],
        load_per_face_width=load_per_face_width,
        internal=mesh == "ring",
    )
    return iso6336.rectangular_stiffness(single, q[f"{mesh}_contact_ratio"], face_width)


def _involute(angle):
    return math.tan(angle) - angle


def _inverse_involute(value: float) -> float:
    return brentq(lambda a: _involute(a) - value, 1e-9, math.pi / 2 - 1e-9, xtol=1e-15)


class _Derivation:
    def __init__(self, stated: dict, meshes: dict):
        self.stated = dict(stated)
        self.meshes = meshes
        self.q: dict = {}

    def value(self, name):
        """The stated value, else the schema default (DERIVED / REQUIRED stay as markers)."""
        return self.stated.get(name, PARAMETERS[name].default)

    def required(self, name, why: str = ""):
        value = self.value(name)
        if value in (REQUIRED, DERIVED, None):
            raise ParameterError(name, "missing", f"a value{why}")
        return value

    def choose(self, name, derive):
        """The stated value of `name`, else `derive()`; recorded in the quantities."""
        value = self.stated[name] if name in self.stated else derive()
        self.q[name] = value
        return value

    def run(self) -> Resolved:
        self.teeth()
        self.geometry()
        self.planets()
        self.stiffness()
        self.timing()
        self.masses()
        system = self.system()
        for mesh in MESHES:
            self.q[f"{mesh}_hpstc_roll_angle"] = system.hpstc_roll(mesh)
            self.q[f"{mesh}_lpstc_roll_angle"] = system.hpstc_roll(mesh) + (
                (1 if mesh == "sun" else -1)
                * (getattr(system, f"{mesh}_contact_ratio") - 2)
                * system.mesh_cycle_roll(mesh)
            )
        return Resolved(system, self.q)

    # -- teeth, module, radii -------------------------------------------------------------
    def teeth(self):
        for name in ("sun_teeth", "planet_teeth", "ring_teeth", "n_planets"):
            self.q[name] = self.required(name)
        if "module" in self.stated and "diametral_pitch" in self.stated:
            raise ParameterError(
                "diametral_pitch",
                self.stated["diametral_pitch"],
                "either module or diametral_pitch, not both",
            )
        if "diametral_pitch" in self.stated:
            self.q["diametral_pitch"] = self.stated["diametral_pitch"]
            self.q["module"] = 1.0 / self.stated["diametral_pitch"]
        else:
            self.q["module"] = self.required("module", " (or diametral_pitch)")
        for name in (
            "pressure_angle",
            "sun_profile_shift",
            "planet_profile_shift",
            "ring_profile_shift",
            "addendum_coefficient",
            "dedendum_coefficient",
        ):
            self.q[name] = self.value(name)

    def geometry(self):
        """Base, pitch and tip circles, centre distance, operating pressure angles and
        contact ratios of both meshes, with the rules a drawing must meet."""
        q = self.q
        m, a0 = q["module"], q["pressure_angle"]
        zs, zp, zr = q["sun_teeth"], q["planet_teeth"], q["ring_teeth"]
        if zr <= zp + 2:
            raise ParameterError(
                "ring_teeth", zr, f"more than planet_teeth + 2 = {zp + 2} (an internal ring)"
            )
        radius = {g: z * m / 2 for g, z in (("sun", zs), ("planet", zp), ("ring", zr))}
        base = {g: r * math.cos(a0) for g, r in radius.items()}
        q["sun_base_radius"] = self.choose("sun_base_radius", lambda: base["sun"])
        q["planet_base_radius"], q["ring_base_radius"] = base["planet"], base["ring"]
        sun_angle, centre = self._centre_distance(base)
        q["centre_distance"] = centre
        sun_op = self.choose("sun_pressure_angle", lambda: sun_angle)
        ring_op = self.choose(
            "ring_pressure_angle", lambda: math.acos((base["ring"] - base["planet"]) / centre)
        )
        tip = self._tip_circles(radius, base)
        self._check_interference(tip, base, sun_op, ring_op)
        self._contact_ratios(tip, base, sun_op, ring_op)
        self.tips = tip

    def _centre_distance(self, base):
        """(sun-planet operating pressure angle [rad], centre distance [m]) from the sun
        mesh's profile shifts, refused unless the ring mesh's own shifts give the same
        centre distance (DIN 3992 / ISO 21771: inv alpha_w = inv alpha_0 + 2 tan alpha_0
        (x_1 + x_2) / (z_1 + z_2), the ring's with x_r - x_p over z_r - z_p)."""
        q = self.q
        m, a0 = q["module"], q["pressure_angle"]
        zs, zp, zr = q["sun_teeth"], q["planet_teeth"], q["ring_teeth"]
        xs, xp, xr = q["sun_profile_shift"], q["planet_profile_shift"], q["ring_profile_shift"]
        sun_angle = _inverse_involute(_involute(a0) + 2 * math.tan(a0) * (xs + xp) / (zs + zp))
        ring_angle = _inverse_involute(_involute(a0) + 2 * math.tan(a0) * (xr - xp) / (zr - zp))
        centre = (base["sun"] + base["planet"]) / math.cos(sun_angle)
        ring_centre = (base["ring"] - base["planet"]) / math.cos(ring_angle)
        if abs(centre - ring_centre) > CENTRE_DISTANCE_TOLERANCE * m:
            raise ParameterError(
                "ring_teeth",
                zr,
                "a ring that fits sun and planets (centre-distance condition): the sun-planet "
                f"mesh puts the planet centres at {centre * 1e3:.3f} mm, the ring-planet mesh "
                f"at {ring_centre * 1e3:.3f} mm (they must agree within "
                f"{CENTRE_DISTANCE_TOLERANCE} module); with zero profile shift "
                f"z_r = z_s + 2 z_p = {zs + 2 * zp}, otherwise adjust ring_profile_shift or "
                "sun_profile_shift",
            )
        return sun_angle, centre

    def _tip_circles(self, radius, base):
        """{gear: tip radius [m]} (stated diameters, else r + m (h_a* + x) outside and
        r_r - m (h_a* - x_r) for the ring), each outside its base circle; records the
        tip roll angles of sun and ring."""
        q = self.q
        m, ha = q["module"], q["addendum_coefficient"]
        xs, xp, xr = q["sun_profile_shift"], q["planet_profile_shift"], q["ring_profile_shift"]
        tip = {
            "sun": self.choose("sun_tip_diameter", lambda: 2 * (radius["sun"] + m * (ha + xs))),
            "planet": self.choose(
                "planet_tip_diameter", lambda: 2 * (radius["planet"] + m * (ha + xp))
            ),
            "ring": self.choose("ring_tip_diameter", lambda: 2 * (radius["ring"] - m * (ha - xr))),
        }
        tip = {g: d / 2 for g, d in tip.items()}
        for gear in ("sun", "planet"):
            if tip[gear] <= base[gear]:
                raise ParameterError(
                    f"{gear}_tip_diameter",
                    2 * tip[gear],
                    "a tip circle outside the base circle (diameter {0})",
                    (2 * base[gear],),
                )
        if tip["ring"] <= base["ring"]:
            raise ParameterError(
                "ring_tip_diameter",
                2 * tip["ring"],
                "a ring tip circle outside the ring base circle (diameter {0})",
                (2 * base["ring"],),
            )
        for gear in ("sun", "ring"):
            self.choose(f"{gear}_tip_roll_angle", lambda g=gear: roll_angle(tip[g], base[g]))
        return tip

    def _check_interference(self, tip, base, sun_op, ring_op):
        """Involute interference: every contact must begin outside both base circles."""
        sun_line = (base["sun"] + base["planet"]) / math.cos(sun_op) * math.sin(sun_op)
        ring_line = (base["ring"] - base["planet"]) / math.cos(ring_op) * math.sin(ring_op)
        reach = {g: math.sqrt(tip[g] ** 2 - base[g] ** 2) for g in tip}
        for name, margin in (
            ("planet_tip_diameter", sun_line - reach["planet"]),
            ("sun_tip_diameter", sun_line - reach["sun"]),
            ("ring_tip_diameter", reach["ring"] - ring_line),
        ):
            if margin <= 0:
                raise ParameterError(
                    name,
                    self.q[name],
                    "no involute interference: this tip reaches past the mating gear's "
                    "base circle (a smaller tip diameter or more profile shift)",
                )

    def _contact_ratios(self, tip, base, sun_op, ring_op):
        """The stated, else involute, contact ratio of each mesh (`geometry`), each > 1."""
        q = self.q
        zs, zr = q["sun_teeth"], q["ring_teeth"]
        self.choose(
            "sun_contact_ratio",
            lambda: external_contact_ratio(
                base["sun"], tip["sun"], base["planet"], tip["planet"], zs, sun_op
            ),
        )
        self.choose(
            "ring_contact_ratio",
            lambda: internal_contact_ratio(
                base["planet"], tip["planet"], base["ring"], tip["ring"], zr, ring_op
            ),
        )
        for mesh in MESHES:
            cr = q[f"{mesh}_contact_ratio"]
            if cr <= 1:
                raise ParameterError(
                    f"{mesh}_contact_ratio",
                    cr,
                    "a contact ratio > 1 (a new pair must enter before the last one leaves: "
                    "larger tip diameters or a smaller pressure angle)",
                )

    def planets(self):
        q = self.q
        n = q["n_planets"]
        angles = self.choose("planet_angles", lambda: tuple(2 * math.pi * k / n for k in range(n)))
        if len(angles) != n:
            raise ParameterError(
                "planet_angles", list(angles), f"{n} angles (one per planet, n_planets = {n})"
            )
        total = q["sun_teeth"] + q["ring_teeth"]
        turns = total * np.asarray(angles) / (2 * math.pi)
        off = np.abs(turns - np.round(turns))
        if np.any(off > ASSEMBLY_TOLERANCE):
            k = int(np.argmax(off))
            hint = (
                f"; equal spacing needs (z_s + z_r) / N = {total}/{n} to be an integer"
                if "planet_angles" not in self.stated
                else ""
            )
            raise ParameterError(
                "planet_angles",
                list(angles),
                f"angles that can be assembled: (z_s + z_r) psi_n / 2 pi an integer within "
                f"{ASSEMBLY_TOLERANCE} (planet {k + 1}: {turns[k]:.3f}){hint}",
            )
        if n > 1:
            gaps = np.diff(np.concatenate([angles, [angles[0] + 2 * math.pi]]))
            clearance = 2 * q["centre_distance"] * math.sin(gaps.min() / 2)
            if clearance <= 2 * self.tips["planet"]:
                raise ParameterError(
                    "planet_angles",
                    list(angles),
                    "neighbouring planets whose tip circles clear each other: the closest "
                    f"planet centres are {clearance * 1e3:.2f} mm apart, the planet tip "
                    f"diameter is {2e3 * self.tips['planet']:.2f} mm",
                )

    # -- mesh stiffness -------------------------------------------------------------------
    def stiffness(self):
        """Stiffness range, mean and source of each mesh, and the geometry pair curves
        or measured harmonics where the model takes them."""
        q = self.q
        face = self.stated.get("face_width")
        q["face_width"] = math.nan if face is None else face
        self.tables, self.pairs = {}, {}
        self.tooth_data()
        for mesh in MESHES:
            data, ranged, geometry = self._stiffness_source(mesh, face)
            kmin, kmax = self._stiffness_range(mesh, face, ranged, geometry)
            q[f"{mesh}_stiffness_min"], q[f"{mesh}_stiffness_max"] = kmin, kmax
            self.tables[mesh] = ((), ())
            source, mean = self._stiffness_mean(mesh, data, ranged, geometry, kmax)
            q[f"{mesh}_planet_stiffness"] = mean
            q[f"{mesh}_stiffness_source"] = source

    def _stiffness_source(self, mesh, face):
        """(mesh data or None, whether min and max are stated, whether the tooth geometry
        gives the pair curves) of `mesh`; an estimate chosen by source needs face_width."""
        data = self.meshes.get(mesh)
        given = [f"{mesh}_stiffness_max" in self.stated, f"{mesh}_stiffness_min" in self.stated]
        if any(given) and not all(given):
            missing = f"{mesh}_stiffness_{'min' if given[0] else 'max'}"
            raise ParameterError(missing, "missing", f"a value beside its {mesh} partner")
        estimate = data.source if data is not None and data.source in ESTIMATES else None
        if estimate is not None:
            data = None  # a choice of estimate, no data
            if face is None:
                raise ParameterError(
                    "face_width", "missing", f"a value for the {estimate} mesh stiffness"
                )
        geometry = data is None and not all(given) and face is not None
        geometry = geometry and estimate != "iso6336"
        return data, all(given), geometry

    def _stiffness_range(self, mesh, face, ranged, geometry):
        """(k_min, k_max) [N/m] of `mesh`: stated, the geometry pair curves' means over the
        nominal single and double contact zones, ISO 6336-1 (contact ratio <= 2) or NaN."""
        if ranged:
            return self.stated[f"{mesh}_stiffness_min"], self.stated[f"{mesh}_stiffness_max"]
        if geometry:
            stated_mean = self.stated.get(f"{mesh}_planet_stiffness")
            self.pairs[mesh] = self._pair_curves(mesh, face, stated_mean)
            return contact_means(self.pairs[mesh][1])  # nominal contact zones
        if face is not None and self.q[f"{mesh}_contact_ratio"] <= 2:
            return self._iso(mesh, face)
        return math.nan, math.nan

    def _stiffness_mean(self, mesh, data, ranged, geometry, kmax):
        """(stiffness source, mean mesh stiffness [N/m]) of `mesh`; refused when nothing
        gives the mean. A rectangular wave's mean is k_min + (k_max - k_min) (cr - 1)."""
        q = self.q
        mean_name = f"{mesh}_planet_stiffness"
        if data is not None:
            source = data.source
            self.tables[mesh] = (data.harmonics, data.harmonics_tpm)
            mean = self.stated.get(mean_name, data.mean)
        elif geometry:
            source = "geometry"
            mean = curve_mean(self.pairs[mesh][0])
        else:
            source = "rectangular" if ranged else "iso6336"
            mean = self.stated.get(mean_name)
            if mean is None and not math.isnan(kmax):
                kmin = q[f"{mesh}_stiffness_min"]
                mean = kmin + (kmax - kmin) * (q[f"{mesh}_contact_ratio"] - 1)
        if mean is None or (data is None and math.isnan(kmax) and mean_name not in self.stated):
            raise ParameterError(
                mean_name,
                "missing",
                f"a known {mesh}-planet mesh stiffness: [{mesh}_mesh_stiffness] harmonics "
                f"or samples with {mean_name}, {mesh}_stiffness_max and "
                f"{mesh}_stiffness_min, or face_width for the ISO 6336-1 estimate "
                "(contact ratio <= 2)",
            )
        if data is None and math.isnan(kmax):
            source = "constant"  # only a mean is known
        return source, mean

    def tooth_data(self):
        """Cutting tools and materials of the teeth (recorded whichever source is used):
        Young's modulus and Poisson's ratio of each gear, its own or the common one."""
        q = self.q
        for name in ("rack_fillet_radius_coefficient", "ring_cutter_teeth"):
            q[name] = self.value(name)
        for prop in ("youngs_modulus", "poisson_ratio"):
            q[prop] = self.value(prop)
            for gear in GEARS:
                q[f"{gear}_{prop}"] = self.stated.get(f"{gear}_{prop}", q[prop])

    def _stiffness_load(self, face: float) -> float:
        """Tangential load per face width F_t / b [N/m] at the sun's reference circle."""
        q = self.q
        load = self.stated.get("stiffness_load")
        if load is None:
            reference = q["sun_teeth"] * q["module"] / 2
            load = self.required("torque") / (q["n_planets"] * reference * face)
        q["stiffness_load"] = load
        return load

    def _pair_curves(self, mesh: str, face: float, mean: float | None):
        """(without, with relief) pair stiffness curves of `mesh` from the tooth geometry,
        on the system's contact ratio, scaled to a stated mean."""
        q = self.q
        # The normal load of one planet's mesh (both meshes of a planet carry the same).
        per_face = self._stiffness_load(face)
        if "stiffness_load" in self.stated:  # F_t at the sun's reference circle
            load = per_face * face / math.cos(q["pressure_angle"])
        else:
            load = self.required("torque") / (q["n_planets"] * q["sun_base_radius"])
        gears = MESH_GEARS[mesh == "ring"]  # (driver, driven)
        bores = tuple(None if g == "ring" else self.value(f"{g}_bore_diameter") / 2 for g in gears)
        try:
            pairs = geometry_pair_stiffness(
                **mesh_pair_arguments(q, mesh, face_width=face, load=load, inner_radii=bores)
            )
        except ToothGeometryError as err:
            raise ParameterError(
                "torque" if err.name == "load" else err.name,
                "missing" if err.value is None else err.value,
                f"{err.expected} (the geometry mesh stiffness; [{mesh}_mesh_stiffness] "
                'source = "iso6336" estimates it without the tooth shape)',
            ) from None
        return fit_pair_curves(pairs, q[f"{mesh}_contact_ratio"], mean)

    def _iso(self, mesh: str, face: float) -> tuple[float, float]:
        return iso_estimate(self.q, mesh, face, self._stiffness_load(face))

    # -- timing ---------------------------------------------------------------------------
    def timing(self):
        q = self.q
        sun_table, ring_table = self.tables["sun"][0], self.tables["ring"][0]
        cr_s = q["sun_contact_ratio"]
        if sun_table and "sun_contact_start" not in self.stated:
            # The double-contact zone is centred where the first harmonic peaks.
            sun_centre = double_contact_centre(sun_table[0])
            q["sun_contact_start"] = (sun_centre - (cr_s - 1) / 2) % 1.0
        else:
            start = self.choose("sun_contact_start", self._geometric_start)
            sun_centre = start + (cr_s - 1) / 2
        if sun_table and ring_table:
            self.choose(
                "gamma_sr",
                lambda: 2 * math.pi * (double_contact_centre(ring_table[0]) - sun_centre),
            )
        else:
            self.choose("gamma_sr", self._geometric_phase)

    def _geometry_arguments(self) -> dict:
        q = self.q
        return {
            "planet_teeth": q["planet_teeth"],
            "module": q["module"],
            "pressure_angle": q["pressure_angle"],
            "planet_profile_shift": q["planet_profile_shift"],
            "sun_base_radius": q["sun_base_radius"],
            "planet_base_radius": q["planet_base_radius"],
            "ring_base_radius": q["ring_base_radius"],
            "sun_tip_radius": self.tips["sun"],
            "planet_tip_radius": self.tips["planet"],
            "ring_tip_radius": self.tips["ring"],
            "sun_pressure_angle": q["sun_pressure_angle"],
            "ring_pressure_angle": q["ring_pressure_angle"],
            "sun_contact_ratio": q["sun_contact_ratio"],
            "ring_contact_ratio": q["ring_contact_ratio"],
            "sun_teeth": q["sun_teeth"],
            "ring_teeth": q["ring_teeth"],
        }

    def _geometric_start(self):
        return self._from_geometry("sun_contact_start", sun_contact_start_from_geometry)

    def _geometric_phase(self):
        return self._from_geometry("gamma_sr", sun_ring_phase)

    def _from_geometry(self, name, derive):
        """Mesh timing from the involute geometry (Parker & Lin 2004 phasing)."""
        try:
            return derive(**self._geometry_arguments())
        except ValueError as err:
            raise ParameterError(
                name, "missing", f"a value: the tooth geometry gives none ({err})"
            ) from None

    # -- masses ---------------------------------------------------------------------------
    def masses(self):
        q = self.q
        rho = self.value("density")
        q["density"] = rho
        face = self.stated.get("face_width")
        for name in ("sun_bore_diameter", "planet_bore_diameter"):
            q[name] = self.value(name)
        q["ring_outer_diameter"] = self.stated.get("ring_outer_diameter", math.nan)
        discs = {
            "sun": (q["sun_teeth"] * q["module"], q["sun_bore_diameter"], q["sun_base_radius"]),
            "planet": (
                q["planet_teeth"] * q["module"],
                q["planet_bore_diameter"],
                q["planet_base_radius"],
            ),
            "ring": (
                q["ring_outer_diameter"],
                q["ring_teeth"] * q["module"],
                q["ring_base_radius"],
            ),
        }
        ring_fixed = self.value("ring_fixed")
        carrier_fixed = self.value("carrier_rotation_fixed")
        for member, (outer, inner, base) in discs.items():
            mass_name, inertia_name = f"{member}_mass", f"{member}_inertia"
            known = face is not None and not math.isnan(outer)
            mass = face * rho * math.pi * (outer**2 - inner**2) / 4 if known else math.nan
            inertia = mass * (outer**2 + inner**2) / 8 / base**2 if known else math.nan
            for name, value in ((mass_name, mass), (inertia_name, inertia)):
                if name in self.stated:
                    q[name] = self.stated[name]
                elif not math.isnan(value):
                    q[name] = value
                elif member == "ring" and ring_fixed:
                    q[name] = math.nan  # does not enter: the ring is fixed
                else:
                    what = (
                        "ring_outer_diameter and face_width" if member == "ring" else "face_width"
                    )
                    raise ParameterError(
                        name, "missing", f"a value, or {what} to compute it from the geometry"
                    )
        q["carrier_mass"] = self.required("carrier_mass")
        if "carrier_inertia" in self.stated or not carrier_fixed:
            q["carrier_inertia"] = self.required(
                "carrier_inertia", " (the carrier rotation is free)"
            )
        else:
            q["carrier_inertia"] = math.nan  # does not enter: the carrier rotation is fixed

    # -- the model ------------------------------------------------------------------------
    def system(self) -> GearSystem:
        q = self.q
        ring_fixed = self.value("ring_fixed")
        for name in MODEL_PARAMETERS:
            if name in q:
                continue
            if name in self.stated:
                q[name] = self.stated[name]
            elif name == "ring_bearing_stiffness" and ring_fixed:
                q[name] = math.nan
            else:
                q[name] = self.required(name)
        fields = {name: q[name] for name in MODEL_PARAMETERS}
        fields["planet_angles"] = tuple(float(a) for a in fields["planet_angles"])
        for mesh, (pair, pair_tpm) in self.pairs.items():
            fields[f"{mesh}_pair_stiffness"], fields[f"{mesh}_pair_stiffness_tpm"] = pair, pair_tpm
        system = GearSystem(
            **fields,
            sun_harmonics=tuple(self.tables["sun"][0]),
            sun_harmonics_tpm=tuple(self.tables["sun"][1]),
            ring_harmonics=tuple(self.tables["ring"][0]),
            ring_harmonics_tpm=tuple(self.tables["ring"][1]),
            sun_stiffness_source=q["sun_stiffness_source"],
            ring_stiffness_source=q["ring_stiffness_source"],
        )
        # A geometry mesh's Fourier table (stiffness_model = "fourier"): its curve's
        # harmonics, which need the mesh timing of the finished system.
        tables = {
            f"{mesh}_harmonics{tpm}": tuple(
                mesh_stiffness(system, mesh, "geometry", bool(tpm)).harmonics(CURVE_HARMONICS)
            )
            for mesh in self.pairs
            for tpm in ("", "_tpm")
        }
        return system.replace(**tables) if tables else system
