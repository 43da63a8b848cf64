"""The gymnasium vector env: gymnasium's autoreset modes, its own vector env as the reference,
and its vector wrappers on top."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from emdp_drive.envs import EgoReplayEnv, EgoReplayVectorEnv
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.wrappers.vector import (
    FlattenObservation,
    NormalizeObservation,
    RecordEpisodeStatistics,
)

from emdp_drive.errors import ConfigError
from emdp_drive.synthetic import lane_change_log

MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]


@pytest.fixture(scope="module")
def log():
    return lane_change_log(seed=0, duration=4.0, vehicles_per_lane=3)


def _actions(steps: int, num_envs: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    return rng.uniform(-0.3, 0.3, (steps, num_envs, 2)).astype(np.float32)


@pytest.mark.parametrize("mode", MODES)
def test_matches_gymnasium_sync_vector_env(log, mode):
    """One slot: our batched env gives what gymnasium's SyncVectorEnv over EgoReplayEnv gives,
    step for step, in every autoreset mode (the per-slot random stream is the same)."""
    ours = EgoReplayVectorEnv(log, num_envs=1, seed=3, autoreset_mode=mode, backend="numpy")
    reference = SyncVectorEnv(
        [lambda: EgoReplayEnv(log, seed=3, backend="numpy")], autoreset_mode=mode
    )
    assert ours.metadata["autoreset_mode"] is mode
    assert reference.metadata["autoreset_mode"] is mode
    obs, _ = ours.reset()
    ref_obs, _ = reference.reset()
    np.testing.assert_array_equal(obs, ref_obs)
    finished = 0
    for action in _actions(160, 1):
        obs, reward, terminated, truncated, infos = ours.step(action)
        ref_obs, ref_reward, ref_terminated, ref_truncated, ref_infos = reference.step(action)
        np.testing.assert_array_equal(obs, ref_obs)
        np.testing.assert_allclose(reward, ref_reward, rtol=1e-12)
        assert terminated.tolist() == ref_terminated.tolist()
        assert truncated.tolist() == ref_truncated.tolist()
        done = terminated | truncated
        if mode is AutoresetMode.SAME_STEP and done.any():
            assert infos["_final_obs"].tolist() == ref_infos["_final_obs"].tolist()
            np.testing.assert_array_equal(infos["final_obs"][0], ref_infos["final_obs"][0])
        if mode is AutoresetMode.DISABLED and done.any():
            mask = done.copy()
            obs, _ = ours.reset(options={"reset_mask": mask})
            ref_obs, _ = reference.reset(options={"reset_mask": mask.copy()})
            np.testing.assert_array_equal(obs, ref_obs)
        finished += int(done.sum())
    assert finished >= 2


def test_next_step_is_the_default_and_resets_on_the_following_step(log):
    env = EgoReplayVectorEnv(log, num_envs=3, ego="all", seed=0)
    assert env.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert type(env).metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    env.reset(seed=1)
    pending = np.zeros(3, bool)
    resets = 0
    for _ in range(200):
        obs, reward, terminated, truncated, infos = env.step(env.task.expert_action())
        assert np.all(reward[pending] == 0.0)
        assert not (terminated | truncated)[pending].any()
        assert infos["_log_distance"].tolist() == (~pending).tolist()
        assert env.observation_space.contains(obs)
        resets += int(pending.sum())
        pending = terminated | truncated
    assert resets > 0


def test_disabled_mode_refuses_to_step_a_finished_slot(log):
    env = EgoReplayVectorEnv(log, num_envs=2, seed=0, autoreset_mode="disabled")
    env.reset()
    with pytest.raises(ConfigError, match="reset_mask"):
        for _ in range(200):
            env.step(np.zeros((2, 2), np.float32))
    with pytest.raises(ConfigError, match="reset_mask"):
        env.reset(options={"reset_mask": [True, False]})
    with pytest.raises(ConfigError, match="autoreset_mode"):
        EgoReplayVectorEnv(log, num_envs=2, autoreset_mode="sometimes")


def test_gymnasium_vector_wrappers_run(log):
    """NormalizeObservation and FlattenObservation refuse SAME_STEP envs; on the default mode
    they run, and RecordEpisodeStatistics counts the episodes we count."""
    env = EgoReplayVectorEnv(log, num_envs=4, ego="all", seed=0)
    wrapped = RecordEpisodeStatistics(FlattenObservation(NormalizeObservation(env)))
    obs, _ = wrapped.reset(seed=0)
    assert obs.shape == (4, env.single_observation_space.shape[0])
    episodes, returns, ours = 0, np.zeros(4), []
    for action in _actions(120, 4):
        obs, reward, terminated, truncated, infos = wrapped.step(action)
        assert np.isfinite(obs).all()
        returns += reward
        done = terminated | truncated
        if done.any():
            episodes += int(done.sum())
            ours.extend(returns[done].tolist())
            returns[done] = 0.0
            np.testing.assert_allclose(infos["episode"]["r"][done], ours[-int(done.sum()) :])
    assert episodes > 0
    assert len(wrapped.return_queue) == min(episodes, wrapped.return_queue.maxlen)
    with pytest.raises(ValueError, match="NEXT_STEP or DISABLED"):
        NormalizeObservation(EgoReplayVectorEnv(log, num_envs=2, autoreset_mode="same_step"))


def test_gymnasium_vector_env_same_step_infos(log):
    env = EgoReplayVectorEnv(log, num_envs=3, ego="all", seed=0, autoreset_mode="same_step")
    env.reset(seed=1)
    finished = 0
    for _ in range(300):
        obs, _rewards, terminated, truncated, infos = env.step(env.task.expert_action())
        done = terminated | truncated
        if done.any():
            finished += int(done.sum())
            assert infos["_final_obs"].tolist() == done.tolist()
            assert infos["final_info"]["collision"].shape == (3,)
            for i in np.flatnonzero(done):
                assert infos["final_obs"][i].shape == env.single_observation_space.shape
        assert infos["log_distance"].shape == (3,)
        assert env.observation_space.contains(obs)
    assert finished > 0


def test_vector_env_passes_gymnasium_make_vec_checks(log):
    """gym.make_vec's vector entry point (its metadata checks warn on a missing mode)."""
    import warnings

    from emdp_drive.envs import ENV_ID, register

    register()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", log=log)
    assert isinstance(env, EgoReplayVectorEnv)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2, env.single_observation_space.shape[0])
