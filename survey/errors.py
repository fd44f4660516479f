"""The package's exceptions: one base, one class per kind of failure a user can meet.

Every error the package raises for something the user can change derives from
`SurveyError` (a ValueError, so existing `except ValueError` callers keep working).
Its message names what is wrong, the value and what was expected; the CLI turns the
class into an exit code in one place.

An error travels up unchanged: a layer that knows where it was met (the spec table, the
grid axis, the system) puts those words before its message with `within` and raises
the same exception again (`raise`), its class kept; no message is caught and written
anew.

Every user-facing class is defined here, except `ParameterError`, whose message is
written from the parameter schema (unit, plausible range): it is defined beside the
schema in `survey.gears.parameters` and imported from here on first use. This module
imports nothing from the package, so every layer, the physics included, may raise
these.

Not here: `survey.engine.lock.LeaseLost`, a RuntimeError on purpose. It tells a task
that another run took its store over and it must stop writing; the run stops with
nothing written, and it is never bad input, so no `except SurveyError` (or `except
ValueError`) meant for the user's mistakes may catch it.
"""

from __future__ import annotations

from importlib import import_module

_DEFINED_BESIDE_SCHEMA = {"ParameterError": "survey.gears.parameters"}

__all__ = [
    "DamagedStore",
    "InputError",
    "LockError",
    "PartialStore",
    "ReportError",
    "SpecError",
    "StoreBusy",
    "StoreError",
    "StoreMismatch",
    "SurveyError",
    "SystemFileError",
    "ToothGeometryError",
    "UnreadableStore",
    *_DEFINED_BESIDE_SCHEMA,
]


class SurveyError(ValueError):
    """Base of every error the package reports to its user.

    `where`: the words naming the place the error was met, before its message
    ("" until a layer adds them with `within`).
    """

    where = ""

    def within(self, where: str) -> SurveyError:
        """This error, met at `where` (e.g. "[grid] system: "), before it is raised
        again: the words go before the message, the outermost layer's first."""
        self.where = where + self.where
        return self

    def message(self) -> str:
        """The message without `where`."""
        return super().__str__()

    def __str__(self) -> str:
        return self.where + self.message()


class InputError(SurveyError):
    """A spec, a parameter value or a gear drawing is not valid (nothing is written)."""


# The name the Python API has always raised for a refused spec (docs/python.md): every
# bad input met while reading one, a parameter's rule or a system file's included, since
# those errors now travel up as themselves instead of being re-written as a spec's.
SpecError = InputError


class SystemFileError(InputError):
    """A system file or an inline [system] table is not valid; the message says where."""


class ToothGeometryError(InputError):
    """A tooth that its tool cannot cut, or a tool that cannot exist.

    The message names the parameter, its value and what was expected, in the
    words of ParameterError (the parameters are declared by the caller).
    """

    def __init__(self, name: str, value, expected: str):
        self.name, self.value, self.expected = name, value, expected
        super().__init__(f"parameter {name!r} = {value!r} is invalid: expected {expected}")


class StoreError(SurveyError):
    """A store cannot be used as asked: made from another spec, unreadable or damaged."""


class StoreMismatch(StoreError):
    """The store at the path was made from another spec."""


class UnreadableStore(StoreError):
    """A store, or part of it, cannot be read; the message says which part."""


class DamagedStore(StoreError):
    """The store is damaged (`survey verify` fails): its numbers cannot be trusted."""


class LockError(SurveyError):
    """The store's lease is not this run's to take."""


class StoreBusy(LockError):
    """Another run holds the store's lease."""


class ReportError(SurveyError):
    """A report, optimum or figure cannot be made from the store as it is."""


class PartialStore(ReportError):
    """The store has pending points: optima over it would be optima of a subset."""


def __getattr__(name):
    if name in _DEFINED_BESIDE_SCHEMA:
        value = getattr(import_module(_DEFINED_BESIDE_SCHEMA[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'survey.errors' has no attribute {name!r}")
