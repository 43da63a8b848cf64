"""γ-annealing (paper Sec. 4): move the discount from the BC regime (γ≈0) to the RL regime (γ≈0.99).

At γ = 0 the eMDP rewards the action that is greedy with respect to the next expert state, the
short-horizon expert (the regime that App. E compares with BC); near γ = 1 it rewards following
the long-horizon expert, which also fixes drifts that compound. Annealing starts with the easy
problem and ends with the right one.

Stable-Baselines3 keeps copies of γ in several objects, and a callback that only set
``model.gamma`` would leave the advantages unchanged. :func:`set_gamma` updates every copy that
SB3 2.9 reads while training:

* ``model.gamma``: on-policy algorithms bootstrap time-limit truncations with it
  (``OnPolicyAlgorithm.collect_rollouts``); off-policy ones use it in their TD targets;
* ``model.rollout_buffer.gamma``: GAE and returns (``RolloutBuffer.compute_returns_and_advantage``);
* ``model.replay_buffer.gamma`` and ``model.replay_buffer_kwargs["gamma"]``: n-step replay
  (``NStepReplayBuffer``) and the kwargs it is rebuilt from;
* ``VecNormalize.gamma`` anywhere in the env's wrapper chain (its return estimate for reward
  scaling).
"""

from __future__ import annotations

import math
from typing import Any

from ..errors import ConfigError, import_extra

__all__ = ["GammaAnnealingCallback", "gamma_schedule", "set_gamma"]


def set_gamma(model: Any, gamma: float) -> list[str]:
    """Set the discount of ``model`` (an SB3 algorithm) everywhere SB3 caches it.

    Returns the names of the attributes that were set (for logging and tests).
    """
    gamma = float(gamma)
    if not (math.isfinite(gamma) and 0.0 <= gamma <= 1.0):
        raise ConfigError(f"set_gamma: 'gamma' must be in [0, 1], got {gamma}")
    touched = []
    if hasattr(model, "gamma"):
        model.gamma = gamma
        touched.append("model.gamma")
    for name in ("rollout_buffer", "replay_buffer"):
        buffer = getattr(model, name, None)
        if buffer is not None and hasattr(buffer, "gamma"):
            buffer.gamma = gamma
            touched.append(f"model.{name}.gamma")
    kwargs = getattr(model, "replay_buffer_kwargs", None)
    if isinstance(kwargs, dict) and "gamma" in kwargs:
        kwargs["gamma"] = gamma
        touched.append("model.replay_buffer_kwargs['gamma']")
    env = model.get_env() if hasattr(model, "get_env") else None
    depth = 0
    while env is not None and depth < 32:
        if type(env).__name__ == "VecNormalize" and hasattr(env, "gamma"):
            env.gamma = gamma
            touched.append("VecNormalize.gamma")
        env = getattr(env, "venv", None)
        depth += 1
    if not touched:
        raise ConfigError(f"set_gamma: {type(model).__name__} has no discount factor to set")
    return touched


def gamma_schedule(
    progress: float, start: float, end: float, fraction: float, shape: str = "log_horizon"
) -> float:
    """γ after ``progress`` in [0, 1] of training; reaches ``end`` at ``progress = fraction``.

    ``shape="linear"`` interpolates γ itself; ``"log_horizon"`` (default) interpolates the log
    of the effective horizon ``h = 1 / (1 - γ)``, so every factor of ten in horizon gets the
    same share of training (0 -> 0.99 passes γ = 0.9, h = 10, half way; a linear γ would still
    be at 0.495, h ≈ 2, and spend the whole run in the short-horizon regime but the end).
    """
    if shape not in ("linear", "log_horizon"):
        raise ConfigError(
            f"gamma_schedule: 'shape' must be 'linear' or 'log_horizon', got {shape!r}"
        )
    u = 1.0 if fraction <= 0 else min(max(progress / fraction, 0.0), 1.0)
    if shape == "linear":
        return start + (end - start) * u
    log_start = -math.log1p(-start)
    log_end = -math.log1p(-end)
    return 1.0 - math.exp(-(log_start + (log_end - log_start) * u))


def _base_callback() -> type:
    callbacks = import_extra(
        "stable_baselines3.common.callbacks",
        "GammaAnnealingCallback needs stable-baselines3: pip install 'emdp_drive[train]'",
    )
    return callbacks.BaseCallback


class GammaAnnealingCallback(_base_callback()):  # type: ignore[misc]
    """An SB3 callback that anneals γ from ``start`` to ``end`` over training.

    γ is set at the start of every rollout (and before training starts), so each rollout is
    collected, bootstrapped and turned into advantages with one γ. Logged as ``train/gamma``.

    Args:
        start: γ at the start (the BC regime; 0 is allowed).
        end: γ at ``fraction`` of the run and after (the RL regime, < 1).
        fraction: share of ``total_timesteps`` over which γ moves.
        shape: ``"log_horizon"`` (linear in ``log 1/(1-γ)``) or ``"linear"`` (linear in γ).
    """

    def __init__(
        self,
        start: float = 0.0,
        end: float = 0.99,
        fraction: float = 0.8,
        shape: str = "log_horizon",
        verbose: int = 0,
    ) -> None:
        super().__init__(verbose)
        for name, value in (("start", start), ("end", end)):
            if not (math.isfinite(value) and 0.0 <= value < 1.0):
                raise ConfigError(
                    f"GammaAnnealingCallback: field {name!r} must be in [0, 1), got {value}"
                )
        if not (math.isfinite(fraction) and 0.0 <= fraction <= 1.0):
            raise ConfigError(
                f"GammaAnnealingCallback: field 'fraction' must be in [0, 1], got {fraction}"
            )
        gamma_schedule(0.0, start, end, fraction, shape)  # validates 'shape'
        self.start, self.end, self.fraction, self.shape = (
            float(start),
            float(end),
            float(fraction),
            shape,
        )
        self.history: list[tuple[int, float]] = []
        self._total = 1

    def current_gamma(self) -> float:
        """γ for the model's current timestep."""
        done = self.model.num_timesteps - getattr(self.model, "_num_timesteps_at_start", 0)
        total = max(self._total - getattr(self.model, "_num_timesteps_at_start", 0), 1)
        return gamma_schedule(done / total, self.start, self.end, self.fraction, self.shape)

    def _apply(self) -> None:
        gamma = self.current_gamma()
        set_gamma(self.model, gamma)
        self.history.append((int(self.model.num_timesteps), gamma))
        self.logger.record("train/gamma", gamma)

    def _on_training_start(self) -> None:
        self._total = int(
            getattr(self.model, "_total_timesteps", 0) or self.locals.get("total_timesteps", 1)
        )
        self._apply()

    def _on_rollout_start(self) -> None:
        self._apply()

    def _on_step(self) -> bool:
        return True
