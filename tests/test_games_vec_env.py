"""Batched game envs: a loop of single GameEnvs as reference, the SB3 and gymnasium contracts."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from _game_cases import small_recording
from gymnasium.vector import AutoresetMode

from emdp_drive.errors import ActionError
from emdp_drive.games.env import GameEnv, render_frames
from emdp_drive.games.vec_env import GameVecEnv, GameVectorEnv

torch.set_num_threads(1)


def pinned_starts(recording, num_envs, rng):
    """[B] episodes and starts; a few near the end so that some slots finish early."""
    episodes = rng.integers(0, recording.num_episodes, num_envs)
    last = recording.lengths[episodes] - 2
    starts = rng.integers(0, last + 1)
    starts[:2] = last[:2] - np.array([0, 3])  # slot 0 ends after 1 step, slot 1 after 4
    return episodes, starts


def start_stack(env, slot, frame_stack=4):
    """The fresh stack of slot's new episode, drawn from the recording alone: K copies of the
    expert's frame at (episode, start)."""
    task = env.task
    episode, start = task.sim.episode[slot : slot + 1], task.sim.start[slot : slot + 1]
    frame = render_frames(
        task.game,
        task.demos.responsive[episode, start],
        task.demos.gather_unresponsive(episode, start),
    )
    return np.repeat(frame, frame_stack, axis=0)


@pytest.mark.parametrize(
    ("name", "obs", "frame_stack"),
    [
        ("pong", "frames", 4),
        ("pong", "objects", 4),
        ("breakout", "frames", 2),
        ("tennis", "frames", 4),
    ],
)
def test_batched_equals_a_loop_of_single_game_envs(name, obs, frame_stack):
    recording = small_recording(name)
    num_envs, num_steps = 6, 30
    rng = np.random.default_rng(0)
    episodes, starts = pinned_starts(recording, num_envs, rng)
    vec = GameVectorEnv(name, num_envs, recording, obs=obs, frame_stack=frame_stack)
    first, _ = vec.reset(options={"episode": episodes, "start": starts})
    actions = rng.integers(0, vec.single_action_space.n, (num_steps, num_envs))
    trace = [vec.step(step_actions) for step_actions in actions]

    compared = 0
    for b in range(num_envs):  # the readable reference: one GameEnv per slot
        env = GameEnv(name, recording, obs=obs, frame_stack=frame_stack)
        single_obs, _ = env.reset(options={"episode": int(episodes[b]), "start": int(starts[b])})
        np.testing.assert_array_equal(first[b], single_obs)
        for k, (batch_obs, reward, terminated, truncated, infos) in enumerate(trace):
            single_obs, single_reward, single_term, single_trunc, info = env.step(actions[k, b])
            assert single_reward == reward[b]
            assert (single_term, single_trunc) == (terminated[b], truncated[b])
            assert info["reward_terms"]["log_distance"] == infos["log_distance"][b]
            compared += 1
            if single_term or single_trunc:
                # the batched env auto-reset: the stack it ended on is in final_obs
                assert infos["_final_obs"][b]
                np.testing.assert_array_equal(infos["final_obs"][b], single_obs)
                break
            np.testing.assert_array_equal(batch_obs[b], single_obs)
        else:
            assert not env.sim.needs_reset[0]
    assert trace[0][2][0] or trace[0][3][0], "slot 0 was pinned one step before its end"
    assert compared > 3 * num_envs


def test_sb3_autoreset_contract():
    recording = small_recording("pong")
    env = GameVecEnv("pong", 6, recording, seed=2, info_terms=True)
    task = env.task
    previous = env.reset()
    assert previous.shape == (6, 4, 80, 80) and previous.dtype == np.uint8
    rng = np.random.default_rng(1)
    seen_truncated = seen_terminated = False
    for _ in range(150):
        step_before, episode_before = task.sim.step_index.copy(), task.sim.episode.copy()
        obs, rewards, dones, infos = env.step(rng.integers(0, 5, 6))
        assert rewards.dtype == np.float32 and dones.dtype == bool
        for i in range(6):
            info = infos[i]
            if not dones[i]:
                assert "terminal_observation" not in info and "TimeLimit.truncated" not in info
                np.testing.assert_array_equal(obs[i, :-1], previous[i, 1:])  # one frame pushed
                continue
            final = info["terminal_observation"]
            # the last stack of the finished episode continues the previous observation...
            assert final.shape == (4, 80, 80)
            np.testing.assert_array_equal(final[:-1], previous[i, 1:])
            # ...and the returned one is a fresh stack of the next episode's expert start frame
            assert task.sim.step_index[i] == task.sim.start[i]
            np.testing.assert_array_equal(obs[i], start_stack(env, i))
            log_end = step_before[i] + 1 >= recording.lengths[episode_before[i]] - 1
            assert info["TimeLimit.truncated"] == (log_end and not info["missed_ball"])
            seen_truncated |= info["TimeLimit.truncated"]
            seen_terminated |= bool(info["missed_ball"])
        previous = obs
    assert seen_truncated and seen_terminated


def test_terminal_observation_is_the_final_stack_of_a_single_env():
    recording = small_recording("pong")
    episode = 1
    last_start = int(recording.lengths[episode]) - 2
    env = GameVecEnv("pong", 2, recording)
    env.reset()
    env.task.reset(None, episode=episode, start=np.array([last_start - 4, 0]))
    single = GameEnv("pong", recording)
    single.reset(options={"episode": episode, "start": last_start - 4})
    for _ in range(5):  # the demonstrator's own moves: no miss, the log's end truncates
        action = env.expert_action()
        expected, _, terminated, truncated, _ = single.step(int(action[0]))
        obs, _, dones, infos = env.step(action)
    assert truncated and not terminated
    assert dones.tolist() == [True, False]
    np.testing.assert_array_equal(infos[0]["terminal_observation"], expected)
    assert infos[0]["TimeLimit.truncated"] is True
    assert not np.array_equal(obs[0], expected)
    np.testing.assert_array_equal(obs[0], start_stack(env, 0))


def test_objects_terminal_observation_and_time_limit():
    recording = small_recording("breakout")
    env = GameVecEnv("breakout", 3, recording, obs="objects")
    env.reset()
    last_start = recording.lengths[:3] - 2
    env.task.reset(None, episode=np.arange(3), start=last_start)
    single = GameEnv("breakout", recording, obs="objects")
    single.reset(options={"episode": 2, "start": int(last_start[2])})
    actions = np.array([0, 3, 6])
    expected, _, terminated, truncated, _ = single.step(int(actions[2]))
    obs, _, dones, infos = env.step(actions)
    assert dones.all() and truncated
    np.testing.assert_array_equal(infos[2]["terminal_observation"], expected)
    assert infos[2]["TimeLimit.truncated"] == (not terminated)
    assert obs.shape == (3, env.observation_space.shape[0]) and obs.dtype == np.float32


def test_time_limit_is_false_when_a_termination_fires_on_the_last_step():
    # in this recording surround's episode 0 ends with a crash the agent repeats with action 0
    recording = small_recording("surround")
    last_start = int(recording.lengths[0]) - 2
    single = GameEnv("surround", recording)
    single.reset(options={"episode": 0, "start": last_start})
    expected, _, terminated, truncated, _ = single.step(0)
    assert terminated and truncated
    sb3 = GameVecEnv("surround", 2, recording)
    sb3.reset()
    sb3.task.reset(None, episode=0, start=np.array([last_start, 0]))
    _, _, dones, infos = sb3.step(np.zeros(2, np.int64))
    assert dones[0] and infos[0]["TimeLimit.truncated"] is False
    np.testing.assert_array_equal(infos[0]["terminal_observation"], expected)
    gym_env = GameVectorEnv("surround", 2, recording)
    gym_env.reset(options={"episode": 0, "start": np.array([last_start, 0])})
    _, _, terminated, truncated, _ = gym_env.step(np.zeros(2, np.int64))
    assert terminated.tolist() == [True, False] and truncated.tolist() == [True, False]


def test_same_seed_same_rollout_and_seed_method():
    recording = small_recording("tennis")

    def rollout(env):
        out = [env.reset()]
        rng = np.random.default_rng(0)
        for _ in range(60):
            obs, rewards, dones, _ = env.step(rng.integers(0, env.action_space.n, 5))
            out += [obs, rewards, dones]
        return b"".join(np.ascontiguousarray(a).tobytes() for a in out)

    assert rollout(GameVecEnv("tennis", 5, recording, seed=3)) == rollout(
        GameVecEnv("tennis", 5, recording, seed=3)
    )
    assert rollout(GameVecEnv("tennis", 5, recording, seed=3)) != rollout(
        GameVecEnv("tennis", 5, recording, seed=4)
    )
    reseeded = GameVecEnv("tennis", 5, recording, seed=0)
    reseeded.seed(3)  # SB3's rule: the next reset uses it
    assert rollout(reseeded) == rollout(GameVecEnv("tennis", 5, recording, seed=3))


def test_sb3_ppo_trains_with_the_paper_cnn():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from emdp_drive.games.cnn import PaperCNN

    env = VecMonitor(GameVecEnv("pong", 4, small_recording("pong"), seed=0))
    model = PPO(
        "CnnPolicy",
        env,
        n_steps=64,
        batch_size=64,
        n_epochs=1,
        seed=0,
        device="cpu",
        policy_kwargs={
            "features_extractor_class": PaperCNN,
            "features_extractor_kwargs": {"features_dim": 64},
        },
    )
    model.learn(512)
    assert model.num_timesteps == 512
    assert len(model.ep_info_buffer) > 0  # episodes ended and were reported through the monitor
    actions, _ = model.predict(env.reset(), deterministic=True)
    assert actions.shape == (4,) and np.all((actions >= 0) & (actions < 5))


@pytest.mark.parametrize(
    ("actions", "match"),
    [
        (np.zeros(3, np.int64), "shape"),
        (np.zeros(4, np.float64), "dtype"),
        (np.zeros(4, bool), "dtype"),
        (np.array([0, 1, 5, 2]), "env 2 has action 5"),
        (np.array([0, -1, 0, 0]), "env 1 has action -1"),
    ],
)
def test_bad_actions_raise_action_error_and_do_not_step(actions, match):
    recording = small_recording("pong")
    for env in (GameVecEnv("pong", 4, recording), GameVectorEnv("pong", 4, recording)):
        env.reset()
        steps = env.task.sim.step_index.copy()
        with pytest.raises(ActionError, match=match):
            env.step(actions)
        np.testing.assert_array_equal(env.task.sim.step_index, steps)


def test_gymnasium_vector_env_same_step_autoreset():
    recording = small_recording("breakout")
    env = GameVectorEnv("breakout", 4, recording, seed=0)
    obs, _ = env.reset(seed=1)
    assert env.observation_space.shape == (4, 4, 80, 80)
    assert env.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    rng = np.random.default_rng(2)
    finished = 0
    for _ in range(120):
        previous = obs
        obs, rewards, terminated, truncated, infos = env.step(rng.integers(0, 7, 4))
        assert env.observation_space.contains(obs)
        assert rewards.shape == (4,) and rewards.dtype == np.float64
        done = terminated | truncated
        assert infos["log_distance"].shape == (4,) and infos["_missed_ball"].all()
        if done.any():
            finished += int(done.sum())
            assert infos["_final_obs"].tolist() == done.tolist()
            for i in np.flatnonzero(done):
                np.testing.assert_array_equal(infos["final_obs"][i][:-1], previous[i, 1:])
                np.testing.assert_array_equal(obs[i], start_stack(env, i))
                assert infos["final_info"]["_missed_ball"][i]
        else:
            assert "final_obs" not in infos
    assert finished > 0


@pytest.mark.parametrize("env_class", [GameVecEnv, GameVectorEnv])
def test_an_unknown_keyword_is_the_type_error_naming_the_env(env_class):
    """The task keywords pass through (TaskOptions); any other keyword is refused before the
    task is built, as Python refuses it for an explicit signature."""
    for keyword in ("num_demo", "owner"):
        with pytest.raises(TypeError) as info:
            env_class("pong", 2, small_recording("pong"), **{keyword: 1})
        assert str(info.value) == (
            f"{env_class.__name__}.__init__() got an unexpected keyword argument {keyword!r}"
        )
    env = env_class("pong", 2, small_recording("pong"), seed=3, obs="objects", frame_stack=2)
    assert env.task.obs_mode == "objects" and env.task.frame_stack == 2
