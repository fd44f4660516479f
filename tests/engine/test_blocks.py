"""Cutting the grid into blocks (survey/engine/blocks.py): the blocks of a layout tile
the grid once, their numbers run in C order, a sweep's segments chain to their
neighbours, and the planner keeps its stated limits, on hand-built grids and a cost
model simple enough to size the blocks by hand."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from survey.engine import blocks
from survey.engine.blocks import BlockLayout, plan_blocks

LAYOUTS = [
    BlockLayout(("a",), (7,), (3,)),
    BlockLayout(("a", "b"), (5, 7), (2, 3)),
    BlockLayout(("a", "b", "c"), (4, 1, 6), (4, 1, 4)),
    BlockLayout(("a", "b"), (3, 2), (1, 1)),
]


def _cells(region: tuple[slice, ...]) -> set[tuple[int, ...]]:
    return set(itertools.product(*(range(s.start, s.stop) for s in region)))


@pytest.mark.parametrize("layout", LAYOUTS, ids=str)
def test_the_blocks_tile_the_grid_once(layout):
    seen = np.zeros(layout.shape, dtype=int)
    for block in range(layout.n_blocks):
        seen[layout.region(block)] += 1
        assert layout.size(block) == len(_cells(layout.region(block))) >= 1
    assert (seen == 1).all()
    assert sum(layout.size(b) for b in range(layout.n_blocks)) == math.prod(layout.shape)


@pytest.mark.parametrize("layout", LAYOUTS, ids=str)
def test_block_numbers_run_in_c_order_over_the_block_grid(layout):
    for block in range(layout.n_blocks):
        position = layout.position(block)
        assert np.ravel_multi_index(position, layout.counts) == block


def test_a_hand_counted_layout():
    # 5 x 7 in 2 x 3 chunks: 3 rows of blocks (2, 2, 1) by 3 columns (3, 3, 1)
    layout = BlockLayout(("a", "b"), (5, 7), (2, 3))
    assert layout.counts == (3, 3) and layout.n_blocks == 9
    assert layout.region(4) == (slice(2, 4), slice(3, 6)) and layout.size(4) == 6
    assert layout.region(8) == (slice(4, 5), slice(6, 7)) and layout.size(8) == 1
    assert layout.position(5) == (1, 2)


@pytest.mark.parametrize("layout", LAYOUTS, ids=str)
def test_a_segment_follows_the_block_that_ends_where_it_starts(layout):
    for block, (k, axis) in itertools.product(range(layout.n_blocks), enumerate(layout.axes)):
        before = layout.previous_segment(block, axis)
        region = layout.region(block)
        if region[k].start == 0:
            assert before is None
            continue
        other = layout.region(before)
        assert other[k].stop == region[k].start
        assert all(other[i] == region[i] for i in range(len(region)) if i != k)


# -- the planner, with a cost model of its own ---------------------------------------------
@dataclass
class Spec:
    """What plan_blocks reads of a spec: the grid's axes in order and the method's keys."""

    grid: dict
    values: dict = field(default_factory=dict)

    @property
    def shape(self):
        return tuple(len(v) for v in self.grid.values())

    def method_value(self, name):
        return self.values.get(name)


@dataclass
class Method:
    """A cost of `seconds` per point, nothing per group; `vector` axes vectorised."""

    seconds: float
    vector: frozenset = frozenset()
    sequential_axes: frozenset = frozenset()

    def is_vector(self, spec, axis):
        return axis in self.vector

    def point_seconds(self, spec):
        return self.seconds

    def cost(self, spec, chunks):
        return math.prod(chunks.values()) * self.seconds


def grid(**lengths):
    return Spec({name: range(n) for name, n in lengths.items()})


def test_the_innermost_axis_grows_to_the_target():
    # 0.01 s a point and 0.5 s a block: 50 points, all along the inner axis of 100
    layout = plan_blocks(grid(outer=3, inner=100), Method(0.01), target=0.5)
    assert layout.chunks == (1, 50)


def test_a_whole_inner_axis_lets_the_next_one_grow():
    # the inner axis (10 points, 0.1 s) fits whole; 5 of it fit in 0.5 s
    layout = plan_blocks(grid(outer=12, inner=10), Method(0.01), target=0.5)
    assert layout.chunks == (5, 10)


def test_vectorised_axes_stay_whole_however_costly():
    method = Method(1.0, vector=frozenset({"mode"}))
    layout = plan_blocks(grid(mode=40, torque=6), method, target=0.5)
    assert layout.chunks == (40, 1)


def test_a_sweep_is_cut_into_segments_of_about_segment_seconds():
    axes = frozenset({"frequency"})
    method = Method(0.01, vector=axes, sequential_axes=axes)
    points = int(blocks.SEGMENT_SECONDS / 0.01)  # 500 points make one segment
    layout = plan_blocks(grid(torque=3, frequency=1200), method)
    assert layout.chunks == (1, points)
    assert layout.previous_segment(1, "frequency") == 0


def test_segment_points_of_the_spec_sets_the_segment():
    axes = frozenset({"frequency"})
    method = Method(0.01, vector=axes, sequential_axes=axes)
    spec = grid(torque=3, frequency=1200)
    spec.values["segment_points"] = 64
    assert plan_blocks(spec, method).chunks == (1, 64)


def test_a_block_never_holds_more_than_max_points():
    method = Method(1e-12, vector=frozenset({"a", "b"}))
    layout = plan_blocks(grid(a=3000, b=1000), method)
    assert math.prod(layout.chunks) <= blocks.MAX_POINTS
    assert layout.chunks[1] == 1000  # the outer axis is split first


def test_a_cheap_method_does_not_exceed_max_points_per_block():
    layout = plan_blocks(grid(a=3000, b=1000), Method(1e-12), target=1e9)
    assert math.prod(layout.chunks) <= blocks.MAX_POINTS


def test_the_graph_stays_under_max_blocks():
    # one block a point would be 90,000 tasks: the outer axis grows until under the limit
    layout = plan_blocks(grid(a=300, b=300), Method(10.0))
    assert layout.n_blocks <= blocks.MAX_BLOCKS
    assert layout.chunks[1] == 1 and layout.chunks[0] >= 2
