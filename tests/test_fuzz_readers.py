"""Mutation fuzzing of every reader (issue 15): valid files of each supported format -- .npz,
CSV (plain and gzip), Parquet, SUMO FCD (plain and gzip), vType route files, scenario suites --
damaged byte-wise and field-wise; only :class:`EmdpError` subclasses may escape, and a file that
still loads holds a valid log (finite, within the limits).

Each test draws a few tens of examples (CI derandomizes Hypothesis, see ``conftest.py``) and runs
in about a second; a longer local run: ``pytest tests/test_fuzz_readers.py
--hypothesis-seed=random`` with ``FUZZ_EXAMPLES=2000`` in the environment.
"""

from __future__ import annotations

import gzip
import io
import os
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
from _logs import straight_log
from emdp_drive.evaluation import load_suite
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive.errors import EmdpError
from emdp_drive.log_replay import DrivingLog, load_log
from emdp_drive.road import RoadGeometry
from emdp_drive.sources.sumo import read_fcd, read_vtypes
from emdp_drive.sources.tabular import read_table, write_table

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "40"))
FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
FIELDS = ("x", "y", "heading", "speed", "length", "width")


def _sample_log() -> DrivingLog:
    log = straight_log(num_steps=8, num_vehicles=3)
    road = RoadGeometry(
        centerline=np.array([[[0.0, 0.0], [100.0, 0.0]], [[0.0, 4.0], [100.0, 4.0]]]),
        point_valid=np.ones((2, 2), bool),
        width=[3.5, 3.5],
        lane_ids=["l0", "l1"],
    )
    valid = log.valid.copy()
    valid[:2, 2] = False  # a gap, so masks matter
    return DrivingLog.create(
        **{name: getattr(log, name) for name in FIELDS}, valid=valid, ids=log.ids,
        dt=log.dt, t0=3.0, ego=1, metadata={"source": "fuzz"}, road=road,
    )  # fmt: skip


SAMPLE = _sample_log()


def _check_loaded(log: DrivingLog) -> None:
    for name in FIELDS:
        assert np.all(np.isfinite(getattr(log, name)))
    log.validate()


def _load_or_refuse(reader, path: Path) -> None:
    try:
        log = reader(path)
    except EmdpError:
        return
    _check_loaded(log)


@st.composite
def byte_mutants(draw, raw: bytes) -> bytes:
    """``raw`` with a few bytes replaced, inserted or deleted, and maybe cut short."""
    data = bytearray(raw)
    for _ in range(draw(st.integers(1, 6))):
        if not data:
            break
        position = draw(st.integers(0, len(data) - 1))
        kind = draw(st.sampled_from(["set", "set", "flip", "insert", "delete"]))
        if kind == "set":
            data[position] = draw(st.integers(0, 255))
        elif kind == "flip":
            data[position] ^= 1 << draw(st.integers(0, 7))
        elif kind == "insert":
            data[position:position] = draw(st.binary(min_size=1, max_size=8))
        else:
            del data[position : position + draw(st.integers(1, 16))]
    if draw(st.booleans()) and draw(st.booleans()):
        data = data[: draw(st.integers(0, len(data)))]
    return bytes(data)


# -- .npz ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def npz_bytes(tmp_path_factory) -> bytes:
    return SAMPLE.save(tmp_path_factory.mktemp("npz") / "log.npz").read_bytes()


@FUZZ
@given(data=st.data())
def test_npz_bytes(tmp_path, npz_bytes, data):
    path = tmp_path / "fuzz.npz"
    path.write_bytes(data.draw(byte_mutants(npz_bytes)))
    _load_or_refuse(load_log, path)


_ODD_ARRAYS = st.sampled_from(
    [
        np.array("x"), np.array(b"\xff\xfe"), np.float64(np.nan), np.float64(1e300),
        np.int64(-(2**63)), np.array(2**64 - 1, np.uint64), np.zeros((0,)), np.zeros((8, 3, 1)),
        np.ones((8, 3), bool), np.full((8, 3), np.inf), np.full((8, 3), 1e30, np.float32),
        np.zeros((8, 2)), np.array(["a", "a", "b"]), np.array(["a"] * 2), np.array([1, 2, 3]),
        np.array('{"a": ' * 50), np.zeros((2, 2), complex), np.zeros((8, 3), "datetime64[s]"),
    ]
)  # fmt: skip


@FUZZ
@given(data=st.data())
def test_npz_fields(tmp_path, data):
    with np.load(SAMPLE.save(tmp_path / "base.npz")) as npz:
        members = {key: npz[key] for key in npz.files}
    for _ in range(data.draw(st.integers(1, 3))):
        key = data.draw(st.sampled_from(sorted(members)))
        if data.draw(st.booleans()):
            members[key] = data.draw(_ODD_ARRAYS)
        else:
            del members[key]
    path = tmp_path / "fuzz.npz"
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as zf:
        for key, value in members.items():
            member = io.BytesIO()
            np.lib.format.write_array(member, np.asanyarray(value), allow_pickle=False)
            zf.writestr(f"{key}.npy", member.getvalue())
    path.write_bytes(buffer.getvalue())
    _load_or_refuse(load_log, path)


# -- CSV and Parquet ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def table_files(tmp_path_factory) -> dict[str, bytes]:
    folder = tmp_path_factory.mktemp("tables")
    csv_bytes = write_table(SAMPLE, folder / "log.csv").read_bytes()
    return {
        "csv": csv_bytes,
        "csv.gz": gzip.compress(csv_bytes, mtime=0),
        "parquet": write_table(SAMPLE, folder / "log.parquet").read_bytes(),
    }


@FUZZ
@given(data=st.data(), suffix=st.sampled_from(["csv", "csv.gz", "parquet"]))
def test_table_bytes(tmp_path, table_files, data, suffix):
    path = tmp_path / f"fuzz.{suffix}"
    path.write_bytes(data.draw(byte_mutants(table_files[suffix])))
    try:
        log = read_table(path)
    except EmdpError:
        return
    _check_loaded(log)
    if suffix == "parquet":  # checksums and digest: what loads is what was written
        assert list(log.ids) == list(SAMPLE.ids)
        for name in (*FIELDS, "valid"):
            np.testing.assert_array_equal(getattr(log, name), getattr(SAMPLE, name))


_CELLS = st.sampled_from(
    ["", "nan", "inf", "-1e400", "1e300", "1e9", "-0", "0x10", "1_0", '"', "\x00", "é", " ",
     "9" * 400, "1e-320", "a" * 2000, "0.05", "1e8"]
)  # fmt: skip


_HEADER_VALUES = st.sampled_from(
    ["1e300", "-1", "0", "1e-300", "NaN", "9999999", "1e12", "null", '"a"', "[]", "0.1"]
)


@FUZZ
@given(data=st.data())
def test_csv_fields(tmp_path, table_files, data):
    lines = table_files["csv"].decode().splitlines(keepends=True)
    for _ in range(data.draw(st.integers(1, 4))):
        index = data.draw(st.integers(0, len(lines) - 1))
        if index == 0:  # the emdp_drive header: change one JSON value
            key = data.draw(st.sampled_from(["dt", "t0", "num_steps", "ego"]))
            value = data.draw(_HEADER_VALUES)
            lines[0] = re.sub(rf'"{key}": [^,}}]+', f'"{key}": {value}', lines[0], count=1)
            continue
        cells = lines[index].rstrip("\n").split(",")
        cells[data.draw(st.integers(0, len(cells) - 1))] = data.draw(_CELLS)
        lines[index] = ",".join(cells) + "\n"
    path = tmp_path / "fuzz.csv"
    path.write_text("".join(lines), encoding="utf-8")
    _load_or_refuse(read_table, path)


# -- SUMO FCD and vTypes -----------------------------------------------------------------------


def _fcd_text() -> str:
    lines = ['<?xml version="1.0" encoding="UTF-8"?>\n<fcd-export>\n']
    for step in range(6):
        lines.append(f'  <timestep time="{step * 0.1:.2f}">\n')
        for index, vehicle in enumerate(("ego", "a", "b")):
            if vehicle == "b" and step < 2:
                continue
            lines.append(
                f'    <vehicle id="{vehicle}" x="{10.0 * index + step:.2f}" y="{4.0 * index:.2f}" '
                f'angle="90.00" type="car" speed="10.00" pos="1.0" lane="e0_{index}" '
                'slope="0.00"/>\n'
            )
        lines.append("  </timestep>\n")
    lines.append("</fcd-export>\n")
    return "".join(lines)


FCD = _fcd_text()
ROUTES = (
    '<routes>\n  <vType id="car" length="4.5" width="1.8" vClass="passenger"/>\n'
    '  <vType id="truck" vClass="truck"/>\n</routes>\n'
)


@FUZZ
@given(data=st.data(), compressed=st.booleans())
def test_fcd_bytes(tmp_path, data, compressed):
    raw = FCD.encode()
    if compressed:
        raw = gzip.compress(raw, mtime=0)
    path = tmp_path / ("fuzz.xml.gz" if compressed else "fuzz.xml")
    path.write_bytes(data.draw(byte_mutants(raw)))
    _load_or_refuse(read_fcd, path)


_ATTRIBUTES = st.sampled_from(
    ["", "nan", "-inf", "1e400", "1e300", "abc", "1e8", "-1e9", "1e-300", "0", "&amp;", "é",
     "9" * 50, "x" * 5000]
)  # fmt: skip


@FUZZ
@given(data=st.data())
def test_fcd_and_vtype_fields(tmp_path, data):
    texts = {"fcd": FCD, "routes": ROUTES}
    for _ in range(data.draw(st.integers(1, 4))):
        which = data.draw(st.sampled_from(["fcd", "fcd", "routes"]))
        matches = list(re.finditer(r'(\w+)="([^"]*)"', texts[which]))
        match = matches[data.draw(st.integers(0, len(matches) - 1))]
        value = data.draw(_ATTRIBUTES)
        texts[which] = texts[which][: match.start(2)] + value + texts[which][match.end(2) :]
    fcd, routes = tmp_path / "fcd.xml", tmp_path / "routes.rou.xml"
    fcd.write_text(texts["fcd"], encoding="utf-8")
    routes.write_text(texts["routes"], encoding="utf-8")
    try:
        read_vtypes([routes])
    except EmdpError:
        pass
    _load_or_refuse(lambda path: read_fcd(path, route_files=[routes]), fcd)


# -- scenario suites ---------------------------------------------------------------------------

_SUITE = """[suite]
name = "fuzz"
[suite.thresholds]
max_ade = 1.0

[[scenario]]
name = "a"
log = "log.npz"
ego = "car1"
start = 3.2
end = 3.6
[scenario.thresholds]
min_ttc = 0.5
"""
_TOML_VALUES = st.sampled_from(
    ["nan", "inf", "-inf", "1e300", "-1", "0", "2e70", "'x'", "true", "[]", "{}", "'car9'",
     "99999999999999999999", "1979-05-27", "'../log.npz'", "'/'", "''"]
)  # fmt: skip


@FUZZ
@given(data=st.data())
def test_suite_fields(tmp_path, data):
    SAMPLE.save(tmp_path / "log.npz")
    lines = _SUITE.splitlines(keepends=True)
    for _ in range(data.draw(st.integers(1, 3))):
        index = data.draw(st.integers(0, len(lines) - 1))
        if " = " in lines[index]:
            key = lines[index].split(" = ")[0]
            lines[index] = f"{key} = {data.draw(_TOML_VALUES)}\n"
        elif data.draw(st.booleans()):
            del lines[index]
    path = tmp_path / "suite.toml"
    raw = "".join(lines).encode()
    if data.draw(st.booleans()):
        raw = data.draw(byte_mutants(raw))
    path.write_bytes(raw)
    try:
        suite = load_suite(path)
    except EmdpError:
        return
    for scenario in suite:
        scenario.sub_log().validate()
