"""gymnasium's vector ``infos`` layout for same-step auto-reset, shared by the driving and the
game vector envs (driving-free)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["BatchStep", "same_step_infos"]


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
