"""Time-domain check (model 1): every tooth pair's contact and separation.

    M x'' + (C + Omega_c G) x' + (K_b - Omega_c^2 K_Omega) x
        + sum_meshes sum_pairs k_b(t) max(b . x - h_b(t), 0) b = F

C is modal damping from the damping ratio (all modes of the mean-stiffness
model), Omega_c the carrier speed (2 pi f_mesh / z_r with the ring held; see
survey.gears.kinematics for the other held members). A slow
sweep of mesh frequency runs the given frequencies in order, each point
starting from the previous point's end state, with `cycles` mesh cycles per
point of which the last `record_cycles` are recorded.

The kernel is a fixed-step classical Runge-Kutta (RK4) compiled with numba,
`steps` steps per mesh cycle. A step containing an instant where a pair enters or
leaves contact (where k_b and h_b jump) is split there, each sub-step seeing the
pair values of its own side (survey.gears.steps); the schedule repeats every mesh
cycle, so every stage reads one row of contact tables computed once
(ContactTables): the full and half steps j / (2 steps) and the limits at the split
points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from .contact import ContactTables, contact_tables_at, mesh_forces, mesh_jump_instants
from .kinematics import carrier_speed
from .matrices import lumped_model
from .modes import modes
from .parameters import GearSystem
from .static import MESH_ORDERS, static_states
from .steps import step_schedule
from .tpm_model2 import relief_excitation_tables_at

__all__ = [
    "MESH_ORDERS",
    "STEPS_PER_CYCLE",
    "Record",
    "SweepResult",
    "TimeDomainModel",
    "sweep_outputs",
]

STEPS_PER_CYCLE = 128
# Steady state: the per-cycle RMS must change by less than the tolerance this many
# cycles in a row (one quiet cycle can be a coincidence of a beating transient).
STEADY_CYCLES = 3
BLOW_UP = 1e-2  # m: a deflection this large means the integration diverged
# Compiled once per machine (cache); without the GIL so that threads run in parallel.
_jit = numba.njit(cache=True, nogil=True)
# The kernel's named steps: numba compiles a plain njit function apart and calls it (a
# third slower here), so these are inlined into their caller by numba itself.
_jit_inline = numba.njit(cache=True, nogil=True, inline="always")


@_jit_inline
def _mesh_contact(x, i, phase, bmat, kb, hb):
    """Mesh i at table phase `phase`: its deflection delta = b . x [m], the force
    sum_b k_b max(delta - h_b, 0) along its line of action [N] (Eqs. 4-5), and how many
    of its pairs are within their contact interval (k_b > 0) and how many of those touch.
    """
    d = 0.0
    for k in range(bmat.shape[1]):
        d += bmat[i, k] * x[k]
    force = 0.0
    present = 0
    touching = 0
    for j in range(kb.shape[2]):
        stiffness = kb[i, phase, j]
        if stiffness > 0.0:
            present += 1
            stretch = d - hb[i, phase, j]
            if stretch > 0.0:
                touching += 1
                force += stiffness * stretch
    return d, force, present, touching


@_jit
def _mesh_forces(x, phase, bmat, kb, hb, out):
    """Total force along each mesh's line of action at table phase `phase` [N]."""
    for i in range(bmat.shape[0]):
        out[i] = _mesh_contact(x, i, phase, bmat, kb, hb)[1]


@_jit
def _acceleration(x, v, phase, minv, cmat, kmat, force, bmat, kb, hb, g, out):
    """x'' = M^-1 (F - (C + Omega_c G) x' - (K_b - Omega_c^2 K_Omega) x - sum over meshes
    of the mesh force along its vector b) (Eq. 1 with the pair forces of Eqs. 4-5)."""
    _mesh_forces(x, phase, bmat, kb, hb, g)
    n = x.shape[0]
    for k in range(n):
        f = force[k]
        for m in range(n):
            f -= cmat[k, m] * v[m] + kmat[k, m] * x[m]
        for i in range(bmat.shape[0]):
            f -= bmat[i, k] * g[i]
        out[k] = f * minv[k]


@_jit_inline
def _add_mesh_stats(stats, i, force, d):
    """Mesh i's running force max, sum and sum of squares [N, N, N^2] and deflection
    min and max [m] (row i of `stats`, (meshes, 5))."""
    stats[i, 0] = max(stats[i, 0], force)
    stats[i, 1] += force
    stats[i, 2] += force * force
    stats[i, 3] = min(stats[i, 3], d)
    stats[i, 4] = max(stats[i, 4], d)


@_jit_inline
def _add_orders(harmonics, slot, y, wave, row):
    """Cosine and sine sums of y at the mesh orders of order-table row `row`
    (harmonics[slot], (orders, 2)): y cos(2 pi l t), y sin(2 pi l t)."""
    for m in range(wave.shape[1]):
        harmonics[slot, m, 0] += y * wave[row, m, 0]
        harmonics[slot, m, 1] += y * wave[row, m, 1]


@_jit_inline
def _add_bearing_loads(x, bearings, kp, loads):
    """Each planet bearing's load k_p sqrt(radial^2 + tangential^2) [N] into its running
    max and sum (loads (planets, 2)); bearings: radial then tangential vectors (2 planets, n)."""
    planets = loads.shape[0]
    for p in range(planets):
        radial = 0.0
        tangential = 0.0
        for k in range(x.shape[0]):
            radial += bearings[p, k] * x[k]
            tangential += bearings[planets + p, k] * x[k]
        load = kp * math.sqrt(radial * radial + tangential * tangential)
        loads[p, 0] = max(loads[p, 0], load)
        loads[p, 1] += load


@_jit_inline
def _observe(x, phase, row, bmat, kb, hb, bearings, kp, wave, sun, mesh_stats, loads, harmonics):
    """Record one full step at table phase `phase` (row `row` of the order table).

    Parameters
    ----------
    x : (n,) state after the full step [m]
    phase, row : its contact-table phase and order-table row
    bmat, kb, hb : mesh vectors, pair stiffness [N/m] and relief [m] tables
    bearings, kp : planet bearing vectors (2 planets, n) and stiffness [N/m]
    wave, sun : order table (steps, orders, 2) and the sun rotation's index
    mesh_stats : (meshes, 5) force max, sum, sum of squares [N, N, N^2], deflection
        min, max [m]
    loads : (planets, 2) bearing load max and sum [N]
    harmonics : (1 + meshes, orders, 2) cosine and sine sums of sun rotation and
        mesh deflections

    Returns
    -------
    (any mesh fully out of contact, any pair within its contact interval out)
    """
    mesh_lost = False
    pair_lost = False
    for i in range(bmat.shape[0]):
        d, force, present, touching = _mesh_contact(x, i, phase, bmat, kb, hb)
        pair_lost |= touching < present
        mesh_lost |= present > 0 and touching == 0
        _add_mesh_stats(mesh_stats, i, force, d)
        _add_orders(harmonics, 1 + i, d, wave, row)
    _add_orders(harmonics, 0, x[sun], wave, row)
    _add_bearing_loads(x, bearings, kp, loads)
    return mesh_lost, pair_lost


@_jit
def _stage(x, v, slope_x, slope_v, dt, out_x, out_v):
    """One Runge-Kutta stage state: (x + dt slope_x, v + dt slope_v)."""
    for k in range(x.shape[0]):
        out_x[k] = x[k] + dt * slope_x[k]
        out_v[k] = v[k] + dt * slope_v[k]


@_jit
def _rk4_step(x, v, dt, rows, minv, cmat, kmat, force, bmat, kb, hb, g, a, xs, vs):
    """One RK4 (sub-)step of length dt [s] in place, stages at table rows `rows`
    (start, middle, end). a, xs, vs: (4, n), (3, n), (3, n) work arrays."""
    _acceleration(x, v, rows[0], minv, cmat, kmat, force, bmat, kb, hb, g, a[0])
    _stage(x, v, v, a[0], 0.5 * dt, xs[0], vs[0])
    _acceleration(xs[0], vs[0], rows[1], minv, cmat, kmat, force, bmat, kb, hb, g, a[1])
    _stage(x, v, vs[0], a[1], 0.5 * dt, xs[1], vs[1])
    _acceleration(xs[1], vs[1], rows[1], minv, cmat, kmat, force, bmat, kb, hb, g, a[2])
    _stage(x, v, vs[1], a[2], dt, xs[2], vs[2])
    _acceleration(xs[2], vs[2], rows[2], minv, cmat, kmat, force, bmat, kb, hb, g, a[3])
    for k in range(x.shape[0]):
        x[k] += dt / 6.0 * (v[k] + 2.0 * vs[0, k] + 2.0 * vs[1, k] + vs[2, k])
        v[k] += dt / 6.0 * (a[0, k] + 2.0 * a[1, k] + 2.0 * a[2, k] + a[3, k])


@_jit_inline
def _bounded(x):
    """Whether every coordinate is finite and below BLOW_UP [m]."""
    for k in range(x.shape[0]):
        if not (abs(x[k]) < BLOW_UP):
            return False
    return True


@_jit_inline
def _keep_state(x, v, trajectory, row):
    """Row `row` of the trajectory: (x, v) [m, m/s]."""
    n = x.shape[0]
    for k in range(n):
        trajectory[row, k] = x[k]
        trajectory[row, n + k] = v[k]


@_jit_inline
def _record(x, s, steps, bmat, kb, hb, observer, sums, squares, losses, stats):
    """Add the state after full step s to the per-coordinate sums and squares, count a
    step with a mesh / a pair out of contact, and `_observe` it at the step's end phase
    (table phase 2 (s + 1), order row s + 1, both wrapping at the cycle's end).
    stats: (mesh_stats, loads, harmonics)."""
    for k in range(x.shape[0]):
        sums[k] += x[k]
        squares[k] += x[k] * x[k]
    bearings, kp, wave, sun = observer
    mesh_stats, loads, harmonics = stats
    mesh_lost, pair_lost = _observe(
        x, (2 * s + 2) % (2 * steps), (s + 1) % steps, bmat, kb, hb,
        bearings, kp, wave, sun, mesh_stats, loads, harmonics,
    )  # fmt: skip
    if mesh_lost:
        losses[0] += 1.0
    if pair_lost:
        losses[1] += 1.0


@_jit
def _rk4_cycles(
    x,
    v,
    h,
    cycles,
    steps,
    minv,
    cmat,
    kmat,
    force,
    bmat,
    kb,
    hb,
    offsets,
    fractions,
    rows,
    record_from,
    observer,
    sums,
    squares,
    losses,
    mesh_stats,
    loads,
    harmonics,
    trajectory,
):
    """Advance (x, v) in place by `cycles` mesh cycles of `steps` RK4 steps each (Eq. 1).

    Parameters
    ----------
    x, v : (n,) state [m, m/s], updated in place
    h : full step [s], one mesh cycle / steps
    minv, cmat, kmat, force : M^-1 [1/kg], C + Omega_c G [N s/m], K_b - Omega_c^2
        K_Omega [N/m] and the external force F [N]
    bmat, kb, hb : mesh vectors and the pair stiffness [N/m] and relief [m] tables at the
        schedule's rows, the first 2 steps of them at j / (2 steps)
    offsets, fractions, rows : the step schedule (survey.gears.steps.StepSchedule): full
        step s runs the sub-steps offsets[s] .. offsets[s+1] - 1, of lengths fractions
        x h, with stage table rows `rows`
    record_from : the first recorded cycle
    observer : bearing vectors (2 planets, n), planet bearing stiffness [N/m], order
        table (steps, orders, 2), sun rotation index (see `_observe`)
    sums, squares, losses, mesh_stats, loads, harmonics : the statistics accumulated at
        every full step from cycle `record_from` on (`_record`)
    trajectory : (cycles * steps, 2n) receives every state if it has rows

    Returns
    -------
    False if the state stopped being finite or exceeded BLOW_UP, else True.
    """
    n = x.shape[0]
    g = np.empty(bmat.shape[0])
    a = np.empty((4, n))
    xs, vs = np.empty((3, n)), np.empty((3, n))
    stats = (mesh_stats, loads, harmonics)
    row = 0
    for cycle in range(cycles):
        for s in range(steps):
            for q in range(offsets[s], offsets[s + 1]):  # full step s: its sub-steps
                _rk4_step(
                    x, v, fractions[q] * h, rows[q], minv, cmat, kmat, force, bmat, kb, hb,
                    g, a, xs, vs,
                )  # fmt: skip
            if not _bounded(x):
                return False
            if trajectory.shape[0] > 0:
                _keep_state(x, v, trajectory, row)
                row += 1
            if cycle >= record_from:
                _record(x, s, steps, bmat, kb, hb, observer, sums, squares, losses, stats)
    return True


@dataclass
class Record:
    """Statistics of the recorded full steps of one integration (see `_observe`)."""

    samples: int
    sums: np.ndarray  # (n,) [m]
    squares: np.ndarray  # (n,) [m^2]
    losses: np.ndarray  # (2,) steps with a mesh / a pair out of contact
    mesh_stats: np.ndarray  # (meshes, 5)
    loads: np.ndarray  # (planets, 2)
    harmonics: np.ndarray  # (1 + meshes, MESH_ORDERS, 2)

    @classmethod
    def empty(cls, n: int, meshes: int, planets: int) -> Record:
        stats = np.zeros((meshes, 5))
        stats[:, 3], stats[:, 4] = np.inf, -np.inf
        return cls(
            0,
            np.zeros(n),
            np.zeros(n),
            np.zeros(2),
            stats,
            np.zeros((planets, 2)),
            np.zeros((1 + meshes, MESH_ORDERS, 2)),
        )

    def rms(self) -> np.ndarray:
        """(n,) RMS (mean removed) of every coordinate over the recorded steps [m]."""
        mean = self.sums / self.samples
        return np.sqrt(np.maximum(self.squares / self.samples - mean**2, 0.0))

    def order_amplitudes(self) -> np.ndarray:
        """(1 + meshes, MESH_ORDERS) amplitudes of mesh orders 1.. of sun rotation and
        mesh deflections [m]: 2 |mean of y exp(-j 2 pi l t)| over whole mesh cycles."""
        return 2.0 / self.samples * np.hypot(self.harmonics[..., 0], self.harmonics[..., 1])


@dataclass(kw_only=True)
class SweepResult:
    """Per mesh frequency: RMS (mean removed) of every coordinate [m], contact loss
    fractions [1], whether the point is valid, the mesh and bearing statistics of the
    recorded cycles and the static reference mesh forces; built with keywords.

    mesh_force_peak, mesh_force_rms, dte_peak_to_peak : (F, meshes) [N, N, m]
    bearing_load_peak, bearing_load_mean : (F, planets) [N]
    orders : (F, 1 + meshes, MESH_ORDERS) sun rotation then mesh deflections [m]
    static_mesh_force : (positions, meshes) static mesh forces at the kernel's
        table phases [N] (the reference of the dynamic factor)
    """

    frequency: np.ndarray
    rms: np.ndarray
    contact_loss: np.ndarray
    pair_contact_loss: np.ndarray
    ok: np.ndarray
    labels: tuple
    mesh_force_peak: np.ndarray
    mesh_force_rms: np.ndarray
    dte_peak_to_peak: np.ndarray
    bearing_load_peak: np.ndarray
    bearing_load_mean: np.ndarray
    orders: np.ndarray
    cycles_used: np.ndarray
    static_mesh_force: np.ndarray
    end_state: np.ndarray | None = None  # (x, v) after the last point [m, m/s]
    history: dict | None = None  # waveforms of the recorded cycles (TimeDomainModel.waveforms)


class TimeDomainModel:
    """Matrices, damping and contact tables of one system, ready to integrate.

    Parameters
    ----------
    system : the gear system (its relief and damping ratio are used)
    stiffness_model : "fourier", "rectangular" or "constant"
    steps : RK4 steps per mesh cycle
    carrier_speed_terms : include Omega_c G and -Omega_c^2 K_Omega
    fixed_member : the member held ("ring", "carrier" or "sun"): sets the carrier
        speed at a mesh frequency (survey.gears.kinematics.carrier_speed)
    tpm_model : 1 (every tooth pair, survey.gears.contact) or 2 (mesh stiffness with
        the relief as an STE excitation, survey.gears.tpm_model2); with model 2 the
        pair contact loss is that of the whole mesh
    split_at_jumps : split each step where a pair enters or leaves contact
        (survey.gears.steps); False integrates across them, the jumps then falling
        on the step's stages (the kernel before the split, kept for comparison:
        benchmarks/timedomain_kernel.py)
    """

    def __init__(
        self,
        system: GearSystem,
        stiffness_model: str = "fourier",
        steps: int = STEPS_PER_CYCLE,
        carrier_speed_terms: bool = True,
        fixed_member: str = "ring",
        tpm_model: int = 1,
        split_at_jumps: bool = True,
    ):
        self.system = system
        self.fixed_member = fixed_member
        self.stiffness_model = stiffness_model
        self.steps = steps
        self.carrier_speed_terms = carrier_speed_terms
        self.model = lumped_model(system)
        solution = modes(system, stiffness_model)
        m = self.model.mass
        v = solution.vectors
        zeta = system.damping_ratio
        self.damping = m @ v @ np.diag(2 * zeta * solution.omega) @ v.T @ m  # modal damping
        self.schedule = step_schedule(steps, mesh_jump_instants(system) if split_at_jumps else [])
        tables = relief_excitation_tables_at if tpm_model == 2 else contact_tables_at
        # every stage's table row; the first 2 steps rows are the full and half steps
        self.stage_tables = tables(
            system, self.model, stiffness_model, self.schedule.phases, self.schedule.sides
        )
        grid = slice(0, 2 * steps)
        self.tables = ContactTables(
            mesh_vectors=self.stage_tables.mesh_vectors,
            stiffness=self.stage_tables.stiffness[:, grid],
            relief=self.stage_tables.relief[:, grid],
            phases=self.stage_tables.phases[grid],
        )
        self.inverse_mass = 1.0 / np.diag(m)
        self.force = np.zeros(len(self.model.labels))
        self.force[self.model.index("sun_u")] = system.torque / system.sun_base_radius
        self.labels = self.model.labels
        phase = np.arange(steps)[:, None] * np.arange(1, MESH_ORDERS + 1)[None, :] / steps
        self.order_table = np.stack([np.cos(2 * np.pi * phase), np.sin(2 * np.pi * phase)], -1)
        self.observer = (
            np.vstack([self.model.bearing_radial, self.model.bearing_tangential]),
            float(system.planet_bearing_stiffness),
            self.order_table,
            self.model.index("sun_u"),
        )
        self._static = None

    def static_states(self) -> np.ndarray:
        """Static equilibrium at each of the kernel's table phases [m], (2 steps, n)."""
        if self._static is None:
            self._static = static_states(self.system, self.model, self.tables)
        return self._static

    def static_state(self) -> np.ndarray:
        """Static equilibrium at mesh phase 0 [m]: the sweep's starting point."""
        return self.static_states()[0].copy()

    def matrices(self, mesh_frequency: float):
        """(C + Omega G, K_b - Omega^2 K_Omega) at a mesh frequency [Hz]."""
        omega_c = float(carrier_speed(self.system, mesh_frequency, self.fixed_member))
        if not self.carrier_speed_terms:
            omega_c = 0.0
        return (
            self.damping + omega_c * self.model.gyroscopic,
            self.model.bearing_stiffness - omega_c**2 * self.model.centripetal,
        )

    def integrate(self, mesh_frequency, cycles, x, v, record_from=None, trajectory=False):
        """Advance the state (x, v) [m, m/s] by `cycles` mesh cycles at one frequency.

        Returns (ok, Record of the cycles >= record_from, trajectory or None); x and
        v are updated in place.
        """
        cmat, kmat = self.matrices(mesh_frequency)
        record_from = cycles if record_from is None else record_from
        meshes, planets = self.tables.stiffness.shape[0], self.model.sun_mesh.shape[0]
        record = Record.empty(x.size, meshes, planets)
        record.samples = (cycles - record_from) * self.steps
        rows = cycles * self.steps if trajectory else 0
        path = np.empty((rows, 2 * x.size))
        ok = _rk4_cycles(
            x,
            v,
            1.0 / (mesh_frequency * self.steps),
            cycles,
            self.steps,
            self.inverse_mass,
            cmat,
            kmat,
            self.force,
            self.stage_tables.mesh_vectors,
            self.stage_tables.stiffness,
            self.stage_tables.relief,
            self.schedule.offsets,
            self.schedule.fractions,
            self.schedule.rows,
            record_from,
            self.observer,
            record.sums,
            record.squares,
            record.losses,
            record.mesh_stats,
            record.loads,
            record.harmonics,
            path,
        )
        return ok, record, (path if trajectory else None)

    def waveforms(self, path: np.ndarray, mesh_frequency: float) -> dict[str, np.ndarray]:
        """Waveforms of recorded full steps: `path` (S, 2n) the states after S
        consecutive full steps of a point, the first ending at mesh phase 1 / steps.

        Returns time (S,) [s] from the start of the recording; sun_rotation (S,) [m];
        mesh_deflection and mesh_force (meshes, S) [m, N] (sun meshes of planets 1..N,
        then ring meshes; force = sum over pairs of k_b max(delta - h_b, 0));
        bearing_load (planets, S) [N].
        """
        x = path[:, : len(self.labels)]
        samples = x.shape[0]
        phase = (2 * (np.arange(samples) + 1)) % (2 * self.steps)  # table phase of each row
        deflection = self.tables.mesh_vectors @ x.T  # (meshes, S)
        k = self.tables.stiffness[:, phase, :]
        stretch = deflection[:, :, None] - self.tables.relief[:, phase, :]
        force = np.where(k > 0, k * np.maximum(stretch, 0.0), 0.0).sum(axis=2)
        return {
            "time": (np.arange(samples) + 1) / (mesh_frequency * self.steps),
            "sun_rotation": x[:, self.model.index("sun_u")],
            "mesh_deflection": deflection,
            "mesh_force": force,
            "bearing_load": self.model.planet_bearing_loads(
                x, self.system.planet_bearing_stiffness
            ).T,
        }

    def settle(self, mesh_frequency, limit, x, v, tolerance):
        """Integrate whole mesh cycles until the response is steady, at most `limit`.

        Steady: the RMS of one cycle changes from the cycle before by less than
        `tolerance` x its largest coordinate (max_k |r_k - r'_k| <= tol max_k r_k, all
        coordinates in [m]), STEADY_CYCLES cycles in a row. Returns (ok, cycles used);
        x and v are updated in place. The state after c cycles is bit for bit the
        one of `integrate(.., c, ..)`: the kernel carries nothing else between calls.
        """
        previous, quiet = None, 0
        for used in range(1, limit + 1):
            ok, record, _ = self.integrate(mesh_frequency, 1, x, v, record_from=0)
            if not ok:
                return False, used
            rms = record.rms()
            if previous is not None:
                change = np.max(np.abs(rms - previous))
                quiet = quiet + 1 if change <= tolerance * np.max(rms) else 0
                if quiet >= STEADY_CYCLES:
                    return True, used
            previous = rms
        return True, limit

    def sweep(
        self,
        frequencies,
        cycles: int,
        record_cycles: int,
        history: bool = False,
        state=None,
        steady_tolerance: float = 0.0,
        on_point=None,
    ) -> SweepResult:
        """Run the mesh frequencies in the order given (slow sweep).

        Parameters
        ----------
        frequencies : mesh frequencies [Hz], each point starting from the previous
            point's end state
        cycles, record_cycles : mesh cycles integrated per point and the last of them
            recorded
        history : also keep the waveforms of the recorded cycles (`SweepResult.history`)
        state : (x, v) [m, m/s] to start from, the end state of the sweep's previous
            segment (default, or where not finite: the static equilibrium); the
            result's end_state continues the sweep exactly
        steady_tolerance : 0 integrates `cycles` at every point; > 0 stops settling a
            point once steady (`settle`) and records the next `record_cycles`, so that
            `cycles` is an upper bound and `cycles_used` says what was integrated. A
            point that never settles is integrated exactly as with fixed cycles.
        on_point : called with no argument after each frequency (progress)

        Returns
        -------
        SweepResult, NaN at a point that diverged (the next one restarts from statics).
        """
        frequencies = np.asarray(frequencies, dtype=float)
        out = self._unfilled(frequencies, record_cycles * self.steps if history else None)
        x, v = self._start(state)
        for i, frequency in enumerate(frequencies):
            if i and on_point is not None:  # point i - 1 is done (also one that diverged)
                on_point()
            good, out.cycles_used[i], record, path = self._point(
                frequency, cycles, record_cycles, x, v, steady_tolerance, history
            )
            if not good:  # diverged: report NaN, restart the next point from statics
                x, v = self._start(None)
                continue
            _store(out, i, record)
            if history:
                recorded = path[-record_cycles * self.steps :]
                for name, wave in self.waveforms(recorded, frequency).items():
                    out.history[name][i] = wave
        if frequencies.size and on_point is not None:
            on_point()
        out.end_state = np.concatenate([x, v])
        return out

    def _unfilled(self, frequencies: np.ndarray, recorded: int | None) -> SweepResult:
        """A SweepResult of NaN at every frequency, not ok, no cycle used, with the
        static mesh forces; unless `recorded` is None, a NaN history of that many steps."""
        n, f = len(self.labels), frequencies.size
        meshes, planets = self.tables.stiffness.shape[0], self.model.sun_mesh.shape[0]

        def nan(*shape):
            return np.full((f, *shape), np.nan)

        out = SweepResult(
            frequency=frequencies,
            rms=nan(n),
            contact_loss=nan(),
            pair_contact_loss=nan(),
            ok=np.zeros(f, dtype=bool),
            labels=self.labels,
            mesh_force_peak=nan(meshes),
            mesh_force_rms=nan(meshes),
            dte_peak_to_peak=nan(meshes),
            bearing_load_peak=nan(planets),
            bearing_load_mean=nan(planets),
            orders=nan(1 + meshes, MESH_ORDERS),
            cycles_used=np.zeros(f, dtype=np.int64),
            static_mesh_force=mesh_forces(self.tables, self.static_states()),
        )
        if recorded is not None:
            out.history = {
                "time": nan(recorded),
                "sun_rotation": nan(recorded),
                "mesh_deflection": nan(meshes, recorded),
                "mesh_force": nan(meshes, recorded),
                "bearing_load": nan(planets, recorded),
            }
        return out

    def _start(self, state) -> tuple[np.ndarray, np.ndarray]:
        """(x, v) [m, m/s] to start from: `state` (x then v) where given and finite,
        else the static equilibrium at rest."""
        n = len(self.labels)
        if state is not None and np.all(np.isfinite(state[: 2 * n])):
            return np.array(state[:n], dtype=float), np.array(state[n : 2 * n], dtype=float)
        return self.static_state(), np.zeros(n)

    def _point(self, frequency, cycles, record_cycles, x, v, steady_tolerance, history):
        """One sweep point from (x, v), updated in place: settle it (where
        `steady_tolerance` > 0, at most cycles - record_cycles) and integrate the rest,
        recording the last `record_cycles`.

        Returns (ok, cycles integrated (where it diverged: the cycles attempted), Record
        of the recorded cycles, trajectory of the last integration or None); the Record
        is None where settling diverged.
        """
        settled, good, remaining = 0, True, cycles
        if steady_tolerance > 0:
            good, settled = self.settle(frequency, cycles - record_cycles, x, v, steady_tolerance)
            remaining = record_cycles
        if not good:
            return False, settled, None, None
        good, record, path = self.integrate(
            frequency, remaining, x, v, record_from=remaining - record_cycles, trajectory=history
        )
        return good, settled + remaining, record, path


def _store(out: SweepResult, i: int, record: Record) -> None:
    """Fill point i of `out` from the record of its recorded cycles."""
    samples = record.samples
    out.ok[i] = True
    out.rms[i] = record.rms()
    out.contact_loss[i], out.pair_contact_loss[i] = record.losses / samples
    stats = record.mesh_stats
    out.mesh_force_peak[i] = stats[:, 0]
    out.mesh_force_rms[i] = np.sqrt(stats[:, 2] / samples)
    out.dte_peak_to_peak[i] = stats[:, 4] - stats[:, 3]
    out.bearing_load_peak[i] = record.loads[:, 0]
    out.bearing_load_mean[i] = record.loads[:, 1] / samples
    out.orders[i] = record.order_amplitudes()


def sweep_outputs(result: SweepResult) -> dict[str, np.ndarray]:
    """Outputs of a sweep (docs/spec.md): RMS (mean removed) of sun rotation, the
    largest planet rotation and planet translation (sqrt of zeta and eta variances)
    [m], contact loss [1]; mesh forces, dynamic factors, load sharing, DTE and its
    mesh orders (largest over the planets); per-planet arrays along a last axis.

    Notes
    -----
    K_v = max over planets and recorded time of the dynamic mesh force / max over
    planets and mesh positions of the static mesh force of the same mesh type, so it
    is 1 in the quasi-static limit and carries no load sharing. K_gamma = max over
    planets of the recorded-peak planet bearing load / mean planet bearing load.
    """
    labels = list(result.labels)
    n_planets = sum(lbl.endswith("_zeta") for lbl in labels)
    planet_u = [labels.index(f"planet{n}_u") for n in range(1, n_planets + 1)]
    planet_xy = [
        np.hypot(
            result.rms[:, labels.index(f"planet{n}_zeta")],
            result.rms[:, labels.index(f"planet{n}_eta")],
        )
        for n in range(1, n_planets + 1)
    ]
    out = {
        "sun_rotation_rms": result.rms[:, labels.index("sun_u")],
        "planet_rotation_rms": result.rms[:, planet_u].max(axis=1),
        "planet_translation_rms": np.max(planet_xy, axis=0),
        "contact_loss": result.contact_loss,
        "pair_contact_loss": result.pair_contact_loss,
    }
    for mesh, rows in (("sun", slice(0, n_planets)), ("ring", slice(n_planets, None))):
        static_peak = result.static_mesh_force[:, rows].max()
        out[f"{mesh}_mesh_force_peak"] = result.mesh_force_peak[:, rows].max(axis=1)
        out[f"{mesh}_mesh_force_rms"] = result.mesh_force_rms[:, rows].max(axis=1)
        out[f"{mesh}_static_mesh_force_peak"] = np.full(result.frequency.size, static_peak)
        out[f"{mesh}_dynamic_factor"] = out[f"{mesh}_mesh_force_peak"] / static_peak
        out[f"{mesh}_dte_peak_to_peak"] = result.dte_peak_to_peak[:, rows].max(axis=1)
        out[f"{mesh}_dte_orders"] = result.orders[:, 1:][:, rows].max(axis=1)
    out["sun_rotation_orders"] = result.orders[:, 0]
    mean_load = result.bearing_load_mean.mean(axis=1)
    out["load_sharing_factor"] = result.bearing_load_peak.max(axis=1) / mean_load
    out["planet_load_share"] = result.bearing_load_mean / result.bearing_load_mean.sum(
        axis=1, keepdims=True
    )
    out["cycles_used"] = result.cycles_used
    return out
