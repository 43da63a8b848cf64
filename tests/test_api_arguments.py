"""Issue 15 item 7: bad API arguments get a ConfigError naming the argument, never a raw
TypeError/ValueError/OverflowError; unknown reset options are refused (driving and games)."""

from __future__ import annotations

import numpy as np
import pytest
from emdp_drive.envs import EgoReplayEnv, EgoReplayVecEnv, EgoReplayVectorEnv

from emdp_drive.errors import ConfigError
from emdp_drive.games.env import GameEnv
from emdp_drive.observation import ObservationConfig
from emdp_drive.synthetic import lane_change_log


@pytest.fixture(scope="module")
def log():
    return lane_change_log(seed=0, duration=6.0)


@pytest.mark.parametrize("ego", [1.0, True, [], [1.5], {"a": 1}, object()])
def test_bad_ego_is_a_config_error(log, ego):
    with pytest.raises(ConfigError, match="'ego'"):
        EgoReplayEnv(log, ego=ego)


@pytest.mark.parametrize("value", [None, 3.5, object()])
def test_bad_log_is_a_config_error(value):
    with pytest.raises(ConfigError, match="'log'"):
        EgoReplayEnv(value)


@pytest.mark.parametrize("seed", [-1, "x", 1.5, True])
def test_bad_seeds_are_config_errors(log, seed):
    with pytest.raises(ConfigError, match="'seed'"):
        EgoReplayVecEnv(log, 2, seed=seed)
    with pytest.raises(ConfigError, match="'seed'"):
        EgoReplayEnv(log, seed=seed)


@pytest.mark.parametrize(
    "options, match",
    [
        ({"start": np.nan}, "'start' must be an integer"),
        ({"start": "x"}, "'start' must be an integer"),
        ({"start": 2**70}, "'start' must be >= 0"),
        ({"episode": -1}, "'episode' must be >= 0"),
        ({"strat": 5}, r"unknown options \['strat'\]"),
        ([("start", 1)], "'options' must be a dict"),
    ],
)
def test_bad_reset_options_driving_and_games(log, options, match):
    env = EgoReplayEnv(log)
    with pytest.raises(ConfigError, match=match):
        env.reset(options=options)
    vector = EgoReplayVectorEnv(log, num_envs=2)
    with pytest.raises(ConfigError, match=match):
        vector.reset(options=options)
    game = GameEnv("pong", seed=0)
    with pytest.raises(ConfigError, match=match):
        game.reset(options=options)


def test_good_reset_options_still_pin(log):
    env = EgoReplayEnv(log)
    _, info = env.reset(options={"episode": 0, "start": 7})
    assert info["step"] == 7
    _, info = env.reset(options={"episode": 0, "start": None})  # None = drawn
    assert info["demo_episode"] == 0
    with pytest.raises(ConfigError, match="'start' must leave at least one step"):
        env.reset(options={"start": 10**6})


@pytest.mark.parametrize("k", [2.5, "8", None])
def test_observation_config_num_neighbors(k):
    with pytest.raises(ConfigError, match="num_neighbors"):
        ObservationConfig(num_neighbors=k)
