"""Carnival: row wrap and scroll, bullets hitting the lowest target crossed, divers eating
bullets, firing rules by hand; a pixel-exact frame; the demonstrator's actions reproducing the
gun; determinism of play()."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from emdp_drive.games import carnival as C
from emdp_drive.games.assault import GROUND
from emdp_drive.games.render import DIGIT_FONT, Canvas

GAME = C.Carnival()
NOOP, SHOOT = 0, 7


def gun(x=40, ammo=40, score=0, freeze=0, taken=0, bullet=None):
    state = np.array([x, ammo, score, freeze, taken, 0, 0, 0], np.float64)
    if bullet is not None:
        state[C.BULLET_X :] = [bullet[0], bullet[1], 1.0]
    return state


def gallery(phase=(0, 0, 0), alive=None, divers=()):
    targets = (
        np.ones((1, C.NUM_ROWS, C.SLOTS), bool)
        if alive is None
        else np.zeros((1, 3, C.SLOTS), bool)
    )
    for row, slot in alive or ():
        targets[0, row, slot] = True
    out = {
        "row_phase": np.array([phase], np.float64),
        "targets": targets,
        "divers": np.zeros((1, C.NUM_DIVERS, 3)),
    }
    for k, (x, y) in enumerate(divers):
        out["divers"][0, k] = [x, y, 1.0]
    return out


def step(state, action=NOOP, **objects):
    return GAME.step_responsive(state[None], gallery(**objects), np.array([action]))[0]


def test_target_positions_wrap_around_the_loop():
    x = C.target_x(np.array([[0.0, 90.0, 95.0]]))[0]
    np.testing.assert_array_equal(x[0], [-8, 4, 16, 28, 40, 52, 64, 76])
    np.testing.assert_array_equal(x[1], [82, -2, 10, 22, 34, 46, 58, 70])
    np.testing.assert_array_equal(x[2], [87, 3, 15, 27, 39, 51, 63, 75])
    assert C.PERIOD == 96


@pytest.mark.parametrize(
    ("bullet_x", "alive", "points"),
    [
        (40, [(2, 0)], 1),  # the duck row target at (40, 40), rows 38..42; sweep 39..44
        (43, [(2, 0)], 1),
        (44, [(2, 0)], 0),
        (37, [(2, 0)], 1),
        (40, [(2, 1)], 0),  # that slot's target is elsewhere (x = 52)
        (40, [], 0),  # shot down already
    ],
)
def test_bullet_hits_a_target_it_sweeps(bullet_x, alive, points):
    nxt = step(gun(bullet=(bullet_x, 44)), phase=(0, 0, 48), alive=alive)
    assert nxt[C.SCORE] == points
    bullet = tuple(nxt[C.BULLET_X :])
    assert bullet == ((0.0, 0.0, 0.0) if points else (bullet_x, 39.0, 1.0))


def test_rows_score_their_points_and_the_lowest_object_is_hit_first():
    assert step(gun(bullet=(40, 32)), phase=(0, 48, 0), alive=[(1, 0)])[C.SCORE] == 2
    assert step(gun(bullet=(40, 20)), phase=(48, 0, 0), alive=[(0, 0)])[C.SCORE] == 3
    # a diver at y=18 in front of the owl at y=16: both swept, the diver (1 point) is hit
    assert (
        step(gun(bullet=(40, 21)), phase=(48, 0, 0), alive=[(0, 0)], divers=[(40, 18)])[C.SCORE]
        == 1
    )


@pytest.mark.parametrize(
    ("diver", "eaten"),
    [((46, 67), True), ((47, 67), False), ((34, 67), True), ((40, 66), True), ((40, 65), False)],
)
def test_diver_reaching_the_gun_eats_bullets(diver, eaten):
    before = gun(x=39, ammo=12)
    nxt = step(before, 4, divers=[diver], alive=[])  # right_1: judged at the new x = 40
    assert nxt[C.X] == 40
    assert (nxt[C.AMMO_LEFT], nxt[C.TAKEN], nxt[C.FROZEN]) == (
        (7.0, 1.0, C.FREEZE) if eaten else (12.0, 0.0, 0.0)
    )
    flag = C.BulletsEaten()(SimpleNamespace(previous=before[None], responsive=nxt[None]))
    np.testing.assert_array_equal(flag, [eaten])
    assert step(gun(ammo=3), divers=[(40, 70)], alive=[])[C.AMMO_LEFT] == 0  # never negative


def test_frozen_gun_does_nothing_and_cannot_be_eaten_again():
    for action in range(8):
        nxt = step(gun(x=40, freeze=2), action, divers=[(40, 70)], alive=[])
        assert nxt[C.X] == 40 and nxt[C.FROZEN] == 1 and nxt[C.AMMO_LEFT] == 40
        assert nxt[C.BULLET_ON] == 0.0


def test_one_bullet_at_a_time_and_limited_ammo():
    nxt = step(gun(x=25, ammo=2), SHOOT, alive=[])
    assert tuple(nxt[C.BULLET_X :]) == (25.0, C.BULLET_SPAWN_Y, 1.0) and nxt[C.AMMO_LEFT] == 1
    again = step(nxt, SHOOT, alive=[])
    assert again[C.AMMO_LEFT] == 1 and again[C.BULLET_Y] == C.BULLET_SPAWN_Y - C.BULLET_SPEED
    assert step(gun(ammo=0), SHOOT, alive=[])[C.BULLET_ON] == 0.0
    # the bullet leaving the top frees the gun in the same step
    top = step(gun(x=30, ammo=5, bullet=(10, C.TOP_Y + 4)), SHOOT, alive=[])
    np.testing.assert_array_equal(top[C.BULLET_X :], [30, C.BULLET_SPAWN_Y, 1])
    assert step(gun(bullet=(10, C.TOP_Y + 5)), alive=[])[C.BULLET_Y] == C.TOP_Y


def glyph(frame, digit, x, y, value):
    frame[y : y + 5, x : x + 3][DIGIT_FONT[digit]] = value


def test_frame_is_pixel_exact():
    state = gun(x=40, ammo=23, score=7, bullet=(50, 30))
    # owl slot 0 at x=12, rabbit slot 1 at x=4, duck slot 7 at x=76 (cut by the right edge)
    objects = gallery(phase=(20, 0, 0), alive=[(0, 0), (1, 1), (2, 7)], divers=[(30, 50)])
    canvas = Canvas(1)
    GAME.draw(canvas, state[None], objects)
    expected = np.zeros((80, 80), np.uint8)
    glyph(expected, 7, 10, 1, C.BULLET)
    glyph(expected, 2, 68, 1, C.GUN)
    glyph(expected, 3, 72, 1, C.GUN)
    expected[14:19, 9:16] = C.ROW_LEVELS[0]
    expected[26:31, 1:8] = C.ROW_LEVELS[1]
    expected[38:43, 73:80] = C.ROW_LEVELS[2]
    expected[48:53, 27:34] = C.DIVER
    expected[30:33, 50] = C.BULLET
    expected[70:75, 37:44] = C.GUN
    expected[66:75, 40] = C.GUN
    expected[76, :] = GROUND  # the shooters share the ground line
    np.testing.assert_array_equal(canvas.pixels[0], expected)


@pytest.fixture(scope="module")
def recording():
    return GAME.play(6, 400, seed=2)


def test_demonstrator_actions_reproduce_the_gun(recording):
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
    assert final[:, C.SCORE].min() > 0 and final[:, C.TAKEN].sum() > 0
    out = (final[:, C.AMMO_LEFT] == 0) & (final[:, C.BULLET_ON] == 0)
    assert out.any() and np.all(out | (recording.lengths == recording.max_length))


def test_full_game_scrolls_rows_and_removes_hit_targets(recording):
    phase = recording.unresponsive["row_phase"]
    for e, length in enumerate(recording.lengths):
        np.testing.assert_array_equal(
            phase[e, 1:length], (phase[e, : length - 1] + C.ROW_SPEED) % C.PERIOD
        )
    targets = recording.unresponsive["targets"]
    score = recording.responsive[..., C.SCORE]
    gained = np.diff(score, axis=1)
    lost = (targets[:, :-1] & ~targets[:, 1:]).sum(axis=(2, 3))
    refilled = targets[:, 1:].all(axis=(2, 3)) & ~targets[:, :-1].all(axis=(2, 3))
    # a target worth 2 or 3 points only leaves its row when shot (ducks also leave to dive)
    assert (gained >= 2).sum() > 3
    assert np.all(((lost >= 1) | refilled)[gained >= 2])


def test_play_is_deterministic_for_a_seed(recording):
    again = GAME.play(6, 400, seed=2)
    np.testing.assert_array_equal(again.responsive, recording.responsive)
    for key, value in recording.unresponsive.items():
        np.testing.assert_array_equal(again.unresponsive[key], value)
    np.testing.assert_array_equal(again.demo_actions, recording.demo_actions)
    assert not np.array_equal(GAME.play(6, 400, seed=3).responsive, recording.responsive)


def test_a_diver_reaching_the_gun_does_not_end_the_episode_unless_asked():
    assert C.Carnival().termination_terms() == []
    terms = C.Carnival(terminate_on_hit=True).termination_terms()
    assert [t.name for t in terms] == ["bullets_eaten"]
