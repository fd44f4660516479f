"""The package's exceptions (survey/errors.py): one base, each class of the kind its
name says, one place to import them from, and errors that travel up as themselves."""

from __future__ import annotations

import pytest

import survey
from survey import errors
from survey.engine.lock import LeaseLost, StoreLock
from survey.errors import (
    DamagedStore,
    InputError,
    LockError,
    ParameterError,
    PartialStore,
    ReportError,
    SpecError,
    StoreBusy,
    StoreError,
    StoreMismatch,
    SurveyError,
    SystemFileError,
    ToothGeometryError,
    UnreadableStore,
)
from survey.gears import load_system
from survey.spec.model import parse_spec

# Each user-facing class and the kind it is (the exit-code class of the CLI).
KINDS = {
    SpecError: InputError,
    ParameterError: InputError,
    SystemFileError: InputError,
    ToothGeometryError: InputError,
    StoreMismatch: StoreError,
    UnreadableStore: StoreError,
    DamagedStore: StoreError,
    StoreBusy: LockError,
    PartialStore: ReportError,
}
BASE = 'name = "t"\nmethod = "modes"\n'


@pytest.mark.parametrize("cls, kind", KINDS.items(), ids=[c.__name__ for c in KINDS])
def test_every_user_facing_error_is_a_survey_error_of_its_kind(cls, kind):
    assert issubclass(cls, kind)
    assert issubclass(cls, SurveyError)
    assert issubclass(cls, ValueError)  # `except ValueError` callers keep working


def test_the_kinds_are_apart():
    kinds = (InputError, StoreError, LockError, ReportError)
    for a in kinds:
        assert [b for b in kinds if issubclass(a, b)] == [a]


@pytest.mark.parametrize("name", errors.__all__)
def test_each_class_is_imported_from_one_place(name):
    """survey.errors lists every class; the package root gives the same object."""
    cls = getattr(errors, name)
    assert issubclass(cls, SurveyError)
    if name in survey.__all__:
        assert getattr(survey, name) is cls


def test_the_package_root_exports_the_base():
    assert survey.SurveyError is SurveyError


def test_lease_lost_is_not_a_users_error():
    """A task whose store was taken over stops; no handler of bad input may catch it."""
    assert issubclass(LeaseLost, RuntimeError)
    assert not issubclass(LeaseLost, ValueError)


def test_within_puts_the_place_before_the_message_of_the_same_error():
    with pytest.raises(SystemFileError) as raised:
        try:
            raise SystemFileError("system 'x' is unknown: expected a preset")
        except SystemFileError as err:
            err.within("[grid] system: ")
            raise
    assert str(raised.value) == "[grid] system: system 'x' is unknown: expected a preset"
    assert raised.value.message() == "system 'x' is unknown: expected a preset"


def test_a_bad_spec_key_is_a_spec_error():
    with pytest.raises(SpecError, match=r"^key 'method' = 'modez' is unknown: expected one of"):
        parse_spec('name = "t"\nmethod = "modez"\nsystem = "bahk2013-1"\n')


def test_a_rule_met_in_a_spec_is_a_parameter_error_named_where_it_was_met():
    """The system's own ParameterError travels up, the spec's table before its words
    (the rule: sun_stiffness_min <= sun_stiffness_max, 8e8 N/m in system 1's file)."""
    with pytest.raises(ParameterError) as raised:
        parse_spec(BASE + 'system = "bahk2013-1"\n[parameters]\nsun_stiffness_min = 9e8\n')
    assert str(raised.value).startswith(
        "[parameters] parameter 'sun_stiffness_min' = 9e+08 [N/m] is invalid: expected "
        "<= sun_stiffness_max ("
    )
    assert raised.value.name == "sun_stiffness_min"
    assert isinstance(raised.value, SpecError)  # what the Python API has always raised


def test_a_bad_system_file_is_a_system_file_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("teeth = [\n", encoding="utf-8")
    with pytest.raises(SystemFileError, match=r"^system file '.*bad\.toml' is not valid TOML"):
        load_system(bad)
    with pytest.raises(
        SystemFileError, match=r"^key 'system': system file '.*bad\.toml' is not valid TOML"
    ):
        parse_spec(BASE + f'system = "{bad.name}"\n', folder=tmp_path)


def test_a_busy_store_is_a_lock_error(tmp_path):
    store = tmp_path / "s.zarr"
    with StoreLock(store), pytest.raises(StoreBusy, match=r"PID \d+") as raised:
        StoreLock(store).__enter__()
    assert isinstance(raised.value, LockError)
