"""``emdp_drive.envs.profiling``: the public measurements of the compiled step that the
benchmarks print (issue 28). The numbers must agree with the task's own arrays: the index's
memory is the sum of its parts, its rows of cells those of its grid; a scan's counts show the
index at work (a neighbourhood visited, not all N) and do not depend on the cell size where the
results do not (the K nearest, the records read); the cell size set for a block is back after
it, even on an error."""

from __future__ import annotations

import importlib.util
import math
import sys

import numpy as np
import pytest
from test_lane_index import city_road, highway_road

import emdp_drive.envs
from emdp_drive.envs import DrivingTask, _fused, profiling
from emdp_drive.errors import ConfigError
from emdp_drive.road import LaneSegments
from emdp_drive.shaping import CollisionTermination, ProximityCost, position_log_distance
from emdp_drive.synthetic import lane_change_log

needs_numba = pytest.mark.skipif(not _fused.AVAILABLE, reason="numba is not installed")

TERMS = dict(
    reward_terms=(position_log_distance(), ProximityCost()),
    terminations=(CollisionTermination(),),
)


def road_log(lanes: int = 8, per_lane: int = 8):
    """``lanes`` x ``per_lane`` vehicles (45 m apart in a lane, 3.5 m lanes) over 20 s."""
    return lane_change_log(num_lanes=lanes, vehicles_per_lane=per_lane, duration=20.0, seed=0)


def make_task(log, **kwargs) -> DrivingTask:
    options = dict(ego="all", num_slots=64, seed=0, backend="numba", **TERMS)
    return DrivingTask(log, **{**options, **kwargs})


def test_the_engine_is_what_this_machine_has():
    assert profiling.compiled_available() is (importlib.util.find_spec("numba") is not None)
    threads = profiling.compiled_threads()
    assert isinstance(threads, int) and threads >= 1
    if profiling.compiled_available():
        import numba

        assert threads == numba.config.NUMBA_NUM_THREADS


def test_the_module_is_a_lazy_name_of_the_envs_package():
    assert "profiling" in emdp_drive.envs.__all__
    assert emdp_drive.envs.profiling is sys.modules["emdp_drive.envs.profiling"]


@needs_numba
def test_the_spatial_index_stats_are_the_tasks_own():
    log = road_log()
    task = make_task(log)
    stats = profiling.spatial_index_stats(task)
    assert stats is not None and task.spatial_index is not None
    assert stats.cell == _fused.INDEX_CELL
    assert stats.mib == sum(part.nbytes for part in task.spatial_index) / 2**20 > 0
    valid = task.demos.unresponsive["valid"]
    assert stats.steps == valid.shape[0] * valid.shape[1]
    assert stats.strips == int(task.spatial_index.shape[..., _fused.Grid.STRIPS].max()) >= 1
    assert math.isfinite(stats.build_s) and 0 < stats.build_s < 10
    assert math.isnan(profiling.spatial_index_stats(task, time_build=False).build_s)
    # scanned whole: no index to report
    assert profiling.spatial_index_stats(make_task(road_log(3, 6))) is None  # 18 columns
    assert profiling.spatial_index_stats(make_task(log, backend="numpy")) is None


@needs_numba
def test_a_cell_size_holds_for_the_block_only():
    log = road_log()
    default = _fused.INDEX_CELL
    with profiling.index_cell((4.0, 4.0)) as cell:
        assert cell == (4.0, 4.0)
        narrow = make_task(log)
    assert _fused.INDEX_CELL == default
    with pytest.raises(RuntimeError), profiling.index_cell((8.0, 1e5)):
        raise RuntimeError("inside the block")
    assert _fused.INDEX_CELL == default
    stats = profiling.spatial_index_stats(narrow, time_build=False)
    assert stats is not None and stats.cell == (4.0, 4.0)
    assert stats.strips >= 2  # 24.5 m across in 4 m rows (enlarged: 64 vehicles on 360 m)
    assert profiling.spatial_index_stats(make_task(log), time_build=False).strips == 1
    for bad in ((8.0, 0.0), (8.0, math.inf), (-1.0, 8.0), (8.0,), "8x128", None):
        with pytest.raises(ConfigError, match="index_cell"), profiling.index_cell(bad):
            pass
    assert _fused.INDEX_CELL == default


@needs_numba
def test_a_scan_visits_the_neighbourhood_and_reads_what_the_cell_size_does_not_change():
    log = road_log()
    columns = log.valid.shape[1]
    with profiling.index_cell((4.0, 4.0)):
        narrow = make_task(log)
    tall = make_task(log)
    leader_pair = _fused._leader_pair
    counts = {
        name: profiling.scan_counts(task, slots=24, steps=10, seed=3)
        for name, task in (("narrow", narrow), ("tall", tall))
    }
    assert _fused._leader_pair is leader_pair  # the compiled helper is back
    for out in counts.values():
        assert 0 < out.visited < columns / 2  # the neighbourhood, not all of them
        assert 0 < out.candidates <= 8  # K = 8 found among the visited
        assert out.records >= out.candidates  # the hint's records at least
    assert counts["tall"].strips == 1.0  # 128 m rows: the road is one row
    assert counts["narrow"].strips > 2.0  # 4 m rows: a scan crosses several
    # the same states (the same seeds, the same numbers with any cells): the same K nearest
    # and the same records read, whichever vehicles the cells made the scan visit
    assert counts["narrow"].candidates == counts["tall"].candidates
    assert counts["narrow"].records == counts["tall"].records
    assert counts["narrow"].visited != counts["tall"].visited


@needs_numba
def test_a_scan_without_an_index_visits_every_column():
    log = road_log(3, 6)
    task = make_task(log)
    out = profiling.scan_counts(task, slots=8, steps=5)
    assert task.spatial_index is None
    assert out.strips == 1.0 and out.visited == log.valid.shape[1]
    assert 0 < out.candidates <= min(8, log.valid.shape[1] - 1)
    with pytest.raises(ConfigError, match="NumPy step"):
        profiling.scan_counts(make_task(log, backend="numpy"))
    with pytest.raises(ConfigError, match="slots"):
        profiling.scan_counts(task, slots=0)


@needs_numba
def test_the_lane_grid_stats_of_a_city_and_of_a_highway():
    road = city_road()
    city = profiling.lane_index_stats(road)
    assert city.segments == int(LaneSegments.from_roads([road]).count[0])
    assert city.segments >= _fused.LANE_INDEX_MIN_SEGMENTS
    assert city.cells > 0 and 0 < city.cell_m < 320.0  # smaller than the 320 m map
    assert city.cells <= 2 * city.segments + 16  # at most about 2 cells per segment
    assert city.mib > 0 and math.isfinite(city.build_s) and city.build_s >= 0
    highway = profiling.lane_index_stats(highway_road())
    assert highway.segments == 3 and highway.cells == 0 and math.isnan(highway.cell_m)
    with pytest.raises(ConfigError, match="RoadGeometry"):
        profiling.lane_index_stats(np.zeros((3, 2)))  # type: ignore[arg-type]
