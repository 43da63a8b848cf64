"""EgoReplayEnv: the gymnasium contract, replay fidelity, determinism, bad input, rendering."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from _logs import straight_log

from emdp_drive import EgoReplayEnv, ObservationConfig
from emdp_drive.ego_kernel import BicycleParams, KinematicBicycle
from emdp_drive.envs import DrivingTask
from emdp_drive.errors import ActionError, ConfigError
from emdp_drive.log_replay import DrivingLog
from emdp_drive.road import LaneSegments, RoadGeometry, lane_features
from emdp_drive.shaping import DivergenceTermination, ProximityCost
from emdp_drive.synthetic import lane_change_log


@pytest.fixture(scope="module")
def log():
    return lane_change_log(duration=20.0)


def test_gymnasium_check_env(log):
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    from emdp_drive.envs import ENV_ID, register

    register()  # made through the registry the env has a spec, so the checker can re-make it
    # in every render mode it declares
    check_env(gym.make(ENV_ID, log=log, seed=0).unwrapped, skip_render_check=False)
    discrete = gym.make(ENV_ID, log=log, action="discrete", render_mode="rgb_array", seed=0)
    check_env(discrete.unwrapped)


def test_sb3_check_env(log):
    from stable_baselines3.common.env_checker import check_env

    check_env(EgoReplayEnv(log, seed=0), warn=True)
    check_env(EgoReplayEnv(log, action="discrete", seed=0), warn=True)


def test_registered_id(log, tmp_path):
    path = log.save(tmp_path / "log.npz")
    env = gym.make("emdp_drive/EgoReplay-v0", log=str(path))
    obs, info = env.reset(seed=3)
    assert obs.shape == env.observation_space.shape and info["ego_id"] == "ego"


def test_replayed_vehicles_equal_the_log_whatever_the_actions(log):
    env = EgoReplayEnv(log, ego="all", terminations=(), seed=1)
    rng = np.random.default_rng(0)
    env.reset(seed=1)
    demos = env.task.demos
    for _ in range(300):
        _, _, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 2))
        sim = env.sim
        e, t = sim.episode[0], sim.step_index[0]
        step = demos.episode_info["start_step"][e] + t
        ego_col = demos.episode_info["ego_column"][e]
        others = np.arange(log.num_vehicles) != ego_col
        for name in ("x", "y", "heading", "speed", "length", "width"):
            np.testing.assert_array_equal(
                sim.unresponsive[name][0, others], getattr(log, name)[step, others]
            )
        np.testing.assert_array_equal(sim.unresponsive["valid"][0, others], log.valid[step, others])
        assert not sim.unresponsive["valid"][0, ego_col]
        if terminated or truncated:
            env.reset()


def test_replay_fidelity_with_inverse_kernel_actions(log):
    """Prop. 2.1: the expert's own motion, recovered by the inverse kernel, gives return ~0."""
    env = EgoReplayEnv(log, ego="ego", seed=0)
    env.reset(options={"episode": 0, "start": 0})
    errors, total, lateral = [], 0.0, []
    while True:
        _, reward, terminated, truncated, info = env.step(env.expert_action())
        total += reward
        errors.append(np.hypot(*(info["ego"][:2] - info["expert"][:2])))
        lateral.append(info["ego"][1])
        if terminated or truncated:
            break
    assert truncated and not terminated, "the expert replay never collides"
    assert len(errors) == log.num_steps - 1
    assert np.mean(errors) < 0.01, f"mean position error {np.mean(errors):.4f} m"
    # the default reward also weighs heading (x20) and speed: the closed-loop replay aims at
    # positions, so those carry a little error (mm-level speed, sub-milliradian heading)
    assert total > -0.02 * len(errors)
    assert np.ptp(lateral) > 3.0, "the ego really changed lanes"


def test_open_loop_heading_inverse_reproduces_a_kernel_made_log():
    params = BicycleParams(lf=2.25, lr=2.25, dt=0.1)
    kernel = KinematicBicycle(params)
    rng = np.random.default_rng(0)
    actions = np.stack([rng.uniform(-2, 2, 80), 0.05 * np.sin(np.arange(80) / 8)], -1)
    state = np.array([[0.0, 0.0, 0.0, 15.0]])
    states = [state]
    for a in actions:
        states.append(kernel.forward(states[-1], a[None]))
    states = np.concatenate(states)
    recovered = kernel.inverse(states[:-1], states[1:])
    np.testing.assert_allclose(recovered.action, actions, atol=1e-6)


def test_same_seed_same_rollout(log):
    def rollout(seed):
        env = EgoReplayEnv(log, ego="all", seed=None)
        obs, _ = env.reset(seed=seed)
        trace = [obs]
        action_rng = np.random.default_rng(5)
        for _ in range(200):
            obs, reward, terminated, truncated, _ = env.step(action_rng.uniform(-1, 1, 2))
            trace.append(np.append(obs, reward))
            if terminated or truncated:
                obs, _ = env.reset()
                trace.append(obs)
        return np.concatenate(trace)

    a, b, c = rollout(11), rollout(11), rollout(12)
    assert a.tobytes() == b.tobytes()
    assert a.shape != c.shape or a.tobytes() != c.tobytes()


@pytest.mark.parametrize(
    "action, message",
    [
        (np.array([np.nan, 0.0]), "NaN"),
        (np.array([np.inf, 0.0]), "NaN or inf"),
        (np.zeros(3), "shape"),
        (np.zeros((2, 2)), "shape"),
        ("fast", "numeric"),
    ],
)
def test_bad_continuous_actions(log, action, message):
    env = EgoReplayEnv(log, seed=0)
    env.reset()
    with pytest.raises(ActionError, match=message):
        env.step(action)


@pytest.mark.parametrize("action", [-1, 9, 2.5, np.array([1, 2])])
def test_bad_discrete_actions(log, action):
    env = EgoReplayEnv(log, action="discrete", seed=0)
    env.reset()
    with pytest.raises(ActionError, match="0..8"):
        env.step(action)


def test_out_of_range_continuous_actions_are_clipped(log):
    a, b = EgoReplayEnv(log, seed=0), EgoReplayEnv(log, seed=0)
    a.reset(seed=0)
    b.reset(seed=0)
    np.testing.assert_array_equal(
        a.step(np.array([5.0, -7.0]))[0], b.step(np.array([1.0, -1.0]))[0]
    )


def test_bad_constructor_arguments(log):
    with pytest.raises(ConfigError, match="dt"):
        EgoReplayEnv(log, kernel=KinematicBicycle(BicycleParams(dt=0.2)))
    with pytest.raises(ConfigError, match="action"):
        EgoReplayEnv(log, action="joystick")
    with pytest.raises(ConfigError, match="steps_per_action"):
        EgoReplayEnv(log, steps_per_action=0)
    with pytest.raises(ConfigError, match="unknown vehicle id"):
        EgoReplayEnv(log, ego="ghost")
    with pytest.raises(ConfigError, match="one-step"):
        EgoReplayEnv(straight_log(num_steps=1))
    with pytest.raises(ConfigError, match="empty"):
        EgoReplayEnv([])
    with pytest.raises(ConfigError, match="render_mode"):
        EgoReplayEnv(log, render_mode="human")
    with pytest.raises(ConfigError, match="num_neighbors"):
        ObservationConfig(num_neighbors=-1)
    env = EgoReplayEnv(log)
    with pytest.raises(ConfigError, match="reset"):
        env.step(np.zeros(2))


def test_observation_lists_nearest_neighbours_in_the_ego_frame():
    log = straight_log(
        num_steps=10, num_vehicles=4
    )  # cars at x + 0, 10, 20, 30 and y = 0, 4, 8, 12
    env = EgoReplayEnv(
        log,
        ego="car1",
        observation=ObservationConfig(
            num_neighbors=2, position_scale=1.0, speed_scale=1.0, size_scale=1.0
        ),
    )
    obs, _ = env.reset(options={"episode": 0, "start": 0})
    assert obs[:5].tolist() == pytest.approx([10.0, 1.0, 0.0, 4.5, 1.8])
    first, second = obs[5:13], obs[13:21]
    # car0 is 10 m behind and 4 m right; car2 10 m ahead and 4 m left: equally near, both seen
    seen = sorted([tuple(first[:2]), tuple(second[:2])])
    assert seen == [pytest.approx((-10.0, -4.0)), pytest.approx((10.0, 4.0))]
    assert first[2:5].tolist() == pytest.approx([0.0, 0.0, 0.0]) and first[7] == 1.0


def test_info_and_terms(log):
    env = EgoReplayEnv(
        log,
        reward_terms=None,
        terminations=(DivergenceTermination(5.0),),
        seed=0,
    )
    env.reset(options={"episode": 0, "start": 10})
    _, reward, _, _, info = env.step(np.array([1.0, 0.0]))
    assert set(info) >= {
        "reward_terms",
        "termination_terms",
        "expert",
        "ego",
        "collision",
        "log_time",
        "step",
    }
    assert reward == pytest.approx(sum(info["reward_terms"].values()))
    assert info["log_time"] == pytest.approx(1.1)
    assert info["termination_terms"] == {"divergence": False}
    shaped = EgoReplayEnv(log, reward_terms=(ProximityCost(),), seed=0)
    shaped.reset()
    assert set(shaped.step(np.zeros(2))[4]["reward_terms"]) == {"proximity", "termination_penalty"}


def test_collision_terminates(log):
    # put the ego in a car's path: brake hard while the car behind keeps going
    env = EgoReplayEnv(straight_log(num_steps=200, num_vehicles=2, lane_gap=0.0), ego="car1")
    env.reset(options={"episode": 0, "start": 0})
    for _ in range(199):
        _, _, terminated, truncated, info = env.step(np.array([-1.0, 0.0]))
        if terminated or truncated:
            break
    assert terminated and info["collision"] and info["termination_terms"]["collision"]
    # crashing does not pay: the "held" rule (the default) charges the state held at the crash
    # against the expert at every skipped step (the expert drove on, so it costs more than
    # charging the crash step's distance again, the "last" rule)
    terms = info["reward_terms"]
    task = env.task
    assert task.sim.penalty == "held"
    step = int(task.sim.step_index[0])
    skipped = task.demos.lengths[0] - 1 - step
    assert skipped > 0
    held = task.sim.responsive[:1].repeat(skipped, axis=0)
    future = task.demos.responsive[0, step + 1 : step + 1 + skipped]
    term = task.sim.reward_terms[0]
    expected = -term.scale * term.distance(held, future).sum()
    assert terms["termination_penalty"] == pytest.approx(expected, rel=1e-9)
    assert expected < terms["log_distance"] * skipped < 0
    task.sim.penalty = "last"
    last = {term.name: np.array([terms["log_distance"]])}
    charged = task.sim.termination_penalty(np.array([True]), last)
    assert charged[0] == pytest.approx(terms["log_distance"] * skipped)


def test_steps_per_action_holds_the_action(log):
    one = EgoReplayEnv(log, seed=0)
    three = EgoReplayEnv(log, steps_per_action=3, seed=0)
    one.reset(options={"episode": 0, "start": 0})
    three.reset(options={"episode": 0, "start": 0})
    total = sum(one.step(np.array([0.5, 0.1]))[1] for _ in range(3))
    obs3, reward3, *_ = three.step(np.array([0.5, 0.1]))
    assert reward3 == pytest.approx(total)
    np.testing.assert_array_equal(obs3, one.task.observe()[0])


def test_render_draws_ego_others_and_expert_ghost(log):
    env = EgoReplayEnv(log, render_mode="rgb_array", seed=0)
    env.reset(options={"episode": 0, "start": 0})
    frame = env.render()
    assert frame.shape == (200, 400, 3) and frame.dtype == np.uint8
    centre = frame[100, 200]
    assert centre[1] > 150 and centre[0] < 150, "the ego (green) is in the middle"
    for _ in range(15):
        env.step(np.array([-1.0, 0.0]))  # fall behind the logged ego
    frame = env.render()
    reds = (frame[..., 0] > frame[..., 1] + 40) & (frame[..., 0] > frame[..., 2] + 40)
    assert reds.any(), "the expert ghost is drawn"
    assert (frame[..., 2] > 180).any(), "replayed vehicles are drawn"


# -- lane features -------------------------------------------------------------------------------


def _one_lane_road(points, width=4.0):
    points = np.asarray(points, np.float64)
    return RoadGeometry(
        centerline=points[None],
        point_valid=np.ones((1, len(points)), bool),
        width=np.array([width]),
        lane_ids=["a"],
    )


def test_lane_features_by_hand():
    # an L-shaped lane: east along y = 0 to x = 10, then north along x = 10
    lanes = LaneSegments.from_roads([_one_lane_road([[0, 0], [10, 0], [10, 10]])])
    ego = np.array(
        [
            [5.0, 1.0, 0.0, 10.0],  # 1 m left of the first leg, aligned
            [5.0, -0.5, 0.3, 10.0],  # 0.5 m right, heading 0.3 rad left of the lane
            [11.0, 6.0, np.pi / 2, 10.0],  # 1 m right of the northbound leg
            [-3.0, 4.0, 0.0, 10.0],  # before the start: 5 m from the first point, to the left
        ]
    )
    got = lane_features(ego, lanes, np.zeros(4, np.int64))
    np.testing.assert_allclose(got[:, 0], [1.0, -0.5, -1.0, 5.0], atol=1e-12)
    np.testing.assert_allclose(got[:, 1], [0.0, -0.3, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(got[:, 2], 2.0)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_lane_features_in_the_observation_follow_the_ego(backend):
    log = lane_change_log(seed=0, duration=12.0)
    config = ObservationConfig(num_neighbors=2, lane_features=True)
    env = EgoReplayEnv(log, observation=config, backend=backend, terminations=())
    assert env.observation_space.shape == (5 + 16 + 10 + 4,)
    lane = config.layout()["lane"]
    obs, _ = env.reset(options={"episode": 0, "start": 0})
    # the synthetic ego starts on lane 0's centre line (y = 0), aligned with it (no speed limit)
    np.testing.assert_allclose(obs[lane], [0.0, 0.0, 3.5 / 2 / config.size_scale, 0.0], atol=1e-4)
    for _ in range(5):  # steer left: the ego moves left of the lane and turns away from it
        obs, *_ = env.step(np.array([0.0, 1.0], np.float32))
    assert obs[lane][0] > 0.0 and obs[lane][1] < 0.0


def test_lane_features_compiled_equal_numpy():
    logs = [lane_change_log(seed=s, duration=10.0, num_lanes=2 + s) for s in range(3)]
    config = ObservationConfig(num_neighbors=3, lane_features=True)
    tasks = [
        DrivingTask(logs, ego="all", num_slots=40, seed=1, observation=config, backend=b)
        for b in ("numpy", "numba")
    ]
    rng = np.random.default_rng(0)
    for task in tasks:
        task.reset()
    for _ in range(30):
        actions = rng.uniform(-1, 1, (40, 2))
        results = [task.step(task.physical_action(actions)) for task in tasks]
        np.testing.assert_allclose(tasks[0].observe(), tasks[1].observe(), atol=1e-6)
        for task in tasks:
            task.reset(results[0][1] | results[0][2])
    offset = config.layout()["lane"].start
    assert np.abs(tasks[0].observe()[:, offset]).max() > 0  # the feature is not trivially zero


def test_lane_features_need_a_road():
    log = lane_change_log(seed=0, duration=5.0)
    bare = DrivingLog.create(
        x=log.x, y=log.y, heading=log.heading, speed=log.speed, length=log.length,
        width=log.width, valid=log.valid, ids=list(log.ids), dt=log.dt,
        metadata={"source": "bare-test-log"},
    )  # fmt: skip
    with pytest.raises(ConfigError, match=r"bare-test-log has no.*field 'road'"):
        EgoReplayEnv(bare, observation=ObservationConfig(lane_features=True))
    EgoReplayEnv(bare)  # without lane features a road is not needed
