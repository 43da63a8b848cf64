"""Argoverse 2 motion forecasting: scenario Parquet and map JSON written here from the published
column list, lanes from boundaries (hand-computed), types, ego choice, replay, checkers, errors
and a fuzz test."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from _datasets import Scene, check_envs, expert_replay_errors, scene
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive.errors import ConfigError, EmdpError, LogFormatError
from emdp_drive.log_replay import load_log
from emdp_drive.sources.argoverse import read_argoverse, read_argoverse_map
from emdp_drive.sources.detect import detect_format

AV2_TYPES = ("vehicle", "bus", "pedestrian", "cyclist")


def scenario_table(truth: Scene) -> pa.Table:
    step, column = np.nonzero(truth.valid)
    track_ids = ["AV", "4411", "ped7", "bike2"]
    n = step.size
    return pa.table(
        {
            "observed": step < 50,
            "track_id": [track_ids[c] for c in column],
            "object_type": [AV2_TYPES[c] for c in column],
            "object_category": np.where(column == 1, 3, np.where(column == 3, 2, 1)).astype(
                np.int64
            ),
            "timestep": step.astype(np.int64),
            "position_x": truth.x[step, column],
            "position_y": truth.y[step, column],
            "heading": truth.heading[step, column],
            "velocity_x": truth.vx[step, column],
            "velocity_y": truth.vy[step, column],
            "scenario_id": ["0a1b2c"] * n,
            "start_timestamp": np.full(n, 315_966_000_000_000_000, np.int64),
            "end_timestamp": np.full(n, 315_966_011_000_000_000, np.int64),
            "num_timestamps": np.full(n, truth.num_steps, np.int64),
            "focal_track_id": ["4411"] * n,
            "city": ["PIT"] * n,
        }
    )


def map_archive() -> dict:
    def line(xs, y):
        return [{"x": float(x), "y": float(y), "z": 0.0} for x in xs]

    return {
        "pedestrian_crossings": {},
        "drivable_areas": {"1": {"id": 1, "area_boundary": line([0, 30, 30], 0)}},
        "lane_segments": {
            "100": {
                "id": 100,
                "is_intersection": False,
                "lane_type": "VEHICLE",
                # left boundary 3 points, right 2: resampled to 3, centre y = 0.25, width 3.5
                "left_lane_boundary": line([0, 15, 30], 2.0),
                "right_lane_boundary": line([0, 30], -1.5),
                "left_lane_mark_type": "DASHED_WHITE",
                "right_lane_mark_type": "SOLID_WHITE",
                "successors": [],
                "predecessors": [],
                "right_neighbor_id": None,
                "left_neighbor_id": None,
            }
        },
    }


@pytest.fixture(scope="module")
def truth() -> Scene:
    return scene(num_steps=110)


@pytest.fixture
def scenario_file(tmp_path, truth) -> Path:
    folder = tmp_path / "0a1b2c"
    folder.mkdir()
    pq.write_table(scenario_table(truth), folder / "scenario_0a1b2c.parquet")
    (folder / "log_map_archive_0a1b2c.json").write_text(json.dumps(map_archive()))
    return folder / "scenario_0a1b2c.parquet"


def test_tracks_types_ego_and_metadata(scenario_file, truth):
    log = read_argoverse(scenario_file)
    assert detect_format(scenario_file) == "argoverse2"
    assert list(log.ids) == ["AV", "4411", "ped7", "bike2"] and log.ego == 0
    assert list(log.agent_type) == ["vehicle", "vehicle", "pedestrian", "cyclist"]
    assert log.num_steps == 110 and log.dt == pytest.approx(0.1)
    meta = log.metadata
    assert meta["scenario"] == "0a1b2c" and meta["city"] == "PIT"
    assert meta["focal_track"] == "4411" and meta["ego_candidates"] == ["4411", "bike2"]
    assert meta["observed_steps"] == 50
    np.testing.assert_array_equal(log.valid, truth.valid)
    v = truth.valid
    np.testing.assert_allclose(log.x[v], truth.x[v])
    np.testing.assert_allclose(log.speed[v], truth.speed[v], rtol=1e-6)
    assert log.length[0, 1] == pytest.approx(12.0)  # a bus gets the bus size
    assert read_argoverse(scenario_file, ego="4411").ego == 1
    with pytest.raises(ConfigError, match="not a track_id"):
        read_argoverse(scenario_file, ego="nobody")


def test_lane_centre_is_the_mean_of_the_boundaries(scenario_file):
    road = read_argoverse(scenario_file).road
    assert road is not None and list(road.lane_ids) == ["100"]
    np.testing.assert_allclose(road.centerline[0], [[0, 0.25], [15, 0.25], [30, 0.25]])
    assert road.width[0] == pytest.approx(3.5)
    _, counts = read_argoverse_map(scenario_file.with_name("log_map_archive_0a1b2c.json"))
    assert counts == {"lane_segments": 1, "pedestrian_crossings": 0, "drivable_areas": 1}
    assert read_argoverse(scenario_file, with_road=False).road is None


def test_map_boundaries_as_polylines(scenario_file):
    from emdp_drive.sources.maps import read_argoverse_polylines

    lines = read_argoverse_polylines(scenario_file.with_name("log_map_archive_0a1b2c.json"))
    assert list(lines.kind) == ["left_lane_boundary", "right_lane_boundary", "drivable_area"]
    np.testing.assert_allclose(
        lines.of_kind("right_lane_boundary").points[0, :2], [[0, -1.5], [30, -1.5]]
    )


def test_expert_replay_and_load_by_path(scenario_file):
    log = load_log(scenario_file)
    errors = expert_replay_errors(log)
    assert len(errors) == 109 and errors.mean() < 0.01


def test_env_checkers(scenario_file):
    check_envs(read_argoverse(scenario_file))


@pytest.mark.parametrize(
    "mutate, needle",
    [
        (lambda t: t.drop_columns(["heading"]), "field 'heading'.*missing"),
        (
            lambda t: t.set_column(5, "position_x", pa.array([np.nan] + [0.0] * (t.num_rows - 1))),
            "field 'position_x'.*row 0",
        ),
        (
            lambda t: t.set_column(4, "timestep", pa.array([0.5] + [1.0] * (t.num_rows - 1))),
            "field 'timestep'.*row 0",
        ),
        (lambda t: pa.concat_tables([t, t.slice(3, 1)]), "appears twice at timestep"),
        (
            lambda t: t.set_column(
                1, "track_id", pa.array([None] + ["AV"] * (t.num_rows - 1), pa.string())
            ),
            "field 'track_id'.*row 0 is null",
        ),
    ],
)
def test_malformed_scenarios_name_row_and_column(tmp_path, truth, mutate, needle):
    path = tmp_path / "scenario_bad.parquet"
    pq.write_table(mutate(scenario_table(truth)), path)
    with pytest.raises(LogFormatError, match=needle) as info:
        read_argoverse(path)
    assert str(path) in str(info.value)


def test_malformed_map_names_the_segment(tmp_path):
    archive = map_archive()
    archive["lane_segments"]["100"]["right_lane_boundary"][1]["y"] = "x"
    path = tmp_path / "log_map_archive_x.json"
    path.write_text(json.dumps(archive))
    with pytest.raises(LogFormatError, match=r"lane_segments\[100\].right_lane_boundary\[1\]"):
        read_argoverse_map(path)


_SOURCE = scenario_table(scene(num_steps=12))


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_fuzz_argoverse_reader_loads_or_raises_emdp_errors(tmp_path, data):
    source = tmp_path / "src.parquet"
    if data.draw(st.booleans()):  # field values
        table = _SOURCE
        name = data.draw(st.sampled_from(table.column_names))
        row = data.draw(st.integers(0, table.num_rows - 1))
        values = table.column(name).to_pylist()
        values[row] = data.draw(
            st.sampled_from([None, 0, -1, 1e300, float("nan"), float("inf"), "AV", 3.5])
            if name not in ("track_id", "object_type", "scenario_id", "city", "focal_track_id")
            else st.sampled_from([None, "", "AV", "bike2", "\udcff"[:0] + "x"])
        )
        try:
            column = pa.array(values)
        except (pa.ArrowException, TypeError, ValueError):
            return
        pq.write_table(table.set_column(table.column_names.index(name), name, column), source)
        raw = source.read_bytes()
    else:  # bytes
        pq.write_table(_SOURCE, source)
        raw = bytearray(source.read_bytes())
        for _ in range(data.draw(st.integers(1, 4))):
            raw[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
    path = tmp_path / "scenario_fuzz.parquet"
    path.write_bytes(bytes(raw))
    try:
        log = read_argoverse(path)
    except EmdpError as exc:
        assert str(path) in str(exc)
        return
    log.validate()


def test_a_missing_map_is_recorded_and_warned_once(scenario_file):
    import warnings

    archive = scenario_file.with_name("log_map_archive_0a1b2c.json")
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        assert "map_missing" not in read_argoverse(scenario_file).metadata  # found: silent
    archive.unlink()
    with pytest.warns(UserWarning, match=r"scenario_0a1b2c\.parquet: no map found") as caught:
        log = read_argoverse(scenario_file)
    assert len([w for w in caught if "no map found" in str(w.message)]) == 1
    message = str(caught[0].message)
    assert "log_map_archive_0a1b2c.json" in message and "map_file=" in message
    assert log.road is None
    assert log.metadata["map_missing"] == f"log_map_archive_*.json in {scenario_file.parent}"
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        assert "map_missing" not in read_argoverse(scenario_file, with_road=False).metadata
