"""Survey methods: what each computes on a block of the grid, one module per method.

- `base`: a method's outputs, vectorised axes and cost model, the group loop that
  computes a block (`Method.compute`), its `BlockResult` and the point status codes;
- `modes`, `perturbation`, `timedomain`, `static`: the four methods;
- `history`: the waveforms of `history = true` and their size limit.

`METHODS` maps each method's name to its instance.
"""

from .base import (
    POINT_FAILED,
    POINT_OK,
    POINT_PENDING,
    SYSTEM_PARAMETERS,
    BlockResult,
    Method,
    check_stiffness,
)
from .history import HISTORY_LIMIT
from .modes import ModesMethod
from .perturbation import PerturbationMethod
from .static import StaticMethod
from .timedomain import TimeDomainMethod

__all__ = [
    "HISTORY_LIMIT",
    "METHODS",
    "POINT_FAILED",
    "POINT_OK",
    "POINT_PENDING",
    "SYSTEM_PARAMETERS",
    "BlockResult",
    "Method",
    "check_stiffness",
]

METHODS: dict[str, Method] = {
    m.name: m for m in (ModesMethod(), PerturbationMethod(), TimeDomainMethod(), StaticMethod())
}
