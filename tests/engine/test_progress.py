"""The progress bar counts points as they finish, not blocks: each speed point of a
time-domain sweep, each group of a block, and from worker processes by events; a
block's result counts exactly its size."""

from __future__ import annotations

import time

import pytest

import survey.engine.progress as progress
import survey.engine.run as run
from survey.engine.progress import Progress, new_topic, reporter
from survey.spec.model import parse_spec
from tests.engine_helpers import ONE_SWEEP

# Perturbation, one block of 8 systems (sun_planet_stiffness is a per-system axis).
GROUPS = """
name = "groups"
method = "perturbation"
system = "bahk2013-1"

[grid]
sun_planet_stiffness = { start = 6e8, stop = 8e8, num = 8 }
sun_tpm_amount = [0.0, 20e-6, 40e-6]
"""


class Bar:
    """Records what a run's tqdm bar is told (the same interface)."""

    made: list[Bar] = []

    def __init__(self, total=None, initial=0, **_):
        self.total, self.n, self.updates = total, initial, []
        Bar.made.append(self)

    def update(self, n=1):
        self.updates.append(n)
        self.n += n

    def close(self):
        pass


@pytest.fixture
def bar(monkeypatch):
    Bar.made = []
    monkeypatch.setattr(run, "tqdm", Bar)
    return Bar


@pytest.mark.parametrize(
    "text, updates",
    [(ONE_SWEEP, [1, 1, 1, 1, 1, 1]), (GROUPS, [3] * 8)],
    ids=["sweep points", "groups"],
)
def test_a_single_block_advances_the_bar_point_by_point(text, updates, bar, tmp_path):
    """It moved once per block (0 -> 100 % here)."""
    spec = parse_spec(text)
    layout = run.plan_blocks(spec, run.METHODS[spec.method])
    assert layout.n_blocks == 1  # else the test would not tell blocks from points
    summary = run.run_survey(spec, store=tmp_path / "s.zarr", scheduler="synchronous")
    assert summary.ok
    (made,) = bar.made
    assert made.updates == updates
    assert made.n == made.total == spec.size


def _report(topic, block, counts):
    send = reporter(topic, block)
    for n in counts:
        send(n)
        time.sleep(0.01)


def test_points_from_a_worker_arrive_as_events_and_a_block_counts_its_size(monkeypatch):
    """A worker process reports by events on the run's topic; more than it holds (a
    block computed twice) is capped, and the block's result tops it up to its size."""
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(progress, "SEND_SECONDS", 0.0)
    bar = Bar(total=10)
    points = Progress(bar, {3: 7, 4: 3})
    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
    )
    with cluster, distributed.Client(cluster) as client:
        topic = new_topic()
        with points.listening(topic, client):
            progress._HERE.pop(topic)  # as in a worker process: only the events reach it
            client.submit(_report, topic, 3, [2, 1, 2], pure=False).result()
            client.submit(_report, topic, 3, [2, 2], pure=False).result()  # again: capped
            deadline = time.monotonic() + 30
            while bar.n < 7 and time.monotonic() < deadline:
                time.sleep(0.05)
            assert bar.updates == [2, 1, 2, 2]  # the last 2 of the retry is over 7
            points.finish(3)
            points.finish(4)
    assert bar.n == 10 and bar.updates[-1] == 3


def test_no_topic_no_reporter():
    assert reporter(None, 0) is None
    assert reporter(new_topic(), 0) is None  # not in a worker, nobody listens here
