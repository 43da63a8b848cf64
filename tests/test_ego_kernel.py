"""KinematicBicycle: closed-form cases, limits, highway-env agreement, exact inverse."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from emdp_drive.ego_kernel import BicycleParams, KinematicBicycle
from emdp_drive.errors import ConfigError


def run(kernel, state, action, steps):
    states = [np.asarray(state, np.float64)[None]]
    for _ in range(steps):
        states.append(kernel.forward(states[-1], np.asarray(action, np.float64)[None]))
    return np.concatenate(states)


def test_straight_line_at_constant_speed():
    kernel = KinematicBicycle(BicycleParams(dt=0.1))
    heading = 0.7
    states = run(kernel, [1.0, 2.0, heading, 12.0], [0.0, 0.0], 50)
    # 50 steps of 0.1 s at 12 m/s along the heading: 60 m
    np.testing.assert_allclose(states[-1, 0], 1.0 + 60.0 * np.cos(heading), atol=1e-9)
    np.testing.assert_allclose(states[-1, 1], 2.0 + 60.0 * np.sin(heading), atol=1e-9)
    np.testing.assert_allclose(states[:, 2], heading, atol=1e-12)
    np.testing.assert_allclose(states[:, 3], 12.0)


def test_constant_steering_turns_on_the_bicycle_radius():
    params = BicycleParams(lf=1.2, lr=1.6, dt=0.001)
    kernel = KinematicBicycle(params)
    steer, speed = 0.2, 5.0
    beta = np.arctan(params.lr / (params.lf + params.lr) * np.tan(steer))
    radius = params.lr / np.sin(beta)  # the reference point circles with R = lr / sin(beta)
    yaw_rate = speed / radius
    steps = 2000
    states = run(kernel, [0.0, 0.0, 0.0, speed], [0.0, steer], steps)
    np.testing.assert_allclose(np.unwrap(states[:, 2])[-1], yaw_rate * steps * params.dt, rtol=1e-9)
    # the turn's centre is R away, to the left of the velocity direction
    centre = np.array([-radius * np.sin(beta), radius * np.cos(beta)])
    distances = np.hypot(states[:, 0] - centre[0], states[:, 1] - centre[1])
    np.testing.assert_allclose(distances, radius, rtol=2e-3)


def test_braking_to_a_stop_and_no_reversing():
    params = BicycleParams(dt=0.1, max_brake=6.0, min_speed=0.0, action_accel=6.0)
    kernel = KinematicBicycle(params)
    states = run(kernel, [0.0, 0.0, 0.0, 15.0], kernel.scale_action(np.array([-1.0, 0.0])), 40)
    # v = 15 - 6 t reaches 0 at t = 2.5 s (step 25) and stays there
    np.testing.assert_allclose(
        states[:26, 3], np.maximum(15.0 - 0.6 * np.arange(26), 0.0), atol=1e-9
    )
    assert np.all(states[26:, 3] == 0.0)
    # Euler distance: sum of speeds before the stop times dt
    np.testing.assert_allclose(states[-1, 0], 0.1 * np.sum(15.0 - 0.6 * np.arange(25)), atol=1e-9)
    assert np.all(np.diff(states[:, 0]) >= 0), "the car never rolls backwards"


def test_limits_are_respected():
    params = BicycleParams(max_accel=3.0, max_brake=4.0, max_steer=0.5, max_speed=20.0, dt=0.1)
    kernel = KinematicBicycle(params)
    state = np.array([[0.0, 0.0, 0.0, 19.9]] * 3)
    action = np.array([[100.0, 3.0], [-100.0, -3.0], [0.0, 0.0]])
    nxt = kernel.forward(state, action)
    assert nxt[0, 3] == 20.0  # speed capped
    np.testing.assert_allclose(nxt[1, 3], 19.9 - 0.4)  # braking capped at 4 m/s^2
    beta_max = np.arctan(0.5 * np.tan(0.5))
    np.testing.assert_allclose(nxt[0, 2], 19.9 / params.lr * np.sin(beta_max) * 0.1)
    # the policy's range is symmetric (action_accel, default 5 m/s^2), not the physical limits
    np.testing.assert_allclose(kernel.scale_action(np.array([1.0, -1.0])), [5.0, -0.5])
    np.testing.assert_allclose(kernel.scale_action(np.array([-1.0, 2.0])), [-5.0, 0.5])


def test_policy_action_range_is_symmetric_and_separate_from_the_limits():
    params = BicycleParams(max_accel=5.0, max_brake=8.0, max_steer=0.5, action_accel=2.0)
    kernel = KinematicBicycle(params)
    scaled = kernel.scale_action(np.array([[0.5, 0.2], [-0.5, -0.2]]))
    np.testing.assert_allclose(scaled, [[1.0, 0.1], [-1.0, -0.1]])  # zero-mean noise: no bias
    np.testing.assert_allclose(kernel.normalise_action(scaled), [[0.5, 0.2], [-0.5, -0.2]])
    narrow = KinematicBicycle(BicycleParams(max_steer=0.5, action_steer=0.1))
    assert narrow.params.action_scale == (5.0, 0.1)
    np.testing.assert_allclose(narrow.scale_action(np.array([0.0, -1.0])), [0.0, -0.1])
    with pytest.raises(ConfigError, match="action_steer"):
        BicycleParams(max_steer=0.5, action_steer=0.6)
    with pytest.raises(ConfigError, match="action_accel"):
        BicycleParams(action_accel=0.0)


@pytest.mark.parametrize(
    "field, value",
    [("lf", 0.0), ("lr", -1.0), ("dt", np.nan), ("max_steer", 2.0), ("max_speed", -5.0)],
)
def test_invalid_parameters_raise(field, value):
    with pytest.raises(ConfigError, match=field if field != "max_speed" else "min_speed"):
        BicycleParams(**{field: value})


def test_agrees_with_highway_env_vehicle_step():
    from highway_env.road.road import Road, RoadNetwork
    from highway_env.vehicle.kinematics import Vehicle

    road = Road(RoadNetwork.straight_road_network(lanes=3), np_random=np.random.default_rng(0))
    dt = 1 / 15
    kernel = KinematicBicycle(BicycleParams.highway_env(length=Vehicle.LENGTH, dt=dt))
    rng = np.random.default_rng(0)
    vehicle = Vehicle(road, position=[5.0, 1.0], heading=0.1, speed=20.0)
    state = np.array([[5.0, 1.0, 0.1, 20.0]])
    for _ in range(200):
        accel, steer = rng.uniform(-4, 4), rng.uniform(-0.5, 0.5)
        vehicle.act({"acceleration": accel, "steering": steer})
        vehicle.step(dt)
        state = kernel.forward(state, np.array([[accel, steer]]))
        np.testing.assert_allclose(state[0, :2], vehicle.position, rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            state[0, 2], (vehicle.heading + np.pi) % (2 * np.pi) - np.pi, atol=1e-9
        )
        np.testing.assert_allclose(state[0, 3], vehicle.speed, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(
    speed=st.floats(1.0, 35.0),
    heading=st.floats(-3.1, 3.1),
    accel=st.floats(-7.9, 4.9),
    steer=st.floats(-0.78, 0.78),
    lf=st.floats(0.8, 3.0),
    lr=st.floats(0.8, 3.0),
)
def test_inverse_then_forward_reproduces_a_kernel_step(speed, heading, accel, steer, lf, lr):
    kernel = KinematicBicycle(BicycleParams(lf=lf, lr=lr, dt=0.1))
    state = np.array([[3.0, -2.0, heading, speed]])
    nxt = kernel.forward(state, np.array([[accel, steer]]))
    for match in ("heading", "position"):
        inv = kernel.inverse(state, nxt, match=match)
        assert inv.reachable[0]
        np.testing.assert_allclose(inv.acceleration[0], accel, atol=1e-7)
        np.testing.assert_allclose(inv.steering[0], steer, atol=1e-6)
        np.testing.assert_allclose(kernel.forward(state, inv.action), nxt, atol=1e-7)


def test_inverse_below_min_speed_and_unreachable_steps():
    kernel = KinematicBicycle(BicycleParams(dt=0.1, inverse_min_speed=0.5))
    state = np.array([[0.0, 0.0, 0.0, 0.2], [0.0, 0.0, 0.0, 10.0], [0.0, 0.0, 0.0, 10.0]])
    nxt = np.array(
        [
            [0.02, 0.0, 0.3, 0.2],  # crawling but the heading jumps: steering undetermined
            [1.0, 0.0, 1.2, 10.0],  # 1.2 rad in 0.1 s at 10 m/s: beyond max steering
            [1.0, 0.0, 0.0, 20.0],  # +100 m/s^2: beyond max acceleration
        ]
    )
    inv = kernel.inverse(state, nxt)
    assert inv.steering[0] == 0.0 and not inv.reachable[0]
    assert inv.steering[1] == pytest.approx(kernel.params.max_steer) and not inv.reachable[1]
    assert inv.acceleration[2] == kernel.params.max_accel and not inv.reachable[2]
    with pytest.raises(ConfigError, match="match"):
        kernel.inverse(state, nxt, match="both")


# -- the kernel contract and the second kernel ------------------------------------------------


def _unicycle_log(kernel, steps=80, vehicles=4, seed=0):
    from emdp_drive.log_replay import DrivingLog

    rng = np.random.default_rng(seed)
    states = np.zeros((steps, vehicles, 4))
    states[0] = np.stack(
        [
            np.arange(vehicles) * 30.0,
            np.arange(vehicles) * 3.5,
            np.zeros(vehicles),
            15 + rng.uniform(0, 5, vehicles),
        ],
        -1,
    )
    for t in range(steps - 1):
        action = np.stack(
            [
                0.5 * np.sin(0.1 * t + np.arange(vehicles)),
                0.1 * np.cos(0.05 * t + np.arange(vehicles)),
            ],
            -1,
        )
        states[t + 1] = kernel.forward(states[t], action)
    return DrivingLog.create(
        x=states[..., 0], y=states[..., 1], heading=states[..., 2], speed=states[..., 3],
        length=np.full(vehicles, 4.5), width=np.full(vehicles, 1.8),
        valid=np.ones((steps, vehicles), bool), dt=kernel.dt,
    )  # fmt: skip


@settings(max_examples=50, deadline=None)
@given(
    speed=st.floats(0.5, 40.0),
    accel=st.floats(-7.9, 4.9),
    rate=st.floats(-0.99, 0.99),
    heading=st.floats(-3.1, 3.1),
)
def test_unicycle_inverse_of_forward_is_the_identity(speed, accel, rate, heading):
    from emdp_drive.ego_kernel import Unicycle

    kernel = Unicycle()
    state = np.array([[10.0, -5.0, heading, speed]])
    nxt = kernel.forward(state, np.array([[accel, rate]]))
    inverse = kernel.inverse(state, nxt)
    if 0 < nxt[0, 3] < kernel.params.max_speed:  # the speed was not clipped
        np.testing.assert_allclose(inverse.action, [[accel, rate]], atol=1e-9)
        assert inverse.reachable.all()
    np.testing.assert_allclose(kernel.forward(state, inverse.action), nxt, atol=1e-9)


def test_both_kernels_keep_the_contract():
    from emdp_drive.ego_kernel import EgoKernel, Unicycle, UnicycleParams

    for kernel in (KinematicBicycle(), Unicycle(UnicycleParams(action_yaw_rate=0.5))):
        assert isinstance(kernel, EgoKernel)
        u = np.array([[0.5, -0.4], [-1.0, 1.0]])
        np.testing.assert_allclose(kernel.normalise_action(kernel.scale_action(u)), u)
    assert Unicycle(UnicycleParams(action_yaw_rate=0.5)).action_scale == (5.0, 0.5)
    assert Unicycle().compiled_params() is None
    assert KinematicBicycle().compiled_params().shape == (8,)
    with pytest.raises(ConfigError, match="action_yaw_rate"):
        UnicycleParams(max_yaw_rate=0.5, action_yaw_rate=1.0)


def test_a_task_runs_any_kernel_of_the_contract_and_says_why_it_is_not_compiled():
    from emdp_drive.envs import DrivingTask, EgoReplayEnv, _fused

    from emdp_drive.baselines.bc import driving_expert_pairs
    from emdp_drive.baselines.training import driving_env
    from emdp_drive.ego_kernel import Unicycle

    kernel = Unicycle()
    log = _unicycle_log(kernel)
    if _fused.AVAILABLE:
        with pytest.warns(UserWarning, match="kernel Unicycle has no compiled form"):
            env = EgoReplayEnv(log, ego=2, kernel=kernel, terminations=())
        with pytest.raises(ConfigError, match="kernel Unicycle has no compiled form"):
            DrivingTask(log, kernel=kernel, backend="numba")
    else:
        env = EgoReplayEnv(log, ego=2, kernel=kernel, terminations=())
    assert env.task.backend == "numpy"
    env.reset(options={"episode": 0, "start": 0})
    errors = []
    while True:  # Prop. 2.1 with the unicycle: the expert replays its own log
        _, _, terminated, truncated, info = env.step(env.expert_action())
        errors.append(np.hypot(*(info["ego"][:2] - info["expert"][:2])))
        if terminated or truncated:
            break
    assert max(errors) < 1e-6
    # BC labels come from the same kernel's inverse (yaw rates, normalised)
    _, actions = driving_expert_pairs(driving_env(log, ego=2, kernel=kernel, backend="numpy"))
    assert np.abs(actions[:, 1]).max() > 0.05 and np.abs(actions).max() <= 1.0

    class Incomplete:
        dt = 0.1

    with pytest.raises(ConfigError, match=r"lacks \['action_scale'.*EgoKernel contract"):
        DrivingTask(log, kernel=Incomplete())
