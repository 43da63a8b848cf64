"""Batched driving envs without SB3: the auto-reset step shared by the vector adapters, and a
gymnasium ``VectorEnv``.

Every adapter steps all B envs with one call of :class:`~emdp_drive.envs.task.DrivingTask` (one
compiled or vectorised pass, no Python loop over envs), then resets the finished slots by mask.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv

from .._vector_base import BatchStep, check_vector_memory, same_step_infos
from ..core import reset_pins
from ..default_log import DEFAULT_LOG
from ..errors import ConfigError
from .config import TaskConfig, task_config
from .task import DrivingTask, LogsArg

__all__ = [
    "AutoresetStep",
    "EgoReplayVectorEnv",
    "autoreset_step",
    "make_vector_env",
    "same_step_infos",
]


@dataclass(frozen=True, slots=True)
class AutoresetStep(BatchStep):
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

    collided: np.ndarray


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
        final = np.zeros((0, task.observation_size), np.float32)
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


def _autoreset_mode(mode: AutoresetMode | str) -> AutoresetMode:
    """``mode`` as an :class:`AutoresetMode`; its name in any case (``"next_step"``) or its
    value (``"NextStep"``) work too."""
    if isinstance(mode, AutoresetMode):
        return mode
    for member in AutoresetMode:
        if str(mode).lower() in (member.name.lower(), member.value.lower()):
            return member
    choices = ", ".join(repr(member.name.lower()) for member in AutoresetMode)
    raise ConfigError(
        f"EgoReplayVectorEnv: 'autoreset_mode' must be a gymnasium AutoresetMode or one of "
        f"{choices}, got {mode!r}"
    )


def _reset_mask(options: dict[str, Any], num_envs: int) -> np.ndarray:
    """Pop and check ``options["reset_mask"]`` ([B] bool with a True), as gymnasium's envs do."""
    mask = options.pop("reset_mask")
    if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_ and mask.shape == (num_envs,)):
        raise ConfigError(
            f"EgoReplayVectorEnv.reset: options['reset_mask'] must be a numpy bool array of shape "
            f"({num_envs},), got {mask!r}"
        )
    if not mask.any():
        raise ConfigError("EgoReplayVectorEnv.reset: options['reset_mask'] has no True entry")
    return mask


class EgoReplayVectorEnv(VectorEnv):
    """``num_envs`` driving eMDPs as one gymnasium ``VectorEnv``.

    ``autoreset_mode`` is one of gymnasium's (``metadata["autoreset_mode"]`` says which):

    - ``NEXT_STEP`` (default, as gymnasium's own vector envs): a finished slot returns its last
      observation; the *next* ``step`` resets it (its action is ignored, reward 0, no flags) and
      returns the first observation of the new episode. gymnasium's vector wrappers
      (``NormalizeObservation``, ``FlattenObservation``, ...) need this mode or ``DISABLED``.
    - ``SAME_STEP``: the observation returned for a finished slot is the first of its next
      episode and ``infos["final_obs"][i]`` (mask ``infos["_final_obs"]``) holds the last one;
      ``infos["final_info"]`` carries every term and ``collision`` for those slots.
    - ``DISABLED``: finished slots stay finished until ``reset(options={"reset_mask": mask})``
      resets them; stepping one before that raises :class:`~emdp_drive.errors.ConfigError`.

    Every term's value and ``collision`` are in ``infos`` by name, with a ``_name`` mask of the
    slots that stepped. The task's settings are a :class:`~emdp_drive.envs.config.TaskConfig`
    (``config``) and/or its fields by keyword, as :class:`~emdp_drive.envs.task.DrivingTask`
    takes them; ``seed`` (None: ``config.seed``) seeds the slots' reset streams.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP}  # noqa: RUF012

    def __init__(
        self,
        logs: LogsArg,
        num_envs: int,
        config: TaskConfig | None = None,
        *,
        seed: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **task_kwargs: Any,
    ):
        own = ("logs", "num_envs", "config", "seed", "autoreset_mode")
        config = task_config(config, task_kwargs, "EgoReplayVectorEnv", own)
        if seed is not None:
            config = replace(config, seed=seed)
        self.autoreset_mode = _autoreset_mode(autoreset_mode)
        self.metadata = {**type(self).metadata, "autoreset_mode": self.autoreset_mode}
        self.task = DrivingTask(logs, config, num_slots=num_envs)
        self.num_envs = self.task.num_slots
        self.single_action_space = self.task.single_action_space
        self.single_observation_space = self.task.single_observation_space
        self.memory_estimate = check_vector_memory(
            "EgoReplayVectorEnv",
            self.task.memory_estimate,
            self.single_observation_space,
            self.num_envs,
        )
        """The estimate [B] by part checked against the machine's memory: the task's and the
        batched observation space's."""
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, self.num_envs)
        self.observation_space = gym.vector.utils.batch_space(
            self.single_observation_space, self.num_envs
        )
        self.render_mode = None
        # NEXT_STEP: the slots whose episode ended in the last step, reset by the next one
        self._autoreset = np.zeros(self.num_envs, bool)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every slot, or those of ``options["reset_mask"]`` ([B] bool); the other
        options pin the start (``episode``, ``start``)."""
        mask = None
        if isinstance(options, Mapping) and "reset_mask" in options:
            options = dict(options)
            mask = _reset_mask(options, self.num_envs)
        pin = reset_pins(options, type(self).__name__)
        if seed is not None:
            self.task.sim.reseed(seed)
        self.task.reset(mask, **pin)
        if mask is None:
            self._autoreset[:] = False
        else:
            self._autoreset[mask] = False
        return self.task.observe().copy(), {}

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if self.autoreset_mode is AutoresetMode.SAME_STEP:
            return self._step_same(actions)
        task = self.task
        physical = task.physical_action(actions)
        stepped = np.ones(self.num_envs, bool)
        if self.autoreset_mode is AutoresetMode.NEXT_STEP:
            if self._autoreset.any():
                task.reset(self._autoreset)
                stepped = ~self._autoreset
        else:
            finished = task.sim.needs_reset
            if finished.any():
                raise ConfigError(
                    f"EgoReplayVectorEnv.step: slots {np.flatnonzero(finished).tolist()} finished "
                    "and autoreset_mode is DISABLED; reset them with "
                    "reset(options={'reset_mask': mask}) before stepping"
                )
        reward, terminated, truncated, terms = task.step(
            physical, None if stepped.all() else stepped
        )
        reward = np.where(stepped, reward, 0.0)
        terminated = terminated & stepped
        truncated = truncated & stepped
        infos: dict[str, Any] = {}
        for name, value in {**terms, "collision": task.collided().copy()}.items():
            infos[name], infos[f"_{name}"] = value, stepped
        self._autoreset = terminated | truncated
        return task.observe().copy(), reward, terminated, truncated, infos

    def _step_same(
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


def make_vector_env(
    num_envs: int = 1, log: LogsArg = DEFAULT_LOG, **kwargs: Any
) -> EgoReplayVectorEnv:
    """The vector entry point of ``emdp_drive/EgoReplay-v0``:
    ``gymnasium.make_vec(ENV_ID, num_envs, vectorization_mode="vector_entry_point", log=...)``
    builds one batched :class:`EgoReplayVectorEnv` (the packaged default log when ``log`` is
    not given); the other keywords are its own."""
    return EgoReplayVectorEnv(log, num_envs, **kwargs)
