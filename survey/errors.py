"""The package's exceptions: one base, one class per kind of failure a user can meet.

Every error the package raises for something the user can change derives from
`SurveyError` (a ValueError, so existing `except ValueError` callers keep working).
Its message names what is wrong, the value and what was expected; the CLI turns the
class into an exit code in one place. This module imports nothing from the package,
so every layer, the physics included, may raise these.
"""


class SurveyError(ValueError):
    """Base of every error the package reports to its user."""


class InputError(SurveyError):
    """A spec, a parameter value or a gear drawing is not valid (nothing is written)."""


class SpecError(InputError):
    """The spec is not valid; the message names key, value and expectation."""


class SystemFileError(InputError):
    """A system file or an inline [system] table is not valid; the message says where."""


class StoreError(SurveyError):
    """A store cannot be used as asked: made from another spec, unreadable or damaged."""


class LockError(SurveyError):
    """Another run holds the store's lease."""


class ReportError(SurveyError):
    """A report, optimum or figure cannot be made from the store as it is."""
