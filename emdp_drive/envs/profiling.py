"""What the compiled step costs and what it reads: the measurements behind ``benchmarks/``.

The compiled step (:mod:`._fused`) is private: its arrays, records and helpers change with the
code. This module is its public, documented face for whoever measures it, so that a benchmark
or a notebook reads numbers, not internals:

- :func:`compiled_available`, :func:`compiled_threads`: whether the compiled step can run here
  and on how many threads at most;
- :func:`spatial_index_stats`: a task's spatial index of the replay (cell size, rows of cells,
  memory [MiB], build time [s]), :class:`SpatialIndexStats`;
- :func:`lane_index_stats`: a road's grid of lane segments (segments, cells, cell side [m],
  memory [MiB], build time [s]), :class:`LaneIndexStats`;
- :func:`scan_counts`: what one slot's scan of the replay reads (rows of cells, vehicles
  visited, replay records, K nearest found), :class:`ScanCounts`;
- :func:`index_cell`: the cell size of the spatial index of the tasks built inside a ``with``
  block, for experiments with it (the compiled code is the same for every size).

Nothing here runs in a step: it is read once, after a task is made or stepped.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ConfigError
from ..road import LaneSegments, RoadGeometry
from . import _fused

if TYPE_CHECKING:
    from .task import DrivingTask

__all__ = [
    "LaneIndexStats",
    "ScanCounts",
    "SpatialIndexStats",
    "compiled_available",
    "compiled_threads",
    "index_cell",
    "lane_index_stats",
    "scan_counts",
    "spatial_index_stats",
]


def compiled_available() -> bool:
    """Whether the compiled step can run: numba (the ``fast`` extra) imported. Without it every
    task runs the NumPy step, with the same numbers."""
    return bool(_fused.AVAILABLE)


def compiled_threads() -> int:
    """The most threads a compiled step may use here (``NUMBA_NUM_THREADS``, by default the
    machine's cores; 1 without numba): the largest ``threads=`` a task accepts."""
    return int(_fused.threads())


@dataclass(frozen=True, slots=True)
class SpatialIndexStats:
    """A task's spatial index of the replay (each logged step's valid vehicles in a uniform
    grid, so a slot's scan visits its neighbourhood and not all N).

    Attributes:
        cell: (length along the road, height across it) [m] of the cells it was built with
            (steps with few, spread-out vehicles get larger ones).
        steps: (block, step) pairs indexed, S x T.
        strips: the most rows of cells of any step.
        mib: its memory [MiB] (grids, cell bounds, columns and positions).
        build_s: the time [s] to build it again from the task's replay (warm); NaN when not
            timed.
    """

    cell: tuple[float, float]
    steps: int
    strips: int
    mib: float
    build_s: float


def spatial_index_stats(task: DrivingTask, *, time_build: bool = True) -> SpatialIndexStats | None:
    """:class:`SpatialIndexStats` of ``task``'s spatial index, or None when it scans the replay
    whole (the NumPy step, or fewer than :data:`~._fused.INDEX_MIN_VEHICLES` columns N).

    With ``time_build`` the index is built twice more from the task's packed replay
    [S, T, N, 8] with the same cell size, the second time timed (warm: compiled, its memory
    touched); the task is not changed."""
    compiled = task.compiled
    index = None if compiled is None else compiled.spatial_index
    if compiled is None or index is None or compiled.index_cell is None:
        return None
    cell = compiled.index_cell
    build_s = math.nan
    if time_build:
        valid = compiled.scene.replay_valid
        _fused.build_index(compiled.replay, valid, cell)  # warm
        start = time.perf_counter()
        _fused.build_index(compiled.replay, valid, cell)
        build_s = time.perf_counter() - start
    shape = index.shape  # [S, T, 4] int64, _fused.Grid
    return SpatialIndexStats(
        cell=cell,
        steps=int(shape.shape[0] * shape.shape[1]),
        strips=int(shape[..., _fused.Grid.STRIPS].max(initial=0)),
        mib=sum(part.nbytes for part in index) / 2**20,
        build_s=build_s,
    )


@dataclass(frozen=True, slots=True)
class LaneIndexStats:
    """A road's grid of lane centre-line segments (square cells; the lane features' nearest
    segment is sought among the cells around the ego, not among all of a city's segments).

    Attributes:
        segments: the road's lane segments G (``road.LaneSegments``).
        cells: cells of its grid; 0 when it has none (fewer than
            :data:`~._fused.LANE_INDEX_MIN_SEGMENTS` segments, or segments too long for a grid
            to pay): then they are searched one by one.
        cell_m: the cells' side [m]; NaN without a grid.
        mib: the grid's memory [MiB].
        build_s: its build time [s] (compiled, warm).
    """

    segments: int
    cells: int
    cell_m: float
    mib: float
    build_s: float


def lane_index_stats(road: RoadGeometry) -> LaneIndexStats:
    """:class:`LaneIndexStats` of the grid a task builds over ``road``'s lane segments (built
    twice: the first call compiles, the second is timed)."""
    if not isinstance(road, RoadGeometry):
        raise ConfigError(
            f"lane_index_stats: 'road' must be a RoadGeometry (a log's .road), got "
            f"{type(road).__name__}"
        )
    lanes = LaneSegments.from_roads([road])
    _fused.build_lane_index(lanes.packed, lanes.count)  # compile (or load the cached build)
    start = time.perf_counter()
    index = _fused.build_lane_index(lanes.packed, lanes.count)
    build_s = time.perf_counter() - start
    grid = index.grid[0]  # [6] float64, _fused.LaneGrid
    cells = int(grid[_fused.LaneGrid.CELLS_X] * grid[_fused.LaneGrid.CELLS_Y])
    return LaneIndexStats(
        segments=int(lanes.count[0]),
        cells=cells,
        cell_m=1.0 / float(grid[_fused.LaneGrid.INV_CELL]) if cells else math.nan,
        mib=sum(part.nbytes for part in index) / 2**20,
        build_s=build_s,
    )


@contextmanager
def index_cell(cell: tuple[float, float]) -> Iterator[tuple[float, float]]:
    """Build the spatial index of every task made inside the ``with`` block in cells of
    ``cell`` = (length along the road, height across it) [m] instead of the default
    (:data:`~._fused.INDEX_CELL`, 8 m x 128 m); the default is back on leaving the block, even
    on an error. The cell size is data handed to the index when a task is made, so the tasks
    run the same compiled step, and stay as built after the block::

        with profiling.index_cell((8.0, 32.0)):
            narrow = DrivingTask(log, num_slots=1024, backend="numba")

    Every result is the same for any size (the index only narrows which vehicles a scan
    visits); the speed is not. The setting is the process's: tasks made meanwhile in other
    threads get it too. Raises :class:`ConfigError` unless ``cell`` is two finite sizes > 0."""
    try:
        along, across = (float(side) for side in cell)
    except (TypeError, ValueError):
        raise ConfigError(
            f"index_cell: 'cell' must be (length, height) in metres, e.g. (8.0, 128.0); got "
            f"{cell!r}"
        ) from None
    if not (math.isfinite(along) and math.isfinite(across) and along > 0 and across > 0):
        raise ConfigError(f"index_cell: the cell's sides must be finite and > 0 m, got {cell!r}")
    default = _fused.INDEX_CELL
    _fused.INDEX_CELL = (along, across)
    try:
        yield (along, across)
    finally:
        _fused.INDEX_CELL = default


@dataclass(frozen=True, slots=True)
class ScanCounts:
    """What one slot's scan of the replay reads, as the mean over the slots counted.

    Attributes:
        strips: rows of cells of the spatial index looked up (1 for a scan of all N, which
            has no index).
        visited: vehicles whose positions the scan tested (all N columns without an index).
        records: replay records read (distinct vehicles whose [8] record was read: the hint's
            K nearest, then those near enough to be tested further).
        candidates: the K nearest found (at most ``ObservationConfig.num_neighbors``).
    """

    strips: float
    visited: float
    records: float
    candidates: float


class _Counted(np.ndarray):  # type: ignore[type-arg]
    """An array that counts its scalar reads (``reads``) and the distinct places they were at
    (``lines``: the first 3 indices of a record's, or the 64-byte line of a flat int32 array)."""

    reads: int
    lines: set[Any]

    def __array_finalize__(self, obj: Any) -> None:
        self.reads = 0
        self.lines = set()

    def __getitem__(self, item: Any) -> Any:
        if isinstance(item, tuple) and all(isinstance(i, int | np.integer) for i in item):
            self.reads += 1
            self.lines.add(tuple(int(i) for i in item[:3]))
            return np.ndarray.__getitem__(self.view(np.ndarray), item)
        if isinstance(item, int | np.integer):
            self.reads += 1
            self.lines.add(int(item) // 16)  # int32 cell bounds: 16 to a 64-byte line
            return np.ndarray.__getitem__(self.view(np.ndarray), item)
        return np.ndarray.__getitem__(self, item)


def _python(function: Any) -> Any:
    """The Python function behind a numba dispatcher (itself without numba)."""
    return getattr(function, "py_func", function)


def scan_counts(task: DrivingTask, slots: int = 200, steps: int = 20, seed: int = 0) -> ScanCounts:
    """:class:`ScanCounts` of the next scan of ``task``'s first ``slots`` slots (at most B),
    after ``steps`` steps of uniformly random actions (seeded by ``seed``; finished slots reset)
    from a fresh reset of every slot: the task is reset and stepped.

    Each slot's scan is the compiled step's own code run once more in Python, on arrays that
    count their reads, from the slot's state and its K nearest of the last step (the scan's
    hint); the compiled step runs the same code, so these are its counts. Needs the compiled
    step (``backend="numba"``); slow (Python), so a few hundred slots at most."""
    compiled = task.compiled
    if compiled is None:
        raise ConfigError(
            "scan_counts: the task runs the NumPy step; build it with backend='numba'"
        )
    if int(slots) < 1:
        raise ConfigError(f"scan_counts: 'slots' must be >= 1, got {slots}")
    rng = np.random.default_rng(seed)
    task.reset()
    for _ in range(int(steps)):
        actions = rng.uniform(-1, 1, (task.num_slots, 2))
        _reward, terminated, truncated, _ = task.step(task.physical_action(actions))
        task.reset(terminated | truncated)
    scene, sim = compiled.scene, task.sim
    terms = scene.terms
    indexed = terms[_fused.Term.INDEX_ON] > 0.5
    prox_on = terms[_fused.Term.PROX_ON] > 0.5
    scan = _python(_fused._scan_vehicles)
    count = min(int(slots), task.num_slots)
    totals = np.zeros(4)  # strips, visited, records, candidates
    # the scan's helpers that are handed a counting array run in Python too (numba takes no
    # ndarray subclass); the module's own is back afterwards, even on an error
    helpers = {name: getattr(_fused, name) for name in ("_leader_pair", "_strip_cells")}
    for name, helper in helpers.items():
        setattr(_fused, name, _python(helper))
    try:
        for b in range(count):
            e, t = int(sim.episode[b]), int(sim.step_index[b])
            row, col = int(scene.source[e]), int(scene.offset[e] + t)
            own = int(scene.self_index[e])
            ego = sim.responsive  # [B, 4] x [m], y [m], heading [rad], speed [m/s]
            replay = scene.replay.view(_Counted)
            bounds = scene.index_bounds.view(_Counted)
            column = scene.index_column.view(_Counted)
            scratch = np.zeros_like(scene.scratch_dist[:1])
            offset, _segment, band = _fused._lane_context(
                b, ego, terms, scene.lanes, scene.lane_count, int(scene.episode_road[e]),
                scene.lane_grid, scene.lane_cells,
            )  # fmt: skip
            near = scene.near_index.copy()  # [B, K] the hint: each slot's last K nearest
            heading = float(ego[b, 2])
            length, width = (float(side) for side in scene.ego_size[e])
            scan(
                b, float(ego[b, 0]), float(ego[b, 1]), math.cos(heading), math.sin(heading),
                length, width, float(ego[b, 3]), replay, scene.replay_valid, terms, near,
                scratch, np.zeros_like(scratch, np.int64), np.zeros((1, 16)), row, col, own,
                prox_on, offset, band, scene.index_grid, scene.index_shape, bounds, column,
                scene.index_position,
            )  # fmt: skip
            totals += (
                bounds.reads / 2 if indexed else 1,
                column.reads if indexed else scene.replay.shape[2],
                len(replay.lines),
                float((near[b] >= 0).sum()),
            )
    finally:
        for name, helper in helpers.items():
            setattr(_fused, name, helper)
    strips, visited, records, candidates = (float(value) / count for value in totals)
    return ScanCounts(strips, visited, records, candidates)
