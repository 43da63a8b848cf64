"""Assault: shots hitting ships, enemy shots hitting the cannon, moves, firing rules by hand; a
pixel-exact frame; the demonstrator's actions reproducing the cannon; determinism of play()."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from emdp_drive.games import assault as A
from emdp_drive.games.render import DIGIT_FONT, Canvas

GAME = A.Assault()
NOOP, SHOOT, SHOOT_LEFT, SHOOT_RIGHT = 0, 7, 8, 9


def cannon(x=40, cooldown=0, freeze=0, lives=3, score=0, taken=0, shots=(), heat=0, side=None):
    state = np.zeros(len(GAME.responsive_fields))
    state[: A.SHOTS] = [x, cooldown, freeze, lives, score, taken]
    for k, (sx, sy) in enumerate(shots):
        state[A.SHOTS + 3 * k : A.SHOTS + 3 * k + 3] = [sx, sy, 1.0]
    state[A.HEAT_LEVEL] = heat
    if side is not None:
        state[A.SIDE :] = [side[0], side[1], 1.0]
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
    for action in range(len(GAME.agent_actions)):
        nxt = step(state, action, enemy_shots=[(40, 69)], ships=[(40, A.CANNON_Y, 1, 1)])
        assert nxt[A.X] == 40 and nxt[A.FROZEN] == 4 and nxt[A.LIVES_LEFT] == 3
        assert nxt[A.SHOTS + 2] == 0.0 and nxt[A.SIDE + 2] == 0.0


@pytest.mark.parametrize(
    ("action", "start", "end"),
    [(0, 40, 40), (1, 40, 39), (2, 40, 38), (3, 40, 37), (4, 40, 41), (5, 40, 42), (6, 40, 43)]
    + [(3, A.X_MIN + 1, A.X_MIN), (6, A.X_MAX - 1, A.X_MAX), (7, 40, 40), (8, 40, 40), (9, 40, 40)],
)
def test_moves_at_seven_speeds(action, start, end):
    assert step(cannon(x=start), action)[A.X] == end


def test_firing_needs_cooldown_and_a_free_slot():
    state = step(cannon(x=30), SHOOT)
    assert tuple(state[A.SHOTS : A.SHOTS + 3]) == (30.0, A.SHOT_SPAWN_Y, 1.0)
    assert state[A.COOL] == A.FIRE_COOLDOWN
    assert step(state, SHOOT)[A.SHOTS + 5] == 0.0  # cooling down: no second shot
    both = cannon(x=30, shots=[(30, 50), (30, 40)])
    assert tuple(step(both, SHOOT)[A.SHOTS + 2 : A.HEAT_LEVEL : 3]) == (1.0, 1.0)  # both moved
    # a shot leaving the top frees its slot, which the new shot takes
    nxt = step(cannon(x=30, shots=[(20, A.TOP_Y + 3), (25, 40)]), SHOOT)
    np.testing.assert_array_equal(nxt[A.SHOTS : A.HEAT_LEVEL], [30, A.SHOT_SPAWN_Y, 1, 25, 36, 1])
    assert step(cannon(x=30, shots=[(20, A.TOP_Y + 4)]), NOOP)[A.SHOTS + 1] == A.TOP_Y


def test_action_sets_have_the_sideways_shots():
    assert GAME.agent_actions[-2:] == ("shoot_left", "shoot_right")
    assert GAME.demo_actions == ("NOOP", "FIRE", "RIGHT", "LEFT", "RIGHTFIRE", "LEFTFIRE")
    mapped = [GAME.agent_actions[a] for a in GAME.demo_to_agent(np.arange(6))]
    assert mapped == ["noop", "shoot", "right_2", "left_2", "shoot_right", "shoot_left"]
    np.testing.assert_array_equal(GAME.demo_to_agent(np.array([-1])), [-1])


def test_sideways_shot_flies_along_the_ground_and_hits_a_crawler():
    fired = step(cannon(x=30), SHOOT_RIGHT)
    # spawned next to the cannon (x + CANNON_HW + 1), moving right; the gun cools and heats
    assert tuple(fired[A.SIDE :]) == (35.0, 1.0, 1.0)
    assert fired[A.COOL] == A.FIRE_COOLDOWN and fired[A.HEAT_LEVEL] == A.HEAT_PER_SHOT
    assert fired[A.SHOTS + 2] == 0.0  # no upward shot
    left = step(cannon(x=30), SHOOT_LEFT)
    assert tuple(left[A.SIDE :]) == (25.0, -1.0, 1.0)
    # in flight: 4 px/step; a crawler whose box [x - 4, x + 4] meets the sweep [35, 39] is hit
    flying = cannon(x=30, side=(35, 1))
    assert tuple(step(flying)[A.SIDE :]) == (39.0, 1.0, 1.0)
    for crawler_x, hit in ((43, True), (44, False), (31, True), (30, False)):
        nxt = step(flying, ships=[(crawler_x, A.CANNON_Y, 1, 1)])
        assert nxt[A.SCORE] == float(hit), crawler_x
        assert nxt[A.SIDE + 2] == float(not hit)
    # a ship in the air is out of the sideways shot's reach; one shot at a time; off the screen
    assert step(flying, ships=[(37, 54, 1, 1)])[A.SCORE] == 0.0
    assert tuple(step(flying, SHOOT_LEFT)[A.SIDE :]) == (39.0, 1.0, 1.0)
    assert step(cannon(x=70, side=(77, 1)))[A.SIDE + 2] == 0.0


def test_a_crawler_touching_the_cannon_costs_a_life():
    for crawler_x, hit in ((48, True), (49, False), (32, True), (31, False)):
        nxt = step(cannon(x=40), ships=[(crawler_x, A.CANNON_Y, 1, 1)])
        assert (nxt[A.LIVES_LEFT], nxt[A.FROZEN]) == ((2.0, A.FREEZE) if hit else (3.0, 0.0))
    # a ship in the air above the cannon does not touch it
    assert step(cannon(x=40), ships=[(40, 54, 1, 1)])[A.LIVES_LEFT] == 3.0
    # no shot is fired in the step the cannon is hit
    assert step(cannon(x=40), SHOOT_LEFT, ships=[(44, A.CANNON_Y, 1, 1)])[A.SIDE + 2] == 0.0


def test_heat_rises_per_shot_cools_per_step_and_overheating_costs_a_life():
    assert step(cannon(heat=7))[A.HEAT_LEVEL] == 6.0
    assert step(cannon(heat=0))[A.HEAT_LEVEL] == 0.0
    assert step(cannon(heat=7), SHOOT)[A.HEAT_LEVEL] == 6.0 + A.HEAT_PER_SHOT
    assert step(cannon(heat=7, cooldown=2), SHOOT)[A.HEAT_LEVEL] == 6.0  # not fired: no heat
    hot = step(cannon(heat=A.HEAT_MAX - A.HEAT_PER_SHOT + 1), SHOOT)
    assert hot[A.HEAT_LEVEL] == 0.0
    assert (hot[A.LIVES_LEFT], hot[A.TAKEN], hot[A.FROZEN]) == (2.0, 1.0, A.FREEZE)
    assert hot[A.SHOTS + 2] == 1.0  # the shot that overheated the gun is fired
    below = step(cannon(heat=A.HEAT_MAX - A.HEAT_PER_SHOT), SHOOT)
    assert below[A.HEAT_LEVEL] == A.HEAT_MAX - 1 and below[A.LIVES_LEFT] == 3.0


def test_ships_land_as_crawlers_that_creep_to_the_cannon():
    rng = np.random.default_rng(0)
    enemies = np.zeros((1, A.NUM_ENEMIES, 4))
    enemies[0, 0] = [A.ENEMY_HW, A.ENEMY_MAX_Y, -1, 1]  # bounces on the lowest row: lands
    enemies[0, 1] = [A.ENEMY_HW, A.ENEMY_MAX_Y - A.ROW_STEP, -1, 1]  # one row down
    enemies[0, 2] = [60, A.CANNON_Y, 1, 1]  # a crawler right of the cannon
    enemies[0, 3] = [20, A.CANNON_Y, 1, 1]  # a crawler struck by a sideways shot
    none = np.zeros((1, A.NUM_ENEMIES), bool)
    struck = none.copy()
    struck[0, 3] = True
    _, ships, _, _ = A._enemy_step(
        np.array([[40.0, 1.0]]),
        enemies,
        np.zeros((1, A.NUM_ENEMY_SHOTS, 3)),
        np.array([50]),
        struck,
        np.zeros((1, A.NUM_ENEMY_SHOTS), bool),
        np.array([40.0]),
        rng,
    )
    np.testing.assert_array_equal(ships[0, 0], [A.ENEMY_HW, A.CANNON_Y, 1, 1])
    np.testing.assert_array_equal(ships[0, 1], [A.ENEMY_HW, A.ENEMY_MAX_Y, 1, 1])
    np.testing.assert_array_equal(ships[0, 2], [60 - A.CRAWL_SPEED, A.CANNON_Y, 1, 1])
    assert ships[0, 3, 3] == 0.0


def test_full_games_hold_crawlers_sideways_shots_and_heat():
    recording = GAME.play(10, 500, seed=0)
    ships = recording.unresponsive["enemies"]
    crawling = (ships[..., 3] > 0.5) & (ships[..., 1] == A.CANNON_Y)
    assert crawling.sum() > 50
    assert np.any(recording.demo_actions >= 4)  # the demonstrator shoots sideways
    heat = recording.responsive[..., A.HEAT_LEVEL]
    assert heat.max() > A.HEAT_MAX / 2 and heat.max() < A.HEAT_MAX


def glyph(frame, digit, x, y, value):
    frame[y : y + 5, x : x + 3][DIGIT_FONT[digit]] = value


@pytest.mark.parametrize("frozen", [False, True])
def test_frame_is_pixel_exact(frozen):
    state = cannon(x=40, lives=2, score=5, freeze=3 if frozen else 0, shots=[(30, 40)])
    if frozen:  # with a sideways shot in flight and the gauge half hot
        state = cannon(x=40, lives=2, score=5, freeze=3, shots=[(30, 40)], heat=55, side=(60, 1))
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
    if frozen:
        expected[72, 59:62] = A.SHOT  # the dash centred on x = 60
        expected[77:79, 58:69] = A.HEAT  # 55 / 100 of 20 px: 11 px from x = 58
    np.testing.assert_array_equal(canvas.pixels[0], expected)
    canvas_numpy = Canvas(1, backend="numpy")
    GAME.draw(canvas_numpy, state[None], objects)
    np.testing.assert_array_equal(canvas_numpy.pixels[0], expected)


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
    used = set(np.unique(recording.demo_actions[recording.demo_actions >= 0]).tolist())
    assert {0, 1, 2, 3} <= used <= {0, 1, 2, 3, 4, 5}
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
    # a new ship at the top: from a lower row, or (killed right after its drop) not where the
    # old one would have flown
    respawned = (
        alive[:, :-1]
        & (ships[:, 1:, :, 1] == A.ENEMY_SPAWN_Y)
        & (
            (ships[:, :-1, :, 1] != A.ENEMY_SPAWN_Y)
            | (ships[:, 1:, :, 0] != ships[:, :-1, :, 0] + ships[:, :-1, :, 2])
        )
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


def test_compiled_kernel_matches_numpy_with_crawlers_sideways_shots_and_heat(monkeypatch):
    from emdp_drive.games import _paint

    if not _paint.AVAILABLE:
        pytest.skip("numba is not installed: there is only the NumPy kernel")
    rng = np.random.default_rng(5)
    batch = 400
    player = np.zeros((batch, len(GAME.responsive_fields)))
    player[:, A.X] = rng.integers(A.X_MIN, A.X_MAX + 1, batch)
    player[:, A.COOL] = rng.integers(0, 2, batch)
    player[:, A.FROZEN] = rng.integers(0, 2, batch) * rng.integers(0, 4, batch)
    player[:, A.LIVES_LEFT] = 3
    player[:, A.HEAT_LEVEL] = rng.integers(70, 100, batch)
    side = rng.random(batch) < 0.7
    player[:, A.SIDE] = np.where(side, rng.integers(0, 80, batch), 0)
    player[:, A.SIDE + 1] = np.where(side, rng.choice([-1.0, 1.0], batch), 0)
    player[:, A.SIDE + 2] = side
    enemies = np.zeros((batch, A.NUM_ENEMIES, 4))
    enemies[..., 0] = rng.integers(0, 80, (batch, A.NUM_ENEMIES))
    enemies[..., 1] = np.where(rng.random((batch, A.NUM_ENEMIES)) < 0.6, A.CANNON_Y, 30)
    enemies[..., 3] = rng.random((batch, A.NUM_ENEMIES)) < 0.8
    shots = np.zeros((batch, A.NUM_ENEMY_SHOTS, 3))
    shots[..., 0] = rng.integers(30, 50, (batch, A.NUM_ENEMY_SHOTS))
    shots[..., 1] = rng.integers(60, 76, (batch, A.NUM_ENEMY_SHOTS))
    shots[..., 2] = rng.random((batch, A.NUM_ENEMY_SHOTS)) < 0.3
    objects = {"enemies": enemies, "enemy_shots": shots}
    action = rng.integers(0, len(GAME.agent_actions), batch)
    compiled = GAME.step_responsive(player, objects, action)
    with monkeypatch.context() as patch:
        patch.setattr(_paint, "AVAILABLE", False)
        fallback = GAME.step_responsive(player, objects, action)
    np.testing.assert_array_equal(compiled, fallback)
    # the cases the comparison is for all occur in this batch
    assert np.any(compiled[:, A.SIDE + 2] > player[:, A.SIDE + 2])  # a sideways shot fired
    assert np.any(compiled[:, A.SCORE] > 0)  # a crawler shot
    assert np.any((compiled[:, A.HEAT_LEVEL] == 0) & (player[:, A.HEAT_LEVEL] > 80))  # overheat
    assert np.any(compiled[:, A.TAKEN] > 0)
