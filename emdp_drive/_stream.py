"""The bounded reading layer under every reader: what a path is, gzip inflated within a budget,
zip members and Parquet columns checked against their declared sizes, lines of bounded length
and JSON of bounded depth and size.

Every reader opens its input through :func:`check_input_file` / :func:`open_maybe_gzip`, so a
named pipe never blocks, a device is never read, and an OS error on the path (a name longer than
the file system allows, a permission) is a :class:`LogFormatError` naming the path. Inflated
bytes are bounded by :meth:`Limits.inflate_budget <emdp_drive.limits.Limits.inflate_budget>`
(``max_decompressed_bytes``, and ``max_compression_ratio`` times the file's size beyond
``ratio_free_bytes``): declared sizes (a zip directory, Parquet row-group metadata) are checked
before anything is inflated, and the bytes actually produced are counted while streaming. Line
lengths, JSON nesting, JSON numbers and the memory a JSON document would take as Python objects
are checked before they are held (``max_line_length``, ``max_json_depth``,
``max_json_number_length``): a few megabytes of file cannot claim gigabytes of memory or
minutes of parsing.
"""

from __future__ import annotations

import errno
import gzip
import io
import json
import math
import os
import re
import stat
import zlib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any, TypeVar

import numpy as np

from .errors import ConfigError, EmdpError, LogFormatError, where
from .limits import DEFAULT_LIMITS, Limits, check_limits

GZIP_MAGIC = b"\x1f\x8b"

_READ_CHUNK = 1 << 20
"""Bytes inflated per step of an unbounded ``read()`` [B], so the budget is checked in between."""

_Number = TypeVar("_Number", int, float)
"""A JSON number as :func:`parse_json` decodes it."""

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


def _mode(path: str | os.PathLike[str]) -> int | None:
    """``st_mode`` of ``path``, None when nothing is there (or a part of the path is a file);
    :class:`LogFormatError` when the path cannot be looked at (a name longer than the file
    system allows, a permission, an embedded NUL): unlike :meth:`pathlib.Path.exists`, which
    raises a raw ``OSError`` for those."""
    name = os.fspath(path)
    try:
        return os.stat(name).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return None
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


def exists(path: str | os.PathLike[str]) -> bool:
    """Whether anything is at ``path``; :class:`LogFormatError` for a path that cannot be looked
    at (see :func:`_mode`)."""
    return _mode(path) is not None


def is_folder(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a folder; :class:`LogFormatError` for a path that cannot be looked at
    (see :func:`_mode`)."""
    mode = _mode(path)
    return mode is not None and stat.S_ISDIR(mode)


def file_kind(path: str | os.PathLike[str]) -> str | None:
    """What ``path`` is when it is not a regular file (``"a named pipe (FIFO)"``, ``"a folder"``,
    ...), None for a regular file; :class:`LogFormatError` when it is missing or cannot be looked
    at."""
    name = os.fspath(path)
    mode = _mode(name)
    if mode is None:
        if _below_file(name):
            raise LogFormatError(
                f"{_short(str(name))}: a part of the path is a file, not a folder; check the path"
            )
        raise LogFormatError(f"{_short(str(name))}: no such file; check the path")
    if stat.S_ISREG(mode):
        return None
    return next((kind for test, kind in _KINDS if test(mode)), "not a regular file")


def _below_file(name: str) -> bool:
    """Whether a part of the path ``name`` (above its last name) is a file."""
    try:
        os.stat(name)
    except NotADirectoryError:
        return True
    except (OSError, ValueError):
        return False
    return False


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


def _size(count: float) -> str:
    """Bytes for a message: ``3.3 GB (3300000000 B)``."""
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if count >= scale:
            return f"{count / scale:.3g} {unit}"
    return f"{int(count)} B"


def file_size(path: str | os.PathLike[str]) -> int:
    """Bytes of the file on disk; :class:`LogFormatError` when it cannot be looked at."""
    name = os.fspath(path)
    try:
        return os.stat(name).st_size
    except OSError as exc:
        raise LogFormatError(
            f"{_short(str(name))}: cannot look at the file ({exc.strerror or exc}); check the path"
        ) from None


def inflation_error(
    source: str,
    inflated: int,
    on_disk: int,
    limits: Limits,
    *,
    part: str | None = None,
    declared: bool = False,
    verb: str = "inflate",
    plural: bool = False,
) -> LogFormatError:
    """The error for an input of ``on_disk`` bytes whose ``part`` (a zip member, a row group...)
    inflates (or, ``declared``, claims to inflate) to ``inflated`` bytes, beyond
    :meth:`Limits.inflate_budget`: it names the bound that was hit, the ratio and the
    :class:`~emdp_drive.limits.Limits` field to raise."""
    what = f"{source}: {part}" if part else source
    ending = "" if plural else "s"
    claims = (
        f"declare{ending} {_size(inflated)} ({inflated} B)"
        if declared
        else (f"{verb}{ending} to more than {_size(inflated)}")
    )
    ratio = inflated / max(on_disk, 1)
    by_ratio = max(limits.ratio_free_bytes, math.ceil(limits.max_compression_ratio * on_disk))
    if by_ratio < limits.max_decompressed_bytes:
        return LogFormatError(
            f"{what} {claims} from {_size(on_disk)} on disk, a ratio of {ratio:.0f}:1, beyond "
            f"Limits.max_compression_ratio={limits.max_compression_ratio:g} (which applies past "
            f"Limits.ratio_free_bytes={limits.ratio_free_bytes}): a compression bomb, or a very "
            "sparse real log; if the file is real, raise the limit "
            "(limits=Limits(max_compression_ratio=...))"
        )
    limit = limits.max_decompressed_bytes
    return LogFormatError(
        f"{what} {claims} from {_size(on_disk)} on disk, beyond "
        f"Limits.max_decompressed_bytes={limit} ({_size(limit)}; the default is a quarter of "
        "this machine's memory, at most 4 GiB): a compression bomb or a log beyond the limits; "
        "if the file is real, raise the limit (limits=Limits(max_decompressed_bytes=...))"
    )


def check_members(source: str, sizes: Mapping[str, int], on_disk: int, limits: Limits) -> None:
    """Refuse, before inflating any, archive members (``{member: declared bytes}``, those a
    reader needs) that together declare more than :meth:`Limits.inflate_budget` allows for a
    file of ``on_disk`` bytes; the message names the largest member."""
    total = sum(sizes.values())
    if sizes and total > limits.inflate_budget(on_disk):
        largest = max(sizes, key=lambda member: sizes[member])
        many = len(sizes) > 1
        part = (
            f"the {len(sizes)} members read (the largest, {largest!r}, {_size(sizes[largest])})"
            if many
            else f"member {largest!r}"
        )
        raise inflation_error(source, total, on_disk, limits, part=part, declared=True, plural=many)


def _line_error(source: str, limit: int) -> LogFormatError:
    return LogFormatError(
        f"{source}: a line longer than Limits.max_line_length={limit} characters; the file is "
        "not line-oriented text of this format or is corrupt (raise the limit if it is real)"
    )


class BoundedGzipFile(gzip.GzipFile):
    """A :class:`gzip.GzipFile` that refuses to inflate more than
    :meth:`Limits.inflate_budget` allows for the file's size on disk (``max_decompressed_bytes``
    and ``max_compression_ratio``) and to return a line longer than ``limits.max_line_length``
    bytes from ``readline()``."""

    def __init__(self, filename: str, limits: Limits = DEFAULT_LIMITS) -> None:
        super().__init__(filename=filename, mode="rb")
        self.source = filename
        self.limits = limits
        self.on_disk = file_size(filename)
        self.budget = limits.inflate_budget(self.on_disk)

    def _checked(self, inflate: Any, size: int) -> bytes:
        """``inflate(size)`` (a parent method) within the budget; a damaged stream (zlib,
        gzip framing, a cut file) is a :class:`LogFormatError` naming the file, whoever reads."""
        try:
            data = inflate(size)
        except (zlib.error, EOFError, gzip.BadGzipFile, OSError) as exc:
            raise LogFormatError(
                f"{_short(self.source)}: the gzip stream is truncated or corrupt after "
                f"{self.tell()} inflated bytes ({type(exc).__name__}: {exc}); re-write the file "
                "(gzip it again from the original)"
            ) from None
        if self.tell() > self.budget:
            raise inflation_error(self.source, self.budget, self.on_disk, self.limits)
        return data

    def read(self, size: int | None = -1) -> bytes:
        if size is not None and size >= 0:
            return self._checked(super().read, size)
        parts = []
        while chunk := self._checked(super().read, _READ_CHUNK):
            parts.append(chunk)
        return b"".join(parts)

    def read1(self, size: int = -1) -> bytes:
        return self._checked(super().read1, size)

    def readline(self, size: int | None = -1) -> bytes:
        if size is not None and size >= 0:
            return self._checked(super().readline, size)
        limit = self.limits.max_line_length
        line = self._checked(super().readline, limit + 1)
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
    check_limits(limits, f"reading {_short(os.fspath(path))}")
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


def json_memory(text: str | bytes) -> int:
    """About how many bytes [B] the decoded ``text`` takes as Python objects, from a count of
    its brackets and separators (no decoding): ``2 x len + 80 B per array or object + 64 B per
    value or key``. Within a factor of about two of the real cost for numbers, strings,
    records and nested empty containers (which cost ~20 B of memory per byte of JSON)."""
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else text
    containers = data.count(b"[") + data.count(b"{")
    separators = data.count(b",") + data.count(b":")
    return 2 * len(data) + 80 * containers + 64 * separators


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
    and a document whose objects would take more than ``limits.max_decompressed_bytes``
    (:func:`json_memory`; both checked before decoding), and numbers longer than
    ``limits.max_json_number_length`` characters."""
    check_limits(limits, f"reading {source}")
    prefix = where(source, part, line)
    depth = json_depth(text, limits.max_json_depth)
    if depth > limits.max_json_depth:
        raise LogFormatError(
            f"{prefix}JSON nested {depth} levels deep, beyond Limits.max_json_depth="
            f"{limits.max_json_depth}; {fix}"
        )
    cost = json_memory(text)
    if cost > limits.max_decompressed_bytes:
        raise LogFormatError(
            f"{prefix}JSON of {_size(len(text))} whose arrays, objects and values would take "
            f"about {_size(cost)} as Python objects, beyond Limits.max_decompressed_bytes="
            f"{limits.max_decompressed_bytes} ({_size(limits.max_decompressed_bytes)}); {fix} "
            "(or raise the limit if the file is real)"
        )
    digits = limits.max_json_number_length

    def bounded(convert: Callable[[str], _Number], unit: str) -> Callable[[str], _Number]:
        """``convert`` for json.loads' number hook, refusing words longer than ``digits``
        (``unit`` names what their length counts)."""

        def parse(word: str) -> _Number:
            if len(word) > digits:
                raise LogFormatError(
                    f"{prefix}unreadable JSON: a number of {len(word)} {unit}, beyond "
                    f"Limits.max_json_number_length={digits}; {fix}"
                )
            return convert(word)

        return parse

    try:
        return json.loads(
            text, parse_int=bounded(int, "digits"), parse_float=bounded(float, "characters")
        )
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


def read_line(handle: IO[bytes], source: str, limits: Limits = DEFAULT_LIMITS) -> bytes:
    """The next line of a binary handle (plain or :class:`BoundedGzipFile`), refusing one longer
    than ``limits.max_line_length`` bytes before more of it is held."""
    limit = limits.max_line_length
    line = handle.readline(limit + 1)
    if len(line) > limit:
        raise _line_error(source, limit)
    return line


def read_all(
    path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS, what: str = "a log file"
) -> bytes:
    """Every byte of ``path`` (gunzipped when it is gzip), within
    :meth:`Limits.inflate_budget <emdp_drive.limits.Limits.inflate_budget>` for gzip and
    ``limits.max_decompressed_bytes`` for a plain file (checked on its size first)."""
    name = os.fspath(path)
    with open_maybe_gzip(path, limits=limits, what=what) as handle:
        if not isinstance(handle, BoundedGzipFile):
            size = file_size(name)
            if size > limits.max_decompressed_bytes:
                raise LogFormatError(
                    f"{_short(str(name))}: {_size(size)} ({size} B), more than "
                    f"Limits.max_decompressed_bytes={limits.max_decompressed_bytes} a reader "
                    "holds at once; split the file or raise the limit"
                )
        return handle.read()


PARQUET_BATCH_ROWS = 1 << 16
"""Rows decoded per step while a Parquet file is read [rows], so the budget is checked in
between."""


def read_parquet_table(
    path: str | os.PathLike[str],
    *,
    limits: Limits = DEFAULT_LIMITS,
    columns: Sequence[str] | None = None,
    what: str = "a Parquet log",
    max_rows: int | None = None,
) -> tuple[Any, Any]:
    """The ``columns`` (default all) of the Parquet file ``path`` as a ``pyarrow.Table``, with
    the file's footer (``pyarrow.parquet.FileMetaData``), the table read
    row group by row group in batches of :data:`PARQUET_BATCH_ROWS` rows with page checksums
    verified (where the file has them). Before anything is decoded, the footer's row count is
    checked against ``max_rows`` and the row groups' declared uncompressed sizes (all columns)
    against :meth:`Limits.inflate_budget` for the file's size; while decoding, the Arrow bytes
    of the columns read are counted against the same budget. pyarrow's errors become
    :class:`LogFormatError`; a missing pyarrow a :class:`ConfigError`. Columns of ``columns``
    the file lacks are left out (the caller names what is missing)."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise ConfigError(f"reading {what} needs pyarrow: `pip install emdp_drive[data]`") from None
    check_limits(limits, f"reading {_short(os.fspath(path))}")
    check_input_file(path, what)
    name = os.fspath(path)
    source = _short(str(name))
    on_disk = file_size(name)
    budget = limits.inflate_budget(on_disk)
    try:
        parquet = pq.ParquetFile(
            name, pre_buffer=False, page_checksum_verification=True, memory_map=False
        )
        footer = parquet.metadata
        if max_rows is not None and footer.num_rows > max_rows:
            raise LogFormatError(
                f"{where(source, 't')}the footer claims {footer.num_rows} rows, beyond "
                f"Limits.max_cells={max_rows}; split the table or raise the limit"
            )
        names = parquet.schema_arrow.names
        wanted = list(names) if columns is None else [c for c in columns if c in names]
        declared = 0
        for group in range(footer.num_row_groups):
            # the row group's own total (all its columns): pyarrow aborts the process on some
            # damaged column-chunk metadata, so the per-column entries are never opened
            declared += max(int(footer.row_group(group).total_byte_size), 0)
            if declared > budget:
                groups = f"row group{f's 0..{group}' if group else ' 0'}"
                raise inflation_error(
                    source, declared, on_disk, limits, declared=True, plural=group > 0,
                    part=f"{groups} (of {footer.num_row_groups})",
                )  # fmt: skip
        batches = []
        decoded = 0
        for group in range(footer.num_row_groups):
            for batch in parquet.iter_batches(
                batch_size=PARQUET_BATCH_ROWS, row_groups=[group], columns=wanted,
                use_threads=False,
            ):  # fmt: skip
                decoded += batch.nbytes
                if decoded > budget:
                    raise inflation_error(
                        source, budget, on_disk, limits, verb="decode",
                        part=f"row group {group} (of {footer.num_row_groups})",
                    )  # fmt: skip
                batches.append(batch)
        schema = pa.schema(
            [parquet.schema_arrow.field(c) for c in wanted], parquet.schema_arrow.metadata
        )
        return pa.Table.from_batches(batches, schema=schema), footer
    except EmdpError:
        raise
    except UnicodeDecodeError as exc:  # pyarrow decodes names and strings when asked for them
        raise LogFormatError(
            f"{source}: a column name or value is not valid UTF-8 ({exc.reason} at byte "
            f"{exc.start}); re-export the file"
        ) from None
    except (pa.ArrowException, OSError, ValueError, TypeError, IndexError, OverflowError,
            KeyError) as exc:  # fmt: skip
        raise LogFormatError(
            f"{source}: not a readable Parquet file or damaged ({type(exc).__name__}: "
            f"{str(exc)[:200]}); re-export it"
        ) from None
