"""Assault: a cannon on the ground shoots up at ships that a mothership drops; ships fire back.

Object coordinates are the pixels of the 80×80 frame (``x`` right, ``y`` down). The cannon
slides along ``y = CANNON_Y`` and owns up to ``NUM_SHOTS`` shots flying up; the mothership
patrols the top, drops up to ``NUM_ENEMIES`` ships that sweep sideways, step down a row at every
wall bounce and drop shots (``NUM_ENEMY_SHOTS`` slots, falling ``ENEMY_SHOT_SPEED`` px/step).

A ship that bounces off a wall on its lowest row (``ENEMY_MAX_Y``) lands on the ground and
becomes a *crawler* (``y = CANNON_Y``): it creeps ``CRAWL_SPEED`` px/step towards the cannon,
fires no more, and only a sideways shot along the ground reaches it, as in the Atari original.

Player step (the eMDP kernel, also used verbatim by :meth:`Assault.play`), all on the state at t::

    x'      = clip(x + speed[a], X_MIN, X_MAX)               unless frozen
    hit     = not frozen and (some enemy shot's fall [y, y + ENEMY_SHOT_SPEED] crosses the
              cannon's rows with |shot_x - x'| <= CANNON_HW, or a crawler touches the cannon:
              |crawler_x - x'| <= CANNON_HW + ENEMY_HW)      -> lives -1, frozen FREEZE steps
    shots   move up SHOT_SPEED; a shot whose sweep [y', y] crosses a live ship's rows with
            |shot_x - ship_x| <= ENEMY_HW lands (+1 score) and vanishes; above TOP_Y it vanishes
    side    the sideways shot moves SIDE_SPEED along the ground in its direction; one whose
            sweep overlaps a crawler lands (+1 score), off the screen it vanishes
    shoot   (up) spawns a shot at (x', SHOT_SPAWN_Y) in the first free slot, shoot_left /
            shoot_right a sideways shot next to the cannon when none flies; either needs the
            cooldown at 0 and a cannon neither frozen nor hit
    heat    heat' = max(heat - 1, 0) + HEAT_PER_SHOT per shot fired; at HEAT_MAX the cannon
            overheats: a life lost, frozen FREEZE steps, the gauge back to 0 (the heat gauge
            of the Atari original)

eMDP choice: the ships and their shots are replayed, so a shot of the agent that lands scores
but cannot remove the ship, and an enemy shot or a crawler that hits the agent stays in the
replay. Responsive (R = 16): ``x, cooldown, freeze, lives, score, hits_taken`` (lives lost:
hits and overheats), then per shot slot ``(x, y, active)``, then ``heat`` and the sideways
shot ``(x, direction -1/+1, active)``; a free slot holds zeros. Replayed: ``mothership`` [2]
(x, vx), ``enemies`` [NUM_ENEMIES, 4] (x, y, vx, alive; crawlers at ``y = CANNON_Y``),
``enemy_shots`` [NUM_ENEMY_SHOTS, 3] (x, y, active).

Action sets: the agent has the shooters' 7 speeds and shoot (up) plus ``shoot_left`` and
``shoot_right``; the demonstrator the Atari joystick ``NOOP, FIRE, RIGHT, LEFT, RIGHTFIRE,
LEFTFIRE`` (FIRE shoots up, RIGHTFIRE / LEFTFIRE sideways). The sideways shot is part of
the expert's responsive state, so without those two actions the agent could not reproduce it.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from . import _paint
from ._paint import fill_centred, fill_sized, paint_digits
from .base import GamePort, GameRecording, PlayTape, map_demo_actions, play_sizes
from .render import DIGIT_FONT, Canvas

__all__ = [
    "ASSAULT_ACTIONS",
    "ASSAULT_DEMO_ACTIONS",
    "ASSAULT_DEMO_TO_AGENT",
    "SHOOTER_ACTIONS",
    "SHOOTER_DEMO_ACTIONS",
    "SHOOTER_DEMO_TO_AGENT",
    "SHOOTER_SPEEDS",
    "Assault",
    "PlayerHit",
    "Shooter",
    "ShotDown",
    "demo_to_shooter",
    "draw_turret",
    "fill_boxes",
]

SHOOTER_ACTIONS = ("noop", "left_1", "left_2", "left_3", "right_1", "right_2", "right_3", "shoot")
"""The agent's set of both shooters (Sec. 6): 7 horizontal moves [px/step] + shoot (stand still)."""
SHOOTER_SPEEDS = np.array([0, -1, -2, -3, 1, 2, 3, 0], np.float64)
"""Horizontal speed [px/step] of each agent action."""
SHOOTER_DEMO_ACTIONS = ("NOOP", "FIRE", "RIGHT", "LEFT")
"""The demonstrator's original, smaller set: the Atari joystick moves at a fixed 2 px/step."""
SHOOTER_DEMO_TO_AGENT = np.array([0, 7, 5, 2], np.int64)
"""Demonstrator action -> the agent action with the same effect."""
SHOOT = 7
ASSAULT_ACTIONS = (*SHOOTER_ACTIONS, "shoot_left", "shoot_right")
"""Assault's agent set: the shooters' set plus the two sideways shots (standing still)."""
ASSAULT_SPEEDS = np.array([0, -1, -2, -3, 1, 2, 3, 0, 0, 0], np.float64)
SHOOT_LEFT, SHOOT_RIGHT = 8, 9
ASSAULT_DEMO_ACTIONS = ("NOOP", "FIRE", "RIGHT", "LEFT", "RIGHTFIRE", "LEFTFIRE")
"""Assault's demonstrator set: the Atari joystick (RIGHTFIRE / LEFTFIRE shoot sideways)."""
ASSAULT_DEMO_TO_AGENT = np.array([0, 7, 5, 2, 9, 8], np.int64)
_SIDE_DIRECTION = np.array([0, 0, 0, 0, 0, 0, 0, 0, -1, 1], np.float64)


def demo_to_shooter(demo_action: np.ndarray) -> np.ndarray:
    """Demonstrator indices (any shape) -> agent indices; the padding -1 stays -1."""
    return map_demo_actions(SHOOTER_DEMO_TO_AGENT, demo_action)


CANNON_Y, CANNON_HW, CANNON_HH = 72, 4, 2
X_MIN, X_MAX = CANNON_HW, 79 - CANNON_HW
NUM_SHOTS, SHOT_SPEED, SHOT_SPAWN_Y, TOP_Y, FIRE_COOLDOWN = 2, 4, 68, 8, 5
NUM_ENEMIES, ENEMY_HW, ENEMY_HH = 4, 4, 2
ENEMY_SPAWN_Y, ENEMY_MAX_Y, ROW_STEP = 18, 54, 6
NUM_ENEMY_SHOTS, ENEMY_SHOT_SPEED = 4, 2
MOTHERSHIP_Y, MOTHERSHIP_HW = 10, 8
LIVES, FREEZE = 3, 12
SIDE_SPEED, CRAWL_SPEED = 4, 1  # [px/step]
HEAT_PER_SHOT, HEAT_MAX = 20, 100
HEAT_X, HEAT_W = 58, 20  # the gauge: pixels [HEAT_X, HEAT_X + HEAT_W) of rows 77..78
MOTHERSHIP, ENEMY, ENEMY_SHOT, SHOT = 150, 200, 255, 230
CANNON, CANNON_FROZEN, GROUND, HEAT = 180, 90, 100, 120
"""Grey levels."""
CANNON_TURRET = (CANNON_Y, CANNON_HW, CANNON_HH, 3, (CANNON, CANNON_FROZEN))
"""The cannon, as :func:`draw_turret` and :func:`paint_turret` take it: row, half width and
height, barrel height [px] and its grey levels (normal, frozen)."""

X, COOL, FROZEN, LIVES_LEFT, SCORE, TAKEN = range(6)
SHOTS = 6
HEAT_LEVEL = SHOTS + 3 * NUM_SHOTS  # 12
SIDE = HEAT_LEVEL + 1  # 13..15: sideways shot x, direction, active


def _sweep_hits(column, lo, hi, box_x, box_y, half_w, half_h) -> np.ndarray:
    """A point moving through rows ``[lo, hi]`` of ``column`` hits the box centred at
    (box_x, box_y) with half extents (half_w, half_h) [px]. Broadcasting bool (one bool in
    the compiled kernels, :func:`_sweep_hits_compiled`)."""
    return (np.abs(column - box_x) <= half_w) & (box_y - half_h <= hi) & (box_y + half_h >= lo)


_sweep_hits_compiled = _paint.jit(_sweep_hits, inline=True)


def _slide(x: float, frozen: bool, speed: float, lo: float, hi: float) -> float:
    """A gun's new column [px] (compiled kernels): ``np.clip(x + speed, lo, hi)`` with the same
    float operations, or ``x`` while ``frozen``."""
    if frozen:
        return x
    x = x + speed
    x = x if x >= lo else float(lo)  # np.clip = minimum(maximum(x, lo), hi)
    return x if x <= hi else float(hi)


slide = _paint.jit(_slide, inline=True)


def fill_boxes(canvas: Canvas, cx, cy, half_w: int, half_h: int, value, mask=None) -> None:
    """Paint boxes centred at pixel (cx, cy) (``[B, K]`` or ``[B]``) with the given half extents."""
    cx, cy = np.asarray(cx).astype(np.int64), np.asarray(cy).astype(np.int64)
    canvas.fill_rects(cx - half_w, cy - half_h, cx + half_w + 1, cy + half_h + 1, value, mask)


def draw_turret(
    canvas: Canvas, x, frozen, y: int, half_w: int, half_h: int, barrel: int, levels
) -> None:
    """A ground gun at pixel column ``x`` [B] on row ``y``: a (2 half_w + 1) × (2 half_h + 1)
    base and a 1 px barrel ``barrel`` px tall, in ``levels[0]``, or ``levels[1]`` where
    ``frozen`` [B] bool, then the ground line 1 px below the base."""
    x = np.asarray(x).astype(np.int64)
    batch = len(x)
    bounds = (
        np.stack([x - half_w, x], -1),
        np.broadcast_to([y - half_h, y - half_h - barrel], (batch, 2)),
        np.stack([x + half_w + 1, x + 1], -1),
        np.full((batch, 2), y + half_h + 1),
    )
    for level, mask in zip(levels, (~frozen, frozen), strict=True):
        canvas.fill_rects(*bounds, level, np.stack([mask, mask], -1))
    canvas.fill_rects(0, y + half_h + 2, 80, y + half_h + 3, GROUND)


def _paint_turret(pixels, b, x, frozen, turret):
    """:func:`draw_turret` for frame ``b`` of ``pixels`` [B, 80, 80] (compiled kernels): the
    gun at pixel column ``x``, ``turret`` its (y, half_w, half_h, barrel, levels) as there,
    then the ground."""
    y, half_w, half_h, barrel, levels = turret
    value = np.uint8(levels[1] if frozen else levels[0])
    fill_centred(pixels, b, x, y, half_w, half_h, value)
    fill_sized(pixels, b, x, y - half_h - barrel, 1, 2 * half_h + 1 + barrel, value)
    fill_sized(pixels, b, 0, y + half_h + 2, 80, 1, np.uint8(GROUND))


paint_turret = _paint.jit(_paint_turret, inline=True)


def _draw_frames(pixels, player, mothership, enemies, enemy_shots, score, font):
    """:meth:`Assault.draw` in one compiled pass over the batch, onto the cleared ``pixels``
    [B, 80, 80] uint8: ``player`` [B, 12], ``mothership`` [B, 2] (x first), ``enemies`` [B, N, 4],
    ``enemy_shots`` [B, M, 3] (pixels), ``score`` [B] int64, ``font`` the digit glyphs; the
    same pixels as the Canvas calls (truncating casts included)."""
    paint_digits(pixels, np.clip(score, 0, 999), font, 2, 1, np.uint8(SHOT), 3, 1)
    for b in range(pixels.shape[0]):
        cx = int(mothership[b, 0])
        fill_sized(
            pixels,
            b,
            cx - MOTHERSHIP_HW,
            MOTHERSHIP_Y - 2,
            2 * MOTHERSHIP_HW + 1,
            5,
            np.uint8(MOTHERSHIP),
        )
        for k in range(enemies.shape[1]):
            if enemies[b, k, 3] > 0.5:
                cx, cy = int(enemies[b, k, 0]), int(enemies[b, k, 1])
                fill_centred(pixels, b, cx, cy, ENEMY_HW, ENEMY_HH, np.uint8(ENEMY))
        for k in range(enemy_shots.shape[1]):
            if enemy_shots[b, k, 2] > 0.5:
                bx, by = int(enemy_shots[b, k, 0]), int(enemy_shots[b, k, 1])
                fill_sized(pixels, b, bx, by, 1, 3, np.uint8(ENEMY_SHOT))
        for k in range(NUM_SHOTS):
            base = SHOTS + 3 * k
            if player[b, base + 2] > 0.5:
                bx, by = int(player[b, base]), int(player[b, base + 1])
                fill_sized(pixels, b, bx, by, 1, 3, np.uint8(SHOT))
        paint_turret(pixels, b, int(player[b, X]), player[b, FROZEN] > 0, CANNON_TURRET)
        if player[b, SIDE + 2] > 0.5:
            fill_sized(pixels, b, int(player[b, SIDE]) - 1, CANNON_Y, 3, 1, np.uint8(SHOT))
        for life in range(LIVES):
            if life < player[b, LIVES_LEFT]:
                fill_sized(pixels, b, 2 + 4 * life, 77, 2, 2, np.uint8(CANNON))
        gauge = int(player[b, HEAT_LEVEL] * HEAT_W / HEAT_MAX)
        fill_sized(pixels, b, HEAT_X, 77, gauge, 2, np.uint8(HEAT))


_draw_compiled = _paint.jit(_draw_frames)


def _player_step(
    player: np.ndarray, enemies: np.ndarray, enemy_shots: np.ndarray, action: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The cannon's step (module docstring). ``player`` [B, 16], ``enemies`` [B, N, 4] and
    ``enemy_shots`` [B, M, 3] at t, ``action`` [B] -> (player [B, 16] at t+1, ships struck
    [B, N] bool, enemy shots that hit the cannon [B, M] bool, crawlers that touched it [B, N]
    bool)."""
    batch = len(player)
    out = player.copy()
    frozen = player[:, FROZEN] > 0
    x = np.where(frozen, player[:, X], np.clip(player[:, X] + ASSAULT_SPEEDS[action], X_MIN, X_MAX))
    shot_x, shot_y, falling = enemy_shots[..., 0], enemy_shots[..., 1], enemy_shots[..., 2] > 0.5
    sweep = (shot_y, shot_y + ENEMY_SHOT_SPEED)
    on_cannon = (
        falling
        & ~frozen[:, None]
        & _sweep_hits(shot_x, *sweep, x[:, None], CANNON_Y, CANNON_HW, CANNON_HH)
    )
    ship_x, ship_alive = enemies[..., 0], enemies[..., 3] > 0.5
    crawling = ship_alive & (enemies[..., 1] == CANNON_Y)
    touched = crawling & ~frozen[:, None] & (np.abs(ship_x - x[:, None]) <= CANNON_HW + ENEMY_HW)
    hit = on_cannon.any(axis=1) | touched.any(axis=1)

    shots = player[:, SHOTS:HEAT_LEVEL].reshape(batch, NUM_SHOTS, 3)
    flying = shots[..., 2] > 0.5
    y_old, y_new = shots[..., 1], shots[..., 1] - SHOT_SPEED
    strike = (
        flying[:, :, None]
        & ship_alive[:, None, :]
        & _sweep_hits(
            shots[..., 0, None],
            y_new[..., None],
            y_old[..., None],
            ship_x[:, None, :],
            enemies[:, None, :, 1],
            ENEMY_HW,
            ENEMY_HH,
        )
    )  # [B, shot, ship]
    landed = strike.any(axis=2)
    still = flying & ~landed & (y_new >= TOP_Y)
    new_shots = np.where(still[..., None], np.stack([shots[..., 0], y_new, still], -1), 0.0)

    side_x, side_dir = player[:, SIDE], player[:, SIDE + 1]
    side_on = player[:, SIDE + 2] > 0.5
    side_new = side_x + side_dir * SIDE_SPEED
    low, high = np.minimum(side_x, side_new), np.maximum(side_x, side_new)
    side_strike = (
        side_on[:, None]
        & crawling
        & (ship_x - ENEMY_HW <= high[:, None])
        & (ship_x + ENEMY_HW >= low[:, None])
    )
    side_landed = side_strike.any(axis=1)
    side_still = side_on & ~side_landed & (side_new >= 0) & (side_new <= 79)

    ready = (player[:, COOL] == 0) & ~frozen & ~hit
    fire = (action == SHOOT) & ready & ~still.all(axis=1)
    fire_side = (_SIDE_DIRECTION[action] != 0) & ready & ~side_still
    slot = np.argmax(~still, axis=1)
    rows = np.flatnonzero(fire)
    new_shots[rows, slot[rows]] = np.stack(
        [x[rows], np.full(len(rows), SHOT_SPAWN_Y), np.ones(len(rows))], -1
    )
    direction = _SIDE_DIRECTION[action]
    side = np.where(side_still[:, None], np.stack([side_new, side_dir, side_still], -1), 0.0)
    side = np.where(
        fire_side[:, None],
        np.stack([x + direction * (CANNON_HW + 1), direction, np.ones(batch)], -1),
        side,
    )
    fired = fire | fire_side
    heat = np.maximum(player[:, HEAT_LEVEL] - 1, 0) + np.where(fired, HEAT_PER_SHOT, 0)
    overheat = heat >= HEAT_MAX
    lost = hit | overheat

    out[:, X] = x
    out[:, COOL] = np.where(fired, FIRE_COOLDOWN, np.maximum(player[:, COOL] - 1, 0))
    out[:, FROZEN] = np.where(lost, FREEZE, np.maximum(player[:, FROZEN] - 1, 0))
    out[:, LIVES_LEFT] -= lost
    out[:, SCORE] += landed.sum(axis=1) + side_landed
    out[:, TAKEN] += lost
    out[:, SHOTS:HEAT_LEVEL] = new_shots.reshape(batch, NUM_SHOTS * 3)
    out[:, HEAT_LEVEL] = np.where(overheat, 0.0, heat)
    out[:, SIDE:] = side
    return out, strike.any(axis=1) | side_strike, on_cannon, touched


def _player_step_frames(player, enemies, enemy_shots, action):
    """The ``player`` output of :func:`_player_step` in one compiled pass over the batch, with
    the same float operations in the same order: ``player`` [B, 16], ``enemies`` [B, N, 4],
    ``enemy_shots`` [B, M, 3], ``action`` [B] int64 -> [B, 16]."""
    out = player.copy()
    still = np.zeros(NUM_SHOTS, np.bool_)
    for b in range(player.shape[0]):
        frozen = player[b, FROZEN] > 0
        x = slide(player[b, X], frozen, ASSAULT_SPEEDS[action[b]], X_MIN, X_MAX)
        hit = False
        for m in range(enemy_shots.shape[1]):
            shot_x, shot_y = enemy_shots[b, m, 0], enemy_shots[b, m, 1]
            fall = shot_y + ENEMY_SHOT_SPEED
            if (
                enemy_shots[b, m, 2] > 0.5
                and not frozen
                and _sweep_hits_compiled(shot_x, shot_y, fall, x, CANNON_Y, CANNON_HW, CANNON_HH)
            ):
                hit = True
        for n in range(enemies.shape[1]):
            if (
                enemies[b, n, 3] > 0.5
                and enemies[b, n, 1] == CANNON_Y
                and not frozen
                and abs(enemies[b, n, 0] - x) <= CANNON_HW + ENEMY_HW
            ):
                hit = True
        landed_count = 0
        all_still = True
        free_slot = -1
        for k in range(NUM_SHOTS):
            base = SHOTS + 3 * k
            shot_x, y_old = player[b, base], player[b, base + 1]
            flying = player[b, base + 2] > 0.5
            y_new = y_old - SHOT_SPEED
            landed = False
            if flying:
                for n in range(enemies.shape[1]):
                    ship_x, ship_y = enemies[b, n, 0], enemies[b, n, 1]
                    if enemies[b, n, 3] > 0.5 and _sweep_hits_compiled(
                        shot_x, y_new, y_old, ship_x, ship_y, ENEMY_HW, ENEMY_HH
                    ):
                        landed = True
            landed_count += 1 if landed else 0
            still[k] = flying and not landed and y_new >= TOP_Y
            if still[k]:
                out[b, base], out[b, base + 1], out[b, base + 2] = shot_x, y_new, 1.0
            else:
                out[b, base], out[b, base + 1], out[b, base + 2] = 0.0, 0.0, 0.0
                all_still = False
                if free_slot < 0:
                    free_slot = k
        side_x, side_dir = player[b, SIDE], player[b, SIDE + 1]
        side_on = player[b, SIDE + 2] > 0.5
        side_new = side_x + side_dir * SIDE_SPEED
        low = min(side_x, side_new)
        high = max(side_x, side_new)
        side_landed = False
        if side_on:
            for n in range(enemies.shape[1]):
                ship_x = enemies[b, n, 0]
                if (
                    enemies[b, n, 3] > 0.5
                    and enemies[b, n, 1] == CANNON_Y
                    and ship_x - ENEMY_HW <= high
                    and ship_x + ENEMY_HW >= low
                ):
                    side_landed = True
        side_still = side_on and not side_landed and side_new >= 0 and side_new <= 79
        cool = player[b, COOL]
        ready = cool == 0 and not frozen and not hit
        fire = action[b] == SHOOT and ready and not all_still
        direction = _SIDE_DIRECTION[action[b]]
        fire_side = direction != 0 and ready and not side_still
        if fire:
            base = SHOTS + 3 * free_slot
            out[b, base], out[b, base + 1], out[b, base + 2] = x, float(SHOT_SPAWN_Y), 1.0
        if side_still:
            out[b, SIDE], out[b, SIDE + 1], out[b, SIDE + 2] = side_new, side_dir, 1.0
        else:
            out[b, SIDE], out[b, SIDE + 1], out[b, SIDE + 2] = 0.0, 0.0, 0.0
        if fire_side:
            out[b, SIDE] = x + direction * (CANNON_HW + 1)
            out[b, SIDE + 1], out[b, SIDE + 2] = direction, 1.0
        fired = fire or fire_side
        cooled = player[b, HEAT_LEVEL] - 1
        heat = (cooled if cooled >= 0 else 0.0) + (float(HEAT_PER_SHOT) if fired else 0.0)
        overheat = heat >= HEAT_MAX
        lost = hit or overheat
        out[b, X] = x
        cool = cool - 1
        out[b, COOL] = float(FIRE_COOLDOWN) if fired else (cool if cool >= 0 else 0.0)
        cooling = player[b, FROZEN] - 1
        out[b, FROZEN] = float(FREEZE) if lost else (cooling if cooling >= 0 else 0.0)
        out[b, LIVES_LEFT] -= 1.0 if lost else 0.0
        out[b, SCORE] += landed_count + (1 if side_landed else 0)
        out[b, TAKEN] += 1.0 if lost else 0.0
        out[b, HEAT_LEVEL] = 0.0 if overheat else heat
    return out


_step_compiled = _paint.jit(_player_step_frames)


def _enemy_step(
    mothership: np.ndarray,
    enemies: np.ndarray,
    enemy_shots: np.ndarray,
    spawn_timer: np.ndarray,
    struck: np.ndarray,
    on_cannon: np.ndarray,
    cannon_x: np.ndarray,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The replayed side of one full-game step (new arrays): struck ships die (``struck`` [B, N]
    includes crawlers that reached the cannon), ships sweep and step down at walls, a ship
    bouncing on its lowest row lands as a crawler, crawlers creep towards the cannon, the
    mothership drops a ship when a slot is free and its timer ran out, shots fall, and at
    most one flying ship per step fires (more likely right above the cannon)."""
    batch = len(enemies)
    rows = np.arange(batch)
    alive = (enemies[..., 3] > 0.5) & ~struck
    crawling = alive & (enemies[..., 1] == CANNON_Y)
    x = enemies[..., 0] + enemies[..., 2]
    bounce = ~crawling & ((x < ENEMY_HW) | (x > 79 - ENEMY_HW))
    vx = np.where(bounce, -enemies[..., 2], enemies[..., 2])
    lands = bounce & (enemies[..., 1] >= ENEMY_MAX_Y)
    lower = np.where(lands, CANNON_Y, np.minimum(enemies[..., 1] + ROW_STEP, ENEMY_MAX_Y))
    y = np.where(bounce, lower, enemies[..., 1])
    creep = np.sign(cannon_x[:, None] - enemies[..., 0]) * CRAWL_SPEED
    x = np.where(crawling, enemies[..., 0] + creep, x)
    ships = np.where(
        alive[..., None], np.stack([np.clip(x, ENEMY_HW, 79 - ENEMY_HW), y, vx, alive], -1), 0.0
    )

    spawn_timer = spawn_timer - 1
    spawn = (spawn_timer <= 0) & ~alive.all(axis=1)
    slot = np.argmax(~alive, axis=1)
    new_vx = rng.choice([-2.0, -1.0, 1.0, 2.0], batch)
    fresh = np.stack([mothership[:, 0], np.full(batch, ENEMY_SPAWN_Y), new_vx, np.ones(batch)], -1)
    ships[rows[spawn], slot[spawn]] = fresh[spawn]
    spawn_timer = np.where(spawn, rng.integers(10, 30, batch), spawn_timer)

    fall_y = enemy_shots[..., 1] + ENEMY_SHOT_SPEED
    falling = (enemy_shots[..., 2] > 0.5) & ~on_cannon & (fall_y < 80)
    shots = np.where(falling[..., None], np.stack([enemy_shots[..., 0], fall_y, falling], -1), 0.0)
    above = np.abs(ships[..., 0] - cannon_x[:, None]) <= 2 * CANNON_HW
    flying = (ships[..., 3] > 0.5) & (ships[..., 1] != CANNON_Y)
    wants = flying & (rng.random(alive.shape) < np.where(above, 0.12, 0.02))
    fire = wants.any(axis=1) & ~falling.all(axis=1)
    shooter = np.argmax(wants, axis=1)
    free = np.argmax(~falling, axis=1)
    origin = ships[rows, shooter]
    shots[rows[fire], free[fire]] = np.stack(
        [origin[fire, 0], origin[fire, 1] + ENEMY_HH + 1, np.ones(int(fire.sum()))], -1
    )

    mx = mothership[:, 0] + mothership[:, 1]
    turn = (mx < MOTHERSHIP_HW) | (mx > 79 - MOTHERSHIP_HW)
    mothership = np.stack(
        [
            np.clip(mx, MOTHERSHIP_HW, 79 - MOTHERSHIP_HW),
            np.where(turn, -mothership[:, 1], mothership[:, 1]),
        ],
        -1,
    )
    return mothership, ships, shots, spawn_timer


@dataclass(frozen=True, slots=True)
class _Style:
    """Per-game demonstrator style, fields [B]: aim tolerance [px], probability of firing when
    aimed, dodge radius [px], probability of idling, whether it targets the lowest ship
    (else the nearest in x), the heat it does not fire beyond, and the range [px] at which it
    turns to shoot a crawler sideways."""

    aim: np.ndarray
    fire: np.ndarray
    dodge: np.ndarray
    idle: np.ndarray
    lowest: np.ndarray
    heat_limit: np.ndarray
    crawl_range: np.ndarray


def _policy(
    player: np.ndarray,
    enemies: np.ndarray,
    enemy_shots: np.ndarray,
    mothership: np.ndarray,
    style: _Style,
    rng: np.random.Generator,
) -> np.ndarray:
    """Scripted player [B] demonstrator actions (NOOP, FIRE, RIGHT, LEFT, RIGHTFIRE,
    LEFTFIRE): dodge the lowest enemy shot falling close by, else shoot the nearest crawler
    sideways (backing away from it while the gun cools), else line up under a ship and fire;
    it holds fire while the heat is near its limit, and sometimes idles."""
    batch = len(player)
    x = player[:, X]
    near = (
        (enemy_shots[..., 2] > 0.5)
        & (enemy_shots[..., 1] > CANNON_Y - 30)
        & (np.abs(enemy_shots[..., 0] - x[:, None]) <= style.dodge[:, None] + CANNON_HW)
    )
    danger = near.any(axis=1)
    threat = np.argmax(np.where(near, enemy_shots[..., 1], -1.0), axis=1)
    threat_x = enemy_shots[np.arange(batch), threat, 0]
    away = np.where(threat_x > x, 3, 2)
    away = np.where(
        (away == 3) & (x < X_MIN + 8), 2, np.where((away == 2) & (x > X_MAX - 8), 3, away)
    )

    cool = player[:, HEAT_LEVEL] + HEAT_PER_SHOT < style.heat_limit
    crawling = (enemies[..., 3] > 0.5) & (enemies[..., 1] == CANNON_Y)
    gap = np.where(crawling, enemies[..., 0] - x[:, None], np.inf)
    nearest = np.argmin(np.abs(gap), axis=1)
    crawler_gap = gap[np.arange(batch), nearest]
    crawler = np.abs(crawler_gap) <= style.crawl_range
    sideways = np.where(crawler_gap > 0, 4, 5)
    ready = cool & (player[:, COOL] == 0) & (player[:, SIDE + 2] <= 0.5)
    retreat = np.where(crawler_gap > 0, 3, 2)
    retreat = np.where((retreat == 3) & (x < X_MIN + 4), 0, retreat)
    retreat = np.where((retreat == 2) & (x > X_MAX - 4), 0, retreat)
    defend = np.where(ready, sideways, retreat)

    alive = (enemies[..., 3] > 0.5) & ~crawling
    key = np.where(style.lowest[:, None], enemies[..., 1], -np.abs(enemies[..., 0] - x[:, None]))
    target = np.argmax(np.where(alive, key, -np.inf), axis=1)
    goal = np.where(alive.any(axis=1), enemies[np.arange(batch), target, 0], mothership[:, 0])
    offset = goal - x
    aimed = np.abs(offset) <= style.aim
    shoot = alive.any(axis=1) & cool & (rng.random(batch) < style.fire)
    chase = np.where(aimed, np.where(shoot, 1, 0), np.where(offset > 0, 2, 3))
    action = np.where(danger, away, np.where(crawler, defend, chase))
    return np.where(rng.random(batch) < style.idle, 0, action).astype(np.int64)


@dataclass(frozen=True, slots=True)
class PlayerHit:
    """App. D termination of the shooter ports: player 1's ``hits_taken`` counter
    (``responsive[:, column]``) rose in this step."""

    name: str
    column: int

    def __call__(self, transition) -> np.ndarray:
        return transition.responsive[:, self.column] > transition.previous[:, self.column]


def _contiguous(unresponsive: dict[str, np.ndarray], inputs: tuple[tuple[str, Any], ...]):
    """The replayed arrays ``inputs`` names, C-contiguous with the given dtypes (None: as
    recorded), in order: the arguments of a shooter's compiled kernels."""
    return tuple(np.ascontiguousarray(unresponsive[name], dtype) for name, dtype in inputs)


class Shooter(GamePort):
    """What the shooter ports (Assault, Carnival) share: a gun whose kernel and frames are
    compiled where numba is (NumPy otherwise, the same numbers) and an optional App. D term
    for being hit.

    Args:
        terminate_on_hit: offer the port's ``hit_term`` termination (App. D).

    Class attributes (each shooter defines them):
        hit_term: the :class:`PlayerHit` term ``terminate_on_hit`` turns on.
        kernels: (player step, its compiled form or None). The step takes player 1's state
            ``[B, R]`` float64, the replayed objects of ``kernel_inputs`` and ``action`` [B]
            int64 and returns player 1 at t+1 first (then what the full game needs); the
            compiled form returns player 1 alone.
        kernel_inputs: (name, dtype) of the replayed objects the kernels read, in order.
        frame_kernel: :meth:`draw_objects` compiled (None without numba), onto the cleared
            ``[B, 80, 80]`` pixels; it takes them, player 1 ``[B, R]`` float64, the replayed
            objects of ``frame_inputs`` ((name, dtype), None: as recorded), player 1's
            ``frame_counters`` columns as ``[B]`` int64 (the numbers shown) and the digit font.
    """

    hit_term: ClassVar[Callable[[], PlayerHit]]
    kernels: ClassVar[tuple[Callable[..., Any], Callable[..., Any] | None]]
    kernel_inputs: ClassVar[tuple[tuple[str, Any], ...]]
    frame_kernel: ClassVar[Callable[..., Any] | None]
    frame_inputs: ClassVar[tuple[tuple[str, Any], ...]]
    frame_counters: ClassVar[tuple[int, ...]]

    def __init__(self, terminate_on_hit: bool = False) -> None:
        self.terminate_on_hit = bool(terminate_on_hit)

    def step_responsive(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """The gun's step (the port's module docstring): ``[B, R]`` at t, the replayed objects
        at t, ``action`` [B] -> ``[B, R]`` at t+1."""
        action = self.check_agent_action(action)
        step, compiled = self.kernels
        if _paint.AVAILABLE and compiled is not None:
            return compiled(
                np.ascontiguousarray(responsive, np.float64),
                *_contiguous(unresponsive, self.kernel_inputs),
                np.ascontiguousarray(action),
            )
        replayed = (np.asarray(unresponsive[name], dtype) for name, dtype in self.kernel_inputs)
        return step(np.asarray(responsive, np.float64), *replayed, action)[0]

    def draw(
        self, canvas: Canvas, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> None:
        """:meth:`draw_objects` on a black frame, in one compiled pass where it can."""
        player = np.asarray(responsive, np.float64)
        canvas.clear(0)
        if canvas.compiled and self.frame_kernel is not None:
            self.frame_kernel(
                canvas.pixels,
                player,
                *_contiguous(unresponsive, self.frame_inputs),
                *(np.ascontiguousarray(player[:, c], np.int64) for c in self.frame_counters),
                DIGIT_FONT,
            )
            return
        self.draw_objects(canvas, player, unresponsive)

    @abc.abstractmethod
    def draw_objects(
        self, canvas: Canvas, player: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> None:
        """The NumPy draw onto the cleared ``canvas``: player 1 ``[B, R]`` float64 and the
        replayed objects (name -> ``[B, ...]``)."""

    def termination_terms(self) -> list:
        """With ``terminate_on_hit``: the port's ``hit_term`` ends the episode (App. D)."""
        return [self.hit_term()] if self.terminate_on_hit else []


@dataclass(frozen=True, slots=True)
class ShotDown(PlayerHit):
    """App. D termination: the player was hit by an enemy shot in this step."""

    name: str = "shot_down"
    column: int = TAKEN


class Assault(Shooter):
    """Assault as an eMDP: the cannon and its shots simulated, ships and their shots replayed.

    Args:
        terminate_on_hit: end the episode when an enemy shot hits the cannon (the
            :class:`ShotDown` term, App. D). Off by default: the demonstrations play through
            all three lives, and the port already simulates a hit (the cannon freezes for
            ``FREEZE`` steps and loses a life, both in the responsive state). With the
            termination on, every eMDP episode ended at the expert's first hit (147 of 417
            steps on average) and an early hit of the agent was charged the demonstration's
            remaining steps at its current distance, 50-70 % of every return; PPO then scored
            below the idle policy. Without it (seed 0, 100k steps): PPO -5,822, BC -13,588,
            idle -9,250 (``docs/results/assault-no-termination/``).
    """

    name: ClassVar[str] = "assault"
    agent_actions: ClassVar[tuple[str, ...]] = ASSAULT_ACTIONS
    demo_actions: ClassVar[tuple[str, ...]] = ASSAULT_DEMO_ACTIONS
    responsive_fields: ClassVar[tuple[str, ...]] = (
        "x",
        "cooldown",
        "freeze",
        "lives",
        "score",
        "hits_taken",
        *(f"shot{k}_{field}" for k in range(NUM_SHOTS) for field in ("x", "y", "active")),
        "heat",
        "side_x",
        "side_direction",
        "side_active",
    )
    distance_weights: ClassVar[tuple[float, ...]] = (
        (1.0, 0, 0, 0, 0, 0) + (0, 0, 4.0) * NUM_SHOTS + (0, 0, 0, 4.0)
    )

    hit_term = ShotDown
    kernels = (_player_step, _step_compiled)
    kernel_inputs = (("enemies", np.float64), ("enemy_shots", np.float64))
    frame_kernel = staticmethod(_draw_compiled)
    frame_inputs = (("mothership", None), ("enemies", None), ("enemy_shots", None))
    frame_counters = (SCORE,)

    def demo_to_agent(self, demo_action: np.ndarray) -> np.ndarray:
        """NOOP, FIRE, RIGHT (2 px), LEFT (2 px), RIGHTFIRE, LEFTFIRE -> noop, shoot, right_2,
        left_2, shoot_right, shoot_left (-1 stays -1)."""
        return map_demo_actions(ASSAULT_DEMO_TO_AGENT, demo_action)

    def play(self, num_games: int, max_len: int, seed: int) -> GameRecording:
        """The scripted player against the mothership's ships until its lives run out."""
        batch, max_len = play_sizes("Assault", num_games, max_len)
        rng = np.random.default_rng(seed)
        style = _Style(
            aim=rng.uniform(1.0, 4.0, batch),
            fire=rng.uniform(0.3, 0.9, batch),
            dodge=rng.uniform(2.0, 9.0, batch),
            idle=rng.uniform(0.0, 0.15, batch),
            lowest=rng.random(batch) < 0.5,
            heat_limit=rng.uniform(60.0, 115.0, batch),
            crawl_range=rng.uniform(15.0, 40.0, batch),
        )
        player = np.zeros((batch, len(self.responsive_fields)))
        player[:, X] = rng.integers(X_MIN, X_MAX + 1, batch)
        player[:, LIVES_LEFT] = LIVES
        mothership = np.stack(
            [rng.integers(20, 60, batch), rng.choice([-1.0, 1.0], batch)], -1
        ).astype(float)
        enemies = np.zeros((batch, NUM_ENEMIES, 4))
        enemy_shots = np.zeros((batch, NUM_ENEMY_SHOTS, 3))
        spawn_timer = rng.integers(1, 10, batch)

        tape = PlayTape(
            max_len,
            responsive=player,
            mothership=mothership,
            enemies=enemies,
            enemy_shots=enemy_shots,
        )
        for t in range(max_len - 1):
            demo = _policy(player, enemies, enemy_shots, mothership, style, rng)
            next_player, struck, on_cannon, touched = _player_step(
                player, enemies, enemy_shots, ASSAULT_DEMO_TO_AGENT[demo]
            )
            nxt = _enemy_step(
                mothership,
                enemies,
                enemy_shots,
                spawn_timer,
                struck | touched,
                on_cannon,
                next_player[:, X],
                rng,
            )
            player, mothership = tape.hold(next_player, player), tape.hold(nxt[0], mothership)
            enemies, enemy_shots = tape.hold(nxt[1], enemies), tape.hold(nxt[2], enemy_shots)
            spawn_timer = tape.hold(nxt[3], spawn_timer)
            ended = player[:, LIVES_LEFT] <= 0
            if tape.step(t, demo, ended, player, mothership, enemies, enemy_shots):
                break
        return tape.recording(self.name, seed)

    def draw_objects(
        self, canvas: Canvas, player: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> None:
        """Score, mothership, ships (crawlers on the ground), enemy shots, the cannon's shots,
        the cannon (dim while frozen), the ground, its sideways shot (a 3 px dash), one block
        per life left and the heat gauge (a bar of up to ``HEAT_W`` px, bottom right)."""
        batch = len(player)
        canvas.draw_digits(player[:, SCORE], 2, 1, SHOT, num_digits=3)
        mothership_x = np.asarray(unresponsive["mothership"])[:, 0]
        fill_boxes(canvas, mothership_x, MOTHERSHIP_Y, MOTHERSHIP_HW, 2, MOTHERSHIP)
        ships = np.asarray(unresponsive["enemies"])
        fill_boxes(
            canvas, ships[..., 0], ships[..., 1], ENEMY_HW, ENEMY_HH, ENEMY, ships[..., 3] > 0.5
        )
        for bullets, level in (
            (np.asarray(unresponsive["enemy_shots"]), ENEMY_SHOT),
            (player[:, SHOTS:HEAT_LEVEL].reshape(batch, NUM_SHOTS, 3), SHOT),
        ):
            bx, by = bullets[..., 0].astype(np.int64), bullets[..., 1].astype(np.int64)
            canvas.fill_rects(bx, by, bx + 1, by + 3, level, bullets[..., 2] > 0.5)
        frozen = player[:, FROZEN] > 0
        draw_turret(canvas, player[:, X], frozen, *CANNON_TURRET)
        life = np.arange(LIVES)
        canvas.fill_rects(
            np.broadcast_to(2 + 4 * life, (batch, LIVES)),
            77,
            np.broadcast_to(4 + 4 * life, (batch, LIVES)),
            79,
            CANNON,
            life[None, :] < player[:, LIVES_LEFT, None],
        )
        side_x = player[:, SIDE].astype(np.int64)
        canvas.fill_rects(
            side_x - 1, CANNON_Y, side_x + 2, CANNON_Y + 1, SHOT, player[:, SIDE + 2] > 0.5
        )
        gauge = (player[:, HEAT_LEVEL] * HEAT_W / HEAT_MAX).astype(np.int64)
        canvas.fill_rects(HEAT_X, 77, HEAT_X + gauge, 79, HEAT)

    def object_features(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> np.ndarray:
        """``[B, 37]``: cannon x, freeze and lives as fractions, then (x, y, active) of its shots,
        the ships and the enemy shots, positions scaled to [-1, 1], then the heat as a fraction
        and the sideways shot (x scaled, direction, active)."""
        player = np.asarray(responsive, np.float64)
        batch = len(player)
        objects = np.concatenate(
            [
                player[:, SHOTS:HEAT_LEVEL].reshape(batch, NUM_SHOTS, 3),
                np.asarray(unresponsive["enemies"])[..., [0, 1, 3]],
                np.asarray(unresponsive["enemy_shots"]),
            ],
            axis=1,
        ).copy()
        objects[..., :2] = objects[..., :2] / 39.5 - 1.0
        head = np.stack(
            [player[:, X] / 39.5 - 1.0, player[:, FROZEN] / FREEZE, player[:, LIVES_LEFT] / LIVES],
            -1,
        )
        tail = np.stack(
            [
                player[:, HEAT_LEVEL] / HEAT_MAX,
                player[:, SIDE] / 39.5 - 1.0,
                player[:, SIDE + 1],
                player[:, SIDE + 2],
            ],
            -1,
        )
        return np.concatenate([head, objects.reshape(batch, -1), tail], axis=1).astype(np.float32)
