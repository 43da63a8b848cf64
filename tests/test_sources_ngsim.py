"""NGSIM trajectories: CSVs written here from the published column list, the front bumper in
feet -> box centre in metres (hand-computed), heading from motion, duplicate and jump reports,
replay, checkers, errors and a fuzz test."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _datasets import Scene, check_envs, expert_replay_errors, scene
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive.errors import EmdpError, LogFormatError
from emdp_drive.log_replay import load_log
from emdp_drive.sources.detect import detect_format
from emdp_drive.sources.ngsim import FEET, read_ngsim

HEADER = (
    "Vehicle_ID,Frame_ID,Total_Frames,Global_Time,Local_X,Local_Y,Global_X,Global_Y,v_length,"
    "v_Width,v_Class,v_Vel,v_Acc,Lane_ID,O_Zone,D_Zone,Int_ID,Section_ID,Direction,Movement,"
    "Preceding,Following,Space_Headway,Time_Headway,Location"
)


def _cell(value) -> str:
    return value if isinstance(value, str) else repr(float(value))


def row(vehicle, frame, x_ft, y_ft, length_ft, width_ft, speed_fts) -> str:
    cells = [
        str(vehicle), str(frame), "500", str(1118846980200 + 100 * frame), _cell(x_ft),
        _cell(y_ft), "6042000.0", "2133000.0", _cell(length_ft), _cell(width_ft),
        "2", _cell(speed_fts), "0.0", "3", "", "", "", "", "", "", "0", "0", "0.0", "0.0",
        "us-101",
    ]  # fmt: skip
    return ",".join(cells)


def ngsim_rows(truth: Scene) -> list[str]:
    """The vehicles' front centres in feet (NGSIM has no heading: the box axis is the motion)."""
    rows = []
    motion = np.arctan2(truth.vy, truth.vx)
    for t, n in zip(*np.nonzero(truth.valid), strict=True):
        front_x = truth.x[t, n] + truth.length[n] / 2 * np.cos(motion[t, n])
        front_y = truth.y[t, n] + truth.length[n] / 2 * np.sin(motion[t, n])
        rows.append(
            row(truth.ids[n], t + 1, front_x / FEET, front_y / FEET, truth.length[n] / FEET,
                truth.width[n] / FEET, truth.speed[t, n] / FEET)
        )  # fmt: skip
    return rows


def write(folder: Path, lines: list[str], name: str = "trajectories-0750am-0805am.csv") -> Path:
    path = folder / name
    path.write_text("\n".join([HEADER, *lines]) + "\n")
    return path


@pytest.fixture(scope="module")
def truth() -> Scene:
    return scene(num_steps=60, heading0=np.pi / 2)  # travel along +Local_Y


@pytest.fixture
def trajectories(tmp_path, truth) -> Path:
    return write(tmp_path, ngsim_rows(truth))


def test_front_bumper_in_feet_becomes_the_centre_in_metres(tmp_path):
    # hand-computed: front (12 ft, 100 ft), 15 ft long, driving along +Local_Y at 30 ft/s:
    # heading pi/2, centre (12, 100 - 7.5) ft = (3.6576, 28.194) m, speed 9.144 m/s
    lines = [row(1, 10, 12.0, 100.0, 15.0, 6.0, 30.0), row(1, 11, 12.0, 103.0, 15.0, 6.0, 30.0)]
    log = read_ngsim(write(tmp_path, lines))
    assert log.heading[0, 0] == pytest.approx(np.pi / 2)
    assert log.x[0, 0] == pytest.approx(3.6576) and log.y[0, 0] == pytest.approx(28.194)
    assert log.speed[0, 0] == pytest.approx(9.144)
    assert log.length[0, 0] == pytest.approx(4.572) and log.width[0, 0] == pytest.approx(1.8288)
    assert log.t0 == pytest.approx(1.0) and log.metadata["location"] == "us-101"
    assert log.metadata["global_time0"] == 1118846980200 + 1000


def test_scene_round_trip(trajectories, truth):
    log = read_ngsim(trajectories)
    assert detect_format(trajectories) == "ngsim"
    assert list(log.ids) == ["101", "7", "55", "9"]
    np.testing.assert_array_equal(log.valid, truth.valid)
    v = truth.valid
    # the heading is the front point's direction of motion, which on a turning car differs
    # from the centre's (by about the steering angle, <= 0.03 rad here, minus the slip angle)
    motion = np.arctan2(truth.vy, truth.vx)
    error = np.abs((log.heading - motion + np.pi) % (2 * np.pi) - np.pi)
    assert error[:, 0].max() < 0.015
    assert error[:, 1].max() < 1e-6 and error[:, 2][v[:, 2]].max() < 1e-6  # straight: exact
    assert error[:, 3].max() == pytest.approx(0.01, abs=1e-6)  # its velocity is 0.01 rad off
    np.testing.assert_allclose(log.x[v], truth.x[v], atol=0.04)
    np.testing.assert_allclose(log.y[v], truth.y[v], atol=0.04)
    np.testing.assert_allclose(log.speed[v], truth.speed[v], rtol=1e-6)
    assert log.metadata["duplicate_rows"]["count"] == 0 and log.metadata["jumps"] == {}


def test_duplicates_are_dropped_and_reported_and_jumps_counted(tmp_path, truth):
    lines = ngsim_rows(truth)
    lines.insert(5, lines[4])  # the known repeated row (file line 7 repeats line 6)
    at = next(i for i, line in enumerate(lines) if line.startswith("101,20,"))
    jumped = lines[at].split(",")
    jumped[4] = repr(float(jumped[4]) + 20.0)  # one frame 6 m off: a jump there and back
    lines[at] = ",".join(jumped)
    path = write(tmp_path, lines)
    log = read_ngsim(path)
    assert log.metadata["duplicate_rows"] == {"count": 1, "lines": [7]}
    assert log.metadata["jumps"] == {"101": 2}
    np.testing.assert_array_equal(log.valid, truth.valid)
    with pytest.raises(LogFormatError, match=r"csv:7.*repeats frame"):
        read_ngsim(path, duplicates="error")


def test_original_text_files_without_header(tmp_path, trajectories, truth):
    import gzip

    # the original .txt: 18 whitespace-separated columns (HEADERLESS_COLUMNS), no header
    rows = [line.split(",") for line in ngsim_rows(truth)]
    text = "\n".join(headerless(ngsim_rows(truth)))
    path = tmp_path / "trajectories-0750am-0805am.txt"
    path.write_text(text + "\n")
    assert detect_format(path) == "ngsim"
    log, reference = read_ngsim(path), read_ngsim(trajectories)
    np.testing.assert_array_equal(log.valid, reference.valid)
    np.testing.assert_allclose(log.x[log.valid], reference.x[log.valid])
    np.testing.assert_allclose(log.heading[log.valid], reference.heading[log.valid])
    packed = tmp_path / "packed.txt.gz"
    packed.write_bytes(gzip.compress(path.read_bytes()))
    np.testing.assert_allclose(read_ngsim(packed).y, log.y)
    path.write_text(text.replace(rows[3][4], "x", 1) + "\n")
    with pytest.raises(LogFormatError, match=r"trajectories-0750am-0805am\.txt: not an NGSIM"):
        read_ngsim(path)


def test_expert_replay_and_load_by_path(trajectories):
    errors = expert_replay_errors(load_log(trajectories), ego="101")
    assert len(errors) == 59 and errors.mean() < 0.01


def test_env_checkers(trajectories):
    check_envs(read_ngsim(trajectories))


def test_frame_window(trajectories):
    log = read_ngsim(trajectories, frames=(11, 31))
    assert log.num_steps == 20 and log.metadata["first_frame"] == 11


@pytest.mark.parametrize(
    "line, needle",
    [
        (row(8, 1, "nan", 1.0, 15, 6, 30), r"field 'local_x'.*non-finite"),
        (row(8, 1, 1.0, 1.0, 0, 6, 30), r"field 'v_length'.*must be > 0"),
        (row(8, 1.5, 1.0, 1.0, 15, 6, 30), "must be integers"),
        (row(8, 1, "12ft", 1.0, 15, 6, 30), r"csv:\d+, field 'Local_X': '12ft' is not a number"),
    ],
)
def test_malformed_rows_name_the_line_and_column(tmp_path, truth, line, needle):
    path = write(tmp_path, [*ngsim_rows(truth)[:10], line])
    with pytest.raises(LogFormatError, match=needle) as info:
        read_ngsim(path)
    assert str(path) in str(info.value)


def headerless(lines: list[str]) -> list[str]:
    """CSV rows in the original .txt layout (18 whitespace-separated columns)."""
    rows = [line.split(",") for line in lines]
    return ["  ".join([*r[:14], "0", "0", "0.00", "0.00"]) for r in rows]


_LINES = [HEADER, *ngsim_rows(scene(num_steps=6, heading0=1.5))]
_TEXT_LINES = headerless(_LINES[1:])
_GARBAGE = st.sampled_from(["", "x", "nan", "-inf", "1e400", "-1", "0", '"', " 2 ", "1.5", "\x00"])


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_fuzz_ngsim_reader_loads_or_raises_emdp_errors(tmp_path, data):
    lines = list(_LINES) if data.draw(st.booleans()) else list(_TEXT_LINES)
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
    path = tmp_path / "trajectories.csv"
    path.write_bytes("\n".join(lines).encode("utf-8", "surrogateescape"))
    try:
        log = read_ngsim(path)
    except EmdpError as exc:
        assert str(path) in str(exc)
        return
    log.validate()
