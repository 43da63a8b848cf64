"""The compiled vehicle scan (``_fused._scan_vehicles``) against the NumPy path where it takes
short cuts: the K-nearest hint, ties in distance, the near-radius cut for collision and
proximity with boxes of very different sizes, and the work space shared between slots."""

from __future__ import annotations

import os

import numpy as np
import pytest

from emdp_drive.envs import DrivingTask, _fused
from emdp_drive.log_replay import DrivingLog
from emdp_drive.observation import ObservationConfig
from emdp_drive.shaping import (
    CollisionTermination,
    ProximityCost,
    position_log_distance,
)

pytestmark = pytest.mark.skipif(not _fused.AVAILABLE, reason="numba is not installed")

TERMS = dict(
    reward_terms=(
        position_log_distance(),
        ProximityCost(min_gap=3.0, time_headway=1.5, min_lateral_gap=0.8, weight=1.0),
    ),
    terminations=(CollisionTermination(),),
)


def dense_mixed_log(seed: int, steps: int = 80, vehicles: int = 24) -> DrivingLog:
    """Tightly packed traffic of cars, motorbikes and 18 m trucks on a 4-lane road at 0-30 m/s,
    with vehicles entering and leaving: near misses, overlaps and proximity costs are common."""
    rng = np.random.default_rng(seed)
    dt = 0.1
    lane = rng.integers(0, 4, vehicles)
    x0 = np.sort(rng.uniform(0, 120, vehicles))
    speed = rng.uniform(0, 30, vehicles)
    t = np.arange(steps)[:, None] * dt
    x = x0 + speed * t + 0.3 * np.sin(t + rng.uniform(0, 6, vehicles))
    y = lane * 3.2 + 0.4 * np.sin(0.7 * t + rng.uniform(0, 6, vehicles))
    heading = np.broadcast_to(rng.normal(0, 0.05, vehicles), (steps, vehicles))
    kind = rng.integers(0, 3, vehicles)  # car, motorbike, truck
    length = np.array([4.5, 2.2, 18.0])[kind]
    width = np.array([1.8, 0.8, 2.6])[kind]
    valid = np.ones((steps, vehicles), bool)
    for n in rng.choice(vehicles, vehicles // 3, replace=False):
        a, b = sorted(rng.integers(0, steps, 2))
        valid[a : b + 1, n] = False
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


def compare_tasks(logs, rng, slots=64, steps=40, **kwargs):
    """Step a NumPy and a compiled task side by side; returns how often collision and proximity
    fired (so a caller can check the case was exercised)."""
    tasks = [
        DrivingTask(logs, ego="all", num_slots=slots, backend=backend, seed=5, **TERMS, **kwargs)
        for backend in ("numpy", "numba")
    ]
    for task in tasks:
        task.reset()
    collisions = proximity = 0
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (slots, 2))
        out = [task.step(task.physical_action(actions)) for task in tasks]
        np.testing.assert_allclose(tasks[0].observe(), tasks[1].observe(), rtol=0, atol=1e-6)
        np.testing.assert_allclose(out[0][0], out[1][0], atol=1e-9)
        np.testing.assert_array_equal(out[0][1], out[1][1])
        np.testing.assert_allclose(out[0][3]["proximity"], out[1][3]["proximity"], atol=1e-12)
        np.testing.assert_array_equal(tasks[0].collided(), tasks[1].collided())
        collisions += int(tasks[1].collided().sum())
        proximity += int((out[1][3]["proximity"] < 0).sum())
        done = out[0][1] | out[0][2]
        for task in tasks:
            task.reset(done)
    return collisions, proximity


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mixed_sizes_and_dense_traffic_equal_the_numpy_path(seed):
    rng = np.random.default_rng(seed)
    collisions, proximity = compare_tasks([dense_mixed_log(seed)], rng)
    assert collisions > 0 and proximity > 0  # both short-cut branches were taken


def test_few_neighbours_and_a_short_range_equal_the_numpy_path():
    rng = np.random.default_rng(7)
    for config in (
        ObservationConfig(num_neighbors=0),  # the ego's own features only
        ObservationConfig(num_neighbors=1, max_range=15.0),
        ObservationConfig(num_neighbors=3, max_range=40.0),
        ObservationConfig(num_neighbors=30, max_range=500.0),  # more than there are vehicles
    ):
        compare_tasks([dense_mixed_log(3)], rng, slots=32, steps=20, observation=config)


def tied_log() -> DrivingLog:
    """An ego at rest at integer coordinates with eight vehicles at exactly the same distance
    (3, 4, 5 triangles) and two farther ones: the K nearest must break ties by column."""
    offsets = [
        (5, 0),
        (3, 4),
        (-3, 4),
        (-5, 0),
        (-3, -4),
        (3, -4),
        (0, 5),
        (0, -5),
        (9, 9),
        (-9, 9),
    ]
    steps = 6
    x = np.zeros((steps, len(offsets) + 1))
    y = np.zeros_like(x)
    for n, (dx, dy) in enumerate(offsets, start=1):
        x[:, n] = 100 + dx
        y[:, n] = 40 + dy
    x[:, 0], y[:, 0] = 100, 40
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


def test_ties_in_distance_are_broken_by_column_as_in_numpy():
    config = ObservationConfig(num_neighbors=4, max_range=20.0)
    tasks = [
        DrivingTask(tied_log(), ego=0, num_slots=2, backend=backend, observation=config)
        for backend in ("numpy", "numba")
    ]
    for task in tasks:
        task.reset(episode=0, start=0)
    numpy_obs, numba_obs = tasks[0].observe(), tasks[1].observe()
    np.testing.assert_array_equal(numpy_obs, numba_obs)
    # the four observed are the first four equidistant columns: (5, 0), (3, 4), (-3, 4), (-5, 0)
    first = numba_obs[0, config.layout()["neighbors"]].reshape(4, 8)
    np.testing.assert_allclose(
        first[:, :2] * config.position_scale, [[5, 0], [3, 4], [-3, 4], [-5, 0]], atol=1e-5
    )


def test_any_hint_gives_the_same_neighbours():
    """The previous K nearest only narrow the candidates: stale, foreign, invalid or the ego's
    own columns as hints change nothing."""
    log = dense_mixed_log(4)
    rng = np.random.default_rng(11)
    fresh = DrivingTask(log, ego="all", num_slots=48, backend="numba", seed=3, **TERMS)
    hinted = DrivingTask(log, ego="all", num_slots=48, backend="numba", seed=3, **TERMS)
    for task in (fresh, hinted):
        task.reset()
    num = hinted.compiled.replay.shape[2]
    k = hinted.compiled.scene.near_index.shape[1]
    slots = np.arange(48)
    for step in range(30):
        if step % 2:  # distinct columns per slot, with -1 mixed in (the documented invariant)
            hints = np.stack([rng.permutation(num)[:k] for _ in slots])
            hints[rng.random(hints.shape) < 0.2] = -1
        else:  # the true nearest but the farthest swapped for the ego's own (hidden) column
            hints = fresh.compiled.scene.near_index.copy()
            last = np.maximum((hints >= 0).sum(1) - 1, 0)
            own = hinted.demos.self_index[hinted.sim.episode]
            hints[slots, last] = np.where((hints == own[:, None]).any(1), hints[slots, last], own)
        hinted.compiled.scene.near_index[:] = hints
        fresh.compiled.scene.near_index[:] = -1
        actions = rng.uniform(-1, 1, (48, 2))
        out = [task.step(task.physical_action(actions)) for task in (fresh, hinted)]
        np.testing.assert_array_equal(fresh.observe(), hinted.observe())
        np.testing.assert_array_equal(
            fresh.compiled.scene.near_index, hinted.compiled.scene.near_index
        )
        np.testing.assert_array_equal(out[0][0], out[1][0])
        done = out[0][1] | out[0][2]
        for task in (fresh, hinted):
            task.reset(done)


def test_serial_work_space_is_one_row_and_parallel_has_one_per_slot():
    log = dense_mixed_log(5)
    serial = DrivingTask(log, ego="all", num_slots=16, backend="numba", threads=1, **TERMS)
    assert serial.compiled.scene.scratch_dist.shape == (1, serial.compiled.replay.shape[2])
    if _fused.threads() > 1:
        parallel = DrivingTask(
            log, ego="all", num_slots=16, backend="numba", threads=_fused.threads(), **TERMS
        )
        assert parallel.compiled.scene.scratch_dist.shape == (16, parallel.compiled.replay.shape[2])


def test_threads_sleep_between_steps_unless_the_user_chose_a_wait_policy(monkeypatch):
    """Spinning OpenMP threads made 2 threads slower than one whenever another process wanted
    a core (issue 17): set_threads asks for a passive wait policy before numba starts its
    threads, and leaves a policy the user set alone."""
    if _fused.threads() < 2:
        pytest.skip("needs NUMBA_NUM_THREADS >= 2")
    import numba

    before = numba.get_num_threads()
    try:
        for preset in (None, "ACTIVE"):
            monkeypatch.setattr(_fused, "_wait_policy_set", [False])
            monkeypatch.delenv("GOMP_SPINCOUNT", raising=False)
            if preset is None:
                monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
            else:
                monkeypatch.setenv("OMP_WAIT_POLICY", preset)
            _fused.set_threads(1)  # one thread: nothing to decide yet
            assert os.environ.get("OMP_WAIT_POLICY") == preset
            _fused.set_threads(2)
            assert numba.get_num_threads() == 2
            assert os.environ["OMP_WAIT_POLICY"] == (preset or "PASSIVE")
    finally:
        numba.set_num_threads(before)


def test_per_step_kernels_are_built_without_reference_counting():
    """With numba's reference counting, every array handed to a helper or read from the Scene
    cost an atomic increment and decrement per slot: 40 % of the step at N = 32. The kernels
    that run per step allocate nothing, so they are built without it (``_fused._hot``)."""
    from emdp_drive.envs import reactive

    kernels = [
        _fused.fused_step,
        _fused.fused_step_parallel,
        _fused.fused_step_reactive,
        _fused.fused_step_reactive_parallel,
        _fused.fused_observe,
        _fused.fused_reset,
        _fused.scale_actions,
        reactive.update_slot,
        reactive.overlay_slot,
    ]
    for kernel in kernels:
        assert kernel.targetoptions.get("_nrt") is False, kernel.py_func.__name__
