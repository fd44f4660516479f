"""Relief design at the mesh orders that excite each mode, and the nonlinear model as its
judge: gears whose planet phasing cancels order 1 (z_s / N not an integer, N = 3, 4, 5)
are designed at the order that excites them or get no relief at all; a fast model that
disagrees with the time domain is flagged; the time-domain refinement against a closed
form and against a brute-force time-domain grid."""

import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import zarr

from survey.cli import main
from survey.gears.mesh_orders import NOT_EXCITED, not_excited
from survey.spec.design import design_problem
from survey.spec.model import load_spec
from survey.workflows.design import design
from survey.workflows.design_check import Evaluation, Evaluator, check_executor, refine, scaled
from survey.workflows.design_result import relief_fields

DATA = Path(__file__).parents[1] / "data"
UM = 1e-6
SPEC = """
name = "{name}"
method = "perturbation"
system = "{system}"
[design]
{keys}
torque_range = ["300 N*m", "700 N*m"]
tolerance = {{ amount = "2 um", start = "0.2 deg" }}
{starts}
{extra}
"""


STARTS = 'starts = { start = "21.5 deg", stop = "29.5 deg", num = 9 }'


def _spec(tmp_path, keys="modes = [1, 2]", system="gear_A", extra="check = false", name="g",
          starts=STARTS):  # fmt: skip
    system_path = DATA / f"{system}.toml"
    if not system_path.exists():  # a variant of gear A written beside the spec
        system_path = tmp_path / f"{system}.toml"
    path = tmp_path / f"{name}.toml"
    text = SPEC.format(name=name, system=system_path, keys=keys, extra=extra, starts=starts)
    path.write_text(text)
    return path


def _variant(tmp_path, name, **drawing):
    """Gear A's system file with other teeth and planets (ISO 6336-1 stiffness)."""
    text = (DATA / "gear_A.toml").read_text()
    for key, value in drawing.items():
        text = re.sub(rf"^{key} = .*$", f"{key} = {value}", text, flags=re.M)
    (tmp_path / f"{name}.toml").write_text(text.replace('name = "gear-A"', f'name = "{name}"'))


def test_gear_a_is_designed_at_mesh_order_4(tmp_path, capsys):
    """Gear A (21/33/87, 4 planets): z_s / N = 21 / 4, so the phasing cancels orders 1-3
    and 5 of the rotational modes and order 4 (4 x 21 / 4 = 21) excites them. The design
    protects both modes at order 4, with a worst case far from round-off."""
    out = tmp_path / "out"
    assert main(["design", str(_spec(tmp_path)), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "mode 1 at mesh order 4" in printed and "mode 2 at mesh order 4" in printed
    problem = design_problem(load_spec(_spec(tmp_path)))
    assert problem.targets == ((1, 4), (2, 4)) and problem.skipped == ()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # consolidated: no warning on opening
        ds = xr.open_zarr(out / "design.zarr")
    a = ds.attrs
    assert a["protected_mesh_orders"] == [4, 4] and a["excited"] == 1
    assert a["worst"] > 1e-3 * a["unmodified_worst"] > 0
    assert a["worst"] < a["unmodified_worst"]


def test_nothing_excited_recommends_no_relief(tmp_path, capsys):
    """Gear A at mesh order 1 alone: every (mode, order) is cancelled, so `survey design`
    says so, recommends no relief, draws no figures of round-off and exits 0."""
    out = tmp_path / "out"
    spec = _spec(tmp_path, keys="modes = [1, 2]\nmesh_orders = [1]", extra="")
    assert main(["design", str(spec), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Nothing is excited" in printed and "no relief is recommended" in printed
    assert "mode(s) 1, 2" in printed and "% lower" not in printed
    assert not list(out.glob("*.png"))
    text = (out / "design.md").read_text()
    assert "Nothing is excited" in text and "cancelled by the planet phasing" in text
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        a = xr.open_zarr(out / "design.zarr").attrs
    assert a["excited"] == 0 and a["unexcited_modes"] == [1, 2]
    assert "recommended_sun_tpm_amount" not in a


def test_a_speed_range_protects_every_exciting_order_resonating_in_it(tmp_path):
    """Gear A, mesh frequency 550-620 Hz: mode 1 at order 3 (1706 / 3 = 569 Hz, cancelled)
    and mode 2 at order 4 (2378 / 4 = 594 Hz, excited) resonate in it."""
    spec = _spec(tmp_path, keys='mesh_frequency = ["550 Hz", "620 Hz"]')
    problem = design_problem(load_spec(spec))
    assert problem.targets == ((2, 4),)
    assert problem.skipped == ((1, 3, "cancelled by the planet phasing"),)
    assert problem.natural_frequencies[0] / 4 == pytest.approx(594.5, abs=0.5)


@pytest.mark.parametrize(
    "name, drawing, order",
    [
        ("n3", dict(sun_teeth=20, planet_teeth=34, ring_teeth=88, n_planets=3), 3),
        ("n4", {}, 4),
        ("n5", dict(sun_teeth=33, planet_teeth=22, ring_teeth=77, n_planets=5), 5),
    ],
)
def test_each_mode_is_protected_at_its_lowest_exciting_order(tmp_path, name, drawing, order):
    """N = 3, 4, 5 with z_s / N not an integer: the lowest order l with l z_s divisible
    by N is N itself here (z_s and N coprime)."""
    _variant(tmp_path, name, **drawing)
    problem = design_problem(load_spec(_spec(tmp_path, system=name, starts="")))
    assert problem.targets == ((1, order), (2, order))


def test_system_1_keeps_order_1():
    """System 1 (27 sun teeth, 3 planets): 27 / 3 = 9, so order 1 excites every rotational
    mode and the shipped designs keep order 1."""
    problem = design_problem(load_spec(Path("pipelines/design_system1.toml")))
    assert problem.targets == ((1, 1), (2, 1))


def test_not_excited_is_judged_at_zero_relief_and_both_bounds():
    """An objective driven to round-off by an exact optimum stays excited: only all three
    values (zero relief, both bounds) below NOT_EXCITED of the reference count."""
    reference = 1e-5
    assert not not_excited([1e-20, 2e-6, 3e-6], reference)
    assert not_excited([1e-20, 1e-19, 0.5 * NOT_EXCITED * reference], reference)
    assert not not_excited([1e-20, 1e-19, 2 * NOT_EXCITED * reference], reference)


class _Closed:
    """A stand-in evaluator: the time-domain worst case as a closed form of the scale."""

    def __init__(self, worst, problem):
        self.worst, self.problem, self.calls = worst, problem, []

    def evaluate(self, fields):
        scale = fields["sun_tpm_amount"] / 40e-6
        self.calls.append(scale)
        return Evaluation(len(self.calls) - 1, fields, {}, {}, {}, {}, self.worst(scale), [])


def _problem(tmp_path, extra=""):
    spec = _spec(tmp_path, system="gear_B", extra=f"[design.check]\n{extra}")
    return design_problem(load_spec(spec))


@pytest.mark.parametrize("minimum", [0.73, 1.23])
def test_refinement_finds_the_minimum_of_a_unimodal_worst_case(tmp_path, minimum):
    """Golden section on |s - s*| + 1 [um]: the bracket [0.5, 1.5] x the optimum shrinks
    by 0.618 per evaluation until it is 0.1 um of the 40 um amount wide, so the best
    point lies within 0.1 um of s* after at most 15 evaluations, the optimum first."""
    problem = _problem(tmp_path)
    evaluator = _Closed(lambda s: (abs(s - minimum) + 1) * UM, problem)
    found = refine(evaluator, {"sun_tpm_amount": 40e-6, "sun_tpm_start": 0.5})
    assert evaluator.calls[0] == 1.0 and len(found) <= 15
    best = min(found, key=lambda e: e.worst)
    assert abs(best.fields["sun_tpm_amount"] - minimum * 40e-6) <= 0.1e-6
    assert best.fields["sun_tpm_start"] == 0.5


def test_refinement_extends_the_bracket_once_beyond_an_edge(tmp_path):
    """The minimum at 1.8 x the optimum lies beyond the bracket: the search ends at its
    upper edge, extends it once by its width to [1.5, 2.5] and finds it there; a
    minimum beyond that is not chased further."""
    problem = _problem(tmp_path)
    evaluator = _Closed(lambda s: (abs(s - 1.8) + 1) * UM, problem)
    found = refine(evaluator, {"sun_tpm_amount": 40e-6, "sun_tpm_start": 0.5})
    best = min(found, key=lambda e: e.worst)
    assert 1.5 < best.fields["sun_tpm_amount"] / 40e-6 == pytest.approx(1.8, abs=0.01)
    far = _Closed(lambda s: (abs(s - 4.0) + 1) * UM, problem)
    found = refine(far, {"sun_tpm_amount": 40e-6, "sun_tpm_start": 0.5})
    assert max(far.calls) <= 2.5 + 1e-12


def test_refinement_stops_at_its_tolerance_or_evaluations(tmp_path):
    problem = _problem(tmp_path, 'refine_tolerance = "4 um"')
    coarse = _Closed(lambda s: (abs(s - 1.1) + 1) * UM, problem)
    refine(coarse, {"sun_tpm_amount": 40e-6, "sun_tpm_start": 0.5})
    # the optimum, the two first interior points, then one per shrink by 0.618 until
    # the bracket is below 4 um: 0.618^5 x 40 um = 3.6 um, so 1 + 2 + 5 evaluations
    assert len(coarse.calls) == 8
    problem = _problem(tmp_path, "refine_evaluations = 5")
    few = _Closed(lambda s: (abs(s - 1.1) + 1) * UM, problem)
    refine(few, {"sun_tpm_amount": 40e-6, "sun_tpm_start": 0.5})
    assert len(few.calls) == 5


SMALL = "[design.check]\npoints = 11\ncycles = 30\nrecord_cycles = 10\n"


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_a_disagreeing_fast_model_is_flagged(tmp_path, capsys):
    """Gear B, mode 2: the time-domain peak at mesh order 1 is about 4-5x the
    perturbation peak (the Eq. 29 forcing of mode 2 is small beside what the nonlinear
    model resonates with), far outside [0.8, 1.25]: design.md and the output flag it
    with the ratio, for every checked design above 10 % of the unmodified peak."""
    spec = _spec(tmp_path, keys="modes = [2]", system="gear_B", extra=SMALL + "refine = false")
    out = tmp_path / "out"
    assert main(["design", str(spec), "--out", str(out), "--scheduler", "synchronous",
                 "--no-progress"]) == 0  # fmt: skip
    printed = capsys.readouterr().out
    assert "disagrees with the time domain" in printed
    check = xr.open_zarr(out / "design.zarr", group="check")
    ratio = float(check["agreement"].sel(case="unmodified", mode=2))
    assert ratio > 1.25
    assert f"unmodified, mode 2: time domain / perturbation = {ratio:.2f}" in printed
    assert f"= {ratio:.2f}" in (out / "design.md").read_text()


def test_refined_recommendation_is_the_best_design_checked(tmp_path):
    """System 1, mode 1, a small check with 4 refinement evaluations: the perturbation
    optimum is a checked case beside the refined recommendation, and no checked design
    (the optimum, the unmodified gear, the neighbours) has a smaller time-domain worst
    case than the recommendation; the refinement's evaluations are stored."""
    spec = tmp_path / "s1.toml"
    text = _spec(tmp_path, keys="modes = [1]", extra=SMALL + "refine_evaluations = 4").read_text()
    text = re.sub(r'system = ".*"', 'system = "bahk2013-1"', text)
    text = text.replace("300 N*m", "800 N*m").replace("700 N*m", "1400 N*m")
    text = text.replace(STARTS, 'starts = { start = "28 deg", stop = "34 deg", num = 13 }')
    spec.write_text(text + "[parameters]\n")
    result = design(spec, out=tmp_path / "out", scheduler="synchronous")
    worst = result.check["timedomain_worst"]
    assert "perturbation optimum" in worst.case.values
    assert float(worst.sel(case="recommended")) <= float(worst.min())
    stored = xr.open_zarr(tmp_path / "out" / "design.zarr", group="refine")
    assert 2 <= stored.sizes["evaluation"] <= 4 and float(stored.scale[0]) == 1.0
    assert float(worst.sel(case="recommended")) <= float(stored.timedomain_worst.min())
    a = xr.open_zarr(tmp_path / "out" / "design.zarr").attrs
    assert a["recommended_sun_tpm_amount"] == result.recommended["sun_tpm_amount"]
    assert a["optimum_sun_tpm_amount"] == result.robust.amount["sun"]


@pytest.mark.slow  # about 20 time-domain evaluations of a small case: a minute or two
def test_refinement_against_a_brute_force_time_domain_grid(tmp_path):
    """System 1, mode 1, a small check: the time-domain worst case on a grid of 11
    amounts (0.5-1.5 x the perturbation optimum, the starts kept), each an evaluation
    like the refinement's. The refined amount lies within one grid step of the grid's
    best and its worst case is no larger than the grid's best neighbours'."""
    spec = tmp_path / "s1.toml"
    text = _spec(tmp_path, keys="modes = [1]", extra=SMALL).read_text()
    text = re.sub(r'system = ".*"', 'system = "bahk2013-1"', text)
    text = text.replace("300 N*m", "800 N*m").replace("700 N*m", "1400 N*m")
    text = text.replace(STARTS, 'starts = { start = "28 deg", stop = "34 deg", num = 13 }')
    spec.write_text(text)
    result = design(spec, out=tmp_path / "out", scheduler="synchronous")
    refined = result.recommended["sun_tpm_amount"]
    optimum = relief_fields(result.robust)
    problem = result.problem
    scales = np.linspace(0.5, 1.5, 11)
    grid_store = tmp_path / "grid.zarr"
    zarr.open_group(grid_store, mode="w")
    with check_executor({}, "synchronous") as executor:
        evaluator = Evaluator(problem, grid_store, executor, "synchronous")
        worst = np.array([evaluator.evaluate(scaled(problem, optimum, s)).worst for s in scales])
    i = int(np.argmin(worst))
    step = (scales[1] - scales[0]) * optimum["sun_tpm_amount"]
    assert abs(refined - scales[i] * optimum["sun_tpm_amount"]) <= step * (1 + 1e-9)
    neighbours = worst[max(i - 1, 0) : i + 2]
    assert float(result.check["timedomain_worst"].sel(case="recommended")) <= max(neighbours)


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_the_check_sweeps_each_mode_at_its_order(tmp_path):
    """Gear A, mode 1 at order 4: the check sweeps down through f_1 / 4 (not f_1) and
    reads the sun rotation at mesh order 4 of the time-domain store. The nonlinear
    model confirms the phasing rule on its own: the sun does not rotate at the other
    orders (the symmetric model cancels them exactly; what is left, about 1e-12 m, is
    the round-off of the integration, so 1e-5 of order 4 is a bound with margin)."""
    extra = "[design.check]\npoints = 7\ncycles = 20\nrecord_cycles = 6\nrefine = false\n"
    result = design(_spec(tmp_path, keys="modes = [1]", extra=extra), out=tmp_path / "out",
                    scheduler="synchronous")  # fmt: skip
    (natural,) = result.problem.natural_frequencies
    c = result.check
    assert list(c.mesh_order.values) == [4]
    sweep = c["mesh_frequency"].sel(mode=1, mesh_order=4).values
    np.testing.assert_allclose(sweep[[0, -1]], [natural / 4 * 1.15, natural / 4 * 0.85])
    store = tmp_path / "out" / "design.zarr" / "evaluation" / "0" / "mode1_order4"
    with xr.open_zarr(store) as ds:
        np.testing.assert_array_equal(
            ds["sun_rotation_orders"].sel(mesh_order=4).values,
            c["sun_rotation_order_amplitude"].sel(case="recommended", mode=1, mesh_order=4),
        )
        largest = ds["sun_rotation_orders"].max(["system", "mesh_frequency"]).values
        assert largest[3] > 0
        assert max(largest[[0, 1, 2, 4]]) < 1e-5 * largest[3]
