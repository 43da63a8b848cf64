"""Hostile inputs, one test per class (docs/reliability.md): parser exceptions, types, special
files, compressed inputs, limits on every reader, sizes up front and the CLI. Every case must end
in an ``EmdpError`` (CLI: exit 2, one line) within seconds; bombs are a few MB on disk here
(``tests/_bombs.py`` writes them without inflating them), and the one that claims gigabytes is
loaded in a child process whose address space is capped at 1 GiB."""

from __future__ import annotations

import gzip
import io
import json
import os
import re
import struct
import subprocess
import sys
import threading
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from _bombs import gzip_bomb, npz_bomb
from _datasets import scene
from test_sources_waymo import waymo_dict
from test_sources_waymo_tfrecord import _int, _message, _record, _scenario, _tracks

from emdp_drive import cli
from emdp_drive._stream import json_memory, open_maybe_gzip, parse_json, read_parquet_table
from emdp_drive.errors import ConfigError, EmdpError, LogFormatError
from emdp_drive.evaluation import load_suite
from emdp_drive.limits import DEFAULT_LIMITS, Limits, memory_budget
from emdp_drive.log_replay import DrivingLog, load_log
from emdp_drive.sources import waymo_tfrecord as wt
from emdp_drive.sources.interaction import read_interaction
from emdp_drive.sources.tabular import read_table, write_table
from emdp_drive.sources.waymo import read_waymo_json

FAST = 5.0
"""Seconds any refusal here may take (they take milliseconds; the bound is for slow CI)."""


def _log() -> DrivingLog:
    steps, vehicles = 5, 2
    return DrivingLog.create(
        x=np.tile(np.arange(steps, dtype=float)[:, None], (1, vehicles)),
        y=np.zeros((steps, vehicles)),
        heading=np.zeros((steps, vehicles)),
        speed=np.ones((steps, vehicles)),
        length=np.full((steps, vehicles), 4.0),
        width=np.full((steps, vehicles), 2.0),
        valid=np.ones((steps, vehicles), bool),
        ids=["a", "b"],
        dt=0.1,
    )


def _npy(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array)
    return buffer.getvalue()


def _edit_npz(source: Path, target: Path, edit) -> Path:
    """A copy of the ``.npz`` at ``source`` with ``edit(name, bytes)`` applied to each member
    (None drops it) and ``edit(None, None)`` returning extra members."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as zout:
        for name in zin.namelist():
            data = edit(name, zin.read(name))
            if data is not None:
                zout.writestr(name, data)
        for name, data in (edit(None, None) or {}).items():
            zout.writestr(name, data)
    return target


def _refused(call, error=LogFormatError, match: str | None = None) -> str:
    start = time.perf_counter()
    with pytest.raises(error, match=match) as caught:
        call()
    assert time.perf_counter() - start < FAST
    message = str(caught.value)
    assert "np.float64" not in message and "np.str_" not in message
    return message


def _cli(capsys, *argv: str) -> tuple[int, str]:
    code = cli.main(list(argv))
    _, err = capsys.readouterr()
    return code, err


# -- 1. parser exceptions wrapped at the boundary ------------------------------------------------
def test_parser_exceptions_become_log_format_errors(tmp_path):
    saved = _log().save(tmp_path / "log.npz")

    def damage(name, data):  # an unterminated string in the header: tokenize.TokenError
        if name == "x.npy":
            return (
                data[:10] + b"{'descr': '<f8', 'fortran_order': False, 'shape': \"\"\"" + data[62:]
            )
        return data if name else None

    message = _refused(lambda: load_log(_edit_npz(saved, tmp_path / "d.npz", damage)))
    assert "field 'x'" in message and "header" in message and "re-save" in message

    table = write_table(_log(), tmp_path / "t.csv")
    sidecar = tmp_path / "t.csv.json"
    sidecar.write_text('{"dt": 12345678901234567890123}')  # a raw TypeError from np.isfinite once
    assert "'dt'" in _refused(lambda: read_table(table))
    sidecar.write_text("[" * 100_000 + "]" * 100_000)  # RecursionError once
    assert "max_json_depth" in _refused(lambda: read_table(table))
    sidecar.write_text('{"dt": 1' + "0" * 5000 + "}")
    assert "max_json_number_length" in _refused(lambda: read_table(table))
    sidecar.unlink()

    pa = pytest.importorskip("pyarrow")
    pq = pytest.importorskip("pyarrow.parquet")
    arrow = pa.table({name: [0.0, 0.1] for name in ("t", "x", "y", "heading", "speed")})
    arrow = arrow.append_column("id", pa.array(["a", "a"]))
    arrow = arrow.append_column("length", pa.array([4.0, 4.0]))
    arrow = arrow.append_column("width", pa.array([2.0, 2.0]))
    deep = arrow.replace_schema_metadata({b"emdp_drive": ("[" * 50_000 + "]" * 50_000).encode()})
    pq.write_table(deep, tmp_path / "deep.parquet")
    assert "max_json_depth" in _refused(lambda: read_table(tmp_path / "deep.parquet"))

    womd = tmp_path / "scenario.json"
    womd.write_text('{"objects": ' + "[" * 100_000 + "]" * 100_000 + "}")
    assert "max_json_depth" in _refused(lambda: read_waymo_json(womd))

    long_name = tmp_path / ("a" * 300 + ".npz")  # ENAMETOOLONG
    assert "longer than the file system allows" in _refused(lambda: load_log(long_name))
    assert "longer than" in _refused(lambda: read_table(tmp_path / ("b" * 300 + ".csv")))

    assert parse_json('{"id": "[[[[[[["}', "f", None, "fix") == {"id": "[[[[[[["}

    def huge_header(name, data):  # NumPy's own refusal is a multi-line ValueError
        if name == "y.npy":
            text = b"{'descr': '<f8', 'fortran_order': False, 'shape': " + b"(" * 6000
            return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(text)) + text
        return data if name else None

    message = _refused(lambda: load_log(_edit_npz(saved, tmp_path / "h.npz", huge_header)))
    assert "field 'y'" in message and "\n" not in message and "re-save" in message

    suite = tmp_path / "suite.toml"  # tomllib recurses once per level: RecursionError once
    suite.write_text("a = " + "[" * 100_000 + "]" * 100_000 + "\n")
    assert "nested too deeply" in _refused(lambda: load_suite(suite), ConfigError)
    suite.write_text('[suite]\nname = "x"\nb = ' + "{c = " * 5_000 + "1" + "}" * 5_000 + "\n")
    assert "nested too deeply" in _refused(lambda: load_suite(suite), ConfigError)


# -- 2. types ------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("member", "value", "expected"),
    [
        ("x", np.zeros((5, 2), complex), "real numbers"),
        ("x", np.full((5, 2), "1.0"), "real numbers"),
        ("ego", np.float64(1.5), "an integer"),
        ("dt", np.array("0.1"), "real numbers"),
        ("valid", np.ones((5, 2), np.int8), "booleans"),
    ],
)
def test_npz_members_of_the_wrong_type_are_refused(tmp_path, member, value, expected):
    saved = _log().save(tmp_path / "log.npz")
    edited = _edit_npz(
        saved,
        tmp_path / "typed.npz",
        lambda name, data: (_npy(value) if name == f"{member}.npy" else data) if name else None,
    )
    message = _refused(lambda: load_log(edited))
    assert f"field {member!r}" in message and expected in message


def _create(**changes):
    fields = {name: np.zeros((3, 2)) for name in ("x", "y", "heading", "speed")}
    fields.update(length=np.full((3, 2), 4.0), width=np.full((3, 2), 2.0))
    fields.update(valid=np.ones((3, 2), bool), ids=["a", "b"], dt=0.1)
    return DrivingLog.create(**{**fields, **changes})


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"x": np.zeros((3, 2), complex)}, "complex numbers"),
        ({"x": np.full((3, 2), "1.0")}, "holds text"),
        ({"speed": np.zeros((3, 2), object)}, "Python objects"),
        ({"y": np.zeros((3, 2), bool)}, "booleans"),
        ({"dt": "0.1"}, "'dt': must be a real number"),
        ({"dt": True}, "'dt': must be a real number"),
        ({"t0": np.array([0.0])}, "'t0': must be a real number"),
    ],
)
def test_in_memory_logs_refuse_what_files_may_not_hold(change, expected):
    """DrivingLog.create applies the .npz reader's type rules: a complex x would lose its
    imaginary part (a ComplexWarning once), text would be parsed."""
    assert _create().num_vehicles == 2
    assert _create(x=np.zeros((3, 2), np.int32), dt=np.float32(0.1)).dt == pytest.approx(0.1)
    assert expected in _refused(lambda: _create(**change))


def test_table_headers_and_arguments_of_the_wrong_type_are_refused(tmp_path):
    table = write_table(_log(), tmp_path / "t.csv")
    sidecar = tmp_path / "t.csv.json"
    for value in ("1.5", "true", "[1]"):
        sidecar.write_text('{"dt": 0.1, "ego": ' + value + "}")  # an id is text: once ignored
        assert "ego=" in _refused(lambda: read_table(table))
    sidecar.write_text('{"dt": 0.1, "ego": "b"}')
    assert read_table(table).ego == 1
    for arguments in ({"dt": "0.1"}, {"dt": -1.0}, {"dt": True}, {"ego": 3}, {"limits": "x"}):
        message = _refused(lambda arguments=arguments: read_table(table, **arguments), ConfigError)
        assert f"'{next(iter(arguments))}'" in message
    assert "'limits' must be" in _refused(lambda: load_log(table, limits={}), ConfigError)


@pytest.mark.parametrize(
    ("arguments", "expected"),
    [
        ({"num_envs": "4"}, "'num_slots' (num_envs) must be an integer"),
        ({"num_envs": 1.5}, "'num_slots' (num_envs) must be an integer"),
        ({"num_envs": True}, "'num_slots' (num_envs) must be an integer"),
        ({"num_envs": None}, "'num_slots' (num_envs) must be an integer"),
        ({"num_envs": 2, "window": "x"}, "'window' must be an integer"),
        ({"num_envs": 2, "window": 1.5}, "'window' must be an integer"),
    ],
)
def test_env_arguments_of_the_wrong_type_are_config_errors(arguments, expected):
    from emdp_drive.envs.sb3 import EgoReplayVecEnv
    from emdp_drive.envs.vector import DEFAULT_LOG

    assert expected in _refused(lambda: EgoReplayVecEnv(DEFAULT_LOG, **arguments), ConfigError)


# -- 3. special files ----------------------------------------------------------------------------
@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="named pipes are POSIX")
def test_special_files_are_named_not_opened(tmp_path, capsys):
    fifo = tmp_path / "log.npz"
    os.mkfifo(fifo)
    outcome: list[str] = []

    def attempt() -> None:  # a thread: a regression blocks in open() instead of failing the test
        try:
            load_log(fifo)
        except LogFormatError as exc:
            outcome.append(str(exc))

    worker = threading.Thread(target=attempt, daemon=True)
    worker.start()
    worker.join(FAST)
    if worker.is_alive():  # unblock the reader before failing
        with open(fifo, "wb"):
            pass
        pytest.fail("load_log blocked on a named pipe")
    assert outcome and "named pipe (FIFO)" in outcome[0]
    assert "a folder" in _refused(lambda: load_log(tmp_path))
    table_fifo = tmp_path / "log.csv.gz"
    os.mkfifo(table_fifo)
    assert "named pipe" in _refused(lambda: read_table(table_fifo))
    if os.path.exists("/dev/null"):
        assert "character device" in _refused(lambda: load_log("/dev/null"))
        code, err = _cli(capsys, "info", "/dev/null")
        assert code == 2 and "character device" in err and len(err.strip().splitlines()) == 1
    code, err = _cli(capsys, "info", str(fifo))
    assert code == 2 and "named pipe" in err and len(err.strip().splitlines()) == 1


# -- 4. compressed inputs are bounded ------------------------------------------------------------
def test_compressed_inputs_are_bounded(tmp_path):
    header = "t,id,x,y,heading,speed,length,width\n"
    duplicates = tmp_path / "dup.csv.gz"
    with gzip.open(duplicates, "wt") as handle:  # ~1 MB of gzip, 20 MB of text
        handle.write(header + "0.0,a,0,0,0,0,4,2\n" * 1_000_000)
    message = _refused(lambda: read_table(duplicates))
    assert "appears twice" in message and "line 3" in message

    long_line = tmp_path / "line.csv.gz"
    with gzip.open(long_line, "wb") as handle:  # one 8 MB line, compressed to a few KB
        handle.write(header.encode() + b"0.0,a" + b"0" * 8_000_000 + b",0,0,0,0,4,2\n")
    assert "max_line_length" in _refused(lambda: read_table(long_line))

    with pytest.raises(LogFormatError, match="max_decompressed_bytes"):
        with open_maybe_gzip(duplicates, limits=Limits(max_decompressed_bytes=1 << 20)) as handle:
            handle.read()

    saved = _log().save(tmp_path / "log.npz")
    zeros = np.zeros(40_000_000, np.uint8)  # 40 MB that deflate to ~40 KB

    def extra(name, data):
        return data if name else {"unused.npy": _npy(zeros)}

    padded = _edit_npz(saved, tmp_path / "padded.npz", extra)
    assert padded.stat().st_size < 1 << 20
    start = time.perf_counter()
    assert load_log(padded).num_vehicles == 2  # the unneeded member is never inflated
    assert time.perf_counter() - start < 1.0
    small = Limits(max_decompressed_bytes=100)
    assert "max_decompressed_bytes" in _refused(lambda: load_log(saved, limits=small))

    def lie(name, data):  # the zip directory and the .npy header disagree
        if name == "speed.npy":
            return _npy(np.ones((5, 2), np.float32)) + b"\0" * 1000
        return data if name else None

    message = _refused(lambda: load_log(_edit_npz(saved, tmp_path / "lie.npz", lie)))
    assert "field 'speed'" in message and "declares" in message

    def sparse(name, data):  # a grid of 1e7 cells with a single valid one
        grid = np.zeros((10_000, 1_000), bool)
        grid[0, 0] = True
        return _npy(grid) if name == "valid.npy" else None

    message = _refused(lambda: load_log(_edit_npz(saved, tmp_path / "sparse.npz", sparse)))
    assert "max_cells_per_record" in message or "shape" in message


GiB = 1 << 30

_CHILD = """
import resource, sys, time
cap = int(sys.argv[2])
resource.setrlimit(resource.RLIMIT_AS, (cap, cap))  # a regression dies here, not the CI machine
from emdp_drive.errors import EmdpError
from emdp_drive.log_replay import load_log
start = time.perf_counter()
try:
    load_log(sys.argv[1])
    outcome = "loaded"
except EmdpError as exc:
    outcome = "refused: " + str(exc)
seconds = time.perf_counter() - start
try:  # this process's own high-water mark: ru_maxrss keeps the forking parent's across exec
    with open("/proc/self/status") as status:
        peak = next(int(l.split()[1]) * 1024 for l in status if l.startswith("VmHWM:"))
except OSError:
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * (1 if sys.platform == "darwin" else 1024)
print(seconds, peak, outcome, sep="\\n")
"""


def _load_in_child(path: Path, cap: int = GiB) -> tuple[float, int, str]:
    """(seconds, peak resident bytes, outcome) of ``load_log(path)`` in a fresh interpreter whose
    address space is capped at ``cap`` bytes."""
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, str(path), str(cap)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-2000:]
    seconds, peak, outcome = done.stdout.split("\n", 2)
    return float(seconds), int(peak), outcome.strip()


@pytest.mark.skipif(sys.platform == "win32", reason="resource limits are POSIX")
def test_a_legal_npz_of_zeros_claiming_gigabytes_is_refused_before_inflating(tmp_path):
    """3 MB of deflated zeros, a consistent log of 1e8 cells (inside the default Limits) that
    inflates to 3.3 GB: before the ratio guard it loaded in ~22 s at a 7 GiB peak."""
    bomb = npz_bomb(tmp_path / "zeros.npz", 10_000, 10_000)
    assert bomb.stat().st_size < 4 << 20
    with zipfile.ZipFile(bomb) as archive:  # consistent: CRCs and sizes as a real save
        assert sum(info.file_size for info in archive.infolist()) > 3 * 10**9
    seconds, peak, outcome = _load_in_child(bomb)
    assert outcome.startswith("refused: ")
    assert "'x.npy'" in outcome and "max_compression_ratio=200" in outcome
    assert re.search(r"a ratio of 1\d\d\d:1", outcome)
    assert seconds < 1.0 and peak < GiB


def test_compression_limits_apply_past_the_ratio_free_bytes_and_can_be_raised(tmp_path):
    small = npz_bomb(tmp_path / "small.npz", 2_000, 300)  # 20 MB inflated from ~25 KB
    assert small.stat().st_size < 100_000
    assert load_log(small).num_vehicles == 300  # under ratio_free_bytes: any ratio loads
    strict = Limits(ratio_free_bytes=1 << 20)
    message = _refused(lambda: load_log(small, limits=strict))
    assert "max_compression_ratio" in message and "ratio_free_bytes=1048576" in message
    relaxed = Limits(ratio_free_bytes=1 << 20, max_compression_ratio=5000)
    assert load_log(small, limits=relaxed).num_steps == 2_000
    tight = Limits(max_decompressed_bytes=1 << 20)
    assert "max_decompressed_bytes=1048576" in _refused(lambda: load_log(small, limits=tight))
    assert DEFAULT_LIMITS.inflate_budget(10**6) == 256 << 20
    assert DEFAULT_LIMITS.inflate_budget(10**9) == DEFAULT_LIMITS.max_decompressed_bytes
    assert Limits(ratio_free_bytes=10).inflate_budget(1000) == 200_000


def test_the_default_budget_is_a_quarter_of_memory_between_256_mib_and_4_gib():
    assert memory_budget(64 * GiB) == 4 * GiB
    assert memory_budget(8 * GiB) == 2 * GiB
    assert memory_budget(512 << 20) == 256 << 20
    assert memory_budget() == DEFAULT_LIMITS.max_decompressed_bytes <= 4 * GiB


def test_gzip_streams_stop_at_the_ratio_and_skipped_lines_are_bounded(tmp_path):
    from emdp_drive.sources.sumo import read_fcd

    womd = gzip_bomb(tmp_path / "scenario.json.gz", b" " * 64, 5_000_000, b'{"objects": [')
    assert womd.stat().st_size < 1 << 20  # 320 MB of spaces; before: 3 GiB peak for 1 GB
    message = _refused(lambda: read_waymo_json(womd))
    assert "max_compression_ratio=200" in message and "inflates to more than 256 MiB" in message
    fcd = gzip_bomb(tmp_path / "fcd.xml.gz", b" " * 64, 100_000, b"<fcd-export>")
    strict = Limits(ratio_free_bytes=1 << 20)
    assert "max_compression_ratio" in _refused(lambda: read_fcd(fcd, limits=strict))

    header = b"t,id,x,y,heading,speed,length,width\n0.0,a,0,0,0,0,4,2\n"
    blank = gzip_bomb(tmp_path / "blank.csv.gz", b"\n", 2_000_000_000, header)  # ~2 MB
    message = _refused(lambda: read_table(blank))  # before: > 11 minutes of skipping lines
    assert "more blank lines than rows" in message and "blank.csv.gz:10" in message
    comments = gzip_bomb(tmp_path / "comments.csv.gz", b"#\n", 10_000_000)
    assert "comment lines" in _refused(lambda: read_table(comments))


def test_xml_nesting_and_endless_tags_are_bounded_while_streaming(tmp_path):
    """expat keeps every open element (300 MB of ``<a>`` in a 2 MB .gz: a MemoryError after
    37 s at 2.9 GB once) and re-scans an unfinished tag with every chunk (one 2 GB attribute:
    minutes)."""
    from emdp_drive.sources.commonroad import read_commonroad
    from emdp_drive.sources.lanelet2 import read_lanelet2
    from emdp_drive.sources.sumo import read_fcd, read_sumo_net

    deep = gzip_bomb(tmp_path / "net.xml.gz", b"<a>", 300_000_000, b"<net>")
    assert "max_xml_depth=64" in _refused(lambda: read_sumo_net(deep))
    scenario = gzip_bomb(tmp_path / "cr.xml.gz", b"<a>", 300_000_000, b"<commonRoad>")
    assert "max_xml_depth=64" in _refused(lambda: read_commonroad(scenario))
    head = b'<fcd-export><timestep time="0"><vehicle id="'
    endless = gzip_bomb(tmp_path / "fcd.xml.gz", b"a", 2_000_000_000, head)
    assert "a tag or text of more than" in _refused(lambda: read_fcd(endless))
    attributes = gzip_bomb(tmp_path / "attrs.xml.gz", b' a="1"', 200_000_000, head[:-5])
    assert "max_line_length" in _refused(lambda: read_fcd(attributes))
    osm = tmp_path / "deep.osm"
    osm.write_bytes(b"<osm>" + b"<a>" * 3_000_000)  # 9 MB: 860 MB parsed as a tree once
    assert "max_xml_depth=64" in _refused(lambda: read_lanelet2(osm))
    osm.write_bytes(b'<osm><node id="1" x="' + b"1" * 20_000_000 + b'"/></osm>')
    assert "max_line_length" in _refused(lambda: read_lanelet2(osm))
    shallow = Limits(max_xml_depth=1)
    plain = tmp_path / "fcd.xml"
    plain.write_text('<fcd-export><timestep time="0"/></fcd-export>')
    assert "max_xml_depth=1" in _refused(lambda: read_fcd(plain, limits=shallow))


def test_json_that_would_take_gigabytes_as_objects_is_refused_before_decoding():
    empties = "[" + ",".join(["[]"] * 200_000) + "]"  # 600 KB of text, ~13 MB of lists
    cost = json_memory(empties)
    assert 10 << 20 < cost < 40 << 20
    tight = Limits(max_decompressed_bytes=4 << 20)
    with pytest.raises(LogFormatError, match="as Python objects"):
        parse_json(empties, "f.json", None, "fix it", limits=tight)
    assert len(parse_json(empties, "f.json", None, "fix it")) == 200_000


def test_fixed_width_ids_do_not_multiply_memory(tmp_path):
    """One id of 1,000 characters (inside max_id_length) among 100,000 short ones: np.unique
    over fixed-width text took ~400 MB here and 11.7 GiB for a million rows."""
    import tracemalloc

    tracks = tmp_path / "vehicle_tracks_000.csv"
    lines = ["track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width"]
    lines.append("L" * 1000 + ",1,100,car,0,0,1,0,0,4,2")
    lines += [f"{i % 100},{i // 100 + 1},{(i // 100 + 1) * 100},car,{i % 100 * 10},0,1,0,0,4,2"
              for i in range(100_000)]  # fmt: skip
    tracks.write_text("\n".join(lines) + "\n")
    tracemalloc.start()
    try:
        log = read_interaction(tracks, with_road=False)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert log.num_vehicles == 101
    assert peak < 100 << 20


def _id_table(rows: int, id_length: int):
    pa = pytest.importorskip("pyarrow")
    return pa.table({"id": pa.array(["i" * id_length] * rows)})


def test_parquet_is_bounded_by_row_group_metadata_and_while_decoding(tmp_path):
    pa = pytest.importorskip("pyarrow")
    pq = pytest.importorskip("pyarrow.parquet")
    rows = 400_000
    zeros = pa.table({name: np.zeros(rows) for name in ("t", "x", "y", "heading", "speed")})
    path = tmp_path / "zeros.parquet"
    pq.write_table(zeros, path, row_group_size=100_000, compression="zstd", use_dictionary=False)
    assert path.stat().st_size < 100_000  # plain pages: the footer declares 16 MB
    strict = Limits(ratio_free_bytes=1 << 20)
    message = _refused(lambda: read_table(path, limits=strict))
    assert re.search(r"row group 0 \(of 4\) declares 3\.\d+ MiB", message), message
    assert "max_compression_ratio" in message
    assert "missing column" in _refused(lambda: read_table(path))  # the default budget: read

    # dictionary-encoded text: the footer declares a few KB, the decoded column is 20 MB
    ids = tmp_path / "ids.parquet"
    pq.write_table(_id_table(200_000, 100), ids, use_dictionary=True)
    footer = pq.ParquetFile(ids).metadata
    declared = sum(footer.row_group(g).total_byte_size for g in range(footer.num_row_groups))
    assert declared < 1 << 20
    message = _refused(lambda: read_table(ids, limits=strict))
    assert "row group 0 (of 1) decodes to more than 1 MiB" in message
    table, _ = read_parquet_table(ids, limits=Limits(ratio_free_bytes=64 << 20))
    assert table.num_rows == 200_000


# -- 5. limits enforced by every reader ----------------------------------------------------------
def test_limits_hold_in_every_reader(tmp_path):
    tracks = tmp_path / "vehicle_tracks_000.csv"
    columns = "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n"
    tracks.write_text(
        columns + "1,1,100,car,0,0,1,0,0,4,2\n" + "X" * 2_000_000 + ",2,200,car,0,0,1,0,0,4,2\n"
    )
    message = _refused(lambda: read_interaction(tracks))
    assert "max_id_length" in message and ":3" in message

    data = waymo_dict(scene(num_steps=4))
    data["objects"][0]["id"] = "w" * 5_000
    womd = tmp_path / "long_id.json"
    womd.write_text(json.dumps(data))
    message = _refused(lambda: read_waymo_json(womd))
    assert "max_id_length" in message and "objects[0].id" in message

    body = _scenario("s", _tracks(), sdc=0, lanes=[])
    wrong = body + _message(6, _int(1, 1))  # sdc_track_index as a length-delimited field
    shard = tmp_path / "bad.tfrecord"
    shard.write_bytes(_record(wrong))
    message = _refused(lambda: wt.read_waymo_tfrecord(shard, with_road=False))
    assert "wire type 2, expected 0" in message

    from test_sources_waymo_tfrecord import _state

    states = b"".join(_message(3, _state(*state)) for state in _tracks()[0]["states"])
    track = _message(2, _int(1, 1) + _int(2, 1) + states)  # the same id 100,000 times (33 MB)
    shard.write_bytes(_record(_message(5, b"s") + track * 100_000))
    message = _refused(lambda: wt.read_waymo_tfrecord(shard, with_road=False))  # once: ~30 s
    assert "track id 1 (track 1) appears twice (also track 0)" in message
    tracks = _message(2, _int(1, 1) + _int(2, 1) + states) + _message(2, _int(1, 2) + states)
    shard.write_bytes(_record(_message(5, b"s") + tracks))
    assert "Limits.max_vehicles=1 tracks" in _refused(
        lambda: wt.read_waymo_tfrecord(shard, with_road=False, limits=Limits(max_vehicles=1))
    )


@pytest.fixture(scope="module")
def every_file(tmp_path_factory) -> dict[str, Path]:
    """One file of every format and of every map and companion reader (the format tests'
    writers), each holding at least two road users."""
    from test_sources_detect import _every_format
    from test_sources_lanelet2 import _two_lanes

    from emdp_drive.sources import waymo_tfrecord as wt_module  # noqa: F401  (the writers' reader)

    folder = tmp_path_factory.mktemp("formats")
    files = dict(_every_format(folder))
    log = _log()
    files["npz"] = log.save(folder / "log.npz")
    files["csv"] = write_table(log, folder / "log.csv")
    files["parquet"] = write_table(log, folder / "log.parquet")
    fcd = folder / "fcd.xml"
    fcd.write_text(
        "<fcd-export>"
        + "".join(
            f'<timestep time="{k / 10:.1f}"><vehicle id="a" x="{k}" y="0" angle="90" speed="1"/>'
            f'<vehicle id="b" x="{k}" y="4" angle="90" speed="1"/></timestep>'
            for k in range(4)
        )
        + "</fcd-export>"
    )
    files["sumo-fcd"] = fcd
    shard = folder / "shard.tfrecord"
    shard.write_bytes(_record(_scenario("s", _tracks(), sdc=0, lanes=[])))
    files["waymo-tfrecord"] = shard
    files["routes"] = folder / "routes.rou.xml"
    files["routes"].write_text('<routes><vType id="car" length="4.5" width="1.8"/></routes>')
    files["lanelet2"] = _two_lanes(folder / "map.osm_xy", lambda x, y: f'x="{x}" y="{y}"')
    files["av2-map"] = folder / "log_map_archive_a.json"
    return files


ONE = Limits(max_vehicles=1)
FLAT = Limits(max_json_depth=1)


def _entry_points():
    """(name, call(files) raising with tightened limits, a word the message holds)."""
    from emdp_drive.dataset import LogDataset
    from emdp_drive.sources import (
        argoverse,
        commonroad,
        interaction,
        levelx,
        maps,
        ngsim,
        sumo,
        tabular,
        waymo,
    )
    from emdp_drive.sources.collection import load_logs
    from emdp_drive.sources.detect import read_any, read_logs
    from emdp_drive.sources.lanelet2 import read_lanelet2

    net = Path(sumo.__file__).parent.parent / "scenarios" / "highway" / "net.xml"
    return [
        ("load_log(npz)", lambda f: load_log(f["npz"], limits=ONE), "max_vehicles"),
        ("DrivingLog.load", lambda f: DrivingLog.load(f["npz"], limits=ONE), "max_vehicles"),
        ("load_log(csv)", lambda f: load_log(f["csv"], limits=ONE), "max_vehicles"),
        ("read_table(csv)", lambda f: read_table(f["csv"], limits=ONE), "max_vehicles"),
        ("read_csv", lambda f: tabular.read_csv(f["csv"], limits=ONE), "max_vehicles"),
        ("read_parquet", lambda f: tabular.read_parquet(f["parquet"], limits=ONE), "max_vehicles"),
        ("read_fcd", lambda f: sumo.read_fcd(f["sumo-fcd"], limits=ONE), "max_vehicles"),
        ("read_vtypes", lambda f: sumo.read_vtypes([f["routes"]], limits=Limits(max_size=1)),
         "beyond ±1"),
        ("read_sumo_net", lambda f: sumo.read_sumo_net(net, limits=Limits(max_abs_position=1)),
         "huge coordinates"),
        ("read_waymo_json", lambda f: waymo.read_waymo_json(f["waymo-json"], limits=ONE),
         "max_vehicles"),
        ("read_waymo_polylines", lambda f: maps.read_waymo_polylines(f["waymo-json"], limits=FLAT),
         "max_json_depth"),
        ("read_waymo_tfrecord", lambda f: wt.read_waymo_tfrecord(f["waymo-tfrecord"], limits=ONE),
         "max_vehicles"),
        ("read_argoverse", lambda f: argoverse.read_argoverse(f["argoverse2"], limits=ONE),
         "max_vehicles"),
        ("read_argoverse_map", lambda f: argoverse.read_argoverse_map(f["av2-map"], limits=FLAT),
         "max_json_depth"),
        ("read_argoverse_polylines",
         lambda f: maps.read_argoverse_polylines(f["av2-map"], limits=FLAT), "max_json_depth"),
        ("read_interaction_cases",
         lambda f: interaction.read_interaction_cases(f["interaction"], limits=ONE),
         "max_vehicles"),
        ("read_interaction", lambda f: interaction.read_interaction(f["interaction"], limits=ONE),
         "max_vehicles"),
        ("read_levelx", lambda f: levelx.read_levelx(f["levelx"], limits=ONE), "max_vehicles"),
        ("read_ngsim", lambda f: ngsim.read_ngsim(f["ngsim"], limits=ONE), "max_vehicles"),
        ("read_commonroad", lambda f: commonroad.read_commonroad(f["commonroad"], limits=ONE),
         "max_vehicles"),
        ("read_lanelet2", lambda f: read_lanelet2(f["lanelet2"], limits=Limits(max_abs_position=1)),
         "beyond ±1"),
        ("read_lanelet2 size",
         lambda f: read_lanelet2(f["lanelet2"], limits=Limits(max_decompressed_bytes=1000)),
         "max_decompressed_bytes"),
        ("read_any", lambda f: read_any(f["levelx"], limits=ONE), "max_vehicles"),
        ("read_logs", lambda f: read_logs(f["interaction"], limits=ONE), "max_vehicles"),
        ("load_logs(list)", lambda f: load_logs([f["npz"]], limits=ONE), "max_vehicles"),
        ("load_logs(glob)", lambda f: load_logs(str(f["csv"].parent / "log.cs?"), limits=ONE),
         "max_vehicles"),
        ("LogDataset", lambda f: LogDataset(_dataset_folder(f), rebuild=True, limits=ONE),
         "max_vehicles"),
        ("LogDataset.load", lambda f: LogDataset(_dataset_folder(f)).load(0, limits=ONE),
         "max_vehicles"),
        ("load_logs(LogDataset)",
         lambda f: load_logs(LogDataset(_dataset_folder(f)), limits=ONE), "max_vehicles"),
    ]  # fmt: skip


def _dataset_folder(files: dict[str, Path]) -> Path:
    folder = files["npz"].parent / "dataset"
    if not folder.exists():
        folder.mkdir()
        _log().save(folder / "a.npz")
    return folder


@pytest.mark.parametrize("case", _entry_points(), ids=lambda case: case[0])
def test_tightened_limits_hold_through_every_public_entry_point(every_file, case):
    name, call, word = case
    pytest.importorskip("pyarrow")
    with pytest.raises(EmdpError) as caught:
        call(every_file)
    assert word in str(caught.value), (name, str(caught.value))


@pytest.mark.parametrize(
    "case",
    [case for case in _entry_points() if {"ONE", "FLAT"} & set(case[1].__code__.co_names)],
    ids=lambda case: case[0],
)
def test_limits_of_the_wrong_type_are_a_config_error_at_every_entry_point(
    every_file, case, monkeypatch
):
    """The entry points of the limits test below, each given a dict or text for ``limits``:
    a ConfigError naming the argument, never an AttributeError from deep inside a reader."""
    pytest.importorskip("pyarrow")
    monkeypatch.setitem(globals(), "ONE", {"max_vehicles": 1})
    monkeypatch.setitem(globals(), "FLAT", "max_json_depth=1")
    name, call, _ = case
    message = _refused(lambda: call(every_file), ConfigError)
    assert "'limits' must be an emdp_drive.limits.Limits" in message, (name, message)


def test_every_entry_point_reads_its_file_with_the_default_limits(every_file):
    """The other side of the test above: the same files load, so the tightened limit (not
    the file) is what refused them."""
    from emdp_drive.sources.detect import read_logs

    for kind in ("npz", "csv", "parquet", "sumo-fcd", "waymo-json", "waymo-tfrecord",
                 "argoverse2", "interaction", "levelx", "ngsim", "commonroad"):  # fmt: skip
        assert all(log.num_vehicles >= 2 for log in read_logs(every_file[kind], clean=False))


# -- 6. sizes checked up front -------------------------------------------------------------------
def test_sizes_are_checked_before_allocation(capsys, tmp_path):
    from emdp_drive.envs.sb3 import EgoReplayVecEnv
    from emdp_drive.envs.vector import DEFAULT_LOG

    message = _refused(lambda: EgoReplayVecEnv(DEFAULT_LOG, num_envs=10**8), ConfigError)
    assert "num_envs" in message and "GiB" in message
    code, err = _cli(
        capsys, "record", "sumo", "--scenario", "highway", "--duration", "1e12",
        "--out", str(tmp_path / "a.npz"),
    )  # fmt: skip
    assert code == 2 and "maximum" in err and len(err.strip().splitlines()) == 1
    code, err = _cli(
        capsys, "record", "sumo", "--scenario", "highway", "--duration", "1e6",
        "--step-length", "0.001", "--out", str(tmp_path / "a.npz"),
    )  # fmt: skip
    assert code == 2 and "1000000001 steps, beyond Limits.max_steps" in err  # before SUMO runs
    from emdp_drive.sources.sumo import record_sumo

    message = _refused(lambda: record_sumo("highway", duration=1e12, seed=0), ConfigError)
    assert "Limits.max_steps=10000000" in message
    code, err = _cli(capsys, "record", "sumo", "--scenario", "highway", "--bogus")
    assert code == 2 and "--help" in err and len(err.strip().splitlines()) == 1


def _huge_envs() -> dict[str, object]:
    """name -> a call building an env or task of 10**12 slots (no machine holds them)."""
    from emdp_drive.envs.sb3 import EgoReplayVecEnv
    from emdp_drive.envs.task import DrivingTask
    from emdp_drive.envs.vector import DEFAULT_LOG, EgoReplayVectorEnv
    from emdp_drive.games.task import GameTask
    from emdp_drive.games.vec_env import GameVectorEnv

    huge, game = 10**12, {"num_demos": 1, "max_len": 20}
    return {
        "DrivingTask": lambda: DrivingTask(DEFAULT_LOG, num_slots=huge),
        "EgoReplayVecEnv": lambda: EgoReplayVecEnv(DEFAULT_LOG, huge),
        "EgoReplayVectorEnv": lambda: EgoReplayVectorEnv(DEFAULT_LOG, huge),
        "GameTask": lambda: GameTask("pong", huge, obs="objects", **game),
        "GameVectorEnv": lambda: GameVectorEnv("pong", huge, **game),
    }


@pytest.mark.parametrize("name", sorted(_huge_envs()))
def test_a_huge_num_envs_is_refused_before_allocation(name):
    message = _refused(_huge_envs()[name], ConfigError)
    assert "num_envs" in message and "GiB" in message and "machine's" in message, message
    assert "fewer envs" in message and len(message.splitlines()) == 1


def _needs(call, monkeypatch) -> int:
    """The bytes [B] the memory refusal of ``call`` names, on a machine of 1 byte."""
    from emdp_drive import limits

    monkeypatch.setattr(limits, "machine_memory", lambda: 1)
    with pytest.raises(ConfigError) as caught:
        call()
    monkeypatch.undo()
    return int(re.search(r"\((\d+) bytes", str(caught.value)).group(1))


@pytest.mark.parametrize("bigger", ["observation", "window", "features"])
def test_observation_window_and_features_raise_the_memory_estimate(bigger, monkeypatch):
    """A task that fits with one neighbour, no windows or no history feature is refused, on
    the same machine, with 64 neighbours, windows at every step or a 10 s history (its
    per-episode buffers), before the larger arrays are allocated."""
    from emdp_drive import limits
    from emdp_drive.envs.task import DrivingTask
    from emdp_drive.envs.vector import DEFAULT_LOG
    from emdp_drive.features import EgoHistory
    from emdp_drive.observation import ObservationConfig

    small: dict[str, object] = {
        "num_slots": 512,
        "backend": "numpy",
        "observation": ObservationConfig(num_neighbors=1),
    }
    if bigger == "features":
        small.update(ego="all", window=40, stride=10)
    large = {
        **small,
        **{
            "observation": {"observation": ObservationConfig(num_neighbors=64)},
            "window": {"ego": "all", "window": 20, "stride": 1},
            "features": {"features": (EgoHistory(lags=(10.0,)),)},
        }[bigger],
    }
    fits, needs = (
        _needs(lambda kw=kw: DrivingTask(DEFAULT_LOG, **kw), monkeypatch) for kw in (small, large)
    )
    assert needs > fits
    machine = (fits + needs) // 2
    monkeypatch.setattr(limits, "machine_memory", lambda: machine)
    assert DrivingTask(DEFAULT_LOG, **small).num_slots == 512
    message = _refused(lambda: DrivingTask(DEFAULT_LOG, **large), ConfigError)
    assert f"({needs} bytes" in message and "num_envs" in message, message
    assert f"machine's {machine / 2**30:.3g} GiB" in message, message


def _measured_peak(build) -> tuple[int, int]:
    """(tracemalloc's peak [B] while ``build()`` makes a task or a vector env, resets it, steps
    it once and observes, its ``memory_estimate`` [B]), after one warm-up build (imports,
    compiled code)."""
    import tracemalloc

    def run():
        thing = build()
        if hasattr(thing, "num_envs"):  # a vector env
            thing.reset(seed=0)
            space = thing.action_space
            thing.step(np.zeros(space.shape, space.dtype))
        else:
            thing.reset()
            thing.observe()
            thing.step(np.zeros((thing.num_slots, 2), np.float32))
            thing.observe()
        return thing

    run()
    tracemalloc.start()
    try:
        thing = run()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak, sum(thing.memory_estimate.values())


def _memory_cases() -> dict[str, object]:
    from emdp_drive.envs.reactive import ReactiveReplay
    from emdp_drive.envs.task import DrivingTask
    from emdp_drive.envs.vector import DEFAULT_LOG, EgoReplayVectorEnv
    from emdp_drive.features import EgoHistory
    from emdp_drive.games.vec_env import GameVectorEnv
    from emdp_drive.observation import ObservationConfig
    from emdp_drive.synthetic import lane_change_log

    sparse = lane_change_log(vehicles_per_lane=4, duration=30.0)
    dense = lane_change_log(vehicles_per_lane=60, duration=30.0)  # 180 vehicles
    wide = ObservationConfig(num_neighbors=64)
    return {
        "numpy, 180 vehicles": lambda: DrivingTask(dense, num_slots=256, backend="numpy"),
        "auto, 180 vehicles": lambda: DrivingTask(dense, num_slots=256),
        "numpy, 64 neighbours": lambda: DrivingTask(
            sparse, num_slots=1024, backend="numpy", observation=wide
        ),
        "auto, 64 neighbours": lambda: DrivingTask(sparse, num_slots=1024, observation=wide),
        "windows with a history": lambda: DrivingTask(
            DEFAULT_LOG,
            num_slots=64,
            ego="all",
            window=20,
            stride=5,
            backend="numpy",
            features=(EgoHistory(),),
        ),
        "reactive": lambda: DrivingTask(
            DEFAULT_LOG, num_slots=128, backend="numpy", reactive=ReactiveReplay()
        ),
        "vector env": lambda: EgoReplayVectorEnv(sparse, 1024, observation=wide),
        "game frames": lambda: GameVectorEnv("pong", 256, num_demos=2, max_len=100),
        "game objects": lambda: GameVectorEnv(
            "pong", 1024, num_demos=2, max_len=100, obs="objects"
        ),
    }


@pytest.mark.parametrize("case", sorted(_memory_cases()))
def test_the_memory_estimate_bounds_the_measured_peak(case):
    """The estimate a task (or vector env) checks is never below what it really allocates
    (tracemalloc's peak over construction, a reset, a step and the observations) and at most
    3 times above it."""
    peak, estimate = _measured_peak(_memory_cases()[case])
    assert peak <= estimate <= 3 * peak, (case, peak, estimate)


def test_a_recording_that_cannot_fit_is_refused_before_sumo_starts(capsys, monkeypatch, tmp_path):
    from emdp_drive import limits
    from emdp_drive.sources import sumo_run

    def no_sumo(*args, **kwargs):
        raise AssertionError("SUMO was started")

    monkeypatch.setattr(sumo_run, "find_sumo_binary", no_sumo)
    monkeypatch.setattr(sumo_run, "_run_sumo", no_sumo)
    monkeypatch.setattr(limits, "machine_memory", lambda: 16 * 2**30)
    start = time.perf_counter()
    code, err = _cli(
        capsys, "record", "sumo", "--scenario", "highway", "--duration", "9e5", "--seed", "0",
        "--out", str(tmp_path / "x.npz"),
    )  # fmt: skip
    assert time.perf_counter() - start < FAST
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "GiB" in err and "machine's 16 GiB" in err and "--duration" in err, err
    fits = float(re.search(r"about ([\d.e+]+) s fits", err).group(1))
    demand = sumo_run.traffic_demand("highway")
    assert 60 < fits < 9e5 and demand.recording_bytes(0.0, fits, 0.1) <= 16 * 2**30
    assert demand.recording_bytes(0.0, 1.02 * fits, 0.1) > 16 * 2**30
    assert not (tmp_path / "x.npz").exists()


def test_a_highway_env_recording_that_cannot_fit_is_refused_before_it_runs(monkeypatch):
    pytest.importorskip("highway_env")
    from emdp_drive import limits
    from emdp_drive.sources import highway_env

    def no_run(*args, **kwargs):
        raise AssertionError("the recording ran")

    monkeypatch.setattr(highway_env, "_record", no_run)
    monkeypatch.setattr(limits, "machine_memory", lambda: 2**30)
    message = _refused(
        lambda: highway_env.record_highway_env("highway-v0", duration=6e5, seed=0), ConfigError
    )
    assert "highway-v0" in message and "GiB" in message and "s fits" in message, message
    assert "about 51 vehicles" in message  # vehicles_count 50 and the ego


def test_the_recording_estimate_bounds_a_real_recording(tmp_path):
    """SUMO's highway for 120 s: the estimate counts every vehicle that enters (108 here) and
    lies above the recording's measured peak (tracemalloc over ``record_sumo``), at most 3
    times."""
    import tracemalloc

    from emdp_drive.sources.sumo_run import record_sumo, traffic_demand

    demand = traffic_demand("highway")
    record_sumo("highway", duration=1.0, seed=0)  # imports, the network's first read
    tracemalloc.start()
    try:
        log = record_sumo("highway", duration=120.0, seed=0)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert log.num_vehicles <= demand.vehicles(0.0, 120.0) <= log.num_vehicles + 3
    estimate = demand.recording_bytes(0.0, 120.0, 0.1)
    assert peak <= estimate <= 3 * peak, (peak, estimate)


# -- 7. the CLI and plain values in messages -----------------------------------------------------
def test_cli_mistakes_exit_2_with_one_line_and_plain_values(capsys, tmp_path):
    existing = tmp_path / "report.txt"
    existing.write_text("not a folder")
    code, err = _cli(
        capsys, "eval", "--policy", "idm", "--suite", "highway", "--report", str(existing)
    )
    assert code == 2 and "is a file" in err and len(err.strip().splitlines()) == 1
    code, err = _cli(
        capsys, "eval", "--policy", "idm", "--suite", "x", "--report", str(existing / "out")
    )
    assert code == 2 and "below the file" in err

    tracks = tmp_path / "vehicle_tracks_001.csv"
    columns = "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n"
    tracks.write_text(columns + "1,1,100,car,inf,0,1,0,0,4,2\n")
    message = _refused(lambda: read_interaction(tracks))
    assert ": inf is non-finite" in message

    duplicate = {"ids": ["a", "a"]}  # the message lists NumPy text scalars
    assert "['a']" in _refused(lambda: _create(**duplicate))
    formatted = LogFormatError(f"{np.float64(np.inf)!r} {[np.str_('ego')]} {np.int64(3)!r}")
    assert str(formatted) == "inf ['ego'] 3"


# -- every entry point on special files and unusable paths ---------------------------------------
def _path_readers() -> dict[str, object]:
    """name -> a call taking one path, for every reader and entry point that opens a file."""
    from emdp_drive import EgoReplayEnv
    from emdp_drive.dataset import LogDataset
    from emdp_drive.evaluation import load_suite
    from emdp_drive.sources import (
        argoverse,
        commonroad,
        interaction,
        levelx,
        maps,
        ngsim,
        sumo,
        tabular,
        waymo,
    )
    from emdp_drive.sources.collection import load_logs
    from emdp_drive.sources.detect import detect_format, read_any, read_logs
    from emdp_drive.sources.lanelet2 import read_lanelet2

    return {
        "load_log": load_log,
        "DrivingLog.load": DrivingLog.load,
        "read_table(csv)": lambda p: tabular.read_table(p, format="csv"),
        "read_table(parquet)": lambda p: tabular.read_table(p, format="parquet"),
        "read_fcd": sumo.read_fcd,
        "read_vtypes": lambda p: sumo.read_vtypes([p]),
        "read_sumo_net": sumo.read_sumo_net,
        "read_waymo_json": waymo.read_waymo_json,
        "read_waymo_tfrecord": wt.read_waymo_tfrecord,
        "read_argoverse": argoverse.read_argoverse,
        "read_argoverse_map": argoverse.read_argoverse_map,
        "read_interaction": interaction.read_interaction,
        "read_levelx": levelx.read_levelx,
        "read_ngsim": ngsim.read_ngsim,
        "read_commonroad": commonroad.read_commonroad,
        "read_lanelet2": read_lanelet2,
        "read_waymo_polylines": maps.read_waymo_polylines,
        "read_argoverse_polylines": maps.read_argoverse_polylines,
        "detect_format": detect_format,
        "read_any": read_any,
        "read_logs": read_logs,
        "load_logs": lambda p: load_logs([p]),
        "LogDataset": LogDataset,
        "load_suite": load_suite,
        "EgoReplayEnv": lambda p: EgoReplayEnv(str(p)),
    }


def _unusable_paths(folder: Path) -> dict[str, tuple[Path, str]]:
    """kind -> (path, a word the refusal must hold)."""
    paths = {
        "long name": (folder / ("n" * 300 + ".csv"), "longer than the file system allows"),
        "below a file": (folder / "plain.txt" / "log.csv", "a part of the path is a file"),
        "missing": (folder / "missing" / "log.csv", "no such"),
    }
    (folder / "plain.txt").write_text("x")
    if hasattr(os, "mkfifo"):
        fifo = folder / "pipe.csv"
        if not fifo.exists():
            os.mkfifo(fifo)
        paths["named pipe"] = (fifo, "named pipe (FIFO)")
    if os.path.exists("/dev/zero"):
        paths["endless device"] = (Path("/dev/zero"), "character device")
    return paths


@pytest.mark.parametrize("reader", sorted(_path_readers()))
def test_every_entry_point_names_special_files_and_unusable_paths(tmp_path, reader):
    """A pipe without a writer must never block, /dev/zero never be read, a name too long
    never raise a raw OSError: through every reader and every public entry point that takes a
    path (the folder-taking ones refuse a pipe as 'not a folder')."""
    call = _path_readers()[reader]
    for kind, (path, word) in _unusable_paths(tmp_path).items():
        outcome: list[BaseException] = []

        def attempt(call=call, path=path, outcome=outcome) -> None:
            try:
                call(path)
            except BaseException as exc:  # checked below, in the test's thread
                outcome.append(exc)

        worker = threading.Thread(target=attempt, daemon=True)
        worker.start()
        worker.join(FAST)
        if worker.is_alive():
            with open(path, "wb"):  # unblock a reader stuck on the pipe before failing
                pass
            pytest.fail(f"{reader} blocked on {kind}")
        assert outcome, (reader, kind, "loaded")
        error = outcome[0]
        assert isinstance(error, EmdpError), (reader, kind, repr(error))
        message = str(error)
        folder_only = reader == "LogDataset" and kind != "long name"
        missing = kind == "below a file" and "no such" in message  # as true, if less precise
        assert folder_only or missing or word in message or "not a folder" in message, (
            reader, kind, message,
        )  # fmt: skip
