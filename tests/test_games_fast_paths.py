"""The shortcuts of the batched game step against the plain paths they replace.

Surround's in-place redraw (:meth:`Surround.draw_step`) against a full NumPy draw of the
stitched state after every step, the frame stacks rebuilt from its undo logs (compiled finish
pass and NumPy gather) against stacks of full draws, the start-frame cache and the fused
auto-reset against the NumPy ring, the compiled start sampling against
``StitchedSim.sample_starts`` in NumPy, and the lazily gathered expert of
:class:`emdp_drive.core.Transition` against the full gather.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _game_cases import small_recording

from emdp_drive import core
from emdp_drive.errors import ConfigError
from emdp_drive.games import _paint, make_game
from emdp_drive.games import surround as S
from emdp_drive.games.render import Canvas
from emdp_drive.games.vec_env import GameTask, GameVecEnv

compiled_only = pytest.mark.skipif(not _paint.AVAILABLE, reason="numba (the 'fast' extra) missing")


def _full_draw(game, responsive, unresponsive) -> np.ndarray:
    canvas = Canvas(len(responsive), backend="numpy")
    game.draw(canvas, np.asarray(responsive), {k: np.asarray(v) for k, v in unresponsive.items()})
    return canvas.pixels


def _reference_stacks(game, history, ages, frame_stack):
    """The oldest-first stacks [B, K, 80, 80] from full draws: ``history`` holds each step's
    full frames [B, 80, 80] (newest last), ``ages`` [B] the frames since each slot's start."""
    batch = len(ages)
    stacks = np.empty((batch, frame_stack, 80, 80), np.uint8)
    for b in range(batch):
        for k in range(frame_stack):
            behind = min(frame_stack - 1 - k, ages[b])
            stacks[b, k] = history[-1 - behind][b]
    return stacks


def _check_rollout(task, steps, seed, before_step=None):
    """Step ``task`` with random actions and auto-reset, checking every step that each slot's
    newest ring frame is its full draw and that the stacks (compiled finish pass, NumPy
    gather, the finished slots' last ones) are those of full draws. ``before_step(step)`` may
    change things first. Returns the counts of slots repainted in place and drawn in full."""
    game, sim, stack = task.game, task.sim, task.frame_stack
    batch = task.num_slots
    history = [_full_draw(game, sim.responsive, sim.unresponsive)]
    ages = np.zeros(batch, np.int64)
    rng = np.random.default_rng(seed)
    in_place = full = 0
    for step in range(steps):
        if before_step is not None:
            before_step(step)
        result = task.step(rng.integers(0, len(game.agent_actions), batch))
        logged = task._undo_count[task._log_head] >= 0
        in_place += int(logged.sum())
        full += int((~logged).sum())
        history.append(_full_draw(game, sim.responsive, sim.unresponsive))
        ages = np.minimum(ages + 1, stack - 1)
        np.testing.assert_array_equal(task.newest_frames(), history[-1])
        before = _reference_stacks(game, history, ages, stack)
        np.testing.assert_array_equal(task.observe(), before)
        slots, final, out = task.finish_step(result.terminated | result.truncated)
        np.testing.assert_array_equal(final, before[slots])
        history[-1] = _full_draw(game, sim.responsive, sim.unresponsive)  # the new starts
        ages[slots] = 0
        expected = _reference_stacks(game, history, ages, stack)
        np.testing.assert_array_equal(out, expected)
        np.testing.assert_array_equal(task.observe(), expected)
    return in_place, full


@compiled_only
@pytest.mark.parametrize("frame_stack", [1, 3, 4])
def test_surround_redraw_and_undo_logs_equal_full_draws_every_step(frame_stack):
    """The in-place redraw gives each slot's full draw, and the stacks built from the undo
    logs (compiled finish pass and the NumPy gather) are the stacks of full draws."""
    task = GameTask("surround", 48, small_recording("surround"), seed=4, frame_stack=frame_stack)
    task.reset()
    in_place, full = _check_rollout(task, 60, seed=0)
    assert in_place == 60 * 48 and full == 0
    assert np.all(task._head == task._head[0])  # every slot was repainted in place


@compiled_only
@pytest.mark.parametrize("entries", [1, 5, 8])
def test_mixed_in_place_and_full_draws_give_the_full_draw_stacks(entries, monkeypatch):
    """Slots drawn in full (heads put off the grid, logs too small, steps without
    draw_step) between in-place repaints: the slots' ring positions move apart and the
    stacks still are those of full draws."""
    from emdp_drive.games import task as game_task

    monkeypatch.setattr(game_task, "UNDO_ENTRIES", entries)
    task = GameTask("surround", 16, small_recording("surround"), seed=2, frame_stack=4)
    task.reset()
    game, sim = task.game, task.sim
    rng = np.random.default_rng(1)
    spread = []

    def before_step(step):
        spread.append(not np.all(task._head == task._head[0]))
        if step % 5 == 1:  # heads off the grid: the redraw draws these slots in full
            off = rng.choice(16, 3, replace=False)
            sim.responsive[off, S.HEAD_X] = [-1.0, S.GRID_W, -3.0]
        vars(game).pop("draw_step", None)
        if step % 7 == 3:  # no incremental draw: every slot drawn in full
            game.draw_step = lambda *args: False

    in_place, full = _check_rollout(task, 40, seed=1, before_step=before_step)
    assert full > 0 and (in_place > 0) == (entries > 4)
    assert any(spread) or entries < 5


@compiled_only
@pytest.mark.parametrize("entries", [8, 16])
def test_surround_redraw_of_recorded_trails_that_change_many_cells(entries, monkeypatch):
    """A recording whose player-2 trail changes by up to 9 cells a step (listed cells, the
    scan past the list, repaints on a copy when the log is too small)."""
    from emdp_drive.games import task as game_task

    monkeypatch.setattr(game_task, "UNDO_ENTRIES", entries)
    recording = small_recording("surround")
    trail = recording.unresponsive["opponent_trail"].copy()
    rng = np.random.default_rng(3)
    for step in range(5, trail.shape[1], 3):
        extra = rng.integers(0, 9)  # cells lit from this step on
        rows, cols = rng.integers(0, S.GRID_H, extra), rng.integers(0, S.GRID_W, extra)
        trail[:, step:, rows, cols] = True
    unresponsive = {**recording.unresponsive, "opponent_trail": trail}
    doctored = dataclasses.replace(recording, unresponsive=unresponsive)
    changes = S._recorded_rows(doctored.to_demonstrations())[2].reshape(trail.shape[:2] + (-1,))
    assert changes[:, 1:, 0].max() > S._LISTED  # some steps go past the list
    task = GameTask("surround", 32, doctored, seed=5, frame_stack=3)
    task.reset()
    in_place, full = _check_rollout(task, 50, seed=2)
    assert in_place > 0 and (full > 0) == (entries == 8)


@pytest.mark.parametrize("compiled", [True, False])
def test_undo_logs_are_undone_last_entry_first(compiled, monkeypatch):
    """The stack gather on hand-made ring positions and logs (a block logged twice, a step
    without a log, a slot younger than the stack), compiled and NumPy, against the rule."""
    if compiled and not _paint.AVAILABLE:
        pytest.skip("numba missing")
    if not compiled:
        monkeypatch.setattr(_paint, "AVAILABLE", False)
    task = GameTask("surround", 3, small_recording("surround"), seed=0, frame_stack=3)
    task.reset()
    rng = np.random.default_rng(0)
    task._ring[...] = rng.integers(0, 256, task._ring.shape, dtype=np.uint8)
    task._head[:] = [0, 1, 2]
    task._age[:] = [2, 1, 2]
    task._log_head = 1
    count, first, level = task._undo_count, task._undo_first, task._undo_level
    cell = 30 * 80 + 12
    count[:] = -1
    count[1, 0], first[1, 0, :2], level[1, 0, :2] = 2, [cell, cell], [10, 20]  # twice
    count[0, 0], first[0, 0, 0], level[0, 0, 0] = 1, 5 * 80 + 70, 33
    count[1, 2] = 0  # a step that changed nothing
    _, _, out = task.finish_step(np.zeros(3, bool))
    ring = task._ring
    # slot 0: both steps logged
    newest = ring[0, 0]
    middle = newest.copy()
    middle[30:33, 12:15] = 10  # undone last entry first: 20, then 10
    oldest = middle.copy()
    oldest[5:8, 70:73] = 33
    np.testing.assert_array_equal(out[0], np.stack([oldest, middle, newest]))
    # slot 1: the newest step kept no log (frame one position back); one frame since start
    np.testing.assert_array_equal(out[1], np.stack([ring[0, 1], ring[0, 1], ring[1, 1]]))
    # slot 2: an empty log, then none
    np.testing.assert_array_equal(out[2], np.stack([ring[1, 2], ring[2, 2], ring[2, 2]]))
    np.testing.assert_array_equal(task.observe(), out)


@compiled_only
def test_surround_redraw_draws_slots_with_heads_off_the_grid_in_full():
    task = GameTask("surround", 16, small_recording("surround"), seed=2, frame_stack=2)
    task.reset()
    game, sim = task.game, task.sim
    ring = task._ring.copy()
    head = task._head.copy()
    before = task.newest_frames()
    result = sim.step(np.ones(16, np.int64))
    # move some heads off the grid (and back onto it as seen from the frame before)
    sim.responsive[:4, S.HEAD_X] = [-1.0, S.GRID_W, 3.0, -7.5]
    sim.responsive[2, S.HEAD_Y] = S.GRID_H + 2
    undo = _undo_log(16)
    count = undo[0]
    assert game.draw_step(ring, head, sim, result.transition.previous, undo)
    rows = np.arange(16)
    np.testing.assert_array_equal(
        ring[head, rows], _full_draw(game, sim.responsive, sim.unresponsive)
    )
    off = np.arange(16) < 4
    np.testing.assert_array_equal(head[off], (task._head[off] + 1) % 2)  # drawn in full
    np.testing.assert_array_equal(head[~off], task._head[~off])  # repainted in place
    np.testing.assert_array_equal(ring[task._head[off], rows[off]], before[off])  # kept
    assert np.all(count[off] == -1) and np.all(count[~off] >= 0)


def _undo_log(batch: int, entries: int = 8):
    return (np.full(batch, -1, np.int64), np.zeros((batch, entries + 1), np.int64)) + (
        np.zeros((batch, entries + 1), np.uint8),
    )


def test_surround_redraw_declines_without_numba(monkeypatch):
    task = GameTask("surround", 4, small_recording("surround"), seed=0)
    task.reset()
    ring, head = task._ring.copy(), task._head.copy()
    result = task.sim.step(np.zeros(4, np.int64))
    monkeypatch.setattr(_paint, "AVAILABLE", False)
    undo = _undo_log(4)
    assert not task.game.draw_step(ring, head, task.sim, result.transition.previous, undo)
    assert np.all(undo[0] == -1)
    np.testing.assert_array_equal(ring, task._ring)
    np.testing.assert_array_equal(head, task._head)


@compiled_only
def test_surround_redraw_rejects_buffers_of_another_shape():
    task = GameTask("surround", 4, small_recording("surround"), seed=0)
    task.reset()
    result = task.sim.step(np.zeros(4, np.int64))
    previous = result.transition.previous
    with pytest.raises(ConfigError, match="head"):
        task.game.draw_step(task._ring, task._head[:3], task.sim, previous, _undo_log(4))
    count, first, _ = _undo_log(4)
    with pytest.raises(ConfigError, match="undo"):
        task.game.draw_step(task._ring, task._head, task.sim, previous, (count, first, first))


def test_default_port_has_no_incremental_draw():
    task = GameTask("pong", 2, small_recording("pong"), seed=0)
    task.reset()
    result = task.sim.step(np.zeros(2, np.int64))
    previous = result.transition.previous
    assert not task.game.draw_step(task._ring, task._head, task.sim, previous, _undo_log(2))


@pytest.mark.parametrize("compiled", [True, False])
def test_start_cache_and_fused_reset_match_fresh_draws(compiled, monkeypatch):
    if compiled and not _paint.AVAILABLE:
        pytest.skip("numba missing")
    if not compiled:
        monkeypatch.setattr(_paint, "AVAILABLE", False)
    env = GameVecEnv("surround", 24, small_recording("surround"), seed=9, frame_stack=3)
    task = env.task
    game = task.game
    rng = np.random.default_rng(3)
    obs = env.reset()
    resets = 0
    for _ in range(50):
        before = obs
        obs, _, dones, infos = env.step(rng.integers(0, 3, 24))
        sim = task.sim
        for i in np.flatnonzero(dones):
            resets += 1
            start = _full_draw(
                game,
                sim.responsive[i : i + 1],
                {k: v[i : i + 1] for k, v in sim.unresponsive.items()},
            )[0]
            np.testing.assert_array_equal(obs[i], np.broadcast_to(start, obs[i].shape))
            final = infos[i]["terminal_observation"]
            np.testing.assert_array_equal(final[:-1], before[i, 1:])
    assert resets > 10
    assert task._start_known.any()


def test_start_cache_is_skipped_when_too_large(monkeypatch):
    from emdp_drive.games import task as game_task

    monkeypatch.setattr(game_task, "START_CACHE_BYTES", 0)
    plain = GameVecEnv("surround", 8, small_recording("surround"), seed=1)
    monkeypatch.undo()
    cached = GameVecEnv("surround", 8, small_recording("surround"), seed=1)
    assert plain.task._start_known.size == 0 and cached.task._start_known.size > 0
    rng = np.random.default_rng(0)
    np.testing.assert_array_equal(plain.reset(), cached.reset())
    for _ in range(30):
        actions = rng.integers(0, 3, 8)
        left, right = plain.step(actions), cached.step(actions)
        for a, b in zip(left[:3], right[:3], strict=True):
            np.testing.assert_array_equal(a, b)


def test_lazy_expert_matches_the_full_gather():
    recording = small_recording("surround")
    game = make_game("surround")
    sim = core.StitchedSim(
        recording.to_demonstrations(),
        game.kernel(),
        num_slots=6,
        reward_terms=[core.LogDistance(game.distance_weights)],
        seed=0,
    )
    sim.reset()
    result = sim.step(np.zeros(6, np.int64))
    transition = result.transition
    full = recording.responsive[sim.episode, sim.step_index]
    columns = np.array([0, 3, 7])
    np.testing.assert_array_equal(transition.expert_columns(columns), full[:, columns])
    np.testing.assert_array_equal(transition.expert, full)
    np.testing.assert_array_equal(sim.expert, full)
    # the rows are a snapshot: resetting the slots later does not move them
    sim.reset()
    np.testing.assert_array_equal(transition.expert, full)
    with pytest.raises(AttributeError):
        transition.expert = full  # type: ignore[misc]
    import pickle

    restored = pickle.loads(pickle.dumps(transition))
    np.testing.assert_array_equal(restored.expert, full)


def test_log_distance_on_columns_equals_full_distance():
    rng = np.random.default_rng(5)
    weights = (1.0, 0.0, 2.0, 0.0, 0.5)
    angular = (False, False, True, True, False)
    term = core.LogDistance(weights=weights, angular=angular)
    simulated, expert = rng.normal(size=(2, 7, 5)) * 4
    transition = core.Transition(
        previous=simulated,
        responsive=simulated,
        expert=expert,
        unresponsive={},
        action=np.zeros(7, np.int64),
        episode=np.zeros(7, np.int64),
        step=np.ones(7, np.int64),
        episode_info={},
    )
    diff = simulated - expert
    diff[:, 2:4] = (diff[:, 2:4] + np.pi) % (2 * np.pi) - np.pi
    expected = -np.sqrt(np.sum((diff * np.array(weights)) ** 2, axis=1))
    np.testing.assert_allclose(term(transition), expected, rtol=1e-12)
    np.testing.assert_array_equal(term(transition), -term.distance(simulated, expert))
    with pytest.raises(Exception, match="expert"):
        core.Transition(simulated, simulated, None, {}, np.zeros(7), np.zeros(7), np.ones(7), {})


@pytest.mark.parametrize("seed", [0, 11])
def test_compiled_start_sampling_draws_the_numpy_starts(seed, monkeypatch):
    """``StitchedSim.sample_starts`` compiled and in NumPy: the same (episode, start) pairs
    and the same stream counters, over many masked draws."""
    recording = small_recording("surround")
    game = make_game("surround")

    def sim() -> core.StitchedSim:
        return core.StitchedSim(
            recording.to_demonstrations(), game.kernel(), num_slots=300, seed=seed
        )

    compiled, plain = sim(), sim()
    rng = np.random.default_rng(seed)
    for _ in range(50):
        mask = rng.random(300) < rng.uniform(0.0, 1.0)
        left = compiled.sample_starts(mask)
        with monkeypatch.context() as patch:
            patch.setattr(core, "_draw_starts_compiled", lambda: None)
            right = plain.sample_starts(mask)
        for a, b in zip(left, right, strict=True):
            np.testing.assert_array_equal(a, b)
            assert a.dtype == b.dtype
        np.testing.assert_array_equal(compiled._draws, plain._draws)
    assert compiled._draws.max() > 20
    last = recording.lengths[left[0]] - 2
    assert np.all((left[1] >= 0) & (left[1] <= last))
