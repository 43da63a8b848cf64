"""The driving recipe over a LogDataset larger than memory: the decision env shard by shard,
``train_driving_ppo`` and ``emdp-drive train --shard-logs`` on it, and BC's refusal."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive.baselines.decisions import ShardedDecisionVecEnv
from emdp_drive.baselines.reference import IDMPolicy
from emdp_drive.dataset import LogDataset
from emdp_drive.errors import ConfigError
from emdp_drive.synthetic import lane_change_log


def _dataset(tmp_path, count=5):
    root = tmp_path / "data"
    for i in range(count):
        lane_change_log(seed=i, duration=4.0, vehicles_per_lane=2).save(root / f"log{i:03d}.npz")
    return root


def _env(root, **options):
    settings = {
        "shard_logs": 2, "rotate_every": 32, "seed": 3, "reference": IDMPolicy, "twins": True,
        "history": (0.5, 1.0), "features": ("speed",), "ego": "all", "window": 20,
        "terminations": (),
    }  # fmt: skip
    return ShardedDecisionVecEnv(root, 4, **{**settings, **options})


def _rollout(env, steps):
    rng = np.random.default_rng(0)
    trace = [env.reset()]
    for _ in range(steps):
        actions = rng.uniform(-0.2, 0.2, (env.num_envs, 2)).astype(np.float32)
        obs, reward, dones, infos = env.step(actions)
        trace.append((obs, reward, dones, infos, env.shards.shard))
    return trace


def _pairs_share_episodes(env):
    half = env.num_envs // 2
    sim = env.task.sim
    for name in ("episode", "start", "step_index"):
        values = getattr(sim, name)
        np.testing.assert_array_equal(values[:half], values[half:])


def test_the_decision_env_rotates_truncates_and_keeps_twins(tmp_path):
    bound = []  # the task each reference was bound to

    def reference(task):
        bound.append(task)
        return IDMPolicy(task)

    env = _env(_dataset(tmp_path), reference=reference)
    size = env.observation_space.shape
    env.reset()
    _pairs_share_episodes(env)
    seen, swaps = set(env.shards.shard_indices.tolist()), 0
    for step in range(1, 41):
        obs, _, dones, infos = env.step(np.zeros((4, 2), np.float32))
        assert obs.shape[1:] == size and len(env.task.logs) == 2  # one shard resident
        if step % 8 == 0:  # 4 envs x 8 decisions = rotate_every: a swap
            swaps += 1
            assert dones.all()
            for info in infos:
                assert info["terminal_observation"].shape == size
                assert "TimeLimit.truncated" in info
            assert len(bound) == swaps + 1 and bound[-1] is env.task  # rebound at the swap
            assert env.tracker.task is env.task
            seen |= set(env.shards.shard_indices.tolist())
        _pairs_share_episodes(env)
    assert swaps == 5 and env.shards.shard == 5 and seen == set(range(5))
    assert env.shards.epoch >= 1
    env.close()


def test_same_seed_same_sharded_rollout(tmp_path):
    root = _dataset(tmp_path, count=4)
    runs = []
    for prefetch in (True, False):
        env = _env(root, prefetch=prefetch)
        runs.append(_rollout(env, 20))
        env.close()
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    for a, b in zip(runs[0][1:], runs[1][1:], strict=True):
        for k in range(3):
            np.testing.assert_array_equal(a[k], b[k])
        assert a[4] == b[4]
    other = _env(root, seed=4)
    assert not np.array_equal(_rollout(other, 20)[-1][0], runs[0][-1][0])


def test_shard_options_are_checked(tmp_path):
    from emdp_drive.baselines.recipe import DrivingRecipe, ValidationScorer, train_driving_ppo

    root = _dataset(tmp_path, count=2)
    with pytest.raises(ConfigError, match="shard_logs"):
        _env(root, shard_logs=0)
    logs = [lane_change_log(seed=0, duration=4.0)]
    scorer = ValidationScorer(logs, "all", window=20)
    with pytest.raises(ConfigError, match="LogDataset"):
        train_driving_ppo(logs, scorer, recipe=DrivingRecipe(steps=64, num_envs=4), shard_logs=2)
    assert len(LogDataset(root).subset([1])) == 1
    with pytest.raises(ConfigError, match="subset"):
        LogDataset(root).subset([5])


def test_cli_trains_sharded_and_the_model_is_scored(tmp_path, capsys):
    from emdp_drive.cli import main
    from emdp_drive.layout import load_policy

    root = _dataset(tmp_path, count=6)
    model = tmp_path / "m.zip"
    code = main(["train", "--logs", str(root), "--shard-logs", "2", "--steps", "256",
                 "--out", str(model), "--no-progress", "--egos", "all"])  # fmt: skip
    assert code == 0 and model.exists()
    err = capsys.readouterr().err
    assert "sharded: 6 logs" in err and "--shard-logs" in err and "shards of 2 logs" in err
    assert "5 training files (sharded), 1 validation files" in err
    layout = load_policy(model).task_layout
    assert layout.policy["kind"] == "residual"
    report = tmp_path / "report"
    code = main(["eval", "--policy", str(model), "--suite", str(root), "--egos", "all",
                 "--report", str(report), "--no-clips", "--no-progress"])  # fmt: skip
    assert code in (0, 1) and (report / "report.json").exists()


def test_cli_bc_over_a_dataset_too_big_is_refused(tmp_path, monkeypatch, capsys):
    from emdp_drive import limits
    from emdp_drive.cli import main

    root = _dataset(tmp_path, count=3)
    monkeypatch.setattr(limits, "available_memory", lambda: 1 << 16)  # a 64 KiB "machine"
    code = main(["train", "--logs", str(root), "--method", "bc", "--out", str(tmp_path / "b.pt")])
    err = capsys.readouterr().err
    assert code == 2
    assert str(root) in err and "GiB" in err and "--method ppo" in err
    assert "Traceback" not in err
    code = main(["train", "--logs", str(root), "--shard-logs", "2", "--method", "bc",
                 "--out", str(tmp_path / "b.pt")])  # fmt: skip
    assert code == 2 and "--shard-logs" in capsys.readouterr().err


def test_the_sharded_layout_is_the_whole_one(tmp_path):
    from emdp_drive.baselines.decisions import DecisionVecEnv, _settings
    from emdp_drive.baselines.recipe import DrivingRecipe, recipe_layout

    root = _dataset(tmp_path, count=4)
    recipe = DrivingRecipe(num_envs=4)
    options = {"reference": IDMPolicy, "twins": True, "ego": "all", "window": 20,
               "terminations": (), **_settings(recipe)}  # fmt: skip
    whole = DecisionVecEnv(LogDataset(root), 4, seed=0, **options)
    sharded = ShardedDecisionVecEnv(root, 4, shard_logs=2, seed=0, **options)
    layouts = [recipe_layout(env.task, recipe, False)[0].to_dict() for env in (whole, sharded)]
    assert layouts[0] == layouts[1]
    sharded.close()


def test_every_shard_steps_the_first_shards_bicycle(tmp_path):
    """Logs whose egos differ in length would size a different default bicycle per shard; both
    sharded envs keep the first shard's, so the dynamics do not change at a swap."""
    from dataclasses import replace

    from emdp_drive.envs import ShardedVecEnv

    root = tmp_path / "data"
    for i in range(4):
        log = lane_change_log(seed=i, duration=4.0, vehicles_per_lane=2)
        replace(log, length=log.length * (1.0 + i)).save(root / f"log{i:03d}.npz")
    plain = ShardedVecEnv(root, 4, shard_logs=1, rotate_every=4, seed=0, ego="all")
    decision = _env(root, shard_logs=1, rotate_every=4)
    for env in (plain, decision):
        first = env.task.kernel.params
        env.reset()
        seen = set()
        for _ in range(12):
            env.step(np.zeros((env.num_envs, 2), np.float32))
            seen.add(tuple(env.shards.shard_indices))
            assert env.task.kernel.params == first
        assert len(seen) > 1  # it did swap to logs of other lengths
        env.close()
