"""The game-port interface: recordings of two-player games and the player-1 port contract.

A game port is a small deterministic NumPy re-implementation of an Atari game, batched over B
games. It plays full games between two scripted demonstrators (:meth:`GamePort.play`), which
gives state-only demonstrations of player 1 (the *responsive* part ``s_r``) next to everything
that cannot be simulated without the other player (the *unresponsive* part ``s_u``: player 2,
the ball, bricks...). In the eMDP (paper Sec. 4) only player 1 is simulated, by
:meth:`GamePort.step_responsive`, and the rest is replayed from the recording through the same
:class:`emdp_drive.core.StitchedSim` as the driving environment.
"""

from __future__ import annotations

import abc
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from .. import core
from .._atomic import atomic_savez
from ..errors import ConfigError, LogFormatError, where

if TYPE_CHECKING:
    from .render import Canvas

__all__ = [
    "FORMAT_VERSION",
    "FRAME_SIZE",
    "BallGame",
    "GameKernel",
    "GamePort",
    "GameRecording",
    "MissedBallTerm",
    "PlayTape",
    "map_demo_actions",
    "play_sizes",
]

FRAME_SIZE = 80
"""Side of the square grey observation frame [pixels] (paper App. L)."""

FORMAT_VERSION = 1
"""Version of the ``.npz`` layout written by :meth:`GameRecording.save`."""

_KIND = "emdp_drive.GameRecording"
_PREFIX = "unresponsive__"


@dataclass(frozen=True, slots=True)
class GameRecording(core.EpisodeArrays):
    """E recorded games of one port, padded to a common length T.

    Attributes:
        game: the port's name (``"pong"``).
        responsive: ``[E, T, R]`` float64, player 1's state at every step (the fields are
            ``GamePort.responsive_fields``); padding past ``lengths[e]`` repeats the last valid
            state (finite, never read).
        unresponsive: name -> ``[E, T, ...]`` the replayed objects (player 2, ball, bricks...),
            padded like ``responsive``.
        lengths: ``[E]`` int64, number of valid steps of each game (2 <= lengths <= T).
        demo_actions: ``[E, T-1]`` int64, the action player 1's demonstrator took from step t
            to t+1, as an index into ``GamePort.demo_actions``; -1 past ``lengths[e] - 1``.
        seed: the seed the games were played with.
    """

    game: str
    responsive: np.ndarray
    unresponsive: dict[str, np.ndarray]
    lengths: np.ndarray
    demo_actions: np.ndarray
    seed: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "responsive", np.asarray(self.responsive, np.float64))
        object.__setattr__(self, "lengths", np.asarray(self.lengths, np.int64))
        object.__setattr__(self, "demo_actions", np.asarray(self.demo_actions, np.int64))
        object.__setattr__(
            self,
            "unresponsive",
            {str(k): np.asarray(v) for k, v in dict(self.unresponsive).items()},
        )
        object.__setattr__(self, "seed", int(self.seed))
        self.validate()

    def validate(self, source: str | None = None) -> None:
        """Raise :class:`LogFormatError` naming ``source`` and the field when inconsistent."""
        if self.responsive.ndim != 3 or 0 in self.responsive.shape[:2]:
            raise LogFormatError(
                f"{where(source, 'responsive')}must have shape [E, T, R] with E, T >= 1, got "
                f"{self.responsive.shape}; re-record the games"
            )
        num_episodes, max_len = self.responsive.shape[:2]
        if not np.all(np.isfinite(self.responsive)):
            raise LogFormatError(
                f"{where(source, 'responsive')}holds NaN or inf; padding must be finite"
            )
        if self.lengths.shape != (num_episodes,):
            raise LogFormatError(
                f"{where(source, 'lengths')}must have shape [E]=({num_episodes},), got "
                f"{self.lengths.shape}"
            )
        if np.any(self.lengths < 2) or np.any(self.lengths > max_len):
            raise LogFormatError(
                f"{where(source, 'lengths')}every game needs 2 <= length <= T={max_len}, got "
                f"{self.lengths.min()}..{self.lengths.max()}"
            )
        if self.demo_actions.shape != (num_episodes, max_len - 1):
            raise LogFormatError(
                f"{where(source, 'demo_actions')}must have shape [E, T-1]=({num_episodes}, "
                f"{max_len - 1}), got {self.demo_actions.shape}"
            )
        if not self.unresponsive:
            raise LogFormatError(f"{where(source, 'unresponsive')}is empty; a game replays objects")
        for name, array in self.unresponsive.items():
            if array.shape[:2] != (num_episodes, max_len):
                raise LogFormatError(
                    f"{where(source, 'unresponsive.' + name)}must have leading axes [E, T]="
                    f"({num_episodes}, {max_len}), got {array.shape}"
                )
            if array.dtype.kind == "f" and not np.all(np.isfinite(array)):
                raise LogFormatError(f"{where(source, 'unresponsive.' + name)}holds NaN or inf")

    def to_demonstrations(self) -> core.Demonstrations:
        """The recording as eMDP demonstrations: player 1 responsive, the rest replayed."""
        return core.Demonstrations(
            responsive=self.responsive, lengths=self.lengths, unresponsive=self.unresponsive
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the recording to ``path`` (``.npz``) atomically (temp file, then rename)."""
        arrays: dict[str, Any] = {
            "format_version": np.int64(FORMAT_VERSION),
            "kind": np.array(_KIND),
            "game": np.array(self.game),
            "seed": np.int64(self.seed),
            "responsive": self.responsive,
            "lengths": self.lengths,
            "demo_actions": self.demo_actions,
        }
        for name, array in self.unresponsive.items():
            arrays[_PREFIX + name] = array
        return atomic_savez(Path(path), arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> GameRecording:
        """Read a recording written by :meth:`save`; :class:`LogFormatError` names the file,
        the field and a fix when the file is not one."""
        path = Path(path)
        name = str(path)
        if not path.exists():
            raise LogFormatError(
                f"{name}: no such file; record one with emdp_drive.games.record_demonstrations(...)"
                ".save(path) or check the path"
            )
        try:
            npz = np.load(path, allow_pickle=False)
        except Exception as exc:  # zip/pickle errors: not an npz at all
            raise LogFormatError(
                f"{name}: not a readable .npz game recording ({type(exc).__name__}: {exc}); "
                "re-record it"
            ) from None
        with npz:
            keys = set(npz.files)
            if "format_version" not in keys:
                raise LogFormatError(
                    f"{where(name, 'format_version')}missing; this .npz was not written by "
                    "GameRecording.save"
                )
            try:
                version = int(npz["format_version"])
                kind = str(npz["kind"]) if "kind" in keys else ""
            except (ValueError, TypeError) as exc:
                raise LogFormatError(f"{where(name, 'format_version')}unreadable ({exc})") from None
            if kind != _KIND:
                raise LogFormatError(
                    f"{where(name, 'kind')}is {kind!r}, expected {_KIND!r}; this file is not a game "
                    "recording (driving logs load with emdp_drive.load_log)"
                )
            if version != FORMAT_VERSION:
                raise LogFormatError(
                    f"{where(name, 'format_version')}is {version}, this emdp_drive reads version "
                    f"{FORMAT_VERSION}; re-record the games or upgrade emdp_drive"
                )
            for key in ("game", "seed", "responsive", "lengths", "demo_actions"):
                if key not in keys:
                    raise LogFormatError(
                        f"{where(name, key)}missing from the game recording; re-record it"
                    )
            unresponsive = {
                k[len(_PREFIX) :]: npz[k] for k in sorted(keys) if k.startswith(_PREFIX)
            }
            for key, dtype_kind in (
                ("responsive", "fiu"),
                ("lengths", "iu"),
                ("demo_actions", "iu"),
            ):
                if npz[key].dtype.kind not in dtype_kind:
                    raise LogFormatError(
                        f"{where(name, key)}has dtype {npz[key].dtype}, expected a numeric array; "
                        "re-record it"
                    )
            try:
                recording = cls(
                    game=str(npz["game"]),
                    responsive=npz["responsive"],
                    unresponsive=unresponsive,
                    lengths=npz["lengths"],
                    demo_actions=npz["demo_actions"],
                    seed=int(npz["seed"]),
                )
            except LogFormatError as exc:
                raise LogFormatError(f"{name}: {exc}") from None
            except (KeyError, ValueError, TypeError) as exc:
                raise LogFormatError(
                    f"{name}: corrupt game recording ({type(exc).__name__}: {exc}); re-record it"
                ) from None
        return recording


def play_sizes(port: str, num_games: int, max_len: int) -> tuple[int, int]:
    """``(num_games, max_len)`` as ints for ``port``'s :meth:`GamePort.play`; :class:`ConfigError`
    unless there is a game of at least two steps."""
    if int(num_games) < 1 or int(max_len) < 2:
        raise ConfigError(f"{port}.play: need num_games >= 1 and max_len >= 2")
    return int(num_games), int(max_len)


def map_demo_actions(table: np.ndarray, demo_action: np.ndarray) -> np.ndarray:
    """``table[demo_action]`` (int64, same shape) where ``demo_action`` >= 0; the padding -1
    stays -1."""
    demo_action = np.asarray(demo_action, np.int64)
    return np.where(demo_action >= 0, table[np.maximum(demo_action, 0)], -1)


class PlayTape:
    """The padded arrays a scripted :meth:`GamePort.play` loop fills, one step at a time.

    ``PlayTape(max_len, responsive=p1, ball=ball, ...)`` allocates one ``[E, T, ...]`` array
    per object (shape and dtype of its start value ``[E, ...]``) and writes the start at step
    0. Games that are over hold their last state: :meth:`hold` keeps it, and the steps after
    the last one written repeat it.

    Attributes:
        arrays: name -> ``[E, T, ...]`` the recorded objects, in the order given.
        demo_actions: ``[E, T-1]`` int64 the demonstrator's actions, -1 once a game is over.
        lengths: ``[E]`` int64 valid steps per game (T until a game ends).
        running: ``[E]`` bool, the games not over yet.
        written: the last step written.
    """

    def __init__(self, max_len: int, **start: np.ndarray) -> None:
        batch = len(next(iter(start.values())))
        self.arrays = {
            name: np.zeros((batch, max_len) + np.shape(value)[1:], np.asarray(value).dtype)
            for name, value in start.items()
        }
        self.demo_actions = np.full((batch, max_len - 1), -1, np.int64)
        self.lengths = np.full(batch, max_len, np.int64)
        self.running = np.ones(batch, bool)
        self.written = 0
        for name, value in start.items():
            self.arrays[name][:, 0] = value

    def hold(self, new: np.ndarray, old: np.ndarray | bool) -> np.ndarray:
        """``new`` ``[E, ...]`` for the running games, ``old`` (their last state) for the rest."""
        return np.where(self.running.reshape((-1,) + (1,) * (np.ndim(new) - 1)), new, old)

    def step(self, t: int, actions: np.ndarray, ended: np.ndarray, *values: np.ndarray) -> bool:
        """Record the step t -> t+1: the running games' demonstrator ``actions`` [E], ``ended``
        [E] bool, the games this step ended (their length is t+2; games already over are
        ignored), and the objects after it, in the order the tape was made with (written at
        t+1). Returns True when no game runs any more (a loop may stop: :meth:`recording`
        repeats the last state)."""
        self.demo_actions[self.running, t] = np.asarray(actions)[self.running]
        for array, value in zip(self.arrays.values(), values, strict=True):
            array[:, t + 1] = value
        self.written = t + 1
        ended = self.running & ended
        self.lengths[ended] = t + 2
        self.running &= ~ended
        return not self.running.any()

    def recording(self, game: str, seed: int, responsive: str = "responsive") -> GameRecording:
        """The :class:`GameRecording`: player 1 is the object named ``responsive``, every other
        object is replayed."""
        for array in self.arrays.values():  # the steps after the last one written
            array[:, self.written + 1 :] = array[:, self.written, None]
        unresponsive = {name: a for name, a in self.arrays.items() if name != responsive}
        return GameRecording(
            game=game,
            responsive=self.arrays[responsive],
            unresponsive=unresponsive,
            lengths=self.lengths,
            demo_actions=self.demo_actions,
            seed=int(seed),
        )


class GameKernel:
    """Adapter from a :class:`GamePort` to the :class:`emdp_drive.core.Kernel` protocol."""

    def __init__(self, port: GamePort) -> None:
        self.port = port

    def step(
        self, responsive: np.ndarray, unresponsive: Mapping[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """``s_r[t+1]`` [B, R] = ``port.step_responsive(s_r[t], s_u[t], action [B] int64)``."""
        action = np.asarray(action, np.int64).reshape(-1)
        return self.port.step_responsive(responsive, dict(unresponsive), action)


class GamePort(abc.ABC):
    """One game: mechanics, scripted demonstrators, the player-1 kernel and the renderer.

    Class attributes (every port defines them):
        name: registry name, e.g. ``"pong"``.
        agent_actions: meanings of the eMDP agent's discrete actions (the paper's sets).
        demo_actions: meanings of the demonstrator's original (smaller) action set.
        responsive_fields: names of the R components of player 1's state.
        distance_weights: ``[R]`` weights of Eq. 5's distance (:class:`core.LogDistance`).
    """

    name: ClassVar[str]
    agent_actions: ClassVar[tuple[str, ...]]
    demo_actions: ClassVar[tuple[str, ...]]
    responsive_fields: ClassVar[tuple[str, ...]]
    distance_weights: ClassVar[tuple[float, ...]]

    @abc.abstractmethod
    def play(self, num_games: int, max_len: int, seed: int) -> GameRecording:
        """Play ``num_games`` full two-player games of at most ``max_len`` steps between the
        scripted demonstrators, all batched, with one ``np.random.Generator`` from ``seed``."""

    @abc.abstractmethod
    def step_responsive(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """Player 1's kernel: ``[B, R]`` state at t, the replayed state at t (name ->
        ``[B, ...]``) and the agent's action ``[B]`` int64 -> ``[B, R]`` at t+1. It is the motion
        rule :meth:`play` uses for player 1. Must not modify its inputs."""

    @abc.abstractmethod
    def demo_to_agent(self, demo_action: np.ndarray) -> np.ndarray:
        """Map demonstrator action indices (any shape, int) to the agent action with exactly
        the same effect (same shape, int64)."""

    @abc.abstractmethod
    def draw(
        self, canvas: Canvas, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> None:
        """Draw the stitched state (``[B, R]`` + name -> ``[B, ...]``) into ``canvas`` (B frames)."""

    @abc.abstractmethod
    def object_features(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> np.ndarray:
        """``[B, F]`` float32 object-state observation, each feature roughly in [-1, 1]."""

    undo_block: ClassVar[tuple[int, int]] = (1, 1)
    """(height, width) [pixels] of the blocks a :meth:`draw_step` undo log names."""

    def draw_step(
        self,
        ring: np.ndarray,
        head: np.ndarray,
        sim: core.StitchedSim,
        previous: np.ndarray,
        undo: tuple[np.ndarray, np.ndarray, np.ndarray],
    ) -> bool:
        """Optionally draw the frames after one step of every slot of ``sim`` (a
        ``sim.step(action)`` without ``active``; player 1 was ``previous`` [B, R] before it)
        incrementally. ``ring`` [K, B, 80, 80] uint8 holds slot ``b``'s frame of the state
        before the step, as :meth:`draw` gives it, at ``ring[head[b], b]`` (``head`` [B]
        int64). The port repaints that frame in place into the frame after the step, or, for a
        slot it draws in full, sets ``head[b]`` to ``(head[b] + 1) % K`` and draws it there
        (leaving the frame before as it was). Either way ``ring[head[b], b]`` must then equal
        :meth:`draw` of the state after the step. Returns False (the default), having written
        nothing, when not done; the caller then draws every frame in full.

        ``undo`` = (count [B] int64, first [B, M] int64, level [B, M] uint8) is the undo log
        to fill for the slots repainted in place: slot ``b``'s frame before the step is its
        frame after with the ``undo_block``-sized blocks whose top-left flat pixel index
        (``y * 80 + x``) is ``first[b, i]`` painted ``level[b, i]``, for ``i = count[b] - 1``
        down to 0. At most M - 1 entries count (a port may write entry M - 1 as scratch);
        ``count[b] = -1`` (how the caller hands it over, and required for a slot drawn in
        full) says there is no log for the slot."""
        return False

    def reward_terms(self) -> list:
        """Extra shaping terms (App. C) that follow :class:`core.RewardTerm`."""
        return []

    def termination_terms(self) -> list:
        """Extra termination terms (App. D) that follow :class:`core.TerminationTerm`."""
        return []

    def points(self, transition: core.Transition) -> np.ndarray | None:
        """``[B]`` float64 the game's own points player 1 earned in ``transition`` (a behaviour
        metric beside the eMDP return, never a reward), or None for a game without a score.
        By default the rise of a responsive ``"score"`` component (Assault's and Carnival's
        hits, Boxing's landed punches); Pong and Breakout count the balls met."""
        if "score" not in self.responsive_fields:
            return None
        column = self.responsive_fields.index("score")
        return np.asarray(
            transition.responsive[:, column] - transition.previous[:, column], np.float64
        )

    def kernel(self) -> core.Kernel:
        """This port's player-1 kernel as a :class:`core.Kernel`."""
        return GameKernel(self)

    def expert_layer(
        self,
        agent: np.ndarray,
        expert: np.ndarray,
        unresponsive: dict[str, np.ndarray],
    ) -> np.ndarray:
        """``[B, 80, 80]`` uint8 brightness of the expert's player 1 for the red overlay of
        ``render()`` (0 where it is absent).

        The default draws the frame twice, with the agent's and with the expert's player 1, and
        keeps the expert frame where the two differ; ports override it to draw player 1 alone.
        """
        from .render import Canvas

        agent_canvas = Canvas(len(agent))
        expert_canvas = Canvas(len(agent))
        self.draw(agent_canvas, agent, unresponsive)
        self.draw(expert_canvas, expert, unresponsive)
        differs = expert_canvas.pixels != agent_canvas.pixels
        return np.where(differs, expert_canvas.pixels, 0).astype(np.uint8)

    # -- helpers for subclasses ----------------------------------------------------------------

    def check_agent_action(self, action: np.ndarray) -> np.ndarray:
        """``action`` as ``[B]`` int64; :class:`ConfigError` when out of range (kernels call it)."""
        action = np.asarray(action)
        if action.dtype.kind not in "iu":
            raise ConfigError(
                f"{type(self).__name__}.step_responsive: 'action' must be integer indices, got "
                f"dtype {action.dtype}"
            )
        action = action.astype(np.int64, copy=False).reshape(-1)
        if action.size and (action.min() < 0 or action.max() >= len(self.agent_actions)):
            raise ConfigError(
                f"{type(self).__name__}.step_responsive: actions must be in 0.."
                f"{len(self.agent_actions) - 1} ({', '.join(self.agent_actions)})"
            )
        return action

    def check_demo_action(self, demo_action: np.ndarray, padding: bool = False) -> np.ndarray:
        """``demo_action`` (any shape) as int64 demonstrator action indices; :class:`ConfigError`
        naming them when one is out of range (-1, the padding, is allowed where ``padding``)."""
        demo_action = np.asarray(demo_action, np.int64)
        lowest = -1 if padding else 0
        if np.any(demo_action < lowest) or np.any(demo_action >= len(self.demo_actions)):
            raise ConfigError(
                f"{type(self).__name__}.demo_to_agent: demonstrator actions are 0.."
                f"{len(self.demo_actions) - 1} ({', '.join(self.demo_actions)})"
                + (" or -1 (padding)" if padding else "")
            )
        return demo_action


def balls_met(transition: core.Transition, hit_field: str, missed: Any) -> np.ndarray:
    """``[B]`` float64 1.0 where the replayed ball bounced off the expert's player 1
    (``unresponsive[hit_field]``) and ``missed`` (the port's missed-ball term) says the agent's
    player was there too: the points of a ball game whose ball is replayed."""
    hit = np.asarray(transition.unresponsive[hit_field], bool)
    return (hit & ~np.asarray(missed(transition), bool)).astype(np.float64)


@dataclass(frozen=True, slots=True)
class MissedBallTerm:
    """App. D termination of a :class:`BallGame`: the replayed ball bounced off the expert's
    player 1 (``unresponsive[hit_field]``) where the agent's player 1 does not cover it (the
    agent would have missed it). ``[B]`` bool.

    A port subclasses it with its geometry (class attributes): along the ball's coordinate
    ``axis`` (``unresponsive["ball"][:, axis]``, the ball ``size`` long) the agent's player 1
    spans ``[p, p + reach)`` from ``p = responsive[:, 0]`` [the port's units].
    """

    name: str = "missed_ball"
    axis: ClassVar[int]
    size: ClassVar[float]
    reach: ClassVar[float]
    hit_field: ClassVar[str]

    def __call__(self, transition: core.Transition) -> np.ndarray:
        ball = transition.unresponsive["ball"][:, self.axis]
        player = transition.responsive[:, 0]
        covered = (ball + self.size > player) & (ball < player + self.reach)
        return np.asarray(transition.unresponsive[self.hit_field], bool) & ~covered


class BallGame(GamePort):
    """A port whose replayed ball bounces off player 1 (Pong, Breakout): the missed-ball
    termination on offer (App. D) and the balls met as the game's points.

    Args:
        terminate_on_miss: offer the port's ``missed_ball`` term (a :class:`MissedBallTerm`).
    """

    missed_ball: ClassVar[type[MissedBallTerm]]

    def __init__(self, terminate_on_miss: bool = True) -> None:
        self.terminate_on_miss = bool(terminate_on_miss)

    def termination_terms(self) -> list:
        return [self.missed_ball()] if self.terminate_on_miss else []

    def points(self, transition: core.Transition) -> np.ndarray:
        """``[B]`` the balls met: 1.0 where the ball came off the expert's player 1 and the
        agent's covered it."""
        missed = self.missed_ball()
        return balls_met(transition, missed.hit_field, missed)
