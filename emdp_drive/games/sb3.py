"""Batched game eMDPs as a Stable-Baselines3 ``VecEnv``: the one games module that imports SB3.

:class:`GameVecEnv` is an SB3 adapter over one :class:`~emdp_drive.games.task.GameTask`, stepped
in one call by :func:`~emdp_drive.games.task.autoreset_step`; it shares seeding, attributes
and per-env methods with the driving one through :class:`~emdp_drive._sb3_base.BatchedVecEnv`.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Unpack

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from .._sb3_base import BatchedVecEnv
from ..errors import ConfigError
from .base import GamePort, GameRecording
from .task import GameTask, TaskOptions, autoreset_step, check_render_mode, check_task_options

__all__ = ["GameVecEnv"]


class GameVecEnv(BatchedVecEnv):
    """``num_envs`` eMDPs of one game as a Stable-Baselines3 ``VecEnv``, stepped in one call.

    Args:
        game: a name from :data:`emdp_drive.games.GAMES` or a :class:`GamePort`.
        num_envs: B.
        demonstrations: a :class:`GameRecording`, a path, or None to record ``num_demos`` games
            of ``max_len`` steps with ``seed`` (as :class:`~emdp_drive.games.env.GameEnv`).
        seed: seed of the recording and of the start sampling; ``seed(s)`` then ``reset()``
            restarts the start sampling from ``s`` (SB3's rule: seeds are used once).
        obs: ``"frames"`` (``[B, 4, 80, 80]`` uint8, the space of ``GameEnv`` so ``CnnPolicy``
            and ``PaperCNN`` accept it) or ``"objects"`` (``[B, F]`` float32).
        frame_stack: frames per observation.
        render_mode: None or ``"rgb_array"`` (``get_images`` gives each env's overlay frame).
        render_scale: upscaling of those frames.
        info_terms: also put every reward/termination term into each env's info dict (a Python
            dict per env per step: leave off for speed).

    ``num_demos``, ``max_len``, ``seed``, ``obs`` and ``frame_stack`` (the
    :class:`~emdp_drive.games.task.TaskOptions`) go to the task as given, with its defaults.

    The SB3 contract, as in ``DummyVecEnv``: ``dones = terminated | truncated``; for a finished
    env ``infos[i]["terminal_observation"]`` is the last observation of the finished episode
    (the final stack), the returned observation is the first of the next, and
    ``infos[i]["TimeLimit.truncated"] = truncated and not terminated``.
    """

    def __init__(
        self,
        game: str | GamePort,
        num_envs: int,
        demonstrations: GameRecording | str | os.PathLike[str] | None = None,
        *,
        render_mode: str | None = None,
        render_scale: int = 4,
        info_terms: bool = False,
        **options: Unpack[TaskOptions],
    ) -> None:
        check_task_options(options, "GameVecEnv")
        self._render = check_render_mode(render_mode, "GameVecEnv")
        self.task = GameTask(game, num_envs, demonstrations, owner="GameVecEnv", **options)
        self.render_scale = int(render_scale)
        self.info_terms = bool(info_terms)
        super().__init__(
            self.task.num_slots, self.task.single_observation_space, self.task.single_action_space
        )
        self.render_mode = render_mode
        self._actions: np.ndarray | None = None

    # -- the VecEnv contract ------------------------------------------------------------------

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise ConfigError("GameVecEnv.step_wait: call step_async (or step) first")
        actions, self._actions = self._actions, None
        result = autoreset_step(self.task, actions)
        dones = result.terminated | result.truncated
        done_slots = result.done_slots
        time_limit = result.truncated[done_slots] & ~result.terminated[done_slots]
        infos = self.step_infos(result.terms, done_slots, result.final_observation, time_limit)
        return result.observation, result.reward.astype(np.float32), dones, infos

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self._render != "rgb_array":
            return [None for _ in range(self.num_envs)]
        return list(self.task.render(self.render_scale))
