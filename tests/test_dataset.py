"""Datasets larger than memory: the manifest, and training shard by shard with bounded memory."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from emdp_drive import dataset as ds
from emdp_drive.dataset import MANIFEST, LogDataset
from emdp_drive.envs import ShardedVecEnv
from emdp_drive.errors import ConfigError, LogFormatError
from emdp_drive.synthetic import lane_change_log


def _folder(tmp_path, count=6, road_every=1):
    root = tmp_path / "logs"
    for i in range(count):
        log = lane_change_log(seed=i, duration=4.0, vehicles_per_lane=2)
        if road_every and i % road_every:
            log = dataclasses.replace(log, road=None)
        log.save(root / f"part{i % 2}" / f"log{i:03d}.npz")
    return root


def test_the_manifest_is_built_once_and_read_after(tmp_path, monkeypatch):
    root = _folder(tmp_path)
    data = LogDataset(root)
    assert len(data) == 6 and (root / MANIFEST).exists()
    assert data.num_steps.tolist() == [41] * 6 and data.dt == pytest.approx(0.1)
    assert data.all_have_roads
    assert data.load(3).num_vehicles == data.num_vehicles[3]

    def no_reading(path):
        raise AssertionError(f"read {path}")

    monkeypatch.setattr(ds, "_header", no_reading)
    again = LogDataset(root)  # from the manifest: no file is opened
    assert [p.name for p in again.paths] == [p.name for p in data.paths]
    lane_change_log(seed=9, duration=4.0).save(root / "part1" / "new.npz")
    with pytest.raises(AssertionError, match="read"):
        LogDataset(root)  # a new file in a subfolder: the manifest is rebuilt
    monkeypatch.undo()
    assert len(LogDataset(root)) == 7
    (root / "part0" / "log000.npz").unlink()
    assert len(LogDataset(root)) == 6  # a removed file too


def test_bad_datasets_are_named(tmp_path):
    with pytest.raises(ConfigError, match="not a folder"):
        LogDataset(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="no .npz logs"):
        LogDataset(tmp_path / "empty")
    root = _folder(tmp_path, count=2)
    (root / "broken.npz").write_bytes(b"not a zip")
    with pytest.raises(LogFormatError, match="broken.npz"):
        LogDataset(root)
    (root / "broken.npz").unlink()
    lane_change_log(seed=0, duration=4.0, dt=0.2).save(root / "coarse.npz")
    with pytest.raises(ConfigError, match="mixes steps"):
        LogDataset(root)


def _run(env, steps, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    trace = [env.reset()]
    for _ in range(steps):
        actions = rng.uniform(-0.3, 0.3, (env.num_envs, 2)).astype(np.float32)
        obs, reward, dones, infos = env.step(actions)
        trace.append((obs, reward, dones, [dict(i) for i in infos], env.shard))
    return trace


def test_shards_rotate_as_time_limits_and_cover_the_dataset(tmp_path):
    root = _folder(tmp_path, count=6, road_every=2)  # half the logs have no road
    env = ShardedVecEnv(root, 4, shard_logs=2, rotate_every=40, seed=1, terminations=())
    assert env.observation_space.shape[0] == env.task.observation_config.size
    assert not env.task.observation_config.lane_features  # resolved over the whole dataset
    env.reset()
    seen = set(env.shard_indices.tolist())
    sizes = {env.observation_space.shape}
    for step in range(1, 61):
        obs, _, dones, infos = env.step(np.zeros((4, 2), np.float32))
        assert len(env.task.logs) == 2  # only the shard is resident
        sizes.add(obs.shape[1:])
        if step % 10 == 0:  # 4 envs x 10 steps = rotate_every
            assert dones.all()
            for info in infos:
                assert "terminal_observation" in info
            assert all(
                info["TimeLimit.truncated"] for info in infos if "TimeLimit.truncated" in info
            )
            seen |= set(env.shard_indices.tolist())
    assert env.shard == 6 and seen == set(range(6)) and env.epoch >= 1
    assert sizes == {env.observation_space.shape}
    env.close()


def test_same_seed_same_rollout_across_shards(tmp_path):
    root = _folder(tmp_path, count=5)
    runs = []
    for prefetch in (True, False):
        env = ShardedVecEnv(root, 3, shard_logs=2, rotate_every=30, seed=7, prefetch=prefetch)
        runs.append(_run(env, 35))
        env.close()
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    for a, b in zip(runs[0][1:], runs[1][1:], strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
        np.testing.assert_array_equal(a[2], b[2])
        assert a[4] == b[4]
    other = ShardedVecEnv(root, 3, shard_logs=2, rotate_every=30, seed=8)
    assert not np.array_equal(_run(other, 35)[-1][0], runs[0][-1][0])


def test_sb3_ppo_trains_across_shards(tmp_path):
    from stable_baselines3 import PPO

    root = _folder(tmp_path, count=4)
    env = ShardedVecEnv(root, 4, shard_logs=2, rotate_every=64, seed=0)
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert env.shard >= 3


def test_bad_shard_options(tmp_path):
    root = _folder(tmp_path, count=2)
    for option in ({"shard_logs": 0}, {"rotate_every": 0}, {"shard_logs": 1.5}):
        with pytest.raises(ConfigError, match=next(iter(option))):
            ShardedVecEnv(root, 2, **option)
