"""The lane group's grid of lane segments (``_fused.LaneIndex``, issue 17).

The grid only narrows which segments the nearest-segment search visits, so its answer must be
the one-by-one search's, bit for bit: the same segment (the first of equal distances), the same
offset. The road here is a small city: two-way streets on a grid, polylines of short segments,
a diagonal avenue, a lane drawn twice (exact ties) and one drawn backwards; the queries lie on
lanes, between them, exactly on cell edges and far outside the map."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive.envs import DrivingTask, _fused
from emdp_drive.log_replay import DrivingLog
from emdp_drive.road import LaneSegments, RoadGeometry, lane_features
from emdp_drive.shaping import CollisionTermination, ProximityCost, position_log_distance

pytestmark = pytest.mark.skipif(not _fused.AVAILABLE, reason="numba is not installed")


def city_road(seed: int = 0, blocks: int = 4, block: float = 80.0) -> RoadGeometry:
    """Streets every ``block`` [m] along x and y, two lanes each way 3.2 m apart, as
    polylines with a point every 5-12 m; a diagonal avenue; the first lane again (ties) and
    the second lane reversed."""
    rng = np.random.default_rng(seed)
    size = blocks * block
    lines = []
    for k in range(blocks + 1):
        for offset in (-4.8, -1.6, 1.6, 4.8):
            along = np.concatenate([[0.0], np.cumsum(rng.uniform(5.0, 12.0, 60))])
            along = along[along < size]
            across = np.full_like(along, k * block + offset)
            forward = offset > 0
            points = (
                np.stack([along, across], -1) if forward else np.stack([along, across], -1)[::-1]
            )
            lines.append(points)
            lines.append(points[:, ::-1].copy())  # the same street along y
    diagonal = np.linspace(0.0, size, 23)
    lines.append(np.stack([diagonal, diagonal * 0.7 + 13.0], -1))
    lines.append(lines[0].copy())  # drawn twice: every distance to it ties with lane 0
    lines.append(lines[1][::-1].copy())  # drawn backwards
    most = max(len(line) for line in lines)
    centerline = np.zeros((len(lines), most, 2))
    valid = np.zeros((len(lines), most), bool)
    for i, line in enumerate(lines):
        centerline[i, : len(line)] = line
        centerline[i, len(line) :] = line[-1]
        valid[i, : len(line)] = True
    return RoadGeometry(
        centerline=centerline,
        point_valid=valid,
        width=np.full(len(lines), 3.2),
        lane_ids=np.array([f"lane_{i}" for i in range(len(lines))]),
        speed_limit=rng.uniform(8.0, 20.0, len(lines)).astype(np.float32),
    )


def highway_road() -> RoadGeometry:
    """Three straight lanes of one segment each: fewer than LANE_INDEX_MIN_SEGMENTS."""
    x = np.array([[0.0, 500.0]] * 3)
    y = np.array([[0.0, 0.0], [3.5, 3.5], [7.0, 7.0]])
    return RoadGeometry(
        centerline=np.stack([x, y], -1),
        point_valid=np.ones((3, 2), bool),
        width=np.full(3, 3.5),
        lane_ids=np.array(["a", "b", "c"]),
    )


def query_points(grid_row: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """[Q, 2] points [m]: uniform over and around the map, on cell edges and corners, on the
    lanes' own points, and far away."""
    x0, y0, inv = grid_row[: _fused.LaneGrid.INV_CELL + 1]
    side = 1.0 / inv
    uniform = rng.uniform(-60.0, 400.0, (3000, 2))
    edges = np.stack(
        [x0 + side * rng.integers(-2, 40, 600), y0 + side * rng.integers(-2, 40, 600)], -1
    )
    half_edges = edges.copy()
    half_edges[:300, 0] += rng.uniform(0, side, 300)
    half_edges[300:, 1] += rng.uniform(0, side, 300)
    on_lanes = 80.0 * rng.integers(0, 5, (400, 2)) + np.array([1.6, 0.0])
    on_lanes[:, 1] = rng.uniform(0, 320.0, 400)
    far = rng.uniform(-1.0, 1.0, (200, 2)) * 2e4
    return np.concatenate([uniform, edges, half_edges, on_lanes, far])


def nearest_both_ways(lanes: LaneSegments, index, road: int, points: np.ndarray):
    """(offset [m], segment) of every point through the grid and one segment at a time."""
    no_grid = index.grid.copy()
    no_grid[:, _fused.LaneGrid.CELLS_X] = 0.0
    out = []
    for grid in (index.grid, no_grid):
        out.append(
            np.array(
                [
                    _fused._lane_nearest(x, y, lanes.packed, lanes.count, road, grid, index.cells)
                    for x, y in points
                ]
            )
        )
    return out


def test_the_grid_finds_the_same_segment_as_the_search_over_all():
    city = city_road(0)
    lanes = LaneSegments.from_roads([highway_road(), city, city_road(1, blocks=3)])
    index = _fused.build_lane_index(lanes.packed, lanes.count)
    cells_x = index.grid[:, _fused.LaneGrid.CELLS_X]
    assert cells_x[0] == 0 and cells_x[1] > 4 and cells_x[2] > 4  # the highway has no grid
    assert lanes.count[1] > 1000  # a city's worth of short segments
    rng = np.random.default_rng(0)
    # points beside lane 0 (drawn twice, so every distance to it ties with its copy)
    beside_first = np.stack([rng.uniform(0.0, 300.0, 300), rng.uniform(-6.0, -3.6, 300)], -1)
    for road in (1, 2):
        points = np.concatenate([query_points(index.grid[road], rng), beside_first])
        indexed, plain = nearest_both_ways(lanes, index, road, points)
        np.testing.assert_array_equal(indexed, plain)  # offset and segment, bit for bit
        ego = np.zeros((len(points), 4))
        ego[:, :2] = points
        reference = lane_features(ego, lanes, np.full(len(points), road))
        np.testing.assert_array_equal(indexed[:, 0], reference[:, 0])
        assert len(np.unique(indexed[:, 1])) > 100
    # the ties went to the first copy of lane 0, never to the later one
    starts = np.concatenate([[0], np.cumsum(city.point_valid.sum(axis=1) - 1)])
    copy = city.num_lanes - 2
    chosen = indexed_road_1 = nearest_both_ways(lanes, index, 1, beside_first)[0][:, 1]
    assert ((chosen >= starts[0]) & (chosen < starts[1])).mean() > 0.5
    assert not ((indexed_road_1 >= starts[copy]) & (indexed_road_1 < starts[copy + 1])).any()


def test_every_cell_lists_every_segment_whose_box_touches_it():
    lanes = LaneSegments.from_roads([city_road(2)])
    index = _fused.build_lane_index(lanes.packed, lanes.count)
    x0, y0, inv, nx, ny, first = index.grid[0]
    nx, ny, first = int(nx), int(ny), int(first)
    listed = np.zeros((ny, nx, lanes.count[0]), bool)
    for j in range(ny):
        for i in range(nx):
            c = first + j * nx + i
            segments = index.cells[index.cells[c] : index.cells[c + 1]]
            assert (np.diff(segments) > 0).all()  # in segment order, once each
            listed[j, i, segments] = True
    seg = lanes.packed[0, : lanes.count[0]]
    ends = np.stack([seg[:, :2], seg[:, :2] + seg[:, 2:4]])
    i_lo = np.floor((ends[..., 0].min(0) - x0) * inv).astype(int)
    i_hi = np.floor((ends[..., 0].max(0) - x0) * inv).astype(int)
    j_lo = np.floor((ends[..., 1].min(0) - y0) * inv).astype(int)
    j_hi = np.floor((ends[..., 1].max(0) - y0) * inv).astype(int)
    for g in range(0, lanes.count[0], 7):
        assert listed[j_lo[g] : j_hi[g] + 1, i_lo[g] : i_hi[g] + 1, g].all()
    assert listed.sum(axis=(0, 1)).min() >= 1


def city_log(road: RoadGeometry, vehicles: int = 120, steps: int = 30) -> DrivingLog:
    """Vehicles driving along the city's x streets at 8-14 m/s (dt = 0.1 s)."""
    rng = np.random.default_rng(5)
    lane_y = 80.0 * rng.integers(0, 5, vehicles) + rng.choice([-4.8, -1.6, 1.6, 4.8], vehicles)
    start = rng.uniform(0.0, 250.0, vehicles)
    speed = rng.uniform(8.0, 14.0, vehicles)
    t = np.arange(steps)[:, None] * 0.1
    x = start + speed * t
    y = np.broadcast_to(lane_y + rng.normal(0.0, 0.3, vehicles), (steps, vehicles))
    return DrivingLog.create(
        x=x,
        y=y,
        heading=np.zeros((steps, vehicles)),
        speed=np.broadcast_to(speed, (steps, vehicles)),
        length=np.full(vehicles, 4.5),
        width=np.full(vehicles, 1.8),
        valid=np.ones((steps, vehicles), bool),
        dt=0.1,
        road=road,
    )


def test_the_compiled_step_gives_the_same_numbers_with_and_without_the_grid(monkeypatch):
    log = city_log(city_road(3))
    terms = dict(
        reward_terms=(position_log_distance(), ProximityCost()),
        terminations=(CollisionTermination(),),
    )
    tasks = []
    for least, threads in ((_fused.LANE_INDEX_MIN_SEGMENTS, 1), (10**9, 1), (None, 2)):
        with monkeypatch.context() as patch:
            if least is not None:
                patch.setattr(_fused, "LANE_INDEX_MIN_SEGMENTS", least)
            tasks.append(
                DrivingTask(
                    log, ego="all", num_slots=64, seed=1, backend="numba", threads=threads, **terms
                )
            )
    cells_x = [task.compiled.lane_index.grid[0, _fused.LaneGrid.CELLS_X] for task in tasks]
    assert cells_x[0] > 0 and cells_x[1] == 0 and cells_x[2] > 0  # grid, none, grid (parallel)
    numpy_task = DrivingTask(log, ego="all", num_slots=64, seed=1, backend="numpy", **terms)
    every = (*tasks, numpy_task)
    rng = np.random.default_rng(0)
    lane = tasks[0].observation_config.layout()["lane"]
    for task in every:
        task.reset()
    for _ in range(12):
        actions = rng.uniform(-1, 1, (64, 2))
        out = [task.step(task.physical_action(actions)) for task in every]
        obs = [task.observe() for task in every]
        for other in (1, 2):
            np.testing.assert_array_equal(obs[0], obs[other])
            np.testing.assert_array_equal(out[0][0], out[other][0])
        np.testing.assert_allclose(obs[0][:, lane], obs[3][:, lane], atol=1e-6)
        assert np.unique(obs[0][:, lane.start]).size > 10  # the lane offsets differ by slot
        done = out[0][1] | out[0][2]
        for task in every:
            task.reset(done)


def test_the_numpy_lane_features_do_not_depend_on_the_block_size():
    """``road.lane_features`` searches a large road's segments a block at a time (no [B, G, 8]
    copy of a city's segments per slot); any block size gives the one-pass answer, bit for bit,
    ties included (lane 0 is drawn twice) and with roads of different segment counts."""
    lanes = LaneSegments.from_roads([highway_road(), city_road(0), city_road(1, blocks=3)])
    rng = np.random.default_rng(3)
    count = 400
    ego = np.zeros((count, 4))
    ego[:, 0] = rng.uniform(-20.0, 340.0, count)
    ego[:, 1] = rng.uniform(-20.0, 340.0, count)
    ego[: count // 4, 1] = rng.uniform(-6.0, -3.6, count // 4)  # beside the twice-drawn lane
    ego[:, 2] = rng.uniform(-np.pi, np.pi, count)
    road = rng.integers(0, 3, count)
    one_pass = lane_features(ego, lanes, road, block=lanes.packed.shape[1])
    for block in (1, 7, 64, None):
        np.testing.assert_array_equal(lane_features(ego, lanes, road, block=block), one_pass)
    assert len(np.unique(one_pass[:, 0])) > 300  # the points found many different lanes
