"""`ShardedVecEnv`: SB3 training over a :class:`~emdp_drive.dataset.LogDataset` larger than
memory, one shard of logs at a time (see :mod:`emdp_drive.dataset`)."""

from __future__ import annotations

import os
import threading
from dataclasses import replace
from typing import Any

import numpy as np

from ..dataset import LogDataset
from ..errors import ConfigError
from ..limits import require_memory
from ..observation import ObservationConfig
from .config import TaskConfig, task_config
from .sb3 import EgoReplayVecEnv
from .task import DrivingTask

__all__ = ["ShardedVecEnv"]


def _shard_seed(seed: int | None, shard: int) -> int:
    """The reset seed of shard ``shard`` (>= 0); -1 seeds the shuffle of the logs."""
    state = np.random.SeedSequence([0 if seed is None else int(seed), int(shard) + 1])
    return int(state.generate_state(1, np.uint32)[0])


class ShardedVecEnv(EgoReplayVecEnv):
    """An SB3 ``VecEnv`` over a :class:`LogDataset` with bounded memory (see the module).

    Args:
        dataset: a :class:`LogDataset` or its folder.
        num_envs: envs (slots) B.
        shard_logs: logs per shard (resident memory is about two shards).
        rotate_every: env-steps (summed over the envs) between shard swaps.
        config: the task's settings, a :class:`~emdp_drive.envs.config.TaskConfig`; None:
            ``TaskConfig()``.
        seed: the shuffle of the logs and every shard's reset streams (None: ``config.seed``).
        prefetch: load the next shard in a background thread while this one is stepped.
        **task_kwargs: any :class:`~emdp_drive.envs.config.TaskConfig` field by name (``ego``,
            terms, ``observation``...), applied over ``config``.
            ``observation.lane_features=None`` resolves over the whole dataset, so every shard
            has the same observation layout.

    ``shard`` (the shard's number) and ``shard_indices`` (its logs' dataset indices) say where it
    is; ``epoch`` counts the passes over the dataset.
    """

    def __init__(
        self,
        dataset: LogDataset | str | os.PathLike[str],
        num_envs: int,
        config: TaskConfig | None = None,
        *,
        shard_logs: int = 64,
        rotate_every: int = 100_000,
        seed: int | None = None,
        prefetch: bool = True,
        render_mode: str | None = None,
        info_terms: bool = False,
        **task_kwargs: Any,
    ) -> None:
        own = (
            "dataset", "num_envs", "config", "shard_logs", "rotate_every", "seed", "prefetch",
            "render_mode", "info_terms",
        )  # fmt: skip
        config = task_config(config, task_kwargs, "ShardedVecEnv", own)
        seed = config.seed if seed is None else seed
        self.dataset = dataset if isinstance(dataset, LogDataset) else LogDataset(dataset)
        for name, value, low in (("shard_logs", shard_logs, 1), ("rotate_every", rotate_every, 1)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
                raise ConfigError(f"ShardedVecEnv: {name!r} must be an int >= {low}, got {value!r}")
        self.shard_logs = min(int(shard_logs), len(self.dataset))
        self.rotate_every = int(rotate_every)
        self.prefetch = bool(prefetch)
        observation = config.observation or ObservationConfig()
        if observation.lane_features is None:  # one layout for every shard
            observation = replace(observation, lane_features=self.dataset.all_have_roads)
        config = replace(config, observation=observation)
        self._task_config = config
        self._base_seed = seed
        self._rng = np.random.default_rng(_shard_seed(seed, -1))
        self._order: np.ndarray = np.zeros(0, np.int64)
        self._cursor = 0
        self.epoch = -1
        self.shard = 0
        self.shard_indices = self._draw_indices()
        self._steps = 0
        self._loader: threading.Thread | None = None
        self._loaded: tuple[np.ndarray, DrivingTask | BaseException] | None = None
        first = [self.dataset.load(i) for i in self.shard_indices]
        super().__init__(
            first,
            num_envs,
            config,
            seed=_shard_seed(seed, 0),
            render_mode=render_mode,
            info_terms=info_terms,
        )
        if self.prefetch:  # the next shard's task is built while this one is stepped
            require_memory(
                2 * sum(self.task.memory_estimate.values()),
                f"ShardedVecEnv: two shards of {self.shard_logs} logs with num_envs = "
                f"{self.num_envs} (the next one prefetched)",
                "use fewer shard_logs or envs, or prefetch=False",
            )
        self._start_loading()

    # -- shards ----------------------------------------------------------------------------------

    def _draw_indices(self) -> np.ndarray:
        """The next ``shard_logs`` dataset indices (a new shuffle at the end of each epoch)."""
        picked: list[int] = []
        while len(picked) < self.shard_logs:
            if self._cursor >= len(self._order):
                self._order = self._rng.permutation(len(self.dataset))
                self._cursor = 0
                self.epoch += 1
            take = self._order[self._cursor : self._cursor + self.shard_logs - len(picked)]
            picked.extend(int(i) for i in take if int(i) not in picked)
            self._cursor += len(take)
        return np.array(picked, np.int64)

    def _start_loading(self) -> None:
        """Load the next shard's logs and build its task, in a background thread when
        ``prefetch`` (the task is independent of the one being stepped)."""
        indices = self._draw_indices()
        shard = self.shard + 1

        def load() -> None:
            try:
                logs = [self.dataset.load(i) for i in indices]
                task = DrivingTask(
                    logs,
                    self._task_config,
                    num_slots=self.num_envs,
                    seed=_shard_seed(self._base_seed, shard),
                )
                self._loaded = (indices, task)
            except BaseException as exc:  # re-raised in the stepping thread
                self._loaded = (indices, exc)

        self._loaded = None
        if self.prefetch:
            self._loader = threading.Thread(target=load, name="emdp-shard-loader", daemon=True)
            self._loader.start()
        else:
            self._loader = None
            self._pending_load = load

    def _next_task(self) -> tuple[np.ndarray, DrivingTask]:
        if self._loader is not None:
            self._loader.join()
        else:
            self._pending_load()
        assert self._loaded is not None
        indices, task = self._loaded
        self._loaded = None
        if isinstance(task, BaseException):
            raise task
        return indices, task

    def rotate(self) -> np.ndarray:
        """Swap to the next shard now and reset every env in it; returns the observations."""
        indices, task = self._next_task()
        self.shard += 1
        self.shard_indices = indices
        self.task = task
        self._start_loading()
        self._steps = 0
        self.task.reset(None)
        return np.array(self.task.observe(), copy=True)

    # -- the VecEnv contract ------------------------------------------------------------------------

    def step_wait(self) -> Any:
        observation, reward, dones, infos = super().step_wait()
        self._steps += self.num_envs
        if self._steps >= self.rotate_every:
            for i in range(self.num_envs):  # every episode ends here: as a time limit
                if not dones[i]:
                    infos[i]["terminal_observation"] = observation[i].copy()
                    infos[i]["TimeLimit.truncated"] = True
            dones = np.ones(self.num_envs, bool)
            observation = self.rotate()
        return observation, reward, dones, infos

    def close(self) -> None:
        if self._loader is not None:
            self._loader.join()
