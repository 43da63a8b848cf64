"""Behaviour cloning and the reference policies."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from emdp_drive.baselines import evaluation as ev
from emdp_drive.baselines import training as tr
from emdp_drive.baselines.bc import (
    BCConfig,
    BehaviourCloning,
    driving_expert_pairs,
    game_expert_pairs,
)
from emdp_drive.baselines.reference import (
    ConstantVelocityPolicy,
    ExpertReplayPolicy,
    IDMPolicy,
    RandomPolicy,
    reference_policies,
)
from emdp_drive.baselines.toy import kernel_log
from emdp_drive.envs import DrivingTask
from emdp_drive.errors import ConfigError

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def toy():
    log, actions = kernel_log(num_vehicles=6, num_steps=60, seed=0)
    return log, actions, tr.driving_env(log, ego="all", seed=0)


def test_inverse_pairs_are_the_generating_actions(toy):
    _log, actions, env = toy
    observations, pairs = driving_expert_pairs(env)
    kernel = env.unwrapped.task.kernel
    # episodes are the vehicles in column order, steps in time order
    expected = kernel.normalise_action(actions.transpose(1, 0, 2).reshape(-1, 2))
    assert observations.shape == (6 * 59, env.observation_space.shape[0])
    np.testing.assert_allclose(pairs, expected, atol=1e-4)
    # the observation is the env's own at the logged state
    obs, _ = env.reset(options={"episode": 2, "start": 7})
    np.testing.assert_allclose(observations[2 * 59 + 7], obs, atol=1e-6)


def test_bc_recovers_representable_expert(toy):
    """The controller is a function of observed speed and heading, so BC can fit it."""
    _, _, env = toy
    observations, actions = driving_expert_pairs(env)
    bc = BehaviourCloning.for_env(
        env, BCConfig(epochs=150, batch_size=64, learning_rate=3e-3, seed=0)
    )
    losses = bc.fit(observations, actions)
    predicted, _ = bc.predict(observations)
    assert losses[-1] < 0.05 * losses[0]
    assert np.mean(np.abs(predicted - actions)) < 0.02
    pins = ev.evaluation_pins(env)
    bc_return = ev.summarise(ev.run_episodes(bc, env, pins))["return"]
    constant = ev.summarise(ev.run_episodes(ConstantVelocityPolicy(env), env, pins))["return"]
    assert bc_return > 0.3 * constant  # returns are negative: much closer to 0


def test_bc_save_load_same_actions(toy, tmp_path):
    _, _, env = toy
    observations, actions = driving_expert_pairs(env)
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=2, seed=1))
    bc.fit(observations, actions)
    path = bc.save(tmp_path / "bc.pt")
    loaded = BehaviourCloning.load(path)
    np.testing.assert_array_equal(loaded.predict(observations)[0], bc.predict(observations)[0])
    assert loaded.history == bc.history
    assert list(tmp_path.iterdir()) == [path]  # no temp file left behind
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(ConfigError, match="junk.pt"):
        BehaviourCloning.load(tmp_path / "junk.pt")


def test_bc_rejects_bad_data(toy):
    _, _, env = toy
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=1))
    with pytest.raises(ConfigError, match="observations"):
        bc.fit(np.zeros((4, 3), np.float32), np.zeros((4, 2), np.float32))
    with pytest.raises(ConfigError, match="finite"):
        bc.fit(np.zeros((4, env.observation_space.shape[0]), np.float32), np.full((4, 2), np.nan))


def test_reference_policies_order(toy):
    _, _, env = toy
    pins = ev.evaluation_pins(env)
    returns = {
        name: ev.summarise(ev.run_episodes(p, env, pins))["return"]
        for name, p in reference_policies(env, seed=0).items()
    }
    assert returns["expert-replay"] > -0.5  # ~0: the kernel reproduces its own log
    assert returns["expert-replay"] > returns["constant-velocity"] > returns["random"]


def test_reference_predict_shapes(toy):
    _, _, env = toy
    obs, _ = env.reset(seed=3)
    batch = np.stack([obs, obs, obs])
    assert ConstantVelocityPolicy(env).predict(obs)[0].shape == (2,)
    assert ConstantVelocityPolicy(env).predict(batch)[0].shape == (3, 2)
    first = RandomPolicy(env, seed=5).predict(batch)[0]
    np.testing.assert_array_equal(first, RandomPolicy(env, seed=5).predict(batch)[0])
    assert np.all(np.abs(first) <= 1)
    action, state = ExpertReplayPolicy(env).predict(obs)
    assert action.shape == (2,) and state is None
    np.testing.assert_allclose(action, env.unwrapped.expert_action())
    with pytest.raises(ConfigError):
        ConstantVelocityPolicy(env).predict(np.zeros(3))


def test_game_pairs_use_demonstrator_actions():
    from emdp_drive.games import record_demonstrations

    recording = record_demonstrations("pong", n=2, max_len=40, seed=0)
    env = tr.game_env("pong", recording, seed=0, obs="objects")
    observations, actions = game_expert_pairs(env)
    total = int(np.sum(recording.lengths - 1))
    assert observations.shape[0] == actions.shape[0] == total
    np.testing.assert_array_equal(
        actions[: recording.lengths[0] - 1], recording.demo_actions[0, : recording.lengths[0] - 1]
    )
    # expert replay through demo_to_agent reproduces the demonstration: return 0
    pins = ev.evaluation_pins(env)
    assert ev.summarise(ev.run_episodes(ExpertReplayPolicy(env), env, pins))[
        "return"
    ] == pytest.approx(0.0)
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=1))
    assert bc.num_actions == len(env.unwrapped.game.demo_actions)
    played, _ = bc.predict(observations[:5])
    assert set(played.tolist()) <= set(env.unwrapped.game.demo_to_agent(np.arange(3)).tolist())


def test_batched_evaluation_equals_the_episode_loop(toy):
    log, _, env = toy
    pins = ev.evaluation_pins(env, window=15)
    task = DrivingTask(log, ego="all", num_slots=len(pins), terminations=())
    observations, actions = driving_expert_pairs(env)
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=2, seed=0))
    bc.fit(observations, actions)
    for policy in (ConstantVelocityPolicy(env), IDMPolicy(env), bc):
        loop = ev.run_episodes(policy, env, pins, max_steps=25)
        batched = ev.run_episodes_batched(policy, task, pins, max_steps=25)
        assert [r.length for r in loop] == [r.length for r in batched]
        for a, b in zip(loop, batched, strict=True):
            assert (a.episode, a.start, a.terminated, a.collided) == (
                b.episode,
                b.start,
                b.terminated,
                b.collided,
            )
            np.testing.assert_allclose([a.ret, a.ade, a.fde], [b.ret, b.ade, b.fde], rtol=1e-5)
    with pytest.raises(ConfigError, match="num_slots=len"):
        ev.run_episodes_batched(bc, task, pins[:-1])


def _hand_observation(config, **features):
    obs = np.zeros(config.size, np.float32)
    for name, value in features.items():
        obs[config.column(name)] = value
    return obs


def test_idm_brakes_for_a_closing_leader_and_keeps_its_lane(toy):
    _, _, env = toy
    idm = IDMPolicy(
        env, desired_speed=25.0, time_headway=1.0, min_gap=2.0, max_accel=1.5, comfort_brake=3.0
    )
    config = env.unwrapped.task.observation_config
    p, v = config.position_scale, config.speed_scale
    free = _hand_observation(config, speed=20 / v, lead_gap=config.max_range / p)
    np.testing.assert_allclose(idm.physical(free[None])[0], [1.5 * (1 - (20 / 25) ** 4), 0.0])
    hold = IDMPolicy(env)  # the default: keep the speed unless IDM brakes
    np.testing.assert_allclose(hold.physical(free[None])[0], [0.0, 0.0], atol=1e-12)
    # 20 m/s, a leader 15 m ahead closing at 5 m/s: s* = 2 + 20 + 20*5/(2*sqrt(4.5))
    close = _hand_observation(
        config, speed=20 / v, lead_gap=15 / p, lead_closing=5 / v, lead_present=1.0
    )
    wanted = 2.0 + 20.0 + 100.0 / (2 * np.sqrt(4.5))
    accel = idm.physical(close[None])[0, 0]
    np.testing.assert_allclose(accel, 1.5 * (1 - (20 / 25) ** 4 - (wanted / 15.0) ** 2))
    far = _hand_observation(config, speed=20 / v, lead_gap=60 / p, lead_present=1.0)
    assert hold.physical(far[None])[0, 0] == 0.0  # farther than s*: hold
    np.testing.assert_allclose(hold.physical(close[None])[0, 0], 1.5 * (1 - (wanted / 15.0) ** 2))
    action = idm.predict(close)[0]
    assert action.shape == (2,) and action[0] == -1.0  # clipped to the policy's range


def test_idm_leader_mode_holds_and_follows_a_faster_close_leader(toy):
    _, _, env = toy
    config = env.unwrapped.task.observation_config
    p, v = config.position_scale, config.speed_scale
    hold = IDMPolicy(env)
    follow = IDMPolicy(env, desired_speed="leader", follow_gap=20.0)

    def accel(policy, **features):
        return policy.physical(_hand_observation(config, **features)[None])[0, 0]

    # no leader, a slower one closing in, a faster one beyond follow_gap: as "hold"
    for features in (
        {"speed": 10 / v, "lead_gap": config.max_range / p},
        {"speed": 10 / v, "lead_gap": 12 / p, "lead_closing": 4 / v, "lead_present": 1.0},
        {"speed": 10 / v, "lead_gap": 30 / p, "lead_closing": -5 / v, "lead_present": 1.0},
    ):
        assert accel(follow, **features) == accel(hold, **features)
    assert accel(hold, speed=10 / v, lead_gap=12 / p, lead_closing=4 / v, lead_present=1.0) < 0
    # a queue moving off: stopped ego, leader 15 m ahead at 4 m/s (closing -4 m/s)
    moving_off = {"speed": 0.0, "lead_gap": 15 / p, "lead_closing": -4 / v, "lead_present": 1.0}
    assert accel(hold, **moving_off) == 0.0  # "hold" never restarts
    interaction = (2.0 / 15.0) ** 2  # s* = s0 at zero speed
    np.testing.assert_allclose(accel(follow, **moving_off), 1.5 * (1 - interaction))
    # 8 m/s behind a leader at 10 m/s, 15 m ahead: towards its speed, capped by IDM
    wanted = 2.0 + 8.0 - 8.0 * 2.0 / (2 * np.sqrt(4.5))
    expected = 1.5 * min(1 - (wanted / 15.0) ** 2, 1 - (8 / 10) ** 4)
    got = accel(follow, speed=8 / v, lead_gap=15 / p, lead_closing=-2 / v, lead_present=1.0)
    np.testing.assert_allclose(got, expected, rtol=1e-5)
    with pytest.raises(ConfigError, match="follow_gap"):
        IDMPolicy(env, follow_gap=0.0)


def test_choose_reference_takes_the_lowest_validation_ade():
    from emdp_drive.baselines.recipe import ValidationScorer, choose_reference
    from emdp_drive.synthetic import lane_change_log

    logs = [lane_change_log(seed=3, duration=10.0)]
    scorer = ValidationScorer(logs, "all", {"kernel": tr.highway_kernel(logs)}, 50)

    def fast(task):  # constant full throttle: far off the experts
        class Throttle:
            def predict(self, obs, state=None, episode_start=None, deterministic=True):
                return np.tile(np.float32([1.0, 0.0]), (len(obs), 1)), None

        return Throttle()

    candidates = {"throttle": fast, "idm": IDMPolicy, "cv": ConstantVelocityPolicy}
    name, factory, scores = choose_reference(scorer, candidates)
    assert set(scores) == set(candidates) and factory is candidates[name]
    assert scores[name] == min(scores.values()) and name != "throttle"
    assert scores["idm"] == scorer(IDMPolicy(scorer.task))["ade"]
    with pytest.raises(ConfigError, match="at least one"):
        choose_reference(scorer, {})


def test_idm_accelerates_to_the_limit_and_steers_back_to_the_lane():
    from emdp_drive.synthetic import lane_change_log

    env = tr.driving_env(lane_change_log(seed=0, duration=5.0), seed=0)
    config = env.unwrapped.task.observation_config
    idm = IDMPolicy(env, desired_speed="limit")
    v, size = config.speed_scale, config.size_scale
    obs = _hand_observation(
        config, speed=20 / v, lane_speed_limit=30 / v, lane_offset=1.0 / size, lead_gap=2.0
    )
    accel, steer = idm.physical(obs[None])[0]
    np.testing.assert_allclose(accel, 1.5 * (1 - (20 / 30) ** 4), rtol=1e-6)
    assert steer < 0  # 1 m left of the centre line: turn right
    obs[config.column("lane_offset")] = -1.0 / size
    assert idm.physical(obs[None])[0, 1] > 0


def test_ppo_starts_at_constant_velocity_or_at_bc(toy):
    log, _, env = toy
    venv = tr.driving_vec_env(log, 4, ego="all", seed=0)
    model = tr.make_ppo(venv, seed=0)
    obs = np.stack([env.reset(seed=s)[0] for s in range(5)])
    tr.zero_action_mean(model)
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], 0.0)
    observations, actions = driving_expert_pairs(env)
    bc = BehaviourCloning.for_env(env, BCConfig(epochs=3, seed=0))
    bc.fit(observations, actions)
    tr.init_actor_from_bc(model, bc)
    with torch.no_grad():
        raw = bc.network(torch.as_tensor(obs)).numpy()
    np.testing.assert_allclose(
        model.predict(obs, deterministic=True)[0], np.clip(raw, -1, 1), atol=1e-6
    )
    wide = tr.make_ppo(venv, seed=0, policy_kwargs={"net_arch": {"pi": [32], "vf": [32]}})
    with pytest.raises(ConfigError, match="differ from PPO"):
        tr.init_actor_from_bc(wide, bc)


def test_residual_env_adds_the_reference_and_clips(toy):
    from emdp_drive.baselines.residual import ResidualPolicy, ResidualVecEnv
    from emdp_drive.envs import EgoReplayVecEnv

    log, _, _env = toy

    class Constant:
        def __init__(self, value):
            self.value = np.asarray(value, np.float32)

        def predict(self, obs, deterministic=True):
            return np.broadcast_to(self.value, (*np.shape(obs)[:-1], 2)).copy(), None

    base = EgoReplayVecEnv(log, 3, ego="all", seed=0, terminations=())
    sent = []
    original = base.step_async
    base.step_async = lambda actions: (sent.append(np.array(actions)), original(actions))[1]
    venv = ResidualVecEnv(base, Constant([0.5, -0.2]), scale=(1.0, 0.5))
    venv.reset()
    venv.step(np.array([[0.2, 0.4], [0.9, 0.0], [-0.1, -2.0]], np.float32))
    np.testing.assert_allclose(sent[-1], [[0.7, 0.0], [1.0, -0.2], [0.4, -1.0]], atol=1e-6)
    policy = ResidualPolicy(Constant([0.1, 0.1]), Constant([0.5, -0.2]))
    np.testing.assert_allclose(policy.predict(np.zeros((2, 4)))[0], [[0.6, -0.1]] * 2, atol=1e-6)
    for bad in (0.0, -1.0, "x", (1.0, 1.0, 1.0)):
        with pytest.raises(ConfigError, match="scale"):
            ResidualVecEnv(base, Constant([0, 0]), scale=bad)


def test_recipe_settings_are_checked():
    from emdp_drive.baselines.recipe import DrivingRecipe, train_driving_ppo

    for bad in ({"steps": 0}, {"num_envs": 2.5}, {"gamma": 1.5}, {"learning_rate": 0.0}):
        with pytest.raises(ConfigError):
            DrivingRecipe(**bad)
    with pytest.raises(ConfigError, match="residual=False"):
        train_driving_ppo([], None, init_from=object())
