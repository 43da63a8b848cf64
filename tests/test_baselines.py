"""Behaviour cloning and the reference policies."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.bc import (
    BCConfig,
    BehaviourCloning,
    driving_expert_pairs,
    game_expert_pairs,
)
from emdp_drive.baselines.reference import (
    ConstantVelocityPolicy,
    ExpertReplayPolicy,
    RandomPolicy,
    reference_policies,
)
from emdp_drive.baselines.toy import kernel_log
from emdp_drive.errors import ConfigError

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def toy():
    log, actions = kernel_log(num_vehicles=6, num_steps=60, seed=0)
    return log, actions, tr.driving_env(log, ego="all", seed=0)


def test_inverse_pairs_are_the_generating_actions(toy):
    _log, actions, env = toy
    observations, pairs = driving_expert_pairs(env)
    kernel = env.unwrapped.task.kernel
    # episodes are the vehicles in column order, steps in time order
    expected = kernel.normalise_action(actions.transpose(1, 0, 2).reshape(-1, 2))
    assert observations.shape == (6 * 59, env.observation_space.shape[0])
    np.testing.assert_allclose(pairs, expected, atol=1e-4)
    # the observation is the env's own at the logged state
    obs, _ = env.reset(options={"episode": 2, "start": 7})
    np.testing.assert_allclose(observations[2 * 59 + 7], obs, atol=1e-6)


def test_bc_recovers_representable_expert(toy):
    """The controller is a function of observed speed and heading, so BC can fit it."""
    _, _, env = toy
    observations, actions = driving_expert_pairs(env)
    bc = BehaviourCloning.for_env(
        env, BCConfig(epochs=150, batch_size=64, learning_rate=3e-3, seed=0)
    )
    losses = bc.fit(observations, actions)
    predicted, _ = bc.predict(observations)
    assert losses[-1] < 0.05 * losses[0]
    assert np.mean(np.abs(predicted - actions)) < 0.02
    pins = ev.evaluation_pins(env)
    bc_return = ev.summarise(ev.run_episodes(bc, env, pins))["return"]
    constant = ev.summarise(ev.run_episodes(ConstantVelocityPolicy(env), env, pins))["return"]
    assert bc_return > 0.3 * constant  # returns are negative: much closer to 0


def test_bc_save_load_same_actions(toy, tmp_path):
    _, _, env = toy
    observations, actions = driving_expert_pairs(env)
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=2, seed=1))
    bc.fit(observations, actions)
    path = bc.save(tmp_path / "bc.pt")
    loaded = BehaviourCloning.load(path)
    np.testing.assert_array_equal(loaded.predict(observations)[0], bc.predict(observations)[0])
    assert loaded.history == bc.history
    assert list(tmp_path.iterdir()) == [path]  # no temp file left behind
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(ConfigError, match="junk.pt"):
        BehaviourCloning.load(tmp_path / "junk.pt")


def test_bc_rejects_bad_data(toy):
    _, _, env = toy
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=1))
    with pytest.raises(ConfigError, match="observations"):
        bc.fit(np.zeros((4, 3), np.float32), np.zeros((4, 2), np.float32))
    with pytest.raises(ConfigError, match="finite"):
        bc.fit(np.zeros((4, env.observation_space.shape[0]), np.float32), np.full((4, 2), np.nan))


def test_reference_policies_order(toy):
    _, _, env = toy
    pins = ev.evaluation_pins(env)
    returns = {
        name: ev.summarise(ev.run_episodes(p, env, pins))["return"]
        for name, p in reference_policies(env, seed=0).items()
    }
    assert returns["expert-replay"] > -0.5  # ~0: the kernel reproduces its own log
    assert returns["expert-replay"] > returns["constant-velocity"] > returns["random"]


def test_reference_predict_shapes(toy):
    _, _, env = toy
    obs, _ = env.reset(seed=3)
    batch = np.stack([obs, obs, obs])
    assert ConstantVelocityPolicy(env).predict(obs)[0].shape == (2,)
    assert ConstantVelocityPolicy(env).predict(batch)[0].shape == (3, 2)
    first = RandomPolicy(env, seed=5).predict(batch)[0]
    np.testing.assert_array_equal(first, RandomPolicy(env, seed=5).predict(batch)[0])
    assert np.all(np.abs(first) <= 1)
    action, state = ExpertReplayPolicy(env).predict(obs)
    assert action.shape == (2,) and state is None
    np.testing.assert_allclose(action, env.unwrapped.expert_action())
    with pytest.raises(ConfigError):
        ConstantVelocityPolicy(env).predict(np.zeros(3))


def test_game_pairs_use_demonstrator_actions():
    from emdp_drive.games import record_demonstrations

    recording = record_demonstrations("pong", n=2, max_len=40, seed=0)
    env = tr.game_env("pong", recording, seed=0, obs="objects")
    observations, actions = game_expert_pairs(env)
    total = int(np.sum(recording.lengths - 1))
    assert observations.shape[0] == actions.shape[0] == total
    np.testing.assert_array_equal(
        actions[: recording.lengths[0] - 1], recording.demo_actions[0, : recording.lengths[0] - 1]
    )
    # expert replay through demo_to_agent reproduces the demonstration: return 0
    pins = ev.evaluation_pins(env)
    assert ev.summarise(ev.run_episodes(ExpertReplayPolicy(env), env, pins))[
        "return"
    ] == pytest.approx(0.0)
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=1))
    assert bc.num_actions == len(env.unwrapped.game.demo_actions)
    played, _ = bc.predict(observations[:5])
    assert set(played.tolist()) <= set(env.unwrapped.game.demo_to_agent(np.arange(3)).tolist())
