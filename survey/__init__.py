"""gear-survey: task-graph surveys of planetary-gear vibration under tooth profile
modification (Bahk & Parker 2013).

From Python (docs/python.md)::

    import survey
    ds = survey.run({"name": "mine", "method": "perturbation", "system": "bahk2013-1",
                     "grid": {"sun_tpm_amount": {"start": "0 um", "stop": "140 um", "num": 15}}})

The names below are imported on first use, so `import survey` stays light.
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("gear-survey")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

_LAZY = {
    "run": "survey.api",
    "open_store": "survey.api",
    "Spec": "survey.spec.model",
    **dict.fromkeys(
        (
            "SurveyError",  # the base of every error below (docs/python.md)
            "InputError",
            "SpecError",
            "ParameterError",
            "SystemFileError",
            "StoreError",
            "StoreMismatch",
            "UnreadableStore",
            "DamagedStore",
            "LockError",
            "StoreBusy",
            "ReportError",
            "PartialStore",
        ),
        "survey.errors",
    ),
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name):
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'survey' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
