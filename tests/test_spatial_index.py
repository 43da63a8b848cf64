"""The compiled step's spatial index of the replay (``_fused.SpatialIndex``, issue 17).

The index only narrows which vehicles a slot's scan visits, so every result must be the same
as the plain scan over all N columns, bit for bit: the same K nearest with the same tie-break
by column, the same leaders, collision flags and proximity costs. The scenes here are dense
(hundreds to a thousand vehicles), with random boxes, invalid vehicles, distance ties on a
lattice, vehicles exactly at ``max_range``, the ego's own column hidden (every column is an ego),
roads along x, along y and at an angle, far from the origin, and the parallel build."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive.envs import DrivingTask, _fused
from emdp_drive.log_replay import DrivingLog
from emdp_drive.observation import ObservationConfig
from emdp_drive.shaping import CollisionTermination, ProximityCost, position_log_distance

pytestmark = pytest.mark.skipif(not _fused.AVAILABLE, reason="numba is not installed")

TERMS = dict(
    reward_terms=(
        position_log_distance(),
        ProximityCost(min_gap=3.0, time_headway=1.5, min_lateral_gap=0.8, weight=1.0),
    ),
    terminations=(CollisionTermination(),),
)


def lattice_log(
    seed: int,
    vehicles: int = 600,
    steps: int = 24,
    angle: float = 0.0,
    origin: tuple[float, float] = (0.0, 0.0),
    spacing: tuple[float, float] = (6.0, 3.0),
) -> DrivingLog:
    """Vehicles on a lattice (``spacing`` [m] along and across the road, so many are at equal
    distances from an ego on it), all moving along the road at a multiple of 5 m/s with dt =
    0.2 s (they stay on the lattice), in mixed boxes (cars, motorbikes, 18 m trucks: overlaps
    and proximity costs are common); about a fifth are invalid at any time. The road runs at
    ``angle`` [rad] through ``origin`` [m]."""
    rng = np.random.default_rng(seed)
    dt = 0.2
    lanes = max(2, int(np.sqrt(vehicles / 8)))
    along0 = spacing[0] * rng.permutation(vehicles * 2)[:vehicles].astype(np.float64) / lanes
    along0 = spacing[0] * np.floor(along0 / spacing[0])
    lane = rng.integers(0, lanes, vehicles)
    speed = 5.0 * rng.integers(0, 6, vehicles)  # 0-25 m/s: 0-5 m per step, on the lattice
    t = np.arange(steps)[:, None] * dt
    along = along0 + speed * t
    across = np.broadcast_to(lane * spacing[1], (steps, vehicles))
    cos_a, sin_a = np.cos(angle), np.sin(angle)
    x = origin[0] + along * cos_a - across * sin_a
    y = origin[1] + along * sin_a + across * cos_a
    heading = np.full((steps, vehicles), angle)
    kind = rng.integers(0, 3, vehicles)
    length = np.array([4.5, 2.2, 18.0])[kind] * rng.uniform(0.8, 1.2, vehicles)
    width = np.array([1.8, 0.8, 2.6])[kind] * rng.uniform(0.8, 1.2, vehicles)
    valid = rng.random((steps, vehicles)) > 0.2
    valid[:, 0] = True
    return DrivingLog.create(
        x=x,
        y=y,
        heading=heading,
        speed=np.broadcast_to(speed, (steps, vehicles)),
        length=length,
        width=width,
        valid=valid,
        dt=dt,
    )


def ring_log(filler: int = 300) -> DrivingLog:
    """An ego at rest with a ring of vehicles at exactly 20 m (3-4-5 and axis offsets, squared
    distances exactly 400), eight at exactly 5 m, and ``filler`` vehicles beyond 25 m: with
    ``max_range`` = 20 the ring is in range (``<=``), and the ties go by column."""
    ring = [(20, 0), (0, 20), (-20, 0), (0, -20), (12, 16), (-16, 12), (16, -12), (-12, -16)]
    close = [(5, 0), (3, 4), (-3, 4), (-5, 0), (-3, -4), (3, -4), (0, 5), (0, -5)]
    rng = np.random.default_rng(0)
    angle = rng.uniform(0, 2 * np.pi, filler)
    radius = rng.uniform(25.0, 200.0, filler)
    far = np.stack([radius * np.cos(angle), radius * np.sin(angle)], -1)
    offsets = np.concatenate([np.array(ring + close, np.float64), far])
    steps = 6
    x = np.zeros((steps, len(offsets) + 1))
    y = np.zeros_like(x)
    x[:, 1:] = 500.0 + offsets[:, 0]
    y[:, 1:] = -300.0 + offsets[:, 1]
    x[:, 0], y[:, 0] = 500.0, -300.0
    return DrivingLog.create(
        x=x,
        y=y,
        heading=np.zeros_like(x),
        speed=np.zeros_like(x),
        length=np.full(x.shape[1], 1.0),
        width=np.full(x.shape[1], 0.5),
        valid=np.ones(x.shape, bool),
        dt=0.1,
    )


def make_task(monkeypatch, log, indexed: bool, **kwargs) -> DrivingTask:
    """A compiled task with the index on or off (``_fused.INDEX_MIN_VEHICLES``)."""
    with monkeypatch.context() as patch:
        patch.setattr(_fused, "INDEX_MIN_VEHICLES", 0 if indexed else 10**9)
        task = DrivingTask(log, backend="numba", **kwargs)
    assert (task.spatial_index is not None) == indexed
    assert task.compiled.terms[_fused.Term.INDEX_ON] == float(indexed)
    return task


def plain_and_indexed(monkeypatch, log, **kwargs) -> list[DrivingTask]:
    """The same compiled task without and with the index."""
    return [make_task(monkeypatch, log, indexed, **kwargs) for indexed in (False, True)]


def step_side_by_side(tasks, rng, steps: int, observe_every: int = 1):
    """Step the tasks with the same actions; every output must be equal, bit for bit.
    Returns how often collision and proximity fired in the first task."""
    slots = tasks[0].num_slots
    for task in tasks:
        task.reset()
    collisions = proximity = 0
    for k in range(steps):
        actions = rng.uniform(-1, 1, (slots, 2))
        out = [task.step(task.physical_action(actions)) for task in tasks]
        if k % observe_every == 0:  # else the masked reset below runs without observations
            observations = [task.observe() for task in tasks]
            for obs in observations[1:]:
                np.testing.assert_array_equal(observations[0], obs)
        for other, task in zip(out[1:], tasks[1:], strict=True):
            np.testing.assert_array_equal(out[0][0], other[0])
            np.testing.assert_array_equal(out[0][1], other[1])
            np.testing.assert_array_equal(out[0][2], other[2])
            np.testing.assert_array_equal(out[0][3]["proximity"], other[3]["proximity"])
            np.testing.assert_array_equal(tasks[0].collided(), task.collided())
            np.testing.assert_array_equal(
                tasks[0].compiled.scene.near_index, task.compiled.scene.near_index
            )
        collisions += int(tasks[0].collided().sum())
        proximity += int((out[0][3]["proximity"] < 0).sum())
        done = out[0][1] | out[0][2]
        for task in tasks:
            task.reset(done)
    return collisions, proximity


@pytest.mark.parametrize(
    ("seed", "vehicles", "angle", "origin"),
    [
        (0, 600, 0.0, (0.0, 0.0)),  # a road along x
        (1, 400, np.pi / 2, (-2e3, 5e3)),  # along y: the index's other axis
        (2, 1000, 0.5, (1e6, -1e6)),  # at an angle, map coordinates of 1e6 m
    ],
)
def test_dense_scenes_give_the_same_numbers_with_and_without_the_index(
    monkeypatch, seed, vehicles, angle, origin
):
    log = lattice_log(seed, vehicles=vehicles, angle=angle, origin=origin)
    config = ObservationConfig(num_neighbors=8, max_range=30.0)
    tasks = plain_and_indexed(
        monkeypatch, log, ego="all", num_slots=96, seed=seed, observation=config, **TERMS
    )
    axis = tasks[1].spatial_index.shape[..., _fused.Grid.AXIS]
    assert (axis == (1 if angle > 1 else 0)).all()  # the index follows the road's long side
    collisions, proximity = step_side_by_side(tasks, np.random.default_rng(seed), steps=16)
    assert collisions > 0 and proximity > 0  # the near tests were exercised


def test_resets_without_an_observation_collide_alike(monkeypatch):
    """A masked reset right after a step, before observe(), takes the compiled collision-only
    path (``_collides_slot``), which also goes through the index."""
    log = lattice_log(3, vehicles=500)
    tasks = plain_and_indexed(monkeypatch, log, ego="all", num_slots=128, seed=4, **TERMS)
    collisions, _ = step_side_by_side(tasks, np.random.default_rng(4), steps=12, observe_every=3)
    assert collisions > 0


def test_few_neighbours_short_ranges_and_no_leaders_match(monkeypatch):
    log = lattice_log(5, vehicles=300, steps=12)
    rng = np.random.default_rng(5)
    for config in (
        ObservationConfig(num_neighbors=0),
        ObservationConfig(num_neighbors=1, max_range=8.0),
        ObservationConfig(num_neighbors=16, max_range=60.0, leader_features=False),
        ObservationConfig(num_neighbors=40, max_range=500.0),  # more than there are in range
    ):
        tasks = plain_and_indexed(
            monkeypatch, log, ego="all", num_slots=48, seed=1, observation=config, **TERMS
        )
        step_side_by_side(tasks, rng, steps=6)


def test_ties_and_vehicles_exactly_at_max_range(monkeypatch):
    config = ObservationConfig(num_neighbors=12, max_range=20.0, lane_width=8.0)
    log = ring_log()
    tasks = plain_and_indexed(monkeypatch, log, ego=0, num_slots=2, observation=config)
    numpy_task = DrivingTask(log, ego=0, num_slots=2, backend="numpy", observation=config)
    for task in (*tasks, numpy_task):
        task.reset(episode=0, start=0)
    plain, indexed = tasks[0].observe(), tasks[1].observe()
    np.testing.assert_array_equal(plain, indexed)
    np.testing.assert_allclose(indexed, numpy_task.observe(), rtol=0, atol=1e-6)
    layout = config.layout()
    near = indexed[0, layout["neighbors"]].reshape(12, 8)
    # the 8 at 5 m by column, then the first 4 of the ring at exactly 20 m, by column
    expected = [(5, 0), (3, 4), (-3, 4), (-5, 0), (-3, -4), (3, -4), (0, 5), (0, -5)]
    expected += [(20, 0), (0, 20), (-20, 0), (0, -20)]
    np.testing.assert_allclose(near[:, :2] * config.position_scale, expected, atol=1e-5)
    # the ego lane's leader (band 8 m wide, lateral in [-4, 4)): (3, -4), 3 m ahead, so a
    # bumper gap of 3 - (1 + 1) / 2 = 2 m
    leaders = indexed[0, layout["leaders"]]
    assert leaders[2] == 1.0  # present
    np.testing.assert_allclose(leaders[0] * config.position_scale, 2.0, atol=1e-5)


def test_parallel_build_with_the_index_equals_the_serial_plain_scan(monkeypatch):
    if _fused.threads() < 2:
        pytest.skip("needs NUMBA_NUM_THREADS >= 2")
    log = lattice_log(6, vehicles=500)
    plain = make_task(monkeypatch, log, False, ego="all", num_slots=64, seed=2, **TERMS)
    parallel = make_task(
        monkeypatch, log, True, ego="all", num_slots=64, seed=2, threads=2, **TERMS
    )
    assert parallel.compiled.scene.scratch_leader.shape == (64, 16)
    collisions, proximity = step_side_by_side([plain, parallel], np.random.default_rng(2), steps=10)
    assert collisions > 0 and proximity > 0


def test_the_index_agrees_with_the_numpy_path_on_a_dense_scene(monkeypatch):
    log = lattice_log(7, vehicles=400, steps=12)
    indexed = make_task(monkeypatch, log, True, ego="all", num_slots=64, seed=3, **TERMS)
    numpy_task = DrivingTask(log, ego="all", num_slots=64, seed=3, backend="numpy", **TERMS)
    rng = np.random.default_rng(3)
    for task in (indexed, numpy_task):
        task.reset()
    for _ in range(8):
        actions = rng.uniform(-1, 1, (64, 2))
        out = [task.step(task.physical_action(actions)) for task in (indexed, numpy_task)]
        np.testing.assert_allclose(indexed.observe(), numpy_task.observe(), rtol=0, atol=1e-6)
        np.testing.assert_allclose(out[0][0], out[1][0], atol=1e-9)
        np.testing.assert_array_equal(out[0][1], out[1][1])
        np.testing.assert_array_equal(indexed.collided(), numpy_task.collided())
        done = out[0][1] | out[0][2]
        for task in (indexed, numpy_task):
            task.reset(done)


def slow_cells(replay, valid, index):
    """A readable loop over every (block, step) and cell of the index, checking each against
    the replay; returns the number of vehicles it saw."""
    seen = 0
    grid, shape = index.grid, index.shape
    G = _fused.Grid
    for s in range(valid.shape[0]):
        for t in range(valid.shape[1]):
            columns = np.flatnonzero(valid[s, t])
            strips, cells_u = shape[s, t, G.STRIPS], shape[s, t, G.CELLS_U]
            if columns.size == 0:
                assert strips == 0
                continue
            assert strips * cells_u <= 2 * columns.size + 16  # memory stays O(N)
            axis, first = shape[s, t, G.AXIS], shape[s, t, G.FIRST]
            u = replay[s, t, :, axis]
            v = replay[s, t, :, 1 - axis]
            i = np.floor((u - grid[s, t, G.ORIGIN_U]) * grid[s, t, G.INV_CELL_U]).astype(int)
            j = np.floor((v - grid[s, t, G.ORIGIN_V]) * grid[s, t, G.INV_CELL_V]).astype(int)
            bounds = index.bounds[first : first + strips * cells_u + 1]
            assert bounds[0] == 0 and bounds[-1] == columns.size
            assert (np.diff(bounds) >= 0).all()
            for cell in range(strips * cells_u):
                members = index.column[s, t, bounds[cell] : bounds[cell + 1]]
                expected = columns[(j[columns] * cells_u + i[columns]) == cell]
                np.testing.assert_array_equal(members, expected)  # by column within a cell
                np.testing.assert_array_equal(
                    index.position[s, t, bounds[cell] : bounds[cell + 1]],
                    replay[s, t, members, :2],
                )
                seen += members.size
            assert (index.column[s, t, columns.size :] == -1).all()
    return seen


def test_every_valid_vehicle_is_in_exactly_one_cell():
    log = lattice_log(8, vehicles=200, steps=10, angle=2.0)
    task = DrivingTask(log, ego=0, num_slots=1, backend="numba")
    replay = task.compiled.replay
    valid = task.demos.unresponsive["valid"]
    index = _fused.build_index(replay, valid)
    assert slow_cells(replay, valid, index) == int(valid.sum())


def test_sparse_steps_get_larger_cells_and_empty_steps_none():
    """Vehicles 50 km apart would need millions of 8 m cells: the index enlarges them so a
    step has at most about twice as many cells as vehicles; a step with none has no cells."""
    rng = np.random.default_rng(9)
    replay = np.zeros((2, 3, 40, 8))
    replay[..., 0] = rng.uniform(-5e4, 5e4, (2, 3, 40)) + 1e6
    replay[..., 1] = rng.uniform(-5e4, 5e4, (2, 3, 40))
    valid = rng.random((2, 3, 40)) < 0.5
    valid[1, 2] = False
    index = _fused.build_index(replay, valid, (8.0, 32.0))
    assert index.shape[1, 2, _fused.Grid.STRIPS] == 0
    assert slow_cells(replay, valid, index) == int(valid.sum())


def test_index_memory_is_within_the_logs_own(monkeypatch):
    log = lattice_log(10, vehicles=800, steps=20)
    task = make_task(monkeypatch, log, True, ego=0, num_slots=4)
    index_bytes = sum(part.nbytes for part in task.spatial_index)
    log_bytes = sum(
        getattr(log, name).nbytes
        for name in ("x", "y", "heading", "speed", "length", "width", "valid")
    )
    assert index_bytes <= log_bytes


def test_small_replays_are_scanned_whole():
    log = lattice_log(11, vehicles=_fused.INDEX_MIN_VEHICLES - 1, steps=6)
    task = DrivingTask(log, ego=0, num_slots=2, backend="numba")
    assert task.spatial_index is None and task.compiled.terms[_fused.Term.INDEX_ON] == 0.0
    numpy_task = DrivingTask(log, ego=0, num_slots=2, backend="numpy")
    assert numpy_task.spatial_index is None


@pytest.mark.parametrize("threads", [1, 2])
def test_prefetch_hints_change_nothing(monkeypatch, threads):
    """The step loads ahead (``_fused._prefetch_slot`` / ``_prefetch_cells``) from each slot's
    last neighbours and band leaders (``Scene.leader_hint``). Those are guesses: scrambling
    them before every step must leave every output bit for bit as it was."""
    if threads > _fused.threads():
        pytest.skip("needs NUMBA_NUM_THREADS >= 2")
    log = lattice_log(7, vehicles=600)
    tasks = [
        make_task(monkeypatch, log, True, ego="all", num_slots=64, seed=3, threads=threads, **TERMS)
        for _ in range(2)
    ]
    rng, scramble = np.random.default_rng(3), np.random.default_rng(4)
    num = tasks[1].compiled.scene.replay.shape[2]
    for task in tasks:
        task.reset()
    for _ in range(12):
        hint = tasks[1].compiled.scene.leader_hint
        hint[:] = scramble.integers(-1, num, hint.shape)
        actions = rng.uniform(-1, 1, (64, 2))
        out = [task.step(task.physical_action(actions)) for task in tasks]
        for a, b in zip(out[0][:3], out[1][:3], strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(tasks[0].observe(), tasks[1].observe())
        np.testing.assert_array_equal(tasks[0].collided(), tasks[1].collided())
        done = out[0][1] | out[0][2]
        for task in tasks:
            task.reset(done)
    # the hints are written: the lattice has leaders ahead of most egos
    assert (tasks[0].compiled.scene.leader_hint >= 0).mean() > 0.3


@pytest.mark.parametrize(("cell", "rows"), [((4.0, 4.0), 5), ((8.0, 32.0), 1)])
def test_narrow_rows_of_cells_give_the_same_numbers(monkeypatch, cell, rows):
    """The default rows are 128 m tall, so on these roads a scan reads one or two; with
    narrower cells it crosses many rows and cells, and must still match the plain scan."""
    monkeypatch.setattr(_fused, "INDEX_CELL", cell)
    log = lattice_log(11, vehicles=600)
    config = ObservationConfig(num_neighbors=8, max_range=30.0)
    tasks = plain_and_indexed(
        monkeypatch, log, ego="all", num_slots=64, seed=11, observation=config, **TERMS
    )
    strips = tasks[1].spatial_index.shape[..., _fused.Grid.STRIPS]
    assert strips.max() >= rows  # the lattice is 21 m wide: 4 m rows split it
    collisions, proximity = step_side_by_side(tasks, np.random.default_rng(11), steps=10)
    assert collisions > 0 and proximity > 0
