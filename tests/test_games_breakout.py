"""Breakout mechanics against hand-computed cases, the demonstrator and the App. D term."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive import core
from emdp_drive.errors import ConfigError
from emdp_drive.games import breakout
from emdp_drive.games.breakout import (
    COLS,
    ROW_POINTS,
    ROWS,
    Breakout,
    MissedBall,
    ball_step,
    racket_step,
)


def _ball(x, y, vx, vy, in_play=1.0):
    return np.array([[x, y, vx, vy, in_play]])


def _no_bricks(batch=1):
    return np.zeros((batch, ROWS, COLS), bool)


def test_racket_moves_and_clips_at_the_walls():
    rackets = np.array([[80.0, 0.0], [130.0, 0.0], [10.0, 0.0]])
    moved = racket_step(rackets, np.array([-3.0, 9.0, -6.0]))
    # x in [8, 152 - 16]; vx is the displacement actually made
    np.testing.assert_array_equal(moved, [[77.0, -3.0], [136.0, 6.0], [8.0, -2.0]])


def test_action_sets():
    game = Breakout()
    assert len(game.agent_actions) == 7 and game.demo_actions == ("NOOP", "FIRE", "RIGHT", "LEFT")
    mapped = [game.agent_actions[i] for i in game.demo_to_agent(np.arange(4))]
    assert mapped == ["stay", "stay", "right", "left"]
    speeds = game.step_responsive(np.array([[80.0, 0.0]] * 7), {}, np.arange(7))[:, 1]
    np.testing.assert_array_equal(speeds, [-9, -6, -3, 0, 3, 6, 9])
    with pytest.raises(ConfigError):
        game.demo_to_agent(np.array([4]))


@pytest.mark.parametrize(
    ("ball", "expected"),
    [
        (_ball(10, 100, -4, 3), [10, 103, 4, 3, 1]),  # left wall: x' = 6 -> 2*8 - 6
        (_ball(146, 100, 3, 3), [147, 103, -3, 3, 1]),  # right: x'+4 = 153 > 152 -> 296 - 149
        (_ball(80, 22, 0, -4), [80, 22, 0, 4, 1]),  # top: y' = 18 -> 2*20 - 18
    ],
)
def test_ball_reflects_off_the_walls(ball, expected):
    moved, _, points, hit, lost = ball_step(ball, _no_bricks(), np.array([20.0]))
    np.testing.assert_array_equal(moved[0], expected)
    assert points[0] == 0 and not hit[0] and not lost[0]


def test_brick_is_removed_scored_and_bounces_the_ball():
    bricks = np.ones((1, ROWS, COLS), bool)
    # centre after the move (36, 73) is in row floor((73-40)/6) = 5, column floor((36-8)/8) = 3
    moved, new_bricks, points, _, _ = ball_step(_ball(34, 75, 0, -4), bricks, np.array([20.0]))
    assert not new_bricks[0, 5, 3] and new_bricks.sum() == ROWS * COLS - 1
    assert bricks.all()  # input untouched
    assert points[0] == 1
    np.testing.assert_array_equal(moved[0], [34, 71, 0, 4, 1])
    # a top-row brick is worth 7 and speeds the ball up
    moved, new_bricks, points, _, _ = ball_step(_ball(34, 43, 1, -3), bricks, np.array([20.0]))
    assert not new_bricks[0, 0, 3] and points[0] == 7
    np.testing.assert_array_equal(moved[0], [35, 40, 1, 5.5, 1])
    # without that brick the ball flies on
    moved, _, points, _, _ = ball_step(_ball(34, 75, 0, -4), _no_bricks(), np.array([20.0]))
    assert points[0] == 0 and moved[0, 3] == -4


def test_racket_bounce_angle_and_lost_ball():
    moved, _, _, hit, lost = ball_step(_ball(80, 141, 1, 4), _no_bricks(), np.array([72.0]))
    # bottom crosses y=148 at x' = 81 over the racket [72, 88): y'' = 2*144 - 145,
    # vx = 0.4 * ((81 + 2) - (72 + 8))
    np.testing.assert_allclose(moved[0], [81, 143, 0.4 * 3, -4, 1], rtol=0, atol=1e-12)
    assert hit[0] and not lost[0]
    moved, _, _, hit, lost = ball_step(_ball(80, 158, 0, 4), _no_bricks(), np.array([8.0]))
    assert lost[0] and not hit[0]
    np.testing.assert_array_equal(moved[0], np.zeros(5))  # parked until the next FIRE
    parked = _ball(5, 5, 1, 1, in_play=0.0)
    moved, _, _, _, _ = ball_step(parked, _no_bricks(), np.array([8.0]))
    np.testing.assert_array_equal(moved, parked)


def test_recorded_score_is_the_points_of_removed_bricks():
    recording = Breakout().play(4, 300, seed=0)
    bricks = recording.unresponsive["bricks"]
    removed = bricks[:, :-1] & ~bricks[:, 1:]
    rebuilt = (~bricks[:, :-1] & bricks[:, 1:]).any(axis=(2, 3))
    points = (removed * ROW_POINTS[None, None, :, None]).sum(axis=(2, 3))
    gained = np.diff(recording.unresponsive["score"], axis=1)
    assert gained.sum() > 0
    np.testing.assert_array_equal(gained[~rebuilt], points[~rebuilt])


def test_game_over_when_the_lives_run_out(monkeypatch):
    monkeypatch.setattr(breakout, "LIVES", 1)
    recording = Breakout().play(6, 500, seed=4)
    over = recording.lengths < 500
    assert over.any()
    for e in np.flatnonzero(over):
        length = recording.lengths[e]
        assert recording.unresponsive["lives"][e, length - 1] == 0
        assert np.all(recording.demo_actions[e, length - 1 :] == -1)


def test_missed_ball_termination_and_expert_never_misses():
    recording = Breakout().play(3, 300, seed=1)
    hit = recording.unresponsive["racket_hit"]
    assert hit.any()
    ball_x = recording.unresponsive["ball"][..., 0]
    racket = recording.responsive[..., 0]
    covered = (ball_x + 4 > racket) & (ball_x < racket + 16)
    assert np.all(covered[hit])
    e, t = np.argwhere(hit)[0]
    agent = recording.responsive[e, t].copy()
    for shift, expected in ((0.0, False), (40.0, True)):
        moved = agent.copy()
        moved[0] = np.clip(agent[0] + shift if agent[0] < 80 else agent[0] - shift, 8, 136)
        transition = core.Transition(
            previous=moved[None],
            responsive=moved[None],
            expert=agent[None],
            unresponsive={k: v[e : e + 1, t] for k, v in recording.unresponsive.items()},
            action=np.zeros(1, np.int64),
            episode=np.zeros(1, np.int64),
            step=np.ones(1, np.int64),
            episode_info={},
        )
        assert bool(MissedBall()(transition)[0]) is expected
