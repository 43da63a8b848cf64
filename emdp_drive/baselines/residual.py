"""Residual policies: a learner's action added to a reference policy's (Silver et al. 2018,
"Residual Policy Learning"), for training in the eMDP and for evaluating what was trained.

With the learner's output layer zeroed (:func:`~emdp_drive.baselines.training.zero_action_mean`)
the sum starts exactly at the reference (IDM, constant velocity...), so PPO begins from the
simulation-free bar it has to clear and learns only the corrections that raise the eMDP return.
Actions are in the env's normalised space; the sum is clipped to [-1, 1].
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ConfigError
from ._policy import Predictor

__all__ = ["ResidualPolicy", "ResidualVecEnv"]


def _check_scale(scale: float | tuple[float, ...]) -> np.ndarray:
    """The residual's scale per action component (a number applies to all)."""
    values = np.atleast_1d(np.asarray(scale, dtype=object))
    if values.ndim != 1 or any(
        isinstance(v, bool) or not isinstance(v, int | float | np.number) for v in values
    ):
        raise ConfigError(f"residual: 'scale' must be a number or one per action, got {scale!r}")
    out = values.astype(np.float32)
    if not (np.all(np.isfinite(out)) and np.all(out >= 0) and np.any(out > 0)):
        raise ConfigError(f"residual: 'scale' must be >= 0 (not all 0), got {scale!r}")
    return out


class ResidualPolicy(Predictor):
    """``predict(obs) = clip(reference(obs) + scale * learner(obs), -1, 1)``, like SB3's
    ``predict`` (one observation or a batch ``[B, F]``); ``scale`` is a number or one per
    action component (0 leaves that component to the reference)."""

    def __init__(
        self, learner: Any, reference: Any, scale: float | tuple[float, ...] = 1.0
    ) -> None:
        self.learner, self.reference, self.scale = learner, reference, _check_scale(scale)

    def _act(self, observation: Any, deterministic: bool) -> np.ndarray:
        base, _ = self.reference.predict(observation, deterministic=True)
        delta, _ = self.learner.predict(observation, deterministic=deterministic)
        total = np.asarray(base, np.float32) + self.scale * np.asarray(delta, np.float32)
        return np.clip(total, -1.0, 1.0).astype(np.float32)


def _wrapper_base() -> type:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    return VecEnvWrapper


class ResidualVecEnv(_wrapper_base()):  # type: ignore[misc]
    """An SB3 ``VecEnvWrapper`` whose agent acts as a residual: the wrapped env receives
    ``clip(reference(obs) + scale * action, -1, 1)`` for the observations the agent saw.

    The reference reads the same observations as the agent (put this wrapper *inside* any
    observation normalisation). Continuous actions only; ``scale`` as for
    :class:`ResidualPolicy`."""

    def __init__(self, venv: Any, reference: Any, scale: float | tuple[float, ...] = 1.0) -> None:
        import gymnasium as gym

        super().__init__(venv)
        if not isinstance(venv.action_space, gym.spaces.Box):
            raise ConfigError("ResidualVecEnv: needs continuous (Box) actions")
        self.reference, self.scale = reference, _check_scale(scale)
        if self.scale.size not in (1, venv.action_space.shape[-1]):
            raise ConfigError(
                f"ResidualVecEnv: 'scale' has {self.scale.size} entries for "
                f"{venv.action_space.shape[-1]} action components"
            )
        self._obs: np.ndarray | None = None

    def reset(self) -> Any:
        self._obs = self.venv.reset()
        return self._obs

    def step_async(self, actions: np.ndarray) -> None:
        if self._obs is None:
            raise ConfigError("ResidualVecEnv.step: call reset() first")
        base, _ = self.reference.predict(self._obs, deterministic=True)
        total = np.asarray(base, np.float32) + self.scale * np.asarray(actions, np.float32)
        self.venv.step_async(np.clip(total, -1.0, 1.0).astype(np.float32))

    def step_wait(self) -> Any:
        obs, rewards, dones, infos = self.venv.step_wait()
        self._obs = obs  # after an auto-reset: the new episode's first observation
        return obs, rewards, dones, infos
