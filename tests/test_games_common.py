"""Contract tests run on every installed game port (parametrised over emdp_drive.games.GAMES)."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from _game_cases import (
    GAME_NAMES,
    SMALL_STEPS,
    assert_trees_equal,
    golden_script,
    make_sim,
    small_recording,
)
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from emdp_drive.errors import ActionError, ConfigError, LogFormatError
from emdp_drive.games import (
    GAMES,
    GameRecording,
    env_id,
    make_game,
    record_demonstrations,
    register,
)
from emdp_drive.games.base import FRAME_SIZE, GamePort
from emdp_drive.games.env import GameEnv, render_frames

register()


def test_the_ports_of_this_issue_are_installed():
    # the parametrised tests below only cover installed games; these three must be
    for name in ("pong", "breakout", "tennis"):
        assert name in GAME_NAMES


@pytest.mark.parametrize("name", GAME_NAMES)
@pytest.mark.parametrize("obs", ["frames", "objects"])
def test_check_env_gymnasium_and_sb3(name, obs):
    env = gymnasium.make(env_id(name), obs=obs, num_demos=2, max_len=40, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the infinite object Box bounds are intended
        gym_check_env(env.unwrapped, skip_render_check=False)
        sb3_check_env(env.unwrapped, warn=False)
    if obs == "frames":
        assert env.observation_space == gymnasium.spaces.Box(
            0, 255, (4, FRAME_SIZE, FRAME_SIZE), np.uint8
        )
    env.close()


@pytest.mark.parametrize("name", GAME_NAMES)
def test_port_declares_consistent_class_attributes(name):
    game = make_game(name)
    recording = small_recording(name)
    assert isinstance(game, GamePort) and game.name == name
    assert recording.game == name
    assert (
        recording.responsive.shape[2] == len(game.responsive_fields) == len(game.distance_weights)
    )
    demo = recording.demo_actions[recording.demo_actions >= 0]
    assert demo.max() < len(game.demo_actions)
    mapped = game.demo_to_agent(np.arange(len(game.demo_actions)))
    assert mapped.dtype == np.int64 and np.all((mapped >= 0) & (mapped < len(game.agent_actions)))


@pytest.mark.parametrize("name", GAME_NAMES)
def test_stitch_invariant_replayed_objects_ignore_the_agent(name):
    """Whatever the agent does, the replayed state is the demonstration's (Sec. 4)."""
    recording = small_recording(name)
    demos = recording.to_demonstrations()
    game = make_game(name)
    rng = np.random.default_rng(3)
    batch = 6
    runs = []
    for policy in ("random", "constant"):
        sim = make_sim(name, recording, batch, seed=11)
        sim.termination_terms = ()  # keep every slot running to the demonstration's end
        sim.reset()
        seen = []
        for _ in range(30):
            if policy == "random":
                action = rng.integers(0, len(game.agent_actions), batch)
            else:
                action = np.zeros(batch, np.int64)
            result = sim.step(action)
            expected = demos.gather_unresponsive(sim.episode, sim.step_index)
            assert_trees_equal(sim.unresponsive, expected)
            seen.append({k: v.copy() for k, v in sim.unresponsive.items()})
            done = result.truncated | result.terminated
            if done.any():
                sim.reset(done)
        runs.append((seen, sim.responsive.copy()))
    # same start draws (same seed), different actions: same replayed objects...
    for first, second in zip(runs[0][0], runs[1][0], strict=True):
        assert_trees_equal(first, second)
    # ...but a different simulated player 1 (the agent did matter)
    assert not np.array_equal(runs[0][1], runs[1][1])


@pytest.mark.parametrize("name", GAME_NAMES)
def test_demo_actions_mapped_to_agent_reproduce_the_demonstration(name):
    """Kernel(s_r,e[t], s_u[t], map(a_e[t])) == s_r,e[t+1] exactly, for every recorded step."""
    recording = small_recording(name)
    game = make_game(name)
    kernel = game.kernel()
    steps = recording.demo_actions.shape[1]
    for t in range(steps):
        valid = t < recording.lengths - 1
        rows = np.flatnonzero(valid)
        unresponsive = {k: v[rows, t] for k, v in recording.unresponsive.items()}
        action = game.demo_to_agent(recording.demo_actions[rows, t])
        predicted = kernel.step(recording.responsive[rows, t], unresponsive, action)
        np.testing.assert_array_equal(predicted, recording.responsive[rows, t + 1])


@pytest.mark.parametrize("name", GAME_NAMES)
def test_expert_actions_in_the_env_give_zero_distance(name):
    """Replaying the demonstrator's own actions through the env tracks the expert exactly (a
    port's App. D term may still end the episode where the demonstrator itself failed)."""
    recording = small_recording(name)
    game = make_game(name)
    env = GameEnv(name, recording)
    episode = int(np.argmax(recording.lengths))
    env.reset(seed=0, options={"episode": episode, "start": 0})
    total, steps, done = 0.0, 0, False
    while not done:
        demo = recording.demo_actions[episode, steps]
        _, _, terminated, truncated, info = env.step(int(game.demo_to_agent(demo)))
        np.testing.assert_array_equal(env.sim.responsive[0], info["expert"])
        total += abs(info["reward_terms"]["log_distance"])
        steps += 1
        done = terminated or truncated
    assert total == 0.0 and steps >= 1
    if not terminated:
        assert steps == recording.lengths[episode] - 1


@pytest.mark.parametrize("name", GAME_NAMES)
def test_play_is_deterministic_per_seed(name):
    game = make_game(name)
    first, second = game.play(2, 40, seed=5), game.play(2, 40, seed=5)
    other = game.play(2, 40, seed=6)
    np.testing.assert_array_equal(first.responsive, second.responsive)
    assert_trees_equal(first.unresponsive, second.unresponsive)
    np.testing.assert_array_equal(first.demo_actions, second.demo_actions)
    assert not np.array_equal(first.responsive, other.responsive)


@pytest.mark.parametrize("name", GAME_NAMES)
def test_env_rollout_is_deterministic_per_reset_seed(name):
    recording = small_recording(name)

    def rollout(seed):
        env = GameEnv(name, recording, obs="objects")
        obs, info = env.reset(seed=seed)
        trace = [obs, info["demo_episode"], info["start"]]
        rng = np.random.default_rng(0)
        for _ in range(15):
            obs, reward, terminated, truncated, info = env.step(
                int(rng.integers(env.action_space.n))
            )
            trace += [obs, reward]
            if terminated or truncated:
                obs, info = env.reset()
                trace += [obs, info["demo_episode"], info["start"]]
        return trace

    first, second = rollout(4), rollout(4)
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    starts = {tuple(rollout(seed)[1:3]) for seed in range(6)}
    assert len(starts) > 1  # the reset seed changes the sampled start


@pytest.mark.parametrize("name", GAME_NAMES)
def test_golden_trajectory(name):
    module = golden_script()
    path = module.GOLDEN_DIR / f"{name}.npz"
    assert path.exists(), f"{path} missing: run scripts/make_game_goldens.py {name}"
    assert path.stat().st_size < 100 * 1024
    fresh = module.golden_arrays(name)
    with np.load(path) as stored:
        assert sorted(stored.files) == sorted(fresh), "regenerate with scripts/make_game_goldens.py"
        for key in stored.files:
            np.testing.assert_array_equal(fresh[key], stored[key], err_msg=key)


@pytest.mark.parametrize("name", GAME_NAMES)
def test_frames_are_uint8_channel_first_stacks(name):
    recording = small_recording(name)
    env = GameEnv(name, recording, frame_stack=4)
    obs, _ = env.reset(seed=2, options={"episode": 0, "start": 0})
    assert obs.shape == (4, FRAME_SIZE, FRAME_SIZE) and obs.dtype == np.uint8
    assert all(np.array_equal(obs[0], obs[k]) for k in range(4))  # stack filled on reset
    previous = obs
    for action in (0, 1, 0):
        obs, *_ = env.step(action)
        np.testing.assert_array_equal(obs[:-1], previous[1:])  # oldest first, shifted by one
        current = render_frames(env.game, env.sim.responsive, env.sim.unresponsive)[0]
        np.testing.assert_array_equal(obs[-1], current)
        previous = obs
    assert obs[-1].std() > 0  # something is drawn


@pytest.mark.parametrize("name", GAME_NAMES)
def test_render_overlays_the_expert_in_red(name):
    recording = small_recording(name)
    env = GameEnv(name, recording, render_mode="rgb_array", render_scale=2)
    env.reset(seed=0, options={"episode": 0, "start": 0})
    for _ in range(6):  # the same action over and over drifts away from the expert
        env.step(0)
    image = env.render()
    assert image.shape == (160, 160, 3) and image.dtype == np.uint8
    layer = env.game.expert_layer(env.sim.responsive, env.sim.expert, env.sim.unresponsive)[0]
    lit = np.repeat(np.repeat(layer > 0, 2, 0), 2, 1)
    red, green, blue = (image[..., c].astype(int) for c in range(3))
    assert np.all(green[~lit] == red[~lit]) and np.all(blue[~lit] == red[~lit])  # grey elsewhere
    if lit.any():
        assert np.all(red[lit] > green[lit])


def test_save_load_round_trip(tmp_path):
    recording = small_recording("pong")
    path = recording.save(tmp_path / "pong.npz")
    loaded = GameRecording.load(path)
    assert loaded.game == "pong" and loaded.seed == recording.seed
    np.testing.assert_array_equal(loaded.responsive, recording.responsive)
    np.testing.assert_array_equal(loaded.lengths, recording.lengths)
    np.testing.assert_array_equal(loaded.demo_actions, recording.demo_actions)
    assert_trees_equal(loaded.unresponsive, recording.unresponsive)
    assert [p.name for p in tmp_path.iterdir()] == ["pong.npz"]  # no temp file left
    env = GameEnv("pong", str(path))
    assert env.recording.num_episodes == recording.num_episodes


def _write_npz(path, **arrays):
    np.savez(path, **arrays)
    return path


def _valid_arrays(recording):
    arrays = {
        "format_version": np.int64(1),
        "kind": np.array("emdp_drive.GameRecording"),
        "game": np.array(recording.game),
        "seed": np.int64(recording.seed),
        "responsive": recording.responsive,
        "lengths": recording.lengths,
        "demo_actions": recording.demo_actions,
    }
    arrays.update({"unresponsive__" + k: v for k, v in recording.unresponsive.items()})
    return arrays


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"format_version": None}, "format_version"),
        ({"format_version": np.int64(99)}, "format_version"),
        ({"kind": np.array("emdp_drive.DrivingLog")}, "kind"),
        ({"responsive": None}, "responsive"),
        ({"lengths": np.array([1, 2, 3])}, "lengths"),
        ({"demo_actions": np.zeros((3, 5), np.int64)}, "demo_actions"),
        ({"unresponsive__ball": np.zeros((3, 7, 4))}, "unresponsive.ball"),
        ({"responsive": np.full((3, SMALL_STEPS, 2), np.nan)}, "responsive"),
    ],
)
def test_load_bad_files_names_file_and_field(tmp_path, change, field):
    arrays = _valid_arrays(small_recording("pong"))
    for key, value in change.items():
        if value is None:
            del arrays[key]
        else:
            arrays[key] = value
    path = _write_npz(tmp_path / "bad.npz", **arrays)
    with pytest.raises(LogFormatError) as error:
        GameRecording.load(path)
    assert str(path) in str(error.value) and field in str(error.value)


def test_load_missing_and_garbage_files(tmp_path):
    with pytest.raises(LogFormatError, match="no such file"):
        GameRecording.load(tmp_path / "nothing.npz")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip file")
    with pytest.raises(LogFormatError, match="garbage.npz"):
        GameRecording.load(garbage)


def test_env_rejects_invalid_actions_and_config():
    env = GameEnv("pong", small_recording("pong"))
    env.reset(seed=0)
    for bad in (5, -1, 1.5, "up", np.array([1, 2]), True):
        with pytest.raises(ActionError, match="0..4"):
            env.step(bad)
    env.step(np.int64(2))
    env.step(np.array(2))
    with pytest.raises(ConfigError, match="obs"):
        GameEnv("pong", small_recording("pong"), obs="pixels")
    with pytest.raises(ConfigError, match="not 'pong'"):
        GameEnv("pong", small_recording("breakout"))


def test_make_game_and_register():
    with pytest.raises(ConfigError) as error:
        make_game("pacman")
    assert all(name in str(error.value) for name in GAMES)
    register()
    register()  # idempotent
    for name in GAME_NAMES:
        assert env_id(name) in gymnasium.registry
    assert env_id("pong") == "emdp_drive/Pong-v0"
    recording = record_demonstrations("pong", n=2, max_len=30, seed=1)
    assert recording.responsive.shape[:2] == (2, 30)
    np.testing.assert_array_equal(recording.responsive, make_game("pong").play(2, 30, 1).responsive)


def test_env_records_demonstrations_when_none_given():
    env = GameEnv("breakout", num_demos=2, max_len=30, seed=3)
    assert env.recording.num_episodes == 2 and env.recording.seed == 3


def test_paper_cnn_layers_and_output_shape():
    import torch
    from torch import nn

    from emdp_drive.games.cnn import PaperCNN

    space = gymnasium.spaces.Box(0, 255, (4, FRAME_SIZE, FRAME_SIZE), np.uint8)
    model = PaperCNN(space)
    convs = [m for m in model.modules() if isinstance(m, nn.Conv2d)]
    assert [(c.in_channels, c.out_channels, c.kernel_size, c.stride) for c in convs] == [
        (4, 32, (8, 8), (4, 4)),
        (32, 64, (4, 4), (2, 2)),
        (64, 64, (2, 2), (1, 1)),
    ]
    linears = [m for m in model.modules() if isinstance(m, nn.Linear)]
    assert [(lin.in_features, lin.out_features) for lin in linears] == [(64 * 7 * 7, 512)]
    assert sum(isinstance(m, nn.ReLU) for m in model.modules()) == 4
    out = model(torch.rand(3, 4, FRAME_SIZE, FRAME_SIZE))
    assert out.shape == (3, 512) and model.features_dim == 512
    assert torch.all(out >= 0)
    with pytest.raises(ConfigError):
        PaperCNN(gymnasium.spaces.Box(-1, 1, (8,), np.float32))


@pytest.mark.parametrize(
    "name, padding, message",
    [
        ("pong", False, "Pong.demo_to_agent: demonstrator actions are 0..2 (NOOP, UP, DOWN)"),
        (
            "breakout",
            False,
            "Breakout.demo_to_agent: demonstrator actions are 0..3 (NOOP, FIRE, RIGHT, LEFT)",
        ),
        (
            "tennis",
            True,
            "Tennis.demo_to_agent: demonstrator actions are 0..4 (FIRE, UP, RIGHT, LEFT, DOWN)"
            " or -1 (padding)",
        ),
    ],
)
def test_demo_to_agent_refuses_unknown_demonstrator_actions(name, padding, message):
    """GamePort.check_demo_action: the port's actions in the message, the padding -1 only
    where the port maps it."""
    game = make_game(name)
    for bad in ([len(game.demo_actions)], [-2], [0, -1] if not padding else [-5]):
        with pytest.raises(ConfigError) as info:
            game.demo_to_agent(np.array(bad))
        assert str(info.value) == message
    actions = np.arange(-1 if padding else 0, len(game.demo_actions))
    assert game.check_demo_action(actions, padding=padding).tolist() == actions.tolist()
