"""``benchmarks/scan_counts.py`` replays the compiled scan in Python on counting arrays: it must
keep calling the scan as the compiled step does (so a new argument breaks this test, not the
benchmark silently) and its counts must show the index at work."""

from __future__ import annotations

import pytest

from emdp_drive.envs import DrivingTask, _fused
from emdp_drive.synthetic import lane_change_log

pytestmark = pytest.mark.skipif(not _fused.AVAILABLE, reason="numba is not installed")


def test_the_counts_of_a_scan_show_the_index_visiting_the_neighbourhood():
    from benchmarks import scan_counts

    log = lane_change_log(num_lanes=6, vehicles_per_lane=40, duration=6.0, seed=0)
    task = DrivingTask(log, ego="all", num_slots=16, seed=0, backend="numba", **scan_counts.TERMS)
    assert task.spatial_index is not None
    out = scan_counts.counts(task, slots=16, steps=3)
    replayed = task.compiled.replay.shape[2] - 1
    assert 0 < out["visited"] < replayed / 4  # the neighbourhood, not all 240
    assert out["strips"] >= 1
    assert 0 < out["candidates"] <= 8  # K = 8 found among the visited
    assert out["records"] >= out["candidates"]  # the hint's records at least
    assert _fused._leader_pair.py_func is not _fused._leader_pair  # put back compiled
