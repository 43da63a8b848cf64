"""gymnasium's vector ``infos`` layout for same-step auto-reset and the memory check of a
batched observation space, shared by the driving and the game vector envs (driving-free)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from .limits import require_memory

__all__ = ["BatchStep", "batched_space_bytes", "check_vector_memory", "same_step_infos"]


def batched_space_bytes(shape: tuple[int, ...], dtype: Any, num_envs: int) -> int:
    """Bytes [B] a gymnasium vector env spends per ``[num_envs, *shape]`` observation batch of
    ``dtype`` besides its task: ``gymnasium.vector.utils.batch_space`` holds the Box's low and
    high bounds and its two bounded masks, and builds them twice over (``2 x (2 x itemsize + 2)``
    per element at its peak: 19 B per float32 element, 8 per uint8 element measured), plus the
    observation the caller holds while the next one is made (``itemsize``)."""
    itemsize = np.dtype(dtype).itemsize
    return int(num_envs) * math.prod(shape) * (2 * (2 * itemsize + 2) + itemsize)


def check_vector_memory(
    owner: str, task_bytes: Mapping[str, int], space: Any, num_envs: int
) -> dict[str, int]:
    """The estimate [B] by part of a vector env: its task's (``task_bytes``) and its batched
    observation space (:func:`batched_space_bytes` of the single ``space``); a
    :class:`~emdp_drive.errors.ConfigError`, before the env allocates its spaces, when their
    sum exceeds this machine's memory."""
    parts = {
        **task_bytes,
        "observation_space": batched_space_bytes(space.shape, space.dtype, num_envs),
    }
    require_memory(
        sum(parts.values()),
        f"{owner}: num_envs = {num_envs} with observations of shape {tuple(space.shape)} "
        f"{np.dtype(space.dtype).name}",
        "use fewer envs or a smaller observation (or shard the envs over processes)",
        parts=parts,
    )
    return parts


@dataclass(frozen=True, slots=True)
class BatchStep:
    """The fields every batched auto-reset step reports (the driving and the game step add
    their own and document the shapes): observations after the reset, rewards, the two done
    flags, the finished slots' last observations, their indices and every term by name."""

    observation: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    final_observation: np.ndarray
    done_slots: np.ndarray
    terms: dict[str, np.ndarray]


def same_step_infos(
    num_envs: int,
    terms: dict[str, np.ndarray],
    done_slots: np.ndarray,
    final_observation: np.ndarray,
    final_values: dict[str, np.ndarray],
) -> dict[str, Any]:
    """gymnasium's vector ``infos`` for same-step auto-reset: every term ``[B]`` with an
    all-True ``_name`` mask; for the finished slots ``done_slots`` [D], ``final_obs`` (an
    object array holding their last observations ``[D, ...]``) and ``final_info`` (the
    ``final_values`` by name), each masked by ``_final_obs`` / ``_final_info``."""
    infos: dict[str, Any] = {}
    every = np.ones(num_envs, bool)
    for name, value in terms.items():
        infos[name], infos[f"_{name}"] = value, every
    if done_slots.size:
        done = np.zeros(num_envs, bool)
        done[done_slots] = True
        final_obs = np.empty(num_envs, dtype=object)
        for row, slot in enumerate(done_slots):  # only the finished slots
            final_obs[slot] = final_observation[row]
        infos["final_obs"], infos["_final_obs"] = final_obs, done
        final_info: dict[str, Any] = {}
        for name, value in final_values.items():
            final_info[name], final_info[f"_{name}"] = value, done
        infos["final_info"], infos["_final_info"] = final_info, done
    return infos
