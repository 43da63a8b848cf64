"""Cleaning real logs (``emdp_drive/sources/cleaning.py``): each glitch repaired or flagged on a
small log built here, clean logs left bit for bit, idempotence, the expert replay check against
the task's own replay, the ``clean=`` switch of ``read_logs`` and the ``info`` report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _logs import kernel_log, straight_log

from emdp_drive.baselines.evaluation import run_episodes_batched
from emdp_drive.baselines.reference import ExpertReplayPolicy
from emdp_drive.cli import main as cli_main
from emdp_drive.ego_kernel import BicycleParams
from emdp_drive.envs.task import DrivingTask
from emdp_drive.errors import ConfigError
from emdp_drive.log_replay import DrivingLog
from emdp_drive.sources.cleaning import CleaningConfig, clean_log, replay_errors
from emdp_drive.sources.detect import read_logs

DT = 0.1
FIELDS = ("x", "y", "heading", "speed", "length", "width", "valid")


def kernel_scene(num_steps: int = 60, seed: int = 0) -> DrivingLog:
    """Three vehicles driven by the bicycle itself (turning, braking), one starting late with a
    gap: a log the expert replay must reproduce exactly."""
    rng = np.random.default_rng(seed)
    params = BicycleParams(lf=2.25, lr=2.25, dt=DT)
    columns = []
    for n in range(3):
        actions = np.stack(
            [
                np.clip(rng.normal(0, 1.0, num_steps - 1), -3, 3),
                0.05 * np.sin(np.arange(num_steps - 1) / (5 + n)),
            ],
            -1,
        )
        columns.append(kernel_log(actions, [10.0 * n, 4.0 * n, 0.2 * n, 8.0 + 2 * n], params))
    states = np.stack(columns, axis=1)  # [T, N, 4]
    valid = np.ones((num_steps, 3), bool)
    valid[:5, 2] = False
    valid[30:33, 2] = False  # a gap: two presence intervals
    return DrivingLog.create(
        x=states[..., 0],
        y=states[..., 1],
        heading=states[..., 2],
        speed=states[..., 3],
        length=np.full(3, 4.5),
        width=np.full(3, 1.8),
        valid=valid,
        ids=["a", "b", "c"],
        dt=DT,
    )


def with_column(
    log: DrivingLog, name: str, x, y, heading, speed, kind: str = "vehicle"
) -> DrivingLog:
    """``log`` with one more agent (valid at every step)."""
    arrays = {key: getattr(log, key) for key in FIELDS}
    extra = {
        "x": x,
        "y": y,
        "heading": heading,
        "speed": speed,
        "length": np.full(log.num_steps, 4.5),
        "width": np.full(log.num_steps, 1.8),
        "valid": np.ones(log.num_steps, bool),
    }
    return DrivingLog.create(
        **{key: np.column_stack([arrays[key], extra[key]]) for key in FIELDS},
        ids=[*map(str, log.ids), name],
        dt=log.dt,
        agent_type=[*map(str, log.agent_type), kind],
    )


def assert_same_arrays(a: DrivingLog, b: DrivingLog) -> None:
    for key in FIELDS:
        left, right = getattr(a, key), getattr(b, key)
        assert left.dtype == right.dtype, key
        assert np.array_equal(left, right), key


def task_replay_errors(log: DrivingLog, ids: list[str]) -> np.ndarray:
    """The slow reference: one DrivingTask slot per presence interval, pinned at its start,
    driven by ExpertReplayPolicy; per agent the step-weighted mean of the episodes' ADE."""
    probe = DrivingTask(log, ego=ids, terminations=(), backend="numpy")
    episodes = len(probe.demos.lengths)
    task = DrivingTask(log, ego=ids, num_slots=episodes, terminations=(), backend="numpy")
    results = run_episodes_batched(
        ExpertReplayPolicy(task), task, [(e, 0) for e in range(episodes)]
    )
    columns = task.demos.episode_info["ego_column"]
    total = np.zeros(log.num_vehicles)
    steps = np.zeros(log.num_vehicles)
    for column, result in zip(columns, results, strict=True):
        total[column] += result.ade * result.length
        steps[column] += result.length
    chosen = [log.index_of(i) for i in ids]
    return total[chosen] / np.maximum(steps[chosen], 1)


# -- the replay check ----------------------------------------------------------------------------


def test_replay_errors_match_the_task_replay():
    log = kernel_scene()
    # perturb one vehicle so the errors are not all zero
    y = log.y.copy()
    y[20:, 1] += 2.0  # a sideways jump no bicycle can follow at once
    log = DrivingLog.create(
        **{k: (y if k == "y" else getattr(log, k)) for k in FIELDS}, ids=log.ids, dt=DT
    )
    ids = ["a", "b", "c"]
    fast = replay_errors(log, ids)
    slow = task_replay_errors(log, ids)
    np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-12)
    assert fast[1] > 0.01


def test_kept_egos_replay_within_5_cm():
    cleaned = clean_log(kernel_scene())
    report = cleaned.metadata["cleaning"]
    assert cleaned.metadata["broken_agents"] == []
    errors = replay_errors(cleaned, ["a", "b", "c"])
    assert np.all(errors < 0.05)
    assert report["replay"]["after"]["passed"] == 3
    assert report["replay"]["max_error_kept"] < 0.05


# -- repairs -------------------------------------------------------------------------------------


def test_speed_glitch_is_repaired_to_the_displacement_speed():
    log = straight_log(num_steps=40, num_vehicles=2, speed=12.0)
    speed = log.speed.copy()
    speed[17, 0] = 3.3  # the logged speed disagrees with a 12 m/s displacement
    glitched = DrivingLog.create(
        **{k: (speed if k == "speed" else getattr(log, k)) for k in FIELDS}, ids=log.ids, dt=DT
    )
    cleaned = clean_log(glitched)
    report = cleaned.metadata["cleaning"]
    assert report["speed"] == {"agents": 1, "steps": 1, "ids": ["car0"]}
    displacement = np.hypot(np.diff(cleaned.x[:, 0]), np.diff(cleaned.y[:, 0])) / DT
    assert abs(cleaned.speed[17, 0] - displacement[17]) < CleaningConfig().speed_tolerance
    np.testing.assert_allclose(cleaned.speed[17, 0], 12.0, atol=1e-4)
    # nothing else moved
    assert np.array_equal(np.delete(cleaned.speed, 17, axis=0), np.delete(log.speed, 17, axis=0))
    assert report["changed_steps"] == 1


def test_flipped_heading_of_a_moving_car_is_repaired():
    log = straight_log(num_steps=40, num_vehicles=2, speed=10.0)
    heading = log.heading.copy()
    heading[0:3, 1] = np.pi - 0.01  # flipped where the replay starts, and so cannot follow
    heading[20:23, 1] = 1.2
    glitched = DrivingLog.create(
        **{k: (heading if k == "heading" else getattr(log, k)) for k in FIELDS}, ids=log.ids, dt=DT
    )
    assert replay_errors(glitched, ["car1"])[0] > 0.05
    cleaned = clean_log(glitched)
    assert cleaned.metadata["cleaning"]["heading"] == {"agents": 1, "steps": 6, "ids": ["car1"]}
    np.testing.assert_allclose(cleaned.heading[:, 1], 0.0, atol=1e-6)
    assert replay_errors(cleaned, ["car1"])[0] < 0.05
    assert cleaned.metadata["broken_agents"] == []


def test_heading_at_rest_follows_the_motion_it_starts():
    """A car that waits, then drives off along +x, logged with a heading 2 rad off while it
    waits: it cannot have turned in place, so its resting heading is that of its motion."""
    steps = 50
    t = np.arange(steps) * DT
    moving = t >= 1.5
    speed = np.where(moving, np.minimum((t - 1.5) * 3.0, 8.0), 0.0)
    x = np.concatenate([[0.0], np.cumsum(speed[:-1] * DT)])
    heading = np.where(moving, 0.0, 2.0)
    log = with_column(
        straight_log(num_steps=steps, num_vehicles=1), "waits", x, x * 0 + 8.0, heading, speed
    )
    assert replay_errors(log, ["waits"])[0] > 0.05
    cleaned = clean_log(log)
    np.testing.assert_allclose(cleaned.heading[:, 1], 0.0, atol=1e-6)
    assert replay_errors(cleaned, ["waits"])[0] < 0.05
    assert "waits" not in cleaned.metadata["broken_agents"]


def test_parked_car_with_flips_and_jitter_is_frozen():
    steps = 60
    rng = np.random.default_rng(1)
    x = 30.0 + rng.uniform(-0.05, 0.05, steps)
    y = -6.0 + rng.uniform(-0.05, 0.05, steps)
    heading = np.where(np.arange(steps) % 7 == 3, 0.4 - np.pi, 0.4) + rng.normal(0, 0.02, steps)
    speed = np.abs(rng.normal(0, 0.3, steps))
    log = with_column(straight_log(num_steps=steps, num_vehicles=2), "parked", x, y, heading, speed)
    cleaned = clean_log(log)
    report = cleaned.metadata["cleaning"]
    assert cleaned.metadata["static_agents"] == ["parked"]
    assert report["static"]["agents"] == 1 and report["static"]["ids"] == ["parked"]
    column = 2
    for name in ("x", "y", "heading", "speed", "length", "width"):
        values = getattr(cleaned, name)[:, column]
        assert np.all(values == values[0]), name
    assert cleaned.speed[0, column] == 0.0
    assert abs(cleaned.x[0, column] - np.median(x)) < 1e-12
    np.testing.assert_allclose(cleaned.heading[0, column], 0.4, atol=0.05)  # the majority way
    # the moving cars are not static and keep their arrays
    for name in ("x", "y", "heading", "speed"):
        assert np.array_equal(getattr(cleaned, name)[:, :2], getattr(log, name)[:, :2])


def test_parked_pedestrian_is_frozen_but_a_walking_one_keeps_its_heading():
    steps = 30
    rng = np.random.default_rng(2)
    log = straight_log(num_steps=steps, num_vehicles=1)
    standing = with_column(
        log, "p0", 5 + rng.normal(0, 0.02, steps), 9 + 0 * np.arange(steps),
        rng.uniform(-3, 3, steps), np.zeros(steps), kind="pedestrian",
    )  # fmt: skip
    walk_x = 1.4 * np.arange(steps) * DT
    walker = with_column(
        standing, "p1", walk_x, np.full(steps, 12.0), np.full(steps, 2.0), np.full(steps, 5.0),
        kind="pedestrian",
    )  # fmt: skip
    cleaned = clean_log(walker)
    assert cleaned.metadata["static_agents"] == ["p0"]
    assert np.array_equal(cleaned.heading[:, 2], walker.heading[:, 2])
    assert np.array_equal(cleaned.speed[:, 2], walker.speed[:, 2])  # no kinematic repair


def test_teleporting_agent_is_broken():
    steps = 50
    x = 10.0 * np.arange(steps) * DT
    x[25:] += 15.0  # a 15 m jump in one step
    log = with_column(
        straight_log(num_steps=steps, num_vehicles=2),
        "jumper",
        x,
        np.full(steps, 20.0),
        np.zeros(steps),
        np.full(steps, 10.0),
    )
    cleaned = clean_log(log)
    report = cleaned.metadata["cleaning"]
    assert cleaned.metadata["broken_agents"] == ["jumper"]
    assert report["broken"]["agents"] == 1 and report["broken"]["ids"] == ["jumper"]
    assert report["broken"]["jump_steps"] >= 1
    assert replay_errors(cleaned, ["jumper"])[0] > 0.05


def test_overlapping_boxes_are_reported():
    steps = 20
    log = straight_log(num_steps=steps, num_vehicles=2, lane_gap=1.0)  # 10 m apart, 1 m aside
    x = log.x[:, 0] + 2.0  # a car 2 m ahead of car0, on top of it
    crowded = with_column(log, "onto", x, log.y[:, 0], log.heading[:, 0], log.speed[:, 0])
    report = clean_log(crowded).metadata["cleaning"]
    assert report["overlaps"]["pairs"] == 1
    assert report["overlaps"]["steps"] == steps
    assert report["overlaps"]["ids"] == ["car0|onto"]


# -- what must not change ------------------------------------------------------------------------


def test_clean_log_is_left_bit_for_bit_with_zero_changes():
    log = kernel_scene()
    cleaned = clean_log(log)
    assert_same_arrays(cleaned, log)
    report = cleaned.metadata["cleaning"]
    assert report["changed_steps"] == 0
    for kind in ("speed", "heading", "static", "broken", "overlaps"):
        assert report[kind]["agents"] == 0, kind
        assert report[kind]["steps"] == 0, kind
    json.dumps(report)  # JSON-ready


def test_cleaning_is_idempotent():
    steps = 60
    rng = np.random.default_rng(3)
    log = straight_log(num_steps=steps, num_vehicles=3, speed=9.0)
    speed = log.speed.copy()
    speed[[5, 30], 1] = [1.0, 25.0]
    heading = log.heading.copy()
    heading[40:44, 2] = -np.pi + 0.1
    glitchy = DrivingLog.create(
        **{
            k: speed if k == "speed" else heading if k == "heading" else getattr(log, k)
            for k in FIELDS
        },
        ids=log.ids,
        dt=DT,
    )
    glitchy = with_column(
        glitchy, "parked", 3 + rng.normal(0, 0.03, steps), -4 + rng.normal(0, 0.03, steps),
        np.where(rng.random(steps) < 0.3, np.pi / 2, -np.pi / 2), rng.random(steps),
    )  # fmt: skip
    once = clean_log(glitchy)
    twice = clean_log(once)
    assert once.metadata["cleaning"]["changed_steps"] > 0
    assert_same_arrays(twice, once)
    report = twice.metadata["cleaning"]
    assert report["already_cleaned"] is True
    assert report["changed_steps"] == 0
    assert report["speed"]["steps"] == report["heading"]["steps"] == report["static"]["steps"] == 0
    assert twice.metadata["static_agents"] == once.metadata["static_agents"] == ["parked"]
    assert twice.metadata["broken_agents"] == once.metadata["broken_agents"]


def test_invalid_steps_are_never_read_and_gaps_stay_gaps():
    log = kernel_scene()
    arrays = {k: getattr(log, k).copy() for k in FIELDS}
    arrays["valid"][10:14, 0] = False
    glitched = DrivingLog.create(**arrays, ids=log.ids, dt=DT)
    # garbage in the placeholders must not change anything
    wild = {k: getattr(glitched, k).copy() for k in FIELDS}
    for name, value in (("x", 1e4), ("y", -1e4), ("speed", 900.0), ("heading", 3.0)):
        wild[name][~glitched.valid] = value
    wild_log = DrivingLog(
        **{k: wild[k] for k in FIELDS}, ids=glitched.ids, dt=DT, agent_type=glitched.agent_type
    )
    a, b = clean_log(glitched), clean_log(wild_log)
    for name in ("x", "y", "heading", "speed"):
        assert np.array_equal(getattr(a, name)[a.valid], getattr(b, name)[b.valid]), name
        assert np.all(np.isfinite(getattr(b, name)))
    assert np.array_equal(a.valid, glitched.valid)
    assert a.metadata["cleaning"]["replay"] == b.metadata["cleaning"]["replay"]


def test_repair_false_reports_without_changing():
    log = straight_log(num_steps=30, num_vehicles=2)
    speed = log.speed.copy()
    speed[12, 0] = 0.0
    glitched = DrivingLog.create(
        **{k: (speed if k == "speed" else getattr(log, k)) for k in FIELDS}, ids=log.ids, dt=DT
    )
    cleaned = clean_log(glitched, CleaningConfig(repair=False, mark=False))
    assert_same_arrays(cleaned, glitched)
    assert cleaned.metadata["cleaning"]["speed"]["steps"] == 1
    assert "broken_agents" not in cleaned.metadata


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"speed_tolerance": 0.0}, "speed_tolerance"),
        ({"heading_tolerance": -1.0}, "heading_tolerance"),
        ({"heading_tolerance": 4.0}, "heading_tolerance"),
        ({"static_distance": float("nan")}, "static_distance"),
        ({"replay_tolerance": "5 cm"}, "replay_tolerance"),
        ({"smoothing": -0.1}, "smoothing"),
        ({"max_accel": True}, "max_accel"),
        ({"repair": 1}, "repair"),
        ({"max_ids": -1}, "max_ids"),
    ],
)
def test_bad_config_names_the_field(changes, field):
    with pytest.raises(ConfigError, match=f"'{field}'"):
        CleaningConfig(**changes)


def test_clean_log_refuses_a_wrong_config():
    with pytest.raises(ConfigError, match="CleaningConfig"):
        clean_log(straight_log(), {"speed_tolerance": 1.0})  # type: ignore[arg-type]


# -- the boundary: read_logs and emdp-drive info -------------------------------------------------


def write_waymo(tmp_path: Path) -> Path:
    """A GPUDrive-layout JSON of two cars, car 0 with a logged speed of 3.3 m/s at one step of
    a 12 m/s drive, plus a parked car with flipped headings."""
    steps = 40
    objects = []
    rng = np.random.default_rng(4)
    for n in range(3):
        if n < 2:
            x = 12.0 * np.arange(steps) * DT + 15.0 * n
            y = np.full(steps, 3.5 * n)
            heading = np.zeros(steps)
            vx = np.full(steps, 12.0)
        else:
            x = 40.0 + rng.normal(0, 0.03, steps)
            y = -5.0 + rng.normal(0, 0.03, steps)
            heading = np.where(np.arange(steps) % 5 == 0, np.pi, 0.0)
            vx = np.zeros(steps)
        if n == 0:
            vx[20] = 3.3
        objects.append(
            {
                "id": 100 + n,
                "type": "vehicle",
                "length": 4.5,
                "width": 1.9,
                "height": 1.5,
                "position": [
                    {"x": float(a), "y": float(b), "z": 0.0} for a, b in zip(x, y, strict=True)
                ],
                "heading": heading.tolist(),
                "velocity": [{"x": float(v), "y": 0.0} for v in vx],
                "valid": [True] * steps,
                "goalPosition": {"x": 0.0, "y": 0.0, "z": 0.0},
                "mark_as_expert": False,
            }
        )
    data = {
        "name": "tfrecord-00000-of-01000_1.json",
        "scenario_id": "clean01",
        "objects": objects,
        "roads": [],
        "tl_states": {},
        "metadata": {"sdc_track_index": 0, "objects_of_interest": [], "tracks_to_predict": []},
    }
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(data))
    return path


def test_read_logs_cleans_real_formats_unless_told_not_to(tmp_path):
    path = write_waymo(tmp_path)
    (cleaned,) = read_logs(path)
    (raw,) = read_logs(path, clean=False)
    assert "cleaning" not in raw.metadata
    column = raw.index_of("100")
    assert abs(raw.speed[20, column] - 3.3) < 1e-5  # left as the file has it
    np.testing.assert_allclose(cleaned.speed[20, column], 12.0, atol=1e-3)
    assert cleaned.metadata["cleaning"]["speed"]["ids"] == ["100"]
    assert cleaned.metadata["static_agents"] == ["102"]
    custom = read_logs(path, clean=CleaningConfig(speed_tolerance=50.0))[0]
    assert custom.metadata["cleaning"]["speed"]["agents"] == 0
    with pytest.raises(ConfigError, match="clean"):
        read_logs(path, clean="yes")


def test_simulated_formats_are_not_cleaned(tmp_path):
    path = tmp_path / "log.npz"
    straight_log().save(path)
    (log,) = read_logs(path)
    assert "cleaning" not in log.metadata


def test_info_json_shows_the_cleaning_report(tmp_path, capsys):
    path = write_waymo(tmp_path)
    assert cli_main(["info", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["cleaning"]["speed"]["agents"] == 1
    assert data["cleaning"]["static"]["ids"] == ["102"]
    assert data["cleaning"]["replay"]["checked"] is True
    assert cli_main(["info", str(path), "--no-clean", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["cleaning"] is None
    assert cli_main(["info", str(path)]) == 0
    text = capsys.readouterr().out
    assert "speed:" in text and "static:" in text and "1 agents, 1 steps repaired" in text
