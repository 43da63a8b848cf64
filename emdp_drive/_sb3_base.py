"""`BatchedVecEnv`: what the native Stable-Baselines3 vec envs of driving and games share (all envs
are slots of one batched task). Driving-free, so games import it without the driving env."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices

from .errors import ConfigError

__all__ = ["BatchedVecEnv"]


class BatchedVecEnv(VecEnv):
    """What the native vec envs share: all envs are slots of one batched ``self.task`` (with
    ``sim``, ``reset(mask)``, ``observe()`` and ``expert_action()``), so seeding, attributes and
    per-env methods address that task. Subclasses set ``self.task`` and ``self._render`` and
    implement ``step_async``/``step_wait``/``get_images``."""

    task: Any
    _render: str | None
    info_terms: bool

    def step_infos(
        self,
        terms: dict[str, np.ndarray],
        done_slots: np.ndarray,
        final_observation: np.ndarray,
        time_limit: np.ndarray,
    ) -> list[dict[str, Any]]:
        """SB3's per-env infos of one step: every term ``[B]`` by name (with ``info_terms``);
        for the finished envs ``done_slots`` [D] their last observation (``final_observation``
        [D, ...]) as ``terminal_observation`` and ``TimeLimit.truncated`` (``time_limit`` [D]
        bool, the log ended without a termination)."""
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if self.info_terms:
            for name, value in terms.items():
                for i, info in enumerate(infos):
                    info[name] = value[i].item()
        for row, slot in enumerate(done_slots.tolist()):  # finished envs only
            info = infos[slot]
            info["terminal_observation"] = final_observation[row]
            info["TimeLimit.truncated"] = bool(time_limit[row])
        return infos

    def reset(self) -> np.ndarray:
        # SB3 passes seeds through seed() -> self._seeds; the batch draws every slot's stream
        # from one seed (SeedSequence.spawn), so the first seed reseeds them all
        seeds = [s for s in self._seeds if s is not None]
        if seeds:
            self.task.sim.reseed(seeds[0])
        self._reset_seeds()
        self._reset_options()
        self.task.reset(None)
        return np.array(self.task.observe(), copy=True)

    def close(self) -> None:
        """Nothing to release: the envs live in this process's arrays."""

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        if seed is None:
            seed = int(np.random.default_rng().integers(2**31))  # fresh OS entropy
        self._seeds = [seed + i for i in range(self.num_envs)]
        return self._seeds

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        indices = list(self._get_indices(indices))
        if attr_name == "render_mode":
            return [self._render for _ in indices]
        value = getattr(self.task, attr_name)
        return [value for _ in indices]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        raise ConfigError(
            f"{type(self).__name__}.set_attr({attr_name!r}): the envs share one batched task; "
            "set options when constructing the vec env"
        )

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        indices = list(self._get_indices(indices))
        if method_name == "expert_action":
            actions = self.task.expert_action()
            return [actions[i].item() if np.ndim(actions[i]) == 0 else actions[i] for i in indices]
        raise ConfigError(
            f"{type(self).__name__}.env_method({method_name!r}): only 'expert_action' is per env"
        )

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def expert_action(self) -> np.ndarray:
        """``[B, ...]`` the action that tracks the demonstration in every env."""
        return self.task.expert_action()
