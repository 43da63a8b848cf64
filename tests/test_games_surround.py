"""Surround: turning and crash rules by hand, a loop reference of the kernel, a pixel-exact frame,
the demonstrator's actions reproducing player 1, and determinism of play()."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from emdp_drive.errors import ConfigError
from emdp_drive.games import surround as S
from emdp_drive.games.render import Canvas

GAME = S.Surround()
H, W = S.GRID_H, S.GRID_W


def snake_state(head, heading, trail_cells, alive=1.0):
    """One player-1 state [R] with the given head (x, y), heading and trail cells [(x, y)]."""
    state = np.zeros(S.TRAIL + H * W)
    state[:5] = [head[0], head[1], heading[0], heading[1], alive]
    for x, y in trail_cells:
        state[S.TRAIL + y * W + x] = 1.0
    return state


def opponent(head=(20, 15), trail_cells=((20, 15),), alive=1.0):
    trail = np.zeros((1, H, W), bool)
    for x, y in trail_cells:
        trail[0, y, x] = True
    return {"opponent": np.array([[head[0], head[1], -1.0, 0.0, alive]]), "opponent_trail": trail}


def step(state, action, replay=None):
    return GAME.step_responsive(state[None], replay or opponent(), np.array([action]))[0]


@pytest.mark.parametrize(
    ("heading", "action", "new_heading"),
    [
        ((1, 0), 0, (1, 0)),  # straight on
        ((1, 0), 1, (0, -1)),  # left of right is up (y grows downwards)
        ((1, 0), 2, (0, 1)),
        ((0, -1), 1, (-1, 0)),  # left of up is left
        ((0, -1), 2, (1, 0)),
        ((-1, 0), 1, (0, 1)),
        ((0, 1), 2, (-1, 0)),
    ],
)
def test_turns_are_relative_to_the_heading(heading, action, new_heading):
    state = snake_state((5, 5), heading, [(5, 5)])
    nxt = step(state, action)
    assert tuple(nxt[S.HEADING_X : S.HEADING_Y + 1]) == new_heading
    assert tuple(nxt[:2]) == (5 + new_heading[0], 5 + new_heading[1])
    assert nxt[S.ALIVE] == 1.0
    trail = nxt[S.TRAIL :].reshape(H, W)
    assert trail[5, 5] and trail[5 + new_heading[1], 5 + new_heading[0]] and trail.sum() == 2


@pytest.mark.parametrize(
    ("head", "heading"),
    [((W - 1, 4), (1, 0)), ((0, 4), (-1, 0)), ((7, 0), (0, -1)), ((7, H - 1), (0, 1))],
)
def test_running_into_a_wall_kills_and_freezes_the_snake(head, heading):
    state = snake_state(head, heading, [head])
    nxt = step(state, 0)
    assert nxt[S.ALIVE] == 0.0
    assert tuple(nxt[:2]) == head
    np.testing.assert_array_equal(nxt[S.TRAIL :], state[S.TRAIL :])
    # a dead snake ignores every action
    for action in range(3):
        np.testing.assert_array_equal(step(nxt, action), nxt)


def test_own_trail_kills_and_a_free_cell_next_to_it_does_not():
    # head (5, 5) heading up, its own trail to the left at (4, 5) and above-left at (4, 4)
    state = snake_state((5, 5), (0, -1), [(4, 4), (4, 5), (5, 5)])
    assert step(state, 1)[S.ALIVE] == 0.0  # turn left into (4, 5)
    assert step(state, 0)[S.ALIVE] == 1.0  # (5, 4) is free
    assert step(state, 2)[S.ALIVE] == 1.0  # (6, 5) is free


def test_opponent_trail_and_head_kill():
    state = snake_state((5, 5), (1, 0), [(5, 5)])
    assert step(state, 0, opponent(head=(20, 15), trail_cells=[(6, 5), (20, 15)]))[S.ALIVE] == 0.0
    # head-on: moving into the cell the opponent's head occupies at t is a crash
    assert step(state, 0, opponent(head=(6, 5), trail_cells=[(6, 5)]))[S.ALIVE] == 0.0
    assert step(state, 0, opponent(head=(7, 5), trail_cells=[(7, 5)]))[S.ALIVE] == 1.0


def reference_step(state, opponent_trail, action):
    """Readable one-game version of the kernel."""
    x, y, dx, dy, alive = state[:5]
    trail = state[S.TRAIL :].reshape(H, W).copy()
    if alive < 0.5:
        return state.copy()
    if action == 1:
        dx, dy = dy, -dx
    elif action == 2:
        dx, dy = -dy, dx
    nx, ny = int(x + dx), int(y + dy)
    out = state.copy()
    out[2:4] = dx, dy
    if not (0 <= nx < W and 0 <= ny < H) or trail[ny, nx] or opponent_trail[ny, nx]:
        out[S.ALIVE] = 0.0
        return out
    out[:2] = nx, ny
    trail[ny, nx] = 1.0
    out[S.TRAIL :] = trail.ravel()
    return out


def test_vectorised_kernel_matches_the_loop_reference():
    rng = np.random.default_rng(3)
    batch = 64
    states = np.zeros((batch, S.TRAIL + H * W))
    states[:, 0] = rng.integers(0, W, batch)
    states[:, 1] = rng.integers(0, H, batch)
    headings = np.array([(1, 0), (-1, 0), (0, 1), (0, -1)])[rng.integers(0, 4, batch)]
    states[:, 2:4] = headings
    states[:, 4] = rng.random(batch) < 0.9
    states[:, S.TRAIL :] = rng.random((batch, H * W)) < 0.3
    replay = {"opponent": np.zeros((batch, 5)), "opponent_trail": rng.random((batch, H, W)) < 0.3}
    actions = rng.integers(0, 3, batch)
    before = states.copy()
    out = GAME.step_responsive(states, replay, actions)
    np.testing.assert_array_equal(states, before)  # inputs untouched
    expected = [
        reference_step(states[b], replay["opponent_trail"][b], actions[b]) for b in range(batch)
    ]
    np.testing.assert_array_equal(out, np.array(expected))


def test_actions_out_of_range_are_refused():
    with pytest.raises(ConfigError, match="actions must be in 0..2"):
        GAME.step_responsive(snake_state((5, 5), (1, 0), [])[None], opponent(), np.array([3]))


def test_frame_is_pixel_exact():
    state = snake_state((3, 3), (1, 0), [(2, 3), (3, 3)])
    replay = opponent(head=(10, 5), trail_cells=[(10, 5), (10, 6)])
    canvas = Canvas(1)
    GAME.draw(canvas, state[None], replay)
    expected = np.zeros((80, 80), np.uint8)
    expected[12:76, 2:78] = S.WALL  # wall: 2 px around the 72 × 60 playfield at (4, 14)
    expected[14:74, 4:76] = 0
    expected[14 + 3 * 6 : 14 + 3 * 7, 4 + 30 : 4 + 33] = S.P2_TRAIL  # cell (10, 6)
    expected[14 + 3 * 5 : 14 + 3 * 6, 4 + 30 : 4 + 33] = S.P2_HEAD  # cell (10, 5)
    expected[23:26, 10:13] = S.P1_TRAIL  # cell (2, 3)
    expected[23:26, 13:16] = S.P1_HEAD  # cell (3, 3)
    np.testing.assert_array_equal(canvas.pixels[0], expected)


def test_crash_termination_and_distance_weights():
    term = S.SnakeCrash()
    alive = snake_state((3, 3), (1, 0), [(3, 3)])
    dead = snake_state((3, 3), (1, 0), [(3, 3)], alive=0.0)
    flags = term(SimpleNamespace(responsive=np.stack([alive, dead])))
    np.testing.assert_array_equal(flags, [False, True])
    assert [t.name for t in GAME.termination_terms()] == ["crash"]
    assert len(GAME.distance_weights) == len(GAME.responsive_fields) == S.TRAIL + H * W
    assert GAME.distance_weights[:5] == (1.0, 1.0, 1.0, 1.0, 0.0)
    assert not any(GAME.distance_weights[S.TRAIL :])


@pytest.fixture(scope="module")
def recording():
    return GAME.play(6, 160, seed=11)


def test_demonstrator_actions_reproduce_player_one(recording):
    """demo_to_agent + step_responsive, fed the replayed opponent, gives the recorded states."""
    agent = GAME.demo_to_agent(recording.demo_actions)
    for t in range(recording.max_length - 1):
        valid = t < recording.lengths - 1
        if not valid.any():
            break
        replay = {k: v[valid, t] for k, v in recording.unresponsive.items()}
        nxt = GAME.step_responsive(recording.responsive[valid, t], replay, agent[valid, t])
        np.testing.assert_array_equal(nxt, recording.responsive[valid, t + 1])
    # the recording is not trivial: both turns are used, a game ends at its first crash
    used = recording.demo_actions[recording.demo_actions >= 0]
    assert set(np.unique(used)) == {0, 1, 2}
    last = recording.lengths - 1
    rows = np.arange(recording.num_episodes)
    alive1 = recording.responsive[rows, last, S.ALIVE]
    alive2 = recording.unresponsive["opponent"][rows, last, S.ALIVE]
    crashed = (alive1 == 0) | (alive2 == 0)
    assert crashed.any()
    assert np.all(crashed | (recording.lengths == recording.max_length))
    for e in range(recording.num_episodes):
        assert np.all(recording.demo_actions[e, last[e] :] == -1)
        assert np.all(recording.demo_actions[e, : last[e]] >= 0)
        assert np.all(recording.responsive[e, : last[e], S.ALIVE] == 1.0)  # no step past a crash
        assert np.all(recording.unresponsive["opponent"][e, : last[e], S.ALIVE] == 1.0)


def test_snakes_never_share_a_cell(recording):
    """Full game: every move checks both trails, so the trails stay disjoint (the padding too)."""
    trail1 = (
        recording.responsive[..., S.TRAIL :].reshape(recording.responsive.shape[:2] + (H, W)) > 0.5
    )
    trail2 = recording.unresponsive["opponent_trail"]
    assert not np.any(trail1 & trail2)
    # each live step adds exactly one cell to each trail
    grown1 = np.diff(trail1.sum(axis=(2, 3)), axis=1)
    grown2 = np.diff(trail2.sum(axis=(2, 3)), axis=1)
    for e, length in enumerate(recording.lengths):
        np.testing.assert_array_equal(grown1[e, : length - 2], 1)
        np.testing.assert_array_equal(grown2[e, : length - 2], 1)


def test_play_is_deterministic_for_a_seed(recording):
    again = GAME.play(6, 160, seed=11)
    np.testing.assert_array_equal(again.responsive, recording.responsive)
    np.testing.assert_array_equal(again.demo_actions, recording.demo_actions)
    for key, value in recording.unresponsive.items():
        np.testing.assert_array_equal(again.unresponsive[key], value)
    other = GAME.play(6, 160, seed=12)
    assert not np.array_equal(other.responsive, recording.responsive)


def test_player_two_crashes_into_player_ones_new_head():
    """Player 1 moves first: two heads entering one cell is player 2's crash (module docs)."""
    p2 = np.array([[8.0, 5.0, -1.0, 0.0, 1.0]])
    trail2 = np.zeros((1, H, W), bool)
    trail2[0, 5, 8] = True
    p1_next = GAME.step_responsive(
        snake_state((6, 5), (1, 0), [(6, 5)])[None],
        {"opponent": p2, "opponent_trail": trail2},
        np.array([0]),
    )
    assert p1_next[0, S.ALIVE] == 1.0 and tuple(p1_next[0, :2]) == (7, 5)
    trail1 = p1_next[:, S.TRAIL :].reshape(1, H, W) > 0.5
    p2_next, _ = S._advance(p2, trail2, trail2 | trail1, np.array([0]))
    assert p2_next[0, S.ALIVE] == 0.0
