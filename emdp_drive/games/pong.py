"""Pong as an eMDP: player 1 (the right paddle) simulated, player 2 and the ball replayed.

Court coordinates are *units*, 2 per pixel of the 80×80 frame: ``x`` to the right, ``y`` down,
the playfield spans ``TOP <= y < BOTTOM`` between two walls, objects are boxes given by their
top-left corner. One step is one agent decision (like ALE's frame skip).

Mechanics of one step, in order (all batched over B games):

1. Paddles: ``vy' = FRICTION * vy + ACCEL * command``, ``y' = clip(y + vy', TOP, BOTTOM - H)``
   and ``vy' = 0`` when the clip bit; the command is -2..2 for the agent's 5 actions (negative
   = up), -1..1 for the demonstrator's NOOP/UP/DOWN.
2. Ball: ``(x, y) += (vx, vy)``; a wall mirrors ``y`` about the wall and flips ``vy``.
3. A ball that crosses a paddle's front face while overlapping it vertically is mirrored about
   the face; ``vx`` flips and speeds up by ``SPEEDUP`` (up to ``MAX_VX``) and
   ``vy = SPIN * (ball centre - paddle centre)``: the return angle depends on where it hit.
4. A ball fully past the left edge is a point for player 1, past the right edge for player 2;
   it is served again from the centre towards the player who lost the point. The first to
   ``WINNING_SCORE`` ends the game.

Replayed state (``unresponsive``): ``paddle2`` [B, 2] (y, vy), ``ball`` [B, 4] (x, y, vx, vy),
``score`` [B, 2] int64 (player 1, player 2) and ``p1_hit`` [B] bool (the ball bounced off
player 1's paddle in the step that led here).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from . import _paint
from ._paint import fill_sized, paint_digits
from .base import BallGame, GameRecording, MissedBallTerm, PlayTape, play_sizes
from .render import DIGIT_FONT, Canvas

__all__ = ["MissedBall", "Pong", "ball_step", "paddle_step"]

COURT = 160.0  # court width and height [units]
UNITS_PER_PIXEL = 2.0
TOP, BOTTOM = 16.0, 152.0  # playfield between the walls [units]
PADDLE_H, PADDLE_W, BALL = 16.0, 4.0, 4.0  # sizes [units]
P1_X, P2_X = 140.0, 16.0  # left edge of each paddle [units]; player 1 is on the right
FRICTION, ACCEL = 0.5, 3.0  # paddle velocity decay per step and acceleration per command unit
SERVE_VX, SPEEDUP, MAX_VX = 4.0, 0.5, 8.0  # ball speeds [units/step]
SPIN = 0.5  # vertical ball speed per unit of hit offset from the paddle centre
WINNING_SCORE = 21

AGENT_COMMANDS = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
DEMO_TO_AGENT = np.array([2, 1, 3], np.int64)  # NOOP -> stay, UP -> up, DOWN -> down
DEMO_COMMANDS = AGENT_COMMANDS[DEMO_TO_AGENT]

# grey levels (ALE's colours through luminance)
BACKGROUND, WALL, P1_GREY, P2_GREY, BALL_GREY = 87, 236, 147, 120, 236


def paddle_step(paddle: np.ndarray, command: np.ndarray) -> np.ndarray:
    """Move paddles ``[B, 2]`` (y [units], vy [units/step]) by ``command`` [B] in -2..2."""
    velocity = FRICTION * paddle[:, 1] + ACCEL * command
    raw = paddle[:, 0] + velocity
    y = np.clip(raw, TOP, BOTTOM - PADDLE_H)
    velocity = np.where(y != raw, 0.0, velocity)
    return np.stack([y, velocity], axis=1)


def _paddle_hit(
    old_x: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    vx: np.ndarray,
    paddle_y: np.ndarray,
    face: float,
    moving_right: bool,
) -> np.ndarray:
    """[B] bool: the ball's leading edge crossed ``face`` this step and overlaps the paddle."""
    if moving_right:
        crossed = (vx > 0) & (old_x + BALL <= face) & (x + BALL > face)
    else:
        crossed = (vx < 0) & (old_x >= face) & (x < face)
    overlaps = (y + BALL > paddle_y) & (y < paddle_y + PADDLE_H)
    return crossed & overlaps


def ball_step(
    ball: np.ndarray, paddle1_y: np.ndarray, paddle2_y: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Advance balls ``[B, 4]`` (x, y, vx, vy) one step against the paddles' new ``y`` [B].

    Returns ``(ball', p1_hit, p2_hit, scorer)``: the moved ball (before any serve), whether it
    bounced off player 1's / player 2's paddle, and ``scorer`` [B] int64 (1 or 2 when that
    player won the point this step, else 0).
    """
    old_x = ball[:, 0]
    x = ball[:, 0] + ball[:, 2]
    y = ball[:, 1] + ball[:, 3]
    vx = ball[:, 2].copy()
    vy = ball[:, 3].copy()
    above = y < TOP
    y = np.where(above, 2 * TOP - y, y)
    below = y + BALL > BOTTOM
    y = np.where(below, 2 * (BOTTOM - BALL) - y, y)
    vy = np.where(above | below, -vy, vy)

    p1_hit = _paddle_hit(old_x, x, y, vx, paddle1_y, P1_X, moving_right=True)
    p2_hit = _paddle_hit(old_x, x, y, vx, paddle2_y, P2_X + PADDLE_W, moving_right=False)
    x = np.where(p1_hit, 2 * (P1_X - BALL) - x, x)
    x = np.where(p2_hit, 2 * (P2_X + PADDLE_W) - x, x)
    hit = p1_hit | p2_hit
    paddle_centre = np.where(p1_hit, paddle1_y, paddle2_y) + PADDLE_H / 2
    vy = np.where(hit, SPIN * (y + BALL / 2 - paddle_centre), vy)
    vx = np.where(hit, -np.sign(vx) * np.minimum(np.abs(vx) + SPEEDUP, MAX_VX), vx)

    scorer = np.where(x + BALL <= 0, 1, np.where(x >= COURT, 2, 0)).astype(np.int64)
    return np.stack([x, y, vx, vy], axis=1), p1_hit, p2_hit, scorer


def _paddle_frames(paddle: np.ndarray, action: np.ndarray) -> np.ndarray:
    """:func:`paddle_step` with the agent's commands ``AGENT_COMMANDS[action]`` in one compiled
    pass (the same float operations): ``paddle`` [B, 2], ``action`` [B] int64 -> [B, 2]."""
    out = np.empty_like(paddle)
    for b in range(paddle.shape[0]):
        velocity = FRICTION * paddle[b, 1] + ACCEL * AGENT_COMMANDS[action[b]]
        raw = paddle[b, 0] + velocity
        y = raw if raw >= TOP else TOP  # np.clip = minimum(maximum(raw, lo), hi)
        y = y if y <= BOTTOM - PADDLE_H else BOTTOM - PADDLE_H
        out[b, 0] = y
        out[b, 1] = 0.0 if y != raw else velocity
    return out


_paddle_compiled = _paint.jit(_paddle_frames)


def _draw_frames(pixels, paddle1, paddle2, ball, score, font):
    """The objects of :meth:`Pong.draw` in one pass over the batch (compiled), onto the cleared
    ``pixels`` [B, 80, 80] uint8: paddles ``[B, 2]`` (y, vy) and ``ball`` [B, 4] [units], ``score``
    [B, 2] int64, ``font`` the digit glyphs; the same pixels as the Canvas calls."""
    half = 1.0 / UNITS_PER_PIXEL
    p2_x, p1_x = int(P2_X * half), int(P1_X * half)
    paddle_w, paddle_h, ball_px = int(PADDLE_W * half), int(PADDLE_H * half), int(BALL * half)
    for b in range(pixels.shape[0]):
        p2_top = int(np.floor(paddle2[b, 0] * half))
        p1_top = int(np.floor(paddle1[b, 0] * half))
        fill_sized(pixels, b, p2_x, p2_top, paddle_w, paddle_h, np.uint8(P2_GREY))
        fill_sized(pixels, b, p1_x, p1_top, paddle_w, paddle_h, np.uint8(P1_GREY))
        ball_x, ball_y = int(np.floor(ball[b, 0] * half)), int(np.floor(ball[b, 1] * half))
        fill_sized(pixels, b, ball_x, ball_y, ball_px, ball_px, np.uint8(BALL_GREY))
    paint_digits(pixels, np.clip(score[:, 1], 0, 99), font, 12, 1, np.uint8(P2_GREY), 2, 1)
    paint_digits(pixels, np.clip(score[:, 0], 0, 99), font, 60, 1, np.uint8(P1_GREY), 2, 1)


_draw_compiled = _paint.jit(_draw_frames)


def _fold(y: np.ndarray) -> np.ndarray:
    """Where a ball top ``y`` ends up after mirroring off the walls (for the demonstrators)."""
    span = BOTTOM - BALL - TOP
    r = np.mod(y - TOP, 2 * span)
    return TOP + np.where(r > span, 2 * span - r, r)


def _track(paddle_y: np.ndarray, target: np.ndarray, dead_zone: np.ndarray) -> np.ndarray:
    """Demonstrator action (0 NOOP, 1 UP, 2 DOWN) moving the paddle centre towards ``target``."""
    error = target - (paddle_y + PADDLE_H / 2)
    return np.where(error < -dead_zone, 1, np.where(error > dead_zone, 2, 0)).astype(np.int64)


@dataclass(frozen=True, slots=True)
class MissedBall(MissedBallTerm):
    """App. D termination: the replayed ball bounced off the expert's paddle where the agent's
    paddle is not (the agent would have missed it). ``[B]`` bool."""

    axis, size, reach, hit_field = 1, BALL, PADDLE_H, "p1_hit"  # along y, the paddle height


class Pong(BallGame):
    """Two-player Pong; player 1 is the right paddle.

    Args:
        terminate_on_miss: offer the :class:`MissedBall` termination term (App. D).
    """

    name: ClassVar[str] = "pong"
    agent_actions: ClassVar[tuple[str, ...]] = ("up_fast", "up", "stay", "down", "down_fast")
    demo_actions: ClassVar[tuple[str, ...]] = ("NOOP", "UP", "DOWN")
    responsive_fields: ClassVar[tuple[str, ...]] = ("y", "vy")
    distance_weights: ClassVar[tuple[float, ...]] = (1.0, 0.25)

    missed_ball = MissedBall

    def __init__(self, terminate_on_miss: bool = True) -> None:
        super().__init__(terminate_on_miss)
        background = Canvas(1)
        background.clear(BACKGROUND)
        wall_rows = [(int(TOP / UNITS_PER_PIXEL) - 2, int(TOP / UNITS_PER_PIXEL))]
        wall_rows.append((int(BOTTOM / UNITS_PER_PIXEL), int(BOTTOM / UNITS_PER_PIXEL) + 2))
        for y0, y1 in wall_rows:
            background.fill_rects(0, y0, 80, y1, WALL)
        self.background = background.pixels[0].copy()

    # -- kernel --------------------------------------------------------------------------------

    def step_responsive(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """Player 1's paddle ``[B, 2]`` (y, vy) after the agent's commands ``[B]`` (0..4)."""
        action = self.check_agent_action(action)
        if _paint.AVAILABLE and _paddle_compiled is not None:
            return _paddle_compiled(np.ascontiguousarray(responsive, np.float64), action)
        return paddle_step(np.asarray(responsive, np.float64), AGENT_COMMANDS[action])

    def demo_to_agent(self, demo_action: np.ndarray) -> np.ndarray:
        return DEMO_TO_AGENT[self.check_demo_action(demo_action)]

    # -- demonstrators -------------------------------------------------------------------------

    def play(self, num_games: int, max_len: int, seed: int) -> GameRecording:
        """``num_games`` games between two scripted players, each with its own seeded style.

        Player 1 predicts where the ball will cross its face (mirroring off the walls), aims
        off-centre to angle its returns and drifts home while the ball moves away. Player 2
        chases the ball's current height with a bias redrawn at every hit. Both have a dead
        zone and occasional lapses (a random action).
        """
        batch, max_len = play_sizes("Pong", num_games, max_len)
        rng = np.random.default_rng(seed)
        aim = rng.uniform(-6.0, 6.0, batch)
        home = rng.uniform(0.3, 0.9, batch)
        dead1 = rng.uniform(1.5, 5.0, batch)
        lapse1 = rng.uniform(0.02, 0.08, batch)
        dead2 = rng.uniform(2.0, 6.0, batch)
        lapse2 = rng.uniform(0.03, 0.12, batch)
        bias_scale2 = rng.uniform(3.0, 9.0, batch)
        error_scale1 = rng.uniform(3.0, 10.0, batch)

        centre = (TOP + BOTTOM - PADDLE_H) / 2
        paddle1 = np.stack([np.full(batch, centre), np.zeros(batch)], axis=1)
        paddle2 = paddle1.copy()
        ball = self._serve(rng, batch, np.where(rng.random(batch) < 0.5, 1.0, -1.0))
        score = np.zeros((batch, 2), np.int64)
        bias2 = rng.normal(0.0, 1.0, batch) * bias_scale2
        error1 = rng.normal(0.0, 1.0, batch) * error_scale1
        p1_hit = np.zeros(batch, bool)

        tape = PlayTape(
            max_len, responsive=paddle1, paddle2=paddle2, ball=ball, score=score, p1_hit=p1_hit
        )
        for t in range(max_len - 1):
            ball_centre = ball[:, 1] + BALL / 2
            steps_to_p1 = np.maximum(P1_X - BALL - ball[:, 0], 0.0) / np.maximum(ball[:, 2], 1e-6)
            predicted = _fold(ball[:, 1] + ball[:, 3] * steps_to_p1) + BALL / 2
            target1 = np.where(
                ball[:, 2] > 0,
                predicted + aim + error1,
                home * (TOP + BOTTOM) / 2 + (1 - home) * ball_centre,
            )
            act1 = _track(paddle1[:, 0], target1, dead1)
            act1 = np.where(rng.random(batch) < lapse1, rng.integers(0, 3, batch), act1)
            target2 = np.where(ball[:, 2] < 0, ball_centre + bias2, (TOP + BOTTOM) / 2)
            act2 = _track(paddle2[:, 0], target2, dead2)
            act2 = np.where(rng.random(batch) < lapse2, rng.integers(0, 3, batch), act2)

            new_paddle1 = self.step_responsive(paddle1, {}, self.demo_to_agent(act1))
            new_paddle2 = paddle_step(paddle2, DEMO_COMMANDS[act2])
            new_ball, p1_hit, p2_hit, scorer = ball_step(ball, new_paddle1[:, 0], new_paddle2[:, 0])
            serve = scorer > 0
            if np.any(serve):
                # served towards the player who lost the point
                served = self._serve(rng, batch, np.where(scorer == 1, -1.0, 1.0))
                new_ball = np.where(serve[:, None], served, new_ball)
            rally = p2_hit | p1_hit | serve
            bias2 = np.where(rally, rng.normal(0.0, 1.0, batch) * bias_scale2, bias2)
            error1 = np.where(rally, rng.normal(0.0, 1.0, batch) * error_scale1, error1)
            new_score = score + np.stack([scorer == 1, scorer == 2], axis=1)

            # finished games keep their last state (finite padding)
            paddle1, paddle2 = tape.hold(new_paddle1, paddle1), tape.hold(new_paddle2, paddle2)
            ball, score = tape.hold(new_ball, ball), tape.hold(new_score, score)
            p1_hit = tape.hold(p1_hit, False)
            won = score.max(axis=1) >= WINNING_SCORE
            tape.step(t, act1, won, paddle1, paddle2, ball, score, p1_hit)
        return tape.recording(self.name, seed)

    @staticmethod
    def _serve(rng: np.random.Generator, batch: int, direction: np.ndarray) -> np.ndarray:
        y = rng.uniform(TOP + 24.0, BOTTOM - 24.0 - BALL, batch)
        vy = rng.choice(np.array([-3.0, -2.0, 2.0, 3.0]), batch)
        return np.stack([np.full(batch, (COURT - BALL) / 2), y, direction * SERVE_VX, vy], axis=1)

    # -- observations --------------------------------------------------------------------------

    @staticmethod
    def _rects(paddle1: np.ndarray, paddle2: np.ndarray, ball: np.ndarray):
        to_px = 1.0 / UNITS_PER_PIXEL
        batch = len(paddle1)
        p1_top = np.floor(paddle1[:, 0] * to_px).astype(np.int64)
        p2_top = np.floor(paddle2[:, 0] * to_px).astype(np.int64)
        ball_x = np.floor(ball[:, 0] * to_px).astype(np.int64)
        ball_y = np.floor(ball[:, 1] * to_px).astype(np.int64)
        size = int(BALL * to_px)
        height = int(PADDLE_H * to_px)
        x0 = np.stack(
            [np.full(batch, int(P2_X * to_px)), np.full(batch, int(P1_X * to_px)), ball_x], 1
        )
        y0 = np.stack([p2_top, p1_top, ball_y], axis=1)
        widths = np.array([int(PADDLE_W * to_px), int(PADDLE_W * to_px), size])
        heights = np.array([height, height, size])
        return x0, y0, x0 + widths, y0 + heights

    def draw(
        self, canvas: Canvas, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> None:
        """Walls, player 2 (left), player 1 (right), the ball on top, and both scores."""
        if canvas.compiled and _draw_compiled is not None:
            ball, score = unresponsive["ball"], unresponsive["score"]
            canvas.clear(self.background)
            _draw_compiled(
                canvas.pixels,
                np.ascontiguousarray(responsive, np.float64),
                np.ascontiguousarray(unresponsive["paddle2"], np.float64),
                np.ascontiguousarray(ball, np.float64),
                np.ascontiguousarray(score, np.int64),
                DIGIT_FONT,
            )
            return
        canvas.clear(self.background)
        x0, y0, x1, y1 = self._rects(responsive, unresponsive["paddle2"], unresponsive["ball"])
        canvas.fill_rects(x0, y0, x1, y1, np.array([P2_GREY, P1_GREY, BALL_GREY], np.uint8))
        score = unresponsive["score"]
        canvas.draw_digits(score[:, 1], 12, 1, P2_GREY)
        canvas.draw_digits(score[:, 0], 60, 1, P1_GREY)

    def expert_layer(self, agent, expert, unresponsive) -> np.ndarray:
        """Only player 1's paddle, drawn at the expert's state."""
        canvas = Canvas(len(expert))
        x0, y0, x1, y1 = self._rects(expert, unresponsive["paddle2"], unresponsive["ball"])
        canvas.fill_rects(x0[:, 1], y0[:, 1], x1[:, 1], y1[:, 1], P1_GREY)
        return canvas.pixels

    def object_features(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> np.ndarray:
        """``[B, 8]``: (y, vy) of player 1 and 2, (x, y, vx, vy) of the ball; positions as
        ``(u - 80) / 80``, velocities / 12."""
        half = COURT / 2
        ball = unresponsive["ball"]
        paddle2 = unresponsive["paddle2"]
        features = np.stack(
            [
                (responsive[:, 0] - half) / half,
                responsive[:, 1] / 12.0,
                (paddle2[:, 0] - half) / half,
                paddle2[:, 1] / 12.0,
                (ball[:, 0] - half) / half,
                (ball[:, 1] - half) / half,
                ball[:, 2] / 12.0,
                ball[:, 3] / 12.0,
            ],
            axis=1,
        )
        return features.astype(np.float32)
