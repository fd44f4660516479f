"""Exact relief optimum (spec key `optimise`): against an independent numerical
minimiser of the same model, and against the grid argmins of the paper's studies."""

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize, minimize_scalar

from survey.engine.methods import METHODS
from survey.errors import SpecError
from survey.gears import PerturbationSolution, preset
from survey.gears.relief_optimum import RELIEF_FLOOR, optimal_amounts
from survey.spec.model import parse_spec

PIPELINES = Path(__file__).parents[2] / "pipelines"
UM = 1e-6
WIDE = {"sun_tpm_amount": (0.0, 1e-3), "ring_tpm_amount": (0.0, 1e-3)}


@pytest.fixture(scope="module")
def solutions():
    system = preset("bahk2013-1")
    return {mode: PerturbationSolution(system, "fourier", mode) for mode in (1, 2)}


@pytest.mark.parametrize("mode", [1, 2])
def test_one_amount_agrees_with_a_numerical_minimiser(solutions, mode):
    solution = solutions[mode]
    starts = np.radians([29.0, 30.6, 32.0])
    exact = optimal_amounts(solution, ["sun_tpm_amount"], WIDE, sun_tpm_start=starts)
    for start, amount, xi3 in zip(starts, exact["sun_tpm_amount"], exact["xi3"], strict=True):
        found = minimize_scalar(
            lambda a, s=start: abs(complex(solution.xi3(sun_tpm_amount=a, sun_tpm_start=s))),
            bounds=(RELIEF_FLOOR, 1e-3),
            method="bounded",
            options={"xatol": 1e-12},
        )
        assert amount == pytest.approx(found.x, abs=1e-9)  # 1 nm: the minimiser's tolerance
        assert abs(xi3) <= found.fun * (1 + 1e-9)
        unmodified = abs(complex(solution.xi3(sun_tpm_amount=0.0, sun_tpm_start=start)))
        assert abs(xi3) <= unmodified


def test_two_amounts_agree_with_a_numerical_minimiser(solutions):
    solution = solutions[1]
    # A lower bound keeps both meshes relieved: one smooth convex quadratic on the box.
    bounds = {"sun_tpm_amount": (1 * UM, 200 * UM), "ring_tpm_amount": (1 * UM, 200 * UM)}
    exact = optimal_amounts(solution, list(bounds), bounds)

    def peak(x):
        return abs(complex(solution.xi3(sun_tpm_amount=x[0] * UM, ring_tpm_amount=x[1] * UM)))

    found = min(
        (
            minimize(peak, x0, bounds=[(1, 200), (1, 200)], method="L-BFGS-B", tol=1e-14)
            for x0 in ([50, 50], [10, 150], [150, 10])
        ),
        key=lambda r: r.fun,
    )
    assert abs(exact["xi3"]) <= found.fun * (1 + 1e-6)
    got = [float(exact["sun_tpm_amount"]) / UM, float(exact["ring_tpm_amount"]) / UM]
    np.testing.assert_allclose(got, found.x, atol=0.05)  # 0.05 um: the minimiser's reach


def _optimised_spec(text: str, names) -> str:
    for name in names:
        text = re.sub(rf"^{name} = .*\n", "", text, flags=re.M)
    listed = "[" + ", ".join(f'"{n}"' for n in names) + "]"
    return re.sub(r"^(method = .*\n)", rf"\1optimise = {listed}\n", text, flags=re.M)


STUDIES = [
    ("fig11", ["sun_tpm_amount"]),
    ("fig16", ["sun_tpm_amount", "ring_tpm_amount"]),
    ("fig17", ["sun_tpm_amount"]),
    ("fig19", ["sun_tpm_amount"]),
    ("fig21", ["sun_tpm_amount"]),
]


@pytest.mark.parametrize("study, names", STUDIES)
def test_exact_optimum_matches_the_grid_argmin_of_the_paper_studies(study, names):
    """Interior grid argmin: the exact optimum within one grid step. On an edge: beyond
    it. The edges of an amount axis are its last value and, at the low end, its first
    two: 0 is the unmodified mesh and the first positive value the edge of the relieved
    designs (the "with TPM" stiffness makes them two pieces)."""
    text = (PIPELINES / f"{study}.toml").read_text()
    grid_spec = parse_spec(text, folder=PIPELINES)
    exact_spec = parse_spec(_optimised_spec(text, names), folder=PIPELINES)
    method = METHODS["perturbation"]
    grid = method.compute(grid_spec, grid_spec.grid).outputs["sun_rotation_peak"]
    exact = method.compute(exact_spec, exact_spec.grid).outputs
    axes = list(grid_spec.grid)
    others = [a for a in axes if a not in names]
    assert others == list(exact_spec.grid)
    grid = np.transpose(grid, [axes.index(a) for a in others + names])
    n_other = len(others)
    checked = 0
    for point in np.ndindex(grid.shape[:n_other]):
        values = grid[point]
        where = np.unravel_index(np.nanargmin(values), values.shape)
        assert exact["optimal_sun_rotation_peak"][point] <= np.nanmin(values) * (1 + 1e-9)
        interior = all(2 <= i <= values.shape[k] - 2 for k, i in enumerate(where))
        for name, i in zip(names, where, strict=True):
            axis = grid_spec.grid[name]
            step = axis[1] - axis[0]
            found = exact[f"optimal_{name}"][point]
            if interior:
                assert abs(found - axis[i]) <= step, (study, point, name)
            elif i == axis.size - 1:
                assert found >= axis[-1], (study, point, name)
            elif i <= 1:
                assert found <= axis[1], (study, point, name)
            checked += 1
    assert checked == int(np.prod(grid.shape[:n_other])) * len(names)


def test_optimise_spec_outputs_and_unmodified_reference():
    spec = parse_spec(
        'name = "t"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'
        'optimise = ["sun_tpm_amount"]\noptimise_bounds = { sun_tpm_amount = ["0 um", "50 um"] }\n'
        "[grid]\nmode = [1, 2]\n"
    )
    assert spec.optimise_bounds["sun_tpm_amount"] == pytest.approx((0.0, 50 * UM))
    names = [o.name for o in METHODS["perturbation"].outputs_for(spec)]
    assert "optimal_sun_tpm_amount" in names and "unmodified_planet_translation_peak" in names
    out = METHODS["perturbation"].compute(spec, spec.grid).outputs
    # Mode 1's optimum (71.5 um, Fig. 11) lies beyond the 50 um bound: clipped to it.
    assert out["optimal_sun_tpm_amount"][0] == pytest.approx(50 * UM)
    system = preset("bahk2013-1")
    for k, mode in enumerate((1, 2)):
        solution = PerturbationSolution(system, "fourier", mode)
        at_zero = solution.peaks(sun_tpm_amount=0.0)["sun_rotation_peak"]
        assert out["unmodified_sun_rotation_peak"][k] == pytest.approx(float(at_zero))
        best = solution.peaks(sun_tpm_amount=out["optimal_sun_tpm_amount"][k])
        assert out["optimal_sun_rotation_peak"][k] == pytest.approx(
            float(best["sun_rotation_peak"])
        )


BASE = 'name = "t"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n'


@pytest.mark.parametrize(
    "extra, match",
    [
        ('optimise = ["sun_tpm_start"]\n', r"'optimise' = \['sun_tpm_start'\] is invalid"),
        ("optimise = []\n", r"'optimise' = \[\] is invalid"),
        ('objective = "sun_rotation_peak"\n', r"'objective' is given without 'optimise'"),
        (
            'optimise = ["sun_tpm_amount"]\nobjective = "ste_rms"\n',
            r"'objective' = 'ste_rms' is unknown",
        ),
        (
            'optimise = ["sun_tpm_amount"]\n[grid]\nsun_tpm_amount = [0.0, 1e-5]\n',
            r"'optimise' names 'sun_tpm_amount', which is also in",
        ),
        (
            'optimise = ["sun_tpm_amount"]\noptimise_bounds = { ring_tpm_amount = [0.0, 1e-4] }\n',
            r"\[optimise_bounds\] ring_tpm_amount is not optimised",
        ),
        (
            'optimise = ["sun_tpm_amount"]\n'
            'optimise_bounds = { sun_tpm_amount = ["90 um", "9 um"] }\n',
            r"sun_tpm_amount = \['90 um', '9 um'\] is invalid: expected low < high",
        ),
        (
            'optimise = ["sun_tpm_amount"]\noptimise_bounds = { sun_tpm_amount = [0.0, 2.0] }\n',
            r"'sun_tpm_amount' = 2 \[m\] is out of range",
        ),
    ],
)
def test_bad_optimise_keys_name_key_value_and_expectation(extra, match):
    with pytest.raises(SpecError, match=match):
        parse_spec(BASE + extra)


def test_optimise_needs_the_perturbation_method():
    with pytest.raises(SpecError, match=r"'optimise' does not apply to method 'static'"):
        parse_spec(BASE.replace("perturbation", "static") + 'optimise = ["sun_tpm_amount"]\n')
