"""Analysis of survey stores (any Dataset from `xarray.open_zarr`): optima,
sensitivity, STE-versus-dynamic comparison, figures and reports."""

from .compare import ste_vs_dynamic
from .optima import optimum
from .sensitivity import elasticities, global_sensitivity

__all__ = ["elasticities", "global_sensitivity", "optimum", "ste_vs_dynamic"]
