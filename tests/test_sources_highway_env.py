"""highway-env source: real runs recorded at the simulation frequency, stable ids, the road, and
replay fidelity (highway-env integrates the same kinematic bicycle as our kernel)."""

from __future__ import annotations

import re

import _real_logs
import numpy as np
import pytest

from emdp_drive.errors import ConfigError
from emdp_drive.log_replay import DrivingLog
from emdp_drive.sources.highway_env import record_highway_env

# highway-env 1.12 registers merge-v1 etc. and warns that the v0 ids we record are "out of date"
pytestmark = pytest.mark.filterwarnings("ignore:.*out of date:DeprecationWarning")


@pytest.fixture(scope="module")
def highway() -> DrivingLog:
    return _real_logs.highway_env_log("highway-v0")


@pytest.fixture(scope="module")
def merge() -> DrivingLog:
    return _real_logs.highway_env_log("merge-v0", seconds=6.0)


def _uncrashed(log: DrivingLog) -> list[int]:
    crashed = set(log.metadata["crashed"])
    return [i for i, name in enumerate(log.ids) if name not in crashed]


def test_recorded_at_the_simulation_frequency(highway):
    # highway-v0: 15 Hz simulation, 1 Hz policy; a policy-rate log would have 11 steps
    assert highway.dt == pytest.approx(1 / 15)
    assert highway.num_steps == round(_real_logs.HIGHWAY_ENV_SECONDS * 15) + 1
    assert highway.metadata["simulation_frequency"] == 15
    assert highway.metadata["policy_frequency"] == 1
    assert highway.metadata["source"] == "highway-env"


def test_ids_are_stable_and_the_ego_is_named(highway):
    ids = list(highway.ids)
    assert ids[0] == "ego" and highway.ego == 0
    assert ids[1:] == [f"v{i}" for i in range(len(ids) - 1)]
    assert highway.num_vehicles == _real_logs.HIGHWAY_ENV_CONFIG["vehicles_count"] + 1
    assert highway.valid.all()  # highway-v0 never removes vehicles


def test_positions_follow_highway_envs_own_kinematics(highway):
    """Every step of every vehicle is one step of highway-env's bicycle (lf = lr = L/2): the
    inverse kernel (matching heading) then forward reproduces the next position to float
    precision. Skipping simulation steps (recording at the policy rate) breaks this."""
    worst = 0.0
    for column in _uncrashed(highway):
        replay = _real_logs.one_step_replay(highway, column, match="heading")
        assert replay["reachable"].all()
        worst = max(worst, float(replay["position_error"].max()))
    assert worst < 1e-5  # [m]; float32 headings limit it
    coarse = highway.slice_steps(0, highway.num_steps)
    skipped = DrivingLog.create(
        **{
            name: getattr(coarse, name)[::15]
            for name in ("x", "y", "heading", "speed", "length", "width", "valid")
        },
        ids=coarse.ids,
        dt=1.0,
    )
    lanes_changers = [highway.index_of(k) for k in highway.metadata["lane_changes"]]
    errors = [
        _real_logs.one_step_replay(skipped, column, match="heading")["position_error"].max()
        for column in lanes_changers
    ]
    assert max(errors) > 1e-3  # the check above would catch a policy-rate recording


def test_replay_fidelity_on_a_lane_changing_vehicle(highway):
    changers = [highway.index_of(k) for k, n in highway.metadata["lane_changes"].items() if n > 0]
    changers = [c for c in changers if c in _uncrashed(highway)]
    assert changers, "some vehicle should change lanes in 10 s of dense highway traffic"
    column = changers[0]
    lateral = np.ptp(highway.y[:, column])
    assert lateral > 3.0  # a lane is 4 m wide
    replay = _real_logs.one_step_replay(highway, column, match="position")
    assert replay["position_error"].max() < 1e-5  # [m]
    assert replay["heading_error"].max() < 1e-5  # [rad]


def test_road_lanes_and_vehicles_on_them(highway):
    road = highway.road
    assert road is not None and road.num_lanes == 4  # highway-v0 default lanes_count
    np.testing.assert_allclose(road.width, 4.0)
    assert (road.point_valid.sum(axis=1) == 2).all()  # straight lanes keep their end points
    centres = np.stack([highway.x, highway.y], -1)[highway.valid]
    assert road.distance_outside(centres).max() < 0.5


def test_merge_has_curved_lanes_and_a_static_obstacle(merge):
    road = merge.road
    assert road.point_valid.sum(axis=1).max() > 2  # the sine-shaped merge lane is sampled
    obstacles = [i for i, name in enumerate(merge.ids) if name.startswith("o")]
    assert len(obstacles) == 1
    np.testing.assert_array_equal(merge.speed[:, obstacles[0]], 0.0)
    assert np.ptp(merge.x[:, obstacles[0]]) == 0.0


def test_intersection_spawns_vehicles_between_policy_steps():
    log = record_highway_env("intersection-v0", 4.0, 1)
    late = ~log.valid[0] & log.valid.any(axis=0)
    assert late.any()
    first = np.argmax(log.valid[:, late], axis=0)
    assert np.all(first > 0)


def test_same_seed_same_log_and_idle_ego(merge):
    again = _real_logs.highway_env_log("merge-v0", seconds=6.0)
    assert again is merge  # cached
    fresh = record_highway_env("merge-v0", 6.0, 0)
    np.testing.assert_array_equal(fresh.x, merge.x)
    other = record_highway_env("merge-v0", 6.0, 1)
    assert not np.array_equal(other.x[0], merge.x[0])
    idle = record_highway_env("merge-v0", 2.0, 0, ego_driver="idle")
    assert idle.metadata["ego_driver"] == "idle"
    assert idle.num_steps == 31


def test_bad_arguments_raise_config_error():
    with pytest.raises(ConfigError, match="unknown env"):
        record_highway_env("no-such-env-v0", 1.0, 0)
    with pytest.raises(ConfigError, match="ego_driver"):
        record_highway_env("highway-v0", 1.0, 0, ego_driver="human")
    with pytest.raises(ConfigError, match="duration"):
        record_highway_env("highway-v0", 0.0, 0)


@pytest.mark.parametrize(
    "config, needle",
    [
        ({"simulation_frequency": 0}, "'simulation_frequency' = 0 is outside"),
        ({"simulation_frequency": -15}, "'simulation_frequency' = -15 is outside"),
        ({"simulation_frequency": 15.5}, "'simulation_frequency' must be an integer"),
        ({"policy_frequency": 0}, "'policy_frequency' = 0 is outside"),
        ({"policy_frequency": float("nan")}, "'policy_frequency' must be a finite number"),
        ({"policy_frequency": 30}, "exceeds 'simulation_frequency'"),  # env default 15 Hz
        ({"vehicles_count": "many"}, "'vehicles_count' must be an integer"),
        ({"vehicles_count": True}, "'vehicles_count' must be an integer"),
        ({"duration": -1}, "'duration' = -1 is outside"),
        ({"controlled_vehicles": 2}, "'controlled_vehicles'"),
    ],
)
def test_bad_config_values_are_config_errors_naming_the_key(config, needle):
    """Before: ZeroDivisionError, a numpy concatenate error, or "unknown env 'highway-v0'"."""
    with pytest.raises(ConfigError, match=re.escape(needle)) as info:
        record_highway_env("highway-v0", duration=1.0, config=config, with_road=False)
    assert "unknown env" not in str(info.value)


def test_unknown_env_and_a_config_the_env_rejects():
    with pytest.raises(ConfigError, match="unknown env 'nope-v0'"):
        record_highway_env("nope-v0", duration=1.0)
    with pytest.raises(ConfigError, match="'highway-v0' (rejected|could not start)"):
        record_highway_env("highway-v0", duration=1.0, config={"observation": {"type": "Nope"}})
