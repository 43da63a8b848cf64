"""Boxing: two boxers seen from above in a square ring; punches that land score and push back.

Object coordinates are ring units (1 unit = 1 pixel on the frame): ``x`` right in
``[HALF_W, RING - 1 - HALF_W]``, ``y`` down in ``[HALF_H, RING - 1 - HALF_H]``, the body
centre. A boxer's state is ``(x, y, punch_arm, punch_timer, cooldown, score, hits_taken)``:
``punch_arm`` is -1 (upper arm), +1 (lower arm) or 0 while no punch is out. Boxers always face
each other: ``facing = +1 if opponent.x >= x else -1``.

A punch thrown in step t-1 -> t is *fresh* at t (``punch_timer == PUNCH_FRAMES``) and is judged
in step t -> t+1 on the positions at t::

    fist   = (x + facing * (HALF_W + REACH),  y + punch_arm * ARM_DY)
    lands  = fresh and |fist_x - x_opp| <= HALF_W and |fist_y - y_opp| <= HALF_H

i.e. a horizontal gap of ``REACH``..``2 HALF_W + REACH`` between centres and the arm over the
opponent's body. A landed punch scores 1 for the attacker and knocks the victim ``KNOCK`` units
away from the attacker (that step the victim cannot move). Both boxers' punches are judged on
the state at t, which the eMDP kernel sees, so the kernel is exact for the punches it receives.

eMDP choice: boxer 2 is replayed, so a punch from the agent cannot push it: a landed agent
punch only adds to player 1's ``score``. The replayed boxer 2 keeps the expert's trajectory
(including the push-backs the expert's own punches caused). A move into the opponent's body is
cancelled, unless the bodies already overlap (a replayed boxer can walk into the agent), when
every move is allowed so the agent can get out.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from . import _paint
from ._paint import fill_centred, fill_sized, paint_digits
from .base import FRAME_SIZE, GamePort, GameRecording, PlayTape, map_demo_actions, play_sizes
from .render import DIGIT_FONT, Canvas

__all__ = ["Boxing", "PunchedCost", "SpacingCost"]

RING = 64
"""Side of the square ring [units]."""
ORIGIN = (8, 12)
"""Pixel (x, y) of ring unit (0, 0)."""
HALF_W, HALF_H = 3, 4
"""Body half extents [units] (bodies are 7 × 9)."""
ARM_DY = 3
"""Vertical offset of each arm from the body centre [units]."""
REACH = 6
"""How far a punching fist reaches past the body edge [units]."""
KNOCK = 4
"""Push-back of a boxer that is hit [units]."""
PUNCH_FRAMES = 3
"""Steps a thrown arm stays out (drawn extended)."""
COOLDOWN = 6
"""Steps between two punches of one boxer."""
KNOCKOUT = 100
"""A game ends when a boxer reaches this score (Atari's knockout)."""
SPEED = 1
"""Units a boxer moves per step."""
BACKGROUND, ROPE, BOXER1, BOXER2 = 70, 170, 236, 20
"""Grey levels of the ring floor, the ropes and the two boxers."""

X, Y, ARM, TIMER, COOL, SCORE, TAKEN = range(7)
_LO = np.array([HALF_W, HALF_H], np.float64)
_HI = np.array([RING - 1 - HALF_W, RING - 1 - HALF_H], np.float64)
# agent action -> (dx, dy) move and the arm it throws (0: none)
_MOVE = np.array([[0, 0], [0, -1], [0, 1], [-1, 0], [1, 0], [0, 0], [0, 0]], np.float64) * SPEED
_THROW = np.array([0, 0, 0, 0, 0, -1, 1], np.float64)
# demonstrator NOOP, UP, RIGHT, LEFT, DOWN, UPFIRE, DOWNFIRE -> agent index
_DEMO_TO_AGENT = np.array([0, 1, 4, 3, 2, 5, 6], np.int64)
_AGENT_TO_DEMO = np.argsort(_DEMO_TO_AGENT)


def _facing(me: np.ndarray, other: np.ndarray) -> np.ndarray:
    """[B] +1 when ``other`` is at or right of ``me`` (states [B, 7]), else -1."""
    return np.where(other[:, X] >= me[:, X], 1.0, -1.0)


def _lands(attacker: np.ndarray, defender: np.ndarray) -> np.ndarray:
    """[B] bool: the attacker's fresh punch reaches the defender (module docstring)."""
    fist_x = attacker[:, X] + _facing(attacker, defender) * (HALF_W + REACH)
    fist_y = attacker[:, Y] + attacker[:, ARM] * ARM_DY
    return (
        (attacker[:, TIMER] == PUNCH_FRAMES)
        & (np.abs(fist_x - defender[:, X]) <= HALF_W)
        & (np.abs(fist_y - defender[:, Y]) <= HALF_H)
    )


def _overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """[B] bool: bodies centred at a, b ([B, 2]) intersect."""
    return (np.abs(a[:, 0] - b[:, 0]) <= 2 * HALF_W) & (np.abs(a[:, 1] - b[:, 1]) <= 2 * HALF_H)


def _boxer_step(
    me: np.ndarray, opponent: np.ndarray, obstacle: np.ndarray, action: np.ndarray
) -> np.ndarray:
    """One boxer's step. ``me``, ``opponent`` [B, 7] at t (punches are judged on them),
    ``obstacle`` [B, 7] the opponent body to walk around, ``action`` [B] agent index -> [B, 7]."""
    out = me.copy()
    hit = _lands(opponent, me)
    out[:, SCORE] += _lands(me, opponent)
    out[:, TAKEN] += hit
    position = me[:, :2].copy()
    position[:, 0] += np.where(hit, _facing(opponent, me) * KNOCK, 0.0)
    step = np.where(hit[:, None], 0.0, _MOVE[action])
    moved = np.clip(position + step, _LO, _HI)
    blocked = _overlap(moved, obstacle[:, :2]) & ~_overlap(position, obstacle[:, :2])
    out[:, :2] = np.where(blocked[:, None], np.clip(position, _LO, _HI), moved)
    throw = (_THROW[action] != 0) & (me[:, COOL] == 0) & ~hit
    timer = np.maximum(me[:, TIMER] - 1, 0)
    out[:, TIMER] = np.where(throw, PUNCH_FRAMES, timer)
    out[:, ARM] = np.where(throw, _THROW[action], np.where(timer > 0, me[:, ARM], 0.0))
    out[:, COOL] = np.where(throw, COOLDOWN, np.maximum(me[:, COOL] - 1, 0))
    return out


@dataclass(frozen=True, slots=True)
class PunchedCost:
    """App. C shaping: ``-weight`` for every punch player 1 takes from the replayed boxer 2."""

    weight: float = 1.0
    name: str = "punched"

    def __call__(self, transition) -> np.ndarray:
        taken = transition.responsive[:, TAKEN] - transition.previous[:, TAKEN]
        return -self.weight * taken


@dataclass(frozen=True, slots=True)
class SpacingCost:
    """App. C shaping: ``-weight * (units outside [min_gap, max_gap]) / RING`` of the distance
    between the two boxers' centres (too close to punch, or out of the fight)."""

    min_gap: float = 2 * HALF_W + 1
    max_gap: float = 24.0
    weight: float = 1.0
    name: str = "spacing"

    def __call__(self, transition) -> np.ndarray:
        gap = np.hypot(
            *(transition.responsive[:, :2] - transition.unresponsive["opponent"][:, :2]).T
        )
        outside = np.maximum(self.min_gap - gap, 0.0) + np.maximum(gap - self.max_gap, 0.0)
        return -self.weight * outside / RING


@dataclass(frozen=True, slots=True)
class _Style:
    """Per-game demonstrator style, fields [B]: preferred horizontal gap [units], preferred arm
    (-1/+1), probability of punching when in reach, of a random action, of backing off while
    the opponent's arm is out."""

    gap: np.ndarray
    arm: np.ndarray
    punch: np.ndarray
    jitter: np.ndarray
    retreat: np.ndarray


def _draw_style(rng: np.random.Generator, batch: int, gap_lo: float, gap_hi: float) -> _Style:
    return _Style(
        gap=rng.uniform(gap_lo, gap_hi, batch),
        arm=rng.choice([-1.0, 1.0], batch),
        punch=rng.uniform(0.3, 0.9, batch),
        jitter=rng.uniform(0.05, 0.25, batch),
        retreat=rng.uniform(0.0, 0.6, batch),
    )


def _policy(
    me: np.ndarray, opponent: np.ndarray, style: _Style, rng: np.random.Generator
) -> np.ndarray:
    """Scripted boxer [B] agent actions: punch when an arm reaches, else line the preferred arm
    up with the opponent at the preferred gap; sometimes random, sometimes back off from a
    punch that is out."""
    batch = len(me)
    facing = _facing(me, opponent)
    gap = facing * (opponent[:, X] - me[:, X])
    in_range = (gap >= REACH) & (gap <= 2 * HALF_W + REACH)
    reach = [np.abs(me[:, Y] + arm * ARM_DY - opponent[:, Y]) <= HALF_H for arm in (-1, 1)]
    can_punch = in_range & (me[:, COOL] == 0) & (reach[0] | reach[1])
    use_lower = reach[1] & (~reach[0] | (style.arm > 0))
    punch = can_punch & (rng.random(batch) < style.punch)
    error_x = facing * (gap - style.gap)  # > 0: move towards +x
    error_y = opponent[:, Y] - style.arm * ARM_DY - me[:, Y]
    horizontal = np.abs(error_x) >= np.abs(error_y)
    move = np.where(
        horizontal,
        np.where(error_x > 0.5, 4, np.where(error_x < -0.5, 3, 0)),
        np.where(error_y > 0.5, 2, np.where(error_y < -0.5, 1, 0)),
    )
    backing = (opponent[:, TIMER] > 0) & (rng.random(batch) < style.retreat)
    move = np.where(backing & ~punch, np.where(facing > 0, 3, 4), move)
    action = np.where(punch, np.where(use_lower, 6, 5), move)
    random = rng.random(batch) < style.jitter
    return np.where(random, rng.integers(0, 7, batch), action).astype(np.int64)


def _floor_and_ropes() -> np.ndarray:
    """``[80, 80]`` uint8: the ring floor inside the ropes, the static part of every frame."""
    canvas = Canvas(1, backend="numpy")
    canvas.clear(BACKGROUND)
    x0, y0 = ORIGIN
    canvas.fill_rects(
        np.array([[x0 - 1, x0]]),
        np.array([[y0 - 1, y0]]),
        np.array([[x0 + RING + 1, x0 + RING]]),
        np.array([[y0 + RING + 1, y0 + RING]]),
        np.array([ROPE, BACKGROUND]),
    )
    return canvas.pixels[0].copy()


def _paint_boxer(pixels, b, boxer, rival, level):
    """One boxer of :meth:`Boxing.draw` in frame ``b`` (compiled): body, then the upper and the
    lower arm (extended while that punch is out), from the states ``boxer``, ``rival`` [B, 7]."""
    x0, y0 = ORIGIN
    facing = 1 if rival[b, X] >= boxer[b, X] else -1
    cx, cy = int(x0 + boxer[b, X]), int(y0 + boxer[b, Y])
    fill_centred(pixels, b, cx, cy, HALF_W, HALF_H, level)
    for side in (-1, 1):
        out = boxer[b, TIMER] > 0 and boxer[b, ARM] == side
        length = HALF_W + REACH if out else HALF_W + 2
        near, far = cx + facing * HALF_W, cx + facing * length
        left = min(near, far)
        fill_sized(pixels, b, left, cy + side * ARM_DY - 1, max(near, far) + 1 - left, 2, level)


paint_boxer = _paint.jit(_paint_boxer, inline=True)


def _draw_frames(pixels, me, other, font):
    """The scores and boxers of :meth:`Boxing.draw` in one compiled pass over the batch, onto
    ``pixels`` [B, 80, 80] uint8 cleared to the floor and ropes; ``me``, ``other`` [B, 7]."""
    x0 = ORIGIN[0]
    score1 = np.clip(me[:, SCORE].astype(np.int64), 0, 999)
    score2 = np.clip(other[:, SCORE].astype(np.int64), 0, 999)
    paint_digits(pixels, score1, font, x0 + 2, 3, np.uint8(BOXER1), 3, 1)
    paint_digits(pixels, score2, font, x0 + RING - 13, 3, np.uint8(BOXER2), 3, 1)
    for b in range(pixels.shape[0]):
        paint_boxer(pixels, b, other, me, np.uint8(BOXER2))
        paint_boxer(pixels, b, me, other, np.uint8(BOXER1))


_draw_compiled = _paint.jit(_draw_frames)
_FLOOR = _floor_and_ropes()


class Boxing(GamePort):
    """Boxing as an eMDP: boxer 1 simulated, boxer 2 replayed (Sec. 6)."""

    name: ClassVar[str] = "boxing"
    agent_actions: ClassVar[tuple[str, ...]] = (
        "noop",
        "up",
        "down",
        "left",
        "right",
        "punch_upper",
        "punch_lower",
    )
    demo_actions: ClassVar[tuple[str, ...]] = (
        "NOOP",
        "UP",
        "RIGHT",
        "LEFT",
        "DOWN",
        "UPFIRE",
        "DOWNFIRE",
    )
    responsive_fields: ClassVar[tuple[str, ...]] = (
        "x",
        "y",
        "punch_arm",
        "punch_timer",
        "cooldown",
        "score",
        "hits_taken",
    )
    distance_weights: ClassVar[tuple[float, ...]] = (1.0, 1.0, 2.0, 0.0, 0.0, 0.0, 0.0)

    def step_responsive(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """Boxer 1's step: ``[B, 7]`` at t, replayed ``opponent`` [B, 7] at t, ``action`` [B]."""
        action = self.check_agent_action(action)
        opponent = np.asarray(unresponsive["opponent"], np.float64)
        return _boxer_step(np.asarray(responsive, np.float64), opponent, opponent, action)

    def demo_to_agent(self, demo_action: np.ndarray) -> np.ndarray:
        """NOOP, UP, RIGHT, LEFT, DOWN, UPFIRE (upper arm), DOWNFIRE (lower arm) -> agent index;
        the padding -1 stays -1."""
        return map_demo_actions(_DEMO_TO_AGENT, demo_action)

    def play(self, num_games: int, max_len: int, seed: int) -> GameRecording:
        """Both boxers scripted with different styles; boxer 2 keeps a longer gap."""
        batch, max_len = play_sizes("Boxing", num_games, max_len)
        rng = np.random.default_rng(seed)
        style1 = _draw_style(rng, batch, 7.0, 11.0)
        style2 = _draw_style(rng, batch, 9.0, 14.0)
        p1 = np.zeros((batch, 7))
        p2 = np.zeros((batch, 7))
        p1[:, X] = rng.integers(8, 20, batch)
        p1[:, Y] = rng.integers(12, RING - 12, batch)
        p2[:, X] = rng.integers(RING - 20, RING - 8, batch)
        p2[:, Y] = rng.integers(12, RING - 12, batch)

        tape = PlayTape(max_len, responsive=p1, opponent=p2)
        for t in range(max_len - 1):
            action1 = _policy(p1, p2, style1, rng)
            action2 = _policy(p2, p1, style2, rng)
            next_p1 = self.step_responsive(p1, {"opponent": p2}, action1)
            next_p2 = _boxer_step(p2, p1, next_p1, action2)
            p1, p2 = tape.hold(next_p1, p1), tape.hold(next_p2, p2)
            ended = (p1[:, SCORE] >= KNOCKOUT) | (p2[:, SCORE] >= KNOCKOUT)
            if tape.step(t, _AGENT_TO_DEMO[action1], ended, p1, p2):
                break
        return tape.recording(self.name, seed)

    def draw(
        self, canvas: Canvas, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> None:
        """Floor, ropes, scores (boxer 1 left, boxer 2 right), then per boxer its body, a short
        resting arm per side and the extended punching arm."""
        me = np.ascontiguousarray(responsive, np.float64)
        other = np.ascontiguousarray(unresponsive["opponent"], np.float64)
        batch = len(me)
        if canvas.compiled and _draw_compiled is not None and canvas.size == FRAME_SIZE:
            canvas.clear(_FLOOR)
            _draw_compiled(canvas.pixels, me, other, DIGIT_FONT)
            return
        canvas.clear(BACKGROUND)
        x0, y0 = ORIGIN
        canvas.fill_rects(
            np.full((batch, 2), [x0 - 1, x0]),
            np.full((batch, 2), [y0 - 1, y0]),
            np.full((batch, 2), [x0 + RING + 1, x0 + RING]),
            np.full((batch, 2), [y0 + RING + 1, y0 + RING]),
            np.array([ROPE, BACKGROUND]),
        )
        canvas.draw_digits(me[:, SCORE], x0 + 2, 3, BOXER1, num_digits=3)
        canvas.draw_digits(other[:, SCORE], x0 + RING - 13, 3, BOXER2, num_digits=3)
        for boxer, rival, level in ((other, me, BOXER2), (me, other, BOXER1)):
            facing = _facing(boxer, rival)[:, None]
            cx = (x0 + boxer[:, X]).astype(np.int64)[:, None]
            cy = (y0 + boxer[:, Y]).astype(np.int64)[:, None]
            arm_y = cy + np.array([-ARM_DY, ARM_DY])  # [B, 2] upper, lower
            out = (boxer[:, TIMER, None] > 0) & (boxer[:, ARM, None] == np.array([-1.0, 1.0]))
            length = np.where(out, HALF_W + REACH, HALF_W + 2).astype(np.int64)
            near = cx + facing.astype(np.int64) * HALF_W
            far = cx + facing.astype(np.int64) * length
            body = (cx - HALF_W, cy - HALF_H, cx + HALF_W + 1, cy + HALF_H + 1)
            arms = (np.minimum(near, far), arm_y - 1, np.maximum(near, far) + 1, arm_y + 1)
            canvas.fill_rects(
                *(np.concatenate([b, a], axis=1) for b, a in zip(body, arms, strict=True)), level
            )

    def object_features(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> np.ndarray:
        """``[B, 10]``: per boxer (1 then 2) position scaled to [-1, 1], punch arm, punch timer
        and cooldown as fractions."""
        boxers = np.stack([np.asarray(responsive), np.asarray(unresponsive["opponent"])], 1)
        features = np.stack(
            [
                2.0 * boxers[..., X] / (RING - 1) - 1.0,
                2.0 * boxers[..., Y] / (RING - 1) - 1.0,
                boxers[..., ARM],
                boxers[..., TIMER] / PUNCH_FRAMES,
                boxers[..., COOL] / COOLDOWN,
            ],
            axis=-1,
        )
        return features.reshape(len(boxers), 10).astype(np.float32)

    def reward_terms(self) -> list:
        """A cost for every punch taken (App. C); :class:`SpacingCost` is offered too."""
        return [PunchedCost()]
