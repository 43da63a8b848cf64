"""Tennis mechanics against hand-computed cases, the demonstrators and the App. D term."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive import core
from emdp_drive.errors import ConfigError
from emdp_drive.games import tennis
from emdp_drive.games.tennis import (
    P1_Y_RANGE,
    SERVE_WAIT,
    SWING_STEPS,
    MissedReturn,
    Tennis,
    _aim,
    ball_flight,
    count_point,
    in_reach,
    player_step,
)


def test_player_moves_swings_and_stays_in_its_half():
    players = np.array(
        [[50.0, 100.0, 0.0], [50.0, 100.0, 0.0], [50.0, 100.0, 2.0], [50.0, 90.0, 0.0]]
    )
    actions = np.array([3, 4, 4, 0])  # right, hit, hit while swinging, up
    moved = player_step(players, actions, P1_Y_RANGE)
    np.testing.assert_array_equal(
        moved,
        [[54.0, 100.0, 0.0], [50.0, 100.0, SWING_STEPS], [50.0, 100.0, 1.0], [50.0, 88.0, 0.0]],
    )


def test_action_sets_are_four_moves_and_hit():
    game = Tennis()
    assert game.agent_actions == ("up", "down", "left", "right", "hit")
    mapped = [game.agent_actions[i] for i in game.demo_to_agent(np.arange(5))]
    assert mapped == ["hit", "up", "right", "left", "down"]
    np.testing.assert_array_equal(game.demo_to_agent(np.array([-1, 0])), [-1, 4])  # padding
    with pytest.raises(ConfigError):
        game.demo_to_agent(np.array([-2]))


def test_ball_flies_under_gravity_and_bounces():
    balls = np.array(
        [[80.0, 100.0, 5.0, 1.0, 2.0, -1.0, 1.0], [80.0, 100.0, 0.5, 0.0, 0.0, -1.0, 1.0]]
    )
    moved, bounced = ball_flight(balls)
    # z' = z + vz, vz' = vz - 0.25; below ground: z'' = -z' * 0.7, vz'' = -vz' * 0.7
    np.testing.assert_allclose(
        moved,
        [[81.0, 102.0, 4.0, 1.0, 2.0, -1.25, 1.0], [80.0, 100.0, 0.35, 0.0, 0.0, 0.875, 1.0]],
        rtol=0,
        atol=1e-12,
    )
    np.testing.assert_array_equal(bounced, [False, True])
    dead = balls.copy()
    dead[:, 6] = 0
    np.testing.assert_array_equal(ball_flight(dead)[0], dead)


def test_reach_box():
    player = np.array([[50.0, 100.0, 1.0]] * 4)  # centre (53, 105)
    balls = np.zeros((4, 7))
    balls[:, :3] = [
        [63.0, 113.0, 16.0],
        [64.0, 105.0, 0.0],
        [53.0, 114.0, 0.0],
        [53.0, 105.0, 17.0],
    ]
    np.testing.assert_array_equal(in_reach(player, balls), [True, False, False, False])


def test_aimed_shot_lands_at_the_target():
    ball = np.array([[80.0, 140.0, 10.0, 0.0, 0.0, 0.0, 1.0]])
    ball[:, 3:6] = _aim(ball, np.array([50.0]), np.array([40.0]), np.array([4.0]))
    for _ in range(60):
        ball, bounced = ball_flight(ball)
        if bounced[0]:
            break
    assert bounced[0]
    assert abs(ball[0, 0] - 50.0) < 2.0 and abs(ball[0, 1] - 40.0) < 5.0


def _score_sequence(winners: list[int]) -> list[tuple[tuple[int, int], tuple[int, int], int]]:
    """(points, games, server) after each point of ``winners``, one game batched."""
    points, games, server = np.zeros((1, 2), np.int64), np.zeros((1, 2), np.int64), np.array([1])
    seen = []
    for w in winners:
        points, games, server, _ = count_point(points, games, server, np.array([w]))
        seen.append((tuple(points[0].tolist()), tuple(games[0].tolist()), int(server[0])))
    return seen


def test_points_count_15_30_40_game_and_pass_the_serve():
    seen = _score_sequence([1, 1, 2, 1, 1])
    # 15-0, 30-0, 30-15, 40-15, game player 1: points reset, the serve passes to player 2
    assert seen == [
        ((1, 0), (0, 0), 1),
        ((2, 0), (0, 0), 1),
        ((2, 1), (0, 0), 1),
        ((3, 1), (0, 0), 1),
        ((0, 0), (1, 0), 2),
    ]
    no_point = count_point(np.array([[2, 1]]), np.array([[3, 3]]), np.array([2]), np.array([0]))
    np.testing.assert_array_equal(no_point[0], [[2, 1]])
    np.testing.assert_array_equal(no_point[2], [2])


def test_deuce_advantage_and_back_to_deuce():
    seen = _score_sequence([1, 1, 1, 2, 2, 2, 1, 2, 2, 2])
    points = [p for p, _, _ in seen]
    # 40-40 is deuce (3-3); advantage player 1 (4-3), back to deuce, advantage player 2, game
    assert points[5] == (3, 3)
    assert points[6] == (4, 3)
    assert points[7] == (3, 3)
    assert points[8] == (3, 4)
    assert seen[9] == ((0, 0), (0, 1), 2)
    assert all(g == (0, 0) for _, g, _ in seen[:9])  # no game before a lead of two


def test_a_set_is_six_games_won_by_two():
    games = np.array([[5, 4], [5, 5], [6, 5], [5, 0]])
    points = np.array([[3, 0], [3, 0], [3, 0], [0, 0]])
    _, games_after, _, set_won = count_point(points, games, np.ones(4, np.int64), np.ones(4))
    np.testing.assert_array_equal(games_after, [[6, 4], [6, 5], [7, 5], [5, 0]])
    np.testing.assert_array_equal(set_won, [True, False, True, False])


def test_recorded_points_and_serves():
    recording = Tennis().play(6, 500, seed=0)
    points = recording.unresponsive["points"]
    games = recording.unresponsive["score"]
    server = recording.unresponsive["server"]
    in_play = recording.unresponsive["ball"][..., 6]
    assert points.max() <= 4 and points.min() >= 0
    # a step ends at most one point: one player's points rise by one, or a game is won
    point_up = np.diff(points, axis=1).clip(0).sum(axis=2)
    game_up = np.diff(games, axis=1).sum(axis=2)
    assert np.all((point_up <= 1) & (game_up <= 1))
    assert game_up.sum() > 0
    # the serve passes exactly when a game is won, never at a point inside a game
    np.testing.assert_array_equal(np.diff(server, axis=1) != 0, game_up == 1)
    ended = (in_play[:, :-1] == 1) & (in_play[:, 1:] == 0)
    for e, t in np.argwhere(ended)[:10]:
        # the ball is dead for SERVE_WAIT steps after the point, then served by the server
        if t + 1 + SERVE_WAIT < in_play.shape[1]:
            assert np.all(in_play[e, t + 1 : t + 1 + SERVE_WAIT] == 0)
            assert in_play[e, t + 1 + SERVE_WAIT] == 1


def test_the_match_ends_with_the_set(monkeypatch):
    monkeypatch.setattr(tennis, "SET_GAMES", 1)  # a set of one game won by two: two games
    recording = Tennis().play(3, 1500, seed=0)
    games = recording.unresponsive["score"]
    assert np.any(recording.lengths < 1500)
    for e, length in enumerate(recording.lengths):
        if length == 1500:
            continue
        assert abs(int(games[e, length - 1, 0]) - int(games[e, length - 1, 1])) >= 2
        assert abs(int(games[e, length - 2, 0]) - int(games[e, length - 2, 1])) < 2
        # padding repeats the last state and carries no demonstrator action
        np.testing.assert_array_equal(
            recording.responsive[e, length:],
            recording.responsive[e, length - 1][None].repeat(1500 - length, 0),
        )
        np.testing.assert_array_equal(
            recording.unresponsive["ball"][e, length:],
            recording.unresponsive["ball"][e, length - 1][None].repeat(1500 - length, 0),
        )
        assert np.all(recording.demo_actions[e, length - 1 :] == -1)
        assert np.all(recording.demo_actions[e, : length - 1] >= 0)


def test_player1_chases_the_ball():
    recording = Tennis().play(4, 400, seed=2)
    p1_hit = recording.unresponsive["p1_hit"]
    assert p1_hit.sum() >= 8
    ball = recording.unresponsive["ball"]
    player = recording.responsive
    assert np.all(player[..., 2][p1_hit] > 0)  # every return comes from a swing
    np.testing.assert_array_equal(in_reach(player[p1_hit], ball[p1_hit]), True)
    assert not np.allclose(recording.unresponsive["player2"][..., 0], player[..., 0])


def test_missed_return_termination():
    player = np.array(
        [[50.0, 100.0, 2.0], [50.0, 100.0, 0.0], [90.0, 100.0, 2.0], [50.0, 100.0, 0.0]]
    )
    ball = np.zeros((4, 7))
    ball[:, :3] = [53.0, 105.0, 2.0]
    transition = core.Transition(
        previous=player,
        responsive=player,
        expert=player,
        unresponsive={"ball": ball, "p1_hit": np.array([True, True, True, False])},
        action=np.zeros(4, np.int64),
        episode=np.zeros(4, np.int64),
        step=np.ones(4, np.int64),
        episode_info={},
    )
    # swinging in reach: returned; not swinging or out of reach: missed; no expert return: fine
    np.testing.assert_array_equal(MissedReturn()(transition), [False, True, True, False])


def test_idle_players_shuffle_instead_of_swinging():
    # a player far from the ball never wastes a swing on an idle step
    recording = Tennis().play(2, 200, seed=5)
    idle_swings = (recording.demo_actions == 0) & (recording.unresponsive["ball"][:, :-1, 6] == 0)
    assert idle_swings.mean() < 0.1
