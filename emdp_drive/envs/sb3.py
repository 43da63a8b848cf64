"""`EgoReplayVecEnv`: a native Stable-Baselines3 ``VecEnv`` over one batched `DrivingTask`.

All envs advance in one call (no per-env Python step); finished envs are reset by mask. The
SB3 contract is kept exactly: ``dones = terminated | truncated``; for a finished env,
``infos[i]["terminal_observation"]`` is the last observation of the finished episode and the
returned observation is the first of the next; ``infos[i]["TimeLimit.truncated"]`` is True
when the episode ended by reaching the log's end rather than by a termination term.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from .._sb3_base import BatchedVecEnv
from ..errors import ConfigError
from ..render import TopDownView, log_title, render_topdown
from .config import TaskConfig, task_config
from .task import DrivingTask, LogsArg
from .vector import autoreset_step

__all__ = ["BatchedVecEnv", "EgoReplayVecEnv"]


class EgoReplayVecEnv(BatchedVecEnv):
    """``num_envs`` driving eMDPs for SB3, drawing episodes from all the logs and egos given.

    Args:
        logs: a :class:`~emdp_drive.driving_log.DrivingLog`, a file of any readable format, a
            folder, a glob, a LogDataset, or a list of them (egos chosen per log: ``ego=``).
        num_envs: number of envs (slots) B.
        config: the task's settings, a :class:`~emdp_drive.envs.config.TaskConfig` (which
            documents each one); None: ``TaskConfig()``.
        seed: seeds every slot's reset stream (None: ``config.seed``); ``seed()`` /
            ``reset()`` follow SB3's rules.
        render_mode: None or ``"rgb_array"`` (``get_images`` draws each env top-down).
        info_terms: also put every reward/termination term into each env's info (a Python dict
            per env per step: leave off for speed).
        **task_kwargs: any :class:`~emdp_drive.envs.config.TaskConfig` field by name (``ego``,
            ``kernel``, ``steps_per_action``...), applied over ``config``; an unknown one raises
            :class:`~emdp_drive.errors.ConfigError` listing them.
    """

    def __init__(
        self,
        logs: LogsArg,
        num_envs: int,
        config: TaskConfig | None = None,
        *,
        seed: int | None = None,
        render_mode: str | None = None,
        info_terms: bool = False,
        **task_kwargs: Any,
    ) -> None:
        where = type(self).__name__
        own = ("logs", "num_envs", "config", "seed", "render_mode", "info_terms")
        config = task_config(config, task_kwargs, where, own)
        if seed is not None:
            config = replace(config, seed=seed)
        if render_mode not in (None, "rgb_array"):
            raise ConfigError(
                f"{where}: 'render_mode' must be None or 'rgb_array', got {render_mode!r}"
            )
        self.task = DrivingTask(logs, config, num_slots=num_envs)
        self._render = render_mode
        self.info_terms = info_terms
        self._seed = config.seed
        super().__init__(
            self.task.num_slots, self.task.single_observation_space, self.task.single_action_space
        )
        self.render_mode = render_mode
        self._actions: np.ndarray | None = None
        self.view = TopDownView()

    # -- the VecEnv contract ------------------------------------------------------------------

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> VecEnvStepReturn:
        if self._actions is None:
            raise ConfigError("EgoReplayVecEnv.step_wait: call step_async (or step) first")
        result = autoreset_step(self.task, self._actions)
        self._actions = None
        dones = result.terminated | result.truncated
        done_slots = result.done_slots
        infos = self.step_infos(
            result.terms, done_slots, result.final_observation, result.truncated[done_slots]
        )
        for slot in done_slots.tolist():
            infos[slot]["collision"] = bool(result.collided[slot])
        return result.observation, result.reward.astype(np.float32), dones, infos

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self._render != "rgb_array":
            return [None for _ in range(self.num_envs)]
        task, sim = self.task, self.task.sim
        log_time = task.log_time()
        images = []
        for i in range(self.num_envs):  # rendering is for people, not the training loop
            episode = int(sim.episode[i])
            log = task.logs[int(task.demos.episode_info["log_index"][episode])]
            images.append(
                render_topdown(
                    sim.responsive[i],
                    tuple(task.ego_size[episode]),
                    {key: value[i] for key, value in sim.unresponsive.items()},
                    expert=task.demos.responsive[episode, sim.step_index[i]],
                    road=log.road,
                    view=self.view,
                    agent_type=log.agent_type,
                    log_time=float(log_time[i]),
                    title=log_title(log, task.slot_time_and_ego(i)[1]),
                )
            )
        return images
