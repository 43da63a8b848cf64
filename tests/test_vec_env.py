"""Batched driving envs: per-env reference, compiled = NumPy, SB3 and gymnasium contracts."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from emdp_drive.envs import DrivingTask, EgoReplayEnv, EgoReplayVecEnv, _fused

from emdp_drive.errors import ActionError, ConfigError
from emdp_drive.shaping import (
    CollisionTermination,
    DivergenceTermination,
    ProximityCost,
    position_log_distance,
)
from emdp_drive.synthetic import lane_change_log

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
        assert_same_state(numpy_task, numba_task)


def assert_same_state(numpy_task, numba_task):
    """The compiled step and reset leave the simulation exactly where the NumPy path does: the
    same rho_0 draws, ego states, replay buffers (gathered lazily), episode facts and flags."""
    one, two = numpy_task.sim, numba_task.sim
    for name in ("episode", "start", "step_index", "_draws", "_needs_reset"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name), err_msg=name)
    np.testing.assert_allclose(one.responsive, two.responsive, atol=1e-9)
    assert one.unresponsive.keys() == two.unresponsive.keys()
    for key, value in one.unresponsive.items():
        np.testing.assert_array_equal(value, two.unresponsive[key], err_msg=key)
    for key, value in one.episode_info.items():
        np.testing.assert_array_equal(value, two.episode_info[key], err_msg=key)
    np.testing.assert_array_equal(numpy_task.collided(), numba_task.collided())
    np.testing.assert_allclose(numpy_task.observe(), numba_task.observe(), atol=1e-6)


def test_compiled_reset_equals_numpy_reset_drawn_and_pinned(logs):
    numpy_task = DrivingTask(logs, ego="all", num_slots=64, backend="numpy", seed=9, **TERMS)
    numba_task = DrivingTask(logs, ego="all", num_slots=64, backend="numba", seed=9, **TERMS)
    rng = np.random.default_rng(3)
    for task in (numpy_task, numba_task):
        task.reset()
    assert_same_state(numpy_task, numba_task)
    for _ in range(20):  # masked draws, before and after observe() made the buffer fresh
        mask = rng.random(64) < 0.3
        numpy_slots = numpy_task.reset(mask)
        numba_slots = numba_task.reset(mask)
        np.testing.assert_array_equal(numpy_slots, numba_slots)
        assert_same_state(numpy_task, numba_task)
    episodes = rng.integers(0, numpy_task.demos.num_episodes, 10)
    starts = np.minimum(rng.integers(0, 30, 10), numpy_task.demos.lengths[episodes] - 2)
    mask = np.zeros(64, bool)
    mask[rng.choice(64, 10, replace=False)] = True
    for task in (numpy_task, numba_task):  # pinned starts, as evaluation uses them
        task.reset(mask, episode=episodes, start=starts)
    assert_same_state(numpy_task, numba_task)
    for task in (numpy_task, numba_task):
        with pytest.raises(ConfigError, match="'episode' must be in"):
            task.reset(mask, episode=10**6, start=0)
        with pytest.raises(ConfigError, match="'mask' must have shape"):
            task.reset(np.ones(3, bool))


def test_parallel_step_equals_serial_step_and_threads_are_checked(logs):
    kwargs = dict(ego="all", num_slots=300, backend="numba", seed=2, **TERMS)
    serial = DrivingTask(logs, threads=1, **kwargs)
    parallel = DrivingTask(logs, threads=_fused.threads(), **kwargs)
    default = DrivingTask(logs, **kwargs)
    assert default.threads == serial.threads == 1 and parallel.threads == _fused.threads()
    assert DrivingTask(logs, num_slots=8, backend="numpy", threads=2, **TERMS).threads == 1
    rng = np.random.default_rng(5)
    for task in (serial, parallel):
        task.reset()
    for _ in range(30):
        actions = rng.uniform(-1, 1, (300, 2))
        a = serial.step(serial.physical_action(actions))
        b = parallel.step(parallel.physical_action(actions))
        for x, y in zip(a[:3], b[:3], strict=True):
            np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(serial.observe(), parallel.observe())
        for task in (serial, parallel):
            task.reset(a[1] | a[2])
    for bad in (0, _fused.threads() + 1, 1.5, True, None):
        with pytest.raises(ConfigError, match="'threads' must be"):
            DrivingTask(logs, threads=bad, **TERMS)


def test_parallel_step_really_starts_threads():
    """numba caches by function name, not options: a parallel build that shared the serial
    build's name would silently load the serial one from the cache and never start a thread."""
    assert _fused.fused_step_parallel.py_func.__name__ != _fused.fused_step.py_func.__name__
    script = (
        "import numba, numpy as np\n"
        "from emdp_drive.envs.task import DrivingTask\n"
        "from emdp_drive.synthetic import lane_change_log\n"
        "log = lane_change_log(duration=5.0)\n"
        "for slots in (8, 300):  # the serial build first, so that it is in the cache\n"
        "    task = DrivingTask(log, ego='all', num_slots=slots, threads=1 if slots < 300 else 2)\n"
        "    task.reset()\n"
        "    task.step(task.physical_action(np.zeros((slots, 2))))\n"
        "print(numba.threading_layer())\n"
    )
    for _ in range(2):  # the second run loads the builds from numba's cache
        done = subprocess.run(
            [sys.executable, "-c", script], capture_output=True, text=True, timeout=300
        )
        assert done.returncode == 0, done.stderr
        assert done.stdout.strip() in ("omp", "tbb", "workqueue")


def test_compiled_action_scaling_equals_numpy(logs):
    numpy_task = DrivingTask(logs, num_slots=5, backend="numpy", **TERMS)
    numba_task = DrivingTask(logs, num_slots=5, backend="numba", **TERMS)
    rng = np.random.default_rng(0)
    for dtype in (np.float32, np.float64, np.int64):
        action = (rng.uniform(-2, 2, (5, 2)) * (3 if dtype == np.int64 else 1)).astype(dtype)
        np.testing.assert_array_equal(
            numpy_task.physical_action(action), numba_task.physical_action(action)
        )
    for bad in (np.nan, np.inf, -np.inf):
        action = np.zeros((5, 2))
        action[3, 1] = bad
        for task in (numpy_task, numba_task):
            with pytest.raises(ActionError, match="NaN or inf"):
                task.physical_action(action)


def test_auto_backend_falls_back_for_custom_terms(logs):
    class Custom:
        name = "custom"

        def __call__(self, transition):
            return np.zeros(transition.responsive.shape[0])

    with pytest.warns(UserWarning, match=r"NumPy path runs .* reward term 'custom' \(Custom\)"):
        assert DrivingTask(logs, reward_terms=(Custom(),)).backend == "numpy"
    with pytest.raises(ConfigError, match="reward term 'custom' .* is not built in"):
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


def test_without_numba_auto_falls_back_to_numpy(logs, monkeypatch):
    monkeypatch.setattr(_fused, "AVAILABLE", False)
    assert DrivingTask(logs, **TERMS).backend == "numpy"
    with pytest.raises(ConfigError, match="needs numba"):
        DrivingTask(logs, backend="numba", **TERMS)
