"""`ShardedVecEnv`: SB3 training over a :class:`~emdp_drive.dataset.LogDataset` larger than
memory, one shard of logs at a time (see :mod:`emdp_drive.dataset`).

:class:`ShardSource` is the shard drawing, loading and rotation that :class:`ShardedVecEnv` and
the driving recipe's :class:`~emdp_drive.baselines.decisions.ShardedDecisionVecEnv` share;
:func:`end_at_swap` ends every env's episode as a time limit at a swap, and
:func:`dataset_memory` estimates what a dataset would take loaded whole."""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from ..dataset import LogDataset
from ..driving_log import LOG_CELL_BYTES, DrivingLog
from ..errors import ConfigError
from ..limits import require_memory
from ..log_replay import DemonstrationShape
from ..observation import ObservationConfig
from .config import TaskConfig, task_config
from .sb3 import EgoReplayVecEnv
from .task import DrivingTask, task_memory

__all__ = ["ShardSource", "ShardedVecEnv", "dataset_memory", "dataset_observation", "end_at_swap"]


def _shard_seed(seed: int | None, shard: int) -> int:
    """The reset seed of shard ``shard`` (>= 0); -1 seeds the shuffle of the logs."""
    state = np.random.SeedSequence([0 if seed is None else int(seed), int(shard) + 1])
    return int(state.generate_state(1, np.uint32)[0])


def dataset_observation(
    observation: ObservationConfig | None, dataset: LogDataset
) -> ObservationConfig:
    """``observation`` (None: the default) with ``lane_features=None`` resolved over the whole
    ``dataset`` (the lane group when every log has its road), so every shard of it has the same
    observation layout."""
    observation = observation or ObservationConfig()
    if observation.lane_features is None:
        observation = replace(observation, lane_features=dataset.all_have_roads)
    return observation


def dataset_memory(
    dataset: LogDataset,
    *,
    num_envs: int,
    window: int | None = None,
    observation_size: int | None = None,
) -> dict[str, int]:
    """Bytes [B] by part that one :class:`~emdp_drive.envs.task.DrivingTask` over every log of
    ``dataset`` would take, from the manifest alone (nothing is loaded), on the high side:
    ``logs``, 33 B per ``[T, N]`` cell of every log (:data:`~emdp_drive.driving_log.
    LOG_CELL_BYTES`), plus :func:`~emdp_drive.envs.task.task_memory` of demonstrations of S logs
    padded to the longest (T) and widest (N), with every vehicle an ego in windows of
    ``window`` steps (None: one episode per vehicle), on the NumPy step with ``num_envs`` slots
    of ``observation_size`` columns (None: the default observation). Lane segments are not
    counted (the manifest does not know them)."""
    steps, vehicles = dataset.num_steps, dataset.num_vehicles  # [L] each
    per_vehicle = np.ones_like(steps) if window is None else -(-np.maximum(steps - 1, 1) // window)
    shape = DemonstrationShape(
        num_logs=len(dataset),
        num_steps=int(steps.max()),
        num_vehicles=int(vehicles.max()),
        num_episodes=int(np.sum(per_vehicle * vehicles)),
        max_length=int(steps.max() if window is None else min(window, steps.max())),
        dt=dataset.dt,
    )
    if observation_size is None:
        observation_size = dataset_observation(None, dataset).resolved(dataset.all_have_roads).size
    estimate = task_memory(shape, num_slots=num_envs, observation_size=observation_size)
    return {"logs": int(np.sum(steps * vehicles)) * LOG_CELL_BYTES, **estimate}


def end_at_swap(
    observation: np.ndarray, dones: np.ndarray, infos: list[dict[str, Any]]
) -> np.ndarray:
    """At a shard swap: every env whose episode did not just end (``dones`` [B] False) ends
    it as a time limit, ``infos[i]["TimeLimit.truncated"]`` with its ``observation[i]``
    ([B, ...], the last one of the old shard) as ``terminal_observation``, so PPO bootstraps
    its value across the swap. Returns the new ``dones`` [B]: all True."""
    for i in np.flatnonzero(~np.asarray(dones, bool)).tolist():  # SB3's infos are per env
        infos[i]["terminal_observation"] = observation[i].copy()
        infos[i]["TimeLimit.truncated"] = True
    return np.ones(len(dones), bool)


class ShardSource:
    """The shards of a :class:`LogDataset`: which logs each holds, loading the next one (in a
    background thread with ``prefetch``) and when to swap.

    Args:
        dataset: a :class:`LogDataset` or its folder.
        shard_logs: logs per shard (at most the dataset's).
        rotate_every: env-steps (summed over the envs) between swaps.
        seed: the shuffle of the logs and every shard's reset seed (:meth:`seed_of`).
        prefetch: build the next shard's task while this one is stepped.
        who: the entry point named in errors.

    ``shard`` is the current shard's number, ``shard_indices`` [K] its logs' dataset indices
    and ``epoch`` the passes over the dataset (logs are drawn without replacement, a fresh
    shuffle each epoch). :meth:`start` gives the task builder and loads shard 1;
    :meth:`due` counts env-steps; :meth:`advance` swaps to the loaded shard.
    """

    def __init__(
        self,
        dataset: LogDataset | str | os.PathLike[str],
        shard_logs: int,
        rotate_every: int,
        *,
        seed: int | None,
        prefetch: bool,
        who: str,
    ) -> None:
        self.dataset = dataset if isinstance(dataset, LogDataset) else LogDataset(dataset)
        for name, value, low in (("shard_logs", shard_logs, 1), ("rotate_every", rotate_every, 1)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
                raise ConfigError(f"{who}: {name!r} must be an int >= {low}, got {value!r}")
        self.shard_logs = min(int(shard_logs), len(self.dataset))
        self.rotate_every = int(rotate_every)
        self.prefetch = bool(prefetch)
        self._base_seed = seed
        self._rng = np.random.default_rng(_shard_seed(seed, -1))
        self._order: np.ndarray = np.zeros(0, np.int64)
        self._cursor = 0
        self.epoch = -1
        self.shard = 0
        self.shard_indices = self._draw_indices()
        self._steps = 0
        self._build: Callable[[list[DrivingLog], int], DrivingTask] | None = None
        self._loader: threading.Thread | None = None
        self._loaded: tuple[np.ndarray, DrivingTask | BaseException] | None = None
        self._pending_load: Callable[[], None] | None = None

    def seed_of(self, shard: int) -> int:
        """The reset seed of shard number ``shard`` (>= 0)."""
        return _shard_seed(self._base_seed, shard)

    def first_logs(self) -> list[DrivingLog]:
        """The logs of shard 0, read from disk."""
        return [self.dataset.load(i) for i in self.shard_indices]

    def check_prefetch_memory(self, task: DrivingTask, who: str) -> None:
        """With ``prefetch``, refuse (:func:`~emdp_drive.limits.require_memory`) when two
        shards like ``task`` (the one stepped and the one loading) exceed the machine's memory."""
        if self.prefetch:
            require_memory(
                2 * sum(task.memory_estimate.values()),
                f"{who}: two shards of {self.shard_logs} logs with num_envs = "
                f"{task.num_slots} (the next one prefetched)",
                "use fewer shard_logs or envs, or prefetch=False",
            )

    def start(self, build: Callable[[list[DrivingLog], int], DrivingTask]) -> None:
        """Build every later shard's task by ``build(logs, seed)`` and start loading shard 1."""
        self._build = build
        self._start_loading()

    def due(self, env_steps: int) -> bool:
        """Count ``env_steps`` more; whether ``rotate_every`` is reached (swap now)."""
        self._steps += int(env_steps)
        return self._steps >= self.rotate_every

    def advance(self) -> DrivingTask:
        """Swap to the next shard (waiting for its loading), start loading the one after, and
        return its task (not reset yet)."""
        indices, task = self._next_task()
        self.shard += 1
        self.shard_indices = indices
        self._start_loading()
        self._steps = 0
        return task

    def close(self) -> None:
        """Wait for a loading in flight."""
        if self._loader is not None:
            self._loader.join()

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
        seed = self.seed_of(self.shard + 1)
        build = self._build
        assert build is not None

        def load() -> None:
            try:
                self._loaded = (indices, build([self.dataset.load(i) for i in indices], seed))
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
        elif self._pending_load is not None:
            self._pending_load()
        assert self._loaded is not None
        indices, task = self._loaded
        self._loaded = None
        if isinstance(task, BaseException):
            raise task
        return indices, task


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
    is; ``epoch`` counts the passes over the dataset (``shards``, the :class:`ShardSource`).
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
        self.shards = ShardSource(
            dataset, shard_logs, rotate_every, seed=seed, prefetch=prefetch, who="ShardedVecEnv"
        )
        self.dataset = self.shards.dataset
        config = replace(config, observation=dataset_observation(config.observation, self.dataset))
        self._task_config = config
        super().__init__(
            self.shards.first_logs(),
            num_envs,
            config,
            seed=self.shards.seed_of(0),
            render_mode=render_mode,
            info_terms=info_terms,
        )
        # every shard steps the dynamics of the first (its kernel, when config has none): a
        # default kernel sized from each shard's egos would change the ego's bicycle at a swap
        self._task_config = replace(self._task_config, kernel=self.task.kernel)
        self.shards.check_prefetch_memory(self.task, "ShardedVecEnv")
        self.shards.start(
            lambda logs, seed: DrivingTask(
                logs, self._task_config, num_slots=self.num_envs, seed=seed
            )
        )

    @property
    def shard(self) -> int:
        return self.shards.shard

    @property
    def shard_indices(self) -> np.ndarray:
        return self.shards.shard_indices

    @property
    def epoch(self) -> int:
        return self.shards.epoch

    def rotate(self) -> np.ndarray:
        """Swap to the next shard now and reset every env in it; returns the observations."""
        self.task = self.shards.advance()
        self.task.reset(None)
        return np.array(self.task.observe(), copy=True)

    # -- the VecEnv contract ------------------------------------------------------------------------

    def step_wait(self) -> Any:
        observation, reward, dones, infos = super().step_wait()
        if self.shards.due(self.num_envs):
            dones = end_at_swap(observation, dones, infos)
            observation = self.rotate()
        return observation, reward, dones, infos

    def close(self) -> None:
        self.shards.close()
