"""Batched driving envs without SB3: the auto-reset step shared by the vector adapters, and a
gymnasium ``VectorEnv``.

Every adapter steps all B envs with one call of :class:`~emdp_drive.env.DrivingTask` (one
compiled or vectorised pass, no Python loop over envs), then resets the finished slots by mask.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from .core import reset_pins
from .env import DrivingTask, LogsArg

__all__ = ["AutoresetStep", "EgoReplayVectorEnv", "autoreset_step", "same_step_infos"]


@dataclass(frozen=True, slots=True)
class AutoresetStep:
    """One batched step with auto-reset; arrays are fresh copies the caller may keep.

    Attributes:
        observation: ``[B, F]`` float32; for finished slots the *first* observation of the next
            episode.
        reward: ``[B]`` float64.
        terminated: ``[B]`` bool (a termination term fired).
        truncated: ``[B]`` bool (the log ended; never set together with ``terminated``).
        final_observation: ``[D, F]`` last observations of the D finished slots, in slot order.
        done_slots: ``[D]`` int64 indices of the finished slots.
        collided: ``[B]`` bool, the ego overlapped a replayed vehicle after the step.
        terms: term name -> ``[B]`` value of each reward/termination term.
    """

    observation: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    final_observation: np.ndarray
    done_slots: np.ndarray
    collided: np.ndarray
    terms: dict[str, np.ndarray]


def autoreset_step(task: DrivingTask, actions: Any) -> AutoresetStep:
    """Validate ``actions`` ([B, 2] or [B]), step every slot, reset the finished ones."""
    physical = task.physical_action(actions)
    reward, terminated, truncated, terms = task.step(physical)
    done = terminated | truncated
    collided = task.collided().copy()
    if done.any():
        done_slots = np.flatnonzero(done)
        final = task.observe()[done_slots].copy()
        task.reset(done)
    else:
        done_slots = np.zeros(0, np.int64)
        final = np.zeros((0, task.observation_config.size), np.float32)
    return AutoresetStep(
        observation=task.observe().copy(),
        reward=reward,
        terminated=terminated,
        truncated=truncated,
        final_observation=final,
        done_slots=done_slots,
        collided=collided,
        terms=terms,
    )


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


class EgoReplayVectorEnv(VectorEnv):
    """``num_envs`` driving eMDPs as one gymnasium ``VectorEnv`` (same-step auto-reset).

    When a slot finishes, the observation returned for it is the first of its next episode and
    ``infos["final_obs"][i]`` (with mask ``infos["_final_obs"]``) holds the last one;
    ``infos["final_info"]`` carries every term and ``collision`` for those slots. Every term's value is in
    ``infos`` by name with its ``_name`` mask. Constructor keywords are those of
    :class:`~emdp_drive.env.DrivingTask`.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP}  # noqa: RUF012

    def __init__(
        self, logs: LogsArg, num_envs: int, *, seed: int | None = None, **task_kwargs: Any
    ):
        self.task = DrivingTask(logs, num_slots=num_envs, seed=seed, **task_kwargs)
        self.num_envs = self.task.num_slots
        self.single_action_space = self.task.single_action_space
        self.single_observation_space = self.task.single_observation_space
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, self.num_envs
        )
        self.render_mode = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        pin = reset_pins(options, type(self).__name__)
        if seed is not None:
            self.task.sim.reseed(seed)
        self.task.reset(None, **pin)
        return self.task.observe().copy(), {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        result = autoreset_step(self.task, actions)
        infos = same_step_infos(
            self.num_envs,
            result.terms,
            result.done_slots,
            result.final_observation,
            {**result.terms, "collision": result.collided},
        )
        return result.observation, result.reward, result.terminated, result.truncated, infos
