"""Carnival: a shooting gallery; rows of targets scroll and wrap, the gun below has few bullets.

Object coordinates are the pixels of the 80×80 frame (``x`` right, ``y`` down). Three rows of
``SLOTS`` targets scroll horizontally at ``ROW_SPEED`` px/step on a loop of ``PERIOD`` px, wider
than the screen so that targets leave on one side and come back on the other::

    target_x[row, slot] = (phase[row] + SPACING * slot) mod PERIOD - MARGIN

A target of the bottom row (a duck) sometimes leaves its row and dives at the gun (a *diver*,
``DIVE_SPEED`` px/step down, steering 1 px/step towards the gun); a diver that reaches the gun
eats ``EAT`` bullets and freezes the gun for ``FREEZE`` steps. The gun has one bullet in flight
at a time and ``AMMO`` bullets in all; the game ends when it is out of bullets.

Player step (the eMDP kernel, also used verbatim by :meth:`Carnival.play`), on the state at t::

    x'     = clip(x + speed[a], X_MIN, X_MAX)                       unless frozen
    eaten  = not frozen and a diver's fall [y, y + DIVE_SPEED] overlaps the gun at x'
    bullet moves up BULLET_SPEED; of the live targets and divers its sweep crosses, the lowest
           is hit (+ROW_POINTS of its row, +1 for a diver) and the bullet vanishes
    shoot  fires a bullet from (x', BULLET_SPAWN_Y) when none is in flight and ammo > 0

eMDP choice: targets and divers are replayed, so a hit of the agent scores but the target stays
in the replay (and the expert's kills vanish from it). Responsive (R = 8): ``x, ammo, score,
freeze, hits_taken, bullet_x, bullet_y, bullet_active`` (a spent bullet holds (0, 0, 0)).
Replayed: ``row_phase`` [3] [px], ``targets`` [3, SLOTS] bool (alive), ``divers``
[NUM_DIVERS, 3] (x, y, active). The agent and demonstrator action sets are Assault's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from . import _paint
from ._paint import fill_centred, fill_sized, paint_digits
from .assault import (
    SHOOT,
    SHOOTER_ACTIONS,
    SHOOTER_DEMO_ACTIONS,
    SHOOTER_DEMO_TO_AGENT,
    SHOOTER_SPEEDS,
    PlayerHit,
    Shooter,
    demo_to_shooter,
    draw_turret,
    fill_boxes,
    paint_turret,
    slide,
)
from .base import GameRecording, PlayTape, play_sizes
from .render import Canvas

__all__ = ["BulletsEaten", "Carnival"]

NUM_ROWS, SLOTS, SPACING, MARGIN = 3, 8, 12, 8
PERIOD = SLOTS * SPACING
"""Length of a row's loop [px] (96: 80 visible + a margin on each side)."""
ROW_Y = np.array([16.0, 28.0, 40.0])
ROW_SPEED = np.array([1.0, -1.0, 2.0])
ROW_POINTS = np.array([3.0, 2.0, 1.0])
TARGET_HW, TARGET_HH = 3, 2
GUN_Y, GUN_HW, GUN_HH = 72, 3, 2
X_MIN, X_MAX = GUN_HW, 79 - GUN_HW
BULLET_SPEED, BULLET_SPAWN_Y, TOP_Y = 5, 67, 8
AMMO, EAT, FREEZE = 40, 5, 8
NUM_DIVERS, DIVE_SPEED, DIVE_PROBABILITY = 2, 2, 0.03
ROW_LEVELS, DIVER, BULLET, GUN, GUN_FROZEN = (120, 160, 200), 200, 255, 220, 90
"""Grey levels."""
GUN_TURRET = (GUN_Y, GUN_HW, GUN_HH, 4, (GUN, GUN_FROZEN))
"""The gun, as :func:`~emdp_drive.games.assault.draw_turret` takes it."""

X, AMMO_LEFT, SCORE, FROZEN, TAKEN, BULLET_X, BULLET_Y, BULLET_ON = range(8)


def target_x(phase: np.ndarray) -> np.ndarray:
    """``[B, 3, SLOTS]`` target centres [px] from the row phases ``[B, 3]`` (wrap included)."""
    return (phase[..., None] + SPACING * np.arange(SLOTS)) % PERIOD - MARGIN


def _target_cx_py(phase: float, slot: int) -> float:
    """:func:`target_x` of one target (compiled kernels): ``(phase + SPACING slot) % PERIOD -
    MARGIN`` [px]. Over ``[0, 2 PERIOD)`` the remainder is taken by a subtraction, which is
    exact there (as ``fmod`` is), so the result equals NumPy's bit for bit."""
    value = phase + SPACING * slot
    if 0.0 <= value < PERIOD:
        return value - MARGIN
    if PERIOD <= value < 2 * PERIOD:
        return (value - PERIOD) - MARGIN
    return value % PERIOD - MARGIN


_target_cx = _paint.jit(_target_cx_py, inline=True)


def _draw_frames(pixels, player, phase, alive, divers, score, ammo, font):
    """:meth:`Carnival.draw` in one compiled pass over the batch, onto the cleared ``pixels``
    [B, 80, 80] uint8: ``player`` [B, 8], row phases ``phase`` [B, 3] (:func:`target_x`, the
    same float remainder) and ``alive`` [B, 3, SLOTS] bool, ``divers`` [B, D, 3], ``score``
    and ``ammo`` [B] int64, ``font`` the digit glyphs; the same pixels as the Canvas calls
    (truncating casts included)."""
    paint_digits(pixels, np.clip(score, 0, 999), font, 2, 1, np.uint8(BULLET), 3, 1)
    paint_digits(pixels, np.clip(ammo, 0, 99), font, 68, 1, np.uint8(GUN), 2, 1)
    for b in range(pixels.shape[0]):
        for r in range(NUM_ROWS):
            cy = int(ROW_Y[r])
            level = np.uint8(ROW_LEVELS[r])
            for k in range(SLOTS):
                if alive[b, r, k]:
                    cx = int(_target_cx(phase[b, r], k))
                    fill_centred(pixels, b, cx, cy, TARGET_HW, TARGET_HH, level)
        for k in range(divers.shape[1]):
            if divers[b, k, 2] > 0.5:
                cx, cy = int(divers[b, k, 0]), int(divers[b, k, 1])
                fill_centred(pixels, b, cx, cy, TARGET_HW, TARGET_HH, np.uint8(DIVER))
        if player[b, BULLET_ON] > 0.5:
            bx, by = int(player[b, BULLET_X]), int(player[b, BULLET_Y])
            fill_sized(pixels, b, bx, by, 1, 3, np.uint8(BULLET))
        paint_turret(pixels, b, int(player[b, X]), player[b, FROZEN] > 0, GUN_TURRET)


_draw_compiled = _paint.jit(_draw_frames)


def _player_step(
    player: np.ndarray,
    phase: np.ndarray,
    targets: np.ndarray,
    divers: np.ndarray,
    action: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The gun's step (module docstring). ``player`` [B, 8], ``phase`` [B, 3], ``targets``
    [B, 3, SLOTS] bool, ``divers`` [B, D, 3] at t, ``action`` [B] -> (player [B, 8] at t+1,
    targets hit [B, 3, SLOTS], divers hit [B, D], divers that reached the gun [B, D])."""
    batch = len(player)
    rows = np.arange(batch)
    out = player.copy()
    frozen = player[:, FROZEN] > 0
    x = np.where(frozen, player[:, X], np.clip(player[:, X] + SHOOTER_SPEEDS[action], X_MIN, X_MAX))
    dx, dy, diving = divers[..., 0], divers[..., 1], divers[..., 2] > 0.5
    eaten = (
        diving
        & ~frozen[:, None]
        & (np.abs(dx - x[:, None]) <= GUN_HW + TARGET_HW)
        & (dy - TARGET_HH <= GUN_Y + GUN_HH)
        & (dy + DIVE_SPEED + TARGET_HH >= GUN_Y - GUN_HH)
    )
    hit = eaten.any(axis=1)

    # the bullet against every target and diver: [B, 3 * SLOTS + D] candidates
    cand_x = np.concatenate([target_x(phase).reshape(batch, -1), dx], axis=1)
    cand_y = np.concatenate(
        [np.broadcast_to(ROW_Y[:, None], (batch, NUM_ROWS, SLOTS)).reshape(batch, -1), dy], 1
    )
    cand_on = np.concatenate([targets.reshape(batch, -1), diving], axis=1)
    points = np.concatenate([np.repeat(ROW_POINTS, SLOTS), np.ones(NUM_DIVERS)])
    flying = player[:, BULLET_ON] > 0.5
    y_old, y_new = player[:, BULLET_Y], player[:, BULLET_Y] - BULLET_SPEED
    crosses = (
        cand_on
        & flying[:, None]
        & (np.abs(player[:, BULLET_X, None] - cand_x) <= TARGET_HW)
        & (cand_y - TARGET_HH <= y_old[:, None])
        & (cand_y + TARGET_HH >= y_new[:, None])
    )
    first = np.argmax(np.where(crosses, cand_y, -np.inf), axis=1)
    landed = crosses.any(axis=1)
    struck = np.zeros_like(crosses)
    struck[rows[landed], first[landed]] = True
    still = flying & ~landed & (y_new >= TOP_Y)
    fire = (action == SHOOT) & ~still & (player[:, AMMO_LEFT] > 0) & ~frozen & ~hit

    out[:, X] = x
    out[:, AMMO_LEFT] = np.maximum(player[:, AMMO_LEFT] - EAT * hit, 0) - fire
    out[:, SCORE] += np.where(landed, points[first], 0.0)
    out[:, FROZEN] = np.where(hit, FREEZE, np.maximum(player[:, FROZEN] - 1, 0))
    out[:, TAKEN] += hit
    out[:, BULLET_X] = np.select([fire, still], [x, player[:, BULLET_X]], 0.0)
    out[:, BULLET_Y] = np.select([fire, still], [BULLET_SPAWN_Y, y_new], 0.0)
    out[:, BULLET_ON] = fire | still
    split = NUM_ROWS * SLOTS
    return out, struck[:, :split].reshape(targets.shape), struck[:, split:], eaten


def _player_step_frames(player, phase, targets, divers, action):
    """The ``player`` output of :func:`_player_step` in one compiled pass over the batch, with
    the same float operations in the same order: ``player`` [B, 8], ``phase`` [B, 3],
    ``targets`` [B, 3, SLOTS] bool, ``divers`` [B, D, 3], ``action`` [B] int64 -> [B, 8]."""
    out = player.copy()
    for b in range(player.shape[0]):
        frozen = player[b, FROZEN] > 0
        x = slide(player[b, X], frozen, SHOOTER_SPEEDS[action[b]], X_MIN, X_MAX)
        hit = False
        for d in range(divers.shape[1]):
            dx, dy = divers[b, d, 0], divers[b, d, 1]
            if (
                divers[b, d, 2] > 0.5
                and not frozen
                and abs(dx - x) <= GUN_HW + TARGET_HW
                and dy - TARGET_HH <= GUN_Y + GUN_HH
                and dy + DIVE_SPEED + TARGET_HH >= GUN_Y - GUN_HH
            ):
                hit = True
        # the bullet against the targets (row-major) then the divers: the highest one wins,
        # the first of equals (np.argmax)
        flying = player[b, BULLET_ON] > 0.5
        y_old = player[b, BULLET_Y]
        y_new = y_old - BULLET_SPEED
        bullet_x = player[b, BULLET_X]
        landed = False
        best_y, best_points = -np.inf, 0.0
        if flying:
            for r in range(NUM_ROWS):
                cy = ROW_Y[r]
                for k in range(SLOTS):
                    cx = _target_cx(phase[b, r], k)
                    if (
                        targets[b, r, k]
                        and abs(bullet_x - cx) <= TARGET_HW
                        and cy - TARGET_HH <= y_old
                        and cy + TARGET_HH >= y_new
                        and (not landed or cy > best_y)
                    ):
                        landed, best_y, best_points = True, cy, ROW_POINTS[r]
            for d in range(divers.shape[1]):
                cx, cy = divers[b, d, 0], divers[b, d, 1]
                if (
                    divers[b, d, 2] > 0.5
                    and abs(bullet_x - cx) <= TARGET_HW
                    and cy - TARGET_HH <= y_old
                    and cy + TARGET_HH >= y_new
                    and (not landed or cy > best_y)
                ):
                    landed, best_y, best_points = True, cy, 1.0
        still = flying and not landed and y_new >= TOP_Y
        ammo = player[b, AMMO_LEFT]
        fire = action[b] == SHOOT and not still and ammo > 0 and not frozen and not hit
        ammo = ammo - (EAT if hit else 0)
        ammo = ammo if ammo >= 0 else 0.0
        out[b, X] = x
        out[b, AMMO_LEFT] = ammo - (1.0 if fire else 0.0)
        out[b, SCORE] += best_points if landed else 0.0
        cooling = player[b, FROZEN] - 1
        out[b, FROZEN] = float(FREEZE) if hit else (cooling if cooling >= 0 else 0.0)
        out[b, TAKEN] += 1.0 if hit else 0.0
        if fire:
            out[b, BULLET_X], out[b, BULLET_Y] = x, float(BULLET_SPAWN_Y)
        elif still:
            out[b, BULLET_X], out[b, BULLET_Y] = bullet_x, y_new
        else:
            out[b, BULLET_X], out[b, BULLET_Y] = 0.0, 0.0
        out[b, BULLET_ON] = 1.0 if fire or still else 0.0
    return out


_step_compiled = _paint.jit(_player_step_frames)


def _gallery_step(
    phase: np.ndarray,
    targets: np.ndarray,
    divers: np.ndarray,
    struck: np.ndarray,
    struck_divers: np.ndarray,
    eaten: np.ndarray,
    gun_x: np.ndarray,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The replayed side of one full-game step (new arrays): hit targets die, rows scroll,
    divers fall and steer, a visible duck may start a dive, and a cleared gallery refills."""
    batch = len(phase)
    rows = np.arange(batch)
    targets = targets & ~struck
    phase = (phase + ROW_SPEED) % PERIOD
    keep = (divers[..., 2] > 0.5) & ~struck_divers & ~eaten
    fall = divers[..., 1] + DIVE_SPEED
    steer = divers[..., 0] + np.sign(gun_x[:, None] - divers[..., 0])
    keep &= fall < 80
    divers = np.where(keep[..., None], np.stack([steer, fall, keep], -1), 0.0)

    ducks_x = target_x(phase)[:, -1]
    ready = targets[:, -1] & (ducks_x >= TARGET_HW) & (ducks_x <= 79 - TARGET_HW)
    pick = np.argmax(np.where(ready, rng.random((batch, SLOTS)), -1.0), axis=1)
    dive = (rng.random(batch) < DIVE_PROBABILITY) & ready.any(axis=1) & ~keep.all(axis=1)
    slot = np.argmax(~keep, axis=1)
    divers[rows[dive], slot[dive]] = np.stack(
        [
            ducks_x[rows[dive], pick[dive]],
            np.full(int(dive.sum()), ROW_Y[-1]),
            np.ones(int(dive.sum())),
        ],
        -1,
    )
    targets[rows[dive], -1, pick[dive]] = False
    cleared = ~targets.any(axis=(1, 2))
    targets[cleared] = True
    return phase, targets, divers


@dataclass(frozen=True, slots=True)
class _Style:
    """Per-game demonstrator style, fields [B]: how much of the targets' travel it leads
    (0..1), aim tolerance [px], probability of firing when aimed, of dodging a close diver,
    greed for high rows [px per point], probability of idling."""

    lead: np.ndarray
    aim: np.ndarray
    fire: np.ndarray
    dodge: np.ndarray
    greed: np.ndarray
    idle: np.ndarray


def _policy(
    player: np.ndarray,
    phase: np.ndarray,
    targets: np.ndarray,
    divers: np.ndarray,
    style: _Style,
    rng: np.random.Generator,
) -> np.ndarray:
    """Scripted gun [B] demonstrator actions (NOOP, FIRE, RIGHT, LEFT): step away from a diver
    that comes close, else move under the best target (predicted where the bullet will meet
    it, row points against distance) and fire when aimed."""
    batch = len(player)
    x = player[:, X]
    close = (
        (divers[..., 2] > 0.5) & (divers[..., 1] > 45) & (np.abs(divers[..., 0] - x[:, None]) < 10)
    )
    threat_x = divers[rows := np.arange(batch), np.argmax(close, axis=1), 0]
    away = np.where(threat_x > x, 3, 2)
    away = np.where(
        (away == 3) & (x < X_MIN + 6), 2, np.where((away == 2) & (x > X_MAX - 6), 3, away)
    )
    dodging = close.any(axis=1) & (rng.random(batch) < style.dodge)

    travel = (BULLET_SPAWN_Y - ROW_Y) / BULLET_SPEED  # [3] steps to reach each row
    meet = target_x(phase) + (style.lead[:, None] * ROW_SPEED * travel)[..., None]
    visible = targets & (meet >= X_MIN) & (meet <= X_MAX)
    cost = np.abs(meet - x[:, None, None]) - style.greed[:, None, None] * ROW_POINTS[:, None]
    best = np.argmin(np.where(visible, cost, np.inf).reshape(batch, -1), axis=1)
    offset = meet.reshape(batch, -1)[rows, best] - x
    ready = (player[:, BULLET_ON] < 0.5) & (player[:, AMMO_LEFT] > 0)
    shoot = ready & (np.abs(offset) <= style.aim) & (rng.random(batch) < style.fire)
    chase = np.where(shoot, 1, np.where(offset > style.aim, 2, np.where(offset < -style.aim, 3, 0)))
    chase = np.where(visible.any(axis=(1, 2)), chase, 0)
    action = np.where(dodging, away, chase)
    return np.where(rng.random(batch) < style.idle, 0, action).astype(np.int64)


@dataclass(frozen=True, slots=True)
class BulletsEaten(PlayerHit):
    """App. D termination: a diving duck reached the gun in this step."""

    name: str = "bullets_eaten"
    column: int = TAKEN


class Carnival(Shooter):
    """Carnival as an eMDP: the gun and its bullet simulated, the gallery replayed (Sec. 6).

    Args:
        terminate_on_hit: end the episode when a diver reaches the gun (the
            :class:`BulletsEaten` term, App. D). Off by default, as in Assault: the
            demonstrations go on after such a hit (the port simulates it in the responsive
            state), and with the termination on, expert replay itself ended early in 7 of 10
            demonstrations (231 of 409 steps on average) while an early hit of the agent was
            charged the demonstration's remaining steps. Full comparison, 3 seeds: PPO above
            BC in 2/3 seeds with the termination, 3/3 without
            (``docs/results/carnival-no-termination/``).
    """

    name: ClassVar[str] = "carnival"
    agent_actions: ClassVar[tuple[str, ...]] = SHOOTER_ACTIONS
    demo_actions: ClassVar[tuple[str, ...]] = SHOOTER_DEMO_ACTIONS
    responsive_fields: ClassVar[tuple[str, ...]] = (
        "x",
        "ammo",
        "score",
        "freeze",
        "hits_taken",
        "bullet_x",
        "bullet_y",
        "bullet_active",
    )
    distance_weights: ClassVar[tuple[float, ...]] = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.0)

    hit_term = BulletsEaten
    kernels = (_player_step, _step_compiled)
    kernel_inputs = (("row_phase", np.float64), ("targets", bool), ("divers", np.float64))
    frame_kernel = staticmethod(_draw_compiled)
    frame_inputs = kernel_inputs
    frame_counters = (SCORE, AMMO_LEFT)

    def demo_to_agent(self, demo_action: np.ndarray) -> np.ndarray:
        """NOOP, FIRE, RIGHT (2 px), LEFT (2 px) -> noop, shoot, right_2, left_2 (-1 stays -1)."""
        return demo_to_shooter(demo_action)

    def play(self, num_games: int, max_len: int, seed: int) -> GameRecording:
        """The scripted gun shoots the gallery until its bullets run out (or ``max_len``)."""
        batch, max_len = play_sizes("Carnival", num_games, max_len)
        rng = np.random.default_rng(seed)
        style = _Style(
            lead=rng.uniform(0.0, 1.0, batch),
            aim=rng.uniform(1.0, 3.0, batch),
            fire=rng.uniform(0.4, 0.95, batch),
            dodge=rng.uniform(0.0, 0.8, batch),
            greed=rng.uniform(0.0, 6.0, batch),
            idle=rng.uniform(0.0, 0.15, batch),
        )
        player = np.zeros((batch, len(self.responsive_fields)))
        player[:, X] = rng.integers(X_MIN, X_MAX + 1, batch)
        player[:, AMMO_LEFT] = AMMO
        phase = rng.integers(0, PERIOD, (batch, NUM_ROWS)).astype(np.float64)
        targets = np.ones((batch, NUM_ROWS, SLOTS), bool)
        divers = np.zeros((batch, NUM_DIVERS, 3))

        tape = PlayTape(max_len, responsive=player, row_phase=phase, targets=targets, divers=divers)
        for t in range(max_len - 1):
            demo = _policy(player, phase, targets, divers, style, rng)
            nxt_player, struck, struck_divers, eaten = _player_step(
                player, phase, targets, divers, SHOOTER_DEMO_TO_AGENT[demo]
            )
            nxt = _gallery_step(
                phase, targets, divers, struck, struck_divers, eaten, nxt_player[:, X], rng
            )
            player, phase = tape.hold(nxt_player, player), tape.hold(nxt[0], phase)
            targets, divers = tape.hold(nxt[1], targets), tape.hold(nxt[2], divers)
            ended = (player[:, AMMO_LEFT] <= 0) & (player[:, BULLET_ON] < 0.5)
            if tape.step(t, demo, ended, player, phase, targets, divers):
                break
        return tape.recording(self.name, seed)

    def draw_objects(
        self, canvas: Canvas, player: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> None:
        """Score (left) and bullets left (right), the three rows, divers, the bullet, the gun
        (dim while frozen) and the ground."""
        batch = len(player)
        canvas.draw_digits(player[:, SCORE], 2, 1, BULLET, num_digits=3)
        canvas.draw_digits(player[:, AMMO_LEFT], 68, 1, GUN, num_digits=2)
        tx = target_x(np.asarray(unresponsive["row_phase"], np.float64)).reshape(batch, -1)
        ty = np.broadcast_to(np.repeat(ROW_Y, SLOTS), tx.shape)
        alive = np.asarray(unresponsive["targets"], bool).reshape(batch, -1)
        fill_boxes(canvas, tx, ty, TARGET_HW, TARGET_HH, np.repeat(ROW_LEVELS, SLOTS), alive)
        divers = np.asarray(unresponsive["divers"], np.float64)
        fill_boxes(
            canvas,
            divers[..., 0],
            divers[..., 1],
            TARGET_HW,
            TARGET_HH,
            DIVER,
            divers[..., 2] > 0.5,
        )
        bx, by = player[:, BULLET_X].astype(np.int64), player[:, BULLET_Y].astype(np.int64)
        canvas.fill_rects(bx, by, bx + 1, by + 3, BULLET, player[:, BULLET_ON] > 0.5)
        frozen = player[:, FROZEN] > 0
        draw_turret(canvas, player[:, X], frozen, *GUN_TURRET)

    def object_features(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> np.ndarray:
        """``[B, 42]``: gun x, ammo and freeze as fractions, bullet (x, y, active), per row the
        loop angle of its phase as (cos, sin), the 24 alive flags, per diver (x, y, active);
        positions scaled to [-1, 1]."""
        player = np.asarray(responsive, np.float64)
        batch = len(player)
        angle = 2 * np.pi * np.asarray(unresponsive["row_phase"], np.float64) / PERIOD
        alive = np.asarray(unresponsive["targets"], bool).reshape(batch, -1)
        divers = np.asarray(unresponsive["divers"], np.float64).copy()
        divers[..., :2] = divers[..., :2] / 39.5 - 1.0
        parts = [
            np.stack(
                [
                    player[:, X] / 39.5 - 1.0,
                    player[:, AMMO_LEFT] / AMMO,
                    player[:, FROZEN] / FREEZE,
                ],
                -1,
            ),
            np.stack(
                [
                    player[:, BULLET_X] / 39.5 - 1.0,
                    player[:, BULLET_Y] / 39.5 - 1.0,
                    player[:, BULLET_ON],
                ],
                -1,
            ),
            np.cos(angle),
            np.sin(angle),
            alive,
            divers.reshape(batch, -1),
        ]
        return np.concatenate(parts, axis=1).astype(np.float32)
