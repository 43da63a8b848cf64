"""The batched game task: B slots of one :class:`emdp_drive.core.StitchedSim` with the port's
kernel and terms, plus the observation buffers it owns, and the batched observation functions.

:class:`GameTask` is the one pipeline of a game eMDP: :class:`~emdp_drive.games.env.GameEnv`
is its B=1 adapter (gymnasium), :class:`~emdp_drive.games.vec_env.GameVectorEnv` (gymnasium,
same-step auto-reset) and :class:`~emdp_drive.games.sb3.GameVecEnv` (Stable-Baselines3) its
batched ones. A step is one batched kernel call, one batched replay gather and one batched
render of all B frames; a batched adapter then resets finished slots by mask
(:func:`autoreset_step`, which both share) and only their frames are redrawn.

Frame stacks live in a preallocated ring ``[K, B, 80, 80]`` uint8 with a position per slot:
slot ``b``'s newest frame is ``ring[head[b], b]``. A step draws the new frame in full at the next
position ``head[b] + 1`` (for a port without :meth:`~emdp_drive.games.base.GamePort.draw_step`
the B frames are the contiguous block ``ring[head + 1]`` that a
:class:`~emdp_drive.games.render.Canvas` wraps, so no frame is copied after drawing), or, with
``draw_step``, repaints the few blocks that changed in place and keeps an *undo log* of them
(their levels before). A slot's frames, newest first, are then ``F_0 = ring[head[b], b]`` and
``F_i`` = ``F_{i-1}`` with the undo log of the step that drew ``F_{i-1}`` applied, or, where that
step kept none, the ring frame one position before ``F_{i-1}``'s. A reset writes the start frame
at ``head[b]`` and sets the slot's ``age`` (frames drawn since, at most K-1) to 0; the start
frame stands in for the frames before it. Assembling the oldest-first stacks into a fresh
``[B, K, 80, 80]`` array is the one copy a step needs anyway (the caller gets an array the env
never writes again; SB3's PPO keeps the previous observation across a step); with undo logs it
reads one ring frame per slot and builds the older ones from it in cache.
A slot's first frame depends only on its (episode, start step), so the frames of the starts
seen so far are kept (``START_CACHE_BYTES``) and a reset draws nothing for them.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, TypedDict

import numpy as np
from gymnasium import spaces

from .. import core
from .._vector_base import BatchStep
from ..errors import ActionError, ConfigError
from ..limits import require_memory
from . import _paint, make_game
from .base import FRAME_SIZE, GamePort, GameRecording
from .render import Canvas, overlay_rgb, upscale

__all__ = [
    "OBS_MODES",
    "START_CACHE_BYTES",
    "UNDO_ENTRIES",
    "GameStep",
    "GameTask",
    "TaskOptions",
    "autoreset_step",
    "check_render_mode",
    "check_task_options",
    "expert_overlay",
    "game_memory",
    "load_recording",
    "make_sim",
    "observation_space",
    "observe",
    "push_frames",
    "render_frames",
]

OBS_MODES = ("frames", "objects")


def render_frames(
    game: GamePort,
    responsive: np.ndarray,
    unresponsive: Mapping[str, np.ndarray],
    canvas: Canvas | None = None,
) -> np.ndarray:
    """``[B, 80, 80]`` uint8 grey frames of the stitched states (``canvas`` reused if given)."""
    if canvas is None or canvas.batch_size != len(responsive):
        canvas = Canvas(len(responsive), FRAME_SIZE)
    game.draw(canvas, responsive, dict(unresponsive))
    return canvas.pixels


def push_frames(stack: np.ndarray, frames: np.ndarray, fresh: np.ndarray | None = None) -> None:
    """Append ``frames`` [B, H, W] to the stacks ``stack`` [B, K, H, W] in place (oldest first).

    Slots where ``fresh`` [B] bool is set (just reset) get K copies of their frame instead.
    """
    stack[:, :-1] = stack[:, 1:]
    stack[:, -1] = frames
    if fresh is not None and np.any(fresh):
        stack[fresh] = frames[fresh][:, None]


def observe(
    game: GamePort,
    mode: str,
    responsive: np.ndarray,
    unresponsive: Mapping[str, np.ndarray],
    stack: np.ndarray | None = None,
    fresh: np.ndarray | None = None,
    canvas: Canvas | None = None,
) -> np.ndarray:
    """The batched observation: ``"frames"`` pushes the new frames into ``stack`` [B, K, 80, 80]
    (uint8, updated in place and returned); ``"objects"`` returns ``[B, F]`` float32."""
    if mode == "objects":
        return game.object_features(responsive, dict(unresponsive)).astype(np.float32, copy=False)
    if stack is None:
        raise ConfigError("observe: mode 'frames' needs a [B, K, 80, 80] uint8 'stack' buffer")
    push_frames(stack, render_frames(game, responsive, unresponsive, canvas), fresh)
    return stack


def expert_overlay(
    game: GamePort,
    agent: np.ndarray,
    expert: np.ndarray,
    unresponsive: Mapping[str, np.ndarray],
    scale: int = 4,
    alpha: float = 0.5,
) -> np.ndarray:
    """``[B, 80*scale, 80*scale, 3]`` uint8: the stitched frame in grey with the expert's
    player 1 (``expert`` [B, R]) tinted faintly red on top, as in the paper's videos."""
    grey = render_frames(game, agent, unresponsive).copy()
    layer = game.expert_layer(agent, expert, dict(unresponsive))
    return upscale(overlay_rgb(grey, layer, alpha=alpha), scale)


def load_recording(
    game: GamePort,
    demonstrations: GameRecording | str | os.PathLike[str] | None,
    num_demos: int,
    max_len: int,
    seed: int,
    owner: str = "GameEnv",
) -> GameRecording:
    """The recording an env of ``game`` runs on: ``demonstrations`` itself, the file it names,
    or (None) ``num_demos`` fresh games of ``max_len`` steps played with ``seed``. ``owner``
    prefixes the :class:`ConfigError` raised for a wrong type or another game's recording."""
    if demonstrations is None:
        recording = game.play(int(num_demos), int(max_len), int(seed))
    elif isinstance(demonstrations, GameRecording):
        recording = demonstrations
    elif isinstance(demonstrations, (str, os.PathLike)):
        recording = GameRecording.load(demonstrations)
    else:
        raise ConfigError(
            f"{owner}: 'demonstrations' must be a GameRecording, a path or None, got "
            f"{type(demonstrations).__name__}"
        )
    if recording.game != game.name:
        raise ConfigError(
            f"{owner}: the demonstrations are of game {recording.game!r}, not {game.name!r}"
        )
    return recording


def make_sim(
    game: GamePort, demos: core.Demonstrations, num_slots: int, seed: int | None
) -> core.StitchedSim:
    """The eMDP of ``game`` over ``num_slots`` slots: the port's kernel, Eq. 5's distance with
    its ``distance_weights`` plus its ``reward_terms()``, and its ``termination_terms()``."""
    reward_terms = [core.LogDistance(weights=tuple(game.distance_weights))]
    reward_terms += list(game.reward_terms())
    return core.StitchedSim(
        demos,
        game.kernel(),
        num_slots=num_slots,
        reward_terms=reward_terms,
        termination_terms=list(game.termination_terms()),
        seed=seed,
    )


def check_render_mode(render_mode: str | None, owner: str) -> str | None:
    """``render_mode`` if it is None or ``"rgb_array"`` (every game env renders RGB arrays);
    :class:`ConfigError` prefixed by ``owner`` otherwise."""
    if render_mode not in (None, "rgb_array"):
        raise ConfigError(
            f"{owner}: 'render_mode' must be None or 'rgb_array', got {render_mode!r}"
        )
    return render_mode


class TaskOptions(TypedDict, total=False):
    """The :class:`GameTask` keywords a batched game env passes through unchanged (the task's
    defaults apply to those left out)."""

    num_demos: int
    max_len: int
    seed: int | None
    obs: str
    frame_stack: int


def check_task_options(options: Mapping[str, Any], owner: str) -> None:
    """The ``TypeError`` Python raises for a keyword ``owner.__init__`` does not take, unless
    every key of ``options`` is one of :class:`TaskOptions`."""
    for name in options:
        if name not in TaskOptions.__optional_keys__:
            raise TypeError(f"{owner}.__init__() got an unexpected keyword argument {name!r}")


def observation_space(
    game: GamePort, demos: core.Demonstrations, mode: str, frame_stack: int
) -> spaces.Box:
    """One env's observation space: ``[frame_stack, 80, 80]`` uint8 frames or ``[F]`` float32
    object features (F read off the first recorded state)."""
    if mode == "frames":
        return spaces.Box(0, 255, (frame_stack, FRAME_SIZE, FRAME_SIZE), np.uint8)
    first = demos.gather_unresponsive(np.zeros(1, np.int64), np.zeros(1, np.int64))
    width = game.object_features(demos.responsive[:1, 0], first).shape[1]
    return spaces.Box(-np.inf, np.inf, (width,), np.float32)


UNDO_ENTRIES = 8
"""Blocks the undo log of one ring frame holds; a step that repaints more keeps none. The log
arrays have one entry more, scratch for a port that writes without a branch."""

START_CACHE_BYTES = 64 << 20
"""Largest start-frame cache a :class:`GameTask` keeps [bytes]: one 80×80 frame per (episode,
start step) pair of the demonstrations; above it, every reset draws its frames."""


SLOT_BYTES = 1024
"""Bytes [B] of one slot whatever the game: episode and step indices, random key, action,
reward, flags and episode facts."""


def game_memory(
    demos: core.Demonstrations, num_slots: int, obs: str, observation_shape: tuple[int, ...]
) -> dict[str, int]:
    """Bytes [B] a :class:`GameTask` of ``num_slots`` slots allocates besides its recording, by
    part (an estimate on the high side):

    * ``slots``: ``B x (2 x (R + U) + O x 2 + undo + SLOT_BYTES)`` with R and U the bytes of one
      step of the responsive and the replayed state (the slot's buffers and a gather), O the
      bytes of one observation (``[K, 80, 80]`` uint8 frames: the frame ring and the returned
      copy; ``[F]`` float32 objects: the features and two copies, so 3 F x 4), and
      ``undo = K x ((UNDO_ENTRIES + 1) x 9 + 8) + 16`` the frame ring's undo logs;
    * ``start_frames``: one 80 x 80 frame per (episode, start step) pair when frames are
      cached (at most :data:`START_CACHE_BYTES`).
    """
    batch = int(num_slots)
    state = demos.responsive[0, 0].nbytes + sum(
        np.asarray(array)[0, 0].nbytes for array in demos.unresponsive.values()
    )
    pairs = int(np.sum(demos.lengths - 1))
    start_frames = 0
    if obs == "frames":
        stack = int(observation_shape[0])
        observation = 2 * math.prod(observation_shape)
        undo = stack * ((UNDO_ENTRIES + 1) * 9 + 8) + 16
        frames = pairs * FRAME_SIZE * FRAME_SIZE
        start_frames = frames + pairs if frames <= START_CACHE_BYTES else 0
    else:
        observation = 3 * 4 * math.prod(observation_shape)
        undo = 0
    per_slot = 2 * state + observation + undo + SLOT_BYTES
    return {"slots": batch * per_slot, "start_frames": start_frames}


def _copy_frame(dst, i, k, src, j, m):
    """``dst[i, k] = src[j, m]`` for frames stored as flat rows (``[.., .., P]`` uint8)."""
    for p in range(dst.shape[2]):
        dst[i, k, p] = src[j, m, p]


_copy_frame_compiled = _paint.jit(_copy_frame, inline=True)


def _gather_stack(dst, i, ring, head, log_head, age, b, count, first, level, block_h, block_w):
    """Write slot ``b``'s stack, oldest frame first, to ``dst[i]`` [K, P] uint8 (module
    docstring): the newest frame from ``ring[head, b]`` ([K, B, P] uint8), each older one from
    the frame after it and the undo log of the step that drew that one, or from the ring where
    that step kept none. The logs are ``count`` [K, B] int64 (-1: none), ``first`` [K, B, M]
    int64 and ``level`` [K, B, M] uint8 (:meth:`GamePort.draw_step`), position ``log_head``
    the newest step's, with blocks of ``block_h × block_w`` pixels. ``age`` is the slot's."""
    stack = ring.shape[0]
    position = head
    _copy_frame_compiled(dst, i, stack - 1, ring, position, b)
    for behind in range(1, stack):
        k = stack - 1 - behind
        if behind > age:  # before the start frame: the start frame itself
            _copy_frame_compiled(dst, i, k, dst, i, k + 1)
            continue
        log = (log_head - behind + 1) % stack
        entries = count[log, b]
        if entries < 0:
            position = (position - 1) % stack
            _copy_frame_compiled(dst, i, k, ring, position, b)
            continue
        _copy_frame_compiled(dst, i, k, dst, i, k + 1)
        for e in range(entries - 1, -1, -1):
            top_left = first[log, b, e]
            value = level[log, b, e]
            for dy in range(block_h):
                for dx in range(block_w):
                    dst[i, k, top_left + dy * FRAME_SIZE + dx] = value


_gather_stack_compiled = _paint.jit(_gather_stack, inline=True)


def _finish_frames(
    ring, head, log_head, age, done_slots, frames, start_rows, final, out, count, first, level,
    block,
):  # fmt: skip
    """The frame part of :meth:`GameTask.finish_step` in one compiled pass, same results as
    its NumPy path. ``ring`` [K, B, P] uint8 (P = 80 * 80, a flat view of the frame ring),
    ``head`` [B] int64 each slot's newest position, ``log_head`` the newest step's log,
    ``age`` [B] int64 each slot's frames since its start (at most K-1; set to 0 for the
    finished slots), ``done_slots`` [D] int64 the finished slots in ascending order, whose new
    episodes' first frames are ``frames[start_rows[d]]`` (``frames`` [N, P] uint8,
    ``start_rows`` [D] int64), ``count`` / ``first`` / ``level`` the undo logs
    (:func:`_gather_stack`) and ``block`` (height, width) [pixels] their blocks. Writes
    ``final`` [D, K, P] (the finished stacks, read before the reset), the start frames at
    ``head`` and ``out`` [B, K, P] (every slot's stack, oldest first)."""
    stack, batch, size = ring.shape
    block_h, block_w = block[0], block[1]
    d = 0
    for b in range(batch):
        h = head[b]
        if d < done_slots.shape[0] and done_slots[d] == b:
            _gather_stack_compiled(
                final, d, ring, h, log_head, age[b], b, count, first, level, block_h, block_w
            )
            row = start_rows[d]
            for p in range(size):
                ring[h, b, p] = frames[row, p]
            age[b] = 0
            for k in range(stack):
                _copy_frame_compiled(out, b, k, ring, h, b)
            d += 1
        else:
            _gather_stack_compiled(
                out, b, ring, h, log_head, age[b], b, count, first, level, block_h, block_w
            )


_finish_compiled = _paint.jit(_finish_frames)


class GameTask:
    """B game eMDP slots stepped together, with their observation buffers.

    Args:
        game: a name from :data:`emdp_drive.games.GAMES` or a :class:`GamePort`.
        num_slots: B, the number of slots.
        demonstrations: a :class:`GameRecording`, a path to one, or None to record
            ``num_demos`` games of ``max_len`` steps with ``seed``.
        num_demos: games to record when ``demonstrations`` is None.
        max_len: length of each recorded game [steps].
        seed: seed of the recording and of every slot's start sampling.
        obs: ``"frames"`` (``[B, frame_stack, 80, 80]`` uint8) or ``"objects"`` (``[B, F]``
            float32).
        frame_stack: K, frames per observation.

    Attributes:
        sim: the :class:`~emdp_drive.core.StitchedSim` over B slots.
        single_observation_space / single_action_space: one slot's spaces, those of
            :class:`~emdp_drive.games.env.GameEnv`.
    """

    def __init__(
        self,
        game: str | GamePort,
        num_slots: int,
        demonstrations: GameRecording | str | os.PathLike[str] | None = None,
        *,
        num_demos: int = 10,
        max_len: int = 500,
        seed: int | None = 0,
        obs: str = "frames",
        frame_stack: int = 4,
        owner: str = "GameTask",
    ) -> None:
        self.game = make_game(game)
        if obs not in OBS_MODES:
            raise ConfigError(f"{owner}: 'obs' must be one of {OBS_MODES}, got {obs!r}")
        if int(frame_stack) < 1:
            raise ConfigError(f"{owner}: 'frame_stack' must be >= 1, got {frame_stack}")
        if int(num_slots) < 1:
            raise ConfigError(f"{owner}: 'num_envs' must be >= 1, got {num_slots}")
        record_seed = 0 if seed is None else int(seed)
        self.recording = load_recording(
            self.game, demonstrations, num_demos, max_len, record_seed, owner=owner
        )
        self.demos = self.recording.to_demonstrations()
        self.num_slots = int(num_slots)
        self.obs_mode = obs
        self.frame_stack = int(frame_stack)
        self.owner = owner
        self.single_observation_space = observation_space(
            self.game, self.demos, obs, self.frame_stack
        )
        self.memory_estimate = game_memory(
            self.demos, self.num_slots, obs, self.single_observation_space.shape
        )
        """:func:`game_memory` of this task by part [B], checked against the machine's memory
        before its slots were allocated."""
        require_memory(
            sum(self.memory_estimate.values()),
            f"{owner}: num_envs = {self.num_slots} with {obs} observations of shape "
            f"{self.single_observation_space.shape}",
            "use fewer envs, a smaller frame_stack or obs='objects'",
            parts=self.memory_estimate,
        )
        self.sim = make_sim(self.game, self.demos, num_slots=self.num_slots, seed=seed)
        self.single_action_space = spaces.Discrete(len(self.game.agent_actions))
        # the buffers this task owns and writes in place (only the one of the chosen mode)
        batch, stack = self.num_slots, self.frame_stack
        frames = obs == "frames"
        ring_shape = (stack, batch, FRAME_SIZE, FRAME_SIZE) if frames else (stack, 0, 0, 0)
        self._ring = np.zeros(ring_shape, np.uint8)
        # one canvas per ring position, drawing in place
        positions = range(stack) if frames else range(0)
        self._canvases = [Canvas(batch, FRAME_SIZE, out=self._ring[k]) for k in positions]
        slots = batch if frames else 0
        # [B] int64 each slot's newest ring position, and the frames drawn since its start
        # frame, at most K-1 (module docstring)
        self._head = np.full(slots, stack - 1, np.int64)
        self._age = np.zeros(slots, np.int64)
        # the undo logs of the last K steps (GamePort.draw_step), position _log_head the
        # newest: each slot's frame before the step is its frame after with a few blocks
        # repainted; count -1 where a step kept none (it drew the frame in full)
        self._log_head = stack - 1
        self._undo_count = np.full((stack, slots), -1, np.int64)
        self._undo_first = np.zeros((stack, slots, UNDO_ENTRIES + 1), np.int64)
        self._undo_level = np.zeros((stack, slots, UNDO_ENTRIES + 1), np.uint8)
        self._undo_block = tuple(int(side) for side in self.game.undo_block)
        width = self.single_observation_space.shape[0] if obs == "objects" else 0
        self._features = np.zeros((batch if width else 0, width), np.float32)
        # a slot's first frame depends only on its (episode, start step): the frames of the
        # starts drawn so far are kept, pair p = _pair_base[episode] + start, [P, 80, 80] uint8
        # (allocated zeroed, so pages of never-drawn pairs take no memory)
        lengths = self.demos.lengths
        self._pair_base = np.concatenate(([0], np.cumsum(lengths - 1)[:-1])).astype(np.int64)
        pairs = int(np.sum(lengths - 1))
        cached = frames and pairs * FRAME_SIZE * FRAME_SIZE <= START_CACHE_BYTES
        self._start_frames = np.zeros(
            (pairs if cached else 0, FRAME_SIZE, FRAME_SIZE) if frames else (0, 0, 0), np.uint8
        )
        self._start_known = np.zeros(pairs if cached else 0, bool)

    # -- actions -------------------------------------------------------------------------------

    def check_actions(self, actions: Any) -> np.ndarray:
        """``actions`` as ``[B]`` int64 agent action indices; :class:`ActionError` otherwise."""
        array = np.asarray(actions)
        count = len(self.game.agent_actions)
        if array.dtype.kind not in "iu" or array.shape != (self.num_slots,):
            raise ActionError(
                f"{self.owner}.step: actions must be [B]=({self.num_slots},) integers in "
                f"0..{count - 1} ({', '.join(self.game.agent_actions)}), got dtype {array.dtype}, "
                f"shape {array.shape}"
            )
        if array.min() < 0 or array.max() >= count:  # two reductions; the mask only to report
            env = int(np.flatnonzero((array < 0) | (array >= count))[0])
            raise ActionError(
                f"{self.owner}.step: env {env} has action {int(array[env])}, out of range "
                f"0..{count - 1} ({', '.join(self.game.agent_actions)})"
            )
        return array.astype(np.int64, copy=False)

    def expert_action(self) -> np.ndarray:
        """``[B]`` int64: the agent action equal to the demonstrator's next move in each slot
        (replaying it tracks the expert exactly)."""
        sim = self.sim
        demo = self.recording.demo_actions[sim.episode, sim.step_index]
        return self.game.demo_to_agent(np.maximum(demo, 0))

    # -- reset and step ------------------------------------------------------------------------

    def reset(
        self,
        mask: np.ndarray | None = None,
        *,
        episode: np.ndarray | int | None = None,
        start: np.ndarray | int | None = None,
    ) -> np.ndarray:
        """Start new episodes in the slots of ``mask`` [B] bool (all when None), at the pinned
        ``episode`` / ``start`` (broadcast over the reset slots) or drawn from rho_0; their
        observations restart from the start state (K copies of its frame). Returns the slots."""
        slots = self.sim.reset(mask, episode=episode, start=start)
        if slots.size:
            self._refresh(slots)
        return slots

    def step(self, actions: np.ndarray) -> Any:
        """Advance every slot by ``actions`` [B] int64 (already checked) and draw the new
        observations; returns the :class:`~emdp_drive.core.StepResult`. Does not reset."""
        result = self.sim.step(actions)
        sim = self.sim
        if self.obs_mode == "frames":
            log = self._log_head = (self._log_head + 1) % self.frame_stack
            count = self._undo_count[log]
            count.fill(-1)
            undo = (count, self._undo_first[log], self._undo_level[log])
            previous = result.transition.previous
            if not self.game.draw_step(self._ring, self._head, sim, previous, undo):
                count.fill(-1)
                self._draw_all()
            np.minimum(self._age + 1, self.frame_stack - 1, out=self._age)
        else:
            self._features[...] = observe(self.game, "objects", sim.responsive, sim.unresponsive)
        return result

    def _draw_all(self) -> None:
        """Draw every slot's frame of its current state in full at the ring position after its
        newest (straight into the ring when all slots are at the same position)."""
        sim, head = self.sim, self._head
        position = (int(head[0]) + 1) % self.frame_stack
        if np.all(head == head[0]):
            render_frames(self.game, sim.responsive, sim.unresponsive, self._canvases[position])
            head.fill(position)
            return
        frames = render_frames(self.game, sim.responsive, sim.unresponsive)
        head += 1
        head %= self.frame_stack
        self._ring[head, np.arange(self.num_slots)] = frames

    def newest_frames(self) -> np.ndarray:
        """``[B, 80, 80]`` uint8, a copy of every slot's newest frame (frames mode)."""
        return self._ring[self._head, np.arange(self._head.size)]

    def finish_step(self, done: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """After :meth:`step` (or :meth:`reset`): keep the last observations of the finished
        slots (``done`` [B] bool), start new episodes there and observe. Returns (the finished slots [D] int64,
        their last observations [D, ...], every slot's observation [B, ...] after the resets),
        all fresh copies."""
        done_slots = np.flatnonzero(done)
        if self.obs_mode != "frames":
            final = self.observe_slots(done_slots)
            if done_slots.size:
                self.reset(done)
            return done_slots, final, self.observe()
        ring = self._ring
        stack, batch = ring.shape[:2]
        if done_slots.size:
            self.sim.reset(done)
            frames, rows = self._start_rows(done_slots)
        else:
            frames, rows = self._start_frames, done_slots
        if _paint.AVAILABLE and _finish_compiled is not None:
            pixels = ring.shape[2] * ring.shape[3]
            final = np.empty((done_slots.size, stack) + ring.shape[2:], np.uint8)
            out = np.empty((batch, stack) + ring.shape[2:], np.uint8)
            _finish_compiled(
                ring.reshape(stack, batch, pixels),
                self._head,
                self._log_head,
                self._age,
                done_slots,
                frames.reshape(len(frames), pixels),
                rows,
                final.reshape(done_slots.size, stack, pixels),
                out.reshape(batch, stack, pixels),
                self._undo_count,
                self._undo_first,
                self._undo_level,
                self._undo_block,
            )
            return done_slots, final, out
        final = self.observe_slots(done_slots)
        if done_slots.size:
            ring[self._head[done_slots], done_slots] = frames[rows]
            self._age[done_slots] = 0
        return done_slots, final, self.observe()

    def _start_rows(self, slots: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The first frames of the just-reset ``slots`` [D] as (frames [N, 80, 80] uint8, rows
        [D] int64): slot ``slots[d]`` starts with ``frames[rows[d]]``. The frames are the start
        cache, where those of starts not seen before are drawn (and kept) first; without a
        cache, the D frames drawn now."""
        sim = self.sim
        if not self._start_known.size:
            unresponsive = {key: value[slots] for key, value in sim.unresponsive.items()}
            frames = render_frames(self.game, sim.responsive[slots], unresponsive)
            return frames, np.arange(len(slots))
        pairs = self._pair_base[sim.episode[slots]] + sim.start[slots]
        missing = ~self._start_known[pairs]
        if missing.any():
            new = slots[missing]
            unresponsive = {key: value[new] for key, value in sim.unresponsive.items()}
            self._start_frames[pairs[missing]] = render_frames(
                self.game, sim.responsive[new], unresponsive
            )
            self._start_known[pairs[missing]] = True
        return self._start_frames, pairs

    def _refresh(self, slots: np.ndarray) -> None:
        """Redraw the observation of ``slots`` [D] from their current (just reset) state."""
        if self.obs_mode == "frames":
            # a fresh stack: the start frame stands for all K (age 0), like push_frames
            frames, rows = self._start_rows(slots)
            if slots.size == self.num_slots:  # no slot has older frames: one position again
                self._head.fill(self._head[0])
            self._ring[self._head[slots], slots] = frames[rows]
            self._age[slots] = 0
        else:
            sim = self.sim
            unresponsive = {key: value[slots] for key, value in sim.unresponsive.items()}
            responsive = sim.responsive[slots]
            self._features[slots] = observe(self.game, "objects", responsive, unresponsive)

    # -- observations --------------------------------------------------------------------------

    def _gather_stacks(self, slots: np.ndarray | slice, count: int) -> np.ndarray:
        """A fresh ``[count, K, 80, 80]`` copy of the stacks of ``slots`` (``count`` of them),
        oldest frame first: the NumPy form of :func:`_gather_stack`, slots batched."""
        ring = self._ring
        stack = self.frame_stack
        size = ring.shape[2] * ring.shape[3]
        flat_ring = ring.reshape(stack, -1, size)
        out = np.empty((count, stack, size), np.uint8)
        rows = np.arange(ring.shape[1])[slots]
        position = self._head[rows]
        age = self._age[rows]
        out[:, stack - 1] = flat_ring[position, rows]
        block_h, block_w = self._undo_block
        block = (np.arange(block_h)[:, None] * ring.shape[3] + np.arange(block_w)).ravel()
        flat_out = out.reshape(-1)
        for behind in range(1, stack):
            k = stack - 1 - behind
            out[:, k] = out[:, k + 1]
            log = (self._log_head - behind + 1) % stack
            entries = self._undo_count[log, rows]
            live = behind <= age
            drawn = np.flatnonzero(live & (entries < 0))
            if drawn.size:  # that step drew the frame after in full: one position back
                position[drawn] = (position[drawn] - 1) % stack
                out[drawn, k] = flat_ring[position[drawn], rows[drawn]]
            for e in range(self._undo_first.shape[2] - 1, -1, -1):  # last entry first
                undone = np.flatnonzero(live & (e < entries))
                if undone.size:
                    top_left = self._undo_first[log, rows[undone], e]
                    start = (undone * stack + k) * size + top_left
                    level = self._undo_level[log, rows[undone], e]
                    flat_out[start[:, None] + block] = level[:, None]
        return out.reshape((count, stack) + ring.shape[2:])

    def observe(self) -> np.ndarray:
        """A fresh copy of every slot's observation: ``[B, K, 80, 80]`` uint8 (oldest frame
        first) or ``[B, F]`` float32."""
        if self.obs_mode == "frames":
            return self._gather_stacks(slice(None), self.num_slots)
        return self._features.copy()

    def observe_slots(self, slots: np.ndarray) -> np.ndarray:
        """A fresh copy of the observations of ``slots`` [D]: ``[D, K, 80, 80]`` or ``[D, F]``."""
        if self.obs_mode == "frames":
            return self._gather_stacks(slots, len(slots))
        return self._features[slots]

    def render(self, scale: int = 4) -> np.ndarray:
        """``[B, 80*scale, 80*scale, 3]`` uint8, each slot with the expert's player 1 in red."""
        sim = self.sim
        return expert_overlay(self.game, sim.responsive, sim.expert, sim.unresponsive, scale)


@dataclass(frozen=True, slots=True)
class GameStep(BatchStep):
    """One batched step with auto-reset; every array is a fresh copy the caller may keep.

    Attributes:
        observation: ``[B, ...]``; for finished slots the *first* observation of the next
            episode (a fresh stack of the expert's start frame).
        reward: ``[B]`` float64, Eq. 5's distance plus the port's terms.
        terminated: ``[B]`` bool, a termination term (App. D) fired.
        truncated: ``[B]`` bool, the demonstration ended (may be set with ``terminated``).
        final_observation: ``[D, ...]`` last observations of the D finished slots, slot order.
        done_slots: ``[D]`` int64 indices of the finished slots.
        terms: term name -> ``[B]`` value of each reward and termination term.
    """


def autoreset_step(task: GameTask, actions: Any) -> GameStep:
    """Check ``actions`` ([B] ints), step every slot, keep the finished slots' last
    observations, reset those slots by mask and return the observations after the reset."""
    result = task.step(task.check_actions(actions))
    done_slots, final, observation = task.finish_step(result.terminated | result.truncated)
    return GameStep(
        observation=observation,
        reward=result.reward,
        terminated=result.terminated,
        truncated=result.truncated,
        final_observation=final,
        done_slots=done_slots,
        terms={**result.reward_terms, **result.termination_terms},
    )
