"""Pure physics on numpy arrays: the planetary gear model, mesh stiffness, tooth
profile modification and the perturbation solution. No dask, no xarray here.

Its errors (ParameterError, SystemFileError, ToothGeometryError) are imported from
`survey.errors`."""

from .drawing import Resolved, resolve_system
from .modes import MODE_TYPES, ModalSolution, modes
from .parameters import PARAMETERS, GearSystem
from .perturbation import PEAK_OUTPUTS, PerturbationSolution
from .presets import PRESETS, preset, resolved_preset
from .stiffness import STIFFNESS_MODELS
from .systemfile import SystemDefinition, load_system, system_definition

__all__ = [
    "MODE_TYPES",
    "PARAMETERS",
    "PEAK_OUTPUTS",
    "PRESETS",
    "STIFFNESS_MODELS",
    "GearSystem",
    "ModalSolution",
    "PerturbationSolution",
    "Resolved",
    "SystemDefinition",
    "load_system",
    "modes",
    "preset",
    "resolve_system",
    "resolved_preset",
    "system_definition",
]
