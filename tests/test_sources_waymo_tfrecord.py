"""Waymo Open Motion TFRecord shards: framing, checksums and the Scenario protobuf, checked on
shards this test writes from the published schemas (TFRecord framing, scenario.proto)."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emdp_drive.errors import ConfigError, EmdpError, LogFormatError
from emdp_drive.sources import detect
from emdp_drive.sources import waymo_tfrecord as wt
from emdp_drive.sources.waymo import read_waymo_json


# -- a writer of our own, from the specs -----------------------------------------------------
def _varint(value: int) -> bytes:
    value &= (1 << 64) - 1
    out = bytearray()
    while True:
        byte = value & 0x7F
        value >>= 7
        out.append(byte | (0x80 if value else 0))
        if not value:
            return bytes(out)


def _key(number: int, wire: int) -> bytes:
    return _varint(number << 3 | wire)


def _int(number: int, value: int) -> bytes:
    return _key(number, 0) + _varint(value)


def _double(number: int, value: float) -> bytes:
    return _key(number, 1) + struct.pack("<d", value)


def _float(number: int, value: float) -> bytes:
    return _key(number, 5) + struct.pack("<f", value)


def _message(number: int, payload: bytes) -> bytes:
    return _key(number, 2) + _varint(len(payload)) + payload


def _state(x, y, heading, vx, vy, length, width, valid) -> bytes:
    return (
        _double(2, x) + _double(3, y) + _double(4, 0.5) + _float(5, length) + _float(6, width)
        + _float(7, 1.5) + _float(8, heading) + _float(9, vx) + _float(10, vy) + _int(11, valid)
    )  # fmt: skip


def _scenario(scenario_id: str, tracks: list[dict], sdc: int, lanes: list[np.ndarray]) -> bytes:
    body = _message(5, scenario_id.encode())
    body += _key(1, 2) + _varint(8 * 5) + struct.pack("<5d", 0.0, 0.1, 0.2, 0.3, 0.4)  # packed
    for track in tracks:
        states = b"".join(_message(3, _state(*s)) for s in track["states"])
        body += _message(2, _int(1, track["id"]) + _int(2, track["type"]) + states)
    body += _int(6, sdc) + _int(10, 2)
    body += _int(4, tracks[-1]["id"])  # objects_of_interest, unpacked (proto2's default)
    body += _message(11, _int(1, 1) + _int(2, 1))  # tracks_to_predict: track index 1, LEVEL_1
    for index, lane in enumerate(lanes):
        points = b"".join(
            _message(8, _double(1, x) + _double(2, y) + _double(3, 0.0)) for x, y in lane
        )
        body += _message(8, _int(1, 100 + index) + _message(3, _double(1, 25.0) + points))
    body += _message(8, _int(1, 900) + _message(5, _int(1, 1)))  # a road edge (counted only)
    return body


def _record(data: bytes, crc=wt._crc32c) -> bytes:
    length = struct.pack("<Q", len(data))
    masked = wt._masked
    return (
        length
        + struct.pack("<I", masked(crc(length)))
        + data
        + struct.pack("<I", masked(crc(data)))
    )


def _tracks(steps: int = 5) -> list[dict]:
    t = np.arange(steps) * 0.1
    ego = [(10 * s, 2.0, 0.0, 10.0, 0.0, 4.8, 2.0, True) for s in t]
    lead = [(20 + 8 * s, 2.0, 0.05, 8.0, 0.4, 4.5, 1.9, i != 2) for i, s in enumerate(t)]
    walker = [(5.0, 8 + s, 1.57, 0.0, 1.0, 0.6, 0.6, True) for s in t]
    return [
        {"id": 7, "type": 1, "states": ego},
        {"id": 8, "type": 1, "states": lead},
        {"id": -3 % (1 << 31), "type": 2, "states": walker},
    ]


@pytest.fixture
def shard(tmp_path):
    lanes = [np.array([[0.0, 2.0], [50.0, 2.0], [100.0, 2.0]])]
    data = _record(_scenario("abc", _tracks(), 0, lanes)) + _record(
        _scenario("def", _tracks(), 1, lanes)
    )
    path = tmp_path / "training.tfrecord-00000-of-01000"
    path.write_bytes(data)
    return path


def test_crc32c_matches_the_standard_check_value():
    assert wt._crc32c_python(b"123456789") == 0xE3069283
    assert wt._crc32c(b"123456789") == 0xE3069283


def test_a_shard_reads_every_scenario_with_its_map_and_ego(shard):
    first, second = wt.read_waymo_tfrecord(shard)
    assert first.metadata["scenario"] == "abc" and second.metadata["scenario"] == "def"
    assert first.metadata["source"] == "waymo-tfrecord"
    assert first.ids.tolist() == ["7", "8", str(-3 % (1 << 31))]
    assert first.ids[first.ego] == "7" and second.ids[second.ego] == "8"  # the SDC
    assert first.metadata["ego_candidates"] == ["8"]
    assert first.metadata["objects_of_interest"] == [str(-3 % (1 << 31))]
    assert first.agent_type.tolist() == ["vehicle", "vehicle", "pedestrian"]
    np.testing.assert_allclose(first.x[:, 0], np.arange(5))
    np.testing.assert_allclose(first.speed[:, 1][first.valid[:, 1]], np.hypot(8.0, 0.4), rtol=1e-6)
    np.testing.assert_allclose(first.heading[:, 1][first.valid[:, 1]], 0.05, rtol=1e-6)
    assert first.valid[:, 1].tolist() == [True, True, False, True, True]  # the gap stays a gap
    np.testing.assert_allclose(first.length[0], [4.8, 4.5, 0.6], rtol=1e-6)
    assert first.road is not None and first.metadata["map_features"] == {"lane": 1, "road_edge": 1}


def test_the_protobuf_and_its_json_form_give_the_same_log(shard, tmp_path):
    from_proto = wt.read_waymo_tfrecord(shard, scenarios=["abc"])[0]
    scenario = wt._scenario(next(wt.iter_records(shard)))
    path = tmp_path / "abc.json"
    path.write_text(json.dumps(scenario))
    from_json = read_waymo_json(path, heading_unit="rad")
    for field in ("x", "y", "heading", "speed", "length", "width", "valid"):
        np.testing.assert_array_equal(getattr(from_proto, field), getattr(from_json, field))
    assert from_proto.ids.tolist() == from_json.ids.tolist() and from_proto.ego == from_json.ego


def test_shards_are_found_by_content(shard):
    assert detect.detect_format(shard) == "waymo-tfrecord"
    assert len(detect.read_logs(shard)) == 2
    with pytest.raises(ConfigError, match="holds 2 scenarios"):
        detect.read_any(shard)
    with pytest.raises(ConfigError, match="no scenario 'zzz'"):
        wt.read_waymo_tfrecord(shard, scenarios=["zzz"])


def test_the_expert_replays_itself_and_the_env_checkers_pass(tmp_path):
    from _datasets import check_envs, expert_replay_errors

    path = tmp_path / "long.tfrecord"
    lanes = [np.array([[0.0, 2.0], [50.0, 2.0]])]
    path.write_bytes(_record(_scenario("long", _tracks(40), 0, lanes)))
    log = wt.read_waymo_tfrecord(path)[0]
    assert expert_replay_errors(log).mean() < 0.01  # < 1 cm per step (Prop. 2.1)
    check_envs(log)


def test_corrupt_shards_name_the_record_and_the_byte(shard, tmp_path):
    data = bytearray(shard.read_bytes())
    first_length = struct.unpack_from("<Q", data)[0]
    second = 16 + first_length
    data[second + 20] ^= 0xFF  # a byte of record 1's data
    bad = tmp_path / "bad.tfrecord"
    bad.write_bytes(bytes(data))
    with pytest.raises(LogFormatError, match=rf"record 1 at byte {second}: the data checksum"):
        wt.read_waymo_tfrecord(bad)
    cut = tmp_path / "cut.tfrecord"
    cut.write_bytes(shard.read_bytes()[: second + 30])
    with pytest.raises(LogFormatError, match="record 1 .* ends inside the record"):
        wt.read_waymo_tfrecord(cut)
    junk = tmp_path / "junk.tfrecord"
    junk.write_bytes(_record(b"\x0f\xff\xff"))  # field 1, wire type 7: not a protobuf
    with pytest.raises(LogFormatError, match=r"junk.tfrecord\[record 0\]: not a Waymo Scenario"):
        wt.read_waymo_tfrecord(junk)
    assert not wt.looks_like_tfrecord(b"PK\x03\x04" + bytes(20))


_PAYLOAD = _scenario("fz", _tracks(), 0, [np.array([[0.0, 2.0], [50.0, 2.0]])])


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(data=st.data())
def test_mutated_protobufs_in_valid_frames_load_or_are_refused(tmp_path, data):
    """The decoder meets damaged messages behind correct checksums: only our errors escape,
    and what loads is a valid log."""
    payload = bytearray(_PAYLOAD)
    for _ in range(data.draw(st.integers(1, 5))):
        position = data.draw(st.integers(0, len(payload) - 1))
        if data.draw(st.booleans()):
            payload[position] = data.draw(st.integers(0, 255))
        else:
            del payload[position : position + data.draw(st.integers(1, 16))]
    path = tmp_path / "fuzz.tfrecord"
    path.write_bytes(_record(bytes(payload)))
    try:
        logs = wt.read_waymo_tfrecord(path)
    except EmdpError:
        return
    for log in logs:
        log.validate()
        assert np.isfinite(log.x[log.valid]).all() and np.isfinite(log.speed[log.valid]).all()
