"""The gymnasium environment of a game eMDP, and the batched observation functions behind it.

:class:`GameEnv` is one slot (B=1) of :class:`emdp_drive.core.StitchedSim`: player 1 follows the
agent's discrete actions through the port's kernel, everything else is replayed from the
recorded games, the reward is Eq. 5's ``-||W (s_r - s_r,e)||`` plus the port's terms, and an
episode is truncated at its demonstration's last step (terminated early by a port's App. D
term). The observation functions take ``[B, ...]`` arrays so a vectorised env can reuse them.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from .. import core
from ..errors import ActionError, ConfigError
from . import make_game
from .base import FRAME_SIZE, GamePort, GameRecording
from .render import Canvas, overlay_rgb, upscale

__all__ = [
    "OBS_MODES",
    "GameEnv",
    "expert_overlay",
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


def _as_action(action: Any, num_actions: int, names: tuple[str, ...]) -> int:
    array = np.asarray(action)
    meaning = ", ".join(f"{i}={n}" for i, n in enumerate(names))
    if isinstance(action, (bool, np.bool_)) or array.dtype.kind not in "iu" or array.size != 1:
        raise ActionError(
            f"GameEnv.step: action must be one integer in 0..{num_actions - 1} ({meaning}), got "
            f"{action!r} (dtype {array.dtype}, shape {array.shape})"
        )
    value = int(array.reshape(()))
    if not 0 <= value < num_actions:
        raise ActionError(
            f"GameEnv.step: action {value} out of range 0..{num_actions - 1} ({meaning})"
        )
    return value


class GameEnv(gymnasium.Env):
    """A game's eMDP as a gymnasium environment (paper Sec. 4 and 6).

    Args:
        game: a name from :data:`emdp_drive.games.GAMES` or a :class:`GamePort`.
        demonstrations: a :class:`GameRecording`, a path to one saved with ``.save``, or None
            to record ``num_demos`` games of ``max_len`` steps with ``game.play(..., seed)``.
        num_demos: number of games to record when ``demonstrations`` is None (paper: 10).
        max_len: length of each recorded game [steps] (paper: 500).
        seed: seed of the recording and of the first reset's start sampling.
        obs: ``"frames"`` (``[frame_stack, 80, 80]`` uint8 grey frames, App. L) or
            ``"objects"`` (``[F]`` float32 object state).
        frame_stack: frames per observation (paper: 4).
        render_mode: None or ``"rgb_array"``.
        render_scale: integer upscaling of ``render()``'s 80×80 frame.

    ``info`` holds every reward and termination term by name, ``expert`` (the expert's player-1
    state ``[R]`` at the current step), ``step`` (the demonstration step), ``episode`` and
    ``start``. ``reset(options={"episode": i, "start": t})`` pins the start instead of
    sampling it uniformly.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(
        self,
        game: str | GamePort,
        demonstrations: GameRecording | str | os.PathLike[str] | None = None,
        *,
        num_demos: int = 10,
        max_len: int = 500,
        seed: int = 0,
        obs: str = "frames",
        frame_stack: int = 4,
        render_mode: str | None = None,
        render_scale: int = 4,
    ) -> None:
        self.game = make_game(game)
        if obs not in OBS_MODES:
            raise ConfigError(f"GameEnv: 'obs' must be one of {OBS_MODES}, got {obs!r}")
        if int(frame_stack) < 1:
            raise ConfigError(f"GameEnv: 'frame_stack' must be >= 1, got {frame_stack}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ConfigError(
                f"GameEnv: 'render_mode' must be None or 'rgb_array', got {render_mode!r}"
            )
        if int(render_scale) < 1:
            raise ConfigError(f"GameEnv: 'render_scale' must be >= 1, got {render_scale}")
        recording = load_recording(self.game, demonstrations, num_demos, max_len, seed)
        self.recording = recording
        self.demos = recording.to_demonstrations()
        self.obs_mode = obs
        self.frame_stack = int(frame_stack)
        self.render_mode = render_mode
        self.render_scale = int(render_scale)
        self._seed = int(seed)
        self.action_space = spaces.Discrete(len(self.game.agent_actions))
        self._canvas = Canvas(1, FRAME_SIZE)
        self._stack = np.zeros((1, self.frame_stack, FRAME_SIZE, FRAME_SIZE), np.uint8)
        self.observation_space = observation_space(self.game, self.demos, obs, self.frame_stack)
        self.sim = self._make_sim(self._seed)

    def _make_sim(self, seed: int) -> core.StitchedSim:
        return make_sim(self.game, self.demos, num_slots=1, seed=seed)

    def _observation(self, fresh: bool) -> np.ndarray:
        fresh_mask = np.array([fresh])
        obs = observe(
            self.game,
            self.obs_mode,
            self.sim.responsive,
            self.sim.unresponsive,
            self._stack,
            fresh_mask,
            self._canvas,
        )
        return obs[0].copy()

    def _info(self) -> dict[str, Any]:
        sim = self.sim
        return {
            "expert": sim.expert[0].copy(),
            "step": int(sim.step_index[0]),
            "demo_episode": int(sim.episode[0]),
            "start": int(sim.start[0]),
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self.sim = self._make_sim(int(seed))
        pins = core.reset_pins(options, "GameEnv")
        if pins:
            self.sim.reset(episode=pins.get("episode"), start=pins.get("start"))
        else:
            self.sim.reset()
        info = self._info()
        info["reward_terms"] = {term.name: 0.0 for term in self.sim.reward_terms}
        info["termination_terms"] = {term.name: False for term in self.sim.termination_terms}
        return self._observation(fresh=True), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        index = _as_action(action, int(self.action_space.n), self.game.agent_actions)
        result = self.sim.step(np.array([index], np.int64))
        info = self._info()
        # the layout of EgoReplayEnv: every term by name in two dicts
        info["reward_terms"] = {name: float(v[0]) for name, v in result.reward_terms.items()}
        info["termination_terms"] = {
            name: bool(flag[0]) for name, flag in result.termination_terms.items()
        }
        obs = self._observation(fresh=False)
        return (
            obs,
            float(result.reward[0]),
            bool(result.terminated[0]),
            bool(result.truncated[0]),
            info,
        )

    def render(self) -> np.ndarray | None:
        """``[80*k, 80*k, 3]`` uint8 with the expert's player 1 in faint red (``rgb_array``)."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "GameEnv.render: no render_mode was set; pass render_mode='rgb_array'"
            )
            return None
        frame = expert_overlay(
            self.game,
            self.sim.responsive,
            self.sim.expert,
            self.sim.unresponsive,
            scale=self.render_scale,
        )
        return frame[0]
