"""Tabular logs: exact CSV / Parquet round trips of real recordings, foreign tables, one test per
malformed-table error, and a fuzz test of the CSV reader."""

from __future__ import annotations

import gzip
import re
from pathlib import Path

import _real_logs
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive.errors import ConfigError, LogFormatError
from emdp_drive.log_replay import DrivingLog
from emdp_drive.sources import tabular
from emdp_drive.sources.tabular import COLUMNS, read_table, write_table

FIELDS = ("x", "y", "heading", "speed", "length", "width", "valid")


def _assert_same_log(a: DrivingLog, b: DrivingLog) -> None:
    assert list(a.ids) == list(b.ids)
    assert a.valid.shape == b.valid.shape
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(a, name)[a.valid], getattr(b, name)[b.valid])
    np.testing.assert_array_equal(a.valid, b.valid)
    assert a.dt == b.dt and a.t0 == b.t0 and a.ego == b.ego


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip_of_a_real_sumo_log(tmp_path, suffix):
    log = _real_logs.sumo_log("onramp")
    path = write_table(log, tmp_path / f"log{suffix}")
    back = read_table(path)
    _assert_same_log(log, back)
    assert back.metadata == {**log.metadata, "table_file": path.name}
    assert back.road is None  # tables carry no lanes


@pytest.mark.filterwarnings("ignore:.*out of date:DeprecationWarning")
def test_round_trip_of_a_highway_env_log_with_a_non_decimal_step(tmp_path):
    log = _real_logs.highway_env_log("highway-v0")
    back = read_table(write_table(log, tmp_path / "hw.csv"))
    _assert_same_log(log, back)
    assert back.dt == pytest.approx(1 / 15, abs=0)


def test_write_is_atomic(tmp_path, monkeypatch):
    log = _real_logs.sumo_log("onramp")
    path = write_table(log, tmp_path / "log.csv")
    before = path.read_bytes()

    def crash(values, header, target):
        Path(target).write_text("half a file")
        raise RuntimeError("disk full")

    monkeypatch.setattr(tabular, "_write_csv", crash)
    with pytest.raises(RuntimeError):
        write_table(log, path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]


def test_foreign_csv_infers_step_and_masks_absent_rows(tmp_path):
    path = tmp_path / "foreign.csv"
    path.write_text(
        "id,t,x,y,heading,speed,length,width,lane\n"
        "7,10.0,0,0,0,1,4,2,a\n"
        "car,10.0,5,3,1.5,2,4.5,1.9,b\n"
        "7,10.2,0.2,0,0,1,4,2,a\n"
        "7,10.6,0.6,0,0,1,4,2,a\n"
        "car,10.6,5,3.6,1.5,2,4.5,1.9,b\n"
    )
    log = read_table(path, ego="car")
    assert log.dt == pytest.approx(0.2) and log.t0 == 10.0
    assert list(log.ids) == ["7", "car"]  # order of first appearance; numbers kept as text
    assert log.valid.tolist() == [[True, True], [True, False], [False, False], [True, True]]
    assert log.ids[log.ego] == "car"
    np.testing.assert_allclose(log.x[:, 0], [0.0, 0.2, 0.0, 0.6])
    with pytest.raises(ConfigError, match="not an id"):
        read_table(path, ego="nobody")


def test_gzipped_csv(tmp_path):
    log = _real_logs.sumo_log("onramp")
    plain = write_table(log, tmp_path / "log.csv")
    packed = tmp_path / "log.csv.gz"
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    _assert_same_log(log, read_table(packed))


# -- malformed tables: one test per error ---------------------------------------------------------

HEADER = ",".join(COLUMNS) + "\n"
GOOD_ROWS = ["0.0,a,0,0,0,1,4,2\n", "0.0,b,9,0,0,1,4,2\n", "0.1,a,0.1,0,0,1,4,2\n"]


def _table(tmp_path: Path, text: str, name: str = "bad.csv") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _expect(path: Path, *needles: str) -> str:
    with pytest.raises(LogFormatError) as info:
        read_table(path)
    message = str(info.value)
    assert str(path) in message
    for needle in needles:
        assert re.search(needle, message), (needle, message)
    return message


def test_good_table_reads(tmp_path):
    log = read_table(_table(tmp_path, HEADER + "".join(GOOD_ROWS)))
    assert log.valid.tolist() == [[True, True], [True, False]]


def test_error_missing_column(tmp_path):
    text = "t,id,x,y,heading,speed,length\n0,a,0,0,0,1,4\n"
    _expect(_table(tmp_path, text), r":1, field 'width'", "lacks column")


def test_error_not_a_number_names_line_and_column(tmp_path):
    rows = [*GOOD_ROWS]
    rows[1] = "0.0,b,9,zero,0,1,4,2\n"
    _expect(_table(tmp_path, HEADER + "".join(rows)), r"bad\.csv:3, field 'y'", "not a number")


def test_error_non_finite_value(tmp_path):
    rows = [*GOOD_ROWS]
    rows[2] = "0.1,a,0.1,0,inf,1,4,2\n"
    _expect(_table(tmp_path, HEADER + "".join(rows)), r":4, field 'heading'", "non-finite")


def test_error_short_row(tmp_path):
    rows = [*GOOD_ROWS]
    rows[0] = "0.0,a,0,0\n"
    _expect(_table(tmp_path, HEADER + "".join(rows)), r":2", "4 fields")


def test_error_duplicate_vehicle_and_time(tmp_path):
    text = HEADER + "".join([*GOOD_ROWS, "0.1,a,0.2,0,0,1,4,2\n"])
    _expect(_table(tmp_path, text), "field 'id'", "line 5", "appears twice", "line 4")


def test_error_time_off_the_grid(tmp_path):
    text = HEADER + "".join([*GOOD_ROWS, "0.25,a,0.2,0,0,1,4,2\n"])
    _expect(_table(tmp_path, text), "field 't'", "line 5", "not on the grid")


def test_error_non_positive_size(tmp_path):
    rows = [*GOOD_ROWS]
    rows[1] = "0.0,b,9,0,0,1,-4,2\n"
    _expect(_table(tmp_path, HEADER + "".join(rows)), "field 'length'", "line 3", "> 0")


def test_error_empty_id(tmp_path):
    rows = [*GOOD_ROWS]
    rows[1] = "0.0,,9,0,0,1,4,2\n"
    _expect(_table(tmp_path, HEADER + "".join(rows)), r":3, field 'id'", "empty")


def test_error_empty_table_and_no_header(tmp_path):
    _expect(_table(tmp_path, HEADER), "no rows")
    _expect(_table(tmp_path, "", "empty.csv"), "no header")


def test_error_bad_emdp_header(tmp_path):
    _expect(_table(tmp_path, "# emdp_drive: {dt: 1\n" + HEADER + GOOD_ROWS[0]), "not valid JSON")
    text = '# emdp_drive: {"dt": NaN}\n' + HEADER + "".join(GOOD_ROWS)
    _expect(_table(tmp_path, text, "nan.csv"), "not a finite number")


def test_error_not_utf8(tmp_path):
    path = tmp_path / "latin.csv"
    path.write_bytes((HEADER + "0.0,caf\xe9,0,0,0,1,4,2\n").encode("latin-1"))
    _expect(path, "UTF-8")


def test_error_unknown_suffix(tmp_path):
    with pytest.raises(ConfigError, match="suffix"):
        read_table(tmp_path / "log.txt")


def test_parquet_errors_name_row_and_column(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    base = {
        "t": [0.0, 0.0, 0.1],
        "id": ["a", "b", "a"],
        "x": [0.0, 9.0, 0.1],
        "y": [0.0, 0.0, 0.0],
        "heading": [0.0, 0.0, 0.0],
        "speed": [1.0, 1.0, 1.0],
        "length": [4.0, 4.0, 4.0],
        "width": [2.0, 2.0, 2.0],
    }
    good = tmp_path / "good.parquet"
    pq.write_table(pa.table(base), good)
    assert read_table(good).num_vehicles == 2
    cases = {
        "nan.parquet": ({**base, "speed": [1.0, float("nan"), 1.0]}, ["field 'speed'", "row 1"]),
        "null.parquet": ({**base, "x": [0.0, None, 0.1]}, ["field 'x'", "row 1", "null"]),
        "text.parquet": ({**base, "y": ["0", "0", "0"]}, ["field 'y'", "float64"]),
        "missing.parquet": ({k: v for k, v in base.items() if k != "t"}, ["field 't'", "missing"]),
    }
    for name, (columns, needles) in cases.items():
        path = tmp_path / name
        pq.write_table(pa.table(columns), path)
        _expect(path, *needles)
    corrupt = tmp_path / "corrupt.parquet"
    corrupt.write_bytes(good.read_bytes()[:-20])
    _expect(corrupt, "not a readable Parquet")


# -- fuzz -----------------------------------------------------------------------------------------


def _fuzz_source() -> list[str]:
    lines = ['# emdp_drive: {"dt": 0.1, "t0": 0.0}\n', HEADER]
    for step in range(4):
        for vehicle, y in (("a", 0.0), ("b", 3.5)):
            lines.append(f"{step * 0.1!r},{vehicle},{step * 1.5},{y},0.01,15.0,4.5,1.8\n")
    return lines


_LINES = _fuzz_source()
_GARBAGE = st.sampled_from(
    ["", "x", "nan", "-inf", "1e400", "1e300", "-0", "1_0", "0x1p3", '"', "3,4", " 2 ", "\x00"]
)


@st.composite
def mutated_csv(draw) -> str:
    lines = list(_LINES)
    for _ in range(draw(st.integers(1, 3))):
        index = draw(st.integers(0, len(lines) - 1))
        kind = draw(st.sampled_from(["cut", "duplicate", "delete", "field", "swap"]))
        if kind == "cut":
            text = "".join(lines)
            lines = [text[: draw(st.integers(0, len(text)))]]
        elif kind == "duplicate":
            lines.insert(index, lines[index])
        elif kind == "delete" and len(lines) > 1:
            del lines[index]
        elif kind == "swap":
            other = draw(st.integers(0, len(lines) - 1))
            lines[index], lines[other] = lines[other], lines[index]
        else:
            fields = lines[index].rstrip("\n").split(",")
            fields[draw(st.integers(0, len(fields) - 1))] = draw(_GARBAGE)
            lines[index] = ",".join(fields) + "\n"
        if not lines:
            break
    return "".join(lines)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(text=mutated_csv())
def test_fuzz_csv_reader_loads_or_raises_log_format_error(tmp_path, text):
    path = tmp_path / "fuzz.csv"
    path.write_text(text, encoding="utf-8")
    try:
        log = read_table(path)
    except LogFormatError as exc:
        assert str(path) in str(exc)
        return
    for name in ("x", "y", "heading", "speed", "length", "width"):
        assert np.all(np.isfinite(getattr(log, name)[log.valid]))
    log.validate()


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_fuzz_parquet_bytes_load_or_raise_log_format_error(tmp_path, data):
    import pyarrow as pa
    import pyarrow.parquet as pq

    source = tmp_path / "source.parquet"
    if not source.exists():
        rows = [line.rstrip("\n").split(",") for line in _LINES[2:]]
        columns = {name: [r[i] for r in rows] for i, name in enumerate(COLUMNS)}
        pq.write_table(
            pa.table({k: v if k == "id" else [float(x) for x in v] for k, v in columns.items()}),
            source,
        )
    raw = bytearray(source.read_bytes())
    for _ in range(data.draw(st.integers(1, 4))):
        position = data.draw(st.integers(0, len(raw) - 1))
        raw[position] = data.draw(st.integers(0, 255))
    path = tmp_path / "fuzz.parquet"
    path.write_bytes(bytes(raw))
    try:
        log = read_table(path)
    except LogFormatError:
        return
    for name in ("x", "y", "heading", "speed", "length", "width"):
        assert np.all(np.isfinite(getattr(log, name)[log.valid]))


def test_parquet_with_a_name_that_is_not_utf8_raises_log_format_error(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = [line.rstrip("\n").split(",") for line in _LINES[2:]]
    columns = {name: [r[i] for r in rows] for i, name in enumerate(COLUMNS)}
    table = pa.table({k: v if k == "id" else [float(x) for x in v] for k, v in columns.items()})
    table = table.append_column("zqzqzq", pa.array([0.0] * table.num_rows))
    path = tmp_path / "names.parquet"
    pq.write_table(table, path, store_schema=False)  # the names live only in the footer
    raw = path.read_bytes()
    assert b"zqzqzq" in raw  # in the schema and the column chunk's path
    path.write_bytes(raw.replace(b"zqzqzq", b"\x80qzqzq"))  # a lone continuation byte
    with pytest.raises(LogFormatError, match=r"names\.parquet: .*not valid UTF-8"):
        read_table(path)
