"""Batched game eMDPs as a gymnasium ``VectorEnv``, and the auto-reset step every batched adapter
shares.

:func:`autoreset_step` steps a :class:`~emdp_drive.games.task.GameTask` and resets its finished
slots by mask; :class:`GameVectorEnv` (gymnasium, same-step auto-reset) and
:class:`~emdp_drive.games.sb3.GameVecEnv` (Stable-Baselines3) differ only in how they report
finished episodes. Importing this module imports neither SB3 nor the driving envs:
``GameVecEnv`` is still importable from here and loads :mod:`emdp_drive.games.sb3` on first use.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from .._vector_base import BatchStep, check_vector_memory, same_step_infos
from ..errors import ConfigError
from .base import GamePort, GameRecording
from .task import GameTask, check_render_mode

if TYPE_CHECKING:
    from .sb3 import GameVecEnv

__all__ = ["GameStep", "GameTask", "GameVecEnv", "GameVectorEnv", "autoreset_step"]


def __getattr__(name: str) -> Any:
    # the SB3 adapter on first use, so that this module needs no stable_baselines3 (issue 12)
    if name == "GameVecEnv":
        from .sb3 import GameVecEnv

        return GameVecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
        num_demos: int = 10,
        max_len: int = 500,
        seed: int | None = 0,
        obs: str = "frames",
        frame_stack: int = 4,
        render_mode: str | None = None,
        render_scale: int = 4,
    ) -> None:
        self.render_mode = check_render_mode(render_mode, "GameVectorEnv")
        self.task = GameTask(
            game,
            num_envs,
            demonstrations,
            num_demos=num_demos,
            max_len=max_len,
            seed=seed,
            obs=obs,
            frame_stack=frame_stack,
            owner="GameVectorEnv",
        )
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
