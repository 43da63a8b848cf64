"""The bounded reading layer under every reader: what a path is, gzip inflated within a budget,
lines of bounded length and JSON of bounded depth.

Every reader opens its input through :func:`check_input_file` / :func:`open_maybe_gzip`, so a
named pipe never blocks, a device is never read, and an OS error on the path (a name longer than
the file system allows, a permission) is a :class:`LogFormatError` naming the path. Inflated
bytes, line lengths and JSON nesting are checked *while* reading against
:class:`~emdp_drive.limits.Limits` (``max_decompressed_bytes``, ``max_line_length``,
``max_json_depth``, ``max_json_number_length``): a few megabytes of file cannot claim gigabytes
of memory or minutes of parsing.
"""

from __future__ import annotations

import errno
import gzip
import io
import json
import os
import re
import stat
from pathlib import Path
from typing import IO, Any

import numpy as np

from .errors import LogFormatError, where
from .limits import DEFAULT_LIMITS, Limits

GZIP_MAGIC = b"\x1f\x8b"

_READ_CHUNK = 1 << 20
"""Bytes inflated per step of an unbounded ``read()`` [B], so the budget is checked in between."""

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _short(name: str) -> str:
    """A path for a message: very long ones cut in the middle."""
    return name if len(name) <= 200 else f"{name[:100]}...{name[-60:]} ({len(name)} characters)"


def file_kind(path: str | os.PathLike[str]) -> str | None:
    """What ``path`` is when it is not a regular file (``"a named pipe (FIFO)"``, ``"a folder"``,
    ...), None for a regular file; :class:`LogFormatError` when it cannot be looked at."""
    name = os.fspath(path)
    try:
        mode = os.stat(name).st_mode
    except FileNotFoundError:
        raise LogFormatError(f"{_short(str(name))}: no such file; check the path") from None
    except NotADirectoryError:
        raise LogFormatError(
            f"{_short(str(name))}: a part of the path is a file, not a folder; check the path"
        ) from None
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            raise LogFormatError(
                f"{_short(str(name))}: the path or one of its names is longer than the file "
                "system allows; shorten it (rename the file or a folder)"
            ) from None
        raise LogFormatError(
            f"{_short(str(name))}: cannot look at the file ({exc.strerror or exc}); check the "
            "path and its permissions"
        ) from None
    except ValueError as exc:  # an embedded NUL
        raise LogFormatError(f"{_short(repr(name))}: not a usable path ({exc})") from None
    if stat.S_ISREG(mode):
        return None
    return next((kind for test, kind in _KINDS if test(mode)), "not a regular file")


def check_input_file(path: str | os.PathLike[str], what: str = "a log file") -> None:
    """Raise :class:`LogFormatError` unless ``path`` is a regular file that exists: named pipes,
    devices, sockets and folders are refused (with their kind named) *before* anything opens
    them, so a pipe without a writer cannot block a reader. ``what`` names the expected
    content."""
    kind = file_kind(path)
    if kind is not None:
        raise LogFormatError(
            f"{_short(os.fspath(path))}: is {kind}, not a regular file; expected {what} (copy "
            "a stream into a file first)"
        )


def _budget_error(source: str, limit: int) -> LogFormatError:
    return LogFormatError(
        f"{source}: inflates to more than Limits.max_decompressed_bytes={limit} bytes "
        f"({limit / 2**30:.3g} GiB): a compression bomb or a log beyond the limits; if the file "
        "is real, raise the limit (limits=Limits(max_decompressed_bytes=...))"
    )


def _line_error(source: str, limit: int) -> LogFormatError:
    return LogFormatError(
        f"{source}: a line longer than Limits.max_line_length={limit} characters; the file is "
        "not line-oriented text of this format or is corrupt (raise the limit if it is real)"
    )


class BoundedGzipFile(gzip.GzipFile):
    """A :class:`gzip.GzipFile` that refuses to inflate more than ``limits.max_decompressed_bytes``
    and to return a line longer than ``limits.max_line_length`` bytes from ``readline()``."""

    def __init__(self, filename: str, limits: Limits = DEFAULT_LIMITS) -> None:
        super().__init__(filename=filename, mode="rb")
        self.source = filename
        self.limits = limits

    def _checked(self, data: bytes) -> bytes:
        if self.tell() > self.limits.max_decompressed_bytes:
            raise _budget_error(self.source, self.limits.max_decompressed_bytes)
        return data

    def read(self, size: int | None = -1) -> bytes:
        if size is not None and size >= 0:
            return self._checked(super().read(size))
        parts = []
        while chunk := self._checked(super().read(_READ_CHUNK)):
            parts.append(chunk)
        return b"".join(parts)

    def read1(self, size: int = -1) -> bytes:
        return self._checked(super().read1(size))

    def readline(self, size: int | None = -1) -> bytes:
        if size is not None and size >= 0:
            return self._checked(super().readline(size))
        limit = self.limits.max_line_length
        line = self._checked(super().readline(limit + 1))
        if len(line) > limit:
            raise _line_error(self.source, limit)
        return line


class _BoundedText(io.TextIOWrapper):
    """UTF-8 text whose ``readline()`` and iteration refuse lines beyond ``max_line_length``."""

    def __init__(self, buffer: IO[bytes], source: str, limits: Limits) -> None:
        super().__init__(buffer, encoding="utf-8", newline="")  # type: ignore[arg-type]
        self.source = source
        self.max_line = limits.max_line_length

    def readline(self, size: int = -1) -> str:
        if size >= 0:
            return super().readline(size)
        line = super().readline(self.max_line + 1)
        if len(line) > self.max_line:
            raise _line_error(self.source, self.max_line)
        return line

    def __next__(self) -> str:
        line = self.readline()
        if not line:
            raise StopIteration
        return line


def open_maybe_gzip(
    path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS, what: str = "a log file"
) -> IO[bytes]:
    """Open ``path`` for binary reading, transparently gunzipping when it starts with the gzip
    magic bytes (whatever its suffix), inflating at most ``limits.max_decompressed_bytes``.
    Missing files, special files (:func:`check_input_file`) and OS errors raise
    :class:`LogFormatError`. Closing the returned handle (use ``with``) closes the file."""
    check_input_file(path, what)
    name = os.fspath(path)
    try:
        with open(name, "rb") as probe:
            magic = probe.read(2)
        if magic == GZIP_MAGIC:
            # by file name, not ``fileobj=``: a GzipFile closes only a file it opened itself
            return BoundedGzipFile(str(name), limits)  # type: ignore[return-value]
        return open(name, "rb")
    except FileNotFoundError:
        raise LogFormatError(f"{_short(str(name))}: no such file; check the path") from None
    except OSError as exc:
        raise LogFormatError(
            f"{_short(str(name))}: cannot open ({exc.strerror or exc}); check the path"
        ) from None


def text_stream(
    path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS, what: str = "a log file"
) -> io.TextIOWrapper:
    """Open ``path`` (plain or gzipped) as UTF-8 text with universal newlines; lines longer than
    ``limits.max_line_length`` raise :class:`LogFormatError`."""
    return _BoundedText(open_maybe_gzip(path, limits=limits, what=what), str(path), limits)


_JSON_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.S)
_DEPTH_SLICE = 1 << 23


def _bracket_depth(data: bytes) -> int:
    """The deepest nesting of ``[`` / ``{`` in ``data``, brackets in strings included."""
    codes = np.frombuffer(data, np.uint8)
    depth = deepest = 0
    for start in range(0, codes.size, _DEPTH_SLICE):  # slices: int32 steps of 8 MB at a time
        part = codes[start : start + _DEPTH_SLICE]
        steps = (
            (part == 91).astype(np.int32) + (part == 123) - (part == 93) - (part == 125)
        ).cumsum() + depth
        deepest = max(deepest, int(steps.max()))
        depth = int(steps[-1])
    return deepest


def json_depth(text: str | bytes, at_least: int = 0) -> int:
    """Nesting depth of a JSON document's arrays and objects, without decoding it. Brackets are
    first counted with those in strings; only when that count exceeds ``at_least`` are the
    strings removed and the count repeated (the exact depth)."""
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    depth = _bracket_depth(data)
    if depth > at_least and b'"' in data:
        depth = _bracket_depth(_JSON_STRING.sub(b'""', data))
    return depth


def parse_json(
    text: str | bytes,
    source: str | None,
    part: str | None,
    fix: str,
    *,
    limits: Limits = DEFAULT_LIMITS,
    line: int | None = None,
) -> Any:
    """``json.loads(text)`` with every failure a :class:`LogFormatError` naming ``source``, the
    ``part`` of the file and ``fix``: malformed JSON, nesting beyond ``limits.max_json_depth``
    (checked before decoding) and integers longer than ``limits.max_json_number_length``
    digits."""
    prefix = where(source, part, line)
    depth = json_depth(text, limits.max_json_depth)
    if depth > limits.max_json_depth:
        raise LogFormatError(
            f"{prefix}JSON nested {depth} levels deep, beyond Limits.max_json_depth="
            f"{limits.max_json_depth}; {fix}"
        )
    digits = limits.max_json_number_length

    def parse_int(word: str) -> int:
        if len(word) > digits:
            raise LogFormatError(
                f"{prefix}unreadable JSON: a number of {len(word)} digits, beyond "
                f"Limits.max_json_number_length={digits}; {fix}"
            )
        return int(word)

    def parse_float(word: str) -> float:
        if len(word) > digits:
            raise LogFormatError(
                f"{prefix}unreadable JSON: a number of {len(word)} characters, beyond "
                f"Limits.max_json_number_length={digits}; {fix}"
            )
        return float(word)

    try:
        return json.loads(text, parse_int=parse_int, parse_float=parse_float)
    except LogFormatError:
        raise
    except json.JSONDecodeError as exc:
        at = where(source, part, exc.lineno if line is None else line)
        raise LogFormatError(f"{at}not valid JSON ({exc.msg}, column {exc.colno}); {fix}") from None
    except UnicodeDecodeError as exc:
        raise LogFormatError(
            f"{prefix}not UTF-8 text ({exc.reason} at byte {exc.start}); {fix}"
        ) from None
    except (RecursionError, ValueError, TypeError) as exc:
        raise LogFormatError(
            f"{prefix}unreadable JSON ({type(exc).__name__}: {exc}); {fix}"
        ) from None


def read_bounded(path: str | os.PathLike[str], limit: int, what: str) -> bytes:
    """The bytes of the regular file ``path``, refusing one larger than ``limit`` bytes (a
    sidecar, a small companion file) before reading it."""
    check_input_file(path, what)
    name = os.fspath(path)
    try:
        size = os.path.getsize(name)
        if size > limit:
            raise LogFormatError(
                f"{_short(str(name))}: {size} bytes, more than the {limit} a {what} may hold; "
                "the file is not one or is corrupt"
            )
        return Path(name).read_bytes()
    except OSError as exc:
        raise LogFormatError(
            f"{_short(str(name))}: cannot read ({exc.strerror or exc}); check the path"
        ) from None
