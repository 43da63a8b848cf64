"""Driving reward and termination terms on hand-built transitions."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive.core import Transition
from emdp_drive.errors import ConfigError
from emdp_drive.road import RoadGeometry
from emdp_drive.shaping import (
    CollisionTermination,
    DivergenceTermination,
    OffRoadTermination,
    ProximityCost,
    position_log_distance,
)


def transition(ego, others, expert=None, log_index=None):
    ego = np.atleast_2d(np.asarray(ego, np.float64))
    batch = ego.shape[0]
    others = {k: np.atleast_2d(np.asarray(v)) for k, v in others.items()}
    return Transition(
        previous=ego,
        responsive=ego,
        expert=ego if expert is None else np.atleast_2d(expert),
        unresponsive=others,
        action=np.zeros((batch, 2)),
        episode=np.zeros(batch, np.int64),
        step=np.ones(batch, np.int64),
        episode_info={
            "ego_length": np.full(batch, 4.0),
            "ego_width": np.full(batch, 2.0),
            "log_index": np.zeros(batch, np.int64) if log_index is None else np.asarray(log_index),
        },
    )


def vehicles(xs, ys, valid=None, heading=0.0, speed=10.0):
    xs = np.atleast_2d(xs)
    return {
        "x": xs,
        "y": np.broadcast_to(ys, xs.shape),
        "heading": np.full(xs.shape, heading),
        "speed": np.full(xs.shape, speed),
        "length": np.full(xs.shape, 4.0),
        "width": np.full(xs.shape, 2.0),
        "valid": np.ones(xs.shape, bool) if valid is None else np.atleast_2d(valid),
    }


def test_log_distance_is_minus_position_error():
    term = position_log_distance()
    t = transition([[3.0, 4.0, 1.0, 9.0]], vehicles([50.0], [0.0]), expert=[[0.0, 0.0, 0.0, 0.0]])
    assert term(t)[0] == pytest.approx(-5.0)  # heading and speed weigh 0 by default
    assert position_log_distance(heading_weight=2.0)(t)[0] == pytest.approx(-np.sqrt(25 + 4))


def test_collision_only_with_valid_overlapping_vehicles():
    term = CollisionTermination()
    ego = [[0.0, 0.0, 0.0, 10.0]] * 3
    others = vehicles([[3.5, 30.0], [30.0, 40.0], [3.5, 30.0]], 0.0)
    others["valid"] = np.array([[True, True], [True, True], [False, True]])
    assert term(transition(ego, others)).tolist() == [True, False, False]


def test_divergence():
    term = DivergenceTermination(max_distance=2.0)
    t = transition(
        [[0.0, 0.0, 0, 0], [0.0, 3.0, 0, 0]],
        vehicles([[50.0], [50.0]], 0.0),
        expert=[[0, 0, 0, 0]] * 2,
    )
    assert term(t).tolist() == [False, True]
    with pytest.raises(ConfigError, match="max_distance"):
        DivergenceTermination(max_distance=0)


def test_proximity_cost_headway_and_side():
    term = ProximityCost(min_gap=2.0, time_headway=1.0, min_lateral_gap=0.5, weight=2.0)
    ego = [[0.0, 0.0, 0.0, 10.0]]
    # ahead by 10 m centre-to-centre: bumper gap 6 m, safe gap 2 + 1 * 10 = 12 m -> violation 0.5
    assert term(transition(ego, vehicles([10.0], 0.0)))[0] == pytest.approx(-2.0 * 0.5)
    # far ahead: no cost; behind: no headway cost
    assert term(transition(ego, vehicles([40.0], 0.0)))[0] == 0.0
    assert term(transition(ego, vehicles([-10.0], 0.0)))[0] == 0.0
    # alongside with 0.25 m clearance (centres 2.25 m apart): violation 0.5
    assert term(transition(ego, vehicles([1.0], 2.25)))[0] == pytest.approx(-2.0 * 0.5)
    # invalid vehicles are ignored; the worst vehicle counts
    others = vehicles([[10.0, 6.0]], 0.0, valid=[[True, False]])
    assert term(transition(ego, others))[0] == pytest.approx(-1.0)
    with pytest.raises(ConfigError):
        ProximityCost(min_gap=0.0, time_headway=0.0)


def test_off_road_uses_each_slots_road():
    road = RoadGeometry(
        centerline=np.array([[[0.0, 0.0], [100.0, 0.0]]]),
        point_valid=np.ones((1, 2), bool),
        width=np.array([4.0]),
        lane_ids=np.array(["l0"]),
    )
    term = OffRoadTermination([road, None], tolerance=0.5)
    ego = [[50.0, 1.9, 0, 0], [50.0, 2.6, 0, 0], [50.0, 40.0, 0, 0]]
    t = transition(ego, vehicles([[0.0]] * 3, 0.0), log_index=[0, 0, 1])
    assert term(t).tolist() == [False, True, False]  # log 1 has no road: never off-road
