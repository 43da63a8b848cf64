"""`TaskConfig`: one dataclass holds every task keyword, shared by the task, the envs and the
layout a model is saved with."""

from __future__ import annotations

import json
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
from _logs import straight_log

import emdp_drive
from emdp_drive.envs import (
    DrivingTask,
    EgoReplayEnv,
    EgoReplayVecEnv,
    EgoReplayVectorEnv,
    TaskConfig,
)
from emdp_drive.envs.config import TASK_KEYWORDS, task_config
from emdp_drive.errors import ConfigError
from emdp_drive.features import EgoHistory
from emdp_drive.layout import TaskLayout
from emdp_drive.observation import ObservationConfig
from emdp_drive.shaping import DivergenceTermination, ProximityCost, position_log_distance

GOLDEN_V1 = Path(__file__).parent / "golden" / "layouts" / "v1_bicycle_residual.json"
META = np.array([[0.0, 0.0], [0.5, 0.1], [-0.5, -0.1]], np.float32)


def _settings() -> dict:
    """Every task keyword at a value other than its default (as a user writes them)."""
    return {
        "ego": "all",
        "kernel": None,
        "reward_terms": [position_log_distance(), ProximityCost(weight=0.5)],
        "terminations": [DivergenceTermination(max_distance=3.0)],
        "action": "discrete",
        "meta_actions": META,
        "steps_per_action": 2,
        "observation": ObservationConfig(num_neighbors=2, lane_features=False),
        "window": 20,
        "stride": 10,
        "seed": 7,
        "backend": "numpy",
        "penalize_termination": "last",
        "threads": 1,
        "features": [EgoHistory(lags=(0.2,))],
        "reactive": None,
    }


def _rollout(task: DrivingTask, steps: int = 6) -> list[np.ndarray]:
    """Observations and rewards of a few steps from a seeded reset, discrete actions cycling."""
    task.reset()
    out = [task.observe().copy()]
    for k in range(steps):
        action = np.full(task.num_slots, k % len(task.meta_actions))
        reward, terminated, truncated, _ = task.step(task.physical_action(action))
        out += [reward.copy(), terminated.copy(), truncated.copy(), task.observe().copy()]
        done = terminated | truncated
        if done.any():
            task.reset(done)
    return out


def test_every_task_keyword_is_a_field():
    assert set(_settings()) == set(TASK_KEYWORDS)
    assert TASK_KEYWORDS == tuple(f.name for f in fields(TaskConfig))
    assert emdp_drive.TaskConfig is TaskConfig


def test_a_config_builds_the_task_its_keywords_build():
    log = straight_log(num_steps=60, num_vehicles=4)
    settings = _settings()
    config = TaskConfig(**settings)
    by_config = DrivingTask(log, config, num_slots=3)
    by_keywords = DrivingTask(log, num_slots=3, **settings)
    assert by_config.config == by_keywords.config == config
    assert by_config.steps_per_action == 2 and by_config.action_kind == "discrete"
    assert by_config.sim.penalty == "last" and by_config.backend == "numpy"
    np.testing.assert_array_equal(by_config.meta_actions, META)
    assert by_config.observation_size == by_keywords.observation_size
    assert by_config.observation_size != DrivingTask(log).observation_size
    for a, b in zip(_rollout(by_config), _rollout(by_keywords), strict=True):
        np.testing.assert_array_equal(a, b)
    # keywords override the config's fields, the rest stay
    changed = DrivingTask(log, config, num_slots=3, steps_per_action=1)
    assert changed.steps_per_action == 1 and changed.config.seed == 7
    assert changed.config == config.replace(steps_per_action=1)


def test_non_default_lists_what_differs():
    assert TaskConfig().non_default() == {}
    config = TaskConfig(steps_per_action=3, meta_actions=META)
    assert set(config.non_default()) == {"steps_per_action", "meta_actions"}
    assert TaskConfig(**config.non_default()) == config


@pytest.mark.parametrize(
    "build",
    [
        lambda log, **kw: DrivingTask(log, **kw),
        lambda log, **kw: EgoReplayEnv(log, **kw),
        lambda log, **kw: EgoReplayVecEnv(log, 2, **kw),
        lambda log, **kw: EgoReplayVectorEnv(log, 2, **kw),
    ],
    ids=["DrivingTask", "EgoReplayEnv", "EgoReplayVecEnv", "EgoReplayVectorEnv"],
)
def test_an_unknown_keyword_names_the_valid_ones(build, request):
    log = straight_log()
    with pytest.raises(ConfigError) as info:
        build(log, steps_per_actoin=2)
    message = str(info.value)
    where = request.node.callspec.id  # the adapter names itself, not the task inside it
    assert message.startswith(f"{where}: unknown keyword 'steps_per_actoin'")
    assert "did you mean 'steps_per_action'" in message
    for name in TASK_KEYWORDS:
        assert name in message
    with pytest.raises(ConfigError, match="'config' must be an emdp_drive.TaskConfig"):
        build(log, config={"steps_per_action": 2})


def test_the_envs_take_a_config():
    log = straight_log()
    config = TaskConfig(steps_per_action=2, seed=5, backend="numpy")
    env = EgoReplayEnv(log, config)
    assert env.task.config == config
    vec = EgoReplayVecEnv(log, 2, config, seed=9)
    assert vec.task.config == config.replace(seed=9) and vec.task.num_slots == 2
    vector = EgoReplayVectorEnv(log, 2, config)
    assert vector.task.config == config
    with pytest.raises(ConfigError, match="EgoReplayVecEnv: unknown keyword 'num_slots'"):
        EgoReplayVecEnv(log, 2, num_slots=3)  # the vec env's count is num_envs
    with pytest.raises(ConfigError, match="TaskConfig.replace: unknown keyword 'step'"):
        config.replace(step=1)
    with pytest.raises(ConfigError, match="where: unknown keyword 'x'"):
        task_config(None, {"x": 1}, "where")


def test_a_saved_layout_rebuilds_its_task():
    """The layout of a task, written and read back, gives a config that builds the same task."""
    log = straight_log(num_steps=60, num_vehicles=4)
    trained = DrivingTask(
        log,
        steps_per_action=2,
        action="discrete",
        meta_actions=META,
        observation=ObservationConfig(num_neighbors=2, lane_features=False),
        reward_terms=(position_log_distance(), ProximityCost(weight=0.5)),
        terminations=(),
        penalize_termination="last",
        features=(EgoHistory(lags=(0.2,)),),
        num_slots=2,
        seed=3,
        backend="numpy",
    )
    layout = TaskLayout.from_dict(json.loads(json.dumps(TaskLayout.from_task(trained).to_dict())))
    config = layout.task_config(log.dt, terms=True).replace(seed=3, backend="numpy")
    rebuilt = DrivingTask(log, config, num_slots=2)
    assert TaskLayout.from_task(rebuilt) == layout
    assert rebuilt.sim.reward_terms == trained.sim.reward_terms
    for a, b in zip(_rollout(trained), _rollout(rebuilt), strict=True):
        np.testing.assert_array_equal(a, b)
    # the env keywords are the interface part of the same config
    kwargs = layout.env_kwargs(log.dt)
    assert set(kwargs) == {
        "observation", "kernel", "action", "meta_actions", "steps_per_action", "features",
    }  # fmt: skip
    assert EgoReplayEnv(log, **kwargs).task.observation_size == trained.observation_size


def test_a_v1_layout_still_gives_its_task():
    layout = TaskLayout.from_dict(json.loads(GOLDEN_V1.read_text()), "old.zip")
    config = layout.task_config(0.1)
    assert config.action == "discrete" and config.kernel.params.max_steer == 0.3
    task = DrivingTask(straight_log(dt=0.1), config.replace(backend="numpy"))
    assert task.observation_size == layout.observation_size == 54
    np.testing.assert_array_equal(task.meta_actions, np.asarray(layout.meta_actions, np.float32))
    assert TaskLayout.from_task(task).observation == layout.observation
