"""The shortcuts of the batched game step against the plain paths they replace.

Surround's incremental redraw (:meth:`Surround.draw_step`) against a full NumPy draw of the
stitched state after every step, the start-frame cache and the fused auto-reset against the
NumPy ring, and the lazily gathered expert of :class:`emdp_drive.core.Transition` against the
full gather.
"""

from __future__ import annotations

import numpy as np
import pytest
from _game_cases import small_recording

from emdp_drive import core
from emdp_drive.games import _paint, make_game
from emdp_drive.games import surround as S
from emdp_drive.games.render import Canvas
from emdp_drive.games.vec_env import GameTask, GameVecEnv, autoreset_step

compiled_only = pytest.mark.skipif(not _paint.AVAILABLE, reason="numba (the 'fast' extra) missing")


def _full_draw(game, responsive, unresponsive) -> np.ndarray:
    canvas = Canvas(len(responsive), backend="numpy")
    game.draw(canvas, np.asarray(responsive), {k: np.asarray(v) for k, v in unresponsive.items()})
    return canvas.pixels


@compiled_only
@pytest.mark.parametrize("frame_stack", [1, 3])
def test_surround_redraw_equals_full_draw_every_step(frame_stack):
    task = GameTask("surround", 48, small_recording("surround"), seed=4, frame_stack=frame_stack)
    task.reset()
    rng = np.random.default_rng(0)
    redrawn = 0
    for _ in range(60):
        autoreset_step(task, rng.integers(0, 3, 48))
        redrawn += 1
        sim = task.sim
        # the newest ring frame is the frame of every slot's current state (reset or not)
        np.testing.assert_array_equal(
            task._ring[task._head], _full_draw(task.game, sim.responsive, sim.unresponsive)
        )
    assert redrawn == 60


@compiled_only
def test_surround_redraw_draws_slots_with_heads_off_the_grid_in_full():
    task = GameTask("surround", 16, small_recording("surround"), seed=2, frame_stack=2)
    task.reset()
    game, sim = task.game, task.sim
    before = task._ring[task._head].copy()
    result = sim.step(np.ones(16, np.int64))
    # move some heads off the grid (and back onto it as seen from the frame before)
    sim.responsive[:4, S.HEAD_X] = [-1.0, S.GRID_W, 3.0, -7.5]
    sim.responsive[2, S.HEAD_Y] = S.GRID_H + 2
    canvas = Canvas(16)
    assert game.draw_step(canvas, before, sim, result.transition.previous)
    np.testing.assert_array_equal(canvas.pixels, _full_draw(game, sim.responsive, sim.unresponsive))


def test_surround_redraw_declines_without_numba(monkeypatch):
    task = GameTask("surround", 4, small_recording("surround"), seed=0)
    task.reset()
    before = task._ring[task._head].copy()
    result = task.sim.step(np.zeros(4, np.int64))
    monkeypatch.setattr(_paint, "AVAILABLE", False)
    assert not task.game.draw_step(Canvas(4), before, task.sim, result.transition.previous)


def test_default_port_has_no_incremental_draw():
    task = GameTask("pong", 2, small_recording("pong"), seed=0)
    task.reset()
    before = task._ring[task._head].copy()
    result = task.sim.step(np.zeros(2, np.int64))
    assert not task.game.draw_step(Canvas(2), before, task.sim, result.transition.previous)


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
    from emdp_drive.games import vec_env

    monkeypatch.setattr(vec_env, "START_CACHE_BYTES", 0)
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
