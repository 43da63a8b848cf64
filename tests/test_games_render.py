"""The batched renderer and each port's frames, pixel-exact on hand-built states."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emdp_drive.errors import ConfigError
from emdp_drive.games.breakout import COLS, ROWS, Breakout
from emdp_drive.games.pong import Pong
from emdp_drive.games.render import Canvas, overlay_rgb, to_rgb, upscale
from emdp_drive.games.tennis import Tennis


def _slow_rects(size, batch, x0, y0, x1, y1, values, mask):
    """Reference: draw the rectangles one by one, pixel by pixel."""
    out = np.zeros((batch, size, size), np.uint8)
    for b in range(batch):
        for k in range(x0.shape[1]):
            if not mask[b, k]:
                continue
            for y in range(max(y0[b, k], 0), min(y1[b, k], size)):
                for x in range(max(x0[b, k], 0), min(x1[b, k], size)):
                    out[b, y, x] = values[k]
    return out


def test_fill_rects_hand_case_with_overlap_order_clipping_and_mask():
    canvas = Canvas(2, size=6)
    x0 = np.array([[1, 2, -3], [0, 5, 0]])
    y0 = np.array([[1, 2, -3], [0, 5, 0]])
    x1 = np.array([[4, 3, 1], [2, 9, 6]])
    y1 = np.array([[3, 5, 1], [2, 9, 6]])
    mask = np.array([[True, True, True], [True, True, False]])
    canvas.fill_rects(x0, y0, x1, y1, np.array([7, 9, 3], np.uint8), mask=mask)
    expected0 = np.array(
        [
            [3, 0, 0, 0, 0, 0],
            [0, 7, 7, 7, 0, 0],
            [0, 7, 9, 7, 0, 0],  # the later rectangle (9) is on top
            [0, 0, 9, 0, 0, 0],
            [0, 0, 9, 0, 0, 0],
            [0, 0, 0, 0, 0, 0],
        ]
    )
    expected1 = np.zeros((6, 6), int)
    expected1[0:2, 0:2] = 7
    expected1[5, 5] = 9  # clipped at the frame's edge; the masked full-frame rectangle is absent
    np.testing.assert_array_equal(canvas.pixels[0], expected0)
    np.testing.assert_array_equal(canvas.pixels[1], expected1)


def test_fill_rects_accepts_b_shaped_bounds_and_scalar_value():
    canvas = Canvas(3, size=4)
    canvas.fill_rects(np.array([0, 1, 3]), 0, np.array([1, 3, 9]), 2, 5)
    expected = np.zeros((3, 4, 4), np.uint8)
    expected[0, :2, 0] = 5
    expected[1, :2, 1:3] = 5
    expected[2, :2, 3] = 5
    np.testing.assert_array_equal(canvas.pixels, expected)
    with pytest.raises(ConfigError):
        canvas.fill_rects(np.zeros((2, 1)), 0, 1, 1, 5)
    with pytest.raises(ConfigError):
        canvas.fill_rects(0, 0, 1, 1, np.array([1, 2], np.uint8))


@settings(max_examples=40, deadline=None)
@given(
    data=st.data(),
    batch=st.integers(1, 3),
    count=st.integers(1, 6),
    big=st.booleans(),
)
def test_fill_rects_matches_the_slow_reference(data, batch, count, big):
    size = 12
    limit = 20 if big else 4  # big rectangles take the dense path, small ones the sparse path
    ints = st.integers(-4, size + 2)
    x0 = np.array(data.draw(st.lists(ints, min_size=batch * count, max_size=batch * count)))
    y0 = np.array(data.draw(st.lists(ints, min_size=batch * count, max_size=batch * count)))
    sizes = st.lists(st.integers(-1, limit), min_size=batch * count, max_size=batch * count)
    w, h = np.array(data.draw(sizes)), np.array(data.draw(sizes))
    x0, y0 = x0.reshape(batch, count), y0.reshape(batch, count)
    x1, y1 = x0 + w.reshape(batch, count), y0 + h.reshape(batch, count)
    mask = np.array(
        data.draw(st.lists(st.booleans(), min_size=batch * count, max_size=batch * count))
    )
    mask = mask.reshape(batch, count)
    values = np.arange(1, count + 1, dtype=np.uint8) * 10
    canvas = Canvas(batch, size)
    canvas.fill_rects(x0, y0, x1, y1, values, mask=mask)
    np.testing.assert_array_equal(
        canvas.pixels, _slow_rects(size, batch, x0, y0, x1, y1, values, mask)
    )


def test_fill_cells_blocks_row_levels_and_clipping():
    canvas = Canvas(1, size=8)
    grid = np.array([[[True, False, True], [False, True, False]]])
    canvas.fill_cells(grid, (2, 3), (1, 1), np.array([[10], [20]], np.uint8))
    expected = np.zeros((8, 8), np.uint8)
    expected[1:3, 1:4] = 10
    expected[1:3, 7:8] = 10  # the third column of cells is clipped at x = 8
    expected[3:5, 4:7] = 20
    np.testing.assert_array_equal(canvas.pixels[0], expected)
    canvas.clear()
    canvas.fill_cells(np.ones((1, 2, 2), bool), 2, (-1, -3), 4)  # only the last cell row shows
    expected = np.zeros((8, 8), np.uint8)
    expected[0:1, 0:3] = 4
    np.testing.assert_array_equal(canvas.pixels[0], expected)


def test_draw_digits_glyphs_and_blank_leading_zero():
    canvas = Canvas(2, size=8)
    canvas.draw_digits(np.array([7, 10]), 0, 1, 1, num_digits=2)
    seven = [
        "........",
        "....###.",
        "......#.",
        ".....#..",
        ".....#..",
        ".....#..",
        "........",
        "........",
    ]
    ten = [
        "........",
        ".#..###.",
        "##..#.#.",
        ".#..#.#.",
        ".#..#.#.",
        "###.###.",
        "........",
        "........",
    ]
    for frame, rows in zip(canvas.pixels, (seven, ten), strict=True):
        np.testing.assert_array_equal(frame, [[c == "#" for c in row] for row in rows])


def test_rgb_helpers():
    grey = np.array([[[100, 0]]], np.uint8)
    layer = np.array([[[255, 0]]], np.uint8)
    rgb = overlay_rgb(grey, layer, alpha=0.5)
    # (1 - a) * grey + a * (255, 0, 0), a = 0.5: (177.5, 50, 50) rounded down; no layer: grey
    np.testing.assert_array_equal(rgb, [[[[177, 50, 50], [0, 0, 0]]]])
    np.testing.assert_array_equal(to_rgb(grey)[0, 0, 0], [100, 100, 100])
    big = upscale(rgb, 2)
    assert big.shape == (1, 2, 4, 3) and np.array_equal(big[0, 1, 3], [0, 0, 0])
    with pytest.raises(ConfigError):
        overlay_rgb(grey, layer, alpha=2.0)


def _digit(frame, x, y, rows, value):
    for dy, row in enumerate(rows):
        for dx, c in enumerate(row):
            if c == "#":
                frame[y + dy, x + dx] = value


ONE = [".#.", "##.", ".#.", ".#.", "###"]
TWO = ["###", "..#", "###", "#..", "###"]
THREE = ["###", "..#", "###", "..#", "###"]
ZERO = ["###", "#.#", "#.#", "#.#", "###"]
FOUR = ["#.#", "#.#", "###", "..#", "..#"]


def test_pong_frame_pixel_exact():
    game = Pong()
    paddle1 = np.array([[40.0, 3.0]])
    unresponsive = {
        "paddle2": np.array([[100.0, 0.0]]),
        "ball": np.array([[81.0, 61.0, 4.0, 1.0]]),
        "score": np.array([[3, 12]]),
        "p1_hit": np.array([False]),
    }
    canvas = Canvas(1)
    game.draw(canvas, paddle1, unresponsive)
    expected = np.full((80, 80), 87, np.uint8)
    expected[6:8, :] = 236  # top wall, units [12, 16)
    expected[76:78, :] = 236  # bottom wall, units [152, 156)
    expected[50:58, 8:10] = 120  # player 2: y = 100 units -> rows 50..57, x = 16 units -> col 8
    expected[20:28, 70:72] = 147  # player 1: y = 40 -> rows 20..27, x = 140 -> col 70
    expected[30:32, 40:42] = 236  # ball (81, 61) -> pixel (40, 30), 2×2
    _digit(expected, 12, 1, ONE, 120)  # player 2's 12 at x = 12
    _digit(expected, 16, 1, TWO, 120)
    _digit(expected, 64, 1, THREE, 147)  # player 1's 3, leading blank digit at x = 60
    np.testing.assert_array_equal(canvas.pixels[0], expected)
    layer = game.expert_layer(paddle1, np.array([[60.0, 0.0]]), unresponsive)[0]
    expected_layer = np.zeros((80, 80), np.uint8)
    expected_layer[30:38, 70:72] = 147
    np.testing.assert_array_equal(layer, expected_layer)


def test_breakout_frame_pixel_exact():
    game = Breakout()
    bricks = np.ones((1, ROWS, COLS), bool)
    bricks[0, 0, 0] = False
    bricks[0, 5, 17] = False
    unresponsive = {
        "ball": np.array([[100.0, 120.0, 1.0, 3.0, 1.0]]),
        "bricks": bricks,
        "score": np.array([25]),
        "lives": np.array([3]),
        "racket_hit": np.array([False]),
    }
    canvas = Canvas(1)
    game.draw(canvas, np.array([[41.0, 0.0]]), unresponsive)
    expected = np.zeros((80, 80), np.uint8)
    expected[7:10, :] = 142  # top wall, 3 rows above TOP = 20 units (row 10)
    expected[7:, 0:4] = 142  # side walls, 8 units wide
    expected[7:, 76:80] = 142
    greys = [96, 110, 128, 136, 130, 70]
    for row in range(ROWS):
        expected[20 + 3 * row : 23 + 3 * row, 4:76] = greys[row]  # bricks: 4×3 pixels from (4, 20)
    expected[20:23, 4:8] = 0  # the two removed bricks
    expected[35:38, 72:76] = 0
    expected[74:76, 20:28] = 110  # racket x = 41 units -> col 20, 8 wide, rows 74..75
    expected[60:62, 50:52] = 110  # ball (100, 120) -> pixel (50, 60)
    _digit(expected, 12, 1, TWO, 142)  # score 25 in 3 digits at x = 8 (first blank)
    _digit(expected, 16, 1, ["###", "#..", "###", "..#", "###"], 142)
    _digit(expected, 60, 1, THREE, 142)  # lives
    np.testing.assert_array_equal(canvas.pixels[0], expected)
    hidden = dict(unresponsive, ball=np.array([[100.0, 120.0, 1.0, 3.0, 0.0]]))
    game.draw(canvas, np.array([[41.0, 0.0]]), hidden)
    assert np.all(canvas.pixels[0, 60:62, 50:52] == 0)  # a ball out of play is not drawn


def test_tennis_frame_pixel_exact():
    game = Tennis()
    player1 = np.array([[60.0, 120.0, 2.0]])  # swinging: racket raised
    unresponsive = {
        "player2": np.array([[80.0, 30.0, 0.0]]),
        "ball": np.array([[101.0, 71.0, 10.0, 0.0, 3.0, 0.0, 1.0]]),
        "score": np.array([[1, 0]]),
        "points": np.array([[3, 4]]),  # advantage player 2: 40 and 40, a bar under player 2's
        "server": np.array([2]),
        "p1_hit": np.array([False]),
    }
    canvas = Canvas(1)
    game.draw(canvas, player1, unresponsive)
    expected = np.full((80, 80), 110, np.uint8)
    line = 200
    expected[10, 18:63] = line  # far baseline (y = 20 units), x from 36 to 124 units inclusive
    expected[74, 18:63] = line  # near baseline
    expected[10:75, 18] = line  # side lines
    expected[10:75, 62] = line
    expected[30, 18:63] = line  # service lines at (10 + 42) // 2 + 4 and (42 + 74) // 2 - 4
    expected[54, 18:63] = line
    expected[30:55, 40] = line  # centre service line
    expected[42, 14:67] = 60  # net
    expected[35, 49:51] = 40  # shadow under the ball centre (101, 71): x0 = floor(99 / 2) = 49
    expected[15:20, 40:43] = 75  # player 2 body (80, 30) -> (40, 15), 3×5
    expected[17:19, 43] = 220  # its racket at mid height
    expected[60:65, 30:33] = 170  # player 1 body (60, 120) -> (30, 60)
    expected[60:62, 33] = 220  # raised racket while swinging
    expected[29:31, 49:51] = 236  # ball 10 units up: y0 = (71 - 10 - 2) / 2 = 29
    _digit(expected, 6, 1, ZERO, 75)  # player 2: 0 (ones digit of 2 at x = 2)
    _digit(expected, 74, 1, ONE, 170)  # player 1: 1 at x = 70 + 4
    for x, grey in ((18, 75), (54, 170)):  # point calls "40" of player 2 and player 1
        _digit(expected, x, 1, FOUR, grey)
        _digit(expected, x + 4, 1, ZERO, grey)
    expected[7, 18:25] = 75  # player 2's advantage
    np.testing.assert_array_equal(canvas.pixels[0], expected)
    canvas_numpy = Canvas(1, backend="numpy")
    game.draw(canvas_numpy, player1, unresponsive)
    np.testing.assert_array_equal(canvas_numpy.pixels[0], expected)


@settings(max_examples=40, deadline=None)
@given(data=st.data(), batch=st.integers(1, 3), count=st.integers(1, 6))
def test_compiled_and_numpy_painters_agree(data, batch, count):
    size = 12
    ints = st.integers(-4, size + 2)
    n = batch * count

    def draw(strategy):
        return np.array(data.draw(st.lists(strategy, min_size=n, max_size=n))).reshape(batch, count)

    x0, y0 = draw(ints), draw(ints)
    x1, y1 = x0 + draw(st.integers(-1, 20)), y0 + draw(st.integers(-1, 20))
    mask = draw(st.booleans())
    values = np.arange(1, count + 1, dtype=np.uint8) * 10
    grid = np.array(data.draw(st.lists(st.booleans(), min_size=batch * 12, max_size=batch * 12)))
    grid = grid.reshape(batch, 3, 4)
    origin = (data.draw(st.integers(-5, 8)), data.draw(st.integers(-5, 8)))
    frames = []
    for backend in ("numba", "numpy"):
        canvas = Canvas(batch, size, backend=backend)
        assert canvas.compiled == (backend == "numba")
        canvas.fill_rects(x0, y0, x1, y1, values, mask=mask)
        canvas.fill_cells(grid, (2, 3), origin, np.array([[7], [8], [9]], np.uint8))
        frames.append(canvas.pixels.copy())
    np.testing.assert_array_equal(frames[0], frames[1])


def test_canvas_without_numba_uses_the_numpy_painters(monkeypatch):
    from emdp_drive.games import _paint

    monkeypatch.setattr(_paint, "AVAILABLE", False)
    assert not Canvas(2).compiled
    with pytest.raises(ConfigError, match="needs numba"):
        Canvas(2, backend="numba")
