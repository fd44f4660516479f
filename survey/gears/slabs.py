"""Slabs of a broadcast shape: a vectorised kernel evaluated a cache-sized piece at a time.

A survey block spans its vectorised axes in one call (about 1e6 points). Evaluated
whole, every intermediate of a kernel is an array of the block's size: each a fresh
allocation and a trip through main memory, and two threads doing it at once wait on
memory more than they compute. Cut into slabs of SLAB_POINTS points, the
intermediates fit a core's cache and are reused from slab to slab. Elementwise
arithmetic is the same at every slab size, so the results are bit for bit those of
the whole-array evaluation.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

__all__ = ["SLAB_POINTS", "piece", "piece_shape", "slabs"]

# Points of one slab: the perturbation kernel's intermediates of a slab (a complex and
# about eight float arrays, some 5 MB) stay in the 32 MB L3 cache of the benchmark
# machine with two threads at work, and the Python work per slab (about a hundred
# numpy calls, holding the GIL) is a few per cent of the slab's arithmetic; smaller
# slabs cost more Python, larger ones more memory traffic
# (benchmarks/perturbation_method.py).
SLAB_POINTS = 2**16


def slabs(shape: tuple) -> Iterator[tuple]:
    """Index tuples (integers on leading axes, then one slice) that cut `shape` in C
    order into slabs of at most SLAB_POINTS points (more only where one row of the
    last axis is longer); `()` once for a scalar shape."""
    # the first axis whose trailing axes fit a slab is cut in steps of whole rows
    axis = next(k for k in range(len(shape) + 1) if math.prod(shape[k + 1 :]) <= SLAB_POINTS)
    if axis >= len(shape):
        yield ()
        return
    step = max(1, SLAB_POINTS // max(1, math.prod(shape[axis + 1 :])))  # 0: an empty axis
    for outer in np.ndindex(*shape[:axis]):
        for start in range(0, shape[axis], step):
            yield outer + (slice(start, start + step),)


def _key(shape: tuple, index: tuple, ndim: int) -> tuple:
    """The index of slab `index` of an ndim-axis shape into an array of `shape` that
    broadcasts against it (right-aligned; a length-1 axis is kept whole)."""
    pad = ndim - len(shape)
    key = []
    for axis, i in enumerate(index):
        if axis < pad:
            continue
        if shape[axis - pad] == 1:
            key.append(0 if isinstance(i, int) else slice(None))
        else:
            key.append(i)
    return (*key, Ellipsis)  # Ellipsis: a view, also of a 0-d array


def piece(x, index: tuple, ndim: int) -> np.ndarray:
    """The part of `x` (an array or scalar broadcasting against an ndim-axis shape)
    that slab `index` of that shape reads: a view."""
    x = np.asarray(x)
    return x[_key(x.shape, index, ndim)]


def piece_shape(shape: tuple, index: tuple, ndim: int) -> tuple:
    """The shape of `piece` of an array of `shape`."""
    return np.broadcast_to(0.0, shape)[_key(shape, index, ndim)].shape
