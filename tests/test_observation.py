"""The observation's feature groups: layout, the leader group by hand, NumPy = compiled."""

from __future__ import annotations

import numpy as np
import pytest
from emdp_drive.envs import DrivingTask, EgoReplayEnv, _fused
from test_fused_scan import dense_mixed_log

from emdp_drive.errors import ConfigError
from emdp_drive.log_replay import DrivingLog
from emdp_drive.observation import (
    LANE_FEATURES,
    LEADER_FEATURES,
    ObservationConfig,
    leader_features,
    observe,
)
from emdp_drive.road import LaneSegments, RoadGeometry
from emdp_drive.synthetic import lane_change_log


def test_layout_names_and_size_agree():
    config = ObservationConfig(num_neighbors=3, leader_features=True, lane_features=True)
    layout = config.layout()
    names = config.feature_names()
    assert len(names) == config.size == 5 + 24 + len(LEADER_FEATURES) + len(LANE_FEATURES)
    assert list(layout) == ["ego", "neighbors", "leaders", "lane"]
    assert names[layout["leaders"]] == list(LEADER_FEATURES)
    assert names[layout["lane"]] == list(LANE_FEATURES)
    assert config.column("lead_gap") == layout["leaders"].start
    assert config.column("neighbor2_present") == layout["neighbors"].stop - 1
    bare = ObservationConfig(num_neighbors=0, leader_features=False, lane_features=False)
    assert list(bare.layout()) == ["ego", "neighbors"] and bare.size == 5
    with pytest.raises(ConfigError, match="lead_gap.*turn its group on"):
        bare.column("lead_gap")


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"num_neighbors": 2.5}, "num_neighbors"),
        ({"num_neighbors": -1}, "num_neighbors"),
        ({"max_range": "far"}, "max_range"),
        ({"lane_width": 0.0}, "lane_width"),
        ({"leader_features": "yes"}, "leader_features"),
    ],
)
def test_bad_configs_name_the_field(changes, field):
    with pytest.raises(ConfigError, match=field):
        ObservationConfig(**changes)


def _scene(rows):
    """One ego at the origin heading +x at 20 m/s (length 4 m) among vehicles given as
    (x, y, heading, speed, length) rows."""
    rows = np.asarray(rows, np.float64)
    n = len(rows)
    others = {
        "x": rows[None, :, 0],
        "y": rows[None, :, 1],
        "heading": rows[None, :, 2],
        "speed": rows[None, :, 3],
        "length": rows[None, :, 4],
        "width": np.full((1, n), 1.8),
        "valid": np.ones((1, n), bool),
    }
    ego = np.array([[0.0, 0.0, 0.0, 20.0]])
    return ego, np.array([4.0]), others


def test_leaders_by_hand():
    config = ObservationConfig(position_scale=1.0, speed_scale=1.0, max_range=100.0)
    ego, length, others = _scene(
        [
            [30.0, 0.4, 0.0, 15.0, 4.0],  # ego lane, 30 m ahead: gap 26 m, closing 5 m/s
            [50.0, -0.3, 0.0, 10.0, 4.0],  # ego lane, farther: not the leader
            [-10.0, 0.0, 0.0, 25.0, 4.0],  # behind: never a leader
            [20.0, 3.5, 0.0, 22.0, 12.0],  # left lane (3.2 m band): gap 20 - 8 = 12 m
            [120.0, -3.1, 0.0, 20.0, 4.0],  # right lane but beyond max_range
        ]
    )
    got = leader_features(ego, length, others, config, np.zeros(1), np.full(1, 3.2))
    expected = [26.0, 5.0, 1.0, 12.0, -2.0, 1.0, 100.0, 0.0, 0.0, 5.0 / 26.0]
    np.testing.assert_allclose(got[0], expected, atol=1e-12)
    # the bands are centred on the lane, not on the ego. 1.5 m left of the lane centre: the car
    # at y = 0.4 lies 1.9 m left of the centre (left band), the one at y = -0.3 1.2 m (own
    # band), the truck at y = 3.5 5.0 m (two bands left: not observed)
    shifted = leader_features(ego, length, others, config, np.full(1, 1.5), np.full(1, 3.2))
    np.testing.assert_allclose(shifted[0, :6], [46.0, 10.0, 1.0, 26.0, 5.0, 1.0])
    # 2 m left of the centre: both cars are in the left band, the ego's own band is empty
    far = leader_features(ego, length, others, config, np.full(1, 2.0), np.full(1, 3.2))
    np.testing.assert_allclose(far[0, 3:6], [26.0, 5.0, 1.0])
    assert far[0, 2] == 0.0  # nobody ahead in the ego's band any more


def test_inverse_ttc_is_zero_when_opening_and_capped_when_touching():
    config = ObservationConfig(position_scale=1.0, speed_scale=1.0)
    ego, length, others = _scene([[10.0, 0.0, 0.0, 25.0, 4.0]])  # faster leader: opening
    got = leader_features(ego, length, others, config, np.zeros(1), np.full(1, 3.2))
    assert got[0, 1] == -5.0 and got[0, 9] == 0.0
    ego, length, others = _scene([[4.1, 0.0, 0.0, 0.0, 4.0]])  # 0.1 m gap, 20 m/s closing
    got = leader_features(ego, length, others, config, np.zeros(1), np.full(1, 3.2))
    assert got[0, 9] == 5.0


def test_speed_limit_reaches_the_lane_group():
    road = RoadGeometry(
        centerline=[[[0.0, 0.0], [500.0, 0.0]], [[0.0, 3.5], [500.0, 3.5]]],
        point_valid=np.ones((2, 2), bool),
        width=[3.5, 3.5],
        lane_ids=["slow", "fast"],
        speed_limit=[13.9, 33.3],
    )
    ego, length, others = _scene([[30.0, 0.0, 0.0, 15.0, 4.0]])
    config = ObservationConfig(num_neighbors=1, lane_features=True, speed_scale=1.0)
    lanes = (LaneSegments.from_roads([road]), np.zeros(1, np.int64))
    obs = observe(ego, length, np.array([1.8]), others, config, lanes=lanes)
    assert obs[0, config.column("lane_speed_limit")] == pytest.approx(13.9, rel=1e-6)
    ego[0, 1] = 3.4
    obs = observe(ego, length, np.array([1.8]), others, config, lanes=lanes)
    assert obs[0, config.column("lane_speed_limit")] == pytest.approx(33.3, rel=1e-6)
    # the leader bands follow the lane centre: the car at y = 0 is one band right
    assert obs[0, config.column("right_lead_present")] == 1.0
    assert obs[0, config.column("lead_present")] == 0.0


def test_lane_features_default_follows_the_road():
    with_road = EgoReplayEnv(lane_change_log(seed=0, duration=5.0))
    assert with_road.task.observation_config.lane_features is True
    log = with_road.task.logs[0]
    bare = DrivingLog.create(
        x=log.x, y=log.y, heading=log.heading, speed=log.speed, length=log.length,
        width=log.width, valid=log.valid, ids=list(log.ids), dt=log.dt,
    )  # fmt: skip
    assert EgoReplayEnv(bare).task.observation_config.lane_features is False


@pytest.mark.skipif(not _fused.AVAILABLE, reason="numba is not installed")
@pytest.mark.parametrize("lanes", [True, False])
def test_compiled_observation_equals_numpy_with_every_group(lanes):
    if lanes:
        logs = [lane_change_log(seed=s, duration=10.0, num_lanes=2 + s) for s in range(3)]
    else:
        logs = [dense_mixed_log(s) for s in range(2)]
    config = ObservationConfig(num_neighbors=4, leader_features=True, lane_features=lanes)
    tasks = [
        DrivingTask(logs, ego="all", num_slots=48, seed=2, observation=config, backend=b)
        for b in ("numpy", "numba")
    ]
    assert tasks[1].backend == "numba"
    rng = np.random.default_rng(0)
    for task in tasks:
        task.reset()
    leaders = config.layout()["leaders"]
    seen_present = 0.0
    for _ in range(40):
        actions = rng.uniform(-1, 1, (48, 2))
        results = [task.step(task.physical_action(actions)) for task in tasks]
        np.testing.assert_allclose(tasks[0].observe(), tasks[1].observe(), atol=1e-6)
        np.testing.assert_array_equal(results[0][0] != 0, results[1][0] != 0)
        seen_present += tasks[0].observe()[:, leaders][:, [2, 5, 8]].sum()
        for task in tasks:
            task.reset(results[0][1] | results[0][2])
    assert seen_present > 0  # leaders were really observed
