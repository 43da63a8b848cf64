"""Batched game eMDPs as a gymnasium ``VectorEnv``.

:func:`~emdp_drive.games.task.autoreset_step` steps a :class:`~emdp_drive.games.task.GameTask`
and resets its finished slots by mask; :class:`GameVectorEnv` (gymnasium, same-step auto-reset)
and :class:`~emdp_drive.games.sb3.GameVecEnv` (Stable-Baselines3) differ only in how they report
finished episodes (``GameStep`` and ``autoreset_step`` are importable from here too). Importing this module imports neither SB3 nor the driving envs:
``GameVecEnv`` is still importable from here and loads :mod:`emdp_drive.games.sb3` on first use.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Unpack

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from .._vector_base import check_vector_memory, same_step_infos
from ..errors import ConfigError
from .base import GamePort, GameRecording
from .task import (
    GameStep,
    GameTask,
    TaskOptions,
    autoreset_step,
    check_render_mode,
    check_task_options,
)

if TYPE_CHECKING:
    from .sb3 import GameVecEnv

__all__ = ["GameStep", "GameTask", "GameVecEnv", "GameVectorEnv", "autoreset_step"]


def __getattr__(name: str) -> Any:
    # the SB3 adapter on first use, so that this module needs no stable_baselines3 (issue 12)
    if name == "GameVecEnv":
        from .sb3 import GameVecEnv

        return GameVecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class GameVectorEnv(VectorEnv):
    """``num_envs`` eMDPs of one game as a gymnasium ``VectorEnv`` with same-step auto-reset.

    Keywords are those of :class:`~emdp_drive.games.sb3.GameVecEnv` (less the SB3-only ones). When an env finishes,
    its returned observation is the first of the next episode and ``infos["final_obs"][i]``
    (mask ``infos["_final_obs"]``) holds the last one; ``infos["final_info"]`` holds the
    finished envs' term values. Every reward/termination term is in ``infos`` by name with its
    ``_name`` mask. ``reset(seed=s)`` restarts the start sampling from ``s`` (a sequence uses its
    first seed); ``reset(options={"episode": e, "start": t})`` pins the starts ([B] or scalars).
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": ["rgb_array"]}  # noqa: RUF012

    def __init__(
        self,
        game: str | GamePort,
        num_envs: int,
        demonstrations: GameRecording | str | os.PathLike[str] | None = None,
        *,
        render_mode: str | None = None,
        render_scale: int = 4,
        **options: Unpack[TaskOptions],
    ) -> None:
        check_task_options(options, "GameVectorEnv")
        self.render_mode = check_render_mode(render_mode, "GameVectorEnv")
        self.task = GameTask(game, num_envs, demonstrations, owner="GameVectorEnv", **options)
        self.render_scale = int(render_scale)
        self.num_envs = self.task.num_slots
        self.single_action_space = self.task.single_action_space
        self.single_observation_space = self.task.single_observation_space
        self.memory_estimate = check_vector_memory(
            "GameVectorEnv", self.task.memory_estimate, self.single_observation_space, self.num_envs
        )
        """The estimate [B] by part checked against the machine's memory: the task's and the
        batched observation space's."""
        self.action_space = gymnasium.vector.utils.batch_space(
            self.single_action_space, self.num_envs
        )
        self.observation_space = gymnasium.vector.utils.batch_space(
            self.single_observation_space, self.num_envs
        )

    def reset(
        self, *, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            first = seed if isinstance(seed, (int, np.integer)) else next(iter(seed))
            self.task.sim.reseed(int(first))
        options = dict(options or {})
        unknown = set(options) - {"episode", "start"}
        if unknown:
            raise ConfigError(
                f"GameVectorEnv.reset: unknown options {sorted(unknown)}; use episode/start"
            )
        self.task.reset(None, episode=options.get("episode"), start=options.get("start"))
        return self.task.observe(), {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        result = autoreset_step(self.task, actions)
        infos = same_step_infos(
            self.num_envs, result.terms, result.done_slots, result.final_observation, result.terms
        )
        return result.observation, result.reward, result.terminated, result.truncated, infos

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One ``[80k, 80k, 3]`` uint8 overlay frame per env (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "GameVectorEnv.render: no render_mode was set; pass render_mode='rgb_array'"
            )
            return None
        return tuple(self.task.render(self.render_scale))
