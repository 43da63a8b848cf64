"""INTERACTION tracks: vehicle and pedestrian CSVs written here from the published format,
pedestrian headings from velocity (hand-checked), prediction cases, replay, checkers, errors and
a fuzz test."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _datasets import Scene, check_envs, expert_replay_errors, scene
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive.errors import ConfigError, EmdpError, LogFormatError
from emdp_drive.log_replay import load_log
from emdp_drive.sources.detect import detect_format, read_logs
from emdp_drive.sources.interaction import read_interaction, read_interaction_cases

VEHICLE_HEADER = "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width"
PEDESTRIAN_HEADER = "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy"

# most fixtures here have no map beside them: that warning is tested once, below
pytestmark = pytest.mark.filterwarnings("ignore:.*no map found:UserWarning")


def num(value) -> str:
    return repr(float(value))


def vehicle_rows(truth: Scene, case: int | None = None) -> list[str]:
    rows = []
    for t, n in zip(*np.nonzero(truth.valid[:, :2]), strict=True):
        cells = [
            str(truth.ids[n]), str(t + 1), str(100 * (t + 1)), "car",
            num(truth.x[t, n]), num(truth.y[t, n]), num(truth.vx[t, n]), num(truth.vy[t, n]),
            num(truth.heading[t, n]), num(truth.length[n]), num(truth.width[n]),
        ]  # fmt: skip
        rows.append(",".join(([str(case)] if case is not None else []) + cells))
    return rows


def pedestrian_rows(truth: Scene) -> list[str]:
    rows = []
    for t, n in zip(*np.nonzero(truth.valid[:, 2:]), strict=True):
        n += 2
        kind = "pedestrian/bicycle" if truth.kinds[n] == "pedestrian" else "bicycle"
        cells = [
            f"P{truth.ids[n]}", str(t + 1), str(100 * (t + 1)), kind,
            num(truth.x[t, n]), num(truth.y[t, n]), num(truth.vx[t, n]), num(truth.vy[t, n]),
        ]  # fmt: skip
        rows.append(",".join(cells))
    return rows


def write_recording(folder: Path, truth: Scene) -> Path:
    vehicles = folder / "vehicle_tracks_000.csv"
    vehicles.write_text("\n".join([VEHICLE_HEADER, *vehicle_rows(truth)]) + "\n")
    pedestrians = folder / "pedestrian_tracks_000.csv"
    pedestrians.write_text("\n".join([PEDESTRIAN_HEADER, *pedestrian_rows(truth)]) + "\n")
    return vehicles


@pytest.fixture(scope="module")
def truth() -> Scene:
    return scene(num_steps=40)


@pytest.fixture
def recording(tmp_path, truth) -> Path:
    return write_recording(tmp_path, truth)


def test_vehicles_and_pedestrians_in_one_log(recording, truth):
    log = read_interaction(recording)
    assert detect_format(recording) == "interaction"
    assert list(log.ids) == ["101", "7", "P55", "P9"]
    assert list(log.agent_type) == ["vehicle", "vehicle", "pedestrian", "cyclist"]
    assert log.dt == pytest.approx(0.1) and log.t0 == pytest.approx(0.1)  # frame 1 at 100 ms
    np.testing.assert_array_equal(log.valid, truth.valid)
    v = truth.valid
    np.testing.assert_allclose(log.x[v], truth.x[v])
    np.testing.assert_allclose(log.speed[v], truth.speed[v], rtol=1e-6)
    meta = log.metadata
    assert meta["pedestrian_file"] == "pedestrian_tracks_000.csv"
    assert meta["ego_candidates"][:2] == ["101", "7"]
    # pedestrians have no psi_rad: heading = direction of (vx, vy); (0, 1.2) -> pi/2
    assert log.heading[0, 2] == pytest.approx(np.pi / 2, abs=1e-6)
    assert log.heading[0, 3] == pytest.approx(np.pi - 0.01, abs=1e-6)
    assert log.length[0, 2] == pytest.approx(0.6) and log.length[0, 3] == pytest.approx(1.8)


def test_standing_pedestrian_keeps_its_last_heading(tmp_path):
    rows = [
        "P1,1,100,pedestrian/bicycle,0,0,0,0",  # standing first: takes its first moving heading
        "P1,2,200,pedestrian/bicycle,0,0,-1,0",  # walking -x: pi
        "P1,3,300,pedestrian/bicycle,-0.1,0,0,0",  # stopped: keeps pi
        "P1,4,400,pedestrian/bicycle,-0.1,0,0,-1",  # walking -y: -pi/2
    ]
    path = tmp_path / "pedestrian_tracks_001.csv"
    path.write_text("\n".join([PEDESTRIAN_HEADER, *rows]) + "\n")
    log = read_interaction(path)
    np.testing.assert_allclose(log.heading[:, 0], [-np.pi, -np.pi, -np.pi, -np.pi / 2], atol=1e-6)


def test_prediction_cases_become_one_log_each(tmp_path, truth):
    path = tmp_path / "DR_USA_Intersection_EP0_val.csv"
    rows = vehicle_rows(truth, case=1) + vehicle_rows(truth, case=2)
    path.write_text("\n".join(["case_id," + VEHICLE_HEADER, *rows]) + "\n")
    logs = read_interaction_cases(path)
    assert [log.metadata["case_id"] for log in logs] == [1, 2]
    assert logs[1].metadata["scenario"] == "DR_USA_Intersection_EP0_val#2"
    assert read_interaction(path, case_id=2).metadata["case_id"] == 2
    assert len(read_logs(path)) == 2
    with pytest.raises(ConfigError, match="2 cases"):
        read_interaction(path)
    with pytest.raises(ConfigError, match="2 scenarios"):
        load_log(path)
    # the CLI converts a file of several cases into a folder, one .npz per case
    from emdp_drive.cli import commands as cli

    assert cli.main(["convert", str(path), "--out", str(tmp_path / "cases")]) == 0
    written = sorted(p.name for p in (tmp_path / "cases").iterdir())
    assert written == ["DR_USA_Intersection_EP0_val_1.npz", "DR_USA_Intersection_EP0_val_2.npz"]


def test_expert_replay_and_load_by_path(recording):
    log = load_log(recording)
    errors = expert_replay_errors(log, ego="101")
    assert len(errors) == 39 and errors.mean() < 0.01


def test_env_checkers(recording):
    check_envs(read_interaction(recording))


@pytest.mark.parametrize(
    "line, needle",
    [
        ("7,1,100,car,1.0,2.0,0,0,0.1,4,2", r"vehicle_tracks_000\.csv line \d+.*appears twice"),
        ("8,1,100,car,abc,2.0,0,0,0.1,4,2", r"csv:22, field 'x': 'abc' is not a number"),
        ("8,1,100,car,1.0,2.0,0,0,0.1,-4,2", r"field 'length'.*must be > 0"),
        ("8,1,150,car,1.0,2.0,0,0,0.1,4,2", r"timestamp_ms.*not on the grid"),
        ("8,1,100,car,1.0,nan,0,0,0.1,4,2", r"field 'y'.*non-finite"),
        ("8,1,100", r"malformed CSV"),
        (",1,100,car,1.0,2.0,0,0,0.1,4,2", r"field 'track_id'.*empty"),
    ],
)
def test_malformed_rows_name_the_line_and_column(tmp_path, truth, line, needle):
    path = tmp_path / "vehicle_tracks_000.csv"
    path.write_text("\n".join([VEHICLE_HEADER, *vehicle_rows(truth)[:20], line]) + "\n")
    with pytest.raises(LogFormatError, match=needle) as info:
        read_interaction(path)
    assert str(path) in str(info.value)


def test_missing_column_names_it(tmp_path):
    path = tmp_path / "vehicle_tracks_000.csv"
    path.write_text("track_id,frame_id,timestamp_ms,agent_type,x,y,vx\n1,1,100,car,0,0,0\n")
    with pytest.raises(LogFormatError, match=r"vehicle_tracks_000\.csv:1.*field 'vy'"):
        read_interaction(path)


_LINES = [VEHICLE_HEADER, *vehicle_rows(scene(num_steps=6))]
_GARBAGE = st.sampled_from(["", "x", "nan", "-inf", "1e400", "-1", "0", '"', "P1", " 2 ", "\x00"])


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_fuzz_interaction_reader_loads_or_raises_emdp_errors(tmp_path, data):
    lines = list(_LINES)
    for _ in range(data.draw(st.integers(1, 3))):
        index = data.draw(st.integers(0, len(lines) - 1))
        kind = data.draw(st.sampled_from(["cut", "duplicate", "delete", "field", "bytes"]))
        if kind == "cut":
            text = "\n".join(lines)
            lines = text[: data.draw(st.integers(0, len(text)))].split("\n")
        elif kind == "duplicate":
            lines.insert(index, lines[index])
        elif kind == "delete" and len(lines) > 1:
            del lines[index]
        elif kind == "field":
            fields = lines[index].split(",")
            fields[data.draw(st.integers(0, len(fields) - 1))] = data.draw(_GARBAGE)
            lines[index] = ",".join(fields)
        elif lines[index]:
            chars = list(lines[index])
            chars[data.draw(st.integers(0, len(chars) - 1))] = chr(data.draw(st.integers(0, 255)))
            lines[index] = "".join(chars)
    path = tmp_path / "vehicle_tracks_000.csv"
    path.write_bytes("\n".join(lines).encode("utf-8", "surrogateescape"))
    try:
        logs = read_interaction_cases(path)
    except EmdpError as exc:
        assert str(path) in str(exc)
        return
    for log in logs:
        log.validate()


def _osm_map(path: Path) -> Path:
    """A Lanelet2 map of two lanes (written as in test_sources_lanelet2) at ``path``."""
    import test_sources_lanelet2 as lanelet2

    path.parent.mkdir(parents=True, exist_ok=True)
    return lanelet2._two_lanes(path, lambda x, y: f'x="{x}" y="{y}"')


def _no_warning(read):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        return read()


def test_the_map_is_found_in_the_dataset_layout(tmp_path, truth):
    """Before: without map= the road was None even with maps/ shipped beside the tracks."""
    root = tmp_path / "INTERACTION-Dataset-DR-v1_2"
    scenario = "DR_USA_Intersection_EP0"
    folder = root / "recorded_trackfiles" / scenario
    folder.mkdir(parents=True)
    tracks = write_recording(folder, truth)
    _osm_map(root / "maps" / f"{scenario}.osm")
    _osm_map(root / "maps" / "DR_DEU_Roundabout_OF.osm")  # another scenario's: not taken
    log = _no_warning(lambda: read_interaction(tracks))
    assert log.road is not None and log.road.num_lanes == 2
    assert log.metadata["map_file"] == f"{scenario}.osm" and "map_missing" not in log.metadata
    assert read_interaction(tracks, with_road=False).road is None
    # a prediction split: val/<scenario>_val.csv, the .osm_xy when there is no .osm
    (root / "maps" / f"{scenario}.osm").rename(root / "maps" / f"{scenario}.osm_xy")
    split = root / "val" / f"{scenario}_val.csv"
    split.parent.mkdir()
    split.write_text("\n".join(["case_id," + VEHICLE_HEADER, *vehicle_rows(truth, case=1)]) + "\n")
    logs = _no_warning(lambda: read_interaction_cases(split))
    assert logs[0].road is not None and logs[0].metadata["map_file"] == f"{scenario}.osm_xy"


def test_a_missing_map_is_recorded_and_warned_once(tmp_path, truth):
    folder = tmp_path / "recorded_trackfiles" / "DR_CHN_Merging_ZS"
    folder.mkdir(parents=True)
    tracks = write_recording(folder, truth)
    with pytest.warns(UserWarning, match=r"vehicle_tracks_000\.csv: no map found") as caught:
        log = read_interaction(tracks)
    assert len([w for w in caught if "no map found" in str(w.message)]) == 1
    assert "maps/DR_CHN_Merging_ZS.osm" in str(caught[0].message)
    assert "map=" in str(caught[0].message)  # how to pass it
    missing = log.metadata["map_missing"]
    assert "maps/DR_CHN_Merging_ZS.osm" in missing and str(tmp_path) in missing
    assert log.road is None
    quiet = _no_warning(lambda: read_interaction(tracks, with_road=False))
    assert "map_missing" not in quiet.metadata
