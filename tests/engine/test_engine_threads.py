"""The blocks of a survey on a pool of threads in this process: the same store, bit
for bit, as one block after another and as the local cluster of processes, with
chained sweep segments in order and a block's write beside the next one's compute."""

from __future__ import annotations

import threading
import time

import pytest

from survey.engine import schedulers
from survey.engine.run import run_survey
from survey.engine.schedulers import choose_scheduler, open_executor, release_core
from tests.engine_helpers import assert_same_store, small_spec

# 2 blocks (sun_planet_stiffness is a per-system axis).
PERTURBATION = small_spec(200)

# Two sweeps of 9 speeds, each in 3 chained segments (6 blocks): a segment starts from
# the end state its previous segment stored.
SWEEPS = """\
name = "sweeps"
method = "timedomain"
system = "bahk2013-1"

[parameters]
cycles = 12
record_cycles = 4
steady_tolerance = 0.0
segment_points = 3

[grid]
sun_tpm_amount = [0.0, 20e-6]
mesh_frequency = { start = "1.5 kHz", stop = "1.75 kHz", num = 9 }
"""


@pytest.mark.parametrize("spec", [PERTURBATION, SWEEPS], ids=["perturbation", "sweeps"])
def test_threads_synchronous_and_local_write_the_same_store(spec, tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(spec)
    stores = {}
    for scheduler in ("synchronous", "threads"):
        stores[scheduler] = tmp_path / f"{scheduler}.zarr"
        done = run_survey(path, stores[scheduler], scheduler, workers=2, progress=False)
        assert done.ok and done.computed_blocks == done.n_blocks
    assert_same_store(stores["synchronous"], stores["threads"])
    if spec is PERTURBATION:  # one cluster start for the test: the processes' store too
        stores["local"] = tmp_path / "local.zarr"
        done = run_survey(path, stores["local"], "local", workers=2, progress=False)
        assert done.ok
        assert_same_store(stores["synchronous"], stores["local"])


def test_auto_runs_a_long_survey_on_threads():
    assert choose_scheduler("auto", schedulers.AUTO_SECONDS) == "threads"
    assert choose_scheduler("auto", 0.5 * schedulers.AUTO_SECONDS) == "synchronous"


def test_a_chained_task_starts_after_its_predecessor_and_gets_its_result():
    finished = []

    def fn(item, previous=None):
        time.sleep(0.01 * (5 - item))  # the later items would finish first
        finished.append(item)
        return item, previous

    after = {1: 0, 2: 1, 4: 3}  # chains 0 -> 1 -> 2 and 3 -> 4
    with open_executor("threads", 2) as executor:
        outcomes = dict(executor.results(fn, range(5), after))
    assert outcomes == {0: (0, None), 1: (1, (0, None)), 2: (2, (1, (0, None))),
                        3: (3, None), 4: (4, (3, None))}  # fmt: skip
    for later, earlier in after.items():
        assert finished.index(later) > finished.index(earlier)


def test_a_task_chained_after_a_failed_one_fails_with_its_error():
    def fn(item, previous=None):
        if item == 0:
            raise RuntimeError("segment 0 failed")
        return item

    with open_executor("threads", 2) as executor:
        outcomes = dict(executor.results(fn, range(4), {1: 0, 2: 1}))
    assert outcomes[3] == 3
    for item in (0, 1, 2):
        assert str(outcomes[item]) == "segment 0 failed"


def test_at_most_one_block_per_core_computes_and_writes_overlap_the_next_compute():
    """With one core: the next block starts computing while the previous one is still
    writing (after `release_core`), but two never compute at once."""
    lock = threading.Lock()
    computing, most, overlapped = 0, 0, []
    writing = threading.Event()

    def fn(item):
        nonlocal computing, most
        with lock:
            computing += 1
            most = max(most, computing)
            overlapped.append(writing.is_set())
        time.sleep(0.02)  # compute
        with lock:
            computing -= 1
        release_core()
        writing.set()
        time.sleep(0.05)  # write, while the next block computes
        writing.clear()
        return item

    with open_executor("threads", 1) as executor:
        assert sorted(item for item, _ in executor.results(fn, range(4))) == [0, 1, 2, 3]
    assert most == 1
    assert any(overlapped[1:])
