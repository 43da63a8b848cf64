"""Boxing: punches land only in reach and facing, scoring and knock-back by hand, moves and
blocking, a pixel-exact frame, the demonstrator's actions reproducing boxer 1, determinism."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from emdp_drive.games import boxing as BX
from emdp_drive.games.render import DIGIT_FONT, Canvas

GAME = BX.Boxing()
NOOP, UP, DOWN, LEFT, RIGHT, PUNCH_UPPER, PUNCH_LOWER = range(7)


def boxer(x, y, arm=0.0, timer=0.0, cooldown=0.0, score=0.0, taken=0.0):
    return np.array([x, y, arm, timer, cooldown, score, taken], np.float64)


def step(me, other, action=NOOP):
    return GAME.step_responsive(me[None], {"opponent": other[None]}, np.array([action]))[0]


@pytest.mark.parametrize(
    ("gap", "dy", "lands"),
    [
        (5, -3, False),  # too close: the fist passes behind the opponent's centre column
        (6, -3, True),
        (12, -3, True),
        (13, -3, False),  # out of reach
        (9, 1, True),  # upper fist at y-3 still over a body centred 4 lower
        (9, 2, False),
        (9, -7, True),
        (9, -8, False),
        (-9, -3, True),  # opponent on the left: the boxer faces left
        (-13, -3, False),
    ],
)
def test_upper_punch_lands_only_in_reach(gap, dy, lands):
    me = boxer(30, 30, arm=-1, timer=BX.PUNCH_FRAMES, cooldown=BX.COOLDOWN)
    other = boxer(30 + gap, 30 + dy)
    nxt = step(me, other)
    assert nxt[BX.SCORE] == float(lands)
    assert nxt[BX.TAKEN] == 0.0


@pytest.mark.parametrize(("dy", "lands"), [(-1, True), (-2, False), (7, True), (8, False)])
def test_lower_punch_reaches_lower(dy, lands):
    me = boxer(30, 30, arm=1, timer=BX.PUNCH_FRAMES, cooldown=BX.COOLDOWN)
    assert step(me, boxer(39, 30 + dy))[BX.SCORE] == float(lands)


def test_a_punch_is_judged_once_and_the_replayed_opponent_is_not_pushed():
    me = boxer(30, 30, arm=-1, timer=BX.PUNCH_FRAMES, cooldown=BX.COOLDOWN)
    other = boxer(39, 27)
    first = step(me, other)
    assert first[BX.SCORE] == 1.0 and first[BX.TIMER] == BX.PUNCH_FRAMES - 1
    second = step(first, other)
    assert second[BX.SCORE] == 1.0  # not fresh any more
    # the kernel returns player 1 only: the opponent array it read is unchanged
    np.testing.assert_array_equal(other, boxer(39, 27))


def test_getting_punched_knocks_back_and_costs():
    me = boxer(30, 30)
    other = boxer(39, 27, arm=1, timer=BX.PUNCH_FRAMES, cooldown=BX.COOLDOWN)  # fist at (30, 30)
    nxt = step(me, other, RIGHT)
    assert nxt[BX.X] == 30 - BX.KNOCK and nxt[BX.Y] == 30  # pushed left, the move is lost
    assert nxt[BX.TAKEN] == 1.0 and nxt[BX.SCORE] == 0.0
    cost = BX.PunchedCost(weight=2.0)(SimpleNamespace(previous=me[None], responsive=nxt[None]))
    np.testing.assert_array_equal(cost, [-2.0])
    # knocked against the ropes: clipped to the ring
    nxt = step(boxer(5, 30), boxer(14, 27, arm=1, timer=BX.PUNCH_FRAMES))
    assert nxt[BX.X] == BX.HALF_W
    # a punch cannot be thrown while being hit
    assert step(me, other, PUNCH_UPPER)[BX.TIMER] == 0


def test_throw_timer_and_cooldown():
    far = boxer(60, 10)
    state = step(boxer(20, 40), far, PUNCH_UPPER)
    assert tuple(state[BX.ARM : BX.COOL + 1]) == (-1.0, BX.PUNCH_FRAMES, BX.COOLDOWN)
    assert tuple(state[:2]) == (20, 40)  # punching does not move
    seen = []
    for _ in range(BX.COOLDOWN):
        seen.append(tuple(state[BX.ARM : BX.COOL + 1]))
        state = step(state, far, PUNCH_LOWER)  # refused until the cooldown is over
    assert seen == [(-1, 3, 6), (-1, 2, 5), (-1, 1, 4), (0, 0, 3), (0, 0, 2), (0, 0, 1)]
    assert tuple(state[BX.ARM : BX.COOL + 1]) == (0, 0, 0)
    state = step(state, far, PUNCH_LOWER)
    assert tuple(state[BX.ARM : BX.COOL + 1]) == (1.0, BX.PUNCH_FRAMES, BX.COOLDOWN)


@pytest.mark.parametrize(
    ("action", "start", "end"),
    [
        (UP, (20, 30), (20, 29)),
        (DOWN, (20, 30), (20, 31)),
        (LEFT, (20, 30), (19, 30)),
        (RIGHT, (20, 30), (21, 30)),
        (NOOP, (20, 30), (20, 30)),
        (LEFT, (BX.HALF_W, 30), (BX.HALF_W, 30)),  # ropes
        (UP, (20, BX.HALF_H), (20, BX.HALF_H)),
        (DOWN, (20, BX.RING - 1 - BX.HALF_H), (20, BX.RING - 1 - BX.HALF_H)),
    ],
)
def test_moves_and_ropes(action, start, end):
    assert tuple(step(boxer(*start), boxer(50, 50), action)[:2]) == end


def test_bodies_block_moves_unless_already_overlapping():
    assert step(boxer(20, 30), boxer(27, 30), RIGHT)[BX.X] == 20  # would overlap: refused
    assert step(boxer(20, 30), boxer(28, 30), RIGHT)[BX.X] == 21
    assert step(boxer(20, 30), boxer(25, 39), DOWN)[BX.Y] == 30  # 9 rows apart: would touch
    assert step(boxer(20, 30), boxer(25, 40), DOWN)[BX.Y] == 31
    assert step(boxer(20, 30), boxer(24, 30), RIGHT)[BX.X] == 21  # already inside: free to move


def glyph(frame, digit, x, y, value):
    frame[y : y + 5, x : x + 3][DIGIT_FONT[digit]] = value


def test_frame_is_pixel_exact():
    me = boxer(20, 30, score=3)
    other = boxer(40, 30, arm=-1, timer=2, score=12)
    canvas = Canvas(1)
    GAME.draw(canvas, me[None], {"opponent": other[None]})
    expected = np.full((80, 80), BX.BACKGROUND, np.uint8)
    expected[11:77, 7:73] = BX.ROPE
    expected[12:76, 8:72] = BX.BACKGROUND
    glyph(expected, 3, 18, 3, BX.BOXER1)  # 3 digits from x=10, units at 10 + 8
    glyph(expected, 1, 63, 3, BX.BOXER2)  # from x=59: tens at 63, units at 67
    glyph(expected, 2, 67, 3, BX.BOXER2)
    # boxer 2 at pixel (48, 42) faces left: body, extended upper arm, resting lower arm
    expected[38:47, 45:52] = BX.BOXER2
    expected[38:40, 39:46] = BX.BOXER2
    expected[44:46, 43:46] = BX.BOXER2
    # boxer 1 at pixel (28, 42) faces right with both arms resting
    expected[38:47, 25:32] = BX.BOXER1
    expected[38:40, 31:34] = BX.BOXER1
    expected[44:46, 31:34] = BX.BOXER1
    np.testing.assert_array_equal(canvas.pixels[0], expected)


def test_spacing_cost():
    transition = SimpleNamespace(
        responsive=np.stack([boxer(10, 10), boxer(10, 10), boxer(10, 10)]),
        unresponsive={"opponent": np.stack([boxer(20, 10), boxer(13, 14), boxer(40, 50)])},
    )
    cost = BX.SpacingCost(min_gap=7, max_gap=24, weight=1.0)(transition)
    np.testing.assert_allclose(cost, [0.0, -2.0 / BX.RING, -26.0 / BX.RING])


@pytest.fixture(scope="module")
def recording():
    return GAME.play(5, 200, seed=4)


def test_demonstrator_actions_reproduce_boxer_one(recording):
    agent = GAME.demo_to_agent(recording.demo_actions)
    assert np.all(agent[recording.demo_actions < 0] == -1)  # padding stays padding
    for t in range(recording.max_length - 1):
        valid = t < recording.lengths - 1
        replay = {"opponent": recording.unresponsive["opponent"][valid, t]}
        nxt = GAME.step_responsive(recording.responsive[valid, t], replay, agent[valid, t])
        np.testing.assert_array_equal(nxt, recording.responsive[valid, t + 1])
    used = np.unique(recording.demo_actions[recording.demo_actions >= 0])
    np.testing.assert_array_equal(used, np.arange(7))  # every move and both punches occur
    assert recording.responsive[:, -1, BX.SCORE].sum() > 0  # punches do land
    assert recording.responsive[:, -1, BX.TAKEN].sum() > 0


def test_full_game_pushes_boxer_two_and_keeps_scores_consistent(recording):
    p1, p2 = recording.responsive, recording.unresponsive["opponent"]
    # boxer 2's score is exactly the punches boxer 1 took, and vice versa
    np.testing.assert_array_equal(p2[..., BX.SCORE], p1[..., BX.TAKEN])
    np.testing.assert_array_equal(p1[..., BX.SCORE], p2[..., BX.TAKEN])
    landed = np.diff(p1[..., BX.SCORE], axis=1) > 0  # [E, T-1]: boxer 1 landed t -> t+1
    facing = np.where(p2[:, :-1, BX.X] >= p1[:, :-1, BX.X], 1.0, -1.0)
    pushed = np.clip(p2[:, :-1, BX.X] + facing * BX.KNOCK, BX.HALF_W, BX.RING - 1 - BX.HALF_W)
    assert landed.sum() > 5
    np.testing.assert_array_equal(p2[:, 1:, BX.X][landed], pushed[landed])


def test_play_is_deterministic_for_a_seed(recording):
    again = GAME.play(5, 200, seed=4)
    np.testing.assert_array_equal(again.responsive, recording.responsive)
    np.testing.assert_array_equal(
        again.unresponsive["opponent"], recording.unresponsive["opponent"]
    )
    np.testing.assert_array_equal(again.demo_actions, recording.demo_actions)
    assert not np.array_equal(GAME.play(5, 200, seed=5).responsive, recording.responsive)


def test_demo_to_agent_is_the_named_map():
    for demo, name in enumerate(GAME.demo_actions):
        agent = GAME.agent_actions[int(GAME.demo_to_agent(np.array(demo)))]
        expected = {"UPFIRE": "punch_upper", "DOWNFIRE": "punch_lower"}.get(name, name.lower())
        assert agent == expected
