"""Pure physics on numpy arrays: the planetary gear model, mesh stiffness, tooth
profile modification and the perturbation solution. No dask, no xarray here."""

from .modes import MODE_TYPES, ModalSolution, modes
from .parameters import PARAMETERS, GearSystem, ParameterError
from .perturbation import PEAK_OUTPUTS, PerturbationSolution
from .presets import PRESETS, preset
from .stiffness import STIFFNESS_MODELS

__all__ = [
    "MODE_TYPES",
    "PARAMETERS",
    "PEAK_OUTPUTS",
    "PRESETS",
    "STIFFNESS_MODELS",
    "GearSystem",
    "ModalSolution",
    "ParameterError",
    "PerturbationSolution",
    "modes",
    "preset",
]
