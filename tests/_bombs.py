"""Compression bombs the hostile-input tests write in milliseconds: consistent files (right CRCs,
sizes and headers) that inflate a thousandfold, built without ever holding the inflated bytes.

A deflate stream may be cut into pieces each made by a fresh compressor and ended with a full
flush (byte-aligned, no reference to earlier data), so one compressed chunk repeated k times is
the stream of that chunk repeated k times. The CRC-32 of the repetition comes from combining
CRCs (the GF(2) matrix method zlib documents for ``crc32_combine``), not from the bytes.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

_CHUNK = 1 << 20
"""Bytes of one repeated piece [B]."""


def _times(matrix: list[int], vector: int) -> int:
    total, row = 0, 0
    while vector:
        if vector & 1:
            total ^= matrix[row]
        vector >>= 1
        row += 1
    return total


def _square(matrix: list[int]) -> list[int]:
    return [_times(matrix, matrix[row]) for row in range(32)]


def crc32_combine(crc1: int, crc2: int, length2: int) -> int:
    """CRC-32 of ``A + B`` from ``crc1 = crc32(A)``, ``crc2 = crc32(B)`` and ``len(B)``."""
    if length2 <= 0:
        return crc1
    odd = [0xEDB88320] + [1 << bit for bit in range(31)]  # one zero bit
    even = _square(odd)  # two zero bits
    odd = _square(even)  # four zero bits
    while True:  # apply len(B) zero bytes to crc1, one power of two at a time
        even = _square(odd)
        if length2 & 1:
            crc1 = _times(even, crc1)
        length2 >>= 1
        if not length2:
            break
        odd = _square(even)
        if length2 & 1:
            crc1 = _times(odd, crc1)
        length2 >>= 1
        if not length2:
            break
    return crc1 ^ crc2


def _repeated_crc(crc_start: int, piece: bytes, count: int) -> int:
    """CRC-32 of the bytes already summed in ``crc_start`` followed by ``piece`` x ``count``."""
    block_crc, block_len = zlib.crc32(piece), len(piece)
    crc = crc_start
    while count:
        if count & 1:
            crc = crc32_combine(crc, block_crc, block_len)
        count >>= 1
        if count:
            block_crc = crc32_combine(block_crc, block_crc, block_len)
            block_len *= 2
    return crc


def _piece(data: bytes, final: bool = False) -> bytes:
    packer = zlib.compressobj(9, zlib.DEFLATED, -15)
    return packer.compress(data) + packer.flush(zlib.Z_FINISH if final else zlib.Z_FULL_FLUSH)


def _member(header: bytes, pattern: bytes, size: int) -> tuple[bytes, int, int]:
    """(deflated bytes, CRC-32, inflated size) of ``header`` + ``size`` bytes of ``pattern``
    repeated."""
    chunk = pattern * (_CHUNK // len(pattern))
    count, rest = divmod(size, len(chunk))
    packed = _piece(chunk)
    stream = _piece(header) + packed * count + _piece(chunk[:rest], final=True)
    crc = _repeated_crc(zlib.crc32(header), chunk, count)
    crc = zlib.crc32(chunk[:rest], crc)
    return stream, crc, len(header) + size


def _npy_header(shape: tuple[int, ...], dtype: str) -> bytes:
    text = repr({"descr": np.dtype(dtype).str, "fortran_order": False, "shape": shape})
    text += " " * (-(len(text) + 11) % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(text)) + text.encode("latin1")


def _zip(path: Path, members: list[tuple[str, bytes, int, int]]) -> Path:
    """A zip file of already deflated members (name, stream, crc, inflated size)."""
    body, directory = bytearray(), bytearray()
    for name, stream, crc, size in members:
        raw = name.encode()
        offset = len(body)
        fields = (20, 0, 8, 0, 0x21, crc, len(stream), size, len(raw), 0)
        body += struct.pack("<IHHHHHIIIHH", 0x04034B50, *fields) + raw + stream
        directory += (
            struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 20, *fields, 0, 0, 0, 0, offset) + raw
        )
    end = struct.pack(
        "<IHHHHIIH", 0x06054B50, 0, 0, len(members), len(members), len(directory), len(body), 0
    )
    path.write_bytes(bytes(body + directory + end))
    return path


def npz_bomb(path: Path, steps: int, vehicles: int) -> Path:
    """A consistent ``.npz`` log of ``steps x vehicles`` cells, every cell valid, every vehicle a
    1 x 1 m box parked at the origin: a legal log inside the default ``Limits`` for up to 1e8
    cells, a few MB on disk, 33 B per cell inflated."""
    cells = steps * vehicles
    grid = (steps, vehicles)
    members = []
    for name, dtype, pattern in (
        ("x", "<f8", b"\0" * 8),
        ("y", "<f8", b"\0" * 8),
        ("heading", "<f4", b"\0" * 4),
        ("speed", "<f4", b"\0" * 4),
        ("length", "<f4", np.float32(1.0).tobytes()),
        ("width", "<f4", np.float32(1.0).tobytes()),
        ("valid", "|b1", b"\x01"),
    ):
        header = _npy_header(grid, dtype)
        members.append((f"{name}.npy", *_member(header, pattern, cells * len(pattern))))
    width = len(str(vehicles - 1))
    ids = np.array([f"{i:0{width}d}" for i in range(vehicles)])
    small = {
        "ids": ids,
        "dt": np.float64(0.1),
        "t0": np.float64(0.0),
        "ego": np.int64(-1),
        "metadata": np.array("{}"),
        "format_version": np.int64(1),
        "kind": np.array("emdp_drive.DrivingLog"),
    }
    for name, value in small.items():
        raw = _npy_header(value.shape, value.dtype.str) + value.tobytes()
        members.append((f"{name}.npy", _piece(raw, final=True), zlib.crc32(raw), len(raw)))
    return _zip(path, members)


def gzip_bomb(path: Path, line: bytes, count: int, header: bytes = b"") -> Path:
    """A ``.gz`` file of ``header`` then ``line`` x ``count``, right CRC and size."""
    chunk = line * max(1, _CHUNK // len(line))
    whole, rest = divmod(count * len(line), len(chunk))
    stream = _piece(header) + _piece(chunk) * whole + _piece(chunk[:rest], final=True)
    crc = _repeated_crc(zlib.crc32(header), chunk, whole)
    crc = zlib.crc32(chunk[:rest], crc)
    size = len(header) + count * len(line)
    gzip_header = b"\x1f\x8b\x08\x00\x00\x00\x00\x00\x02\xff"
    path.write_bytes(gzip_header + stream + struct.pack("<II", crc, size & 0xFFFFFFFF))
    return path
