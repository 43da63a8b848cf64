"""Scenario metrics on hand-built trajectories with known answers, and slow references."""

from __future__ import annotations

import numpy as np
import pytest

from emdp_drive.errors import ConfigError
from emdp_drive.evaluation.metrics import (
    ComfortLimits,
    Rollout,
    Thresholds,
    box_distance,
    compute_metrics,
    time_to_collision,
)
from emdp_drive.geometry import box_corners, boxes_overlap
from emdp_drive.road import RoadGeometry

DT = 0.1


def straight(steps: int, speed: float, x0: float = 0.0, y: float = 0.0, heading: float = 0.0):
    """[T, 4] constant-velocity states along ``heading``."""
    t = np.arange(steps) * DT
    return np.stack(
        [
            x0 + speed * t * np.cos(heading),
            y + speed * t * np.sin(heading),
            np.full(steps, heading),
            np.full(steps, speed),
        ],
        axis=-1,
    )


def rollout(
    ego, expert, others=(), valid=None, size=(4.0, 2.0), other_size=(4.0, 2.0), other_valid=None
):
    """A B = 1 rollout from [T, 4] arrays; ``others`` is a list of [T, 4] states."""
    ego = np.asarray(ego, np.float64)
    steps = ego.shape[0]
    n = len(others)
    stacked = np.stack(others, axis=1) if n else np.zeros((steps, 0, 4))
    fields = {
        "x": stacked[..., 0],
        "y": stacked[..., 1],
        "heading": stacked[..., 2],
        "speed": stacked[..., 3],
        "length": np.full((steps, n), other_size[0]),
        "width": np.full((steps, n), other_size[1]),
        "valid": np.ones((steps, n), bool) if other_valid is None else np.asarray(other_valid),
    }
    return Rollout(
        ego=ego[None],
        expert=np.asarray(expert, np.float64)[None],
        others={k: v[None] for k, v in fields.items()},
        valid=(np.ones(steps, bool) if valid is None else np.asarray(valid))[None],
        expert_valid=np.ones((1, steps), bool),
        dt=DT,
        ego_length=[size[0]],
        ego_width=[size[1]],
    )


def test_displacement_errors_average_after_the_start_and_final_at_last_step():
    expert = straight(5, 10.0)
    ego = expert.copy()
    ego[:, 1] += 0.5 * np.arange(5)  # displacement 0, 0.5, 1, 1.5, 2 (left of the expert)
    m = compute_metrics(rollout(ego, expert))
    assert m.ade[0] == pytest.approx((0.5 + 1.0 + 1.5 + 2.0) / 4)
    assert m.fde[0] == pytest.approx(2.0)
    assert m.max_lateral_deviation[0] == pytest.approx(2.0)


def test_lateral_deviation_is_measured_in_the_experts_frame():
    expert = straight(4, 10.0, heading=np.pi / 2)  # driving +y
    ego = expert.copy()
    ego[:, 1] += 3.0  # 3 m ahead of the expert along its heading: no lateral deviation
    assert compute_metrics(rollout(ego, expert)).max_lateral_deviation[0] == pytest.approx(
        0.0, abs=1e-9
    )
    ego = expert.copy()
    ego[:, 0] += 1.0  # 1 m to the expert's right
    m = compute_metrics(rollout(ego, expert))
    assert m.max_lateral_deviation[0] == pytest.approx(1.0)
    assert m.series["lateral"][0, 1] == pytest.approx(-1.0)


def test_fde_uses_the_last_simulated_step_when_the_rollout_ends_early():
    expert = straight(10, 10.0)
    ego = expert.copy()
    ego[:, 1] = np.arange(10) * 1.0
    valid = np.arange(10) <= 3
    m = compute_metrics(rollout(ego, expert, valid=valid))
    assert m.fde[0] == pytest.approx(3.0)
    assert m.ade[0] == pytest.approx(2.0)
    assert m.duration[0] == pytest.approx(0.3)


def test_collision_starts_at_strict_overlap_not_at_touching():
    # ego (4 m long) at x = t, a parked car (4 m) at x = 20: touching at x = 16, overlap after
    steps = 30
    ego = np.stack(
        [np.arange(steps) * 1.0, np.zeros(steps), np.zeros(steps), np.full(steps, 10.0)], -1
    )
    parked = np.tile([20.0, 0.0, 0.0, 0.0], (steps, 1))
    m = compute_metrics(rollout(ego, ego, [parked]))
    assert m.collided[0] == 1.0
    assert m.collision_time[0] == pytest.approx(1.7)
    assert not m.series["collision"][0, 16] and m.series["collision"][0, 17]
    assert m.min_gap[0] == 0.0
    assert m.min_ttc[0] == 0.0


def test_invalid_vehicles_and_unsimulated_steps_do_not_count():
    steps = 30
    ego = np.stack(
        [np.arange(steps) * 1.0, np.zeros(steps), np.zeros(steps), np.full(steps, 10.0)], -1
    )
    parked = np.tile([20.0, 0.0, 0.0, 0.0], (steps, 1))
    absent = compute_metrics(rollout(ego, ego, [parked], other_valid=np.zeros((steps, 1), bool)))
    assert absent.collided[0] == 0.0 and np.isinf(absent.collision_time[0])
    assert np.isinf(absent.min_gap[0]) and np.isinf(absent.min_ttc[0])
    stopped_early = compute_metrics(rollout(ego, ego, [parked], valid=np.arange(steps) <= 10))
    assert stopped_early.collided[0] == 0.0
    assert stopped_early.min_gap[0] == pytest.approx(20.0 - 10.0 - 4.0)


@pytest.mark.parametrize(
    "other, expected",
    [
        ((20.0, 0.0, 0.0, 0.0), 1.6),  # parked 16 m ahead, closing at 10 m/s
        ((20.0, 0.0, 0.0, 4.0), 16.0 / 6.0),  # leader at 4 m/s
        ((100.0, 0.0, 0.0, 0.0), np.inf),  # beyond the 3 s horizon
        ((-20.0, 0.0, 0.0, 0.0), np.inf),  # behind and falling back
        ((10.0, -10.0, np.pi / 2, 10.0), 0.7),  # crossing: both axes overlap during (0.7, 1.3)
        ((2.0, 0.0, 0.0, 10.0), 0.0),  # overlapping now
    ],
)
def test_time_to_collision_known_answers(other, expected):
    x, y, heading, speed = other
    ttc = time_to_collision(
        0.0, 0.0, 0.0, 10.0, 4.0, 2.0, x, y, heading, speed, 4.0, 2.0, horizon=3.0
    )
    assert float(ttc) == pytest.approx(expected)


def test_time_to_collision_matches_a_sampled_reference():
    """The exact contact time against a slow loop that steps both boxes every 1 ms."""
    rng = np.random.default_rng(3)
    count = 60
    ego = (0.0, 0.0, 0.3, 8.0, 4.5, 1.8)
    others = np.column_stack(
        [
            rng.uniform(-10, 25, count),
            rng.uniform(-8, 8, count),
            rng.uniform(-np.pi, np.pi, count),
            rng.uniform(0, 12, count),
            rng.uniform(3, 6, count),
            rng.uniform(1.5, 2.5, count),
        ]
    )
    fast = time_to_collision(*ego, *others.T, horizon=3.0)
    times = np.arange(0.0, 3.0 + 1e-9, 1e-3)
    ex = ego[0] + ego[3] * np.cos(ego[2]) * times
    ey = ego[1] + ego[3] * np.sin(ego[2]) * times
    for (ox, oy, oh, ov, ol, ow), answer in zip(others, fast, strict=True):
        px, py = ox + ov * np.cos(oh) * times, oy + ov * np.sin(oh) * times
        hits = np.flatnonzero(boxes_overlap(ex, ey, ego[2], ego[4], ego[5], px, py, oh, ol, ow))
        if hits.size == 0:
            assert np.isinf(answer) or answer > 3.0 - 1e-3
        else:
            assert answer == pytest.approx(times[hits[0]], abs=1.5e-3)
    assert np.isfinite(fast).sum() >= 5  # the sample has both hits and misses
    assert np.isinf(fast).sum() >= 5


@pytest.mark.parametrize(
    "other, expected",
    [
        ((10.0, 0.0, 0.0), 6.0),  # straight ahead: 10 - 2 - 2
        ((0.0, 5.0, 0.0), 3.0),  # beside: 5 - 1 - 1
        ((10.0, 5.0, 0.0), np.hypot(6.0, 3.0)),  # corner to corner
        ((1.0, 0.5, 0.0), 0.0),  # overlapping
    ],
)
def test_box_distance_known_answers(other, expected):
    x, y, heading = other
    assert float(box_distance(0.0, 0.0, 0.0, 4.0, 2.0, x, y, heading, 4.0, 2.0)) == pytest.approx(
        expected
    )


def test_box_distance_matches_dense_perimeter_sampling():
    rng = np.random.default_rng(5)
    for _ in range(20):
        pose = rng.uniform([-12, -12, -np.pi], [12, 12, np.pi])
        fast = float(box_distance(0.0, 0.0, 0.4, 4.5, 1.8, pose[0], pose[1], pose[2], 4.0, 2.0))
        if boxes_overlap(0.0, 0.0, 0.4, 4.5, 1.8, pose[0], pose[1], pose[2], 4.0, 2.0):
            assert fast == 0.0
            continue

        def perimeter(corners):
            u = np.linspace(0, 1, 200)[:, None]
            return np.concatenate(
                [corners[k] + u * (corners[(k + 1) % 4] - corners[k]) for k in range(4)]
            )

        a = perimeter(box_corners(0.0, 0.0, 0.4, 4.5, 1.8))
        b = perimeter(box_corners(pose[0], pose[1], pose[2], 4.0, 2.0))
        reference = np.min(np.linalg.norm(a[:, None] - b[None], axis=-1))
        assert fast == pytest.approx(reference, abs=2e-2)
        assert fast <= reference + 1e-9


def test_comfort_from_finite_differences():
    steps = 21
    t = np.arange(steps) * DT
    accel = np.where(np.arange(steps) < 10, 2.0, -3.0)  # +2 then -3 m/s^2
    speed = 10.0 + np.concatenate([[0.0], np.cumsum(accel[1:] * DT)])
    heading = 0.1 * t  # 0.1 rad/s
    ego = np.stack([np.zeros(steps), np.zeros(steps), heading, speed], -1)
    m = compute_metrics(rollout(ego, ego))
    assert m.max_lon_accel[0] == pytest.approx(2.0)
    assert m.min_lon_accel[0] == pytest.approx(-3.0)
    assert m.max_abs_lon_jerk[0] == pytest.approx(5.0 / DT)
    assert m.max_abs_yaw_rate[0] == pytest.approx(0.1)
    assert m.max_abs_yaw_accel[0] == pytest.approx(0.0, abs=1e-9)
    mid = (speed[1:] + speed[:-1]) / 2
    assert m.max_abs_lat_accel[0] == pytest.approx(np.max(mid) * 0.1)
    assert m.comfortable[0] == 0.0  # jerk 50 m/s^3 > 4.13
    relaxed = ComfortLimits(min_lon_accel=-3.5, max_abs_lon_jerk=60.0)
    assert compute_metrics(rollout(ego, ego), comfort=relaxed).comfortable[0] == 1.0


@pytest.mark.parametrize(
    "ego_speed, lateral, expected",
    [(5.0, 0.0, 0.5), (5.0, 3.0, 0.5), (12.0, 0.0, 1.2), (10.0, 0.0, 1.0)],
)
def test_progress_along_the_expert_path(ego_speed, lateral, expected):
    expert = straight(101, 10.0)  # 100 m in 10 s
    ego = straight(101, ego_speed, y=lateral)
    assert compute_metrics(rollout(ego, expert)).progress[0] == pytest.approx(expected)


def test_progress_counts_the_experts_whole_run_when_the_rollout_ends_early():
    expert = straight(101, 10.0)
    m = compute_metrics(rollout(expert.copy(), expert, valid=np.arange(101) <= 25))
    assert m.progress[0] == pytest.approx(0.25)


def test_progress_is_not_scored_for_a_standing_expert():
    expert = straight(50, 0.0)
    ego = straight(50, 0.0, x0=-30.0)
    assert compute_metrics(rollout(ego, expert)).progress[0] == 1.0


def test_off_road_uses_the_box_corners():
    road = RoadGeometry(
        centerline=np.array([[[-10.0, 0.0], [200.0, 0.0]]]),
        point_valid=np.ones((1, 2), bool),
        width=np.array([4.0]),
        lane_ids=np.array(["lane"]),
    )
    centred = straight(10, 10.0)
    assert compute_metrics(rollout(centred, centred), roads=[road]).max_off_road[
        0
    ] == pytest.approx(0.0)
    drifted = straight(10, 10.0, y=3.0)  # corners at y = 2 .. 4; the lane reaches y = 2
    assert compute_metrics(rollout(drifted, centred), roads=[road]).max_off_road[
        0
    ] == pytest.approx(2.0)
    assert compute_metrics(rollout(drifted, centred), roads=[None]).max_off_road[0] == 0.0


def test_batched_metrics_equal_one_rollout_at_a_time():
    rng = np.random.default_rng(0)
    singles = []
    for k in range(3):
        expert = straight(40, 8.0 + k)
        ego = expert + rng.normal(0, 0.3, expert.shape)
        other = straight(40, 6.0, x0=15.0 + 5 * k)
        singles.append(rollout(ego, expert, [other]))
    batch = Rollout(
        ego=np.concatenate([r.ego for r in singles]),
        expert=np.concatenate([r.expert for r in singles]),
        others={k: np.concatenate([r.others[k] for r in singles]) for k in singles[0].others},
        valid=np.concatenate([r.valid for r in singles]),
        expert_valid=np.concatenate([r.expert_valid for r in singles]),
        dt=DT,
        ego_length=np.full(3, 4.0),
        ego_width=np.full(3, 2.0),
    )
    together = compute_metrics(batch)
    for b, single in enumerate(singles):
        alone = compute_metrics(single).row(0)
        assert together.row(b) == pytest.approx(alone)
    assert batch.select([1]).ego.shape == (1, 40, 4)


def test_rollout_validation_names_the_field():
    ego = straight(5, 1.0)
    with pytest.raises(ConfigError, match="'expert'"):
        Rollout(
            ego=ego[None],
            expert=ego[None, :3],
            others=rollout(ego, ego).others,
            valid=np.ones((1, 5), bool),
            expert_valid=np.ones((1, 5), bool),
            dt=DT,
            ego_length=[4.0],
            ego_width=[2.0],
        )
    with pytest.raises(ConfigError, match="others"):
        Rollout(
            ego=ego[None],
            expert=ego[None],
            others={"x": np.zeros((1, 5, 1))},
            valid=np.ones((1, 5), bool),
            expert_valid=np.ones((1, 5), bool),
            dt=DT,
            ego_length=[4.0],
            ego_width=[2.0],
        )


def test_thresholds_check_both_directions_and_collisions():
    row = {"collided": 1.0, "ade": 0.4, "min_ttc": 0.5, "progress": 0.9}
    row.update(
        {
            k: 0.0
            for k in (
                "fde",
                "max_lateral_deviation",
                "min_gap",
                "max_off_road",
                "max_lon_accel",
                "min_lon_accel",
                "max_abs_lat_accel",
                "max_abs_lon_jerk",
                "max_abs_yaw_rate",
                "max_abs_yaw_accel",
            )
        }
    )
    checks = {
        c.name: c.passed for c in Thresholds(max_ade=0.5, min_ttc=0.95, min_progress=0.8).check(row)
    }
    assert checks == {
        "allow_collision": False,
        "max_ade": True,
        "min_ttc": False,
        "min_progress": True,
    }
    assert [c.name for c in Thresholds(allow_collision=True).check(row)] == []
    nuplan = Thresholds.nuplan()
    assert (nuplan.min_ttc, nuplan.max_off_road, nuplan.min_progress) == (0.95, 0.3, 0.2)


def test_thresholds_reject_unknown_names_and_bad_values():
    with pytest.raises(ConfigError, match="unknown threshold 'max_speed'.*max_ade"):
        Thresholds.from_mapping({"max_speed": 3.0}, "suite.toml: scenario[0]")
    with pytest.raises(ConfigError, match="'min_ttc' must be a number"):
        Thresholds(min_ttc="fast")
    with pytest.raises(ConfigError, match="allow_collision"):
        Thresholds(allow_collision=1)


def test_distance_outside_by_tiles_is_the_brute_force_minimum():
    """``RoadGeometry.distance_outside`` tries, per tile of points, the segments near it first;
    the answer must be the minimum over every segment, near points and far ones alike."""
    from emdp_drive.road import NEAR_MARGIN, _outside

    rng = np.random.default_rng(5)
    lanes, points = 40, 60
    turn = np.cumsum(rng.normal(0, 0.15, (lanes, points)), axis=1)
    step = np.stack([np.cos(turn), np.sin(turn)], -1) * 3.0
    centre = rng.uniform(-300, 300, (lanes, 1, 2)) + np.cumsum(step, axis=1)
    valid = rng.random((lanes, points)) > 0.05
    road = RoadGeometry(
        centerline=centre, point_valid=valid, width=rng.uniform(3, 4, lanes),
        lane_ids=np.arange(lanes),
    )  # fmt: skip
    # a long path along a lane, scattered points and points far from every lane
    path = centre[3, valid[3]] + rng.normal(0, 3, (int(valid[3].sum()), 2))
    scattered = rng.uniform(-400, 400, (300, 2))
    far = np.array([[2000.0, 2000.0], [-1500.0, 900.0]])
    query = np.concatenate([path, scattered, far])[:, None, :].repeat(2, axis=1)
    start, end, half = road.segments()
    brute = np.maximum(_outside(query.reshape(-1, 2), start, end, half), 0).reshape(
        query.shape[:-1]
    )
    got = road.distance_outside(query)
    assert got.shape == query.shape[:-1]
    np.testing.assert_array_equal(got, brute)
    assert (got == 0).sum() > 20 and (got > NEAR_MARGIN).sum() > 2
