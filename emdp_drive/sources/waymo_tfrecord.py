"""Waymo Open Motion scenarios in their official form: ``Scenario`` protobufs in TFRecord files,
read without TensorFlow or generated protobuf code.

Two layers, both written from their published specs:

- **TFRecord framing.** A file is a sequence of records, each ``length`` (uint64, little
  endian), ``masked_crc32c(length)`` (uint32), ``length`` bytes of data and
  ``masked_crc32c(data)`` (uint32), where ``masked(c) = ((c >> 15 | c << 17) + 0xA282EAD8) mod
  2^32`` over the CRC-32C (Castagnoli) checksum. :func:`iter_records` checks both checksums (the
  ``crc32c`` package computes them in C when installed; a table-driven fallback otherwise).
- **Protobuf wire format** (varints, 64-bit, length-delimited and 32-bit fields; repeated
  scalars packed or not) decoding the fields of ``scenario.proto`` / ``map.proto`` we read:

  ============================  ==============================================================
  ``Scenario``                  ``timestamps_seconds`` 1, ``tracks`` 2, ``objects_of_interest``
                                4, ``scenario_id`` 5, ``sdc_track_index`` 6, ``map_features``
                                8, ``current_time_index`` 10, ``tracks_to_predict`` 11
  ``Track``                     ``id`` 1, ``object_type`` 2 (1 vehicle, 2 pedestrian, 3
                                cyclist, 4 other), ``states`` 3
  ``ObjectState``               ``center_x`` 2, ``center_y`` 3 (double [m]), ``length`` 5,
                                ``width`` 6 (float [m]), ``heading`` 8 (float [rad]),
                                ``velocity_x`` 9, ``velocity_y`` 10 (float [m/s]), ``valid`` 11
  ``RequiredPrediction``        ``track_index`` 1
  ``MapFeature``                ``id`` 1, ``lane`` 3, ``road_line`` 4, ``road_edge`` 5,
                                ``stop_sign`` 7, ``crosswalk`` 8, ``speed_bump`` 9, ``driveway``
                                10
  ``LaneCenter``                ``polyline`` 8 (``MapPoint``: ``x`` 1, ``y`` 2, ``z`` 3)
  ============================  ==============================================================

Each scenario is decoded into the JSON layout :func:`~emdp_drive.sources.waymo.scenario_to_log`
reads (the same mapping as the Nocturne / GPUDrive JSON files), so both forms give the same
log: the SDC as the default ego, ``tracks_to_predict`` as ego candidates, lanes as the road. A
track's box is the one of its first valid state. ``read_waymo_tfrecord`` returns every scenario
of a shard (or the ones named); malformed input raises :class:`LogFormatError` naming the file,
the record, its byte offset and the message/field.
"""

from __future__ import annotations

import contextlib
import os
import struct
from collections.abc import Collection, Iterator
from typing import Any

import numpy as np

from ..driving_log import DrivingLog
from ..errors import ConfigError, LogFormatError
from ..limits import DEFAULT_LIMITS, Limits, check_limits
from ._dataset import DEFAULT_LANE_WIDTH
from ._stream import check_input_file, file_size
from .waymo import WAYMO_DT, scenario_to_log

__all__ = ["iter_records", "looks_like_tfrecord", "read_waymo_tfrecord"]

_MAX_RECORD = 1 << 31  # 2 GiB: beyond any scenario; a larger length is corruption
_TYPES = {1: "vehicle", 2: "pedestrian", 3: "cyclist", 4: "other"}
_MAP_KINDS = {3: "lane", 4: "road_line", 5: "road_edge", 7: "stop_sign", 8: "crosswalk",
              9: "speed_bump", 10: "driveway"}  # fmt: skip


# -- CRC-32C -------------------------------------------------------------------------------------


def _crc_table() -> list[int]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = (crc >> 1) ^ (0x82F63B78 if crc & 1 else 0)
        table.append(crc)
    return table


_TABLE: list[int] | None = None


def _crc32c_python(data: bytes | memoryview) -> int:
    global _TABLE
    if _TABLE is None:
        _TABLE = _crc_table()
    table, crc = _TABLE, 0xFFFFFFFF
    for byte in bytes(data):
        crc = table[(crc ^ byte) & 0xFF] ^ (crc >> 8)
    return crc ^ 0xFFFFFFFF


def _crc32c(data: bytes | memoryview) -> int:
    try:
        import crc32c  # the C implementation (the "data" extra)
    except ImportError:
        return _crc32c_python(data)
    return int(crc32c.crc32c(bytes(data)))


def _masked(crc: int) -> int:
    return (((crc >> 15) | (crc << 17)) + 0xA282EAD8) & 0xFFFFFFFF


def looks_like_tfrecord(head: bytes) -> bool:
    """Whether a file's first bytes start a TFRecord (the length's checksum matches)."""
    if len(head) < 12:
        return False
    length, crc = struct.unpack_from("<QI", head)
    return 0 < length < _MAX_RECORD and _masked(_crc32c(head[:8])) == crc


def iter_records(
    path: str | os.PathLike[str], *, verify: bool = True, limits: Limits = DEFAULT_LIMITS
) -> Iterator[bytes]:
    """The data of every record of the TFRecord file ``path``, checksums checked (``verify``);
    a record is never longer than what is left of the file nor than
    ``limits.max_decompressed_bytes``, both checked before it is read."""
    source = str(path)
    check_input_file(path, "a Waymo TFRecord shard")
    on_disk = file_size(path)
    with open(path, "rb") as stream:
        index, offset = 0, 0
        while True:
            header = stream.read(12)
            if not header:
                return
            if len(header) < 12:
                raise LogFormatError(
                    f"{source}: record {index} at byte {offset}: the file ends inside a record "
                    "header; the download is cut, fetch the shard again"
                )
            length, length_crc = struct.unpack("<QI", header)
            if verify and _masked(_crc32c(header[:8])) != length_crc:
                raise LogFormatError(
                    f"{source}: record {index} at byte {offset}: the length checksum does not "
                    "match; not a TFRecord file, or corrupt"
                )
            if length >= _MAX_RECORD:
                raise LogFormatError(
                    f"{source}: record {index} at byte {offset}: length {length} is beyond any "
                    "scenario; the file is corrupt"
                )
            if offset + 16 + length > on_disk:
                raise LogFormatError(
                    f"{source}: record {index} at byte {offset}: the file ends inside the record "
                    f"({on_disk - offset - 12} of {length} bytes); fetch the shard again"
                )
            if length > limits.max_decompressed_bytes:
                raise LogFormatError(
                    f"{source}: record {index} at byte {offset}: {length} bytes, beyond "
                    f"Limits.max_decompressed_bytes={limits.max_decompressed_bytes}; raise the "
                    "limit if the shard is real"
                )
            data = stream.read(length)
            footer = stream.read(4)
            if len(data) < length or len(footer) < 4:
                raise LogFormatError(
                    f"{source}: record {index} at byte {offset}: the file ends inside the record "
                    f"({len(data)} of {length} bytes); fetch the shard again"
                )
            if verify and _masked(_crc32c(data)) != struct.unpack("<I", footer)[0]:
                raise LogFormatError(
                    f"{source}: record {index} at byte {offset}: the data checksum does not "
                    "match; the shard is corrupt, fetch it again"
                )
            yield data
            index += 1
            offset += 16 + length


# -- protobuf wire format ------------------------------------------------------------------------


class _Malformed(Exception):
    """A decoding error, turned into LogFormatError with the record's context."""


def _varint(buf: bytes, pos: int) -> tuple[int, int]:
    result = shift = 0
    while True:
        if pos >= len(buf):
            raise _Malformed("a varint runs past the end of its message")
        byte = buf[pos]
        pos += 1
        result |= (byte & 0x7F) << shift
        if not byte & 0x80:
            return result, pos
        shift += 7
        if shift > 63:
            raise _Malformed("a varint is longer than 10 bytes")


def _fields(buf: bytes) -> Iterator[tuple[int, int, Any]]:
    """(field number, wire type, value) of a message: an int for varints, bytes for
    length-delimited fields, the raw 8 or 4 bytes for fixed-size ones."""
    pos, end = 0, len(buf)
    while pos < end:
        key, pos = _varint(buf, pos)
        number, wire = key >> 3, key & 7
        if number == 0:
            raise _Malformed("field number 0")
        if wire == 0:
            value, pos = _varint(buf, pos)
        elif wire == 1:
            value, pos = buf[pos : pos + 8], pos + 8
        elif wire == 2:
            size, pos = _varint(buf, pos)
            value, pos = buf[pos : pos + size], pos + size
        elif wire == 5:
            value, pos = buf[pos : pos + 4], pos + 4
        else:
            raise _Malformed(f"field {number} has wire type {wire} (groups are not used here)")
        if pos > end:
            raise _Malformed(f"field {number} runs past the end of its message")
        yield number, wire, value


def _double(wire: int, value: Any, name: str) -> float:
    if wire != 1:
        raise _Malformed(f"{name} is not a double (wire type {wire})")
    return float(struct.unpack("<d", value)[0])


def _float(wire: int, value: Any, name: str) -> float:
    if wire != 5:
        raise _Malformed(f"{name} is not a float (wire type {wire})")
    return float(struct.unpack("<f", value)[0])


def _signed(value: int) -> int:
    """An int32/int64 varint (two's complement in 64 bits) as a Python int."""
    return value - (1 << 64) if value >= 1 << 63 else value


def _check_wire(number: int, wire: int, expected: dict[int, int], message: str) -> None:
    """A known field must come with its wire type: a mismatch is damage, never skipped."""
    want = expected.get(number)
    if want is not None and wire != want:
        raise _Malformed(f"{message} field {number} has wire type {wire}, expected {want}")


_TRACK_WIRES = {1: 0, 2: 0, 3: 2}
_FEATURE_WIRES = {1: 0, **{number: 2 for number in _MAP_KINDS}}
_SCENARIO_WIRES = {2: 2, 5: 2, 6: 0, 8: 2, 11: 2}
_STATE_WIRES = {11: 0}


def _repeated_varints(wire: int, value: Any) -> list[int]:
    """A repeated integer field's values: packed (wire type 2) or one per field."""
    if wire == 0:
        return [_signed(value)]
    out, pos = [], 0
    while pos < len(value):
        item, pos = _varint(value, pos)
        out.append(_signed(item))
    return out


_STATE_FIELDS = {
    2: (0, _double, "ObjectState.center_x"),
    3: (1, _double, "ObjectState.center_y"),
    5: (2, _float, "ObjectState.length"),
    6: (3, _float, "ObjectState.width"),
    8: (4, _float, "ObjectState.heading"),
    9: (5, _float, "ObjectState.velocity_x"),
    10: (6, _float, "ObjectState.velocity_y"),
}
"""``ObjectState`` field number -> (slot in :func:`_state`'s values, decoder, name)."""


def _state(buf: bytes) -> tuple[list[float], bool]:
    """An ``ObjectState``'s values (center_x, center_y [m], length, width [m], heading [rad],
    velocity_x, velocity_y [m/s]; 0 where absent) and its ``valid`` flag."""
    values = [0.0] * 7
    valid = False
    for number, wire, value in _fields(buf):
        _check_wire(number, wire, _STATE_WIRES, "ObjectState")
        if number == 11:
            valid = bool(value)
        elif number in _STATE_FIELDS:
            slot, decode, name = _STATE_FIELDS[number]
            values[slot] = decode(wire, value, name)
    return values, valid


def _track(buf: bytes) -> dict[str, Any]:
    track_id, kind, states = 0, 0, []
    for number, wire, value in _fields(buf):
        _check_wire(number, wire, _TRACK_WIRES, "Track")
        if number == 1 and wire == 0:
            track_id = _signed(value)
        elif number == 2 and wire == 0:
            kind = value
        elif number == 3 and wire == 2:
            states.append(_state(value))
    if not states:
        raise _Malformed(f"track {track_id} has no states")
    array = np.array([values for values, _ in states], np.float64)
    valid = [flag for _, flag in states]
    first = valid.index(True) if True in valid else 0
    return {
        "id": track_id,
        "type": _TYPES.get(kind, "other"),
        "position": [{"x": float(px), "y": float(py)} for px, py in array[:, :2]],
        "length": float(array[first, 2]),
        "width": float(array[first, 3]),
        "heading": array[:, 4].tolist(),
        "velocity": [{"x": float(ux), "y": float(uy)} for ux, uy in array[:, 5:7]],
        "valid": valid,
    }


def _points(buf: bytes) -> list[dict[str, float]]:
    """The ``MapPoint`` polyline (field 8 of ``LaneCenter``) of a lane."""
    points = []
    for number, wire, value in _fields(buf):
        if number == 8 and wire == 2:
            x = y = 0.0
            for inner, inner_wire, inner_value in _fields(value):
                if inner == 1:
                    x = _double(inner_wire, inner_value, "MapPoint.x")
                elif inner == 2:
                    y = _double(inner_wire, inner_value, "MapPoint.y")
            points.append({"x": x, "y": y})
    return points


def _map_feature(buf: bytes) -> dict[str, Any]:
    feature: dict[str, Any] = {"id": 0, "type": "unknown"}
    for number, wire, value in _fields(buf):
        _check_wire(number, wire, _FEATURE_WIRES, "MapFeature")
        if number == 1 and wire == 0:
            feature["id"] = _signed(value)
        elif number in _MAP_KINDS and wire == 2:
            feature["type"] = _MAP_KINDS[number]
            if number == 3:
                feature["geometry"] = _points(value)
    return feature


def _scenario(buf: bytes, where: str = "", limits: Limits = DEFAULT_LIMITS) -> dict[str, Any]:
    """A ``Scenario`` in the JSON layout of :func:`~emdp_drive.sources.waymo.scenario_to_log`.
    A repeated track id and more tracks than ``limits.max_vehicles`` are refused as the tracks
    are decoded (:class:`LogFormatError` naming ``where``), not once all of them are held."""
    scenario: dict[str, Any] = {"objects": [], "roads": []}
    meta: dict[str, Any] = {"tracks_to_predict": [], "objects_of_interest": []}
    seen: dict[int, int] = {}
    for number, wire, value in _fields(buf):
        _check_wire(number, wire, _SCENARIO_WIRES, "Scenario")
        if number == 2 and wire == 2:
            track = _track(value)
            index = len(scenario["objects"])
            if track["id"] in seen:
                raise LogFormatError(
                    f"{where}, field 'tracks.id': track id {track['id']} (track {index}) appears "
                    f"twice (also track {seen[track['id']]}); every track needs its own id"
                )
            if index >= limits.max_vehicles:
                raise LogFormatError(
                    f"{where}, field 'tracks': more than Limits.max_vehicles="
                    f"{limits.max_vehicles} tracks; raise the limit if the scenario is real"
                )
            seen[track["id"]] = index
            scenario["objects"].append(track)
        elif number == 5 and wire == 2:
            scenario["scenario_id"] = bytes(value).decode("utf-8", "replace")
        elif number == 6 and wire == 0:
            meta["sdc_track_index"] = _signed(value)
        elif number == 4:
            meta["objects_of_interest"].extend(_repeated_varints(wire, value))
        elif number == 11 and wire == 2:
            for inner, inner_wire, inner_value in _fields(value):
                if inner == 1 and inner_wire == 0:
                    meta["tracks_to_predict"].append({"track_index": _signed(inner_value)})
        elif number == 8 and wire == 2:
            scenario["roads"].append(_map_feature(value))
    scenario["metadata"] = meta
    return scenario


def read_waymo_tfrecord(
    path: str | os.PathLike[str],
    *,
    scenarios: Collection[str] | None = None,
    ego: str | int | None = None,
    dt: float = WAYMO_DT,
    lane_width: float = DEFAULT_LANE_WIDTH,
    agent_types: Collection[str] | None = None,
    with_road: bool = True,
    verify: bool = True,
    limits: Limits = DEFAULT_LIMITS,
) -> list[DrivingLog]:
    """Every scenario of a Waymo Open Motion TFRecord shard (``scenario`` format) as logs, in
    file order; ``scenarios`` keeps only those ids. ``verify`` checks the records' CRC-32C.
    The other options (``limits`` included: record sizes, ids, values, grids) are
    :func:`~emdp_drive.sources.waymo.read_waymo_json`'s."""
    source = str(path)
    check_limits(limits, "read_waymo_tfrecord")
    check_input_file(path, "a Waymo TFRecord shard")
    wanted = None if scenarios is None else {str(s) for s in scenarios}
    logs = []
    # closed as soon as a record is refused, not whenever the generator is collected
    with contextlib.closing(iter_records(path, verify=verify, limits=limits)) as records:
        for index, record in enumerate(records):
            where = f"{source}[record {index}]"
            try:
                scenario = _scenario(record, where, limits)
            except _Malformed as exc:
                raise LogFormatError(
                    f"{where}: not a Waymo Scenario protobuf ({exc}); is this a tf_example shard? "
                    "read the 'scenario' format"
                ) from None
            if wanted is not None and scenario.get("scenario_id") not in wanted:
                continue
            logs.append(
                scenario_to_log(
                    scenario,
                    where,
                    ego=ego,
                    dt=dt,
                    lane_width=lane_width,
                    agent_types=agent_types,
                    with_road=with_road,
                    heading_unit="rad",
                    kind="waymo-tfrecord",
                    limits=limits,
                )
            )
    if wanted is not None:
        found = {log.metadata.get("scenario") for log in logs}
        missing = sorted(wanted - found)
        if missing:
            raise ConfigError(f"{source}: no scenario {missing[0]!r} in this shard")
    if not logs:
        raise LogFormatError(f"{source}: holds no records; is it empty?")
    return logs
