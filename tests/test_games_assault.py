"""Assault: shots hitting ships, enemy shots hitting the cannon, moves, firing rules by hand; a
pixel-exact frame; the demonstrator's actions reproducing the cannon; determinism of play()."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from emdp_drive.games import assault as A
from emdp_drive.games.render import DIGIT_FONT, Canvas

GAME = A.Assault()
NOOP, SHOOT = 0, 7


def cannon(x=40, cooldown=0, freeze=0, lives=3, score=0, taken=0, shots=()):
    state = np.zeros(len(GAME.responsive_fields))
    state[: A.SHOTS] = [x, cooldown, freeze, lives, score, taken]
    for k, (sx, sy) in enumerate(shots):
        state[A.SHOTS + 3 * k : A.SHOTS + 3 * k + 3] = [sx, sy, 1.0]
    return state


def replay(ships=(), enemy_shots=(), mothership=(40, 1)):
    out = {
        "mothership": np.array([mothership], np.float64),
        "enemies": np.zeros((1, A.NUM_ENEMIES, 4)),
        "enemy_shots": np.zeros((1, A.NUM_ENEMY_SHOTS, 3)),
    }
    for k, ship in enumerate(ships):
        out["enemies"][0, k] = ship
    for k, (sx, sy) in enumerate(enemy_shots):
        out["enemy_shots"][0, k] = [sx, sy, 1.0]
    return out


def step(state, action=NOOP, **objects):
    return GAME.step_responsive(state[None], replay(**objects), np.array([action]))[0]


@pytest.mark.parametrize(
    ("ship", "hit"),
    [
        ((42, 27, 1, 1), True),  # the shot sweeps rows 26..30, the ship covers 25..29
        ((44, 27, 1, 1), True),  # column 40 is the ship's left edge
        ((45, 27, 1, 1), False),
        ((40, 24, 1, 1), True),  # rows 22..26 touch the sweep's top
        ((40, 23, 1, 1), False),  # rows 21..25: reached next step
        ((40, 32, 1, 1), True),  # rows 30..34 touch the sweep's bottom
        ((40, 33, 1, 1), False),  # already below the shot
        ((42, 27, 1, 0), False),  # a destroyed ship is not there
    ],
)
def test_shot_hits_a_ship_in_its_sweep(ship, hit):
    nxt = step(cannon(shots=[(40, 30)]), ships=[ship])
    assert nxt[A.SCORE] == float(hit)
    shot = tuple(nxt[A.SHOTS : A.SHOTS + 3])
    assert shot == ((0.0, 0.0, 0.0) if hit else (40.0, 26.0, 1.0))


@pytest.mark.parametrize(
    ("enemy_shot", "hit"),
    [
        ((44, 68), True),  # falls through rows 68..70, the cannon spans 70..74, columns 36..44
        ((45, 68), False),
        ((36, 68), True),
        ((40, 67), False),
        ((40, 74), True),
        ((40, 75), False),
    ],
)
def test_enemy_shot_hits_the_cannon_where_it_moved(enemy_shot, hit):
    nxt = step(cannon(x=39), 4, enemy_shots=[enemy_shot])  # right_1: the cannon is at 40 now
    assert nxt[A.X] == 40
    assert (nxt[A.LIVES_LEFT], nxt[A.TAKEN], nxt[A.FROZEN]) == (
        (2.0, 1.0, A.FREEZE) if hit else (3.0, 0.0, 0.0)
    )
    term = A.ShotDown()(SimpleNamespace(previous=cannon(x=39)[None], responsive=nxt[None]))
    np.testing.assert_array_equal(term, [hit])


def test_frozen_cannon_cannot_move_shoot_or_be_hit():
    state = cannon(x=40, freeze=5)
    for action in range(8):
        nxt = step(state, action, enemy_shots=[(40, 69)])
        assert nxt[A.X] == 40 and nxt[A.FROZEN] == 4 and nxt[A.LIVES_LEFT] == 3
        assert nxt[A.SHOTS + 2] == 0.0


@pytest.mark.parametrize(
    ("action", "start", "end"),
    [(0, 40, 40), (1, 40, 39), (2, 40, 38), (3, 40, 37), (4, 40, 41), (5, 40, 42), (6, 40, 43)]
    + [(3, A.X_MIN + 1, A.X_MIN), (6, A.X_MAX - 1, A.X_MAX), (7, 40, 40)],
)
def test_moves_at_seven_speeds(action, start, end):
    assert step(cannon(x=start), action)[A.X] == end


def test_firing_needs_cooldown_and_a_free_slot():
    state = step(cannon(x=30), SHOOT)
    assert tuple(state[A.SHOTS : A.SHOTS + 3]) == (30.0, A.SHOT_SPAWN_Y, 1.0)
    assert state[A.COOL] == A.FIRE_COOLDOWN
    assert step(state, SHOOT)[A.SHOTS + 5] == 0.0  # cooling down: no second shot
    both = cannon(x=30, shots=[(30, 50), (30, 40)])
    assert tuple(step(both, SHOOT)[A.SHOTS + 2 :: 3]) == (1.0, 1.0)  # still two, both moved
    # a shot leaving the top frees its slot, which the new shot takes
    nxt = step(cannon(x=30, shots=[(20, A.TOP_Y + 3), (25, 40)]), SHOOT)
    np.testing.assert_array_equal(nxt[A.SHOTS :], [30, A.SHOT_SPAWN_Y, 1, 25, 36, 1])
    assert step(cannon(x=30, shots=[(20, A.TOP_Y + 4)]), NOOP)[A.SHOTS + 1] == A.TOP_Y


def glyph(frame, digit, x, y, value):
    frame[y : y + 5, x : x + 3][DIGIT_FONT[digit]] = value


@pytest.mark.parametrize("frozen", [False, True])
def test_frame_is_pixel_exact(frozen):
    state = cannon(x=40, lives=2, score=5, freeze=3 if frozen else 0, shots=[(30, 40)])
    objects = replay(
        ships=[(50, 30, 1, 1), (10, 30, 1, 0)], enemy_shots=[(60, 50)], mothership=(20, 1)
    )
    canvas = Canvas(1)
    GAME.draw(canvas, state[None], objects)
    expected = np.zeros((80, 80), np.uint8)
    glyph(expected, 5, 10, 1, A.SHOT)
    expected[8:13, 12:29] = A.MOTHERSHIP
    expected[28:33, 46:55] = A.ENEMY
    expected[50:53, 60] = A.ENEMY_SHOT
    expected[40:43, 30] = A.SHOT
    level = A.CANNON_FROZEN if frozen else A.CANNON
    expected[70:75, 36:45] = level
    expected[67:75, 40] = level
    expected[76, :] = A.GROUND
    expected[77:79, 2:4] = A.CANNON
    expected[77:79, 6:8] = A.CANNON
    np.testing.assert_array_equal(canvas.pixels[0], expected)


@pytest.fixture(scope="module")
def recording():
    return GAME.play(6, 300, seed=8)


def test_demonstrator_actions_reproduce_the_cannon(recording):
    agent = GAME.demo_to_agent(recording.demo_actions)
    assert np.all(agent[recording.demo_actions < 0] == -1)
    for t in range(recording.max_length - 1):
        valid = t < recording.lengths - 1
        if not valid.any():
            break
        objects = {k: v[valid, t] for k, v in recording.unresponsive.items()}
        nxt = GAME.step_responsive(recording.responsive[valid, t], objects, agent[valid, t])
        np.testing.assert_array_equal(nxt, recording.responsive[valid, t + 1])
    np.testing.assert_array_equal(
        np.unique(recording.demo_actions[recording.demo_actions >= 0]), [0, 1, 2, 3]
    )
    final = recording.responsive[np.arange(recording.num_episodes), recording.lengths - 1]
    assert final[:, A.SCORE].sum() > 0 and final[:, A.TAKEN].sum() > 0
    # a game ends when the last life is lost, else at max_len
    over = final[:, A.LIVES_LEFT] == 0
    assert np.all(over | (recording.lengths == recording.max_length))


def test_full_game_removes_struck_ships_and_spent_enemy_shots(recording):
    ships = recording.unresponsive["enemies"]
    score = recording.responsive[..., A.SCORE]
    alive = ships[..., 3] > 0.5
    # every landed shot kills a ship: it is gone from its slot at t+1 (respawns start at the top)
    landed = np.diff(score, axis=1) > 0
    died = alive[:, :-1] & ~alive[:, 1:]
    respawned = (
        alive[:, :-1]
        & (ships[:, 1:, :, 1] == A.ENEMY_SPAWN_Y)
        & (ships[:, :-1, :, 1] != A.ENEMY_SPAWN_Y)
    )
    assert landed.sum() > 3
    assert np.all((died | respawned).any(axis=2)[landed])
    assert np.all(np.isfinite(recording.unresponsive["enemy_shots"]))


def test_play_is_deterministic_for_a_seed(recording):
    again = GAME.play(6, 300, seed=8)
    np.testing.assert_array_equal(again.responsive, recording.responsive)
    for key, value in recording.unresponsive.items():
        np.testing.assert_array_equal(again.unresponsive[key], value)
    np.testing.assert_array_equal(again.demo_actions, recording.demo_actions)
    assert not np.array_equal(GAME.play(6, 300, seed=9).responsive, recording.responsive)


def test_being_hit_does_not_end_the_episode_unless_asked():
    """Issue 19: the demonstrations play through three lives; with the ShotDown termination
    every episode ended at the expert's first hit. Off by default, on by request."""
    from emdp_drive.games import record_demonstrations
    from emdp_drive.games.env import GameEnv

    assert A.Assault().termination_terms() == []
    assert [t.name for t in A.Assault(terminate_on_hit=True).termination_terms()] == ["shot_down"]
    recording = record_demonstrations("assault", n=2, max_len=400, seed=3)
    taken = recording.responsive[..., A.TAKEN]
    assert taken.max() >= 1, "the demonstrator is hit at least once"
    env = GameEnv("assault", recording, seed=0, obs="objects")
    env.reset(options={"episode": int(np.argmax(taken.max(axis=1))), "start": 0})
    steps, total = 0, 0.0
    while True:
        demo = recording.demo_actions[env.sim.episode[0], env.sim.step_index[0]]
        _, reward, terminated, truncated, _ = env.step(int(env.game.demo_to_agent(demo[None])[0]))
        total += reward
        steps += 1
        if terminated or truncated:
            break
    assert not terminated and total == 0.0  # the expert replays through its hits
    assert steps == recording.lengths[env.sim.episode[0]] - 1
