"""γ-annealing: every copy of γ in SB3 is updated and the computed returns/advantages change."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from emdp_drive.baselines import training as tr
from emdp_drive.baselines.gamma import GammaAnnealingCallback, gamma_schedule, set_gamma
from emdp_drive.baselines.toy import kernel_log
from emdp_drive.errors import ConfigError

torch.set_num_threads(1)


def _ppo(normalize_reward: bool = True):
    log, _ = kernel_log(num_vehicles=3, num_steps=30, seed=0)
    venv = tr.driving_vec_env(log, 2, seed=0, ego="all", normalize_reward=normalize_reward)
    return tr.make_ppo(venv, seed=0, n_steps=32, batch_size=32, n_epochs=1, gamma=0.99)


def test_schedule_end_points_and_monotone():
    values = [gamma_schedule(p, 0.0, 0.99, 0.8) for p in np.linspace(0, 1, 21)]
    assert values[0] == pytest.approx(0.0)
    assert values[-1] == pytest.approx(0.99)
    assert gamma_schedule(0.8, 0.0, 0.99, 0.8) == pytest.approx(0.99)
    assert np.all(np.diff(values) >= -1e-12)
    # half way in log-horizon: horizon sqrt(1 * 100) = 10 -> gamma 0.9
    assert gamma_schedule(0.4, 0.0, 0.99, 0.8) == pytest.approx(0.9)
    assert gamma_schedule(0.5, 0.0, 0.99, 1.0, shape="linear") == pytest.approx(0.495)
    with pytest.raises(ConfigError):
        gamma_schedule(0.5, 0.0, 0.99, 1.0, shape="cosine")


def test_set_gamma_updates_every_copy():
    model = _ppo()
    touched = set_gamma(model, 0.3)
    assert model.gamma == 0.3
    assert model.rollout_buffer.gamma == 0.3
    assert model.get_env().gamma == 0.3  # VecNormalize's return estimate
    assert {"model.gamma", "model.rollout_buffer.gamma", "VecNormalize.gamma"} <= set(touched)
    with pytest.raises(ConfigError):
        set_gamma(model, 1.5)


def test_advantages_follow_gamma():
    """Same rollout, two γ: SB3's returns change, and γ = 0 gives returns = rewards."""
    model = _ppo(normalize_reward=False)
    _, callback = model._setup_learn(64, None)
    model.collect_rollouts(model.env, callback, model.rollout_buffer, n_rollout_steps=model.n_steps)
    buffer = model.rollout_buffer
    rewards = buffer.rewards.copy()
    values = torch.as_tensor(buffer.values[-1])
    dones = np.zeros(buffer.n_envs)

    set_gamma(model, 0.0)
    buffer.compute_returns_and_advantage(last_values=values, dones=dones)
    returns_zero = buffer.returns.copy()
    set_gamma(model, 0.99)
    buffer.compute_returns_and_advantage(last_values=values, dones=dones)
    returns_high = buffer.returns.copy()

    np.testing.assert_allclose(returns_zero, rewards, rtol=1e-5, atol=1e-5)
    assert np.max(np.abs(returns_high - returns_zero)) > 1.0


def test_callback_anneals_during_learn():
    model = _ppo()
    callback = GammaAnnealingCallback(start=0.0, end=0.9, fraction=1.0, shape="linear")
    model.learn(32 * 2 * 4, callback=callback)  # 4 rollouts of 2 envs x 32 steps
    gammas = [g for _, g in callback.history]
    assert gammas[0] == pytest.approx(0.0)
    assert len(gammas) >= 4
    assert np.all(np.diff(gammas) >= 0) and gammas[-1] > gammas[2] > 0.0
    # the last rollout was computed with the last γ, in the buffer and the model alike
    assert model.rollout_buffer.gamma == pytest.approx(gammas[-1])
    assert model.gamma == pytest.approx(gammas[-1])
    with pytest.raises(ConfigError):
        GammaAnnealingCallback(start=0.0, end=1.0)
