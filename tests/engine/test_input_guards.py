"""Input that cannot hurt: --overwrite deletes only what gear-survey wrote, physically
absurd values are refused with the key named, a damaged store or a bad path exits 2
with a message naming the path or key (never a traceback), the size guard counts what
the store really takes on disk, and the Python API raises its documented errors."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import zarr

import survey
from survey.cli import main
from survey.engine import guards
from survey.engine.blocks import plan_blocks
from survey.engine.guards import estimate_bytes
from survey.engine.methods import METHODS
from survey.errors import ParameterError, SpecError, SystemFileError
from survey.gears import preset
from survey.gears.schema import PARAMETERS
from survey.gears.systemfile import load_system
from survey.spec.model import load_spec, parse_spec
from tests.engine_helpers import run_here, write

# 2 points, 1 block, well under a second in one process
TINY = """\
name = "tiny"
method = "perturbation"
system = "bahk2013-1"

[grid]
sun_tpm_amount = [0.0, 20e-6]
mode = [1, 2]
"""
# 3 blocks (sun_planet_stiffness is a per-system axis), about a second in one process
BLOCKS = """\
name = "blocks"
method = "perturbation"
system = "bahk2013-1"

[grid]
sun_planet_stiffness = { start = 4e8, stop = 8e8, num = 340 }
sun_tpm_amount = [0.0, 20e-6, 40e-6]
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """(spec, store) of a finished tiny survey, to copy and damage."""
    folder = tmp_path_factory.mktemp("tiny")
    spec = write(folder / "tiny.toml", TINY)
    store = folder / "tiny.zarr"
    assert run_here(spec, store) == 0
    return spec, store


def tree(root: Path) -> dict:
    """Every file under `root` with its bytes (symlinks not followed)."""
    return {p.relative_to(root): p.read_bytes() for p in root.rglob("*") if p.is_file()}


def refused(capsys, code, *needles) -> str:
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, err
    return err


# -- --overwrite deletes only a store that gear-survey wrote -----------------------------------
def test_overwrite_keeps_a_folder_that_only_looks_like_a_store(tmp_path, tiny, capsys):
    spec, _ = tiny
    folder = tmp_path / "look-alike"
    for name in ("block_status", "point_status"):
        (folder / name).mkdir(parents=True)
    (folder / "notes.txt").write_text("precious")
    before = tree(folder)
    refused(capsys, run_here(spec, folder, "--overwrite"), "not deleted")
    assert tree(folder) == before


def test_overwrite_keeps_a_zarr_group_that_gear_survey_did_not_write(tmp_path, tiny, capsys):
    spec, _ = tiny
    folder = tmp_path / "other.zarr"
    zarr.open_group(folder, mode="w").attrs["spec_hash"] = "from another tool"
    before = tree(folder)
    refused(capsys, run_here(spec, folder, "--overwrite"), "do not say gear-survey wrote it")
    assert tree(folder) == before


def test_overwrite_keeps_a_store_that_holds_other_files(tmp_path, tiny, capsys):
    spec, store = tiny
    copy = tmp_path / "copy.zarr"
    shutil.copytree(store, copy)
    (copy / "thesis.tex").write_text("precious")
    other = write(tmp_path / "other.toml", TINY.replace("20e-6", "30e-6"))
    before = tree(copy)
    refused(capsys, run_here(other, copy, "--overwrite"), "'thesis.tex'")
    assert tree(copy) == before


def test_overwrite_never_follows_a_symlink_to_delete(tmp_path, tiny, capsys):
    spec, store = tiny
    target = tmp_path / "real.zarr"
    shutil.copytree(store, target)
    link = tmp_path / "link.zarr"
    link.symlink_to(target)
    other = write(tmp_path / "other.toml", TINY.replace("20e-6", "30e-6"))
    before = tree(target)
    refused(capsys, run_here(other, link, "--overwrite"), "symbolic link", "link.zarr")
    assert link.is_symlink() and tree(target) == before


# -- physically plausible values ---------------------------------------------------------------
SPEC = 'name = "p"\nmethod = "perturbation"\nsystem = "bahk2013-1"\n[parameters]\n{}\n'


@pytest.mark.parametrize(
    "line, key, hint",
    [
        ("damping_ratio = 5e-324", "damping_ratio", None),
        ("torque = 1e300", "torque", None),
        ("sun_mass = 1e-300", "sun_mass", None),  # was "failed to compute an eigenvalue"
        ("planet_bearing_stiffness = 1e-300", "planet_bearing_stiffness", None),
        ("module = 3", "module", "did you mean '3 mm'?"),  # 3 m: a unit slip
        ('module = "3 m"', "module", "did you mean '3 mm'?"),
        ('face_width = "30 m"', "face_width", "did you mean '30 mm'?"),
        ("sun_planet_stiffness = 700", "sun_planet_stiffness", "did you mean '700 N/um'?"),
    ],
)
def test_implausible_values_are_refused_naming_the_key(line, key, hint):
    with pytest.raises(SpecError) as err:
        parse_spec(SPEC.format(line))
    message = str(err.value)
    assert f"parameter {key!r}" in message and "plausible" in message
    if hint is not None:
        assert hint in message


def test_implausible_values_exit_2_with_nothing_written(tmp_path, capsys):
    spec = write(tmp_path / "spec.toml", SPEC.format("damping_ratio = 5e-324"))
    refused(capsys, main(["run", str(spec), "--no-progress"]), "'damping_ratio'")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["spec.toml"]


def test_a_gear_system_refuses_implausible_values_too():
    with pytest.raises(ParameterError, match="'damping_ratio'"):
        preset("bahk2013-1").replace(damping_ratio=5e-324)


@pytest.mark.parametrize(
    "system", ["bahk2013-1", "bahk2013-2", "pipelines/systems/example-4planet.toml"]
)
def test_every_shipped_system_is_plausible(system):
    # the bounds must not refuse a real gear: the paper's two systems and the example
    from survey.gears.systemfile import system_definition

    root = Path(__file__).parents[2]
    quantities = system_definition(system, root).resolve().quantities
    checked = 0
    for name, p in PARAMETERS.items():
        value = quantities.get(name)
        if p.plausible is None or not isinstance(value, float) or np.isnan(value):
            continue  # no bound, or not known (a rectangular stiffness nobody gave)
        low, high = p.plausible
        assert low <= value <= high, (name, value)
        checked += 1
    assert checked >= 15


# -- a store that breaks while it is read: exit 2 naming the file or key -----------------------
def _truncate_root(store):
    text = (store / "zarr.json").read_text()
    (store / "zarr.json").write_text(text[:100])


def _drop_attrs(store):
    group = zarr.open_group(store, mode="r+", use_consolidated=False)
    for key in list(group.attrs):
        del group.attrs[key]
    zarr.consolidate_metadata(store)


def _truncate_array_metadata(store):
    # without the consolidated copy, the array's own zarr.json is what zarr reads
    group = zarr.open_group(store, mode="r+", use_consolidated=False)
    group.attrs["x"] = 1  # rewrites the root zarr.json without consolidated metadata
    text = (store / "block_status" / "zarr.json").read_text()
    (store / "block_status" / "zarr.json").write_text(text[:30])


def _flip_a_byte(store):
    chunk = next(p for p in (store / "sun_rotation_peak" / "c").rglob("*") if p.is_file())
    data = bytearray(chunk.read_bytes())
    data[len(data) // 2] ^= 0xFF
    chunk.write_bytes(bytes(data))


DAMAGE = {
    "truncated root metadata": (_truncate_root, "zarr.json' does not parse"),
    "root attrs gone": (_drop_attrs, "'spec_name'"),
    "truncated array metadata": (_truncate_array_metadata, "block_status/zarr.json"),
    "a chunk failing its checksum": (_flip_a_byte, "checksum"),
}
COMMANDS = {
    "report": lambda s: ["report", s],
    "plot": lambda s: ["plot", s, "sun_rotation_peak"],
    "compare": lambda s: ["compare", s, s],
    "status": lambda s: ["status", s],
    "verify": lambda s: ["verify", s],
}


@pytest.mark.parametrize("damage", list(DAMAGE))
@pytest.mark.parametrize("command", list(COMMANDS))
def test_a_damaged_store_is_reported_not_raised(tmp_path, tiny, capsys, damage, command):
    _, store = tiny
    copy = tmp_path / "damaged.zarr"
    shutil.copytree(store, copy)
    harm, needle = DAMAGE[damage]
    harm(copy)
    capsys.readouterr()
    code = main(COMMANDS[command](str(copy)))
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    default = (2, "cannot be read" if command == "status" else needle)
    expected_code, text = EXPECTED.get((damage, command), default)
    assert code == expected_code, err
    assert text in (err if code == 2 else out), (out, err)
    if (damage, command) not in EXPECTED:
        assert "damaged.zarr" in err


# Where a command does not exit 2 naming the store and the damage: verify lists the
# damage it finds (exit 1); status reads only block_status and the attrs.
EXPECTED = {
    ("truncated root metadata", "verify"): (1, "damaged metadata: root group"),
    ("root attrs gone", "verify"): (2, "cannot be read"),  # names the attr it needed
    ("truncated array metadata", "verify"): (1, "damaged metadata: block_status"),
    ("a chunk failing its checksum", "verify"): (1, "damaged"),
    ("a chunk failing its checksum", "status"): (0, "complete"),
}


def test_the_python_api_refuses_an_unreadable_store(tmp_path, tiny):
    _, store = tiny
    copy = tmp_path / "damaged.zarr"
    shutil.copytree(store, copy)
    _truncate_root(copy)
    with pytest.raises(survey.UnreadableStore, match="zarr.json"):
        survey.open_store(copy)


def test_plot_refuses_one_axis_named_twice(tiny, capsys):
    _, store = tiny
    argv = ["plot", str(store), "sun_rotation_peak", "--x", "mode", "--hue", "mode"]
    refused(capsys, main(argv), "--x and --hue both name axis 'mode'")


# -- bad paths ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "store, needle",
    [
        ("a" * 250, "expected at most"),  # the lease's files beside it would be too long
        ("", "--store ''"),
        (".", "names the store's folder"),
    ],
    ids=["250-byte name", "empty", "dot"],
)
def test_store_paths_that_cannot_hold_a_store(tmp_path, tiny, capsys, monkeypatch, store, needle):
    spec, _ = tiny
    monkeypatch.chdir(tmp_path)
    refused(capsys, run_here(spec, store), needle)
    assert list(tmp_path.iterdir()) == []


def test_a_lease_path_that_is_a_folder_is_refused(tmp_path, tiny, capsys):
    spec, _ = tiny
    (tmp_path / "s.zarr.lock").mkdir()
    refused(capsys, run_here(spec, tmp_path / "s.zarr"), "s.zarr.lock", "is a folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.zarr.lock"]


def test_a_cycle_of_system_bases_is_refused_naming_the_files(tmp_path):
    write(tmp_path / "self.toml", 'base = "self.toml"\n')
    write(tmp_path / "a.toml", 'base = "b.toml"\n')
    write(tmp_path / "b.toml", 'base = "a.toml"\n')
    for name, named in (("self.toml", "self.toml"), ("a.toml", "b.toml")):
        with pytest.raises(SystemFileError, match="cycle of bases") as err:
            load_system(tmp_path / name)
        assert "'base'" in str(err.value) and named in str(err.value)


def test_a_sampled_stiffness_file_that_is_not_numbers_is_named(tmp_path):
    write(tmp_path / "k.csv", "position,stiffness\n0.0,7e8\n0.1,high\n")
    write(
        tmp_path / "mine.toml",
        'base = "bahk2013-1"\n[sun_mesh_stiffness]\nsource = "sampled"\nfile = "k.csv"\n',
    )
    with pytest.raises(SystemFileError) as err:
        load_system(tmp_path / "mine.toml")
    assert "k.csv" in str(err.value) and "line 3" in str(err.value) and "'high'" in str(err.value)


# -- the size guard counts files, folders and metadata -----------------------------------------
def usage(root: Path) -> int:
    """Bytes the store takes on disk: every file and folder's allocated blocks."""
    return sum(os.lstat(p).st_blocks * 512 for p in [root, *root.rglob("*")])


@pytest.fixture(scope="module")
def blocks_store(tmp_path_factory):
    folder = tmp_path_factory.mktemp("blocks")
    spec = write(folder / "blocks.toml", BLOCKS)
    store = folder / "blocks.zarr"
    assert run_here(spec, store) == 0
    return spec, store


def test_the_size_estimate_covers_what_the_store_takes_on_disk(blocks_store):
    spec_path, store = blocks_store
    spec = load_spec(spec_path)
    method = METHODS[spec.method]
    assert plan_blocks(spec, method).n_blocks >= 3
    taken = usage(store)
    estimate = estimate_bytes(spec, method, block_size=os.statvfs(store).f_frsize)
    # an upper bound, but not a wild one (the guard would refuse surveys that fit)
    assert taken <= estimate <= 2 * taken, (taken, estimate)


def test_a_store_that_would_not_fit_on_the_disk_is_refused(
    tmp_path, blocks_store, capsys, monkeypatch
):
    spec, store = blocks_store
    free = usage(store) // 2  # room for half of what this survey's store takes
    disk = SimpleNamespace(total=10 * free, used=9 * free, free=free)
    monkeypatch.setattr(guards.shutil, "disk_usage", lambda path: disk)
    refused(capsys, run_here(spec, tmp_path / "full.zarr"), "would need about", "--allow-large")
    assert not (tmp_path / "full.zarr").exists()


# -- the Python API raises the documented errors -----------------------------------------------
API_SPEC = {"name": "api", "method": "perturbation", "system": "bahk2013-1", "grid": {"mode": [1]}}


def _deep(levels: int) -> dict:
    inner: dict = {}
    outer = inner
    for _ in range(levels):
        inner["a"] = {}
        inner = inner["a"]
    return outer


@pytest.mark.parametrize(
    "arguments, needle",
    [
        ({"workers": "2"}, "--workers '2'"),
        ({"store": 123}, "--store 123"),
        ({"scheduler": 5}, "--scheduler 5"),
        ({"overwrite": "yes"}, "overwrite = 'yes'"),
        ({"reuse": 7}, "reuse = 7"),
        ({"spec": {**API_SPEC, "parameters": _deep(5000)}}, "nested too deeply"),
    ],
    ids=["workers", "store", "scheduler", "overwrite", "reuse", "deep nesting"],
)
def test_the_api_raises_spec_error_for_wrong_types(tmp_path, monkeypatch, arguments, needle):
    monkeypatch.chdir(tmp_path)
    arguments = {"spec": API_SPEC, "progress": False, **arguments}
    with pytest.raises(survey.SpecError) as err:
        survey.run(**arguments)
    assert needle in str(err.value)
    assert list(tmp_path.iterdir()) == []


def test_a_spec_dict_may_hold_numpy_values_and_any_unicode():
    spec = survey.Spec.from_dict(
        {
            **API_SPEC,
            "description": "planetary gear \U0001f600 \u00e9t\u00e9",
            "parameters": {"damping_ratio": np.float64(0.05)},
            "grid": {"sun_tpm_amount": np.array([0.0, 1e-5]), "mode": [np.int64(1), 2]},
        }
    )
    assert spec.parameters["damping_ratio"] == 0.05
    assert list(spec.grid["sun_tpm_amount"]) == [0.0, 1e-5]
    assert list(spec.grid["mode"]) == [1, 2]
    assert "\U0001f600" in spec.text


DESIGN = """\
name = "d"
method = "perturbation"
system = "bahk2013-1"
[design]
modes = [1]
torque_range = ["800 N*m", "1400 N*m"]
starts = { start = "28 deg", stop = "34 deg", num = 5 }
check = false
"""


@pytest.mark.parametrize("extra", [[], ["--overwrite"]], ids=["plain", "overwrite"])
def test_design_keeps_a_design_zarr_that_gear_survey_did_not_write(tmp_path, capsys, extra):
    spec = write(tmp_path / "d.toml", DESIGN)
    out = tmp_path / "out"
    zarr.open_group(out / "design.zarr", mode="w").attrs["note"] = "another tool's"
    before = tree(out)
    code = main(["design", str(spec), "--out", str(out), "--no-progress", *extra])
    refused(capsys, code, "not a design gear-survey wrote")
    assert tree(out) == before
