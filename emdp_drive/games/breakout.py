"""Breakout as an eMDP: the racket simulated, the ball and the brick wall replayed.

Court coordinates are *units*, 2 per pixel of the 80×80 frame: ``x`` to the right, ``y`` down,
objects are boxes given by their top-left corner. The playfield is ``LEFT <= x < RIGHT`` between
the side walls and ``y >= TOP`` below the top wall; the wall is ``ROWS × COLS`` bricks of
``BRICK_W × BRICK_H`` units starting at ``BRICK_TOP``.

Mechanics of one step, in order (batched over B games):

1. Racket: ``x' = clip(x + speed[a], LEFT, RIGHT - RACKET_W)``, ``vx' = x' - x``; the agent has 7
   speeds, the demonstrator's NOOP/FIRE stand still and RIGHT/LEFT move at ``±RACKET_SPEED``.
2. Ball (when in play): ``(x, y) += (vx, vy)``, mirrored off the side and top walls.
3. If the ball's centre is in a standing brick, the brick is removed, ``vy`` flips, the score
   grows by the row's points and a top-two-row brick speeds the ball up to ``FAST_VY``.
4. A falling ball whose bottom crosses the racket's top while overlapping it is mirrored up and
   gets ``vx = SPIN * (ball centre - racket centre)``.
5. A ball below the court is lost (one life); FIRE serves a new one. No lives: game over. A
   cleared wall is rebuilt.

Replayed state (``unresponsive``): ``ball`` [B, 5] (x, y, vx, vy, in_play 0/1), ``bricks``
[B, ROWS, COLS] bool, ``score`` [B] int64, ``lives`` [B] int64, ``racket_hit`` [B] bool (the
ball bounced off the racket in the step that led here).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from . import _paint
from ._paint import fill_sized, paint_digits
from .base import BallGame, GameRecording, MissedBallTerm, PlayTape, play_sizes
from .render import DIGIT_FONT, Canvas

__all__ = ["Breakout", "MissedBall", "ball_step", "racket_step"]

COURT = 160.0  # width and height [units]
UNITS_PER_PIXEL = 2.0
LEFT, RIGHT, TOP = 8.0, 152.0, 20.0  # playfield bounds [units]
ROWS, COLS = 6, 18
BRICK_W, BRICK_H, BRICK_TOP = 8.0, 6.0, 40.0  # [units]
ROW_POINTS = np.array([7, 7, 4, 4, 1, 1], np.int64)
RACKET_Y, RACKET_W, RACKET_H = 148.0, 16.0, 4.0  # [units]
BALL = 4.0
RACKET_SPEED = 6.0  # the demonstrator's LEFT/RIGHT speed [units/step]
AGENT_SPEEDS = np.array([-9.0, -6.0, -3.0, 0.0, 3.0, 6.0, 9.0])
DEMO_TO_AGENT = np.array([3, 3, 5, 1], np.int64)  # NOOP, FIRE -> stay; RIGHT -> right; LEFT -> left
SERVE_VY, FAST_VY, SPIN = 4.0, 5.5, 0.4
LIVES = 5

BACKGROUND, WALL, RACKET_GREY, BALL_GREY, SCORE_GREY = 0, 142, 110, 110, 142
ROW_GREYS = np.array([96, 110, 128, 136, 130, 70], np.uint8)  # red, orange, ... blue rows


def racket_step(racket: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """Rackets ``[B, 2]`` (x [units], vx [units/step]) moved by ``speed`` [B] [units/step]."""
    x = np.clip(racket[:, 0] + speed, LEFT, RIGHT - RACKET_W)
    return np.stack([x, x - racket[:, 0]], axis=1)


def ball_step(
    ball: np.ndarray, bricks: np.ndarray, racket_x: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Advance balls ``[B, 5]`` against the walls, ``bricks`` [B, ROWS, COLS] and the rackets'
    new ``x`` [B]. Balls not in play stay where they are.

    Returns ``(ball', bricks', points [B] int64, racket_hit [B] bool, lost [B] bool)``.
    """
    batch = len(ball)
    in_play = ball[:, 4] > 0
    old_y = ball[:, 1]
    x = ball[:, 0] + ball[:, 2]
    y = ball[:, 1] + ball[:, 3]
    vx, vy = ball[:, 2].copy(), ball[:, 3].copy()
    left = x < LEFT
    x = np.where(left, 2 * LEFT - x, x)
    right = x + BALL > RIGHT
    x = np.where(right, 2 * (RIGHT - BALL) - x, x)
    vx = np.where(left | right, -vx, vx)
    top = y < TOP
    y = np.where(top, 2 * TOP - y, y)
    vy = np.where(top, -vy, vy)

    row = np.floor((y + BALL / 2 - BRICK_TOP) / BRICK_H).astype(np.int64)
    col = np.floor((x + BALL / 2 - LEFT) / BRICK_W).astype(np.int64)
    inside = in_play & (row >= 0) & (row < ROWS) & (col >= 0) & (col < COLS)
    games = np.arange(batch)
    row_c, col_c = np.clip(row, 0, ROWS - 1), np.clip(col, 0, COLS - 1)
    broke = inside & bricks[games, row_c, col_c]
    bricks = bricks.copy()
    bricks[games[broke], row_c[broke], col_c[broke]] = False
    points = np.where(broke, ROW_POINTS[row_c], 0)
    vy = np.where(broke, -vy, vy)
    vy = np.where(broke & (row_c < 2), np.sign(vy) * np.maximum(np.abs(vy), FAST_VY), vy)

    racket_hit = (
        in_play
        & (vy > 0)
        & (old_y + BALL <= RACKET_Y)
        & (y + BALL > RACKET_Y)
        & (x + BALL > racket_x)
        & (x < racket_x + RACKET_W)
    )
    y = np.where(racket_hit, 2 * (RACKET_Y - BALL) - y, y)
    vy = np.where(racket_hit, -vy, vy)
    vx = np.where(racket_hit, SPIN * (x + BALL / 2 - (racket_x + RACKET_W / 2)), vx)
    lost = in_play & (y >= COURT)

    moved = np.stack([x, y, vx, vy, np.where(lost, 0.0, 1.0)], axis=1)
    parked = np.zeros_like(ball)
    new_ball = np.where(in_play[:, None], np.where(lost[:, None], parked, moved), ball)
    return new_ball, bricks, points, racket_hit, lost


def _fold_x(x: np.ndarray) -> np.ndarray:
    span = RIGHT - BALL - LEFT
    r = np.mod(x - LEFT, 2 * span)
    return LEFT + np.where(r > span, 2 * span - r, r)


@dataclass(frozen=True, slots=True)
class MissedBall(MissedBallTerm):
    """App. D termination: the replayed ball bounced off the expert's racket where the agent's
    racket is not. ``[B]`` bool."""

    axis, size, reach, hit_field = 0, BALL, RACKET_W, "racket_hit"  # along x, the racket width


def _draw_frames(pixels, racket, bricks, ball, score, lives, font):
    """The objects of :meth:`Breakout.draw` in one compiled pass over the batch, onto the
    cleared ``pixels`` [B, 80, 80] uint8: ``racket`` [B, 2], ``bricks`` [B, ROWS, COLS] bool,
    ``ball`` [B, 5] [units], ``score`` and ``lives`` [B] int64, ``font`` the digit glyphs; the
    same pixels as the Canvas calls."""
    left, top = int(LEFT / UNITS_PER_PIXEL), int(BRICK_TOP / UNITS_PER_PIXEL)
    cell_h, cell_w = int(BRICK_H / UNITS_PER_PIXEL), int(BRICK_W / UNITS_PER_PIXEL)
    racket_y, racket_w = int(RACKET_Y / UNITS_PER_PIXEL), int(RACKET_W / UNITS_PER_PIXEL)
    racket_h, size = int(RACKET_H / UNITS_PER_PIXEL), int(BALL / UNITS_PER_PIXEL)
    greys = ROW_GREYS
    for b in range(pixels.shape[0]):
        # the brick wall lies inside the frame: no clipping, constant loop bounds
        for r in range(ROWS):
            y0 = top + r * cell_h
            grey = greys[r]
            for c in range(COLS):
                if bricks[b, r, c]:
                    x0 = left + c * cell_w
                    for y in range(y0, y0 + cell_h):
                        for x in range(x0, x0 + cell_w):
                            pixels[b, y, x] = grey
        rx0 = int(np.floor(racket[b, 0] / UNITS_PER_PIXEL))
        fill_sized(pixels, b, rx0, racket_y, racket_w, racket_h, np.uint8(RACKET_GREY))
        if ball[b, 4] > 0:
            bx0 = int(np.floor(ball[b, 0] / UNITS_PER_PIXEL))
            by0 = int(np.floor(ball[b, 1] / UNITS_PER_PIXEL))
            fill_sized(pixels, b, bx0, by0, size, size, np.uint8(BALL_GREY))
    paint_digits(pixels, np.clip(score, 0, 999), font, 8, 1, np.uint8(SCORE_GREY), 3, 1)
    paint_digits(pixels, np.clip(lives, 0, 9), font, 60, 1, np.uint8(SCORE_GREY), 1, 1)


_draw_compiled = _paint.jit(_draw_frames)


class Breakout(BallGame):
    """Single-player Breakout; the racket is the responsive part.

    Args:
        terminate_on_miss: offer the :class:`MissedBall` termination term (App. D).
    """

    name: ClassVar[str] = "breakout"
    agent_actions: ClassVar[tuple[str, ...]] = (
        "left_fast",
        "left",
        "left_slow",
        "stay",
        "right_slow",
        "right",
        "right_fast",
    )
    demo_actions: ClassVar[tuple[str, ...]] = ("NOOP", "FIRE", "RIGHT", "LEFT")
    responsive_fields: ClassVar[tuple[str, ...]] = ("x", "vx")
    distance_weights: ClassVar[tuple[float, ...]] = (1.0, 0.25)

    missed_ball = MissedBall

    def __init__(self, terminate_on_miss: bool = True) -> None:
        super().__init__(terminate_on_miss)
        canvas = Canvas(1)
        to_px = 1.0 / UNITS_PER_PIXEL
        left_px, right_px, top_px = int(LEFT * to_px), int(RIGHT * to_px), int(TOP * to_px)
        canvas.fill_rects(
            np.array([[0, 0, right_px]]),
            np.array([[top_px - 3, top_px - 3, top_px - 3]]),
            np.array([[80, left_px, 80]]),
            np.array([[top_px, 80, 80]]),
            WALL,
        )
        self.background = canvas.pixels[0].copy()

    # -- kernel --------------------------------------------------------------------------------

    def step_responsive(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """The racket ``[B, 2]`` (x, vx) after the agent's actions ``[B]`` (0..6)."""
        action = self.check_agent_action(action)
        return racket_step(np.asarray(responsive, np.float64), AGENT_SPEEDS[action])

    def demo_to_agent(self, demo_action: np.ndarray) -> np.ndarray:
        return DEMO_TO_AGENT[self.check_demo_action(demo_action)]

    # -- demonstrator --------------------------------------------------------------------------

    def play(self, num_games: int, max_len: int, seed: int) -> GameRecording:
        """``num_games`` games of a scripted player with a seeded style.

        The player serves after a short, style-dependent wait, follows the ball's predicted
        landing point (mirrored off the side walls) once it falls below a reaction height,
        aims off-centre to angle the ball, and lapses now and then (a random action).
        """
        batch, max_len = play_sizes("Breakout", num_games, max_len)
        rng = np.random.default_rng(seed)
        aim = rng.uniform(-3.0, 3.0, batch)
        dead = rng.uniform(1.0, 3.0, batch)
        lapse = rng.uniform(0.02, 0.1, batch)
        react_y = rng.uniform(60.0, 110.0, batch)
        serve_prob = rng.uniform(0.2, 0.6, batch)
        error_scale = rng.uniform(1.5, 5.0, batch)
        aim_error = rng.normal(0.0, 1.0, batch) * error_scale

        racket = np.stack([np.full(batch, (LEFT + RIGHT - RACKET_W) / 2), np.zeros(batch)], 1)
        ball = np.zeros((batch, 5))
        full_wall = np.ones((ROWS, COLS), bool)
        bricks = np.ones((batch, ROWS, COLS), bool)
        score = np.zeros(batch, np.int64)
        lives = np.full(batch, LIVES, np.int64)
        racket_hit = np.zeros(batch, bool)

        tape = PlayTape(
            max_len,
            responsive=racket,
            ball=ball,
            bricks=bricks,
            score=score,
            lives=lives,
            racket_hit=racket_hit,
        )
        for t in range(max_len - 1):
            in_play = ball[:, 4] > 0
            falling = ball[:, 3] > 0
            steps = np.maximum(RACKET_Y - BALL - ball[:, 1], 0.0) / np.maximum(ball[:, 3], 1e-6)
            landing = _fold_x(ball[:, 0] + ball[:, 2] * steps) + BALL / 2
            follow = in_play & falling & (ball[:, 1] > react_y)
            target = np.where(
                follow, landing + aim + aim_error, np.where(in_play, ball[:, 0] + BALL / 2, 80.0)
            )
            offset = target - (racket[:, 0] + RACKET_W / 2)
            act = np.where(offset > dead, 2, np.where(offset < -dead, 3, 0))
            act = np.where(~in_play & (rng.random(batch) < serve_prob), 1, act)
            act = np.where(rng.random(batch) < lapse, rng.integers(0, 4, batch), act)

            new_racket = self.step_responsive(racket, {}, self.demo_to_agent(act))
            new_ball, new_bricks, points, racket_hit, lost = ball_step(
                ball, bricks, new_racket[:, 0]
            )
            serve = ~in_play & (act == 1)
            served = np.stack(
                [
                    rng.uniform(LEFT + 8.0, RIGHT - 8.0 - BALL, batch),
                    np.full(batch, BRICK_TOP + ROWS * BRICK_H + 16.0),
                    rng.choice(np.array([-2.0, -1.0, 1.0, 2.0]), batch),
                    np.full(batch, SERVE_VY),
                    np.ones(batch),
                ],
                axis=1,
            )
            new_ball = np.where(serve[:, None], served, new_ball)
            aim_error = np.where(
                racket_hit | serve, rng.normal(0.0, 1.0, batch) * error_scale, aim_error
            )
            cleared = ~new_bricks.any(axis=(1, 2))
            new_bricks = np.where(cleared[:, None, None], full_wall, new_bricks)
            new_lives = lives - lost

            racket, ball = tape.hold(new_racket, racket), tape.hold(new_ball, ball)
            bricks, lives = tape.hold(new_bricks, bricks), tape.hold(new_lives, lives)
            score = tape.hold(score + points, score)
            racket_hit &= tape.running
            tape.step(t, act, lives <= 0, racket, ball, bricks, score, lives, racket_hit)
        return tape.recording(self.name, seed)

    # -- observations --------------------------------------------------------------------------

    @staticmethod
    def _racket_rect(racket: np.ndarray):
        x0 = np.floor(racket[:, 0] / UNITS_PER_PIXEL).astype(np.int64)
        y0 = int(RACKET_Y / UNITS_PER_PIXEL)
        return x0, y0, x0 + int(RACKET_W / UNITS_PER_PIXEL), y0 + int(RACKET_H / UNITS_PER_PIXEL)

    def draw(
        self, canvas: Canvas, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> None:
        """Walls, bricks (a grey level per row), the racket, the ball (if in play), score and
        lives."""
        canvas.clear(self.background)
        if canvas.compiled and _draw_compiled is not None:
            _draw_compiled(
                canvas.pixels,
                np.ascontiguousarray(responsive, np.float64),
                np.ascontiguousarray(unresponsive["bricks"], bool),
                np.ascontiguousarray(unresponsive["ball"], np.float64),
                np.ascontiguousarray(unresponsive["score"], np.int64),
                np.ascontiguousarray(unresponsive["lives"], np.int64),
                DIGIT_FONT,
            )
            return
        origin = (int(LEFT / UNITS_PER_PIXEL), int(BRICK_TOP / UNITS_PER_PIXEL))
        cell = (int(BRICK_H / UNITS_PER_PIXEL), int(BRICK_W / UNITS_PER_PIXEL))
        canvas.fill_cells(unresponsive["bricks"], cell, origin, ROW_GREYS[:, None])
        ball = unresponsive["ball"]
        rx0, ry0, rx1, ry1 = self._racket_rect(responsive)
        bx0 = np.floor(ball[:, 0] / UNITS_PER_PIXEL).astype(np.int64)
        by0 = np.floor(ball[:, 1] / UNITS_PER_PIXEL).astype(np.int64)
        size = int(BALL / UNITS_PER_PIXEL)
        batch = len(responsive)
        canvas.fill_rects(
            np.stack([rx0, bx0], 1),
            np.stack([np.full(batch, ry0), by0], 1),
            np.stack([rx1, bx0 + size], 1),
            np.stack([np.full(batch, ry1), by0 + size], 1),
            np.array([RACKET_GREY, BALL_GREY], np.uint8),
            mask=np.stack([np.ones(batch, bool), ball[:, 4] > 0], 1),
        )
        canvas.draw_digits(unresponsive["score"], 8, 1, SCORE_GREY, num_digits=3)
        canvas.draw_digits(unresponsive["lives"], 60, 1, SCORE_GREY, num_digits=1)

    def expert_layer(self, agent, expert, unresponsive) -> np.ndarray:
        """Only the racket, drawn at the expert's state."""
        canvas = Canvas(len(expert))
        canvas.fill_rects(*self._racket_rect(expert), RACKET_GREY)
        return canvas.pixels

    def object_features(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> np.ndarray:
        """``[B, 2 + 5 + ROWS*COLS]``: racket (x, vx), ball (x, y, vx, vy, in_play) and the
        bricks as 0/1; positions as ``(u - 80) / 80``, velocities / 10."""
        half = COURT / 2
        ball = unresponsive["ball"]
        head = np.stack(
            [
                (responsive[:, 0] - half) / half,
                responsive[:, 1] / 10.0,
                (ball[:, 0] - half) / half,
                (ball[:, 1] - half) / half,
                ball[:, 2] / 10.0,
                ball[:, 3] / 10.0,
                ball[:, 4],
            ],
            axis=1,
        )
        bricks = unresponsive["bricks"].reshape(len(ball), -1).astype(np.float64)
        return np.concatenate([head, bricks], axis=1).astype(np.float32)
