"""Surround: two light-cycle snakes on a walled grid; touching a wall or any trail ends the round.

Object coordinates are grid cells: column ``x`` in ``0..GRID_W-1`` (right) and row ``y`` in
``0..GRID_H-1`` (down, like the screen). A snake is a head, a unit heading and a trail of every
cell it has visited (head included). One step moves each live head one cell::

    heading' = heading             (noop)
             = ( d_y, -d_x)        (turn_left: counter-clockwise on screen, y down)
             = (-d_y,  d_x)        (turn_right)
    head'    = head + heading'
    crash    = head' outside the grid, or on a trail cell (own or opponent's)

A crashed snake stays where it was with ``alive = 0``; the round (= one recorded game) ends at
the first crash. Player 1 moves first: its crash test reads both trails at t, player 2's test
reads player 1's trail at t+1, so two heads entering the same cell is player 2's crash. That is
exactly what the eMDP kernel can evaluate, since it sees player 2 only at t.

Responsive state (R = 5 + GRID_H * GRID_W): ``head_x, head_y, heading_x, heading_y, alive`` and
player 1's trail as a flattened row-major 0/1 occupancy grid. The trail has to be in the state:
the kernel needs it for the self-collision test, and in the eMDP the agent's trail differs from
the expert's, so it cannot be read from the demonstration. Its distance weights are 0; Eq. 5
compares head and heading only. Replayed: ``opponent`` ``[5]`` (same layout, without trail) and
``opponent_trail`` ``[GRID_H, GRID_W]`` bool.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import core
from ..errors import ConfigError
from . import _paint
from ._paint import fill_sized
from .base import FRAME_SIZE, GamePort, GameRecording, PlayTape, play_sizes
from .render import Canvas

__all__ = ["GRID_H", "GRID_W", "SnakeCrash", "Surround"]

GRID_W = 24
"""Columns of the playfield [cells]."""
GRID_H = 20
"""Rows of the playfield [cells]."""
CELL_PX = 3
"""Side of one cell on the 80×80 frame [pixels]."""
ORIGIN = (4, 14)
"""Pixel (x, y) of the top-left corner of cell (0, 0); the wall is 2 pixels around the grid."""
WALL, P1_TRAIL, P1_HEAD, P2_TRAIL, P2_HEAD = 90, 200, 255, 130, 170
"""Grey levels of the wall, the trails and the heads."""

LOOK_AHEAD = 6
"""Cells the demonstrators scan along a candidate heading for free space."""

HEAD_X, HEAD_Y, HEADING_X, HEADING_Y, ALIVE = range(5)
TRAIL = 5
NUM_CELLS = GRID_H * GRID_W


def _turn(
    heading_x: np.ndarray, heading_y: np.ndarray, action: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """New unit heading [B] for agent actions [B] (0 noop, 1 turn_left, 2 turn_right)."""
    new_x = np.select([action == 1, action == 2], [heading_y, -heading_y], heading_x)
    new_y = np.select([action == 1, action == 2], [-heading_x, heading_x], heading_y)
    return new_x, new_y


def _free(cells: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """True where (x, y) [B, ...] lies inside the grid and off the occupied ``cells`` [B, H, W]."""
    inside = (x >= 0) & (x < GRID_W) & (y >= 0) & (y < GRID_H)
    rows = np.arange(len(cells)).reshape((-1,) + (1,) * (x.ndim - 1))
    hit = cells[rows, np.clip(y, 0, GRID_H - 1), np.clip(x, 0, GRID_W - 1)]
    return inside & ~hit


def _advance(
    snake: np.ndarray, trail: np.ndarray, blocked: np.ndarray, action: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """One snake step. ``snake`` [B, 5], own ``trail`` and ``blocked`` cells [B, H, W] bool,
    ``action`` [B] -> (snake [B, 5], trail [B, H, W]) at t+1 (new arrays)."""
    alive = snake[:, ALIVE] > 0.5
    heading_x, heading_y = _turn(snake[:, HEADING_X], snake[:, HEADING_Y], action)
    new_x = snake[:, HEAD_X].astype(np.int64) + heading_x.astype(np.int64)
    new_y = snake[:, HEAD_Y].astype(np.int64) + heading_y.astype(np.int64)
    moved = alive & _free(blocked, new_x, new_y)
    out = snake.copy()
    out[:, HEADING_X] = np.where(alive, heading_x, snake[:, HEADING_X])
    out[:, HEADING_Y] = np.where(alive, heading_y, snake[:, HEADING_Y])
    out[:, HEAD_X] = np.where(moved, new_x, snake[:, HEAD_X])
    out[:, HEAD_Y] = np.where(moved, new_y, snake[:, HEAD_Y])
    out[:, ALIVE] = moved.astype(np.float64)
    trail = trail.copy()
    rows = np.flatnonzero(moved)
    trail[rows, new_y[rows], new_x[rows]] = True
    return out, trail


def _step_frames(responsive, opponent_trail, action):
    """:meth:`Surround.step_responsive` in one compiled pass over the batch (same results as
    :func:`_advance`): ``responsive`` [B, 5 + H W], ``opponent_trail`` [B, H, W] bool,
    ``action`` [B] int64 -> [B, 5 + H W] (the trail as 0.0 / 1.0)."""
    out = np.empty_like(responsive)
    for b in range(responsive.shape[0]):
        alive = responsive[b, ALIVE] > 0.5
        heading_x, heading_y = responsive[b, HEADING_X], responsive[b, HEADING_Y]
        if action[b] == 1:
            turn_x, turn_y = heading_y, -heading_x
        elif action[b] == 2:
            turn_x, turn_y = -heading_y, heading_x
        else:
            turn_x, turn_y = heading_x, heading_y
        new_x = int(responsive[b, HEAD_X]) + int(turn_x)
        new_y = int(responsive[b, HEAD_Y]) + int(turn_y)
        for cell in range(NUM_CELLS):
            out[b, TRAIL + cell] = 1.0 if responsive[b, TRAIL + cell] > 0.5 else 0.0
        moved = alive and 0 <= new_x < GRID_W and 0 <= new_y < GRID_H
        if moved:
            cell = new_y * GRID_W + new_x
            moved = not (out[b, TRAIL + cell] > 0.5 or opponent_trail[b, new_y, new_x])
        out[b, HEADING_X] = turn_x if alive else heading_x
        out[b, HEADING_Y] = turn_y if alive else heading_y
        out[b, HEAD_X] = float(new_x) if moved else responsive[b, HEAD_X]
        out[b, HEAD_Y] = float(new_y) if moved else responsive[b, HEAD_Y]
        out[b, ALIVE] = 1.0 if moved else 0.0
        if moved:
            out[b, TRAIL + new_y * GRID_W + new_x] = 1.0
    return out


_step_compiled = _paint.jit(_step_frames)


@dataclass(frozen=True, slots=True)
class SnakeCrash:
    """App. D termination: player 1's snake touched a wall or a trail (``alive`` dropped to 0)."""

    name: str = "crash"

    def __call__(self, transition) -> np.ndarray:
        return transition.responsive[:, ALIVE] < 0.5


@dataclass(frozen=True, slots=True)
class _Style:
    """Per-game demonstrator style, each field ``[B]``: weight on free space ahead, on closing
    in on the opponent's head (negative: keep away), on going straight, the score noise and the
    probability of a careless random action."""

    space: np.ndarray
    chase: np.ndarray
    straight: np.ndarray
    noise: np.ndarray
    blunder: np.ndarray


def _draw_style(rng: np.random.Generator, batch: int, chase_lo: float, chase_hi: float) -> _Style:
    return _Style(
        space=rng.uniform(0.6, 1.4, batch),
        chase=rng.uniform(chase_lo, chase_hi, batch),
        straight=rng.uniform(0.0, 1.0, batch),
        noise=rng.uniform(0.1, 0.6, batch),
        blunder=rng.uniform(0.0, 0.03, batch),
    )


def _policy(
    snake: np.ndarray,
    blocked: np.ndarray,
    target: np.ndarray,
    style: _Style,
    rng: np.random.Generator,
) -> np.ndarray:
    """Scripted turn choice [B] int64: score the 3 actions by free run ahead, distance of the new
    head to ``target`` [B, 2] and a straight-on bonus, plus noise; rarely a random action."""
    batch = len(snake)
    actions = np.broadcast_to(np.arange(3), (batch, 3))
    heading_x, heading_y = _turn(snake[:, None, HEADING_X], snake[:, None, HEADING_Y], actions)
    heading_x, heading_y = heading_x.astype(np.int64), heading_y.astype(np.int64)
    head_x = snake[:, None, HEAD_X].astype(np.int64)
    head_y = snake[:, None, HEAD_Y].astype(np.int64)
    run = np.zeros((batch, 3))
    still_free = np.ones((batch, 3), bool)
    for k in range(1, LOOK_AHEAD + 1):  # a few look-ahead cells, not a loop over games
        still_free &= _free(blocked, head_x + k * heading_x, head_y + k * heading_y)
        run += still_free
    distance = np.abs(head_x + heading_x - target[:, None, 0]) + np.abs(
        head_y + heading_y - target[:, None, 1]
    )
    score = (
        style.space[:, None] * run
        - style.chase[:, None] * distance / 4.0
        + style.straight[:, None] * (actions == 0)
        + style.noise[:, None] * rng.standard_normal((batch, 3))
        - 100.0 * (run == 0)
    )
    choice = np.argmax(score, axis=1)
    careless = rng.random(batch) < style.blunder
    return np.where(careless, rng.integers(0, 3, batch), choice).astype(np.int64)


def _wall() -> np.ndarray:
    """``[80, 80]`` uint8: the wall around the empty grid, the static part of every frame."""
    canvas = Canvas(1, backend="numpy")
    x0, y0 = ORIGIN
    width, height = GRID_W * CELL_PX, GRID_H * CELL_PX
    canvas.fill_rects(x0 - 2, y0 - 2, x0 + width + 2, y0 + height + 2, WALL)
    canvas.fill_rects(x0, y0, x0 + width, y0 + height, 0)
    return canvas.pixels[0].copy()


def _draw_slot(pixels, b, responsive, opponent, opponent_trail):
    """Frame ``b`` of :func:`_draw_frames` (the trails and heads onto the wall)."""
    x0, y0 = ORIGIN
    p1_trail, p2_trail = np.uint8(P1_TRAIL), np.uint8(P2_TRAIL)
    # the grid lies inside the frame: fixed-size cells, no clipping
    for r in range(GRID_H):
        top = y0 + r * CELL_PX
        for c in range(GRID_W):
            own = responsive[b, TRAIL + r * GRID_W + c] > 0.5
            if own or opponent_trail[b, r, c]:
                level = p1_trail if own else p2_trail
                left = x0 + c * CELL_PX
                for dy in range(CELL_PX):
                    for dx in range(CELL_PX):
                        pixels[b, top + dy, left + dx] = level
    for player in range(2):
        state = opponent if player == 0 else responsive
        level = np.uint8(P2_HEAD if player == 0 else P1_HEAD)
        left = x0 + int(state[b, HEAD_X]) * CELL_PX
        top = y0 + int(state[b, HEAD_Y]) * CELL_PX
        fill_sized(pixels, b, left, top, CELL_PX, CELL_PX, level)


_draw_slot_compiled = _paint.jit(_draw_slot, inline=True)


def _draw_frames(pixels, responsive, opponent, opponent_trail):
    """The trails and heads of :meth:`Surround.draw` in one compiled pass over the batch, onto
    ``pixels`` [B, 80, 80] uint8 cleared to the wall: ``responsive`` [B, 5 + H W] (player 1's
    trail lit where > 0.5), ``opponent`` [B, 5], ``opponent_trail`` [B, H, W] bool."""
    for b in range(pixels.shape[0]):
        _draw_slot_compiled(pixels, b, responsive, opponent, opponent_trail)


_draw_compiled = _paint.jit(_draw_frames)


def _in_grid(x, y):
    """True where the cell ``(x, y)`` [cells] lies on the grid."""
    return 0 <= x < GRID_W and 0 <= y < GRID_H


_in_grid_compiled = _paint.jit(_in_grid, inline=True)


def _repaint_cell(frames, b, x, y, heads, responsive, opponent_trail, entries, first, level):
    """Paint grid cell ``(x, y)`` of frame ``b`` of ``frames`` [B, 80 * 80] (flat rows) with
    the level the full draw leaves there: player 1's head over player 2's head over player
    1's trail over player 2's trail (``heads`` = the head cells (x1, y1, x2, y2), the trails
    ``responsive`` [B, 5 + H W] and ``opponent_trail`` [B, H, W]). Writes the cell's level
    before to entry ``min(entries, M - 1)`` of the slot's undo log (``first`` [B, M] int64,
    ``level`` [B, M] uint8) and returns ``entries`` plus 1 where the level changed (no
    branch: the entry past the last counted one is scratch)."""
    if heads[0] == x and heads[1] == y:
        grey = P1_HEAD
    elif heads[2] == x and heads[3] == y:
        grey = P2_HEAD
    elif responsive[b, TRAIL + y * GRID_W + x] > 0.5:
        grey = P1_TRAIL
    elif opponent_trail[b, y, x]:
        grey = P2_TRAIL
    else:
        grey = 0
    value = np.uint8(grey)
    top_left = (ORIGIN[1] + y * CELL_PX) * FRAME_SIZE + ORIGIN[0] + x * CELL_PX
    before = frames[b, top_left]  # a cell is drawn whole: one pixel gives its level
    entry = min(entries, first.shape[1] - 1)
    first[b, entry] = top_left
    level[b, entry] = before
    for dy in range(CELL_PX):
        for dx in range(CELL_PX):
            frames[b, top_left + dy * FRAME_SIZE + dx] = value
    return entries + (before != value)


_repaint_cell_compiled = _paint.jit(_repaint_cell, inline=True)

_LISTED = 4
"""Changed cells of the recorded trail listed per row (:func:`_recorded_rows`)."""


def _redraw_frames(
    ring,
    flat_ring,
    head,
    wall,
    previous,
    responsive,
    opponent,
    opponent_trail,
    demo_opponent,
    demo_trail,
    demo_changes,
    rows,
    count,
    first,
    level,
):
    """:meth:`Surround.draw_step`: the frames after one kernel step, from the frames before.

    ``ring`` [K, B, 80, 80] uint8 (``flat_ring`` [K, B, 80 * 80] is the same memory) holds
    slot ``b``'s frame of the state before the step at position ``head[b]`` ([B] int64),
    ``wall`` [80, 80] is the empty frame, ``previous`` / ``responsive`` [B, 5 + H W] player 1
    before and after, ``opponent`` [B, 5] and ``opponent_trail`` [B, H, W] bool the replayed
    state after, ``demo_opponent`` [N, 5] and ``demo_trail`` [N, H W] bool the recorded rows
    with ``demo_changes`` [N, 1 + L] int16 the cells where each row's trail differs from the
    row before (count, then the cells where at most L), ``rows`` [B] int64 each slot's row
    after the step (the row before is ``rows - 1``). Player 1's trail gains at most its new
    head cell in a step (the kernel), player 2's trail changes where the two recorded rows
    differ, and the heads move: only those cells are repainted, in place. A slot with a head
    off the grid is drawn in full at position ``head[b] + 1``.

    Writes the undo log of :meth:`GamePort.draw_step`: ``count`` [B] int64 the cells whose
    level changed, each with its level before in ``first`` [B, M] int64 / ``level`` [B, M]
    uint8. Undone last first, the entries give the frame before even where a cell was
    repainted twice. A slot that might repaint more than M - 1 cells is repainted on a copy
    at position ``head[b] + 1`` instead, and a slot drawn in full keeps no log either
    (``count`` -1)."""
    stack = ring.shape[0]
    capacity = first.shape[1] - 1
    for b in range(ring.shape[1]):
        row = rows[b]
        new_x, new_y = int(responsive[b, HEAD_X]), int(responsive[b, HEAD_Y])
        old_x, old_y = int(previous[b, HEAD_X]), int(previous[b, HEAD_Y])
        their_x, their_y = int(opponent[b, HEAD_X]), int(opponent[b, HEAD_Y])
        was_x, was_y = int(demo_opponent[row - 1, HEAD_X]), int(demo_opponent[row - 1, HEAD_Y])
        if not (
            _in_grid_compiled(new_x, new_y)
            and _in_grid_compiled(old_x, old_y)
            and _in_grid_compiled(their_x, their_y)
            and _in_grid_compiled(was_x, was_y)
        ):
            position = (head[b] + 1) % stack
            head[b] = position
            pixels = ring[position]
            for y in range(wall.shape[0]):
                for x in range(wall.shape[1]):
                    pixels[b, y, x] = wall[y, x]
            _draw_slot_compiled(pixels, b, responsive, opponent, opponent_trail)
            count[b] = -1
            continue
        changed = demo_changes[row, 0]  # cells of the recorded trail
        in_place = changed + 4 <= capacity
        if not in_place:  # too many for the log: repaint a copy at the next position
            position = (head[b] + 1) % stack
            for p in range(flat_ring.shape[2]):
                flat_ring[position, b, p] = flat_ring[head[b], b, p]
            head[b] = position
        frames = flat_ring[head[b]]
        heads = (new_x, new_y, their_x, their_y)
        entries = 0
        if changed <= _LISTED:
            for i in range(changed):
                cell = demo_changes[row, 1 + i]
                y = cell // GRID_W
                entries = _repaint_cell_compiled(
                    frames, b, cell - y * GRID_W, y, heads, responsive, opponent_trail,
                    entries, first, level,
                )  # fmt: skip
        else:
            for cell in range(NUM_CELLS):
                if demo_trail[row, cell] != demo_trail[row - 1, cell]:
                    y = cell // GRID_W
                    entries = _repaint_cell_compiled(
                        frames, b, cell - y * GRID_W, y, heads, responsive, opponent_trail,
                        entries, first, level,
                    )  # fmt: skip
        # the head cells, one call each (a loop over a tuple of them compiles slower)
        entries = _repaint_cell_compiled(
            frames, b, old_x, old_y, heads, responsive, opponent_trail, entries, first, level
        )
        entries = _repaint_cell_compiled(
            frames, b, was_x, was_y, heads, responsive, opponent_trail, entries, first, level
        )
        entries = _repaint_cell_compiled(
            frames, b, their_x, their_y, heads, responsive, opponent_trail, entries, first, level
        )
        entries = _repaint_cell_compiled(
            frames, b, new_x, new_y, heads, responsive, opponent_trail, entries, first, level
        )
        count[b] = entries if in_place else -1


_redraw_compiled = _paint.jit(_redraw_frames)
_WALL = _wall()


def _recorded_rows(
    demos: core.Demonstrations,
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The recorded player 2 as flat rows for :func:`_redraw_frames`: ``opponent`` [N, 5] and
    ``opponent_trail`` [N, H W] bool (N = S T_s, row ``source * T_s + offset + step``, views
    of the recording), and ``changes`` [N, 1 + L] int16: the number of cells where row n's
    trail differs from row n - 1's (0 for n = 0), then those cells in order where at most L
    (:data:`_LISTED`). None for a layout it cannot read that way (then every step is drawn in
    full)."""
    trail = demos.unresponsive.get("opponent_trail")
    opponent = demos.unresponsive.get("opponent")
    if (
        demos.self_index is not None
        or trail is None
        or opponent is None
        or trail.dtype != bool
        or trail.shape[2:] != (GRID_H, GRID_W)
        or opponent.dtype != np.float64
        or opponent.shape[2:] != (ALIVE + 1,)
        or not trail.flags.c_contiguous
        or not opponent.flags.c_contiguous
    ):
        return None
    flat_trail = trail.reshape(-1, NUM_CELLS)
    differs = np.zeros(flat_trail.shape, bool)
    np.not_equal(flat_trail[1:], flat_trail[:-1], out=differs[1:])
    number = differs.sum(axis=1)
    changes = np.zeros((len(flat_trail), 1 + _LISTED), np.int16)
    changes[:, 0] = number
    row, cell = np.nonzero(differs)  # row-major: by row, then cell
    rank = np.arange(row.size) - (np.cumsum(number) - number)[row]
    listed = number[row] <= _LISTED
    changes[row[listed], 1 + rank[listed]] = cell[listed]
    return opponent.reshape(-1, ALIVE + 1), flat_trail, changes


def _check_frame_buffers(
    ring: np.ndarray,
    head: np.ndarray,
    undo: tuple[np.ndarray, np.ndarray, np.ndarray],
    batch: int,
) -> None:
    """:class:`ConfigError` unless ``ring`` [K, B, 80, 80], ``head`` [B] int64 and ``undo``
    ([B] int64, [B, M] int64, [B, M] uint8, M >= 1) are the buffers of B slots that
    :meth:`Surround.draw_step` may write (the compiled kernel does not check bounds)."""
    count, first, level = undo
    entries = first.shape[1] if first.ndim == 2 else 0
    if not (
        ring.shape[1] == batch
        and head.shape == (batch,)
        and head.dtype == np.int64
        and count.shape == (batch,)
        and count.dtype == np.int64
        and first.shape == (batch, entries)
        and entries >= 1
        and first.dtype == np.int64
        and level.shape == (batch, entries)
        and level.dtype == np.uint8
        and all(a.flags.c_contiguous for a in (head, count, first, level))
    ):
        raise ConfigError(
            f"Surround.draw_step: need ring [K, {batch}, 80, 80], head [{batch}] int64 and an "
            f"undo log ([{batch}] int64, [{batch}, M] int64, [{batch}, M] uint8), got "
            f"{ring.shape}, {head.shape} {head.dtype}, "
            f"{[(a.shape, str(a.dtype)) for a in undo]}"
        )


class Surround(GamePort):
    """Surround as an eMDP: player 1's snake simulated, player 2's snake replayed (Sec. 6)."""

    name: ClassVar[str] = "surround"
    agent_actions: ClassVar[tuple[str, ...]] = ("noop", "turn_left", "turn_right")
    demo_actions: ClassVar[tuple[str, ...]] = ("NOOP", "LEFT", "RIGHT")
    responsive_fields: ClassVar[tuple[str, ...]] = (
        "head_x",
        "head_y",
        "heading_x",
        "heading_y",
        "alive",
        *(f"trail_{row}_{col}" for row in range(GRID_H) for col in range(GRID_W)),
    )
    distance_weights: ClassVar[tuple[float, ...]] = (1.0, 1.0, 1.0, 1.0, 0.0) + (0.0,) * NUM_CELLS
    undo_block: ClassVar[tuple[int, int]] = (CELL_PX, CELL_PX)

    # -- kernel --------------------------------------------------------------------------------

    def step_responsive(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """Player 1's step (module docstring): ``[B, R]`` at t, ``opponent_trail`` [B, H, W] at
        t, ``action`` [B] -> ``[B, R]`` at t+1."""
        action = self.check_agent_action(action)
        if _paint.AVAILABLE and _step_compiled is not None:
            return _step_compiled(
                np.ascontiguousarray(responsive, np.float64),
                np.ascontiguousarray(unresponsive["opponent_trail"], bool),
                np.ascontiguousarray(action),
            )
        responsive = np.asarray(responsive, np.float64)
        trail = responsive[:, TRAIL:].reshape(-1, GRID_H, GRID_W) > 0.5
        blocked = trail | np.asarray(unresponsive["opponent_trail"], bool)
        snake, trail = _advance(responsive[:, :TRAIL], trail, blocked, action)
        return np.concatenate([snake, trail.reshape(len(trail), NUM_CELLS)], axis=1)

    def demo_to_agent(self, demo_action: np.ndarray) -> np.ndarray:
        """The demonstrator's joystick is read as relative turns here, so the map is 1:1."""
        return np.asarray(demo_action, np.int64).copy()

    # -- full game -----------------------------------------------------------------------------

    def play(self, num_games: int, max_len: int, seed: int) -> GameRecording:
        """Both snakes scripted; player 1 hunts player 2's head, player 2 mostly seeks space."""
        batch, max_len = play_sizes("Surround", num_games, max_len)
        rng = np.random.default_rng(seed)
        style1 = _draw_style(rng, batch, 0.2, 1.0)
        style2 = _draw_style(rng, batch, -0.4, 0.3)

        p1 = np.zeros((batch, 5))
        p2 = np.zeros((batch, 5))
        p1[:, HEAD_X] = rng.integers(2, GRID_W // 3, batch)
        p1[:, HEAD_Y] = rng.integers(3, GRID_H - 3, batch)
        p1[:, HEADING_X], p1[:, ALIVE] = 1.0, 1.0
        p2[:, HEAD_X] = rng.integers(2 * GRID_W // 3, GRID_W - 2, batch)
        p2[:, HEAD_Y] = rng.integers(3, GRID_H - 3, batch)
        p2[:, HEADING_X], p2[:, ALIVE] = -1.0, 1.0
        rows = np.arange(batch)
        trail1 = np.zeros((batch, GRID_H, GRID_W), bool)
        trail2 = np.zeros((batch, GRID_H, GRID_W), bool)
        trail1[rows, p1[:, HEAD_Y].astype(int), p1[:, HEAD_X].astype(int)] = True
        trail2[rows, p2[:, HEAD_Y].astype(int), p2[:, HEAD_X].astype(int)] = True

        state = np.concatenate([p1, trail1.reshape(batch, -1)], axis=1)
        tape = PlayTape(max_len, responsive=state, opponent=p2, opponent_trail=trail2)
        for t in range(max_len - 1):
            action1 = _policy(state[:, :TRAIL], trail1 | trail2, p2[:, :2], style1, rng)
            replay = {"opponent": p2, "opponent_trail": trail2}
            next_state = self.step_responsive(state, replay, action1)
            next_trail1 = next_state[:, TRAIL:].reshape(batch, GRID_H, GRID_W) > 0.5
            blocked2 = trail2 | next_trail1
            action2 = _policy(p2, blocked2, next_state[:, :2], style2, rng)
            next_p2, next_trail2 = _advance(p2, trail2, blocked2, action2)
            # finished games hold their last state (the padding)
            state, p2 = tape.hold(next_state, state), tape.hold(next_p2, p2)
            trail1, trail2 = tape.hold(next_trail1, trail1), tape.hold(next_trail2, trail2)
            ended = (state[:, ALIVE] < 0.5) | (p2[:, ALIVE] < 0.5)
            if tape.step(t, action1, ended, state, p2, trail2):
                break
        return tape.recording(self.name, seed)

    # -- observation ---------------------------------------------------------------------------

    def draw(
        self, canvas: Canvas, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> None:
        """Wall, player 2's trail and head, then player 1's on top (grey levels above)."""
        responsive = np.asarray(responsive)
        batch = len(responsive)
        if canvas.compiled and _draw_compiled is not None and canvas.size == FRAME_SIZE:
            canvas.clear(_WALL)
            _draw_compiled(
                canvas.pixels,
                np.ascontiguousarray(responsive, np.float64),
                np.ascontiguousarray(unresponsive["opponent"], np.float64),
                np.ascontiguousarray(unresponsive["opponent_trail"], bool),
            )
            return
        x0, y0 = ORIGIN
        width, height = GRID_W * CELL_PX, GRID_H * CELL_PX
        canvas.clear(0)
        canvas.fill_rects(
            np.full((batch, 2), [x0 - 2, x0]),
            np.full((batch, 2), [y0 - 2, y0]),
            np.full((batch, 2), [x0 + width + 2, x0 + width]),
            np.full((batch, 2), [y0 + height + 2, y0 + height]),
            np.array([WALL, 0]),
        )
        opponent = np.asarray(unresponsive["opponent"])
        trail1 = responsive[:, TRAIL:].reshape(batch, GRID_H, GRID_W) > 0.5
        canvas.fill_cells(
            np.asarray(unresponsive["opponent_trail"], bool), CELL_PX, ORIGIN, P2_TRAIL
        )
        canvas.fill_cells(trail1, CELL_PX, ORIGIN, P1_TRAIL)
        heads = np.stack([opponent[:, :2], responsive[:, :2]], axis=1).astype(np.int64)  # [B, 2, 2]
        left = x0 + heads[..., 0] * CELL_PX
        top = y0 + heads[..., 1] * CELL_PX
        canvas.fill_rects(left, top, left + CELL_PX, top + CELL_PX, np.array([P2_HEAD, P1_HEAD]))

    def draw_step(
        self,
        ring: np.ndarray,
        head: np.ndarray,
        sim: core.StitchedSim,
        previous: np.ndarray,
        undo: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> bool:
        """Repaint only the cells a step changed, in place (compiled; see
        :func:`_redraw_frames`): player 1's trail gains at most the new head cell under this
        port's kernel, so the frame before plus the moved heads and the recorded changes of
        player 2's trail is the frame after. The repainted cells go to the ``undo`` log
        (blocks of ``undo_block``). Falls back (False) without numba, for another kernel or an
        unusual recording layout."""
        if not (
            _paint.AVAILABLE
            and _redraw_compiled is not None
            and ring.ndim == 4
            and ring.shape[2:] == (FRAME_SIZE, FRAME_SIZE)
            and ring.dtype == np.uint8
            and ring.flags.c_contiguous
            and type(self).step_responsive is Surround.step_responsive
        ):
            return False
        demos = sim.demos
        cached = getattr(self, "_redraw_rows", None)
        if cached is None or cached[0] is not demos:
            cached = (demos, _recorded_rows(demos))
            self._redraw_rows = cached
        recorded = cached[1]
        if recorded is None:
            return False
        _check_frame_buffers(ring, head, undo, len(sim.responsive))
        demo_opponent, demo_trail, changes = recorded
        assert demos.source is not None and demos.offset is not None
        episode = sim.episode
        rows = demos.source[episode] * demos.unresponsive["opponent"].shape[1]
        rows += demos.offset[episode]
        rows += sim.step_index
        replay = sim.unresponsive
        stack, batch = ring.shape[:2]
        _redraw_compiled(
            ring,
            ring.reshape(stack, batch, -1),
            head,
            _WALL,
            np.ascontiguousarray(previous, np.float64),
            np.ascontiguousarray(sim.responsive, np.float64),
            np.ascontiguousarray(replay["opponent"], np.float64),
            np.ascontiguousarray(replay["opponent_trail"], bool),
            demo_opponent,
            demo_trail,
            changes,
            rows,
            *undo,
        )
        return True

    def object_features(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> np.ndarray:
        """``[B, 10]``: for player 1 then player 2, head (x, y) scaled to [-1, 1], heading, alive."""
        snakes = np.stack(
            [np.asarray(responsive)[:, :TRAIL], np.asarray(unresponsive["opponent"])], 1
        )
        scaled = snakes.copy()
        scaled[..., HEAD_X] = 2.0 * snakes[..., HEAD_X] / (GRID_W - 1) - 1.0
        scaled[..., HEAD_Y] = 2.0 * snakes[..., HEAD_Y] / (GRID_H - 1) - 1.0
        return scaled.reshape(len(snakes), 10).astype(np.float32)

    def termination_terms(self) -> list:
        """Touching a wall or a trail ends the episode (App. D)."""
        return [SnakeCrash()]
