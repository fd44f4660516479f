"""The perturbation kernel slab by slab: the slabs cover every point once, the cut is
invisible in the results (bit for bit), and the slabbed kernel against the paper's
equations assembled directly at single points."""

import math

import numpy as np
import pytest

from survey.gears import PerturbationSolution, preset
from survey.gears import slabs as slab_module
from survey.gears.matrices import lumped_model
from survey.gears.perturbation import RESONANCE_OUTPUTS
from survey.gears.slabs import piece, slabs
from survey.gears.stiffness import mesh_stiffness, mesh_timing, planet_delays
from survey.gears.tpm import excitation_harmonics

UM = 1e-6
NAMES = ("modal_amplitude", *RESONANCE_OUTPUTS)


@pytest.mark.parametrize("shape", [(), (5,), (3, 7), (4, 1, 9), (2, 3, 4, 5), (0, 4), (3, 0)])
@pytest.mark.parametrize("points", [1, 6, 20, 10**6])
def test_slabs_cover_every_point_once_in_c_order(monkeypatch, shape, points):
    monkeypatch.setattr(slab_module, "SLAB_POINTS", points)
    seen = np.zeros(shape, dtype=int)
    order = []
    for index in slabs(shape):
        part = seen[(*index, Ellipsis)]
        # at most SLAB_POINTS, or one row of the last axis where that is longer
        assert part.size <= max(points, shape[-1] if shape else 1)
        part += 1
        order.extend(np.arange(seen.size).reshape(shape)[(*index, Ellipsis)].ravel())
    assert np.all(seen == 1)
    assert order == list(range(math.prod(shape)))


def test_piece_reads_the_slab_of_a_broadcasting_array():
    shape = (4, 3, 5)
    column = np.arange(3.0)[:, None]  # (3, 1): broadcasts along the first and last axes
    full = np.broadcast_to(column, shape)
    for index in slabs(shape):
        got = np.broadcast_to(piece(column, index, 3), full[(*index, Ellipsis)].shape)
        assert np.array_equal(got, full[(*index, Ellipsis)])
    assert piece(2.5, (), 0).shape == ()  # a scalar stays a (0-d) view


@pytest.fixture(scope="module")
def system1():
    return preset("bahk2013-1")


def _grid():
    """Relief starts (some beyond the valid shapes: NaN) x sun amounts (zero and
    negative: the no-TPM variant) x ring amounts (zero and positive), with damping."""
    return {
        "sun_tpm_start": np.deg2rad(np.linspace(20.0, 45.0, 9))[:, None, None],
        "sun_tpm_amount": np.linspace(-10 * UM, 140 * UM, 31)[None, :, None],
        "ring_tpm_amount": np.array([0.0, 15 * UM, 40 * UM])[None, None, :],
    }


def _bits(values: dict) -> dict:
    return {name: (np.shape(v), np.asarray(v).tobytes()) for name, v in values.items()}


@pytest.mark.parametrize("damping", [None, 0.02])
def test_the_slab_cut_leaves_every_bit(monkeypatch, system1, damping):
    solution = PerturbationSolution(system1, "fourier", 1)
    grid = _grid()
    results = {}
    for points in (7, 64, 10**9):  # 10**9: one slab, the whole-array evaluation
        monkeypatch.setattr(slab_module, "SLAB_POINTS", points)
        results[points] = _bits(
            {
                **solution.resonance(
                    damping, names=("modal_amplitude", *RESONANCE_OUTPUTS), **grid
                ),
                "xi3": solution.xi3(**grid),
                **{f"mean_{m}": v for m, v in solution.mean_mesh_forces(**grid).items()},
            }
        )
    assert results[7] == results[10**9] and results[64] == results[10**9]
    peak = solution.peaks(damping, **grid)["sun_rotation_peak"]
    assert np.isnan(peak).any() and not np.isnan(peak).all()  # both kinds of point met


def test_resonance_writes_into_the_arrays_given(system1):
    solution = PerturbationSolution(system1, "fourier", 1)
    grid = _grid()
    shape = np.broadcast_shapes(*(v.shape for v in grid.values()))
    out = {name: np.empty(shape) for name in RESONANCE_OUTPUTS}
    got = solution.resonance(out=out, **grid)
    assert all(got[name] is out[name] for name in RESONANCE_OUTPUTS)
    assert _bits(out) == _bits(solution.peaks(**grid) | solution.mesh_forces(**grid))
    wider = {
        "sun_rotation_peak": np.empty((2, *shape)),
        "sun_dynamic_factor": out["sun_dynamic_factor"],
    }
    with pytest.raises(ValueError, match="must all have the shape"):
        solution.resonance(out=wider, **grid)


def _direct(s, zeta):
    """At the system's own relief, every resonance output assembled directly from the
    paper's equations (no affine shortcut, no slabs): x_s from K0 x_s = F + E^(0),
    Xi_3 = v^T (dK^(1) x_s - E^(1)) (Eq. 23), a = |Xi_3| / (w^2 zeta) (Eq. 29), the
    peaks a |v| at the reported coordinates, the mean mesh forces P_n = k0 b_n . x_s
    - A F^(0) and the resonant swing k0 |b_n . v| a."""
    solution = PerturbationSolution(s, "fourier", 1)
    lm = lumped_model(s)
    v = solution.modal.vectors[:, solution.column]
    force = np.zeros(len(lm.labels))
    force[lm.index("sun_u")] = s.torque / s.sun_base_radius
    b = {"sun": lm.sun_mesh, "ring": lm.ring_mesh}
    dk1 = np.zeros_like(lm.mass, dtype=complex)
    e0 = np.zeros(len(lm.labels))
    e1 = np.zeros(len(lm.labels), dtype=complex)
    f0 = {}
    for mesh in ("sun", "ring"):
        amount = getattr(s, f"{mesh}_tpm_amount")
        k = mesh_stiffness(s, mesh, "fourier", amount > 0)
        cr, entry = mesh_timing(s, mesh)
        f0[mesh], f1 = excitation_harmonics(k, cr, entry, s.relief_length(mesh), n_harmonics=1)
        for n, delay in enumerate(planet_delays(s, mesh)):
            phase = np.exp(-2j * np.pi * delay)
            dk1 += k.harmonics(1)[0] * phase * np.outer(b[mesh][n], b[mesh][n])
            e0 += amount * f0[mesh] * b[mesh][n]
            e1 += amount * f1[0] * phase * b[mesh][n]
    x_s = np.linalg.solve(solution.modal.stiffness, force + e0)
    a = abs(v @ (dk1 @ x_s - e1)) / (solution.omega**2 * zeta)
    planets = range(1, s.n_planets + 1)
    out = {
        "sun_rotation_peak": a * abs(v[lm.index("sun_u")]),
        "planet_rotation_peak": a * max(abs(v[lm.index(f"planet{n}_u")]) for n in planets),
        "planet_translation_peak": a
        * max(
            np.hypot(v[lm.index(f"planet{n}_zeta")], v[lm.index(f"planet{n}_eta")])
            for n in planets
        ),
    }
    for mesh in ("sun", "ring"):
        k0 = mesh_stiffness(s, mesh, "fourier", False).mean
        mean = k0 * (b[mesh] @ x_s) - getattr(s, f"{mesh}_tpm_amount") * f0[mesh]
        swing = k0 * np.abs(b[mesh] @ v) * a
        out[f"{mesh}_mesh_force_amplitude"] = swing.max()
        out[f"{mesh}_dynamic_factor"] = (mean + swing).max() / mean.max()
    return out


def test_slabbed_kernel_against_the_equations_at_single_points(monkeypatch, system1):
    """A block of starts x amounts in slabs much smaller than the block, read at points
    on either side of slab edges, against the direct assembly at each point. Tolerance
    1e-9 relative: the two sum the same terms in other orders (round-off ~1e-13), as
    test_perturbation's direct Xi_3 check."""
    monkeypatch.setattr(slab_module, "SLAB_POINTS", 40)  # 2 rows of 17 amounts per slab
    starts = np.deg2rad(np.linspace(28.0, 35.0, 11))
    amounts = np.linspace(1 * UM, 140 * UM, 17)
    solution = PerturbationSolution(system1, "fourier", 1)
    zeta = 0.02
    got = solution.resonance(zeta, sun_tpm_start=starts[:, None], sun_tpm_amount=amounts[None, :])
    for i, j in [(0, 0), (1, 16), (2, 0), (5, 8), (10, 16)]:
        s = system1.replace(sun_tpm_start=float(starts[i]), sun_tpm_amount=float(amounts[j]))
        expected = _direct(s, zeta)
        for name in RESONANCE_OUTPUTS:
            assert got[name][i, j] == pytest.approx(expected[name], rel=1e-9), (name, i, j)
