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
from emdp_drive.limits import Limits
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

    def crash(values, target):
        Path(target).write_text("half a file")
        raise RuntimeError("disk full")

    monkeypatch.setattr(tabular, "_write_csv", crash)
    with pytest.raises(RuntimeError):
        write_table(log, path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv", "log.csv.json"]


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


# -- hostile input (issue 15) -------------------------------------------------------------------


def test_a_few_rows_with_absurd_times_are_refused_before_the_grid_is_allocated(tmp_path):
    """8 KB of CSV, 200 ids, times 0 and 999999.9 s: before, a [1e7, 200] grid (MemoryError,
    14.9 GiB); now a LogFormatError naming the time column and the limit."""
    rows = [f"0.0,v{i},0,0,0,1,4,2\n" for i in range(200)]
    rows += [f"{t},v{i},0,0,0,1,4,2\n" for i in range(3) for t in (0.1, 999999.9)]
    path = _table(tmp_path, HEADER + "".join(rows), "wide.csv")
    assert path.stat().st_size < 10_000
    _expect(path, r"field 't/id'", r"Limits\.max_cells=")


def test_a_header_num_steps_far_beyond_the_data_is_refused(tmp_path):
    """15 rows with header ``num_steps: 9999999``: before, 3.6 GB and 8 s; now an error naming
    the header field."""
    header = '# emdp_drive: {"dt": 0.1, "t0": 0.0, "num_steps": 9999999}\n'
    rows = [f"{0.1 * (k // 5)!r},v{k % 5},0,0,0,1,4,2\n" for k in range(15)]
    path = _table(tmp_path, header + HEADER + "".join(rows), "steps.csv")
    _expect(path, r"emdp_drive header", r"num_steps=9999999 ", r"max_cells_per_record")


def test_sparse_limits_can_be_raised_for_a_real_log(tmp_path):
    rows = ["0.0,a,0,0,0,1,4,2\n", "0.1,a,0,0,0,1,4,2\n", "30000.0,a,0,0,0,1,4,2\n"]
    path = _table(tmp_path, HEADER + "".join(rows), "sparse.csv")
    assert read_table(path).num_steps == 300_001  # under dense_cells: fine
    with pytest.raises(LogFormatError, match="max_cells_per_record"):
        read_table(path, limits=Limits(dense_cells=1000))
    log = read_table(path, limits=Limits(dense_cells=1000, max_cells_per_record=10**6))
    assert log.valid.sum() == 3


def test_grid_error_prints_plain_numbers(tmp_path):
    path = _table(tmp_path, HEADER + "0.0,a,0,0,0,1,4,2\n0.1,a,0,0,0,1,4,2\n0.25,a,0,0,0,1,4,2\n")
    message = _expect(path, r"t=0\.25 s")
    assert "np.float64" not in message


def test_value_limits_are_shared_and_overridable(tmp_path):
    path = _table(tmp_path, HEADER + "0,a,2e7,0,0,1,4,2\n0.1,a,2e7,0,0,1,4,2\n")
    assert read_table(path).x[0, 0] == 2e7
    with pytest.raises(LogFormatError, match=r"field 'x'.*beyond ±1e\+06"):
        read_table(path, limits=Limits(max_abs_position=1e6))
    # a limit raised above the default holds through DrivingLog.create as well
    far = _table(tmp_path, HEADER + "0,a,2e8,0,0,1,4,2\n0.1,a,2e8,0,0,1,4,2\n", "far.csv")
    _expect(far, r"field 'x'")
    assert read_table(far, limits=Limits(max_abs_position=1e9)).x[0, 0] == 2e8


def _ids_log(ids: list[str]) -> DrivingLog:
    n = len(ids)
    return DrivingLog.create(
        x=np.zeros((3, n)), y=np.arange(n) * 4.0 + np.zeros((3, n)), heading=np.zeros((3, n)),
        speed=np.ones((3, n)), length=np.full(n, 4.0), width=np.full(n, 2.0),
        valid=np.ones((3, n), bool), ids=ids, dt=0.1,
    )  # fmt: skip


@pytest.mark.parametrize(
    "ids, problem",
    [
        ([" a", "a"], "whitespace"),
        (["a", ""], "empty"),
        (["a\rb", "b"], "carriage return"),
        (["a\n", "b"], "whitespace"),
        (["\udc80", "b"], "UTF-8"),
    ],
)
def test_write_table_refuses_ids_the_csv_cannot_give_back(tmp_path, ids, problem):
    """Before: the CSV was written and read_table refused it (or merged ' a' and 'a')."""
    path = tmp_path / "ids.csv"
    with pytest.raises(ConfigError, match=problem):
        write_table(_ids_log(ids), path)
    assert list(tmp_path.iterdir()) == []  # nothing written, no temp file


@pytest.mark.parametrize("ids", [[" a", "a"], ["a", ""], ["a\r", "b\n"], ["a,b", 'q"uote']])
def test_parquet_keeps_any_utf8_id_exactly(tmp_path, ids):
    log = _ids_log(ids)
    back = read_table(write_table(log, tmp_path / "ids.parquet"))
    assert list(back.ids) == ids


@settings(
    max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(ids=st.lists(st.text(max_size=6), min_size=1, max_size=4, unique=True))
def test_csv_round_trip_is_exact_or_refused_at_write_time(tmp_path, ids):
    path = tmp_path / "ids.csv"
    path.unlink(missing_ok=True)
    try:
        log = _ids_log(ids)
    except LogFormatError:
        return  # not a valid log in the first place
    try:
        write_table(log, path)
    except ConfigError:
        assert not path.exists()
        return
    assert list(read_table(path).ids) == ids


def test_parquet_is_written_with_page_checksums(tmp_path):
    import pyarrow.parquet as pq

    path = write_table(_real_logs.sumo_log("onramp"), tmp_path / "log.parquet")
    column = pq.ParquetFile(path).metadata.row_group(0).column(2)
    assert column.path_in_schema == "x"
    raw = path.read_bytes()
    # flip bytes in the x column's data pages: before, values off by up to hundreds of metres
    start = column.data_page_offset
    damaged = bytearray(raw)
    for offset in range(start + 40, start + 40 + 200):
        damaged[offset] ^= 0x5A
    bad = tmp_path / "damaged.parquet"
    bad.write_bytes(bytes(damaged))
    with pytest.raises(LogFormatError, match=r"damaged\.parquet"):
        read_table(bad)


def test_every_single_byte_flip_of_our_parquet_raises_or_loads_the_same_data(tmp_path):
    """No silent corruption: page checksums cover the data, a digest in the header covers the
    footer's header (before: 702 of 5826 random mutants loaded with wrong data)."""
    log = _ids_log(["a", "b", "c"])
    path = write_table(log, tmp_path / "log.parquet")
    raw = path.read_bytes()
    mutant = tmp_path / "mutant.parquet"
    loaded = 0
    for position in range(0, len(raw), 2):
        damaged = bytearray(raw)
        damaged[position] ^= 0x10
        mutant.write_bytes(bytes(damaged))
        try:
            back = read_table(mutant)
        except LogFormatError:
            continue
        loaded += 1
        assert list(back.ids) == list(log.ids)
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(back, name), getattr(log, name))
    assert loaded < len(raw) // 4


def test_edited_parquet_with_a_stale_digest_is_refused(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = write_table(_ids_log(["a", "b"]), tmp_path / "log.parquet")
    table = pq.read_table(path)
    x = pa.array(np.asarray(table.column("x")) + 1.0)
    edited = table.set_column(table.column_names.index("x"), "x", x)
    pq.write_table(edited, tmp_path / "edited.parquet")  # keeps the schema metadata
    with pytest.raises(LogFormatError, match="digest"):
        read_table(tmp_path / "edited.parquet")


def test_written_csv_reads_in_pandas_with_defaults_and_round_trips(tmp_path):
    """Before: the first line ``# emdp_drive: {json}`` gave pandas 53 garbage columns."""
    import pandas as pd

    log = _real_logs.sumo_log("onramp")
    path = write_table(log, tmp_path / "log.csv")
    frame = pd.read_csv(path)
    assert list(frame.columns) == list(COLUMNS)
    assert len(frame) == int(log.valid.sum())
    np.testing.assert_array_equal(frame["x"].to_numpy(), log.x[log.valid])
    assert tabular.csv_sidecar(path).name == "log.csv.json"
    _assert_same_log(log, read_table(path))


def test_csv_with_the_old_comment_header_still_reads(tmp_path):
    log = _real_logs.sumo_log("onramp")
    path = write_table(log, tmp_path / "log.csv")
    sidecar = tabular.csv_sidecar(path)
    old = tmp_path / "old.csv"
    old.write_text(
        f"# emdp_drive: {sidecar.read_text().replace(chr(10), ' ')}\n" + path.read_text()
    )
    _assert_same_log(log, read_table(old))
    sidecar.unlink()  # without its metadata the CSV is a foreign table: the grid is inferred
    bare = read_table(path)
    assert bare.num_vehicles == log.num_vehicles and bare.metadata != log.metadata


# -- agent types --------------------------------------------------------------------------------


def _typed_log() -> DrivingLog:
    log = _ids_log(["car", "walker", "bike", "cone"])
    import dataclasses

    kinds = np.array(["vehicle", "pedestrian", "cyclist", "other"])
    return dataclasses.replace(log, agent_type=kinds)


@pytest.mark.parametrize("suffix", [".csv", ".csv.gz", ".parquet"])
def test_agent_types_survive_write_and_read(tmp_path, suffix):
    """Before: ``convert`` to a table dropped them, every road user read back as a vehicle."""
    log = _typed_log()
    back = read_table(write_table(log, tmp_path / f"log{suffix}"))
    _assert_same_log(log, back)
    assert list(back.agent_type) == ["vehicle", "pedestrian", "cyclist", "other"]


def test_agent_type_is_a_column_only_when_needed(tmp_path):
    import pyarrow.parquet as pq

    typed = write_table(_typed_log(), tmp_path / "typed.parquet")
    table = pq.read_table(typed)
    assert table.column_names == [*COLUMNS, "agent_type"]
    assert table.column("agent_type").to_pylist()[:4] == [
        "vehicle",
        "pedestrian",
        "cyclist",
        "other",
    ]
    plain = write_table(_ids_log(["a", "b"]), tmp_path / "plain.csv")
    assert plain.read_text().splitlines()[0] == ",".join(COLUMNS)  # the old layout
    assert list(read_table(plain).agent_type) == ["vehicle", "vehicle"]


def test_a_foreign_table_with_agent_types_reads_them(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = {"t": [0.0, 0.0, 0.1, 0.1], "id": ["a", "p", "a", "p"], "x": [0.0, 5, 1, 5]}
    rows.update(y=[0.0] * 4, heading=[0.0] * 4, speed=[1.0] * 4, length=[4.0] * 4)
    rows.update(width=[2.0] * 4, agent_type=["vehicle", "pedestrian"] * 2)
    pq.write_table(pa.table(rows), tmp_path / "foreign.parquet")  # no emdp_drive header
    assert list(read_table(tmp_path / "foreign.parquet").agent_type) == ["vehicle", "pedestrian"]


@pytest.mark.parametrize(
    "second, needle",
    [("truck", r"line 3.*'truck' is not an agent type"), ("cyclist", r"line 5.*differs")],
)
def test_bad_agent_types_name_the_line(tmp_path, second, needle):
    text = HEADER.rstrip("\n") + ",agent_type\n"
    text += f"0,a,0,0,0,1,4,2,vehicle\n0,b,0,4,0,1,4,2,{second}\n"
    text += "0.1,a,0,0,0,1,4,2,vehicle\n0.1,b,0,4,0,1,4,2,pedestrian\n"
    path = tmp_path / "typed.csv"
    path.write_text(text)
    with pytest.raises(LogFormatError, match=needle):
        read_table(path)
