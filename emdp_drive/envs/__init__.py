"""The driving eMDP as environments.

- :mod:`.config`: :class:`TaskConfig`, every task keyword in one frozen dataclass (shared by
  the task, the envs and a saved model's layout);
- :mod:`.task`: :class:`DrivingTask`, the batched driving eMDP over B slots (logs, kernel,
  action scaling, terms, observation, the NumPy and the compiled step:
  :mod:`.numpy_backend`, :mod:`.fused_backend`);
- :mod:`._fused`: the numba-compiled step (kernel, replay, reward, termination and observation
  in one loop), the NumPy path's twin;
- adapters: :mod:`.gym_env` (:class:`EgoReplayEnv`, B = 1 ``gymnasium.Env``), :mod:`.sb3`
  (:class:`EgoReplayVecEnv`, a native SB3 ``VecEnv``) and :mod:`.vector`
  (:class:`EgoReplayVectorEnv`, a gymnasium ``VectorEnv``); :mod:`.sharded`
  (:class:`ShardedVecEnv`: SB3 over a dataset larger than memory, shard by shard);
- :mod:`.profiling`: what the compiled step costs and reads (its engine, the spatial and lane
  indexes' memory and build time, the records one scan reads, the index's cell size), the
  public face of :mod:`._fused` for the benchmarks.

The names below are imported on first use (SB3 is loaded only by :class:`EgoReplayVecEnv`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import gymnasium as gym

from .._lazy import lazy_getattr

if TYPE_CHECKING:
    from . import profiling
    from .config import TaskConfig
    from .gym_env import EgoReplayEnv
    from .reactive import ReactiveReplay
    from .sb3 import EgoReplayVecEnv
    from .sharded import ShardedVecEnv
    from .task import DrivingTask, LogsArg
    from .vector import EgoReplayVectorEnv, make_vector_env

_WHERE = {
    "DrivingTask": "task",
    "TaskConfig": "config",
    "LogsArg": "task",
    "EgoReplayEnv": "gym_env",
    "EgoReplayVecEnv": "sb3",
    "ShardedVecEnv": "sharded",
    "EgoReplayVectorEnv": "vector",
    "make_vector_env": "vector",
    "ReactiveReplay": "reactive",
    "profiling": "profiling",  # the module itself
}

__all__ = [
    "ENV_ID",
    "DrivingTask",
    "EgoReplayEnv",
    "EgoReplayVecEnv",
    "EgoReplayVectorEnv",
    "LogsArg",
    "ReactiveReplay",
    "ShardedVecEnv",
    "TaskConfig",
    "make_vector_env",
    "profiling",
    "register",
]

ENV_ID = "emdp_drive/EgoReplay-v0"


def register() -> None:
    """Register ``emdp_drive/EgoReplay-v0`` with gymnasium (idempotent; imports nothing heavy:
    the entry points are strings)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="emdp_drive.envs.gym_env:EgoReplayEnv",
            vector_entry_point="emdp_drive.envs.vector:make_vector_env",
        )


__getattr__ = lazy_getattr(__name__, _WHERE)
