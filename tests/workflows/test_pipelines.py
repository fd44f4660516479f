"""Every ready pipeline parses and runs end to end at a reduced size, and its report
and figures are written; the paper suite names every study."""

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from survey.cli import main
from survey.spec.model import load_spec, load_suite
from survey.workflows.design import design
from tests.store_references import EXTRA, differences, reference, run_extra

PIPELINES = Path(__file__).parents[2] / "pipelines"
SPECS = sorted(
    p for p in PIPELINES.glob("*.toml") if load_suite(p) is None and load_spec(p).design is None
)
DESIGNS = sorted(p for p in PIPELINES.glob("*.toml") if p not in SPECS and load_suite(p) is None)


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items()) + " }"
    return repr(value)


def _reduced(path: Path) -> str:
    """The spec with every axis cut to at most 3 values, short time-domain runs and a
    small sampled design."""
    raw = tomllib.loads(path.read_text())
    # system files are relative to the pipeline; the reduced copy lives elsewhere
    systems = raw.get("grid", {}).get("system", [])
    raw.get("grid", {}).update(
        {"system": [str(path.parent / s) if s.endswith(".toml") else s for s in systems]}
        if systems
        else {}
    )
    for name, axis in raw.get("grid", {}).items():
        if isinstance(axis, dict):
            axis["num"] = min(axis["num"], 3)
        elif len(axis) > 3:
            raw["grid"][name] = [axis[0], axis[len(axis) // 2], axis[-1]]
    parameters = raw.setdefault("parameters", {})
    if raw["method"] == "timedomain":
        parameters.update(cycles=20, record_cycles=5)
    if "sample" in raw:
        raw["sample"]["n"] = 4
    lines = [f"{k} = {_toml(v)}" for k, v in raw.items() if not isinstance(v, dict)]
    for table in ("parameters", "grid", "sample"):
        if table not in raw:
            continue
        lines.append(f"[{table}]")
        lines += [
            f"{k} = {_toml(v)}"
            for k, v in raw[table].items()
            if not isinstance(v, dict) or table != "sample"
        ]
        if table == "sample":
            lines.append("[sample.bounds]")
            lines += [f"{k} = {_toml(v)}" for k, v in raw["sample"]["bounds"].items()]
    return "\n".join(lines) + "\n"


def test_paper_suite_runs_every_study():
    suite = {p.name for p in load_suite(PIPELINES / "paper.toml")}
    others = {"quickstart.toml", "compare_systems.toml", "design_system1.toml"}
    others |= {p.name for p in SPECS if p.name.startswith("harris_")}  # not in the paper
    studies = {p.name for p in SPECS if p.name not in others}
    assert suite == studies


# Reduced pipelines of 7-20 s each run nightly (-m slow); fig04 keeps the time-domain
# pipelines, the others the perturbation and static ones in the default run.
HEAVY = {
    "harris_timedomain", "fig04_tpm_models", "fig11_timedomain", "harris_static", "fig21",
    "fig14_static", "fig19",
}  # fmt: skip


@pytest.mark.parametrize(
    "path",
    [pytest.param(p, marks=pytest.mark.slow) if p.stem in HEAVY else p for p in SPECS],
    ids=[p.stem for p in SPECS],
)
def test_pipeline_runs_reduced_and_reports(path, tmp_path, monkeypatch):
    full = load_spec(path)
    assert full.size >= 50, "a pipeline should be a real study"
    spec = tmp_path / path.name
    spec.write_text(_reduced(path))
    monkeypatch.chdir(tmp_path)
    store = tmp_path / f"{path.stem}.zarr"
    code = main(
        ["run", str(spec), "--store", str(store), "--scheduler", "synchronous", "--no-progress"]
    )
    assert code == 0
    ds = xr.open_zarr(store)
    assert int(ds.point_status.min()) == 1  # every point computed
    outputs = [
        v
        for v in ds.data_vars
        if v.endswith(("_peak", "_rms")) and not v.startswith("perturbation_")
    ]
    assert outputs and all(np.isfinite(ds[v].values).all() for v in outputs)
    # bit for bit the store the code wrote before its redesign (tests/store_references.py)
    assert differences(f"reduced/{path.stem}", store) == []
    assert main(["report", str(store)]) == 0
    out = Path(str(store) + ".report")
    assert (out / "summary.md").read_text().startswith(f"# {full.name}")
    if "sample" not in ds.dims:
        assert list(out.glob("*.png"))


def test_plot_and_compare_commands(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    stores = {}
    for name in ("fig14_static", "fig14_dynamic"):
        spec = tmp_path / f"{name}.toml"
        spec.write_text(_reduced(PIPELINES / f"{name}.toml").replace("num = 3", "num = 5"))
        stores[name] = tmp_path / f"{name}.zarr"
        assert (
            main(
                [
                    "run",
                    str(spec),
                    "--store",
                    str(stores[name]),
                    "--scheduler",
                    "synchronous",
                    "--no-progress",
                ]
            )
            == 0
        )
    png = tmp_path / "peak.png"
    assert (
        main(["plot", str(stores["fig14_dynamic"]), "sun_rotation_peak", "--out", str(png)]) == 0
    )
    assert png.stat().st_size > 1000
    assert main(["compare", str(stores["fig14_static"]), str(stores["fig14_dynamic"])]) == 0
    assert Path(str(stores["fig14_dynamic"]) + ".ste_vs_dynamic.png").exists()
    assert main(["plot", str(stores["fig14_dynamic"]), "no_such_variable"]) == 2
    assert (
        main(
            [
                "plot",
                str(stores["fig14_dynamic"]),
                "sun_rotation_peak",
                "--sel",
                "sun_tpm_amount=abc",
            ]
        )
        == 2
    )
    assert (
        main(
            [
                "plot",
                str(stores["fig14_dynamic"]),
                "sun_rotation_peak",
                "--sel",
                "sun_tpm_amount=1e-5",
            ]
        )
        == 2
    )  # nothing left to plot against
    assert main(["plot", str(tmp_path / "missing.zarr"), "ste_rms"]) == 2


@pytest.mark.parametrize("path", DESIGNS, ids=[p.stem for p in DESIGNS])
def test_design_pipeline_runs(path, tmp_path):
    """A design pipeline (a [design] table) is run by `survey design`, not `survey run`;
    its time-domain check is covered by tests/workflows/test_design.py."""
    out = tmp_path / "design"
    assert main(["design", str(path), "--out", str(out), "--no-check"]) == 0
    assert (out / "design.md").is_file() and (out / "design.zarr").is_dir()
    assert differences(f"design/{path.stem}", out / "design.zarr") == []


@pytest.mark.parametrize("path", SPECS, ids=[p.stem for p in SPECS])
def test_pipeline_spec_hash_is_unchanged(path):
    """A store written by an earlier version resumes only under the same hash: every
    shipped pipeline keeps the hash recorded in tests/data/store_references.json."""
    assert load_spec(path).hash == reference("spec_hash")[path.stem]


@pytest.mark.slow  # design_system1: some 20 evaluations of 8 sweeps, about 15 core-minutes
@pytest.mark.parametrize("path", DESIGNS, ids=[p.stem for p in DESIGNS])
def test_design_pipeline_with_its_time_domain_judgement(path, tmp_path):
    """The shipped design pipelines at full size, check and refinement as shipped: the
    recommended design's time-domain worst case is no larger than any other checked
    design's (the perturbation optimum among them when refined), and at most
    `refine_evaluations` designs are refined."""
    result = design(path, out=tmp_path / "design", scheduler="local", workers=2)
    if result.check is None:  # the pipeline switches its check off
        assert load_spec(path).design.check == {}
        return
    worst = result.check["timedomain_worst"]
    assert float(worst.sel(case="recommended")) <= float(worst.min())
    if result.problem.table.check["refine"]:
        assert "perturbation optimum" in worst.case.values
        limit = result.problem.table.check["refine_evaluations"]
        assert result.refinement.sizes["evaluation"] <= limit


@pytest.mark.parametrize("name", sorted(EXTRA))
def test_what_no_pipeline_runs_is_bit_for_bit_too(name, tmp_path):
    """The modes method (its mode count with and without a constrained axis): bit for
    bit the store recorded before the redesign."""
    assert differences(f"extra/{name}", run_extra(name, tmp_path)) == []
