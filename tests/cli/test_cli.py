"""The command line's own rules (survey/cli.py), with nothing run: one table of
subcommands, the options where surveys run shared by exactly the commands that run
them and passed on unchanged, and bad arguments refused with exit 2 and a short
message, never a traceback, before anything is written."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from survey import cli
from survey.cli import main

COMMANDS = [command[0] for command in cli._COMMANDS]
RUNNING = {"run", "design"}  # the commands that run surveys (docs/cli.md)
SHARED = ["--scheduler", "--workers", "--overwrite", "--no-progress"]


def exit_code(argv) -> int:
    """The exit code of `survey ARGV`, whether main returns it or argparse exits."""
    try:
        return main(argv)
    except SystemExit as done:
        return done.code


def test_every_command_of_the_table_is_offered(capsys):
    assert exit_code(["--help"]) == 0
    listing = capsys.readouterr().out
    assert set(COMMANDS) == {"run", "status", "verify", "plot", "compare", "parameters",
                             "design", "report"}  # fmt: skip
    assert all(name in listing for name in COMMANDS)


@pytest.mark.parametrize("name", COMMANDS)
def test_each_command_has_help_and_the_shared_options_only_if_it_runs_surveys(name, capsys):
    assert exit_code([name, "--help"]) == 0
    text = capsys.readouterr().out
    assert all((flag in text) == (name in RUNNING) for flag in SHARED), text


@pytest.mark.parametrize("name", sorted(set(COMMANDS) - RUNNING - {"parameters", "compare"}))
def test_a_shared_option_on_a_command_that_runs_nothing_exits_2(name, tmp_path, capsys):
    variable = ["sun_rotation_peak"] if name == "plot" else []
    assert exit_code([name, str(tmp_path / "x.zarr"), *variable, "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert "survey: error: unrecognized arguments: --overwrite" in err
    assert "Traceback" not in err and not (tmp_path / "x.zarr").exists()


def test_the_shared_options_reach_the_engine_as_given(tmp_path, monkeypatch):
    seen = {}

    def run_survey(spec, **options):
        seen.update(options, spec=spec)
        return SimpleNamespace(ok=True, messages=[])

    monkeypatch.setattr(cli, "run_survey", run_survey)
    monkeypatch.setattr("survey.engine.store_summary.run_lines", lambda *a: [])
    monkeypatch.setattr("survey.workflows.suite.run_suite", lambda *a: None)
    argv = ["run", "s.toml", "--store", "s.zarr", "--scheduler", "threads", "--workers", "3"]
    assert main([*argv, "--overwrite", "--no-progress"]) == 0
    assert (seen["spec"], seen["store"], seen["scheduler"]) == ("s.toml", "s.zarr", "threads")
    assert (seen["workers"], seen["overwrite"], seen["progress"]) == (3, True, False)
    assert main(argv[:4]) == 0  # the defaults where nothing is said
    assert (seen["scheduler"], seen["workers"], seen["overwrite"]) == ("auto", None, False)
    assert seen["progress"] is True


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        ([], "the following arguments are required: command"),
        (["survey"], "invalid choice: 'survey'"),
        (["run"], "the following arguments are required: spec"),
        (["run", "s.toml", "--workers", "two"], "argument --workers: invalid int value: 'two'"),
        (["plot", "s.zarr"], "the following arguments are required: variable"),
    ],
)
def test_bad_arguments_exit_2_with_a_short_message(argv, needle, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert exit_code(argv) == 2
    err = capsys.readouterr().err
    assert "survey: error: " in err and needle in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_max_points_below_one_exits_2_naming_the_option(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "s.toml", "--max-points", "0"]) == 2
    err = capsys.readouterr().err
    assert err == "survey: error: --max-points 0 is invalid: expected an integer >= 1\n"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv",
    [
        ["status", "{missing}"],
        ["verify", "{missing}"],
        ["report", "{missing}"],
        ["plot", "{missing}", "sun_rotation_peak"],
        ["compare", "{missing}", "{missing}"],
    ],
    ids=lambda argv: argv[0],
)
def test_every_command_that_reads_stores_names_a_missing_one(argv, tmp_path, capsys):
    missing = str(tmp_path / "none.zarr")
    assert main([a.format(missing=missing) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err == (
        f"survey: error: STORE {missing!r} does not exist: expected a store written by "
        "`survey run`\n"
    )
    assert list(tmp_path.iterdir()) == []
