"""The compiled driving step: kernel, replay, reward, termination and observation in one loop.

This is the fast path of :class:`emdp_drive.envs.task.DrivingTask` for its built-in terms
(:class:`~emdp_drive.core.LogDistance`, :class:`~emdp_drive.shaping.ProximityCost`,
:class:`~emdp_drive.shaping.CollisionTermination`,
:class:`~emdp_drive.shaping.DivergenceTermination`). It computes exactly what the NumPy path
computes (the tests compare them to 1e-6) but in one loop over slots with no temporaries:
per slot one scan of the replayed vehicles (:func:`_scan_vehicles`: collision, proximity, the
leader bands and the candidates for the K nearest) and a small ranking. On replays of at least
:data:`INDEX_MIN_VEHICLES` columns the scan goes through a spatial index built once per task
(:data:`SpatialIndex`: each logged step's valid vehicles in a uniform grid), so it visits the
vehicles near the ego, not all N; with the same numbers as the plain scan over all N. The
per-step kernels are built without numba's reference counting (they allocate nothing), and
the step starts the first loads of the slots 3 to 12 places ahead before it steps a slot
(:func:`_prefetch_slot`, :func:`_prefetch_cells`): hints that change no result. It needs
numba; :data:`AVAILABLE` says whether it imported.
"""

from __future__ import annotations

import math
import os
import types
from collections import namedtuple
from enum import IntEnum

import numpy as np

from ..fields import (
    FLAG_COLLIDED,
    FLAG_DIVERGED,
    FLAG_TERMINATED,
    FLAG_TRUNCATED,
    REPLAY_COS,
    REPLAY_HEADING,
    REPLAY_LENGTH,
    REPLAY_SIN,
    REPLAY_SPEED,
    REPLAY_WIDTH,
    REPLAY_X,
    REPLAY_Y,
    REWARD_LOG,
    REWARD_PENALTY,
    REWARD_PROXIMITY,
    STATE_HEADING,
    STATE_SPEED,
    STATE_X,
    STATE_Y,
)
from . import reactive as _reactive

try:  # numba is an optional extra ("fast"); the NumPy path gives the same numbers without it
    import numba

    AVAILABLE = True
    _prange = numba.prange
except ImportError:  # pragma: no cover - exercised only on machines without numba
    numba = None
    AVAILABLE = False
    _prange = range

__all__ = [
    "AVAILABLE",
    "INDEX_CELL",
    "INDEX_MIN_VEHICLES",
    "LANE_INDEX_MIN_SEGMENTS",
    "PARAM",
    "TERM",
    "Grid",
    "LaneGrid",
    "LaneIndex",
    "Param",
    "Scene",
    "SpatialIndex",
    "Term",
    "build_index",
    "build_lane_index",
    "empty_index",
    "fused_observe",
    "fused_reset",
    "fused_step",
    "scale_actions",
]


# error_model="numpy": divisions need no Python ZeroDivisionError checks (no divisor here can be
# 0: scales are validated > 0 and max(safe, 1e-6) guards the headway ratio)
_jit = {"cache": True, "error_model": "numpy"}
# the per-step kernels allocate nothing, so they are built without numba's reference counting:
# with it, every array handed to a helper or read from the Scene record cost an atomic increment
# and decrement per slot, 40 % of the step at N = 32 (benchmarks/README.md)
_hot = {**_jit, "_nrt": False}


def _inline(function):
    """``function`` compiled to be inlined where a compiled function calls it (numba inlines
    it in its IR: no call; ``py_func`` is the Python function); as it is without numba. The
    entry points and the helpers compiled on their own are built at the end of the module."""
    return numba.njit(inline="always", **_jit)(function) if AVAILABLE else function


class Param(IntEnum):
    """Slots of the float64 kernel-parameter vector (``ego_kernel.BicycleParams``)."""

    LF = 0
    LR = 1
    MAX_STEER = 2
    MAX_ACCEL = 3
    MAX_BRAKE = 4
    VMIN = 5
    VMAX = 6
    DT = 7


class Term(IntEnum):
    """Slots of the float64 term vector: reward/termination terms and the observation layout.

    The compiled functions index it by these names only (numba reads IntEnum members as
    constants), so a new entry is one line here and one where ``DrivingTask`` fills it."""

    LOG_WX = 0  # LogDistance weights (x, y, heading, speed) and scale
    LOG_WY = 1
    LOG_WH = 2
    LOG_WV = 3
    LOG_SCALE = 4
    PROX_ON = 5  # ProximityCost
    PROX_MIN_GAP = 6
    PROX_HEADWAY = 7
    PROX_MIN_LAT = 8
    PROX_LAT_MARGIN = 9
    PROX_WEIGHT = 10
    DIV_MAX = 11  # DivergenceTermination distance [m]
    K = 12  # ObservationConfig
    MAX_RANGE = 13
    POS_SCALE = 14
    SPEED_SCALE = 15
    SIZE_SCALE = 16
    LOG_ON = 17  # which terms are enabled
    COLLISION_ON = 18
    DIVERGENCE_ON = 19
    PENALTY_ON = 20  # unused: the penalty is StitchedSim.termination_penalty, after the step
    LANE_ON = 21  # observation groups and where they start in the vector
    OTHER_MAX_LENGTH = 22  # the log's largest replayed box [m]
    OTHER_MAX_WIDTH = 23
    LEADER_ON = 24
    LEADER_BASE = 25
    LANE_BASE = 26
    LANE_WIDTH = 27  # lane width [m] of the leader bands when the road is unknown
    INDEX_ON = 28  # scan the replay through its spatial index (Scene.index_*), not all N


PARAM = {member.name.lower(): int(member) for member in Param}
TERM = {member.name.lower(): int(member) for member in Term}

_TWO_PI = 2.0 * math.pi


@_inline
def _wrap(angle: float) -> float:
    """Angle [rad] into [-pi, pi) by one floor (cheaper than the floating-point modulo)."""
    return angle - _TWO_PI * math.floor((angle + math.pi) / _TWO_PI)


@_inline
def _overlap(
    dx: float, dy: float, c1: float, s1: float, hl1: float, hw1: float,
    c2: float, s2: float, hl2: float, hw2: float,
) -> bool:  # fmt: skip
    cos_rel = abs(c1 * c2 + s1 * s2)
    sin_rel = abs(s1 * c2 - c1 * s2)
    if abs(dx * c1 + dy * s1) >= hl1 + hl2 * cos_rel + hw2 * sin_rel:
        return False
    if abs(-dx * s1 + dy * c1) >= hw1 + hl2 * sin_rel + hw2 * cos_rel:
        return False
    if abs(dx * c2 + dy * s2) >= hl2 + hl1 * cos_rel + hw1 * sin_rel:
        return False
    return not abs(-dx * s2 + dy * c2) >= hw2 + hl1 * sin_rel + hw1 * cos_rel


Scene = namedtuple(
    "Scene",
    [
        "source",  # [E] int64 replay block of each episode
        "offset",  # [E] int64 its first step in that block
        "self_index",  # [E] int64 the ego's own column in the block (-1 for none)
        "ego_size",  # [E, 2] float64 ego (length, width) [m]
        "replay",  # [S, T, N, 8] float64 packed replay (channels fields.REPLAY_CHANNELS)
        "replay_valid",  # [S, T, N] bool
        "terms",  # [len(Term)] float64
        "obs",  # [B, F] float32 observation buffer
        "collided",  # [B] bool the ego overlaps a replayed box now
        "near_index",  # [B, K] int64 each slot's K nearest (also the next scan's hint)
        "scratch_dist",  # [B or 1, N] float64 work space
        "scratch_index",  # [B or 1, N] int64 work space
        "scratch_leader",  # [B or 1, 16] float64 work space: leader bands, the index's box
        "leader_hint",  # [B, 3] int64 each slot's band leaders at its last step (-1: none)
        "lanes",  # [R, G, 8] float64 road.LaneSegments.packed
        "lane_count",  # [R] int64 segments per road
        "episode_road",  # [E] int64 road of each episode
        # the replay's spatial index (SpatialIndex, build_index; a [1, 1, 1] stub when off)
        "index_grid",  # [S, T, 4] float64
        "index_shape",  # [S, T, 4] int64
        "index_bounds",  # [M] int32
        "index_column",  # [S, T, N] int32
        "index_position",  # [S, T, N, 2] float64 [m]
        # the lane segments' grid (LaneIndex, build_lane_index; roads without one: CELLS_X = 0)
        "lane_grid",  # [R, 6] float64
        "lane_cells",  # [M] int32
        # reactive replay (envs/reactive.py; stubs with reactive_params[RParam.ON] = 0 when off)
        "reactive_params",  # [len(RParam)] float64
        "reactive_column",  # [B, M] int64 each place's column, -1 free
        "reactive_time",  # [B, M] float64 its replay time [steps]
        "reactive_speed",  # [B, M] float64 its speed [m/s]
        "reactive_work",  # [B, M, 10] float64 the reactive kernels' work space
        "overlay",  # [B or 1, 1, N, 8] float64 a slot's replay row with the displaced poses
        "overlay_valid",  # [B or 1, 1, N] bool
        "terms_plain",  # [len(Term)] float64 ``terms`` with INDEX_ON = 0 (to scan an overlay)
    ],
)
"""What the compiled step, observe and reset read besides the slots' state: named, so no call
site depends on an argument's position (:class:`~emdp_drive.envs.fused_backend.FusedBackend`
builds it)."""


class Grid(IntEnum):
    """Slots of the index's per-step records: ``SpatialIndex.grid`` [S, T, 4] float64 and
    ``SpatialIndex.shape`` [S, T, 4] int64 (one cache line each per slot and step)."""

    ORIGIN_U = 0  # grid: the smallest u of a valid vehicle [m]
    ORIGIN_V = 1  # the smallest v [m]
    INV_CELL_U = 2  # 1 / the cells' length along u [1/m]
    INV_CELL_V = 3  # 1 / their height along v (a row's) [1/m]
    AXIS = 0  # shape: 0: (u, v) = (x, y); 1: (u, v) = (y, x)
    CELLS_U = 1  # cells along u
    STRIPS = 2  # rows of cells along v (0: no valid vehicle)
    FIRST = 3  # where the step's cell bounds start in ``bounds``


SpatialIndex = namedtuple(
    "SpatialIndex",
    [
        "grid",  # [S, T, 4] float64 (Grid.ORIGIN_U, ORIGIN_V, INV_CELL_U, INV_CELL_V)
        "shape",  # [S, T, 4] int64 (Grid.AXIS, CELLS_U, STRIPS, FIRST)
        "bounds",  # [M] int32 each cell's first position in ``column``, then the end
        "column",  # [S, T, N] int32 the valid vehicles' columns by cell; -1 after the last
        "position",  # [S, T, N, 2] float64 their (x, y) [m], a copy of the replay's; inf after
    ],
)
"""The replay's vehicles of every (block, step) sorted into a uniform grid once when a task is
made (:func:`build_index`, CSR style), so a slot's scan visits only the cells that can hold a
vehicle within its reach, not all N. For block s, step t: u is the coordinate along the step's
longer extent (x when ``shape[s, t, AXIS]`` is 0, else y) and v the other; a valid vehicle is in
cell ``(j, i) = (floor((v - ORIGIN_V) * INV_CELL_V), floor((u - ORIGIN_U) * INV_CELL_U))`` of
``STRIPS`` x ``CELLS_U``, and the cells, row by row (j, then i), hold the positions
``bounds[FIRST + j * CELLS_U + i]`` to ``bounds[FIRST + j * CELLS_U + i + 1]`` of
``column[s, t]`` and ``position[s, t]`` (within a cell by column). A row of cells is one run
of positions, so a scan reads the positions of the vehicles it visits in order, and a vehicle's
record in the replay only when it is near enough to be tested further."""

INDEX_MIN_VEHICLES = 32
"""Replays with fewer columns N than this are scanned whole (no index is built): with a few
dozen vehicles the plain scan costs about what the indexed one does (N = 33 in
``benchmarks/bench_step.py --sweep``), and the index would only take memory."""

INDEX_CELL = (8.0, 128.0)
"""(length along u, height along v) [m] of the index's cells (larger in sparse steps,
:func:`build_index`): a scan looks up each row of cells it crosses once, and reads the
vehicles of a row's cells in one run, so tall rows cost fewer look-ups than they add reads.
Against 32 m rows, 128 m made the step 13-15 % faster on a 12-lane road (N = 2,052) and on the
SUMO city, and changed nothing on 3 and 8 lanes (``benchmarks/README.md``, third pass)."""

_SLACK = 1e-6
"""Margin [m] by which the index's windows are widened: a rounding in a window's bound never
drops a vehicle the plain scan would see (map coordinates to 1e6 m round by 1e-10 m)."""


def _build_index(replay, replay_valid, cell_u, cell_v, grid, shape):
    """Fill ``grid`` and ``shape`` of :data:`SpatialIndex`; return (bounds, column, position)."""
    blocks, steps, num = replay_valid.shape
    total = 0
    for s in range(blocks):
        for t in range(steps):
            x_lo, x_hi, y_lo, y_hi, m = math.inf, -math.inf, math.inf, -math.inf, 0
            for n in range(num):
                if replay_valid[s, t, n]:
                    x_lo = min(x_lo, replay[s, t, n, REPLAY_X])
                    x_hi = max(x_hi, replay[s, t, n, REPLAY_X])
                    y_lo = min(y_lo, replay[s, t, n, REPLAY_Y])
                    y_hi = max(y_hi, replay[s, t, n, REPLAY_Y])
                    m += 1
            shape[s, t, Grid.FIRST] = total
            if m == 0:
                shape[s, t, Grid.STRIPS] = 0
                shape[s, t, Grid.CELLS_U] = 0
                total += 1
                continue
            axis = 1 if y_hi - y_lo > x_hi - x_lo else 0
            u_lo, u_hi = (x_lo, x_hi) if axis == 0 else (y_lo, y_hi)
            v_lo, v_hi = (y_lo, y_hi) if axis == 0 else (x_lo, x_hi)
            # at most about 2 m cells: a sparse step gets larger ones (memory stays O(N)); the
            # counts come from the formula every cell is found by (monotone in u and v)
            scale = 1.0
            while True:
                inv_u, inv_v = 1.0 / (cell_u * scale), 1.0 / (cell_v * scale)
                cells_u = np.int64(math.floor((u_hi - u_lo) * inv_u)) + 1
                strips = np.int64(math.floor((v_hi - v_lo) * inv_v)) + 1
                if cells_u * strips <= 2 * m + 16:
                    break
                scale *= 1.25
            grid[s, t, Grid.ORIGIN_U], grid[s, t, Grid.ORIGIN_V] = u_lo, v_lo
            grid[s, t, Grid.INV_CELL_U], grid[s, t, Grid.INV_CELL_V] = inv_u, inv_v
            shape[s, t, Grid.AXIS] = axis
            shape[s, t, Grid.CELLS_U], shape[s, t, Grid.STRIPS] = cells_u, strips
            total += cells_u * strips + 1
    bounds = np.zeros(total, np.int32)
    column = np.full((blocks, steps, num), -1, np.int32)
    position = np.full((blocks, steps, num, 2), math.inf)
    cell_of = np.empty(num, np.int64)
    for s in range(blocks):
        for t in range(steps):
            cells = shape[s, t, Grid.CELLS_U] * shape[s, t, Grid.STRIPS]
            if cells == 0:
                continue
            axis, cells_u = shape[s, t, Grid.AXIS], shape[s, t, Grid.CELLS_U]
            u0, v0 = grid[s, t, Grid.ORIGIN_U], grid[s, t, Grid.ORIGIN_V]
            inv_u, inv_v = grid[s, t, Grid.INV_CELL_U], grid[s, t, Grid.INV_CELL_V]
            base = shape[s, t, Grid.FIRST]
            u_channel = REPLAY_Y if axis == 1 else REPLAY_X  # Grid.AXIS: 0 along x, 1 along y
            v_channel = REPLAY_X if axis == 1 else REPLAY_Y
            for n in range(num):  # counting sort by cell, stable: by column within a cell
                if replay_valid[s, t, n]:
                    i = np.int64(math.floor((replay[s, t, n, u_channel] - u0) * inv_u))
                    j = np.int64(math.floor((replay[s, t, n, v_channel] - v0) * inv_v))
                    cell_of[n] = j * cells_u + i
                    bounds[base + cell_of[n] + 1] += 1
            for c in range(cells):
                bounds[base + c + 1] += bounds[base + c]
            for n in range(num):
                if replay_valid[s, t, n]:
                    c = base + cell_of[n]
                    column[s, t, bounds[c]] = n
                    position[s, t, bounds[c], 0] = replay[s, t, n, REPLAY_X]
                    position[s, t, bounds[c], 1] = replay[s, t, n, REPLAY_Y]
                    bounds[c] += 1
            for c in range(cells, 0, -1):  # the fill moved each start to the next one's
                bounds[base + c] = bounds[base + c - 1]
            bounds[base] = 0
    return bounds, column, position


def build_index(replay, replay_valid, cell=INDEX_CELL):
    """:data:`SpatialIndex` of the packed replay ``replay`` [S, T, N, 8] with mask
    ``replay_valid`` [S, T, N] in cells of ``cell`` = (length along u, height along v) [m]
    (larger in sparse steps, so a step has at most about twice as many cells as vehicles)."""
    blocks, steps = replay_valid.shape[:2]
    grid = np.zeros((blocks, steps, 4))
    shape = np.zeros((blocks, steps, 4), np.int64)
    cell_u, cell_v = (float(side) for side in cell)
    bounds, column, position = _build_index(replay, replay_valid, cell_u, cell_v, grid, shape)
    return SpatialIndex(grid, shape, bounds, column, position)


def empty_index():
    """A stub :data:`SpatialIndex` for scenes scanned without one (``Term.INDEX_ON`` = 0)."""
    return SpatialIndex(
        np.ones((1, 1, 4)),
        np.zeros((1, 1, 4), np.int64),
        np.zeros(1, np.int32),
        np.full((1, 1, 1), -1, np.int32),
        np.full((1, 1, 1, 2), math.inf),
    )


class LaneGrid(IntEnum):
    """Columns of :data:`LaneIndex`'s per-road record ``grid`` [R, 6] float64 (the counts and
    the start are whole numbers, exact in float64)."""

    ORIGIN_X = 0  # the smallest x of the road's segments [m]
    ORIGIN_Y = 1  # the smallest y [m]
    INV_CELL = 2  # 1 / the square cells' side [1/m]
    CELLS_X = 3  # cells along x (0: no grid, the road's segments are searched one by one)
    CELLS_Y = 4  # cells along y
    FIRST = 5  # where the road's cell bounds start in ``cells``


LaneIndex = namedtuple(
    "LaneIndex",
    [
        "grid",  # [R, 6] float64 (LaneGrid)
        "cells",  # [M] int32 per road: its cells' bounds (row by row), then their segments
    ],
)
"""Each road's lane centre-line segments in a uniform grid of square cells (CSR style, built
once per task by :func:`build_lane_index`), so the lane group's nearest segment is found among
the few cells around the ego and not among all G segments of the road (a SUMO city has
thousands). A segment is listed, in segment order, in every cell its bounding box touches: for
road r, cell (j, i) of ``CELLS_Y`` x ``CELLS_X`` (i = floor((x - ORIGIN_X) * INV_CELL), j
likewise in y) lists the segments ``cells[cells[c]:cells[c + 1]]``, c = ``FIRST + j * CELLS_X +
i``. Roads of fewer than :data:`LANE_INDEX_MIN_SEGMENTS` segments get no grid."""

LANE_INDEX_MIN_SEGMENTS = 64
"""Roads with fewer lane segments than this are searched one segment at a time: a highway's
few long segments would fill every cell of a grid."""


@_inline
def _lane_box_cells(lanes, r, g, x0, y0, inv, nx, ny):
    """(first i, last i, first j, last j) of the cells that segment g of road r's bounding box
    touches, widened by :data:`_SLACK` [m] and clipped to the grid."""
    ax, ay = lanes[r, g, 0], lanes[r, g, 1]
    bx, by = ax + lanes[r, g, 2], ay + lanes[r, g, 3]
    i_lo = np.int64(math.floor((min(ax, bx) - _SLACK - x0) * inv))
    i_hi = np.int64(math.floor((max(ax, bx) + _SLACK - x0) * inv))
    j_lo = np.int64(math.floor((min(ay, by) - _SLACK - y0) * inv))
    j_hi = np.int64(math.floor((max(ay, by) + _SLACK - y0) * inv))
    i_lo, i_hi = max(i_lo, np.int64(0)), min(i_hi, nx - 1)
    j_lo, j_hi = max(j_lo, np.int64(0)), min(j_hi, ny - 1)
    return i_lo, i_hi, j_lo, j_hi


def _build_lane_index(lanes, lane_count, min_segments, grid):
    """Fill ``grid`` [R, 6] of :data:`LaneIndex` and return its ``cells``."""
    roads = lanes.shape[0]
    sizes = np.zeros(roads, np.int64)  # int32 entries each road needs (0: no grid)
    for r in range(roads):
        count = lane_count[r]
        grid[r, LaneGrid.CELLS_X] = 0.0
        if count < min_segments:
            continue
        x_lo, x_hi, y_lo, y_hi = math.inf, -math.inf, math.inf, -math.inf
        for g in range(count):
            for end in range(2):  # the segment's start and end points
                px = lanes[r, g, 0] + end * lanes[r, g, 2]
                py = lanes[r, g, 1] + end * lanes[r, g, 3]
                x_lo, x_hi = min(x_lo, px), max(x_hi, px)
                y_lo, y_hi = min(y_lo, py), max(y_hi, py)
        if not (math.isfinite(x_hi - x_lo) and math.isfinite(y_hi - y_lo)):
            continue
        side = 1.0  # [m], larger until the road has at most about 2 cells per segment
        while True:
            nx = np.int64(math.floor((x_hi - x_lo) / side)) + 1
            ny = np.int64(math.floor((y_hi - y_lo) / side)) + 1
            if nx * ny <= 2 * count + 16:
                break
            side *= 1.25
        inv = 1.0 / side
        entries = 0
        for g in range(count):
            i_lo, i_hi, j_lo, j_hi = _lane_box_cells(lanes, r, g, x_lo, y_lo, inv, nx, ny)
            entries += (i_hi - i_lo + 1) * (j_hi - j_lo + 1)
        if entries > 32 * count:  # long diagonal segments: the grid would not pay
            continue
        grid[r, LaneGrid.ORIGIN_X], grid[r, LaneGrid.ORIGIN_Y] = x_lo, y_lo
        grid[r, LaneGrid.INV_CELL] = inv
        grid[r, LaneGrid.CELLS_X], grid[r, LaneGrid.CELLS_Y] = nx, ny
        sizes[r] = nx * ny + 1 + entries
    cells = np.zeros(max(sizes.sum(), 1), np.int32)
    first = 0
    for r in range(roads):
        if sizes[r] == 0:
            continue
        grid[r, LaneGrid.FIRST] = first
        nx, ny = np.int64(grid[r, LaneGrid.CELLS_X]), np.int64(grid[r, LaneGrid.CELLS_Y])
        x_lo, y_lo = grid[r, LaneGrid.ORIGIN_X], grid[r, LaneGrid.ORIGIN_Y]
        inv = grid[r, LaneGrid.INV_CELL]
        # counting sort: entries per cell, then each cell's start, then the segments in order
        for g in range(lane_count[r]):
            i_lo, i_hi, j_lo, j_hi = _lane_box_cells(lanes, r, g, x_lo, y_lo, inv, nx, ny)
            for j in range(j_lo, j_hi + 1):
                for i in range(i_lo, i_hi + 1):
                    cells[first + j * nx + i + 1] += 1
        cells[first] += first + nx * ny + 1
        for c in range(nx * ny):
            cells[first + c + 1] += cells[first + c]
        for g in range(lane_count[r]):
            i_lo, i_hi, j_lo, j_hi = _lane_box_cells(lanes, r, g, x_lo, y_lo, inv, nx, ny)
            for j in range(j_lo, j_hi + 1):
                for i in range(i_lo, i_hi + 1):
                    c = first + j * nx + i
                    cells[cells[c]] = g
                    cells[c] += 1
        for c in range(nx * ny, 0, -1):  # the fill moved each start to the next one's
            cells[first + c] = cells[first + c - 1]
        cells[first] = first + nx * ny + 1
        first += sizes[r]
    return cells


def build_lane_index(lanes, lane_count, min_segments=None):
    """:data:`LaneIndex` of the packed lane segments ``lanes`` [R, G, 8] (``road.LaneSegments``)
    with ``lane_count`` [R] segments per road; roads of fewer than ``min_segments`` (default
    :data:`LANE_INDEX_MIN_SEGMENTS`) segments get none."""
    least = LANE_INDEX_MIN_SEGMENTS if min_segments is None else int(min_segments)
    grid = np.zeros((lanes.shape[0], 6))
    counts = np.ascontiguousarray(lane_count, np.int64)
    cells = _build_lane_index(np.ascontiguousarray(lanes, np.float64), counts, least, grid)
    return LaneIndex(grid, cells)


@_inline
def _grid_header(index_grid, index_shape, row, col, x, y):
    """The index's record of replay row (row, col) and the point (x, y) [m] in its (u, v)
    frame: (axis, cells along u, first cell bound, origin u, origin v, 1 / cell length,
    1 / row height, u, v); see :data:`SpatialIndex`."""
    axis, cells_u = index_shape[row, col, Grid.AXIS], index_shape[row, col, Grid.CELLS_U]
    base = index_shape[row, col, Grid.FIRST]
    u0, v0 = index_grid[row, col, Grid.ORIGIN_U], index_grid[row, col, Grid.ORIGIN_V]
    inv_u = index_grid[row, col, Grid.INV_CELL_U]
    inv_v = index_grid[row, col, Grid.INV_CELL_V]
    eu, ev = (x, y) if axis == 0 else (y, x)
    return axis, cells_u, base, u0, v0, inv_u, inv_v, eu, ev


@_inline
def _strip_window(j, eu, ev, reach_sq, box_u_lo, box_u_hi, box_v_lo, box_v_hi, v0, inv):
    """(lowest u, highest u) [m] of the vehicles of cell row j (rows from ``v0`` [m], cells
    ``1 / inv`` [m]) that can be within ``sqrt(reach_sq)`` [m] of (eu, ev) or inside the box
    [box_u_lo, box_u_hi] x [box_v_lo, box_v_hi] [m] (none: lo > hi); empty: lowest > highest."""
    lo, hi = math.inf, -math.inf
    v_lo = v0 + j / inv - _SLACK  # the row's v extent, widened for rounding
    v_hi = v0 + (j + 1) / inv + _SLACK
    gap = max(v_lo - ev, ev - v_hi, 0.0)
    if gap * gap <= reach_sq:
        half = math.sqrt(reach_sq - gap * gap) + _SLACK
        lo, hi = eu - half, eu + half
    if box_v_lo <= v_hi and box_v_hi >= v_lo:
        lo, hi = min(lo, box_u_lo), max(hi, box_u_hi)
    return lo, hi


@_inline
def _box_extent(x, y, cos_h, sin_h, axis, a_lo, a_hi, l_lo, l_hi):
    """(u_lo, u_hi, v_lo, v_hi) [m]: the axis-aligned box around the ego-frame rectangle along
    [a_lo, a_hi] x lateral [l_lo, l_hi] [m] of an ego at (x, y) [m] with heading cos/sin, u/v
    by ``axis``, widened for rounding (an empty rectangle, lo > hi: an empty box). The world
    coordinates are linear in (along, lateral), so each extent is the sum of the extents of its
    two terms: the corners' without visiting them."""
    if a_lo > a_hi or l_lo > l_hi:
        return math.inf, -math.inf, math.inf, -math.inf
    ac_lo, ac_hi = min(a_lo * cos_h, a_hi * cos_h), max(a_lo * cos_h, a_hi * cos_h)
    as_lo, as_hi = min(a_lo * sin_h, a_hi * sin_h), max(a_lo * sin_h, a_hi * sin_h)
    ls_lo, ls_hi = min(-l_lo * sin_h, -l_hi * sin_h), max(-l_lo * sin_h, -l_hi * sin_h)
    lc_lo, lc_hi = min(l_lo * cos_h, l_hi * cos_h), max(l_lo * cos_h, l_hi * cos_h)
    x_lo, x_hi = x + (ac_lo + ls_lo) - _SLACK, x + (ac_hi + ls_hi) + _SLACK
    y_lo, y_hi = y + (as_lo + lc_lo) - _SLACK, y + (as_hi + lc_hi) + _SLACK
    if axis == 0:
        return x_lo, x_hi, y_lo, y_hi
    return y_lo, y_hi, x_lo, x_hi


@_inline
def _cell_range(lo, hi, origin, inv, top):
    """(first, last) cell along one axis holding a coordinate in [lo, hi] [m] (by the index's
    own formula, clipped to 0..top); empty: first > last."""
    first = min(max(math.floor((lo - origin) * inv), 0.0), top + 1.0)
    last = min(max(math.floor((hi - origin) * inv), -1.0), top)
    return np.int64(first), np.int64(last)


@_inline
def _strip_cells(
    strip, index_bounds, base, cells_u, u0, inv_u, eu, ev, reach_sq, box_u_lo, box_u_hi,
    box_v_lo, box_v_hi, v0, inv_v,
):  # fmt: skip
    """The positions [start, stop) of the index's run over the cells of row ``strip`` that
    :func:`_strip_window` keeps (the record's ``base`` and ``cells_u`` from
    :func:`_grid_header`); start = stop when it keeps none."""
    u_lo, u_hi = _strip_window(
        strip, eu, ev, reach_sq, box_u_lo, box_u_hi, box_v_lo, box_v_hi, v0, inv_v
    )
    first, last = _cell_range(u_lo, u_hi, u0, inv_u, np.float64(cells_u - 1))
    if first > last:
        return np.int64(0), np.int64(0)
    cells = base + strip * cells_u
    return np.int64(index_bounds[cells + first]), np.int64(index_bounds[cells + last + 1])


@_inline
def _scan_vehicles(
    b, x, y, cos_h, sin_h, length, width, speed, replay, replay_valid, terms, near_index,
    scratch_dist, scratch_index, leader, row, col, own, prox_on, lat_ref, band,
    index_grid, index_shape, index_bounds, index_column, index_position,
):  # fmt: skip
    """Slot b's pass over the vehicles of replay row ``replay[row, col]`` (column ``own``,
    the ego's, hidden; -1 for none) for an ego at (x [m], y [m]) with heading cos/sin, box
    length x width [m] and speed [m/s]. Returns (collided, worst, count): whether the ego's box
    overlaps a replayed one (SAT, App. D), the worst proximity cost in [0, 1]
    (``shaping.ProximityCost``, only with ``prox_on``; else 0) and how many of the K nearest
    within max_range it wrote to ``near_index[b]`` (sorted by squared distance, ties by column;
    -1 after the last).

    With the leader group on, it also writes the nearest vehicle ahead in the ego's lane band
    and the bands left and right of it (``env.leader_features``: bands of width ``band`` [m]
    centred ``lat_ref`` [m] right of the ego) to the slot's ``scratch_leader`` row as (gap,
    closing speed) pairs in columns 0-5, gap = inf when there is none.

    ``near_index[b]`` on entry is a hint: distinct columns (or -1), the slot's previous K
    nearest. Their current distances bound the K-th nearest one, so only vehicles within that
    bound are ranked; any hint gives the same result, a good one just fewer candidates.

    With ``Term.INDEX_ON`` the pass visits, through the :data:`SpatialIndex` (``index_*``),
    only the vehicles that can matter: those within the larger of the hint's bound and the
    near radius (below) and those in the box around the ego-frame rectangle that holds the
    bands ahead (leader group) and the proximity regions (:func:`_box_extent`). Every test on a vehicle is the same as in the plain pass
    over all N and every tie is broken by column, so both give the same numbers."""
    k = int(terms[Term.K])
    num = replay.shape[2]
    # the work-space row: one per slot (parallel) or one shared (serial); int64 either way
    w = np.int64(b) if scratch_dist.shape[0] > 1 else np.int64(0)
    max_range = terms[Term.MAX_RANGE]
    range_sq = max_range * max_range
    bound = range_sq
    if k > 0:
        hinted = 0.0
        for j in range(k):
            n = near_index[b, j]
            if n < 0 or n == own or not replay_valid[row, col, n]:
                hinted = math.inf
                break
            dx = replay[row, col, n, REPLAY_X] - x
            dy = replay[row, col, n, REPLAY_Y] - y
            hinted = max(hinted, dx * dx + dy * dy)
        bound = min(bound, hinted)
    else:
        bound = -1.0  # no candidates
    leader_on = terms[Term.LEADER_ON] > 0.5
    # the nearest centre ahead in each band (ego lane, left, right) is tracked in the slot's
    # work row: distance ahead [m] in columns 6-8, its column in 9-11 (kept in memory, not in
    # scalars, which numba's parallel build mishandled)
    if leader_on:
        for j in range(3):
            leader[w, 6 + j] = math.inf
            leader[w, 9 + j] = -1.0
    min_gap, headway = terms[Term.PROX_MIN_GAP], terms[Term.PROX_HEADWAY]
    min_lat, lat_margin = terms[Term.PROX_MIN_LAT], terms[Term.PROX_LAT_MARGIN]
    other_length, other_width = terms[Term.OTHER_MAX_LENGTH], terms[Term.OTHER_MAX_WIDTH]
    safe = min_gap + headway * max(speed, 0.0)
    ego_reach = 0.5 * math.sqrt(length * length + width * width)
    half_length, half_width = length / 2, width / 2
    # where a replayed vehicle's centre (at most other_length x other_width) must be to touch
    # the ego's box (within near_sq) or to cost proximity (ahead in the ego's corridor closer
    # than the safe gap, or beside it closer than min_lat; elsewhere it adds a gap the cost
    # clips to 0); far_sq bounds both, so most vehicles are passed over on their distance
    pair_len, pair_wid = (length + other_length) / 2, (width + other_width) / 2
    near_sq = ego_reach + 0.5 * (other_length + other_width)
    near_sq *= near_sq
    side_on = prox_on and min_lat > 0
    corridor = pair_wid + lat_margin
    far_sq = near_sq
    if prox_on:
        front = (safe + pair_len) ** 2 + corridor**2
        side = pair_len**2 + (pair_wid + max(min_lat, 0.0)) ** 2
        far_sq = max(far_sq, front, side)
    near_sq = near_sq * (1.0 + 1e-9) + 1e-9  # slack for rounding: never cuts a near one
    far_sq = far_sq * (1.0 + 1e-9) + 1e-9
    # proximity: the cost is monotone in the gap, so the worst cost is the cost of the
    # smallest gap; tracking gaps needs no division per vehicle
    ahead_gap, side_gap = math.inf, math.inf
    collided = False
    m = 0
    indexed = terms[Term.INDEX_ON] > 0.5
    # the rows of cells to visit (the plain pass: one run over all N columns)
    strip_lo, strip_hi, cells_u, base = np.int64(0), np.int64(0), np.int64(0), np.int64(0)
    eu, ev, u0, v0, inv_u, inv_v = x, y, 0.0, 0.0, 1.0, 1.0
    box_u_lo, box_u_hi, box_v_lo, box_v_hi = math.inf, -math.inf, math.inf, -math.inf
    reach_sq = max(bound, near_sq)  # candidates and colliding ones lie within this (squared)
    if indexed:
        axis, cells_u, base, u0, v0, inv_u, inv_v, eu, ev = _grid_header(
            index_grid, index_shape, row, col, x, y
        )
        reach = math.sqrt(reach_sq) + _SLACK
        v_lo, v_hi = ev - reach, ev + reach
        # the ego-frame rectangle around the regions (along a, lateral l), then its box in
        # (u, v): the union of the regions' boxes lies inside it
        a_lo, a_hi, l_lo, l_hi = math.inf, -math.inf, math.inf, -math.inf
        margin = _SLACK + 1e-9 * (max_range + safe + pair_len + corridor + abs(lat_ref))
        if leader_on:
            # the bands ahead: along in (0, max_range], lateral in [l_lo, l_hi) (band index
            # -1..1)
            if band > 0 and math.isfinite(band) and math.isfinite(lat_ref):
                margin_band = margin + 1e-9 * 1.5 * band
                a_lo, a_hi = -margin, max_range + margin
                l_lo = -1.5 * band - lat_ref - margin_band
                l_hi = 1.5 * band - lat_ref + margin_band
            else:  # degenerate bands: the whole range
                a_lo, a_hi, l_lo, l_hi = -max_range, max_range, -max_range, max_range
        if prox_on:  # the corridor ahead up to the safe gap, and beside the ego
            a_lo, a_hi = min(a_lo, -margin), max(a_hi, safe + pair_len + margin)
            l_lo, l_hi = min(l_lo, -corridor - margin), max(l_hi, corridor + margin)
            if side_on:
                lateral = pair_wid + min_lat + margin
                a_lo, a_hi = min(a_lo, -pair_len - margin), max(a_hi, pair_len + margin)
                l_lo, l_hi = min(l_lo, -lateral), max(l_hi, lateral)
        box_u_lo, box_u_hi, box_v_lo, box_v_hi = _box_extent(
            x, y, cos_h, sin_h, axis, a_lo, a_hi, l_lo, l_hi
        )
        v_lo, v_hi = min(v_lo, box_v_lo), max(v_hi, box_v_hi)
        strip_lo, strip_hi = _cell_range(
            v_lo, v_hi, v0, inv_v, np.float64(index_shape[row, col, Grid.STRIPS] - 1)
        )
    for strip in range(strip_lo, strip_hi + 1):
        start, stop = np.int64(0), np.int64(num)
        if indexed:
            start, stop = _strip_cells(
                strip, index_bounds, base, cells_u, u0, inv_u, eu, ev, reach_sq, box_u_lo,
                box_u_hi, box_v_lo, box_v_hi, v0, inv_v,
            )  # fmt: skip
            if start == stop:  # nothing in reach: the next row (an empty run cost 3 % of a step)
                continue
        for p in range(start, stop):
            if indexed:  # valid ones only, their positions in visiting order
                n = np.int64(index_column[row, col, p])
                if n == own:
                    continue
                dx = index_position[row, col, p, 0] - x
                dy = index_position[row, col, p, 1] - y
            else:
                n = p
                if not replay_valid[row, col, n] or n == own:
                    continue
                dx = replay[row, col, n, REPLAY_X] - x
                dy = replay[row, col, n, REPLAY_Y] - y
            dist = dx * dx + dy * dy  # squared: the same ordering, no sqrt
            # candidates for the K nearest, kept without a branch
            scratch_dist[w, m] = dist
            scratch_index[w, m] = n
            m += dist <= bound
            if leader_on and dist <= range_sq:
                along = dx * cos_h + dy * sin_h
                if along > 0:
                    band_index = math.floor((-dx * sin_h + dy * cos_h + lat_ref) / band + 0.5)
                    if -1 <= band_index <= 1:
                        j = 6 + (band_index if band_index >= 0 else 2)
                        best = leader[w, j]  # the first minimum by column, in any visit order
                        if along < best or (along == best and n < leader[w, j + 3]):
                            leader[w, j] = along
                            leader[w, j + 3] = n
            if dist >= far_sq:
                continue
            rel_x = dx * cos_h + dy * sin_h  # ego frame: ahead, left
            rel_y = abs(-dx * sin_h + dy * cos_h)
            near = dist < near_sq
            if prox_on:
                near |= (rel_x > 0) & (rel_y < corridor) & (rel_x - pair_len < safe)
                near |= side_on & (abs(rel_x) < pair_len) & (rel_y - pair_wid < min_lat)
            if not near:
                continue
            ol, ow = replay[row, col, n, REPLAY_LENGTH], replay[row, col, n, REPLAY_WIDTH]
            # bounding circles (0.5 (l + w) bounds the half diagonal): SAT only when close
            reach_n = ego_reach + 0.5 * (ol + ow)
            if dist < reach_n * reach_n and not collided:
                collided = _overlap(
                    dx, dy, cos_h, sin_h, half_length, half_width, replay[row, col, n, REPLAY_COS],
                    replay[row, col, n, REPLAY_SIN], ol / 2, ow / 2,
                )  # fmt: skip
            if prox_on:
                half_len = (length + ol) / 2
                half_wid = (width + ow) / 2
                gap = rel_x - half_len
                ahead = (rel_x > 0) & (rel_y < half_wid + lat_margin)
                ahead_gap = min(ahead_gap, gap if ahead else math.inf)
                side = rel_y - half_wid
                side_gap = min(side_gap, side if abs(rel_x) < half_len else math.inf)
    worst = 0.0
    if prox_on:
        worst = min(max((safe - ahead_gap) / max(safe, 1e-6), 0.0), 1.0)
        if min_lat > 0:
            worst = max(worst, min(max((min_lat - side_gap) / min_lat, 0.0), 1.0))
    if leader_on:
        for j in range(3):
            _leader_pair(leader, w, j, length, speed, cos_h, sin_h, replay, row, col)
    # rank the m candidates by counting (ties by column, whatever order they were visited in)
    for i in range(m):
        di = scratch_dist[w, i]
        ni = scratch_index[w, i]
        rank = 0
        for j in range(m):
            dj = scratch_dist[w, j]
            rank += (dj < di) | ((dj == di) & (scratch_index[w, j] < ni))
        if rank < k:
            near_index[b, rank] = ni
    count = min(m, k)
    for j in range(count, k):
        near_index[b, j] = -1
    return collided, worst, count


@_inline
def _leader_pair(leader, w, j, length, speed, cos_h, sin_h, replay, row, col):
    """(bumper gap [m], closing speed [m/s]) of band j's leader (distance ahead
    ``leader[w, 6 + j]`` [m], column ``leader[w, 9 + j]``, -1: none -> gap inf) into
    ``leader[w, 2 j: 2 j + 2]``."""
    n = np.int64(leader[w, 9 + j])
    if n < 0:
        leader[w, 2 * j] = math.inf
        leader[w, 2 * j + 1] = 0.0
        return
    cos_rel = replay[row, col, n, REPLAY_COS] * cos_h + replay[row, col, n, REPLAY_SIN] * sin_h
    leader[w, 2 * j] = leader[w, 6 + j] - 0.5 * (length + replay[row, col, n, REPLAY_LENGTH])
    leader[w, 2 * j + 1] = speed - replay[row, col, n, REPLAY_SPEED] * cos_rel


@_inline
def _lane_distance(x, y, lanes, road, g):
    """(squared distance [m^2], cross product [m^2]: > 0 left of the lane) of (x, y) [m] to
    segment g of road ``road``, by the same expressions as :func:`_lane_nearest`'s loop."""
    px, py = x - lanes[road, g, 0], y - lanes[road, g, 1]
    dx, dy = lanes[road, g, 2], lanes[road, g, 3]
    u = min(max((px * dx + py * dy) * lanes[road, g, 4], 0.0), 1.0)
    ox, oy = px - u * dx, py - u * dy
    return ox * ox + oy * oy, dx * py - dy * px


@_inline
def _lane_nearest(x, y, lanes, lane_count, road, lane_grid, lane_cells):
    """(offset [m], segment) of (x, y) on the nearest lane centre line of road ``road``
    (``road.lane_features``): the offset is positive left of the lane's direction, the first
    nearest segment wins ties. Roads with a :data:`LaneIndex` (``lane_grid``, ``lane_cells``)
    are searched through it, ring by ring (:func:`_lane_nearest_indexed`, the same answer)."""
    if lane_grid[road, LaneGrid.CELLS_X] > 0.5:
        return _lane_nearest_indexed(x, y, lanes, road, lane_grid, lane_cells)
    best, best_sq, best_cross = 0, math.inf, 0.0
    for g in range(lane_count[road]):  # the expressions of _lane_distance, cross only for the best
        px, py = x - lanes[road, g, 0], y - lanes[road, g, 1]
        dx, dy = lanes[road, g, 2], lanes[road, g, 3]
        u = min(max((px * dx + py * dy) * lanes[road, g, 4], 0.0), 1.0)
        ox, oy = px - u * dx, py - u * dy
        dist_sq = ox * ox + oy * oy
        if dist_sq < best_sq:
            best, best_sq, best_cross = g, dist_sq, dx * py - dy * px
    offset = math.sqrt(best_sq) if best_cross > 0 else -math.sqrt(best_sq)
    return offset, best


def _lane_nearest_indexed(x, y, lanes, road, lane_grid, lane_cells):
    """:func:`_lane_nearest` through road ``road``'s :data:`LaneIndex`: the cells in rings
    around (x, y)'s cell, until every segment not yet visited is provably farther than the
    nearest one found (each lies wholly outside the rings' block of cells); ties by segment."""
    x0, y0 = lane_grid[road, LaneGrid.ORIGIN_X], lane_grid[road, LaneGrid.ORIGIN_Y]
    inv = lane_grid[road, LaneGrid.INV_CELL]
    cell = 1.0 / inv
    nx, ny = (
        np.int64(lane_grid[road, LaneGrid.CELLS_X]),
        np.int64(lane_grid[road, LaneGrid.CELLS_Y]),
    )
    first = np.int64(lane_grid[road, LaneGrid.FIRST])
    ci = np.int64(math.floor(min(max((x - x0) * inv, -1e9), 1e9)))
    cj = np.int64(math.floor(min(max((y - y0) * inv, -1e9), 1e9)))
    # rings nearer than the grid hold no cell; the last one's block covers the whole grid
    r_first = max(-ci, ci - (nx - 1), -cj, cj - (ny - 1), np.int64(0))
    r_last = max(ci, nx - 1 - ci, cj, ny - 1 - cj)
    slack = _SLACK + 1e-9 * (abs(x) + abs(y) + abs(x0) + abs(y0))
    best, best_sq, best_cross = np.int64(-1), math.inf, 0.0
    for r in range(r_first, r_last + 1):
        j_lo, j_hi = max(cj - r, np.int64(0)), min(cj + r, ny - 1)
        for j in range(j_lo, j_hi + 1):
            edge = j == cj - r or j == cj + r  # a full row of the ring, else its two ends
            i = max(ci - r, np.int64(0)) if edge else ci - r
            i_hi = min(ci + r, nx - 1)
            while i <= i_hi:
                if i >= 0:
                    c = first + j * nx + i
                    for q in range(lane_cells[c], lane_cells[c + 1]):
                        g = np.int64(lane_cells[q])
                        dist_sq, cross = _lane_distance(x, y, lanes, road, g)
                        if dist_sq < best_sq or (dist_sq == best_sq and g < best):
                            best, best_sq, best_cross = g, dist_sq, cross
                i += 1 if edge or r == 0 else 2 * r
        # the distance [m] from (x, y) to the block's sides that have cells beyond them
        bound = math.inf
        if ci - r > 0:
            bound = min(bound, x - (x0 + (ci - r) * cell))
        if ci + r < nx - 1:
            bound = min(bound, x0 + (ci + r + 1) * cell - x)
        if cj - r > 0:
            bound = min(bound, y - (y0 + (cj - r) * cell))
        if cj + r < ny - 1:
            bound = min(bound, y0 + (cj + r + 1) * cell - y)
        bound -= slack
        if bound == math.inf or (bound > 0 and best_sq < bound * bound * (1.0 - 1e-9)):
            break
    offset = math.sqrt(best_sq) if best_cross > 0 else -math.sqrt(best_sq)
    return offset, best


@_inline
def _lane_context(b, ego, terms, lanes, lane_count, road, lane_grid, lane_cells):
    """(offset [m], segment, band width [m]) of slot b's ego: its lane (when the lane group is
    on) and the leader bands' width (the lane's, else ``Term.LANE_WIDTH``)."""
    if terms[Term.LANE_ON] > 0.5:
        offset, segment = _lane_nearest(
            ego[b, STATE_X], ego[b, STATE_Y], lanes, lane_count, road, lane_grid, lane_cells
        )
        return offset, segment, 2.0 * lanes[road, segment, 5]
    return 0.0, 0, terms[Term.LANE_WIDTH]


@_inline
def _write_observation(b, ego, ego_length, ego_width, cos_h, sin_h, terms, obs, replay,
                       near_index, lanes, leader, row, col, count, road, offset, segment):  # fmt: skip
    """Observation of slot b from its ``count`` nearest vehicles (layout of env.observe);
    vehicle states come from the packed replay row ``replay[row, col]`` (with cos/sin of each
    heading precomputed in channels 6, 7); the leader group from the slot's
    ``scratch_leader`` row; the lane group from the nearest segment ``segment`` of road
    ``road`` and the ego's ``offset`` [m] from it."""
    k = int(terms[Term.K])
    # reciprocals: one division per scale, not per feature (env.observe multiplies alike)
    inv_pos = 1.0 / terms[Term.POS_SCALE]
    inv_speed = 1.0 / terms[Term.SPEED_SCALE]
    inv_size = 1.0 / terms[Term.SIZE_SCALE]
    if terms[Term.LANE_ON] > 0.5:
        base = int(terms[Term.LANE_BASE])
        obs[b, base] = offset * inv_size
        obs[b, base + 1] = _wrap(lanes[road, segment, 6] - ego[b, STATE_HEADING])
        obs[b, base + 2] = lanes[road, segment, 5] * inv_size
        obs[b, base + 3] = lanes[road, segment, 7] * inv_speed
    if terms[Term.LEADER_ON] > 0.5:
        base = int(terms[Term.LEADER_BASE])
        w = np.int64(b) if leader.shape[0] > 1 else np.int64(0)
        capped = terms[Term.MAX_RANGE] * inv_pos
        for lane in range(3):
            gap, closing = leader[w, 2 * lane], leader[w, 2 * lane + 1]
            present = gap < math.inf
            obs[b, base + 3 * lane] = min(gap * inv_pos, capped) if present else capped
            obs[b, base + 3 * lane + 1] = closing * inv_speed
            obs[b, base + 3 * lane + 2] = 1.0 if present else 0.0
        gap, closing = leader[w, 0], leader[w, 1]
        # inverse time to collision [1/s] with the leader in the ego's lane, in [0, 5]
        inverse_ttc = 0.0
        if gap < math.inf:
            inverse_ttc = min(max(closing / max(gap, 0.5), 0.0), 5.0)
        obs[b, base + 9] = inverse_ttc
    x, y, heading, speed = (
        ego[b, STATE_X],
        ego[b, STATE_Y],
        ego[b, STATE_HEADING],
        ego[b, STATE_SPEED],
    )
    obs[b, 0] = speed * inv_speed
    obs[b, 1] = cos_h
    obs[b, 2] = sin_h
    obs[b, 3] = ego_length * inv_size
    obs[b, 4] = ego_width * inv_size
    for j in range(k):
        base = 5 + 8 * j
        if j >= count:
            for f in range(8):
                obs[b, base + f] = 0.0
            continue
        n = near_index[b, j]
        dx = replay[row, col, n, REPLAY_X] - x
        dy = replay[row, col, n, REPLAY_Y] - y
        other_speed = replay[row, col, n, REPLAY_SPEED]
        cos_o, sin_o = replay[row, col, n, REPLAY_COS], replay[row, col, n, REPLAY_SIN]
        # cos and sin of (other heading - ego heading) by the angle-difference identities
        cos_rel = cos_o * cos_h + sin_o * sin_h
        sin_rel = sin_o * cos_h - cos_o * sin_h
        obs[b, base + 0] = (dx * cos_h + dy * sin_h) * inv_pos
        obs[b, base + 1] = (-dx * sin_h + dy * cos_h) * inv_pos
        obs[b, base + 2] = (other_speed * cos_rel - speed) * inv_speed
        obs[b, base + 3] = other_speed * sin_rel * inv_speed
        obs[b, base + 4] = _wrap(replay[row, col, n, REPLAY_HEADING] - heading)
        obs[b, base + 5] = replay[row, col, n, REPLAY_LENGTH] * inv_size
        obs[b, base + 6] = replay[row, col, n, REPLAY_WIDTH] * inv_size
        obs[b, base + 7] = 1.0


@_inline
def _observe_slot(b, ego, e, scene, replay, replay_valid, terms, row, col):
    """Observation ``scene.obs[b]`` of slot b, on episode e, at row (row, col) of ``replay``
    (the scene's, or a reactive overlay with its ``terms``), the ego's own column hidden; the
    work space, the road and the index are the scene's. Returns whether the ego's box overlaps
    a replayed one (App. D)."""
    length, width = scene.ego_size[e, 0], scene.ego_size[e, 1]
    road = scene.episode_road[e]
    lanes, leader, near_index = scene.lanes, scene.scratch_leader, scene.near_index
    cos_h, sin_h = math.cos(ego[b, STATE_HEADING]), math.sin(ego[b, STATE_HEADING])
    offset, segment, band = _lane_context(
        b, ego, terms, lanes, scene.lane_count, road, scene.lane_grid, scene.lane_cells
    )
    collided, _worst, count = _scan_vehicles(
        b, ego[b, STATE_X], ego[b, STATE_Y], cos_h, sin_h, length, width, ego[b, STATE_SPEED],
        replay, replay_valid, terms, near_index, scene.scratch_dist, scene.scratch_index, leader,
        row, col, scene.self_index[e], False, offset, band, scene.index_grid, scene.index_shape,
        scene.index_bounds, scene.index_column, scene.index_position,
    )  # fmt: skip
    _write_observation(
        b, ego, length, width, cos_h, sin_h, terms, scene.obs, replay, near_index, lanes, leader,
        row, col, count, road, offset, segment,
    )  # fmt: skip
    return collided


def _prefetch(address):
    """Hint the CPU to bring the cache line at ``address`` (a raw pointer, int) into cache;
    never faults, changes nothing (``llvm.prefetch`` in the compiled build)."""


@_inline
def _prefetch_slot(b, active, needs_reset, episode, step_index, demo_ego, source, offsets,
                   near_index, leader_hint, replay, replay_valid, index_grid, index_shape,
                   indexed):  # fmt: skip
    """Start loading what slot b's next step reads first, so the waits overlap with the
    slots stepped before it: its logged ego, its index record and its hint's records."""
    if b >= active.shape[0] or not active[b] or needs_reset[b]:
        return
    e = episode[b]
    t = step_index[b] + 1
    _prefetch(demo_ego.ctypes.data + e * demo_ego.strides[0] + t * demo_ego.strides[1])
    row, col = source[e], offsets[e] + t
    if indexed:
        _prefetch(
            index_grid.ctypes.data + row * index_grid.strides[0] + col * index_grid.strides[1]
        )
        _prefetch(
            index_shape.ctypes.data + row * index_shape.strides[0] + col * index_shape.strides[1]
        )
    rec = replay.ctypes.data + row * replay.strides[0] + col * replay.strides[1]
    val = replay_valid.ctypes.data + row * replay_valid.strides[0] + col * replay_valid.strides[1]
    for j in range(near_index.shape[1]):
        n = near_index[b, j]
        if n >= 0:  # a record is one 64-byte line (log_replay aligns the packed block)
            _prefetch(rec + n * replay.strides[2])
            _prefetch(val + n * replay_valid.strides[2])
    for j in range(3):
        n = leader_hint[b, j]
        if n >= 0:
            _prefetch(rec + n * replay.strides[2])


@_inline
def _prefetch_cells(b, final, active, needs_reset, episode, step_index, ego, source, offsets,
                    terms, index_grid, index_shape, index_bounds, index_column, index_position):  # fmt: skip
    """Start loading the index cells slot b's next scan is likely to read: the rows of cells
    within ``_PREFETCH_SIDE`` [m] of the ego across u and ``Term.MAX_RANGE`` along u; their
    bounds, or with ``final`` (the bounds are in cache by then) the columns and positions of
    their first ``_PREFETCH_RUN`` vehicles. Changes nothing. In the parallel build another
    thread may be stepping slot b, so its state is only a guess: every read is kept in range."""
    if b >= active.shape[0] or not active[b] or needs_reset[b]:
        return
    e = episode[b]
    row = source[e]
    col = min(offsets[e] + step_index[b] + 1, np.int64(index_shape.shape[1] - 1))
    strips = index_shape[row, col, Grid.STRIPS]
    if strips <= 0:
        return
    _axis, cells_u, base, u0, v0, inv_u, inv_v, eu, ev = _grid_header(
        index_grid, index_shape, row, col, ego[b, STATE_X], ego[b, STATE_Y]
    )
    j_lo, j_hi = _cell_range(
        ev - _PREFETCH_SIDE, ev + _PREFETCH_SIDE, v0, inv_v, np.float64(strips - 1)
    )
    reach = terms[Term.MAX_RANGE]
    first, last = _cell_range(eu - reach, eu + reach, u0, inv_u, np.float64(cells_u - 1))
    if first > last:
        return
    bounds = index_bounds.ctypes.data
    columns = (
        index_column.ctypes.data + row * index_column.strides[0] + col * index_column.strides[1]
    )
    positions = index_position.ctypes.data + row * index_position.strides[0]
    positions += col * index_position.strides[1]
    for j in range(j_lo, j_hi + 1):
        lo, hi = base + j * cells_u + first, base + j * cells_u + last + 1
        if not final:
            _prefetch(bounds + lo * 4)
            _prefetch(bounds + hi * 4)
            continue
        start, stop = np.int64(index_bounds[lo]), np.int64(index_bounds[hi])
        stop = min(stop, start + _PREFETCH_RUN)
        for p in range(start, stop, 16):  # 16 columns (int32) to a 64-byte line
            _prefetch(columns + p * 4)
        for p in range(start, stop, 4):  # 4 positions (2 float64)
            _prefetch(positions + p * 16)


def _fused_step(
    action, active, ego, episode, step_index, needs_reset, demo_ego, lengths, params, rewards,
    total, flags, scene,
):  # fmt: skip
    """One batched step in place; returns the number of active slots that needed a reset first
    (then nothing was changed). ``rewards`` [B, 3] = (log distance, proximity, termination
    penalty), ``total`` [B] their sum over the enabled terms; ``flags`` [B, 4] = (collided,
    diverged, truncated, terminated by an enabled term); ``scene.collided`` [B] is updated for
    the stepped slots. The replayed vehicles are read from ``scene.replay`` and not copied out:
    the caller marks the simulation's replay buffers stale
    (``StitchedSim.mark_unresponsive_stale``)."""
    for b in range(ego.shape[0]):
        if active[b] and needs_reset[b]:
            return 1
    # the scene's arrays as locals, once per call: passing the record itself to the per-slot
    # helpers costs a reference count per member per call (3x slower at B = 1024)
    terms, obs, replay, replay_valid = scene.terms, scene.obs, scene.replay, scene.replay_valid
    near_index, scratch_dist, scratch_index = (
        scene.near_index,
        scene.scratch_dist,
        scene.scratch_index,
    )
    leader, lanes, lane_count = scene.scratch_leader, scene.lanes, scene.lane_count
    leader_hint = scene.leader_hint
    leader_on = terms[Term.LEADER_ON] > 0.5
    source, offsets, self_index = scene.source, scene.offset, scene.self_index
    ego_size, episode_road, collided_now = scene.ego_size, scene.episode_road, scene.collided
    index_grid, index_shape = scene.index_grid, scene.index_shape
    index_bounds, index_column = scene.index_bounds, scene.index_column
    index_position = scene.index_position
    lane_grid, lane_cells = scene.lane_grid, scene.lane_cells
    log_on = terms[Term.LOG_ON] > 0.5
    coll_on = terms[Term.COLLISION_ON] > 0.5
    div_on = terms[Term.DIVERGENCE_ON] > 0.5
    lf, lr = params[Param.LF], params[Param.LR]
    max_steer, max_accel = params[Param.MAX_STEER], params[Param.MAX_ACCEL]
    max_brake = params[Param.MAX_BRAKE]
    vmin, vmax, dt = params[Param.VMIN], params[Param.VMAX], params[Param.DT]
    wx, wy = terms[Term.LOG_WX], terms[Term.LOG_WY]
    wh, wv, scale = terms[Term.LOG_WH], terms[Term.LOG_WV], terms[Term.LOG_SCALE]
    prox_on = terms[Term.PROX_ON] > 0.5
    prox_weight = terms[Term.PROX_WEIGHT]
    div_max = terms[Term.DIV_MAX]
    reactive_params, terms_plain = scene.reactive_params, scene.terms_plain
    overlay, overlay_valid = scene.overlay, scene.overlay_valid
    r_column, r_time, r_speed = scene.reactive_column, scene.reactive_time, scene.reactive_speed
    r_work = scene.reactive_work
    indexed = terms[Term.INDEX_ON] > 0.5
    for b in _prange(ego.shape[0]):  # slots are independent: safe to run in parallel
        _prefetch_slot(
            b + _PREFETCH_AHEAD, active, needs_reset, episode, step_index, demo_ego, source,
            offsets, near_index, leader_hint, replay, replay_valid, index_grid, index_shape,
            indexed,
        )  # fmt: skip
        if indexed:
            _prefetch_cells(
                b + _PREFETCH_CELLS, False, active, needs_reset, episode, step_index, ego,
                source, offsets, terms, index_grid, index_shape, index_bounds, index_column,
                index_position,
            )  # fmt: skip
            _prefetch_cells(
                b + _PREFETCH_VEHICLES, True, active, needs_reset, episode, step_index, ego,
                source, offsets, terms, index_grid, index_shape, index_bounds, index_column,
                index_position,
            )  # fmt: skip
        if not active[b]:
            rewards[b, REWARD_LOG] = 0.0
            rewards[b, REWARD_PROXIMITY] = 0.0
            rewards[b, REWARD_PENALTY] = 0.0
            total[b] = 0.0
            for f in range(4):
                flags[b, f] = False
            continue
        if _REACTIVE:  # the replayed vehicles react to the ego at t (envs/reactive.py)
            _reactive_step(
                b, ego, episode, step_index, demo_ego, scene, reactive_params, r_column, r_time,
                r_speed, r_work,
            )  # fmt: skip
        # kinematic bicycle, explicit Euler (ego_kernel.KinematicBicycle.forward)
        accel = min(max(action[b, 0], -max_brake), max_accel)
        steer = min(max(action[b, 1], -max_steer), max_steer)
        x, y, heading, speed = (
            ego[b, STATE_X],
            ego[b, STATE_Y],
            ego[b, STATE_HEADING],
            ego[b, STATE_SPEED],
        )
        # beta = atan(lr / (lf + lr) tan(steer)), through its tangent: cos(beta) =
        # 1 / sqrt(1 + tan^2) and sin(beta) = tan cos(beta) (|beta| < pi/2), and the angle-sum
        # identities for cos/sin(heading + beta): two sin/cos calls and no atan
        tan_beta = lr / (lf + lr) * math.tan(steer)
        cos_beta = 1.0 / math.sqrt(1.0 + tan_beta * tan_beta)
        sin_beta = tan_beta * cos_beta
        cos_h0, sin_h0 = math.cos(heading), math.sin(heading)
        x = x + speed * (cos_h0 * cos_beta - sin_h0 * sin_beta) * dt
        y = y + speed * (sin_h0 * cos_beta + cos_h0 * sin_beta) * dt
        heading = _wrap(heading + speed / lr * sin_beta * dt)
        speed = min(max(speed + accel * dt, vmin), vmax)
        ego[b, STATE_X], ego[b, STATE_Y], ego[b, STATE_HEADING], ego[b, STATE_SPEED] = (
            x,
            y,
            heading,
            speed,
        )
        e = episode[b]
        t = step_index[b] + 1
        step_index[b] = t
        ex, ey, eh, ev = (
            demo_ego[e, t, STATE_X],
            demo_ego[e, t, STATE_Y],
            demo_ego[e, t, STATE_HEADING],
            demo_ego[e, t, STATE_SPEED],
        )
        # Eq. 5 (core.LogDistance with angular heading)
        d0, d1 = (x - ex) * wx, (y - ey) * wy
        d2, d3 = _wrap(heading - eh) * wh, (speed - ev) * wv
        rewards[b, REWARD_LOG] = -scale * math.sqrt(d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3)
        # one pass over the vehicles, read in place from the packed replay
        # (core.Demonstrations.gather_unresponsive): collision, proximity, the K nearest
        length, width = ego_size[e, 0], ego_size[e, 1]
        row, col, own = source[e], offsets[e] + t, self_index[e]
        road = episode_road[e]
        cos_h, sin_h = math.cos(heading), math.sin(heading)
        offset, segment, band = _lane_context(
            b, ego, terms, lanes, lane_count, road, lane_grid, lane_cells
        )
        # with reactive vehicles the scan reads the slot's row with their displaced poses (the
        # pure build keeps only the else branches: _REACTIVE is a compile-time constant)
        overlaid, w_row = False, np.int64(0)
        if _REACTIVE:
            w_row = np.int64(b) if overlay.shape[0] > 1 else np.int64(0)
            overlaid = _reactive.overlay_slot(
                b, w_row, replay, replay_valid, row, col, r_column, r_time, r_speed, r_work,
                overlay, overlay_valid,
            )  # fmt: skip
        if _REACTIVE and overlaid:
            collided, worst, count = _scan_vehicles(
                b, x, y, cos_h, sin_h, length, width, speed, overlay, overlay_valid, terms_plain,
                near_index, scratch_dist, scratch_index, leader, w_row, np.int64(0), own,
                prox_on, offset, band, index_grid, index_shape, index_bounds, index_column,
                index_position,
            )  # fmt: skip
        else:
            collided, worst, count = _scan_vehicles(
                b, x, y, cos_h, sin_h, length, width, speed, replay, replay_valid, terms, near_index,
                scratch_dist, scratch_index, leader, row, col, own, prox_on, offset, band,
                index_grid, index_shape, index_bounds, index_column, index_position,
            )  # fmt: skip
        if leader_on:
            w = np.int64(b) if leader.shape[0] > 1 else np.int64(0)
            for j in range(3):
                leader_hint[b, j] = np.int64(leader[w, 9 + j])
        rewards[b, REWARD_PROXIMITY] = -prox_weight * worst
        diverged = div_on and math.hypot(x - ex, y - ey) > div_max  # flag read only then
        truncated = t >= lengths[e] - 1
        terminated = (coll_on and collided) or (div_on and diverged)
        flags[b, FLAG_COLLIDED] = collided
        flags[b, FLAG_DIVERGED] = diverged
        flags[b, FLAG_TRUNCATED] = truncated
        flags[b, FLAG_TERMINATED] = terminated
        total[b] = (rewards[b, REWARD_LOG] if log_on else 0.0) + (
            rewards[b, REWARD_PROXIMITY] if prox_on else 0.0
        )
        rewards[b, REWARD_PENALTY] = (
            0.0  # the termination penalty: StitchedSim.termination_penalty, after
        )
        collided_now[b] = collided
        if terminated or truncated:
            needs_reset[b] = True
        if _REACTIVE and overlaid:
            _write_observation(
                b, ego, length, width, cos_h, sin_h, terms, obs, overlay, near_index, lanes,
                leader, w_row, np.int64(0), count, road, offset, segment,
            )  # fmt: skip
        else:
            _write_observation(
                b, ego, length, width, cos_h, sin_h, terms, obs, replay, near_index, lanes, leader,
                row, col, count, road, offset, segment,
            )  # fmt: skip


_PREFETCH_AHEAD = 12
"""How many slots ahead the step starts loading a slot's first reads (:func:`_prefetch_slot`):
its logged ego, index record and last neighbours' records."""

_PREFETCH_CELLS = 6
"""How many slots ahead it starts loading the slot's rows of index cells (their bounds)."""

_PREFETCH_VEHICLES = 3
"""How many slots ahead it starts loading those cells' vehicles (their columns and positions)."""

_PREFETCH_SIDE = 20.0
"""Rows of index cells within this distance [m] of the ego across u are prefetched."""

_PREFETCH_RUN = 64
"""At most this many vehicles of a row of cells are prefetched."""

_REACTIVE = False
"""A compile-time constant of each build of :func:`_fused_step`: True in ``fused_step_reactive``
(and its parallel build), whose slots run reactive replay; False in ``fused_step``, whose code
is then the pure eMDP's alone (numba freezes globals, so the branches are compiled out)."""


def _reactive_step(
    b, ego, episode, step_index, demo_ego, scene, rp, r_column, r_time, r_speed, r_work
):  # fmt: skip
    """Slot b's reactive step (``reactive.update_slot``) from its current step, before the ego
    moves: the ego's state at t (and the logged ego's), the replay row and column of t."""
    e = episode[b]
    t = step_index[b]
    _reactive.update_slot(
        b, ego[b, STATE_X], ego[b, STATE_Y], ego[b, STATE_HEADING], ego[b, STATE_SPEED],
        demo_ego[e, t, STATE_X], demo_ego[e, t, STATE_Y],
        scene.ego_size[e, 0], scene.ego_size[e, 1], scene.replay, scene.replay_valid,
        scene.source[e], scene.offset[e] + t, scene.self_index[e], rp, r_column, r_time,
        r_speed, r_work,
    )  # fmt: skip


def _fused_observe(slots, ego, episode, step_index, scene):
    """Observations ``scene.obs[slots]`` and collision flags ``scene.collided[slots]`` of the
    slots ``slots`` [D] from the current state."""
    terms, replay, replay_valid = scene.terms, scene.replay, scene.replay_valid
    reactive_on = scene.reactive_params[0] > 0.5  # RParam.ON
    for i in range(slots.shape[0]):
        b = slots[i]
        e = episode[b]
        row, col = scene.source[e], scene.offset[e] + step_index[b]
        s_replay, s_valid, s_terms, s_row, s_col = replay, replay_valid, terms, row, col
        if reactive_on and _reactive.overlay_slot(
            b, np.int64(0), replay, replay_valid, row, col, scene.reactive_column,
            scene.reactive_time, scene.reactive_speed, scene.reactive_work, scene.overlay,
            scene.overlay_valid,
        ):  # fmt: skip
            s_replay, s_valid, s_terms = scene.overlay, scene.overlay_valid, scene.terms_plain
            s_row, s_col = np.int64(0), np.int64(0)
        scene.collided[b] = _observe_slot(
            b, ego, e, scene, s_replay, s_valid, s_terms, s_row, s_col
        )


def _fused_reset(
    slots, new_episode, new_start, episode, start, step_index, needs_reset, ego, demo_ego, scene,
    write_obs,
):  # fmt: skip
    """Begin the episodes ``new_episode`` [D] at steps ``new_start`` [D] in ``slots`` [D]
    (``core.StitchedSim.reset`` after ``pick_starts``): writes the ego state, the collision flag
    and, with ``write_obs``, the first observation."""
    terms, replay, replay_valid = scene.terms, scene.replay, scene.replay_valid
    for i in range(slots.shape[0]):
        b = slots[i]
        e = new_episode[i]
        s = new_start[i]
        episode[b] = e
        start[b] = s
        step_index[b] = s
        needs_reset[b] = False
        for f in range(ego.shape[1]):
            ego[b, f] = demo_ego[e, s, f]
        row, col = scene.source[e], scene.offset[e] + s
        if write_obs:
            scene.collided[b] = _observe_slot(
                b, ego, e, scene, replay, replay_valid, terms, row, col
            )
        else:
            scene.collided[b] = _collides_slot(
                b, ego, scene.ego_size[e, 0], scene.ego_size[e, 1], replay, replay_valid, terms,
                row, col, scene.self_index[e], scene.index_grid, scene.index_shape,
                scene.index_bounds, scene.index_column, scene.index_position,
            )  # fmt: skip


def _collides_slot(
    b, ego, ego_length, ego_width, replay, replay_valid, terms, row, col, own, index_grid, index_shape, index_bounds, index_column, index_position,
):  # fmt: skip
    """Whether slot b's ego box overlaps a replayed box at replay row (row, col); through the
    spatial index with ``Term.INDEX_ON`` (the same answer)."""
    x, y = ego[b, STATE_X], ego[b, STATE_Y]
    cos_h, sin_h = math.cos(ego[b, STATE_HEADING]), math.sin(ego[b, STATE_HEADING])
    ego_reach = 0.5 * math.sqrt(ego_length * ego_length + ego_width * ego_width)
    num = replay.shape[2]
    indexed = terms[Term.INDEX_ON] > 0.5
    strip_lo, strip_hi, cells_u, base = np.int64(0), np.int64(0), np.int64(0), np.int64(0)
    eu, ev, u0, v0, inv_u, inv_v = x, y, 0.0, 0.0, 1.0, 1.0
    reach = ego_reach + 0.5 * (terms[Term.OTHER_MAX_LENGTH] + terms[Term.OTHER_MAX_WIDTH])
    reach_sq = (reach + _SLACK) ** 2
    if indexed:
        _axis, cells_u, base, u0, v0, inv_u, inv_v, eu, ev = _grid_header(
            index_grid, index_shape, row, col, x, y
        )
        strip_lo, strip_hi = _cell_range(
            ev - reach - _SLACK, ev + reach + _SLACK, v0, inv_v,
            np.float64(index_shape[row, col, Grid.STRIPS] - 1),
        )  # fmt: skip
    for strip in range(strip_lo, strip_hi + 1):
        start, stop = np.int64(0), np.int64(num)
        if indexed:
            start, stop = _strip_cells(
                strip, index_bounds, base, cells_u, u0, inv_u, eu, ev, reach_sq, math.inf,
                -math.inf, math.inf, -math.inf, v0, inv_v,
            )  # fmt: skip
        for p in range(start, stop):
            n = np.int64(index_column[row, col, p]) if indexed else p
            if not replay_valid[row, col, n] or n == own:
                continue
            dx = replay[row, col, n, REPLAY_X] - x
            dy = replay[row, col, n, REPLAY_Y] - y
            ol, ow = replay[row, col, n, REPLAY_LENGTH], replay[row, col, n, REPLAY_WIDTH]
            reach_n = ego_reach + 0.5 * (ol + ow)
            if dx * dx + dy * dy < reach_n * reach_n and _overlap(
                dx, dy, cos_h, sin_h, ego_length / 2, ego_width / 2,
                replay[row, col, n, REPLAY_COS], replay[row, col, n, REPLAY_SIN], ol / 2, ow / 2,
            ):  # fmt: skip
                return True
    return False


def _scale_actions(action, scale, out):
    """Clip normalised actions ``action`` [B, 2] to [-1, 1] and scale them by the kernel's
    symmetric ``scale`` [2] to physical units into ``out`` [B, 2]
    (``KinematicBicycle.scale_action``); False when one is NaN or inf."""
    for b in range(action.shape[0]):
        for j in range(2):
            a = np.float64(action[b, j])
            if not math.isfinite(a):
                return False
            out[b, j] = min(max(a, -1.0), 1.0) * scale[j]
    return True


if AVAILABLE:
    from llvmlite import ir as _ir
    from numba.core import cgutils as _cgutils
    from numba.extending import intrinsic as _intrinsic

    @_intrinsic
    def _prefetch_intrinsic(typingctx, address):
        if not isinstance(address, numba.types.Integer):
            return None

        def codegen(context, builder, signature, args):
            pointer_type = _ir.IntType(8).as_pointer()
            i32 = _ir.IntType(32)
            # the intrinsic is named after its pointer type: "ptr" (opaque, LLVM 15 and later
            # as llvmlite builds it) or "i8*" (typed, older llvmlite)
            suffix = "p0" if str(pointer_type) == "ptr" else "p0i8"
            function = _cgutils.get_or_insert_function(
                builder.module,
                _ir.FunctionType(_ir.VoidType(), [pointer_type, i32, i32, i32]),
                "llvm.prefetch." + suffix,
            )
            # read, keep in all levels (locality 3), data cache
            builder.call(
                function, [builder.inttoptr(args[0], pointer_type), i32(0), i32(3), i32(1)]
            )
            return context.get_dummy_value()

        return numba.types.void(address), codegen

    _prefetch = _prefetch_intrinsic
    _build_index = numba.njit(**_jit)(_build_index)
    _build_lane_index = numba.njit(**_jit)(_build_lane_index)
    _lane_nearest_indexed = numba.njit(**_hot)(_lane_nearest_indexed)
    _reactive_step = numba.njit(**_hot)(_reactive_step)
    fused_step = numba.njit(**_hot)(_fused_step)
    # numba's cache is keyed by the function's qualified name and line, not by its options: the
    # parallel build needs a function of its own name, or it would load the serial build
    _fused_step_parallel = types.FunctionType(
        _fused_step.__code__.replace(
            co_name="_fused_step_parallel", co_qualname="_fused_step_parallel"
        ),
        _fused_step.__globals__,
        "_fused_step_parallel",
    )
    fused_step_parallel = numba.njit(parallel=True, **_hot)(_fused_step_parallel)
    # the reactive builds: the same code with _REACTIVE = True, each under a name of its own
    _reactive_globals = {**_fused_step.__globals__, "_REACTIVE": True}
    _fused_step_reactive, _fused_step_reactive_parallel = (
        types.FunctionType(
            _fused_step.__code__.replace(co_name=name, co_qualname=name), _reactive_globals, name
        )
        for name in ("_fused_step_reactive", "_fused_step_reactive_parallel")
    )
    fused_step_reactive = numba.njit(**_hot)(_fused_step_reactive)
    fused_step_reactive_parallel = numba.njit(parallel=True, **_hot)(_fused_step_reactive_parallel)
    fused_observe = numba.njit(**_hot)(_fused_observe)
    _collides_slot = numba.njit(**_hot)(_collides_slot)
    fused_reset = numba.njit(**_hot)(_fused_reset)
    scale_actions = numba.njit(**_hot)(_scale_actions)
else:  # pragma: no cover
    fused_step = None
    fused_step_parallel = None
    fused_step_reactive = None
    fused_step_reactive_parallel = None
    fused_observe = None
    fused_reset = None
    scale_actions = None


def threads() -> int:
    """Threads the parallel step can use (``NUMBA_NUM_THREADS``; 1 without numba)."""
    return int(numba.config.NUMBA_NUM_THREADS) if AVAILABLE else 1


def set_threads(count: int) -> None:
    """Run the next parallel steps of this Python thread on ``count`` threads.

    Before numba starts its threads (the first call that asks for more than one), this sets
    ``OMP_WAIT_POLICY=PASSIVE`` unless ``OMP_WAIT_POLICY`` or ``GOMP_SPINCOUNT`` is set: with
    OpenMP's default of spinning between parallel regions, 2 threads on 2 cores fell to a
    tenth of the serial speed as soon as another process wanted a core; sleeping threads give
    the core back (``benchmarks/README.md``). It applies to the whole process, so an OpenMP
    runtime that starts later (e.g. torch's) sleeps as well."""
    if not AVAILABLE:
        return
    if count > 1 and not _wait_policy_set[0]:
        _wait_policy_set[0] = True
        if "OMP_WAIT_POLICY" not in os.environ and "GOMP_SPINCOUNT" not in os.environ:
            os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
    if numba.get_num_threads() != count:
        numba.set_num_threads(count)


_wait_policy_set = [False]  # set_threads decides the wait policy once, before threads start
