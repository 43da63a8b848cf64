"""Mutation fuzzing of every reader (issues 15 and 29): valid files of each supported format --
.npz (the archive's bytes and one member's inflated bytes), CSV (plain and gzip) with its sidecar,
Parquet with its ``emdp_drive`` metadata, SUMO FCD (plain and gzip), vType route files, scenario
suites, and every dataset and map reader (plain and gzip) -- damaged byte-wise and field-wise;
only :class:`EmdpError` subclasses may escape (with no NumPy repr in the message), a file that
still loads holds a valid log (finite, within the limits), and each case ends within seconds.

Each test draws a few tens of examples, always the same ones (derandomized: fixed seeds), and
runs in about a second; a longer local run with fresh examples: ``FUZZ_EXAMPLES=2000 pytest
tests/test_fuzz_readers.py``.
"""

from __future__ import annotations

import gzip
import io
import json
import os
import re
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from _logs import straight_log
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive.errors import EmdpError
from emdp_drive.evaluation import load_suite
from emdp_drive.log_replay import DrivingLog, load_log
from emdp_drive.road import RoadGeometry
from emdp_drive.sources.sumo import read_fcd, read_vtypes
from emdp_drive.sources.tabular import read_table, write_table

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "40"))
FUZZ = settings(
    max_examples=EXAMPLES,
    derandomize="FUZZ_EXAMPLES" not in os.environ,  # fixed examples unless a long run asks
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


# -- every reader, compressed members, sidecars, metadata (issue 29) ---------------------------


def _bounded(call) -> None:
    """``call()`` may load or raise an :class:`EmdpError`, within :data:`SECONDS`."""
    start = time.perf_counter()
    try:
        loaded = call()
    except EmdpError as exc:
        assert "np.float64(" not in str(exc) and "np.str_(" not in str(exc), str(exc)
    else:
        for log in loaded if isinstance(loaded, list) else [loaded]:
            if isinstance(log, DrivingLog):
                _check_loaded(log)
    assert time.perf_counter() - start < SECONDS


SECONDS = 5.0
"""Seconds one mutated file may take to load or be refused (they take milliseconds)."""


def _dataset_readers() -> dict[str, tuple[str, object]]:
    """format -> (file name, reader) for every dataset and map reader."""
    from emdp_drive.sources import argoverse, commonroad, interaction, levelx, maps, ngsim, waymo
    from emdp_drive.sources import waymo_tfrecord as wt
    from emdp_drive.sources.lanelet2 import read_lanelet2

    return {
        "waymo-json": ("scenario.json", waymo.read_waymo_json),
        "waymo-polylines": ("scenario.json", maps.read_waymo_polylines),
        "waymo-tfrecord": ("shard.tfrecord", lambda p: wt.read_waymo_tfrecord(p, with_road=False)),
        "argoverse2": (
            "scenario_a.parquet",
            lambda p: argoverse.read_argoverse(p, with_road=False),
        ),
        "av2-map": ("log_map_archive_a.json", argoverse.read_argoverse_map),
        "interaction": (
            "vehicle_tracks_000.csv",
            lambda p: interaction.read_interaction(p, with_road=False),
        ),
        "levelx": ("01_tracks.csv", lambda p: levelx.read_levelx(p, with_road=False)),
        "ngsim": ("trajectories-0750am-0805am.csv", ngsim.read_ngsim),
        "commonroad": ("cr.xml", lambda p: commonroad.read_commonroad(p, with_road=False)),
        "lanelet2": ("map.osm_xy", read_lanelet2),
    }


@pytest.fixture(scope="module")
def dataset_bytes(tmp_path_factory) -> dict[str, bytes]:
    """One small valid file per dataset reader, written by the format tests' writers from the
    published schemas (never a copy of a dataset file)."""
    pytest.importorskip("pyarrow")
    from test_sources_detect import _every_format
    from test_sources_lanelet2 import _two_lanes
    from test_sources_waymo_tfrecord import _record, _scenario, _tracks

    folder = tmp_path_factory.mktemp("datasets")
    files = dict(_every_format(folder))
    files["waymo-polylines"] = files["waymo-json"]
    files["av2-map"] = folder / "log_map_archive_a.json"
    files["waymo-tfrecord"] = folder / "shard.tfrecord"
    files["waymo-tfrecord"].write_bytes(_record(_scenario("s", _tracks(), sdc=0, lanes=[])))
    files["lanelet2"] = _two_lanes(folder / "map.osm_xy", lambda x, y: f'x="{x}" y="{y}"')
    return {kind: files[kind].read_bytes() for kind in _dataset_readers()}


@pytest.mark.parametrize("kind", sorted(_dataset_readers()))
@FUZZ
@given(data=st.data(), compressed=st.booleans())
def test_dataset_reader_bytes(tmp_path, dataset_bytes, kind, data, compressed):
    """Every dataset and map reader on byte mutants of its format, plain and gzipped (the
    readers detect gzip by content)."""
    name, reader = _dataset_readers()[kind]
    raw = dataset_bytes[kind]
    if compressed:
        raw = gzip.compress(raw, mtime=0)
    path = Path(tempfile.mkdtemp(dir=tmp_path)) / name  # a folder per example: no companions
    path.write_bytes(data.draw(byte_mutants(raw)))
    _bounded(lambda: reader(path))


def _npy(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, array, allow_pickle=False)
    return buffer.getvalue()


@FUZZ
@given(data=st.data())
def test_npz_member_bytes(tmp_path, npz_bytes, data):
    """Mutants of one member's inflated ``.npy`` bytes (header included), deflated again with a
    correct CRC, so the damage reaches NumPy's header parser and the dtype checks."""
    with zipfile.ZipFile(io.BytesIO(npz_bytes)) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    name = data.draw(st.sampled_from(sorted(members)))
    members[name] = data.draw(byte_mutants(members[name]))
    path = tmp_path / "member.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for member, raw in members.items():
            archive.writestr(member, raw)
    _bounded(lambda: load_log(path))


_JSON_VALUES = st.sampled_from(
    ["12345678901234567890123", "1e400", "-0", "0.1", '"0.1"', "true", "null", "[]", "{}",
     "1.5", "-1", '"a"', '"' + "x" * 2000 + '"', "[" * 200 + "]" * 200, "1" + "0" * 1200,
     '{"a": ' * 80 + "1" + "}" * 80]
)  # fmt: skip


def _mutated_header(data, header: dict) -> bytes:
    """The JSON of ``header`` with one to three values replaced by odd JSON, or its bytes
    mutated."""
    text = json.dumps(header)
    for _ in range(data.draw(st.integers(1, 3))):
        keys = list(re.finditer(r'"(\w+)": ', text))
        if not keys:
            break
        key = keys[data.draw(st.integers(0, len(keys) - 1))].group(1)
        text = re.sub(rf'"{key}": ("[^"]*"|[^,}}]+)', f'"{key}": ' + data.draw(_JSON_VALUES), text,
                      count=1)  # fmt: skip
    raw = text.encode()
    return data.draw(byte_mutants(raw)) if data.draw(st.booleans()) else raw


@FUZZ
@given(data=st.data())
def test_csv_sidecar_fields(tmp_path, data):
    """A CSV log with a mutated sidecar (``log.csv.json``: dt, t0, num_steps, ego, metadata)."""
    from emdp_drive.sources.tabular import csv_sidecar

    path = write_table(SAMPLE, tmp_path / "log.csv")
    sidecar = csv_sidecar(path)
    sidecar.write_bytes(_mutated_header(data, json.loads(sidecar.read_text())))
    _bounded(lambda: read_table(path))


@FUZZ
@given(data=st.data())
def test_parquet_metadata_fields(tmp_path, data):
    """A Parquet log whose ``emdp_drive`` schema metadata (both footer copies) is mutated JSON."""
    pa = pytest.importorskip("pyarrow")
    pq = pytest.importorskip("pyarrow.parquet")
    written = write_table(SAMPLE, tmp_path / "log.parquet")
    table = pq.read_table(written)
    metadata = dict(table.schema.metadata or {})
    header = json.loads(metadata.get(b"emdp_drive", b"{}"))
    metadata[b"emdp_drive"] = _mutated_header(data, header)
    path = tmp_path / "mutated.parquet"
    pq.write_table(pa.Table.from_batches(table.to_batches(), table.schema.with_metadata(metadata)),
                   path)  # fmt: skip
    _bounded(lambda: read_table(path))
