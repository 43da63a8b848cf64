"""Batched driving envs: per-env reference, compiled = NumPy, SB3 and gymnasium contracts."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive import _fused
from emdp_drive.env import DrivingTask, EgoReplayEnv
from emdp_drive.errors import ActionError, ConfigError
from emdp_drive.shaping import (
    CollisionTermination,
    DivergenceTermination,
    ProximityCost,
    position_log_distance,
)
from emdp_drive.synthetic import lane_change_log
from emdp_drive.vec_env import EgoReplayVecEnv
from emdp_drive.vector import EgoReplayVectorEnv

TERMS = dict(
    reward_terms=(position_log_distance(heading_weight=0.5), ProximityCost(weight=0.7)),
    terminations=(CollisionTermination(), DivergenceTermination(max_distance=8.0)),
)


@pytest.fixture(scope="module")
def logs():
    return [lane_change_log(seed=s, duration=12.0, vehicles_per_lane=3 + s) for s in range(3)]


def pinned_starts(task, rng):
    episodes = rng.integers(0, task.demos.num_episodes, task.num_slots)
    starts = np.array([rng.integers(0, task.demos.lengths[e] - 1) for e in episodes])
    return episodes, starts


def run_batched(task, episodes, starts, actions):
    for b in range(task.num_slots):  # pin each slot's start (test set-up, not the step)
        mask = np.zeros(task.num_slots, bool)
        mask[b] = True
        task.reset(mask, episode=episodes[b], start=starts[b])
    trace = []
    finished = np.zeros(task.num_slots, bool)
    for step_actions in actions:
        reward, terminated, truncated, terms = (
            task.step(task.physical_action(step_actions)) if not finished.any() else (None,) * 4
        )
        if reward is None:
            break
        trace.append(
            (
                task.observe().copy(),
                reward.copy(),
                terminated.copy(),
                truncated.copy(),
                {k: v.copy() for k, v in terms.items()},
            )
        )
        finished |= terminated | truncated
    return trace


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_batched_equals_a_loop_of_single_envs(logs, backend):
    if backend == "numba" and not _fused.AVAILABLE:
        pytest.fail("numba is part of the dev environment and must import")
    rng = np.random.default_rng(0)
    task = DrivingTask(logs, ego="all", num_slots=6, backend=backend, **TERMS)
    episodes, starts = pinned_starts(task, rng)
    actions = rng.uniform(-1, 1, (40, 6, 2))
    batched = run_batched(task, episodes, starts, actions)
    for b in range(6):  # the readable reference: one EgoReplayEnv per slot
        env = EgoReplayEnv(logs, ego="all", backend="numpy", **TERMS)
        obs, _ = env.reset(options={"episode": int(episodes[b]), "start": int(starts[b])})
        for k, (obs_b, reward_b, term_b, trunc_b, terms_b) in enumerate(batched):
            obs, reward, terminated, truncated, info = env.step(actions[k, b])
            np.testing.assert_allclose(obs, obs_b[b], rtol=0, atol=1e-6)
            np.testing.assert_allclose(reward, reward_b[b], rtol=1e-9, atol=1e-9)
            assert terminated == term_b[b] and truncated == trunc_b[b]
            for name, value in info["reward_terms"].items():
                np.testing.assert_allclose(value, terms_b[name][b], atol=1e-9)
            if terminated or truncated:
                break


def test_compiled_path_equals_numpy_path_on_a_large_batch(logs):
    rng = np.random.default_rng(1)
    numpy_task = DrivingTask(logs, ego="all", num_slots=300, backend="numpy", seed=4, **TERMS)
    numba_task = DrivingTask(logs, ego="all", num_slots=300, backend="numba", seed=4, **TERMS)
    assert numba_task.backend == "numba" and numpy_task.backend == "numpy"
    numpy_task.reset()
    numba_task.reset()
    np.testing.assert_array_equal(numpy_task.observe(), numba_task.observe())
    for _ in range(60):
        actions = rng.uniform(-1, 1, (300, 2))
        a = numpy_task.step(numpy_task.physical_action(actions))
        b = numba_task.step(numba_task.physical_action(actions))
        np.testing.assert_allclose(numpy_task.sim.responsive, numba_task.sim.responsive, atol=1e-9)
        np.testing.assert_allclose(numpy_task.observe(), numba_task.observe(), atol=1e-6)
        np.testing.assert_allclose(a[0], b[0], atol=1e-9)
        for x, y in zip(a[1:3], b[1:3], strict=True):
            np.testing.assert_array_equal(x, y)
        assert a[3].keys() == b[3].keys()
        np.testing.assert_array_equal(numpy_task.collided(), numba_task.collided())
        done = a[1] | a[2]
        numpy_task.reset(done)
        numba_task.reset(done)


def test_auto_backend_falls_back_for_custom_terms(logs):
    class Custom:
        name = "custom"

        def __call__(self, transition):
            return np.zeros(transition.responsive.shape[0])

    assert DrivingTask(logs, reward_terms=(Custom(),)).backend == "numpy"
    with pytest.raises(ConfigError, match="built-in terms"):
        DrivingTask(logs, reward_terms=(Custom(),), backend="numba")


def test_sb3_autoreset_contract(logs):
    env = EgoReplayVecEnv(logs[0], num_envs=4, ego="all", seed=0)
    obs = env.reset()
    assert obs.shape == (4, env.observation_space.shape[0])
    seen_truncated = seen_terminated = False
    rng = np.random.default_rng(0)
    for _ in range(400):
        task = env.task
        actions = np.where(rng.random((4, 1)) < 0.05, -1.0, env.expert_action())
        step_index_before = task.sim.step_index.copy()
        episode_before = task.sim.episode.copy()
        obs, rewards, dones, infos = env.step(actions)
        for i in np.flatnonzero(dones):
            info = infos[i]
            final = info["terminal_observation"]
            # the final observation is the last of the finished episode, not the new one
            assert not np.array_equal(final, obs[i])
            assert info["TimeLimit.truncated"] == (
                step_index_before[i] + 1 >= task.demos.lengths[episode_before[i]] - 1
                and not info["collision"]
            )
            seen_truncated |= info["TimeLimit.truncated"]
            seen_terminated |= not info["TimeLimit.truncated"]
            # the returned observation is the first of the next episode: the expert's start state
            np.testing.assert_allclose(task.sim.responsive[i], task.sim.expert[i])
        for i in np.flatnonzero(~dones):
            assert "terminal_observation" not in infos[i]
        assert rewards.dtype == np.float32 and dones.dtype == bool
    assert seen_truncated, "some episodes reached the log's end"


def test_terminal_observation_matches_a_manual_step(logs):
    env = EgoReplayVecEnv(logs[0], num_envs=2, ego="all", seed=0, backend="numpy")
    env.reset()
    task = env.task
    for b, start in enumerate([task.demos.lengths[0] - 2, 0]):
        mask = np.arange(2) == b
        task.reset(mask, episode=0, start=int(start))
    single = EgoReplayEnv(logs[0], ego="all", backend="numpy")
    single.reset(options={"episode": 0, "start": int(task.demos.lengths[0] - 2)})
    expected_final, *_ = single.step(np.zeros(2))
    _, _, dones, infos = env.step(np.zeros((2, 2)))
    assert dones.tolist() == [True, False]
    np.testing.assert_allclose(infos[0]["terminal_observation"], expected_final, atol=1e-6)
    assert infos[0]["TimeLimit.truncated"] is True


def test_sb3_trains_and_wraps(logs):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    env = VecNormalize(VecMonitor(EgoReplayVecEnv(logs, num_envs=4, ego="all", seed=0)))
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    actions, _ = model.predict(env.reset(), deterministic=True)
    assert actions.shape == (4, 2)


def test_same_seed_same_batched_rollout(logs):
    def rollout(seed):
        env = EgoReplayVecEnv(logs, num_envs=5, ego="all", seed=seed)
        out = [env.reset()]
        rng = np.random.default_rng(0)
        for _ in range(80):
            obs, rewards, _dones, _ = env.step(rng.uniform(-1, 1, (5, 2)))
            out += [obs.ravel(), rewards]
        return np.concatenate([np.asarray(a, np.float64).ravel() for a in out]).tobytes()

    assert rollout(3) == rollout(3)
    assert rollout(3) != rollout(4)


def test_vec_env_rejects_bad_actions(logs):
    env = EgoReplayVecEnv(logs[0], num_envs=3, seed=0)
    env.reset()
    with pytest.raises(ActionError, match="shape"):
        env.step(np.zeros((2, 2)))
    with pytest.raises(ActionError, match="NaN"):
        env.step(np.full((3, 2), np.nan))


def test_gymnasium_vector_env_same_step_autoreset(logs):
    env = EgoReplayVectorEnv(logs[0], num_envs=3, ego="all", seed=0)
    obs, _ = env.reset(seed=1)
    assert env.observation_space.shape == (3, env.single_observation_space.shape[0])
    finished = 0
    for _ in range(300):
        obs, _rewards, terminated, truncated, infos = env.step(env.task.expert_action())
        done = terminated | truncated
        if done.any():
            finished += int(done.sum())
            assert infos["_final_obs"].tolist() == done.tolist()
            for i in np.flatnonzero(done):
                assert infos["final_obs"][i].shape == env.single_observation_space.shape
        assert "log_distance" in infos and infos["log_distance"].shape == (3,)
        assert env.observation_space.contains(obs.astype(np.float32))
    assert finished > 0


def test_without_numba_auto_falls_back_to_numpy(logs, monkeypatch):
    monkeypatch.setattr(_fused, "AVAILABLE", False)
    assert DrivingTask(logs, **TERMS).backend == "numpy"
    with pytest.raises(ConfigError, match="needs numba"):
        DrivingTask(logs, backend="numba", **TERMS)
