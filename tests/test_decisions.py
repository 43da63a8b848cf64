"""History features, decisions every few steps on a reference, and twin envs (issue 13)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.decisions import DecisionPolicy, DecisionVecEnv, TwinAdvantages
from emdp_drive.baselines.history import ACCEL_SCALE, YAW_SCALE, HistoryPolicy, HistoryTracker
from emdp_drive.baselines.reference import IDMPolicy
from emdp_drive.envs import DrivingTask
from emdp_drive.errors import ConfigError
from emdp_drive.synthetic import lane_change_log

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def log():
    return lane_change_log(duration=12.0, seed=3)


def _pinned(log, pins, **kwargs):
    task = DrivingTask(log, ego="all", num_slots=len(pins), terminations=(), **kwargs)
    task.reset(None, episode=np.array([p[0] for p in pins]), start=np.array([p[1] for p in pins]))
    return task


class _Linear:
    """A fixed deterministic learner: actions a smooth function of the observation."""

    def __init__(self, size: int, seed: int = 0) -> None:
        self.w = np.random.default_rng(seed).normal(0, 0.05, (size, 2)).astype(np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.tanh(np.asarray(obs, np.float32) @ self.w), None


def test_history_at_a_reset_is_the_logged_past(log):
    task = _pinned(log, [(0, 30), (1, 0), (2, 55)])
    tracker = HistoryTracker(task, (0.5, 1.0))
    tracker.update()
    features = tracker.features()
    info = task.demos.episode_info
    for slot, (episode, start) in enumerate([(0, 30), (1, 0), (2, 55)]):
        column = info["ego_column"][episode]
        now = info["start_step"][episode] + start
        for k, lag in enumerate((5, 10)):
            before = max(now - lag, 0)  # the vehicle is in the log from step 0 here
            accel = (log.speed[now, column] - log.speed[before, column]) / (lag * log.dt)
            turn = np.angle(np.exp(1j * (log.heading[now, column] - log.heading[before, column])))
            assert features[slot, k] == pytest.approx(accel / ACCEL_SCALE, abs=1e-4)
            assert features[slot, 2 + k] == pytest.approx(
                turn / (lag * log.dt) / YAW_SCALE, abs=1e-4
            )
    # slot 1 starts at the vehicle's first logged step: nothing before it, so no motion
    np.testing.assert_allclose(features[1], 0.0, atol=1e-6)


def test_history_follows_the_simulated_ego(log):
    task = _pinned(log, [(0, 0), (3, 10)])
    tracker = HistoryTracker(task, (0.3,))
    tracker.update()
    accel = np.array([[0.5, 0.0], [-0.5, 0.0]])  # normalised: +-1.5 m/s^2 with the default kernel
    for _ in range(3):
        task.step(task.physical_action(accel))
        tracker.update()
    physical = task.physical_action(accel)[:, 0]
    np.testing.assert_allclose(tracker.features()[:, 0], physical / ACCEL_SCALE, atol=1e-4)


def test_decisions_on_a_zero_learner_are_the_reference(log):
    """repeat 1, a zero residual: the agent is IDM, step for step, in training and evaluation."""
    pins = [(e, 0) for e in range(4)]
    task = _pinned(log, pins)
    zero = DecisionPolicy(_Zero(), reference=IDMPolicy)
    a = ev.summarise(ev.run_episodes_batched(zero, task, pins, max_steps=40))
    b = ev.summarise(ev.run_episodes_batched(IDMPolicy(task), task, pins, max_steps=40))
    assert a == b
    venv = DecisionVecEnv(log, 3, seed=0, reference=IDMPolicy, ego="all", terminations=())
    obs = venv.reset()
    assert obs.shape == (3, venv.task.observation_config.size)
    idm = IDMPolicy(venv.task)
    for _ in range(5):
        expected_action = idm.predict(venv.task.observe())[0]
        before = venv.task.sim.responsive.copy()
        venv.step(np.zeros((3, 2), np.float32))
        manual = venv.task.kernel.forward(before, venv.task.physical_action(expected_action))
        moved = venv.task.sim.step_index > 0  # not reset in between
        np.testing.assert_allclose(venv.task.sim.responsive[moved], manual[moved], atol=1e-9)


class _Zero:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 2), np.float32), None


def test_held_decisions_in_evaluation_replay_the_training_env(log):
    """repeat 3 with history: DecisionPolicy on a pinned task follows DecisionVecEnv exactly."""
    kwargs = {"ego": "all", "terminations": ()}
    venv = DecisionVecEnv(
        log, 2, seed=5, reference=IDMPolicy, repeat=3, history=(0.5, 1.0), **kwargs
    )
    obs = venv.reset()
    learner = _Linear(obs.shape[1])
    pins = [
        (int(e), int(s)) for e, s in zip(venv.task.sim.episode, venv.task.sim.start, strict=True)
    ]
    states = []
    for _ in range(4):
        action, _ = learner.predict(obs)
        obs, _, dones, _ = venv.step(action)
        assert not dones.any()  # the pinned episodes are long enough
        states.append(venv.task.sim.responsive.copy())
    policy = DecisionPolicy(learner, reference=IDMPolicy, repeat=3, history=(0.5, 1.0))
    task = _pinned(log, pins)
    bound = policy.for_task(task)
    for step in range(12):
        action, _ = bound.predict(task.observe())
        task.step(task.physical_action(action))
        if step % 3 == 2:
            np.testing.assert_allclose(task.sim.responsive, states[step // 3], atol=1e-9)


def test_twins_share_their_episodes_and_the_advantage_is_the_difference(log):
    venv = DecisionVecEnv(log, 6, seed=1, twins=True, ego="all", terminations=(), window=8)
    venv.reset()
    sim = venv.task.sim
    for _ in range(30):  # several auto-resets (8-step windows)
        np.testing.assert_array_equal(sim.episode[:3], sim.episode[3:])
        np.testing.assert_array_equal(sim.step_index[:3], sim.step_index[3:])
        venv.step(np.random.default_rng(0).uniform(-0.2, 0.2, (6, 2)).astype(np.float32))

    class Buffer:
        returns = np.arange(12.0).reshape(2, 6)
        advantages = np.zeros((2, 6), np.float32)

    class Model:
        rollout_buffer = Buffer()

    callback = TwinAdvantages()
    callback.model = Model()
    callback._on_rollout_end()
    np.testing.assert_allclose(Model.rollout_buffer.advantages, [[-3, -3, -3, 3, 3, 3]] * 2)


def test_history_policy_and_bad_arguments(log):
    task = _pinned(log, [(0, 0), (1, 0)])
    with pytest.raises(ConfigError, match="lags"):
        HistoryTracker(task, (0.0,))
    with pytest.raises(ConfigError, match="bind it"):
        HistoryPolicy(_Zero()).predict(task.observe())
    with pytest.raises(ConfigError, match="repeat"):
        DecisionVecEnv(log, 2, repeat=0, ego="all")
    with pytest.raises(ConfigError, match="even"):
        DecisionVecEnv(log, 3, twins=True, ego="all")
    with pytest.raises(ConfigError, match="not in the observation"):
        DecisionVecEnv(log, 2, features=("speed", "warp_drive"), ego="all")
    bound = HistoryPolicy(_Zero(), lags=(0.5,)).for_task(task)
    action, _ = bound.predict(task.observe())
    assert action.shape == (2, 2)
    with pytest.raises(ConfigError, match=r"\[B, F\]"):
        bound.predict(task.observe()[:1])
    venv = DecisionVecEnv(log, 2, seed=0, features=("speed", "lead_gap"), ego="all")
    assert venv.reset().shape == (2, 2)
    assert tr.driving_vec_env  # the plain factory is untouched


def test_start_history_holds_the_logged_past_and_the_horizon_gates_the_residual(log):
    task = _pinned(log, [(0, 30), (2, 40)])
    tracker = HistoryTracker(task, (0.5,), mode="start")
    tracker.update()
    first = tracker.features().copy()
    assert first.shape == (2, 3) and np.all(first[:, 2] == 0)
    for _ in range(4):
        task.step(task.physical_action(np.array([[0.8, 0.0], [-0.8, 0.0]])))
        tracker.update()
    later = tracker.features()
    np.testing.assert_array_equal(later[:, :2], first[:, :2])  # held: the agent's own motion
    np.testing.assert_allclose(later[:, 2], 0.4 / 10.0, atol=1e-6)  # 4 steps of 0.1 s
    # a residual gated to the first 0.3 s: IDM itself from the 4th step on
    pins = [(0, 30), (2, 40)]
    one = DecisionPolicy(_Constant(0.5), reference=IDMPolicy, horizon=0.3).for_task(
        _pinned(log, pins)
    )
    idm_task = _pinned(log, pins)
    idm = IDMPolicy(idm_task)
    for step in range(6):
        action, _ = one.predict(one.task.observe())
        expected, _ = idm.predict(one.task.observe())
        if step >= 3:
            np.testing.assert_allclose(action, expected, atol=1e-7)
        else:
            np.testing.assert_allclose(action, np.clip(expected + 0.5, -1, 1), atol=1e-6)
        one.task.step(one.task.physical_action(action))


class _Constant:
    def __init__(self, value: float) -> None:
        self.value = value

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.full((len(obs), 2), self.value, np.float32), None


def test_antithetic_policy_mirrors_the_noise_of_twins(log):
    from emdp_drive.baselines.decisions import AntitheticPolicy

    venv = DecisionVecEnv(log, 4, seed=0, twins=True, ego="all", terminations=())
    model = tr.make_ppo(venv, seed=0, n_steps=16, batch_size=32, policy=AntitheticPolicy)
    obs = torch.as_tensor(venv.reset())
    with torch.no_grad():
        actions, _, _ = model.policy(obs)
        mean = model.policy.get_distribution(obs).distribution.mean
    noise = (actions - mean).numpy()
    np.testing.assert_allclose(noise[:2], -noise[2:], atol=1e-6)
    assert np.abs(noise).min() > 0
    model.learn(64)  # trains like MlpPolicy


def test_decision_policy_gives_the_same_episodes_one_by_one_and_batched(log):
    pins = [(0, 3), (2, 10), (4, 0)]
    task = _pinned(log, pins)
    learner = _Linear(HistoryTracker(task).size + task.observation_config.size, seed=2)
    policy = DecisionPolicy(learner, reference=IDMPolicy, repeat=2, history=(0.5, 1.0, 2.0))
    env = tr.driving_env(log, ego="all", seed=0)
    single = ev.run_episodes(policy, env, pins, max_steps=25)
    batched = ev.run_episodes_batched(policy, _pinned(log, pins), pins, max_steps=25)
    for a, b in zip(single, batched, strict=True):
        assert a.ade == pytest.approx(b.ade, rel=1e-5) and a.length == b.length
