"""`survey design`: the recommended relief's worst case and the equivalent grid's best,
rebuilt by brute force from the perturbation peaks; its folder and store; bad input
exits 2 with nothing written; a design store of another spec refused; and the
time-domain check (nonlinear model, engine surveys in the design store) against the
perturbation prediction for system 1, modes 1 and 2, resumed after a kill and run on
the local Dask cluster with the same result."""

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import zarr

from survey.cli import main
from survey.gears import PerturbationSolution, preset
from survey.workflows.design import check_cases, design
from tests.engine_helpers import assert_same_store, cli, kill_after_blocks

UM = 1e-6
SPEC = """
name = "{name}"
method = "perturbation"
system = "bahk2013-1"
[parameters]
damping_ratio = 0.05
[design]
modes = {modes}
torque_range = ["800 N*m", "1400 N*m"]
tolerance = {{ amount = "2 um", start = "0.2 deg" }}
starts = {{ start = "28 deg", stop = "34 deg", num = 25 }}
grid_step = "1 um"
{extra}
"""


def _spec(tmp_path, name="d", modes="[1, 2]", extra="check = false"):
    path = tmp_path / f"{name}.toml"
    path.write_text(SPEC.format(name=name, modes=modes, extra=extra))
    return path


def _brute_worst(amount, start, modes=(1, 2)):
    """Worst sun rotation peak [m] over modes, torque ends, amount and start tolerance
    ends and centre, each point a fresh perturbation solution's peak."""
    system = preset("bahk2013-1").replace(damping_ratio=0.05)
    worst = 0.0
    for mode in modes:
        for torque in (800.0, 1400.0):
            solution = PerturbationSolution(system.replace(torque=torque), "system", mode)
            for da in (-2 * UM, 2 * UM):
                for ds in np.radians([-0.2, 0.0, 0.2]):
                    peak = solution.peaks(sun_tpm_amount=amount + da, sun_tpm_start=start + ds)
                    worst = max(worst, float(peak["sun_rotation_peak"]))
    return worst


def test_design_folder_and_its_numbers_rebuilt_by_brute_force(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["design", str(_spec(tmp_path)), "--out", str(out)]) == 0
    table = capsys.readouterr().out
    assert "recommended" in table and "equivalent grid" in table and "unmodified" in table
    assert {"design.md", "design.zarr", "design_worst_by_start.png"} <= {
        p.name for p in out.iterdir()
    }
    ds = xr.open_zarr(out / "design.zarr", consolidated=False)
    for name in [*ds.data_vars, *ds.coords]:
        assert ds[name].attrs["units"], name
    a = ds.attrs
    worst = _brute_worst(a["recommended_sun_tpm_amount"], a["recommended_sun_tpm_start"])
    assert a["worst"] == pytest.approx(worst, rel=1e-9)
    grid = _brute_worst(a["grid_sun_tpm_amount"], a["grid_sun_tpm_start"])
    assert a["grid_worst"] == pytest.approx(grid, rel=1e-9)
    assert a["worst"] <= a["grid_worst"] * (1 + 1e-12)  # exact in the amount: never worse
    # the grid's best is the best of the grid, judged by brute force at its neighbours
    for step in (-1 * UM, 1 * UM):
        assert grid <= _brute_worst(a["grid_sun_tpm_amount"] + step, a["grid_sun_tpm_start"])
    unmodified = max(
        float(
            PerturbationSolution(
                preset("bahk2013-1").replace(damping_ratio=0.05, torque=t), "system", m
            ).peaks(sun_tpm_amount=0.0)["sun_rotation_peak"]
        )
        for m in (1, 2)
        for t in (800.0, 1400.0)
    )
    assert a["unmodified_worst"] == pytest.approx(unmodified, rel=1e-12)
    lo, hi = a["amount_band"]
    assert lo <= a["recommended_sun_tpm_amount"] <= hi
    # every sampled amount inside the band is within 5 % of the best, by brute force
    for amount in (lo, hi):
        assert _brute_worst(amount, a["recommended_sun_tpm_start"]) <= a["worst"] * 1.05 * (
            1 + 1e-6
        )


def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys):
    plain = tmp_path / "plain.toml"
    plain.write_text('name = "p"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n')
    out = tmp_path / "out"
    assert main(["design", str(plain), "--out", str(out)]) == 2
    assert "no [design] table" in capsys.readouterr().err
    bad = _spec(tmp_path, name="b", extra="band = -1")
    assert main(["design", str(bad), "--out", str(out)]) == 2
    assert "band = -1" in capsys.readouterr().err
    assert not out.exists()
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main(["design", str(_spec(tmp_path)), "--out", str(other)]) == 2
    assert "not a design folder" in capsys.readouterr().err
    assert sorted(p.name for p in other.iterdir()) == ["notes.txt"]


CHECK = (
    "[design.check]\npoints = 25\ncycles = 50\nrecord_cycles = 15\nsegment_points = 13\n"
    "refine = false"
)


@pytest.mark.parametrize(
    "mode",
    # nightly: the default run checks designs in the time domain through the refinement
    [
        pytest.param(1, marks=pytest.mark.slow),
        pytest.param(
            2,
            marks=[
                pytest.mark.slow,
                pytest.mark.xfail(
                    strict=True,
                    reason="mode 2, worst case over torque and amount tolerance ends: the "
                    "time-domain model lowers the peak by 1.59 um where the perturbation "
                    "solution predicts 3.53 um (0.45 of it, against at least 0.5); the "
                    "same 0.45 with a finer check (41 points, 60 cycles), so not the "
                    "sweep's resolution (README, where the model departs from the paper)",
                ),
            ],
        ),
    ],
)
def test_time_domain_check_confirms_the_predicted_reduction(tmp_path, mode):
    """Must show: the recommended design's time-domain peak is lower than the
    unmodified gear's by at least half the reduction the perturbation predicts, on the
    design's worst case (both torque ends, both amount tolerance ends); the neighbours
    (+/- 20 % amount) are swept and reported beside it. The sweeps are engine surveys
    in the design store, one per evaluated design, chained in segments of 13 points."""
    spec = _spec(tmp_path, name=f"m{mode}", modes=f"[{mode}]", extra=CHECK)
    result = design(spec, out=tmp_path / "out", scheduler="synchronous")
    c = result.check.sel(mode=mode)
    td, pert = c["timedomain_peak"], c["perturbation_peak"]
    predicted = float(pert.sel(case="unmodified") - pert.sel(case="recommended"))
    measured = float(td.sel(case="unmodified") - td.sel(case="recommended"))
    assert predicted > 0  # the design does reduce its mode, so the check can fail
    assert measured >= 0.5 * predicted
    assert np.all(np.isfinite(td.values)) and td.sizes["case"] == 4
    # every variant of the worst case: 800 and 1400 N m x -/+ 2 um
    assert list(c.variant.values) == [
        "800 N m, sun -2 um", "800 N m, sun +2 um", "1400 N m, sun -2 um", "1400 N m, sun +2 um"
    ]  # fmt: skip
    np.testing.assert_allclose(
        td.values, c["timedomain_order_peak"].max(["variant", "mesh_order"]).values
    )
    text = (tmp_path / "out" / "design.md").read_text()
    assert "amount -20 %" in text and "amount +20 %" in text and "agreement" in text
    # the sweep went through the resonance: its peak is inside, not at an end
    curve = c["sun_rotation_order_amplitude"].sel(case="unmodified", mesh_order=1)
    for variant in curve.variant.values:
        assert 0 < int(np.nanargmax(curve.sel(variant=variant).values)) < curve.sizes["point"] - 1
    # the recommended design's evaluation is an engine store: 4 variants x 2 chained
    # segments, all done
    group = tmp_path / "out" / "design.zarr" / "evaluation" / "0" / f"mode{mode}_order1"
    with xr.open_zarr(group) as sweeps:
        assert sweeps.sizes["block"] == 8 and bool((sweeps.block_status == 1).all())
        assert list(sweeps.system.values) == list(c.variant.values)
        first = sweeps.sun_rotation_orders.sel(mesh_order=1).values
        np.testing.assert_array_equal(
            first, c["sun_rotation_order_amplitude"].sel(case="recommended", mesh_order=1)
        )
        np.testing.assert_array_equal(sweeps.torque.values, [800.0, 800.0, 1400.0, 1400.0])
    # the design store's check group holds the same table (read back, not recomputed)
    with xr.open_zarr(tmp_path / "out" / "design.zarr", group="check") as stored:
        np.testing.assert_array_equal(stored.timedomain_peak.values, td.values[:, None])


KILL = (
    "[design.check]\npoints = 17\ncycles = 40\nrecord_cycles = 10\nsegment_points = 6\n"
    "refine = false"
)


def _design_args(spec, out, scheduler="synchronous"):
    return ["design", spec, "--out", out, "--scheduler", scheduler, "--no-progress"]


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_killed_design_resumes_only_the_unfinished_check_segments(tmp_path):
    """A kill during the check, then the same command: the design store is kept, only
    the check's unfinished segments run, and the check store equals an uninterrupted
    run's bit for bit."""
    spec = _spec(tmp_path, name="k", modes="[1]", extra=KILL)
    out = tmp_path / "killed"
    group = out / "design.zarr" / "evaluation" / "0" / "mode1_order1"
    run = subprocess.Popen(
        [sys.executable, "-m", "survey.cli", *map(str, _design_args(spec, out))],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    kill_after_blocks(run, group)
    status = zarr.open_group(group, mode="r")["block_status"][:]
    finished = int((status == 1).sum())
    assert status.size == 12 and 3 <= finished < status.size, "the kill must land in the check"
    root = (out / "design.zarr" / "worst_case" / "zarr.json").stat().st_mtime_ns
    again = cli(_design_args(spec, out), tmp_path, timeout=300)
    assert again.returncode == 0, again.stderr
    assert "holds this spec's design: kept" in again.stderr
    assert (
        f"check evaluation 0 mode 1 order 1: {status.size - finished} blocks computed, "
        f"{finished} resumed" in again.stderr
    )
    assert (out / "design.zarr" / "worst_case" / "zarr.json").stat().st_mtime_ns == root
    whole = tmp_path / "whole"
    assert main([str(a) for a in _design_args(spec, whole)]) == 0
    for k in range(4):  # the perturbation optimum, the unmodified gear, the neighbours
        part = Path("design.zarr") / "evaluation" / str(k) / "mode1_order1"
        assert_same_store(out / part, whole / part)
    with (
        xr.open_zarr(out / "design.zarr", group="check") as a,
        xr.open_zarr(whole / "design.zarr", group="check") as b,
    ):
        xr.testing.assert_identical(a.load(), b.load())


def test_a_design_store_of_another_spec_is_refused_unless_overwrite(tmp_path, capsys):
    spec = _spec(tmp_path)
    out = tmp_path / "out"
    assert main(["design", str(spec), "--out", str(out)]) == 0
    before = xr.open_zarr(out / "design.zarr", consolidated=False).attrs["spec_hash"]
    spec.write_text(spec.read_text().replace("[design]", "[design]\nband = 10"))
    capsys.readouterr()
    assert main(["design", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "another spec" in err and "--overwrite" in err and "Traceback" not in err
    assert xr.open_zarr(out / "design.zarr", consolidated=False).attrs["spec_hash"] == before
    assert main(["design", str(spec), "--out", str(out), "--overwrite"]) == 0
    after = xr.open_zarr(out / "design.zarr", consolidated=False).attrs
    assert after["spec_hash"] != before and "band = 10" in after["spec_text"]


LOCAL = (
    "[design.check]\npoints = 13\ncycles = 30\nrecord_cycles = 10\nsegment_points = 8\n"
    "refine_evaluations = 4"
)


@pytest.mark.slow  # about 50 s on 2 loaded cores: a cluster start and two runs
def test_the_check_on_the_local_dask_cluster_equals_the_one_in_process(tmp_path):
    """--scheduler local --workers 2: the chained segments of every case and mode run on
    two worker processes, and each check store equals the in-process one bit for bit."""
    spec = _spec(tmp_path, name="local", modes="[1, 2]", extra=LOCAL)
    outs = {s: tmp_path / s for s in ("local", "synchronous")}
    for scheduler, out in outs.items():
        result = cli([*_design_args(spec, out, scheduler), "--workers", "2"], tmp_path, 300)
        assert result.returncode == 0, result.stderr
        if scheduler == "local":
            assert "local Dask cluster, 2 single-threaded worker processes" in result.stderr
    groups = sorted(p.relative_to(outs["local"]) for p in
                    outs["local"].glob("design.zarr/evaluation/*/mode*_order*"))  # fmt: skip
    assert len(groups) >= 2 * 7  # 4 refinement evaluations and 3 checked cases, 2 modes
    for group in groups:
        assert_same_store(outs["local"] / group, outs["synchronous"] / group)


JOINT = """
name = "{name}"
method = "perturbation"
system = "bahk2013-1"
[parameters]
damping_ratio = 0.05
[design]
relief = "{relief}"
modes = [1, 2]
torque_range = ["800 N*m", "1400 N*m"]
tolerance = {{ amount = "2 um", start = "0.2 deg" }}
starts = {{ start = "28 deg", stop = "34 deg", num = 5 }}
ring_starts = {{ start = "24.9 deg", stop = "26.9 deg", num = 5 }}
{extra}
"""


def _joint(tmp_path, relief="both", extra="", name="j"):
    path = tmp_path / f"{name}.toml"
    text = JOINT.format(name=name, relief=relief, extra=extra)
    if relief == "ring":
        text = text.replace('starts = { start = "28 deg", stop = "34 deg", num = 5 }\n', "")
    path.write_text(text)
    return path


def _brute_joint(relief):
    """Worst sun rotation peak [m] of a design {field: value}, by brute force over
    modes, torque ends, amount tolerance ends and start tolerance ends and centre of
    each relieved gear (fresh perturbation solutions)."""
    system = preset("bahk2013-1").replace(damping_ratio=0.05)
    gears = [m for m in ("sun", "ring") if f"{m}_tpm_amount" in relief]
    worst = 0.0
    for mode in (1, 2):
        for torque in (800.0, 1400.0):
            solution = PerturbationSolution(system.replace(torque=torque), "system", mode)
            for da in (
                np.array(np.meshgrid(*[[-2 * UM, 2 * UM]] * len(gears))).reshape(len(gears), -1).T
            ):
                for ds in np.array(np.meshgrid(*[np.radians([-0.2, 0, 0.2])] * len(gears))
                                   ).reshape(len(gears), -1).T:  # fmt: skip
                    given = {}
                    for i, m in enumerate(gears):
                        given[f"{m}_tpm_amount"] = relief[f"{m}_tpm_amount"] + da[i]
                        given[f"{m}_tpm_start"] = relief[f"{m}_tpm_start"] + ds[i]
                    worst = max(worst, float(solution.peaks(**given)["sun_rotation_peak"]))
    return worst


@pytest.mark.parametrize("relief", ["ring", "both"])
def test_ring_and_joint_design_folders_rebuilt_by_brute_force(tmp_path, capsys, relief):
    """The report names each relieved gear's amount, start and length, with its band,
    the equivalent grid and the unmodified gear; the store's recommended design and
    grid best have the worst cases a brute-force evaluation gives."""
    out = tmp_path / "out"
    assert main(["design", str(_joint(tmp_path, relief)), "--out", str(out), "--no-check"]) == 0
    table = capsys.readouterr().out
    gears = ("ring",) if relief == "ring" else ("sun", "ring")
    for m in gears:
        assert f"{m} relief amount [um]" in table and f"{m} start roll angle [deg]" in table
    assert "equivalent grid" in table and "unmodified" in table
    if relief == "ring":
        assert "sun relief amount" not in table
    ds = xr.open_zarr(out / "design.zarr", consolidated=False)
    for name in [*ds.data_vars, *ds.coords]:
        assert ds[name].attrs["units"], name
    a = ds.attrs
    assert a["relief"] == relief
    assert ds["worst_case"].dims == tuple(f"{m}_tpm_start" for m in gears)
    own = {
        f"{m}_tpm_{k}": a[f"recommended_{m}_tpm_{k}"] for m in gears for k in ("amount", "start")
    }
    grid = {f"{m}_tpm_{k}": a[f"grid_{m}_tpm_{k}"] for m in gears for k in ("amount", "start")}
    assert a["worst"] == pytest.approx(_brute_joint(own), rel=1e-9)
    assert a["grid_worst"] == pytest.approx(_brute_joint(grid), rel=1e-9)
    assert a["worst"] <= a["grid_worst"] * (1 + 1e-12)
    assert a["worst"] < a["unmodified_worst"]


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_the_check_sweeps_the_joint_design(tmp_path, capsys):
    """The check of a sun-and-ring design runs each case with both reliefs: the check
    store's systems carry the cases' amounts and starts, and the table shows both."""
    check = "[design.check]\npoints = 7\ncycles = 20\nrecord_cycles = 5\nrefine = false"
    spec = _joint(tmp_path, "both", extra=check)
    out = tmp_path / "out"
    assert main(["design", str(spec), "--out", str(out), "--scheduler", "synchronous"]) == 0
    assert "| ring relief amount [um] |" in capsys.readouterr().out
    design_attrs = zarr.open_group(out / "design.zarr", mode="r").attrs
    recommended = {
        f"{m}_tpm_{k}": design_attrs[f"recommended_{m}_tpm_{k}"]
        for m in ("sun", "ring")
        for k in ("amount", "start")
    }
    # evaluations 0-3: the recommended design, the unmodified gear, the neighbours; each
    # at both torque ends and the four corners of the amount tolerance (none unmodified)
    corners = [(a, b) for a in (-2 * UM, 2 * UM) for b in (-2 * UM, 2 * UM)]
    for k, scale in ((0, 1.0), (1, 0.0), (2, 0.8), (3, 1.2)):
        with xr.open_zarr(out / "design.zarr" / "evaluation" / str(k) / "mode1_order1") as ds:
            errors = corners if scale else [(0.0, 0.0)]
            assert ds.sizes["system"] == 2 * len(errors)
            for i, (da, db) in enumerate(errors * 2):
                for field, value in recommended.items():
                    if field.endswith("amount"):
                        expected = value * scale + (da if field.startswith("sun") else db)
                    else:
                        expected = value
                    if scale:
                        got = float(ds[field].isel(system=i))
                        assert got == pytest.approx(expected, rel=1e-12, abs=1e-18), (k, field)
            if not scale:
                assert (ds["sun_tpm_amount"] == 0).all() and (ds["ring_tpm_amount"] == 0).all()


def test_check_cases_for_each_relief(tmp_path):
    """The check designs: every designed amount and start at the recommended design,
    all designed amounts 0 for the unmodified gear, and every designed amount scaled
    by -/+ the neighbour percent (start unchanged)."""
    spec = _joint(tmp_path, "both", extra="[design.check]\nneighbour = 10")
    result = design(spec, write=False, check=False)
    r = result.robust
    cases = check_cases(r, result.problem.table)
    assert list(cases) == ["recommended", "unmodified", "amount -10 %", "amount +10 %"]
    for m in ("sun", "ring"):
        assert cases["recommended"][f"{m}_tpm_amount"] == r.amount[m]
        assert cases["recommended"][f"{m}_tpm_start"] == r.start[m]
        assert cases["unmodified"][f"{m}_tpm_amount"] == 0.0
        assert cases["amount -10 %"][f"{m}_tpm_amount"] == pytest.approx(0.9 * r.amount[m])
        assert cases["amount +10 %"][f"{m}_tpm_amount"] == pytest.approx(1.1 * r.amount[m])
        assert cases["amount +10 %"][f"{m}_tpm_start"] == r.start[m]
    sun = design(_spec(tmp_path), write=False, check=False)
    assert set(check_cases(sun.robust, sun.problem.table)["recommended"]) == {
        "sun_tpm_amount",
        "sun_tpm_start",
    }
    # every case is a valid system
    for values in cases.values():
        preset("bahk2013-1").replace(**values)


@pytest.mark.parametrize(
    "relief, extra, match",
    [
        ("both", 'ring_amount_bounds = ["5 um", "1 um"]', "ring_amount_bounds"),
        ("both", 'ring_starts = ["40 deg"]', "ring_starts = '40 deg' is off the profile"),
        ("both", "relief = 3", "relief"),
        ("sun", 'ring_starts = ["25 deg"]', "does not apply to relief = 'sun'"),
    ],
)
def test_bad_joint_keys_exit_2_and_write_nothing(tmp_path, capsys, relief, extra, match):
    out = tmp_path / "out"
    text = JOINT.format(name="b", relief=relief, extra=extra)
    if extra.startswith("relief"):
        text = text.replace(f'relief = "{relief}"\n', "")
    if "ring_starts" in extra:  # in place of the template's
        text = text.replace(
            'ring_starts = { start = "24.9 deg", stop = "26.9 deg", num = 5 }\n', ""
        )
    path = tmp_path / "b.toml"
    path.write_text(text)
    assert main(["design", str(path), "--out", str(out)]) == 2
    assert re.search(match, capsys.readouterr().err)
    assert not out.exists()


@pytest.mark.slow  # nightly: the default run stays under 10 min on 2 cores
def test_failed_check_points_are_nan_with_their_status_and_exit_1(tmp_path, capsys, monkeypatch):
    """A sweep that raises inside the check (here: the unmodified gear's) becomes NaN
    with point status failed; the other designs are checked, the report is written and
    `survey design` exits 1, as `survey run` does for failed points."""
    from survey.gears.timedomain import TimeDomainModel

    sweep = TimeDomainModel.sweep

    def failing(self, *args, **kwargs):
        if self.system.sun_tpm_amount == 0.0:
            raise FloatingPointError("integration diverged (injected)")
        return sweep(self, *args, **kwargs)

    monkeypatch.setattr(TimeDomainModel, "sweep", failing)
    check = "[design.check]\npoints = 5\ncycles = 10\nrecord_cycles = 3\nrefine = false"
    out = tmp_path / "out"
    args = ["design", str(_spec(tmp_path, modes="[1]", extra=check)), "--out", str(out)]
    assert main([*args, "--scheduler", "synchronous", "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "FloatingPointError: integration diverged (injected)" in err
    assert (out / "design.md").is_file()
    with xr.open_zarr(out / "design.zarr" / "evaluation" / "1" / "mode1_order1") as sweeps:
        assert (sweeps.point_status == 2).all()  # the unmodified gear's evaluation
        assert np.isnan(sweeps.sun_rotation_orders).all()
    with xr.open_zarr(out / "design.zarr" / "evaluation" / "0" / "mode1_order1") as sweeps:
        assert (sweeps.point_status == 1).all()
    with xr.open_zarr(out / "design.zarr", group="check") as c:
        assert np.isnan(float(c.timedomain_peak.sel(case="unmodified", mode=1)))
        assert np.isfinite(float(c.timedomain_peak.sel(case="recommended", mode=1)))
