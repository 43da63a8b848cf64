"""highD / levelX recordings: tracks and meta CSVs written here from the format documents, the
highD image-axes box corner -> right-handed centre (hand-computed), lanes from markings,
resampling only when asked, replay, checkers, errors and a fuzz test."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _datasets import Scene, check_envs, expert_replay_errors, scene
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive.errors import EmdpError, LogFormatError
from emdp_drive.log_replay import load_log
from emdp_drive.sources.detect import detect_format, scenario_files
from emdp_drive.sources.levelx import read_levelx

TRACKS = (
    "frame,id,x,y,width,height,xVelocity,yVelocity,xAcceleration,yAcceleration,"
    "frontSightDistance,backSightDistance,dhw,thw,ttc,precedingXVelocity,precedingId,followingId,"
    "leftPrecedingId,leftAlongsideId,leftFollowingId,rightPrecedingId,rightAlongsideId,"
    "rightFollowingId,laneId"
)
TRACKS_META = (
    "id,width,height,initialFrame,finalFrame,numFrames,class,drivingDirection,traveledDistance,"
    "minXVelocity,maxXVelocity,meanXVelocity,minDHW,minTHW,minTTC,numLaneChanges"
)
RECORDING_META = (
    "id,frameRate,locationId,speedLimit,month,weekDay,startTime,duration,totalDrivenDistance,"
    "totalDrivenTime,numVehicles,numCars,numTrucks,upperLaneMarkings,lowerLaneMarkings"
)


def num(value) -> str:
    return repr(float(value))


def highd_rows(truth: Scene, first_frame: int = 1) -> list[str]:
    """Rows in highD's convention: box upper-left corner in image axes (y down), extents."""
    rows = []
    for t, n in zip(*np.nonzero(truth.valid), strict=True):
        length, width = truth.length[n], truth.width[n]
        corner_x = truth.x[t, n] - length / 2
        corner_y = -truth.y[t, n] - width / 2  # image y points down
        cells = [
            str(t + first_frame), str(truth.ids[n]), num(corner_x), num(corner_y), num(length),
            num(width), num(truth.vx[t, n]), num(-truth.vy[t, n]), "0", "0",
            "100", "100", "0", "0", "0", "0", "0", "0", "0", "0", "0", "0", "0", "0", "2",
        ]  # fmt: skip
        rows.append(",".join(cells))
    return rows


def write_recording(folder: Path, truth: Scene, rate: float = 25.0) -> Path:
    tracks = folder / "01_tracks.csv"
    tracks.write_text("\n".join([TRACKS, *highd_rows(truth)]) + "\n")
    classes = ("Car", "Truck", "Car", "Car")
    meta = [
        f"{truth.ids[n]},{truth.length[n]},{truth.width[n]},1,{truth.num_steps},"
        f"{truth.num_steps},{classes[n]},{1 if n == 3 else 2},100,0,0,0,0,0,0,0"
        for n in range(4)
    ]
    (folder / "01_tracksMeta.csv").write_text("\n".join([TRACKS_META, *meta]) + "\n")
    (folder / "01_recordingMeta.csv").write_text(
        RECORDING_META
        + f"\n1,{rate:g},2,33.33,9,Tue,08:38,10,1,1,4,3,1,8.5;12.3;16.1,21.0;24.8;28.6\n"
    )
    return tracks


@pytest.fixture(scope="module")
def truth() -> Scene:
    return scene(num_steps=100, dt=0.04, heading0=0.05)


@pytest.fixture
def recording(tmp_path, truth) -> Path:
    return write_recording(tmp_path, truth)


def test_corner_in_image_axes_becomes_a_right_handed_centre(tmp_path):
    # hand-computed: corner (100, 20) with extents 4.8 x 2.0 -> centre (102.4, -21.0);
    # image velocity (30, 0.5) (drifting down the picture) -> (30, -0.5), heading -0.016665 rad
    rows = [
        "1,5,100.0,20.0,4.8,2.0,30.0,0.5" + ",0" * 17,
        "2,5,101.2,20.02,4.8,2.0,30.0,0.5" + ",0" * 17,
    ]
    path = tmp_path / "02_tracks.csv"
    path.write_text("\n".join([TRACKS, *rows]) + "\n")
    log = read_levelx(path)
    assert log.x[0, 0] == pytest.approx(102.4) and log.y[0, 0] == pytest.approx(-21.0)
    assert log.heading[0, 0] == pytest.approx(np.arctan2(-0.5, 30.0), abs=1e-7)
    assert log.heading[0, 0] == pytest.approx(-0.0166651, abs=1e-6)
    assert log.length[0, 0] == pytest.approx(4.8) and log.width[0, 0] == pytest.approx(2.0)
    assert log.speed[0, 0] == pytest.approx(np.hypot(30.0, 0.5))
    assert log.dt == pytest.approx(0.04)  # no recording meta: highD's 25 Hz
    assert log.metadata["meta_files"] == []


def test_recording_with_meta_files(recording, truth):
    log = read_levelx(recording)
    assert detect_format(recording) == "levelx"
    assert log.dt == pytest.approx(0.04) and log.t0 == pytest.approx(0.04)  # frame 1
    assert list(log.ids) == ["101", "7", "55", "9"]
    assert log.metadata["classes"]["7"] == "Truck" and log.metadata["speed_limit"] == 33.33
    np.testing.assert_array_equal(log.valid, truth.valid)
    v = truth.valid
    np.testing.assert_allclose(log.x[v], truth.x[v], atol=1e-9)
    np.testing.assert_allclose(log.y[v], truth.y[v], atol=1e-9)
    np.testing.assert_allclose(log.speed[v], truth.speed[v], rtol=1e-6)
    # highD has no heading: the direction of motion
    motion = np.arctan2(truth.vy, truth.vx)
    np.testing.assert_allclose(
        log.heading[v], ((motion + np.pi) % (2 * np.pi) - np.pi)[v], atol=1e-6
    )
    # the meta files are companions: a folder lists the tracks only
    assert [p.name for p in scenario_files(recording.parent)] == ["01_tracks.csv"]
    with pytest.raises(LogFormatError, match="pass 01_tracks.csv"):
        load_log(recording.with_name("01_tracksMeta.csv"))


def test_lanes_from_markings(recording):
    road = read_levelx(recording).road
    assert road is not None and road.num_lanes == 4
    np.testing.assert_allclose(road.width, [3.8, 3.8, 3.8, 3.8], atol=1e-6)
    np.testing.assert_allclose(road.centerline[0, :, 1], -10.4)
    assert road.centerline[0, 0, 0] > road.centerline[0, 1, 0], "upper lanes run towards -x"
    assert road.centerline[2, 0, 0] < road.centerline[2, 1, 0]
    np.testing.assert_allclose(road.speed_limit, 33.33, rtol=1e-6)


def test_resampling_only_when_asked_and_frame_windows(recording, truth):
    log = read_levelx(recording, dt=0.1)
    assert log.dt == pytest.approx(0.1) and log.num_steps == 40
    assert log.metadata["resampled_from_dt"] == pytest.approx(0.04)
    assert not log.valid[:, 2].all(), "the gap stays a gap"
    assert list(log.agent_type) == ["vehicle", "vehicle", "vehicle", "vehicle"]
    window = read_levelx(recording, frames=(11, 31))
    assert window.num_steps == 20 and window.metadata["first_frame"] == 11
    np.testing.assert_allclose(window.x[0, 0], truth.x[10, 0])


def test_expert_replay_at_25_hz_and_load_by_path(recording):
    errors = expert_replay_errors(load_log(recording), ego="101")
    assert len(errors) == 99 and errors.mean() < 0.01


def test_env_checkers(recording):
    check_envs(read_levelx(recording))


def test_ind_style_centre_and_degrees(tmp_path):
    header = (
        "recordingId,trackId,frame,trackLifetime,xCenter,yCenter,heading,width,length,"
        "xVelocity,yVelocity"
    )
    rows = ["7,0,0,0,10.0,-3.0,90.0,1.8,4.5,0.0,5.0", "7,0,1,1,10.0,-2.8,90.0,1.8,4.5,0.0,5.0"]
    path = tmp_path / "07_tracks.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    (tmp_path / "07_tracksMeta.csv").write_text(
        "recordingId,trackId,initialFrame,finalFrame,numFrames,width,length,class\n"
        "7,0,0,1,2,1.8,4.5,bicycle\n"
    )
    log = read_levelx(path)
    assert log.metadata["source"] == "levelx" and log.heading[0, 0] == pytest.approx(np.pi / 2)
    assert log.x[1, 0] == pytest.approx(10.0) and log.y[1, 0] == pytest.approx(-2.8)
    assert list(log.agent_type) == ["cyclist"]


@pytest.mark.parametrize(
    "row, needle",
    [
        ("5,7,1.0,2.0,4,2,30,0" + ",0" * 17, "track 7 appears twice in frame 5"),
        ("5,8,1.0,2.0,-4,2,30,0" + ",0" * 17, "field 'width'.*must be > 0"),
        ("5,8,1.0,x,4,2,30,0" + ",0" * 17, r"_tracks\.csv:\d+, field 'y': 'x' is not a number"),
        ("5.5,8,1.0,2.0,4,2,30,0" + ",0" * 17, "must be integers"),
    ],
)
def test_malformed_rows_name_the_line_and_column(tmp_path, truth, row, needle):
    path = tmp_path / "03_tracks.csv"
    path.write_text("\n".join([TRACKS, *highd_rows(truth)[:40], row]) + "\n")
    with pytest.raises(LogFormatError, match=needle) as info:
        read_levelx(path)
    assert str(path) in str(info.value)


_LINES = [TRACKS, *highd_rows(scene(num_steps=6, dt=0.04))]
_GARBAGE = st.sampled_from(["", "x", "nan", "-inf", "1e400", "-1", "0", '"', " 2 ", "1.5", "\x00"])


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_fuzz_levelx_reader_loads_or_raises_emdp_errors(tmp_path, data):
    lines = list(_LINES)
    meta = RECORDING_META + "\n1,25,2,33.33,9,Tue,08:38,10,1,1,4,3,1,8.5;12.3;16.1,21.0;24.8\n"
    for _ in range(data.draw(st.integers(1, 3))):
        index = data.draw(st.integers(0, len(lines) - 1))
        kind = data.draw(st.sampled_from(["cut", "duplicate", "delete", "field", "meta"]))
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
        else:
            fields = meta.split(",")
            fields[data.draw(st.integers(0, len(fields) - 1))] = data.draw(_GARBAGE)
            meta = ",".join(fields)
    path = tmp_path / "09_tracks.csv"
    path.write_text("\n".join(lines))
    (tmp_path / "09_recordingMeta.csv").write_text(meta)
    try:
        log = read_levelx(path)
    except EmdpError as exc:
        assert "09_" in str(exc)
        return
    log.validate()
