"""The gymnasium environment of a game eMDP: :class:`GameEnv`, a thin adapter over one slot (B=1)
of the batched :class:`~emdp_drive.games.task.GameTask`.

Player 1 follows the agent's discrete actions through the port's kernel, everything else is
replayed from the recorded games, the reward is Eq. 5's ``-||W (s_r - s_r,e)||`` plus the port's
terms, and an episode is truncated at its demonstration's last step (terminated early by a
port's App. D term). The task does the work, as :class:`~emdp_drive.envs.task.DrivingTask` does for
:class:`~emdp_drive.envs.gym_env.EgoReplayEnv`, so the single and the batched envs step the same numbers.
The batched observation functions (:func:`render_frames`, :func:`observe`...) live in
:mod:`emdp_drive.games.task` and are re-exported here.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar

import gymnasium
import numpy as np

from .. import core
from ..errors import ActionError, ConfigError
from .base import GamePort, GameRecording
from .task import (
    OBS_MODES,
    GameTask,
    check_render_mode,
    expert_overlay,
    load_recording,
    make_sim,
    observation_space,
    observe,
    push_frames,
    render_frames,
)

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


def _as_action(action: Any, num_actions: int, names: tuple[str, ...]) -> int:
    """``action`` (one Python or NumPy integer, or a size-1 integer array) as an index in
    ``0..num_actions-1``; :class:`ActionError` naming the actions otherwise."""
    if type(action) is int or isinstance(action, np.integer):  # the usual case: no array
        value = int(action)
    else:
        array = np.asarray(action)
        if isinstance(action, (bool, np.bool_)) or array.dtype.kind not in "iu" or array.size != 1:
            raise ActionError(
                f"GameEnv.step: action must be one integer in 0..{num_actions - 1} "
                f"({_meanings(names)}), got {action!r} (dtype {array.dtype}, shape {array.shape})"
            )
        value = int(array.reshape(()))
    if not 0 <= value < num_actions:
        raise ActionError(
            f"GameEnv.step: action {value} out of range 0..{num_actions - 1} ({_meanings(names)})"
        )
    return value


def _meanings(names: tuple[str, ...]) -> str:
    return ", ".join(f"{i}={n}" for i, n in enumerate(names))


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

    ``info`` holds ``reward_terms`` and ``termination_terms`` (term name -> value, the layout of
    :class:`~emdp_drive.envs.gym_env.EgoReplayEnv`), ``expert`` (the expert's player-1 state ``[R]`` at
    the current step), ``step`` (the demonstration step), ``demo_episode`` and ``start``.
    ``reset(options={"episode": i, "start": t})`` pins the start instead of sampling it
    uniformly (:func:`emdp_drive.core.reset_pins`: other keys are an error).

    Attributes:
        task: the one-slot :class:`~emdp_drive.games.task.GameTask` that does the work.
        game, recording, demos: the port, its recorded games and their
            :class:`~emdp_drive.core.Demonstrations`.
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
        self.render_mode = check_render_mode(render_mode, "GameEnv")
        if int(render_scale) < 1:
            raise ConfigError(f"GameEnv: 'render_scale' must be >= 1, got {render_scale}")
        self.task = GameTask(
            game,
            1,
            demonstrations,
            num_demos=num_demos,
            max_len=max_len,
            seed=int(seed),
            obs=obs,
            frame_stack=frame_stack,
            owner="GameEnv",
        )
        self.game = self.task.game
        self.recording = self.task.recording
        self.demos = self.task.demos
        self.obs_mode = self.task.obs_mode
        self.frame_stack = self.task.frame_stack
        self.render_scale = int(render_scale)
        self.action_space = self.task.single_action_space
        self.observation_space = self.task.single_observation_space
        self._reward_names = [term.name for term in self.task.sim.reward_terms]
        self._termination_names = [term.name for term in self.task.sim.termination_terms]
        self._no_reset = np.zeros(1, bool)

    @property
    def sim(self) -> core.StitchedSim:
        """The underlying one-slot stitched simulation."""
        return self.task.sim

    def _observe(self) -> np.ndarray:
        """The slot's observation, a fresh array: the batched envs' finish pass with no slot
        finished (compiled where numba is; a single env's caller resets it itself), not
        ``task.observe()``, the NumPy gather the tests hold it to."""
        _, _, observation = self.task.finish_step(self._no_reset)
        return observation[0]

    def _info(
        self, reward_terms: dict[str, float], termination_terms: dict[str, bool]
    ) -> dict[str, Any]:
        sim = self.task.sim
        return {
            "reward_terms": reward_terms,
            "termination_terms": termination_terms,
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
            self.task.sim.reseed(int(seed))
        pins = core.reset_pins(options, "GameEnv")
        self.task.reset(None, **pins)
        info = self._info(
            {name: 0.0 for name in self._reward_names},
            {name: False for name in self._termination_names},
        )
        return self._observe(), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        index = _as_action(action, int(self.action_space.n), self.game.agent_actions)
        result = self.task.step(np.array([index], np.int64))
        info = self._info(
            {name: float(value[0]) for name, value in result.reward_terms.items()},
            {name: bool(flag[0]) for name, flag in result.termination_terms.items()},
        )
        points = self.game.points(result.transition)
        if points is not None:  # the game's own score (GamePort.points), for the record
            info["points"] = float(points[0])
        return (
            self._observe(),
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
        return self.task.render(self.render_scale)[0]
