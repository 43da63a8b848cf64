"""The packaged default log: the bare gymnasium ids run on it."""

from __future__ import annotations

import inspect
import os

import gymnasium as gym
import numpy as np
from emdp_drive.envs import ENV_ID, EgoReplayEnv, EgoReplayVectorEnv
from gymnasium.utils.env_checker import check_env

import emdp_drive  # noqa: F401  (registers the ids)
from emdp_drive.default_log import DEFAULT_LOG
from emdp_drive.log_replay import load_log


def test_default_log_is_a_small_sumo_highway_recording():
    assert os.path.getsize(DEFAULT_LOG) < 300_000
    log = load_log(DEFAULT_LOG)
    assert log.metadata["source"] == "sumo" and log.metadata["scenario"] == "highway"
    assert log.road is not None
    assert log.ids[log.ego] == "ego"
    assert log.valid[:, log.ego].sum() >= 300  # 30 s of the ego
    assert inspect.signature(EgoReplayEnv).parameters["log"].default == DEFAULT_LOG


def test_bare_gym_make_runs_and_passes_the_checker():
    env = gym.make(ENV_ID)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    steps = 0
    while True:
        obs, reward, terminated, truncated, _ = env.step(env.unwrapped.expert_action())
        steps += 1
        assert np.isfinite(reward)
        if terminated or truncated:
            break
    assert truncated and steps > 1


def test_bare_make_vec_runs():
    env = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(env, EgoReplayVectorEnv)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3, env.single_observation_space.shape[0])
    obs, *_ = env.step(env.action_space.sample())
    assert env.observation_space.contains(obs)
