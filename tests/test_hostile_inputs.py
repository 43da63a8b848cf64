"""Hostile inputs, one test per class (docs/reliability.md): parser exceptions, types, special
files, compressed inputs, limits on every reader, sizes up front and the CLI. Every case must end
in an ``EmdpError`` (CLI: exit 2, one line) within seconds; bombs are kept to a few MB here."""

from __future__ import annotations

import gzip
import io
import json
import os
import threading
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from _datasets import scene
from test_sources_waymo import waymo_dict
from test_sources_waymo_tfrecord import _int, _message, _record, _scenario, _tracks

from emdp_drive import cli
from emdp_drive._stream import open_maybe_gzip, parse_json
from emdp_drive.errors import ConfigError, LogFormatError
from emdp_drive.limits import Limits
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
    assert code == 2 and "maximum" in err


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
