"""Pong mechanics against hand-computed cases, the demonstrators and the App. D term."""

from __future__ import annotations

import numpy as np
import pytest
from _game_cases import small_recording

from emdp_drive import core
from emdp_drive.errors import ConfigError
from emdp_drive.games import pong
from emdp_drive.games.pong import MissedBall, Pong, ball_step, paddle_step


def test_paddle_moves_with_momentum_and_stops_at_the_walls():
    paddles = np.array([[50.0, 2.0], [134.0, 0.0], [17.0, -4.0]])
    moved = paddle_step(paddles, np.array([1.0, 2.0, -1.0]))
    # vy' = 0.5 vy + 3 cmd; y' = y + vy', clipped to [16, 136] with vy' = 0 when clipped
    np.testing.assert_array_equal(moved, [[54.0, 4.0], [136.0, 0.0], [16.0, 0.0]])


def test_agent_and_demo_action_sets():
    game = Pong()
    assert len(game.agent_actions) == 5 and len(game.demo_actions) == 3
    mapped = [game.agent_actions[i] for i in game.demo_to_agent(np.arange(3))]
    assert mapped == ["stay", "up", "down"]
    paddle = np.array([[80.0, 0.0]] * 5)
    speeds = game.step_responsive(paddle, {}, np.arange(5))[:, 1]
    np.testing.assert_array_equal(speeds, [-6.0, -3.0, 0.0, 3.0, 6.0])  # up is -y
    with pytest.raises(ConfigError):
        game.demo_to_agent(np.array([3]))
    with pytest.raises(ConfigError):
        game.step_responsive(paddle[:1], {}, np.array([5]))


def test_ball_reflects_off_top_and_bottom_walls():
    balls = np.array([[80.0, 18.0, 3.0, -4.0], [80.0, 146.0, 3.0, 4.0]])
    moved, hit1, hit2, scorer = ball_step(balls, np.full(2, 16.0), np.full(2, 16.0))
    # top: y' = 14 < 16 -> 2*16 - 14 = 18; bottom: y'+4 = 154 > 152 -> 2*148 - 150 = 146
    np.testing.assert_array_equal(moved, [[83.0, 18.0, 3.0, 4.0], [83.0, 146.0, 3.0, -4.0]])
    assert not hit1.any() and not hit2.any() and not scorer.any()


def test_ball_returns_off_player1_paddle_with_angle_from_hit_offset():
    ball = np.array([[134.0, 60.0, 4.0, 1.0]])
    moved, hit1, hit2, scorer = ball_step(ball, np.array([56.0]), np.array([16.0]))
    # crosses the face x=140 at y=61; mirrored to 2*136 - 138 = 134, vx -> -(4 + 0.5),
    # vy = 0.5 * ((61 + 2) - (56 + 8)) = -0.5
    np.testing.assert_array_equal(moved, [[134.0, 61.0, -4.5, -0.5]])
    assert hit1.all() and not hit2.any() and scorer[0] == 0
    missed, hit1, _, _ = ball_step(ball, np.array([100.0]), np.array([16.0]))
    np.testing.assert_array_equal(missed, [[138.0, 61.0, 4.0, 1.0]])
    assert not hit1.any()


def test_ball_returns_off_player2_paddle_and_speed_is_capped():
    ball = np.array([[22.0, 60.0, -8.0, 0.0]])
    moved, hit1, hit2, _ = ball_step(ball, np.array([16.0]), np.array([60.0]))
    # face x = 20: x' = 14 -> 2*20 - 14 = 26; |vx| stays at the cap 8; vy = 0.5*(62 - 68)
    np.testing.assert_array_equal(moved, [[26.0, 60.0, 8.0, -3.0]])
    assert hit2.all() and not hit1.any()


def test_scoring_on_either_side():
    balls = np.array([[-2.0, 100.0, -4.0, 0.0], [157.0, 100.0, 4.0, 0.0], [80.0, 100.0, 4.0, 0.0]])
    _, _, _, scorer = ball_step(balls, np.full(3, 16.0), np.full(3, 16.0))
    np.testing.assert_array_equal(scorer, [1, 2, 0])


def test_recorded_scores_count_the_points():
    recording = Pong().play(6, 400, seed=1)
    score = recording.unresponsive["score"]
    steps = np.diff(score, axis=1)
    assert np.all((steps == 0) | (steps == 1)) and np.all(steps.sum(axis=2) <= 1)
    # each point restarts the ball at the centre line
    ball = recording.unresponsive["ball"]
    serves = steps.sum(axis=2) == 1
    np.testing.assert_array_equal(ball[:, 1:][serves][:, 0], (160.0 - 4.0) / 2)
    assert score[:, -1, 0].sum() > 0 and score[:, -1, 1].sum() > 0  # both players score


def test_player1_reacts_to_the_ball():
    recording = small_recording("pong")
    ball_y = recording.unresponsive["ball"][..., 1].ravel()
    paddle_y = recording.responsive[..., 0].ravel()
    assert np.corrcoef(ball_y, paddle_y)[0, 1] > 0.3
    # the two demonstrators have different styles: their paddles do not move alike
    other = recording.unresponsive["paddle2"][..., 0]
    assert not np.allclose(other, recording.responsive[..., 0])


def test_game_ends_at_the_winning_score(monkeypatch):
    monkeypatch.setattr(pong, "WINNING_SCORE", 1)
    recording = Pong().play(4, 300, seed=2)
    lengths = recording.lengths
    assert np.all(lengths < 300)
    for e, length in enumerate(lengths):
        assert recording.unresponsive["score"][e, length - 1].max() == 1
        assert np.all(recording.demo_actions[e, length - 1 :] == -1)
        assert np.all(recording.responsive[e, length:] == recording.responsive[e, length - 1])


def _transition(agent_y, ball_y, hit):
    batch = len(agent_y)
    responsive = np.stack([np.asarray(agent_y, float), np.zeros(batch)], 1)
    ball = np.zeros((batch, 4))
    ball[:, 1] = ball_y
    return core.Transition(
        previous=responsive,
        responsive=responsive,
        expert=responsive,
        unresponsive={"ball": ball, "p1_hit": np.asarray(hit)},
        action=np.zeros(batch, np.int64),
        episode=np.zeros(batch, np.int64),
        step=np.ones(batch, np.int64),
        episode_info={},
    )


def test_missed_ball_termination():
    term = MissedBall()
    # paddle spans [y, y+16); ball spans [by, by+4)
    flags = term(
        _transition([50.0, 50.0, 50.0, 50.0], [60.0, 90.0, 90.0, 47.0], [True, True, False, True])
    )
    np.testing.assert_array_equal(flags, [False, True, False, False])
    assert Pong(terminate_on_miss=False).termination_terms() == []


def test_expert_never_triggers_missed_ball():
    recording = Pong().play(4, 300, seed=3)
    p1_hit = recording.unresponsive["p1_hit"]
    assert p1_hit.any()
    ball_y = recording.unresponsive["ball"][..., 1]
    paddle = recording.responsive[..., 0]
    covered = (ball_y + 4 > paddle) & (ball_y < paddle + 16)
    assert np.all(covered[p1_hit])
