"""Survey methods: what each computes on a block of the grid (`base`: the block's
group loop and results), one module per method."""

from .base import (
    HISTORY_LIMIT,
    METHODS,
    POINT_FAILED,
    POINT_OK,
    POINT_PENDING,
    SYSTEM_PARAMETERS,
    BlockResult,
    Method,
    Output,
    check_stiffness,
)

__all__ = [
    "HISTORY_LIMIT",
    "METHODS",
    "POINT_FAILED",
    "POINT_OK",
    "POINT_PENDING",
    "SYSTEM_PARAMETERS",
    "BlockResult",
    "Method",
    "Output",
    "check_stiffness",
]
