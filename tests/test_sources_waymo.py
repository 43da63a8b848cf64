"""Waymo Open Motion JSON (Nocturne / GPUDrive layout): fixtures written here from the layout
the reader documents, hand-checked headings, agent types, lanes, expert replay, env checkers, one
test per malformed-file error, and a fuzz test."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from _datasets import Scene, check_envs, expert_replay_errors, scene, waymo_objects, wrap
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive import EgoReplayEnv
from emdp_drive.errors import ConfigError, EmdpError, LogFormatError
from emdp_drive.log_replay import load_log
from emdp_drive.sources.maps import read_waymo_polylines
from emdp_drive.sources.waymo import read_waymo_json


def waymo_dict(truth: Scene) -> dict:
    """The scenario in the JSON layout: one object per track, per-step lists."""
    objects = waymo_objects(truth)
    lane = [{"x": 10.0 + 10.0 * k, "y": -5.0 + 3.0 * k, "z": 0.0} for k in range(10)]
    roads = [
        {"id": 400, "type": "lane", "geometry": lane},
        {"id": 401, "type": "road_edge", "geometry": lane[:3]},
        {"id": 402, "type": "crosswalk", "geometry": lane[:4]},
        {"id": 403, "type": "lane", "geometry": lane[:1]},  # one point: not a lane
    ]
    return {
        "name": "tfrecord-00000-of-01000_7.json",
        "scenario_id": "abc123",
        "objects": objects,
        "roads": roads,
        "tl_states": {},
        "metadata": {
            "sdc_track_index": 0,
            "objects_of_interest": [],
            "tracks_to_predict": [{"track_index": 1, "difficulty": 0}, {"track_index": 3}],
        },
    }


def write(tmp_path: Path, data: dict, name: str = "scenario.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


@pytest.fixture(scope="module")
def truth() -> Scene:
    return scene(num_steps=91)


@pytest.fixture
def scenario_file(tmp_path, truth) -> Path:
    return write(tmp_path, waymo_dict(truth))


def test_objects_become_columns_with_ids_types_ego_and_metadata(scenario_file, truth):
    log = read_waymo_json(scenario_file)
    assert log.num_steps == 91 and log.dt == pytest.approx(0.1) and log.t0 == 0.0
    assert list(log.ids) == ["101", "7", "55", "9"]
    assert list(log.agent_type) == ["vehicle", "vehicle", "pedestrian", "cyclist"]
    assert log.ego == 0
    meta = log.metadata
    assert meta["source"] == "waymo-json" and meta["scenario"] == "abc123"
    assert meta["sdc"] == "101" and meta["ego_candidates"] == ["7", "9"]
    assert meta["map_features"] == {"lane": 2, "road_edge": 1, "crosswalk": 1, "lane_too_short": 1}
    assert meta["layout"] == "gpudrive"
    np.testing.assert_array_equal(log.valid, truth.valid)
    v = truth.valid
    np.testing.assert_allclose(log.x[v], truth.x[v])
    np.testing.assert_allclose(log.y[v], truth.y[v])
    np.testing.assert_allclose(log.speed[v], truth.speed[v], rtol=1e-6)
    np.testing.assert_allclose(log.length[0], truth.length, rtol=1e-6)
    assert np.all(log.x[~v] == 0.0), "placeholders of unobserved steps are never read"


def test_heading_is_kept_in_radians_and_wrapped(tmp_path, truth):
    # hand-computed: 3.5 rad = 3.5 - 2 pi = -2.78318... rad; -pi/2 stays
    data = waymo_dict(truth)
    data["objects"][1]["heading"] = [3.5] * 91
    data["objects"][3]["heading"] = [-np.pi / 2] * 91
    log = read_waymo_json(write(tmp_path, data))
    assert log.heading[5, 1] == pytest.approx(3.5 - 2 * np.pi, abs=1e-6)
    assert log.heading[5, 3] == pytest.approx(-np.pi / 2, abs=1e-6)
    # the speed is |velocity|: (3, 4) m/s -> 5 m/s
    data["objects"][1]["velocity"] = [{"x": 3.0, "y": -4.0}] * 91
    assert read_waymo_json(write(tmp_path, data)).speed[0, 1] == pytest.approx(5.0)


def test_nocturne_layout_has_struct_of_lists_and_degrees(tmp_path, truth):
    data = waymo_dict(truth)
    for item in data["objects"]:
        for key in ("position", "velocity"):
            item[key] = {axis: [p[axis] for p in item[key]] for axis in ("x", "y")}
        item["heading"] = np.degrees(item["heading"]).tolist()
    data["objects"][1]["heading"] = [90.0] * 91  # hand-computed: 90 deg = pi/2
    log = read_waymo_json(write(tmp_path, data))
    assert log.metadata["layout"] == "nocturne"
    assert log.heading[4, 1] == pytest.approx(np.pi / 2)
    v = truth.valid
    np.testing.assert_allclose(log.x[v], truth.x[v])
    np.testing.assert_allclose(log.heading[:, 0], truth.heading[:, 0], atol=1e-6)
    assert read_waymo_json(write(tmp_path, data), heading_unit="rad").heading[
        4, 1
    ] == pytest.approx(90.0 - 28 * np.pi)


def test_lanes_become_road_geometry_with_the_default_width(scenario_file):
    log = read_waymo_json(scenario_file)
    assert log.road is not None and list(log.road.lane_ids) == ["400"]
    assert log.road.point_valid.sum() == 10
    np.testing.assert_allclose(log.road.width, 3.7)
    np.testing.assert_allclose(log.road.centerline[0, 9], [100.0, 22.0])
    assert read_waymo_json(scenario_file, lane_width=3.2).road.width[0] == pytest.approx(3.2)
    assert read_waymo_json(scenario_file, with_road=False).road is None


def test_every_road_feature_as_map_polylines(scenario_file):
    roads = read_waymo_polylines(scenario_file)
    assert list(roads.kind) == ["lane", "road_edge", "crosswalk", "lane"]
    edges = roads.of_kind("road_edge")
    assert edges.num_polylines == 1 and edges.point_valid.sum() == 3
    np.testing.assert_allclose(edges.points[0, 2], [30.0, 1.0])


def test_ego_choice_and_type_filter(scenario_file):
    assert read_waymo_json(scenario_file, ego="7").ego == 1
    assert read_waymo_json(scenario_file, ego=3).ego == 3
    only = read_waymo_json(scenario_file, agent_types=("vehicle",))
    assert list(only.ids) == ["101", "7"] and only.metadata["track_index"] == [0, 1]
    with pytest.raises(ConfigError, match="not a track id"):
        read_waymo_json(scenario_file, ego="999")


def test_expert_replay_is_exact_and_load_by_path(scenario_file):
    log = load_log(scenario_file)  # no .npz: detected by content
    assert log.metadata["source"] == "waymo-json"
    errors = expert_replay_errors(log)
    assert len(errors) == 90
    assert errors.mean() < 0.01, errors.max()
    env = EgoReplayEnv(str(scenario_file), seed=0)
    _, info = env.reset(options={"episode": 0, "start": 0})
    assert info["ego_id"] == "101"


def test_env_checkers(scenario_file):
    check_envs(read_waymo_json(scenario_file))


def test_agent_types_survive_save_load_slice_resample(tmp_path, scenario_file):
    log = read_waymo_json(scenario_file)
    back = load_log(log.save(tmp_path / "w.npz"))
    assert list(back.agent_type) == list(log.agent_type)
    assert list(log.slice_steps(3, 20).agent_type) == list(log.agent_type)
    assert list(log.resample(0.2).agent_type) == list(log.agent_type)


def test_heading_of_motion_matches_the_logged_heading(scenario_file, truth):
    # the car ahead drives straight at heading 0.3 rad: its displacement points there
    log = read_waymo_json(scenario_file)
    direction = np.arctan2(np.diff(log.y[:, 1]), np.diff(log.x[:, 1]))
    np.testing.assert_allclose(wrap(direction - 0.3), 0.0, atol=1e-9)


@pytest.mark.parametrize(
    "mutate, needle",
    [
        (lambda d: d.pop("objects"), "field 'objects'"),
        (lambda d: d["objects"][2]["position"].pop(), r"objects\[2\].position.*91"),
        (lambda d: d["objects"][1]["position"][4].update(x="a"), r"objects\[1\].position\[4\].x"),
        (lambda d: d["objects"][0]["heading"].__setitem__(3, None), r"objects\[0\].heading\[3\]"),
        (lambda d: d["objects"][0]["velocity"][8].update(y=1e9), r"objects\[0\].velocity\[8\]"),
        (lambda d: d["objects"][1].update(length=0), r"objects\[1\].length.*> 0"),
        (lambda d: d["objects"][1].update(id=101), "appears twice"),
        (lambda d: d["objects"][1].update(valid=[1] * 91), r"objects\[1\].valid"),
        (lambda d: d["metadata"].update(sdc_track_index=9), "sdc_track_index"),
        (lambda d: d["roads"][0].update(geometry=[{"x": 1}]), r"roads\[0\].geometry\[0\].y"),
    ],
)
def test_malformed_scenarios_name_the_element(tmp_path, truth, mutate, needle):
    data = waymo_dict(truth)
    mutate(data)
    path = write(tmp_path, data)
    with pytest.raises(LogFormatError, match=needle) as info:
        read_waymo_json(path)
    assert str(path) in str(info.value)


def test_cut_json_names_the_line(tmp_path, truth):
    path = tmp_path / "cut.json"
    path.write_text(json.dumps(waymo_dict(truth), indent=1)[:5000])
    with pytest.raises(LogFormatError, match=r"cut\.json:\d+.*not valid JSON"):
        read_waymo_json(path)


def test_huge_integer_is_a_log_format_error(tmp_path, truth):
    path = tmp_path / "huge.json"
    text = json.dumps(waymo_dict(scene(num_steps=4)))
    path.write_text(text.replace('"length": 4.6', '"length": ' + "9" * 5000, 1))
    with pytest.raises(LogFormatError, match=r"huge\.json: unreadable JSON"):
        read_waymo_json(path)
    path.write_text(text.replace('"length": 4.6', '"length": ' + "9" * 400, 1))
    with pytest.raises(LogFormatError, match=r"objects\[0\].length"):
        read_waymo_json(path)


_SMALL = waymo_dict(scene(num_steps=8))
_KEYS = ("x", "y", "heading", "velocity", "length", "width", "valid", "id", "type", "position")
_VALUES = st.sampled_from(
    [None, "", "x", True, -1, 0, 1e400, -1e300, 10**400, [], {}, [1, 2], {"x": None}, float("nan")]
)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_fuzz_waymo_reader_loads_or_raises_emdp_errors(tmp_path, data):
    scenario = copy.deepcopy(_SMALL)
    if data.draw(st.booleans()):  # Nocturne's struct-of-lists layout
        for item in scenario["objects"]:
            for key in ("position", "velocity"):
                item[key] = {axis: [p[axis] for p in item[key]] for axis in ("x", "y")}
    if data.draw(st.booleans()):  # mutate fields
        for _ in range(data.draw(st.integers(1, 3))):
            item = scenario["objects"][data.draw(st.integers(0, 3))]
            key = data.draw(st.sampled_from(_KEYS))
            value = copy.deepcopy(data.draw(_VALUES))
            if (
                key in item
                and isinstance(item[key], list)
                and item[key]
                and data.draw(st.booleans())
            ):
                position = data.draw(st.integers(0, len(item[key]) - 1))
                element = item[key][position]
                if isinstance(element, dict):
                    element[data.draw(st.sampled_from(["x", "y"]))] = value
                else:
                    item[key][position] = value
            else:
                item[key] = value
        text = json.dumps(scenario, allow_nan=True)
    else:  # mutate bytes
        raw = bytearray(json.dumps(scenario).encode())
        for _ in range(data.draw(st.integers(1, 4))):
            raw[data.draw(st.integers(0, len(raw) - 1))] = data.draw(st.integers(0, 255))
        text = raw.decode("latin-1")
    path = tmp_path / "fuzz.json"
    path.write_bytes(text.encode("latin-1", "replace") if not text.isascii() else text.encode())
    try:
        read_waymo_polylines(path)
    except EmdpError as exc:
        assert str(path) in str(exc)
    try:
        log = read_waymo_json(path)
    except EmdpError as exc:
        assert str(path) in str(exc)
        return
    log.validate()


def _resource_warnings(read) -> list[str]:
    """The ResourceWarnings (unclosed files) raised while ``read()`` runs and is collected."""
    import gc
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResourceWarning)
        try:
            read()
        except EmdpError:
            pass
        gc.collect()
    return [str(w.message) for w in caught if issubclass(w.category, ResourceWarning)]


def test_reads_leave_no_file_open(tmp_path, truth):
    """Before: a gzipped scenario left its file open (``GzipFile(fileobj=)`` does not close it)
    and the JSON reader dropped an unclosed text wrapper."""
    import gzip

    import test_sources_waymo_tfrecord as tfrecord

    from emdp_drive.sources import waymo_tfrecord
    from emdp_drive.sources.detect import read_logs

    text = json.dumps(waymo_dict(scene(num_steps=6)))
    plain = write(tmp_path, json.loads(text), "plain.json")
    zipped = tmp_path / "zipped.json.gz"
    zipped.write_bytes(gzip.compress(text.encode()))
    cut = tmp_path / "cut.json.gz"
    cut.write_bytes(gzip.compress(text.encode())[:-30])
    shard = tmp_path / "training.tfrecord-00000-of-00001"  # a good record, then a bad one
    shard.write_bytes(
        tfrecord._record(tfrecord._scenario("abc", tfrecord._tracks(), 0, []))
        + tfrecord._record(b"\xff\xff\xff")
    )
    cases = {
        "plain": lambda: read_waymo_json(plain),
        "gzip": lambda: read_waymo_json(zipped),
        "cut gzip": lambda: read_waymo_json(cut),
        "bad record": lambda: waymo_tfrecord.read_waymo_tfrecord(shard),
        "folder": lambda: read_logs(tmp_path),
    }
    assert read_waymo_json(zipped).num_steps == 6
    with pytest.raises(LogFormatError, match="record 1"):
        waymo_tfrecord.read_waymo_tfrecord(shard)
    for name, read in cases.items():
        assert _resource_warnings(read) == [], name
